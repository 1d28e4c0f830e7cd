//! The raw case file: exactly what the user wrote (every key in cases/README.md).
//!
//! Every struct rejects unknown keys (`deny_unknown_fields`). Defaults are written in the
//! doc comments here and in `cases/README.md`. Values are checked in [`super::validate`];
//! this layer only gives the shape.

use crate::laws::registry::{NormalModel, RollingModel, TangentialModel};
use crate::laws::tangential::{TangentialCap, TangentialSpring};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The whole case file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// Format version; must be 1.
    pub version: u32,
    /// `[simulation]` (required): end time, time step, gravity, domain, neighbour skin.
    pub simulation: Simulation,
    /// `[[material]]`: the materials of particles and meshes.
    #[serde(default)]
    pub material: Vec<Material>,
    /// `[[interaction]]`: contact coefficients per material pair (every pair that can touch needs one).
    #[serde(default)]
    pub interaction: Vec<Interaction>,
    /// `[particle_contact_model]`: laws of the particle–particle contacts (default hertz + history, heating off).
    pub particle_contact_model: Option<ContactModel>,
    /// `[wall_contact_model]`: laws of the particle–wall contacts (default as for the particles).
    pub wall_contact_model: Option<ContactModel>,
    /// `[enable_heat_transfer]`: present = particles carry a temperature and conduct through their contacts.
    pub enable_heat_transfer: Option<HeatTransfer>,
    /// `[enable_surface_heating]`: present = dissipated contact power heats particles and walls (needs heat transfer).
    pub enable_surface_heating: Option<SurfaceHeating>,
    /// `[[mesh]]`: the STL walls.
    #[serde(default)]
    pub mesh: Vec<Mesh>,
    /// `[[insertion]]`: particles placed at start-up in a region (random or lattice).
    #[serde(default)]
    pub insertion: Vec<Insertion>,
    /// `[[particle]]`: explicit particles.
    #[serde(default)]
    pub particle: Vec<Particle>,
    /// `[output]`: output directory, frame, status and checkpoint intervals, status quantities, probes.
    pub output: Option<Output>,
}

/// A coefficient given as one number or as a table `[[x, value], …]` (piecewise linear in
/// x, held at the first and last rows; x strictly increasing, at least two rows).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Modifier {
    /// One value at every time.
    Number(f64),
    /// Rows `[x, value]`, linear between them.
    Table(Vec<[f64; 2]>),
}

/// Either `"auto"` or a time step in seconds.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum Timestep {
    /// An explicit time step (s).
    Seconds(f64),
    /// A word; only `"auto"` is accepted.
    Word(String),
}

/// `[simulation]`: the run's time, time step and domain (cases/README.md, `[simulation]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    /// Simulated time to reach (s).
    pub end_time: f64,
    /// `"auto"` (default) or seconds.
    pub timestep: Option<Timestep>,
    /// `auto` picks min(timestep_fraction × Rayleigh time, Hertz time / steps_per_contact);
    /// default 0.15.
    pub timestep_fraction: Option<f64>,
    /// Steps per Hertz contact time at the largest velocity that `auto` guarantees (default 20).
    pub steps_per_contact: Option<f64>,
    /// Downgrade the refusal of an unsafe explicit time step to a warning (default false).
    pub allow_unsafe_timestep: Option<bool>,
    /// Gravity (m/s²), default [0, 0, -9.81].
    pub gravity: Option<[f64; 3]>,
    /// Particles leaving this box are removed and reported.
    pub domain: Domain,
    /// Periodic axes of the domain box, any of "x", "y", "z" (default none).
    pub periodic: Option<Vec<String>>,
    /// The order of each particle's contact sums: "list" (default) or "partner" (by the
    /// partners' ids: bitwise the same results on any number of ranks).
    pub sum_order: Option<String>,
    /// Verlet skin as a fraction of the largest particle radius (default 0.5).
    pub skin: Option<f64>,
    /// Characteristic velocity for `hooke` (m/s, default 1.0).
    pub characteristic_velocity: Option<f64>,
    /// Largest velocity expected, for the Hertz contact time (m/s). Default: estimated from
    /// initial velocities, the free fall over the domain height and the wall speeds.
    pub max_velocity: Option<f64>,
    /// Clip the total normal force at zero (no attraction at the end of a contact), default false.
    pub clip_normal_force: Option<bool>,
    /// Normals within this angle (degrees) make triangles coplanar (default 0.25).
    pub coplanar_tolerance: Option<f64>,
}

/// An axis-aligned box given by two corners (m): `simulation.domain`, `region.box`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Corners {
    /// Lower corner (m), finite, below `max` in every coordinate.
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

/// `simulation.domain`: the box particles must stay in (m).
pub type Domain = Corners;

/// `[[material]]`: the elastic, mass and thermal properties of a material (cases/README.md, `[[material]]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// The material's name (non-empty, unique), used by interactions, meshes, insertions and particles.
    pub name: String,
    /// `youngsModulus` Y (Pa, positive).
    #[serde(rename = "youngsModulus")]
    pub youngs_modulus: f64,
    /// The real Young's modulus when `youngsModulus` is softened (Pa): the contact radius
    /// for heat conduction is then that of the real modulus.
    #[serde(rename = "youngsModulusOriginal")]
    pub youngs_modulus_original: Option<f64>,
    /// `poissonsRatio` ν, above −1 and below 0.5.
    #[serde(rename = "poissonsRatio")]
    pub poissons_ratio: f64,
    /// Density ρ (kg/m³, positive).
    pub density: f64,
    /// `thermalConductivity` λ (W/(m K), ≥ 0); needed with heat transfer or surface heating.
    #[serde(rename = "thermalConductivity")]
    pub thermal_conductivity: Option<f64>,
    /// `thermalCapacity` c (J/(kg K), positive); needed for particle materials and tracked meshes with heat transfer.
    #[serde(rename = "thermalCapacity")]
    pub thermal_capacity: Option<f64>,
    /// `electricalResistivity` (Ω m, ≥ 0); needed with surface heating (it enters the heat partition).
    #[serde(rename = "electricalResistivity")]
    pub electrical_resistivity: Option<f64>,
    /// Scale factor α(t) > 0 on `youngsModulus` (a number or `[[t, α], …]`), for the normal
    /// law `hertz/time_dependent`.
    #[serde(rename = "YModifier")]
    pub y_modifier: Option<Modifier>,
    /// `alphaI_min` α_min in [0, 1): the compaction state of an uncompacted particle, for
    /// the tangential law `history/powder` (required there for particle materials).
    #[serde(rename = "alphaI_min")]
    pub alpha_min: Option<f64>,
    /// `compressibility` c > 0 (–): how far a mean pressure p compacts the particle,
    /// `α_eq = 1 − (1 − α_min) exp(−c p / Y)`, for `history/powder` (required there).
    pub compressibility: Option<f64>,
    /// `dilatability` d ≥ 0 (–, default 0): the rate at which an unloaded particle loses
    /// its compaction, relative to the compaction rate, for `history/powder`.
    pub dilatability: Option<f64>,
    /// `alpha_relaxation_time` τ > 0 (s): the time constant with which α follows the
    /// pressure, for `history/powder` (required there).
    pub alpha_relaxation_time: Option<f64>,
    /// The breakage threshold times the diameter, `E_0 d` (J m/kg, ≥ 0, default 0), for the
    /// normal law `hertz/fragmentation/bruchmueller`.
    #[serde(rename = "breakageE0timesD")]
    pub breakage_e0_times_d: Option<f64>,
    /// `f_Mat` of `P = 1 − exp(−f_Mat d Σ(E_i − E_0))` (kg/(J m), ≥ 0, default 0: the
    /// material does not break), for `hertz/fragmentation/bruchmueller`.
    #[serde(rename = "breakageProbabilityParam")]
    pub breakage_probability_param: Option<f64>,
    /// `A` of `t10 = A P` (%, in [0, 100], default 0), for
    /// `hertz/fragmentation/bruchmueller`.
    #[serde(rename = "breakageSizeParam")]
    pub breakage_size_param: Option<f64>,
    /// The fraction of a counted impact's excess energy the fracture takes (in [0, 1],
    /// default 0), for `hertz/fragmentation/bruchmueller`.
    #[serde(rename = "energyDissipationCoeff")]
    pub energy_dissipation_coeff: Option<f64>,
}

impl Material {
    /// The breakage parameters of `hertz/fragmentation/bruchmueller` with their case-file
    /// names, as given.
    pub fn breakage_keys(&self) -> [(&'static str, Option<f64>); 4] {
        [
            ("breakageE0timesD", self.breakage_e0_times_d),
            ("breakageProbabilityParam", self.breakage_probability_param),
            ("breakageSizeParam", self.breakage_size_param),
            ("energyDissipationCoeff", self.energy_dissipation_coeff),
        ]
    }
}

/// `[[interaction]]`: the contact coefficients of one material pair, symmetric (cases/README.md, `[[interaction]]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interaction {
    /// The two material names (order does not matter; each pair given once).
    pub materials: [String; 2],
    /// `coefficientRestitution` e, above 0 and at most 1.
    #[serde(rename = "coefficientRestitution")]
    pub coefficient_restitution: f64,
    /// `coefficientFriction` μ (≥ 0), Coulomb's sliding friction.
    #[serde(rename = "coefficientFriction")]
    pub coefficient_friction: f64,
    /// Coefficient of rolling friction μ_r (≥ 0), for `rolling_friction` "cdt"/"epsd2".
    #[serde(rename = "coefficientRollingFriction")]
    pub coefficient_rolling_friction: Option<f64>,
    /// Scale factor f(t) > 0 on `coefficientFriction` (a number or `[[t, f], …]`), for the
    /// tangential law `history/time_dependent`.
    #[serde(rename = "coefficientFrictionModifier")]
    pub coefficient_friction_modifier: Option<Modifier>,
    /// Restitution by impact speed `[[v (m/s), e], …]` for `normal = "hertz/vel_dependent"`.
    pub cor_lookup: Option<Vec<[f64; 2]>>,
}

/// `[particle_contact_model]` or `[wall_contact_model]`: the laws of one kind of contact (cases/README.md).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactModel {
    /// The normal law, default `"hertz"` (the names: [`NormalModel`]).
    pub normal: Option<NormalModel>,
    /// The tangential law, default `"history"` (the names: [`TangentialModel`]).
    pub tangential: Option<TangentialModel>,
    /// How Coulomb bounds the tangential force: `"coulomb"` (default: the whole force,
    /// damping included, within `μ max(F_n, 0)`) or `"liggghts"` (LIGGGHTS's order).
    pub tangential_cap: Option<TangentialCap>,
    /// What the history law's spring does when the contact unloads: `"mindlin"` (default:
    /// it keeps its displacement) or `"mindlin_rescale"` (LAMMPS's: scaled by the ratio of
    /// the contact radii).
    pub tangential_spring: Option<TangentialSpring>,
    /// Rolling resistance: `"off"` (default), `"cdt"` or `"epsd2"`; needs
    /// `coefficientRollingFriction` in the interactions it applies to.
    pub rolling_friction: Option<RollingModel>,
    /// The addition to the friction coefficient over the contact temperature,
    /// `[[T, Δμ], …]` (K, –), for the tangential law `history/tempdep`.
    #[serde(rename = "LUTfriction")]
    pub lut_friction: Option<Vec<[f64; 2]>>,
    /// Mass worn off per joule of slip energy (kg/J, ≥ 0, default 0), for the tangential
    /// law `history/attrition`.
    #[serde(rename = "abrasiveWearSeverity")]
    pub abrasive_wear_severity: Option<f64>,
    /// Mass worn off per joule of damping energy (kg/J, ≥ 0, default 0), for
    /// `history/attrition`.
    #[serde(rename = "erosiveWearSeverity")]
    pub erosive_wear_severity: Option<f64>,
    /// The fraction of its initial mass a particle keeps at least (in [0, 1], default 0),
    /// for `history/attrition`.
    #[serde(rename = "attritionLimit")]
    pub attrition_limit: Option<f64>,
    /// Model settings, e.g. `heating_normal_hertz = "on"`; values are `"on"`/`"off"`.
    #[serde(default)]
    pub settings: BTreeMap<String, String>,
}

/// `[enable_heat_transfer]`: present = heat transfer on.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatTransfer {
    /// Temperature of every particle without its own (K), default 293.15.
    pub initial_temperature: Option<f64>,
}

/// `[enable_surface_heating]`: present = contact dissipation heats particles and walls.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceHeating {
    /// Name of the per-particle property (default "surfaceHeating").
    pub id: Option<String>,
    /// `"yes"` or `"no"` (default).
    pub track_heating: Option<String>,
}

/// `[[mesh]]`: an STL wall, its placement, material, temperature and motion (cases/README.md, `[[mesh]]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// The mesh's name (non-empty, unique), used in outputs and status quantities `mesh:<id>:…`.
    pub id: String,
    /// STL file, relative to the case file.
    pub file: String,
    /// The mesh's material (an existing material name).
    pub material: String,
    /// Applied on load in this order: scale, rotate, translate.
    pub scale: Option<f64>,
    /// Rotation applied after `scale` and before `translate`.
    pub rotate: Option<Rotate>,
    /// Translation applied last (m, default [0, 0, 0]).
    pub translate: Option<[f64; 3]>,
    /// Vertices closer than this (m) are welded (default 1e-9 × bounding-box diagonal).
    pub weld_tolerance: Option<f64>,
    /// Initial (and, untracked, fixed) wall temperature (K); default: the heat-transfer
    /// initial temperature.
    pub temperature: Option<f64>,
    /// Present: the per-triangle temperature is tracked.
    pub heat_transfer: Option<WallHeatTransfer>,
    /// Prescribed rigid motion (rotation and/or translation).
    pub motion: Option<Motion>,
    /// Time (s) at which the mesh is removed (e.g. a hopper gate).
    pub remove_at: Option<f64>,
}

/// `mesh.rotate`: a rotation applied on load, about an axis through the STL origin (right-hand rule).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rotate {
    /// Axis of the rotation (need not be unit length).
    pub axis: [f64; 3],
    /// Angle in degrees.
    pub angle: f64,
}

/// `mesh.heat_transfer`: present = the wall's per-triangle temperature is tracked (needs heat transfer).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallHeatTransfer {
    /// Wall thickness (m) that makes a triangle's heat capacity ρ c · thickness · area.
    pub thickness: f64,
    /// In-plane conduction between edge neighbours (default false).
    pub in_plane_conduction: Option<bool>,
    /// Heat-transfer coefficient to the outside, W/(m² K) (default 0: none).
    pub h_out: Option<f64>,
    /// Outside temperature (K), default: the mesh temperature.
    pub t_out: Option<f64>,
}

/// `mesh.motion`: a rotation, a translation or both.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Motion {
    /// `motion.rotation`: constant angular velocity about an axis.
    pub rotation: Option<RotationMotion>,
    /// `motion.translation`: constant velocity.
    pub translation: Option<TranslationMotion>,
}

/// `motion.rotation`: a rotation at constant angular velocity from `start_time` on.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationMotion {
    /// Axis direction (non-zero; need not be unit length).
    pub axis: [f64; 3],
    /// A point on the axis (m).
    pub origin: [f64; 3],
    /// rad/s about `axis` (right-hand rule).
    pub angular_velocity: f64,
    /// Default 0.
    pub start_time: Option<f64>,
}

/// `motion.translation`: a translation at constant velocity from `start_time` on.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TranslationMotion {
    /// Velocity (m/s).
    pub velocity: [f64; 3],
    /// Time the motion starts (s, default 0).
    pub start_time: Option<f64>,
}

/// `[[insertion]]`: particles placed at start-up in a region without overlaps (cases/README.md, `[[insertion]]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Insertion {
    /// Where to place them: a box or a cylinder inside the domain.
    pub region: Region,
    /// Number of particles (at least 1).
    pub count: usize,
    /// The radius distribution (exactly one of constant, uniform, discrete).
    pub radius: RadiusDistribution,
    /// Material of the particles (an existing material name).
    pub material: String,
    /// Seed of the insertion's random numbers (default 1).
    pub seed: Option<u64>,
    /// Initial velocity of inserted particles (default 0).
    pub velocity: Option<[f64; 3]>,
    /// Initial temperature (K); default the heat-transfer initial temperature.
    pub temperature: Option<f64>,
    /// How the region is filled (default random).
    pub fill: Option<Fill>,
}

/// `insertion.fill`: random positions without overlaps (random sequential addition), or a
/// jittered cubic lattice filled from the bottom up, against gravity (dense fills: a
/// settled bed to start from, millions of spheres in seconds).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fill {
    /// Random positions without overlaps, 2000 attempts per particle.
    Random,
    /// A jittered simple cubic lattice of spacing 2.1 r_max, filled against gravity.
    Lattice,
}

/// `insertion.region`: exactly one of `box` or `cylinder`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// `region.box`: an axis-aligned box.
    #[serde(rename = "box")]
    pub box_: Option<BoxRegion>,
    /// `region.cylinder`: a cylinder along x, y or z.
    pub cylinder: Option<CylinderRegion>,
}

/// `region.box` (m).
pub type BoxRegion = Corners;

/// `region.cylinder` (m).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderRegion {
    /// `"x"`, `"y"` or `"z"`.
    pub axis: String,
    /// The centre in the two other coordinates (for z: x, y).
    pub center: [f64; 2],
    /// Radius (m, positive).
    pub radius: f64,
    /// Lower end along the axis (m), whatever the axis.
    pub zmin: f64,
    /// Upper end along the axis (m), above `zmin`.
    pub zmax: f64,
}

/// `insertion.radius`: exactly one of `constant`, `uniform`, `discrete` (m).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadiusDistribution {
    /// One radius for all (m, positive).
    pub constant: Option<f64>,
    /// Uniform between `[lo, hi]` (m, positive, lo ≤ hi).
    pub uniform: Option<[f64; 2]>,
    /// Pairs (radius, weight); weights need not sum to 1.
    pub discrete: Option<Vec<[f64; 2]>>,
}

/// `[[particle]]`: one explicit particle (cases/README.md, `[[particle]]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particle {
    /// Particle id (≥ 1, unique; default its position in the file, 1, 2, …).
    pub id: Option<u64>,
    /// Centre position (m).
    pub position: [f64; 3],
    /// Initial velocity (m/s, default 0).
    pub velocity: Option<[f64; 3]>,
    /// Initial angular velocity (rad/s, default 0).
    pub omega: Option<[f64; 3]>,
    /// Radius (m, positive).
    pub radius: f64,
    /// Material (an existing material name).
    pub material: String,
    /// Initial temperature (K; default `enable_heat_transfer.initial_temperature`).
    pub temperature: Option<f64>,
}

/// `[output]`: what is written and how often (cases/README.md, `[output]`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Relative to the working directory (default `out/<case file stem>`).
    pub directory: Option<String>,
    /// Seconds between HDF5 frames (default: end_time / 100).
    pub every: Option<f64>,
    /// Seconds between status lines (default: end_time / 100).
    pub status_every: Option<f64>,
    /// Status quantities (default ["time", "step", "particles", "kinetic_energy"]).
    pub status: Option<Vec<String>>,
    /// Particle ids written to probes.csv at every status time.
    #[serde(default)]
    pub probes: Vec<u64>,
    /// Seconds between restart checkpoints (default: at every frame).
    pub checkpoint_every: Option<f64>,
}
