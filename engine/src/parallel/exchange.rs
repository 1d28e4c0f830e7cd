//! What the ranks of a run exchange, over a [`Comm`]: at a neighbour build the slabs cut
//! by the particle count of all ranks ([`cut`]), the particles that changed slab sent to
//! their new owner with their contacts' history ([`migrate`]) and the ghosts each rank
//! needs from its neighbouring slabs ([`Domain::build`]); at every step the ghosts' state
//! refreshed from their owners ([`Domain::refresh`]); sums that must not depend on the
//! decomposition ([`sum_by_key`]); and the whole state gathered on rank 0 for the outputs
//! and the checkpoint ([`gather`]).
//!
//! With one rank ([`super::comm::Single`]) every function hands the state back as it is:
//! no particle is copied and no byte is sent.

use super::comm::{bytes_f64, f64_bytes, Comm};
use super::decomp::{append, history_of, merge_history, DecompError, Packet, PacketRef, Slabs};
use super::step::{AcrossError, Fault};
use crate::contact::history::ContactHistory;
use crate::laws::V3;
use crate::neighbor::spatial_order;
use crate::output::ParticleFrame;
use crate::particles::Particles;
use std::collections::HashSet;

/// The slabs of all ranks' particles at `x` with their work weights `w`, the same on
/// every rank: each rank's positions and weights are
/// gathered in rank order and cut by [`Slabs::balance_work`] (from the axis `current` of
/// the last build), which sorts them, so the cuts do not depend on which rank held which
/// particle. A domain that cannot be cut into the ranks is refused on every rank.
pub fn cut(
    c: &dyn Comm,
    x: &[V3],
    w: &[u64],
    lo: &V3,
    hi: &V3,
    reach: f64,
    current: Option<usize>,
) -> Result<Slabs, DecompError> {
    let size = c.ranks().size;
    if size == 1 {
        return Slabs::balance(&[], &[], lo, hi, 1, reach);
    }
    // a weight is a small integer: exact as an f64
    let mine: Vec<f64> = x
        .iter()
        .zip(w)
        .flat_map(|(p, &w)| [p[0], p[1], p[2], w as f64])
        .collect();
    let all = super::comm::all_f64(c, &mine);
    let rec = all.iter().flat_map(|r| r.chunks_exact(4));
    let xs: Vec<V3> = rec.clone().map(|e| V3::new(e[0], e[1], e[2])).collect();
    let ws: Vec<u64> = rec.map(|e| e[3] as u64).collect();
    Slabs::balance_work(&xs, &ws, lo, hi, size, reach, current).map(|(s, _)| s)
}

/// Send each of this rank's particles `p` that `s` gives to another rank there, with the
/// history of its contacts (`h`), and take in the particles sent here: `p` becomes this
/// rank's particles (those it kept, in their order, then those received, in rank order),
/// and the returned history holds every contact of them (a pair entry on both ranks of a
/// pair across a cut, each contact once, sorted by key). A packet that cannot be read is
/// [`AcrossError::Message`].
pub fn migrate(
    c: &dyn Comm,
    s: &Slabs,
    p: &mut Particles,
    h: &ContactHistory,
) -> Result<ContactHistory, AcrossError> {
    let me = c.ranks().rank;
    if c.ranks().size == 1 {
        return Ok(h.clone());
    }
    let mut idx = vec![Vec::new(); s.ranks()];
    for (k, x) in p.x.iter().enumerate() {
        idx[s.rank_of(x)].push(k as u32);
    }
    let out = idx
        .iter()
        .enumerate()
        .map(|(r, i)| {
            if r == me {
                Vec::new()
            } else {
                Packet::of(p, h, i).to_bytes()
            }
        })
        .collect();
    let got = c.exchange(out);
    let kept = Packet::of(p, h, &idx[me]);
    let (mut q, mut hist) = (kept.particles, kept.contacts);
    for (r, b) in got.iter().enumerate() {
        if r == me {
            continue;
        }
        let pk = packet(b, r, "migrating particles")?;
        append(&mut q, pk.particles);
        hist = merge_history(&hist, &pk.contacts);
    }
    let ids: HashSet<u64> = q.id.iter().copied().collect();
    *p = q;
    Ok(history_of(&hist, &ids))
}

/// The packet in the bytes `b` that rank `rank` sent as `what`.
fn packet(b: &[u8], rank: usize, what: &'static str) -> Result<Packet, AcrossError> {
    Packet::from_bytes(b).map_err(|e| AcrossError::Message {
        rank,
        what,
        fault: Fault::Postcard(e),
    })
}

/// Whole records of `w` `f64`s in the bytes `b` that rank `rank` sent as `what`.
pub(crate) fn records(
    b: &[u8],
    w: usize,
    rank: usize,
    what: &'static str,
) -> Result<Vec<f64>, AcrossError> {
    if !b.len().is_multiple_of(8 * w) {
        return Err(AcrossError::Message {
            rank,
            what,
            fault: Fault::Length {
                bytes: b.len(),
                record: 8 * w,
            },
        });
    }
    Ok(bytes_f64(b))
}

/// `mine` sent to rank 0, which gets every rank's in rank order (`None` on the others).
pub fn to_root(c: &dyn Comm, mine: Vec<u8>) -> Option<Vec<Vec<u8>>> {
    let r = c.ranks();
    if r.size == 1 {
        return Some(vec![mine]);
    }
    let mut out = vec![Vec::new(); r.size];
    if r.rank != 0 {
        out[0] = mine;
        c.exchange(out);
        return None;
    }
    // rank 0's own part stays where it is: no copy of it in the exchange's buffers
    let mut got = c.exchange(out);
    got[0] = mine;
    Some(got)
}

/// What a rank keeps between two builds for its ghosts: the slabs, which of its particles
/// each other rank holds as ghosts, and the other ranks' particles it holds (the owners of
/// [`crate::neighbor::ghost::Ghosts::remote`]).
#[derive(Debug, Clone)]
pub struct Domain {
    /// The slabs of the last build.
    pub slabs: Slabs,
    /// Per rank, the indices (increasing) of this rank's particles that rank holds as
    /// ghosts (empty for this rank itself and for slabs out of reach).
    pub sends: Vec<Vec<u32>>,
    /// The other ranks' particles within the reach of this rank's slab: those of the rank
    /// below, then those of the rank above, each in its sender's order.
    pub remote: Particles,
    /// Per rank, how many of `remote` it owns.
    pub from: Vec<usize>,
}

/// No particles, with the optional per-particle fields `p` has (what [`append`] extends).
pub(crate) fn empty_like(p: &Particles) -> Particles {
    Particles {
        thermal: p.thermal.as_ref().map(|_| Default::default()),
        heating: p.heating.as_ref().map(|_| Vec::new()),
        attrition: p.attrition.as_ref().map(|_| Vec::new()),
        compaction: p.compaction.as_ref().map(|_| Vec::new()),
        breakage: p.breakage.as_ref().map(|_| Vec::new()),
        ..Particles::default()
    }
}

/// The `f64`s per ghost of a refresh: position, velocity, angular velocity, radius, and
/// the temperature with heat transfer.
fn stride(thermal: bool) -> usize {
    10 + thermal as usize
}

impl Domain {
    /// The ghosts of this rank's particles `p` after [`migrate`] by the slabs `s`: each of
    /// its particles within the reach of a neighbouring slab is sent there whole (a slab
    /// is at least a reach thick, so only the two neighbours can need it). `p` is in the
    /// order the rank keeps until the next build (its spatial order): `sends` indexes it.
    /// A packet that cannot be read is [`AcrossError::Message`].
    pub fn build(c: &dyn Comm, s: Slabs, p: &Particles) -> Result<Domain, AcrossError> {
        let me = c.ranks().rank;
        if s.ranks() == 1 {
            return Ok(Domain {
                slabs: s,
                sends: vec![Vec::new()],
                remote: empty_like(p),
                from: vec![0],
            });
        }
        let mut sends = vec![Vec::new(); s.ranks()];
        for (k, x) in p.x.iter().enumerate() {
            for r in [me.wrapping_sub(1), me + 1] {
                if r < s.ranks() && s.near(r, x) {
                    sends[r].push(k as u32);
                }
            }
        }
        let mut remote = empty_like(p);
        let none = ContactHistory::default();
        let out = sends
            .iter()
            .map(|i| {
                if i.is_empty() {
                    Vec::new()
                } else {
                    Packet::of(p, &none, i).to_bytes()
                }
            })
            .collect();
        let mut from = vec![0; s.ranks()];
        for (r, b) in c.exchange(out).iter().enumerate() {
            if !b.is_empty() {
                let q = packet(b, r, "ghosts")?.particles;
                from[r] = q.len();
                append(&mut remote, q);
            }
        }
        Ok(Domain {
            slabs: s,
            sends,
            remote,
            from,
        })
    }

    /// The step's refresh of the ghosts' owners from the ranks that own them: position,
    /// velocity, angular velocity, radius (0 once an owner has left the domain) and
    /// temperature, what the force and heat passes read. The ghosts themselves then
    /// gather from `remote` ([`crate::neighbor::ghost::Ghosts::refresh`]). Messages that
    /// are not whole records, or not as many as the build sent, are
    /// [`AcrossError::Message`].
    pub fn refresh(&mut self, c: &dyn Comm, p: &Particles) -> Result<(), AcrossError> {
        self.refresh_with(c, p, &[]).map(|_| ())
    }

    /// [`Domain::refresh`] with the bytes `head` of this rank in front of each of its
    /// messages, to every rank: every rank's `head` (the same length on every rank), in
    /// rank order. The step sends its agreement of the checks and its build decision so,
    /// in the one exchange of the refresh.
    pub fn refresh_with(
        &mut self,
        c: &dyn Comm,
        p: &Particles,
        head: &[u8],
    ) -> Result<Vec<Vec<u8>>, AcrossError> {
        if self.slabs.ranks() == 1 {
            return Ok(vec![head.to_vec()]);
        }
        let w = stride(p.thermal.is_some());
        let out = self
            .sends
            .iter()
            .map(|i| refresh_message(p, i, head))
            .collect();
        // the counts are those of the build: only the bytes travel
        let h = head.len();
        let recv: Vec<usize> = self.from.iter().map(|&n| h + n * w * 8).collect();
        let got = c.exchange_sized(out, &recv);
        let mut all = Vec::with_capacity(got.len());
        let mut heads = Vec::with_capacity(got.len());
        for (r, b) in got.iter().enumerate() {
            let (head, recs) = split_refresh(b, h, w, r)?;
            heads.push(head.to_vec());
            all.push(recs);
        }
        self.take_refresh(&all, w)?;
        Ok(heads)
    }

    /// The ghosts' owners `remote` set from the records `all` of a refresh (`w` `f64`s
    /// each, [`refresh_message`]), one rank's after another: as many as the build sent, or
    /// [`AcrossError::Message`] naming the first rank that sent any.
    fn take_refresh(&mut self, all: &[Vec<f64>], w: usize) -> Result<(), AcrossError> {
        let n: usize = all.iter().map(|v| v.len() / w).sum();
        let q = &mut self.remote;
        if n != q.len() {
            let fault = Fault::Count {
                got: n,
                want: q.len(),
            };
            // the first rank whose message does not fit what it sent at the build
            let rank = (0..all.len()).find(|&r| !all[r].is_empty()).unwrap_or(0);
            return Err(AcrossError::Message {
                rank,
                what: "ghosts' refresh",
                fault,
            });
        }
        let recs = all.iter().flat_map(|v| v.chunks_exact(w));
        for (k, g) in recs.enumerate() {
            q.x[k] = V3::new(g[0], g[1], g[2]);
            q.v[k] = V3::new(g[3], g[4], g[5]);
            q.omega[k] = V3::new(g[6], g[7], g[8]);
            q.radius[k] = g[9];
            if let Some(t) = q.thermal.as_mut() {
                t.temperature[k] = g[10];
            }
        }
        Ok(())
    }
}

/// A rank's refresh message to another: `head`, then the state of its particles `idx` of
/// `p` that the other holds as ghosts ([`stride`] `f64`s each: position, velocity, angular
/// velocity, radius, and the temperature with heat transfer).
fn refresh_message(p: &Particles, idx: &[u32], head: &[u8]) -> Vec<u8> {
    let th = p.thermal.as_ref();
    let mut v: Vec<f64> = Vec::with_capacity(idx.len() * stride(th.is_some()));
    for &k in idx {
        let k = k as usize;
        v.extend_from_slice(p.x[k].as_slice());
        v.extend_from_slice(p.v[k].as_slice());
        v.extend_from_slice(p.omega[k].as_slice());
        v.push(p.radius[k]);
        if let Some(t) = th {
            v.push(t.temperature[k]);
        }
    }
    [head, &f64_bytes(&v)].concat()
}

/// The head (`h` bytes) and the records (`w` `f64`s each) of the refresh message `b` from
/// rank `rank`; [`AcrossError::Message`] if it is shorter than a head or not whole records.
fn split_refresh(
    b: &[u8],
    h: usize,
    w: usize,
    rank: usize,
) -> Result<(&[u8], Vec<f64>), AcrossError> {
    let what = "ghosts' refresh";
    if b.len() < h {
        let fault = Fault::Length {
            bytes: b.len(),
            record: h,
        };
        return Err(AcrossError::Message { rank, what, fault });
    }
    Ok((&b[..h], records(&b[h..], w, rank, what)?))
}

/// The sums per key `0..n` of the contributions `(key, particle id, value)` of all ranks,
/// the same on every rank and for any decomposition: the contributions are gathered and
/// each key's are added from 0 in particle-id order (a particle contributes at most once
/// per key), so the bits do not depend on which rank held which particle, nor on the
/// ranks' memory order. For the per-triangle accumulators (the heat a triangle received
/// in a step, from the particles touching it) and the status sums over particles.
pub fn sum_by_key(c: &dyn Comm, contrib: &[(u32, u64, f64)], n: usize) -> Vec<f64> {
    let mine: Vec<u8> = contrib
        .iter()
        .flat_map(|&(k, id, v)| {
            let mut b = [0u8; 20];
            b[..4].copy_from_slice(&k.to_le_bytes());
            b[4..12].copy_from_slice(&id.to_le_bytes());
            b[12..].copy_from_slice(&v.to_le_bytes());
            b
        })
        .collect();
    let mut all: Vec<(u32, u64, f64)> = if c.ranks().size == 1 {
        contrib.to_vec()
    } else {
        c.all_gather(mine)
            .iter()
            .flat_map(|b| {
                b.chunks_exact(20).map(|e| {
                    let k = u32::from_le_bytes(e[..4].try_into().expect("4 bytes"));
                    let id = u64::from_le_bytes(e[4..12].try_into().expect("8 bytes"));
                    let v = f64::from_le_bytes(e[12..].try_into().expect("8 bytes"));
                    (k, id, v)
                })
            })
            .collect()
    };
    all.sort_unstable_by_key(|e| (e.0, e.1));
    let mut sum = vec![0.0; n];
    for (k, _, v) in all {
        sum[k as usize] += v;
    }
    sum
}

/// All ranks' particles and contact histories on rank 0 (`None` on the others): the
/// particles in rank order, each rank's in its own order, and every contact once, sorted
/// by key. The checkpoint is written from it; it holds the whole state, so a run
/// continues from it on any number of ranks. Each rank's part is taken, not copied: rank
/// 0's becomes the front of the whole, the others' are sent as they are (every contact of
/// a rank's history involves one of its particles) and dropped before the exchange. A
/// packet that cannot be read is [`AcrossError::Message`].
pub fn gather(
    c: &dyn Comm,
    p: Particles,
    h: ContactHistory,
) -> Result<Option<(Particles, ContactHistory)>, AcrossError> {
    let r = c.ranks();
    if r.size == 1 {
        return Ok(Some((p, h)));
    }
    let mine = if r.rank == 0 {
        Vec::new()
    } else {
        PacketRef {
            particles: &p,
            contacts: &h,
        }
        .to_bytes()
    };
    let (mut q, mut hist) = if r.rank == 0 {
        (p, h)
    } else {
        drop((p, h));
        (Particles::default(), ContactHistory::default())
    };
    let Some(got) = to_root(c, mine) else {
        return Ok(None);
    };
    for (r, b) in got.iter().enumerate().skip(1) {
        let pk = packet(b, r, "gathered state")?;
        append(&mut q, pk.particles);
        hist = merge_history(&hist, &pk.contacts);
    }
    Ok(Some((q, hist)))
}

/// The particle fields a frame writes, of all ranks, on rank 0 ([`gather_frame`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameFields {
    /// Particle ids.
    pub id: Vec<u64>,
    /// Centre positions (m).
    pub x: Vec<[f64; 3]>,
    /// Translational velocities (m/s).
    pub v: Vec<[f64; 3]>,
    /// Angular velocities (rad/s).
    pub omega: Vec<[f64; 3]>,
    /// Radii (m).
    pub radius: Vec<f64>,
    /// Temperatures (K), with heat transfer.
    pub temperature: Option<Vec<f64>>,
    /// The six energies of `track_heating` (J).
    pub heating: Option<Vec<[f64; 6]>>,
}

impl FrameFields {
    /// The frame of these particles (the effects that run on one rank only, attrition,
    /// compaction and breakage, have no fields here).
    pub fn frame(&self) -> ParticleFrame<'_> {
        ParticleFrame {
            ids: &self.id,
            position: &self.x,
            velocity: &self.v,
            omega: &self.omega,
            radius: &self.radius,
            temperature: self.temperature.as_deref(),
            surface_heating: self.heating.as_deref(),
            removed_mass_attrition: None,
            compaction: None,
            breakage: None,
        }
    }
}

/// The `f64`s per particle of [`gather_frame`]: the id (its bits), the position at the
/// last build, position, velocity, angular velocity, radius; the temperature with heat
/// transfer; the six energies of `track_heating`.
fn frame_stride(thermal: bool, heating: bool) -> usize {
    14 + thermal as usize + 6 * heating as usize
}

/// The fields a frame writes of all ranks' particles `p` on rank 0 (`None` on the
/// others), in the order one process holds them: the spatial order of the last build
/// (cells of size `h` from `lo` at the positions `x_build` of that build, then ids), the
/// order of the whole state a checkpoint holds. Only those fields travel, as `f64`s.
/// Messages that are not whole records are [`AcrossError::Message`].
pub fn gather_frame(
    c: &dyn Comm,
    p: &Particles,
    x_build: &[V3],
    lo: &V3,
    h: f64,
) -> Result<Option<FrameFields>, AcrossError> {
    let th = p.thermal.as_ref().map(|t| &t.temperature);
    let w = frame_stride(th.is_some(), p.heating.is_some());
    let mut mine = Vec::with_capacity(p.len() * w);
    for k in 0..p.len() {
        mine.push(f64::from_bits(p.id[k]));
        for a in [&x_build[k], &p.x[k], &p.v[k], &p.omega[k]] {
            mine.extend_from_slice(a.as_slice());
        }
        mine.push(p.radius[k]);
        if let Some(t) = th {
            mine.push(t[k]);
        }
        if let Some(e) = &p.heating {
            mine.extend_from_slice(&e[k]);
        }
    }
    let Some(got) = to_root(c, f64_bytes(&mine)) else {
        return Ok(None);
    };
    let mut all = Vec::new();
    for (r, b) in got.iter().enumerate() {
        all.extend(records(b, w, r, "frame's particles")?);
    }
    let recs: Vec<&[f64]> = all.chunks_exact(w).collect();
    let v3 = |g: &[f64], at: usize| [g[at], g[at + 1], g[at + 2]];
    let id: Vec<u64> = recs.iter().map(|g| g[0].to_bits()).collect();
    let xb: Vec<V3> = recs.iter().map(|g| V3::from(v3(g, 1))).collect();
    let order = spatial_order(&xb, &id, &vec![true; id.len()], lo, h);
    let sorted: Vec<&[f64]> = order.iter().map(|&k| recs[k as usize]).collect();
    let t_at = 14;
    let e_at = t_at + th.is_some() as usize;
    Ok(Some(FrameFields {
        id: sorted.iter().map(|g| g[0].to_bits()).collect(),
        x: sorted.iter().map(|g| v3(g, 4)).collect(),
        v: sorted.iter().map(|g| v3(g, 7)).collect(),
        omega: sorted.iter().map(|g| v3(g, 10)).collect(),
        radius: sorted.iter().map(|g| g[13]).collect(),
        temperature: th.map(|_| sorted.iter().map(|g| g[t_at]).collect()),
        heating: p.heating.as_ref().map(|_| {
            sorted
                .iter()
                .map(|g| {
                    let mut e = [0.0; 6];
                    e.copy_from_slice(&g[e_at..e_at + 6]);
                    e
                })
                .collect()
        }),
    }))
}

#[cfg(test)]
mod tests {
    use super::super::comm::Local;
    use super::*;
    use crate::contact::history::{Layout, PairTable, WallTable};
    use crate::neighbor::ghost::{remote_pairs, Ghosts, Grid};
    use crate::neighbor::spatial_order;

    const R: f64 = 1e-3;
    const SKIN: f64 = 0.75e-3;
    const REACH: f64 = 2.0 * R + SKIN;

    /// The (smaller id, larger id) of this rank's pairs with ghosts, from its particles in
    /// spatial order and the ghosts of [`Ghosts::remote`].
    fn pairs_across(c: &dyn Comm, s: &Slabs, p: &mut Particles, d: &Domain) -> Vec<[u64; 2]> {
        let origin = V3::new(-2.0 * REACH, -2.0 * REACH, -2.0 * REACH);
        let order = spatial_order(&p.x, &p.id, &vec![true; p.len()], &origin, REACH);
        p.permute(&order);
        let g = Ghosts::remote(&d.remote, &origin, REACH);
        let grid = Grid {
            origin: &origin,
            h: REACH,
            skin: SKIN,
        };
        let (start, pairs) = remote_pairs(s, c.ranks().rank, &p.x, &p.radius, &g, &grid);
        assert_eq!(start.len(), p.len() + 1);
        assert_eq!(*start.last().unwrap() as usize, pairs.len());
        pairs
            .iter()
            .map(|&[i, j]| {
                let (a, b) = (p.id[i as usize], g.id[j as usize - p.len()]);
                [a.min(b), a.max(b)]
            })
            .collect()
    }

    /// `n` spheres in a 1 cm × 1 cm × 6 cm column, denser at the bottom (a settled bed),
    /// ids scrambled against their index.
    fn column(n: usize) -> Particles {
        let mut p = Particles::default();
        for k in 0..n {
            let f = k as f64 / n as f64;
            let x = V3::new(
                0.001 + 0.008 * ((k * 37 % 101) as f64 / 101.0),
                0.001 + 0.008 * ((k * 53 % 97) as f64 / 97.0),
                0.06 * f * f,
            );
            p.id.push((k as u64 * 7919) % 10007 + 1);
            p.x.push(x);
            p.v.push(V3::new(0.0, 0.0, -(k as f64)));
            p.omega.push(V3::new(k as f64, 0.0, 0.0));
            p.force.push(V3::zeros());
            p.torque.push(V3::zeros());
            p.radius.push(R);
            p.mass.push(1e-5);
            p.inertia.push(4e-12);
            p.inv_mass.push(1e5);
            p.inv_inertia.push(2.5e11);
            p.material.push(0);
        }
        p
    }

    /// A history of every pair closer than 2.2 R and a wall contact per particle whose id
    /// is even, values made from the ids, sorted by key.
    fn contacts(p: &Particles) -> ContactHistory {
        let layout = Layout {
            normal: 0,
            tangential: 3,
            rolling: 0,
        };
        let mut pairs: Vec<([u64; 2], [f64; 3])> = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if (p.x[i] - p.x[j]).norm() < 2.2 * R {
                    let ids = [p.id[i].min(p.id[j]), p.id[i].max(p.id[j])];
                    pairs.push((ids, [ids[0] as f64, ids[1] as f64, 0.5]));
                }
            }
        }
        pairs.sort_by_key(|e| e.0);
        let mut walls: Vec<(u64, u16, u32)> =
            p.id.iter()
                .filter(|&&i| i % 2 == 0)
                .map(|&i| (i, 0, (i % 7) as u32))
                .collect();
        walls.sort_unstable();
        ContactHistory {
            pairs: PairTable {
                layout,
                ids: pairs.iter().map(|e| e.0).collect(),
                values: pairs.iter().flat_map(|e| e.1).collect(),
            },
            walls: WallTable {
                layout,
                values: walls.iter().flat_map(|k| [k.0 as f64, 1.0, 2.0]).collect(),
                keys: walls,
            },
        }
    }

    fn ids(p: &Particles) -> HashSet<u64> {
        p.id.iter().copied().collect()
    }

    /// Each rank starts with the particles of index ≡ rank (mod size), so that nearly every
    /// particle changes rank at the first build.
    fn dealt(all: &Particles, c: &dyn Comm) -> (Particles, ContactHistory) {
        let r = c.ranks();
        let idx: Vec<u32> = (0..all.len() as u32)
            .filter(|k| *k as usize % r.size == r.rank)
            .collect();
        let pk = Packet::of(all, &contacts(all), &idx);
        (pk.particles, pk.contacts)
    }

    #[test]
    fn a_build_on_1_to_3_ranks_gives_each_rank_its_slab_with_its_contacts_and_ghosts() {
        let all = column(600);
        let full = contacts(&all);
        let (lo, hi) = (V3::zeros(), V3::new(0.01, 0.01, 0.06));
        for size in 1..=3 {
            let got = Local::run(size, |c| {
                let (mut p, h) = dealt(&all, c);
                let w = vec![1; p.len()];
                let s = cut(c, &p.x, &w, &lo, &hi, REACH, None).unwrap();
                let h = migrate(c, &s, &mut p, &h).unwrap();
                let mut d = Domain::build(c, s.clone(), &p).unwrap();
                // the owners move: the refresh brings their new state to the ghosts
                for k in 0..p.len() {
                    p.v[k] = V3::new(p.id[k] as f64, 1.0, 2.0);
                    p.radius[k] = 0.9 * R;
                }
                d.refresh(c, &p).unwrap();
                let pairs = pairs_across(c, &s, &mut p, &d);
                let root = gather(c, p.clone(), h.clone()).unwrap();
                (s, p, h, d, root, pairs)
            });
            let slabs = &got[0].0;
            let counts: Vec<usize> = got.iter().map(|g| g.1.len()).collect();
            assert_eq!(counts.iter().sum::<usize>(), all.len());
            assert!(
                counts.iter().max().unwrap() - counts.iter().min().unwrap() <= 1,
                "{size} ranks: counts {counts:?}"
            );
            // every pair across a cut closer than the skin, listed on both of its ranks
            let mut listed: Vec<[u64; 2]> = got.iter().flat_map(|g| g.5.clone()).collect();
            listed.sort_unstable();
            let mut want = Vec::new();
            for i in 0..all.len() {
                for j in i + 1..all.len() {
                    let gap = (all.x[i] - all.x[j]).norm() - 1.8 * R;
                    if slabs.rank_of(&all.x[i]) != slabs.rank_of(&all.x[j]) && gap < SKIN {
                        let ids = [all.id[i].min(all.id[j]), all.id[i].max(all.id[j])];
                        want.extend([ids, ids]);
                    }
                }
            }
            want.sort_unstable();
            assert_eq!(listed, want, "{size} ranks: the pairs across the cuts");
            assert!(
                size == 1 || want.len() > 20,
                "{size} ranks: {} pairs",
                want.len()
            );
            for (rank, (s, p, h, d, ..)) in got.iter().enumerate() {
                assert_eq!(s, slabs, "the same slabs on every rank");
                assert!(p.x.iter().all(|x| s.rank_of(x) == rank));
                // every contact of its particles, with the values sent (migrated with them)
                assert_eq!(h, &history_of(&full, &ids(p)), "rank {rank} of {size}");
                // its ghosts: exactly the other ranks' particles within its reach
                let want: HashSet<u64> = (0..all.len())
                    .filter(|&k| s.rank_of(&all.x[k]) != rank && s.near(rank, &all.x[k]))
                    .map(|k| all.id[k])
                    .collect();
                assert_eq!(ids(&d.remote), want, "rank {rank} of {size}");
                assert_eq!(d.remote.len(), want.len(), "each ghost once");
                for k in 0..d.remote.len() {
                    assert_eq!(d.remote.v[k], V3::new(d.remote.id[k] as f64, 1.0, 2.0));
                    assert_eq!(d.remote.radius[k], 0.9 * R);
                    let o = all.id.iter().position(|&i| i == d.remote.id[k]).unwrap();
                    assert_eq!(d.remote.x[k], all.x[o]);
                }
            }
            if size > 1 {
                let ghosts: usize = got.iter().map(|g| g.3.remote.len()).sum();
                assert!(ghosts > 20, "{size} ranks: {ghosts} ghosts");
            }
            // rank 0 holds the whole state again
            let (q, h) = got[0].4.clone().unwrap();
            assert!(got[1..].iter().all(|g| g.4.is_none()));
            let mut a: Vec<(u64, [u64; 3])> =
                q.id.iter()
                    .zip(&q.x)
                    .map(|(&i, x)| (i, [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]))
                    .collect();
            let mut b: Vec<(u64, [u64; 3])> = all
                .id
                .iter()
                .zip(&all.x)
                .map(|(&i, x)| (i, [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]))
                .collect();
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b);
            assert_eq!(h, full);
        }
    }

    #[test]
    fn a_state_gathered_from_2_ranks_is_shared_out_again_on_1_and_3_ranks() {
        let all = column(400);
        let full = contacts(&all);
        let (lo, hi) = (V3::zeros(), V3::new(0.01, 0.01, 0.06));
        let build = |c: &dyn Comm, mut p: Particles, h: ContactHistory| {
            let s = cut(c, &p.x, &vec![1; p.len()], &lo, &hi, REACH, None).unwrap();
            let h = migrate(c, &s, &mut p, &h).unwrap();
            (s, p, h)
        };
        // a run of 2 ranks writes its checkpoint from rank 0
        let on_two = Local::run(2, |c| {
            let (p, h) = dealt(&all, c);
            let (_, p, h) = build(c, p, h);
            gather(c, p, h).unwrap()
        });
        let (saved, saved_h) = on_two[0].clone().unwrap();
        assert_eq!(saved_h, full);
        for size in [1, 3] {
            // the continuation: rank 0 reads the whole state, the others start empty
            let got = Local::run(size, |c| {
                let start = if c.ranks().rank == 0 {
                    (saved.clone(), saved_h.clone())
                } else {
                    // no contacts, in the layout of the run's stages
                    (empty_like(&saved), history_of(&saved_h, &HashSet::new()))
                };
                let from_checkpoint = build(c, start.0, start.1);
                let (p, h) = dealt(&all, c);
                let direct = build(c, p, h);
                (from_checkpoint, direct)
            });
            for (rank, ((s, p, h), (s2, p2, h2))) in got.iter().enumerate() {
                assert_eq!(s, s2, "{size} ranks: the same cuts");
                assert_eq!(ids(p), ids(p2), "rank {rank} of {size}: the same particles");
                assert_eq!(h, h2, "rank {rank} of {size}: the same contacts");
                assert!(size == 1 || !p.is_empty());
            }
        }
    }

    /// The frame's fields of `p` in the spatial order of `x_build` (cells of [`REACH`]),
    /// as one process holds them.
    fn frame_of(p: &Particles, x_build: &[V3], lo: &V3) -> FrameFields {
        let order = spatial_order(x_build, &p.id, &vec![true; p.len()], lo, REACH);
        let mut q = p.clone();
        q.permute(&order);
        let a = |v: &[V3]| v.iter().map(|x| [x.x, x.y, x.z]).collect::<Vec<_>>();
        FrameFields {
            id: q.id.clone(),
            x: a(&q.x),
            v: a(&q.v),
            omega: a(&q.omega),
            radius: q.radius.clone(),
            temperature: None,
            heating: q.heating.clone(),
        }
    }

    #[test]
    fn a_frame_gathered_from_1_to_3_ranks_is_the_single_process_frame() {
        let mut all = column(600);
        // tracked heating, values made from the ids
        all.heating = Some(all.id.iter().map(|&i| [i as f64 * 0.5; 6]).collect());
        let (lo, hi) = (V3::zeros(), V3::new(0.01, 0.01, 0.06));
        // positions of the last build: the particles have moved since (not by a cell)
        let moved = |p: &Particles| -> Vec<V3> {
            p.x.iter()
                .zip(&p.id)
                .map(|(x, &i)| x + V3::new(0.0, 0.0, 1e-5 * (i % 3) as f64))
                .collect()
        };
        let want = frame_of(&all, &moved(&all), &lo);
        for size in 1..=3 {
            let got = Local::run(size, |c| {
                let (mut p, h) = dealt(&all, c);
                let s = cut(c, &p.x, &vec![1; p.len()], &lo, &hi, REACH, None).unwrap();
                migrate(c, &s, &mut p, &h).unwrap();
                gather_frame(c, &p, &moved(&p), &lo, REACH).unwrap()
            });
            assert_eq!(got[0].as_ref(), Some(&want), "{size} ranks");
            assert!(got[1..].iter().all(Option::is_none));
        }
    }

    /// A [`Local`] rank whose messages from rank 1 lose their last byte on the way.
    struct Damaging<'a>(&'a Local);

    impl Comm for Damaging<'_> {
        fn ranks(&self) -> super::super::Ranks {
            self.0.ranks()
        }
        fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
            let mut got = self.0.exchange(out);
            got[1].pop();
            got
        }
        fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
            let mut got = self.0.all_gather(mine);
            got[1].pop();
            got
        }
    }

    #[test]
    fn a_damaged_message_is_an_error_naming_its_rank_not_a_panic() {
        let all = column(600);
        let (lo, hi) = (V3::zeros(), V3::new(0.01, 0.01, 0.06));
        let got = Local::run(2, |l| {
            let (mut p, h) = dealt(&all, l);
            let s = cut(l, &p.x, &vec![1; p.len()], &lo, &hi, REACH, None).unwrap();
            let h = migrate(l, &s, &mut p, &h).unwrap();
            let mut d = Domain::build(l, s.clone(), &p).unwrap();
            let c = Damaging(l);
            let rank = |r: Result<(), AcrossError>| match r {
                Err(AcrossError::Message { rank, .. }) => Some(rank),
                _ => None,
            };
            [
                rank(migrate(&c, &s, &mut p.clone(), &h).map(|_| ())),
                rank(Domain::build(&c, s.clone(), &p).map(|_| ())),
                rank(d.refresh(&c, &p)),
                rank(gather(&c, p.clone(), h.clone()).map(|_| ())),
                rank(gather_frame(&c, &p, &p.x, &lo, REACH).map(|_| ())),
            ]
        });
        // rank 0 receives rank 1's messages damaged: each operation names rank 1
        assert_eq!(got[0], [Some(1); 5]);
        // rank 1 reads its own packets whole (what it sends itself is kept, not sent)
        assert_eq!(got[1][3..], [None, None]);
    }

    #[test]
    fn more_ranks_than_slabs_are_refused_on_every_rank() {
        let all = column(50);
        let (lo, hi) = (V3::zeros(), V3::new(0.01, 0.01, 0.01));
        // 1 cm at a reach of 2.75 mm: three slabs, not four
        let got = Local::run(4, |c| {
            let (p, _) = dealt(&all, c);
            cut(c, &p.x, &vec![1; p.len()], &lo, &hi, REACH, None).map_err(|e| e.max)
        });
        assert_eq!(got, vec![Err(3); 4]);
        let three = Local::run(3, |c| {
            let (p, _) = dealt(&all, c);
            cut(c, &p.x, &vec![1; p.len()], &lo, &hi, REACH, None).is_ok()
        });
        assert_eq!(three, vec![true; 3]);
    }

    #[test]
    fn sums_by_key_have_the_same_bits_for_any_decomposition() {
        // values whose sum depends on the order: large and small of both signs
        let contrib: Vec<(u32, u64, f64)> = (0..300u64)
            .map(|i| {
                let v = match i % 4 {
                    0 => 1e16,
                    1 => 1.0 + i as f64 * 1e-3,
                    2 => -1e16,
                    _ => 0.1 * i as f64,
                };
                ((i % 5) as u32, (i * 7919) % 1009, v)
            })
            .collect();
        let serial = sum_by_key(&super::super::comm::Single, &contrib, 5);
        // in input order the sums differ: the test can tell an order-dependent sum
        let mut naive = [0.0; 5];
        for &(k, _, v) in &contrib {
            naive[k as usize] += v;
        }
        assert_ne!(
            naive.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            serial.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        for size in 1..=3 {
            let got = Local::run(size, |c| {
                // a rank holds every contribution whose (reversed) position falls to it
                let r = c.ranks();
                let mine: Vec<(u32, u64, f64)> = contrib
                    .iter()
                    .rev()
                    .enumerate()
                    .filter(|(k, _)| (k * 13 / 7) % r.size == r.rank)
                    .map(|(_, e)| *e)
                    .collect();
                sum_by_key(c, &mine, 5)
            });
            for g in got {
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&g), bits(&serial), "{size} ranks");
            }
        }
    }
}
