//! Stage 5: time integration (velocity Verlet for translation and rotation) and the checks
//! that stop a run before it goes wrong (DESIGN.md §1.8).

use crate::laws::V3;
use crate::particles::Particles;
use rayon::prelude::*;

/// Largest fraction of its radius a particle may travel in one step before the run stops
/// (tunnelling through thin walls).
pub const MAX_TRAVEL_FRACTION: f64 = 0.2;

/// Fewest particles per parallel task of the integration passes.
const MIN_CHUNK: usize = 1024;

/// Particles per task of a kick over `n` particles: one task per thread, at least `min`.
/// The kicks are short and memory-bound: fixed 2048-particle tasks split 10,000 particles
/// 3 : 2 over two threads and woke a worker per task (the kicks took longer on 2 threads
/// than on 1). Every particle is updated on its own and the reductions (max, or, first
/// index) are exact, so the results do not depend on the task size.
fn per_thread_len(n: usize, min: usize) -> usize {
    n.div_ceil(rayon::current_num_threads().max(1)).max(min)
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

/// `v += ½ dt F/m; ω += ½ dt τ/I; x += dt v`, and the checks of the drift; then the force
/// sums of the new step start from gravity, `F = m g`, `τ = 0` (in the same pass: one sweep
/// over the particles less per step).
pub fn kick_drift(
    p: &mut Particles,
    dt: f64,
    x_build: &[V3],
    lo: &V3,
    hi: &V3,
    gravity: &V3,
) -> DriftReport {
    let h = 0.5 * dt;
    let chunk_len = per_thread_len(p.x.len(), MIN_CHUNK);
    let (inv_mass, inv_inertia, radius, mass) = (&p.inv_mass, &p.inv_inertia, &p.radius, &p.mass);
    let limit_sq = MAX_TRAVEL_FRACTION * MAX_TRAVEL_FRACTION;
    // per chunk, a plain loop: (largest squared displacement, some particle too fast, some
    // particle out); max and or combine the chunks exactly, in any order
    let (max_disp_sq, fast, left_domain) =
        p.x.par_chunks_mut(chunk_len)
            .zip(p.v.par_chunks_mut(chunk_len))
            .zip(p.omega.par_chunks_mut(chunk_len))
            .zip(p.force.par_chunks_mut(chunk_len))
            .zip(p.torque.par_chunks_mut(chunk_len))
            .enumerate()
            .map(|(c, ((((xs, vs), ws), fs), ts))| {
                let (mut d2, mut fast, mut out) = (0.0f64, false, false);
                for l in 0..xs.len() {
                    let k = c * chunk_len + l;
                    let (x, v, w) = (&mut xs[l], &mut vs[l], &mut ws[l]);
                    *v += fs[l] * (h * inv_mass[k]);
                    *w += ts[l] * (h * inv_inertia[k]);
                    fs[l] = *gravity * mass[k];
                    ts[l] = V3::zeros();
                    let step = *v * dt;
                    *x += step;
                    if let Some(b) = x_build.get(k) {
                        d2 = d2.max((*x - b).norm_squared());
                    }
                    let r = radius[k];
                    // NaN compares false: a non-finite position counts as out of the domain
                    let inside = (x.x >= lo.x && x.x <= hi.x)
                        && (x.y >= lo.y && x.y <= hi.y)
                        && (x.z >= lo.z && x.z <= hi.z);
                    // a retired particle (radius 0, see `Simulation::retired`) is inert and
                    // already recorded as removed
                    let live = r > 0.0;
                    fast |= live & (step.norm_squared() > limit_sq * r * r);
                    out |= live & !inside;
                }
                (d2, fast, out)
            })
            .reduce(
                || (0.0, false, false),
                |a, b| (a.0.max(b.0), a.1 | b.1, a.2 | b.2),
            );
    let mut report = DriftReport {
        max_disp_sq,
        left_domain,
        ..DriftReport::default()
    };
    if fast {
        // the error path: the fastest particle relative to its radius, lowest index on ties
        for (k, v) in p.v.iter().enumerate() {
            if p.radius[k] <= 0.0 {
                continue;
            }
            let travel = (*v * dt).norm() / p.radius[k];
            if travel > report.max_travel {
                report.max_travel = travel;
                report.worst = k;
            }
        }
    }
    report
}

/// `v += ½ dt F/m; ω += ½ dt τ/I`. Returns the index of a particle with a non-finite state.
pub fn kick(p: &mut Particles, dt: f64) -> Option<usize> {
    let h = 0.5 * dt;
    let chunk_len = per_thread_len(p.v.len(), MIN_CHUNK);
    let (force, torque, inv_mass, inv_inertia) = (&p.force, &p.torque, &p.inv_mass, &p.inv_inertia);
    p.v.par_chunks_mut(chunk_len)
        .zip(p.omega.par_chunks_mut(chunk_len))
        .enumerate()
        .filter_map(|(c, (vs, ws))| {
            let mut bad = None;
            for l in 0..vs.len() {
                let k = c * chunk_len + l;
                let (v, w) = (&mut vs[l], &mut ws[l]);
                *v += force[k] * (h * inv_mass[k]);
                *w += torque[k] * (h * inv_inertia[k]);
                let ok = v.x.is_finite()
                    & v.y.is_finite()
                    & v.z.is_finite()
                    & w.x.is_finite()
                    & w.y.is_finite()
                    & w.z.is_finite();
                if !ok && bad.is_none() {
                    bad = Some(k);
                }
            }
            bad
        })
        .min()
}
