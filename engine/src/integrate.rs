//! Stage 5: time integration (velocity Verlet for translation and rotation) and the checks
//! that stop a run before it goes wrong (docs/physics.md#time-step).
//!
//! One step is `v += ½ dt F/m; ω += ½ dt τ/I; x += dt v` (first half-kick and drift), the
//! forces (the pair stage leaves each particle's shares of its pairs in its share slots,
//! by partner id), then the shares added, `v += ½ dt F/m; ω += ½ dt τ/I`
//! (second half-kick) and the particles' temperature update. [`sweep`] does any run of
//! these per-particle parts in one pass over the particles: the end of one step and the
//! start of the next are one sweep (parallel regions and passes over memory fewer per
//! step), with every particle's operations in the same order as in separate passes, so the
//! results are bitwise the same.

use crate::contact::pair_stage::Reverse;
use crate::heat::add_modes;
use crate::heat::particles::advance_temperature;
use crate::laws::V3;
use crate::neighbor::NEWTON_BLOCK;
use crate::particles::{take_front, Particles};
use crate::pool::{follow_owners, run_affine, AFFINE_BLOCKS};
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
    /// The particle's shares of the step's pair contacts added to its force and torque
    /// (and, with heat transfer, to its `dq` and `conductance`), in slot order (by partner
    /// id).
    pub gather: bool,
    /// The particle's surface-heating shares of the step's pair contacts left in its
    /// share slots by the pair heat pass added to its `dq` (and tracked columns), in slot
    /// order (by partner id; only with surface heating; after the heat pass).
    pub heat: bool,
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
    /// Index of the particle that travels most (see `max_travel`).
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

const NO_REPORT: ChunkReport = (0.0, false, false, None, None, None);

/// Two chunks' reports as one (max, or, lowest index: exact in any order).
fn merge_reports(a: ChunkReport, b: ChunkReport) -> ChunkReport {
    (
        a.0.max(b.0),
        a.1 | b.1,
        a.2 | b.2,
        lowest(a.3, b.3),
        lowest(a.4, b.4),
        lowest(a.5, b.5),
    )
}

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
    /// Lower corner of the domain (m, `simulation.domain.min`).
    pub lo: &'a V3,
    /// Upper corner of the domain (m, `simulation.domain.max`).
    pub hi: &'a V3,
    /// Gravitational acceleration (m/s², `simulation.gravity`).
    pub gravity: &'a V3,
}

/// One chunk of a sweep: the particles' arrays from index `k0` on (all of one length; the
/// thermal ones empty unless `TEMP` or `COND`; `x_build` shorter if the list was built for fewer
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
    /// The tracked energies (empty unless tracked and `heat`).
    track: &'a mut [[f64; 6]],
}

/// The loop of one chunk, compiled for each combination of parts (the flags are constants:
/// no test of them per particle); `heat` ([`Parts::heat`]) is a loop of its own before it.
#[inline(always)]
fn sweep_chunk<
    const GATHER: bool,
    const COND: bool,
    const END: bool,
    const TEMP: bool,
    const START: bool,
>(
    c: Chunk,
    heat: bool,
    dt: f64,
    frame: &DriftFrame,
    rev: &Reverse,
) -> ChunkReport {
    if heat {
        gather_heat(c.k0, &mut *c.dq, &mut *c.track, rev);
    }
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
    let ql = if TEMP || COND { len } else { 0 };
    let (temp, cap, dq, g) = (
        &mut c.temp[..tl],
        &c.cap[..tl],
        &mut c.dq[..ql],
        &mut c.g[..ql],
    );
    let starts = if GATHER {
        &rev.start[c.k0..c.k0 + len + 1]
    } else {
        &[][..]
    };
    let xb = &c.x_build[..c.x_build.len().min(len)];
    let mut r: ChunkReport = (0.0, false, false, None, None, None);
    for l in 0..len {
        let k = c.k0 + l;
        if GATHER {
            // the particle's share slots, contiguous, by partner id
            let slots = starts[l] as usize..starts[l + 1] as usize;
            let (mut fi, mut ti) = (f[l], t[l]);
            if COND {
                for o in &rev.cond[slots] {
                    fi += o.f;
                    ti += o.t;
                    dq[l] += o.dq;
                    g[l] += o.h;
                }
            } else {
                for o in &rev.out[slots] {
                    fi += o.f;
                    ti += o.t;
                }
            }
            (f[l], t[l]) = (fi, ti);
        }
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

/// The heating shares of the share slots (`rev.heat`) of the particles `k0..` of a chunk
/// added to their `dq` (and to the tracked columns 1–3 when `track` is not empty), each
/// particle's slots in slot order: a loop of its own before the chunk's other parts, once
/// per chunk when the sweep has [`Parts::heat`] (the particle's `dq` waits for it in the
/// temperature update that follows).
fn gather_heat(k0: usize, dq: &mut [f64], track: &mut [[f64; 6]], rev: &Reverse) {
    // whether the energies are tracked: tested once per chunk, not per slot
    if track.is_empty() {
        gather_heat_into::<false>(k0, dq, track, rev);
    } else {
        gather_heat_into::<true>(k0, dq, track, rev);
    }
}

/// [`gather_heat`] with `TRACK`: the tracked columns (`track`, one row per particle of
/// `dq`) are added to as well.
#[inline(always)]
fn gather_heat_into<const TRACK: bool>(
    k0: usize,
    dq: &mut [f64],
    track: &mut [[f64; 6]],
    rev: &Reverse,
) {
    let starts = &rev.start[k0..k0 + dq.len() + 1];
    let track = &mut track[..if TRACK { dq.len() } else { 0 }];
    for (l, dq) in dq.iter_mut().enumerate() {
        let slots = starts[l] as usize..starts[l + 1] as usize;
        for e in &rev.heat[slots] {
            *dq += e.iter().sum::<f64>();
            if TRACK {
                add_modes(&mut track[l], e);
            }
        }
    }
}

/// The cost of a particle's own work in a sweep (kicks, drift, temperature update), in
/// units of the cost of gathering one of its share slots: a particle weighs as much as
/// three slots when [`chunk_ends`] balances the chunks.
const PARTICLE_SLOTS: usize = 3;

/// The end indices of the chunks of a sweep over `n` particles: `n / chunk_len` chunks
/// (rounded up) of `chunk_len` particles, or, when the sweep gathers the share slots
/// (`starts`, the slot prefix sums), of equal cost (particles and slots): the pairs are
/// denser in some parts of a scene than in others, and the static split left one thread
/// waiting.
fn chunk_ends(n: usize, chunk_len: usize, starts: Option<&[u32]>) -> Vec<usize> {
    let count = n.div_ceil(chunk_len.max(1));
    match starts {
        Some(st) if count > 1 && st.len() == n + 1 => {
            let cost = |k: usize| PARTICLE_SLOTS * k + st[k] as usize;
            let total = cost(n);
            let mut ends: Vec<usize> = (1..count)
                .map(|m| {
                    let goal = total * m / count;
                    // the first k with cost(k) ≥ goal (cost is increasing)
                    let (mut lo, mut hi) = (0, n);
                    while lo < hi {
                        let mid = (lo + hi) / 2;
                        if cost(mid) < goal {
                            lo = mid + 1;
                        } else {
                            hi = mid;
                        }
                    }
                    lo
                })
                .collect();
            ends.push(n);
            ends.dedup();
            ends.retain(|&e| e > 0);
            ends
        }
        _ => (1..=count).map(|m| (m * chunk_len).min(n)).collect(),
    }
}

/// A [`sweep_chunk`] compiled for one combination of parts.
type Kernel = fn(Chunk, bool, f64, &DriftFrame, &Reverse) -> ChunkReport;

// The kernel for run-time flags, one flag per level (all 32 combinations are compiled).
fn pick_g(g: bool, c: bool, e: bool, t: bool, s: bool) -> Kernel {
    if g {
        pick_c::<true>(c, e, t, s)
    } else {
        pick_c::<false>(c, e, t, s)
    }
}
fn pick_c<const G: bool>(c: bool, e: bool, t: bool, s: bool) -> Kernel {
    if c {
        pick_e::<G, true>(e, t, s)
    } else {
        pick_e::<G, false>(e, t, s)
    }
}
fn pick_e<const G: bool, const C: bool>(e: bool, t: bool, s: bool) -> Kernel {
    if e {
        pick_t::<G, C, true>(t, s)
    } else {
        pick_t::<G, C, false>(t, s)
    }
}
fn pick_t<const G: bool, const C: bool, const E: bool>(t: bool, s: bool) -> Kernel {
    if t {
        pick_s::<G, C, E, true>(s)
    } else {
        pick_s::<G, C, E, false>(s)
    }
}
fn pick_s<const G: bool, const C: bool, const E: bool, const T: bool>(s: bool) -> Kernel {
    if s {
        sweep_chunk::<G, C, E, T, true>
    } else {
        sweep_chunk::<G, C, E, T, false>
    }
}

/// One pass over the particles doing `parts` (see [`Parts`]), in parallel, one task per
/// thread. Per particle, in order:
/// - `gather`: `F += Σ F_rev`, `τ += Σ τ_rev` (and `dq`, `Σh_c`) over the particle's
///   share slots of the pair stage (`rev`), in slot order (by partner id);
/// - `end_kick`: `v += ½ dt F/m; ω += ½ dt τ/I`, then the finiteness check of v and ω;
/// - `temperature`: `T += dq/(m c)` if stable ([`advance_temperature`]);
/// - `start`: `v += ½ dt F/m; ω += ½ dt τ/I; F = m g; τ = 0; x += dt v`, the largest
///   displacement since the build, the travel check (`|v dt| ≤ MAX_TRAVEL_FRACTION R`) and
///   the domain check. A retired particle (radius 0, see `Simulation::retired`) is inert
///   and already recorded as removed: it is not checked.
pub fn sweep(
    p: &mut Particles,
    dt: f64,
    parts: Parts,
    frame: &DriftFrame,
    rev: &Reverse,
) -> SweepReport {
    let n = p.x.len();
    let chunk_len = per_thread_len(n, MIN_CHUNK);
    let temperature = parts.temperature && p.thermal.is_some();
    let cond = parts.gather && !rev.cond.is_empty() && p.thermal.is_some();
    let heat = parts.heat && !rev.heat.is_empty() && p.thermal.is_some();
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
        heating,
        ..
    } = p;
    let (mut x, mut v, mut w, mut f, mut t) = (
        &mut x[..],
        &mut v[..],
        &mut omega[..],
        &mut force[..],
        &mut torque[..],
    );
    let (mut temp, mut cap, mut dq, mut g): (&mut [f64], &[f64], &mut [f64], &mut [f64]) =
        match thermal.as_mut().filter(|_| temperature || cond || heat) {
            Some(th) => (
                &mut th.temperature,
                &th.capacity,
                &mut th.dq,
                &mut th.conductance,
            ),
            None => (&mut [], &[], &mut [], &mut []),
        };
    let mut track: &mut [[f64; 6]] = match heating.as_deref_mut().filter(|_| heat) {
        Some(t) => t,
        None => &mut [],
    };
    let nb = frame.x_build.len();
    // with the owners of the last force pass: chunks of `AFFINE_BLOCKS` blocks, each
    // first offered to the thread that ran its blocks
    let affine = follow_owners(rev.owner, n);
    let ends = if affine {
        chunk_ends(n, AFFINE_BLOCKS * NEWTON_BLOCK, None)
    } else {
        chunk_ends(n, chunk_len, parts.gather.then_some(rev.start))
    };
    let mut chunks = Vec::with_capacity(ends.len());
    let mut k0 = 0;
    for k1 in ends {
        let len = k1 - k0;
        let (c, rest) = cap.split_at(len.min(cap.len()));
        cap = rest;
        chunks.push(Chunk {
            k0,
            x: take_front(&mut x, len),
            v: take_front(&mut v, len),
            w: take_front(&mut w, len),
            f: take_front(&mut f, len),
            t: take_front(&mut t, len),
            inv_mass: &inv_mass[k0..k1],
            inv_inertia: &inv_inertia[k0..k1],
            mass: &mass[k0..k1],
            radius: &radius[k0..k1],
            x_build: &frame.x_build[k0.min(nb)..k1.min(nb)],
            temp: take_front(&mut temp, len),
            cap: c,
            dq: take_front(&mut dq, len),
            g: take_front(&mut g, len),
            track: take_front(&mut track, len),
        });
        k0 = k1;
    }
    let kernel = pick_g(parts.gather, cond, parts.end_kick, temperature, parts.start);
    let run = |c: Chunk| kernel(c, heat, dt, frame, rev);
    let report: ChunkReport = if affine {
        let owner_of = |c: &Chunk| rev.owner[c.k0 / NEWTON_BLOCK] as usize;
        run_affine(chunks, owner_of, run, NO_REPORT, merge_reports)
    } else {
        chunks
            .into_par_iter()
            .map(run)
            .reduce(|| NO_REPORT, merge_reports)
    };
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_the_particles_and_balance_the_gather() {
        // slots per particle rising from 0 to 9 over the particles (a bed denser at one end)
        let n = 10_000;
        let mut starts = vec![0u32];
        for k in 0..n {
            starts.push(starts[k] + (k * 10 / n) as u32);
        }
        let cost = |a: usize, b: usize| PARTICLE_SLOTS * (b - a) + (starts[b] - starts[a]) as usize;
        for count in [2, 3, 4] {
            let len = n.div_ceil(count);
            let ends = chunk_ends(n, len, Some(&starts));
            assert_eq!(ends.len(), count);
            assert_eq!(*ends.last().unwrap(), n);
            assert!(ends.windows(2).all(|w| w[0] < w[1]));
            let mut k0 = 0;
            let costs: Vec<usize> = ends
                .iter()
                .map(|&k1| {
                    let c = cost(k0, k1);
                    k0 = k1;
                    c
                })
                .collect();
            let ideal = cost(0, n) as f64 / count as f64;
            for c in &costs {
                assert!(
                    (*c as f64 - ideal).abs() < 0.01 * ideal,
                    "{costs:?} vs {ideal}"
                );
            }
            // the denser end gets fewer particles
            assert!(ends[0] > n - ends[count - 2]);
            // without the gather: equal particle counts
            let plain = chunk_ends(n, len, None);
            assert_eq!(
                plain,
                (1..=count).map(|m| (m * len).min(n)).collect::<Vec<_>>()
            );
        }
        // fewer particles than a chunk: one chunk
        assert_eq!(chunk_ends(100, 1024, Some(&starts[..101])), vec![100]);
        assert_eq!(chunk_ends(0, 1024, None), Vec::<usize>::new());
    }
}
