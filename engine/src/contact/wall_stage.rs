//! Particle–wall contacts of one step, composed as
//! `WallStage<Normal, Tangential, Heat, Rolling>` (docs/architecture.md#composition).
//!
//! The force sums arrive holding gravity (the integrator's first half-kick starts them);
//! in parallel over the particles that have wall candidates in the neighbour list (`near`;
//! the others are not visited), each finds its contacts with the meshes (in each mesh's
//! reference frame, [`sphere_mesh_contacts`]), applies the laws with the exact surface
//! velocity of the wall at the contact point, and writes only its own force, torque,
//! conduction and contact records. With surface heating, the particles' shares of the
//! heat follow after the final velocities ([`WallStageDyn::heat_particles`]). The walls'
//! shares (conduction and heating) are then added to the triangles in (mesh, triangle,
//! particle id) order ([`WallStageDyn::wall_shares`], [`add_wall_shares`]: sequential, the
//! same for any particle order and any number of ranks; it runs beside the pair passes). The history of a contact is keyed by (mesh, patch): it follows the contact
//! across coplanar neighbours and restarts only when the contact really ends.

use super::history::{IdIndex, Layout, WallEntry, WallTable};
use super::kernel::{eval, get3, row, Batch, Geometry, KernelCtx, LANES};
use super::mesh_load::{LoadRec, LoadRecs};
use super::pair_stage::StepCtx;
use super::wall::{sphere_mesh_contacts, WallHit};
use crate::heat::{
    add_modes, dissipated, heat_view, split, with_heating_modes, HeatMode, HeatTally, ModeEnergies,
    MODES,
};
use crate::laws::attrition::wear_energies;
use crate::laws::conduction::overlap_circle_sq_wall;
use crate::laws::normal::NormalLaw;
use crate::laws::powder::Powder;
use crate::laws::registry::RollingModel;
use crate::laws::rolling::{rolling_spring_energy, RollingMode};
use crate::laws::state::{ContactState, SpringState};
use crate::laws::tangential::{TangentialCap, TangentialLaw, TangentialSpring};
use crate::laws::tempdep::wall_friction;
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::neighbor::{NeighborList, NEWTON_BLOCK};
use crate::particles::Particles;
use crate::pool::{follow_owners, run_affine, SlotWriter, AFFINE_BLOCKS};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;
use std::marker::PhantomData;

/// The state of one wall contact of a particle: its laws' states (normal, tangential,
/// rolling), by mesh and patch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallSpring<C> {
    /// Index of the mesh, in the scene's mesh order.
    pub mesh: u16,
    /// The flat patch of the mesh the contact is on.
    pub patch: u32,
    /// The contact's laws' states.
    pub state: C,
}

/// What the heat pass needs of one wall contact.
#[derive(Debug, Clone, Copy, Default)]
pub struct WallRec {
    /// Index of the mesh, in the scene's mesh order.
    pub mesh: u16,
    /// Index of the triangle touched.
    pub tri: u32,
    /// Unit normal from the wall to the particle centre (current pose).
    pub n: V3,
    /// Contact point on the wall (m, current pose).
    pub point: V3,
    /// Lever arm: distance from the contact point to the particle centre (m).
    pub lever: f64,
    /// Damping part of the normal force along n (N).
    pub f_nd: f64,
    /// Damping part of the tangential force (N).
    pub f_td: V3,
    /// Energy dissipated by slip this step (J).
    pub e_slip: f64,
    /// Conduction into the particle (W).
    pub q: f64,
    /// Particle's share of the partition.
    pub beta_p: f64,
    /// Rolling dissipation of this step (J), with `heating_rolling` (zero otherwise): the
    /// particle's share is added to its `dq` by the force pass, the wall's by the walls'
    /// side.
    pub e_roll: f64,
    /// The wall's shares of this step (J), filled by the heat pass.
    pub e_wall: ModeEnergies,
}

/// What one wall contact gives its triangle in a step (see [`add_wall_shares`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallShare {
    /// Index of the mesh, in the scene's mesh order.
    pub mesh: u16,
    /// Index of the triangle touched.
    pub tri: u32,
    /// The particle's id.
    pub id: u64,
    /// The heat received by mode (J): normal damping, tangential damping, slip.
    pub modes: ModeEnergies,
    /// The wall's share of the rolling heat (J, `heating_rolling`), received with the slip.
    pub roll: f64,
    /// The heat conducted into the wall (J).
    pub cond: f64,
}

/// The step's wall shares added to the triangles' accumulators (heat received by mode,
/// conducted, received in the step and since the last frame): with `by_id` in the order of
/// (mesh, triangle, particle id), the same bits for any order of the shares, so for any
/// thread count, particle order or number of ranks (whose shares are gathered first);
/// otherwise in the order given (the particles' order: `simulation.sum_order = "list"`).
pub fn add_wall_shares(meshes: &mut [WallMesh], shares: &mut [WallShare], by_id: bool) {
    if by_id {
        // the bits of the values break a tie of keys (a particle touching one triangle
        // twice): a total order, whatever order the shares came in
        shares.sort_unstable_by_key(|s| {
            (
                s.mesh,
                s.tri,
                s.id,
                s.cond.to_bits(),
                s.roll.to_bits(),
                s.modes.map(f64::to_bits),
            )
        });
    }
    for s in shares.iter() {
        let Some(wt) = meshes[s.mesh as usize].thermal.as_mut() else {
            continue;
        };
        let t = s.tri as usize;
        let mut heat: f64 = s.modes.iter().sum();
        for c in 0..3 {
            wt.heat_received[t][c] += s.modes[c];
        }
        if s.roll != 0.0 {
            wt.heat_received[t][2] += s.roll;
            heat += s.roll;
        }
        wt.conduction[t] += s.cond;
        wt.step_in[t] += heat + s.cond;
        wt.since_frame[t] += heat + s.cond;
    }
}

/// The wall contacts' states of one particle (two inline, more on the heap).
pub type Springs<C> = SmallVec<[WallSpring<C>; 2]>;

/// A wall contact's state: the normal, tangential and rolling laws' states.
type State<N, T, R> = (
    <N as NormalLaw>::State,
    <T as TangentialLaw>::State,
    <R as RollingMode>::State,
);
/// The heat records of one particle's wall contacts (two inline, more on the heap).
pub type Recs = SmallVec<[WallRec; 2]>;

/// The particle–wall contact stage as the simulation drives it, whatever its laws and heat mode (the composed [`WallStage`] behind a trait object).
pub trait WallStageDyn: Send + Sync {
    /// Adds the wall forces and torques to `p.force`, `p.torque` (which hold gravity), and
    /// with heat transfer the conduction of the step with the walls to the particles' `dq`
    /// and `conductance` (temperatures of the start of the step). Returns the tangential
    /// stiffness work of the step (J; see `NormalLaw::dkt_ddelta`), the heat conducted
    /// from the walls into the particles (J) and the energy the rolling resistance
    /// dissipated (J).
    fn compute(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        meshes: &[WallMesh],
        owner: &[u8],
    ) -> (f64, f64, f64);
    /// Surface heating of the wall contacts after the final velocities, particle side: the
    /// particles' shares into their `dq` (and tracked columns), the walls' kept for
    /// [`WallStageDyn::wall_side`]. Nothing without surface heating.
    fn heat_particles(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        meshes: &[WallMesh],
        heat_n: bool,
        heat_t: bool,
        tally: &mut HeatTally,
    );
    /// The whole energies each particle's wall contacts dissipated this step as the wear
    /// reads them (`laws::attrition::wear_energies`: slip, damping; every mode), added to
    /// `w`. From the records of the heat pass: nothing without surface heating.
    fn wear_energies(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh], w: &mut [[f64; 2]]);
    /// The elastic normal force of each wall contact of the last pass, added to `load` of
    /// its particle, in particle and contact order (N).
    fn normal_loads(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh], load: &mut [f64]);
    /// The impacts of the step: each wall contact born in this step under a law that
    /// counts impacts (`NormalLaw::impact_speed`) as its particle and its normal approach
    /// speed (m/s), added to `out` in particle order.
    fn impacts(&self, out: &mut Vec<(u32, f64)>);
    /// The walls' side of the step's heat (conduction, and the heating shares once
    /// [`WallStageDyn::heat_particles`] has run) on the thermal meshes, one [`WallShare`]
    /// per contact, to be added to the triangles by [`add_wall_shares`]; the wall modes
    /// and the rolling heat tallied in particle order. Reads only the stage's records: it
    /// can run beside the pair passes.
    fn wall_shares(
        &self,
        ctx: &StepCtx,
        meshes: &[WallMesh],
        tally: &mut HeatTally,
    ) -> Vec<WallShare>;
    /// Reorder the step's contacts (for the contact count and the stored energy) after a
    /// rebuild (new `k` = old `order[k]`).
    fn permute(&mut self, order: &[u32]);
    /// Put the live wall contacts into the history store by ids (`ids`: the particles'
    /// ids in the current order), before the particles are reordered.
    fn keep(&mut self, ids: &[u64]);
    /// Take the stored contacts back by ids (`ids`: the new order; a particle no longer
    /// there loses its contacts) and empty the store.
    fn restore(&mut self, ids: &[u64]);
    /// The live wall contacts by ids, flat (for a checkpoint).
    fn export(&self, ids: &[u64]) -> WallTable;
    /// Fill the history store from a checkpoint's table (then [`WallStageDyn::restore`]).
    fn import(&mut self, t: &WallTable) -> Result<(), crate::contact::history::HistoryMismatch>;
    /// Stored elastic energy of all wall contacts (J).
    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh]) -> f64;
    /// Number of wall contacts in the last step.
    fn contacts(&self) -> usize;
    /// Keep a [`LoadRec`] of every wall contact in the next calls of
    /// [`WallStageDyn::compute`] (nothing is kept while off).
    fn record_loads(&mut self, on: bool);
    /// The records of the last step computed with [`WallStageDyn::record_loads`] on, one
    /// list per particle of `near`, in particle order.
    fn loads(&self) -> &[LoadRecs];
}

/// What the wall heat pass works on: the step context, the particles, the meshes, the
/// stage's `near`, `work` and `recs`, the run's tally.
type WallHeatArgs<'a> = (
    &'a StepCtx,
    &'a mut Particles,
    &'a [WallMesh],
    &'a [u32],
    &'a [(f64, f64, f64, u32)],
    &'a mut [Recs],
    &'a mut HeatTally,
);

/// The particle side of the wall contacts' surface heating with the heating switches
/// `HEAT_N`, `HEAT_T` (see [`WallStageDyn::heat_particles`]): the dissipated energies of
/// each record (velocity-Verlet work of the damping forces with the end-of-step
/// velocities), the particle's share added to its `dq` (and tracked columns 4–6), the
/// wall's kept in the record for the wall side; in parallel over the particles near a wall,
/// each writing only its own state; the tally in particle order.
fn wall_heat_pass<H: HeatMode, const HEAT_N: bool, const HEAT_T: bool>(a: WallHeatArgs) {
    let (ctx, p, meshes, near, work, recs, tally) = a;
    let dt = ctx.dt;
    let (v, omega, th, heating) = heat_view(p, H::TRACK);
    let qw = SlotWriter::new(&mut th.dq);
    let tw = heating.map(SlotWriter::new);
    let per: Vec<ModeEnergies> = near
        .par_iter()
        .zip(work)
        .zip(recs.par_iter_mut())
        .with_min_len(64)
        .map(|((&i, w), recs)| {
            if w.3 == 0 {
                return [0.0; MODES];
            }
            let i = i as usize;
            let mut m = [0.0; MODES];
            for r in recs.iter_mut() {
                let vw = meshes[r.mesh as usize].pose.surface_velocity(&r.point);
                let vc = v[i] - vw - (omega[i] * r.lever).cross(&r.n);
                let e = dissipated::<HEAT_N, HEAT_T>(r.f_nd, &r.f_td, r.e_slip, &vc, &r.n, dt);
                let (sp, sw) = split(&e, r.beta_p);
                r.e_wall = sw;
                add_modes(&mut m, &sp);
            }
            // SAFETY: `near` holds distinct indices < n (made from the same list), so
            // each task takes a different particle
            unsafe { *qw.get(i) += m.iter().sum::<f64>() };
            if let Some(tw) = tw {
                let t = unsafe { tw.get(i) };
                add_modes(&mut t[MODES..], &m);
            }
            m
        })
        .collect();
    for m in per {
        add_modes(&mut tally.particle_columns[MODES..], &m);
    }
}

/// The particle–wall contact stage of one composition of laws: normal `N`, tangential `T`, heat mode `H`, rolling `R`.
pub struct WallStage<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> {
    /// The normal law.
    pub law: N,
    /// How Coulomb bounds the tangential force (`tangential_cap`).
    pub cap: TangentialCap,
    /// `tangential_spring`: what the spring does on unloading.
    pub spring_model: TangentialSpring,
    /// The rolling resistance (`rolling_friction`).
    pub rolling: RollingModel,
    /// `heating_rolling`: the rolling dissipation heats the particle and the wall (split
    /// by the partition).
    pub heat_rolling: bool,
    /// Per particle, its wall contacts' states (only when the laws keep state).
    pub springs: Vec<Springs<State<N, T, R>>>,
    /// The history store between [`WallStageDyn::keep`] and [`WallStageDyn::restore`].
    pub kept: Vec<WallEntry<State<N, T, R>>>,
    /// The step's heat records, by position in `near` (only with heat transfer).
    pub recs: Vec<Recs>,
    /// Contacts found in the last step, per particle (for diagnostics and the energy budget).
    pub hits: Vec<SmallVec<[(u16, f64); 2]>>,
    /// Per particle of `near`: the step's stiffness work, wall conduction, rolling
    /// dissipation and number of contacts (the heat passes skip the particles without one).
    pub work: Vec<(f64, f64, f64, u32)>,
    /// Particles with wall candidates in the current neighbour list, ascending; the others
    /// have no contact, history or record and are not visited.
    pub near: Vec<u32>,
    /// The particles' ids in their order since the last [`WallStageDyn::restore`] (the
    /// order of a neighbour build): what [`WallStageDyn::wall_shares`] sorts by.
    pub ids: Vec<u64>,
    /// `builds` of the neighbour list `near` was made for.
    near_build: Option<u64>,
    /// The contacts' loads by position in `near`, kept only while `record` is on.
    pub loads: Vec<LoadRecs>,
    record: bool,
    _m: PhantomData<(T, H, R)>,
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> WallStage<N, T, H, R> {
    /// Whether a contact keeps state from step to step (one of its laws has state).
    const KEEP: bool = <State<N, T, R> as ContactState>::LEN > 0;

    /// An empty stage for the laws given (no contacts yet).
    pub fn new(law: N, cap: TangentialCap, rolling: RollingModel) -> Self {
        WallStage {
            law,
            cap,
            spring_model: TangentialSpring::default(),
            rolling,
            heat_rolling: false,
            springs: Vec::new(),
            kept: Vec::new(),
            recs: Vec::new(),
            hits: Vec::new(),
            work: Vec::new(),
            near: Vec::new(),
            ids: Vec::new(),
            near_build: None,
            loads: Vec::new(),
            record: false,
            _m: PhantomData,
        }
    }
}

/// Where the wall pass writes, by particle (forces, torques, contact logs, states, heat)
/// or by position in `near` (heat records, loads): each particle and position is written
/// by the one task that takes it (`near` holds distinct particles).
struct WallWriters<S> {
    force: SlotWriter<V3>,
    torque: SlotWriter<V3>,
    hits: SlotWriter<SmallVec<[(u16, f64); 2]>>,
    springs: SlotWriter<Springs<S>>,
    recs: SlotWriter<Recs>,
    loads: SlotWriter<LoadRecs>,
    dq: SlotWriter<f64>,
    cond: SlotWriter<f64>,
}

/// What the wall pass reads, the same for every particle: the step, the kernel's settings,
/// the particles, the meshes, the near particles and the effects' inputs.
struct WallPass<'a, N: NormalLaw, T: TangentialLaw, H, R: RollingMode> {
    ctx: &'a StepCtx,
    kc: KernelCtx<N>,
    p: &'a Particles,
    nl: &'a NeighborList,
    meshes: &'a [WallMesh],
    near: &'a [u32],
    /// The particles' temperatures (heat transfer only).
    temps: Option<&'a [f64]>,
    /// `history/powder` with its wall contacts: the law and the compaction states.
    powder: Option<(&'a Powder, &'a [f64])>,
    /// `heating_rolling` (only with rolling and surface heating).
    heat_rolling: bool,
    /// Whether the contacts' loads are kept.
    record: bool,
    out: WallWriters<State<N, T, R>>,
    _m: PhantomData<H>,
}

/// A wall contact waiting in the batch: whose it is and where (the batch's rows hold its
/// geometry and states).
#[derive(Debug, Clone, Copy)]
struct Found {
    /// Position of the particle in `near`, and in the chunk.
    k: u32,
    c: u32,
    /// The mesh, the triangle and the patch touched.
    mesh: u16,
    tri: u32,
    patch: u32,
    /// Contact point (current pose), lever arm and the wall's velocity there.
    point: V3,
    lever: f64,
    v_wall: V3,
}

/// A near particle's sums over its wall contacts: stiffness work, conduction (J) and
/// conductance, rolling dissipation, its share of the rolling heat, contacts.
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    work: f64,
    q_in: f64,
    g_in: f64,
    rolled: f64,
    roll_p: f64,
    n: u32,
}

/// A task's scratch: the contact search's buffers, a particle's old states, the batch
/// of contacts waiting for the laws and the chunk's sums.
struct Scratch<S> {
    raw: Vec<WallHit>,
    hits: Vec<WallHit>,
    cands: Vec<u32>,
    old: Springs<S>,
    pending: Pending,
}

/// The contacts found and not yet evaluated, and the chunk's particles' sums.
struct Pending {
    batch: Box<Batch>,
    found: Vec<Found>,
    acc: Vec<Acc>,
}

impl<S> Scratch<S> {
    fn new() -> Self {
        Scratch {
            raw: Vec::new(),
            hits: Vec::new(),
            cands: Vec::new(),
            old: Springs::new(),
            pending: Pending {
                batch: Box::new(Batch::new()),
                found: Vec::with_capacity(LANES),
                acc: Vec::new(),
            },
        }
    }
}

/// Near particles per task when the tasks do not follow the blocks' owners.
const NEAR_CHUNK: usize = 32;

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> WallPass<'_, N, T, H, R> {
    /// Whether a contact keeps state from step to step (one of its laws has state).
    const KEEP: bool = <State<N, T, R> as ContactState>::LEN > 0;

    /// Every near particle, in parallel: in spans of `AFFINE_BLOCKS` blocks first offered
    /// to the thread that ran those blocks in the last pair pass (and swept them since),
    /// or in chunks of `NEAR_CHUNK`. `work` gets each near particle's stiffness work, wall
    /// conduction, rolling dissipation and number of contacts.
    fn run_all(&self, owner: &[u8], work: &mut Vec<(f64, f64, f64, u32)>) {
        let near = self.near;
        work.clear();
        work.resize(near.len(), (0.0, 0.0, 0.0, 0));
        if follow_owners(owner, self.p.len()) {
            let span = AFFINE_BLOCKS * NEWTON_BLOCK;
            let mut chunks = Vec::new();
            let (mut rest, mut k0) = (&mut work[..], 0);
            while k0 < near.len() {
                let b = near[k0] as usize / span;
                let k1 = k0 + near[k0..].partition_point(|&i| i as usize / span == b);
                let (head, tail) = std::mem::take(&mut rest).split_at_mut(k1 - k0);
                chunks.push((k0, head));
                (rest, k0) = (tail, k1);
            }
            run_affine(
                chunks,
                |c: &(usize, &mut [(f64, f64, f64, u32)])| {
                    owner[near[c.0] as usize / NEWTON_BLOCK] as usize
                },
                |(k0, out): (usize, &mut [(f64, f64, f64, u32)])| {
                    self.run(&mut Scratch::new(), k0, out)
                },
                (),
                |_, _| (),
            );
        } else {
            work.par_chunks_mut(NEAR_CHUNK)
                .enumerate()
                .for_each_init(Scratch::new, |sc, (c, out)| {
                    self.run(sc, c * NEAR_CHUNK, out)
                });
        }
    }

    /// The near particles `k0..k0 + out.len()` of `near`: their contacts found
    /// ([`WallPass::particle`]), evaluated in batches ([`WallPass::flush`]), then each
    /// particle's sums added to its heat ([`WallPass::finish`]) and written to `out`.
    fn run(&self, sc: &mut Scratch<State<N, T, R>>, k0: usize, out: &mut [(f64, f64, f64, u32)]) {
        sc.pending.acc.clear();
        sc.pending.acc.resize(out.len(), Acc::default());
        for c in 0..out.len() {
            self.particle(sc, c, k0 + c);
        }
        self.flush(&mut sc.pending);
        for (c, w) in out.iter_mut().enumerate() {
            let i = self.near[k0 + c] as usize;
            *w = self.finish(i, &sc.pending.acc[c]);
        }
    }

    /// Near particle `near[k]` (`c` in the chunk): its lists of the step emptied (its old
    /// states kept aside for the search), then its contacts with each mesh (in the mesh's
    /// reference frame, [`sphere_mesh_contacts`]) pushed into the batch.
    fn particle(&self, sc: &mut Scratch<State<N, T, R>>, c: usize, k: usize) {
        let i = self.near[k] as usize;
        // SAFETY (all writers here): `near` holds distinct particle indices < n, and the
        // arrays have n entries (springs only when kept), the records and loads one per
        // position k in `near` (records only with heat transfer, loads while recording)
        unsafe { self.out.hits.get(i) }.clear();
        sc.old.clear();
        if Self::KEEP {
            sc.old.extend(unsafe { self.out.springs.get(i) }.drain(..));
        }
        if H::CONDUCTION {
            unsafe { self.out.recs.get(k) }.clear();
        }
        if self.record {
            unsafe { self.out.loads.get(k) }.clear();
        }
        let list = self.nl.walls_of(i);
        let ri = self.p.radius[i];
        let mut start = 0;
        while start < list.len() {
            let m = list[start].0;
            sc.cands.clear();
            while start < list.len() && list[start].0 == m {
                sc.cands.push(list[start].1);
                start += 1;
            }
            let mesh = &self.meshes[m as usize];
            if mesh.removed {
                continue;
            }
            let c_ref = mesh.pose.inverse_apply(&self.p.x[i]);
            sphere_mesh_contacts(mesh, &c_ref, ri, &sc.cands, &mut sc.raw, &mut sc.hits);
            for h in &sc.hits {
                self.push(&mut sc.pending, &sc.old, (c, k), m, h);
            }
        }
    }

    /// A contact of near particle `k` (`c` in the chunk) with triangle feature `h` of mesh
    /// `m` into the batch (evaluated first when full): its geometry with the exact surface
    /// velocity of the wall at the contact point, its old states by (mesh, patch), its pair
    /// coefficients (with `history/tempdep` μ from the particle's and the triangle's
    /// temperatures).
    fn push(
        &self,
        pend: &mut Pending,
        old: &Springs<State<N, T, R>>,
        (c, k): (usize, usize),
        m: u16,
        h: &WallHit,
    ) {
        if pend.batch.is_full() {
            self.flush(pend);
        }
        let (p, mesh) = (self.p, &self.meshes[m as usize]);
        let i = self.near[k] as usize;
        let ri = p.radius[i];
        let nrm = mesh.pose.apply_vector(&h.normal);
        let point = mesh.pose.apply(&h.point);
        let delta = ri - h.dist;
        let v_wall = mesh.pose.surface_velocity(&point);
        let vr = p.v[i] - v_wall;
        let vn = vr.dot(&nrm);
        let g = Geometry {
            n: nrm,
            delta,
            r_star: ri,
            m_star: p.mass[i],
            vn,
            vt: (vr - nrm * vn) - (p.omega[i] * h.dist).cross(&nrm),
            a2: if H::CONDUCTION {
                overlap_circle_sq_wall(ri, delta)
            } else {
                0.0
            },
            wr: p.omega[i] - mesh.pose.omega,
        };
        let s0: State<N, T, R> = if Self::KEEP {
            old.iter()
                .find(|s| s.mesh == m && s.patch == h.patch)
                .map_or_else(Default::default, |s| s.state)
        } else {
            Default::default()
        };
        let pc = self.ctx.pair(p.material[i], mesh.material);
        let pc = if T::TEMPERATURE_FRICTION {
            wall_friction(
                pc,
                self.ctx.wall_friction.as_ref(),
                self.temps.map(|t| t[i]),
                mesh.thermal.as_ref().map(|w| w.temperature[h.tri as usize]),
            )
        } else {
            *pc
        };
        let mut ns = [0.0];
        s0.0.put(&mut ns);
        pend.batch
            .push(&g, s0.1.spring(), s0.2.spring(), ns[0], &pc);
        pend.found.push(Found {
            k: k as u32,
            c: c as u32,
            mesh: m,
            tri: h.tri,
            patch: h.patch,
            point,
            lever: h.dist,
            v_wall,
        });
    }

    /// The laws of the batch's contacts (with `history/powder` μ from each particle's
    /// compaction state first), their results added in order, the batch emptied.
    fn flush(&self, pend: &mut Pending) {
        if pend.found.is_empty() {
            return;
        }
        if let Some((pw, alpha)) = self.powder {
            let (found, near, mat) = (&pend.found, self.near, &self.p.material);
            pend.batch.map_friction(|l, mu| {
                let i = near[found[l].k as usize] as usize;
                // `laws::powder::wall_coeff`: μ₀ times the particle's normalised state
                mu * pw.level(mat[i], alpha[i])
            });
        }
        eval::<N, T, H, R, ()>(&mut pend.batch, &mut (), &self.kc);
        if self.heat_rolling {
            self.apply::<true>(pend);
        } else {
            self.apply::<false>(pend);
        }
        if self.record {
            self.record_loads(pend);
        }
        pend.batch.len = 0;
        pend.found.clear();
    }

    /// Each evaluated contact added to its particle, in the order found: its states kept,
    /// force and torque summed, the contact logged, with heat transfer its conduction and
    /// heat record (with `HEAT_ROLL`, `heating_rolling`, the rolling heat's shares).
    #[inline(always)]
    fn apply<const HEAT_ROLL: bool>(&self, pend: &mut Pending) {
        let (b, out) = (&pend.batch.r, &self.out);
        for (l, fd) in pend.found.iter().enumerate() {
            // SAFETY (all writers below): as in `particle`; the contact is of particle i
            // of this task's chunk, which no other task takes
            let i = self.near[fd.k as usize] as usize;
            let acc = &mut pend.acc[fd.c as usize];
            acc.n += 1;
            if Self::KEEP {
                if self.kc.stiffness_work {
                    acc.work += b[row::STIFF][l];
                }
                let state = (
                    N::State::get(&[b[row::NS][l]]),
                    T::State::keep(get3(b, row::S, l)),
                    R::State::keep(get3(b, row::ROLL, l)),
                );
                let (mesh, patch) = (fd.mesh, fd.patch);
                let w = WallSpring { mesh, patch, state };
                unsafe { out.springs.get(i) }.push(w);
            }
            let e_roll = b[row::E_ROLL][l];
            if R::ON {
                acc.rolled += e_roll;
            }
            let beta = b[row::BETA][l];
            if HEAT_ROLL {
                acc.roll_p += beta * e_roll;
            }
            let f = get3(b, row::F, l);
            *unsafe { out.force.get(i) } += f;
            let tq = unsafe { out.torque.get(i) };
            *tq += get3(b, row::T, l) * fd.lever;
            if R::ON {
                *tq += get3(b, row::M_R, l);
            }
            unsafe { out.hits.get(i) }.push((fd.mesh, b[row::DELTA][l]));
            if H::CONDUCTION {
                self.conduct::<HEAT_ROLL>(b, l, fd, acc);
            }
        }
    }

    /// Conduction of evaluated contact `l` with the triangle (none where the mesh has no
    /// temperature) into its particle's sums, and its heat record.
    #[inline(always)]
    fn conduct<const HEAT_ROLL: bool>(
        &self,
        b: &[[f64; LANES]; row::ROWS],
        l: usize,
        fd: &Found,
        acc: &mut Acc,
    ) {
        let i = self.near[fd.k as usize] as usize;
        let hc = b[row::HC][l];
        let (q, hc) = match (&self.meshes[fd.mesh as usize].thermal, self.temps) {
            (Some(wt), Some(t)) => (hc * (wt.temperature[fd.tri as usize] - t[i]), hc),
            _ => (0.0, 0.0),
        };
        acc.q_in += q * self.kc.dt;
        acc.g_in += hc;
        let heat = |q: usize| if H::HEATING { b[q][l] } else { 0.0 };
        let r = WallRec {
            mesh: fd.mesh,
            tri: fd.tri,
            n: get3(b, row::N, l),
            point: fd.point,
            lever: fd.lever,
            f_nd: heat(row::F_ND),
            f_td: V3::new(heat(row::F_TD), heat(row::F_TD + 1), heat(row::F_TD + 2)),
            e_slip: heat(row::E_SLIP),
            q,
            beta_p: b[row::BETA][l],
            e_roll: if HEAT_ROLL { b[row::E_ROLL][l] } else { 0.0 },
            e_wall: [0.0; 3],
        };
        // SAFETY: as in `particle`: one record list per position in `near`, this task's
        unsafe { self.out.recs.get(fd.k as usize) }.push(r);
    }

    /// A [`LoadRec`] of each evaluated contact, in the order found.
    fn record_loads(&self, pend: &Pending) {
        let b = &pend.batch.r;
        for (l, fd) in pend.found.iter().enumerate() {
            let f = get3(b, row::F, l);
            let ld = LoadRec {
                mesh: fd.mesh,
                tri: fd.tri,
                f,
                point: fd.point,
                normal: f.dot(&get3(b, row::N, l)),
                v_wall: fd.v_wall,
                couple: if R::ON {
                    get3(b, row::M_R, l)
                } else {
                    V3::zeros()
                },
            };
            // SAFETY: as in `particle`: one load list per position in `near` while recording
            unsafe { self.out.loads.get(fd.k as usize) }.push(ld);
        }
    }

    /// Particle i's conduction, conductance (and share of the rolling heat) added to its
    /// heat; returns its stiffness work, conduction, rolling dissipation and contacts.
    fn finish(&self, i: usize, a: &Acc) -> (f64, f64, f64, u32) {
        if H::CONDUCTION {
            // SAFETY: as in `particle`; the thermal arrays have n entries with heat transfer
            unsafe {
                *self.out.dq.get(i) += a.q_in;
                *self.out.cond.get(i) += a.g_in;
            }
        }
        if self.heat_rolling {
            // SAFETY: as above
            unsafe { *self.out.dq.get(i) += a.roll_p };
        }
        (a.work, a.q_in, a.rolled, a.n)
    }
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> WallStage<N, T, H, R> {
    /// The stage's arrays sized for `n` particles and the list `nl`: with a new list, the
    /// near particles found again (those without wall candidates lose what they carried).
    fn size_for(&mut self, n: usize, nl: &NeighborList) {
        if Self::KEEP {
            self.springs.resize(n, Springs::new());
        }
        self.hits.resize(n, SmallVec::new());
        if self.near_build != Some(nl.builds) || self.near.last().is_some_and(|&i| i as usize >= n)
        {
            self.near.clear();
            for i in 0..n {
                if nl.walls_of(i).is_empty() {
                    if Self::KEEP {
                        self.springs[i].clear();
                    }
                    self.hits[i].clear();
                } else {
                    self.near.push(i as u32);
                }
            }
            self.near_build = Some(nl.builds);
        }
        if H::CONDUCTION {
            // by position in `near`: the step's records of a particle lie next to those of
            // the particle before it (indexed by particle, reading them would be a cache
            // miss per near particle)
            self.recs.resize(self.near.len(), Recs::new());
        }
        if self.record {
            self.loads.resize(self.near.len(), LoadRecs::new());
        }
    }
}
impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> WallStageDyn
    for WallStage<N, T, H, R>
{
    fn compute(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        meshes: &[WallMesh],
        owner: &[u8],
    ) -> (f64, f64, f64) {
        let n = p.len();
        self.size_for(n, nl);
        let mut force = std::mem::take(&mut p.force);
        let mut torque = std::mem::take(&mut p.torque);
        let (mut dq, mut cond) = match p.thermal.as_mut() {
            Some(t) => (
                std::mem::take(&mut t.dq),
                std::mem::take(&mut t.conductance),
            ),
            None => (Vec::new(), Vec::new()),
        };
        let pp = &*p;
        let pass = WallPass::<N, T, H, R> {
            ctx,
            kc: KernelCtx::of(self.law, ctx, self.cap, self.spring_model, self.rolling),
            p: pp,
            nl,
            meshes,
            near: &self.near,
            temps: pp.thermal.as_ref().map(|t| &t.temperature[..]),
            powder: ctx
                .powder
                .as_ref()
                .filter(|pw| pw.wall)
                .zip(pp.compaction.as_deref()),
            heat_rolling: R::ON && H::HEATING && self.heat_rolling,
            record: self.record,
            // the force sums start from gravity (set by the first half-kick); the particles
            // near a wall add their wall forces
            out: WallWriters {
                force: SlotWriter::new(&mut force),
                torque: SlotWriter::new(&mut torque),
                hits: SlotWriter::new(&mut self.hits),
                springs: SlotWriter::new(&mut self.springs),
                recs: SlotWriter::new(&mut self.recs),
                loads: SlotWriter::new(&mut self.loads),
                dq: SlotWriter::new(&mut dq),
                cond: SlotWriter::new(&mut cond),
            },
            _m: PhantomData,
        };
        let mut work = std::mem::take(&mut self.work);
        pass.run_all(owner, &mut work);
        p.force = force;
        p.torque = torque;
        if let Some(t) = p.thermal.as_mut() {
            (t.dq, t.conductance) = (dq, cond);
        }
        // summed in particle order (`near` is ascending): the same for any thread count
        let total = work
            .iter()
            .fold((0.0, 0.0, 0.0), |a, w| (a.0 + w.0, a.1 + w.1, a.2 + w.2));
        self.work = work;
        total
    }

    fn heat_particles(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        meshes: &[WallMesh],
        heat_n: bool,
        heat_t: bool,
        tally: &mut HeatTally,
    ) {
        if !H::HEATING {
            return;
        }
        let (near, work, recs) = (&self.near[..], &self.work[..], &mut self.recs[..]);
        let args = (ctx, p, meshes, near, work, recs, tally);
        with_heating_modes!(heat_n, heat_t, wall_heat_pass::<H>(args))
    }

    fn wear_energies(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh], w: &mut [[f64; 2]]) {
        if !H::HEATING {
            return;
        }
        for ((&i, _), recs) in self
            .near
            .iter()
            .zip(&self.work)
            .zip(&self.recs)
            .filter(|((_, w), _)| w.3 > 0)
        {
            let i = i as usize;
            for r in recs {
                let vw = meshes[r.mesh as usize].pose.surface_velocity(&r.point);
                let vc = p.v[i] - vw - (p.omega[i] * r.lever).cross(&r.n);
                let e = dissipated::<true, true>(r.f_nd, &r.f_td, r.e_slip, &vc, &r.n, ctx.dt);
                let e = wear_energies(&e);
                w[i][0] += e[0];
                w[i][1] += e[1];
            }
        }
    }

    fn normal_loads(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh], load: &mut [f64]) {
        for (i, hl) in self.hits.iter().enumerate() {
            for (k, &(m, delta)) in hl.iter().enumerate() {
                let pc = ctx.pair(p.material[i], meshes[m as usize].material);
                let (r, mass) = (p.radius[i], p.mass[i]);
                let c = match self.springs.get(i).and_then(|s| s.get(k)) {
                    Some(s) if Self::KEEP => self.law.coeffs_in(pc, delta, r, mass, &s.state.0),
                    _ => self.law.coeffs(pc, delta, r, mass),
                };
                load[i] += c.f_elastic;
            }
        }
    }

    fn impacts(&self, out: &mut Vec<(u32, f64)>) {
        for (i, springs) in self.springs.iter().enumerate() {
            for w in springs {
                let v = self.law.impact_speed(&w.state.0);
                if v > 0.0 {
                    out.push((i as u32, v));
                }
            }
        }
    }

    fn wall_shares(
        &self,
        ctx: &StepCtx,
        meshes: &[WallMesh],
        tally: &mut HeatTally,
    ) -> Vec<WallShare> {
        let mut out = Vec::new();
        if !H::CONDUCTION {
            return out;
        }
        let dt = ctx.dt;
        // the particles in contact with a wall (`work` and `recs` are aligned with `near`)
        let touching = self.work.iter().zip(&self.recs).zip(&self.near);
        for ((_, recs), &i) in touching.filter(|((w, _), _)| w.3 > 0) {
            for r in recs {
                if meshes[r.mesh as usize].thermal.is_none() {
                    continue;
                }
                for c in 0..3 {
                    tally.wall_modes[c] += r.e_wall[c];
                }
                // heating_rolling: the particle's share went to its dq in the force pass;
                // the wall's is received with the friction heat (the slip column)
                let mut roll = 0.0;
                if r.e_roll != 0.0 {
                    let e_p = r.e_roll * r.beta_p;
                    roll = r.e_roll - e_p;
                    tally.rolling[1] += e_p;
                    tally.rolling[2] += roll;
                }
                out.push(WallShare {
                    mesh: r.mesh,
                    tri: r.tri,
                    id: self.ids[i as usize],
                    modes: r.e_wall,
                    roll,
                    cond: -r.q * dt,
                });
            }
        }
        out
    }

    fn permute(&mut self, order: &[u32]) {
        // the step's contacts follow their particles (moved, not copied; a build after the
        // step's forces, before an output, must leave the step's contact count as it was;
        // the contacts' states go by ids through the history store). The heat records are the step's scratch, read only within the
        // step (by the heat passes, before any build) and rewritten by the next wall pass:
        // they are dropped (copying them would be a large part of a build)
        fn take<T: Default>(v: &mut Vec<T>, order: &[u32]) {
            if !v.is_empty() {
                let mut old = std::mem::take(v);
                *v = order
                    .iter()
                    .map(|&k| {
                        old.get_mut(k as usize)
                            .map(std::mem::take)
                            .unwrap_or_default()
                    })
                    .collect();
            }
        }
        self.recs.clear();
        take(&mut self.hits, order);
        self.near_build = None;
    }

    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, meshes: &[WallMesh]) -> f64 {
        let mut e = 0.0;
        for (i, hl) in self.hits.iter().enumerate() {
            for (k, &(m, delta)) in hl.iter().enumerate() {
                let pc = ctx.pair(p.material[i], meshes[m as usize].material);
                e += self.law.stored_energy(pc, delta, p.radius[i], p.mass[i]);
                if Self::KEEP {
                    if let Some(s) = self.springs.get(i).and_then(|s| s.get(k)) {
                        let (r, m) = (p.radius[i], p.mass[i]);
                        let c = self.law.coeffs_in(pc, delta, r, m, &s.state.0);
                        if T::HISTORY {
                            e += 0.5 * c.k_t * s.state.1.spring().norm_squared();
                        }
                        if self.rolling == RollingModel::Epsd2 {
                            let roll = s.state.2.spring();
                            e += rolling_spring_energy(&c, delta, r, pc.mu_r, &roll);
                        }
                    }
                }
            }
        }
        e
    }

    fn keep(&mut self, ids: &[u64]) {
        self.kept = self.entries(ids);
    }

    fn restore(&mut self, ids: &[u64]) {
        self.ids.clear();
        self.ids.extend_from_slice(ids);
        self.springs.clear();
        if Self::KEEP {
            self.springs.resize(ids.len(), Springs::new());
            let index = IdIndex::new(ids);
            // in the stored order: a particle's contacts keep their order
            for e in &self.kept {
                if let Some(k) = index.get(e.id) {
                    self.springs[k].push(WallSpring {
                        mesh: e.mesh,
                        patch: e.patch,
                        state: e.state,
                    });
                }
            }
        }
        self.kept = Vec::new();
        self.near_build = None;
    }

    fn export(&self, ids: &[u64]) -> WallTable {
        WallTable::from_entries(Self::layout(), &self.entries(ids))
    }

    fn import(&mut self, t: &WallTable) -> Result<(), crate::contact::history::HistoryMismatch> {
        self.kept = t.entries(Self::layout())?;
        Ok(())
    }

    fn contacts(&self) -> usize {
        self.hits.iter().map(|h| h.len()).sum()
    }
    fn record_loads(&mut self, on: bool) {
        self.record = on;
    }
    fn loads(&self) -> &[LoadRecs] {
        &self.loads
    }
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> WallStage<N, T, H, R> {
    fn layout() -> Layout {
        Layout::of::<N::State, T::State, R::State>()
    }

    /// The live wall contacts by ids, in particle order.
    fn entries(&self, ids: &[u64]) -> Vec<WallEntry<State<N, T, R>>> {
        self.springs
            .iter()
            .zip(ids)
            .flat_map(|(sp, &id)| {
                sp.iter().map(move |w| WallEntry {
                    id,
                    mesh: w.mesh,
                    patch: w.patch,
                    state: w.state,
                })
            })
            .collect()
    }
}
