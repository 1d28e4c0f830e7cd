//! Thermal stability limits, predicted before step 1.
//!
//! The explicit temperature update of a body with heat capacity `C` and contact, in-plane
//! and outside conductances summing to `Σh` is stable when `dt Σh / C <` [`STABLE_RATIO`]
//! (every mode of the conduction matrix then decays without changing sign: Gershgorin's
//! bound). `Σh` is not known before a run: it grows with the overlaps and the number of
//! contacts. Here it is bounded from the scene:
//!
//! * a particle of radius `R` touches at most `N = ⌊2 / (1 − cos θ)⌋` neighbours of radius
//!   `r`, `sin θ = r / (R + r)` (each neighbour covers a cap of half-angle θ of the
//!   particle's sphere of directions, and the caps do not overlap), plus three walls (a
//!   corner); each contact at the largest overlap of the scene, the elastic impact overlap
//!   at `v_max` (as for the mechanical limits), at most half the smaller radius;
//! * a triangle of area `A` and perimeter `P` is touched by at most
//!   `2 (A + P s + π s²) / (π s²)` particles, `s = 0.75 r`, on its two sides (the contact
//!   points of particles of radius `r` whose overlaps with each other stay below half
//!   their radius are at least `2s` apart, so discs of radius `s` around them are disjoint
//!   and lie within the triangle grown by `s`), and by no more particles than the scene
//!   has; plus its in-plane links and `h_out A`.
//!
//! Where the mechanical step is above a limit, the thermal update is sub-stepped (see
//! [`crate::heat::network`]); more than [`MAX_SUBSTEPS`] sub-steps is refused before
//! step 1.

use super::particles::STABLE_RATIO;
use crate::laws::conduction::{conductance, overlap_circle_sq_spheres, overlap_circle_sq_wall};
use crate::laws::pair::PairCoeff;
use crate::mesh::wall::{TrackedWall, WallMesh};
use crate::particles::ParticleSizes;

/// Most thermal sub-steps per mechanical step a scene may need. Beyond it the case is
/// refused: the thermal update would cost more than a thousand contact passes per step,
/// always the sign of a sliver triangle, a foil far thinner than the particles or
/// conductivities far off.
pub const MAX_SUBSTEPS: u32 = 1000;

/// Share of a radius within which the contact points of touching particles may approach
/// each other (see the module's triangle bound).
const CONTACT_SPACING: f64 = 0.75;

/// Walls a particle can touch at once (a corner of three faces).
const WALL_CONTACTS: f64 = 3.0;

/// The largest `Σh` of the particles, for their most conductive size.
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleLimit {
    /// Name of the particle material of that size.
    pub material: String,
    /// The particle radius of the bound (m).
    pub radius: f64,
    /// m c (J/K)
    pub capacity: f64,
    /// Σh_c at the largest overlap and coordination (W/K)
    pub conductance: f64,
    /// Contacts with other particles in that bound.
    pub coordination: u32,
    /// The overlap of those contacts (m).
    pub overlap: f64,
}

impl ParticleLimit {
    /// `½ m c / Σh_c` (s): the largest stable step.
    pub fn limit(&self) -> f64 {
        STABLE_RATIO * self.capacity / self.conductance
    }
}

/// The triangle of a tracked mesh with the smallest limit.
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleLimit {
    /// The mesh's `id`.
    pub mesh: String,
    /// Index of the mesh in the case's `[[mesh]]` list.
    pub mesh_index: usize,
    /// Index of the triangle in the mesh.
    pub triangle: u32,
    /// With in-plane conduction the limit is a vertex's (the triangle is the thinnest
    /// around it), its capacity and conductances the vertex's shares.
    pub vertex: Option<u32>,
    /// Area A of the triangle (m²).
    pub area: f64,
    /// Its smallest height, 2 A / longest edge (m): tiny for a sliver.
    pub height: f64,
    /// C = ρ c t A (J/K)
    pub capacity: f64,
    /// Bound on the conductance to the particles that can touch it (W/K).
    pub particles: f64,
    /// Its in-plane links (W/K).
    pub in_plane: f64,
    /// h_out A (W/K).
    pub outside: f64,
}

impl TriangleLimit {
    /// `½ C / Σh` (s), all links.
    pub fn limit(&self) -> f64 {
        STABLE_RATIO * self.capacity / (self.particles + self.in_plane + self.outside)
    }
    /// `½ C / Σh_particles` (s): the particle coupling alone.
    pub fn particle_limit(&self) -> f64 {
        STABLE_RATIO * self.capacity / self.particles
    }
}

/// The thermal limits of a scene with heat transfer.
#[derive(Debug, Clone, PartialEq)]
pub struct ThermalLimits {
    /// None without conducting contacts (λ = 0 everywhere).
    pub particle: Option<ParticleLimit>,
    /// The worst triangle of each tracked mesh (by its limit with all links).
    pub triangles: Vec<TriangleLimit>,
    /// The worst triangle of each tracked mesh by its particle coupling alone.
    pub triangles_by_particles: Vec<TriangleLimit>,
    /// A note on the conduction, stated once with the limits (softened moduli).
    pub note: Option<String>,
}

/// Sub-steps that make `dt / k` stable for a limit (`k > dt / limit`), as f64 so that
/// absurd counts do not saturate.
pub fn substeps_for(dt: f64, limit: f64) -> f64 {
    if limit.is_finite() && limit > 0.0 {
        (dt / limit).floor() + 1.0
    } else if limit.is_infinite() {
        1.0
    } else {
        f64::INFINITY
    }
}

impl ThermalLimits {
    /// The smallest limit of the particle coupling: particles, and triangles by the
    /// conduction from particles alone (s). Above it the coupled update must be
    /// sub-stepped.
    pub fn coupling_limit(&self) -> f64 {
        let p = self.particle.as_ref().map_or(f64::INFINITY, |p| p.limit());
        self.triangles_by_particles
            .iter()
            .map(|t| t.particle_limit())
            .fold(p, f64::min)
    }
    /// The smallest limit of all bodies with all their links (s).
    pub fn limit(&self) -> f64 {
        let p = self.particle.as_ref().map_or(f64::INFINITY, |p| p.limit());
        self.triangles.iter().map(|t| t.limit()).fold(p, f64::min)
    }
    /// Sub-steps of the coupled (particles and walls) thermal update per step of `dt`:
    /// 1 when the particle coupling is stable in one step (the walls' in-plane links then
    /// sub-step on their own, [`link_substeps`]).
    pub fn substeps(&self, dt: f64) -> u32 {
        if dt < self.coupling_limit() {
            1
        } else {
            substeps_for(dt, self.limit()).min(u32::MAX as f64) as u32
        }
    }
}

/// The node of a tracked wall with the smallest `C / ΣG` of its in-plane and outside
/// exchange: a triangle, or with in-plane conduction a vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorstNode {
    /// The triangle (without in-plane conduction), or the vertex.
    pub node: u32,
    /// The triangle to name: the node itself, or the vertex's triangle of the smallest
    /// height (the sliver that makes its links stiff).
    pub triangle: u32,
    /// C of the node (J/K) and ΣG, the sum of its links' magnitudes and of `h_out A` (W/K).
    pub capacity: f64,
    /// ΣG of the node (W/K), as above.
    pub conductance: f64,
}

/// Sub-steps of a tracked wall's in-plane and outside exchange alone, so that each is
/// below half the smallest `C / ΣG` of its nodes; with the worst node (None without
/// links). Saturates at `u32::MAX` (a count above [`MAX_SUBSTEPS`] is refused at set-up).
pub fn link_substeps(m: &WallMesh, tr: &TrackedWall, dt: f64) -> (u32, Option<WorstNode>) {
    let (capacity, _, _) = tr.nodes();
    let g = link_sums(tr);
    let worst = (0..capacity.len())
        .filter(|&k| g[k] > 0.0 && capacity[k] > 0.0)
        .min_by(|&a, &b| (capacity[a] / g[a]).total_cmp(&(capacity[b] / g[b])));
    match worst {
        Some(k) => {
            let limit = STABLE_RATIO * capacity[k] / g[k];
            let n = substeps_for(dt, limit).min(u32::MAX as f64) as u32;
            let triangle = if tr.in_plane.is_some() {
                thinnest_around(m, k)
            } else {
                k as u32
            };
            let w = WorstNode {
                node: k as u32,
                triangle,
                capacity: capacity[k],
                conductance: g[k],
            };
            (n.max(1), Some(w))
        }
        None => (1, None),
    }
}

/// Smallest height of triangle t, `2 A / longest edge` (m).
pub fn smallest_height(m: &WallMesh, t: usize) -> f64 {
    let v = m.triangles[t].map(|k| m.ref_vertices[k as usize]);
    let longest = [
        (v[1] - v[0]).norm(),
        (v[2] - v[1]).norm(),
        (v[0] - v[2]).norm(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    2.0 * m.topo.area[t] / longest
}

/// The triangle of vertex v's fan with the smallest height.
fn thinnest_around(m: &WallMesh, v: usize) -> u32 {
    let fan = &m.topo.vertex_tris
        [m.topo.vertex_tris_start[v] as usize..m.topo.vertex_tris_start[v + 1] as usize];
    fan.iter()
        .copied()
        .min_by(|&a, &b| smallest_height(m, a as usize).total_cmp(&smallest_height(m, b as usize)))
        .unwrap_or(0)
}

/// Per node the sum of the magnitudes of its links (Gershgorin's row bound, which holds
/// for the finite element's negative weights too) and of its outside conductance (W/K).
fn link_sums(tr: &TrackedWall) -> Vec<f64> {
    let (capacity, outside, links) = tr.nodes();
    let mut g = vec![0.0; capacity.len()];
    for &(a, b, c) in links {
        g[a as usize] += c.abs();
        g[b as usize] += c.abs();
    }
    for (k, o) in outside.iter().enumerate() {
        g[k] += o;
    }
    g
}

/// What the prediction needs of the scene.
pub struct Inputs<'a> {
    /// Material names, in case order.
    pub names: &'a [String],
    /// Density of each material (kg/m³).
    pub density: &'a [f64],
    /// c of each material (J/(kg K)).
    pub capacity: &'a [f64],
    /// Contact coefficients of each material pair (flattened n × n; `None` where no `[[interaction]]` is given).
    pub pairs: &'a [Option<PairCoeff>],
    /// Radius bounds and counts of the particles, per material.
    pub sizes: &'a ParticleSizes,
    /// The wall meshes (the tracked ones have their thermal masses).
    pub meshes: &'a [WallMesh],
    /// The largest overlap of an impact (particle–particle if the flag is true, else
    /// particle–wall) of the pair at (m*, R*) (m).
    pub overlap: &'a dyn Fn(bool, &PairCoeff, f64, f64) -> f64,
}

impl Inputs<'_> {
    /// The radius bounds of the particles of material `m` (m).
    fn radii(&self, m: usize) -> [f64; 2] {
        [self.sizes.rmin[m], self.sizes.rmax[m]]
    }

    /// The mass of a sphere of material `m` and radius `r` (kg).
    fn mass(&self, m: usize, r: f64) -> f64 {
        self.density[m] * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }

    /// The coefficients of the material pair (a, b), if an `[[interaction]]` gives them.
    fn pair(&self, a: usize, b: usize) -> Option<&PairCoeff> {
        self.pairs[a * self.names.len() + b].as_ref()
    }

    /// The conductance of a wall contact of a particle (material `a`, radius `r`) with a
    /// wall of material `w` at its largest impact overlap, at most `r/2` (W/K); 0 without
    /// an interaction.
    fn wall_h(&self, a: usize, r: f64, w: usize) -> f64 {
        let Some(pc) = self.pair(a, w) else {
            return 0.0;
        };
        let d = (self.overlap)(false, pc, self.mass(a, r), r).min(0.5 * r);
        conductance(pc.lambda_eff, overlap_circle_sq_wall(r, d))
    }

    /// The materials that have particles.
    fn particle_materials(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.names.len()).filter(|&a| self.sizes.count[a] > 0)
    }
}

/// The thermal limits of a scene (see the module comment).
pub fn predict(s: &Inputs) -> ThermalLimits {
    let mut triangles = Vec::new();
    let mut triangles_by_particles = Vec::new();
    for (mi, m) in s.meshes.iter().enumerate() {
        let Some(tr) = m.thermal.as_ref().and_then(|t| t.tracked.as_ref()) else {
            continue;
        };
        let (worst, worst_p) = mesh_limits(s, mi, m, tr);
        triangles.extend(worst.filter(|w| w.limit().is_finite()));
        triangles_by_particles.extend(worst_p);
    }
    ThermalLimits {
        particle: particle_limit(s),
        triangles,
        triangles_by_particles,
        note: None,
    }
}

/// The particle size with the smallest limit: for each material and each of its radius
/// bounds, `Σh_c` of its most conductive neighbour class at full coordination plus
/// [`WALL_CONTACTS`] contacts with the most conductive wall that has a temperature.
fn particle_limit(s: &Inputs) -> Option<ParticleLimit> {
    let thermal_walls: Vec<&WallMesh> = s.meshes.iter().filter(|m| m.thermal.is_some()).collect();
    let mut particle: Option<ParticleLimit> = None;
    for a in s.particle_materials() {
        for r in s.radii(a) {
            let (h_pp, coordination, overlap) = neighbour_conductance(s, a, r);
            let hw = thermal_walls
                .iter()
                .map(|m| s.wall_h(a, r, m.material as usize))
                .fold(0.0, f64::max);
            let g = h_pp + WALL_CONTACTS * hw;
            let cand = ParticleLimit {
                material: s.names[a].clone(),
                radius: r,
                capacity: s.mass(a, r) * s.capacity[a],
                conductance: g,
                coordination,
                overlap,
            };
            if g > 0.0 && particle.as_ref().is_none_or(|q| cand.limit() < q.limit()) {
                particle = Some(cand);
            }
        }
    }
    particle
}

/// The largest `N h_c` of a particle (material `a`, radius `r`) over the neighbour
/// classes (material, radius bound): `N = ⌊2 / (1 − cos θ)⌋`, `sin θ = r_b / (r + r_b)`,
/// at most the other particles of the class, each contact at the pair's impact overlap
/// (at most half the smaller radius); with that `N` and overlap (m).
fn neighbour_conductance(s: &Inputs, a: usize, r: f64) -> (f64, u32, f64) {
    let count = &s.sizes.count;
    let mut best = (0.0, 0u32, 0.0);
    for b in (0..s.names.len()).filter(|&b| count[b] > usize::from(a == b)) {
        let Some(pc) = s.pair(a, b) else {
            continue;
        };
        for rb in s.radii(b) {
            let sin = rb / (r + rb);
            let cos = (1.0 - sin * sin).sqrt();
            let others = (count[b] - usize::from(a == b)) as f64;
            let n = (2.0 / (1.0 - cos)).floor().min(others);
            let (ma, mb) = (s.mass(a, r), s.mass(b, rb));
            let (m_star, r_star) = (ma * mb / (ma + mb), r * rb / (r + rb));
            let d = (s.overlap)(true, pc, m_star, r_star).min(0.5 * r.min(rb));
            let h = conductance(pc.lambda_eff, overlap_circle_sq_spheres(r, rb, r + rb - d));
            if n * h > best.0 {
                best = (n * h, n as u32, d);
            }
        }
    }
    best
}

/// Per triangle of mesh `m`, the bound on the conductance of the particles that can
/// touch it: over the particle classes, `min(2 ⌊(A + P s + π s²) / (π s²)⌋, count) h`
/// with `s` = [`CONTACT_SPACING`] `r` (see the module comment), the largest (W/K).
fn triangle_particle_bounds(s: &Inputs, m: &WallMesh) -> Vec<f64> {
    let w = m.material as usize;
    // the contact classes that can touch this mesh: (conductance, spacing radius, count)
    let classes: Vec<(f64, f64, f64)> = s
        .particle_materials()
        .flat_map(|a| {
            s.radii(a).map(|r| {
                (
                    s.wall_h(a, r, w),
                    CONTACT_SPACING * r,
                    s.sizes.count[a] as f64,
                )
            })
        })
        .filter(|c| c.0 > 0.0)
        .collect();
    m.triangles
        .iter()
        .enumerate()
        .map(|(t, tri)| {
            let v = tri.map(|k| m.ref_vertices[k as usize]);
            let perimeter = (v[1] - v[0]).norm() + (v[2] - v[1]).norm() + (v[0] - v[2]).norm();
            let area = m.topo.area[t];
            classes
                .iter()
                .map(|&(h, sp, n)| {
                    let disc = std::f64::consts::PI * sp * sp;
                    let fit = (2.0 * ((area + perimeter * sp + disc) / disc).floor()).min(n);
                    fit * h
                })
                .fold(0.0, f64::max)
        })
        .collect()
}

/// The worst node of a tracked mesh by its limit with all links, and by its particle
/// coupling alone. A node is a triangle, or with in-plane conduction a vertex, which gets
/// a third of the particle bound of each of its triangles (the Gershgorin row of the
/// mean-temperature coupling) and is named by its thinnest triangle.
fn mesh_limits(
    s: &Inputs,
    mi: usize,
    m: &WallMesh,
    tr: &TrackedWall,
) -> (Option<TriangleLimit>, Option<TriangleLimit>) {
    let g_tri = triangle_particle_bounds(s, m);
    let (capacity, outside, _) = tr.nodes();
    let g_part: Vec<f64> = match &tr.in_plane {
        None => g_tri,
        Some(ip) => {
            let mut g = vec![0.0; ip.capacity.len()];
            for (tri, gt) in m.triangles.iter().zip(&g_tri) {
                for &v in tri {
                    g[v as usize] += gt / 3.0;
                }
            }
            g
        }
    };
    let links = link_sums(tr);
    let mut worst: Option<TriangleLimit> = None;
    let mut worst_p: Option<TriangleLimit> = None;
    for node in (0..capacity.len()).filter(|&k| capacity[k] > 0.0) {
        let (t, vertex) = match tr.in_plane {
            None => (node, None),
            Some(_) => (thinnest_around(m, node) as usize, Some(node as u32)),
        };
        let out = outside.get(node).copied().unwrap_or(0.0);
        let cand = TriangleLimit {
            mesh: m.id.clone(),
            mesh_index: mi,
            triangle: t as u32,
            vertex,
            area: m.topo.area[t],
            height: smallest_height(m, t),
            capacity: capacity[node],
            particles: g_part[node],
            in_plane: links[node] - out,
            outside: out,
        };
        if worst.as_ref().is_none_or(|w| cand.limit() < w.limit()) {
            worst = Some(cand.clone());
        }
        if g_part[node] > 0.0
            && worst_p
                .as_ref()
                .is_none_or(|w| cand.particle_limit() < w.particle_limit())
        {
            worst_p = Some(cand);
        }
    }
    (worst, worst_p)
}

impl std::fmt::Display for ThermalLimits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match &self.particle {
            Some(p) => write!(
                f,
                "  thermal limit of the particles ½ m c / Σh_c = {:.4e} s (\"{}\", R = {:.4e} m: m c = {:.4e} J/K, {} and 3 walls, Σh_c = {:.4e} W/K)",
                p.limit(),
                p.material,
                p.radius,
                p.capacity,
                if p.coordination > 0 {
                    format!("up to {} particle contacts at δ = {:.3e} m", p.coordination, p.overlap)
                } else {
                    "no particle contact".to_string()
                },
                p.conductance
            )?,
            None => write!(f, "  thermal limit of the particles: none (no conducting contact)")?,
        }
        for t in &self.triangles {
            let at = match t.vertex {
                Some(v) => format!("vertex {v} of triangle {}", t.triangle),
                None => format!("triangle {}", t.triangle),
            };
            write!(
                f,
                "\n  thermal limit of mesh \"{}\" ½ C / Σh = {:.4e} s ({at}, area {:.4e} m²: C = {:.4e} J/K; particles {:.4e}, in-plane {:.4e}, outside {:.4e} W/K)",
                t.mesh, t.limit(), t.area, t.capacity, t.particles, t.in_plane, t.outside
            )?;
        }
        if let Some(n) = &self.note {
            write!(f, "\n  note: {n}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sub_step_count_is_the_first_stable_one() {
        // k sub-steps of dt/k are stable when dt/k < limit
        assert_eq!(substeps_for(1.0, 2.0), 1.0);
        assert_eq!(substeps_for(1.0, 1.0), 2.0);
        assert_eq!(substeps_for(1.0, 0.3), 4.0);
        assert_eq!(substeps_for(1.0, f64::INFINITY), 1.0);
        // a sliver's absurd count stays a number (no saturation to a small one)
        assert!(substeps_for(1.0, 1e-30) > 1e29);
        assert_eq!(substeps_for(1.0, 0.0), f64::INFINITY);
    }

    fn square() -> WallMesh {
        let raw = crate::mesh::generate::flat_plate(1.0, 1);
        WallMesh::new("sq".into(), 0, &raw, 1.0, Default::default()).unwrap()
    }

    #[test]
    fn link_substeps_of_the_stiffest_node() {
        let m = square();
        // triangles exchanging only with the outside: C = 1 J/K, h_out A = 10 and 5 W/K:
        // ½ C / ΣG = 0.05 s at triangle 0
        let tr = TrackedWall {
            capacity: vec![1.0, 1.0],
            outside: vec![10.0, 5.0],
            t_out: 300.0,
            substeps: 1,
            in_plane: None,
        };
        let w =
            |n: u32| link_substeps(&m, &tr, 0.0).1.map(|w| (w.node, w.triangle)) == Some((n, n));
        assert!(w(0));
        assert_eq!(link_substeps(&m, &tr, 0.01).0, 1);
        assert_eq!(link_substeps(&m, &tr, 0.05).0, 2);
        assert_eq!(link_substeps(&m, &tr, 0.26).0, 6);
        assert_eq!(link_substeps(&m, &tr, 1e30).0, u32::MAX);
        // vertices: a negative weight counts by its magnitude (Gershgorin)
        let tr = TrackedWall {
            in_plane: Some(crate::mesh::wall::InPlane {
                capacity: vec![1.0, 4.0, 4.0, 4.0],
                outside: vec![],
                links: vec![(0, 1, -4.0), (0, 3, 6.0)],
            }),
            ..tr
        };
        let (n, worst) = link_substeps(&m, &tr, 0.05);
        let worst = worst.unwrap();
        assert_eq!(
            (worst.node, worst.conductance, worst.capacity),
            (0, 10.0, 1.0)
        );
        // ½ C / ΣG = 0.05 s: dt = 0.05 needs 2
        assert_eq!(n, 2);
    }
}
