//! Stage 4: heat bookkeeping. Which thermal effects a run carries is a type
//! ([`HeatMode`]): [`Cold`] (no heat transfer: no thermal code or state at all),
//! [`Conduct`] (conduction only) and [`Heated`] (conduction + surface heating, with or
//! without tracking). The dissipated energies of a contact are split by the Nguyen
//! partition ([`split`]).

pub mod particles;

/// The thermal effects compiled into a contact stage.
pub trait HeatMode: Copy + Send + Sync + Default + 'static {
    /// Contact conduction between particles and with walls.
    const CONDUCTION: bool;
    /// Surface heating (dissipated power becomes heat).
    const HEATING: bool;
    /// The six per-particle energy columns are kept (`track_heating = "yes"`).
    const TRACK: bool;
}

#[derive(Debug, Clone, Copy, Default)]
pub struct Cold;
impl HeatMode for Cold {
    const CONDUCTION: bool = false;
    const HEATING: bool = false;
    const TRACK: bool = false;
}

#[derive(Debug, Clone, Copy, Default)]
pub struct Conduct;
impl HeatMode for Conduct {
    const CONDUCTION: bool = true;
    const HEATING: bool = false;
    const TRACK: bool = false;
}

#[derive(Debug, Clone, Copy, Default)]
pub struct Heated<const TRACK: bool>;
impl<const T: bool> HeatMode for Heated<T> {
    const CONDUCTION: bool = true;
    const HEATING: bool = true;
    const TRACK: bool = T;
}

/// Energies (J) dissipated by one contact in one step, per mode:
/// normal damping, tangential damping, slip.
pub type ModeEnergies = [f64; 3];

/// Split `e` between body i (share `beta_i`) and body j (the rest, computed as the
/// difference so that the two shares sum to the whole to rounding).
#[inline(always)]
pub fn split(e: &ModeEnergies, beta_i: f64) -> (ModeEnergies, ModeEnergies) {
    let a = [e[0] * beta_i, e[1] * beta_i, e[2] * beta_i];
    (a, [e[0] - a[0], e[1] - a[1], e[2] - a[2]])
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
}

impl HeatTally {
    pub fn to_particles(&self) -> f64 {
        self.particle_columns.iter().sum()
    }
    pub fn to_walls(&self) -> f64 {
        self.wall_modes.iter().sum()
    }
    pub fn generated(&self) -> f64 {
        self.to_particles() + self.to_walls()
    }
}
