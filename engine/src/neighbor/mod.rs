//! Stage 1 of every step: neighbour lists with a Verlet skin, rebuilt only when needed.
//!
//! Particles are sorted by cell (cell size ≥ largest diameter + skin) at each rebuild, so
//! index order is spatial; the half list holds pairs (i, j), i < j, whose surfaces are
//! closer than the skin, sorted by i then j. The pair pass works in blocks of
//! [`NEWTON_BLOCK`] particles and writes both bodies' shares of every pair to share slots;
//! [`PartnerOrder`] lays the slots out per particle in the order of its partners' ids, so
//! that each particle sums its pair contributions in an order that depends on the ids
//! alone (not on the thread count, the spatial order, the build timing or which particles
//! a rank holds). Wall candidates per particle come from parry's BVH.

pub mod ghost;

use crate::contact::triangle::closest_point;
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use ghost::{ghost_pairs, Ghosts, Periodic};
use rayon::prelude::*;

/// Particles per block of the pair pass (aligned: block b holds particles
/// `b·NEWTON_BLOCK ..`): one task of the force pass, and the unit by which the sweeps
/// follow the worker that ran a block.
pub const NEWTON_BLOCK: usize = 128;

/// The share slot of a remote ghost's side of a pair: its share is its own rank's to
/// compute, and no particle of this rank gathers it.
pub const NO_SLOT: u32 = u32::MAX;

/// The share "slot" of a body that the force pass adds to in place (the list order,
/// [`NeighborList::list_order`]: the first body, and the second when in the same block).
pub const IN_PLACE: u32 = u32::MAX - 1;

/// Whether pair (i, j) of a list over `n` owners lies inside one block of
/// [`NEWTON_BLOCK`] particles (j not a ghost).
#[inline(always)]
pub fn same_block(i: usize, j: usize, n: usize) -> bool {
    j < n && i / NEWTON_BLOCK == j / NEWTON_BLOCK
}

/// The Verlet neighbour list: the particle pairs and the wall triangles within the skin of each particle at the last build.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Pairs (i, j), i < j; j ≥ n (the owner count) is ghost j − n (see [`ghost`]), listed
    /// after i's pairs with owners.
    pub pairs: Vec<[u32; 2]>,
    /// Pairs of particle i as first body: `own_start[i]..own_start[i+1]`.
    pub own_start: Vec<u32>,
    /// Wall candidates per particle (CSR): (mesh, triangle).
    pub wall_start: Vec<u32>,
    /// The wall candidates themselves: (mesh index, triangle index).
    pub wall: Vec<(u16, u32)>,
    /// Positions at the build.
    pub x_build: Vec<V3>,
    /// Time of the build (for mesh displacement).
    pub t_build: f64,
    /// Builds so far.
    pub builds: u64,
    /// The ghost layer of the build (empty without periodic axes).
    pub ghosts: Ghosts,
}

/// Spatial order: particle indices sorted by (cell key, id). `h` is the cell size.
pub fn spatial_order(x: &[V3], id: &[u64], keep: &[bool], lo: &V3, h: f64) -> Vec<u32> {
    let mut keyed: Vec<(u64, u64, u32)> = (0..x.len())
        .into_par_iter()
        .with_min_len(CHUNK)
        .filter(|&k| keep[k])
        .map(|k| (cell_key(&x[k], lo, h), id[k], k as u32))
        .collect();
    // the keys are distinct (ids are): any sort gives the same order
    keyed.par_sort_unstable();
    keyed
        .par_iter()
        .with_min_len(CHUNK)
        .map(|&(_, _, k)| k)
        .collect()
}

const BITS: u64 = 21;
const MASK: u64 = (1 << BITS) - 1;

#[inline]
pub(crate) fn cell_coords(p: &V3, lo: &V3, h: f64) -> [u64; 3] {
    let c = |a: f64, l: f64| (((a - l) / h).floor().max(0.0) as u64 + 1).min(MASK - 1);
    [c(p.x, lo.x), c(p.y, lo.y), c(p.z, lo.z)]
}

#[inline]
pub(crate) fn pack(c: [u64; 3]) -> u64 {
    (c[0] << (2 * BITS)) | (c[1] << BITS) | c[2]
}

/// Key of the grid cell of side `h` holding `p`, counted from the corner `lo`: cell coordinates packed into one integer, the sort key of the spatial order.
#[inline]
pub fn cell_key(p: &V3, lo: &V3, h: f64) -> u64 {
    pack(cell_coords(p, lo, h))
}

/// Particles per parallel task of the build (and per wall-candidate query).
pub(crate) const CHUNK: usize = 256;
/// Particles per BVH query of the wall candidates: one query with the union of their
/// boxes, then each particle keeps the triangles whose box meets its own.
const WALL_GROUP: usize = 16;

/// A dense grid of cells over the particles' cells: `start[c]..start[c + 1]` are the
/// particles of cell c (particles sorted by cell key, so each cell is one run). Cells are
/// ordered like the keys (x, then y, then z), with one empty layer of cells around the
/// particles so that every neighbour cell of a particle's cell exists.
struct DenseGrid {
    min: [u64; 3],
    dims: [usize; 3],
    start: Vec<u32>,
}

impl DenseGrid {
    /// `None` when the grid would be much larger than the particle count (a few particles
    /// spread over a large domain): then the cells are found by binary search.
    fn new(coords: &[[u64; 3]]) -> Option<DenseGrid> {
        let n = coords.len();
        let mut lo = [u64::MAX; 3];
        let mut hi = [0u64; 3];
        for c in coords {
            for a in 0..3 {
                lo[a] = lo[a].min(c[a]);
                hi[a] = hi[a].max(c[a]);
            }
        }
        if n == 0 {
            return None;
        }
        // coords are ≥ 1 (cell_coords adds one), so lo − 1 does not wrap
        let min = [lo[0] - 1, lo[1] - 1, lo[2] - 1];
        let dims = [0, 1, 2].map(|a| (hi[a] - min[a] + 2) as usize);
        let cells = dims[0].checked_mul(dims[1])?.checked_mul(dims[2])?;
        if cells > 16 * n + (1 << 16) {
            return None;
        }
        let mut start = vec![0u32; cells + 1];
        for c in coords {
            start[Self::index_of(&min, &dims, c) + 1] += 1;
        }
        for k in 0..cells {
            start[k + 1] += start[k];
        }
        Some(DenseGrid { min, dims, start })
    }

    #[inline]
    fn index_of(min: &[u64; 3], dims: &[usize; 3], c: &[u64; 3]) -> usize {
        let (x, y, z) = (
            (c[0] - min[0]) as usize,
            (c[1] - min[1]) as usize,
            (c[2] - min[2]) as usize,
        );
        (x * dims[1] + y) * dims[2] + z
    }

    /// Particle range of the cells (cx, cy, cz − 1 ..= cz + 1).
    #[inline]
    fn column(&self, cx: u64, cy: u64, cz: u64) -> std::ops::Range<usize> {
        let k = Self::index_of(&self.min, &self.dims, &[cx, cy, cz]);
        self.start[k - 1] as usize..self.start[k + 2] as usize
    }
}

impl NeighborList {
    /// Build from particles already in spatial order (`spatial_order` with the same `lo`
    /// and `h`). `skin` is absolute (m).
    pub fn build(
        x: &[V3],
        radius: &[f64],
        lo: &V3,
        h: f64,
        skin: f64,
        meshes: &[WallMesh],
        t: f64,
    ) -> NeighborList {
        let (own_start, pairs) = owner_pairs(x, radius, lo, h, skin);
        Self::finish(
            x,
            radius,
            skin,
            meshes,
            t,
            (own_start, pairs),
            Ghosts::default(),
        )
    }

    /// [`NeighborList::build`] with the ghost layer of the periodic axes `per`: the owners
    /// `p` (positions `x`, wrapped into the box, in spatial order by `grid`) and their
    /// periodic images ([`Ghosts::images`]); each owner's pairs with ghosts follow its pairs
    /// with owners.
    pub fn build_periodic(
        p: &crate::particles::Particles,
        x: &[V3],
        grid: &ghost::Grid,
        meshes: &[WallMesh],
        t: f64,
        per: &Periodic,
    ) -> NeighborList {
        let (lo, h, skin) = (grid.origin, grid.h, grid.skin);
        let radius = &p.radius;
        let (own_start, pairs) = owner_pairs(x, radius, lo, h, skin);
        // the ghosts' cells from an origin two cells below the box, so that no ghost is
        // below it
        let origin = lo - V3::repeat(2.0 * h);
        let ghosts = Ghosts::images(per, p, x, &origin, h);
        let (g_start, g_pairs) = ghost_pairs(per, x, radius, &ghosts, &origin, h, skin);
        let list = merge(&own_start, pairs, &g_start, &g_pairs);
        Self::finish(x, radius, skin, meshes, t, list, ghosts)
    }

    /// [`NeighborList::build`] on one rank of several: the owners are this rank's
    /// particles (positions `x`, in spatial order by `grid`), the ghosts the other ranks'
    /// particles within reach of its slab ([`Across`]), each owner's pairs with ghosts after
    /// its pairs with owners. Every pair across a cut is listed on both of its ranks, each
    /// with its own particle first; a remote ghost's share has no slot ([`NO_SLOT`]: see
    /// [`Ghosts::remote`]).
    pub fn build_remote(
        x: &[V3],
        radius: &[f64],
        grid: &ghost::Grid,
        meshes: &[WallMesh],
        t: f64,
        across: &Across,
    ) -> NeighborList {
        let (lo, h, skin) = (grid.origin, grid.h, grid.skin);
        let (own_start, pairs) = owner_pairs(x, radius, lo, h, skin);
        // the ghosts' cells from an origin two cells below the box, as for the periodic
        // images
        let origin = lo - V3::repeat(2.0 * h);
        let ghosts = Ghosts::remote(across.remote, &origin, h);
        let g_grid = ghost::Grid {
            origin: &origin,
            h,
            skin,
        };
        let (g_start, g_pairs) =
            ghost::remote_pairs(across.slabs, across.rank, x, radius, &ghosts, &g_grid);
        let list = merge(&own_start, pairs, &g_start, &g_pairs);
        Self::finish(x, radius, skin, meshes, t, list, ghosts)
    }

    /// The list of the pairs `(own_start, pairs)` (a CSR over the owners) and the ghosts
    /// `ghosts` with its wall candidates.
    fn finish(
        x: &[V3],
        radius: &[f64],
        skin: f64,
        meshes: &[WallMesh],
        t: f64,
        (own_start, pairs): (Vec<u32>, Vec<[u32; 2]>),
        ghosts: Ghosts,
    ) -> NeighborList {
        let (wall_start, wall) = wall_candidates(x, radius, skin, meshes);
        NeighborList {
            pairs,
            own_start,
            wall_start,
            wall,
            x_build: x.to_vec(),
            t_build: t,
            builds: 0,
            ghosts,
        }
    }

    /// Whether the list is one that [`NeighborList::build`] could have made for `n`
    /// particles and meshes of `triangles[m]` triangles: every index in range, pairs
    /// (i, j) with i < j < n + ghosts under their first body, every ghost's owner below n.
    /// The contact passes index by these without further checks, so a list read from a
    /// file must pass this first.
    pub fn is_consistent(&self, n: usize, triangles: &[usize]) -> bool {
        // a CSR over the n particles
        let csr = |start: &[u32], len: usize| {
            start.len() == n + 1
                && start[0] == 0
                && start.windows(2).all(|w| w[0] <= w[1])
                && start[n] as usize == len
        };
        if !csr(&self.own_start, self.pairs.len())
            || !csr(&self.wall_start, self.wall.len())
            || self.x_build.len() != n
            || !self.ghosts_consistent(n)
        {
            return false;
        }
        let all = n + self.ghosts.len();
        let pairs_ok = (0..n).all(|i| {
            self.pairs[self.own(i)]
                .iter()
                .all(|p| p[0] as usize == i && i < p[1] as usize && (p[1] as usize) < all)
        });
        let wall_ok = self.wall.iter().all(|&(m, t)| {
            triangles
                .get(m as usize)
                .is_some_and(|&nt| (t as usize) < nt)
        });
        pairs_ok && wall_ok
    }

    /// The ghost layer's arrays all of one length, every owner below `n`.
    fn ghosts_consistent(&self, n: usize) -> bool {
        let g = &self.ghosts;
        let len = g.len();
        [
            g.id.len(),
            g.shift.len(),
            g.x.len(),
            g.v.len(),
            g.omega.len(),
            g.radius.len(),
            g.mass.len(),
            g.material.len(),
        ]
        .iter()
        .all(|&l| l == len)
            && (g.temperature.is_empty() || g.temperature.len() == len)
            && (g.remote || g.owner.iter().all(|&o| (o as usize) < n))
    }

    /// The owner of body `j` of a pair: `j` itself, or the owner of ghost `j − n` (for a
    /// remote ghost, its index in the rank's copy of the other ranks' particles).
    #[inline]
    pub fn owner_of(&self, j: usize) -> usize {
        let n = self.own_start.len() - 1;
        if j < n {
            j
        } else {
            self.ghosts.owner[j - n] as usize
        }
    }

    /// The id of body `j` of a pair, with `ids` the owners' ids.
    #[inline]
    pub fn id_of(&self, ids: &[u64], j: usize) -> u64 {
        ghost::body(ids, &self.ghosts.id, j)
    }

    /// Indices of the pairs in which particle `i` is the first body.
    #[inline]
    pub fn own(&self, i: usize) -> std::ops::Range<usize> {
        self.own_start[i] as usize..self.own_start[i + 1] as usize
    }
    /// Wall candidates (mesh, triangle) of particle `i`.
    #[inline]
    pub fn walls_of(&self, i: usize) -> &[(u16, u32)] {
        &self.wall[self.wall_start[i] as usize..self.wall_start[i + 1] as usize]
    }
}

/// Where a rank stands at a neighbour build: the slabs, its rank, and its copy of the other
/// ranks' particles within reach of its slab (the exchange's `Domain::remote`).
#[derive(Debug, Clone, Copy)]
pub struct Across<'a> {
    /// The slabs of the build.
    pub slabs: &'a crate::parallel::decomp::Slabs,
    /// This rank.
    pub rank: usize,
    /// The other ranks' particles within reach of this rank's slab.
    pub remote: &'a crate::particles::Particles,
}

/// Where the pair pass puts the two bodies' shares of each pair, and who is the kernel's
/// first body, in one of two orders (`simulation.sum_order`):
/// - by partner ([`NeighborList::partner_order`]): per particle one slot for each pair it
///   is a body of (as an owner, or through a periodic image of it), in the order of the
///   partners' ids, the kernel's first body the one of the smaller id. A particle's sum of
///   its slots is then the same whatever the list's order, the thread count, the time of
///   the build and the rank that holds the particle, since each slot holds the same bits
///   wherever the pair is evaluated;
/// - in list order ([`NeighborList::list_order`]): the list's first body is the kernel's
///   and is summed in place ([`IN_PLACE`]), the second too when in the same block of
///   [`NEWTON_BLOCK`] particles, else through its slot, each particle's slots in list
///   order (the same for any thread count; fewer slots to write and read).
#[derive(Debug, Clone, Default)]
pub struct PartnerOrder {
    /// Per pair of the list: whether its second body has the smaller id (the kernel then
    /// takes the second body as its first, and the pair's state is oriented for it).
    pub flip: Vec<bool>,
    /// CSR over the owners: particle k's share slots are `start[k]..start[k + 1]`.
    pub start: Vec<u32>,
    /// Per pair k: the share slots of its first and its second body in the list
    /// ([`NO_SLOT`] for a remote ghost).
    pub slot: Vec<[u32; 2]>,
}

impl PartnerOrder {
    /// Number of share slots.
    pub fn len(&self) -> usize {
        self.start.last().map_or(0, |&s| s as usize)
    }

    /// Whether there is no slot.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The share slots of pair `k` by role: the kernel's first body (the smaller id), then
    /// its second.
    #[inline(always)]
    pub fn by_role(&self, k: usize) -> [u32; 2] {
        let [a, b] = self.slot[k];
        if self.flip[k] {
            [b, a]
        } else {
            [a, b]
        }
    }

    /// Whether the kernel's first body of pair `k` is this rank's (always in one process;
    /// by partner, the smaller id): a pair across a cut is listed on two ranks and is
    /// tallied (contact counts, energies) by the rank of its first body (in list order
    /// on both).
    #[inline(always)]
    pub fn first_here(&self, k: usize) -> bool {
        self.by_role(k)[0] != NO_SLOT
    }

    /// The bodies of pair `k` = (i, j) of the list by role: (i, j), or (j, i) when j has
    /// the smaller id.
    #[inline(always)]
    pub fn roles(&self, k: usize, i: usize, j: usize) -> (usize, usize) {
        if self.flip[k] {
            (j, i)
        } else {
            (i, j)
        }
    }
}

impl NeighborList {
    /// The [`PartnerOrder`] in list order: no pair flipped; the first body of every pair
    /// [`IN_PLACE`], the second in place too when in the first's block, else a slot under
    /// it (a periodic ghost's owner) in list order, none for a remote ghost ([`NO_SLOT`]).
    pub fn list_order(&self) -> PartnerOrder {
        let n = self.own_start.len().saturating_sub(1);
        let remote = self.ghosts.remote;
        // the second body whose share takes a slot: a ghost's owner, or another block's
        let target = |p: &[u32; 2]| {
            let (i, j) = (p[0] as usize, p[1] as usize);
            if same_block(i, j, n) || (j >= n && remote) {
                None
            } else {
                Some(self.owner_of(j))
            }
        };
        let mut start = vec![0u32; n + 1];
        for p in &self.pairs {
            if let Some(t) = target(p) {
                start[t + 1] += 1;
            }
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut next = start.clone();
        let slot = self
            .pairs
            .iter()
            .map(|p| {
                let second = match target(p) {
                    Some(t) => {
                        next[t] += 1;
                        next[t] - 1
                    }
                    None if p[1] as usize >= n => NO_SLOT,
                    None => IN_PLACE,
                };
                [IN_PLACE, second]
            })
            .collect();
        PartnerOrder {
            flip: vec![false; self.pairs.len()],
            start,
            slot,
        }
    }

    /// The [`PartnerOrder`] of this list for the particles `ids` (the owners' ids, in list
    /// order, optionally followed by the ghosts'): every pair (i, j) gives particle i a slot
    /// keyed by j's id and j (a periodic ghost's owner; not a remote ghost) one keyed by
    /// i's id; the slots sorted by (particle, partner id, pair), in parallel. The pair
    /// breaks a tie of partner ids, which only a periodic box could give (a particle
    /// touching two images of one particle).
    pub fn partner_order(&self, ids: &[u64]) -> PartnerOrder {
        let n = self.own_start.len().saturating_sub(1);
        let remote = self.ghosts.remote;
        let flip: Vec<bool> = self
            .pairs
            .par_iter()
            .with_min_len(4 * CHUNK)
            .map(|p| self.id_of(ids, p[1] as usize) < ids[p[0] as usize])
            .collect();
        // (particle, partner id, 2 k + side of the list)
        let mut keyed: Vec<(u32, u64, u32)> = self
            .pairs
            .par_iter()
            .with_min_len(4 * CHUNK)
            .enumerate()
            .flat_map_iter(|(k, p)| {
                let (i, j) = (p[0] as usize, p[1] as usize);
                let (a, b) = (ids[i], self.id_of(ids, j));
                let second =
                    (j < n || !remote).then(|| (self.owner_of(j) as u32, a, 2 * k as u32 + 1));
                std::iter::once((i as u32, b, 2 * k as u32)).chain(second)
            })
            .collect();
        // the keys are distinct (the last field is): any sort gives the same order
        keyed.par_sort_unstable();
        let mut start = vec![0u32; n + 1];
        for e in &keyed {
            start[e.0 as usize + 1] += 1;
        }
        for k in 0..n {
            start[k + 1] += start[k];
        }
        let mut slot = vec![[NO_SLOT; 2]; self.pairs.len()];
        for (s, e) in keyed.iter().enumerate() {
            let k = e.2 as usize;
            slot[k / 2][k % 2] = s as u32;
        }
        PartnerOrder { flip, start, slot }
    }
}

/// The owners' pairs (CSR `own_start`, `pairs`) and their pairs with ghosts (CSR `g_start`,
/// `g_pairs`) as one list: each owner's pairs with owners, then its pairs with ghosts.
fn merge(
    own_start: &[u32],
    pairs: Vec<[u32; 2]>,
    g_start: &[u32],
    g_pairs: &[[u32; 2]],
) -> (Vec<u32>, Vec<[u32; 2]>) {
    let n = own_start.len() - 1;
    let mut merged = Vec::with_capacity(pairs.len() + g_pairs.len());
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    for i in 0..n {
        merged.extend_from_slice(&pairs[own_start[i] as usize..own_start[i + 1] as usize]);
        merged.extend_from_slice(&g_pairs[g_start[i] as usize..g_start[i + 1] as usize]);
        start.push(merged.len() as u32);
    }
    (start, merged)
}

/// The pairs (i, j), i < j, of owners in spatial order whose surfaces are closer than the
/// skin, as a CSR over the particles (`own_start`, pairs).
///
/// For particle i in cell (cx, cy, cz), the candidates j > i lie in the rest of its own
/// column (cx, cy, cz−1..cz+1) and in the four columns after it in key order,
/// (cx, cy+1), (cx+1, cy−1..cy+1); visiting them in that order yields j sorted.
fn owner_pairs(x: &[V3], radius: &[f64], lo: &V3, h: f64, skin: f64) -> (Vec<u32>, Vec<[u32; 2]>) {
    let n = x.len();
    let coords: Vec<[u64; 3]> = x
        .par_iter()
        .with_min_len(CHUNK)
        .map(|p| cell_coords(p, lo, h))
        .collect();
    debug_assert!(coords.windows(2).all(|w| pack(w[0]) <= pack(w[1])));
    let grid = DenseGrid::new(&coords);
    let keys: Vec<u64> = if grid.is_none() {
        coords.iter().map(|&c| pack(c)).collect()
    } else {
        Vec::new()
    };
    // particle range of the cells (cx, cy, cz−1 ..= cz+1)
    let column = |cx: u64, cy: u64, cz: u64| -> std::ops::Range<usize> {
        match &grid {
            Some(g) => g.column(cx, cy, cz),
            None => {
                let (k_lo, k_hi) = (pack([cx, cy, cz - 1]), pack([cx, cy, cz + 1]));
                keys.partition_point(|&k| k < k_lo)..keys.partition_point(|&k| k <= k_hi)
            }
        }
    };
    let chunks: Vec<(Vec<[u32; 2]>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|b| {
            let (i0, i1) = (b * CHUNK, ((b + 1) * CHUNK).min(n));
            let mut pairs = Vec::with_capacity(8 * (i1 - i0));
            let mut counts = Vec::with_capacity(i1 - i0);
            for i in i0..i1 {
                let [cx, cy, cz] = coords[i];
                let before = pairs.len();
                let (xi, ri) = (x[i], radius[i] + skin);
                // every candidate written, the count advanced only for those within
                // reach: a branch on the distance would be mispredicted for a good part
                // of the candidates (no order in which they are near)
                let mut scan = |js: std::ops::Range<usize>| {
                    let mut end = pairs.len();
                    pairs.resize(end + js.len(), [0, 0]);
                    for j in js {
                        let reach = ri + radius[j];
                        pairs[end] = [i as u32, j as u32];
                        end += usize::from((xi - x[j]).norm_squared() < reach * reach);
                    }
                    pairs.truncate(end);
                };
                scan(i + 1..column(cx, cy, cz).end);
                scan(column(cx, cy + 1, cz));
                for y in cy - 1..=cy + 1 {
                    scan(column(cx + 1, y, cz));
                }
                counts.push((pairs.len() - before) as u32);
            }
            // the chunk's pairs are held until the whole list is copied together: at their
            // size, not at the room reserved for its candidates
            pairs.shrink_to_fit();
            (pairs, counts)
        })
        .collect();
    let total: usize = chunks.iter().map(|c| c.0.len()).sum();
    let mut own_start = Vec::with_capacity(n + 1);
    let mut pairs = Vec::with_capacity(total);
    own_start.push(0u32);
    for (ps, counts) in &chunks {
        pairs.extend_from_slice(ps);
        for &c in counts {
            own_start.push(own_start.last().copied().unwrap_or(0) + c);
        }
    }
    (own_start, pairs)
}

/// Is triangle `t` closer than `reach` to the reference-frame point `c`? Cheap box and
/// bounding-sphere rejections first, then the exact closest point.
#[inline]
fn within(mesh: &WallMesh, t: u32, c: &V3, reach: f64) -> bool {
    let r = V3::repeat(reach);
    if !mesh.triangle_box_meets(t, &(c - r), &(c + r)) {
        return false;
    }
    let topo = &mesh.topo;
    let k = t as usize;
    let outer = reach + topo.bound_radius[k];
    if (c - topo.centroid[k]).norm_squared() >= outer * outer {
        return false;
    }
    let [a, b, cc] = mesh.triangles[k].map(|v| &mesh.ref_vertices[v as usize]);
    closest_point(c, a, b, cc, &topo.normal[k]).dist_sq < reach * reach
}

/// Wall candidates per particle (CSR over particles; per particle sorted by mesh, then
/// triangle): the triangles closer than the particle's radius plus the skin to its centre,
/// in the mesh's reference frame (the rebuild rule keeps the relative travel of particle
/// and mesh below the skin, so no other triangle can come into contact before the next
/// build). One BVH query per group of `WALL_GROUP`
/// consecutive (so nearby) particles with the union of their boxes, then a box test per
/// particle against the group's triangles; a group far from a mesh costs one query.
fn wall_candidates(
    x: &[V3],
    radius: &[f64],
    skin: f64,
    meshes: &[WallMesh],
) -> (Vec<u32>, Vec<(u16, u32)>) {
    let n = x.len();
    let live: Vec<(usize, &WallMesh)> = meshes
        .iter()
        .enumerate()
        .filter(|(_, m)| !m.removed)
        .collect();
    // per group: its particles' candidates one after the other, and their counts
    type Group = (Vec<(u16, u32)>, Vec<u32>);
    let groups: Vec<Group> = (0..n.div_ceil(WALL_GROUP))
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(group_tris, c_ref): &mut (Vec<u32>, Vec<V3>), b| {
                let (i0, i1) = (b * WALL_GROUP, ((b + 1) * WALL_GROUP).min(n));
                let mut per: Vec<Vec<(u16, u32)>> = vec![Vec::new(); i1 - i0];
                for &(m, mesh) in &live {
                    c_ref.clear();
                    c_ref.extend((i0..i1).map(|i| mesh.pose.inverse_apply(&x[i])));
                    let (mut lo, mut hi) = (V3::repeat(f64::MAX), V3::repeat(f64::MIN));
                    for (li, c) in c_ref.iter().enumerate() {
                        let r = V3::repeat(radius[i0 + li] + skin);
                        lo = lo.inf(&(c - r));
                        hi = hi.sup(&(c + r));
                    }
                    group_tris.clear();
                    mesh.candidates_in_box(&lo, &hi, group_tris);
                    if group_tris.is_empty() {
                        continue;
                    }
                    group_tris.sort_unstable();
                    for (li, c) in c_ref.iter().enumerate() {
                        let reach = radius[i0 + li] + skin;
                        per[li].extend(
                            group_tris
                                .iter()
                                .filter(|&&t| within(mesh, t, c, reach))
                                .map(|&t| (m as u16, t)),
                        );
                    }
                }
                let counts = per.iter().map(|v| v.len() as u32).collect();
                (per.concat(), counts)
            },
        )
        .collect();
    let mut wall_start = Vec::with_capacity(n + 1);
    let mut wall = Vec::with_capacity(groups.iter().map(|g| g.0.len()).sum());
    wall_start.push(0u32);
    for (tris, counts) in &groups {
        wall.extend_from_slice(tris);
        for &c in counts {
            wall_start.push(wall_start.last().copied().unwrap_or(0) + c);
        }
    }
    (wall_start, wall)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible uniform generator on [0, 1) (64-bit LCG, top 53 bits).
    fn uniform(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Pairs by brute force over all (i, j), i < j, of particles in spatial order.
    fn brute_pairs(xs: &[V3], rs: &[f64], skin: f64) -> Vec<[u32; 2]> {
        let mut brute = Vec::new();
        for i in 0..xs.len() {
            for j in i + 1..xs.len() {
                if (xs[i] - xs[j]).norm() < rs[i] + rs[j] + skin {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        brute
    }

    #[test]
    fn sparse_grid_falls_back_to_binary_search_and_finds_the_same_pairs() {
        // three tight clusters 30 m apart with 8 mm cells: far more cells than 16 n, so
        // the cells are found by binary search instead of the dense table
        let mut rnd = uniform(11);
        let centres = [
            V3::new(1.0, 1.0, 1.0),
            V3::new(31.0, 1.0, 1.0),
            V3::new(1.0, 1.0, 31.0),
        ];
        let mut x = Vec::new();
        for c in &centres {
            for _ in 0..60 {
                x.push(c + V3::new(rnd(), rnd(), rnd()) * 0.03);
            }
        }
        let n = x.len();
        let r = vec![0.003; n];
        let (lo, skin) = (V3::zeros(), 0.002);
        let h = 2.0 * 0.003 + skin;
        let ids: Vec<u64> = (0..n as u64).collect();
        let order = spatial_order(&x, &ids, &vec![true; n], &lo, h);
        let xs: Vec<V3> = order.iter().map(|&k| x[k as usize]).collect();
        let coords: Vec<[u64; 3]> = xs.iter().map(|p| cell_coords(p, &lo, h)).collect();
        assert!(
            DenseGrid::new(&coords).is_none(),
            "the test must exercise the fallback"
        );
        let nl = NeighborList::build(&xs, &r, &lo, h, skin, &[], 0.0);
        let brute = brute_pairs(&xs, &r, skin);
        assert!(brute.len() > 100, "clusters dense enough to have pairs");
        assert_eq!(nl.pairs, brute);
    }

    #[test]
    fn wall_candidates_are_exactly_the_triangles_within_radius_plus_skin() {
        use crate::mesh::generate::{hopper, HopperParams};
        use crate::mesh::motion::Motion;
        let raw = hopper(&HopperParams::default());
        let mesh = WallMesh::new("h".into(), 0, &raw, 0.25, Motion::default()).unwrap();
        let (lo_m, hi_m) = mesh
            .ref_vertices
            .iter()
            .fold((V3::repeat(f64::MAX), V3::repeat(f64::MIN)), |(a, b), v| {
                (a.inf(v), b.sup(v))
            });
        // particles anywhere in the hopper's box (many near its cone and cylinder)
        let mut rnd = uniform(5);
        let n = 3000;
        let size = hi_m - lo_m;
        let x: Vec<V3> = (0..n)
            .map(|_| lo_m + V3::new(rnd() * size.x, rnd() * size.y, rnd() * size.z))
            .collect();
        let r: Vec<f64> = (0..n).map(|_| 0.001 + 0.001 * rnd()).collect();
        let skin = 0.0005;
        let lo = lo_m - V3::repeat(0.01);
        let h = 2.0 * 0.002 + skin;
        let ids: Vec<u64> = (0..n as u64).collect();
        let order = spatial_order(&x, &ids, &vec![true; n], &lo, h);
        let xs: Vec<V3> = order.iter().map(|&k| x[k as usize]).collect();
        let rs: Vec<f64> = order.iter().map(|&k| r[k as usize]).collect();
        let nl = NeighborList::build(&xs, &rs, &lo, h, skin, std::slice::from_ref(&mesh), 0.0);
        let mut found = 0;
        for i in 0..n {
            let reach = rs[i] + skin;
            let brute: Vec<(u16, u32)> = (0..mesh.triangles.len() as u32)
                .filter(|&t| {
                    let [a, b, c] =
                        mesh.triangles[t as usize].map(|v| &mesh.ref_vertices[v as usize]);
                    let cl = closest_point(&xs[i], a, b, c, &mesh.topo.normal[t as usize]);
                    cl.dist_sq < reach * reach
                })
                .map(|t| (0u16, t))
                .collect();
            found += brute.len();
            assert_eq!(nl.walls_of(i), &brute[..], "particle {i}");
        }
        assert!(
            found > 1000,
            "enough particles near the wall ({found} candidates)"
        );
    }

    /// 400 spheres in a 0.1 m box in spatial order, with their radii.
    fn sorted_spheres() -> (Vec<V3>, Vec<f64>, V3, f64, f64) {
        let mut rnd = uniform(7);
        let n = 400;
        let x: Vec<V3> = (0..n).map(|_| V3::new(rnd(), rnd(), rnd()) * 0.1).collect();
        let r: Vec<f64> = (0..n).map(|_| 0.002 + 0.002 * rnd()).collect();
        let lo = V3::zeros();
        let skin = 0.001;
        let h = 2.0 * 0.004 + skin;
        let ids: Vec<u64> = (0..n as u64).collect();
        let order = spatial_order(&x, &ids, &vec![true; n], &lo, h);
        let xs: Vec<V3> = order.iter().map(|&k| x[k as usize]).collect();
        let rs: Vec<f64> = order.iter().map(|&k| r[k as usize]).collect();
        (xs, rs, lo, h, skin)
    }

    #[test]
    fn partner_order_gives_each_particle_its_pairs_by_partner_id() {
        let (xs, rs, lo, h, skin) = sorted_spheres();
        let n = xs.len();
        let nl = NeighborList::build(&xs, &rs, &lo, h, skin, &[], 0.0);
        // ids unrelated to the spatial order: a permutation of 1..=n
        let ids: Vec<u64> = (0..n as u64).map(|k| 1 + (k * 173) % n as u64).collect();
        // expected: per particle, the partner ids of all its pairs, ascending
        let mut expected: Vec<Vec<(u64, usize)>> = vec![Vec::new(); n];
        for (k, p) in nl.pairs.iter().enumerate() {
            let (i, j) = (p[0] as usize, p[1] as usize);
            expected[i].push((ids[j], 2 * k));
            expected[j].push((ids[i], 2 * k + 1));
        }
        let po = nl.partner_order(&ids);
        assert_eq!(po.len(), 2 * nl.pairs.len());
        let mut seen = vec![false; po.len()];
        for (i, want) in expected.iter_mut().enumerate() {
            want.sort_unstable();
            let slots = po.start[i] as usize..po.start[i + 1] as usize;
            assert_eq!(slots.len(), want.len(), "particle {i}");
            for (s, &(_, ks)) in slots.zip(want.iter()) {
                assert_eq!(po.slot[ks / 2][ks % 2] as usize, s, "particle {i}");
                assert!(!seen[s], "slot {s} once");
                seen[s] = true;
            }
        }
        for (k, p) in nl.pairs.iter().enumerate() {
            let (i, j) = (p[0] as usize, p[1] as usize);
            assert_eq!(po.flip[k], ids[j] < ids[i]);
            let (a, b) = po.roles(k, i, j);
            assert!(ids[a] < ids[b], "the smaller id first");
            let [sa, sb] = po.by_role(k);
            let of = |q: usize| po.start[q] as usize..po.start[q + 1] as usize;
            assert!(of(a).contains(&(sa as usize)) && of(b).contains(&(sb as usize)));
        }
        // built in parallel: the same order from pools of one and three threads
        for threads in [1, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let other = pool.install(|| nl.partner_order(&ids));
            assert_eq!(
                (&other.flip, &other.start, &other.slot),
                (&po.flip, &po.start, &po.slot),
                "{threads} threads"
            );
        }
    }

    #[test]
    fn half_list_equals_brute_force() {
        let (xs, rs, lo, h, skin) = sorted_spheres();
        let n = xs.len();
        let nl = NeighborList::build(&xs, &rs, &lo, h, skin, &[], 0.0);
        let coords: Vec<[u64; 3]> = xs.iter().map(|p| cell_coords(p, &lo, h)).collect();
        assert!(
            DenseGrid::new(&coords).is_some(),
            "the dense table is used here"
        );
        let brute = brute_pairs(&xs, &rs, skin);
        assert!(brute.len() > 100);
        assert_eq!(nl.pairs, brute);
        assert!(nl.is_consistent(n, &[]));
        let mut bad = nl.clone();
        bad.pairs[0][1] = n as u32;
        assert!(
            !bad.is_consistent(n, &[]),
            "a pair index out of range is refused"
        );
        let mut bad = nl.clone();
        bad.own_start[1] = bad.own_start[2] + 1;
        assert!(
            !bad.is_consistent(n, &[]),
            "offsets out of order are refused"
        );
    }
}
