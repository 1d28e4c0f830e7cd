//! Stage 1 of every step: neighbour lists with a Verlet skin, rebuilt only when needed.
//!
//! Particles are sorted by cell (cell size ≥ largest diameter + skin) at each rebuild, so
//! index order is spatial; the half list holds pairs (i, j), i < j, whose surfaces are
//! closer than the skin, sorted by i then j. `rev` lists, per particle, the pairs in which
//! it is the second body, so forces can be gathered per particle in a fixed order
//! (deterministic for any thread count). Wall candidates per particle come from parry's BVH.

use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct NeighborList {
    /// Pairs (i, j), i < j.
    pub pairs: Vec<[u32; 2]>,
    /// Pairs of particle i as first body: `own_start[i]..own_start[i+1]`.
    pub own_start: Vec<u32>,
    /// Pair indices where the particle is the second body (CSR).
    pub rev_start: Vec<u32>,
    pub rev: Vec<u32>,
    /// Inverse of `rev`: the slot of pair k in the reverse CSR (a permutation of 0..pairs).
    pub rev_pos: Vec<u32>,
    /// Wall candidates per particle (CSR): (mesh, triangle).
    pub wall_start: Vec<u32>,
    pub wall: Vec<(u16, u32)>,
    /// Positions at the build.
    pub x_build: Vec<V3>,
    /// Time of the build (for mesh displacement).
    pub t_build: f64,
    pub builds: u64,
}

/// Spatial order: particle indices sorted by (cell key, id). `h` is the cell size.
pub fn spatial_order(x: &[V3], id: &[u64], keep: &[bool], lo: &V3, h: f64) -> Vec<u32> {
    let mut keyed: Vec<(u64, u64, u32)> = (0..x.len())
        .filter(|&k| keep[k])
        .map(|k| (cell_key(&x[k], lo, h), id[k], k as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, _, k)| k).collect()
}

const BITS: u64 = 21;
const MASK: u64 = (1 << BITS) - 1;

#[inline]
fn cell_coords(p: &V3, lo: &V3, h: f64) -> [u64; 3] {
    let c = |a: f64, l: f64| (((a - l) / h).floor().max(0.0) as u64 + 1).min(MASK - 1);
    [c(p.x, lo.x), c(p.y, lo.y), c(p.z, lo.z)]
}

#[inline]
fn pack(c: [u64; 3]) -> u64 {
    (c[0] << (2 * BITS)) | (c[1] << BITS) | c[2]
}

#[inline]
pub fn cell_key(p: &V3, lo: &V3, h: f64) -> u64 {
    pack(cell_coords(p, lo, h))
}

impl NeighborList {
    /// Build from particles already in spatial order. `skin` is absolute (m).
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        x: &[V3],
        radius: &[f64],
        lo: &V3,
        h: f64,
        skin: f64,
        meshes: &[WallMesh],
        t: f64,
    ) -> NeighborList {
        let n = x.len();
        let keys: Vec<u64> = x.iter().map(|p| cell_key(p, lo, h)).collect();
        let lists: Vec<Vec<u32>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let c = cell_coords(&x[i], lo, h);
                let mut js = Vec::new();
                for dx in 0..3u64 {
                    for dy in 0..3u64 {
                        let (cx, cy) = (c[0] + dx - 1, c[1] + dy - 1);
                        let k_lo = pack([cx, cy, c[2] - 1]);
                        let k_hi = pack([cx, cy, c[2] + 1]);
                        let mut j = keys.partition_point(|&k| k < k_lo);
                        while j < n && keys[j] <= k_hi {
                            if j > i {
                                let reach = radius[i] + radius[j] + skin;
                                if (x[i] - x[j]).norm_squared() < reach * reach {
                                    js.push(j as u32);
                                }
                            }
                            j += 1;
                        }
                    }
                }
                js.sort_unstable();
                js
            })
            .collect();
        let mut own_start = Vec::with_capacity(n + 1);
        let mut pairs = Vec::new();
        own_start.push(0u32);
        for (i, js) in lists.iter().enumerate() {
            for &j in js {
                pairs.push([i as u32, j]);
            }
            own_start.push(pairs.len() as u32);
        }
        let mut count = vec![0u32; n + 1];
        for p in &pairs {
            count[p[1] as usize + 1] += 1;
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let rev_start = count.clone();
        let mut rev = vec![0u32; pairs.len()];
        let mut rev_pos = vec![0u32; pairs.len()];
        for (k, p) in pairs.iter().enumerate() {
            let slot = &mut count[p[1] as usize];
            rev[*slot as usize] = k as u32;
            rev_pos[k] = *slot;
            *slot += 1;
        }
        // wall candidates
        let cands: Vec<Vec<(u16, u32)>> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |scratch, i| {
                let mut out = Vec::new();
                for (m, mesh) in meshes.iter().enumerate() {
                    if mesh.removed {
                        continue;
                    }
                    scratch.clear();
                    let c_ref = mesh.pose.inverse_apply(&x[i]);
                    mesh.candidates(&c_ref, radius[i] + skin, scratch);
                    scratch.sort_unstable();
                    out.extend(scratch.iter().map(|&t| (m as u16, t)));
                }
                out
            })
            .collect();
        let mut wall_start = Vec::with_capacity(n + 1);
        let mut wall = Vec::new();
        wall_start.push(0);
        for c in cands {
            wall.extend(c);
            wall_start.push(wall.len() as u32);
        }
        NeighborList {
            pairs,
            own_start,
            rev_start,
            rev,
            rev_pos,
            wall_start,
            wall,
            x_build: x.to_vec(),
            t_build: t,
            builds: 0,
        }
    }

    #[inline]
    pub fn own(&self, i: usize) -> std::ops::Range<usize> {
        self.own_start[i] as usize..self.own_start[i + 1] as usize
    }
    #[inline]
    pub fn rev_of(&self, i: usize) -> &[u32] {
        &self.rev[self.rev_start[i] as usize..self.rev_start[i + 1] as usize]
    }
    #[inline]
    pub fn walls_of(&self, i: usize) -> &[(u16, u32)] {
        &self.wall[self.wall_start[i] as usize..self.wall_start[i + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_list_equals_brute_force() {
        let mut s: u64 = 7;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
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
        let nl = NeighborList::build(&xs, &rs, &lo, h, skin, &[], 0.0);
        let mut brute = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                if (xs[i] - xs[j]).norm() < rs[i] + rs[j] + skin {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(nl.pairs, brute);
        let total_rev: usize = (0..n).map(|i| nl.rev_of(i).len()).sum();
        assert_eq!(total_rev, brute.len());
        for (k, &slot) in nl.rev_pos.iter().enumerate() {
            assert_eq!(nl.rev[slot as usize] as usize, k);
        }
    }
}
