//! Spatial decomposition of the particles over ranks: slabs along the domain's longest
//! axis, cut at neighbour builds so that each slab holds the same number of particles, the
//! ghosts each rank needs from the others, and the packets that carry particles with their
//! contact history from one rank to another.
//!
//! Cuts: the particles' coordinates along the axis are sorted and slab `r` of `R` starts
//! between the particles of rank `⌊r n / R⌋ − 1` and `⌊r n / R⌋` in that order, so the
//! counts differ by at most one particle, whatever the distribution along the axis (a
//! hopper whose bed has drained to its lower half, a drum whose bed has moved up its wall).
//! A slab is never thinner than the ghost reach (cutoff + skin, the neighbour grid's
//! cell), so a rank's ghosts come only from its two neighbouring slabs; a domain shorter
//! than `R` reaches along its longest axis cannot be cut into `R` slabs and is refused.
//!
//! Ghosts: a rank's ghosts are the other ranks' particles within the reach of its slab
//! (the slab widened by the reach on both sides), the same [`Ghosts`] as the periodic
//! images with a zero shift ([`Ghosts::remote`]).
//!
//! Migration: a particle whose slab changed at a build travels as a [`Packet`]: its full
//! per-particle state (a [`Particles`] of one or more entries, with every optional field
//! the run has) and the history of its live contacts by ids ([`ContactHistory`]), so that a
//! contact keeps its spring across the move.

use crate::contact::history::{ContactHistory, PairTable, WallTable};
use crate::laws::V3;
use crate::neighbor::ghost::Ghosts;
use crate::particles::{ParticleThermal, Particles};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;

/// A domain that cannot be cut into the asked number of slabs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{ranks} ranks cannot share the domain: slabs along its longest axis ({axis}, {length:.4} m) must each be at least the ghost reach ({reach:.4} m = largest particle diameter + skin) thick, so at most {max} ranks fit; run with fewer ranks")]
pub struct DecompError {
    /// The ranks asked for.
    pub ranks: usize,
    /// The axis that is cut (`x`, `y` or `z`).
    pub axis: char,
    /// The domain's length along it (m).
    pub length: f64,
    /// The thinnest slab allowed (m).
    pub reach: f64,
    /// The most ranks the domain allows.
    pub max: usize,
}

/// Slabs along one axis of the domain box: rank `r` owns the particles whose coordinate is
/// in `[cuts[r − 1], cuts[r])` (unbounded below for rank 0 and above for the last rank, so
/// a particle beyond the domain still has an owner until it is removed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slabs {
    /// The axis cut (0, 1, 2 for x, y, z): the domain's longest.
    pub axis: usize,
    /// The `ranks − 1` cut positions, increasing (m).
    pub cuts: Vec<f64>,
    /// The ghost reach the cuts respect (m).
    pub reach: f64,
}

impl Slabs {
    /// Cut the domain `lo`..`hi` into `ranks` slabs along its longest axis, by the particle
    /// count of the positions `x` (those with `keep` true), no slab thinner than `reach`.
    pub fn balance(
        x: &[V3],
        keep: &[bool],
        lo: &V3,
        hi: &V3,
        ranks: usize,
        reach: f64,
    ) -> Result<Slabs, DecompError> {
        let ranks = ranks.max(1);
        let ext = hi - lo;
        let axis = (0..3).fold(0, |b, a| if ext[a] > ext[b] { a } else { b });
        let length = ext[axis];
        let max = ((length / reach).floor() as usize).max(1);
        if ranks > max {
            return Err(DecompError {
                ranks,
                axis: ['x', 'y', 'z'][axis],
                length,
                reach,
                max,
            });
        }
        let mut c: Vec<f64> = x
            .iter()
            .zip(keep)
            .filter(|(_, &k)| k)
            .map(|(p, _)| p[axis].clamp(lo[axis], hi[axis]))
            .collect();
        c.sort_unstable_by(f64::total_cmp);
        let n = c.len();
        let mut cuts = Vec::with_capacity(ranks - 1);
        for r in 1..ranks {
            let k = r * n / ranks;
            let at = match (k.checked_sub(1).and_then(|j| c.get(j)), c.get(k)) {
                (Some(&a), Some(&b)) => 0.5 * (a + b),
                // no particles: equal widths
                _ => lo[axis] + length * r as f64 / ranks as f64,
            };
            // at least `reach` above the previous cut (or the domain's start) and room
            // for the slabs still to come
            let floor = cuts.last().copied().unwrap_or(lo[axis]) + reach;
            let ceil = hi[axis] - reach * (ranks - r) as f64;
            cuts.push(at.clamp(floor, ceil.max(floor)));
        }
        Ok(Slabs { axis, cuts, reach })
    }

    /// The number of ranks.
    pub fn ranks(&self) -> usize {
        self.cuts.len() + 1
    }

    /// The rank owning a particle at `x`.
    pub fn rank_of(&self, x: &V3) -> usize {
        let c = x[self.axis];
        self.cuts.partition_point(|&cut| cut <= c)
    }

    /// The particle count of each rank.
    pub fn counts(&self, x: &[V3], keep: &[bool]) -> Vec<usize> {
        let mut n = vec![0; self.ranks()];
        for (p, _) in x.iter().zip(keep).filter(|(_, &k)| k) {
            n[self.rank_of(p)] += 1;
        }
        n
    }

    /// Whether a particle at `x` is within the reach of the slab of `rank` (inside it or
    /// less than `reach` from it along the axis).
    pub fn near(&self, rank: usize, x: &V3) -> bool {
        let c = x[self.axis];
        let lo = rank
            .checked_sub(1)
            .map_or(f64::NEG_INFINITY, |r| self.cuts[r]);
        let hi = self.cuts.get(rank).copied().unwrap_or(f64::INFINITY);
        c >= lo - self.reach && c < hi + self.reach
    }

    /// For each rank, the indices (increasing) of the particles of other ranks within its
    /// reach: the ghosts it receives at a build.
    pub fn ghost_sources(&self, x: &[V3], keep: &[bool]) -> Vec<Vec<u32>> {
        let mut g = vec![Vec::new(); self.ranks()];
        for (k, p) in x.iter().enumerate().filter(|&(k, _)| keep[k]) {
            let own = self.rank_of(p);
            // a slab is at least `reach` thick: only the neighbouring slabs can reach it
            for r in [own.wrapping_sub(1), own + 1] {
                if r < self.ranks() && self.near(r, p) {
                    g[r].push(k as u32);
                }
            }
        }
        g
    }
}

/// The spread of the ranks' particle counts: (largest − smallest) / largest (0 when all
/// hold the same number).
pub fn imbalance(counts: &[usize]) -> f64 {
    let max = counts.iter().copied().max().unwrap_or(0);
    let min = counts.iter().copied().min().unwrap_or(0);
    if max == 0 {
        0.0
    } else {
        (max - min) as f64 / max as f64
    }
}

/// Particles moving to another rank with the history of their contacts.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Packet {
    /// The particles' full state, every optional field the run has.
    pub particles: Particles,
    /// The live contacts of these particles by ids (a pair's entry travels with each of
    /// its two particles; the receiving rank keeps the entries of the pairs it lists).
    pub contacts: ContactHistory,
}

impl Packet {
    /// The packet of the particles at indices `idx` of `p`, with their entries of `h`.
    pub fn of(p: &Particles, h: &ContactHistory, idx: &[u32]) -> Packet {
        let mut particles = p.clone();
        particles.permute(idx);
        let ids: HashSet<u64> = particles.id.iter().copied().collect();
        Packet {
            contacts: history_of(h, &ids),
            particles,
        }
    }

    /// The packet as bytes (postcard), what goes over the wire.
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_stdvec(self).expect("a packet of plain numbers serialises")
    }

    /// A packet from its bytes; postcard's error if they are not one.
    pub fn from_bytes(b: &[u8]) -> Result<Packet, postcard::Error> {
        postcard::from_bytes(b)
    }
}

/// The entries (`w` values each) of a flat table whose key passes `keep`.
fn select<K: Copy>(keys: &[K], values: &[f64], w: usize, keep: impl Fn(&K) -> bool) -> Flat<K> {
    let (mut k, mut v) = (Vec::new(), Vec::new());
    for (e, key) in keys.iter().enumerate().filter(|(_, key)| keep(key)) {
        k.push(*key);
        v.extend_from_slice(&values[e * w..(e + 1) * w]);
    }
    (k, v)
}

/// The entries of two flat tables (`w` values each) sorted by key, a key in both taken
/// from the first.
fn union<K: Ord + Copy>(a: (&[K], &[f64]), b: (&[K], &[f64]), w: usize) -> Flat<K> {
    let mut all: Vec<(K, &[f64])> = Vec::with_capacity(a.0.len() + b.0.len());
    for (keys, values) in [a, b] {
        for (e, k) in keys.iter().enumerate() {
            all.push((*k, &values[e * w..(e + 1) * w]));
        }
    }
    // stable: of equal keys the first table's comes first and is the one kept
    all.sort_by_key(|e| e.0);
    all.dedup_by_key(|e| e.0);
    (
        all.iter().map(|e| e.0).collect(),
        all.iter().flat_map(|e| e.1.iter().copied()).collect(),
    )
}

type Flat<K> = (Vec<K>, Vec<f64>);

/// A history with the layouts of `like` and these pair and wall entries.
fn history(
    like: &ContactHistory,
    pairs: Flat<[u64; 2]>,
    walls: Flat<(u64, u16, u32)>,
) -> ContactHistory {
    ContactHistory {
        pairs: PairTable {
            layout: like.pairs.layout,
            ids: pairs.0,
            values: pairs.1,
        },
        walls: WallTable {
            layout: like.walls.layout,
            keys: walls.0,
            values: walls.1,
        },
    }
}

/// The entries of `h` that involve a particle of `ids`.
pub fn history_of(h: &ContactHistory, ids: &HashSet<u64>) -> ContactHistory {
    let (pw, ww) = (h.pairs.layout.width(), h.walls.layout.width());
    let pairs = select(&h.pairs.ids, &h.pairs.values, pw, |i| {
        ids.contains(&i[0]) || ids.contains(&i[1])
    });
    let walls = select(&h.walls.keys, &h.walls.values, ww, |k| ids.contains(&k.0));
    history(h, pairs, walls)
}

/// `b`'s entries added to `a`'s, each contact once (an entry in both, the same contact
/// seen from its two particles, is kept from `a`), sorted by key so that the result does
/// not depend on the order the packets arrived in.
pub fn merge_history(a: &ContactHistory, b: &ContactHistory) -> ContactHistory {
    let (pw, ww) = (a.pairs.layout.width(), a.walls.layout.width());
    let pairs = union(
        (&a.pairs.ids, &a.pairs.values),
        (&b.pairs.ids, &b.pairs.values),
        pw,
    );
    let walls = union(
        (&a.walls.keys, &a.walls.values),
        (&b.walls.keys, &b.walls.values),
        ww,
    );
    history(a, pairs, walls)
}

/// The particles of `b` appended to `a` (the same optional fields on both; a field `a`
/// lacks is dropped from `b`). Every field is named, so a new per-particle field must be
/// added here to compile: none can be left behind by a migration.
pub fn append(a: &mut Particles, b: Particles) {
    // the destructuring names every field: a new one does not compile until it is here
    macro_rules! extend_all {
        ([$($f:ident),*], [$($o:ident),*]) => {
            let Particles { $($f,)* $($o,)* } = b;
            $(a.$f.extend($f);)*
        };
    }
    extend_all!(
        [
            id,
            x,
            v,
            omega,
            force,
            torque,
            radius,
            mass,
            inertia,
            inv_mass,
            inv_inertia,
            material
        ],
        [thermal, heating, attrition, compaction, breakage]
    );
    if let (
        Some(t),
        Some(ParticleThermal {
            temperature,
            capacity,
            dq,
            conductance,
        }),
    ) = (a.thermal.as_mut(), thermal)
    {
        t.temperature.extend(temperature);
        t.capacity.extend(capacity);
        t.dq.extend(dq);
        t.conductance.extend(conductance);
    }
    if let (Some(h), Some(o)) = (a.heating.as_mut(), heating) {
        h.extend(o);
    }
    if let (Some(w), Some(o)) = (a.attrition.as_mut(), attrition) {
        w.extend(o);
    }
    if let (Some(c), Some(o)) = (a.compaction.as_mut(), compaction) {
        c.extend(o);
    }
    if let (Some(k), Some(o)) = (a.breakage.as_mut(), breakage) {
        k.extend(o);
    }
}

impl Ghosts {
    /// Ghosts of particles owned by another rank, received as `p`: in spatial order (cell
    /// key with origin `origin` and cell size `h`, then id), with a zero shift; `owner` is
    /// the index in `p`, from which [`Ghosts::refresh`] gathers their state.
    pub fn remote(p: &Particles, origin: &V3, h: f64) -> Ghosts {
        let keep = vec![true; p.len()];
        let order = crate::neighbor::spatial_order(&p.x, &p.id, &keep, origin, h);
        let pick = |a: &[f64]| order.iter().map(|&o| a[o as usize]).collect::<Vec<f64>>();
        let n = order.len();
        let bodies = crate::neighbor::ghost::GhostBodies {
            x: order.iter().map(|&o| p.x[o as usize]).collect(),
            v: vec![V3::zeros(); n],
            omega: vec![V3::zeros(); n],
            radius: pick(&p.radius),
            mass: pick(&p.mass),
            material: order.iter().map(|&o| p.material[o as usize]).collect(),
            temperature: Vec::new(),
        };
        let mut g = Ghosts {
            id: order.iter().map(|&o| p.id[o as usize]).collect(),
            shift: vec![V3::zeros(); n],
            owner: order,
            remote: true,
            bodies,
        };
        g.refresh(p);
        g
    }
}
