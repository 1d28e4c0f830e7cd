//! The breakage of `hertz/fragmentation/bruchmueller` in the run
//! ([`crate::laws::fragmentation`] has the law): the impacts of each step counted per
//! particle after the force pass, and in the resolved mode the broken particles replaced
//! by their fragments between two steps, with a neighbour build.

use crate::contact::wall::{sphere_mesh_contacts, WallHit};
use crate::laws::fragmentation::{
    fragments, pair_impact_energy, step, wall_impact_energy, HertzFragmentation, MIN_FREE,
};
use crate::laws::normal::NormalLaw;
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::sim::{Removed, Simulation};
use serde::{Deserialize, Serialize};

/// The breakage totals of a run (kept in the checkpoint).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct BreakageTally {
    /// Breakage events so far (status quantity `broken`).
    pub broken: u64,
    /// Fragments made so far (status quantity `fragments`).
    pub fragments: u64,
    /// Energy the breakage took from the particles' mechanical energy and heat (J, status
    /// quantity `breakage_energy`): the fracture energy, and at each replacement the
    /// elastic energy of the parent's contacts and the parent's kinetic energy less its
    /// fragments'.
    pub energy: f64,
    /// The id the next fragment gets.
    pub next_id: u64,
    /// Ids of the broken particles waiting for their replacement (resolved mode).
    pub pending: Vec<u64>,
}

impl Simulation {
    /// The impacts of the step (after the force pass, step number `step_no`): each
    /// particle's counted impacts, its breakage state, the draw, the fracture energy taken
    /// from its heat of the step; in the resolved mode a broken particle waits for the next
    /// build. Serial, in particle order: the same for any thread count.
    pub(crate) fn count_impacts(&mut self, step_no: u64) {
        let Some(fr) = &self.fragmentation else {
            return;
        };
        let mut pairs = Vec::new();
        let mut walls = Vec::new();
        if fr.pair {
            self.pp.impacts(&self.nl, &mut pairs);
        }
        if fr.wall {
            self.wall.impacts(&mut walls);
        }
        if pairs.is_empty() && walls.is_empty() {
            return;
        }
        let hits = self.impact_hits(pairs, walls);
        self.break_particles(&hits, step_no);
    }

    /// Each body's impacts of the step, from the pairs' `(i, j, impact speed)` and the wall
    /// contacts' `(i, impact speed)`: `(particle, (impact energy, restitution))`, sorted by
    /// particle, a particle's in the order found (pairs first). A wall impact's
    /// restitution is the largest of the particle's material against the meshes (the least
    /// dissipation).
    fn impact_hits(
        &self,
        pairs: Vec<(u32, u32, f64)>,
        walls: Vec<(u32, f64)>,
    ) -> Vec<(u32, (f64, f64))> {
        let p = &self.particles;
        let mut hits: Vec<(u32, (f64, f64))> = Vec::with_capacity(2 * pairs.len() + walls.len());
        for (i, j, v) in pairs {
            let (i_, j_) = (i as usize, j as usize);
            let e = pair_impact_energy(p.mass[i_], p.mass[j_], v);
            let cor = self.ctx.pair(p.material[i_], p.material[j_]).e;
            hits.push((i, (e, cor)));
            hits.push((j, (e, cor)));
        }
        let wall_cor = |mat: u16| {
            self.meshes
                .iter()
                .map(|m| self.ctx.pair(mat, m.material).e)
                .fold(0.0, f64::max)
        };
        hits.extend(
            walls
                .into_iter()
                .map(|(i, v)| (i, (wall_impact_energy(v), wall_cor(p.material[i as usize])))),
        );
        // stable: a particle's impacts in the order found
        hits.sort_by_key(|h| h.0);
        hits
    }

    /// The breakage of the step from `hits` ([`Simulation::impact_hits`]), particle by
    /// particle in index order: its breakage state advanced by its impacts' energies
    /// ([`step`]), the fracture energy taken from its heat of the step, and a broken
    /// particle counted (and in the resolved mode queued for its replacement). A fragment
    /// or a particle already waiting for its build does not break again in the resolved
    /// mode.
    fn break_particles(&mut self, hits: &[(u32, (f64, f64))], step_no: u64) {
        let Some(fr) = &self.fragmentation else {
            return;
        };
        let p = &mut self.particles;
        let Some(states) = p.breakage.as_mut() else {
            return;
        };
        let mut energies = Vec::new();
        let mut start = 0;
        while start < hits.len() {
            let k = hits[start].0 as usize;
            let end = start
                + hits[start..]
                    .iter()
                    .take_while(|h| h.0 as usize == k)
                    .count();
            energies.clear();
            energies.extend(hits[start..end].iter().map(|h| h.1));
            start = end;
            let Some(b) = fr.materials[p.material[k] as usize] else {
                continue;
            };
            // a fragment does not break again; a broken particle waits for its build
            if fr.resolved && (states[k].count > 0 || self.breakage.pending.contains(&p.id[k])) {
                continue;
            }
            let d = 2.0 * p.radius[k];
            let o = step(
                &b,
                &mut states[k],
                &energies,
                d,
                p.mass[k],
                p.id[k],
                step_no,
            );
            if o.fracture_energy > 0.0 {
                if let Some(t) = p.thermal.as_mut() {
                    t.dq[k] -= o.fracture_energy;
                    self.breakage.energy += o.fracture_energy;
                }
            }
            if o.broke {
                self.breakage.broken += 1;
                if fr.resolved {
                    self.breakage.pending.push(p.id[k]);
                }
            }
        }
    }

    /// The contacts with each mesh of particle `k` (its radius, its wall candidates of the
    /// list) were its centre at each of `centres`: `f(mesh, index of the centre, hits)`.
    fn wall_hits(&self, k: usize, centres: &[V3], mut f: impl FnMut(&WallMesh, usize, &[WallHit])) {
        let r = self.particles.radius[k];
        let (mut raw, mut hits, mut cands) = (Vec::new(), Vec::new(), Vec::new());
        let list = self.nl.walls_of(k);
        for (m, mesh) in self.meshes.iter().enumerate() {
            if mesh.removed {
                continue;
            }
            cands.clear();
            cands.extend(list.iter().filter(|c| c.0 as usize == m).map(|c| c.1));
            if cands.is_empty() {
                continue;
            }
            for (i, c) in centres.iter().enumerate() {
                let c_ref = mesh.pose.inverse_apply(c);
                sphere_mesh_contacts(mesh, &c_ref, r, &cands, &mut raw, &mut hits);
                f(mesh, i, &hits);
            }
        }
    }

    /// The free radius of particle `k`: its radius less its largest overlap with another
    /// particle (a ghost included) or a wall at the current positions. A sphere of that
    /// radius about its centre overlaps nothing: a neighbour at overlap δ ≤ δ_max is at
    /// least `R − δ` from the centre.
    fn free_radius(&self, k: usize) -> f64 {
        let p = &self.particles;
        let (x, r) = (p.x[k], p.radius[k]);
        let gh = &self.nl.ghosts;
        let bodies =
            p.x.iter()
                .zip(&p.radius)
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, b)| b)
                .chain(gh.x.iter().zip(&gh.radius));
        let mut overlap: f64 = 0.0;
        for (xj, &rj) in bodies {
            if rj > 0.0 {
                overlap = overlap.max(r + rj - (x - xj).norm());
            }
        }
        self.wall_hits(k, &[x], |_, _, hits| {
            for h in hits {
                overlap = overlap.max(r - h.dist);
            }
        });
        r - overlap
    }

    /// The elastic energy the contacts of particle `k` give up in the next half step (J):
    /// `Σ U(δ) − U(δ')` over its contacts with particles (ghosts included) and walls, δ'
    /// the overlap with every particle moved on by `(dt/2) v` (the walls held), U Hertz's
    /// `8/15 Y* sqrt(R*) δ^(5/2)` (the normal law of the breakage). This is, to first order
    /// in dt, the work of the contacts' elastic normal forces in the next first half-kick.
    fn half_step_release(&self, k: usize) -> f64 {
        let p = &self.particles;
        let h = 0.5 * self.ctx.dt;
        let (x, v, r) = (p.x[k], p.v[k], p.radius[k]);
        let ahead = x + v * h;
        let energy = |pc, delta: f64, r_star| {
            if delta > 0.0 {
                HertzFragmentation.stored_energy(pc, delta, r_star, 0.0)
            } else {
                0.0
            }
        };
        let gh = &self.nl.ghosts;
        let bodies = (0..p.len())
            .filter(|&j| j != k)
            .map(|j| (p.x[j], p.v[j], p.radius[j], p.material[j]))
            .chain((0..gh.x.len()).map(|j| (gh.x[j], gh.v[j], gh.radius[j], gh.material[j])));
        let mut release = 0.0;
        for (xj, vj, rj, mj) in bodies {
            if rj <= 0.0 || (x - xj).norm() >= r + rj {
                continue;
            }
            let pc = self.ctx.pair(p.material[k], mj);
            let r_star = r * rj / (r + rj);
            let now = r + rj - (x - xj).norm();
            let later = r + rj - (ahead - xj - vj * h).norm();
            release += energy(pc, now, r_star) - energy(pc, later, r_star);
        }
        self.wall_hits(k, &[x, ahead], |mesh, c, hits| {
            let pc = self.ctx.pair(p.material[k], mesh.material);
            let sign = if c == 0 { 1.0 } else { -1.0 };
            release += sign
                * hits
                    .iter()
                    .map(|hit| energy(pc, r - hit.dist, r))
                    .sum::<f64>();
        });
        release
    }

    /// Some broken particle waits with a free radius of at least [`MIN_FREE`] of its
    /// radius: the next step starts with a build that replaces it.
    pub(crate) fn breakage_ready(&self) -> bool {
        self.breakage.pending.iter().any(|&id| {
            self.index_of(id).is_some_and(|k| {
                let r = self.particles.radius[k];
                r > 0.0 && self.free_radius(k) >= MIN_FREE * r
            })
        })
    }

    /// Replace the broken particles waiting for this build by their fragments (resolved
    /// mode), between two whole steps, before the build sorts the particles: each parent
    /// is recorded in `removed` (as broken) and made inert, its fragments appended with
    /// new ids. A parent whose free radius is below [`MIN_FREE`] of its radius waits for a
    /// later build. Returns the elastic energy before the replacement (J), for the build
    /// to complete the breakage energy with what the parents' contacts held; `None` if
    /// nothing was replaced.
    ///
    ///
    /// The state of a whole step is that of the leapfrog: the heat of the step counts the
    /// damping of its force over the half step to come, and the fragments take the
    /// parent's force and torque of the step (shares, so that momentum and angular momentum
    /// stay those of the parent and its partners) in the next first half-kick. The elastic
    /// part of that last half-kick gives back to the fragments what the parent's contacts
    /// release in the half step, [`Simulation::half_step_release`]: it comes out of the
    /// breakage energy, which thus counts the contacts' elastic energy at the half step.
    pub(crate) fn replace_broken(&mut self) -> Option<f64> {
        if self.breakage.pending.is_empty() {
            return None;
        }
        let elastic = self.elastic_energy();
        let mut waiting = Vec::new();
        let mut replaced = false;
        for id in std::mem::take(&mut self.breakage.pending) {
            let Some(k) = self.index_of(id) else { continue };
            if self.particles.radius[k] <= 0.0 {
                continue;
            }
            let free = self.free_radius(k);
            if free < MIN_FREE * self.particles.radius[k] {
                waiting.push(id);
                continue;
            }
            let release = self.half_step_release(k);
            let p = &mut self.particles;
            let t10 = p.breakage.as_ref().map_or(0.0, |b| b[k].t10);
            let (x, v) = (p.x[k], p.v[k]);
            let (frags, dke) = fragments(t10, free, p.mass[k], p.inertia[k], v, p.omega[k]);
            self.removed.push(Removed {
                id,
                time: self.time,
                step: self.step,
                x,
                v,
                mass: p.mass[k],
                broken: true,
            });
            let share = 1.0 / frags.len() as f64;
            for f in &frags {
                let n = p.push_share(k, share);
                p.id[n] = self.breakage.next_id;
                self.breakage.next_id += 1;
                p.x[n] = x + f.offset;
                p.v[n] = f.v;
                p.omega[n] = f.omega;
                p.radius[n] = f.radius;
                p.mass[n] = f.mass;
                p.inertia[n] = f.inertia;
                p.inv_mass[n] = 1.0 / f.mass;
                p.inv_inertia[n] = 1.0 / f.inertia;
            }
            p.radius[k] = 0.0;
            self.breakage.fragments += frags.len() as u64;
            self.breakage.energy -= dke + release;
            replaced = true;
        }
        self.breakage.pending = waiting;
        replaced.then_some(elastic)
    }
}
