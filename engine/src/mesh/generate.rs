//! Reproducible generators for the project meshes.
//!
//! Every generator returns a welded [`RawMesh`] in metres. Shared vertices are computed
//! once (rings and lattices), so the meshes need no welding; winding is outward where
//! the surface has an outside (box walls, cube, hopper, drum), `+z` for the plate and
//! the gate. The same arguments always give bitwise the same mesh.
//!
//! [`write_project_meshes`] writes the meshes used by the example cases (see
//! `meshes/README.md` for their dimensions).

use super::import::{write_binary_stl, RawMesh};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Collects vertices (exactly equal coordinates are one vertex) and triangles.
#[derive(Default)]
struct Builder {
    map: HashMap<[u64; 3], u32>,
    mesh: RawMesh,
}

impl Builder {
    fn vertex(&mut self, p: [f64; 3]) -> u32 {
        let p = [p[0] + 0.0, p[1] + 0.0, p[2] + 0.0];
        let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
        let next = self.mesh.vertices.len() as u32;
        let id = *self.map.entry(key).or_insert(next);
        if id == next {
            self.mesh.vertices.push(p);
        }
        id
    }

    fn tri(&mut self, a: u32, b: u32, c: u32) {
        self.mesh.triangles.push([a, b, c]);
    }

    /// Quad `a b c d` (counter-clockwise seen from the normal side) as two triangles,
    /// split along `a c` or, with `flip`, along `b d`.
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32, flip: bool) {
        if flip {
            self.tri(a, b, d);
            self.tri(b, c, d);
        } else {
            self.tri(a, b, c);
            self.tri(a, c, d);
        }
    }

    /// An `n × n` grid of quads with corners `point(i, j)`, `i, j = 0..=n` (the vertices
    /// added row by row, `j` outer), each quad split along the checkerboard diagonal.
    fn grid(&mut self, n: usize, point: impl Fn(usize, usize) -> [f64; 3]) {
        let mut ids = vec![0u32; (n + 1) * (n + 1)];
        for j in 0..=n {
            for i in 0..=n {
                ids[j * (n + 1) + i] = self.vertex(point(i, j));
            }
        }
        let id = |i: usize, j: usize| ids[j * (n + 1) + i];
        for j in 0..n {
            for i in 0..n {
                self.quad(
                    id(i, j),
                    id(i + 1, j),
                    id(i + 1, j + 1),
                    id(i, j + 1),
                    (i + j) % 2 == 1,
                );
            }
        }
    }
}

/// `a + (b − a)·k/n`, exactly `a` at `k = 0` and exactly `b` at `k = n`.
fn lerp(a: f64, b: f64, k: usize, n: usize) -> f64 {
    if k == 0 {
        a
    } else if k >= n {
        b
    } else {
        a + (b - a) * (k as f64 / n as f64)
    }
}

/// `(cos, sin)` of `2π j / segments`, exact at the quarter turns when they fall on a
/// segment boundary.
fn ring_angles(segments: usize) -> Vec<(f64, f64)> {
    (0..segments)
        .map(|j| {
            let q = 4 * j;
            if q % segments == 0 {
                match q / segments {
                    0 => (1.0, 0.0),
                    1 => (0.0, 1.0),
                    2 => (-1.0, 0.0),
                    _ => (0.0, -1.0),
                }
            } else {
                let t = 2.0 * PI * j as f64 / segments as f64;
                (t.cos(), t.sin())
            }
        })
        .collect()
}

/// Square `[-size/2, size/2]²` at `z = 0`, `n × n` squares of two triangles each, the
/// diagonal alternating in a checkerboard; normal `+z`. `n = 0` is taken as 1.
/// Vertices: `(n+1)²`, triangles: `2n²`.
pub fn flat_plate(size: f64, n: usize) -> RawMesh {
    let n = n.max(1);
    let h = 0.5 * size;
    let mut b = Builder::default();
    b.grid(n, |i, j| [lerp(-h, h, i, n), lerp(-h, h, j, n), 0.0]);
    b.mesh
}

/// Faces of the box `[min, max]`, each subdivided `n × n` (checkerboard diagonals),
/// wound outward. `faces[2a]` is the face at `min[a]`, `faces[2a+1]` at `max[a]`.
fn box_faces(min: [f64; 3], max: [f64; 3], n: usize, faces: [bool; 6]) -> RawMesh {
    let n = n.max(1);
    let mut b = Builder::default();
    // The coordinate of lattice index k along axis a: the same arithmetic for every
    // face, so edges and corners are shared exactly.
    let coord = |a: usize, k: usize| lerp(min[a], max[a], k, n);
    for a in 0..3 {
        for side in 0..2 {
            if !faces[2 * a + side] {
                continue;
            }
            // (u, v) with e_u × e_v = +e_a on the max side; swapped on the min side.
            let (u, v) = if side == 1 {
                ((a + 1) % 3, (a + 2) % 3)
            } else {
                ((a + 2) % 3, (a + 1) % 3)
            };
            let fixed = if side == 1 { n } else { 0 };
            b.grid(n, |i, j| {
                let mut p = [0.0; 3];
                p[a] = coord(a, fixed);
                p[u] = coord(u, i);
                p[v] = coord(v, j);
                p
            });
        }
    }
    b.mesh
}

/// Box `[min, max]` without its top (`z = max[2]`): floor and four side walls, each
/// subdivided `n × n`, wound outward. Triangles: `10 n²`; open edges: `4n` (the rim).
pub fn box_open_top(min: [f64; 3], max: [f64; 3], n: usize) -> RawMesh {
    box_faces(min, max, n, [true, true, true, true, true, false])
}

/// Closed cube of half-width `half` about `center`: 8 vertices, 12 triangles, outward.
pub fn cube(center: [f64; 3], half: f64) -> RawMesh {
    let min = [center[0] - half, center[1] - half, center[2] - half];
    let max = [center[0] + half, center[1] + half, center[2] + half];
    box_faces(min, max, 1, [true; 6])
}

/// A conical hopper with a cylindrical upper section, axis `z`, open at the top and
/// at the outlet. The cone goes from the outlet circle (radius `outlet_radius` at
/// `z = 0`) up to the cylinder radius at `z = (R − r) / tan(half_angle)`; the
/// cylinder continues up to `top_z`.
#[derive(Debug, Clone, PartialEq)]
pub struct HopperParams {
    /// Outlet radius r (m) at z = 0.
    pub outlet_radius: f64,
    /// Cylinder radius R (m), > r.
    pub cylinder_radius: f64,
    /// Half-angle of the cone, from the axis (degrees), in (0, 90).
    pub cone_half_angle_deg: f64,
    /// z of the top rim (m); no cylinder if it is not above the cone.
    pub top_z: f64,
    /// Segments around the axis (at least 3).
    pub segments: usize,
    /// Rings of quads along the cone (at least 1).
    pub cone_rings: usize,
    /// Rings of quads along the cylinder (at least 1).
    pub cylinder_rings: usize,
}

impl Default for HopperParams {
    /// The project hopper: r = 0.01 m, R = 0.05 m, 30°, top at 0.2 m, 64 segments,
    /// 8 cone rings, 13 cylinder rings.
    fn default() -> Self {
        HopperParams {
            outlet_radius: 0.01,
            cylinder_radius: 0.05,
            cone_half_angle_deg: 30.0,
            top_z: 0.2,
            segments: 64,
            cone_rings: 8,
            cylinder_rings: 13,
        }
    }
}

impl HopperParams {
    /// z where the cone meets the cylinder: `(R − r) / tan(half_angle)`.
    pub fn cone_top_z(&self) -> f64 {
        (self.cylinder_radius - self.outlet_radius) / self.cone_half_angle_deg.to_radians().tan()
    }

    /// Radius of the hopper wall at height `z` (m), for `0 ≤ z ≤ top_z`.
    pub fn radius_at(&self, z: f64) -> f64 {
        let zc = self.cone_top_z();
        if z >= zc {
            self.cylinder_radius
        } else {
            self.outlet_radius + (self.cylinder_radius - self.outlet_radius) * (z / zc)
        }
    }
}

/// The hopper of [`HopperParams`], wound outward (normals away from the axis).
/// Triangles: `2 × segments × (cone_rings + cylinder_rings)` (no cylinder rings if
/// `top_z` is not above the cone); open edges: `2 × segments`.
pub fn hopper(p: &HopperParams) -> RawMesh {
    let segments = p.segments.max(3);
    let zc = p.cone_top_z();
    let (r, big_r) = (p.outlet_radius, p.cylinder_radius);
    let cone_rings = p.cone_rings.max(1);
    let mut rings: Vec<(f64, f64)> = (0..=cone_rings)
        .map(|k| (lerp(0.0, zc, k, cone_rings), lerp(r, big_r, k, cone_rings)))
        .collect();
    if p.top_z > zc {
        let n = p.cylinder_rings.max(1);
        rings.extend((1..=n).map(|k| (lerp(zc, p.top_z, k, n), big_r)));
    }
    let angles = ring_angles(segments);
    let mut b = Builder::default();
    let ids: Vec<Vec<u32>> = rings
        .iter()
        .map(|&(z, rho)| {
            angles
                .iter()
                .map(|&(c, s)| b.vertex([rho * c, rho * s, z]))
                .collect()
        })
        .collect();
    for k in 0..rings.len() - 1 {
        for j in 0..segments {
            let j1 = (j + 1) % segments;
            // θ direction, then up: e_θ × e_z = e_r (outward).
            b.quad(ids[k][j], ids[k][j1], ids[k + 1][j1], ids[k + 1][j], false);
        }
    }
    b.mesh
}

/// A flat disc of `radius` at height `z`, axis `z`: a fan of `segments` triangles
/// about the centre, normal `+z`. Open edges: `segments` (the rim).
pub fn gate(radius: f64, z: f64, segments: usize) -> RawMesh {
    let segments = segments.max(3);
    let mut b = Builder::default();
    let c = b.vertex([0.0, 0.0, z]);
    let rim: Vec<u32> = ring_angles(segments)
        .iter()
        .map(|&(co, s)| b.vertex([radius * co, radius * s, z]))
        .collect();
    for j in 0..segments {
        b.tri(c, rim[j], rim[(j + 1) % segments]);
    }
    b.mesh
}

/// A closed drum: the cylinder of `radius` about the `y` axis from `y = −length/2` to
/// `length/2`, `segments` around and `axial_divisions` along the axis, and both end
/// caps as fans about the axis; wound outward. Triangles:
/// `2 × segments × axial_divisions + 2 × segments`; no open edges.
pub fn drum(radius: f64, length: f64, segments: usize, axial_divisions: usize) -> RawMesh {
    let segments = segments.max(3);
    let nd = axial_divisions.max(1);
    let h = 0.5 * length;
    let angles = ring_angles(segments);
    let mut b = Builder::default();
    // Point at angle θ: (R cos θ, y, R sin θ).
    let ids: Vec<Vec<u32>> = (0..=nd)
        .map(|k| {
            let y = lerp(-h, h, k, nd);
            angles
                .iter()
                .map(|&(c, s)| b.vertex([radius * c, y, radius * s]))
                .collect()
        })
        .collect();
    for k in 0..nd {
        for j in 0..segments {
            let j1 = (j + 1) % segments;
            // Along +y, then θ: e_y × e_θ = e_r (outward).
            b.quad(ids[k][j], ids[k + 1][j], ids[k + 1][j1], ids[k][j1], false);
        }
    }
    let c0 = b.vertex([0.0, -h, 0.0]);
    let c1 = b.vertex([0.0, h, 0.0]);
    for j in 0..segments {
        let j1 = (j + 1) % segments;
        // e_r × e_θ = −e_y: this order faces −y (the cap at −length/2).
        b.tri(c0, ids[0][j], ids[0][j1]);
        b.tri(c1, ids[nd][j1], ids[nd][j]);
    }
    b.mesh
}

/// The project gate: radius 0.02 m at z = −0.001 m, 64 segments.
pub fn project_gate() -> RawMesh {
    gate(0.02, -0.001, 64)
}

/// The project drum: radius 0.1 m, length 0.05 m along y, centred at the origin,
/// 96 segments, 5 axial divisions.
pub fn project_drum() -> RawMesh {
    drum(0.1, 0.05, 96, 5)
}

/// Write the project meshes as binary STL into `dir` (created if missing):
/// `hopper.stl` ([`HopperParams::default`]), `hopper_gate.stl` ([`project_gate`]) and
/// `drum.stl` ([`project_drum`]). Returns the paths written, in that order.
/// `thermogran make-meshes meshes` regenerates the files committed in `meshes/`.
pub fn write_project_meshes(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let items = [
        ("hopper.stl", hopper(&HopperParams::default()), "hopper"),
        ("hopper_gate.stl", project_gate(), "hopper_gate"),
        ("drum.stl", project_drum(), "drum"),
    ];
    let mut out = Vec::new();
    for (file, mesh, name) in items {
        let path = dir.join(file);
        write_binary_stl(&path, &mesh, name)?;
        out.push(path);
    }
    Ok(out)
}
