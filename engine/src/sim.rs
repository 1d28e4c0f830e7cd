//! `Simulation::step`: the stages of docs/architecture.md#one-step in order. The contact model is composed
//! once here from the case (one exhaustive `match` into the generic stages), so the
//! per-contact loops contain only the effects the scene asks for.

use crate::breakage::BreakageTally;
use crate::contact::history::ContactHistory;
use crate::contact::mesh_load::MeshLoads;
use crate::contact::pair_stage::{PairStage, PairStageDyn, StepCtx};
use crate::contact::wall_stage::{add_wall_shares, WallStage, WallStageDyn};
use crate::error::{Error, Result};
use crate::heat::limits::{link_substeps, MAX_SUBSTEPS};
use crate::heat::network::{Body, Fault, Network};
use crate::heat::particles::STABLE_RATIO;
use crate::heat::{particles as heat_particles, Cold, Conduct, HeatMode, HeatTally, Heated};
use crate::integrate::{sweep, DriftFrame, Parts, SweepReport, MAX_TRAVEL_FRACTION};
use crate::laws::attrition::{Attrition, Body as Worn, WearMode};
use crate::laws::fragmentation::Fragmentation;
use crate::laws::hertz_vel_dependent::CorTable;
use crate::laws::normal::{AnyNormal, Hertz, NormalLaw};
use crate::laws::pair::PairCoeff;
use crate::laws::powder::mean_pressure;
use crate::laws::registry::{NormalModel, RollingModel};
use crate::laws::rolling::{NoRolling, Rolling, RollingMode};
use crate::laws::tangential::{History, HistoryTempdep, NoHistory, TangentialLaw};
use crate::laws::time_dependent::CoeffSchedule;
use crate::laws::V3;
use crate::mesh::wall::{WallMesh, WallThermal};
use crate::neighbor::ghost::Periodic;
use crate::neighbor::{spatial_order, NeighborList};
use crate::parallel::comm::{Comm, Single};
use crate::parallel::exchange::Domain;
use crate::particles::Particles;
use crate::pool::KeepWarm;
use crate::setup::{HeatSpec, ModelSpec, Scene};
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// A particle that left the domain.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Removed {
    /// The particle's id.
    pub id: u64,
    /// Time at which it left the domain (s).
    pub time: f64,
    /// Step at which it left.
    pub step: u64,
    /// Its position when it left (m).
    pub x: V3,
    /// Its velocity when it left (m/s).
    pub v: V3,
    /// kg
    pub mass: f64,
    /// It broke (`hertz/fragmentation/bruchmueller`, resolved: replaced by fragments)
    /// rather than left the domain.
    pub broken: bool,
}

/// The dynamic state of one mesh wall (its geometry and pose follow from the case and the
/// time).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallState {
    /// The mesh's `id`.
    pub id: String,
    /// Whether the mesh has been removed (`remove_at` passed).
    pub removed: bool,
    /// Per-triangle temperature, received energies and accumulators (with heat transfer).
    pub thermal: Option<WallThermalState>,
}

/// The dynamic thermal state of one wall (see [`crate::mesh::wall::WallThermal`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallThermalState {
    /// Temperature per triangle (K).
    pub temperature: Vec<f64>,
    /// Cumulative heating received per triangle and mode (J): normal damping, tangential damping, slip.
    pub heat_received: Vec<[f64; 3]>,
    /// Cumulative heat conducted from particles into each triangle (J).
    pub conduction: Vec<f64>,
    /// Energy received per triangle in the current step (J).
    pub step_in: Vec<f64>,
    /// Energy received per triangle since the last output frame (J).
    pub since_frame: Vec<f64>,
    /// Per-vertex temperatures of a tracked wall with in-plane conduction (else empty).
    pub vertex_temperature: Vec<f64>,
    /// Heat given to the outside through h_out (J).
    pub outside_heat: f64,
}

impl WallThermalState {
    /// The dynamic part of a wall's thermal field.
    fn of(t: &WallThermal) -> Self {
        WallThermalState {
            temperature: t.temperature.clone(),
            heat_received: t.heat_received.clone(),
            conduction: t.conduction.clone(),
            step_in: t.step_in.clone(),
            since_frame: t.since_frame.clone(),
            vertex_temperature: t.vertex_temperature.clone(),
            outside_heat: t.outside_heat,
        }
    }

    /// Whether this is the state of a field like `t` on `triangles` triangles: one entry
    /// per triangle, and as many vertex temperatures.
    fn fits(&self, t: &WallThermal, triangles: usize) -> bool {
        let per_triangle = |l: usize| l == triangles;
        per_triangle(self.temperature.len())
            && per_triangle(self.heat_received.len())
            && per_triangle(self.conduction.len())
            && per_triangle(self.step_in.len())
            && per_triangle(self.since_frame.len())
            && self.vertex_temperature.len() == t.vertex_temperature.len()
    }
}

/// Whether a checkpoint's walls are the case's meshes: as many, with the same ids in the
/// same order, each tracked or untracked alike and with fields of its size.
fn walls_fit(meshes: &[WallMesh], walls: &[WallState]) -> std::result::Result<(), StateMismatch> {
    if walls.len() != meshes.len() {
        return Err(StateMismatch::MeshCount {
            checkpoint: walls.len(),
            case: meshes.len(),
        });
    }
    for (m, w) in meshes.iter().zip(walls) {
        let fields = match (&m.thermal, &w.thermal) {
            (None, None) => true,
            (Some(t), Some(s)) => s.fits(t, m.triangle_count()),
            _ => false,
        };
        if m.id != w.id || !fields {
            return Err(StateMismatch::Mesh {
                case: m.id.clone(),
                checkpoint: w.id.clone(),
            });
        }
    }
    Ok(())
}

/// Whether a checkpoint's particles fit the case's set-up `case` (a scene's particles
/// before the run): the same effects' state present, every array one entry per particle
/// (the positions at the last build too) and every material index below `materials`.
fn particles_fit(case: &Particles, st: &SimState, materials: usize) -> bool {
    let p = &st.particles;
    p.same_effects(case)
        && p.lengths_agree()
        && st.x_build.len() == p.len()
        && p.material.iter().all(|&m| (m as usize) < materials)
}

/// Everything that changes while a run advances: with the scene it was built from, enough
/// to continue bit-identically (particle state in its current order, where and when the
/// neighbour list was built, the live contacts' states by ids, wall fields, tallies,
/// removed particles). No random numbers are drawn after set-up (insertion happens once,
/// from the case's seed), so there is no generator state to keep.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    /// Simulated time (s).
    pub time: f64,
    /// Steps done.
    pub step: u64,
    /// The particles, in their current order.
    pub particles: Particles,
    /// The particles' positions at the last neighbour build: the reference of the skin
    /// criterion (the next build comes when a particle has moved half the skin from
    /// them), and what a restart builds the same list from, in the same order.
    pub x_build: Vec<V3>,
    /// Time of the last neighbour build (s): the reference of the meshes' displacement
    /// for the skin criterion, and the meshes' pose for the rebuilt list's wall candidates.
    pub t_build: f64,
    /// The live contacts' states by ids.
    pub contacts: ContactHistory,
    /// The dynamic state of each mesh, in the scene's mesh order.
    pub walls: Vec<WallState>,
    /// Running totals of the heat given to particles and walls.
    pub tally: HeatTally,
    /// Cumulative energy put into the contacts by the overlap dependence of the tangential stiffness (J).
    pub stiffness_work: f64,
    /// Cumulative energy dissipated by rolling resistance (J).
    pub rolling_dissipation: f64,
    /// The particles removed so far, in the order they left.
    pub removed: Vec<Removed>,
    /// Mass worn off the particles by `history/attrition` (kg) and the kinetic and
    /// potential energy it took with it (J).
    pub attrition_removed: f64,
    /// The kinetic and potential energy the worn mass took with it (J).
    pub attrition_energy: f64,
    /// The breakage totals of `hertz/fragmentation/bruchmueller`.
    pub breakage: BreakageTally,
}

/// Wall-clock time spent per stage. `walls`: the wall contacts (with their conduction);
/// `pairs`: the pair contacts' first pass (with their conduction, and beside it the walls'
/// side of the heat when there is no surface heating); `integrate`: the sweeps (the reverse
/// pair shares, kicks, drift, temperature update); `heat`: the surface-heating passes.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageTimes {
    /// Neighbour-list builds.
    pub neighbor: Duration,
    /// Wall contacts.
    pub walls: Duration,
    /// Pair contacts' first pass.
    pub pairs: Duration,
    /// Sweeps: reverse pair shares, kicks, drift, temperature update.
    pub integrate: Duration,
    /// Surface-heating passes.
    pub heat: Duration,
}

impl StageTimes {
    /// Add another stretch's times, stage by stage.
    pub fn add(&mut self, o: &StageTimes) {
        self.neighbor += o.neighbor;
        self.walls += o.walls;
        self.pairs += o.pairs;
        self.integrate += o.integrate;
        self.heat += o.heat;
    }
}

/// Why a checkpointed state does not fit the scene the case builds.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateMismatch {
    /// Another number of meshes.
    #[error("the checkpoint has {checkpoint} meshes, the case {case}")]
    MeshCount {
        /// Meshes in the checkpoint.
        checkpoint: usize,
        /// Meshes in the case.
        case: usize,
    },
    /// A mesh with another id, triangle count or heat transfer.
    #[error("mesh `{case}` of the case does not match mesh `{checkpoint}` of the checkpoint (id, triangle count or heat transfer differ)")]
    Mesh {
        /// The case's mesh id.
        case: String,
        /// The checkpoint's mesh id at the same place.
        checkpoint: String,
    },
    /// Per-particle arrays of other lengths or other optional states.
    #[error("the checkpoint's particle state does not fit the case (heat transfer, tracking, attrition, powder compaction, breakage or materials differ, or the file is damaged)")]
    Particles,
    /// The contact history does not fit the contact laws.
    #[error("the checkpoint's contact history does not fit the case: {0}")]
    History(crate::contact::history::HistoryMismatch),
}

/// A running simulation: the particles, the walls, the neighbour list, the composed contact stages and the running totals. Built from a [`Scene`] by [`Simulation::new`], advanced by [`Simulation::advance`]; [`Simulation::state`] and [`Simulation::from_state`] carry it through a checkpoint.
pub struct Simulation {
    /// The particles (positions, velocities, radii, temperatures, ...), reordered at neighbour builds.
    pub(crate) particles: Particles,
    /// The wall meshes, in case order.
    pub(crate) meshes: Vec<WallMesh>,
    /// The Verlet neighbour list of the particle pairs.
    pub(crate) nl: NeighborList,
    /// Settings the contact stages share in a step (time step, pair coefficients, switches).
    pub(crate) ctx: StepCtx,
    /// Gravitational acceleration (m/s²).
    pub(crate) gravity: V3,
    /// Lower corner of the domain (m).
    pub(crate) domain_min: V3,
    /// Upper corner of the domain (m).
    pub(crate) domain_max: V3,
    /// The periodic axes of the domain box (particles wrapped at each neighbour build, a
    /// ghost layer of their images in the list).
    pub(crate) periodic: Periodic,
    /// Verlet skin of the neighbour list (m): `simulation.skin` × the largest radius.
    pub(crate) skin: f64,
    /// Cell size of the neighbour grid (m): 2 r_max + skin.
    pub(crate) cell: f64,
    /// Simulated time to reach (s).
    pub(crate) end_time: f64,
    /// Simulated time (s).
    pub(crate) time: f64,
    /// Steps done.
    pub(crate) step: u64,
    /// The heat-transfer settings, `None` without heat transfer.
    pub(crate) heat: Option<HeatSpec>,
    /// The particle–particle contact model.
    pub(crate) particle_model: ModelSpec,
    /// The particle–wall contact model.
    pub(crate) wall_model: ModelSpec,
    /// Running totals of the heat given to particles and walls (J).
    pub(crate) tally: HeatTally,
    /// Energy put into the contacts by the overlap dependence of the tangential stiffness
    /// (J, cumulative; docs/physics.md#stiffness-work): KE + PE + elastic + heat − this is conserved.
    /// Summed only when `ctx.stiffness_work` is set (the case asks for it in its status
    /// quantities); zero otherwise.
    pub(crate) stiffness_work: f64,
    /// Energy dissipated by rolling resistance (J, cumulative; status quantity
    /// `rolling_dissipation`).
    pub(crate) rolling_dissipation: f64,
    /// The particles removed so far (left the domain), in the order they left.
    pub(crate) removed: Vec<Removed>,
    /// The wear of `history/attrition` (`None` without the law).
    pub(crate) attrition: Option<Attrition>,
    /// Mass worn off the particles so far (kg, status quantity `removed_mass_attrition`) and
    /// the kinetic and potential energy it took with it (J, `attrition_energy`): KE + PE +
    /// elastic + heat + this is what the contacts conserve.
    pub(crate) attrition_removed: f64,
    /// The kinetic and potential energy the worn mass took with it (J).
    pub(crate) attrition_energy: f64,
    /// The breakage of `hertz/fragmentation/bruchmueller` (`None` without the law).
    pub(crate) fragmentation: Option<Fragmentation>,
    /// Its totals, the broken particles waiting for a build and the next fragment id.
    pub(crate) breakage: BreakageTally,
    /// Particles that left the domain since the last neighbour build: already in `removed`
    /// and inert (radius 0: no contact, no force, no heat), dropped from the arrays at the
    /// next build (a build per leaving particle would more than double the builds of a
    /// hopper discharge) or before any output ([`Simulation::drop_retired`]).
    pub(crate) retired: usize,
    /// Wall-clock time per stage, summed over the run.
    pub(crate) times: StageTimes,
    /// The particle–particle contact stage, composed from the contact model.
    pub(crate) pp: Box<dyn PairStageDyn>,
    /// The particle–wall contact stage, composed from the contact model.
    pub(crate) wall: Box<dyn WallStageDyn>,
    /// Sub-steps of the coupled thermal update per step, at least (1: not sub-stepped;
    /// predicted before step 1, see [`crate::heat::limits`]).
    pub(crate) thermal_substeps: u32,
    network: Network,
    /// The pair coefficients that change in time (time-dependent laws), applied to
    /// `ctx.coeff` at the start of every step; empty otherwise.
    schedule: CoeffSchedule,
    /// Force, torque and drive power on each mesh and the normal load per triangle, of the
    /// last step of the last `advance` call (nothing is recorded in the steps before it).
    pub(crate) loads: MeshLoads,
    /// On one rank of several: the slabs of the last build, the particles this rank
    /// sends as ghosts and its copy of the other ranks' particles near its slab (`None`
    /// for a run of one process).
    pub(crate) across: Option<Domain>,
}

fn with_heat<S, FC, FD, FH, FT>(
    heat: Option<HeatSpec>,
    cold: FC,
    cond: FD,
    heated: FH,
    tracked: FT,
) -> S
where
    FC: FnOnce() -> S,
    FD: FnOnce() -> S,
    FH: FnOnce() -> S,
    FT: FnOnce() -> S,
{
    match heat {
        None => cold(),
        Some(h) if !h.heating => cond(),
        Some(h) if h.track => tracked(),
        Some(_) => heated(),
    }
}

fn pair_stage<N: NormalLaw, T: TangentialLaw, R: RollingMode>(
    m: ModelSpec,
    law: N,
    heat: Option<HeatSpec>,
) -> Box<dyn PairStageDyn> {
    let mk = |h: fn(N, ModelSpec) -> Box<dyn PairStageDyn>| h(law, m);
    fn stage<N: NormalLaw, T: TangentialLaw, R: RollingMode, H: HeatMode>(
        law: N,
        m: ModelSpec,
    ) -> Box<dyn PairStageDyn> {
        let mut s = PairStage::<N, T, H, R>::new(law, m.cap, m.rolling);
        (s.spring_model, s.heat_rolling) = (m.spring, m.heat_rolling);
        Box::new(s)
    }
    with_heat(
        heat,
        || mk(stage::<N, T, R, Cold>),
        || mk(stage::<N, T, R, Conduct>),
        || mk(stage::<N, T, R, Heated<false>>),
        || mk(stage::<N, T, R, Heated<true>>),
    )
}

fn wall_stage<T: TangentialLaw, R: RollingMode>(
    m: ModelSpec,
    law: AnyNormal,
    heat: Option<HeatSpec>,
) -> Box<dyn WallStageDyn> {
    let mk = |h: fn(AnyNormal, ModelSpec) -> Box<dyn WallStageDyn>| h(law, m);
    fn stage<T: TangentialLaw, R: RollingMode, H: HeatMode>(
        law: AnyNormal,
        m: ModelSpec,
    ) -> Box<dyn WallStageDyn> {
        let mut s = WallStage::<AnyNormal, T, H, R>::new(law, m.cap, m.rolling);
        (s.spring_model, s.heat_rolling) = (m.spring, m.heat_rolling);
        Box::new(s)
    }
    with_heat(
        heat,
        || mk(stage::<T, R, Cold>),
        || mk(stage::<T, R, Conduct>),
        || mk(stage::<T, R, Heated<false>>),
        || mk(stage::<T, R, Heated<true>>),
    )
}

/// The composition of the contact stages from the case's models: the stages are
/// monomorphised over what changes the shape of their loops and the state they keep
/// (tangential spring or not, rolling spring or not, the heat mode), and the normal law is
/// a value of [`AnyNormal`] inside them, so the number of compiled stages does not grow
/// with the number of normal laws.
pub(crate) fn compose(
    pm: ModelSpec,
    wm: ModelSpec,
    heat: Option<HeatSpec>,
    hooke_v: f64,
    cor: &'static [CorTable],
) -> (Box<dyn PairStageDyn>, Box<dyn WallStageDyn>) {
    let (pl, wl) = (
        AnyNormal::new(pm.normal, hooke_v).with_cor_tables(cor),
        AnyNormal::new(wm.normal, hooke_v).with_cor_tables(cor),
    );
    let roll = |m: &ModelSpec| m.rolling != RollingModel::Off;
    // the commonest pair law, hertz + history without rolling, is compiled for `Hertz` itself:
    // the pair stage evaluates its contacts in lanes, which the compiler vectorises only
    // when the law is known at compile time
    let pp = match (pm.normal, pm.tangential.has_history(), roll(&pm)) {
        (NormalModel::Hertz | NormalModel::HertzTimeDependent, true, false) => {
            pair_stage::<Hertz, History, NoRolling>(pm, Hertz, heat)
        }
        (_, true, false) => pair_stage::<AnyNormal, History, NoRolling>(pm, pl, heat),
        (_, true, true) => pair_stage::<AnyNormal, History, Rolling>(pm, pl, heat),
        (_, false, false) => pair_stage::<AnyNormal, NoHistory, NoRolling>(pm, pl, heat),
        (_, false, true) => pair_stage::<AnyNormal, NoHistory, Rolling>(pm, pl, heat),
    };
    let wall = match (wm.tangential.has_history(), roll(&wm)) {
        // history/tempdep: μ per wall contact from the triangle's temperature (the law
        // needs heat transfer, so no stage without it is made)
        _ if wm.tangential.temperature_dependent() && heat.is_some() => {
            if roll(&wm) {
                wall_stage::<HistoryTempdep, Rolling>(wm, wl, heat)
            } else {
                wall_stage::<HistoryTempdep, NoRolling>(wm, wl, heat)
            }
        }
        (true, false) => wall_stage::<History, NoRolling>(wm, wl, heat),
        (true, true) => wall_stage::<History, Rolling>(wm, wl, heat),
        (false, false) => wall_stage::<NoHistory, NoRolling>(wm, wl, heat),
        (false, true) => wall_stage::<NoHistory, Rolling>(wm, wl, heat),
    };
    (pp, wall)
}

/// The walls' side of the step's heat, then (unless the thermal update is sub-stepped,
/// `update` false) the walls' temperature update.
fn wall_side(
    wall: &dyn WallStageDyn,
    ctx: &StepCtx,
    meshes: &mut [WallMesh],
    tally: &mut HeatTally,
    update: bool,
) {
    let mut shares = wall.wall_shares(ctx, meshes, tally);
    add_wall_shares(meshes, &mut shares, ctx.sum_by_partner);
    if update {
        for m in meshes.iter_mut() {
            m.update_temperature(ctx.dt);
        }
    }
}

/// Inside the domain box (bounds included), with a finite position.
fn in_domain(x: &V3, lo: &V3, hi: &V3) -> bool {
    x.iter().all(|c| c.is_finite()) && (0..3).all(|a| x[a] >= lo[a] && x[a] <= hi[a])
}

/// The step context of `scene`: its time step, force clip and per-step switches, and the
/// pair table, in which a pair without an `[[interaction]]` (the set-up has made sure such
/// a pair never touches) gets placeholder coefficients (unit moduli, ν = 0, e = 1, μ = 0,
/// an even partition, no conductance).
fn step_ctx(scene: &Scene) -> StepCtx {
    let zero = PairCoeff::mix(1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.5, 0.0);
    StepCtx {
        dt: scene.dt,
        clip: scene.clip_normal_force,
        coeff: scene.pairs.iter().map(|p| p.unwrap_or(zero)).collect(),
        nm: scene.materials.len(),
        stiffness_work: scene.output.status.iter().any(|q| q == "stiffness_work"),
        pair_friction: scene.pair_friction.clone(),
        wall_friction: scene.wall_friction.clone(),
        powder: scene.powder.clone(),
        sum_by_partner: scene.sum_by_partner,
    }
}

/// Sets the thermal substeps of mesh `m`'s tracked temperature field (if it has one) to
/// what its link to the particles needs at the time step `dt` ([`link_substeps`]).
fn set_link_substeps(m: &mut WallMesh, dt: f64) {
    let tracked = m.thermal.as_ref().and_then(|t| t.tracked.as_ref());
    let k = tracked.map(|tr| link_substeps(m, tr, dt).0);
    if let (Some(tr), Some(k)) = (m.thermal.as_mut().and_then(|t| t.tracked.as_mut()), k) {
        tr.substeps = k;
    }
}

/// The heat a wall's thermal field has received so far (J): the three heating modes' and
/// the conduction's sums over its triangles.
fn heat_received(t: &WallThermal) -> f64 {
    t.heat_received
        .iter()
        .map(|h| h[0] + h[1] + h[2])
        .sum::<f64>()
        + t.conduction.iter().sum::<f64>()
}

/// The mean of the particle temperatures `t` (`mean_temperature`; NaN without particles).
fn mean_temperature(t: &[f64]) -> f64 {
    if t.is_empty() {
        f64::NAN
    } else {
        t.iter().sum::<f64>() / t.len() as f64
    }
}

/// Choices for a simulation that its case does not make, taken when it is built
/// ([`Simulation::with_options`]); the default is the case as written.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// Sum the stiffness work ([`Simulation::stiffness_work`]) as a case does whose status
    /// quantities include `stiffness_work`: for the energy budget of a case without it.
    pub stiffness_work: bool,
    /// Sub-step the coupled thermal update this many times per step (clamped to 1 ..=
    /// [`MAX_SUBSTEPS`]) instead of the count predicted from the case: `Some(1)` runs the
    /// plain explicit update without sub-steps, to show what the prediction guards
    /// against; above 1 it is the least count, and a step whose bodies need more takes
    /// more.
    pub thermal_substeps: Option<u32>,
}

/// Building a simulation from a [`Scene`] ([`Simulation::new`], [`Simulation::take`],
/// [`Simulation::with_options`]); from a checkpoint it is [`Simulation::from_state`]. A
/// built simulation is stepped (below) and read; the few changes from outside are the
/// named methods of their own block, which keep the state consistent.
impl Simulation {
    /// Set the simulation up from a scene: the contact stages composed from its models, the pair table, the first neighbour build.
    pub fn new(scene: &Scene) -> Simulation {
        Self::with_options(scene, Options::default())
    }

    /// [`Simulation::new`] with the choices of `options` on top of the case's.
    pub fn with_options(scene: &Scene, options: Options) -> Simulation {
        Self::with_particles(scene, scene.particles.clone(), options)
    }

    /// [`Simulation::new`], taking the particles out of the scene (left with none) instead
    /// of copying them: the scene's particles and the simulation's are never held at
    /// once, which is the peak of the set-up's memory for a large scene.
    pub fn take(scene: &mut Scene) -> Simulation {
        let particles = std::mem::take(&mut scene.particles);
        Self::with_particles(scene, particles, Options::default())
    }

    fn with_particles(scene: &Scene, particles: Particles, options: Options) -> Simulation {
        let mut sim = Self::set_up(scene, particles);
        sim.ctx.stiffness_work |= options.stiffness_work;
        if let Some(k) = options.thermal_substeps {
            sim.thermal_substeps = k.clamp(1, MAX_SUBSTEPS);
        }
        sim.rebuild();
        sim
    }

    /// The simulation of `scene` with `particles`, before its first neighbour build.
    pub(crate) fn set_up(scene: &Scene, particles: Particles) -> Simulation {
        let ctx = step_ctx(scene);
        let (mut pp, wall) = compose(
            scene.particle_model,
            scene.wall_model,
            scene.heat,
            scene.hooke_velocity,
            scene.cor_tables,
        );
        pp.set_sum_by_partner(scene.sum_by_partner);
        let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
        let mut sim = Simulation {
            particles,
            meshes: scene.meshes.clone(),
            nl: NeighborList::default(),
            ctx,
            gravity: scene.gravity,
            domain_min: scene.domain_min,
            domain_max: scene.domain_max,
            periodic: Periodic {
                axes: scene.periodic,
                lo: scene.domain_min,
                hi: scene.domain_max,
            },
            skin: scene.skin,
            cell: (2.0 * r_max + scene.skin).max(1e-9),
            end_time: scene.end_time,
            time: 0.0,
            step: 0,
            heat: scene.heat,
            particle_model: scene.particle_model,
            wall_model: scene.wall_model,
            tally: HeatTally::default(),
            stiffness_work: 0.0,
            rolling_dissipation: 0.0,
            removed: Vec::new(),
            attrition: scene.attrition,
            attrition_removed: 0.0,
            attrition_energy: 0.0,
            fragmentation: scene.fragmentation.clone(),
            breakage: BreakageTally {
                next_id: scene.particles.id.iter().max().map_or(1, |m| m + 1),
                ..Default::default()
            },
            retired: 0,
            times: StageTimes::default(),
            pp,
            wall,
            thermal_substeps: scene
                .timestep
                .thermal
                .as_ref()
                .map_or(1, |t| t.substeps(scene.dt)),
            network: Network::default(),
            schedule: scene.schedule.clone(),
            loads: MeshLoads::new(&scene.meshes),
            across: None,
        };
        sim.schedule.apply(0.0, &mut sim.ctx.coeff);
        for m in &mut sim.meshes {
            set_link_substeps(m, scene.dt);
        }
        sim.update_meshes();
        sim
    }
}

/// Reading the state between steps (nothing here changes it); the energies and the status
/// quantities by name are at the end ([`Simulation::quantity`]).
impl Simulation {
    /// The time step (s).
    pub fn dt(&self) -> f64 {
        self.ctx.dt
    }

    /// The particles, in their current order (reordered at every neighbour build: find one
    /// by id with [`Simulation::index_of`]).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The wall meshes, in case order, posed at the current time.
    pub fn meshes(&self) -> &[WallMesh] {
        &self.meshes
    }

    /// The neighbour list of the last build (its pairs, ghosts and build count).
    pub fn neighbor_list(&self) -> &NeighborList {
        &self.nl
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps done since the start of the run (a restart continues the count).
    pub fn steps_done(&self) -> u64 {
        self.step
    }

    /// The case's end time (s).
    pub fn end_time(&self) -> f64 {
        self.end_time
    }

    /// The domain box, lower and upper corner (m).
    pub fn domain(&self) -> (V3, V3) {
        (self.domain_min, self.domain_max)
    }

    /// Verlet skin of the neighbour list (m).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Cell size of the neighbour grid (m): 2 r_max + skin.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The particles removed so far (left the domain or broke), in the order they left.
    pub fn removed(&self) -> &[Removed] {
        &self.removed
    }

    /// Particles that left the domain since the last neighbour build: recorded in
    /// [`Simulation::removed`], inert, and still in the arrays until
    /// [`Simulation::drop_retired`] or the next build.
    pub fn retired(&self) -> usize {
        self.retired
    }

    /// Running totals of the heat given to particles and walls (J).
    pub fn tally(&self) -> &HeatTally {
        &self.tally
    }

    /// Energy put into the contacts by the overlap dependence of the tangential stiffness
    /// (J, cumulative; docs/physics.md#stiffness-work); zero unless it is summed (the case
    /// asks for the status quantity `stiffness_work`, or [`Options::stiffness_work`]).
    pub fn stiffness_work(&self) -> f64 {
        self.stiffness_work
    }

    /// The breakage totals of `hertz/fragmentation/bruchmueller` and the broken particles
    /// waiting for the next build.
    pub fn breakage(&self) -> &BreakageTally {
        &self.breakage
    }

    /// Force, torque and drive power on each mesh and the normal load per triangle, of the
    /// last step of the last [`Simulation::advance`] call.
    pub fn loads(&self) -> &MeshLoads {
        &self.loads
    }

    /// Sub-steps of the coupled thermal update per step (1: not sub-stepped).
    pub fn thermal_substeps(&self) -> u32 {
        self.thermal_substeps
    }

    /// Wall-clock time per stage since the start or the last
    /// [`Simulation::reset_stage_times`].
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }
}

/// Changes from outside between steps, each of which only a caller can time: a
/// perturbation of a settled scene (a temperature, a spin, a new domain box), the start
/// of the next frame's wall energies once the caller has written a frame (the output
/// schedule is the caller's), and the stage times from zero for a stretch the caller
/// times. What is chosen once, before the first step, is an [`Options`] of the
/// constructor instead.
impl Simulation {
    /// Give particle `id` the temperature `t` (K) between steps, e.g. a hot particle in a
    /// settled bed (the heat it holds then differs from the tallies by the change). False,
    /// and nothing changed, if no particle has that id or there is no heat transfer.
    #[must_use]
    pub fn set_temperature(&mut self, id: u64, t: f64) -> bool {
        match (self.index_of(id), self.particles.thermal.as_mut()) {
            (Some(k), Some(th)) => {
                th.temperature[k] = t;
                true
            }
            _ => false,
        }
    }

    /// Give particle `id` the angular velocity `w` (rad/s) between steps, e.g. a spin on a
    /// settled particle. False, and nothing changed, if no particle has that id.
    #[must_use]
    pub fn set_angular_velocity(&mut self, id: u64, w: V3) -> bool {
        let Some(k) = self.index_of(id) else {
            return false;
        };
        self.particles.omega[k] = w;
        true
    }

    /// Move the domain box to `lo`..`hi` (m) and build the neighbour list again: the
    /// particles outside the new box leave now (recorded in [`Simulation::removed`]), and
    /// the periodic axes wrap at the new faces. A change in the middle of a run (a cut
    /// through a settled bed); the box a run starts with is the case's `domain`.
    pub fn set_domain(&mut self, lo: V3, hi: V3) {
        (self.domain_min, self.domain_max) = (lo, hi);
        (self.periodic.lo, self.periodic.hi) = (lo, hi);
        self.rebuild();
    }

    /// The current state has been written as an output frame: the energy each wall in
    /// place has received since the last frame (the heat-flux density of a frame) counts
    /// from now. The caller's output schedule decides which steps are frames, so the
    /// caller says when one has been written.
    pub fn frame_written(&mut self) {
        for m in self.meshes.iter_mut().filter(|m| !m.removed) {
            if let Some(th) = m.thermal.as_mut() {
                th.since_frame.fill(0.0);
            }
        }
    }

    /// Start the stage times from zero, to time the stretch of steps that follows (a
    /// benchmark times stretches in the middle of a run); the state is not changed.
    pub fn reset_stage_times(&mut self) {
        self.times = StageTimes::default();
    }
}

/// The checkpoint: the dynamic state ([`Simulation::state`]) and a simulation continued
/// from it ([`Simulation::from_state`]).
impl Simulation {
    /// The dynamic state, for a checkpoint.
    pub fn state(&self) -> SimState {
        let contacts = self.contacts_by_id();
        self.state_of(self.particles.clone(), self.nl.x_build.clone(), contacts)
    }

    /// [`Simulation::state`] lent to `f` without a copy of the particles and of the
    /// positions of the last build: they are moved into the state for the call and back
    /// after it (a checkpoint of a large run is written so without a second copy of its
    /// largest arrays).
    pub fn with_state<R>(&mut self, f: impl FnOnce(&SimState) -> R) -> R {
        let contacts = self.contacts_by_id();
        let p = std::mem::take(&mut self.particles);
        let xb = std::mem::take(&mut self.nl.x_build);
        let st = self.state_of(p, xb, contacts);
        let r = f(&st);
        (self.particles, self.nl.x_build) = (st.particles, st.x_build);
        r
    }

    /// The live contacts' states by the particles' ids.
    fn contacts_by_id(&self) -> ContactHistory {
        ContactHistory {
            pairs: self.pp.export(&self.nl, &self.particles.id),
            walls: self.wall.export(&self.particles.id),
        }
    }

    /// The dynamic state with these particles, positions of the last build and contacts
    /// (the rest from the simulation, which it does not read the particles of).
    fn state_of(
        &self,
        particles: Particles,
        x_build: Vec<V3>,
        contacts: ContactHistory,
    ) -> SimState {
        SimState {
            time: self.time,
            step: self.step,
            particles,
            x_build,
            t_build: self.nl.t_build,
            contacts,
            walls: self.wall_states(),
            tally: self.tally,
            stiffness_work: self.stiffness_work,
            rolling_dissipation: self.rolling_dissipation,
            removed: self.removed.clone(),
            attrition_removed: self.attrition_removed,
            attrition_energy: self.attrition_energy,
            breakage: self.breakage.clone(),
        }
    }

    /// The dynamic state of each mesh, in the scene's mesh order (what [`SimState::walls`]
    /// holds).
    pub fn wall_states(&self) -> Vec<WallState> {
        self.meshes
            .iter()
            .map(|m| WallState {
                id: m.id.clone(),
                removed: m.removed,
                thermal: m.thermal.as_ref().map(WallThermalState::of),
            })
            .collect()
    }

    /// Continue from a checkpointed state of a run of the same scene. The error says what
    /// does not fit (the scene must have the same meshes, triangles and thermal setup).
    pub fn from_state(
        scene: &Scene,
        st: SimState,
    ) -> std::result::Result<Simulation, StateMismatch> {
        let mut sim = Simulation::new(scene);
        walls_fit(&sim.meshes, &st.walls)?;
        if !particles_fit(&sim.particles, &st, sim.ctx.nm) {
            return Err(StateMismatch::Particles);
        }
        sim.pp
            .import(&st.contacts.pairs)
            .map_err(StateMismatch::History)?;
        sim.wall
            .import(&st.contacts.walls)
            .map_err(StateMismatch::History)?;
        sim.time = st.time;
        sim.step = st.step;
        sim.particles = st.particles;
        // the list of the last build, built again: the meshes as they stood then
        for m in &mut sim.meshes {
            if !m.motion.is_static() {
                m.pose = m.motion.pose(st.t_build);
            }
            m.removed = m.remove_at.is_some_and(|t| st.t_build >= t);
        }
        sim.nl = sim.build_list(&st.x_build, st.t_build);
        sim.pp.restore(&sim.nl, &sim.particles.id);
        sim.wall.restore(&sim.particles.id);
        for (m, w) in sim.meshes.iter_mut().zip(st.walls) {
            m.removed = w.removed;
            if let (Some(t), Some(s)) = (m.thermal.as_mut(), w.thermal) {
                t.temperature = s.temperature;
                t.heat_received = s.heat_received;
                t.conduction = s.conduction;
                t.step_in = s.step_in;
                t.since_frame = s.since_frame;
                t.vertex_temperature = s.vertex_temperature;
                t.outside_heat = s.outside_heat;
            }
        }
        sim.update_meshes();
        sim.tally = st.tally;
        sim.stiffness_work = st.stiffness_work;
        sim.rolling_dissipation = st.rolling_dissipation;
        sim.removed = st.removed;
        sim.attrition_removed = st.attrition_removed;
        sim.attrition_energy = st.attrition_energy;
        sim.breakage = st.breakage;
        Ok(sim)
    }
}

/// Stepping: [`Simulation::step`], [`Simulation::advance`], [`Simulation::run_steps`] (and
/// [`Simulation::advance_on`] on one rank of several); a neighbour build on demand
/// ([`Simulation::rebuild`], [`Simulation::drop_retired`]). The stages of a step are
/// private.
impl Simulation {
    pub(crate) fn update_meshes(&mut self) {
        for m in &mut self.meshes {
            if !m.motion.is_static() {
                m.pose = m.motion.pose(self.time);
            }
            if let Some(t) = m.remove_at {
                if self.time >= t {
                    m.removed = true;
                }
            }
        }
    }

    /// Particles that have just left the domain (through a face that is not periodic):
    /// recorded as removed now (time and step of this step, their position and velocity)
    /// and made inert until the next build.
    pub(crate) fn retire_leavers(&mut self) {
        let (lo, hi) = self.periodic.exit_box(&self.domain_min, &self.domain_max);
        let p = &mut self.particles;
        for k in 0..p.len() {
            if p.radius[k] > 0.0 && !in_domain(&p.x[k], &lo, &hi) {
                self.removed.push(Removed {
                    id: p.id[k],
                    time: self.time,
                    step: self.step,
                    x: p.x[k],
                    v: p.v[k],
                    mass: p.mass[k],
                    broken: false,
                });
                p.radius[k] = 0.0;
                self.retired += 1;
            }
        }
    }

    /// Drop the particles that left the domain since the last build (a build, if any):
    /// called before every output, so that what is written holds only the particles in
    /// the domain.
    pub fn drop_retired(&mut self) {
        if self.retired > 0 {
            self.rebuild();
        }
    }

    /// Remove particles outside the domain, replace the broken ones by their fragments,
    /// sort spatially, rebuild the lists, keep histories. Between two steps only: the
    /// replacement needs the state of a whole step.
    pub fn rebuild(&mut self) {
        self.build(true);
    }

    /// [`Simulation::rebuild`], within a step (after its drift) without the replacement
    /// of the broken particles (`replace = false`).
    pub(crate) fn build(&mut self, replace: bool) {
        let t0 = Instant::now();
        // particles outside are recorded (if they were not when they left) and dropped
        self.retire_leavers();
        // broken particles replaced by their fragments (resolved fragmentation)
        let elastic = if replace { self.replace_broken() } else { None };
        // those beyond a periodic face wrapped into the box: between builds a particle may
        // be up to half the skin past a face (its pairs and ghosts still hold the positions
        // of the build plus its travel), so the skin rule needs no change
        if self.periodic.is_on() {
            let per = self.periodic;
            self.particles.x.par_iter_mut().for_each(|x| per.wrap(x));
        }
        let p = &self.particles;
        let lo = self.domain_min;
        let keep: Vec<bool> = p.radius.iter().map(|&r| r > 0.0).collect();
        let order = spatial_order(&p.x, &p.id, &keep, &lo, self.cell);
        let old_nl = std::mem::take(&mut self.nl);
        // the live contacts' states into the history store by ids, the particles reordered
        // (and the wall stage's record of the step's contacts beside them)
        self.pp.keep(&old_nl, &self.particles.id);
        self.wall.keep(&self.particles.id);
        let builds = old_nl.builds;
        drop(old_nl);
        let (particles, wall) = (&mut self.particles, &mut self.wall);
        rayon::join(|| particles.permute(&order), || wall.permute(&order));
        self.nl = self.build_list(&self.particles.x, self.time);
        self.nl.builds = builds + 1;
        // the states from the store onto the new list, by ids
        self.pp.restore(&self.nl, &self.particles.id);
        self.wall.restore(&self.particles.id);
        self.retired = 0;
        // what the broken particles' contacts held is released with them
        if let Some(e) = elastic {
            self.breakage.energy += e - self.elastic_energy();
        }
        self.times.neighbor += t0.elapsed();
    }

    /// The neighbour list of the particles at `x` (in spatial order) at time `t`, with the
    /// ghost layer of the periodic axes, its ghosts gathered from the particles as they
    /// are now.
    fn build_list(&self, x: &[V3], t: f64) -> NeighborList {
        let (lo, h, skin) = (&self.domain_min, self.cell, self.skin);
        if !self.periodic.is_on() {
            return NeighborList::build(x, &self.particles.radius, lo, h, skin, &self.meshes, t);
        }
        let grid = crate::neighbor::ghost::Grid {
            origin: lo,
            h,
            skin,
        };
        let mut nl = NeighborList::build_periodic(
            &self.particles,
            x,
            &grid,
            &self.meshes,
            t,
            &self.periodic,
        );
        nl.ghosts.refresh(&self.particles);
        nl
    }

    fn mesh_displacement(&self) -> f64 {
        self.meshes
            .iter()
            .filter(|m| !m.removed && !m.motion.is_static())
            .map(|m| {
                m.motion
                    .max_displacement(self.nl.t_build, self.time, m.reach)
            })
            .fold(0.0, f64::max)
    }

    pub(crate) fn stopped(&self, message: String) -> Error {
        Error::Stopped {
            step: self.step,
            time: self.time,
            message,
        }
    }

    /// Advance one time step.
    pub fn step(&mut self) -> Result<()> {
        self.advance(1)
    }

    /// Advance `steps` time steps, stopping at the first error. Within one call the end of
    /// a step and the start of the next are one sweep over the particles (see
    /// [`crate::integrate::sweep`]): each particle's reverse pair shares, second half-kick
    /// and temperature update with the next first half-kick and drift (with surface
    /// heating, whose energies need the final velocities, the shares and the second
    /// half-kick are one sweep before the heat pass and the temperature update joins the
    /// next step). Every particle sees the same operations in the same order as step by
    /// step, so the result is bitwise that of `steps` single steps. Between calls the state
    /// is complete (all of a step done).
    pub fn advance(&mut self, steps: u64) -> Result<()> {
        self.advance_on(&Single, steps)
    }

    /// [`Simulation::advance`] on this rank of `c` (every rank calls it with the same
    /// `steps`; a simulation set up by [`Simulation::new_on`]). An error on any rank stops
    /// all of them at the same point of the step.
    ///
    /// Each step runs three stages, in this order:
    /// 1. start (`start_step`): the parts of the last step that its end left to the next
    ///    sweep (reverse shares, second half-kick, temperature update), fused with this
    ///    step's first half-kick and drift; the mesh poses at the new time, the particles
    ///    that left the domain, and a neighbour build when one is due;
    /// 2. contacts (`contacts`): the wall then the pair forces with the conduction of the
    ///    step, the compaction under them, the impacts and, on the last step of the call,
    ///    the loads on the meshes;
    /// 3. end (`after_forces`): with surface heating or a sub-stepped thermal update, the
    ///    second half-kick and the heat passes now; what remains of the step is handed to
    ///    the next start, or after the last step to `finish_step`, so that the call
    ///    returns with whole steps done.
    pub fn advance_on(&mut self, c: &dyn Comm, steps: u64) -> Result<()> {
        /// Steps between renewals of the spinning jobs.
        const WARM_STEPS: u64 = 32;
        // several steps: the other workers stay awake between the passes (see `KeepWarm`);
        // renewed every `WARM_STEPS` steps, since a spinning job gives up after a long
        // serial stretch
        let mut warm = None;
        let mut pending = Parts::default();
        for k in 0..steps {
            if steps > 1 && k % WARM_STEPS == 0 {
                // the old job told to stop before the new one is sent
                drop(warm.take());
                warm = KeepWarm::start();
            }
            self.start_step(c, pending)?;
            self.contacts(c, k + 1 == steps)?;
            self.step += 1;
            pending = self.after_forces(c)?;
        }
        drop(warm);
        self.finish_step(c, pending)
    }

    /// The contact stage of a step: the forces, the compaction under them, the impacts of
    /// the step and, on the `last` step of a call, the loads on the meshes (what a status
    /// row or a frame reads).
    fn contacts(&mut self, c: &dyn Comm, last: bool) -> Result<()> {
        let record = last && !self.meshes.is_empty();
        self.wall.record_loads(record);
        self.forces(c)?;
        self.compact();
        self.count_impacts(self.step + 1);
        if record {
            self.loads
                .gather(self.step + 1, &self.meshes, self.wall.loads().iter());
            self.sum_loads(c);
        }
        Ok(())
    }

    /// Complete the step that `pending` leaves unfinished, so that the state is that of a
    /// whole step.
    fn finish_step(&mut self, c: &dyn Comm, pending: Parts) -> Result<()> {
        if pending != Parts::default() {
            let t0 = Instant::now();
            let rep = self.sweep(pending);
            self.times.integrate += t0.elapsed();
            let end = self.check_end(&rep);
            self.agree(c, end)?;
        }
        Ok(())
    }

    /// With surface heating, the heat pass needs the final velocities: the second half-kick
    /// cannot wait for the next sweep.
    fn heating(&self) -> bool {
        self.heat.as_ref().is_some_and(|h| h.heating)
    }

    fn sweep(&mut self, parts: Parts) -> SweepReport {
        let (lo, hi) = self.periodic.exit_box(&self.domain_min, &self.domain_max);
        let frame = DriftFrame {
            x_build: &self.nl.x_build,
            lo: &lo,
            hi: &hi,
            gravity: &self.gravity,
        };
        let rev = self.pp.reverse();
        sweep(&mut self.particles, self.ctx.dt, parts, &frame, &rev)
    }

    /// The errors of the end of a step found by a sweep.
    fn check_end(&self, rep: &SweepReport) -> Result<()> {
        if let Some(k) = rep.bad_velocity {
            return Err(self.non_finite(k, "velocity or angular velocity"));
        }
        if let Some(k) = rep.unstable {
            let dt = self.ctx.dt;
            let Some((k, ratio)) = heat_particles::check_stability(&self.particles, dt) else {
                // refused without a finite ratio: a non-finite conductance
                return Err(self.non_finite_temperature(k));
            };
            let th = self.particles.thermal.as_ref().expect("thermal");
            return Err(self.stopped(format!(
                "the explicit temperature update of particle {} is unstable: dt Σh_c / (m c) = {ratio:.3} ≥ {STABLE_RATIO} (m c = {:.3e} J/K, Σh_c = {:.3e} W/K), beyond the thermal limit predicted before step 1 (`thermogran check`); use a timestep below {:.3e} s or less conductive materials",
                self.particles.id[k],
                th.capacity[k],
                th.conductance[k],
                STABLE_RATIO * th.capacity[k] / th.conductance[k]
            )));
        }
        if let Some(k) = rep.bad_temperature {
            return Err(self.non_finite_temperature(k));
        }
        Ok(())
    }

    /// The start of a step, after what `pending` finishes of the last one: first half-kick
    /// and drift with their checks, mesh poses, particles leaving the domain, and a
    /// neighbour build if a particle or a mesh moved too far.
    fn start_step(&mut self, c: &dyn Comm, mut pending: Parts) -> Result<()> {
        let dt = self.ctx.dt;
        // broken particles are replaced between two whole steps (resolved fragmentation,
        // one process only)
        if self.breakage_ready() {
            self.finish_step(c, pending)?;
            pending = Parts::default();
            self.rebuild();
        }
        let t0 = Instant::now();
        let rep = self.sweep(Parts {
            start: true,
            ..pending
        });
        let mut start = self.start_checks(&rep);
        if self.across.is_none() {
            // on one process a failed check stops here; across ranks it is agreed with the
            // build decision below, in one exchange
            start?;
            start = Ok(());
        }
        let drift = rep.drift;
        self.time = (self.step + 1) as f64 * dt;
        if !self.schedule.is_empty() {
            self.schedule.apply(self.time, &mut self.ctx.coeff);
        }
        self.update_meshes();
        if drift.left_domain {
            self.retire_leavers();
        }
        self.times.integrate += t0.elapsed();
        let disp = drift.max_disp_sq.sqrt();
        let wanted = 2.0 * disp > self.skin || disp + self.mesh_displacement() > self.skin;
        // on ranks the ghosts' refresh of the step goes with the agreement (counted with
        // the neighbour stage, as the refresh)
        let t1 = Instant::now();
        let build = self.agree_refresh(c, start, wanted);
        self.times.neighbor += t1.elapsed();
        if build? {
            self.build_on(c, false)?;
        }
        Ok(())
    }

    /// The errors of the first sweep of a step: those of the end of the last step, and a
    /// particle moving too far per step.
    fn start_checks(&self, rep: &SweepReport) -> Result<()> {
        self.check_end(rep)?;
        let drift = rep.drift;
        if drift.max_travel > MAX_TRAVEL_FRACTION {
            let k = drift.worst;
            let p = &self.particles;
            return Err(self.stopped(format!(
                "particle {} at {:?} moves {:.3} of its radius per step (speed {:.4} m/s, limit {MAX_TRAVEL_FRACTION}): it could tunnel through a thin wall; use a smaller timestep, or raise simulation.max_velocity so that timestep = \"auto\" allows for this speed",
                p.id[k],
                p.x[k].as_slice(),
                drift.max_travel,
                p.v[k].norm()
            )));
        }
        Ok(())
    }

    /// The contact forces of the step (walls, then pairs), with the conduction of the step.
    /// With conduction but no surface heating the walls' side of the heat is complete after
    /// the wall pass: it runs on the calling thread beside the pair passes (one serial stretch
    /// less per step: on two threads a worker left idle that long falls asleep, and waking
    /// it costs more than the stretch).
    fn forces(&mut self, c: &dyn Comm) -> Result<()> {
        // the ghosts' state of this step from their owners (counted with the neighbour
        // stage): on ranks, the other ranks' particles near this slab first
        let t0 = Instant::now();
        if let Some(d) = self.across.as_ref() {
            // the owners' state of this step came with the agreement of the step's start
            // (`start_step`), or whole with its build
            self.nl.ghosts.refresh(&d.remote);
        } else if !self.nl.ghosts.is_empty() {
            self.nl.ghosts.refresh(&self.particles);
        }
        self.times.neighbor += t0.elapsed();
        let t1 = Instant::now();
        let owner = self.pp.reverse().owner;
        let (wall_work, wall_conduction, wall_rolled) = self.wall.compute(
            &self.ctx,
            &mut self.particles,
            &self.nl,
            &self.meshes,
            owner,
        );
        self.tally.wall_conduction_to_particles += wall_conduction;
        let t2 = Instant::now();
        let beside = self.heat.is_some() && !self.heating();
        let (pair_work, pair_rolled) = {
            let (ctx, nl, pp, p) = (&self.ctx, &self.nl, &mut self.pp, &mut self.particles);
            if beside && self.across.is_none() {
                let (wall, meshes, tally) = (&self.wall, &mut self.meshes, &mut self.tally);
                let update = self.thermal_substeps == 1;
                rayon::join(
                    || wall_side(wall.as_ref(), ctx, meshes, tally, update),
                    || pp.forces(ctx, p, nl),
                )
                .1
            } else {
                pp.forces(ctx, p, nl)
            }
        };
        // on ranks the walls' side follows the pairs on this thread (it sums the
        // triangles' accumulators over the ranks)
        if beside && self.across.is_some() {
            let update = self.thermal_substeps == 1;
            self.wall_side_across(c, update)?;
        }
        self.stiffness_work += pair_work + wall_work;
        self.rolling_dissipation += pair_rolled + wall_rolled;
        // heating_rolling: both shares of a pair's rolling heat are particles' (the wall
        // contacts' shares are tallied by the walls' side)
        if self.particle_model.heat_rolling {
            self.tally.rolling[0] += pair_rolled;
        }
        self.times.walls += t2 - t1;
        self.times.pairs += t2.elapsed();
        Ok(())
    }

    /// After the forces, with surface heating: the second half-kick and the heat of the step
    /// (the walls' side beside the pair heat pass). Returns what the next sweep must do to
    /// end the step.
    fn after_forces(&mut self, c: &dyn Comm) -> Result<Parts> {
        let thermal = self.heat.is_some();
        let mut pending = Parts {
            gather: true,
            heat: false,
            end_kick: true,
            temperature: thermal,
            start: false,
        };
        let sub_stepped = self.thermal_substeps > 1;
        if !self.heating() && !sub_stepped {
            self.check_walls()?;
            return Ok(pending);
        }
        let t3 = Instant::now();
        let rep = self.sweep(Parts {
            gather: true,
            end_kick: true,
            ..Parts::default()
        });
        self.times.integrate += t3.elapsed();
        let end = self.check_end(&rep);
        self.agree(c, end)?;
        pending.gather = false;
        pending.end_kick = false;
        if !self.heating() {
            return self.sub_stepped_temperatures(pending);
        }
        let t4 = Instant::now();
        self.heat_passes(c, sub_stepped)?;
        // the shares in the share slots: added by the sweep with the temperature update,
        // or now when the update is sub-stepped
        pending.heat = true;
        if sub_stepped {
            let rep = self.sweep(Parts {
                heat: true,
                ..Parts::default()
            });
            self.check_end(&rep)?;
            pending.heat = false;
        }
        self.wear();
        self.times.heat += t4.elapsed();
        if sub_stepped {
            return self.sub_stepped_temperatures(pending);
        }
        self.check_walls()?;
        Ok(pending)
    }

    /// The heat passes of a step with surface heating, after the second half-kick: the
    /// wall stage's heat to the particles, then the ghosts' end-of-step velocities and the
    /// pair stage's heat pass beside the walls' side (which updates the walls'
    /// temperatures unless `sub_stepped`); on ranks the walls' side follows the pair pass.
    /// The pair pass's column sums are added to the heat tally.
    fn heat_passes(&mut self, c: &dyn Comm, sub_stepped: bool) -> Result<()> {
        let (hn, ht) = (self.wall_model.heat_normal, self.wall_model.heat_tangential);
        self.wall.heat_particles(
            &self.ctx,
            &mut self.particles,
            &self.meshes,
            hn,
            ht,
            &mut self.tally,
        );
        let (hn, ht) = (
            self.particle_model.heat_normal,
            self.particle_model.heat_tangential,
        );
        // the ghosts' end-of-step velocities
        if let Some(d) = self.across.as_mut() {
            d.refresh(c, &self.particles)?;
            self.nl.ghosts.refresh_motion(&d.remote);
        } else if !self.nl.ghosts.is_empty() {
            self.nl.ghosts.refresh_motion(&self.particles);
        }
        let (ctx, nl, pp, p) = (&self.ctx, &self.nl, &mut self.pp, &mut self.particles);
        let cols = if self.across.is_none() {
            let (wall, meshes, tally) = (&self.wall, &mut self.meshes, &mut self.tally);
            rayon::join(
                || wall_side(wall.as_ref(), ctx, meshes, tally, !sub_stepped),
                || pp.heat(ctx, p, nl, hn, ht),
            )
            .1
        } else {
            // on ranks the walls' side follows on this thread (it sums the triangles'
            // accumulators over the ranks)
            let cols = pp.heat(ctx, p, nl, hn, ht);
            self.wall_side_across(c, !sub_stepped)?;
            cols
        };
        for (t, c) in self.tally.particle_columns.iter_mut().zip(cols) {
            *t += c;
        }
        Ok(())
    }

    /// The compaction of the step (`history/powder`), after the forces: each particle's
    /// mean pressure from the elastic normal forces of its contacts (pairs, then walls, in
    /// particle and list order), and its state α advanced over the step under it.
    fn compact(&mut self) {
        let Some(pw) = &self.ctx.powder else { return };
        let n = self.particles.len();
        let mut load = vec![0.0; n];
        self.pp
            .normal_loads(&self.ctx, &self.particles, &self.nl, &mut load);
        self.wall
            .normal_loads(&self.ctx, &self.particles, &self.meshes, &mut load);
        let dt = self.ctx.dt;
        // the relaxation factors of the step, per material
        let factors: Vec<[f64; 2]> = pw
            .materials
            .iter()
            .map(|c| c.map_or([1.0; 2], |c| c.factors(dt)))
            .collect();
        let p = &mut self.particles;
        let Some(alpha) = p.compaction.as_mut() else {
            return;
        };
        for k in 0..n {
            let m = p.material[k] as usize;
            let Some(c) = pw.materials[m] else {
                continue;
            };
            // a retired particle (radius 0) has no contacts and no pressure
            if p.radius[k] > 0.0 {
                let pressure = mean_pressure(load[k], p.radius[k]);
                alpha[k] = c.advance(alpha[k], pressure, &factors[m]);
            }
        }
    }

    /// The wear of the step (`history/attrition`), after the heat pass: each particle's
    /// contacts' energies of the wearing models, the mass they wear off it (capped by the
    /// limit), its mass, radius, inertia and heat capacity following by the mode (velocity,
    /// spin and temperature kept), and the removed mass and the energy it took with it
    /// tallied in particle order.
    fn wear(&mut self) {
        let Some(a) = self.attrition else { return };
        let n = self.particles.len();
        let mut pairs = vec![[0.0; 2]; if a.pair.is_some() { n } else { 0 }];
        let mut walls = vec![[0.0; 2]; if a.wall.is_some() { n } else { 0 }];
        if a.pair.is_some() {
            self.pp
                .wear_energies(&self.ctx, &self.particles, &self.nl, &mut pairs);
        }
        if a.wall.is_some() {
            self.wall
                .wear_energies(&self.ctx, &self.particles, &self.meshes, &mut walls);
        }
        let g = self.gravity;
        let p = &mut self.particles;
        let Some(worn) = p.attrition.as_mut() else {
            return;
        };
        for k in 0..n {
            let dm = a.pair.map_or(0.0, |s| s.mass(pairs[k][0], pairs[k][1]))
                + a.wall.map_or(0.0, |s| s.mass(walls[k][0], walls[k][1]));
            if dm.is_nan() || dm <= 0.0 {
                continue;
            }
            let mut b = Worn {
                mass: p.mass[k],
                radius: p.radius[k],
                inertia: p.inertia[k],
                removed: worn[k],
            };
            let rem = a.remove(&mut b, dm);
            if rem.mass == 0.0 {
                continue;
            }
            self.attrition_removed += rem.mass;
            self.attrition_energy += rem.energy(p.v[k].norm_squared(), p.omega[k].norm_squared())
                - rem.mass * g.dot(&p.x[k]);
            worn[k] = b.removed;
            if a.mode == WearMode::Record {
                continue;
            }
            if let Some(t) = p.thermal.as_mut() {
                t.capacity[k] *= b.mass / p.mass[k];
            }
            p.mass[k] = b.mass;
            p.radius[k] = b.radius;
            p.inertia[k] = b.inertia;
            p.inv_mass[k] = 1.0 / b.mass;
            p.inv_inertia[k] = 1.0 / b.inertia;
        }
    }

    /// The temperatures of the step advanced in sub-steps ([`Network`]), after the step's
    /// heat is complete; the next sweep then has no temperature update to do.
    fn sub_stepped_temperatures(&mut self, mut pending: Parts) -> Result<Parts> {
        let t0 = Instant::now();
        let done = self.network.advance(
            &mut self.particles,
            &mut self.meshes,
            &self.nl,
            &self.ctx,
            self.thermal_substeps,
            &mut self.tally,
        );
        self.times.heat += t0.elapsed();
        done.map_err(|f| self.thermal_fault(&f))?;
        pending.temperature = false;
        Ok(pending)
    }

    /// A non-finite triangle temperature after the walls' own update stops the run.
    fn check_walls(&self) -> Result<()> {
        for (m, mesh) in self.meshes.iter().enumerate() {
            let Some(wt) = &mesh.thermal else { continue };
            if let (Some(t), Some(tr)) = (wt.non_finite, &wt.tracked) {
                let fault = Fault {
                    body: Body::Triangle(m, t),
                    capacity: tr.capacity[t as usize],
                    conductance: f64::NAN,
                    substeps: 1.0,
                    non_finite: true,
                };
                return Err(self.thermal_fault(&fault));
            }
        }
        Ok(())
    }

    /// The run stopped by the thermal update: which body, why, and what to do.
    fn thermal_fault(&self, f: &Fault) -> Error {
        let body = match f.body {
            Body::Particle(k) => format!("particle {}", self.particles.id[k]),
            Body::Triangle(m, t) => format!("triangle {t} of mesh \"{}\"", self.meshes[m].id),
        };
        let why = if f.non_finite {
            let known = if f.conductance.is_nan() {
                format!("heat capacity {:.3e} J/K", f.capacity)
            } else {
                format!(
                    "heat capacity {:.3e} J/K, conductance {:.3e} W/K this step, {} sub-steps",
                    f.capacity, f.conductance, f.substeps
                )
            };
            format!(
                "the temperature of {body} is not finite: the thermal update diverged ({known})"
            )
        } else {
            format!(
                "the thermal update of {body} would need {:.3e} sub-steps of this time step (limit {MAX_SUBSTEPS}): its conductance this step Σh = {:.3e} W/K against a heat capacity of {:.3e} J/K (thermal limit ½ C / Σh = {:.3e} s)",
                f.substeps,
                f.conductance,
                f.capacity,
                STABLE_RATIO * f.capacity / f.conductance
            )
        };
        self.stopped(format!(
            "{why}; the thermal limits predicted before step 1 (`thermogran check`) did not allow for this: check thermalConductivity, thermalCapacity and heat_transfer.thickness, or use a smaller timestep"
        ))
    }

    fn non_finite_temperature(&self, k: usize) -> Error {
        let th = self.particles.thermal.as_ref().expect("thermal");
        self.thermal_fault(&Fault {
            body: Body::Particle(k),
            capacity: th.capacity[k],
            conductance: th.conductance[k],
            substeps: 1.0,
            non_finite: true,
        })
    }

    fn non_finite(&self, k: usize, what: &str) -> Error {
        let p = &self.particles;
        self.stopped(format!(
            "particle {} has a non-finite {what} (x = {:?}, v = {:?}, ω = {:?}); the contact forces exploded: check the time step and the material stiffness",
            p.id[k],
            p.x[k].as_slice(),
            p.v[k].as_slice(),
            p.omega[k].as_slice()
        ))
    }

    /// Advance `steps` time steps, stopping at the first error.
    /// (Particles that left the domain are dropped at the end.)
    pub fn run_steps(&mut self, steps: u64) -> Result<()> {
        self.advance(steps)?;
        self.drop_retired();
        Ok(())
    }
}

/// The energies and the status quantities by name.
impl Simulation {
    /// Stored elastic energy of all contacts (normal springs + tangential springs) (J).
    pub fn elastic_energy(&self) -> f64 {
        self.pp.stored_energy(&self.ctx, &self.particles, &self.nl)
            + self
                .wall
                .stored_energy(&self.ctx, &self.particles, &self.meshes)
    }

    /// Kinetic energy of the particles, translational and rotational (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.particles.kinetic_energy()
    }

    /// Gravitational potential energy of the particles (J), relative to the origin.
    pub fn potential_energy(&self) -> f64 {
        self.particles.potential_energy(&self.gravity)
    }

    /// Index of a particle by id.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.particles.id.iter().position(|&i| i == id)
    }

    /// A status quantity by name (cases/README.md, docs/output.md).
    pub fn quantity(&self, name: &str) -> Option<f64> {
        let p = &self.particles;
        Some(match name {
            "time" => self.time,
            "step" => self.step as f64,
            "particles" => p.len() as f64,
            "kinetic_energy" => self.kinetic_energy(),
            "potential_energy" => self.potential_energy(),
            "elastic_energy" => self.elastic_energy(),
            "stiffness_work" => self.stiffness_work,
            "rolling_dissipation" => self.rolling_dissipation,
            "heat_to_particles" => self.tally.to_particles(),
            "heat_to_walls" => self.tally.to_walls(),
            "heat_generated" => self.tally.generated(),
            "wall_heat" => self
                .meshes
                .iter()
                .filter_map(|m| m.thermal.as_ref())
                .map(heat_received)
                .sum(),
            "mean_temperature" => mean_temperature(&p.thermal.as_ref()?.temperature),
            "max_temperature" => p
                .thermal
                .as_ref()?
                .temperature
                .iter()
                .cloned()
                .fold(f64::NEG_INFINITY, f64::max),
            "removed" => self.removed.iter().filter(|r| !r.broken).count() as f64,
            "removed_mass" => self
                .removed
                .iter()
                .filter(|r| !r.broken)
                .map(|r| r.mass)
                .sum(),
            "broken" => self.breakage.broken as f64,
            "fragments" => self.breakage.fragments as f64,
            "breakage_energy" => self.breakage.energy,
            "removed_mass_attrition" => self.attrition_removed,
            "attrition_energy" => self.attrition_energy,
            s if s.starts_with("mesh:") => return self.mesh_quantity(&s["mesh:".len()..]),
            "contacts" => self.pp.contacts() as f64,
            "wall_contacts" => self.wall.contacts() as f64,
            "ghosts" => self.nl.ghosts.len() as f64,
            s if s.starts_with("surfaceHeating_") => {
                let c: usize = s["surfaceHeating_".len()..].parse().ok()?;
                match c {
                    1..=6 => self.tally.particle_columns[c - 1],
                    7 | 8 => self.tally.rolling[c - 7],
                    _ => return None,
                }
            }
            _ => return None,
        })
    }

    /// The status quantity `mesh:<id>:<what>` (`rest` is `<id>:<what>`): `heat`, the heat
    /// the mesh received (J), or a load of the last step ([`MeshLoads::quantity`]: force,
    /// torque, power). `None` for an unknown mesh or quantity, and for `heat` on a mesh
    /// without a thermal field.
    fn mesh_quantity(&self, rest: &str) -> Option<f64> {
        let (id, what) = rest.rsplit_once(':')?;
        let k = self.meshes.iter().position(|m| m.id == id)?;
        if what != "heat" {
            return self.loads.quantity(k, what);
        }
        Some(heat_received(self.meshes[k].thermal.as_ref()?))
    }
}
