//! The sub-stepped thermal update, for scenes whose mechanical step is above a thermal
//! limit (see [`crate::heat::limits`]).
//!
//! After the step's forces and heat, the bodies (particles, and the triangles of every
//! mesh with a temperature field) and their conductances form a network: the contacts of
//! the step (each `h_c` evaluated once, from the step's positions), the tracked walls'
//! in-plane links and their exchange with the outside. The step's heat sources are held:
//! what each body received this step other than contact conduction (its heating share) is
//! spread evenly over the sub-steps. The temperatures are then advanced in `k` explicit
//! sub-steps of `dt / k`, each exchange `G (T_b − T_a)` added to one body and taken from
//! the other, so the thermal energy is conserved to rounding. `k` is the first count that
//! makes every body stable (`dt/k · Σh / C <` [`STABLE_RATIO`]), at least the predicted
//! one. Untracked triangles keep their temperature; the heat they exchange is recorded as
//! their conduction, as in a plain step.
//!
//! The contact stages have already added the conduction of the step at the start
//! temperatures to the bodies' accumulators; it is taken out again (recomputed from the
//! same conductances, so what is left is the heating) before the sub-steps.

use super::limits::MAX_SUBSTEPS;
use super::particles::STABLE_RATIO;
use super::HeatTally;
use crate::contact::pair_stage::StepCtx;
use crate::contact::wall::{sphere_mesh_contacts, WallHit};
use crate::laws::conduction::{conductance, overlap_circle_sq_spheres, overlap_circle_sq_wall};
use crate::mesh::wall::WallMesh;
use crate::neighbor::NeighborList;
use crate::particles::Particles;

/// A body of the thermal network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// Particle index (not id).
    Particle(usize),
    /// Mesh index and triangle.
    Triangle(usize, u32),
}

/// Why the sub-stepped update stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub body: Body,
    /// The body's heat capacity (J/K) and conductance sum this step (W/K).
    pub capacity: f64,
    pub conductance: f64,
    /// Sub-steps the body would need (∞ for a non-finite conductance).
    pub substeps: f64,
    /// The body's new temperature is not finite (else: too many sub-steps needed).
    pub non_finite: bool,
}

/// Scratch of the sub-stepped update, kept between steps.
#[derive(Debug, Default, Clone)]
pub struct Network {
    /// (a, b, G): contacts particle–particle, then particle–triangle (a the particle),
    /// then in-plane links.
    links: Vec<(u32, u32, f64)>,
    /// End of the particle–particle and of the particle–triangle links in `links`.
    pp_end: usize,
    pw_end: usize,
    /// (node, h_out A, T_out)
    outside: Vec<(u32, f64, f64)>,
    temp: Vec<f64>,
    /// 1/C, 0 for a triangle whose temperature is held.
    inv_c: Vec<f64>,
    rest: Vec<f64>,
    flow: Vec<f64>,
    g: Vec<f64>,
    /// Heat into the triangle over the step, per particle–triangle link (J).
    into_wall: Vec<f64>,
    /// First node of each mesh's triangles (meshes with a temperature field).
    offset: Vec<Option<usize>>,
    raw: Vec<WallHit>,
    hits: Vec<WallHit>,
    cands: Vec<u32>,
}

impl Network {
    /// Advance the temperatures of the step in sub-steps (at least `k_min`), clearing the
    /// step's accumulators (particles' `dq` and `conductance`, triangles' `step_in`);
    /// returns the count used.
    pub fn advance(
        &mut self,
        p: &mut Particles,
        meshes: &mut [WallMesh],
        nl: &NeighborList,
        ctx: &StepCtx,
        k_min: u32,
        tally: &mut HeatTally,
    ) -> Result<u32, Fault> {
        let dt = ctx.dt;
        let n = p.len();
        let Some(th) = p.thermal.as_mut() else {
            return Ok(1);
        };
        // the nodes: particles, then the triangles of the meshes with a temperature
        self.temp.clear();
        self.inv_c.clear();
        self.rest.clear();
        self.temp.extend_from_slice(&th.temperature);
        self.inv_c.extend(th.capacity.iter().map(|c| 1.0 / c));
        self.rest.extend_from_slice(&th.dq);
        self.offset.clear();
        self.outside.clear();
        for m in meshes.iter() {
            let Some(wt) = &m.thermal else {
                self.offset.push(None);
                continue;
            };
            let off = self.temp.len();
            self.offset.push(Some(off));
            self.temp.extend_from_slice(&wt.temperature);
            match &wt.tracked {
                Some(tr) => {
                    self.inv_c.extend(tr.capacity.iter().map(|c| 1.0 / c));
                    self.rest.extend_from_slice(&wt.step_in);
                    self.outside.extend(
                        tr.outside
                            .iter()
                            .enumerate()
                            .map(|(k, &g)| ((off + k) as u32, g, tr.t_out)),
                    );
                }
                None => {
                    self.inv_c
                        .extend(std::iter::repeat_n(0.0, wt.temperature.len()));
                    self.rest
                        .extend(std::iter::repeat_n(0.0, wt.temperature.len()));
                }
            }
        }
        let nodes = self.temp.len();
        // the contacts of the step, as the contact stages found them
        self.links.clear();
        for &[i, j] in &nl.pairs {
            let (i, j) = (i as usize, j as usize);
            let (ri, rj) = (p.radius[i], p.radius[j]);
            if ri <= 0.0 || rj <= 0.0 {
                continue;
            }
            let d = (p.x[i] - p.x[j]).norm();
            if d < ri + rj {
                let pc = ctx.pair(p.material[i], p.material[j]);
                let h = conductance(pc.lambda_eff, overlap_circle_sq_spheres(ri, rj, d));
                if h > 0.0 {
                    self.links.push((i as u32, j as u32, h));
                }
            }
        }
        self.pp_end = self.links.len();
        for i in 0..n {
            let list = nl.walls_of(i);
            let ri = p.radius[i];
            if list.is_empty() || ri <= 0.0 {
                continue;
            }
            let mut start = 0;
            while start < list.len() {
                let m = list[start].0 as usize;
                let end = start
                    + list[start..]
                        .iter()
                        .take_while(|w| w.0 as usize == m)
                        .count();
                self.cands.clear();
                self.cands.extend(list[start..end].iter().map(|w| w.1));
                start = end;
                let (mesh, Some(off)) = (&meshes[m], self.offset[m]) else {
                    continue;
                };
                if mesh.removed {
                    continue;
                }
                let c_ref = mesh.pose.inverse_apply(&p.x[i]);
                sphere_mesh_contacts(mesh, &c_ref, ri, &self.cands, &mut self.raw, &mut self.hits);
                let pc = ctx.pair(p.material[i], mesh.material);
                for hit in &self.hits {
                    let h = conductance(pc.lambda_eff, overlap_circle_sq_wall(ri, ri - hit.dist));
                    if h > 0.0 {
                        self.links
                            .push((i as u32, (off + hit.tri as usize) as u32, h));
                    }
                }
            }
        }
        self.pw_end = self.links.len();
        for (m, mesh) in meshes.iter().enumerate() {
            let (Some(off), Some(tr)) = (
                self.offset[m],
                mesh.thermal.as_ref().and_then(|t| t.tracked.as_ref()),
            ) else {
                continue;
            };
            self.links.extend(
                tr.links
                    .iter()
                    .map(|&(a, b, g)| (off as u32 + a, off as u32 + b, g)),
            );
        }
        // the sub-step count: every body stable
        self.g.clear();
        self.g.resize(nodes, 0.0);
        for &(a, b, h) in &self.links {
            self.g[a as usize] += h;
            self.g[b as usize] += h;
        }
        for &(k, h, _) in &self.outside {
            self.g[k as usize] += h;
        }
        let mut k = k_min.max(1) as f64;
        let mut worst = None;
        for node in 0..nodes {
            let r = dt * self.g[node] * self.inv_c[node] / STABLE_RATIO;
            let need = if r.is_finite() {
                r.floor() + 1.0
            } else {
                f64::INFINITY
            };
            if need > k {
                k = need;
                worst = Some(node);
            }
        }
        if k > MAX_SUBSTEPS as f64 {
            let node = worst.expect("a body set the count");
            return Err(Fault {
                body: self.body(node, n),
                capacity: 1.0 / self.inv_c[node],
                conductance: self.g[node],
                substeps: k,
                non_finite: false,
            });
        }
        let k = k as u32;
        // the contact conduction the stages added (start temperatures) taken out again
        let t = &self.temp;
        for &(a, b, h) in &self.links[..self.pw_end] {
            let q = h * (t[b as usize] - t[a as usize]) * dt;
            self.rest[a as usize] -= q;
            self.rest[b as usize] += q;
        }
        // ... and the wall's side of it, to be replaced by what the sub-steps exchange
        self.into_wall.clear();
        self.into_wall.extend(
            self.links[self.pp_end..self.pw_end]
                .iter()
                .map(|&(a, b, h)| -h * (t[b as usize] - t[a as usize]) * dt),
        );
        let into_wall_start: f64 = self.into_wall.iter().sum();
        let hs = dt / k as f64;
        let share = 1.0 / k as f64;
        self.flow.resize(nodes, 0.0);
        let mut wall_after = vec![0.0; self.pw_end - self.pp_end];
        for _ in 0..k {
            self.flow.iter_mut().for_each(|f| *f = 0.0);
            let t = &self.temp;
            for (l, &(a, b, h)) in self.links.iter().enumerate() {
                let q = h * (t[b as usize] - t[a as usize]);
                self.flow[a as usize] += q;
                self.flow[b as usize] -= q;
                if (self.pp_end..self.pw_end).contains(&l) {
                    wall_after[l - self.pp_end] -= q * hs;
                }
            }
            for &(node, h, t_out) in &self.outside {
                self.flow[node as usize] += h * (t_out - t[node as usize]);
            }
            for node in 0..nodes {
                let ic = self.inv_c[node];
                if ic != 0.0 {
                    self.temp[node] += (self.rest[node] * share + hs * self.flow[node]) * ic;
                }
            }
        }
        // back into the bodies; the walls' records get the heat actually exchanged
        th.temperature.copy_from_slice(&self.temp[..n]);
        th.dq.iter_mut().for_each(|q| *q = 0.0);
        th.conductance.iter_mut().for_each(|g| *g = 0.0);
        for (l, &(_, b, _)) in self.links[self.pp_end..self.pw_end].iter().enumerate() {
            let (m, tri) = self.triangle_of(b as usize);
            let wt = meshes[m]
                .thermal
                .as_mut()
                .expect("a mesh with a temperature");
            let dq = wall_after[l] - self.into_wall[l];
            wt.conduction[tri] += dq;
            wt.since_frame[tri] += dq;
        }
        tally.wall_conduction_to_particles -= wall_after.iter().sum::<f64>() - into_wall_start;
        for (m, mesh) in meshes.iter_mut().enumerate() {
            if let (Some(off), Some(wt)) = (self.offset[m], mesh.thermal.as_mut()) {
                let len = wt.temperature.len();
                wt.temperature.copy_from_slice(&self.temp[off..off + len]);
                wt.step_in.iter_mut().for_each(|q| *q = 0.0);
            }
        }
        if let Some(node) = (0..nodes).find(|&k| !self.temp[k].is_finite()) {
            return Err(Fault {
                body: self.body(node, n),
                capacity: 1.0 / self.inv_c[node],
                conductance: self.g[node],
                substeps: k as f64,
                non_finite: true,
            });
        }
        Ok(k)
    }

    fn body(&self, node: usize, n: usize) -> Body {
        if node < n {
            Body::Particle(node)
        } else {
            let (m, t) = self.triangle_of(node);
            Body::Triangle(m, t as u32)
        }
    }

    /// Mesh and triangle of a triangle node.
    fn triangle_of(&self, node: usize) -> (usize, usize) {
        let (m, off) = self
            .offset
            .iter()
            .enumerate()
            .filter_map(|(m, o)| o.map(|o| (m, o)))
            .rfind(|&(_, o)| o <= node)
            .expect("a triangle node");
        (m, node - off)
    }
}
