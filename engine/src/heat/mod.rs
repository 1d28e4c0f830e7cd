//! Stage 4: heat bookkeeping. Which thermal effects a run carries is a type
//! ([`HeatMode`]): [`Cold`] (no heat transfer: no thermal code or state at all),
//! [`Conduct`] (conduction only) and [`Heated`] (conduction + surface heating, with or
//! without tracking). The dissipated energies of a contact ([`dissipated`]) are split by
//! the Nguyen partition ([`split`]).

pub mod limits;
pub mod network;
pub mod particles;

use crate::laws::V3;
use crate::particles::{ParticleThermal, Particles};

/// The thermal effects compiled into a contact stage.
pub trait HeatMode: Copy + Send + Sync + Default + 'static {
    /// Contact conduction between particles and with walls.
    const CONDUCTION: bool;
    /// Surface heating (dissipated power becomes heat).
    const HEATING: bool;
    /// The six per-particle energy columns are kept (`track_heating = "yes"`).
    const TRACK: bool;
}

/// No heat: neither conduction nor surface heating (heat transfer off).
#[derive(Debug, Clone, Copy, Default)]
pub struct Cold;
impl HeatMode for Cold {
    const CONDUCTION: bool = false;
    const HEATING: bool = false;
    const TRACK: bool = false;
}

/// Heat transfer by contact conduction, without surface heating.
#[derive(Debug, Clone, Copy, Default)]
pub struct Conduct;
impl HeatMode for Conduct {
    const CONDUCTION: bool = true;
    const HEATING: bool = false;
    const TRACK: bool = false;
}

/// Conduction and surface heating; `TRACK`: the six energy columns per particle are kept.
#[derive(Debug, Clone, Copy, Default)]
pub struct Heated<const TRACK: bool>;
impl<const T: bool> HeatMode for Heated<T> {
    const CONDUCTION: bool = true;
    const HEATING: bool = true;
    const TRACK: bool = T;
}

/// Heating modes of a contact: normal damping, tangential damping, slip.
pub const MODES: usize = 3;

/// Energies (J) dissipated by one contact in one step, per mode (see [`MODES`]).
pub type ModeEnergies = [f64; MODES];

/// Energies one contact dissipated over the step, with the contact velocity `v_c` of the
/// end of the step (velocity-Verlet work of the damping forces, docs/physics.md#energy-consistency):
/// normal damping `−F_nd (v_c · n) dt`, tangential damping `−F_td · v_c dt`, slip
/// `μ|F_n| · slipped distance` (`e_slip`, from the force pass). A mode that is off
/// (`HEAT_N`, `HEAT_T`: the seed's `heating_*` settings, constants of the heat pass's loop,
/// chosen once per pass) is zero.
#[inline(always)]
pub fn dissipated<const HEAT_N: bool, const HEAT_T: bool>(
    f_nd: f64,
    f_td: &V3,
    e_slip: f64,
    v_c: &V3,
    n: &V3,
    dt: f64,
) -> ModeEnergies {
    let e_nd = if HEAT_N { -f_nd * v_c.dot(n) * dt } else { 0.0 };
    let (e_td, e_sl) = if HEAT_T {
        (-f_td.dot(v_c) * dt, e_slip)
    } else {
        (0.0, 0.0)
    };
    [e_nd, e_td, e_sl]
}

/// Calls `pass::<G.., HEAT_N, HEAT_T>(args)` for the run-time heating switches
/// `(heat_n, heat_t)`: the switches are tested once per pass, not per contact.
macro_rules! with_heating_modes {
    ($heat_n:expr, $heat_t:expr, $pass:ident::<$($g:ty),*>($($arg:expr),*)) => {
        match ($heat_n, $heat_t) {
            (true, true) => $pass::<$($g,)* true, true>($($arg),*),
            (true, false) => $pass::<$($g,)* true, false>($($arg),*),
            (false, true) => $pass::<$($g,)* false, true>($($arg),*),
            (false, false) => $pass::<$($g,)* false, false>($($arg),*),
        }
    };
}
pub(crate) use with_heating_modes;

/// Split `e` between body i (share `beta_i`) and body j (the rest, computed as the
/// difference so that the two shares sum to the whole to rounding).
#[inline(always)]
pub fn split(e: &ModeEnergies, beta_i: f64) -> (ModeEnergies, ModeEnergies) {
    let a = e.map(|x| x * beta_i);
    (a, std::array::from_fn(|c| e[c] - a[c]))
}

/// `acc += e`, mode by mode (`acc`: the first [`MODES`] entries are used).
#[inline(always)]
pub fn add_modes(acc: &mut [f64], e: &ModeEnergies) {
    for (a, x) in acc.iter_mut().zip(e) {
        *a += x;
    }
}

/// What a heat pass uses of the particles: the end-of-step velocities and angular
/// velocities (read), the thermal state, and the tracked energies (when asked for and
/// `track_heating` is on).
pub type HeatView<'a> = (
    &'a [V3],
    &'a [V3],
    &'a mut ParticleThermal,
    Option<&'a mut [[f64; 6]]>,
);

/// The [`HeatView`] of `p`, with the tracked energies if `track`.
pub fn heat_view(p: &mut Particles, track: bool) -> HeatView<'_> {
    let Particles {
        v,
        omega,
        thermal,
        heating,
        ..
    } = p;
    let th = thermal.as_mut().expect("thermal state with heat transfer");
    (v, omega, th, heating.as_deref_mut().filter(|_| track))
}

/// Running totals of the heat of a run (J).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HeatTally {
    /// Particles' shares, per seed column (1..6).
    pub particle_columns: [f64; 6],
    /// Walls' shares per mode (normal damping, tangential damping, slip).
    pub wall_modes: [f64; 3],
    /// Net heat conducted from walls into particles (J).
    pub wall_conduction_to_particles: f64,
    /// Rolling-resistance heat (`heating_rolling`): the particles' shares of the
    /// particle–particle and of the particle–wall contacts (`surfaceHeating_7`, `_8`),
    /// and the walls' share (J).
    pub rolling: [f64; 3],
}

impl HeatTally {
    /// Heat given to the particles so far (J), all columns.
    pub fn to_particles(&self) -> f64 {
        self.particle_columns.iter().sum::<f64>() + self.rolling[0] + self.rolling[1]
    }
    /// Heat given to the walls so far (J), all modes.
    pub fn to_walls(&self) -> f64 {
        self.wall_modes.iter().sum::<f64>() + self.rolling[2]
    }
    /// All heat generated by contact dissipation so far (J): particles' and walls' shares.
    pub fn generated(&self) -> f64 {
        self.to_particles() + self.to_walls()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dissipated_energies_are_the_damping_forces_work_and_the_slip() {
        // a damping force opposing the motion: F_nd = −γ v_n n, F_td = −γ_t v_t
        let n = V3::new(0.0, 0.0, 1.0);
        let v_c = V3::new(0.3, -0.4, -2.0);
        let (g_n, g_t, dt) = (5.0, 2.0, 1e-3);
        let f_nd = -g_n * v_c.dot(&n);
        let v_t = v_c - n * v_c.dot(&n);
        let f_td = -v_t * g_t;
        let e = dissipated::<true, true>(f_nd, &f_td, 0.7, &v_c, &n, dt);
        // the power of a linear damper γ v² over dt, and the slip as given
        assert!((e[0] - g_n * 4.0 * dt).abs() < 1e-15, "{e:?}");
        assert!((e[1] - g_t * 0.25 * dt).abs() < 1e-15, "{e:?}");
        assert_eq!(e[2], 0.7);
        // a mode that is off dissipates no heat
        assert_eq!(
            dissipated::<false, true>(f_nd, &f_td, 0.7, &v_c, &n, dt)[0],
            0.0
        );
        assert_eq!(
            dissipated::<true, false>(f_nd, &f_td, 0.7, &v_c, &n, dt)[1..],
            [0.0, 0.0]
        );
    }

    #[test]
    fn the_split_shares_sum_to_the_whole_to_rounding() {
        let e = [0.1, 1.0 / 3.0, 7e-13];
        for beta in [0.0, 0.25, 0.5, 1.0 / 3.0, 1.0] {
            let (a, b) = split(&e, beta);
            for k in 0..3 {
                let sum = a[k] + b[k];
                assert!(
                    (sum - e[k]).abs() <= f64::EPSILON * e[k].abs(),
                    "β = {beta}, mode {k}"
                );
                assert!((a[k] - beta * e[k]).abs() <= 1e-16 * e[k].abs());
            }
        }
    }
}
