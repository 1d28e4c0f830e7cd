//! Particle–particle contacts of one step: the laws applied to every listed pair, composed
//! as types `PairStage<Normal, Tangential, HeatMode>` (DESIGN.md §3). A disabled effect is
//! not compiled into the loop and allocates no state: the spring history exists only for
//! `History`, the thermal buffers only with heat transfer.
//!
//! Per step: [`PairStage::compute`] evaluates every pair in parallel into a per-pair buffer
//! (disjoint writes); [`PairStage::gather`] sums the buffer per particle in the fixed
//! neighbour-list order; after the velocities are final, [`PairStage::heat`] evaluates the
//! dissipated energies with the end-of-step velocities (velocity-Verlet work of the damping
//! force, `F_d · v_{n+1} dt`) and gathers heat per particle.

use crate::heat::{split, HeatMode, ModeEnergies};
use crate::laws::conduction::{conductance, overlap_circle_sq_spheres};
use crate::laws::normal::{normal_force, NormalLaw};
use crate::laws::pair::PairCoeff;
use crate::laws::tangential::{history_step, no_history_force, TangentialLaw};
use crate::laws::V3;
use crate::neighbor::NeighborList;
use crate::particles::Particles;
use rayon::prelude::*;
use std::collections::HashMap;
use std::marker::PhantomData;

/// Settings shared by the contact stages in one step.
#[derive(Debug, Clone)]
pub struct StepCtx {
    pub dt: f64,
    pub clip: bool,
    /// Dense pair table nm × nm.
    pub coeff: Vec<PairCoeff>,
    pub nm: usize,
}

impl StepCtx {
    #[inline(always)]
    pub fn pair(&self, a: u16, b: u16) -> &PairCoeff {
        &self.coeff[a as usize * self.nm + b as usize]
    }
}

/// Mechanical result of one pair: force on i, torque direction, lever arms.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairOut {
    /// Force on i (N); −f on j.
    pub f: V3,
    /// `−n × F_t`: τ_i = c_i t, τ_j = c_j t.
    pub t: V3,
    pub ci: f64,
    pub cj: f64,
}

/// Thermal result of one pair (allocated only with heat transfer).
#[derive(Debug, Clone, Copy, Default)]
pub struct PairHeat {
    pub n: V3,
    /// Normal damping force along n (N).
    pub f_nd: f64,
    /// Tangential damping force (N).
    pub f_td: V3,
    /// Slip energy this step, μ|F_n| · slipped distance (J).
    pub e_slip: f64,
    /// Conduction into i (W).
    pub q: f64,
    /// Conductance (W/K).
    pub h: f64,
    pub in_contact: bool,
}

pub trait PairStageDyn: Send + Sync {
    fn compute(&mut self, ctx: &StepCtx, p: &Particles, nl: &NeighborList);
    fn gather(&self, p: &mut Particles, nl: &NeighborList);
    /// Heat of the step (after the final velocities); returns the particles' column totals.
    fn heat(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        heat_n: bool,
        heat_t: bool,
    ) -> [f64; 3];
    /// Keep spring histories across a rebuild: `old_ids` are the ids of the old pair list.
    fn remap(&mut self, old: &NeighborList, old_ids: &[u64], new: &NeighborList, new_ids: &[u64]);
    /// Stored elastic energy of all contacts (J).
    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList) -> f64;
    fn contacts(&self) -> usize;
    fn history(&self) -> &[V3];
    fn set_history(&mut self, h: Vec<V3>);
}

pub struct PairStage<N: NormalLaw, T: TangentialLaw, H: HeatMode> {
    pub law: N,
    pub out: Vec<PairOut>,
    pub spring: Vec<V3>,
    pub heat: Vec<PairHeat>,
    _m: PhantomData<(T, H)>,
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode> PairStage<N, T, H> {
    pub fn new(law: N) -> Self {
        PairStage {
            law,
            out: Vec::new(),
            spring: Vec::new(),
            heat: Vec::new(),
            _m: PhantomData,
        }
    }
}

/// Contact velocity of i relative to j at the contact point:
/// `v_c = v_i − v_j − (c_i ω_i + c_j ω_j) × n`.
#[inline(always)]
fn contact_velocity(p: &Particles, i: usize, j: usize, n: &V3, ci: f64, cj: f64) -> V3 {
    (p.v[i] - p.v[j]) - (p.omega[i] * ci + p.omega[j] * cj).cross(n)
}

impl<N: NormalLaw, T: TangentialLaw, H: HeatMode> PairStageDyn for PairStage<N, T, H> {
    fn compute(&mut self, ctx: &StepCtx, p: &Particles, nl: &NeighborList) {
        let np = nl.pairs.len();
        self.out.resize(np, PairOut::default());
        if T::HISTORY {
            self.spring.resize(np, V3::zeros());
        }
        if H::CONDUCTION {
            self.heat.resize(np, PairHeat::default());
        }
        let law = self.law;
        let dt = ctx.dt;
        let temps = p.thermal.as_ref().map(|t| &t.temperature[..]);
        let kernel =
            |k: usize, out: &mut PairOut, spring: Option<&mut V3>, heat: Option<&mut PairHeat>| {
                let [i, j] = nl.pairs[k];
                let (i, j) = (i as usize, j as usize);
                let d = p.x[i] - p.x[j];
                let r2 = d.norm_squared();
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let rs = ri + rj;
                if r2 >= rs * rs {
                    *out = PairOut::default();
                    if let Some(s) = spring {
                        *s = V3::zeros();
                    }
                    if let Some(h) = heat {
                        h.in_contact = false;
                    }
                    return;
                }
                let r = r2.sqrt();
                let n = d / r;
                let delta = rs - r;
                let pc = ctx.pair(p.material[i], p.material[j]);
                let r_star = ri * rj / rs;
                let m_star = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
                let c = law.coeffs(pc, delta, r_star, m_star);
                let (ci, cj) = (ri - 0.5 * delta, rj - 0.5 * delta);
                let vr = p.v[i] - p.v[j];
                let vn = vr.dot(&n);
                let vt = (vr - n * vn) - (p.omega[i] * ci + p.omega[j] * cj).cross(&n);
                let f_n = normal_force(&c, vn, ctx.clip);
                let (f_t, f_td, slip) = if T::HISTORY {
                    let s = spring.expect("history allocated");
                    let st = history_step(*s, n, vt, dt, c.k_t, c.gamma_t, pc.mu, f_n.abs());
                    *s = st.spring;
                    (st.f_t, st.f_damp, st.slip_distance)
                } else {
                    let f = no_history_force(vt, c.gamma_t, pc.mu, f_n.abs());
                    (f, f, 0.0)
                };
                *out = PairOut {
                    f: n * f_n + f_t,
                    t: -n.cross(&f_t),
                    ci,
                    cj,
                };
                if H::CONDUCTION {
                    let h = heat.expect("heat allocated");
                    let t = temps.expect("temperatures allocated");
                    let hc = conductance(pc.lambda_eff, overlap_circle_sq_spheres(ri, rj, r));
                    *h = PairHeat {
                        n,
                        f_nd: f_n - c.f_elastic,
                        f_td,
                        e_slip: pc.mu * f_n.abs() * slip,
                        q: hc * (t[j] - t[i]),
                        h: hc,
                        in_contact: true,
                    };
                }
            };
        match (T::HISTORY, H::CONDUCTION) {
            (true, true) => self
                .out
                .par_iter_mut()
                .zip(self.spring.par_iter_mut())
                .zip(self.heat.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(k, ((o, s), h))| kernel(k, o, Some(s), Some(h))),
            (true, false) => self
                .out
                .par_iter_mut()
                .zip(self.spring.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(k, (o, s))| kernel(k, o, Some(s), None)),
            (false, true) => self
                .out
                .par_iter_mut()
                .zip(self.heat.par_iter_mut())
                .enumerate()
                .with_min_len(1024)
                .for_each(|(k, (o, h))| kernel(k, o, None, Some(h))),
            (false, false) => self
                .out
                .par_iter_mut()
                .enumerate()
                .with_min_len(1024)
                .for_each(|(k, o)| kernel(k, o, None, None)),
        }
    }

    fn gather(&self, p: &mut Particles, nl: &NeighborList) {
        let out = &self.out;
        p.force
            .par_iter_mut()
            .zip(p.torque.par_iter_mut())
            .enumerate()
            .with_min_len(256)
            .for_each(|(i, (f, t))| {
                for k in nl.own(i) {
                    let o = &out[k];
                    *f += o.f;
                    *t += o.t * o.ci;
                }
                for &k in nl.rev_of(i) {
                    let o = &out[k as usize];
                    *f -= o.f;
                    *t += o.t * o.cj;
                }
            });
    }

    fn heat(
        &mut self,
        ctx: &StepCtx,
        p: &mut Particles,
        nl: &NeighborList,
        heat_n: bool,
        heat_t: bool,
    ) -> [f64; 3] {
        if !H::CONDUCTION {
            return [0.0; 3];
        }
        let dt = ctx.dt;
        // Energies of pair k with the end-of-step velocities, evaluated where they are
        // gathered (once for each body: cheaper than storing them).
        let pp = &*p;
        let (out, heat) = (&self.out, &self.heat);
        let energy = |k: usize| -> ModeEnergies {
            let h = &heat[k];
            let [i, j] = nl.pairs[k];
            let o = &out[k];
            let vc = contact_velocity(pp, i as usize, j as usize, &h.n, o.ci, o.cj);
            let e_nd = if heat_n {
                -h.f_nd * vc.dot(&h.n) * dt
            } else {
                0.0
            };
            let (e_td, e_sl) = if heat_t {
                (-h.f_td.dot(&vc) * dt, h.e_slip)
            } else {
                (0.0, 0.0)
            };
            [e_nd, e_td, e_sl]
        };
        let mats = &pp.material;
        let beta = |a: u16, b: u16| ctx.pair(a, b).beta_i;
        // per particle, fixed order: own pairs then reverse pairs
        let per_particle = |i: usize| -> (f64, f64, ModeEnergies) {
            let (mut dq, mut g, mut m) = (0.0, 0.0, [0.0; 3]);
            for k in nl.own(i) {
                let h = &heat[k];
                if !h.in_contact {
                    continue;
                }
                dq += h.q * dt;
                g += h.h;
                if H::HEATING {
                    let j = nl.pairs[k][1] as usize;
                    let (si, _) = split(&energy(k), beta(mats[i], mats[j]));
                    for c in 0..3 {
                        m[c] += si[c];
                    }
                }
            }
            for &k in nl.rev_of(i) {
                let k = k as usize;
                let h = &heat[k];
                if !h.in_contact {
                    continue;
                }
                dq -= h.q * dt;
                g += h.h;
                if H::HEATING {
                    let first = nl.pairs[k][0] as usize;
                    let (_, sj) = split(&energy(k), beta(mats[first], mats[i]));
                    for c in 0..3 {
                        m[c] += sj[c];
                    }
                }
            }
            (dq, g, m)
        };
        let results: Vec<(f64, f64, ModeEnergies)> = (0..pp.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(per_particle)
            .collect();
        let th = p
            .thermal
            .as_mut()
            .expect("thermal state with heat transfer");
        let mut track = p.heating.as_mut();
        let mut cols = [0.0; 3];
        for (i, (dq, g, m)) in results.into_iter().enumerate() {
            th.dq[i] += dq + m[0] + m[1] + m[2];
            th.conductance[i] += g;
            if H::HEATING {
                for c in 0..3 {
                    cols[c] += m[c];
                }
                if H::TRACK {
                    if let Some(t) = track.as_deref_mut() {
                        for c in 0..3 {
                            t[i][c] += m[c];
                        }
                    }
                }
            }
        }
        cols
    }

    fn remap(&mut self, old: &NeighborList, old_ids: &[u64], new: &NeighborList, new_ids: &[u64]) {
        if !T::HISTORY {
            return;
        }
        // springs of live contacts, keyed by (smaller id, larger id), oriented for the smaller id
        let mut keep: HashMap<(u64, u64), V3> = HashMap::new();
        for (k, pr) in old.pairs.iter().enumerate() {
            let s = self.spring.get(k).copied().unwrap_or_else(V3::zeros);
            if s == V3::zeros() {
                continue;
            }
            let (a, b) = (old_ids[pr[0] as usize], old_ids[pr[1] as usize]);
            if a < b {
                keep.insert((a, b), s);
            } else {
                keep.insert((b, a), -s);
            }
        }
        let mut spring = vec![V3::zeros(); new.pairs.len()];
        for (k, pr) in new.pairs.iter().enumerate() {
            let (a, b) = (new_ids[pr[0] as usize], new_ids[pr[1] as usize]);
            let found = if a < b {
                keep.get(&(a, b)).copied()
            } else {
                keep.get(&(b, a)).map(|s| -s)
            };
            if let Some(s) = found {
                spring[k] = s;
            }
        }
        self.spring = spring;
        self.out.clear();
        self.heat.clear();
    }

    fn stored_energy(&self, ctx: &StepCtx, p: &Particles, nl: &NeighborList) -> f64 {
        let mut e = 0.0;
        for (k, pr) in nl.pairs.iter().enumerate() {
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            let r = (p.x[i] - p.x[j]).norm();
            let delta = p.radius[i] + p.radius[j] - r;
            if delta <= 0.0 {
                continue;
            }
            let pc = ctx.pair(p.material[i], p.material[j]);
            let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            let m_star = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
            e += self.law.stored_energy(pc, delta, r_star, m_star);
            if T::HISTORY {
                let kt = self.law.coeffs(pc, delta, r_star, m_star).k_t;
                e += 0.5 * kt * self.spring[k].norm_squared();
            }
        }
        e
    }

    fn contacts(&self) -> usize {
        self.out.iter().filter(|o| o.ci > 0.0).count()
    }
    fn history(&self) -> &[V3] {
        &self.spring
    }
    fn set_history(&mut self, h: Vec<V3>) {
        if T::HISTORY {
            self.spring = h;
        }
    }
}
