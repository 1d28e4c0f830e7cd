//! `result.h5`: the writer the simulation drives and the readers post-processing uses.
//!
//! Crash safety comes from hdf5-pure's in-place editor (`File::open_rw`): every
//! frame is one staged transaction (`commit`) whose new objects and rebuilt
//! group headers are appended at the end of the file, and the superblock is
//! repointed last. A process killed at any instant leaves the superblock naming
//! either the tree before the frame or the tree after it. The session runs
//! under `SyncPolicy::OnClose`: every commit has reached the operating system
//! when it returns (which is what survives a killed process); power-loss
//! durability is taken at [`ResultWriter::sync`], [`ResultWriter::write_status`]
//! and [`ResultWriter::finish`].

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use hdf5_pure::{
    AttrValue, DatasetBuilder, File, FileAccessProperties, FileBuilder, MetadataCacheConfig,
    StagedGroup, SyncPolicy,
};

use super::xdmf::{
    FrameRecord, MeshMeta, WallRecord, XdmfCache, BREAKAGE_NAMES, COMPACTION, HEAT_RECEIVED_NAMES,
    REMOVED_MASS_ATTRITION, SURFACE_HEATING_NAMES,
};

/// Column `col` of a table of rows.
fn column<const C: usize>(rows: &[[f64; C]], col: usize) -> Vec<f64> {
    rows.iter().map(|r| r[col]).collect()
}

/// Name of the HDF5 file inside the output directory.
pub const RESULT_FILE: &str = "result.h5";
/// Name of the particle XDMF file inside the output directory.
pub const PARTICLES_XDMF: &str = "particles.xdmf";
/// Name of the wall XDMF file inside the output directory.
pub const WALLS_XDMF: &str = "walls.xdmf";
/// Value of the root attribute `format_version`; bump it on any layout change.
/// (2: the six energies and the three heat_received modes are 1-D datasets of their own,
/// so that every XDMF array is a plain data item.)
pub const FORMAT_VERSION: i64 = 3;

/// Rows per chunk when compression is on (any chunk dimension must stay ≤ 65,535).
const CHUNK_ROWS: usize = 16_384;

/// Metadata cache of the writing session (object headers, group links).
const METADATA_CACHE_BYTES: usize = 64 << 20;

/// A wall mesh's static geometry, written once at creation.
#[derive(Debug, Clone, Copy)]
pub struct WallGeometry<'a> {
    /// The mesh's `id` from the case (`[[mesh]]`), the name of its group under `/walls`.
    pub id: &'a str,
    /// Vertex positions as created (m), before any motion.
    pub vertices: &'a [[f64; 3]],
    /// Triangles as three indices into `vertices`, counter-clockwise seen from the side the normal points to.
    pub triangles: &'a [[u32; 3]],
}

/// One frame of particle state. All slices have the same length N (N may be 0).
#[derive(Debug, Clone, Copy)]
pub struct ParticleFrame<'a> {
    /// Particle ids, unique over the run (a removed particle's id is not reused).
    pub ids: &'a [u64],
    /// Centre positions (m).
    pub position: &'a [[f64; 3]],
    /// Translational velocities (m/s).
    pub velocity: &'a [[f64; 3]],
    /// Angular velocities (rad/s).
    pub omega: &'a [[f64; 3]],
    /// Radii (m).
    pub radius: &'a [f64],
    /// Present when heat transfer is on (K).
    pub temperature: Option<&'a [f64]>,
    /// Present when `track_heating = yes` (J, the six columns).
    pub surface_heating: Option<&'a [[f64; 6]]>,
    /// Present with `history/attrition` (kg, the mass worn off each particle so far).
    pub removed_mass_attrition: Option<&'a [f64]>,
    /// Present with `history/powder` (–, each particle's compaction state α).
    pub compaction: Option<&'a [f64]>,
    /// Present with `hertz/fragmentation/bruchmueller` (the breakage state of each particle).
    pub breakage: Option<&'a [crate::laws::fragmentation::BreakState]>,
}

/// One frame of one wall mesh. Per-triangle slices have the mesh's triangle count.
#[derive(Debug, Clone, Copy)]
pub struct WallFrame<'a> {
    /// The mesh's name, as in [`WallGeometry::id`].
    pub id: &'a str,
    /// Current pose (moving meshes); the mesh's vertex count.
    pub vertices: &'a [[f64; 3]],
    /// K, per triangle.
    pub temperature: &'a [f64],
    /// J cumulative per triangle: normal damping, tangential damping, slip.
    pub heat_received: &'a [[f64; 3]],
    /// J cumulative conducted from particles into the triangle.
    pub conduction: &'a [f64],
    /// W/m², per triangle, averaged since the previous frame.
    pub heat_flux: &'a [f64],
    /// N, per triangle: the normal contact force of the particles on it in the frame's step.
    pub normal_load: &'a [f64],
}

/// Errors of the output stage; every message names the file concerned.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The result file exists and the case does not allow overwriting it.
    #[error("{}: result file already exists (use overwrite to replace it)", path.display())]
    AlreadyExists {
        /// The result file that is there.
        path: PathBuf,
    },
    /// The file could not be read or written
    /// (`cause` is in the message, not the error chain: printed once; also below)
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file concerned.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The HDF5 library refused to read or write the file (`cause` is in the message).
    #[error("{}: HDF5: {cause}", path.display())]
    Hdf5 {
        /// The file concerned.
        path: PathBuf,
        /// The HDF5 library's error.
        cause: hdf5_pure::Error,
    },
    /// The data handed to the writer, or found in the file, is not what the layout says.
    #[error("{}: {message}", path.display())]
    Invalid {
        /// The result file concerned.
        path: PathBuf,
        /// What does not match the layout.
        message: String,
    },
    /// The file holds no wall mesh of that name.
    #[error("{}: no wall mesh `{mesh}` (meshes in the file: {})", path.display(), known.join(", "))]
    UnknownMesh {
        /// The result file read.
        path: PathBuf,
        /// The mesh name asked for.
        mesh: String,
        /// The meshes the file holds.
        known: Vec<String>,
    },
}

impl OutputError {
    fn invalid(path: &Path, message: impl Into<String>) -> Self {
        OutputError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

fn h5err(path: &Path) -> impl Fn(hdf5_pure::Error) -> OutputError + '_ {
    move |cause| OutputError::Hdf5 {
        path: path.to_path_buf(),
        cause,
    }
}

fn ioerr(path: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |cause| OutputError::Io {
        path: path.to_path_buf(),
        cause,
    }
}

/// Frame group name: the frame number, zero-padded to six digits.
pub(crate) fn frame_name(index: usize) -> String {
    format!("{index:06}")
}

fn vstr(s: &str) -> AttrValue {
    AttrValue::VarLenString(s.to_string())
}

// ---------------------------------------------------------------------------------
// staging helpers

enum Payload<'a> {
    F64(&'a [f64]),
    U64(&'a [u64]),
    OwnedU64(Vec<u64>),
    OwnedF64(Vec<f64>),
}

impl Payload<'_> {
    fn set(&self, b: &mut DatasetBuilder) {
        match self {
            Payload::F64(d) => b.with_f64_data(d),
            Payload::U64(d) => b.with_u64_data(d),
            Payload::OwnedU64(d) => b.with_u64_data(d),
            Payload::OwnedF64(d) => b.with_f64_data(d),
        };
    }
}

/// One dataset to stage: name, data, shape (rows first) and units.
struct Item<'a> {
    name: &'static str,
    data: Payload<'a>,
    shape: Vec<u64>,
    units: &'static str,
}

fn item<'a>(
    name: &'static str,
    data: Payload<'a>,
    shape: &[usize],
    units: &'static str,
) -> Item<'a> {
    Item {
        name,
        data,
        shape: shape.iter().map(|&d| d as u64).collect(),
        units,
    }
}

fn build_dataset(b: &mut DatasetBuilder, it: &Item, compression: Option<u32>) {
    it.data.set(b);
    b.with_shape(&it.shape);
    let rows = it.shape[0] as usize;
    if let (Some(level), true) = (compression, rows > 0) {
        let mut chunk = it.shape.clone();
        chunk[0] = rows.min(CHUNK_ROWS) as u64;
        b.with_chunks(&chunk).with_shuffle().with_deflate(level);
    }
    b.set_attr("units", vstr(it.units));
}

fn stage_items(g: &mut StagedGroup<'_>, items: &[Item], compression: Option<u32>) {
    for it in items {
        g.create_dataset(it.name, |b| build_dataset(b, it, compression));
    }
}

/// The datasets of a particle frame: the kinematics and radius always, each effect's
/// fields when the frame has them (see `docs/output.md`).
fn particle_items<'a>(particles: &ParticleFrame<'a>) -> Vec<Item<'a>> {
    let n = particles.ids.len();
    let mut items = vec![
        item("id", Payload::U64(particles.ids), &[n], "1"),
        item(
            "position",
            Payload::F64(particles.position.as_flattened()),
            &[n, 3],
            "m",
        ),
        item(
            "velocity",
            Payload::F64(particles.velocity.as_flattened()),
            &[n, 3],
            "m/s",
        ),
        item(
            "omega",
            Payload::F64(particles.omega.as_flattened()),
            &[n, 3],
            "rad/s",
        ),
        item("radius", Payload::F64(particles.radius), &[n], "m"),
        item(
            "index",
            Payload::OwnedU64((0..n as u64).collect()),
            &[n],
            "1",
        ),
    ];
    if let Some(t) = particles.temperature {
        items.push(item("temperature", Payload::F64(t), &[n], "K"));
    }
    if let Some(h) = particles.surface_heating {
        for (col, name) in SURFACE_HEATING_NAMES.iter().enumerate() {
            items.push(item(name, Payload::OwnedF64(column(h, col)), &[n], "J"));
        }
    }
    if let Some(w) = particles.removed_mass_attrition {
        items.push(item(REMOVED_MASS_ATTRITION, Payload::F64(w), &[n], "kg"));
    }
    if let Some(a) = particles.compaction {
        items.push(item(COMPACTION, Payload::F64(a), &[n], "1"));
    }
    if let Some(b) = particles.breakage {
        let units = ["J/kg", "1", "%", "1"];
        for (c, (name, unit)) in BREAKAGE_NAMES.iter().zip(units).enumerate() {
            let col = b.iter().map(|s| s.columns()[c]).collect();
            items.push(item(name, Payload::OwnedF64(col), &[n], unit));
        }
    }
    items
}

/// The datasets of one wall's frame: the vertices and the per-triangle fields.
fn wall_items<'a>(w: &WallFrame<'a>) -> Vec<Item<'a>> {
    let (nv, nt) = (w.vertices.len(), w.temperature.len());
    let mut items = vec![
        item(
            "vertices",
            Payload::F64(w.vertices.as_flattened()),
            &[nv, 3],
            "m",
        ),
        item("temperature", Payload::F64(w.temperature), &[nt], "K"),
        item("conduction", Payload::F64(w.conduction), &[nt], "J"),
        item("heat_flux", Payload::F64(w.heat_flux), &[nt], "W/m^2"),
        item("normal_load", Payload::F64(w.normal_load), &[nt], "N"),
    ];
    for (col, name) in HEAT_RECEIVED_NAMES.iter().enumerate() {
        items.push(item(
            name,
            Payload::OwnedF64(column(w.heat_received, col)),
            &[nt],
            "J",
        ));
    }
    items
}

// ---------------------------------------------------------------------------------
// writer

/// Writes `result.h5` and the two XDMF files of one run. See `docs/output.md`.
pub struct ResultWriter {
    dir: PathBuf,
    h5_path: PathBuf,
    file: Option<File>,
    next_frame: usize,
    meshes: Vec<MeshMeta>,
    frames: Vec<FrameRecord>,
    status_names: BTreeSet<String>,
    compression: Option<u32>,
    xdmf: XdmfCache,
}

impl std::fmt::Debug for ResultWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ResultWriter")
            .field("h5_path", &self.h5_path)
            .field("next_frame", &self.next_frame)
            .finish_non_exhaustive()
    }
}

/// Refuses a wall whose id is empty, contains `/` or repeats another's, or one with a
/// triangle vertex index out of range (the error names the result file `h5_path`).
fn check_walls(h5_path: &Path, walls: &[WallGeometry]) -> Result<(), OutputError> {
    let mut seen = BTreeSet::new();
    for w in walls {
        if w.id.is_empty() || w.id.contains('/') || !seen.insert(w.id) {
            return Err(OutputError::invalid(
                h5_path,
                format!(
                    "wall mesh id `{}` is empty, contains `/` or is repeated",
                    w.id
                ),
            ));
        }
        if let Some(t) = w
            .triangles
            .iter()
            .flatten()
            .find(|&&v| v as usize >= w.vertices.len())
        {
            return Err(OutputError::invalid(
                h5_path,
                format!("wall mesh `{}`: triangle vertex {t} out of range", w.id),
            ));
        }
    }
    Ok(())
}

/// A new result file's skeleton: the version, case text and format attributes, the empty
/// `particles/frames`, each wall's `geometry` (vertices and triangles) and empty `frames`
/// under `walls/<id>`, and the empty `status`.
fn skeleton(case_text: &str, walls: &[WallGeometry]) -> FileBuilder {
    let mut b = FileBuilder::new();
    b.set_attr("thermogran_version", vstr(env!("CARGO_PKG_VERSION")));
    b.set_attr("case", vstr(case_text));
    b.set_attr("format_version", AttrValue::I64(FORMAT_VERSION));
    let mut particles = b.create_group("particles");
    let frames = particles.create_group("frames").finish();
    particles.add_group(frames);
    b.add_group(particles.finish());
    let mut wg = b.create_group("walls");
    for w in walls {
        let mut mesh = wg.create_group(w.id);
        let mut geo = mesh.create_group("geometry");
        geo.create_dataset("vertices")
            .with_f64_data(w.vertices.as_flattened())
            .with_shape(&[w.vertices.len() as u64, 3])
            .set_attr("units", vstr("m"));
        geo.create_dataset("triangles")
            .with_u32_data(w.triangles.as_flattened())
            .with_shape(&[w.triangles.len() as u64, 3])
            .set_attr("units", vstr("1"));
        mesh.add_group(geo.finish());
        let frames = mesh.create_group("frames").finish();
        mesh.add_group(frames);
        wg.add_group(mesh.finish());
    }
    b.add_group(wg.finish());
    let status = b.create_group("status").finish();
    b.add_group(status);
    b
}

fn open_session(path: &Path) -> Result<File, OutputError> {
    // The metadata cache matters: every commit that rebuilds a group walks the
    // file's whole link graph (hdf5-pure's hard-link count), so without a cache each
    // frame re-reads every object header written so far.
    let props = FileAccessProperties::new()
        .with_sync_policy(SyncPolicy::OnClose)
        .with_metadata_cache(MetadataCacheConfig::new(METADATA_CACHE_BYTES));
    File::open_rw_with_options(path, props).map_err(h5err(path))
}

impl ResultWriter {
    /// Creates DIR/result.h5, DIR/particles.xdmf, DIR/walls.xdmf. Refuses (error) if
    /// result.h5 exists unless `overwrite`.
    pub fn create(
        dir: &Path,
        case_text: &str,
        walls: &[WallGeometry],
        overwrite: bool,
    ) -> Result<Self, OutputError> {
        let h5_path = dir.join(RESULT_FILE);
        if h5_path.exists() && !overwrite {
            return Err(OutputError::AlreadyExists { path: h5_path });
        }
        std::fs::create_dir_all(dir).map_err(ioerr(dir))?;
        check_walls(&h5_path, walls)?;
        let b = skeleton(case_text, walls);
        // Written beside, then renamed: a kill here never leaves a half result.h5.
        let tmp = dir.join(format!("{RESULT_FILE}.tmp"));
        b.write(&tmp).map_err(h5err(&tmp))?;
        std::fs::rename(&tmp, &h5_path).map_err(ioerr(&h5_path))?;
        let file = open_session(&h5_path)?;

        let meshes: Vec<MeshMeta> = walls
            .iter()
            .map(|w| MeshMeta {
                id: w.id.to_string(),
                vertices: w.vertices.len(),
                triangles: w.triangles.len(),
            })
            .collect();
        let xdmf = XdmfCache::new(RESULT_FILE, &meshes, &[]);
        let w = ResultWriter {
            dir: dir.to_path_buf(),
            h5_path,
            file: Some(file),
            next_frame: 0,
            meshes,
            frames: Vec::new(),
            status_names: BTreeSet::new(),
            compression: None,
            xdmf,
        };
        w.write_xdmf()?;
        Ok(w)
    }

    /// Re-open an existing result to append frames after a restart (frames numbered
    /// from `next_frame`). Frames numbered `next_frame` or later (written after the
    /// checkpoint the run restarts from) are deleted; frames before it must all exist.
    pub fn append(dir: &Path, next_frame: usize) -> Result<Self, OutputError> {
        let h5_path = dir.join(RESULT_FILE);
        if !h5_path.exists() {
            return Err(OutputError::Io {
                path: h5_path,
                cause: std::io::Error::new(std::io::ErrorKind::NotFound, "no result to append to"),
            });
        }
        let scan = scan_file(&h5_path)?;
        let have: Vec<usize> = scan.frames.iter().map(|f| f.index).collect();
        if have
            .iter()
            .take(next_frame)
            .copied()
            .ne(0..next_frame.min(have.len()))
            || have.len() < next_frame
        {
            return Err(OutputError::invalid(
                &h5_path,
                format!(
                    "cannot continue at frame {next_frame}: the file holds frames {} (need 0..{next_frame} complete)",
                    describe_frames(&have)
                ),
            ));
        }
        let file = open_session(&h5_path)?;
        let stale: Vec<&FrameRecord> = scan
            .frames
            .iter()
            .filter(|f| f.index >= next_frame)
            .collect();
        if !stale.is_empty() {
            let root = file.root();
            for f in &stale {
                let name = frame_name(f.index);
                root.delete(&format!("particles/frames/{name}"))
                    .map_err(h5err(&h5_path))?;
                for w in &f.walls {
                    root.delete(&format!("walls/{}/frames/{name}", w.id))
                        .map_err(h5err(&h5_path))?;
                }
            }
            file.commit().map_err(h5err(&h5_path))?;
        }
        let frames: Vec<FrameRecord> = scan
            .frames
            .into_iter()
            .filter(|f| f.index < next_frame)
            .collect();
        let xdmf = XdmfCache::new(RESULT_FILE, &scan.meshes, &frames);
        let w = ResultWriter {
            xdmf,
            dir: dir.to_path_buf(),
            h5_path,
            file: Some(file),
            next_frame,
            meshes: scan.meshes,
            frames,
            status_names: scan.status_names,
            compression: None,
        };
        w.write_xdmf()?;
        Ok(w)
    }

    /// Turns on shuffle + deflate (level 1–9) for the per-frame datasets written from
    /// now on (chunks of at most 16,384 rows). Off by default: deflate of float state
    /// saves little and costs CPU time on every frame.
    pub fn set_compression(&mut self, level: Option<u32>) {
        self.compression = level.map(|l| l.clamp(1, 9));
    }

    /// Path of `result.h5`.
    pub fn path(&self) -> &Path {
        &self.h5_path
    }

    /// Number the next frame will get (= frames written so far in a fresh run).
    pub fn next_frame(&self) -> usize {
        self.next_frame
    }

    fn file(&self) -> &File {
        self.file.as_ref().expect("ResultWriter used after finish")
    }

    /// Writes one frame (one transaction in result.h5), then rewrites both XDMF files.
    pub fn write_frame(
        &mut self,
        time: f64,
        step: u64,
        particles: &ParticleFrame,
        walls: &[WallFrame],
    ) -> Result<(), OutputError> {
        let path = self.h5_path.clone();
        self.check_frame(time, particles, walls)?;
        let n = particles.ids.len();
        let name = frame_name(self.next_frame);
        let c = self.compression;
        let items = particle_items(particles);

        let file = self.file();
        let root = file.root();
        root.create_group_with(&format!("particles/frames/{name}"), |g| {
            g.set_attr("time", AttrValue::F64(time));
            g.set_attr("step", AttrValue::U64(step));
            g.set_attr("count", AttrValue::U64(n as u64));
            stage_items(g, &items, c);
        })
        .map_err(h5err(&path))?;

        let mut wall_records = Vec::with_capacity(walls.len());
        for w in walls {
            let items = wall_items(w);
            root.create_group_with(&format!("walls/{}/frames/{name}", w.id), |g| {
                g.set_attr("time", AttrValue::F64(time));
                g.set_attr("step", AttrValue::U64(step));
                stage_items(g, &items, c);
            })
            .map_err(h5err(&path))?;
            wall_records.push(WallRecord {
                id: w.id.to_string(),
            });
        }
        file.commit().map_err(h5err(&path))?;

        let record = FrameRecord {
            index: self.next_frame,
            time,
            particles: n,
            temperature: particles.temperature.is_some(),
            surface_heating: particles.surface_heating.is_some(),
            attrition: particles.removed_mass_attrition.is_some(),
            compaction: particles.compaction.is_some(),
            breakage: particles.breakage.is_some(),
            walls: wall_records,
        };
        self.xdmf.push(RESULT_FILE, &self.meshes, &record);
        self.frames.push(record);
        self.next_frame += 1;
        self.write_xdmf()
    }

    fn check_frame(
        &self,
        time: f64,
        p: &ParticleFrame,
        walls: &[WallFrame],
    ) -> Result<(), OutputError> {
        let path = &self.h5_path;
        let bad = |m: String| Err(OutputError::invalid(path, m));
        if !time.is_finite() {
            return bad(format!(
                "frame {}: time {time} is not finite",
                self.next_frame
            ));
        }
        if let Some(last) = self.frames.last() {
            if time < last.time {
                return bad(format!(
                    "frame {}: time {time} s is before the previous frame's {} s",
                    self.next_frame, last.time
                ));
            }
        }
        let n = p.ids.len();
        let lens = [
            ("position", p.position.len()),
            ("velocity", p.velocity.len()),
            ("omega", p.omega.len()),
            ("radius", p.radius.len()),
            ("temperature", p.temperature.map_or(n, |t| t.len())),
            ("surface_heating", p.surface_heating.map_or(n, |t| t.len())),
            (
                REMOVED_MASS_ATTRITION,
                p.removed_mass_attrition.map_or(n, |t| t.len()),
            ),
            (COMPACTION, p.compaction.map_or(n, |t| t.len())),
            (BREAKAGE_NAMES[0], p.breakage.map_or(n, |t| t.len())),
        ];
        for (what, len) in lens {
            if len != n {
                return bad(format!(
                    "frame {}: particle `{what}` has {len} entries, ids has {n}",
                    self.next_frame
                ));
            }
        }
        let mut seen = BTreeSet::new();
        for w in walls {
            let Some(m) = self.meshes.iter().find(|m| m.id == w.id) else {
                return bad(format!(
                    "frame {}: unknown wall mesh `{}`",
                    self.next_frame, w.id
                ));
            };
            if !seen.insert(w.id) {
                return bad(format!(
                    "frame {}: wall mesh `{}` given twice",
                    self.next_frame, w.id
                ));
            }
            let lens = [
                ("vertices", w.vertices.len(), m.vertices),
                ("temperature", w.temperature.len(), m.triangles),
                ("heat_received", w.heat_received.len(), m.triangles),
                ("conduction", w.conduction.len(), m.triangles),
                ("heat_flux", w.heat_flux.len(), m.triangles),
                ("normal_load", w.normal_load.len(), m.triangles),
            ];
            for (what, len, want) in lens {
                if len != want {
                    return bad(format!(
                        "frame {}: wall `{}` `{what}` has {len} entries, the mesh has {want}",
                        self.next_frame, w.id
                    ));
                }
            }
        }
        Ok(())
    }

    fn write_xdmf(&self) -> Result<(), OutputError> {
        self.xdmf
            .write(&self.dir, &self.meshes, PARTICLES_XDMF, WALLS_XDMF)
    }

    /// Status time series: one 1-D dataset per quantity under `/status/<name>`, with a
    /// `units` attribute. `rows[i][j]` is quantity `names[j]` at status time `i`.
    /// Rewrites the datasets if they exist, then syncs the file to disk.
    pub fn write_status(
        &mut self,
        names: &[String],
        units: &[&str],
        rows: &[Vec<f64>],
    ) -> Result<(), OutputError> {
        let path = self.h5_path.clone();
        if names.len() != units.len() {
            return Err(OutputError::invalid(
                &path,
                format!("status: {} names but {} units", names.len(), units.len()),
            ));
        }
        if let Some((i, r)) = rows
            .iter()
            .enumerate()
            .find(|(_, r)| r.len() != names.len())
        {
            return Err(OutputError::invalid(
                &path,
                format!(
                    "status row {i} has {} values for {} quantities",
                    r.len(),
                    names.len()
                ),
            ));
        }
        if let Some(bad) = names.iter().find(|n| n.is_empty() || n.contains('/')) {
            return Err(OutputError::invalid(
                &path,
                format!("status name `{bad}` is empty or contains `/`"),
            ));
        }
        let mut seen = BTreeSet::new();
        if let Some(dup) = names.iter().find(|n| !seen.insert(n.as_str())) {
            return Err(OutputError::invalid(
                &path,
                format!("status name `{dup}` given twice"),
            ));
        }
        let file = self.file();
        let root = file.root();
        for (j, (name, unit)) in names.iter().zip(units).enumerate() {
            let column: Vec<f64> = rows.iter().map(|r| r[j]).collect();
            let p = format!("status/{name}");
            if self.status_names.contains(name) {
                root.delete(&p).map_err(h5err(&path))?;
            }
            root.create_dataset(&p, |b| {
                b.with_f64_data(&column).set_attr("units", vstr(unit));
            })
            .map_err(h5err(&path))?;
        }
        file.commit().map_err(h5err(&path))?;
        self.status_names.extend(names.iter().cloned());
        self.sync()
    }

    /// Forces everything committed so far to stable storage (checkpoints).
    pub fn sync(&mut self) -> Result<(), OutputError> {
        self.file().sync().map_err(h5err(&self.h5_path))
    }

    /// Closes the file (one final fsync). The XDMF files are already current.
    pub fn finish(mut self) -> Result<(), OutputError> {
        let file = self.file.take().expect("finish called twice");
        file.close().map_err(h5err(&self.h5_path))
    }
}

fn describe_frames(have: &[usize]) -> String {
    match (have.first(), have.last()) {
        (None, _) | (_, None) => "none".to_string(),
        (Some(a), Some(b)) => format!("{a}..={b} ({} groups)", have.len()),
    }
}

// ---------------------------------------------------------------------------------
// readers

fn open_read(path: &Path) -> Result<File, OutputError> {
    if !path.exists() {
        return Err(OutputError::Io {
            path: path.to_path_buf(),
            cause: std::io::Error::new(std::io::ErrorKind::NotFound, "no such result file"),
        });
    }
    File::open_streaming(path).map_err(h5err(path))
}

/// Frame groups under `group` (sorted by frame number), ignoring other names.
fn frame_groups(
    file: &File,
    group: &str,
    path: &Path,
) -> Result<Vec<(usize, String)>, OutputError> {
    let g = file.group(group).map_err(h5err(path))?;
    let mut v: Vec<(usize, String)> = g
        .groups()
        .map_err(h5err(path))?
        .into_iter()
        .filter_map(|n| n.parse::<usize>().ok().map(|i| (i, n)))
        .collect();
    v.sort();
    Ok(v)
}

fn attr_f64(file: &File, group: &str, name: &str, path: &Path) -> Result<f64, OutputError> {
    let attrs = file
        .group(group)
        .and_then(|g| g.attrs())
        .map_err(h5err(path))?;
    match attrs.get(name) {
        Some(AttrValue::F64(v)) => Ok(*v),
        Some(AttrValue::F32(v)) => Ok(f64::from(*v)),
        other => Err(OutputError::invalid(
            path,
            format!("{group}: attribute `{name}` missing or not a float ({other:?})"),
        )),
    }
}

fn read_f64(file: &File, ds: &str, path: &Path) -> Result<(Vec<u64>, Vec<f64>), OutputError> {
    let d = file.dataset(ds).map_err(h5err(path))?;
    let shape = d.shape().map_err(h5err(path))?;
    let data = if shape.iter().product::<u64>() == 0 {
        Vec::new()
    } else {
        d.read_f64().map_err(h5err(path))?
    };
    Ok((shape, data))
}

fn to_rows3(
    path: &Path,
    ds: &str,
    shape: &[u64],
    data: &[f64],
) -> Result<Vec<[f64; 3]>, OutputError> {
    if shape.len() != 2 || shape[1] != 3 || data.len() != shape[0] as usize * 3 {
        return Err(OutputError::invalid(
            path,
            format!("{ds}: shape {shape:?}, expected [N, 3]"),
        ));
    }
    Ok(data.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
}

struct Scan {
    meshes: Vec<MeshMeta>,
    frames: Vec<FrameRecord>,
    status_names: BTreeSet<String>,
}

/// Reads back what the XDMF files need from an existing result (for `append`).
fn scan_file(path: &Path) -> Result<Scan, OutputError> {
    let file = open_read(path)?;
    let e = h5err(path);
    let mut meshes = Vec::new();
    for id in file.group("walls").and_then(|g| g.groups()).map_err(&e)? {
        let v = file
            .dataset(&format!("walls/{id}/geometry/vertices"))
            .and_then(|d| d.shape());
        let t = file
            .dataset(&format!("walls/{id}/geometry/triangles"))
            .and_then(|d| d.shape());
        meshes.push(MeshMeta {
            vertices: v.map_err(&e)?[0] as usize,
            triangles: t.map_err(&e)?[0] as usize,
            id,
        });
    }
    let mut frames = Vec::new();
    for (index, name) in frame_groups(&file, "particles/frames", path)? {
        let g = format!("particles/frames/{name}");
        let time = attr_f64(&file, &g, "time", path)?;
        let group = file.group(&g).map_err(&e)?;
        let sets = group.datasets().map_err(&e)?;
        let particles = file
            .dataset(&format!("{g}/id"))
            .and_then(|d| d.shape())
            .map_err(&e)?[0] as usize;
        let mut walls = Vec::new();
        for m in &meshes {
            if file.group(&format!("walls/{}/frames/{name}", m.id)).is_ok() {
                walls.push(WallRecord { id: m.id.clone() });
            }
        }
        frames.push(FrameRecord {
            index,
            time,
            particles,
            temperature: sets.iter().any(|s| s == "temperature"),
            surface_heating: sets.iter().any(|s| s == SURFACE_HEATING_NAMES[0]),
            attrition: sets.iter().any(|s| s == REMOVED_MASS_ATTRITION),
            compaction: sets.iter().any(|s| s == COMPACTION),
            breakage: sets.iter().any(|s| s == BREAKAGE_NAMES[0]),
            walls,
        });
    }
    let status_names = file
        .group("status")
        .and_then(|g| g.datasets())
        .map_err(&e)?
        .into_iter()
        .collect();
    Ok(Scan {
        meshes,
        frames,
        status_names,
    })
}

/// One status quantity's time series, as written by [`ResultWriter::write_status`].
#[derive(Debug, Clone, PartialEq)]
pub struct StatusSeries {
    /// The status quantity's name, as in the `status.csv` header (docs/output.md).
    pub name: String,
    /// Its unit (`units` attribute), e.g. `K` or `J`; `1` for counts.
    pub units: String,
    /// One value per status row, in time order.
    pub values: Vec<f64>,
}

/// The status time series of a result file (`/status/<name>`), in name order.
pub fn read_status(path: &Path) -> Result<Vec<StatusSeries>, OutputError> {
    let file = open_read(path)?;
    let e = h5err(path);
    let mut out = Vec::new();
    for name in file
        .group("status")
        .and_then(|g| g.datasets())
        .map_err(&e)?
    {
        let p = format!("status/{name}");
        let (_, values) = read_f64(&file, &p, path)?;
        let units = match file
            .dataset(&p)
            .and_then(|d| d.attrs())
            .map_err(&e)?
            .get("units")
        {
            Some(AttrValue::VarLenString(u)) | Some(AttrValue::String(u)) => u.clone(),
            _ => String::new(),
        };
        out.push(StatusSeries {
            name,
            units,
            values,
        });
    }
    Ok(out)
}

/// Reader for post-processing (the map command): the per-frame wall data of one mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct WallSeries {
    /// Vertices of the mesh as created (`geometry/vertices`).
    pub vertices0: Vec<[f64; 3]>,
    /// Triangles as three vertex indices (`geometry/triangles`).
    pub triangles: Vec<[u32; 3]>,
    /// Time of each of this mesh's frames, in order.
    pub times: Vec<f64>,
    /// Number of frames holding this mesh (`times.len()`).
    pub frames: usize,
    /// The file's frame number (NNNNNN) of each of them; equal to 0..frames unless
    /// the mesh was absent from some frames.
    pub frame_numbers: Vec<usize>,
}

/// Names of the wall meshes in a result file.
pub fn list_meshes(path: &Path) -> Result<Vec<String>, OutputError> {
    let file = open_read(path)?;
    let mut v = file
        .group("walls")
        .and_then(|g| g.groups())
        .map_err(h5err(path))?;
    v.sort();
    Ok(v)
}

fn check_mesh(file: &File, path: &Path, mesh: &str) -> Result<(), OutputError> {
    let known = file
        .group("walls")
        .and_then(|g| g.groups())
        .map_err(h5err(path))?;
    if known.iter().any(|k| k == mesh) {
        Ok(())
    } else {
        Err(OutputError::UnknownMesh {
            path: path.to_path_buf(),
            mesh: mesh.to_string(),
            known,
        })
    }
}

/// Geometry and frame times of one mesh.
pub fn read_wall_info(path: &Path, mesh: &str) -> Result<WallSeries, OutputError> {
    let file = open_read(path)?;
    check_mesh(&file, path, mesh)?;
    let vds = format!("walls/{mesh}/geometry/vertices");
    let (vshape, vdata) = read_f64(&file, &vds, path)?;
    let vertices0 = to_rows3(path, &vds, &vshape, &vdata)?;
    let tds = format!("walls/{mesh}/geometry/triangles");
    let d = file.dataset(&tds).map_err(h5err(path))?;
    let tshape = d.shape().map_err(h5err(path))?;
    let tdata = if tshape.iter().product::<u64>() == 0 {
        Vec::new()
    } else {
        d.read_u32().map_err(h5err(path))?
    };
    if tshape.len() != 2 || tshape[1] != 3 || tdata.len() != tshape[0] as usize * 3 {
        return Err(OutputError::invalid(
            path,
            format!("{tds}: shape {tshape:?}, expected [T, 3]"),
        ));
    }
    let triangles = tdata.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
    let mut times = Vec::new();
    let mut frame_numbers = Vec::new();
    for (index, name) in frame_groups(&file, &format!("walls/{mesh}/frames"), path)? {
        times.push(attr_f64(
            &file,
            &format!("walls/{mesh}/frames/{name}"),
            "time",
            path,
        )?);
        frame_numbers.push(index);
    }
    Ok(WallSeries {
        vertices0,
        triangles,
        frames: times.len(),
        times,
        frame_numbers,
    })
}

/// One frame of one mesh. `quantity`: "temperature" | "heat_flux" | "heat_received_total"
/// (the sum of the three heat_received columns) | "conduction" | "normal_load" |
/// "pressure" (the normal load over the triangle's area, Pa). `frame`: the position in
/// this mesh's frame list (0-based, see [`WallSeries::frame_numbers`]), or `None` for
/// the last. Returns (time, vertices of that frame, per-triangle values).
#[allow(
    clippy::type_complexity,
    reason = "a plain tuple of the frame's time, vertices and values is what the map command destructures; a named type would add nothing"
)]
pub fn read_wall_frame(
    path: &Path,
    mesh: &str,
    quantity: &str,
    frame: Option<usize>,
) -> Result<(f64, Vec<[f64; 3]>, Vec<f64>), OutputError> {
    const QUANTITIES: &str =
        "temperature, heat_flux, heat_received_total, conduction, normal_load, pressure";
    if ![
        "temperature",
        "heat_flux",
        "heat_received_total",
        "conduction",
        "normal_load",
        "pressure",
    ]
    .contains(&quantity)
    {
        return Err(OutputError::invalid(
            path,
            format!("unknown wall quantity `{quantity}` (known: {QUANTITIES})"),
        ));
    }
    let file = open_read(path)?;
    check_mesh(&file, path, mesh)?;
    let g = wall_frame_group(&file, path, mesh, frame)?;
    let time = attr_f64(&file, &g, "time", path)?;
    let vds = format!("{g}/vertices");
    let (vshape, vdata) = read_f64(&file, &vds, path)?;
    let vertices = to_rows3(path, &vds, &vshape, &vdata)?;
    let values = match quantity {
        "heat_received_total" => heat_received_total(&file, path, &g)?,
        "pressure" => {
            let ds = format!("{g}/normal_load");
            let (_, load) = read_f64(&file, &ds, path)?;
            let triangles = read_wall_info(path, mesh)?.triangles;
            if load.len() != triangles.len() {
                return Err(OutputError::invalid(
                    path,
                    format!(
                        "{ds}: {} values, the mesh has {} triangles",
                        load.len(),
                        triangles.len()
                    ),
                ));
            }
            pressures(&load, &vertices, &triangles)
        }
        _ => read_f64(&file, &format!("{g}/{quantity}"), path)?.1,
    };
    Ok((time, vertices, values))
}

/// The group `walls/<mesh>/frames/<name>` of the mesh's frame at position `frame` of its
/// frame list (`None`: the last); a position past the list is refused with the number of
/// frames the file holds.
fn wall_frame_group(
    file: &File,
    path: &Path,
    mesh: &str,
    frame: Option<usize>,
) -> Result<String, OutputError> {
    let frames = frame_groups(file, &format!("walls/{mesh}/frames"), path)?;
    let (_, name) = match frame {
        None => frames.last(),
        Some(i) => frames.get(i),
    }
    .ok_or_else(|| {
        OutputError::invalid(
            path,
            format!(
                "mesh `{mesh}`: frame {} requested, the file holds {} frame(s) of it",
                frame.map_or("last".to_string(), |i| i.to_string()),
                frames.len()
            ),
        )
    })?;
    Ok(format!("walls/{mesh}/frames/{name}"))
}

/// The sum over the heating modes of a wall frame's (group `g`) per-triangle
/// `heat_received_*` columns, in the order of [`HEAT_RECEIVED_NAMES`]; columns of unequal
/// length are refused.
fn heat_received_total(file: &File, path: &Path, g: &str) -> Result<Vec<f64>, OutputError> {
    let mut total = Vec::new();
    for name in HEAT_RECEIVED_NAMES {
        let ds = format!("{g}/{name}");
        let (_, data) = read_f64(file, &ds, path)?;
        if total.is_empty() {
            total = data;
        } else if data.len() != total.len() {
            return Err(OutputError::invalid(
                path,
                format!(
                    "{ds}: {} values, {} in the other modes",
                    data.len(),
                    total.len()
                ),
            ));
        } else {
            total.iter_mut().zip(&data).for_each(|(t, d)| *t += d);
        }
    }
    Ok(total)
}

/// Each triangle's pressure `p = F_n / A`, its normal load over its area
/// `A = ½ |(b − a) × (c − a)|` at the frame's `vertices`; 0 for a degenerate triangle
/// or one naming a missing vertex.
fn pressures(load: &[f64], vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Vec<f64> {
    let mut p = Vec::with_capacity(load.len());
    for (f, t) in load.iter().zip(triangles) {
        let corner = |k: usize| {
            let v = vertices
                .get(t[k] as usize)
                .copied()
                .unwrap_or([f64::NAN; 3]);
            crate::laws::V3::from(v)
        };
        let (a, b, c) = (corner(0), corner(1), corner(2));
        let area = 0.5 * (b - a).cross(&(c - a)).norm();
        p.push(if area > 0.0 { f / area } else { 0.0 });
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::{has_word, OUTPUT_DOC};

    /// Every dataset a frame can hold (all effects on) is described in the `result.h5`
    /// layout of `docs/output.md`.
    #[test]
    fn every_frame_dataset_is_in_docs_output_md() {
        let start = OUTPUT_DOC
            .find("## `result.h5` layout")
            .expect("the layout section");
        let layout = &OUTPUT_DOC[start..];
        let layout = &layout[..layout[3..].find("\n## ").map_or(layout.len(), |e| e + 3)];
        let (one, three) = ([0.0], [[0.0; 3]]);
        let (ids, six) = ([7u64], [[0.0; 6]]);
        let breakage = [crate::laws::fragmentation::BreakState::default()];
        let particles = ParticleFrame {
            ids: &ids,
            position: &three,
            velocity: &three,
            omega: &three,
            radius: &one,
            temperature: Some(&one),
            surface_heating: Some(&six),
            removed_mass_attrition: Some(&one),
            compaction: Some(&one),
            breakage: Some(&breakage),
        };
        let wall = WallFrame {
            id: "w",
            vertices: &three,
            temperature: &one,
            heat_received: &three,
            conduction: &one,
            heat_flux: &one,
            normal_load: &one,
        };
        let mut names: Vec<&str> = particle_items(&particles).iter().map(|i| i.name).collect();
        names.extend(wall_items(&wall).iter().map(|i| i.name));
        names.extend(["triangles", "vertices"]);
        assert!(names.len() > 20, "{names:?}");
        let missing: Vec<&&str> = names.iter().filter(|n| !has_word(layout, n)).collect();
        assert!(
            missing.is_empty(),
            "datasets not in docs/output.md: {missing:?}"
        );
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("thermogran-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn output_error_is_send_sync() {
        fn check<T: Send + Sync + 'static + std::error::Error>() {}
        check::<OutputError>();
    }

    #[test]
    fn output_many_frames_status_and_append() {
        let dir = scratch("output-lib");
        let verts = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let tris = [[0u32, 1, 2]];
        let geo = [WallGeometry {
            id: "plate",
            vertices: &verts,
            triangles: &tris,
        }];
        let mut w = ResultWriter::create(&dir, "version = 1\n", &geo, false).unwrap();
        for f in 0..20usize {
            let n = if f == 5 { 0 } else { 3 + f % 4 };
            let ids: Vec<u64> = (1..=n as u64).collect();
            let p3 = vec![[f as f64, 1.0, 2.0]; n];
            let r = vec![0.001; n];
            let t = vec![300.0; n];
            let h = vec![[1.0; 6]; n];
            let pf = ParticleFrame {
                ids: &ids,
                position: &p3,
                velocity: &p3,
                omega: &p3,
                radius: &r,
                temperature: Some(&t),
                surface_heating: Some(&h),
                removed_mass_attrition: None,
                compaction: None,
                breakage: None,
            };
            let wf = WallFrame {
                id: "plate",
                vertices: &verts,
                temperature: &[300.0],
                heat_received: &[[1.0, 2.0, 3.0]],
                conduction: &[0.5],
                heat_flux: &[f as f64],
                normal_load: &[2.0 * f as f64],
            };
            w.write_frame(f as f64 * 0.1, f as u64 * 10, &pf, &[wf])
                .unwrap();
        }
        let names: Vec<String> = (0..12).map(|i| format!("q{i}")).collect();
        let units = vec!["J"; 12];
        w.write_status(&names, &units, &[vec![1.0; 12], vec![2.0; 12]])
            .unwrap();
        w.write_status(
            &names,
            &units,
            &[vec![1.0; 12], vec![2.0; 12], vec![3.0; 12]],
        )
        .unwrap();
        eprintln!("backing {:?}", w.file().edit_backing());
        w.finish().unwrap();
        let h5 = dir.join(RESULT_FILE);
        let info = read_wall_info(&h5, "plate").unwrap();
        assert_eq!(info.frames, 20);
        let (t, _, v) = read_wall_frame(&h5, "plate", "heat_flux", None).unwrap();
        assert!((t - 1.9).abs() < 1e-12);
        assert_eq!(v, vec![19.0]);
        let f = File::open(&h5).unwrap();
        assert_eq!(
            f.dataset("status/q3").unwrap().read_f64().unwrap(),
            vec![1.0, 2.0, 3.0]
        );
        assert_eq!(
            f.dataset("particles/frames/000005/position")
                .unwrap()
                .shape()
                .unwrap(),
            vec![0, 3]
        );
        drop(f);
        let w = ResultWriter::append(&dir, 15).unwrap();
        assert_eq!(w.next_frame(), 15);
        w.finish().unwrap();
        assert_eq!(read_wall_info(&h5, "plate").unwrap().frames, 15);
        eprintln!("size {}", std::fs::metadata(&h5).unwrap().len());
    }
}
