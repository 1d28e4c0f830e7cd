//! Tangential contact laws (docs/physics.md#tangential-history). Composed as types:
//! [`History`] or [`NoHistory`].

use super::state::SpringState;
use super::V3;

/// A tangential law; `HISTORY` says whether a spring displacement is kept per contact.
pub trait TangentialLaw: Copy + Send + Sync + Default + 'static {
    /// Whether the law keeps a spring per contact.
    const HISTORY: bool;
    /// The law's name in the case (`tangential = "..."`).
    const NAME: &'static str;
    /// μ depends on the contact's temperature (`history/tempdep`): the wall stage evaluates
    /// it per contact from the particle's and the triangle's temperatures.
    const TEMPERATURE_FRICTION: bool = false;
    /// What the law keeps per contact: the spring `V3` with history, `()` without.
    type State: SpringState;
}

/// Spring with history and Coulomb cap (Mindlin, LIGGGHTS `tangential history`).
#[derive(Debug, Clone, Copy, Default)]
pub struct History;
impl TangentialLaw for History {
    const HISTORY: bool = true;
    const NAME: &'static str = "history";
    type State = V3;
}

/// The history law with a temperature-dependent μ (`history/tempdep`,
/// [`super::tempdep`]), for the wall stage; the pair stage runs [`History`] with the
/// temperature-dependent μ put into its lanes.
#[derive(Debug, Clone, Copy, Default)]
pub struct HistoryTempdep;
impl TangentialLaw for HistoryTempdep {
    const HISTORY: bool = true;
    const NAME: &'static str = "history/tempdep";
    const TEMPERATURE_FRICTION: bool = true;
    type State = V3;
}

/// Viscous tangential force capped by Coulomb, no spring (`tangential no_history`).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoHistory;
impl TangentialLaw for NoHistory {
    const HISTORY: bool = false;
    const NAME: &'static str = "no_history";
    type State = ();
}

/// Result of one tangential step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TangentialStep {
    /// Tangential force on body i (N).
    pub f_t: V3,
    /// Damping part of `f_t` (zero in slip steps) (N).
    pub f_damp: V3,
    /// Spring displacement to keep (m).
    pub spring: V3,
    /// Energy dissipated by slip this step (J), see [`history_step`]; zero in a stick step
    /// within the bound.
    pub e_slip: f64,
}

/// Rotate the spring `s` into the tangent plane of the unit normal `n`, keeping its length:
/// `s' = p |s| / |p|` with `p = s − (s·n) n`.
///
/// `|s|²/|p|² = 1 + x` with `x = (s·n)²/|p|²`; from one step to the next the normal turns
/// little, so x is tiny and `sqrt(1 + x) = 1 + x/2 − x²/8 + O(x³)` is exact to rounding for
/// x < 1e-5 (x³/16 < 1e-16): the square root is needed only for larger turns.
#[inline(always)]
pub fn rotate_into_plane(s: V3, n: V3) -> V3 {
    let sn = s.dot(&n);
    let p = s - n * sn;
    let p2 = p.norm_squared();
    if p2 == 0.0 {
        return V3::zeros();
    }
    let x = sn * sn / p2;
    let scale = if x < 1e-5 {
        1.0 + x * (0.5 - 0.125 * x)
    } else {
        (1.0 + x).sqrt()
    };
    p * scale
}

/// How Coulomb's law bounds the tangential force (contact-model setting `tangential_cap`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TangentialCap {
    /// The whole tangential force, damping included, is bounded by `μ max(F_n, 0)`: no
    /// friction while the damped normal force is tensile (Coulomb's law; the default).
    #[default]
    Coulomb,
    /// LIGGGHTS's order: the spring alone is checked against `μ |F_n|` and the damping is
    /// added after the check, so the force can exceed Coulomb at contact onset (for
    /// side-by-side runs with LIGGGHTS).
    Liggghts,
}

impl TangentialCap {
    /// The friction bound: `μ max(F_n, 0)` (Coulomb) or `μ |F_n|` (LIGGGHTS) (N).
    #[inline(always)]
    pub fn bound(self, mu: f64, f_n: f64) -> f64 {
        match self {
            TangentialCap::Coulomb => mu * f_n.max(0.0),
            TangentialCap::Liggghts => mu * f_n.abs(),
        }
    }
}

/// What the history law's spring does when the contact unloads (contact-model setting
/// `tangential_spring`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TangentialSpring {
    /// The spring keeps its displacement `s` whatever the overlap does: `F = −k_t(δ) s` with
    /// Mindlin's no-slip stiffness `k_t ∝ a`, the contact radius (LAMMPS's tangential
    /// model `mindlin`; LIGGGHTS's `tangential history`). Not conservative: the change of
    /// `k_t` at a fixed `s` puts energy in or takes it out (the stiffness work).
    #[default]
    Mindlin,
    /// LAMMPS's tangential model `mindlin_rescale`: while the contact unloads, the
    /// displacement is scaled by the ratio of the contact radii, `s ← s a/a_prev` with
    /// `a = sqrt(R* δ)` (see [`mindlin_rescale`]), so that a shrinking contact does not
    /// keep a tangential load it cannot carry. Sources: the LAMMPS documentation of
    /// `pair_style granular` (after O. R. Walton), and Thornton, Cummins & Cleary (2013),
    /// Powder Technology 233, 30–46, eq. 18(b) and its discussion.
    MindlinRescale,
}

/// The `mindlin_rescale` step of the spring `s` from the previous step's overlap
/// `delta_prev` to this step's `delta` (both > 0) at the tangential stiffness `k_t` of this
/// step: when the contact unloads (`delta < delta_prev`) the spring is scaled by the ratio
/// of the contact radii `f = a/a_prev = sqrt(δ/δ_prev)` (the contact radius
/// `a = sqrt(R* δ)` of every normal law here); when it loads or holds, it is kept.
///
/// Returns the spring and the elastic energy the scaling took out of it,
/// `½ k_t |s|² (1 − f²)` (J, ≥ 0). That energy is friction heat: in Mindlin & Deresiewicz's
/// solution a tangentially loaded contact whose normal load decreases slips in an annulus
/// at its receding edge, and the rescale is that slip in the law's one-spring form; the
/// contact stage counts it with the slip energy of the step.
#[inline(always)]
pub fn mindlin_rescale(s: V3, delta: f64, delta_prev: f64, k_t: f64) -> (V3, f64) {
    if delta < delta_prev {
        let f2 = delta / delta_prev;
        (s * f2.sqrt(), 0.5 * k_t * s.norm_squared() * (1.0 - f2))
    } else {
        (s, 0.0)
    }
}

/// One step of the history law (Mindlin spring with Coulomb friction), with `f_n` the
/// total normal force along n (N) and `B` the friction bound of `cap`:
/// 1. `s' = rot(s)` (the old spring in the current tangent plane), `s_trial = s' + v_t dt`;
///    elastic trial force `F_el = −k_t s_trial`, damping `F_d = −γ_t v_t`;
/// 2. slip if `|F_el| > B`: `F_t = B F_el/|F_el|`, `s ← −F_t/k_t`, no damping;
/// 3. stick: `F_t = F_el + F_d`; with `cap = Coulomb` a force above `B` is scaled back onto
///    the Coulomb circle, `F_t = λ (F_el + F_d)` with `λ = B/|F_el + F_d|`, and the spring
///    with it, `s ← λ s_trial`; so `|F_t| ≤ μ max(F_n, 0)` at every step.
///
/// Energy (`f_damp`, the damping part of the force, is evaluated by the heating pass with
/// the end-of-step velocity; `e_slip` here): the energy the step takes out of the motion
/// beyond what the spring keeps is `W − ΔE_s`, the bodies' work `W = −F_t·v_t dt` less the
/// change of the spring's energy `½ k_t |s|²` from `s'` to the new spring.
/// - With `cap = Coulomb` that is exactly what is counted: in a slip step
///   `e_slip = ½ k_t |s' − s|² + k_t s·(s_trial − s)` (≥ 0; `B |v_t| dt` in steady sliding,
///   and the whole spring energy when the bound is zero at the end of a contact), in a
///   scaled stick step `f_damp = λ F_d` and
///   `e_slip = ½ k_t (|λ s_trial − s'|² + 2 λ (1 − λ) |s_trial|²)` (≥ 0).
/// - With `cap = Liggghts`, `e_slip = B |s_trial − s|` (LIGGGHTS's slipped distance).
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "the law's inputs as the contact kernel holds them, passed in registers to an inlined hot function"
)]
pub fn history_step(
    s_old: V3,
    n: V3,
    v_t: V3,
    dt: f64,
    k_t: f64,
    gamma_t: f64,
    mu: f64,
    f_n: f64,
    cap: TangentialCap,
) -> TangentialStep {
    let s_rot = rotate_into_plane(s_old, n);
    let s_trial = s_rot + v_t * dt;
    let f_el = s_trial * (-k_t);
    let bound = cap.bound(mu, f_n);
    let f_el2 = f_el.norm_squared();
    if f_el2 > bound * bound {
        let f_t = if f_el2 > 0.0 {
            f_el * (bound / f_el2.sqrt())
        } else {
            V3::zeros()
        };
        let spring = f_t * (-1.0 / k_t);
        let e_slip = match cap {
            TangentialCap::Liggghts => bound * (s_trial - spring).norm(),
            TangentialCap::Coulomb => {
                0.5 * k_t * (s_rot - spring).norm_squared() + k_t * spring.dot(&(s_trial - spring))
            }
        };
        TangentialStep {
            f_t,
            f_damp: V3::zeros(),
            spring,
            e_slip,
        }
    } else {
        let f_damp = v_t * (-gamma_t);
        let f_t = f_el + f_damp;
        if cap == TangentialCap::Coulomb {
            let f2 = f_t.norm_squared();
            if f2 > bound * bound {
                let lambda = bound / f2.sqrt();
                let spring = s_trial * lambda;
                return TangentialStep {
                    f_t: f_t * lambda,
                    f_damp: f_damp * lambda,
                    spring,
                    e_slip: 0.5
                        * k_t
                        * ((spring - s_rot).norm_squared()
                            + 2.0 * lambda * (1.0 - lambda) * s_trial.norm_squared()),
                };
            }
        }
        TangentialStep {
            f_t,
            f_damp,
            spring: s_trial,
            e_slip: 0.0,
        }
    }
}

/// The no-history law: `F_t = −γ_t v_t`, bounded by the friction bound of `cap`.
#[inline(always)]
pub fn no_history_force(v_t: V3, gamma_t: f64, mu: f64, f_n: f64, cap: TangentialCap) -> V3 {
    let f = v_t * (-gamma_t);
    let bound = cap.bound(mu, f_n);
    let f2 = f.norm_squared();
    if f2 > bound * bound {
        f * (bound / f2.sqrt())
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_keeps_length_and_lies_in_plane() {
        let n = V3::new(0.0, 0.0, 1.0);
        // a large turn (square-root branch) and small ones (series branch, both sides of
        // the switch): the length is kept to rounding
        for sz in [0.5, 3e-3, 1e-3, 1e-6, 0.0] {
            let s = V3::new(1.0, 0.3, sz);
            let r = rotate_into_plane(s, n);
            assert!((r.norm() - s.norm()).abs() < 4e-16 * s.norm(), "sz {sz}");
            assert_eq!(r.dot(&n), 0.0);
        }
        assert_eq!(rotate_into_plane(V3::zeros(), n), V3::zeros());
    }

    #[test]
    fn steady_sliding_slips_at_velocity_times_dt() {
        // Spring already on the Coulomb circle, sliding at v: each step slips exactly |v| dt.
        let (k, mu, fnn, dt) = (1000.0, 0.5, 10.0, 1e-4);
        let v = V3::new(0.2, 0.0, 0.0);
        let n = V3::new(0.0, 0.0, 1.0);
        let s0 = V3::new(mu * fnn / k, 0.0, 0.0);
        let st = history_step(s0, n, v, dt, k, 3.0, mu, fnn, TangentialCap::Coulomb);
        assert!((st.f_t.norm() - mu * fnn).abs() < 1e-12);
        assert!((st.e_slip - mu * fnn * 0.2 * dt).abs() < 1e-15);
        assert_eq!(st.f_damp, V3::zeros());
    }

    /// A scripted load–unload of a Hertz–Mindlin contact, `k_t = 8 G* sqrt(R* δ)`, through
    /// [`mindlin_rescale`] step by step: loading to δ_max keeps the spring; unloading from
    /// δ_max at a fixed tangential displacement scales it by `a/a_max = sqrt(δ/δ_max)`,
    /// so the tangential force `k_t s` falls in proportion to δ (∝ a²) instead of sqrt(δ),
    /// and the removed energies add up to the spring energy lost,
    /// `½ k_t(δ) |s|²` going from `½ k_max s_0²` to `½ k_t(δ) s_0² δ/δ_max` (∝ δ^1.5).
    #[test]
    fn rescale_follows_the_contact_radius_on_unloading_only() {
        let (g_star, r_star) = (3e9, 1e-3);
        let k_t = |d: f64| 8.0 * g_star * (r_star * d).sqrt();
        let s0 = V3::new(2e-7, -1e-7, 0.0);
        let d_max = 1e-5;
        let steps = 400;
        // loading from δ_max/4 to δ_max: kept exactly, nothing removed
        let mut s = s0;
        let mut d_prev = 0.25 * d_max;
        for k in 1..=steps {
            let d = 0.25 * d_max + 0.75 * d_max * k as f64 / steps as f64;
            let (s1, e) = mindlin_rescale(s, d, d_prev, k_t(d));
            assert_eq!((s1, e), (s, 0.0));
            (s, d_prev) = (s1, d);
        }
        // unloading to δ_max/10 in steps: the closed forms at the end
        let (mut removed, mut stiff) = (0.0, 0.0);
        for k in 1..=steps {
            let d = d_max * (1.0 - 0.9 * k as f64 / steps as f64);
            // the stiffness change at the old spring, then the rescale at the new stiffness
            stiff += 0.5 * s.norm_squared() * (k_t(d) - k_t(d_prev));
            let (s1, e) = mindlin_rescale(s, d, d_prev, k_t(d));
            assert!(e > 0.0);
            removed += e;
            (s, d_prev) = (s1, d);
        }
        let d = 0.1 * d_max;
        let want = s0 * (d / d_max).sqrt();
        assert!((s - want).norm() < 1e-13 * s0.norm(), "{s:?} vs {want:?}");
        let f_ratio = k_t(d) * s.norm() / (k_t(d_max) * s0.norm());
        assert!((f_ratio - d / d_max).abs() < 1e-12, "F_t ratio {f_ratio}");
        // energy: spring energy at the end = at δ_max + stiffness work − removed
        let e_max = 0.5 * k_t(d_max) * s0.norm_squared();
        let e_end = 0.5 * k_t(d) * s.norm_squared();
        assert!((e_end - e_max * (d / d_max).powf(1.5)).abs() < 1e-12 * e_max);
        assert!(
            (e_end - (e_max + stiff - removed)).abs() < 1e-10 * e_max,
            "end {e_end:e}, from δ_max {e_max:e} + stiffness work {stiff:e} − removed {removed:e}"
        );
    }

    #[test]
    fn stick_is_spring_plus_damping() {
        let n = V3::new(0.0, 0.0, 1.0);
        let v = V3::new(1e-3, 0.0, 0.0);
        let st = history_step(
            V3::zeros(),
            n,
            v,
            1e-4,
            1000.0,
            2.0,
            0.5,
            10.0,
            TangentialCap::Coulomb,
        );
        assert_eq!(st.spring, v * 1e-4);
        assert!((st.f_t - (v * 1e-4 * -1000.0 - v * 2.0)).norm() < 1e-18);
        assert_eq!(st.e_slip, 0.0);
    }
}
