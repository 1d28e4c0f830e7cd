//! The ghost layer: copies of particles owned elsewhere, each with the shift of its image.
//!
//! A ghost is the same thing whether its owner is a periodic image of one of this
//! process's particles (the shift is a multiple of the period) or, later, a particle of
//! another process (the shift is zero): the pair list is built over the owners and the
//! ghosts, each ghost's state is gathered from its owner before it is read, and what a
//! pair gives the ghost goes back to its owner through the owner's share slots (see
//! [`super::PartnerOrder`]), summed with the owner's other shares.
//!
//! Periodic images: at each neighbour build the owners (wrapped into the box first, see
//! [`Periodic::wrap`]) within `reach` = cell size (largest diameter + skin) of a periodic
//! face get an image beyond the opposite face, one per combination of the faces they are
//! near (up to seven near a corner). With the period at least twice the reach, at most one
//! image of a particle can be within reach of another, so a pair across the boundary is
//! listed once: as (i, image of k) with i the owner of smaller index; the image of i seen
//! from k is skipped. Its history is keyed by the two ids like any pair, so it survives
//! the wrapping of either particle and the rebuilds.

use super::{cell_key, pack, CHUNK};
use crate::laws::V3;
use crate::particles::Particles;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The periodic axes of the domain box.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Periodic {
    /// Periodic along x, y, z.
    pub axes: [bool; 3],
    /// The box's lower corner (m).
    pub lo: V3,
    /// The box's upper corner (m).
    pub hi: V3,
}

impl Periodic {
    /// Whether any axis is periodic.
    pub fn is_on(&self) -> bool {
        self.axes.iter().any(|&a| a)
    }

    /// The period along each axis (m).
    pub fn period(&self) -> V3 {
        self.hi - self.lo
    }

    /// `x` brought back into `[lo, hi)` along the periodic axes, by one period (a particle
    /// moves less than the skin between two builds, far less than a period).
    #[inline]
    pub fn wrap(&self, x: &mut V3) {
        let l = self.period();
        for a in 0..3 {
            if !self.axes[a] {
                continue;
            }
            if x[a] >= self.hi[a] {
                x[a] -= l[a];
            } else if x[a] < self.lo[a] {
                x[a] += l[a];
            }
        }
    }

    /// The box out of which a particle is removed: the domain `lo`..`hi` (the simulation's,
    /// which may differ from the box the images were made for), unbounded along the
    /// periodic axes.
    pub fn exit_box(&self, lo: &V3, hi: &V3) -> (V3, V3) {
        let (mut lo, mut hi) = (*lo, *hi);
        for a in 0..3 {
            if self.axes[a] {
                lo[a] = f64::NEG_INFINITY;
                hi[a] = f64::INFINITY;
            }
        }
        (lo, hi)
    }
}

/// Copies of particles owned elsewhere. Ghost `g` stands at index `n + g` of a pair list
/// over `n` owners. `owner`, `id` and `shift` are the image's own, set at the build; what
/// it copies of its owner is [`GhostBodies`] (read through `Deref`, as `ghosts.x` like
/// `particles.x`).
#[derive(Debug, Clone, Default)]
pub struct Ghosts {
    /// The owner's index among this process's particles.
    pub owner: Vec<u32>,
    /// The owner's id (the pair history is keyed by ids).
    pub id: Vec<u64>,
    /// Position of the image relative to its owner (m).
    pub shift: Vec<V3>,
    /// Whether these are other ranks' particles (see `Ghosts::remote` in
    /// [`crate::parallel::decomp`]) rather than periodic images: `owner` then indexes the
    /// rank's copy of them, from which they are refreshed, and what a pair gives one has
    /// no share slot (its own rank computes it).
    pub remote: bool,
    /// The owners' state as the contact passes read it.
    pub bodies: GhostBodies,
}

/// What each ghost copies of its owner, the state the contact and conduction passes read
/// of a body: `radius`, `mass` and `material` set at the build, `x`, `v`, `omega` (and
/// `temperature` with heat transfer) gathered by [`Ghosts::refresh`] before each pass that
/// reads them.
#[derive(Debug, Clone, Default)]
pub struct GhostBodies {
    /// Position: the owner's plus the shift (m).
    pub x: Vec<V3>,
    /// Velocity, the owner's (m/s).
    pub v: Vec<V3>,
    /// Angular velocity, the owner's (rad/s).
    pub omega: Vec<V3>,
    /// Radius, the owner's (m).
    pub radius: Vec<f64>,
    /// Mass, the owner's (kg).
    pub mass: Vec<f64>,
    /// Material index, the owner's.
    pub material: Vec<u16>,
    /// Temperature, the owner's (K); empty without heat transfer.
    pub temperature: Vec<f64>,
}

impl std::ops::Deref for Ghosts {
    type Target = GhostBodies;

    fn deref(&self) -> &GhostBodies {
        &self.bodies
    }
}

/// Body `j` of a pair list over `own.len()` owners: owner `j`, or ghost `j − own.len()`.
#[inline(always)]
pub fn body<T: Copy>(own: &[T], ghost: &[T], j: usize) -> T {
    match own.get(j) {
        Some(&o) => o,
        None => ghost[j - own.len()],
    }
}

impl Ghosts {
    /// The number of ghosts.
    pub fn len(&self) -> usize {
        self.owner.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.owner.is_empty()
    }

    /// The periodic images within `reach` of the box of the owners at `x` (wrapped into
    /// the box), in spatial order: sorted by (cell key with origin `origin` and cell size
    /// `h`, owner id, which image), so the same for any thread count. The gathered fields
    /// are filled by [`Ghosts::refresh`].
    pub fn images(per: &Periodic, p: &Particles, x: &[V3], origin: &V3, h: f64) -> Ghosts {
        let l = per.period();
        let reach = h;
        // (key, id, image, owner, shift)
        let mut found: Vec<(u64, u64, u8, u32, V3)> = Vec::new();
        for (k, xk) in x.iter().enumerate() {
            // per axis the shifts of the images: 0, and ±L when near a face
            let mut opts = [[0.0f64; 2]; 3];
            let mut count = [1usize; 3];
            for a in 0..3 {
                if !per.axes[a] {
                    continue;
                }
                if xk[a] < per.lo[a] + reach {
                    opts[a][1] = l[a];
                    count[a] = 2;
                } else if xk[a] >= per.hi[a] - reach {
                    opts[a][1] = -l[a];
                    count[a] = 2;
                }
            }
            if count == [1, 1, 1] {
                continue;
            }
            for cx in 0..count[0] {
                for cy in 0..count[1] {
                    for cz in 0..count[2] {
                        if cx + cy + cz == 0 {
                            continue;
                        }
                        let s = V3::new(opts[0][cx], opts[1][cy], opts[2][cz]);
                        let image = (cx * 4 + cy * 2 + cz) as u8;
                        let at = xk + s;
                        found.push((cell_key(&at, origin, h), p.id[k], image, k as u32, s));
                    }
                }
            }
        }
        found.sort_unstable_by_key(|f| (f.0, f.1, f.2));
        let owner: Vec<u32> = found.iter().map(|f| f.3).collect();
        let pick = |a: &[f64]| owner.iter().map(|&o| a[o as usize]).collect::<Vec<f64>>();
        let bodies = GhostBodies {
            x: found.iter().map(|f| x[f.3 as usize] + f.4).collect(),
            v: vec![V3::zeros(); found.len()],
            omega: vec![V3::zeros(); found.len()],
            radius: pick(&p.radius),
            mass: pick(&p.mass),
            material: owner.iter().map(|&o| p.material[o as usize]).collect(),
            temperature: Vec::new(),
        };
        Ghosts {
            id: found.iter().map(|f| f.1).collect(),
            shift: found.iter().map(|f| f.4).collect(),
            owner,
            remote: false,
            bodies,
        }
    }

    /// The gather of every step: each ghost's position (owner + shift), velocity, angular
    /// velocity, radius (0 once the owner has left the domain) and temperature from its
    /// owner.
    pub fn refresh(&mut self, p: &Particles) {
        if self.is_empty() {
            return;
        }
        self.refresh_motion(p);
        let Ghosts {
            owner,
            shift,
            bodies:
                GhostBodies {
                    x,
                    radius,
                    temperature,
                    ..
                },
            ..
        } = self;
        x.par_iter_mut()
            .zip(radius.par_iter_mut())
            .zip(owner.par_iter().zip(shift.par_iter()))
            .with_min_len(CHUNK)
            .for_each(|((x, r), (&o, s))| {
                *x = p.x[o as usize] + s;
                *r = p.radius[o as usize];
            });
        if let Some(th) = &p.thermal {
            temperature.clear();
            temperature.extend(owner.iter().map(|&o| th.temperature[o as usize]));
        }
    }

    /// The velocities alone (the surface-heating pass reads the end-of-step velocities).
    pub fn refresh_motion(&mut self, p: &Particles) {
        let Ghosts {
            owner,
            bodies: GhostBodies { v, omega, .. },
            ..
        } = self;
        v.par_iter_mut()
            .zip(omega.par_iter_mut())
            .zip(owner.par_iter())
            .with_min_len(CHUNK)
            .for_each(|((v, w), &o)| {
                *v = p.v[o as usize];
                *w = p.omega[o as usize];
            });
    }
}

/// The pairs (i, n + g) of owners i and ghosts g whose surfaces are closer than the skin,
/// with i below the ghost's owner (each pair across the boundary once), per owner sorted
/// by ghost: as a CSR over the `n` owners (`start`, pairs). `x`, `radius` are the owners in
/// spatial order; the ghosts are in the spatial order of [`Ghosts::images`] with the same
/// `origin` and `h`. Only owners within `h` of a periodic face can reach a ghost.
pub fn ghost_pairs(
    per: &Periodic,
    x: &[V3],
    radius: &[f64],
    g: &Ghosts,
    origin: &V3,
    h: f64,
    skin: f64,
) -> (Vec<u32>, Vec<[u32; 2]>) {
    let near_face =
        |p: &V3| (0..3).any(|a| per.axes[a] && (p[a] < per.lo[a] + h || p[a] >= per.hi[a] - h));
    let grid = Grid { origin, h, skin };
    pairs_with_ghosts(x, radius, g, &grid, near_face, |i, q| {
        (g.owner[q] as usize) > i
    })
}

/// The pairs (i, n + g) of this rank's particles i and the ghosts g of other ranks'
/// particles ([`Ghosts::remote`]) whose surfaces are closer than the skin, per particle
/// sorted by ghost, as [`ghost_pairs`] gives them. Every such pair is listed, on both of
/// its particles' ranks: each rank evaluates it for its own particle. Only particles within
/// the reach `h` of another slab of `s` (this rank is `rank`) can reach a ghost.
pub fn remote_pairs(
    s: &crate::parallel::decomp::Slabs,
    rank: usize,
    x: &[V3],
    radius: &[f64],
    g: &Ghosts,
    grid: &Grid,
) -> (Vec<u32>, Vec<[u32; 2]>) {
    let near_cut = |p: &V3| {
        [rank.wrapping_sub(1), rank + 1]
            .iter()
            .any(|&r| r < s.ranks() && s.near(r, p))
    };
    pairs_with_ghosts(x, radius, g, grid, near_cut, |_, _| true)
}

/// The neighbour grid of a ghost search: origin and cell size of the ghosts' spatial
/// order, and the Verlet skin.
#[derive(Debug, Clone, Copy)]
pub struct Grid<'a> {
    /// The grid's origin (m): below every particle and ghost.
    pub origin: &'a V3,
    /// The cell size (m): the largest diameter + skin.
    pub h: f64,
    /// The Verlet skin (m).
    pub skin: f64,
}

/// The owner–ghost pairs closer than the skin, of the owners that `may_reach` a ghost,
/// those that `listed` (owner index, ghost index) accepts, as a CSR over the owners.
fn pairs_with_ghosts(
    x: &[V3],
    radius: &[f64],
    g: &Ghosts,
    grid: &Grid,
    may_reach: impl Fn(&V3) -> bool + Sync,
    listed: impl Fn(usize, usize) -> bool + Sync,
) -> (Vec<u32>, Vec<[u32; 2]>) {
    let Grid { origin, h, skin } = *grid;
    let n = x.len();
    let keys: Vec<u64> = g.x.iter().map(|p| cell_key(p, origin, h)).collect();
    debug_assert!(keys.windows(2).all(|w| w[0] <= w[1]));
    let chunks: Vec<(Vec<[u32; 2]>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|b| {
            let (i0, i1) = (b * CHUNK, ((b + 1) * CHUNK).min(n));
            let mut pairs = Vec::new();
            let mut counts = Vec::with_capacity(i1 - i0);
            for i in i0..i1 {
                let before = pairs.len();
                if !g.is_empty() && may_reach(&x[i]) {
                    let c = super::cell_coords(&x[i], origin, h);
                    let ri = radius[i] + skin;
                    for cx in c[0] - 1..=c[0] + 1 {
                        for cy in c[1] - 1..=c[1] + 1 {
                            let (k_lo, k_hi) = (pack([cx, cy, c[2] - 1]), pack([cx, cy, c[2] + 1]));
                            let range = keys.partition_point(|&k| k < k_lo)
                                ..keys.partition_point(|&k| k <= k_hi);
                            for q in range {
                                let reach = ri + g.radius[q];
                                if listed(i, q) && (x[i] - g.x[q]).norm_squared() < reach * reach {
                                    pairs.push([i as u32, (n + q) as u32]);
                                }
                            }
                        }
                    }
                }
                counts.push((pairs.len() - before) as u32);
            }
            (pairs, counts)
        })
        .collect();
    let mut start = Vec::with_capacity(n + 1);
    start.push(0u32);
    let mut pairs = Vec::with_capacity(chunks.iter().map(|c| c.0.len()).sum());
    for (ps, counts) in &chunks {
        pairs.extend_from_slice(ps);
        for &c in counts {
            start.push(start.last().copied().unwrap_or(0) + c);
        }
    }
    (start, pairs)
}
