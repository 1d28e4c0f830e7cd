//! Mesh topology for "one contact per smooth patch" (docs/physics.md#mesh-contacts).
//!
//! Per triangle: which of its edges and vertices are *active* (owned). A shared edge whose
//! two triangles are coplanar is active in none; a shared non-coplanar edge in exactly one
//! (the lower triangle index); an open edge in its triangle. A vertex is active in one
//! triangle of its fan (the lowest index), and only if one of its edges is non-coplanar or
//! open. Coplanar neighbours are joined into flat *patches* (union–find); a particle gets
//! at most one contact per patch, and the contact history is keyed by the patch, so it goes
//! with the contact across coplanar neighbours.

use crate::laws::V3;
use std::collections::HashMap;

/// Per-triangle geometry and connectivity of a mesh in its reference pose, with the active edges and vertices and the flat patches that make one contact per smooth patch.
#[derive(Debug, Clone)]
pub struct Topology {
    /// Unit normal per triangle (from the winding; triangles are two-sided).
    pub normal: Vec<V3>,
    /// Area per triangle (m²).
    pub area: Vec<f64>,
    /// Centroid per triangle (m).
    pub centroid: Vec<V3>,
    /// Largest distance of a vertex from the centroid: every point of the triangle lies in
    /// this sphere about the centroid (m).
    pub bound_radius: Vec<f64>,
    /// Neighbour across edge k = (v_k, v_{k+1}) when the edge is shared by exactly two triangles.
    pub edge_neighbor: Vec<[Option<u32>; 3]>,
    /// Whether edge k of the triangle is active (owned by it: open, or shared with a non-coplanar neighbour of higher index).
    pub edge_active: Vec<[bool; 3]>,
    /// Whether vertex k of the triangle is active (owned by it: lowest index of the fan, and at a non-coplanar or open edge).
    pub vertex_active: Vec<[bool; 3]>,
    /// Flat patch of each triangle.
    pub patch: Vec<u32>,
    /// Triangles around each vertex (CSR).
    pub vertex_tris_start: Vec<u32>,
    /// Triangle indices of all fans, concatenated; vertex v's fan is `vertex_tris[vertex_tris_start[v]..vertex_tris_start[v + 1]]` (see [`Topology::fan`]).
    pub vertex_tris: Vec<u32>,
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let p = parent[parent[a as usize] as usize];
        parent[a as usize] = p;
        a = p;
    }
    a
}

impl Topology {
    /// `coplanar_deg`: normals within this angle (either orientation) are coplanar.
    pub fn build(vertices: &[V3], triangles: &[[u32; 3]], coplanar_deg: f64) -> Topology {
        let nt = triangles.len();
        let g = TriangleGeometry::of(vertices, triangles);
        let edges = EdgeClasses::of(triangles, &g.normal, coplanar_deg.to_radians().cos());
        let (vertex_tris_start, vertex_tris) = vertex_fans(vertices.len(), triangles);
        let vertex_active = vertex_owners(triangles, &edges.flat, &vertex_tris_start, &vertex_tris);
        let mut parent = edges.parent;
        let patch: Vec<u32> = (0..nt as u32).map(|t| find(&mut parent, t)).collect();
        Topology {
            normal: g.normal,
            area: g.area,
            centroid: g.centroid,
            bound_radius: g.bound_radius,
            edge_neighbor: edges.neighbor,
            edge_active: edges.active,
            vertex_active,
            patch,
            vertex_tris_start,
            vertex_tris,
        }
    }

    /// Triangles sharing vertex `v`.
    #[inline]
    pub fn fan(&self, v: u32) -> &[u32] {
        &self.vertex_tris[self.vertex_tris_start[v as usize] as usize
            ..self.vertex_tris_start[v as usize + 1] as usize]
    }

    /// Number of distinct flat patches.
    pub fn patch_count(&self) -> usize {
        let mut p = self.patch.clone();
        p.sort_unstable();
        p.dedup();
        p.len()
    }
}

/// Per triangle: unit normal (zero for a degenerate one), area, centroid and the radius
/// of the sphere about the centroid that holds it.
struct TriangleGeometry {
    normal: Vec<V3>,
    area: Vec<f64>,
    centroid: Vec<V3>,
    bound_radius: Vec<f64>,
}

impl TriangleGeometry {
    fn of(vertices: &[V3], triangles: &[[u32; 3]]) -> Self {
        let nt = triangles.len();
        let mut g = TriangleGeometry {
            normal: Vec::with_capacity(nt),
            area: Vec::with_capacity(nt),
            centroid: Vec::with_capacity(nt),
            bound_radius: Vec::with_capacity(nt),
        };
        for t in triangles {
            let (a, b, c) = (
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            let cr = (b - a).cross(&(c - a));
            let len = cr.norm();
            g.area.push(0.5 * len);
            g.normal
                .push(if len > 0.0 { cr / len } else { V3::zeros() });
            let m = (a + b + c) / 3.0;
            g.centroid.push(m);
            // widened by a relative 1e-12 so that rounding never rejects a point inside
            g.bound_radius
                .push((a - m).norm().max((b - m).norm()).max((c - m).norm()) * (1.0 + 1e-12));
        }
        g
    }
}

/// What the edges say, per triangle and local edge `k` (from corner `k` to `k + 1`).
struct EdgeClasses {
    /// The other triangle of a manifold edge.
    neighbor: Vec<[Option<u32>; 3]>,
    /// The edge is a feature (open, non-manifold or not flat) and this triangle, the
    /// lowest on it, owns it.
    active: Vec<[bool; 3]>,
    /// Every triangle on the edge is coplanar with this one.
    flat: Vec<[bool; 3]>,
    /// Union-find over the triangles joined by flat edges (the patches).
    parent: Vec<u32>,
}

impl EdgeClasses {
    /// The edges in (min, max) vertex order, each classified once: flat when every
    /// triangle on it has `|n · n_0| ≥ cos_tol`, else owned by its lowest triangle.
    fn of(triangles: &[[u32; 3]], normal: &[V3], cos_tol: f64) -> Self {
        let nt = triangles.len();
        // edges: (min, max) vertex → (triangle, local edge)
        let mut edges: HashMap<(u32, u32), Vec<(u32, u8)>> = HashMap::with_capacity(nt * 2);
        for (ti, t) in triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edges
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push((ti as u32, k as u8));
            }
        }
        let coplanar =
            |a: u32, b: u32| normal[a as usize].dot(&normal[b as usize]).abs() >= cos_tol;
        let mut c = EdgeClasses {
            neighbor: vec![[None; 3]; nt],
            active: vec![[false; 3]; nt],
            flat: vec![[false; 3]; nt],
            parent: (0..nt as u32).collect(),
        };
        let mut keys: Vec<&(u32, u32)> = edges.keys().collect();
        keys.sort_unstable();
        for key in keys {
            let list = &edges[key];
            if list.len() == 2 {
                let ((t0, k0), (t1, k1)) = (list[0], list[1]);
                c.neighbor[t0 as usize][k0 as usize] = Some(t1);
                c.neighbor[t1 as usize][k1 as usize] = Some(t0);
            }
            let all_flat = list.len() >= 2 && list.iter().all(|&(t, _)| coplanar(t, list[0].0));
            if all_flat {
                for &(t, k) in list {
                    c.flat[t as usize][k as usize] = true;
                    let (ra, rb) = (find(&mut c.parent, t), find(&mut c.parent, list[0].0));
                    if ra != rb {
                        let (lo, hi) = (ra.min(rb), ra.max(rb));
                        c.parent[hi as usize] = lo;
                    }
                }
            } else {
                let &(owner, k) = list.iter().min().expect("edge has a triangle");
                c.active[owner as usize][k as usize] = true;
            }
        }
        c
    }
}

/// The triangles around each vertex, in triangle order: vertex `v`'s fan is
/// `tris[start[v]..start[v + 1]]`.
fn vertex_fans(nv: usize, triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut count = vec![0u32; nv + 1];
    for t in triangles {
        for &v in t {
            count[v as usize + 1] += 1;
        }
    }
    for i in 0..nv {
        count[i + 1] += count[i];
    }
    let start = count.clone();
    let mut fill = count;
    let mut tris = vec![0u32; 3 * triangles.len()];
    for (ti, t) in triangles.iter().enumerate() {
        for &v in t {
            tris[fill[v as usize] as usize] = ti as u32;
            fill[v as usize] += 1;
        }
    }
    (start, tris)
}

/// Per triangle and corner, whether it owns the vertex as a feature: a vertex with a
/// non-flat edge in its fan is owned once, by the lowest triangle around it.
fn vertex_owners(
    triangles: &[[u32; 3]],
    edge_flat: &[[bool; 3]],
    start: &[u32],
    tris: &[u32],
) -> Vec<[bool; 3]> {
    let mut vertex_active = vec![[false; 3]; triangles.len()];
    for v in 0..start.len() - 1 {
        let fan = &tris[start[v] as usize..start[v + 1] as usize];
        if fan.is_empty() {
            continue;
        }
        let sharp = fan.iter().any(|&t| {
            let tri = &triangles[t as usize];
            (0..3).any(|k| {
                let touches = tri[k] as usize == v || tri[(k + 1) % 3] as usize == v;
                touches && !edge_flat[t as usize][k]
            })
        });
        if sharp {
            let owner = *fan.iter().min().expect("non-empty fan");
            let tri = &triangles[owner as usize];
            for k in 0..3 {
                if tri[k] as usize == v {
                    vertex_active[owner as usize][k] = true;
                }
            }
        }
    }
    vertex_active
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> (Vec<V3>, Vec<[u32; 3]>) {
        let mut v = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                v.push(V3::new(i as f64, j as f64, 0.0));
            }
        }
        let mut t = Vec::new();
        let id = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                t.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                t.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        (v, t)
    }

    #[test]
    fn flat_grid_is_one_patch_with_only_boundary_features() {
        let n = 4;
        let (v, t) = grid(n);
        let topo = Topology::build(&v, &t, 0.25);
        assert_eq!(topo.patch_count(), 1);
        let active_edges: usize = topo
            .edge_active
            .iter()
            .map(|e| e.iter().filter(|&&a| a).count())
            .sum();
        assert_eq!(
            active_edges,
            4 * n,
            "only the open boundary edges are active"
        );
        // interior vertices are inactive; boundary vertices (4n of them) are active once
        let active_vertices: usize = topo
            .vertex_active
            .iter()
            .map(|e| e.iter().filter(|&&a| a).count())
            .sum();
        assert_eq!(active_vertices, 4 * n);
    }

    #[test]
    fn ridge_edge_is_owned_once() {
        // two triangles folded at 90° along the x axis
        let v = vec![
            V3::new(0.0, 0.0, 0.0),
            V3::new(1.0, 0.0, 0.0),
            V3::new(0.5, 1.0, 0.0),
            V3::new(0.5, 0.0, 1.0),
        ];
        let t = vec![[0, 1, 2], [1, 0, 3]];
        let topo = Topology::build(&v, &t, 0.25);
        assert_eq!(topo.patch_count(), 2);
        assert!(topo.edge_active[0][0]);
        assert!(!topo.edge_active[1][0]);
    }
}
