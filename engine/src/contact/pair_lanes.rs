//! The particle–particle contact kernel, evaluated over batches of contacts laid out as
//! lanes (structure of arrays) so that the compiler evaluates several contacts per
//! instruction (the kernel's chained square roots and divisions dominate a scalar loop).
//!
//! [`pair_contact`] is the kernel of one contact, a pure function; [`Lanes::eval`] applies
//! it to every filled lane. Results are the same to the bit as one contact at a time: each
//! lane runs the same operations in the same order, rustc never contracts `a * b + c` into
//! a fused multiply–add, and IEEE division and square root are correctly rounded in every
//! instruction set. On x86-64 the loop is compiled a second time with AVX2 and chosen at run
//! time when the processor has it; there is no AVX-512 build: it does not make this loop
//! faster.
//!
//! The lanes pay only because the pair stage fills them without a branch per listed pair:
//! it first tests a batch of listed pairs for overlap without branching on the outcome,
//! then packs the touching ones into the lanes. With the overlap test's branch inside the
//! filling, its misprediction per listed pair, not the arithmetic, would be the cost.

pub use super::kernel::KernelCtx;
use super::kernel::{contact, Geometry};
use crate::heat::HeatMode;
use crate::laws::conduction::overlap_circle_sq_spheres;
use crate::laws::normal::NormalLaw;
use crate::laws::pair::PairCoeff;
use crate::laws::rolling::RollingMode;
use crate::laws::state::ContactState;
use crate::laws::tangential::TangentialLaw;
use crate::laws::tempdep::TempFriction;
use crate::laws::V3;

use super::pair_stage::{HeatRecords, PairHeat, HEAT_ROWS};

/// One pair (i, j) in contact, as the kernel sees it.
#[derive(Debug, Clone, Copy)]
pub struct PairIn {
    /// `d = x_i − x_j` (m) and `|d|²`.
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
    /// Temperatures of the start of the step (conduction only).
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
    /// The heat pass's record (surface heating only).
    pub heat: PairHeat,
    /// Heat conducted into i this step (J) and the conductance (W/K) (conduction only).
    pub dq: f64,
    /// Conductance of the contact (W/K; conduction only).
    pub hc: f64,
    /// Energy the tangential spring's stiffness change put in this step (J).
    pub stiff: f64,
    /// Rolling torque on i (N m), rolling spring to keep, rolling dissipation (J) (rolling
    /// only).
    pub m_r: V3,
    /// Rolling spring to keep (rad; rolling only).
    pub roll: V3,
    /// Energy dissipated by rolling resistance this step (J; rolling only).
    pub e_roll: f64,
    /// The normal law's state to keep, flat (a law with state).
    pub ns: f64,
}

/// One particle–particle contact, overlap `δ = R_i + R_j − |d| > 0`: its geometry
/// - `n = d/|d|`, `R* = R_i R_j/(R_i + R_j)`, `m* = m_i m_j/(m_i + m_j)`, lever arms
///   `c = R − δ/2`;
/// - contact velocity `v_n = (v_i − v_j)·n`,
///   `v_t = (v_i − v_j) − v_n n − (c_i ω_i + c_j ω_j) × n`;
/// - the overlap circle of the two spheres,
///
/// then the laws of [`contact`]; torque on i `c_i (−n × F_t)`, on j `c_j (−n × F_t)`;
/// conduction `dQ_i = h_c (T_j − T_i) dt`.
#[inline(always)]
pub fn pair_contact<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
    k: &KernelCtx<N>,
    pc: &PairCoeff,
    p: &PairIn,
) -> PairOut {
    let rs = p.ri + p.rj;
    let r = p.r2.sqrt();
    let n = p.d / r;
    let delta = rs - r;
    let (ci, cj) = (p.ri - 0.5 * delta, p.rj - 0.5 * delta);
    let vn = p.vr.dot(&n);
    let g = Geometry {
        n,
        delta,
        r_star: p.ri * p.rj / rs,
        m_star: p.mi * p.mj / (p.mi + p.mj),
        vn,
        vt: (p.vr - n * vn) - (p.wi * ci + p.wj * cj).cross(&n),
        a2: if H::CONDUCTION {
            overlap_circle_sq_spheres(p.ri, p.rj, r)
        } else {
            0.0
        },
        wr: p.wi - p.wj,
    };
    let (o, ns) = contact::<N, T, H, R>(k, pc, &g, p.s, p.roll, N::State::get(&[p.ns]));
    let mut ns_flat = [0.0];
    ns.put(&mut ns_flat);
    PairOut {
        f: o.f,
        t: o.t,
        ci,
        cj,
        s: o.s,
        heat: if H::HEATING {
            PairHeat {
                n,
                ci,
                cj,
                f_nd: o.f_nd,
                f_td: o.f_td,
                e_slip: o.e_slip,
                beta: pc.beta_i,
            }
        } else {
            PairHeat::default()
        },
        dq: if H::CONDUCTION {
            o.hc * (p.tj - p.ti) * k.dt
        } else {
            0.0
        },
        hc: o.hc,
        stiff: o.stiff,
        m_r: o.m_r,
        roll: o.roll,
        e_roll: o.e_roll,
        ns: ns_flat[0],
    }
}

/// Contacts per batch.
pub const LANES: usize = 32;

// input rows
const DX: usize = 0;
const R2: usize = 3;
const RI: usize = 4;
const RJ: usize = 5;
const MI: usize = 6;
const MJ: usize = 7;
const VX: usize = 8;
const WIX: usize = 11;
const WJX: usize = 14;
const SX: usize = 17;
const TI: usize = 20;
const TJ: usize = 21;
const ROLLX: usize = 22;
const NSI: usize = 25;
const PC: usize = 26;
const N_IN: usize = PC + 11;
// output rows
const FX: usize = 0;
const TX: usize = 3;
const CI: usize = 6;
const CJ: usize = 7;
const OSX: usize = 8;
const NX: usize = 11;
const FND: usize = 14;
const FTDX: usize = 15;
const ESLIP: usize = 18;
const DQ: usize = 19;
const HC: usize = 20;
const STIFF: usize = 21;
const MRX: usize = 22;
const OROLLX: usize = 25;
const EROLL: usize = 28;
const NSO: usize = 29;
const N_OUT: usize = 30;

/// A batch of up to [`LANES`] contacts: what each needs, row by row (one row per scalar),
/// and what each gives.
pub struct Lanes {
    /// Number of lanes filled.
    pub len: usize,
    /// The pair of each lane and its first body's index in the block.
    pub k: [u32; LANES],
    /// Index of each lane's first body within the block.
    pub li: [u32; LANES],
    inp: [[f64; LANES]; N_IN],
    out: [[f64; LANES]; N_OUT],
}

#[inline(always)]
fn put3(rows: &mut [[f64; LANES]], row: usize, l: usize, v: &V3) {
    rows[row][l] = v.x;
    rows[row + 1][l] = v.y;
    rows[row + 2][l] = v.z;
}

#[inline(always)]
fn get3(rows: &[[f64; LANES]], row: usize, l: usize) -> V3 {
    V3::new(rows[row][l], rows[row + 1][l], rows[row + 2][l])
}

impl Lanes {
    /// An empty batch.
    pub fn new() -> Self {
        Lanes {
            len: 0,
            k: [0; LANES],
            li: [0; LANES],
            inp: [[0.0; LANES]; N_IN],
            out: [[0.0; LANES]; N_OUT],
        }
    }

    /// Whether every lane is filled.
    pub fn is_full(&self) -> bool {
        self.len == LANES
    }

    /// Fill the next lane (`is_full` must be false).
    #[inline(always)]
    pub fn push(&mut self, k: usize, li: usize, p: &PairIn, pc: &PairCoeff) {
        let l = self.len;
        self.k[l] = k as u32;
        self.li[l] = li as u32;
        let r = &mut self.inp;
        put3(r, DX, l, &p.d);
        r[R2][l] = p.r2;
        r[RI][l] = p.ri;
        r[RJ][l] = p.rj;
        r[MI][l] = p.mi;
        r[MJ][l] = p.mj;
        put3(r, VX, l, &p.vr);
        put3(r, WIX, l, &p.wi);
        put3(r, WJX, l, &p.wj);
        put3(r, SX, l, &p.s);
        r[TI][l] = p.ti;
        r[TJ][l] = p.tj;
        put3(r, ROLLX, l, &p.roll);
        r[NSI][l] = p.ns;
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
            r[PC + q][l] = v;
        }
        self.len = l + 1;
    }

    /// Replace each filled lane's friction coefficient μ₀ by the temperature-dependent μ
    /// of `history/tempdep` at the lane's two temperatures.
    pub fn temperature_friction(&mut self, tf: &TempFriction) {
        let (ti, tj) = (self.inp[TI], self.inp[TJ]);
        let mu = self.inp[PC + 4].iter_mut().zip(ti.iter().zip(&tj));
        for (m, (a, b)) in mu.take(self.len) {
            *m = tf.mu(*m, *a, *b);
        }
    }

    /// Multiply each filled lane's friction coefficient by `f(k)` of the lane's pair `k`
    /// (`history/powder`: the particles' compaction).
    pub fn scale_friction(&mut self, f: impl Fn(usize) -> f64) {
        for l in 0..self.len {
            self.inp[PC + 4][l] *= f(self.k[l] as usize);
        }
    }

    /// The result of lane `l` (after [`Lanes::eval`]).
    #[inline(always)]
    pub fn result(&self, l: usize) -> PairOut {
        let o = &self.out;
        PairOut {
            f: get3(o, FX, l),
            t: get3(o, TX, l),
            ci: o[CI][l],
            cj: o[CJ][l],
            s: get3(o, OSX, l),
            heat: self.heat(l),
            dq: o[DQ][l],
            hc: o[HC][l],
            stiff: o[STIFF][l],
            m_r: get3(o, MRX, l),
            roll: get3(o, OROLLX, l),
            e_roll: o[EROLL][l],
            ns: o[NSO][l],
        }
    }

    /// Append the heat record of every filled lane, with its pair, to `out` (after
    /// [`Lanes::eval`] with surface heating), row by row.
    #[inline(always)]
    pub fn heat_records(&self, out: &mut HeatRecords) {
        let len = self.len.min(LANES);
        out.pair.extend_from_slice(&self.k[..len]);
        // the rows of `HeatRecords::record`, in its order
        let src: [&[f64; LANES]; HEAT_ROWS] = [
            &self.out[NX],
            &self.out[NX + 1],
            &self.out[NX + 2],
            &self.out[CI],
            &self.out[CJ],
            &self.out[FND],
            &self.out[FTDX],
            &self.out[FTDX + 1],
            &self.out[FTDX + 2],
            &self.out[ESLIP],
            &self.inp[PC + 5],
        ];
        for (row, s) in out.rows.iter_mut().zip(src) {
            row.extend_from_slice(&s[..len]);
        }
    }

    /// The heat record of lane `l` (after [`Lanes::eval`] with surface heating).
    #[inline(always)]
    fn heat(&self, l: usize) -> PairHeat {
        let o = &self.out;
        PairHeat {
            n: get3(o, NX, l),
            ci: o[CI][l],
            cj: o[CJ][l],
            f_nd: o[FND][l],
            f_td: get3(o, FTDX, l),
            e_slip: o[ESLIP][l],
            beta: self.inp[PC + 5][l],
        }
    }

    /// Evaluate [`pair_contact`] on every filled lane.
    pub fn eval<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        &mut self,
        k: &KernelCtx<N>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above).
            unsafe { self.eval_avx2::<N, T, H, R>(k) };
            return;
        }
        self.eval_lanes::<N, T, H, R>(k);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn eval_avx2<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        &mut self,
        k: &KernelCtx<N>,
    ) {
        self.eval_lanes::<N, T, H, R>(k);
    }

    #[inline(always)]
    fn eval_lanes<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        &mut self,
        k: &KernelCtx<N>,
    ) {
        let (inp, out) = (&self.inp, &mut self.out);
        for l in 0..self.len.min(LANES) {
            let p = PairIn {
                d: get3(inp, DX, l),
                r2: inp[R2][l],
                ri: inp[RI][l],
                rj: inp[RJ][l],
                mi: inp[MI][l],
                mj: inp[MJ][l],
                vr: get3(inp, VX, l),
                wi: get3(inp, WIX, l),
                wj: get3(inp, WJX, l),
                s: get3(inp, SX, l),
                ti: inp[TI][l],
                tj: inp[TJ][l],
                roll: get3(inp, ROLLX, l),
                ns: inp[NSI][l],
            };
            let pc = PairCoeff {
                y_star: inp[PC][l],
                g_star: inp[PC + 1][l],
                beta_e: inp[PC + 2][l],
                e: inp[PC + 3][l],
                mu: inp[PC + 4][l],
                beta_i: inp[PC + 5][l],
                lambda_eff: inp[PC + 6][l],
                sqrt_2y: inp[PC + 7][l],
                sqrt_8g: inp[PC + 8][l],
                mu_r: inp[PC + 9][l],
                cor: inp[PC + 10][l] as u32,
            };
            let o = pair_contact::<N, T, H, R>(k, &pc, &p);
            put3(out, FX, l, &o.f);
            put3(out, TX, l, &o.t);
            out[CI][l] = o.ci;
            out[CJ][l] = o.cj;
            if T::HISTORY {
                put3(out, OSX, l, &o.s);
            }
            if H::HEATING {
                put3(out, NX, l, &o.heat.n);
                out[FND][l] = o.heat.f_nd;
                put3(out, FTDX, l, &o.heat.f_td);
                out[ESLIP][l] = o.heat.e_slip;
            }
            if H::CONDUCTION {
                out[DQ][l] = o.dq;
                out[HC][l] = o.hc;
            }
            out[STIFF][l] = o.stiff;
            if R::ON {
                put3(out, MRX, l, &o.m_r);
                put3(out, OROLLX, l, &o.roll);
                out[EROLL][l] = o.e_roll;
            }
            if N::State::LEN > 0 {
                out[NSO][l] = o.ns;
            }
        }
    }
}

impl Default for Lanes {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heat::Heated;
    use crate::laws::normal::{AnyNormal, Hertz, Hooke};
    use crate::laws::registry::RollingModel;
    use crate::laws::rolling::{NoRolling, Rolling};
    use crate::laws::tangential::{History, NoHistory};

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

    /// Lanes give bit for bit what the scalar kernel gives one contact at a time, on the
    /// dispatched path (AVX2 where the processor has it) and on the baseline one, for a
    /// batch that is full and one that is not.
    fn lanes_equal_scalar<N: NormalLaw, T: TangentialLaw, H: HeatMode, R: RollingMode>(
        law: N,
        rolling: RollingModel,
    ) {
        let k = KernelCtx {
            law,
            dt: 1e-5,
            f_n_min: f64::NEG_INFINITY,
            stiffness_work: true,
            cap: Default::default(),
            spring: Default::default(),
            rolling,
        };
        let all = contacts(LANES + 7);
        let (mut slip, mut stick) = (0, 0);
        for chunk in all.chunks(LANES) {
            for dispatched in [true, false] {
                let mut lanes = Lanes::new();
                for (l, (p, pc)) in chunk.iter().enumerate() {
                    lanes.push(l, l, p, pc);
                }
                if dispatched {
                    lanes.eval::<N, T, H, R>(&k);
                } else {
                    lanes.eval_lanes::<N, T, H, R>(&k);
                }
                for (l, (p, pc)) in chunk.iter().enumerate() {
                    let want = pair_contact::<N, T, H, R>(&k, pc, p);
                    let got = lanes.result(l);
                    let bits = |o: &PairOut| {
                        let mut v = vec![o.ci, o.cj, o.dq, o.hc, o.stiff, o.e_roll, o.ns];
                        for w in [o.f, o.t, o.s, o.heat.n, o.heat.f_td, o.m_r, o.roll] {
                            v.extend(w.iter());
                        }
                        v.extend([o.heat.f_nd, o.heat.e_slip, o.heat.beta]);
                        v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
                    };
                    assert_eq!(bits(&got), bits(&want), "lane {l}, dispatched {dispatched}");
                    if want.heat.e_slip > 0.0 {
                        slip += 1;
                    } else {
                        stick += 1;
                    }
                }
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
    fn lanes_are_bitwise_the_scalar_kernel() {
        lanes_equal_scalar::<Hertz, History, Heated<true>, NoRolling>(Hertz, RollingModel::Off);
        lanes_equal_scalar::<Hertz, NoHistory, Heated<false>, Rolling>(Hertz, RollingModel::Cdt);
        lanes_equal_scalar::<Hooke, History, Heated<true>, Rolling>(
            Hooke {
                characteristic_velocity: 1.0,
            },
            RollingModel::Epsd2,
        );
        lanes_equal_scalar::<AnyNormal, History, Heated<true>, NoRolling>(
            AnyNormal::Hertz(Hertz),
            RollingModel::Off,
        );
    }
}
