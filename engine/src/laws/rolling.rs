//! Rolling resistance (LIGGGHTS's `rolling_friction cdt` and `epsd2`), composed as types:
//! [`Rolling`] or [`NoRolling`]; which of the two models a [`Rolling`] stage evaluates is
//! the contact model's [`RollingModel`], the same for all its contacts.
//!
//! Both act on the rolling part of the relative angular velocity, `ω_r = ω_i − ω_j` (a
//! wall: `ω_i`) without its component along the normal (a twist about the normal is not
//! rolling), and are bounded by `μ_r R* F_n⁺` with `F_n⁺ = max(F_n, 0)`.
//! Sources: Ai, Chen, Rotter & Ooi (2011), "Assessment of rolling resistance models in
//! discrete element simulations", Powder Technology 206, 269–282 (models A "constant
//! directional torque" and C "elastic–plastic spring–dashpot"); LIGGGHTS's documentation
//! of `gran rolling_friction` for the names and the spring stiffness.

use super::registry::RollingModel;
use super::state::SpringState;
use super::tangential::rotate_into_plane;
use super::V3;

/// A rolling-resistance mode of a contact stage; `ON` says whether it is evaluated and
/// whether a rolling spring is kept per contact.
pub trait RollingMode: Copy + Send + Sync + Default + 'static {
    /// Whether rolling resistance is evaluated (`rolling_friction` other than `"off"`).
    const ON: bool;
    /// What the mode keeps per contact: the rolling spring `V3` (used by `epsd2`, zero
    /// with `cdt`) with rolling, `()` without.
    type State: SpringState;
}

/// No rolling resistance: no code, no state.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRolling;
impl RollingMode for NoRolling {
    const ON: bool = false;
    type State = ();
}

/// Rolling resistance by the contact model's [`RollingModel`].
#[derive(Debug, Clone, Copy, Default)]
pub struct Rolling;
impl RollingMode for Rolling {
    const ON: bool = true;
    type State = V3;
}

/// Result of one rolling step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RollingStep {
    /// Rolling torque on body i (N m); body j receives its opposite.
    pub torque: V3,
    /// Rolling spring to keep (rad; `epsd2` only, zero otherwise).
    pub spring: V3,
    /// Energy the resistance dissipated this step (J).
    pub dissipated: f64,
}

/// The rolling part of the relative angular velocity: `ω_r − (ω_r·n) n`.
#[inline(always)]
pub fn rolling_velocity(w_r: V3, n: V3) -> V3 {
    w_r - n * w_r.dot(&n)
}

/// Constant directional torque: `M_r = −B ω_r/|ω_r|` with `B = μ_r R* F_n⁺`; it does the
/// work `−M_r·ω_r dt = B |ω_r| dt` per step, all of it dissipated.
#[inline(always)]
pub fn cdt(w_roll: V3, bound: f64, dt: f64) -> RollingStep {
    let w = w_roll.norm();
    if w > 0.0 {
        RollingStep {
            torque: w_roll * (-bound / w),
            spring: V3::zeros(),
            dissipated: bound * w * dt,
        }
    } else {
        RollingStep::default()
    }
}

/// Elastic–plastic rolling spring without dashpot (`epsd2`): the accumulated relative
/// rotation `θ ← rot(θ) + ω_r dt` (turned into the current tangent plane, as the tangential
/// spring is), trial torque `M = −k_r θ` with `k_r = 2.25 k_n μ_r² R*²` (`k_n` the normal
/// stiffness at this overlap); above the bound `B = μ_r R* F_n⁺` the torque is `B M/|M|`
/// and the spring is reset onto the bound, `θ ← −M_r/k_r`, dissipating `B |θ_trial − θ|`.
#[inline(always)]
pub fn epsd2(theta_old: V3, n: V3, w_roll: V3, dt: f64, k_r: f64, bound: f64) -> RollingStep {
    let trial = rotate_into_plane(theta_old, n) + w_roll * dt;
    let m = trial * (-k_r);
    let m2 = m.norm_squared();
    if m2 > bound * bound {
        let torque = if m2 > 0.0 {
            m * (bound / m2.sqrt())
        } else {
            V3::zeros()
        };
        let spring = if k_r > 0.0 {
            torque * (-1.0 / k_r)
        } else {
            V3::zeros()
        };
        RollingStep {
            torque,
            spring,
            dissipated: bound * (trial - spring).norm(),
        }
    } else {
        RollingStep {
            torque: m,
            spring: trial,
            dissipated: 0.0,
        }
    }
}

/// One rolling step of `model` for a contact with normal `n`, relative angular velocity
/// `w_r`, normal stiffness `k_n` (N/m), total normal force `f_n` (N), effective radius
/// `r_star` and rolling friction `mu_r`, from the spring `theta_old`.
#[allow(
    clippy::too_many_arguments,
    reason = "the law's inputs as the contact kernel holds them, passed in registers to an inlined hot function"
)]
#[inline(always)]
pub fn rolling_step(
    model: RollingModel,
    theta_old: V3,
    n: V3,
    w_r: V3,
    dt: f64,
    k_n: f64,
    f_n: f64,
    r_star: f64,
    mu_r: f64,
) -> RollingStep {
    let bound = mu_r * r_star * f_n.max(0.0);
    let w_roll = rolling_velocity(w_r, n);
    match model {
        RollingModel::Off => RollingStep::default(),
        RollingModel::Cdt => cdt(w_roll, bound, dt),
        RollingModel::Epsd2 => epsd2(
            theta_old,
            n,
            w_roll,
            dt,
            rolling_stiffness(k_n, mu_r, r_star),
            bound,
        ),
    }
}

/// The `epsd2` rolling stiffness `k_r = 2.25 k_n μ_r² R*²` (N m/rad).
#[inline(always)]
pub fn rolling_stiffness(k_n: f64, mu_r: f64, r_star: f64) -> f64 {
    2.25 * k_n * mu_r * mu_r * r_star * r_star
}

/// Elastic energy of an `epsd2` rolling spring θ (J): `½ k_r |θ|²` with
/// `k_r = 2.25 k_n μ_r² R*²`, `k_n` from the normal law's coefficients at overlap δ.
pub fn rolling_spring_energy(
    c: &super::normal::NormalCoeffs,
    delta: f64,
    r_star: f64,
    mu_r: f64,
    theta: &V3,
) -> f64 {
    0.5 * rolling_stiffness(c.f_elastic / delta, mu_r, r_star) * theta.norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cdt_opposes_rolling_at_the_bound_and_ignores_twist() {
        let n = V3::new(0.0, 0.0, 1.0);
        // rolling about x plus a twist about the normal
        let st = rolling_step(
            RollingModel::Cdt,
            V3::zeros(),
            n,
            V3::new(3.0, 0.0, 7.0),
            1e-3,
            1e5,
            2.0,
            0.01,
            0.1,
        );
        let bound = 0.1 * 0.01 * 2.0;
        assert!((st.torque - V3::new(-bound, 0.0, 0.0)).norm() < 1e-18);
        assert!((st.dissipated - bound * 3.0 * 1e-3).abs() < 1e-18);
        // a tensile normal force: no resistance
        let st = rolling_step(
            RollingModel::Cdt,
            V3::zeros(),
            n,
            V3::new(3.0, 0.0, 0.0),
            1e-3,
            1e5,
            -2.0,
            0.01,
            0.1,
        );
        assert_eq!(st.torque, V3::zeros());
    }

    #[test]
    fn epsd2_is_a_spring_below_the_bound_and_plastic_above() {
        let n = V3::new(0.0, 0.0, 1.0);
        let (k_n, f_n, r, mu_r, dt) = (1e5, 2.0, 0.01, 0.1, 1e-4);
        let k_r = 2.25 * k_n * mu_r * mu_r * r * r;
        let bound = mu_r * r * f_n;
        // small rotation: elastic, no dissipation
        let w = V3::new(0.0, 1.0, 0.0);
        let st = rolling_step(
            RollingModel::Epsd2,
            V3::zeros(),
            n,
            w,
            dt,
            k_n,
            f_n,
            r,
            mu_r,
        );
        assert!((st.torque - w * (-k_r * dt)).norm() < 1e-18);
        assert_eq!(st.dissipated, 0.0);
        // from the bound, turning on: the torque stays at the bound, the extra turn is
        // dissipated at the bound
        let theta0 = V3::new(0.0, bound / k_r, 0.0);
        let st = rolling_step(RollingModel::Epsd2, theta0, n, w, dt, k_n, f_n, r, mu_r);
        assert!((st.torque.norm() - bound).abs() < 1e-15 * bound);
        assert!((st.dissipated - bound * dt).abs() < 1e-12 * bound * dt);
    }
}
