//! The contact kernel: the laws of a contact, the same code for a particle–particle and a
//! particle–wall contact once its geometry is known, evaluated over batches of contacts.
//!
//! The pair stage ([`super::pair_lanes`]) and the wall stage ([`super::wall_stage`]) each
//! turn what they see (two spheres; a sphere and a triangle feature of a moving mesh) into
//! the geometry rows of a [`Batch`]: normal, overlap, effective radius and mass, the contact
//! velocity, the overlap circle, the relative angular velocity, with the contacts' springs
//! and pair coefficients. [`eval`] then applies the laws to every contact of the batch in
//! phases, each a loop over the batch:
//! 1. the normal law ([`Batch::normal`]);
//! 2. the tangential law, one loop chosen for the batch by `tangential_cap` and
//!    `tangential_spring` ([`Batch::tangential`]);
//! 3. the stiffness work, only when asked for ([`Batch::stiffness_work`]);
//! 4. the rolling resistance, one loop chosen for the batch by the rolling model
//!    ([`Batch::rolling`]);
//! 5. the conductance (heat transfer only) and the force, torque and heating records
//!    ([`Batch::assemble`]).
//!
//! So no setting of the run is tested per contact: the ones that are types (normal,
//! tangential and rolling law, heat mode) are compiled in, the others choose a loop once
//! per batch, and the number of compiled loops grows as the sum of the settings' values,
//! not their product. Each phase runs the operations of one contact in the same order as
//! one contact at a time would, so a contact's result does not depend on the batch it is
//! in (rustc never contracts `a * b + c` into a fused multiply–add, and IEEE division and
//! square root are correctly rounded in every instruction set). On x86-64 the phases are
//! compiled a second time with AVX2 and chosen at run time when the processor has it.

use super::pair_stage::StepCtx;
use crate::heat::HeatMode;
use crate::laws::conduction::conductance;
use crate::laws::normal::{normal_force, normal_force_min, NormalCoeffs, NormalLaw};
use crate::laws::pair::PairCoeff;
use crate::laws::registry::RollingModel;
use crate::laws::rolling::{rolling_step, RollingMode};
use crate::laws::state::ContactState;
use crate::laws::tangential::{
    history_step, mindlin_rescale, no_history_force, TangentialCap, TangentialLaw, TangentialSpring,
};
use crate::laws::V3;

/// Contacts per batch.
pub const LANES: usize = 32;

/// A contact as the laws see it (see the physics notes, "Contact geometry").
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    /// Unit normal from body j (or the wall) to body i.
    pub n: V3,
    /// Overlap δ > 0 (m).
    pub delta: f64,
    /// Effective radius R* and mass m* (a wall counts as infinitely large and heavy).
    pub r_star: f64,
    /// Effective mass m* (kg): m_i m_j / (m_i + m_j), m_i for a wall contact.
    pub m_star: f64,
    /// Normal part of the relative velocity `v_n = (v_i − v_j)·n` (m/s, < 0 approaching).
    pub vn: f64,
    /// Tangential velocity of the contact points, `(v_r − v_n n) − (c_i ω_i + c_j ω_j) × n`.
    pub vt: V3,
    /// Squared radius of the overlap circle (m²), for conduction.
    pub a2: f64,
    /// Relative angular velocity `ω_i − ω_j` (a wall: `ω_i`) (rad/s), for rolling.
    pub wr: V3,
}

/// The per-run settings the kernel reads, the same for every contact of a stage.
#[derive(Debug, Clone, Copy)]
pub struct KernelCtx<N> {
    /// The normal law.
    pub law: N,
    /// The time step (s).
    pub dt: f64,
    /// The least normal force ([`crate::laws::normal::normal_force_min`]).
    pub f_n_min: f64,
    /// Whether the stiffness work is summed (`stiffness_work` among the status quantities).
    pub stiffness_work: bool,
    /// How Coulomb bounds the tangential force (`tangential_cap`).
    pub cap: TangentialCap,
    /// What the history law's spring does on unloading (`tangential_spring`).
    pub spring: TangentialSpring,
    /// The rolling resistance (`rolling_friction`).
    pub rolling: RollingModel,
}

impl<N> KernelCtx<N> {
    /// The settings of a stage of law `law` with `cap`, `spring` and `rolling` for the step
    /// `ctx`.
    pub fn of(
        law: N,
        ctx: &StepCtx,
        cap: TangentialCap,
        spring: TangentialSpring,
        rolling: RollingModel,
    ) -> Self {
        KernelCtx {
            law,
            dt: ctx.dt,
            f_n_min: normal_force_min(ctx.clip),
            stiffness_work: ctx.stiffness_work,
            cap,
            spring,
            rolling,
        }
    }
}

/// The cap `Liggghts` if `liggghts`, else `Coulomb` (a loop's constant).
#[inline(always)]
const fn cap_of(liggghts: bool) -> TangentialCap {
    if liggghts {
        TangentialCap::Liggghts
    } else {
        TangentialCap::Coulomb
    }
}

/// The rows of a [`Batch`], one per scalar (a vector takes three rows from its first).
pub mod row {
    /// Unit normal n (3 rows).
    pub const N: usize = 0;
    /// Overlap δ.
    pub const DELTA: usize = 3;
    /// Effective radius R*.
    pub const R_STAR: usize = 4;
    /// Effective mass m*.
    pub const M_STAR: usize = 5;
    /// Normal velocity v_n.
    pub const VN: usize = 6;
    /// Tangential velocity v_t (3 rows).
    pub const VT: usize = 7;
    /// Squared overlap-circle radius a² (heat transfer only).
    pub const A2: usize = 10;
    /// Relative angular velocity ω_r (3 rows; rolling only).
    pub const WR: usize = 11;
    /// The tangential spring of the previous step (3 rows; history only).
    pub const S_OLD: usize = 14;
    /// The rolling spring of the previous step (3 rows; rolling only).
    pub const ROLL_OLD: usize = 17;
    /// The normal law's state of the previous step, flat (a law with state).
    pub const NS_OLD: usize = 20;
    /// The pair coefficients, in the order of [`super::Batch::push_coeff`] (11 rows).
    pub const PC: usize = 21;
    /// The friction coefficient μ among the pair coefficients.
    pub const MU: usize = PC + 4;
    /// Body i's share β_ij of the partition among the pair coefficients.
    pub const BETA: usize = PC + 5;
    /// The normal law's coefficients: elastic force `k_n δ`, γ_n, k_t, γ_t.
    pub const F_EL: usize = 32;
    /// Normal damping coefficient γ_n.
    pub const GAMMA_N: usize = 33;
    /// Tangential stiffness k_t.
    pub const K_T: usize = 34;
    /// Tangential damping coefficient γ_t.
    pub const GAMMA_T: usize = 35;
    /// Total normal force F_n along n.
    pub const F_N: usize = 36;
    /// The normal law's state to keep, flat.
    pub const NS: usize = 37;
    /// Tangential force F_t on body i (3 rows).
    pub const F_T: usize = 38;
    /// Damping part of F_t (3 rows).
    pub const F_TD: usize = 41;
    /// The tangential spring to keep (3 rows; history only).
    pub const S: usize = 44;
    /// Energy dissipated by slip this step (J).
    pub const E_SLIP: usize = 47;
    /// Stiffness work of the step (J; only when asked for).
    pub const STIFF: usize = 48;
    /// Rolling torque on body i (3 rows; rolling only).
    pub const M_R: usize = 49;
    /// The rolling spring to keep (3 rows; rolling only).
    pub const ROLL: usize = 52;
    /// Energy dissipated by rolling resistance this step (J; rolling only).
    pub const E_ROLL: usize = 55;
    /// Conductance h_c (W/K; heat transfer only).
    pub const HC: usize = 56;
    /// Force F on body i (3 rows).
    pub const F: usize = 57;
    /// Torque direction `−n × F_t` (3 rows).
    pub const T: usize = 60;
    /// Damping part of the normal force along n (surface heating only).
    pub const F_ND: usize = 63;
    /// Number of rows.
    pub const ROWS: usize = 64;
}

/// Up to [`LANES`] contacts, row by row (structure of arrays): the stage fills the
/// geometry, the springs and the coefficients ([`Batch::push`]); [`eval`] fills the rest.
/// A row a phase does not write (an effect that is off) keeps zeros.
#[derive(Clone)]
pub struct Batch {
    /// Number of contacts filled.
    pub len: usize,
    /// The rows (see [`row`]).
    pub r: [[f64; LANES]; row::ROWS],
}

/// Writes `v` into rows `q..q + 3` of lane `l`.
#[inline(always)]
pub fn put3(rows: &mut [[f64; LANES]], q: usize, l: usize, v: &V3) {
    rows[q][l] = v.x;
    rows[q + 1][l] = v.y;
    rows[q + 2][l] = v.z;
}

/// Reads rows `q..q + 3` of lane `l`.
#[inline(always)]
pub fn get3(rows: &[[f64; LANES]], q: usize, l: usize) -> V3 {
    V3::new(rows[q][l], rows[q + 1][l], rows[q + 2][l])
}

/// What a stage computes in the same compiled loops as the laws: its geometry before them
/// and what it derives from their results after (a stage whose geometry is pushed whole
/// uses `()`).
pub trait Sides {
    /// Fills the geometry rows of the `b.len` contacts.
    fn before<H: HeatMode, R: RollingMode>(&mut self, b: &mut Batch);
    /// Derives the stage's own results from the laws' (`dt` the time step).
    fn after<H: HeatMode>(&mut self, b: &Batch, dt: f64);
}

impl Sides for () {
    #[inline(always)]
    fn before<H: HeatMode, R: RollingMode>(&mut self, _b: &mut Batch) {}
    #[inline(always)]
    fn after<H: HeatMode>(&mut self, _b: &Batch, _dt: f64) {}
}

impl Batch {
    /// An empty batch.
    pub fn new() -> Self {
        Batch {
            len: 0,
            r: [[0.0; LANES]; row::ROWS],
        }
    }

    /// Whether every lane is filled.
    pub fn is_full(&self) -> bool {
        self.len == LANES
    }

    /// Fills lane `l` with the contact's springs and its pair coefficients (the stage
    /// writes the geometry rows itself or with [`Batch::push`]).
    #[inline(always)]
    pub fn push_state(&mut self, l: usize, s: V3, roll: V3, ns: f64, pc: &PairCoeff) {
        let r = &mut self.r;
        put3(r, row::S_OLD, l, &s);
        put3(r, row::ROLL_OLD, l, &roll);
        r[row::NS_OLD][l] = ns;
        self.push_coeff(l, pc);
    }

    /// Fills lane `l`'s pair coefficients.
    #[inline(always)]
    fn push_coeff(&mut self, l: usize, pc: &PairCoeff) {
        let c = [
            pc.y_star,
            pc.g_star,
            pc.beta_e,
            pc.e,
            pc.mu,
            pc.beta_i,
            pc.lambda_eff,
            pc.sqrt_2y,
            pc.sqrt_8g,
            pc.mu_r,
            pc.cor as f64,
        ];
        for (q, v) in c.into_iter().enumerate() {
            self.r[row::PC + q][l] = v;
        }
    }

    /// Appends a contact of geometry `g` with its springs and coefficients
    /// (`is_full` must be false).
    #[inline(always)]
    pub fn push(&mut self, g: &Geometry, s: V3, roll: V3, ns: f64, pc: &PairCoeff) {
        let l = self.len;
        let r = &mut self.r;
        put3(r, row::N, l, &g.n);
        r[row::DELTA][l] = g.delta;
        r[row::R_STAR][l] = g.r_star;
        r[row::M_STAR][l] = g.m_star;
        r[row::VN][l] = g.vn;
        put3(r, row::VT, l, &g.vt);
        r[row::A2][l] = g.a2;
        put3(r, row::WR, l, &g.wr);
        self.push_state(l, s, roll, ns, pc);
        self.len = l + 1;
    }

    /// The pair coefficients of lane `l`.
    #[inline(always)]
    fn coeff(&self, l: usize) -> PairCoeff {
        let r = &self.r;
        let q = |k: usize| r[row::PC + k][l];
        PairCoeff {
            y_star: q(0),
            g_star: q(1),
            beta_e: q(2),
            e: q(3),
            mu: q(4),
            beta_i: q(5),
            lambda_eff: q(6),
            sqrt_2y: q(7),
            sqrt_8g: q(8),
            mu_r: q(9),
            cor: q(10) as u32,
        }
    }

    /// The normal law's coefficients of lane `l` (after [`Batch::normal`]).
    #[inline(always)]
    fn normal_coeffs(&self, l: usize) -> NormalCoeffs {
        let r = &self.r;
        NormalCoeffs {
            f_elastic: r[row::F_EL][l],
            gamma_n: r[row::GAMMA_N][l],
            k_t: r[row::K_T][l],
            gamma_t: r[row::GAMMA_T][l],
        }
    }

    /// The normal law: the law's state `n_old` advanced to this step, its coefficients at
    /// the overlap, and the normal force `F_n = k_n δ − γ_n v_n`, at least `f_n_min` (0 to
    /// clip, −∞ not to).
    #[inline(always)]
    pub fn normal<N: NormalLaw>(&mut self, k: &KernelCtx<N>) {
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let (delta, vn) = (r[row::DELTA][l], r[row::VN][l]);
            let ns = k.law.advance(N::State::get(&[r[row::NS_OLD][l]]), vn);
            let pc = self.coeff(l);
            let c = k
                .law
                .coeffs_in(&pc, delta, r[row::R_STAR][l], r[row::M_STAR][l], &ns);
            let f_n = normal_force(&c, vn, k.f_n_min);
            let r = &mut self.r;
            r[row::F_EL][l] = c.f_elastic;
            r[row::GAMMA_N][l] = c.gamma_n;
            r[row::K_T][l] = c.k_t;
            r[row::GAMMA_T][l] = c.gamma_t;
            r[row::F_N][l] = f_n;
            if N::State::LEN > 0 {
                let mut flat = [0.0];
                ns.put(&mut flat);
                r[row::NS][l] = flat[0];
            }
        }
    }

    /// The tangential law, in the loop for the run's `cap` and `spring`: with history
    /// [`Batch::history`], without it `F_t = −γ_t v_t` bounded by the cap's friction bound
    /// (then also the damping part).
    #[inline(always)]
    pub fn tangential<T: TangentialLaw, N>(&mut self, k: &KernelCtx<N>) {
        use TangentialCap::{Coulomb, Liggghts};
        use TangentialSpring::{Mindlin, MindlinRescale};
        if T::HISTORY {
            match (k.cap, k.spring) {
                (Coulomb, Mindlin) => self.history::<false, false>(k.dt),
                (Coulomb, MindlinRescale) => self.history::<false, true>(k.dt),
                (Liggghts, Mindlin) => self.history::<true, false>(k.dt),
                (Liggghts, MindlinRescale) => self.history::<true, true>(k.dt),
            }
        } else {
            match k.cap {
                Coulomb => self.no_history::<false>(),
                Liggghts => self.no_history::<true>(),
            }
        }
    }

    /// The history law (`laws::tangential::history_step`) from the spring `s_old`, with
    /// `RESCALE` (`tangential_spring = "mindlin_rescale"`) first scaled by the ratio of the
    /// contact radii when the contact unloads, the previous step's overlap being
    /// `δ + v_n dt` (exact for a sphere on a fixed flat wall, to first order in dt
    /// otherwise; the energy the rescale takes out counts as slip); Coulomb's bound on the
    /// whole force, or LIGGGHTS's order with `LIGGGHTS`.
    #[inline(always)]
    fn history<const LIGGGHTS: bool, const RESCALE: bool>(&mut self, dt: f64) {
        let cap = cap_of(LIGGGHTS);
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let s_old = get3(r, row::S_OLD, l);
            let (delta, k_t) = (r[row::DELTA][l], r[row::K_T][l]);
            let (s_in, e_rescale) = if RESCALE {
                mindlin_rescale(s_old, delta, delta + r[row::VN][l] * dt, k_t)
            } else {
                (s_old, 0.0)
            };
            let st = history_step(
                s_in,
                get3(r, row::N, l),
                get3(r, row::VT, l),
                dt,
                k_t,
                r[row::GAMMA_T][l],
                r[row::MU][l],
                r[row::F_N][l],
                cap,
            );
            let r = &mut self.r;
            put3(r, row::S, l, &st.spring);
            put3(r, row::F_T, l, &st.f_t);
            put3(r, row::F_TD, l, &st.f_damp);
            r[row::E_SLIP][l] = st.e_slip + e_rescale;
        }
    }

    /// The no-history law `F_t = −γ_t v_t`, bounded (Coulomb's bound, LIGGGHTS's with
    /// `LIGGGHTS`); all of it is damping.
    #[inline(always)]
    fn no_history<const LIGGGHTS: bool>(&mut self) {
        let cap = cap_of(LIGGGHTS);
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let f = no_history_force(
                get3(r, row::VT, l),
                r[row::GAMMA_T][l],
                r[row::MU][l],
                r[row::F_N][l],
                cap,
            );
            let r = &mut self.r;
            put3(r, row::F_T, l, &f);
            put3(r, row::F_TD, l, &f);
            r[row::E_SLIP][l] = 0.0;
        }
    }

    /// The stiffness work of the step, `½ |s_old|² dk_t/dδ · (−v_n dt)` (history only, the
    /// change of k_t at the old spring length, δ̇ = −v_n).
    #[inline(always)]
    pub fn stiffness_work<N: NormalLaw>(&mut self, k: &KernelCtx<N>) {
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let s2 = get3(r, row::S_OLD, l).norm_squared();
            let dk = k.law.dkt_ddelta(&self.normal_coeffs(l), r[row::DELTA][l]);
            self.r[row::STIFF][l] = 0.5 * s2 * dk * (-r[row::VN][l] * k.dt);
        }
    }

    /// The rolling resistance (`laws::rolling::rolling_step`), in the loop for the run's
    /// model (`EPSD2`: the rolling spring; otherwise the constant directional torque), with
    /// `k_n = k_n δ / δ` of the normal law.
    #[inline(always)]
    fn rolling_loop<const EPSD2: bool>(&mut self, dt: f64) {
        let model = if EPSD2 {
            RollingModel::Epsd2
        } else {
            RollingModel::Cdt
        };
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let delta = r[row::DELTA][l];
            let k_n = r[row::F_EL][l] / delta;
            let st = rolling_step(
                model,
                get3(r, row::ROLL_OLD, l),
                get3(r, row::N, l),
                get3(r, row::WR, l),
                dt,
                k_n,
                r[row::F_N][l],
                r[row::R_STAR][l],
                r[row::PC + 9][l],
            );
            let r = &mut self.r;
            put3(r, row::M_R, l, &st.torque);
            put3(r, row::ROLL, l, &st.spring);
            r[row::E_ROLL][l] = st.dissipated;
        }
    }

    /// The rolling resistance of the run's model (nothing for `off`).
    #[inline(always)]
    pub fn rolling<N>(&mut self, k: &KernelCtx<N>) {
        match k.rolling {
            RollingModel::Off => {}
            RollingModel::Cdt => self.rolling_loop::<false>(k.dt),
            RollingModel::Epsd2 => self.rolling_loop::<true>(k.dt),
        }
    }

    /// Force on i `F = F_n n + F_t`, torque direction `−n × F_t`; with heat transfer the
    /// conductance `h_c = λ_eff sqrt(π a²)`; with surface heating the damping part of the
    /// normal force `F_n − k_n δ`.
    #[inline(always)]
    pub fn assemble<H: HeatMode>(&mut self) {
        for l in 0..self.len.min(LANES) {
            let r = &self.r;
            let n = get3(r, row::N, l);
            let f_n = r[row::F_N][l];
            let f_t = get3(r, row::F_T, l);
            let (f, t) = (n * f_n + f_t, -n.cross(&f_t));
            let (hc, f_nd) = (
                conductance(r[row::PC + 6][l], r[row::A2][l]),
                f_n - r[row::F_EL][l],
            );
            let r = &mut self.r;
            put3(r, row::F, l, &f);
            put3(r, row::T, l, &t);
            if H::CONDUCTION {
                r[row::HC][l] = hc;
            }
            if H::HEATING {
                r[row::F_ND][l] = f_nd;
            }
        }
    }

    /// The phases of [`eval`] between the stage's sides.
    #[inline(always)]
    fn phases<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode, S: Sides>(
        &mut self,
        k: &KernelCtx<N>,
        sides: &mut S,
    ) {
        sides.before::<H, R>(self);
        self.normal(k);
        self.tangential::<T, N>(k);
        if k.stiffness_work {
            if T::HISTORY {
                self.stiffness_work(k);
            } else {
                // no spring, no stiffness work
                self.r[row::STIFF][..self.len.min(LANES)].fill(0.0);
            }
        }
        if R::ON {
            self.rolling(k);
        }
        self.assemble::<H>();
        sides.after::<H>(self, k.dt);
    }

    /// Adds the stiffness work of each contact, in lane order, to `w` (nothing unless it
    /// is asked for).
    #[inline(always)]
    pub fn add_stiffness_work<N>(&self, k: &KernelCtx<N>, w: &mut f64) {
        if k.stiffness_work {
            for x in &self.r[row::STIFF][..self.len] {
                *w += x;
            }
        }
    }

    /// Replace each filled lane's friction coefficient μ₀ by `f(l, μ₀)`.
    #[inline(always)]
    pub fn map_friction(&mut self, mut f: impl FnMut(usize, f64) -> f64) {
        for l in 0..self.len {
            self.r[row::MU][l] = f(l, self.r[row::MU][l]);
        }
    }
}

impl Default for Batch {
    fn default() -> Self {
        Self::new()
    }
}

/// The laws of every contact of `b` (see the module's phases), with the stage's `sides`
/// computed in the same compiled loops.
pub fn eval<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode, S: Sides>(
    b: &mut Batch,
    sides: &mut S,
    k: &KernelCtx<N>,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked just above).
        unsafe { eval_avx2::<N, T, H, R, S>(b, sides, k) };
        return;
    }
    b.phases::<N, T, H, R, S>(k, sides);
}

/// [`eval`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn eval_avx2<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode, S: Sides>(
    b: &mut Batch,
    sides: &mut S,
    k: &KernelCtx<N>,
) {
    b.phases::<N, T, H, R, S>(k, sides);
}

/// [`eval`] on the baseline instruction set (for the tests of the dispatch).
#[cfg(test)]
pub(crate) fn eval_baseline<
    N: NormalLaw,
    T: TangentialLaw,
    H: HeatMode,
    R: RollingMode,
    S: Sides,
>(
    b: &mut Batch,
    sides: &mut S,
    k: &KernelCtx<N>,
) {
    b.phases::<N, T, H, R, S>(k, sides);
}

/// What one contact gives ([`contact`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactOut {
    /// Force on body i (N); body j receives `−f`.
    pub f: V3,
    /// Torque direction `−n × F_t`; body i's torque is its lever arm times it.
    pub t: V3,
    /// Spring to keep (history only).
    pub s: V3,
    /// Damping part of the normal force along n (N; surface heating only).
    pub f_nd: f64,
    /// Damping part of the tangential force (N).
    pub f_td: V3,
    /// Energy dissipated by slip this step (J).
    pub e_slip: f64,
    /// Conductance of the contact (W/K; heat transfer only).
    pub hc: f64,
    /// Energy the tangential spring's stiffness change put in this step (J; when asked).
    pub stiff: f64,
    /// Rolling torque on body i (N m; body j receives `−m_r`; rolling only).
    pub m_r: V3,
    /// The rolling spring to keep (rad; `epsd2` only).
    pub roll: V3,
    /// Energy dissipated by rolling resistance this step (J; rolling only).
    pub e_roll: f64,
}

/// The laws of one contact of geometry `g` from its tangential spring `s_old`, rolling
/// spring `r_old` and normal law's state `n_old`: a batch of one through [`eval`]
/// (the stages evaluate whole batches; this is for a single contact, as the kernel's
/// property tests drive it). Returns the contact's output and the normal law's new state.
pub fn contact<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
    k: &KernelCtx<N>,
    pc: &PairCoeff,
    g: &Geometry,
    s_old: V3,
    r_old: V3,
    n_old: N::State,
) -> (ContactOut, N::State) {
    let mut b = Batch::new();
    let mut ns = [0.0];
    n_old.put(&mut ns);
    b.push(g, s_old, r_old, ns[0], pc);
    eval::<N, T, H, R, ()>(&mut b, &mut (), k);
    let r = &b.r;
    let out = ContactOut {
        f: get3(r, row::F, 0),
        t: get3(r, row::T, 0),
        s: get3(r, row::S, 0),
        f_nd: r[row::F_ND][0],
        f_td: get3(r, row::F_TD, 0),
        e_slip: r[row::E_SLIP][0],
        hc: r[row::HC][0],
        stiff: r[row::STIFF][0],
        m_r: get3(r, row::M_R, 0),
        roll: get3(r, row::ROLL, 0),
        e_roll: r[row::E_ROLL][0],
    };
    (out, N::State::get(&[r[row::NS][0]]))
}
