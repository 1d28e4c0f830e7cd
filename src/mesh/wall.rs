//! A mesh wall in the simulation: reference geometry, topology, BVH, motion, material and
//! the per-triangle thermal field (docs/physics.md#wall-temperature-field).

use super::import::RawMesh;
use super::motion::{Motion, Pose};
use super::topology::Topology;
use crate::laws::V3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Point;
use parry3d_f64::shape::TriMesh;

/// Lumped thermal masses of a tracked wall (`heat_transfer` on the mesh).
#[derive(Debug, Clone)]
pub struct TrackedWall {
    /// C = ρ_w c_w · thickness · area (J/K) per triangle.
    pub capacity: Vec<f64>,
    /// In-plane conductances between edge neighbours: (a, b, G) with a < b (W/K).
    pub links: Vec<(u32, u32, f64)>,
    /// h_out · area (W/K) per triangle; empty when h_out = 0.
    pub outside: Vec<f64>,
    pub t_out: f64,
    /// Sub-steps of the explicit wall update per mechanical step (stability).
    pub substeps: u32,
}

/// Per-triangle temperatures and received energies.
#[derive(Debug, Clone)]
pub struct WallThermal {
    pub temperature: Vec<f64>,
    /// Cumulative heating share received per mode (J): normal damping, tangential damping, slip.
    pub heat_received: Vec<[f64; 3]>,
    /// Cumulative heat conducted from particles into the triangle (J).
    pub conduction: Vec<f64>,
    /// Energy received this step (J), used by the tracked update.
    pub step_in: Vec<f64>,
    /// Energy received since the last output frame (J), for the heat-flux density.
    pub since_frame: Vec<f64>,
    pub tracked: Option<TrackedWall>,
    /// The first triangle whose temperature came out non-finite in the last update.
    pub non_finite: Option<u32>,
}

#[derive(Debug, Clone)]
pub struct WallMesh {
    pub id: String,
    pub material: u16,
    pub ref_vertices: Vec<V3>,
    pub triangles: Vec<[u32; 3]>,
    pub topo: Topology,
    /// BVH over the reference triangles (parry).
    pub shape: TriMesh,
    /// Bounding box (min, max) of each reference triangle.
    pub tri_box: Vec<[V3; 2]>,
    pub motion: Motion,
    pub pose: Pose,
    pub remove_at: Option<f64>,
    pub removed: bool,
    /// Largest distance of a vertex from the rotation origin (m), for displacement bounds.
    pub reach: f64,
    pub thermal: Option<WallThermal>,
}

impl WallMesh {
    pub fn new(
        id: String,
        material: u16,
        raw: &RawMesh,
        coplanar_deg: f64,
        motion: Motion,
    ) -> Result<Self, String> {
        let ref_vertices: Vec<V3> = raw
            .vertices
            .iter()
            .map(|v| V3::new(v[0], v[1], v[2]))
            .collect();
        let topo = Topology::build(&ref_vertices, &raw.triangles, coplanar_deg);
        let pts: Vec<Point<f64>> = ref_vertices.iter().map(|v| Point::from(*v)).collect();
        let shape =
            TriMesh::new(pts, raw.triangles.clone()).map_err(|e| format!("mesh `{id}`: {e}"))?;
        let tri_box = raw
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| ref_vertices[v as usize]);
                [a.inf(&b).inf(&c), a.sup(&b).sup(&c)]
            })
            .collect();
        let origin = motion.rotation.map(|r| r.origin).unwrap_or_else(V3::zeros);
        let reach = ref_vertices
            .iter()
            .map(|v| (v - origin).norm())
            .fold(0.0, f64::max);
        Ok(WallMesh {
            id,
            material,
            ref_vertices,
            triangles: raw.triangles.clone(),
            topo,
            shape,
            tri_box,
            motion,
            pose: motion.pose(0.0),
            remove_at: None,
            removed: false,
            reach,
            thermal: None,
        })
    }

    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Triangles whose bounding boxes meet the cube of half-width `reach` around the
    /// reference-frame point `c_ref` (parry BVH query).
    pub fn candidates(&self, c_ref: &V3, reach: f64, out: &mut Vec<u32>) {
        let r = V3::new(reach, reach, reach);
        let aabb = Aabb::new(Point::from(c_ref - r), Point::from(c_ref + r));
        out.extend(self.shape.bvh().intersect_aabb(&aabb));
    }

    /// Triangles whose bounding boxes meet the box `lo..hi` (reference frame; parry BVH
    /// query, unsorted).
    pub fn candidates_in_box(&self, lo: &V3, hi: &V3, out: &mut Vec<u32>) {
        let aabb = Aabb::new(Point::from(*lo), Point::from(*hi));
        out.extend(self.shape.bvh().intersect_aabb(&aabb));
    }

    /// Does the bounding box of triangle `t` meet the box `lo..hi` (closed boxes, as the
    /// BVH query)?
    #[inline]
    pub fn triangle_box_meets(&self, t: u32, lo: &V3, hi: &V3) -> bool {
        let [a, b] = &self.tri_box[t as usize];
        (0..3).all(|k| a[k] <= hi[k] && lo[k] <= b[k])
    }

    /// Current vertex positions (for output).
    pub fn current_vertices(&self) -> Vec<[f64; 3]> {
        self.ref_vertices
            .iter()
            .map(|v| {
                let p = self.pose.apply(v);
                [p.x, p.y, p.z]
            })
            .collect()
    }

    /// Explicit update of a tracked wall over `dt`: each triangle gains the energy it
    /// received this step, exchanges `G (T_b − T_a)` with edge neighbours and
    /// `h_out A (T_out − T)` with the outside: `C dT/dt = Σ Q`.
    pub fn update_temperature(&mut self, dt: f64) {
        let Some(th) = &mut self.thermal else { return };
        if let Some(tr) = &th.tracked {
            for k in 0..th.temperature.len() {
                th.temperature[k] += th.step_in[k] / tr.capacity[k];
            }
            if !tr.links.is_empty() || !tr.outside.is_empty() {
                let h = dt / tr.substeps as f64;
                let mut flow = vec![0.0; th.temperature.len()];
                for _ in 0..tr.substeps {
                    flow.iter_mut().for_each(|f| *f = 0.0);
                    for &(a, b, g) in &tr.links {
                        let q = g * (th.temperature[b as usize] - th.temperature[a as usize]);
                        flow[a as usize] += q;
                        flow[b as usize] -= q;
                    }
                    for (k, &ga) in tr.outside.iter().enumerate() {
                        flow[k] += ga * (tr.t_out - th.temperature[k]);
                    }
                    for ((t, f), c) in th.temperature.iter_mut().zip(&flow).zip(&tr.capacity) {
                        *t += h * f / c;
                    }
                }
            }
            th.non_finite = th
                .temperature
                .iter()
                .position(|t| !t.is_finite())
                .map(|k| k as u32);
        }
        th.step_in.iter_mut().for_each(|q| *q = 0.0);
    }
}
