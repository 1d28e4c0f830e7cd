//! Random insertion of particles into a box or cylinder without initial overlaps, with
//! each other, with earlier particles and with the meshes. Deterministic for a seed
//! (PCG64 from `rand_pcg`).

use crate::case::schema::{Insertion, RadiusDistribution};
use crate::case::CaseError;
use crate::contact::triangle::closest_point;
use crate::error::{Error, Result};
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::particles::Particles;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::collections::HashMap;
use std::path::Path;

/// Attempts per particle before the insertion gives up.
const ATTEMPTS_PER_PARTICLE: usize = 2000;

/// Failed attempts in a row after which the region counts as full (a fraction of a second;
/// a region that still takes a sphere in this many tries takes it in far fewer).
const STALL_ATTEMPTS: usize = 200_000;

enum Shape {
    Box {
        lo: V3,
        hi: V3,
    },
    /// axis index, centre in the two other coordinates, radius, range along the axis
    Cyl {
        axis: usize,
        c: [f64; 2],
        r: f64,
        lo: f64,
        hi: f64,
    },
}

fn sample_radius(d: &RadiusDistribution, rng: &mut Pcg64) -> f64 {
    if let Some(c) = d.constant {
        c
    } else if let Some([lo, hi]) = d.uniform {
        if hi > lo {
            rng.gen_range(lo..hi)
        } else {
            lo
        }
    } else if let Some(list) = &d.discrete {
        let total: f64 = list.iter().map(|p| p[1]).sum();
        let mut u = rng.gen::<f64>() * total;
        for p in list {
            if u < p[1] {
                return p[0];
            }
            u -= p[1];
        }
        list.last().map(|p| p[0]).unwrap_or(0.0)
    } else {
        0.0
    }
}

/// The smallest and largest radius the distribution can draw (m; (0, 0) for none).
fn radius_bounds(d: &RadiusDistribution) -> (f64, f64) {
    if let Some(c) = d.constant {
        (c, c)
    } else if let Some([lo, hi]) = d.uniform {
        (lo, hi)
    } else if let Some(list) = &d.discrete {
        list.iter().fold((f64::INFINITY, 0.0), |(lo, hi), p| {
            (lo.min(p[0]), hi.max(p[0]))
        })
    } else {
        (0.0, 0.0)
    }
}

impl Shape {
    /// Volume of the region (m³).
    fn volume(&self) -> f64 {
        match self {
            Shape::Box { lo, hi } => (hi - lo).iter().map(|e| e.max(0.0)).product(),
            Shape::Cyl { r, lo, hi, .. } => std::f64::consts::PI * r * r * (hi - lo).max(0.0),
        }
    }
}

/// The triangle closest to the sphere (centre `x`, radius `r`) among those it overlaps,
/// over all meshes at their current pose: `(mesh, triangle, distance)`, or `None` when the
/// sphere touches no mesh. `cands` is scratch space.
pub fn closest_mesh_triangle(
    meshes: &[WallMesh],
    x: &V3,
    r: f64,
    cands: &mut Vec<u32>,
) -> Option<(usize, u32, f64)> {
    let mut best: Option<(usize, u32, f64)> = None;
    for (k, m) in meshes.iter().enumerate() {
        cands.clear();
        let c_ref = m.pose.inverse_apply(x);
        m.candidates(&c_ref, r, cands);
        for &t in cands.iter() {
            let tri = &m.triangles[t as usize];
            let cl = closest_point(
                &c_ref,
                &m.ref_vertices[tri[0] as usize],
                &m.ref_vertices[tri[1] as usize],
                &m.ref_vertices[tri[2] as usize],
                &m.topo.normal[t as usize],
            );
            if cl.dist_sq < r * r && best.is_none_or(|(_, _, d)| cl.dist_sq.sqrt() < d) {
                best = Some((k, t, cl.dist_sq.sqrt()));
            }
        }
    }
    best
}

/// Positions and radii of the inserted particles.
pub fn insert(
    ins: &Insertion,
    k: usize,
    file: &Path,
    existing: &Particles,
    meshes: &[WallMesh],
) -> Result<Vec<(V3, f64)>> {
    let key = |s: &str| format!("insertion[{k}].{s}");
    let shape = match (&ins.region.box_, &ins.region.cylinder) {
        (Some(b), None) => Shape::Box {
            lo: V3::from(b.min),
            hi: V3::from(b.max),
        },
        (None, Some(c)) => {
            let axis = match c.axis.as_str() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                other => {
                    return Err(Error::Case(CaseError::invalid(
                        file,
                        key("region.cylinder.axis"),
                        format!("must be \"x\", \"y\" or \"z\", found \"{other}\""),
                    )))
                }
            };
            Shape::Cyl {
                axis,
                c: c.center,
                r: c.radius,
                lo: c.zmin,
                hi: c.zmax,
            }
        }
        _ => {
            return Err(Error::Case(CaseError::invalid(
                file,
                key("region"),
                "give exactly one of `box` or `cylinder`".to_string(),
            )))
        }
    };
    let (r_min, r_max) = radius_bounds(&ins.radius);
    let r_big = r_max.max(existing.radius.iter().cloned().fold(0.0, f64::max));
    if !(r_big > 0.0) {
        return Err(Error::Case(CaseError::invalid(
            file,
            key("radius"),
            "radii must be positive".to_string(),
        )));
    }
    // a count whose spheres cannot fit by volume alone (however packed: their volume is at
    // most the region's) is refused at once, before the attempts (which would take hours
    // for a mistyped count) and before any memory is reserved for it
    let (least, room) = (
        ins.count as f64 * 4.0 / 3.0 * std::f64::consts::PI * r_min.powi(3),
        shape.volume(),
    );
    if least > room {
        return Err(Error::Case(CaseError::invalid(
            file,
            key("count"),
            format!(
                "{} spheres of radius at least {r_min:.3e} m have a volume of at least {least:.3e} m³, more than the region's {room:.3e} m³; lower the count or enlarge the region (random insertion fills about a third of a region)",
                ins.count
            ),
        )));
    }
    let h = 2.0 * r_big;
    let cell = |p: &V3| {
        (
            (p.x / h).floor() as i64,
            (p.y / h).floor() as i64,
            (p.z / h).floor() as i64,
        )
    };
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    let mut all: Vec<(V3, f64)> = Vec::new();
    for i in 0..existing.len() {
        all.push((existing.x[i], existing.radius[i]));
        grid.entry(cell(&existing.x[i]))
            .or_default()
            .push(all.len() - 1);
    }
    let mut rng = Pcg64::seed_from_u64(ins.seed.unwrap_or(1));
    let mut placed = Vec::with_capacity(ins.count);
    let mut cands = Vec::new();
    let (mut attempts, mut last_placed) = (0usize, 0usize);
    while placed.len() < ins.count {
        if attempts > ATTEMPTS_PER_PARTICLE * ins.count.max(1)
            || attempts - last_placed > STALL_ATTEMPTS
        {
            return Err(Error::Case(CaseError::invalid(
                file,
                key("count"),
                format!("only {} of {} particles fit into the region without overlaps; enlarge the region or lower the count", placed.len(), ins.count),
            )));
        }
        attempts += 1;
        let r = sample_radius(&ins.radius, &mut rng);
        let x = match &shape {
            Shape::Box { lo, hi } => {
                let mut p = V3::zeros();
                for a in 0..3 {
                    let (l, u) = (lo[a] + r, hi[a] - r);
                    if u < l {
                        return Err(Error::Case(CaseError::invalid(
                            file,
                            key("region.box"),
                            format!(
                                "the box is thinner than a particle diameter {:.3e} m",
                                2.0 * r
                            ),
                        )));
                    }
                    p[a] = if u > l { rng.gen_range(l..u) } else { l };
                }
                p
            }
            Shape::Cyl {
                axis,
                c,
                r: rc,
                lo,
                hi,
            } => {
                let (rr, l, u) = (rc - r, lo + r, hi - r);
                if rr < 0.0 || u < l {
                    return Err(Error::Case(CaseError::invalid(
                        file,
                        key("region.cylinder"),
                        format!(
                            "the cylinder is smaller than a particle diameter {:.3e} m",
                            2.0 * r
                        ),
                    )));
                }
                // uniform in the disc by rejection
                let (a, b) = loop {
                    let a: f64 = rng.gen_range(-1.0..1.0);
                    let b: f64 = rng.gen_range(-1.0..1.0);
                    if a * a + b * b <= 1.0 {
                        break (a * rr, b * rr);
                    }
                };
                let z = if u > l { rng.gen_range(l..u) } else { l };
                let (i1, i2) = match axis {
                    0 => (1, 2),
                    1 => (0, 2),
                    _ => (0, 1),
                };
                let mut p = V3::zeros();
                p[*axis] = z;
                p[i1] = c[0] + a;
                p[i2] = c[1] + b;
                p
            }
        };
        // overlap with particles
        let (cx, cy, cz) = cell(&x);
        let mut free = true;
        'scan: for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = grid.get(&(cx + dx, cy + dy, cz + dz)) {
                        for &o in list {
                            let (xo, ro) = all[o];
                            if (x - xo).norm() < r + ro {
                                free = false;
                                break 'scan;
                            }
                        }
                    }
                }
            }
        }
        if !free {
            continue;
        }
        if closest_mesh_triangle(meshes, &x, r, &mut cands).is_some() {
            continue;
        }
        all.push((x, r));
        grid.entry(cell(&x)).or_default().push(all.len() - 1);
        placed.push((x, r));
        last_placed = attempts;
    }
    Ok(placed)
}
