//! Sphere–mesh contact detection with feature ownership and one contact per flat patch
//! (docs/physics.md#mesh-contacts).
//!
//! Rules, applied to the raw closest points of the candidate triangles within the radius:
//! 1. a Face contact always counts; an Edge or Vertex contact only where the triangle owns
//!    that feature ([`Topology`](crate::mesh::topology::Topology));
//! 2. an Edge/Vertex contact is dropped when a triangle adjacent to the feature already has
//!    a Face contact, or any closer contact (the edge or vertex point is then not a local
//!    minimum of the distance to the surface: near a convex edge, the neighbour's nearest
//!    point lies elsewhere; this is the convex-edge case);
//! 3. per flat patch only the closest contact is kept (coplanar neighbours, flat fans);
//! 4. a patch that has no contact after rules 1–3 but whose closest point is an Edge or
//!    Vertex that *no* triangle owns (all its triangles coplanar within the tolerance, yet
//!    not exactly flat: the apex of a nearly flat fan, a ridge of 0.1°) gets that contact.
//!    Without rule 4 a sphere resting on such a feature would feel nothing and sink
//!    through the wall.

use super::triangle::{closest_point, Feature};
use crate::laws::V3;
use crate::mesh::wall::WallMesh;

/// One contact of a sphere with a mesh, in the mesh's reference frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Index of the triangle touched.
    pub tri: u32,
    /// Flat patch of the triangle (one contact per patch).
    pub patch: u32,
    /// Closest point (reference frame).
    pub point: V3,
    /// Unit normal from the closest point towards the sphere centre (reference frame).
    pub normal: V3,
    /// Distance from the closest point to the sphere centre (m).
    pub dist: f64,
    /// The feature of the triangle the closest point lies on.
    pub feature: Feature,
    /// The triangle owns the feature (always true for a Face and in the output).
    pub owned: bool,
}

/// No triangle owns this Edge/Vertex feature of triangle `t`: every triangle around it is
/// coplanar with its neighbours (the ownership rules of docs/physics.md#mesh-contacts).
fn unowned(mesh: &WallMesh, t: u32, feature: Feature) -> bool {
    let topo = &mesh.topo;
    let tri = &mesh.triangles[t as usize];
    match feature {
        Feature::Face => false,
        Feature::Edge(k) => {
            let (a, b) = (tri[k as usize], tri[(k as usize + 1) % 3]);
            topo.fan(a).iter().all(|&o| {
                let ot = &mesh.triangles[o as usize];
                (0..3).all(|e| {
                    let (p, q) = (ot[e], ot[(e + 1) % 3]);
                    let same = (p == a && q == b) || (p == b && q == a);
                    !(same && topo.edge_active[o as usize][e])
                })
            })
        }
        Feature::Vertex(k) => {
            let v = tri[k as usize];
            topo.fan(v).iter().all(|&o| {
                let ot = &mesh.triangles[o as usize];
                (0..3).all(|e| !(ot[e] == v && topo.vertex_active[o as usize][e]))
            })
        }
    }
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
    for &t in cands {
        if let Some(h) = raw_hit(mesh, c_ref, r, t) {
            raw.push(h);
        }
    }
    if raw.is_empty() {
        return;
    }
    keep_owned(mesh, r, raw, out);
    keep_unowned(mesh, raw, out);
}

/// The closest point of triangle `t` to the sphere (`c_ref`, radius `r`) if it lies
/// within the radius, before the rules: its feature, whether `t` owns it, the distance
/// `d = |c − p|` and the normal `(c − p)/d` (for a centre on the triangle, `d ≤ 10⁻¹² r`,
/// the face normal on the centre's side).
#[inline]
fn raw_hit(mesh: &WallMesh, c_ref: &V3, r: f64, t: u32) -> Option<WallHit> {
    let r2 = r * r;
    let topo = &mesh.topo;
    // exact rejections before the closest point: the triangle lies inside its bounding
    // sphere and in its plane, so if either is out of reach the triangle is too
    let to_c = c_ref - topo.centroid[t as usize];
    let reach = r + topo.bound_radius[t as usize];
    if to_c.norm_squared() >= reach * reach {
        return None;
    }
    let h = to_c.dot(&topo.normal[t as usize]);
    if h * h >= r2 * (1.0 + 1e-12) {
        return None;
    }
    let tri = &mesh.triangles[t as usize];
    let (a, b, c) = (
        &mesh.ref_vertices[tri[0] as usize],
        &mesh.ref_vertices[tri[1] as usize],
        &mesh.ref_vertices[tri[2] as usize],
    );
    let n = &topo.normal[t as usize];
    let cl = closest_point(c_ref, a, b, c, n);
    if cl.dist_sq >= r2 {
        return None;
    }
    let owned = match cl.feature {
        Feature::Face => true,
        Feature::Edge(k) => topo.edge_active[t as usize][k as usize],
        Feature::Vertex(k) => topo.vertex_active[t as usize][k as usize],
    };
    let dist = cl.dist_sq.sqrt();
    let d = c_ref - cl.point;
    let normal = if dist > 1e-12 * r {
        d / dist
    } else if (c_ref - a).dot(n) >= 0.0 {
        *n
    } else {
        -*n
    };
    Some(WallHit {
        tri: t,
        patch: topo.patch[t as usize],
        point: cl.point,
        normal,
        dist,
        feature: cl.feature,
        owned,
    })
}

/// Rules 2 and 3 over the owned hits of `raw` (sphere radius `r`): an Edge or Vertex hit
/// is dropped when a triangle adjacent to its feature has a Face hit or a hit closer by
/// more than `10⁻¹² r` (the distances of one shared point seen from two triangles differ
/// by rounding only); of the rest, the closest of each patch is kept in `out`.
#[inline]
fn keep_owned(mesh: &WallMesh, r: f64, raw: &[WallHit], out: &mut Vec<WallHit>) {
    let topo = &mesh.topo;
    let eps = 1e-12 * r;
    let beaten = |t: u32, d: f64| {
        raw.iter()
            .any(|h| h.tri == t && (h.feature == Feature::Face || h.dist < d - eps))
    };
    for h in raw.iter().filter(|h| h.owned) {
        let keep = match h.feature {
            Feature::Face => true,
            Feature::Edge(k) => {
                let nb = topo.edge_neighbor[h.tri as usize][k as usize];
                nb.is_none_or(|o| !beaten(o, h.dist))
            }
            Feature::Vertex(k) => {
                let v = mesh.triangles[h.tri as usize][k as usize];
                !topo.fan(v).iter().any(|&o| beaten(o, h.dist))
            }
        };
        if keep {
            keep_closest(out, 0, *h);
        }
    }
}

/// Rule 4: for each patch that has no contact in `out` after rules 2 and 3, the closest of
/// its hits on a feature that no triangle owns is appended to `out`, as owned.
#[inline]
fn keep_unowned(mesh: &WallMesh, raw: &[WallHit], out: &mut Vec<WallHit>) {
    let first_fallback = out.len();
    for h in raw.iter().filter(|h| !h.owned) {
        if out[..first_fallback].iter().any(|o| o.patch == h.patch) {
            continue;
        }
        if !unowned(mesh, h.tri, h.feature) {
            continue;
        }
        keep_closest(out, first_fallback, WallHit { owned: true, ..*h });
    }
}

/// Keep `h` in `out[from..]` if it is the closest contact of its patch so far (ties: the
/// lowest triangle).
fn keep_closest(out: &mut Vec<WallHit>, from: usize, h: WallHit) {
    match out[from..].iter_mut().find(|o| o.patch == h.patch) {
        Some(o) => {
            if h.dist < o.dist || (h.dist == o.dist && h.tri < o.tri) {
                *o = h;
            }
        }
        None => out.push(h),
    }
}
