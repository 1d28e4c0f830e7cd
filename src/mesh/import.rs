//! STL import (ASCII and binary) and the mesh doctor (DESIGN.md §2).
//!
//! INTERFACE (used by `setup`): keep these names and signatures.

use std::path::{Path, PathBuf};

/// Transformations applied on load, in this order: scale, rotate, translate.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    pub scale: f64,
    /// Rotation axis (any length > 0) and angle in degrees.
    pub rotate: Option<([f64; 3], f64)>,
    pub translate: [f64; 3],
    /// Weld distance (m); `None`: 1e-9 × bounding-box diagonal.
    pub weld_tolerance: Option<f64>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            scale: 1.0,
            rotate: None,
            translate: [0.0; 3],
            weld_tolerance: None,
        }
    }
}

/// A welded, repaired triangle mesh: shared vertices and triangles indexing them.
#[derive(Debug, Clone, Default)]
pub struct RawMesh {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// What the doctor found and repaired.
#[derive(Debug, Clone, Default)]
pub struct DoctorReport {
    pub file: PathBuf,
    /// "ascii" or "binary".
    pub format: String,
    pub triangles_read: usize,
    pub vertices_before_weld: usize,
    pub vertices_after_weld: usize,
    pub weld_tolerance: f64,
    pub zero_area_dropped: usize,
    pub duplicates_dropped: usize,
    pub open_edges: usize,
    pub non_manifold_edges: usize,
    pub inconsistent_winding_edges: usize,
    pub bbox_min: [f64; 3],
    pub bbox_max: [f64; 3],
    /// Human-readable warnings (units, open edges, ...).
    pub warnings: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{file}: {message}")]
    Invalid { file: PathBuf, message: String },
    #[error("{file}: cannot read: {source}")]
    Io {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// Read an STL file, apply `opts`, run the doctor.
pub fn load_stl(path: &Path, opts: &LoadOptions) -> Result<(RawMesh, DoctorReport), MeshError> {
    let _ = (path, opts);
    unimplemented!("mesh import")
}
