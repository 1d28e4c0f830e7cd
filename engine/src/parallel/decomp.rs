//! Spatial decomposition of the particles over ranks: slabs along one axis of the domain,
//! cut at neighbour builds so that each slab holds the same number of particles, the axis
//! chosen so that equal counts also mean equal work; the ghosts each rank needs from the
//! others; and the packets that carry particles with their contact history from one rank
//! to another.
//!
//! Cuts: the particles' coordinates along the axis are sorted and slab `r` of `R` starts
//! between the particles of rank `⌊r n / R⌋ − 1` and `⌊r n / R⌋` in that order, so the
//! counts differ by at most one particle, whatever the distribution along the axis (a
//! hopper whose bed has drained to its lower half, a drum whose bed has moved up its wall).
//! A slab is never thinner than the ghost reach (cutoff + skin, the neighbour grid's
//! cell), so a rank's ghosts come only from its two neighbouring slabs; a domain shorter
//! than `R` reaches along its longest axis cannot be cut into `R` slabs and is refused.
//!
//! The axis ([`Slabs::balance_work`]): equal counts are not equal work when the work sits
//! in one part of the domain (a settling bed's floor contacts and its compacted base are
//! all in the lowest slab of a cut along gravity). At each build every axis long enough
//! for `R` slabs is cut by count, and each slab's work is estimated from an integer weight
//! per particle that every rank computes from what its last list and force pass know
//! ([`work_weight`]: [`PARTICLE_WORK`] for the particle, [`WALL_CANDIDATE_WORK`] per
//! triangle listed for it, [`WALL_CONTACT_WORK`] per wall contact, [`CONTACT_WORK`] per
//! pair contact it is a body of). The axis whose count cut gives the smallest spread of
//! work (largest slab over the mean, minus one) is taken if it beats the axis of the last
//! build by more than [`AXIS_MARGIN`], so that the cut does not flip axes (which migrates
//! most particles) for a small gain; the first build starts from the longest axis, and
//! ties stay on the current axis. The weights are gathered from every rank and the choice
//! depends on them only, so it is the same on every rank and does not depend on timing. The cut is chosen at the builds the
//! skin rule asks for only (the builds of one process), so the ranks' builds, and the
//! state they gather, stay those of the single process.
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

/// Work units of a particle itself in the weight of [`work_weight`] (its integration, its
/// share of the list build and of its listed pairs' distance checks).
pub const PARTICLE_WORK: u64 = 4;
/// Work units per wall triangle listed for a particle (the wall pass's closest point of
/// each candidate triangle, every step).
pub const WALL_CANDIDATE_WORK: u64 = 4;
/// Work units per wall contact of a particle (the wall contact law, its history and the
/// contact's record), beyond the candidate's closest point.
pub const WALL_CONTACT_WORK: u64 = 64;
/// Work units per pair contact a particle is a body of (the contact law's kernel and its
/// history, beyond the distance check of a listed pair).
pub const CONTACT_WORK: u64 = 20;
/// How much smaller the spread of work of another axis's cut must be than the current
/// axis's for the cut to move to that axis (spread: largest slab's work over the mean,
/// minus one).
pub const AXIS_MARGIN: f64 = 0.05;
/// The estimated work of a particle with `candidates` wall triangles listed, `walls` wall
/// contacts and `contacts` pair contacts, in integer units:
/// `w = PARTICLE_WORK + WALL_CANDIDATE_WORK · candidates + WALL_CONTACT_WORK · walls +
/// CONTACT_WORK · contacts`. A unit is about 10 ns of a step on one core: the stage
/// times of the settling benchmark box of 10⁵ spheres (on one process, and on the two
/// slabs of 2 ranks) give about 40 ns per particle and step (integration and listed
/// pairs), 40 ns per wall candidate, 650 ns per wall contact and 220 ns per body of a pair
/// contact.
pub fn work_weight(candidates: usize, walls: usize, contacts: usize) -> u64 {
    PARTICLE_WORK
        + WALL_CANDIDATE_WORK * candidates as u64
        + WALL_CONTACT_WORK * walls as u64
        + CONTACT_WORK * contacts as u64
}

/// The spread of the ranks' work `w`: the largest over the mean, minus one (0 without
/// work).
pub fn work_spread(w: &[u64]) -> f64 {
    let total: u64 = w.iter().sum();
    let max = w.iter().copied().max().unwrap_or(0);
    if total == 0 {
        0.0
    } else {
        max as f64 * w.len() as f64 / total as f64 - 1.0
    }
}

/// The domain's longest axis (the first of equal ones).
fn longest(lo: &V3, hi: &V3) -> usize {
    let ext = hi - lo;
    (0..3).fold(0, |b, a| if ext[a] > ext[b] { a } else { b })
}

/// The most slabs of at least `reach` the domain allows along `axis`.
fn most_slabs(lo: &V3, hi: &V3, axis: usize, reach: f64) -> usize {
    (((hi[axis] - lo[axis]) / reach).floor() as usize).max(1)
}

/// The `ranks − 1` cuts of the sorted coordinates `c` along an axis from `lo` to `hi`:
/// each between the particles of ranks `⌊r n / R⌋ − 1` and `⌊r n / R⌋` (equal widths
/// without particles), no slab thinner than `reach`.
fn count_cuts(c: &[f64], lo: f64, hi: f64, ranks: usize, reach: f64) -> Vec<f64> {
    let n = c.len();
    let mut cuts = Vec::with_capacity(ranks - 1);
    for r in 1..ranks {
        let k = r * n / ranks;
        let at = match (k.checked_sub(1).and_then(|j| c.get(j)), c.get(k)) {
            (Some(&a), Some(&b)) => 0.5 * (a + b),
            // no particles: equal widths
            _ => lo + (hi - lo) * r as f64 / ranks as f64,
        };
        // at least `reach` above the previous cut (or the domain's start) and room
        // for the slabs still to come
        let floor = cuts.last().copied().unwrap_or(lo) + reach;
        let ceil = hi - reach * (ranks - r) as f64;
        cuts.push(at.clamp(floor, ceil.max(floor)));
    }
    cuts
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
        let axis = longest(lo, hi);
        Self::fits(lo, hi, ranks, reach)?;
        let mut c: Vec<f64> = x
            .iter()
            .zip(keep)
            .filter(|(_, &k)| k)
            .map(|(p, _)| p[axis].clamp(lo[axis], hi[axis]))
            .collect();
        c.sort_unstable_by(f64::total_cmp);
        let cuts = count_cuts(&c, lo[axis], hi[axis], ranks, reach);
        Ok(Slabs { axis, cuts, reach })
    }

    /// Whether the domain can be cut into `ranks` slabs of at least `reach` (along its
    /// longest axis, which allows the most).
    fn fits(lo: &V3, hi: &V3, ranks: usize, reach: f64) -> Result<(), DecompError> {
        let axis = longest(lo, hi);
        let max = most_slabs(lo, hi, axis, reach);
        if ranks > max {
            return Err(DecompError {
                ranks,
                axis: ['x', 'y', 'z'][axis],
                length: hi[axis] - lo[axis],
                reach,
                max,
            });
        }
        Ok(())
    }

    /// Cut the domain `lo`..`hi` into `ranks` slabs by the particle count of the positions
    /// `x`, along the axis where that cut balances the work of the weights `w` (one per
    /// position, [`work_weight`]) best: of the axes long enough for `ranks` slabs of at
    /// least `reach`, the one with the smallest spread of the slabs' work
    /// ([`work_spread`]), unless it beats `current` (the axis of the last build; the
    /// longest axis at the first) by [`AXIS_MARGIN`] or less, where the cut stays on
    /// `current`. The slabs and the spread of their work.
    pub fn balance_work(
        x: &[V3],
        w: &[u64],
        lo: &V3,
        hi: &V3,
        ranks: usize,
        reach: f64,
        current: Option<usize>,
    ) -> Result<(Slabs, f64), DecompError> {
        let ranks = ranks.max(1);
        Self::fits(lo, hi, ranks, reach)?;
        let fits = |a: usize| most_slabs(lo, hi, a, reach) >= ranks;
        let current = current
            .filter(|&a| a < 3 && fits(a))
            .unwrap_or(longest(lo, hi));
        let cut = |axis: usize| {
            let mut c: Vec<(f64, u64)> = x
                .iter()
                .zip(w)
                .map(|(p, &w)| (p[axis].clamp(lo[axis], hi[axis]), w))
                .collect();
            c.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let at: Vec<f64> = c.iter().map(|e| e.0).collect();
            let s = Slabs {
                axis,
                cuts: count_cuts(&at, lo[axis], hi[axis], ranks, reach),
                reach,
            };
            // each slab's work: its coordinates are a run of the sorted ones, so the
            // sums do not depend on the order of equal coordinates
            let mut work = vec![0u64; ranks];
            for &(a, w) in &c {
                work[s.cuts.partition_point(|&cut| cut <= a)] += w;
            }
            let spread = work_spread(&work);
            (s, spread)
        };
        let stay = cut(current);
        // the best other axis (the first of equal spreads)
        let other = (0..3)
            .filter(|&a| a != current && fits(a))
            .map(cut)
            .reduce(|a, b| if b.1 < a.1 { b } else { a });
        Ok(match other {
            Some(o) if o.1 + AXIS_MARGIN < stay.1 => o,
            _ => stay,
        })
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
        let particles = p.picked(idx);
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

/// A [`Packet`] of borrowed parts, written as a [`Packet`] is (the same fields in the same
/// order, read back by [`Packet::from_bytes`]): a rank's whole state sent as it is,
/// without a copy of it first.
#[derive(Serialize)]
pub struct PacketRef<'a> {
    /// The particles.
    pub particles: &'a Particles,
    /// Their contacts by ids.
    pub contacts: &'a ContactHistory,
}

impl PacketRef<'_> {
    /// The bytes of the [`Packet`] of these parts.
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_stdvec(self).expect("a packet of plain numbers serialises")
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10 × 10 × 20 lattice in a box twice as tall as wide, whose lowest four layers
    /// carry `heavy` units per particle and the others 1: a settled bed's floor contacts.
    fn bed(heavy: u64) -> (Vec<V3>, Vec<u64>, V3, V3) {
        let (mut x, mut w) = (Vec::new(), Vec::new());
        for k in 0..20 {
            for j in 0..10 {
                for i in 0..10 {
                    x.push(V3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5));
                    w.push(if k < 4 { heavy } else { 1 });
                }
            }
        }
        (x, w, V3::zeros(), V3::new(10.0, 10.0, 20.0))
    }

    #[test]
    fn the_count_cut_moves_to_the_axis_that_balances_the_work() {
        // equal weights: the count cut of every axis balances, and the cut stays on the
        // longest axis (z)
        let (x, w, lo, hi) = bed(1);
        let (s, spread) = Slabs::balance_work(&x, &w, &lo, &hi, 2, 1.0, None).unwrap();
        assert_eq!((s.axis, spread), (2, 0.0));
        assert_eq!(
            s.cuts,
            Slabs::balance(&x, &[true; 2000], &lo, &hi, 2, 1.0)
                .unwrap()
                .cuts
        );
        // a heavy floor: along z the lower slab holds all of it, 400 × 5 + 600 units
        // against 1000 (spread 2600 / 1800 − 1); along x each slab holds half
        let (x, w, lo, hi) = bed(5);
        let z = Slabs::balance(&x, &[true; 2000], &lo, &hi, 2, 1.0).unwrap();
        assert_eq!(z.axis, 2);
        let (s, spread) = Slabs::balance_work(&x, &w, &lo, &hi, 2, 1.0, None).unwrap();
        assert_eq!((s.axis, spread), (0, 0.0));
        assert_eq!(s.cuts, vec![5.0]);
        // still equal counts
        assert_eq!(s.counts(&x, &[true; 2000]), vec![1000, 1000]);
        // from x it stays on x (the first of the equally good axes)
        let (s, _) = Slabs::balance_work(&x, &w, &lo, &hi, 2, 1.0, Some(0)).unwrap();
        assert_eq!(s.axis, 0);
    }

    #[test]
    fn an_axis_that_is_better_by_the_margin_or_less_is_not_taken() {
        // floor weight 1.1 per particle: along z the spread is 40 / 2040 (under the
        // margin), so the cut stays on z; from y it stays on y
        let (x, _, lo, hi) = bed(1);
        let w: Vec<u64> = (0..2000).map(|k| if k < 400 { 11 } else { 10 }).collect();
        let (s, spread) = Slabs::balance_work(&x, &w, &lo, &hi, 2, 1.0, None).unwrap();
        assert_eq!(s.axis, 2);
        assert!(
            (spread - (1040.0 * 2.0 / 2040.0 - 1.0)).abs() < 1e-12,
            "{spread}"
        );
        assert!(spread < AXIS_MARGIN);
        let (s, _) = Slabs::balance_work(&x, &w, &lo, &hi, 2, 1.0, Some(1)).unwrap();
        assert_eq!(s.axis, 1);
    }

    #[test]
    fn axes_too_short_for_the_ranks_are_not_cut() {
        // 10 wide with slabs of at least 4: x and y take 2 slabs, not 3; z (20) takes 5
        let (x, w, lo, hi) = bed(5);
        let (s, _) = Slabs::balance_work(&x, &w, &lo, &hi, 3, 4.0, None).unwrap();
        assert_eq!(s.axis, 2);
        let e = Slabs::balance_work(&x, &w, &lo, &hi, 6, 4.0, None).unwrap_err();
        assert_eq!((e.axis, e.max), ('z', 5));
    }

    #[test]
    fn the_spread_of_work_is_the_largest_over_the_mean() {
        assert_eq!(work_spread(&[3, 1]), 0.5);
        assert_eq!(work_spread(&[2, 2, 2]), 0.0);
        assert_eq!(work_spread(&[0, 0]), 0.0);
        // the units calibrated on the settling box (about 10 ns each): a particle 4, a
        // listed wall triangle 4, a wall contact 64, a body of a pair contact 20
        assert_eq!(work_weight(2, 1, 3), 4 + 2 * 4 + 64 + 3 * 20);
    }

    #[test]
    fn a_packet_holds_the_picked_particles_and_is_written_as_its_borrowed_parts() {
        // 5 particles with heat transfer, ids 10..15, fields made from the index
        let n = 5;
        let f = |k: usize| k as f64 + 0.5;
        let v = |k: usize| V3::new(f(k), 2.0 * f(k), -f(k));
        let p = Particles {
            id: (10..15).collect(),
            x: (0..n).map(v).collect(),
            v: (0..n).map(|k| 3.0 * v(k)).collect(),
            omega: (0..n).map(|k| -v(k)).collect(),
            force: (0..n).map(|k| 5.0 * v(k)).collect(),
            torque: (0..n).map(|k| 7.0 * v(k)).collect(),
            radius: (0..n).map(f).collect(),
            mass: (0..n).map(|k| 2.0 * f(k)).collect(),
            inertia: (0..n).map(|k| 3.0 * f(k)).collect(),
            inv_mass: (0..n).map(|k| 1.0 / f(k)).collect(),
            inv_inertia: (0..n).map(|k| 2.0 / f(k)).collect(),
            material: (0..n as u16).collect(),
            thermal: Some(ParticleThermal {
                temperature: (0..n).map(|k| 300.0 + f(k)).collect(),
                capacity: (0..n).map(|k| 10.0 * f(k)).collect(),
                dq: (0..n).map(|k| -f(k)).collect(),
                conductance: (0..n).map(|k| 0.1 * f(k)).collect(),
            }),
            heating: Some((0..n).map(|k| [f(k); 6]).collect()),
            ..Particles::default()
        };
        let idx = [3, 0, 4];
        // the picked particles are those of a reordered copy
        let mut want = p.clone();
        want.permute(&idx);
        let pk = Packet::of(&p, &ContactHistory::default(), &idx);
        let bytes = |q: &Particles| postcard::to_stdvec(q).unwrap();
        assert_eq!(bytes(&pk.particles), bytes(&want));
        assert_eq!(pk.particles.id, vec![13, 10, 14]);
        // borrowed parts give the packet's bytes, which read back as the packet
        let whole = PacketRef {
            particles: &pk.particles,
            contacts: &pk.contacts,
        }
        .to_bytes();
        assert_eq!(whole, pk.to_bytes());
        let back = Packet::from_bytes(&whole).unwrap();
        assert_eq!(bytes(&back.particles), bytes(&want));
    }
}
