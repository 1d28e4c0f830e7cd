//! Sphere–mesh contact detection with feature ownership and one contact per flat patch
//! (DESIGN.md §2).
//!
//! Rules, applied to the raw closest points of the candidate triangles within the radius:
//! 1. a Face contact always counts; an Edge or Vertex contact only where the triangle owns
//!    that feature ([`Topology`](crate::mesh::topology::Topology));
//! 2. an Edge/Vertex contact is dropped when a triangle adjacent to the feature already has
//!    a Face contact (the face is closer; this is the convex-edge case);
//! 3. per flat patch only the closest contact is kept (coplanar neighbours, flat fans).

use super::triangle::{closest_point, Feature};
use crate::laws::V3;
use crate::mesh::wall::WallMesh;

/// One contact of a sphere with a mesh, in the mesh's reference frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    pub tri: u32,
    pub patch: u32,
    /// Closest point (reference frame).
    pub point: V3,
    /// Unit normal from the closest point towards the sphere centre (reference frame).
    pub normal: V3,
    pub dist: f64,
    pub feature: Feature,
}

/// All contacts of a sphere (`c_ref` in the mesh reference frame, radius `r`) with the
/// candidate triangles `cands`, after the rules above. Appends to `out` (cleared first);
/// `raw` is scratch space.
pub fn sphere_mesh_contacts(
    mesh: &WallMesh,
    c_ref: &V3,
    r: f64,
    cands: &[u32],
    raw: &mut Vec<WallHit>,
    out: &mut Vec<WallHit>,
) {
    raw.clear();
    out.clear();
    let r2 = r * r;
    let topo = &mesh.topo;
    for &t in cands {
        let tri = &mesh.triangles[t as usize];
        let (a, b, c) = (
            &mesh.ref_vertices[tri[0] as usize],
            &mesh.ref_vertices[tri[1] as usize],
            &mesh.ref_vertices[tri[2] as usize],
        );
        let n = &topo.normal[t as usize];
        let cl = closest_point(c_ref, a, b, c, n);
        if cl.dist_sq >= r2 {
            continue;
        }
        let owned = match cl.feature {
            Feature::Face => true,
            Feature::Edge(k) => topo.edge_active[t as usize][k as usize],
            Feature::Vertex(k) => topo.vertex_active[t as usize][k as usize],
        };
        if !owned {
            continue;
        }
        let dist = cl.dist_sq.sqrt();
        let d = c_ref - cl.point;
        let normal = if dist > 1e-12 * r {
            d / dist
        } else if (c_ref - a).dot(n) >= 0.0 {
            *n
        } else {
            -*n
        };
        raw.push(WallHit {
            tri: t,
            patch: topo.patch[t as usize],
            point: cl.point,
            normal,
            dist,
            feature: cl.feature,
        });
    }
    if raw.is_empty() {
        return;
    }
    // rule 2: drop features adjacent to a face contact
    let has_face = |t: u32| raw.iter().any(|h| h.tri == t && h.feature == Feature::Face);
    for h in raw.iter() {
        let keep = match h.feature {
            Feature::Face => true,
            Feature::Edge(k) => {
                let nb = topo.edge_neighbor[h.tri as usize][k as usize];
                !has_face(h.tri) && nb.is_none_or(|o| !has_face(o))
            }
            Feature::Vertex(k) => {
                let v = mesh.triangles[h.tri as usize][k as usize];
                !topo.fan(v).iter().any(|&o| has_face(o))
            }
        };
        if !keep {
            continue;
        }
        // rule 3: one per patch, the closest (ties: lowest triangle)
        match out.iter_mut().find(|o| o.patch == h.patch) {
            Some(o) => {
                if h.dist < o.dist || (h.dist == o.dist && h.tri < o.tri) {
                    *o = *h;
                }
            }
            None => out.push(*h),
        }
    }
}
