//! A mesh wall in the simulation: reference geometry, topology, BVH, motion, material and
//! the per-triangle thermal field (docs/physics.md#wall-temperature-field).

use super::import::RawMesh;
use super::motion::{Motion, Pose};
use super::topology::Topology;
use crate::laws::V3;
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::Point;
use parry3d_f64::shape::TriMesh;

/// A conductance between two nodes `(a, b, G)` (W/K): the heat `G (T_b − T_a)` flows into
/// a and out of b.
pub type Link = (u32, u32, f64);

/// Lumped thermal masses of a tracked wall (`heat_transfer` on the mesh).
#[derive(Debug, Clone)]
pub struct TrackedWall {
    /// C = ρ_w c_w · thickness · area (J/K) per triangle.
    pub capacity: Vec<f64>,
    /// h_out · area (W/K) per triangle; empty when h_out = 0.
    pub outside: Vec<f64>,
    /// Outside temperature T_out (K) that `h_out` exchanges heat with.
    pub t_out: f64,
    /// Sub-steps of the explicit wall update per mechanical step (stability).
    pub substeps: u32,
    /// In-plane conduction (`in_plane_conduction`): the wall's temperature then lives on
    /// its vertices, and a triangle's temperature is the mean of its three.
    pub in_plane: Option<InPlane>,
}

/// In-plane conduction through a wall of thickness t as the linear (P1) finite element on
/// the triangles' vertices, with a lumped (diagonal) heat capacity: for
/// `C dT/dt = ∇·(λ t ∇T)` on the surface, the stiffness between the two vertices of an
/// edge is `λ t (cot α + cot β) / 2`, α and β the angles opposite the edge in the
/// triangles that share it (one for an open edge, all of them at a non-manifold edge);
/// the "cotangent formula" (MacNeal 1949; Pinkall & Polthier 1993). Each triangle
/// contributes with its own angles, so across a fold the heat follows the surface. A
/// vertex holds a third of the capacity and of the outside exchange of each triangle
/// around it, and a triangle's heat input goes a third to each of its vertices (the P1
/// load of a uniform flux over the triangle). `Σ_triangles C T_triangle` then equals
/// `Σ_vertices C_v T_v` exactly: the triangle field carries the wall's energy.
#[derive(Debug, Clone)]
pub struct InPlane {
    /// Lumped capacity per vertex (J/K); 0 for a vertex of no triangle with area.
    pub capacity: Vec<f64>,
    /// Lumped h_out A per vertex (W/K); empty when h_out = 0.
    pub outside: Vec<f64>,
    /// (i, j, w) per edge, i < j: the heat `w (T_j − T_i)` flows into i and out of j
    /// (W/K; w < 0 where the two opposite angles sum above π).
    pub links: Vec<Link>,
}

impl InPlane {
    /// The vertex network of a mesh: `lambda_t` = λ_w · thickness (W/K), per triangle its
    /// capacity and `h_out A` (`outside` empty when h_out = 0). Triangles without area
    /// carry nothing.
    pub fn build(
        vertices: &[V3],
        triangles: &[[u32; 3]],
        capacity: &[f64],
        outside: &[f64],
        lambda_t: f64,
    ) -> InPlane {
        let nv = vertices.len();
        let mut cap = vec![0.0; nv];
        let mut out = vec![0.0; if outside.is_empty() { 0 } else { nv }];
        let mut edges: Vec<(u32, u32, f64)> = Vec::with_capacity(3 * triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            let p = tri.map(|v| vertices[v as usize]);
            let twice_area = (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            if twice_area.is_nan() || twice_area <= 0.0 {
                continue;
            }
            for k in 0..3 {
                let v = tri[k] as usize;
                cap[v] += capacity[t] / 3.0;
                if let Some(o) = outside.get(t) {
                    out[v] += o / 3.0;
                }
                // the angle at corner k, opposite the edge (k+1, k+2): cot = e1·e2 / |e1×e2|
                let (e1, e2) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                let cot = e1.dot(&e2) / twice_area;
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                edges.push((a.min(b), a.max(b), 0.5 * lambda_t * cot));
            }
        }
        // one link per edge, the triangles' shares summed in triangle order
        edges.sort_by_key(|&(a, b, _)| (a, b));
        let mut links: Vec<(u32, u32, f64)> = Vec::with_capacity(edges.len() / 2 + 1);
        for (a, b, w) in edges {
            match links.last_mut() {
                Some(l) if (l.0, l.1) == (a, b) => l.2 += w,
                _ => links.push((a, b, w)),
            }
        }
        links.retain(|l| l.2 != 0.0);
        InPlane {
            capacity: cap,
            outside: out,
            links,
        }
    }
}

impl TrackedWall {
    /// The nodes the wall's temperature update runs on: per node its capacity, its
    /// outside conductance (empty when h_out = 0) and the links between nodes; the
    /// vertices with in-plane conduction, else the triangles (no links).
    pub fn nodes(&self) -> (&[f64], &[f64], &[Link]) {
        match &self.in_plane {
            Some(ip) => (&ip.capacity, &ip.outside, &ip.links),
            None => (&self.capacity, &self.outside, &[]),
        }
    }
}

/// A triangle's temperature from its vertices' (the mean of the linear field over it).
#[inline]
pub fn triangle_mean(vertex_t: &[f64], tri: &[u32; 3]) -> f64 {
    (vertex_t[tri[0] as usize] + vertex_t[tri[1] as usize] + vertex_t[tri[2] as usize]) / 3.0
}

/// The heat exchange of a set of thermal nodes: between them and with the outside.
#[derive(Debug, Clone, Copy)]
pub struct Exchange<'a> {
    /// Heat capacity per node (J/K); a node of capacity 0 keeps its temperature.
    pub capacity: &'a [f64],
    /// The links between nodes, `(a, b, w)`: the heat flow `w (T_b − T_a)` (W) into a, out
    /// of b.
    pub links: &'a [Link],
    /// Conductance of each node to the outside (W/K); empty: none.
    pub outside: &'a [f64],
    /// Temperature of the outside (K).
    pub t_out: f64,
}

/// `k` explicit steps of `h` of the exchange `x` on the node temperatures `temp`:
/// C_a dT_a/dt = Σ_links w (T_b − T_a) + g_a (T_out − T_a). `flow` is scratch. Returns the
/// heat given to the outside (J).
pub fn relax(temp: &mut [f64], x: &Exchange, h: f64, k: u32, flow: &mut Vec<f64>) -> f64 {
    let Exchange {
        capacity,
        links,
        outside,
        t_out,
    } = *x;
    flow.resize(temp.len(), 0.0);
    let mut lost = 0.0;
    for _ in 0..k {
        flow.iter_mut().for_each(|f| *f = 0.0);
        for &(a, b, g) in links {
            let q = g * (temp[b as usize] - temp[a as usize]);
            flow[a as usize] += q;
            flow[b as usize] -= q;
        }
        for (f, (&g, t)) in flow.iter_mut().zip(outside.iter().zip(temp.iter())) {
            let q = g * (t_out - t);
            *f += q;
            lost -= q * h;
        }
        for ((t, f), &c) in temp.iter_mut().zip(flow.iter()).zip(capacity) {
            if c > 0.0 {
                *t += h * f / c;
            }
        }
    }
    lost
}

/// Per-triangle temperatures and received energies.
#[derive(Debug, Clone)]
pub struct WallThermal {
    /// Current temperature per triangle (K).
    pub temperature: Vec<f64>,
    /// Cumulative heating share received per mode (J): normal damping, tangential damping, slip.
    pub heat_received: Vec<[f64; 3]>,
    /// Cumulative heat conducted from particles into the triangle (J).
    pub conduction: Vec<f64>,
    /// Energy received this step (J), used by the tracked update.
    pub step_in: Vec<f64>,
    /// Energy received since the last output frame (J), for the heat-flux density.
    pub since_frame: Vec<f64>,
    /// Lumped thermal masses when the mesh's temperature is tracked (`heat_transfer`); `None`: the temperature stays fixed.
    pub tracked: Option<TrackedWall>,
    /// Per-vertex temperatures of a tracked wall with in-plane conduction (else empty);
    /// `temperature` is then their mean per triangle.
    pub vertex_temperature: Vec<f64>,
    /// Cumulative heat given to the outside through `h_out` (J; negative when gained).
    pub outside_heat: f64,
    /// The first triangle whose temperature came out non-finite in the last update.
    pub non_finite: Option<u32>,
}

/// A wall mesh in the simulation: its reference geometry and topology, the search structures, its motion and pose, and its thermal field.
#[derive(Debug, Clone)]
pub struct WallMesh {
    /// The mesh's `id` from the case.
    pub id: String,
    /// Index of its material (in the case's `[[material]]` order).
    pub material: u16,
    /// Vertex positions in the reference pose (m), after the load transformations.
    pub ref_vertices: Vec<V3>,
    /// Triangles as three indices into `ref_vertices`.
    pub triangles: Vec<[u32; 3]>,
    /// Normals, areas, neighbours, active edges and vertices, patches of the reference triangles.
    pub topo: Topology,
    /// BVH over the reference triangles (parry).
    pub shape: TriMesh,
    /// Bounding box (min, max) of each reference triangle.
    pub tri_box: Vec<[V3; 2]>,
    /// Prescribed motion (`motion`).
    pub motion: Motion,
    /// Pose at the current time, from `motion`.
    pub pose: Pose,
    /// Time at which the mesh is removed (s; `remove_at`), if any.
    pub remove_at: Option<f64>,
    /// Whether it has been removed (from then on it takes part in nothing).
    pub removed: bool,
    /// Largest distance of a vertex from the rotation origin (m), for displacement bounds.
    pub reach: f64,
    /// Temperatures and received energies when heat transfer is on.
    pub thermal: Option<WallThermal>,
}

/// A mesh whose triangles the collision library refuses (no triangles, an index out of
/// range); the mesh doctor's output never is. The library's reason is in the message, not
/// in the error chain, so that it is printed once.
#[derive(Debug, thiserror::Error)]
#[error("mesh `{id}`: {cause}")]
pub struct WallBuildError {
    /// The mesh's `id`.
    pub id: String,
    /// The collision library's reason.
    pub cause: parry3d_f64::shape::TriMeshBuilderError,
}

impl WallMesh {
    /// Build a wall from a loaded mesh: topology with the coplanar tolerance `coplanar_deg` (degrees), the BVH, the triangle boxes and the pose at t = 0. Errors name the mesh.
    pub fn new(
        id: String,
        material: u16,
        raw: &RawMesh,
        coplanar_deg: f64,
        motion: Motion,
    ) -> Result<Self, WallBuildError> {
        let ref_vertices: Vec<V3> = raw
            .vertices
            .iter()
            .map(|v| V3::new(v[0], v[1], v[2]))
            .collect();
        let topo = Topology::build(&ref_vertices, &raw.triangles, coplanar_deg);
        let pts: Vec<Point<f64>> = ref_vertices.iter().map(|v| Point::from(*v)).collect();
        let shape = TriMesh::new(pts, raw.triangles.clone()).map_err(|cause| WallBuildError {
            id: id.clone(),
            cause,
        })?;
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

    /// Number of triangles.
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
    /// received this step, and the wall's nodes (triangles, or vertices with in-plane
    /// conduction, see [`InPlane`]) exchange heat with each other and `h_out A (T_out − T)`
    /// with the outside in `substeps` explicit sub-steps: `C dT/dt = Σ Q`.
    pub fn update_temperature(&mut self, dt: f64) {
        let Some(th) = &mut self.thermal else { return };
        if let Some(tr) = &th.tracked {
            let (capacity, outside, links) = tr.nodes();
            let mut flow = Vec::new();
            let vertices = tr.in_plane.is_some();
            // the step's heat: into the triangles, or a third to each of their vertices
            let nodes_t = if vertices {
                flow.resize(th.vertex_temperature.len(), 0.0);
                for (tri, q) in self.triangles.iter().zip(&th.step_in) {
                    for &v in tri {
                        flow[v as usize] += q / 3.0;
                    }
                }
                &mut th.vertex_temperature
            } else {
                flow.extend_from_slice(&th.step_in);
                &mut th.temperature
            };
            for ((t, q), &c) in nodes_t.iter_mut().zip(&flow).zip(capacity) {
                if c > 0.0 || !vertices {
                    *t += q / c;
                }
            }
            if !outside.is_empty() || !links.is_empty() {
                let h = dt / tr.substeps as f64;
                let exchange = Exchange {
                    capacity,
                    links,
                    outside,
                    t_out: tr.t_out,
                };
                th.outside_heat += relax(nodes_t, &exchange, h, tr.substeps, &mut flow);
            }
            if vertices {
                for (t, tri) in th.temperature.iter_mut().zip(&self.triangles) {
                    *t = triangle_mean(&th.vertex_temperature, tri);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> V3 {
        V3::new(x, y, z)
    }

    #[test]
    fn cotangent_weights_of_a_right_triangle_pair() {
        // the unit square split along its diagonal: the diagonal's opposite angles are
        // both 90° (weight 0), each side has one 45° angle opposite (cot = 1: λt/2)
        let vs = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)].map(|(x, y)| v(x, y, 0.0));
        let tris = [[0, 1, 2], [0, 2, 3]];
        let ip = InPlane::build(&vs, &tris, &[3.0, 6.0], &[], 2.0);
        assert_eq!(ip.capacity, vec![3.0, 1.0, 3.0, 2.0]);
        assert!(ip.outside.is_empty());
        let w = |a: u32, b: u32| ip.links.iter().find(|l| (l.0, l.1) == (a, b)).map(|l| l.2);
        for e in [(0, 1), (1, 2), (2, 3), (0, 3)] {
            assert!((w(e.0, e.1).unwrap() - 1.0).abs() < 1e-15, "{e:?}");
        }
        // cot 90° is zero to rounding: the diagonal carries (almost) nothing
        assert!(w(0, 2).is_none_or(|g| g.abs() < 1e-15));
    }

    #[test]
    fn a_fold_conducts_as_the_unfolded_strip() {
        // a square bent by 90° along x = 1 conducts as the flat one: same weights
        // vertices (i, j), i = 0..3 along x, j = 0..2 along y; bent: x > 1 goes up z
        let grid = |bend: bool| -> Vec<V3> {
            (0..2)
                .flat_map(|j| (0..3).map(move |i| (i as f64, j as f64)))
                .map(|(x, y)| {
                    if bend && x > 1.0 {
                        v(1.0, y, x - 1.0)
                    } else {
                        v(x, y, 0.0)
                    }
                })
                .collect()
        };
        let (flat, bent) = (grid(false), grid(true));
        let tris = [[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]];
        let a = InPlane::build(&flat, &tris, &[1.0; 4], &[1.0; 4], 1.0);
        let b = InPlane::build(&bent, &tris, &[1.0; 4], &[1.0; 4], 1.0);
        assert_eq!(a.links.len(), b.links.len());
        for (x, y) in a.links.iter().zip(&b.links) {
            assert_eq!((x.0, x.1), (y.0, y.1));
            assert!((x.2 - y.2).abs() < 1e-14, "{x:?} {y:?}");
        }
        assert_eq!(a.capacity, b.capacity);
    }

    #[test]
    fn relax_conserves_energy_and_decays_a_pair_as_the_explicit_scheme() {
        // two nodes C = 1, 3 J/K, w = 0.5 W/K: ΔT decays by (1 − h w (1/C1 + 1/C2)) per step
        let (c, w, h) = ([1.0, 3.0], 0.5, 0.1);
        let mut t = [400.0, 300.0];
        let mut flow = Vec::new();
        assert_eq!(
            relax(
                &mut t,
                &Exchange {
                    capacity: &c,
                    links: &[(0, 1, w)],
                    outside: &[],
                    t_out: 0.0,
                },
                h,
                10,
                &mut flow
            ),
            0.0
        );
        let want = 100.0 * (1.0 - h * w * (1.0 / 1.0 + 1.0 / 3.0)).powi(10);
        assert!(((t[0] - t[1]) - want).abs() < 1e-10, "{t:?} {want}");
        let e = c[0] * t[0] + c[1] * t[1];
        assert!((e - (400.0 + 900.0)).abs() < 1e-10, "{e}");
    }

    #[test]
    fn a_triangles_heat_goes_a_third_to_each_vertex() {
        // the unit square of two triangles, C = 3 J/K each, no links: vertex capacities
        // 2, 1, 2, 1 J/K; 3 J into triangle 0 = (0, 1, 2) gives its vertices 1 J each
        let raw = crate::mesh::generate::flat_plate(1.0, 1);
        let mut m = WallMesh::new("sq".into(), 0, &raw, 1.0, Default::default()).unwrap();
        let ip = InPlane::build(&m.ref_vertices, &m.triangles, &[3.0, 3.0], &[], 0.0);
        let cap = ip.capacity.clone();
        assert_eq!(cap.iter().sum::<f64>(), 6.0);
        m.thermal = Some(WallThermal {
            temperature: vec![300.0; 2],
            heat_received: vec![[0.0; 3]; 2],
            conduction: vec![0.0; 2],
            step_in: vec![3.0, 0.0],
            since_frame: vec![0.0; 2],
            tracked: Some(TrackedWall {
                capacity: vec![3.0, 3.0],
                outside: vec![],
                t_out: 300.0,
                substeps: 1,
                in_plane: Some(ip),
            }),
            vertex_temperature: vec![300.0; 4],
            outside_heat: 0.0,
            non_finite: None,
        });
        m.update_temperature(1e-3);
        let th = m.thermal.as_ref().unwrap();
        let tri0 = m.triangles[0];
        for (v, (t, c)) in th.vertex_temperature.iter().zip(&cap).enumerate() {
            let want = if tri0.contains(&(v as u32)) {
                300.0 + 1.0 / c
            } else {
                300.0
            };
            assert_eq!(*t, want, "vertex {v}");
        }
        for (t, tri) in m.triangles.iter().enumerate() {
            let mean = tri
                .iter()
                .map(|&v| th.vertex_temperature[v as usize])
                .sum::<f64>()
                / 3.0;
            assert!((th.temperature[t] - mean).abs() < 1e-12);
        }
        // the triangles carry the energy put in: Σ C (T − 300) = 3 J
        let e: f64 = th.temperature.iter().map(|t| 3.0 * (t - 300.0)).sum();
        assert!((e - 3.0).abs() < 1e-12, "{e}");
        assert_eq!(th.step_in, vec![0.0, 0.0]);
    }
}
