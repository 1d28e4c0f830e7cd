//! Particle–particle contacts of one step: the laws applied to every listed pair, composed
//! as `PairStage<Normal, Tangential, Heat, Rolling>` (docs/architecture.md#composition). A
//! disabled effect is not compiled into the loop and allocates no state: the spring history
//! exists only for `History`, the rolling spring only for `Rolling`, the thermal buffers
//! only with heat transfer.
//!
//! Per step, in two passes, parallel and deterministic:
//! 1. [`PairStageDyn::forces`], per block of `BLOCK` (= [`crate::neighbor::NEWTON_BLOCK`])
//!    particles, the block's own pairs (i < j, list order) in batches: first the overlap
//!    test of the batch without a branch on its outcome, then the laws for the pairs that
//!    touch; the bodies' shares (force, torque, conduction) go where the stage's
//!    [`PartnerOrder`] says: in list order (`simulation.sum_order = "list"`) the first
//!    body's in place, the second's in place too when in the same block, else to its share
//!    slot; by partner (`"partner"`, the kernel's first body the one of the smaller id)
//!    every share to its slot (a pair out of contact keeps zeros in its slots: zeroed when
//!    the contact ends and at each new list);
//! 2. per particle, its share slots ([`PairStageDyn::reverse`]) summed contiguously in
//!    slot order: done by the integrator's sweep ([`crate::integrate::sweep`]), which goes
//!    on with the particle's half-kick while its force is at hand (one pass over the
//!    particles and one parallel region less per step).
//!
//! A particle's sum is thus its start value (gravity, walls), then in list order the
//! shares of its pairs with earlier particles of its block, its own pairs and its slots in
//! list order (the same for any thread count, since the blocks are fixed); by partner its
//! slots in the order of its partners' ids, each computed by the same arithmetic wherever
//! the pair is listed (the same for any thread count, any build timing and any
//! decomposition into ranks).
//!
//! With surface heating the force pass also keeps, per block, a compact list of the block's
//! contacts with what the heat pass needs; after the final velocities
//! [`PairStageDyn::heat`] evaluates the dissipated energies with the end-of-step velocities
//! (velocity-Verlet work of the damping force, `F_d · v_{n+1} dt`) from that list and
//! puts each body's share where the force pass put its force (in place, or its share
//! slot, which the next sweep adds with the temperature update).

use super::history::{IdIndex, Layout, PairEntry, PairTable};
use super::pair_lanes::{KernelCtx, Lanes, PairIn, PooledLanes, LANES};
use crate::heat::{
    add_modes, dissipated, heat_view, split, with_heating_modes, HeatMode, ModeEnergies, MODES,
};
use crate::laws::attrition::wear_energies;
use crate::laws::normal::NormalLaw;
use crate::laws::pair::PairCoeff;
use crate::laws::powder::{pair_factor, Powder};
use crate::laws::registry::RollingModel;
use crate::laws::rolling::{rolling_spring_energy, RollingMode};
use crate::laws::state::{ContactState, SpringState};
use crate::laws::tangential::{TangentialCap, TangentialLaw, TangentialSpring};
use crate::laws::tempdep::TempFriction;
use crate::laws::V3;
use crate::neighbor::ghost::body;
use crate::neighbor::{NeighborList, PartnerOrder, IN_PLACE, NEWTON_BLOCK as BLOCK, NO_SLOT};
use crate::particles::{take_front, Particles};
use crate::pool::SlotWriter;
use rayon::prelude::*;
use std::marker::PhantomData;

/// Listed pairs per overlap-test batch of the force pass (a stack buffer of their indices).
const HITS: usize = 256;

/// Settings shared by the contact stages in one step.
#[derive(Debug, Clone)]
pub struct StepCtx {
    /// The time step (s).
    pub dt: f64,
    /// `clip_normal_force`: the total normal force is clipped at zero.
    pub clip: bool,
    /// Dense pair table nm × nm.
    pub coeff: Vec<PairCoeff>,
    /// Number of materials nm (the row length of `coeff`).
    pub nm: usize,
    /// Sum the tangential stiffness work (a diagnostic of the energy budget, computed only
    /// when asked for: status quantity `stiffness_work`).
    pub stiffness_work: bool,
    /// The temperature-dependent friction of the particle and of the wall contact model
    /// (`history/tempdep`), `None` for the other laws.
    pub pair_friction: Option<TempFriction>,
    /// The wall contact model's temperature-dependent friction (`history/tempdep`), `None` for the other laws.
    pub wall_friction: Option<TempFriction>,
    /// The particles' compaction of `history/powder` (`None` without the law).
    pub powder: Option<Powder>,
    /// `simulation.sum_order = "partner"`: each particle's pair shares summed by partner id
    /// (see [`PartnerOrder`]) and the walls' shares added to the triangles by particle id,
    /// the same bits for any decomposition into ranks; else in list and particle order.
    pub sum_by_partner: bool,
}

impl StepCtx {
    /// The coefficients of materials `a` and `b`.
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairCoeff {
        &self.coeff[a as usize * self.nm + b as usize]
    }
}

/// What a body receives from a pair in contact, stored at its share slot
/// ([`PartnerOrder`]) so that each particle sums its slots contiguously.
#[derive(Debug, Clone, Copy, Default)]
pub struct RevOut {
    /// Force on the body (N): F of the pair on the kernel's first body, −F on the second.
    pub f: V3,
    /// Torque on the body (N m): `c (−n × F_t)` with its lever arm c (∓ the rolling
    /// torque).
    pub t: V3,
}

/// What a body receives from a pair in contact with heat transfer: the force and torque of
/// [`RevOut`] and the conduction, one 64-byte cache line per share slot (with heat
/// transfer the stage keeps these instead of [`RevOut`]s: a body's share of a pair is one
/// line written in the force pass and one read by the sweep).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub struct RevConduction {
    /// Force on the body (N).
    pub f: V3,
    /// Torque on the body (N m).
    pub t: V3,
    /// Heat conducted into the body this step (J).
    pub dq: f64,
    /// Conductance (W/K).
    pub h: f64,
}

/// The particles' shares of the step's pair contacts, by share slot ([`PartnerOrder`]):
/// the particle `k` sums `out[start[k]..start[k + 1]]` without heat transfer, `cond[..]`
/// (forces, torques and conduction) with it (the other one is empty), in slot order (its
/// partners' ids). Slots of pairs out of contact hold zeros.
#[derive(Debug, Clone, Copy)]
pub struct Reverse<'a> {
    /// CSR offsets: particle k's slots are `start[k]..start[k + 1]`.
    pub start: &'a [u32],
    /// Forces and torques, by slot.
    pub out: &'a [RevOut],
    /// Forces, torques and heat conducted, by slot (empty without heat transfer).
    pub cond: &'a [RevConduction],
    /// The heating shares by slot, written by the last [`PairStageDyn::heat`] (empty
    /// without surface heating).
    pub heat: &'a [ModeEnergies],
    /// The worker thread that ran each block of `BLOCK` particles in the last force pass
    /// (empty before the first, or on one thread): where the block's forces and shares
    /// are in cache. Scheduling only; no result depends on it.
    pub owner: &'a [u8],
}

/// What the heat pass needs of one pair in contact, in the kernel's roles (allocated only
/// with surface heating).
#[derive(Debug, Clone, Copy, Default)]
pub struct PairHeat {
    /// Unit normal from the kernel's second body to its first.
    pub n: V3,
    /// Lever arm `c = R − δ/2` of the first body (m).
    pub ci: f64,
    /// Lever arm of the second body (m).
    pub cj: f64,
    /// Normal damping force along n (N).
    pub f_nd: f64,
    /// Tangential damping force (N).
    pub f_td: V3,
    /// Slip energy this step, μ|F_n| · slipped distance (J).
    pub e_slip: f64,
    /// Body i's share of the Nguyen partition, `β_ij`.
    pub beta: f64,
}

/// The [`PairHeat`] records of one block's pair contacts, kept as rows (one row per
/// scalar of the record, structure of arrays) with the bodies and share slots of each:
/// the force pass appends a batch of lanes row by row (a copy of contiguous values, no
/// per-contact transposition), the heat pass reads the rows in order (and no pair of the
/// list: what it needs of the pair is in the record).
#[derive(Debug, Clone, Default)]
pub struct HeatRecords {
    /// The two bodies of each record in the kernel's roles (first, second), as indices of
    /// the pair list's bodies (a ghost after the owners).
    pub bodies: Vec<[u32; 2]>,
    /// The share slots of the two bodies, by role ([`PartnerOrder::by_role`]).
    pub slots: Vec<[u32; 2]>,
    /// The rows, indexed by [`rec`].
    pub rows: [Vec<f64>; HEAT_ROWS],
}

/// Scalars of a [`PairHeat`] record.
pub const HEAT_ROWS: usize = 11;

/// The rows of [`HeatRecords`], by the scalar of [`PairHeat`] each holds (a vector takes
/// three rows from its first).
pub mod rec {
    /// The unit normal n (3 rows).
    pub const N: usize = 0;
    /// Lever arm c_i.
    pub const CI: usize = 3;
    /// Lever arm c_j.
    pub const CJ: usize = 4;
    /// Normal damping force F_nd.
    pub const F_ND: usize = 5;
    /// Tangential damping force F_td (3 rows).
    pub const F_TD: usize = 6;
    /// Slip energy e_slip.
    pub const E_SLIP: usize = 9;
    /// Body i's share β_ij.
    pub const BETA: usize = 10;
}

impl HeatRecords {
    /// Number of records.
    pub fn len(&self) -> usize {
        self.bodies.len()
    }

    /// Whether there is no record.
    pub fn is_empty(&self) -> bool {
        self.bodies.is_empty()
    }

    /// Drop every record, keeping the allocations.
    pub fn clear(&mut self) {
        self.bodies.clear();
        self.slots.clear();
        for r in &mut self.rows {
            r.clear();
        }
    }

    /// Record `m`: its bodies and their share slots (by role), and what the heat pass needs
    /// of it.
    pub fn record(&self, m: usize) -> ([u32; 2], [u32; 2], PairHeat) {
        (
            self.bodies[m],
            self.slots[m],
            pair_heat(&self.rows_cut(), m),
        )
    }

    /// Every record in order. The rows are cut to the record count first, so that each
    /// record's index is within every row by construction (no bounds test per scalar: the
    /// heat pass reads thirteen values of each record).
    pub fn iter(&self) -> impl Iterator<Item = ([u32; 2], [u32; 2], PairHeat)> + '_ {
        let len = self.len();
        let r = self.rows_cut();
        let (bodies, slots) = (&self.bodies[..len], &self.slots[..len]);
        bodies
            .iter()
            .zip(slots)
            .enumerate()
            .map(move |(m, (&b, &s))| (b, s, pair_heat(&r, m)))
    }

    /// The rows, each cut to the record count.
    fn rows_cut(&self) -> [&[f64]; HEAT_ROWS] {
        let len = self.len();
        std::array::from_fn(|q| &self.rows[q][..len])
    }
}

/// Record `m` of the rows `r` (each at least `m + 1` long).
#[inline(always)]
fn pair_heat(r: &[&[f64]; HEAT_ROWS], m: usize) -> PairHeat {
    let v3 = |q: usize| V3::new(r[q][m], r[q + 1][m], r[q + 2][m]);
    PairHeat {
        n: v3(rec::N),
        ci: r[rec::CI][m],
        cj: r[rec::CJ][m],
        f_nd: r[rec::F_ND][m],
        f_td: v3(rec::F_TD),
        e_slip: r[rec::E_SLIP][m],
        beta: r[rec::BETA][m],
    }
}

/// The particle–particle contact stage as the simulation drives it, whatever its laws and heat mode (the composed [`PairStage`] behind a trait object).
pub trait PairStageDyn: Send + Sync {
    /// Evaluates every pair in contact (roles and sums in the stage's [`PartnerOrder`]):
    /// each body's force and torque added to `p.force`, `p.torque` (which hold gravity and
    /// the wall contacts) in place when [`IN_PLACE`], else written to its share slot
    /// ([`PairStageDyn::reverse`]), which the particles then add. With heat transfer, the
    /// conduction of the step goes the same way into the particles' `dq` and
    /// `conductance` (temperatures of the start of the step).
    /// Returns the energy the tangential springs' stiffness change put into the contacts
    /// this step (J; see [`NormalLaw::dkt_ddelta`]) and the energy the rolling resistance
    /// dissipated (J).
    fn forces(&mut self, ctx: &StepCtx, p: &mut Particles, nl: &NeighborList) -> (f64, f64);
    /// The share slots written by the last [`PairStageDyn::forces`] with `nl`.
    fn reverse(&self) -> Reverse<'_>;
    /// Surface heating of the step (after the final velocities) into the particles' `dq`
    /// and tracked energies: in place for a body [`IN_PLACE`] (list order), else through
    /// its share slot ([`Reverse::heat`]), which the next sweep adds. Returns the
    /// particles' column totals.
    fn heat(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        heat_n: bool,
        heat_t: bool,
    ) -> [f64; 3];
    /// The whole energies each pair contact dissipated this step as the wear reads them
    /// (`laws::attrition::wear_energies`: slip, damping; every mode, whatever the heating
    /// switches), added to `w` of both bodies, sequentially in block and list order. From
    /// the records of the heat pass: nothing without surface heating.
    fn wear_energies(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList, w: &mut [[f64; 2]]);
    /// The elastic normal force of each pair in contact in the last force pass, added to
    /// `load` of both bodies (a ghost's to its owner), sequentially in list order (N).
    fn normal_loads(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList, load: &mut [f64]);
    /// The impacts of the step: each pair contact born in this step under a law that
    /// counts impacts (`NormalLaw::impact_speed`) as its two bodies (a ghost's owner) and
    /// its normal approach speed (m/s), added to `out` in list order.
    fn impacts(&self, nl: &NeighborList, out: &mut Vec<(u32, u32, f64)>);
    /// Put the live contacts of `nl` (particle ids `ids`, in the order `nl` was built for)
    /// into the history store by ids, before a neighbour build.
    fn keep(&mut self, nl: &NeighborList, ids: &[u64]);
    /// Take the stored contacts onto the new list `nl` by ids (a contact whose particles
    /// are not both there any more is dropped) and empty the store; every other pair
    /// starts without contact.
    fn restore(&mut self, nl: &NeighborList, ids: &[u64]);
    /// The live contacts of `nl` by ids, flat (for a checkpoint).
    fn export(&self, nl: &NeighborList, ids: &[u64]) -> PairTable;
    /// Fill the history store from a checkpoint's table (then [`PairStageDyn::restore`]).
    fn import(&mut self, t: &PairTable) -> Result<(), crate::contact::history::HistoryMismatch>;
    /// Stored elastic energy of all contacts (J; on ranks, as [`PairStageDyn::contacts`]
    /// counts them).
    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList) -> f64;
    /// Choose the order of the pair sums from the next neighbour build on
    /// ([`StepCtx::sum_by_partner`]).
    fn set_sum_by_partner(&mut self, on: bool);
    /// Number of pairs in contact in the last force pass (on ranks, the pairs whose
    /// kernel's first body, the smaller id, is this rank's: a pair across a cut counts
    /// once over the ranks).
    fn contacts(&self) -> usize;
}

/// A pair contact's state: the normal, tangential and rolling laws' states.
type State<N, T, R> = (
    <N as NormalLaw>::State,
    <T as TangentialLaw>::State,
    <R as RollingMode>::State,
);

/// The particle–particle contact stage of one composition of laws: normal `N`, tangential `T`, heat mode `H`, rolling `R`.
pub struct PairStage<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> {
    /// The normal law.
    pub law: N,
    /// How Coulomb bounds the tangential force (`tangential_cap`).
    pub cap: TangentialCap,
    /// `tangential_spring`: what the spring does on unloading.
    pub spring_model: TangentialSpring,
    /// The rolling resistance (`rolling_friction`).
    pub rolling: RollingModel,
    /// `heating_rolling`: the rolling dissipation heats the two particles (split by the
    /// partition, with the conduction of the force pass).
    pub heat_rolling: bool,
    /// The laws' states by pair of the list (zero-sized for a law without state): the
    /// tangential springs, the rolling springs, the normal law's state.
    pub spring: Vec<T::State>,
    /// The rolling springs by pair of the list.
    pub roll: Vec<R::State>,
    /// The normal law's states by pair of the list.
    pub nstate: Vec<N::State>,
    /// The history store between [`PairStageDyn::keep`] and [`PairStageDyn::restore`].
    pub kept: Vec<PairEntry<State<N, T, R>>>,
    /// 1 where the pair is in contact this step; the shares are valid only there.
    pub touch: Vec<u8>,
    /// The bodies' shares, by share slot: `rev_out` without heat transfer, `rev_cond`
    /// with it (the other one stays empty).
    pub rev_out: Vec<RevOut>,
    /// The bodies' shares with conduction, by share slot (heat transfer only).
    pub rev_cond: Vec<RevConduction>,
    /// The bodies' heating shares, by share slot.
    pub rev_heat: Vec<ModeEnergies>,
    /// The share slots and roles of the list's pairs (made at each new list).
    pub order: PartnerOrder,
    /// `simulation.sum_order = "partner"`: the roles and sums by partner id
    /// ([`NeighborList::partner_order`]), else in list order.
    pub by_partner: bool,
    /// Per block of `BLOCK` particles, the block's own pairs in contact this step: (pair,
    /// record), in list order (only with surface heating).
    pub heat: Vec<HeatRecords>,
    /// See [`Reverse::owner`].
    pub owner: Vec<u8>,
    _m: PhantomData<(T, H, R)>,
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> PairStage<N, T, H, R> {
    /// An empty stage for the laws given (no contacts yet).
    pub fn new(law: N, cap: TangentialCap, rolling: RollingModel) -> Self {
        PairStage {
            law,
            cap,
            spring_model: TangentialSpring::default(),
            rolling,
            heat_rolling: false,
            spring: Vec::new(),
            roll: Vec::new(),
            nstate: Vec::new(),
            kept: Vec::new(),
            touch: Vec::new(),
            rev_out: Vec::new(),
            rev_cond: Vec::new(),
            rev_heat: Vec::new(),
            order: PartnerOrder::default(),
            by_partner: false,
            owner: Vec::new(),
            heat: Vec::new(),
            _m: PhantomData,
        }
    }
}

/// Contact velocity of i relative to j at the contact point:
/// `v_c = v_i − v_j − (c_i ω_i + c_j ω_j) × n`.
#[inline(always)]
fn contact_velocity(vi: V3, vj: V3, wi: V3, wj: V3, n: &V3, ci: f64, cj: f64) -> V3 {
    (vi - vj) - (wi * ci + wj * cj).cross(n)
}

/// The pair heat pass with the heating switches `HEAT_N`, `HEAT_T` (see
/// [`PairStageDyn::heat`]), in parallel over the blocks of `BLOCK` particles: each pair in
/// contact once, by its first body (in the block), from the block's records `lists`. Its
/// energies with the end-of-step velocities (the velocity-Verlet work of the damping forces
/// `−F_d · v_c dt`, and the slip energy) are split by the record's Nguyen share (the
/// kernel's roles); a share [`IN_PLACE`] goes straight into its particle's `dq` (and
/// tracked columns 1–3), the others into their share slots of `rev` ([`PartnerOrder`]),
/// which the next sweep adds ([`crate::integrate::Parts::heat`]). Returns the column
/// totals, summed per block in list order, then over the blocks in order (the same for
/// any thread count).
fn heat_pass<H: HeatMode, const HEAT_N: bool, const HEAT_T: bool>(
    ctx: &StepCtx,
    p: &mut Particles,
    nl: &NeighborList,
    lists: &[HeatRecords],
    rev: &mut [ModeEnergies],
) -> [f64; 3] {
    let dt = ctx.dt;
    let n = p.len();
    let (v, omega, th, heating) = heat_view(p, H::TRACK);
    let w = SlotWriter::new(rev);
    // the tracked columns by block (empty slices when not tracked)
    let tracks: Vec<&mut [[f64; 6]]> = match heating {
        Some(t) => t.chunks_mut(BLOCK).collect(),
        None => (0..n.div_ceil(BLOCK)).map(|_| &mut [][..]).collect(),
    };
    let block_cols: Vec<ModeEnergies> = th
        .dq
        .par_chunks_mut(BLOCK)
        .zip(tracks)
        .zip(lists)
        .enumerate()
        .map(|(b, ((dq, track), list))| {
            let i0 = b * BLOCK;
            let mut cols = [0.0; MODES];
            let mut give = |l: usize, e: &ModeEnergies| {
                dq[l] += e.iter().sum::<f64>();
                if H::TRACK {
                    add_modes(&mut track[l], e);
                }
            };
            for ([a, c], slots, h) in list.iter() {
                let (a, c) = (a as usize, c as usize);
                // a body may be a ghost (a periodic image or another rank's particle): its
                // state from the ghost layer
                let gh = &nl.ghosts;
                let (va, wa) = (body(v, &gh.v, a), body(omega, &gh.omega, a));
                let (vc_, wc) = (body(v, &gh.v, c), body(omega, &gh.omega, c));
                let vc = contact_velocity(va, vc_, wa, wc, &h.n, h.ci, h.cj);
                let e = dissipated::<HEAT_N, HEAT_T>(h.f_nd, &h.f_td, h.e_slip, &vc, &h.n, dt);
                let (sa, sc) = split(&e, h.beta);
                for ((&slot, s), q) in slots.iter().zip([sa, sc]).zip([a, c]) {
                    // a remote ghost's share is tallied by its own rank
                    if slot == NO_SLOT {
                        continue;
                    }
                    add_modes(&mut cols, &s);
                    if slot == IN_PLACE {
                        give(q - i0, &s);
                    } else {
                        // SAFETY: see `SlotWriter`; each slot belongs to one body of one
                        // pair, and slot < rev.len() = rev_heat.len().
                        unsafe { w.put(slot as usize, s) };
                    }
                }
            }
            cols
        })
        .collect();
    let mut cols = [0.0; MODES];
    for bc in &block_cols {
        add_modes(&mut cols, bc);
    }
    cols
}

/// `v` made `len` copies of `value`, written in parallel. The capacity follows the list:
/// an eighth to spare when it must grow (a compacting bed's list grows a little from build
/// to build), given back when it is a quarter too large, never the doubling of a growing
/// `Vec` (which can leave half of these, the largest arrays of a run, unused).
fn fill<T: Copy + Send + Sync>(v: &mut Vec<T>, len: usize, value: T) {
    v.clear();
    if v.capacity() < len || v.capacity() > len + len / 4 + 1024 {
        // the old allocation goes before the new one is made
        *v = Vec::new();
        v.reserve_exact(len + len / 8);
    }
    v.par_extend(rayon::iter::repeat_n(value, len));
}

/// The per-pair state of a block of particles (their own pairs are contiguous).
struct Block<'a, A, B, C> {
    i0: usize,
    force: &'a mut [V3],
    torque: &'a mut [V3],
    /// The particles' heat and conductance accumulators (empty without heat transfer).
    dq: &'a mut [f64],
    g: &'a mut [f64],
    k0: usize,
    touch: &'a mut [u8],
    /// The laws' states (zero-sized when a law has none).
    spring: &'a mut [A],
    roll: &'a mut [B],
    nstate: &'a mut [C],
    /// The block's heat records (surface heating only).
    heat: Option<&'a mut HeatRecords>,
}

/// The particles' sums the force pass adds to in place (list order): force, torque, and
/// with heat transfer the heat `dq` and conductance `g` (empty slices without).
struct Sums<'a> {
    force: &'a mut [V3],
    torque: &'a mut [V3],
    dq: &'a mut [f64],
    g: &'a mut [f64],
}

/// The stage's per-pair arrays, by pair of the list, and its heat records by block.
struct PairArrays<'a, A, B, C> {
    touch: &'a mut [u8],
    spring: &'a mut [A],
    roll: &'a mut [B],
    nstate: &'a mut [C],
    heat: &'a mut [HeatRecords],
}

/// Split the particle sums and the pair arrays into blocks of `BLOCK` particles and their
/// own pairs. Empty `dq`/`heat` (effect off) give empty slices.
fn blocks<'a, A, B, C>(
    nl: &NeighborList,
    sums: Sums<'a>,
    pairs: PairArrays<'a, A, B, C>,
) -> Vec<Block<'a, A, B, C>> {
    let Sums {
        mut force,
        mut torque,
        mut dq,
        mut g,
    } = sums;
    let PairArrays {
        mut touch,
        mut spring,
        mut roll,
        mut nstate,
        heat,
    } = pairs;
    let mut heat = heat.iter_mut();
    let n = force.len();
    let mut out = Vec::with_capacity(n.div_ceil(BLOCK));
    let mut i0 = 0;
    while i0 < n {
        let i1 = (i0 + BLOCK).min(n);
        let (k0, k1) = (nl.own_start[i0] as usize, nl.own_start[i1] as usize);
        let (np, nk) = (i1 - i0, k1 - k0);
        let (f, t) = (take_front(&mut force, np), take_front(&mut torque, np));
        let (bdq, bg) = (take_front(&mut dq, np), take_front(&mut g, np));
        let (c, s) = (take_front(&mut touch, nk), take_front(&mut spring, nk));
        let (r, ns) = (take_front(&mut roll, nk), take_front(&mut nstate, nk));
        let h = heat.next();
        out.push(Block {
            i0,
            force: f,
            torque: t,
            dq: bdq,
            g: bg,
            k0,
            touch: c,
            spring: s,
            roll: r,
            nstate: ns,
            heat: h,
        });
        i0 = i1;
    }
    out
}

/// The particles' state the force pass reads (a ghost's from the ghost layer).
struct Bodies<'a> {
    x: &'a [V3],
    v: &'a [V3],
    omega: &'a [V3],
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [u16],
    /// Temperatures of the start of the step (empty without heat transfer).
    temps: &'a [f64],
    /// The compaction states of `history/powder` (with the law only).
    compaction: Option<&'a [f64]>,
}

/// The share slots the force pass writes the bodies' shares to.
#[derive(Clone, Copy)]
struct Slots {
    out: SlotWriter<RevOut>,
    cond: SlotWriter<RevConduction>,
    heat: SlotWriter<ModeEnergies>,
}

/// What the force pass reads, the same for every block: the step, the list and its share
/// slots, the bodies, the kernel's settings, the share slots' writers.
struct ForcePass<'a, N, T, H, R> {
    ctx: &'a StepCtx,
    nl: &'a NeighborList,
    order: &'a PartnerOrder,
    bodies: Bodies<'a>,
    kc: KernelCtx<N>,
    powder: Option<&'a Powder>,
    slots: Slots,
    /// `heating_rolling` (only with rolling and surface heating).
    heat_rolling: bool,
    _m: PhantomData<(T, H, R)>,
}

/// A block's running sums in the force pass: stiffness work and rolling dissipation of its
/// contacts, and its particles' own conduction sums in list order (from zero, added at
/// the end).
struct BlockSums {
    work: f64,
    rolled: f64,
    q: [f64; BLOCK],
    g: [f64; BLOCK],
}

type BlockOf<'a, N, T, R> =
    Block<'a, <T as TangentialLaw>::State, <R as RollingMode>::State, <N as NormalLaw>::State>;

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> ForcePass<'_, N, T, H, R> {
    /// The block's pairs (see [`PairStageDyn::forces`]): batches of up to `HITS` listed
    /// pairs tested for overlap ([`ForcePass::overlaps`]), the touching ones evaluated in
    /// lanes of `LANES` and added in list order ([`ForcePass::apply`]). Returns the block's
    /// stiffness work and rolling dissipation, and the thread that ran it.
    fn block(&self, mut b: BlockOf<'_, N, T, R>) -> (f64, f64, u8) {
        if let Some(hl) = b.heat.as_deref_mut() {
            hl.clear();
        }
        let mut sums = BlockSums {
            work: 0.0,
            rolled: 0.0,
            q: [0.0; BLOCK],
            g: [0.0; BLOCK],
        };
        let mut hits = [0u32; HITS];
        let mut lanes = PooledLanes::take();
        let (mut k, k1) = (b.k0, b.k0 + b.touch.len());
        while k < k1 {
            let kend = (k + HITS).min(k1);
            let nh = self.overlaps(&mut b, k..kend, &mut hits);
            for batch in hits[..nh].chunks(LANES) {
                self.fill(&b, batch, &mut lanes);
                lanes.eval::<N, T, H, R>(&self.kc);
                // the heat records in a loop of their own: copied row by row from the
                // lanes, they do not add to the live values of the force loop
                if H::HEATING {
                    if let Some(hl) = b.heat.as_deref_mut() {
                        lanes.heat_records(hl);
                    }
                }
                if self.heat_rolling {
                    self.apply::<true>(&mut b, &lanes, &mut sums);
                } else {
                    self.apply::<false>(&mut b, &lanes, &mut sums);
                }
            }
            k = kend;
        }
        if H::CONDUCTION {
            for (li, (dq, g)) in b.dq.iter_mut().zip(b.g.iter_mut()).enumerate() {
                *dq += sums.q[li];
                *g += sums.g[li];
            }
        }
        let thread = rayon::current_thread_index().unwrap_or(0) as u8;
        (sums.work, sums.rolled, thread)
    }

    /// The overlap test of the listed pairs `ks` with no branch on its outcome (about half
    /// the listed pairs touch, in an order no predictor learns: a mispredicted branch per
    /// pair cost more than the laws of the pairs that touch): the touching pairs written to
    /// `hits` in list order, their number returned. A contact that ended (rare: one
    /// predictable test) resets its history and share slots ([`ForcePass::end`]).
    #[inline(always)]
    fn overlaps(
        &self,
        b: &mut BlockOf<'_, N, T, R>,
        ks: std::ops::Range<usize>,
        hits: &mut [u32; HITS],
    ) -> usize {
        let (nl, bd) = (self.nl, &self.bodies);
        let gh = &nl.ghosts;
        let mut nh = 0;
        for kk in ks {
            let [i, j] = nl.pairs[kk];
            let (i, j) = (i as usize, j as usize);
            let r2 = (bd.x[i] - body(bd.x, &gh.x, j)).norm_squared();
            let rs = bd.radius[i] + body(bd.radius, &gh.radius, j);
            // NaN counts as touching: a non-finite position gives non-finite forces, which
            // stop the run
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            let touching = u8::from(!(r2 >= rs * rs));
            hits[nh] = kk as u32;
            nh += usize::from(touching);
            let lk = kk - b.k0;
            if b.touch[lk] > touching {
                self.end(b, kk);
            }
            b.touch[lk] = touching;
        }
        nh
    }

    /// A contact that ended: its history reset and both bodies' shares zeroed (a
    /// non-contact's share slots hold zeros).
    fn end(&self, b: &mut BlockOf<'_, N, T, R>, kk: usize) {
        let lk = kk - b.k0;
        b.spring[lk] = Default::default();
        b.roll[lk] = Default::default();
        b.nstate[lk] = Default::default();
        for slot in self.order.slot[kk] {
            if slot == NO_SLOT || slot == IN_PLACE {
                continue;
            }
            let slot = slot as usize;
            // SAFETY: see `SlotWriter`; slot < rev.len().
            if H::CONDUCTION {
                unsafe { self.slots.cond.put(slot, RevConduction::default()) };
            } else {
                unsafe { self.slots.out.put(slot, RevOut::default()) };
            }
            if H::HEATING {
                unsafe { self.slots.heat.put(slot, [0.0; 3]) };
            }
        }
    }

    /// The lanes filled with the touching pairs `batch` (list order): the two bodies, the
    /// contact's states and coefficients; with `history/tempdep` μ from the two
    /// temperatures, with `history/powder` from the two compaction states (a ghost's is its
    /// owner's), each once per batch.
    #[inline(always)]
    fn fill(&self, b: &BlockOf<'_, N, T, R>, batch: &[u32], lanes: &mut Lanes) {
        let (nl, bd, ctx) = (self.nl, &self.bodies, self.ctx);
        let gh = &nl.ghosts;
        lanes.clear();
        for &kk in batch {
            let kk = kk as usize;
            let [i, j] = nl.pairs[kk];
            // the kernel's first body a is the one of the smaller id
            let (a, c) = self.order.roles(kk, i as usize, j as usize);
            let d = body(bd.x, &gh.x, a) - body(bd.x, &gh.x, c);
            let input = PairIn {
                d,
                r2: d.norm_squared(),
                ri: body(bd.radius, &gh.radius, a),
                rj: body(bd.radius, &gh.radius, c),
                mi: body(bd.mass, &gh.mass, a),
                mj: body(bd.mass, &gh.mass, c),
                vr: body(bd.v, &gh.v, a) - body(bd.v, &gh.v, c),
                wi: body(bd.omega, &gh.omega, a),
                wj: body(bd.omega, &gh.omega, c),
                s: b.spring[kk - b.k0].spring(),
                ti: if H::CONDUCTION {
                    body(bd.temps, &gh.temperature, a)
                } else {
                    0.0
                },
                tj: if H::CONDUCTION {
                    body(bd.temps, &gh.temperature, c)
                } else {
                    0.0
                },
                roll: b.roll[kk - b.k0].spring(),
                ns: {
                    let mut f = [0.0];
                    b.nstate[kk - b.k0].put(&mut f);
                    f[0]
                },
            };
            let pc = ctx.pair(
                body(bd.material, &gh.material, a),
                body(bd.material, &gh.material, c),
            );
            // the bodies and slots of the heat record (surface heating only)
            if H::HEATING {
                lanes.place_next([a as u32, c as u32], self.order.by_role(kk));
            }
            lanes.push(kk, i as usize - b.i0, &input, pc);
        }
        if let Some(tf) = &ctx.pair_friction {
            lanes.temperature_friction(tf);
        }
        if let (Some(pw), Some(alpha)) = (self.powder, bd.compaction) {
            let m = bd.material;
            lanes.scale_friction(|kk| {
                let [i, j] = nl.pairs[kk];
                let (i, j) = (i as usize, nl.owner_of(j as usize));
                pair_factor(pw.level(m[i], alpha[i]), pw.level(m[j], alpha[j]))
            });
        }
    }

    /// The lanes' results: the states kept (oriented for the kernel's first body), and
    /// both bodies' shares, the first body's `F`, `c_i (−n × F_t) + M_r` (and `dQ`), the
    /// second's `−F`, `c_j (−n × F_t) − M_r` (and `−dQ`), both the conductance: added in
    /// place for a body [`IN_PLACE`] (list order), else written to its share slot
    /// ([`ForcePass::give`]). With `HEAT_ROLL` (`heating_rolling`) the rolling dissipation
    /// is split by the partition into the two bodies' heat.
    #[inline(always)]
    fn apply<const HEAT_ROLL: bool>(
        &self,
        b: &mut BlockOf<'_, N, T, R>,
        lanes: &Lanes,
        sums: &mut BlockSums,
    ) {
        for l in 0..lanes.len() {
            let kk = lanes.k[l] as usize;
            let o = lanes.result(l);
            b.spring[kk - b.k0] = T::State::keep(o.s);
            b.roll[kk - b.k0] = R::State::keep(o.roll);
            b.nstate[kk - b.k0] = N::State::get(&[o.ns]);
            let [si, sj] = self.order.by_role(kk);
            // a pair across a cut is tallied by the rank of its first body
            if si != NO_SLOT {
                if self.kc.stiffness_work {
                    sums.work += lanes.stiffness_work(l);
                }
                if R::ON {
                    sums.rolled += o.e_roll;
                }
            }
            // the rolling heat's shares, the first body's and the second's
            let (roll_i, roll_j) = if HEAT_ROLL {
                let e_i = o.e_roll * lanes.beta(l);
                (e_i, o.e_roll - e_i)
            } else {
                (0.0, 0.0)
            };
            if si == IN_PLACE {
                // in list order: the kernel's first body is the list's, in this block
                let li = self.nl.pairs[kk][0] as usize - b.i0;
                b.force[li] += o.f;
                b.torque[li] += o.t * o.ci;
                if R::ON {
                    b.torque[li] += o.m_r;
                }
                if H::CONDUCTION {
                    sums.q[li] += o.dq;
                    sums.g[li] += o.hc;
                }
                if HEAT_ROLL {
                    sums.q[li] += roll_i;
                }
            } else {
                let t = if R::ON {
                    o.t * o.ci + o.m_r
                } else {
                    o.t * o.ci
                };
                let dq = if HEAT_ROLL { o.dq + roll_i } else { o.dq };
                self.give(si, o.f, t, dq, o.hc);
            }
            if sj == IN_PLACE {
                // in list order: the second body later in this block
                let lj = self.nl.pairs[kk][1] as usize - b.i0;
                b.force[lj] += -o.f;
                b.torque[lj] += o.t * o.cj;
                if R::ON {
                    b.torque[lj] += -o.m_r;
                }
                if H::CONDUCTION {
                    b.dq[lj] += -o.dq;
                    b.g[lj] += o.hc;
                }
                if HEAT_ROLL {
                    b.dq[lj] += roll_j;
                }
            } else {
                let t = if R::ON {
                    o.t * o.cj - o.m_r
                } else {
                    o.t * o.cj
                };
                let dq = if HEAT_ROLL { -o.dq + roll_j } else { -o.dq };
                self.give(sj, -o.f, t, dq, o.hc);
            }
        }
    }

    /// A body's share of a pair into its share slot (none for a remote ghost,
    /// [`NO_SLOT`]): force `f`, torque `t`, and with heat transfer the heat `dq` and the
    /// conductance `h`.
    #[inline(always)]
    fn give(&self, slot: u32, f: V3, t: V3, dq: f64, h: f64) {
        if slot == NO_SLOT {
            return;
        }
        let slot = slot as usize;
        // SAFETY: see `SlotWriter`; each slot belongs to one body of one pair, and
        // slot < order.len() = rev_out.len() (without heat transfer) = rev_cond.len()
        // (with it).
        if H::CONDUCTION {
            unsafe { self.slots.cond.put(slot, RevConduction { f, t, dq, h }) };
        } else {
            unsafe { self.slots.out.put(slot, RevOut { f, t }) };
        }
    }
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> PairStage<N, T, H, R> {
    /// The stage's arrays sized for the list `nl` and `n` particles (the states
    /// zero-sized for a law without state: no memory).
    fn size_for(&mut self, nl: &NeighborList, n: usize) {
        // the share slots of the list (made by `restore`, at each new list)
        debug_assert_eq!(self.order.slot.len(), nl.pairs.len());
        let (np, nr) = (nl.pairs.len(), self.order.len());
        self.touch.resize(np, 0);
        if !H::CONDUCTION {
            self.rev_out.resize(nr, RevOut::default());
        }
        self.spring.resize(np, Default::default());
        self.roll.resize(np, Default::default());
        self.nstate.resize(np, Default::default());
        if H::CONDUCTION {
            self.rev_cond.resize(nr, RevConduction::default());
        }
        if H::HEATING {
            self.heat
                .resize_with(n.div_ceil(BLOCK), HeatRecords::default);
            self.rev_heat.resize(nr, [0.0; 3]);
        }
    }
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> PairStageDyn
    for PairStage<N, T, H, R>
{
    fn forces(&mut self, ctx: &StepCtx, p: &mut Particles, nl: &NeighborList) -> (f64, f64) {
        self.size_for(nl, p.len());
        let Particles {
            x,
            v,
            omega,
            radius,
            mass,
            material,
            thermal,
            force,
            torque,
            compaction,
            ..
        } = p;
        // the temperatures are read only with conduction (empty otherwise)
        let (temps, dq, g) = match thermal.as_mut() {
            Some(t) => (&t.temperature[..], &mut t.dq[..], &mut t.conductance[..]),
            None => (&[][..], &mut [][..], &mut [][..]),
        };
        let pass = ForcePass::<N, T, H, R> {
            ctx,
            nl,
            order: &self.order,
            bodies: Bodies {
                x,
                v,
                omega,
                radius,
                mass,
                material,
                temps,
                compaction: compaction.as_deref(),
            },
            kc: KernelCtx::of(self.law, ctx, self.cap, self.spring_model, self.rolling),
            powder: ctx.powder.as_ref().filter(|pw| pw.pair),
            slots: Slots {
                out: SlotWriter::new(&mut self.rev_out),
                cond: SlotWriter::new(&mut self.rev_cond),
                heat: SlotWriter::new(&mut self.rev_heat),
            },
            heat_rolling: R::ON && H::HEATING && self.heat_rolling,
            _m: PhantomData,
        };
        let sums = Sums {
            force,
            torque,
            dq,
            g,
        };
        let arrays = PairArrays {
            touch: &mut self.touch,
            spring: &mut self.spring,
            roll: &mut self.roll,
            nstate: &mut self.nstate,
            heat: &mut self.heat,
        };
        // per block of particles; the stiffness work summed per block, then over the
        // blocks in order (the same sum for any thread count)
        let block_work: Vec<(f64, f64, u8)> = blocks(nl, sums, arrays)
            .into_par_iter()
            // one block per task: see "Task size" in `crate::pool`
            .with_max_len(1)
            .map(|b| pass.block(b))
            .collect();
        self.owner.clear();
        if rayon::current_num_threads() > 1 {
            self.owner.extend(block_work.iter().map(|w| w.2));
        }
        (
            block_work.iter().map(|w| w.0).sum(),
            block_work.iter().map(|w| w.1).sum(),
        )
    }

    fn reverse(&self) -> Reverse<'_> {
        Reverse {
            owner: &self.owner,
            start: &self.order.start,
            out: &self.rev_out,
            cond: &self.rev_cond,
            heat: &self.rev_heat,
        }
    }

    fn heat(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        heat_n: bool,
        heat_t: bool,
    ) -> [f64; 3] {
        if !H::HEATING {
            return [0.0; 3];
        }
        // the force pass keeps rev_heat at one entry per share slot, zero for pairs out of
        // contact
        debug_assert_eq!(self.rev_heat.len(), self.order.len());
        let (lists, rev) = (&self.heat[..], &mut self.rev_heat[..]);
        with_heating_modes!(heat_n, heat_t, heat_pass::<H>(ctx, p, nl, lists, rev))
    }

    fn wear_energies(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList, w: &mut [[f64; 2]]) {
        if !H::HEATING {
            return;
        }
        for ([a, b], _, h) in self.heat.iter().flat_map(HeatRecords::iter) {
            let (a, b) = (a as usize, b as usize);
            let gh = &nl.ghosts;
            let (va, wa) = (body(&p.v, &gh.v, a), body(&p.omega, &gh.omega, a));
            let (vb, wb) = (body(&p.v, &gh.v, b), body(&p.omega, &gh.omega, b));
            let vc = contact_velocity(va, vb, wa, wb, &h.n, h.ci, h.cj);
            let e = dissipated::<true, true>(h.f_nd, &h.f_td, h.e_slip, &vc, &h.n, ctx.dt);
            let e = wear_energies(&e);
            // a ghost's wear is its owner's (the two bodies' owners differ, or the same
            // energies go twice to one particle: the same sums in either order)
            for b in [nl.owner_of(a), nl.owner_of(b)] {
                w[b][0] += e[0];
                w[b][1] += e[1];
            }
        }
    }

    fn normal_loads(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList, load: &mut [f64]) {
        let gh = &nl.ghosts;
        let n = self.touch.len().min(nl.pairs.len());
        for k in (0..n).filter(|&k| self.touch[k] != 0) {
            let [i, j] = nl.pairs[k];
            let (i, j) = (i as usize, j as usize);
            let (rj, mj) = (body(&p.radius, &gh.radius, j), body(&p.mass, &gh.mass, j));
            let delta = p.radius[i] + rj - (p.x[i] - body(&p.x, &gh.x, j)).norm();
            if delta <= 0.0 {
                continue;
            }
            let pc = ctx.pair(p.material[i], body(&p.material, &gh.material, j));
            let r_star = p.radius[i] * rj / (p.radius[i] + rj);
            let m_star = p.mass[i] * mj / (p.mass[i] + mj);
            let c = self
                .law
                .coeffs_in(pc, delta, r_star, m_star, &self.nstate[k]);
            for b in [i, nl.owner_of(j)] {
                load[b] += c.f_elastic;
            }
        }
    }

    fn impacts(&self, nl: &NeighborList, out: &mut Vec<(u32, u32, f64)>) {
        for (k, st) in self.nstate.iter().enumerate() {
            let v = self.law.impact_speed(st);
            if v > 0.0 && self.touch.get(k).is_some_and(|&t| t != 0) {
                let [i, j] = nl.pairs[k];
                out.push((i, nl.owner_of(j as usize) as u32, v));
            }
        }
    }

    fn keep(&mut self, nl: &NeighborList, ids: &[u64]) {
        self.kept = self.entries(nl, ids);
    }

    fn restore(&mut self, nl: &NeighborList, ids: &[u64]) {
        // a new list: its share slots and roles, every slot at zero (no contact evaluated
        // yet). These are megabytes for 10,000 particles: filled in parallel
        self.order = if self.by_partner {
            nl.partner_order(ids)
        } else {
            nl.list_order()
        };
        let nr = self.order.len();
        if H::CONDUCTION {
            fill(&mut self.rev_cond, nr, RevConduction::default());
        } else {
            fill(&mut self.rev_out, nr, RevOut::default());
        }
        if H::HEATING {
            fill(&mut self.rev_heat, nr, [0.0; 3]);
        }
        // the contact flags and states by ids (a build after the step's forces, before an
        // output, must leave the step's contact count as it was)
        let np = nl.pairs.len();
        fill(&mut self.touch, np, 0);
        fill(&mut self.spring, np, Default::default());
        fill(&mut self.roll, np, Default::default());
        fill(&mut self.nstate, np, Default::default());
        let index = IdIndex::new(ids);
        let order = &self.order;
        // in parallel over the stored contacts: their id pairs are distinct, so each pair
        // of the list is written by one task at most (no sums: the same for any thread
        // count)
        let (tw, sw, rw, nw) = (
            SlotWriter::new(&mut self.touch),
            SlotWriter::new(&mut self.spring),
            SlotWriter::new(&mut self.roll),
            SlotWriter::new(&mut self.nstate),
        );
        self.kept.par_iter().with_min_len(4096).for_each(|e| {
            let (Some(a), Some(b)) = (index.get(e.ids[0]), index.get(e.ids[1])) else {
                return;
            };
            // the list's first body is the one with the smaller index
            let (first, second) = (a.min(b), a.max(b));
            let own = nl.own(first);
            let list = &nl.pairs[own.clone()];
            // the pair with the owner itself (bodies below n, sorted), else with one of
            // its ghosts (the pairs after those with owners)
            let n = ids.len();
            let owners = list.partition_point(|p| (p[1] as usize) < n);
            let found = list[..owners]
                .binary_search_by_key(&(second as u32), |p| p[1])
                .ok()
                .or_else(|| {
                    let ghost = list[owners..]
                        .iter()
                        .position(|p| nl.owner_of(p[1] as usize) == second)?;
                    Some(owners + ghost)
                });
            if let Some(pos) = found {
                let k = own.start + pos;
                // the state oriented for the kernel's first body: the list's first unless
                // flipped; the entry's is for its smaller id, the body `a`
                let st = if (first == a) != order.flip[k] {
                    e.state
                } else {
                    e.state.swapped()
                };
                // SAFETY: see above and `SlotWriter`; k < nl.pairs.len(), the length
                // of the four arrays
                unsafe {
                    tw.put(k, 1);
                    sw.put(k, st.1);
                    rw.put(k, st.2);
                    nw.put(k, st.0);
                }
            }
        });
        self.kept = Vec::new();
        self.heat.clear();
    }

    fn export(&self, nl: &NeighborList, ids: &[u64]) -> PairTable {
        PairTable::from_entries(Self::layout(), &self.entries(nl, ids))
    }

    fn import(&mut self, t: &PairTable) -> Result<(), crate::contact::history::HistoryMismatch> {
        self.kept = t.entries(Self::layout())?;
        Ok(())
    }

    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList) -> f64 {
        let mut e = 0.0;
        let gh = &nl.ghosts;
        for (k, pr) in nl.pairs.iter().enumerate() {
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            // a pair across a cut counts on the rank of its first body
            if !self.order.first_here(k) {
                continue;
            }
            let (rj, mj) = (body(&p.radius, &gh.radius, j), body(&p.mass, &gh.mass, j));
            let r = (p.x[i] - body(&p.x, &gh.x, j)).norm();
            let delta = p.radius[i] + rj - r;
            if delta <= 0.0 {
                continue;
            }
            let pc = ctx.pair(p.material[i], body(&p.material, &gh.material, j));
            let r_star = p.radius[i] * rj / (p.radius[i] + rj);
            let m_star = p.mass[i] * mj / (p.mass[i] + mj);
            e += self.law.stored_energy(pc, delta, r_star, m_star);
            if T::HISTORY || self.rolling == RollingModel::Epsd2 {
                let c = self
                    .law
                    .coeffs_in(pc, delta, r_star, m_star, &self.nstate[k]);
                if T::HISTORY {
                    e += 0.5 * c.k_t * self.spring[k].spring().norm_squared();
                }
                if R::ON && self.rolling == RollingModel::Epsd2 {
                    let r = self.roll[k].spring();
                    e += rolling_spring_energy(&c, delta, r_star, pc.mu_r, &r);
                }
            }
        }
        e
    }

    fn set_sum_by_partner(&mut self, on: bool) {
        self.by_partner = on;
    }

    fn contacts(&self) -> usize {
        // a pair across a cut counts on the rank of its first body
        let n = self.touch.len().min(self.order.slot.len());
        (0..n)
            .filter(|&k| self.touch[k] != 0 && self.order.first_here(k))
            .count()
    }
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode> PairStage<N, T, H, R> {
    fn layout() -> Layout {
        Layout::of::<N::State, T::State, R::State>()
    }

    /// The live contacts of `nl` by ids (in list order).
    fn entries(&self, nl: &NeighborList, ids: &[u64]) -> Vec<PairEntry<State<N, T, R>>> {
        let n = self.touch.len().min(nl.pairs.len());
        (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&k| self.touch[k] != 0)
            .map(|k| {
                let [i, j] = nl.pairs[k];
                let st = (self.nstate[k], self.spring[k], self.roll[k]);
                let (a, b) = self.order.roles(k, i as usize, j as usize);
                PairEntry::new(nl.id_of(ids, a), nl.id_of(ids, b), st)
            })
            .collect()
    }
}
