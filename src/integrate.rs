//! Stage 5: time integration (velocity Verlet for translation and rotation) and the checks
//! that stop a run before it goes wrong (DESIGN.md §1.8).
//!
//! One step is `v += ½ dt F/m; ω += ½ dt τ/I; x += dt v` (first half-kick and drift), the
//! forces, then `v += ½ dt F/m; ω += ½ dt τ/I` (second half-kick) and the particles'
//! temperature update. [`sweep`] does any run of these per-particle parts in one pass over
//! the particles: the end of one step and the start of the next are one sweep (one parallel
//! region and one pass over memory less per step), with every particle's operations in the
//! same order as in separate passes, so the results are bitwise the same.

use crate::heat::particles::advance_temperature;
use crate::laws::V3;
use crate::particles::Particles;
use rayon::prelude::*;

/// Largest fraction of its radius a particle may travel in one step before the run stops
/// (tunnelling through thin walls).
pub const MAX_TRAVEL_FRACTION: f64 = 0.2;

/// Fewest particles per parallel task of the integration passes.
const MIN_CHUNK: usize = 1024;

/// Particles per task of a sweep over `n` particles: one task per thread, at least `min`.
/// The sweeps are short and memory-bound: fixed 2048-particle tasks split 10,000 particles
/// 3 : 2 over two threads and woke a worker per task (the kicks took longer on 2 threads
/// than on 1). Every particle is updated on its own and the reductions (max, or, lowest
/// index) are exact, so the results do not depend on the task size.
fn per_thread_len(n: usize, min: usize) -> usize {
    n.div_ceil(rayon::current_num_threads().max(1)).max(min)
}

/// The per-particle parts of the step a [`sweep`] does, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Parts {
    /// Second half-kick of the step that ends, and the check of the new velocities.
    pub end_kick: bool,
    /// Temperature update of the step that ends ([`advance_temperature`]; only with
    /// heat transfer).
    pub temperature: bool,
    /// First half-kick and drift of the next step, with its checks; the force sums of the
    /// new step start from gravity, `F = m g`, `τ = 0`.
    pub start: bool,
}

/// What the first half-kick and drift found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriftReport {
    /// Largest squared displacement since the last neighbour build (m²).
    pub max_disp_sq: f64,
    /// Largest travel per step over radius and the particle index (lowest index on ties),
    /// found only when some particle travels more than `MAX_TRAVEL_FRACTION` of its radius;
    /// 0 otherwise.
    pub max_travel: f64,
    pub worst: usize,
    /// Some particle left the domain.
    pub left_domain: bool,
}

/// What a [`sweep`] found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SweepReport {
    /// The lowest index of a particle whose velocity or angular velocity is not finite
    /// after the second half-kick.
    pub bad_velocity: Option<usize>,
    /// The lowest index of a particle whose temperature update was refused (unstable, see
    /// [`advance_temperature`]); its state is left as it was.
    pub unstable: Option<usize>,
    /// The lowest index of a particle whose new temperature is not finite.
    pub bad_temperature: Option<usize>,
    /// The drift's report (`parts.start` only).
    pub drift: DriftReport,
}

/// Per chunk: (largest squared displacement, some particle too fast, some particle out,
/// bad velocity, unstable, bad temperature).
type ChunkReport = (f64, bool, bool, Option<usize>, Option<usize>, Option<usize>);

fn lowest(a: Option<usize>, b: Option<usize>) -> Option<usize> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// The domain and neighbour-list data the drift checks against.
#[derive(Debug, Clone, Copy)]
pub struct DriftFrame<'a> {
    /// Positions at the last neighbour build.
    pub x_build: &'a [V3],
    pub lo: &'a V3,
    pub hi: &'a V3,
    pub gravity: &'a V3,
}

/// One chunk of a sweep: the particles' arrays from index `k0` on (all of one length; the
/// thermal ones empty unless `TEMP`; `x_build` shorter if the list was built for fewer
/// particles: the others count as not displaced).
struct Chunk<'a> {
    k0: usize,
    x: &'a mut [V3],
    v: &'a mut [V3],
    w: &'a mut [V3],
    f: &'a mut [V3],
    t: &'a mut [V3],
    inv_mass: &'a [f64],
    inv_inertia: &'a [f64],
    mass: &'a [f64],
    radius: &'a [f64],
    x_build: &'a [V3],
    temp: &'a mut [f64],
    cap: &'a [f64],
    dq: &'a mut [f64],
    g: &'a mut [f64],
}

/// The loop of one chunk, compiled for each combination of parts (the flags are constants:
/// no test per particle, no bounds checks in the loop).
#[inline(always)]
fn sweep_chunk<const END: bool, const TEMP: bool, const START: bool>(
    c: Chunk,
    dt: f64,
    frame: &DriftFrame,
) -> ChunkReport {
    let h = 0.5 * dt;
    let limit_sq = MAX_TRAVEL_FRACTION * MAX_TRAVEL_FRACTION;
    let (lo, hi, gravity) = (frame.lo, frame.hi, frame.gravity);
    let len = c.x.len();
    let (inv_m, inv_i, mass, radius) = (
        &c.inv_mass[..len],
        &c.inv_inertia[..len],
        &c.mass[..len],
        &c.radius[..len],
    );
    let (v, w, f, t) = (
        &mut c.v[..len],
        &mut c.w[..len],
        &mut c.f[..len],
        &mut c.t[..len],
    );
    let tl = if TEMP { len } else { 0 };
    let (temp, cap, dq, g) = (
        &mut c.temp[..tl],
        &c.cap[..tl],
        &mut c.dq[..tl],
        &mut c.g[..tl],
    );
    let xb = &c.x_build[..c.x_build.len().min(len)];
    let mut r: ChunkReport = (0.0, false, false, None, None, None);
    for l in 0..len {
        let k = c.k0 + l;
        if END {
            v[l] += f[l] * (h * inv_m[l]);
            w[l] += t[l] * (h * inv_i[l]);
            let (a, b) = (&v[l], &w[l]);
            let ok = a.x.is_finite()
                & a.y.is_finite()
                & a.z.is_finite()
                & b.x.is_finite()
                & b.y.is_finite()
                & b.z.is_finite();
            if !ok && r.3.is_none() {
                r.3 = Some(k);
            }
        }
        if TEMP {
            let stable = advance_temperature(&mut temp[l], &mut dq[l], &mut g[l], cap[l], dt);
            if !stable && r.4.is_none() {
                r.4 = Some(k);
            }
            if !temp[l].is_finite() && r.5.is_none() {
                r.5 = Some(k);
            }
        }
        if START {
            v[l] += f[l] * (h * inv_m[l]);
            w[l] += t[l] * (h * inv_i[l]);
            f[l] = *gravity * mass[l];
            t[l] = V3::zeros();
            let step = v[l] * dt;
            let x = &mut c.x[l];
            *x += step;
            if let Some(b) = xb.get(l) {
                r.0 = r.0.max((*x - b).norm_squared());
            }
            let rad = radius[l];
            // NaN compares false: a non-finite position counts as out of the domain
            let inside = (x.x >= lo.x && x.x <= hi.x)
                && (x.y >= lo.y && x.y <= hi.y)
                && (x.z >= lo.z && x.z <= hi.z);
            let live = rad > 0.0;
            r.1 |= live & (step.norm_squared() > limit_sq * rad * rad);
            r.2 |= live & !inside;
        }
    }
    r
}

/// One pass over the particles doing `parts` (see [`Parts`]), in parallel, one task per
/// thread. Per particle, in order:
/// - `end_kick`: `v += ½ dt F/m; ω += ½ dt τ/I`, then the finiteness check of v and ω;
/// - `temperature`: `T += dq/(m c)` if stable ([`advance_temperature`]);
/// - `start`: `v += ½ dt F/m; ω += ½ dt τ/I; F = m g; τ = 0; x += dt v`, the largest
///   displacement since the build, the travel check (`|v dt| ≤ MAX_TRAVEL_FRACTION R`) and
///   the domain check. A retired particle (radius 0, see `Simulation::retired`) is inert
///   and already recorded as removed: it is not checked.
pub fn sweep(p: &mut Particles, dt: f64, parts: Parts, frame: &DriftFrame) -> SweepReport {
    let n = p.x.len();
    let chunk_len = per_thread_len(n, MIN_CHUNK);
    let temperature = parts.temperature && p.thermal.is_some();
    let Particles {
        x,
        v,
        omega,
        force,
        torque,
        radius,
        mass,
        inv_mass,
        inv_inertia,
        thermal,
        ..
    } = p;
    let (mut x, mut v, mut w, mut f, mut t) = (
        &mut x[..],
        &mut v[..],
        &mut omega[..],
        &mut force[..],
        &mut torque[..],
    );
    let empty = |_: ()| -> (&mut [f64], &[f64], &mut [f64], &mut [f64]) {
        (&mut [], &[], &mut [], &mut [])
    };
    let (mut temp, mut cap, mut dq, mut g) = match thermal.as_mut().filter(|_| temperature) {
        Some(th) => (
            &mut th.temperature[..],
            &th.capacity[..],
            &mut th.dq[..],
            &mut th.conductance[..],
        ),
        None => empty(()),
    };
    fn cut<'a, T>(s: &mut &'a mut [T], len: usize) -> &'a mut [T] {
        let m = len.min(s.len());
        let (a, b) = std::mem::take(s).split_at_mut(m);
        *s = b;
        a
    }
    let nb = frame.x_build.len();
    let mut chunks = Vec::with_capacity(n.div_ceil(chunk_len));
    let mut k0 = 0;
    while k0 < n {
        let len = chunk_len.min(n - k0);
        let k1 = k0 + len;
        let (c, rest) = cap.split_at(len.min(cap.len()));
        cap = rest;
        chunks.push(Chunk {
            k0,
            x: cut(&mut x, len),
            v: cut(&mut v, len),
            w: cut(&mut w, len),
            f: cut(&mut f, len),
            t: cut(&mut t, len),
            inv_mass: &inv_mass[k0..k1],
            inv_inertia: &inv_inertia[k0..k1],
            mass: &mass[k0..k1],
            radius: &radius[k0..k1],
            x_build: &frame.x_build[k0.min(nb)..k1.min(nb)],
            temp: cut(&mut temp, len),
            cap: c,
            dq: cut(&mut dq, len),
            g: cut(&mut g, len),
        });
        k0 = k1;
    }
    let run = |c: Chunk| -> ChunkReport {
        match (parts.end_kick, temperature, parts.start) {
            (false, false, false) => (0.0, false, false, None, None, None),
            (false, false, true) => sweep_chunk::<false, false, true>(c, dt, frame),
            (false, true, false) => sweep_chunk::<false, true, false>(c, dt, frame),
            (false, true, true) => sweep_chunk::<false, true, true>(c, dt, frame),
            (true, false, false) => sweep_chunk::<true, false, false>(c, dt, frame),
            (true, false, true) => sweep_chunk::<true, false, true>(c, dt, frame),
            (true, true, false) => sweep_chunk::<true, true, false>(c, dt, frame),
            (true, true, true) => sweep_chunk::<true, true, true>(c, dt, frame),
        }
    };
    let report: ChunkReport = chunks.into_par_iter().map(run).reduce(
        || (0.0, false, false, None, None, None),
        |a, b| {
            (
                a.0.max(b.0),
                a.1 | b.1,
                a.2 | b.2,
                lowest(a.3, b.3),
                lowest(a.4, b.4),
                lowest(a.5, b.5),
            )
        },
    );
    let mut drift = DriftReport {
        max_disp_sq: report.0,
        left_domain: report.2,
        ..DriftReport::default()
    };
    if report.1 {
        // the error path: the fastest particle relative to its radius, lowest index on ties
        for (k, v) in p.v.iter().enumerate() {
            if p.radius[k] <= 0.0 {
                continue;
            }
            let travel = (*v * dt).norm() / p.radius[k];
            if travel > drift.max_travel {
                drift.max_travel = travel;
                drift.worst = k;
            }
        }
    }
    SweepReport {
        bad_velocity: report.3,
        unstable: report.4,
        bad_temperature: report.5,
        drift,
    }
}
