//! Random insertion of particles into a box or cylinder without initial overlaps, with
//! each other, with earlier particles and with the meshes. Deterministic for a seed
//! (PCG64 from `rand_pcg`).

use crate::case::schema::{Fill, Insertion, RadiusDistribution};
use crate::case::CaseError;
use crate::contact::triangle::closest_point;
use crate::error::{Error, Result};
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::particles::Particles;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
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
pub(crate) fn radius_bounds(d: &RadiusDistribution) -> (f64, f64) {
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

impl Shape {
    /// The region's bounding box.
    fn bounds(&self) -> (V3, V3) {
        match self {
            Shape::Box { lo, hi } => (*lo, *hi),
            Shape::Cyl { axis, c, r, lo, hi } => {
                let (i1, i2) = other_axes(*axis);
                let (mut a, mut b) = (V3::zeros(), V3::zeros());
                (a[*axis], b[*axis]) = (*lo, *hi);
                (a[i1], b[i1]) = (c[0] - r, c[0] + r);
                (a[i2], b[i2]) = (c[1] - r, c[1] + r);
                (a, b)
            }
        }
    }
}

impl Shape {
    /// A uniform random centre for a sphere of radius `r` wholly inside the region (in a
    /// cylinder: uniform in the disc by rejection, then along the axis); None when the
    /// region is smaller than the sphere.
    fn sample_centre(&self, r: f64, rng: &mut Pcg64) -> Option<V3> {
        match self {
            Shape::Box { lo, hi } => {
                let mut p = V3::zeros();
                for a in 0..3 {
                    let (l, u) = (lo[a] + r, hi[a] - r);
                    if u < l {
                        return None;
                    }
                    p[a] = if u > l { rng.gen_range(l..u) } else { l };
                }
                Some(p)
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
                    return None;
                }
                let (a, b) = loop {
                    let a: f64 = rng.gen_range(-1.0..1.0);
                    let b: f64 = rng.gen_range(-1.0..1.0);
                    if a * a + b * b <= 1.0 {
                        break (a * rr, b * rr);
                    }
                };
                let z = if u > l { rng.gen_range(l..u) } else { l };
                let (i1, i2) = other_axes(*axis);
                let mut p = V3::zeros();
                p[*axis] = z;
                p[i1] = c[0] + a;
                p[i2] = c[1] + b;
                Some(p)
            }
        }
    }

    /// The case key of the region and the start of the message when a sphere does not
    /// fit into it.
    fn too_small(&self) -> (&'static str, &'static str) {
        match self {
            Shape::Box { .. } => ("region.box", "the box is thinner than"),
            Shape::Cyl { .. } => ("region.cylinder", "the cylinder is smaller than"),
        }
    }
}

/// The two axes other than `axis`, in increasing order.
fn other_axes(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

/// Most cells a [`CellGrid`] allocates per sphere it can hold (a region far larger than
/// its spheres gets coarser cells instead of a huge, empty grid).
const CELLS_PER_SPHERE: f64 = 8.0;

/// A uniform grid of cells at least `2 r_max` wide over a box grown by one cell, holding
/// sphere indices as linked lists (`head` per cell, `next` per sphere): every sphere that
/// can overlap a sphere centred in the box lies in the 27 cells around its centre.
struct CellGrid {
    lo: V3,
    h: f64,
    n: [usize; 3],
    head: Vec<u32>,
    next: Vec<u32>,
}

impl CellGrid {
    const EMPTY: u32 = u32::MAX;

    fn new(lo: V3, hi: V3, min_cell: f64, capacity: usize) -> Self {
        let span = hi - lo;
        let cells_for = |h: f64| -> f64 { (0..3).map(|a| (span[a] / h).floor() + 3.0).product() };
        let budget = CELLS_PER_SPHERE * capacity.max(1) as f64 + 1e5;
        let mut h = min_cell;
        // (bounded: a region is finite, validated inside the domain)
        for _ in 0..400 {
            if cells_for(h) <= budget {
                break;
            }
            h *= 1.25;
        }
        let n = [0, 1, 2].map(|a| (span[a] / h).floor() as usize + 3);
        CellGrid {
            lo: lo - V3::repeat(h),
            h,
            n,
            head: vec![Self::EMPTY; n[0] * n[1] * n[2]],
            next: Vec::with_capacity(capacity),
        }
    }

    /// The cell of `p` by axis, if `p` is in the grid.
    fn cell(&self, p: &V3) -> Option<[usize; 3]> {
        let mut c = [0; 3];
        for a in 0..3 {
            let f = ((p[a] - self.lo[a]) / self.h).floor();
            if !(f >= 0.0 && f < self.n[a] as f64) {
                return None;
            }
            c[a] = f as usize;
        }
        Some(c)
    }

    fn covers(&self, p: &V3) -> bool {
        self.cell(p).is_some()
    }

    fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.n[1] + c[1]) * self.n[0] + c[0]
    }

    /// Add sphere `k` (the next index: spheres are pushed in order) centred at `p` (a
    /// sphere outside the grid is numbered but never found).
    fn push(&mut self, p: &V3, k: usize) {
        debug_assert_eq!(k, self.next.len());
        match self.cell(p) {
            Some(c) => {
                let i = self.index(c);
                self.next.push(self.head[i]);
                self.head[i] = k as u32;
            }
            None => self.next.push(Self::EMPTY),
        }
    }

    /// Whether `hit` holds for a sphere in the 27 cells around `p` (a point inside the box).
    fn any_near(&self, p: &V3, mut hit: impl FnMut(usize) -> bool) -> bool {
        let Some(c) = self.cell(p) else {
            return false;
        };
        let range = |a: usize| c[a].saturating_sub(1)..=(c[a] + 1).min(self.n[a] - 1);
        for z in range(2) {
            for y in range(1) {
                for x in range(0) {
                    let mut k = self.head[self.index([x, y, z])];
                    while k != Self::EMPTY {
                        if hit(k as usize) {
                            return true;
                        }
                        k = self.next[k as usize];
                    }
                }
            }
        }
        false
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

/// Spacing of the lattice fill, in diameters of the largest sphere.
const LATTICE_SPACING: f64 = 1.05;

/// Largest jitter of a lattice site along each axis, in diameters of the largest sphere:
/// `LATTICE_SPACING − 2 LATTICE_JITTER = 1`, so jittered neighbours never overlap.
const LATTICE_JITTER: f64 = 0.025;

/// The lattice fill's site spacing and the margin of its outermost sites from the region's
/// faces, for spheres of radius at most `r_max` (m).
pub fn lattice_pitch(r_max: f64) -> (f64, f64) {
    (
        LATTICE_SPACING * 2.0 * r_max,
        r_max + LATTICE_JITTER * 2.0 * r_max,
    )
}

/// What a new sphere must not touch: the particles near the region (with a grid of them)
/// and the meshes.
struct Occupied<'a> {
    /// The cells of the particles in `all`.
    grid: CellGrid,
    /// Positions (m) and radii (m) of the particles near the region.
    all: Vec<(V3, f64)>,
    /// The wall meshes.
    meshes: &'a [WallMesh],
}

impl<'a> Occupied<'a> {
    /// The existing particles near `shape` (within a cell of `2 r_big`: a particle farther
    /// from the region cannot touch a sphere inside it) and the meshes, with room for
    /// `count` more particles.
    fn near(
        shape: &Shape,
        r_big: f64,
        count: usize,
        existing: &Particles,
        meshes: &'a [WallMesh],
    ) -> Self {
        let (blo, bhi) = shape.bounds();
        let mut occupied = Occupied {
            grid: CellGrid::new(blo, bhi, 2.0 * r_big, count + existing.len()),
            all: Vec::with_capacity(existing.len() + count),
            meshes,
        };
        for i in 0..existing.len() {
            if occupied.grid.covers(&existing.x[i]) {
                occupied.add(existing.x[i], existing.radius[i]);
            }
        }
        occupied
    }

    /// A sphere at `x` of radius `r` overlaps a particle or a mesh (`cands`: scratch).
    fn touches(&self, x: &V3, r: f64, cands: &mut Vec<u32>) -> bool {
        self.grid.any_near(x, |o| {
            let (xo, ro) = self.all[o];
            (x - xo).norm() < r + ro
        }) || closest_mesh_triangle(self.meshes, x, r, cands).is_some()
    }

    /// A particle at `x` of radius `r` is there from now on.
    fn add(&mut self, x: V3, r: f64) {
        self.all.push((x, r));
        self.grid.push(&x, self.all.len() - 1);
    }
}

/// Fill `shape` on a simple cubic lattice of spacing `LATTICE_SPACING · 2 r_max`, each site
/// moved by a uniform jitter of at most `LATTICE_JITTER · 2 r_max` per axis and given a
/// radius of the distribution. The layers go up the lattice axis nearest to `up` (against
/// gravity), so the lowest layers fill first; a site whose sphere would touch an earlier
/// particle or a mesh (`occupied`) is skipped. Sites never overlap each other, so the
/// cost is one check per site: no attempts that fail as the region fills.
fn lattice(
    ins: &Insertion,
    shape: &Shape,
    r_max: f64,
    occupied: &Occupied,
    up: V3,
    rng: &mut Pcg64,
    fit: impl Fn(usize, f64) -> Error,
) -> Result<Vec<(V3, f64)>> {
    let (d, margin) = lattice_pitch(r_max);
    let a = LATTICE_JITTER * 2.0 * r_max;
    let (lo, hi) = shape.bounds();
    let up_axis = (0..3).fold(2, |b, k| if up[k].abs() > up[b].abs() { k } else { b });
    let downward = up[up_axis] < 0.0;
    let (i1, i2) = other_axes(up_axis);
    // the sites along an axis: lo + margin + i d ≤ hi − margin
    let sites = |k: usize| -> usize {
        let span = hi[k] - lo[k] - 2.0 * margin;
        if span >= 0.0 {
            (span / d).floor() as usize + 1
        } else {
            0
        }
    };
    let (nu, n1, n2) = (sites(up_axis), sites(i1), sites(i2));
    let inside = |p: &V3| match shape {
        Shape::Box { .. } => true,
        Shape::Cyl { axis, c, r, .. } => {
            let (j1, j2) = other_axes(*axis);
            let (e1, e2) = (p[j1] - c[0], p[j2] - c[1]);
            (e1 * e1 + e2 * e2).sqrt() <= r - margin
        }
    };
    let mut placed = Vec::with_capacity(ins.count);
    let mut cands = Vec::new();
    for layer in 0..nu {
        // layers from the face that gravity points to
        let height = if downward {
            hi[up_axis] - margin - layer as f64 * d
        } else {
            lo[up_axis] + margin + layer as f64 * d
        };
        for j2 in 0..n2 {
            for j1 in 0..n1 {
                if placed.len() == ins.count {
                    return Ok(placed);
                }
                let mut p = V3::zeros();
                p[up_axis] = height;
                p[i1] = lo[i1] + margin + j1 as f64 * d;
                p[i2] = lo[i2] + margin + j2 as f64 * d;
                if !inside(&p) {
                    continue;
                }
                let r = sample_radius(&ins.radius, rng);
                for k in 0..3 {
                    p[k] += rng.gen_range(-a..=a);
                }
                if occupied.touches(&p, r, &mut cands) {
                    continue;
                }
                placed.push((p, r));
            }
        }
    }
    if placed.len() == ins.count {
        Ok(placed)
    } else {
        Err(fit(placed.len(), d))
    }
}

/// The region of insertion `k` (`file`: the case, named in the errors).
fn region(ins: &Insertion, k: usize, file: &Path) -> Result<Shape> {
    let key = |s: &str| format!("insertion[{k}].{s}");
    match (&ins.region.box_, &ins.region.cylinder) {
        (Some(b), None) => Ok(Shape::Box {
            lo: V3::from(b.min),
            hi: V3::from(b.max),
        }),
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
            Ok(Shape::Cyl {
                axis,
                c: c.center,
                r: c.radius,
                lo: c.zmin,
                hi: c.zmax,
            })
        }
        _ => Err(Error::Case(CaseError::invalid(
            file,
            key("region"),
            "give exactly one of `box` or `cylinder`".to_string(),
        ))),
    }
}

/// Refuse insertion `k` if it cannot succeed whatever the draws: its count of spheres has
/// more volume than its region, or its region is thinner than its smallest sphere. Cheap
/// (no sphere is placed), so the set-up runs it for every insertion before inserting any.
pub fn precheck(ins: &Insertion, k: usize, file: &Path) -> Result<()> {
    refuse_early(ins, k, file, &region(ins, k, file)?)
}

fn refuse_early(ins: &Insertion, k: usize, file: &Path, shape: &Shape) -> Result<()> {
    let key = |s: &str| format!("insertion[{k}].{s}");
    let (r_min, _) = radius_bounds(&ins.radius);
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
    // every centre is at least a radius inside the region: a region thinner than the
    // smallest diameter takes no sphere at all
    let (lo, hi) = shape.bounds();
    let thinnest = match shape {
        Shape::Box { .. } => (0..3).map(|a| hi[a] - lo[a]).fold(f64::INFINITY, f64::min),
        Shape::Cyl { r, lo, hi, .. } => (2.0 * r).min(hi - lo),
    };
    if thinnest < 2.0 * r_min {
        let (what, how) = match shape {
            Shape::Box { .. } => ("region.box", "the box is thinner"),
            Shape::Cyl { .. } => ("region.cylinder", "the cylinder is smaller"),
        };
        return Err(Error::Case(CaseError::invalid(
            file,
            key(what),
            format!("{how} than a particle diameter {:.3e} m", 2.0 * r_min),
        )));
    }
    Ok(())
}

/// Positions and radii of the inserted particles (`up`: against gravity, for the lattice
/// fill).
pub fn insert(
    ins: &Insertion,
    k: usize,
    file: &Path,
    existing: &Particles,
    meshes: &[WallMesh],
    up: V3,
) -> Result<Vec<(V3, f64)>> {
    let key = |s: &str| format!("insertion[{k}].{s}");
    let shape = region(ins, k, file)?;
    let (_, r_max) = radius_bounds(&ins.radius);
    let r_big = r_max.max(existing.radius.iter().cloned().fold(0.0, f64::max));
    if r_big.is_nan() || r_big <= 0.0 {
        return Err(Error::Case(CaseError::invalid(
            file,
            key("radius"),
            "radii must be positive".to_string(),
        )));
    }
    refuse_early(ins, k, file, &shape)?;
    let occupied = Occupied::near(&shape, r_big, ins.count, existing, meshes);
    let mut rng = Pcg64::seed_from_u64(ins.seed.unwrap_or(1));
    if ins.fill == Some(Fill::Lattice) {
        let fit = |placed: usize, spacing: f64| {
            Error::Case(CaseError::invalid(
                file,
                key("count"),
                format!("only {placed} of {} particles fit on the lattice (spacing {spacing:.3e} m) in the region; enlarge the region or lower the count", ins.count),
            ))
        };
        return lattice(ins, &shape, r_max, &occupied, up, &mut rng, fit);
    }
    random_fill(ins, k, file, &shape, occupied, &mut rng)
}

/// Random sequential addition: spheres of the radius distribution at uniform random
/// centres in `shape`, each kept when it touches nothing in `occupied`, until `ins.count`
/// are placed; refused when the attempts run out
/// ([`ATTEMPTS_PER_PARTICLE`] per particle, or [`STALL_ATTEMPTS`] in a row).
fn random_fill(
    ins: &Insertion,
    k: usize,
    file: &Path,
    shape: &Shape,
    mut occupied: Occupied,
    rng: &mut Pcg64,
) -> Result<Vec<(V3, f64)>> {
    let key = |s: &str| format!("insertion[{k}].{s}");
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
        let r = sample_radius(&ins.radius, rng);
        let Some(x) = shape.sample_centre(r, rng) else {
            let (region, too_small) = shape.too_small();
            return Err(Error::Case(CaseError::invalid(
                file,
                key(region),
                format!("{too_small} a particle diameter {:.3e} m", 2.0 * r),
            )));
        };
        if occupied.touches(&x, r, &mut cands) {
            continue;
        }
        occupied.add(x, r);
        placed.push((x, r));
        last_placed = attempts;
    }
    Ok(placed)
}
