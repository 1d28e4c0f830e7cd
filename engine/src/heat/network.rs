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
//! their conduction, as in a plain step. A tracked wall with in-plane conduction enters
//! with its vertices (see [`crate::mesh::wall::InPlane`]): a particle then exchanges
//! `h_c (T̄ − T_p)` with the mean T̄ of its triangle's vertices, a third to each, and the
//! triangles' temperatures are the vertex means again afterwards.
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
use crate::neighbor::ghost::body;
use crate::neighbor::NeighborList;
use crate::particles::{ParticleThermal, Particles};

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
    /// The body that could not be advanced.
    pub body: Body,
    /// The body's heat capacity (J/K) and conductance sum this step (W/K).
    pub capacity: f64,
    /// The body's conductance sum this step (W/K).
    pub conductance: f64,
    /// Sub-steps the body would need (∞ for a non-finite conductance).
    pub substeps: f64,
    /// The body's new temperature is not finite (else: too many sub-steps needed).
    pub non_finite: bool,
}

/// A particle–triangle contact of the step.
#[derive(Debug, Clone, Copy)]
struct WallLink {
    particle: u32,
    mesh: u32,
    tri: u32,
    /// The wall side's nodes: the triangle's (three times), or its vertices'.
    nodes: [u32; 3],
    vertices: bool,
    h: f64,
}

impl WallLink {
    /// The wall side's temperature.
    #[inline]
    fn wall_t(&self, t: &[f64]) -> f64 {
        if self.vertices {
            crate::mesh::wall::triangle_mean(t, &self.nodes)
        } else {
            t[self.nodes[0] as usize]
        }
    }
    /// Heat `q` into the wall side.
    #[inline]
    fn add(&self, to: &mut [f64], q: f64) {
        if self.vertices {
            let third = q / 3.0;
            for &k in &self.nodes {
                to[k as usize] += third;
            }
        } else {
            to[self.nodes[0] as usize] += q;
        }
    }
}

/// Scratch of the sub-stepped update, kept between steps.
#[derive(Debug, Default, Clone)]
pub struct Network {
    /// (a, b, G): contacts particle–particle, then the tracked walls' in-plane links.
    links: Vec<(u32, u32, f64)>,
    /// End of the particle–particle links in `links`.
    pp_end: usize,
    /// The particle–triangle contacts.
    walls: Vec<WallLink>,
    /// (node, h_out A, T_out, mesh)
    outside: Vec<(u32, f64, f64, u32)>,
    /// Heat given to the outside per mesh over the step (J).
    lost: Vec<f64>,
    temp: Vec<f64>,
    /// 1/C, 0 for a triangle whose temperature is held (or a vertex of no capacity).
    inv_c: Vec<f64>,
    rest: Vec<f64>,
    flow: Vec<f64>,
    g: Vec<f64>,
    /// Heat into the triangle over the step, per particle–triangle contact (J): at the
    /// start temperatures (what the contact stages recorded), and as sub-stepped.
    into_wall: Vec<f64>,
    wall_after: Vec<f64>,
    /// First node of each mesh with a temperature, and whether its nodes are vertices.
    offset: Vec<Option<(usize, bool)>>,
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
        let Some(th) = p.thermal.as_ref() else {
            return Ok(1);
        };
        self.gather_nodes(th, meshes);
        self.pair_links(p, nl, ctx);
        self.wall_links(p, meshes, nl, ctx);
        self.in_plane_links(meshes);
        let k = self.substep_count(dt, k_min, n, meshes)?;
        let into_wall_start = self.take_out_start_conduction(dt);
        self.run_substeps(k, dt, meshes.len());
        if let Some(th) = p.thermal.as_mut() {
            self.write_back(th, meshes, tally, into_wall_start);
        }
        if let Some(node) = (0..self.temp.len()).find(|&k| !self.temp[k].is_finite()) {
            return Err(Fault {
                body: self.body(node, n, meshes),
                capacity: 1.0 / self.inv_c[node],
                conductance: self.g[node],
                substeps: k as f64,
                non_finite: true,
            });
        }
        Ok(k)
    }

    /// The nodes of the network: the particles, then the triangles (or, with in-plane
    /// conduction, the vertices) of every mesh with a temperature, each with its
    /// temperature, `1/C` (0 where the temperature is held) and the step's heat other than
    /// contact conduction still to come (`rest`); also the tracked walls' exchange with the
    /// outside.
    fn gather_nodes(&mut self, th: &ParticleThermal, meshes: &[WallMesh]) {
        self.temp.clear();
        self.inv_c.clear();
        self.rest.clear();
        self.temp.extend_from_slice(&th.temperature);
        self.inv_c.extend(th.capacity.iter().map(|c| 1.0 / c));
        self.rest.extend_from_slice(&th.dq);
        self.offset.clear();
        self.outside.clear();
        for (mi, m) in meshes.iter().enumerate() {
            let Some(wt) = &m.thermal else {
                self.offset.push(None);
                continue;
            };
            let off = self.temp.len();
            match &wt.tracked {
                Some(tr) => {
                    let (capacity, outside, _) = tr.nodes();
                    let vertices = tr.in_plane.is_some();
                    self.offset.push(Some((off, vertices)));
                    self.inv_c.extend(
                        capacity
                            .iter()
                            .map(|&c| if c > 0.0 { 1.0 / c } else { 0.0 }),
                    );
                    if vertices {
                        self.temp.extend_from_slice(&wt.vertex_temperature);
                        self.rest.resize(self.temp.len(), 0.0);
                        for (tri, q) in m.triangles.iter().zip(&wt.step_in) {
                            for &v in tri {
                                self.rest[off + v as usize] += q / 3.0;
                            }
                        }
                    } else {
                        self.temp.extend_from_slice(&wt.temperature);
                        self.rest.extend_from_slice(&wt.step_in);
                    }
                    self.outside.extend(
                        outside
                            .iter()
                            .enumerate()
                            .map(|(k, &g)| ((off + k) as u32, g, tr.t_out, mi as u32)),
                    );
                }
                None => {
                    self.offset.push(Some((off, false)));
                    self.temp.extend_from_slice(&wt.temperature);
                    self.inv_c
                        .extend(std::iter::repeat_n(0.0, wt.temperature.len()));
                    self.rest
                        .extend(std::iter::repeat_n(0.0, wt.temperature.len()));
                }
            }
        }
    }

    /// The particle–particle contacts of the step, as the contact stages found them, each
    /// with its conductance `h_c` at the step's positions; a ghost's link joins its owner.
    fn pair_links(&mut self, p: &Particles, nl: &NeighborList, ctx: &StepCtx) {
        self.links.clear();
        let g = &nl.ghosts;
        for &[i, j] in &nl.pairs {
            let (i, j) = (i as usize, j as usize);
            let (ri, rj) = (p.radius[i], body(&p.radius, &g.radius, j));
            if ri <= 0.0 || rj <= 0.0 {
                continue;
            }
            let d = (p.x[i] - body(&p.x, &g.x, j)).norm();
            // a ghost's heat is its owner's: the link joins the owners
            let j = nl.owner_of(j);
            if d < ri + rj {
                let pc = ctx.pair(p.material[i], p.material[j]);
                let h = conductance(pc.lambda_eff, overlap_circle_sq_spheres(ri, rj, d));
                if h > 0.0 {
                    self.links.push((i as u32, j as u32, h));
                }
            }
        }
        self.pp_end = self.links.len();
    }

    /// The particle–triangle contacts of the step with a mesh that has a temperature,
    /// found again from each particle's listed candidate triangles, each with its
    /// conductance `h_c` and the wall nodes it exchanges with.
    fn wall_links(&mut self, p: &Particles, meshes: &[WallMesh], nl: &NeighborList, ctx: &StepCtx) {
        self.walls.clear();
        for i in 0..p.len() {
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
                let (mesh, Some((off, vertices))) = (&meshes[m], self.offset[m]) else {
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
                        let nodes = if vertices {
                            mesh.triangles[hit.tri as usize].map(|v| (off + v as usize) as u32)
                        } else {
                            [(off + hit.tri as usize) as u32; 3]
                        };
                        self.walls.push(WallLink {
                            particle: i as u32,
                            mesh: m as u32,
                            tri: hit.tri,
                            nodes,
                            vertices,
                            h,
                        });
                    }
                }
            }
        }
    }

    /// The tracked walls' in-plane links, after the particle–particle ones in `links`.
    fn in_plane_links(&mut self, meshes: &[WallMesh]) {
        for (m, mesh) in meshes.iter().enumerate() {
            let (Some((off, _)), Some(tr)) = (
                self.offset[m],
                mesh.thermal.as_ref().and_then(|t| t.tracked.as_ref()),
            ) else {
                continue;
            };
            let (_, _, links) = tr.nodes();
            self.links.extend(
                links
                    .iter()
                    .map(|&(a, b, g)| (off as u32 + a, off as u32 + b, g)),
            );
        }
    }

    /// The sub-step count `k`: the first that makes every body stable,
    /// `dt/k · Σ|G| / C <` [`STABLE_RATIO`] (Gershgorin rows: a link by its magnitude; a
    /// particle's link to a vertex mean counts `h` for the particle and `h/3` for each
    /// vertex), at least `k_min`; a fault naming the body when it exceeds
    /// [`MAX_SUBSTEPS`]. Leaves each node's `Σ|G|` in `g`.
    fn substep_count(
        &mut self,
        dt: f64,
        k_min: u32,
        n: usize,
        meshes: &[WallMesh],
    ) -> Result<u32, Fault> {
        let nodes = self.temp.len();
        self.g.clear();
        self.g.resize(nodes, 0.0);
        for &(a, b, h) in &self.links {
            self.g[a as usize] += h.abs();
            self.g[b as usize] += h.abs();
        }
        for w in &self.walls {
            self.g[w.particle as usize] += w.h;
            if w.vertices {
                for &k in &w.nodes {
                    self.g[k as usize] += w.h / 3.0;
                }
            } else {
                self.g[w.nodes[0] as usize] += w.h;
            }
        }
        for &(k, h, _, _) in &self.outside {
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
                body: self.body(node, n, meshes),
                capacity: 1.0 / self.inv_c[node],
                conductance: self.g[node],
                substeps: k,
                non_finite: false,
            });
        }
        Ok(k as u32)
    }

    /// The contact conduction the stages added at the start temperatures,
    /// `h_c (T_b − T_a) dt`, taken out of `rest` again (the particle–particle links and
    /// the particle–wall contacts, whose heat into the wall is kept in `into_wall`);
    /// returns the total heat the walls had received that way (J).
    fn take_out_start_conduction(&mut self, dt: f64) -> f64 {
        let t = &self.temp;
        for &(a, b, h) in &self.links[..self.pp_end] {
            let q = h * (t[b as usize] - t[a as usize]) * dt;
            self.rest[a as usize] -= q;
            self.rest[b as usize] += q;
        }
        self.into_wall.clear();
        for w in &self.walls {
            let q = w.h * (w.wall_t(t) - t[w.particle as usize]) * dt;
            self.rest[w.particle as usize] -= q;
            w.add(&mut self.rest, q);
            self.into_wall.push(-q);
        }
        self.into_wall.iter().sum()
    }

    /// `k` explicit sub-steps of `h = dt/k`: per node
    /// `T += (rest/k + h Σ G (T_other − T)) / C`, each exchange added to one body and
    /// taken from the other; the heat into each wall contact (`wall_after`) and to the
    /// outside per mesh (`lost`) summed over the sub-steps.
    fn run_substeps(&mut self, k: u32, dt: f64, n_meshes: usize) {
        let nodes = self.temp.len();
        let hs = dt / k as f64;
        let share = 1.0 / k as f64;
        self.flow.resize(nodes, 0.0);
        self.wall_after.clear();
        self.wall_after.resize(self.walls.len(), 0.0);
        self.lost.clear();
        self.lost.resize(n_meshes, 0.0);
        for _ in 0..k {
            self.flow.iter_mut().for_each(|f| *f = 0.0);
            let t = &self.temp;
            for &(a, b, h) in &self.links {
                let q = h * (t[b as usize] - t[a as usize]);
                self.flow[a as usize] += q;
                self.flow[b as usize] -= q;
            }
            for (w, after) in self.walls.iter().zip(self.wall_after.iter_mut()) {
                let q = w.h * (w.wall_t(t) - t[w.particle as usize]);
                self.flow[w.particle as usize] += q;
                w.add(&mut self.flow, -q);
                *after -= q * hs;
            }
            for &(node, h, t_out, m) in &self.outside {
                let q = h * (t_out - t[node as usize]);
                self.flow[node as usize] += q;
                self.lost[m as usize] -= q * hs;
            }
            for node in 0..nodes {
                let ic = self.inv_c[node];
                if ic != 0.0 {
                    self.temp[node] += (self.rest[node] * share + hs * self.flow[node]) * ic;
                }
            }
        }
    }

    /// The temperatures back into the bodies (a vertex-based wall's triangles as the
    /// means of their vertices), the step's accumulators cleared; the walls' conduction
    /// records and the tally get the heat actually exchanged in the sub-steps in place of
    /// what the contact stages recorded.
    fn write_back(
        &self,
        th: &mut ParticleThermal,
        meshes: &mut [WallMesh],
        tally: &mut HeatTally,
        into_wall_start: f64,
    ) {
        let n = th.temperature.len();
        th.temperature.copy_from_slice(&self.temp[..n]);
        th.dq.iter_mut().for_each(|q| *q = 0.0);
        th.conductance.iter_mut().for_each(|g| *g = 0.0);
        for ((w, after), start) in self.walls.iter().zip(&self.wall_after).zip(&self.into_wall) {
            let wt = meshes[w.mesh as usize]
                .thermal
                .as_mut()
                .expect("a mesh with a temperature");
            let dq = after - start;
            wt.conduction[w.tri as usize] += dq;
            wt.since_frame[w.tri as usize] += dq;
        }
        tally.wall_conduction_to_particles -= self.wall_after.iter().sum::<f64>() - into_wall_start;
        for (m, mesh) in meshes.iter_mut().enumerate() {
            let (Some((off, vertices)), Some(wt)) = (self.offset[m], mesh.thermal.as_mut()) else {
                continue;
            };
            wt.outside_heat += self.lost[m];
            if vertices {
                let nv = wt.vertex_temperature.len();
                wt.vertex_temperature
                    .copy_from_slice(&self.temp[off..off + nv]);
                for (t, tri) in wt.temperature.iter_mut().zip(&mesh.triangles) {
                    *t = crate::mesh::wall::triangle_mean(&wt.vertex_temperature, tri);
                }
            } else {
                let len = wt.temperature.len();
                wt.temperature.copy_from_slice(&self.temp[off..off + len]);
            }
            wt.step_in.iter_mut().for_each(|q| *q = 0.0);
        }
    }

    fn body(&self, node: usize, n: usize, meshes: &[WallMesh]) -> Body {
        if node < n {
            return Body::Particle(node);
        }
        let (m, (off, vertices)) = self
            .offset
            .iter()
            .enumerate()
            .filter_map(|(m, o)| o.map(|o| (m, o)))
            .rfind(|&(_, (o, _))| o <= node)
            .expect("a wall node");
        let k = node - off;
        if vertices {
            // a vertex: named by the first triangle around it
            let topo = &meshes[m].topo;
            let t = topo.vertex_tris[topo.vertex_tris_start[k] as usize];
            Body::Triangle(m, t)
        } else {
            Body::Triangle(m, k as u32)
        }
    }
}
