//! The history store: the state of every live contact (its laws' [`ContactState`]) keyed by
//! stable ids, a particle–particle contact by its two particle ids and a particle–wall
//! contact by the particle id, the mesh and the flat patch of the contact.
//!
//! Within a step the contact stages keep the states in dense arrays by position (a pair's
//! slot in the neighbour list, a particle's wall contacts); the store is what those
//! positions mean. At a neighbour build each stage puts its live contacts into the store by
//! ids before the particles are reordered and takes them back by ids from the new list
//! after it; a checkpoint writes the store and a restart reads it onto the list it rebuilds.
//! Any reordering, removal of particles or restart therefore leaves every live contact with
//! its own state, and a contact can be shipped with its particle by id.

use crate::laws::state::ContactState;
use crate::laws::V3;
use serde::{Deserialize, Serialize};

/// A particle–particle contact in the store: the ids in increasing order, and its state
/// oriented for `ids[0]` as the first body (a spring is the displacement of `ids[0]`
/// relative to `ids[1]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairEntry<C> {
    /// The particle ids, the smaller first.
    pub ids: [u64; 2],
    /// The contact's state, oriented for `ids[0]` as the first body.
    pub state: C,
}

impl<C: ContactState> PairEntry<C> {
    /// The entry of a contact of the bodies `a` and `b` whose state is oriented for the
    /// smaller id already (the pair stage's roles: the kernel's first body is the one of
    /// the smaller id, wherever the pair is listed).
    #[inline]
    pub fn by_role(a: u64, b: u64, state: C) -> Self {
        PairEntry {
            ids: [a.min(b), a.max(b)],
            state,
        }
    }

    /// The entry of a contact whose first body is `a` (its state oriented for `a`).
    #[inline]
    pub fn new(a: u64, b: u64, state: C) -> Self {
        if a < b {
            PairEntry { ids: [a, b], state }
        } else {
            PairEntry {
                ids: [b, a],
                state: state.swapped(),
            }
        }
    }
}

/// A particle–wall contact in the store.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallEntry<C> {
    /// The particle's id.
    pub id: u64,
    /// Index of the mesh, in the scene's mesh order.
    pub mesh: u16,
    /// The flat patch of the mesh the contact is on.
    pub patch: u32,
    /// The contact's state.
    pub state: C,
}

/// The index of each particle by its id.
pub struct IdIndex {
    /// Dense by id when the ids are compact (the usual case: ids are given from 1 up),
    /// otherwise `(id, index)` sorted by id.
    dense: Vec<u32>,
    sorted: Vec<(u64, u32)>,
}

const NONE: u32 = u32::MAX;

impl IdIndex {
    /// Index the particles `ids` (position k holds the particle of id `ids[k]`).
    pub fn new(ids: &[u64]) -> Self {
        let max = ids.iter().copied().max().unwrap_or(0);
        if (max as usize) < 4 * ids.len() + 1024 {
            let mut dense = vec![NONE; max as usize + 1];
            for (k, &id) in ids.iter().enumerate() {
                dense[id as usize] = k as u32;
            }
            IdIndex {
                dense,
                sorted: Vec::new(),
            }
        } else {
            let mut sorted: Vec<(u64, u32)> = ids
                .iter()
                .enumerate()
                .map(|(k, &id)| (id, k as u32))
                .collect();
            sorted.sort_unstable();
            IdIndex {
                dense: Vec::new(),
                sorted,
            }
        }
    }

    /// The particle's index, if it is there.
    #[inline]
    pub fn get(&self, id: u64) -> Option<usize> {
        let k = if self.sorted.is_empty() {
            *self.dense.get(id as usize)?
        } else {
            let p = self.sorted.binary_search_by_key(&id, |e| e.0).ok()?;
            self.sorted[p].1
        };
        (k != NONE).then_some(k as usize)
    }
}

/// The widths (number of `f64`s) of a contact state's parts in its flat form.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    /// `f64`s of the normal law's state.
    pub normal: u32,
    /// `f64`s of the tangential law's state (3 for a spring, 0 without).
    pub tangential: u32,
    /// `f64`s of the rolling law's state (3 for a rolling spring, 0 without).
    pub rolling: u32,
}

impl Layout {
    /// The layout of the normal, tangential and rolling states `A`, `B`, `C`.
    pub fn of<A: ContactState, B: ContactState, C: ContactState>() -> Layout {
        Layout {
            normal: A::LEN as u32,
            tangential: B::LEN as u32,
            rolling: C::LEN as u32,
        }
    }
    /// `f64`s per contact: the sum of the three parts.
    pub fn width(&self) -> usize {
        (self.normal + self.tangential + self.rolling) as usize
    }
}

/// The live particle–particle contacts in flat form (checkpoint): per contact its ids and
/// `layout.width()` values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairTable {
    /// The widths of each contact's state parts.
    pub layout: Layout,
    /// The ids of each contact, the smaller first.
    pub ids: Vec<[u64; 2]>,
    /// The states, `layout.width()` values per contact in the order of `ids`.
    pub values: Vec<f64>,
}

/// The live particle–wall contacts in flat form (checkpoint): per contact its particle id,
/// mesh and patch and `layout.width()` values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WallTable {
    /// The widths of each contact's state parts.
    pub layout: Layout,
    /// Per contact: particle id, mesh index, patch.
    pub keys: Vec<(u64, u16, u32)>,
    /// The states, `layout.width()` values per contact in the order of `keys`.
    pub values: Vec<f64>,
}

/// The tangential spring of contact `k` of a flat table (zero for a law without one).
fn spring_at(layout: &Layout, values: &[f64], k: usize) -> V3 {
    if layout.tangential != 3 {
        return V3::zeros();
    }
    let o = k * layout.width() + layout.normal as usize;
    V3::new(values[o], values[o + 1], values[o + 2])
}

impl PairTable {
    /// The flat table of the entries `e`, whose states have the layout `layout`.
    pub fn from_entries<C: ContactState>(layout: Layout, e: &[PairEntry<C>]) -> Self {
        debug_assert_eq!(layout.width(), C::LEN);
        let mut values = vec![0.0; e.len() * C::LEN];
        for (x, v) in e.iter().zip(values.chunks_exact_mut(C::LEN.max(1))) {
            x.state.put(v);
        }
        PairTable {
            layout,
            ids: e.iter().map(|x| x.ids).collect(),
            values,
        }
    }

    /// The entries, if the table has the layout `layout` and distinct, ordered id pairs.
    pub fn entries<C: ContactState>(
        &self,
        layout: Layout,
    ) -> Result<Vec<PairEntry<C>>, HistoryMismatch> {
        check(self.layout, layout, self.ids.len(), self.values.len())?;
        let mut keys: Vec<[u64; 2]> = self.ids.clone();
        keys.sort_unstable();
        if keys.windows(2).any(|w| w[0] == w[1]) || self.ids.iter().any(|p| p[0] >= p[1]) {
            return Err(HistoryMismatch::PairIds);
        }
        Ok(self
            .ids
            .iter()
            .enumerate()
            .map(|(k, &ids)| PairEntry {
                ids,
                state: C::get(&self.values[k * C::LEN..(k + 1) * C::LEN]),
            })
            .collect())
    }

    /// Each contact's tangential spring by ids (for tests and diagnostics).
    pub fn springs(&self) -> impl Iterator<Item = ([u64; 2], V3)> + '_ {
        (0..self.ids.len()).map(|k| (self.ids[k], spring_at(&self.layout, &self.values, k)))
    }
}

impl WallTable {
    /// The flat table of the entries `e`, whose states have the layout `layout`.
    pub fn from_entries<C: ContactState>(layout: Layout, e: &[WallEntry<C>]) -> Self {
        let mut values = vec![0.0; e.len() * C::LEN];
        for (x, v) in e.iter().zip(values.chunks_exact_mut(C::LEN.max(1))) {
            x.state.put(v);
        }
        WallTable {
            layout,
            keys: e.iter().map(|x| (x.id, x.mesh, x.patch)).collect(),
            values,
        }
    }

    /// The entries, if the table has the layout `layout` and distinct keys.
    pub fn entries<C: ContactState>(
        &self,
        layout: Layout,
    ) -> Result<Vec<WallEntry<C>>, HistoryMismatch> {
        check(self.layout, layout, self.keys.len(), self.values.len())?;
        let mut keys = self.keys.clone();
        keys.sort_unstable();
        if keys.windows(2).any(|w| w[0] == w[1]) {
            return Err(HistoryMismatch::WallKeys);
        }
        Ok(self
            .keys
            .iter()
            .enumerate()
            .map(|(k, &(id, mesh, patch))| WallEntry {
                id,
                mesh,
                patch,
                state: C::get(&self.values[k * C::LEN..(k + 1) * C::LEN]),
            })
            .collect())
    }

    /// Each contact's tangential spring by (particle id, mesh, patch).
    pub fn springs(&self) -> impl Iterator<Item = ((u64, u16, u32), V3)> + '_ {
        (0..self.keys.len()).map(|k| (self.keys[k], spring_at(&self.layout, &self.values, k)))
    }
}

fn check(found: Layout, want: Layout, n: usize, values: usize) -> Result<(), HistoryMismatch> {
    if found != want {
        return Err(HistoryMismatch::Layout { found, want });
    }
    if values != n * want.width() {
        return Err(HistoryMismatch::Truncated);
    }
    Ok(())
}

/// Why a stored contact history does not fit the case's contact laws.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HistoryMismatch {
    /// Another number of state values per contact than the case's laws keep.
    #[error(
        "its contact states have {} normal, {} tangential and {} rolling values per contact, the case's contact laws {}, {} and {}",
        found.normal, found.tangential, found.rolling, want.normal, want.tangential, want.rolling
    )]
    Layout {
        /// The stored layout.
        found: Layout,
        /// The case's laws' layout.
        want: Layout,
    },
    /// Fewer (or more) state values than contacts × values per contact.
    #[error("its contact states are truncated")]
    Truncated,
    /// Particle–particle keys repeated or not ordered (smaller id first).
    #[error("its particle–particle contacts are not distinct ordered id pairs")]
    PairIds,
    /// Particle–wall keys repeated.
    #[error("its particle–wall contacts are not distinct")]
    WallKeys,
}

/// The live contacts of both stages in flat form.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactHistory {
    /// Particle–particle contacts.
    pub pairs: PairTable,
    /// Particle–wall contacts.
    pub walls: WallTable,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_entry_is_oriented_for_the_smaller_id_and_tables_round_trip() {
        let s = ((), V3::new(1.0, 2.0, 3.0), ());
        let e = PairEntry::new(9, 4, s);
        assert_eq!(e.ids, [4, 9]);
        assert_eq!(e.state.1, -s.1);
        let layout = Layout::of::<(), V3, ()>();
        let t = PairTable::from_entries(layout, &[e]);
        assert_eq!(t.entries::<((), V3, ())>(layout).unwrap(), vec![e]);
        assert_eq!(t.springs().next(), Some(([4, 9], -s.1)));
        let other = Layout::of::<(), V3, V3>();
        let e = t.entries::<((), V3, V3)>(other).unwrap_err();
        assert_eq!(
            e,
            HistoryMismatch::Layout {
                found: layout,
                want: other
            }
        );
        let m = e.to_string();
        assert!(m.contains("3 tangential and 0 rolling"), "{m}");
        let twice = PairTable {
            ids: vec![[4, 9], [4, 9]],
            values: vec![0.0; 6],
            layout,
        };
        assert_eq!(
            twice.entries::<((), V3, ())>(layout).err(),
            Some(HistoryMismatch::PairIds)
        );
    }

    #[test]
    fn ids_are_found_dense_or_sparse() {
        for ids in [vec![3u64, 1, 2], vec![u64::MAX - 1, 7, 1 << 40]] {
            let ix = IdIndex::new(&ids);
            for (k, &id) in ids.iter().enumerate() {
                assert_eq!(ix.get(id), Some(k));
            }
            assert_eq!(ix.get(5), None);
        }
    }
}
