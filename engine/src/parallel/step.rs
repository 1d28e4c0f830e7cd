//! The time step on one rank of several: what [`Simulation`] does besides the step of one
//! process when it runs on a [`Comm`] of more than one rank.
//!
//! - Set-up ([`Simulation::new_on`]): every rank builds the same scene; rank 0 starts
//!   with all its particles, the others with none, and the first neighbour build shares
//!   them out.
//! - A neighbour build ([`Simulation::build_on`]), when any rank wants one: the particles
//!   that left the domain dropped, the slabs cut by the particle count of all ranks
//!   ([`cut`]), the particles that changed slab sent to their new rank with their
//!   contacts' history ([`migrate`]), the ghosts exchanged ([`Domain::build`]) and the
//!   list built over this rank's particles and the ghosts
//!   ([`NeighborList::build_remote`]).
//! - Every step: the ghosts refreshed from their owners before the force pass, in the
//!   exchange that also agrees the checks of the step's start and the build decision
//!   (`Simulation::agree_refresh`: one collective call for a step without a build or
//!   surface heating), and, with surface heating, their end-of-step velocities before the
//!   heat pass. A pair across a
//!   cut is evaluated by both of its ranks, each keeping its own particle's force, torque
//!   and heat; nothing is sent back. Each rank computes its own particles' wall contacts
//!   against the replicated meshes; what they gave the triangles in the step is summed
//!   over the ranks in rank order, so every rank holds the same wall field.
//! - Errors: a rank that fails tells the others at the next check of the step, and all
//!   of them stop there with the failing rank's message.
//!
//! With one rank ([`super::comm::Single`]) none of this runs.

use super::comm::f64_bytes;
use super::comm::{all_f64, any, Comm};
use super::decomp::{work_weight, DecompError};
use super::exchange::{
    cut, empty_like, gather, gather_frame, migrate, records, to_root, Domain, FrameFields,
};
use crate::contact::history::{ContactHistory, HistoryMismatch};
use crate::contact::wall_stage::{add_wall_shares, WallShare};
use crate::error::{Error, Result};
use crate::heat::HeatTally;
use crate::neighbor::ghost::Grid;
use crate::neighbor::{spatial_order, Across, NeighborList};
use crate::output::csv::probe_rows;
use crate::setup::Scene;
use crate::sim::{Removed, SimState, Simulation};
use std::collections::HashMap;
use std::time::Instant;

/// Why a run cannot go on across ranks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AcrossError {
    /// The case asks for an effect that the step across ranks does not carry yet.
    #[error("the case uses {what}, which runs on one rank only: run it without mpirun, or with `mpirun -np 1`")]
    Unsupported {
        /// The effect, as the case names it.
        what: &'static str,
    },
    /// The domain cannot be cut into the ranks.
    #[error(transparent)]
    Decomp(#[from] DecompError),
    /// The checkpointed state does not fit the case (found by rank 0, which reads it).
    #[error(transparent)]
    State(crate::sim::StateMismatch),
    /// Rank 0 could not continue from the checkpoint (what it found is its error).
    #[error("rank 0 could not continue the run from its checkpoint")]
    StateOnRankZero,
    /// The contact history sent with migrating particles does not fit the contact laws
    /// (a rank of another run, or a damaged message).
    #[error("the contact history received from another rank does not fit the case: {0}")]
    History(HistoryMismatch),
    /// A message from another rank could not be read (a rank of another build, or a
    /// damaged message).
    #[error("the {what} sent by rank {rank} could not be read: {fault}")]
    Message {
        /// The rank that sent it.
        rank: usize,
        /// What it holds.
        what: &'static str,
        /// What is wrong with it.
        fault: Fault,
    },
    /// Another rank failed where this one did not (rank 0 prints the failing rank's
    /// message).
    #[error("{message} (on rank {rank})")]
    OnRank {
        /// The first rank that failed.
        rank: usize,
        /// Its error, as it printed it.
        message: String,
    },
}

impl AcrossError {
    /// Whether this rank alone found the error: a message from another rank that it could
    /// not read. The other ranks do not know of it and wait for this one at their next
    /// collective call, so the run must be ended on all ranks at once (with MPI,
    /// `MPI_Abort`), not returned from on this one.
    pub fn unshared(&self) -> bool {
        matches!(self, AcrossError::Message { .. } | AcrossError::History(_))
    }
}

/// What is wrong with a message from another rank ([`AcrossError::Message`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Fault {
    /// Its bytes are not what postcard wrote.
    #[error(transparent)]
    Postcard(#[from] postcard::Error),
    /// Its length is not that of whole records.
    #[error("{bytes} bytes are not a whole number of records of {record} bytes")]
    Length {
        /// The message's length.
        bytes: usize,
        /// A record's length.
        record: usize,
    },
    /// It names a triangle the case does not have.
    #[error("it names triangle {tri} of mesh {mesh}, which the case does not have")]
    Triangle {
        /// The mesh's index.
        mesh: u16,
        /// The triangle's index.
        tri: u32,
    },
    /// It holds another number of records than this rank expects.
    #[error("{got} records where {want} were expected")]
    Count {
        /// The records it holds.
        got: usize,
        /// The records this rank expects.
        want: usize,
    },
}

/// The work weights ([`work_weight`]) of the particles at the indices `kept` (`was`: a
/// kept particle's index by its id), in that order: their wall candidates in the list
/// `nl` of the last build (none before a first list) and the pair contacts of `hist`
/// they are a body of, and their wall contacts in `hist`.
fn weights(
    nl: &NeighborList,
    kept: &[u32],
    was: &HashMap<u64, u32>,
    hist: &ContactHistory,
) -> Vec<u64> {
    let len = kept.iter().max().map_or(0, |&k| k as usize + 1);
    let (mut contacts, mut walls) = (vec![0usize; len], vec![0usize; len]);
    for id in hist.pairs.ids.iter().flatten() {
        if let Some(&k) = was.get(id) {
            contacts[k as usize] += 1;
        }
    }
    for key in &hist.walls.keys {
        if let Some(&k) = was.get(&key.0) {
            walls[k as usize] += 1;
        }
    }
    let listed = |k: usize| match (nl.wall_start.get(k), nl.wall_start.get(k + 1)) {
        (Some(&a), Some(&b)) => b.saturating_sub(a) as usize,
        _ => 0,
    };
    kept.iter()
        .map(|&k| {
            let k = k as usize;
            work_weight(listed(k), walls[k], contacts[k])
        })
        .collect()
}

/// `v` as postcard writes it (plain numbers, which always serialise).
fn to_bytes<T: serde::Serialize>(v: &T) -> Vec<u8> {
    postcard::to_stdvec(v).expect("plain numbers serialise")
}

/// The value postcard wrote into `b`, sent by rank `rank` as `what`.
pub(crate) fn read<T: serde::de::DeserializeOwned>(
    b: &[u8],
    rank: usize,
    what: &'static str,
) -> std::result::Result<T, AcrossError> {
    postcard::from_bytes(b).map_err(|e| AcrossError::Message {
        rank,
        what,
        fault: Fault::Postcard(e),
    })
}

impl Simulation {
    /// [`Simulation::new`] on this rank of `c`: every rank calls it with the same scene;
    /// on one rank it is [`Simulation::new`]. Effects that do not run across ranks yet
    /// (periodic axes, resolved breakage or fragmentation, attrition, powder compaction, a
    /// sub-stepped thermal update) are refused with [`AcrossError::Unsupported`], as is a
    /// domain that cannot be cut into the ranks.
    pub fn new_on(c: &dyn Comm, scene: &Scene) -> Result<Simulation> {
        if c.ranks().size == 1 {
            return Ok(Simulation::new(scene));
        }
        let particles = if c.ranks().rank == 0 {
            scene.particles.clone()
        } else {
            empty_like(&scene.particles)
        };
        let mut sim = Simulation::set_up(scene, particles);
        // the cell of the grid from the largest radius of all (rank 0's particles)
        sim.cell = super::comm::max(c, sim.cell);
        sim.refuse_across()?;
        sim.build_on(c, false)?;
        Ok(sim)
    }

    /// [`Simulation::from_state`] on this rank of `c`: `st` is the whole state (as
    /// [`Simulation::state_on`] gives it, written by any number of ranks) on rank 0 and
    /// `None` on the others; the first build shares the particles out. On one rank it is
    /// [`Simulation::from_state`].
    pub fn from_state_on(c: &dyn Comm, scene: &Scene, st: Option<SimState>) -> Result<Simulation> {
        let mine = st.map(|st| Simulation::from_state(scene, st));
        if c.ranks().size == 1 {
            return match mine {
                Some(sim) => sim.map_err(|m| AcrossError::State(m).into()),
                None => Err(AcrossError::StateOnRankZero.into()),
            };
        }
        let failed = mine.as_ref().is_some_and(|r| r.is_err());
        if any(c, failed) {
            return Err(match mine {
                Some(Err(m)) => AcrossError::State(m),
                _ => AcrossError::StateOnRankZero,
            }
            .into());
        }
        let mut sim = match mine {
            Some(r) => r.map_err(AcrossError::State)?,
            None => Simulation::set_up(scene, empty_like(&scene.particles)),
        };
        // rank 0's time, step, build count and wall fields on every rank (the last two
        // were the same on every rank of the run that wrote the state)
        let mut head = vec![sim.time, sim.step as f64, sim.nl.builds as f64, sim.cell];
        head.extend(sim.wall_fields());
        let head = &all_f64(c, &head)[0];
        (sim.time, sim.step, sim.nl.builds) = (head[0], head[1] as u64, head[2] as u64);
        sim.cell = head[3];
        sim.set_wall_fields(&head[4..]);
        let removed: Vec<bool> = sim.meshes.iter().map(|m| m.removed).collect();
        let removed = all_f64(
            c,
            &removed.iter().map(|&r| r as u8 as f64).collect::<Vec<_>>(),
        );
        for (m, r) in sim.meshes.iter_mut().zip(&removed[0]) {
            m.removed = *r != 0.0;
        }
        sim.update_meshes();
        sim.refuse_across()?;
        sim.build_on(c, false)?;
        Ok(sim)
    }

    /// The effects that run on one rank only, refused on several.
    fn refuse_across(&self) -> std::result::Result<(), AcrossError> {
        let what = if self.periodic.is_on() {
            Some("simulation.periodic")
        } else if self.fragmentation.is_some() {
            Some("normal = \"hertz/fragmentation/bruchmueller\"")
        } else if self.attrition.is_some() {
            Some("tangential = \"history/attrition\"")
        } else if self.ctx.powder.is_some() {
            Some("tangential = \"history/powder\"")
        } else if self.thermal_substeps > 1 {
            Some("a thermal update sub-stepped within the time step (heat transfer faster than the time step)")
        } else {
            None
        };
        match what {
            Some(what) => Err(AcrossError::Unsupported { what }),
            None => Ok(()),
        }
    }

    /// A neighbour build on this rank of `c`: [`Simulation::rebuild`] on one rank (with the
    /// replacement of broken particles if `replace`); on several, the build of the module
    /// documentation (drop, cut, migrate, ghosts, list).
    pub(crate) fn build_on(&mut self, c: &dyn Comm, replace: bool) -> Result<()> {
        if c.ranks().size == 1 {
            self.build(replace);
            return Ok(());
        }
        self.build_across(c).map_err(Error::from)
    }

    fn build_across(&mut self, c: &dyn Comm) -> std::result::Result<(), AcrossError> {
        let t0 = Instant::now();
        self.retire_leavers();
        // the live contacts by ids, taken before the particles move
        let ids = &self.particles.id;
        let hist = ContactHistory {
            pairs: self.pp.export(&self.nl, ids),
            walls: self.wall.export(ids),
        };
        // the particles still in the domain, and where each was (for the wall stage's
        // record of the step's contacts)
        let p = &mut self.particles;
        let kept: Vec<u32> = (0..p.len() as u32)
            .filter(|&k| p.radius[k as usize] > 0.0)
            .collect();
        let was: HashMap<u64, u32> = kept.iter().map(|&k| (p.id[k as usize], k)).collect();
        let w = weights(&self.nl, &kept, &was, &hist);
        p.permute(&kept);
        let (lo, hi) = (self.domain_min, self.domain_max);
        let axis = self.across.as_ref().map(|d| d.slabs.axis);
        let slabs = cut(c, &p.x, &w, &lo, &hi, self.cell, axis)?;
        let hist = migrate(c, &slabs, p, &hist)?;
        // this rank's particles in spatial order
        let order = spatial_order(&p.x, &p.id, &vec![true; p.len()], &lo, self.cell);
        p.permute(&order);
        let from: Vec<u32> =
            p.id.iter()
                .map(|id| was.get(id).copied().unwrap_or(u32::MAX))
                .collect();
        self.wall.permute(&from);
        self.pp.import(&hist.pairs).map_err(AcrossError::History)?;
        self.wall
            .import(&hist.walls)
            .map_err(AcrossError::History)?;
        let d = Domain::build(c, slabs, &self.particles)?;
        let builds = self.nl.builds;
        let grid = Grid {
            origin: &lo,
            h: self.cell,
            skin: self.skin,
        };
        let across = Across {
            slabs: &d.slabs,
            rank: c.ranks().rank,
            remote: &d.remote,
        };
        let p = &self.particles;
        self.nl =
            NeighborList::build_remote(&p.x, &p.radius, &grid, &self.meshes, self.time, &across);
        self.nl.builds = builds + 1;
        // the pairs' states by ids, the ghosts' ids after the rank's own
        let mut all_ids = p.id.clone();
        all_ids.extend_from_slice(&self.nl.ghosts.id);
        self.pp.restore(&self.nl, &all_ids);
        self.wall.restore(&self.particles.id);
        self.across = Some(d);
        self.retired = 0;
        self.times.neighbor += t0.elapsed();
        Ok(())
    }

    /// Whether `mine` holds on any rank (`mine` itself on one).
    pub(crate) fn any_rank(&self, c: &dyn Comm, mine: bool) -> bool {
        if self.across.is_none() {
            return mine;
        }
        any(c, mine)
    }

    /// `r` on one rank; on several, an error on any rank is an error on all: the failing
    /// rank's own, the others the message of the first failing rank. One byte per rank
    /// travels (whether it failed); the messages only when one did.
    pub(crate) fn agree(&self, c: &dyn Comm, r: Result<()>) -> Result<()> {
        self.agree_any(c, r, false).map(|_| ())
    }

    /// [`Simulation::agree`] of `r` and [`Simulation::any_rank`] of `mine` in one
    /// exchange of two bytes per rank: whether `mine` holds on any rank, once no rank
    /// failed.
    pub(crate) fn agree_any(&self, c: &dyn Comm, r: Result<()>, mine: bool) -> Result<bool> {
        if self.across.is_none() {
            return r.map(|_| mine);
        }
        let flags = c.all_gather_sized(vec![r.is_err() as u8, mine as u8]);
        let set = |f: &Vec<u8>, k: usize| f.get(k).is_some_and(|&b| b != 0);
        if flags.iter().any(|f| set(f, 0)) {
            self.messages(c, r)?;
        }
        Ok(flags.iter().any(|f| set(f, 1)))
    }

    /// [`Simulation::agree_any`] of `r` and `mine` sent with the ghosts' refresh of the
    /// step, in its one exchange (on one rank `r` and `mine` as they are): after it the
    /// ghosts hold the state the force pass reads, unless a build follows (which sends
    /// the ghosts whole).
    pub(crate) fn agree_refresh(
        &mut self,
        c: &dyn Comm,
        r: Result<()>,
        mine: bool,
    ) -> Result<bool> {
        let Some(d) = self.across.as_mut() else {
            return r.map(|_| mine);
        };
        let heads = d.refresh_with(c, &self.particles, &[r.is_err() as u8, mine as u8])?;
        let set = |f: &Vec<u8>, k: usize| f.get(k).is_some_and(|&b| b != 0);
        if heads.iter().any(|f| set(f, 0)) {
            self.messages(c, r)?;
        }
        Ok(heads.iter().any(|f| set(f, 1)))
    }

    /// The errors of the ranks, each rank's message to all: the failing rank's own error,
    /// the others the message of the first failing rank.
    fn messages(&self, c: &dyn Comm, r: Result<()>) -> Result<()> {
        let text = match &r {
            Ok(()) => String::new(),
            Err(Error::Stopped { message, .. }) => message.clone(),
            Err(e) => e.to_string(),
        };
        let all = c.all_gather(text.into_bytes());
        r?;
        match all.iter().enumerate().find(|(_, m)| !m.is_empty()) {
            None => Ok(()),
            Some((rank, m)) => {
                Err(self.stopped(format!("{} (on rank {rank})", String::from_utf8_lossy(m))))
            }
        }
    }

    /// The walls' side of the step's heat on this rank's contacts, gathered from all
    /// ranks and added to the triangles' accumulators in (mesh, triangle, particle id)
    /// order, as one process adds them ([`add_wall_shares`]): the field all ranks share,
    /// bit for bit the single process's; then the walls' temperature update (unless
    /// `update` is false: sub-stepped). Shares that cannot be read are
    /// [`AcrossError::Message`].
    pub(crate) fn wall_side_across(
        &mut self,
        c: &dyn Comm,
        update: bool,
    ) -> std::result::Result<(), AcrossError> {
        let mut mine = self
            .wall
            .wall_shares(&self.ctx, &self.meshes, &mut self.tally);
        // only the meshes with a temperature field take shares (the same on every rank:
        // the meshes are replicated); without one nothing travels
        let tracked: Vec<bool> = self.meshes.iter().map(|m| m.thermal.is_some()).collect();
        if tracked.contains(&true) {
            mine.retain(|s| tracked[s.mesh as usize]);
            let mut all: Vec<WallShare> = Vec::new();
            for (rank, b) in c.all_gather(to_bytes(&mine)).iter().enumerate() {
                let got = read::<Vec<WallShare>>(b, rank, "wall shares")?;
                let fits = |s: &WallShare| {
                    let m = self.meshes.get(s.mesh as usize);
                    m.is_some_and(|m| (s.tri as usize) < m.triangle_count())
                };
                if let Some(s) = got.iter().find(|s| !fits(s)) {
                    let (mesh, tri) = (s.mesh, s.tri);
                    let fault = Fault::Triangle { mesh, tri };
                    return Err(AcrossError::Message {
                        rank,
                        what: "wall shares",
                        fault,
                    });
                }
                all.extend(got);
            }
            add_wall_shares(&mut self.meshes, &mut all, true);
        }
        if update {
            let dt = self.ctx.dt;
            for m in self.meshes.iter_mut() {
                m.update_temperature(dt);
            }
        }
        Ok(())
    }

    /// The walls' accumulators, mesh by mesh: per triangle the heat received per mode,
    /// conducted, received in the step and since the last frame.
    fn wall_fields(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for t in self.meshes.iter().filter_map(|m| m.thermal.as_ref()) {
            v.extend(t.heat_received.iter().flatten());
            v.extend_from_slice(&t.conduction);
            v.extend_from_slice(&t.step_in);
            v.extend_from_slice(&t.since_frame);
            v.extend_from_slice(&t.temperature);
            v.extend_from_slice(&t.vertex_temperature);
            v.push(t.outside_heat);
        }
        v
    }

    /// The accumulators of [`Simulation::wall_fields`] set from `v`.
    fn set_wall_fields(&mut self, v: &[f64]) {
        let mut at = 0;
        let mut next = |n: usize| {
            let s = &v[at..at + n];
            at += n;
            s
        };
        for t in self.meshes.iter_mut().filter_map(|m| m.thermal.as_mut()) {
            let nt = t.conduction.len();
            for (h, s) in t.heat_received.iter_mut().zip(next(3 * nt).chunks_exact(3)) {
                h.copy_from_slice(s);
            }
            t.conduction.copy_from_slice(next(nt));
            t.step_in.copy_from_slice(next(nt));
            t.since_frame.copy_from_slice(next(nt));
            t.temperature.copy_from_slice(next(nt));
            let nv = t.vertex_temperature.len();
            t.vertex_temperature.copy_from_slice(next(nv));
            t.outside_heat = next(1)[0];
        }
    }

    /// The loads on the meshes of the recorded step summed over the ranks (in rank
    /// order), the same on every rank.
    pub(crate) fn sum_loads(&mut self, c: &dyn Comm) {
        if self.across.is_none() {
            return;
        }
        let mut mine = Vec::new();
        for l in &self.loads.meshes {
            mine.extend_from_slice(l.force.as_slice());
            mine.extend([l.torque, l.power]);
            mine.extend_from_slice(&l.triangle);
        }
        let ranks = all_f64(c, &mine);
        let mut sum = vec![0.0; mine.len()];
        for r in &ranks {
            for (s, a) in sum.iter_mut().zip(r) {
                *s += a;
            }
        }
        let mut at = 0;
        for l in &mut self.loads.meshes {
            l.force = crate::laws::V3::new(sum[at], sum[at + 1], sum[at + 2]);
            (l.torque, l.power) = (sum[at + 3], sum[at + 4]);
            at += 5;
            let nt = l.triangle.len();
            l.triangle.copy_from_slice(&sum[at..at + nt]);
            at += nt;
        }
    }

    /// [`Simulation::drop_retired`] on this rank of `c`: a build on all ranks if any rank
    /// holds a particle that left the domain.
    pub fn drop_retired_on(&mut self, c: &dyn Comm) -> Result<()> {
        if self.any_rank(c, self.retired > 0) {
            self.build_on(c, true)?;
        }
        Ok(())
    }

    /// A status quantity ([`Simulation::quantity`]) of the whole run, on every rank:
    /// sums over the particles and the contacts added over the ranks, the largest
    /// temperature of all, the mean over all particles; the time, the step and the walls'
    /// quantities (the same on every rank) as they are.
    pub fn quantity_on(&self, c: &dyn Comm, name: &str) -> Option<f64> {
        // unknown, or without heat transfer, on every rank alike
        let mine = self.quantity(name)?;
        let local = matches!(name, "time" | "step" | "wall_heat") || name.starts_with("mesh:");
        if self.across.is_none() || local {
            return Some(mine);
        }
        let th = self.particles.thermal.as_ref();
        let (v, n) = match name {
            "mean_temperature" => {
                let t = th.map(|t| &t.temperature);
                (
                    t.map_or(0.0, |t| t.iter().sum()),
                    self.particles.len() as f64,
                )
            }
            _ => (mine, 0.0),
        };
        let all = all_f64(c, &[v, n]);
        Some(match name {
            "max_temperature" => all.iter().map(|r| r[0]).fold(f64::NEG_INFINITY, f64::max),
            "mean_temperature" => {
                let n: f64 = all.iter().map(|r| r[1]).sum();
                if n == 0.0 {
                    f64::NAN
                } else {
                    all.iter().map(|r| r[0]).sum::<f64>() / n
                }
            }
            _ => all.iter().map(|r| r[0]).sum(),
        })
    }

    /// The whole state on rank 0 (`None` on the others): every rank's particles and
    /// contacts, the removed particles of all ranks (by step, then id), the tallies summed
    /// over the ranks. A checkpoint of it continues on any number of ranks
    /// ([`Simulation::from_state_on`]). On one rank it is [`Simulation::state`]. Fails
    /// with [`AcrossError::Message`] if what a rank sent cannot be read.
    pub fn state_on(&self, c: &dyn Comm) -> std::result::Result<Option<SimState>, AcrossError> {
        let mut st = self.state();
        if self.across.is_none() {
            return Ok(Some(st));
        }
        let (own, contacts) = (
            std::mem::take(&mut st.particles),
            std::mem::take(&mut st.contacts),
        );
        let whole = gather(c, own, contacts)?;
        // the positions of the last build, in the gathered order (rank order)
        let x_build: Vec<f64> = st.x_build.iter().flat_map(|x| x.iter().copied()).collect();
        let x_build = to_root(c, f64_bytes(&x_build));
        let removed = to_root(c, to_bytes(&st.removed));
        let mine = totals(&st);
        let sums = to_root(c, f64_bytes(&mine));
        let (Some((mut p, h)), Some(x_build), Some(removed), Some(sums)) =
            (whole, x_build, removed, sums)
        else {
            return Ok(None);
        };
        let mut xb: Vec<crate::laws::V3> = Vec::with_capacity(p.len());
        for (rank, b) in x_build.iter().enumerate() {
            let v = records(b, 3, rank, "positions of the last build")?;
            xb.extend(v.chunks_exact(3).map(crate::laws::V3::from_column_slice));
        }
        if xb.len() != p.len() {
            return Err(AcrossError::Message {
                rank: 0,
                what: "positions of the last build",
                fault: Fault::Count {
                    got: xb.len(),
                    want: p.len(),
                },
            });
        }
        // the order of one process: the spatial order of the last build (all ranks build
        // at the same steps), so that the list a restart builds from `x_build` is the one
        // of the run
        let order = spatial_order(
            &xb,
            &p.id,
            &vec![true; p.len()],
            &self.domain_min,
            self.cell,
        );
        p.permute(&order);
        xb = order.iter().map(|&k| xb[k as usize]).collect();
        st.particles = p;
        st.contacts = h;
        st.x_build = xb;
        let mut all: Vec<Removed> = Vec::new();
        for (rank, b) in removed.iter().enumerate() {
            all.extend(read::<Vec<Removed>>(b, rank, "removed particles")?);
        }
        all.sort_by_key(|r| (r.step, r.id));
        st.removed = all;
        let mut sum = vec![0.0; mine.len()];
        for (rank, b) in sums.iter().enumerate() {
            let r = records(b, mine.len(), rank, "totals")?;
            if r.len() != mine.len() {
                return Err(AcrossError::Message {
                    rank,
                    what: "totals",
                    fault: Fault::Count {
                        got: r.len() / mine.len(),
                        want: 1,
                    },
                });
            }
            for (s, a) in sum.iter_mut().zip(&r) {
                *s += a;
            }
        }
        set_totals(&mut st, &sum);
        Ok(Some(st))
    }
}

/// What a status row needs of the whole run besides its quantities, on rank 0
/// ([`Simulation::status_on`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StatusParts {
    /// The particles in the domain on all ranks.
    pub particles: usize,
    /// The rows of `probes.csv` for the probed ids in the domain, in the order of the ids.
    pub probes: Vec<String>,
    /// The particles removed on all ranks since the last call, by step, then id.
    pub removed: Vec<Removed>,
}

/// A rank's part of [`StatusParts`]: its particle count, its probes' rows with their
/// places in the list of probed ids, its newly removed particles.
#[derive(serde::Serialize, serde::Deserialize)]
struct StatusPart {
    particles: u64,
    probes: Vec<(u32, String)>,
    removed: Vec<Removed>,
}

impl Simulation {
    /// The particle fields of a frame of the whole run on rank 0 (`None` on the others),
    /// in the order of one process: only those fields are gathered
    /// ([`gather_frame`]).
    pub fn frame_on(&self, c: &dyn Comm) -> std::result::Result<Option<FrameFields>, AcrossError> {
        gather_frame(
            c,
            &self.particles,
            &self.nl.x_build,
            &self.domain_min,
            self.cell,
        )
    }

    /// The parts of a status row that are not summed quantities, on rank 0 (`None` on the
    /// others): the particle count, the rows of the probed ids `probes` (each computed by
    /// the rank that holds the particle: the single process's numbers) and the particles
    /// removed since this rank's first `removed_from` (those it sent before). Only these
    /// travel; what a rank sent that cannot be read is [`AcrossError::Message`].
    pub fn status_on(
        &self,
        c: &dyn Comm,
        probes: &[u64],
        removed_from: usize,
    ) -> std::result::Result<Option<StatusParts>, AcrossError> {
        let p = &self.particles;
        let mut rows = Vec::new();
        for (i, &id) in probes.iter().enumerate() {
            rows.extend(
                probe_rows(p, self.time, &[id])
                    .into_iter()
                    .map(|r| (i as u32, r)),
            );
        }
        let mine = StatusPart {
            particles: p.len() as u64,
            probes: rows,
            removed: self.removed[removed_from.min(self.removed.len())..].to_vec(),
        };
        let Some(got) = to_root(c, to_bytes(&mine)) else {
            return Ok(None);
        };
        let mut all = StatusParts::default();
        let mut rows = Vec::new();
        for (rank, b) in got.iter().enumerate() {
            let part: StatusPart = read(b, rank, "status row's parts")?;
            all.particles += part.particles as usize;
            rows.extend(part.probes);
            all.removed.extend(part.removed);
        }
        rows.sort_by_key(|r| r.0);
        all.probes = rows.into_iter().map(|r| r.1).collect();
        all.removed.sort_by_key(|r| (r.step, r.id));
        Ok(Some(all))
    }
}

/// The running totals of a state that are sums over particles and contacts.
fn totals(st: &SimState) -> Vec<f64> {
    let t = &st.tally;
    let mut v = Vec::new();
    v.extend_from_slice(&t.particle_columns);
    v.extend_from_slice(&t.wall_modes);
    v.push(t.wall_conduction_to_particles);
    v.extend_from_slice(&t.rolling);
    v.extend([st.stiffness_work, st.rolling_dissipation]);
    v.extend([st.attrition_removed, st.attrition_energy]);
    v
}

/// The totals of [`totals`] set from `v`.
fn set_totals(st: &mut SimState, v: &[f64]) {
    let mut t = HeatTally::default();
    t.particle_columns.copy_from_slice(&v[0..6]);
    t.wall_modes.copy_from_slice(&v[6..9]);
    t.wall_conduction_to_particles = v[9];
    t.rolling.copy_from_slice(&v[10..13]);
    st.tally = t;
    (st.stiffness_work, st.rolling_dissipation) = (v[13], v[14]);
    (st.attrition_removed, st.attrition_energy) = (v[15], v[16]);
}
