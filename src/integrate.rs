//! Stage 5: time integration (velocity Verlet for translation and rotation) and the checks
//! that stop a run before it goes wrong (DESIGN.md §1.8).

use crate::laws::V3;
use crate::particles::Particles;
use rayon::prelude::*;

/// Largest fraction of its radius a particle may travel in one step before the run stops
/// (tunnelling through thin walls).
pub const MAX_TRAVEL_FRACTION: f64 = 0.2;

/// What the first half-kick and drift found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DriftReport {
    /// Largest squared displacement since the last neighbour build (m²).
    pub max_disp_sq: f64,
    /// Largest travel per step over radius, and the particle index.
    pub max_travel: f64,
    pub worst: usize,
    /// Some particle left the domain.
    pub left_domain: bool,
}

/// `v += ½ dt F/m; ω += ½ dt τ/I; x += dt v`, and the checks of the drift.
pub fn kick_drift(p: &mut Particles, dt: f64, x_build: &[V3], lo: &V3, hi: &V3) -> DriftReport {
    let h = 0.5 * dt;
    let (force, torque, mass, inertia, radius) =
        (&p.force, &p.torque, &p.mass, &p.inertia, &p.radius);
    p.x.par_iter_mut()
        .zip(p.v.par_iter_mut())
        .zip(p.omega.par_iter_mut())
        .enumerate()
        .with_min_len(512)
        .map(|(k, ((x, v), w))| {
            *v += force[k] * (h / mass[k]);
            *w += torque[k] * (h / inertia[k]);
            let step = *v * dt;
            *x += step;
            let disp = (*x - x_build.get(k).copied().unwrap_or(*x)).norm_squared();
            let out = x.x < lo.x
                || x.y < lo.y
                || x.z < lo.z
                || x.x > hi.x
                || x.y > hi.y
                || x.z > hi.z
                || !x.x.is_finite()
                || !x.y.is_finite()
                || !x.z.is_finite();
            DriftReport {
                max_disp_sq: disp,
                max_travel: step.norm() / radius[k],
                worst: k,
                left_domain: out,
            }
        })
        .reduce(DriftReport::default, |a, b| DriftReport {
            max_disp_sq: a.max_disp_sq.max(b.max_disp_sq),
            left_domain: a.left_domain || b.left_domain,
            // ties broken by the lower index so the report is the same for any thread count
            ..if b.max_travel > a.max_travel || (b.max_travel == a.max_travel && b.worst < a.worst)
            {
                b
            } else {
                a
            }
        })
}

/// `v += ½ dt F/m; ω += ½ dt τ/I`. Returns the index of a particle with a non-finite state.
pub fn kick(p: &mut Particles, dt: f64) -> Option<usize> {
    let h = 0.5 * dt;
    let (force, torque, mass, inertia) = (&p.force, &p.torque, &p.mass, &p.inertia);
    p.v.par_iter_mut()
        .zip(p.omega.par_iter_mut())
        .enumerate()
        .with_min_len(512)
        .filter_map(|(k, (v, w))| {
            *v += force[k] * (h / mass[k]);
            *w += torque[k] * (h / inertia[k]);
            let ok = v.iter().chain(w.iter()).all(|c| c.is_finite());
            if ok {
                None
            } else {
                Some(k)
            }
        })
        .min()
}
