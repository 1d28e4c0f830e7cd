//! The particle–particle contacts of a batch: their geometry from the two spheres, then
//! the laws of [`super::kernel`], in lanes (structure of arrays) so that the compiler
//! evaluates several contacts per instruction (the kernel's chained square roots and
//! divisions dominate a scalar loop).
//!
//! The lanes pay only because the pair stage fills them without a branch per listed pair:
//! it first tests a batch of listed pairs for overlap without branching on the outcome,
//! then packs the touching ones into the lanes. With the overlap test's branch inside the
//! filling, its misprediction per listed pair, not the arithmetic, would be the cost.

use super::kernel::{eval, get3, put3, row, Batch, Sides};
pub use super::kernel::{KernelCtx, LANES};
use crate::heat::HeatMode;
use crate::laws::conduction::overlap_circle_sq_spheres;
use crate::laws::normal::NormalLaw;
use crate::laws::pair::PairCoeff;
use crate::laws::rolling::RollingMode;
use crate::laws::tangential::TangentialLaw;
use crate::laws::tempdep::TempFriction;
use crate::laws::V3;

use super::pair_stage::{rec, HeatRecords, HEAT_ROWS};

/// One pair (i, j) in contact, as the kernel sees it.
#[derive(Debug, Clone, Copy)]
pub struct PairIn {
    /// `d = x_i − x_j` (m).
    pub d: V3,
    /// Squared distance `|d|²` (m²).
    pub r2: f64,
    /// Radius of i (m).
    pub ri: f64,
    /// Radius of j (m).
    pub rj: f64,
    /// Mass of i (kg).
    pub mi: f64,
    /// Mass of j (kg).
    pub mj: f64,
    /// `v_i − v_j` (m/s).
    pub vr: V3,
    /// Angular velocity of i (rad/s).
    pub wi: V3,
    /// Angular velocity of j (rad/s).
    pub wj: V3,
    /// Spring of the previous step (history only).
    pub s: V3,
    /// Temperature of i at the start of the step (K; conduction only).
    pub ti: f64,
    /// Temperature of j at the start of the step (K; conduction only).
    pub tj: f64,
    /// Rolling spring of the previous step (rolling only).
    pub roll: V3,
    /// The normal law's state of the previous step in its flat form (a law with state).
    pub ns: f64,
}

/// What one contact gives.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairOut {
    /// Force on i (N).
    pub f: V3,
    /// Torque direction `−n × F_t`; i's torque is `c_i` times it, j's `c_j` times it.
    pub t: V3,
    /// Lever arm `c_i = R_i − δ/2` of i (m).
    pub ci: f64,
    /// Lever arm `c_j = R_j − δ/2` of j (m).
    pub cj: f64,
    /// Spring to keep (history only).
    pub s: V3,
    /// Heat conducted into i this step (J; conduction only).
    pub dq: f64,
    /// Conductance of the contact (W/K; conduction only).
    pub hc: f64,
    /// Rolling torque on i (N m; rolling only).
    pub m_r: V3,
    /// Rolling spring to keep (rad; rolling only).
    pub roll: V3,
    /// Energy dissipated by rolling resistance this step (J; rolling only).
    pub e_roll: f64,
    /// The normal law's state to keep, flat (a law with state).
    pub ns: f64,
}

// the pair's own input rows
const DX: usize = 0;
const R2: usize = 3;
const RI: usize = 4;
const RJ: usize = 5;
const MI: usize = 6;
const MJ: usize = 7;
const VX: usize = 8;
const WIX: usize = 11;
const WJX: usize = 14;
const TI: usize = 17;
const TJ: usize = 18;
const N_IN: usize = 19;
// the pair's own output rows
const CI: usize = 0;
const CJ: usize = 1;
const DQ: usize = 2;
const N_OUT: usize = 3;

/// The rows of a batch of pairs that the kernel does not have: the two spheres, and the
/// lever arms and conduction derived from them.
struct PairRows {
    inp: [[f64; LANES]; N_IN],
    out: [[f64; LANES]; N_OUT],
}

impl Sides for PairRows {
    /// The geometry of each pair, overlap `δ = R_i + R_j − |d| > 0`:
    /// - `n = d/|d|`, `R* = R_i R_j/(R_i + R_j)`, `m* = m_i m_j/(m_i + m_j)`, lever arms
    ///   `c = R − δ/2`;
    /// - contact velocity `v_n = (v_i − v_j)·n`,
    ///   `v_t = (v_i − v_j) − v_n n − (c_i ω_i + c_j ω_j) × n`;
    /// - the overlap circle of the two spheres (heat transfer), `ω_r = ω_i − ω_j`
    ///   (rolling).
    #[inline(always)]
    fn before<H: HeatMode, R: RollingMode>(&mut self, b: &mut Batch) {
        let (p, r) = (&self.inp, &mut b.r);
        for l in 0..b.len.min(LANES) {
            let (ri, rj) = (p[RI][l], p[RJ][l]);
            let rs = ri + rj;
            let (n, d, delta, ci, cj) = pair_frame(get3(p, DX, l), p[R2][l], ri, rj);
            let vr = get3(p, VX, l);
            let vn = vr.dot(&n);
            let (wi, wj) = (get3(p, WIX, l), get3(p, WJX, l));
            let vt = (vr - n * vn) - (wi * ci + wj * cj).cross(&n);
            put3(r, row::N, l, &n);
            r[row::DELTA][l] = delta;
            r[row::R_STAR][l] = ri * rj / rs;
            r[row::M_STAR][l] = p[MI][l] * p[MJ][l] / (p[MI][l] + p[MJ][l]);
            r[row::VN][l] = vn;
            put3(r, row::VT, l, &vt);
            if H::CONDUCTION {
                r[row::A2][l] = overlap_circle_sq_spheres(ri, rj, d);
            }
            if R::ON {
                put3(r, row::WR, l, &(wi - wj));
            }
            self.out[CI][l] = ci;
            self.out[CJ][l] = cj;
        }
    }

    /// Conduction into i, `dQ_i = h_c (T_j − T_i) dt`.
    #[inline(always)]
    fn after<H: HeatMode>(&mut self, b: &Batch, dt: f64) {
        if H::CONDUCTION {
            for l in 0..b.len.min(LANES) {
                let dt_ij = self.inp[TJ][l] - self.inp[TI][l];
                self.out[DQ][l] = b.r[row::HC][l] * dt_ij * dt;
            }
        }
    }
}

/// The frame of a pair contact of two spheres of radii `ri`, `rj` whose centres are `d`
/// apart (`d = x_i − x_j`): the distance `r = |d|`, the unit normal `n = d / r`, the
/// overlap `δ = R_i + R_j − r` and the lever arms `c = R − δ/2`, as
/// `(n, r, δ, c_i, c_j)`.
#[inline(always)]
pub fn pair_frame(d: V3, r2: f64, ri: f64, rj: f64) -> (V3, f64, f64, f64, f64) {
    let r = r2.sqrt();
    let n = d / r;
    let delta = (ri + rj) - r;
    (n, r, delta, ri - 0.5 * delta, rj - 0.5 * delta)
}

/// A batch of up to [`LANES`] pair contacts: what each needs, row by row (one row per
/// scalar), and what each gives.
pub struct Lanes {
    /// The pair of each lane (its index in the neighbour list).
    pub k: [u32; LANES],
    /// Index of each lane's first body within the block.
    pub li: [u32; LANES],
    /// Each lane's two bodies in the kernel's roles (indices of the pair list's bodies),
    /// for its heat record.
    pub bodies: [[u32; 2]; LANES],
    /// Each lane's share slots of its two bodies, by role, for its heat record.
    pub slots: [[u32; 2]; LANES],
    pair: PairRows,
    batch: Batch,
}

impl Lanes {
    /// An empty batch.
    pub fn new() -> Self {
        Lanes {
            k: [0; LANES],
            li: [0; LANES],
            bodies: [[0; 2]; LANES],
            slots: [[0; 2]; LANES],
            pair: PairRows {
                inp: [[0.0; LANES]; N_IN],
                out: [[0.0; LANES]; N_OUT],
            },
            batch: Batch::new(),
        }
    }

    /// Number of lanes filled.
    pub fn len(&self) -> usize {
        self.batch.len
    }

    /// Whether no lane is filled.
    pub fn is_empty(&self) -> bool {
        self.batch.len == 0
    }

    /// Empty the batch (the rows keep their values until overwritten).
    pub fn clear(&mut self) {
        self.batch.len = 0;
    }

    /// Whether every lane is filled.
    pub fn is_full(&self) -> bool {
        self.batch.is_full()
    }

    /// The bodies and share slots by role of the lane that [`Lanes::push`] fills next, for
    /// its heat record: set only with surface heating (the records are its only reader).
    #[inline(always)]
    pub fn place_next(&mut self, bodies: [u32; 2], slots: [u32; 2]) {
        let l = self.batch.len;
        (self.bodies[l], self.slots[l]) = (bodies, slots);
    }

    /// Fill the next lane (`is_full` must be false): pair `k`, its first body's index `li`
    /// within the block, the contact `p` and its coefficients.
    #[inline(always)]
    pub fn push(&mut self, k: usize, li: usize, p: &PairIn, pc: &PairCoeff) {
        let l = self.batch.len;
        self.k[l] = k as u32;
        self.li[l] = li as u32;
        let r = &mut self.pair.inp;
        put3(r, DX, l, &p.d);
        r[R2][l] = p.r2;
        r[RI][l] = p.ri;
        r[RJ][l] = p.rj;
        r[MI][l] = p.mi;
        r[MJ][l] = p.mj;
        put3(r, VX, l, &p.vr);
        put3(r, WIX, l, &p.wi);
        put3(r, WJX, l, &p.wj);
        r[TI][l] = p.ti;
        r[TJ][l] = p.tj;
        self.batch.push_state(l, p.s, p.roll, p.ns, pc);
        self.batch.len = l + 1;
    }

    /// Replace each filled lane's friction coefficient μ₀ by the temperature-dependent μ
    /// of `history/tempdep` at the lane's two temperatures.
    pub fn temperature_friction(&mut self, tf: &TempFriction) {
        let (ti, tj) = (&self.pair.inp[TI], &self.pair.inp[TJ]);
        self.batch.map_friction(|l, mu| tf.mu(mu, ti[l], tj[l]));
    }

    /// Multiply each filled lane's friction coefficient by `f(k)` of the lane's pair `k`
    /// (`history/powder`: the particles' compaction).
    pub fn scale_friction(&mut self, f: impl Fn(usize) -> f64) {
        let k = &self.k;
        self.batch.map_friction(|l, mu| mu * f(k[l] as usize));
    }

    /// The result of lane `l` (after [`Lanes::eval`]).
    #[inline(always)]
    pub fn result(&self, l: usize) -> PairOut {
        let (o, r) = (&self.pair.out, &self.batch.r);
        PairOut {
            f: get3(r, row::F, l),
            t: get3(r, row::T, l),
            ci: o[CI][l],
            cj: o[CJ][l],
            s: get3(r, row::S, l),
            dq: o[DQ][l],
            hc: r[row::HC][l],
            m_r: get3(r, row::M_R, l),
            roll: get3(r, row::ROLL, l),
            e_roll: r[row::E_ROLL][l],
            ns: r[row::NS][l],
        }
    }

    /// Body i's share β_ij of the partition of lane `l`.
    #[inline(always)]
    pub fn beta(&self, l: usize) -> f64 {
        self.batch.r[row::BETA][l]
    }

    /// The stiffness work of lane `l` (J; zero unless asked for, after [`Lanes::eval`]).
    #[inline(always)]
    pub fn stiffness_work(&self, l: usize) -> f64 {
        self.batch.r[row::STIFF][l]
    }

    /// Append the heat record of every filled lane, with its bodies and share slots, to
    /// `out` (after [`Lanes::eval`] with surface heating), row by row.
    #[inline(always)]
    pub fn heat_records(&self, out: &mut HeatRecords) {
        let len = self.batch.len.min(LANES);
        out.bodies.extend_from_slice(&self.bodies[..len]);
        out.slots.extend_from_slice(&self.slots[..len]);
        let (b, o) = (&self.batch.r, &self.pair.out);
        let mut src: [&[f64; LANES]; HEAT_ROWS] = [&b[row::F_ND]; HEAT_ROWS];
        for c in 0..3 {
            src[rec::N + c] = &b[row::N + c];
            src[rec::F_TD + c] = &b[row::F_TD + c];
        }
        src[rec::CI] = &o[CI];
        src[rec::CJ] = &o[CJ];
        src[rec::F_ND] = &b[row::F_ND];
        src[rec::E_SLIP] = &b[row::E_SLIP];
        src[rec::BETA] = &b[row::BETA];
        for (row, s) in out.rows.iter_mut().zip(src) {
            row.extend_from_slice(&s[..len]);
        }
    }

    /// Evaluate the geometry and the laws of every filled lane.
    pub fn eval<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        &mut self,
        k: &KernelCtx<N>,
    ) {
        eval::<N, T, H, R, PairRows>(&mut self.batch, &mut self.pair, k);
    }

    #[cfg(test)]
    fn eval_baseline<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        &mut self,
        k: &KernelCtx<N>,
    ) {
        super::kernel::eval_baseline::<N, T, H, R, PairRows>(&mut self.batch, &mut self.pair, k);
    }
}

impl Default for Lanes {
    fn default() -> Self {
        Self::new()
    }
}

thread_local! {
    /// The thread's batch between two uses ([`PooledLanes`]).
    static SPARE: std::cell::Cell<Option<Box<Lanes>>> = const { std::cell::Cell::new(None) };
}

/// The calling thread's [`Lanes`], taken for a block of the force pass and given back when
/// dropped: the 22 KB of rows are zeroed once per thread, not once per block. A batch
/// starts empty and its rows hold values of earlier batches; every row a phase of
/// [`super::kernel::eval`] reads is written for each lane first, by the fill or by an
/// earlier phase of the same composition (the rows of an effect that is off are never
/// read), so no result depends on what the rows held.
pub struct PooledLanes(Option<Box<Lanes>>);

impl PooledLanes {
    /// The thread's batch, emptied (a new one on the thread's first call).
    pub fn take() -> Self {
        let mut lanes = SPARE.take().unwrap_or_default();
        lanes.clear();
        PooledLanes(Some(lanes))
    }
}

impl std::ops::Deref for PooledLanes {
    type Target = Lanes;
    fn deref(&self) -> &Lanes {
        self.0.as_deref().expect("taken until dropped")
    }
}

impl std::ops::DerefMut for PooledLanes {
    fn deref_mut(&mut self) -> &mut Lanes {
        self.0.as_deref_mut().expect("taken until dropped")
    }
}

impl Drop for PooledLanes {
    fn drop(&mut self) {
        SPARE.set(self.0.take());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heat::{Cold, Conduct, Heated};
    use crate::laws::conduction::conductance;
    use crate::laws::normal::{normal_force, AnyNormal, Hertz, Hooke};
    use crate::laws::registry::RollingModel;
    use crate::laws::rolling::{rolling_step, NoRolling, Rolling};
    use crate::laws::state::ContactState;
    use crate::laws::tangential::{
        history_step, mindlin_rescale, no_history_force, History, NoHistory, TangentialCap,
        TangentialSpring,
    };

    /// One pair contact written out in one piece, every setting tested where it acts: the
    /// independent statement of the laws the batch's phases must reproduce to the bit.
    /// Returns the contact's output and its heat record (n, c_i, c_j, F_nd, F_td, e_slip,
    /// β), its stiffness work.
    fn one_contact<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        k: &KernelCtx<N>,
        pc: &PairCoeff,
        p: &PairIn,
    ) -> (PairOut, [f64; 11], f64) {
        let rs = p.ri + p.rj;
        let r = p.r2.sqrt();
        let n = p.d / r;
        let delta = rs - r;
        let (ci, cj) = (p.ri - 0.5 * delta, p.rj - 0.5 * delta);
        let vn = p.vr.dot(&n);
        let vt = (p.vr - n * vn) - (p.wi * ci + p.wj * cj).cross(&n);
        let r_star = p.ri * p.rj / rs;
        let m_star = p.mi * p.mj / (p.mi + p.mj);
        let ns = k.law.advance(N::State::get(&[p.ns]), vn);
        let c = k.law.coeffs_in(pc, delta, r_star, m_star, &ns);
        let f_n = normal_force(&c, vn, k.f_n_min);
        let mut o = PairOut {
            ci,
            cj,
            ..Default::default()
        };
        let mut stiff = 0.0;
        let (f_t, f_td, e_slip) = if T::HISTORY {
            if k.stiffness_work {
                stiff = 0.5 * p.s.norm_squared() * k.law.dkt_ddelta(&c, delta) * (-vn * k.dt);
            }
            let (s_in, e_rescale) = match k.spring {
                TangentialSpring::Mindlin => (p.s, 0.0),
                TangentialSpring::MindlinRescale => {
                    mindlin_rescale(p.s, delta, delta + vn * k.dt, c.k_t)
                }
            };
            let st = history_step(s_in, n, vt, k.dt, c.k_t, c.gamma_t, pc.mu, f_n, k.cap);
            o.s = st.spring;
            (st.f_t, st.f_damp, st.e_slip + e_rescale)
        } else {
            let f = no_history_force(vt, c.gamma_t, pc.mu, f_n, k.cap);
            (f, f, 0.0)
        };
        if R::ON {
            let st = rolling_step(
                k.rolling,
                p.roll,
                n,
                p.wi - p.wj,
                k.dt,
                c.f_elastic / delta,
                f_n,
                r_star,
                pc.mu_r,
            );
            (o.m_r, o.roll, o.e_roll) = (st.torque, st.spring, st.dissipated);
        }
        if H::CONDUCTION {
            o.hc = conductance(pc.lambda_eff, overlap_circle_sq_spheres(p.ri, p.rj, r));
            o.dq = o.hc * (p.tj - p.ti) * k.dt;
        }
        if N::State::LEN > 0 {
            let mut f = [0.0];
            ns.put(&mut f);
            o.ns = f[0];
        }
        o.f = n * f_n + f_t;
        o.t = -n.cross(&f_t);
        let f_nd = f_n - c.f_elastic;
        let rec = [
            n.x, n.y, n.z, ci, cj, f_nd, f_td.x, f_td.y, f_td.z, e_slip, pc.beta_i,
        ];
        (o, rec, stiff)
    }

    /// A reproducible scatter of contacts: overlaps from tiny to 5 %, sticking and slipping
    /// springs, two materials (xorshift generator, fixed seed).
    fn contacts(n: usize) -> Vec<(PairIn, PairCoeff)> {
        let mut s = 0x9e37_79b9_7f4a_7c15u64;
        let mut u = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let pcs = [
            PairCoeff {
                mu_r: 0.05,
                ..PairCoeff::mix(1e7, 0.3, 1e7, 0.3, 0.5, 0.5, 0.5, 1.0)
            },
            PairCoeff {
                mu_r: 0.2,
                ..PairCoeff::mix(1e7, 0.3, 2e11, 0.29, 0.9, 0.3, 0.1, 4.0)
            },
        ];
        (0..n)
            .map(|k| {
                let (ri, rj) = (0.001 * (0.5 + u()), 0.001 * (0.5 + u()));
                let dir = V3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
                let d = dir * ((ri + rj) * (1.0 - 0.05 * u() * u()));
                let mut v3 = |a: f64| V3::new(a * (u() - 0.5), a * (u() - 0.5), a * (u() - 0.5));
                let p = PairIn {
                    d,
                    r2: d.norm_squared(),
                    ri,
                    rj,
                    mi: 1e-5 * (0.5 + ri * 1e3),
                    mj: 2e-5,
                    vr: v3(2.0),
                    wi: v3(100.0),
                    wj: v3(100.0),
                    // up to 10 µm: sticking for small springs, slipping for large ones
                    s: v3(2e-5),
                    ti: 300.0 + 50.0 * k as f64 / n as f64,
                    tj: 310.0,
                    roll: v3(1e-3),
                    ns: 0.0,
                };
                (p, pcs[k % 2])
            })
            .collect()
    }

    /// The batch gives bit for bit what one contact at a time gives, on the dispatched
    /// path (AVX2 where the processor has it) and on the baseline one, for a batch that is
    /// full and one that is not, new or reused (as [`PooledLanes`] reuses it), with the
    /// settings given.
    fn lanes_equal_scalar<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        law: N,
        rolling: RollingModel,
        cap: TangentialCap,
        spring: TangentialSpring,
        stiffness_work: bool,
    ) {
        let k = KernelCtx {
            law,
            dt: 1e-5,
            f_n_min: f64::NEG_INFINITY,
            stiffness_work,
            cap,
            spring,
            rolling,
        };
        let all = contacts(LANES + 7);
        let (mut slip, mut stick) = (0, 0);
        for chunk in all.chunks(LANES) {
            for (dispatched, reused) in [(true, false), (false, false), (true, true)] {
                // a reused batch holds what earlier batches left in its rows: NaN here, so
                // that a row read before it is written shows in the results
                let mut lanes = Lanes::new();
                if reused {
                    lanes.batch.r = [[f64::NAN; LANES]; row::ROWS];
                    lanes.pair.inp = [[f64::NAN; LANES]; N_IN];
                    lanes.pair.out = [[f64::NAN; LANES]; N_OUT];
                }
                // the bodies and slots the stage would give pair l
                let place = |l: usize| ([l as u32, l as u32 + 1], [2 * l as u32, 7]);
                for (l, (p, pc)) in chunk.iter().enumerate() {
                    let (bodies, slots) = place(l);
                    lanes.place_next(bodies, slots);
                    lanes.push(l, l, p, pc);
                }
                if dispatched {
                    lanes.eval::<N, T, H, R>(&k);
                } else {
                    lanes.eval_baseline::<N, T, H, R>(&k);
                }
                let mut recs = HeatRecords::default();
                lanes.heat_records(&mut recs);
                let (mut w_got, mut w_want) = (0.0, 0.0);
                if k.stiffness_work {
                    for l in 0..chunk.len() {
                        w_got += lanes.stiffness_work(l);
                    }
                }
                for (l, (p, pc)) in chunk.iter().enumerate() {
                    let (want, rec, stiff) = one_contact::<N, T, H, R>(&k, pc, p);
                    w_want += stiff;
                    let got = lanes.result(l);
                    // what the stage reads of a lane in this composition
                    let bits = |o: &PairOut| {
                        let mut v = vec![o.ci, o.cj];
                        v.extend(o.f.iter().chain(o.t.iter()));
                        if H::CONDUCTION {
                            v.extend([o.dq, o.hc]);
                        }
                        if R::ON {
                            v.push(o.e_roll);
                            v.extend(o.m_r.iter().chain(o.roll.iter()));
                        }
                        if T::HISTORY {
                            v.extend(o.s.iter());
                        }
                        if N::State::LEN > 0 {
                            v.push(o.ns);
                        }
                        v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                    };
                    assert_eq!(
                        bits(&got),
                        bits(&want),
                        "lane {l}, dispatched {dispatched}, reused {reused}"
                    );
                    if H::HEATING {
                        let (bodies, slots, h) = recs.record(l);
                        assert_eq!((bodies, slots), place(l));
                        let flat = [
                            h.n.x, h.n.y, h.n.z, h.ci, h.cj, h.f_nd, h.f_td.x, h.f_td.y, h.f_td.z,
                            h.e_slip, h.beta,
                        ];
                        let b = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert_eq!(b(&flat), b(&rec), "record of lane {l}");
                    }
                    if rec[9] > 0.0 {
                        slip += 1;
                    } else {
                        stick += 1;
                    }
                }
                assert_eq!(
                    w_got.to_bits(),
                    w_want.to_bits(),
                    "stiffness work, reused {reused}"
                );
            }
        }
        if T::HISTORY {
            assert!(
                slip > 4 && stick > 4,
                "both branches: {slip} slip, {stick} stick"
            );
        }
    }

    #[test]
    fn lanes_are_bitwise_one_contact_at_a_time() {
        use TangentialCap::{Coulomb, Liggghts};
        use TangentialSpring::{Mindlin, MindlinRescale};
        lanes_equal_scalar::<Hertz, History, Heated<true>, NoRolling>(
            Hertz,
            RollingModel::Off,
            Coulomb,
            Mindlin,
            true,
        );
        lanes_equal_scalar::<Hertz, History, Heated<false>, NoRolling>(
            Hertz,
            RollingModel::Off,
            Liggghts,
            MindlinRescale,
            false,
        );
        lanes_equal_scalar::<Hertz, NoHistory, Heated<false>, Rolling>(
            Hertz,
            RollingModel::Cdt,
            Liggghts,
            Mindlin,
            true,
        );
        lanes_equal_scalar::<Hooke, History, Heated<true>, Rolling>(
            Hooke {
                characteristic_velocity: 1.0,
            },
            RollingModel::Epsd2,
            Coulomb,
            MindlinRescale,
            true,
        );
        lanes_equal_scalar::<Hertz, NoHistory, Cold, NoRolling>(
            Hertz,
            RollingModel::Off,
            Coulomb,
            Mindlin,
            true,
        );
        lanes_equal_scalar::<Hertz, History, Conduct, NoRolling>(
            Hertz,
            RollingModel::Off,
            Liggghts,
            Mindlin,
            false,
        );
        lanes_equal_scalar::<AnyNormal, History, Heated<true>, NoRolling>(
            AnyNormal::Hertz(Hertz),
            RollingModel::Off,
            Liggghts,
            Mindlin,
            true,
        );
    }
}
