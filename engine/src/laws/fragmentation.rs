//! `hertz/fragmentation/bruchmueller`: Hertz–Mindlin (unchanged forces) with impact
//! breakage of the particles.
//!
//! The breakage model is that of Vogel & Peukert (2003, "Breakage behaviour of different
//! materials — construction of a mastercurve for the breakage probability", Powder
//! Technology 129) as Bruchmüller et al. (2011, "Modelling discrete fragmentation of
//! brittle particles", Powder Technology 208) use it in DEM:
//!
//! - **impact energy**: each impact of a particle counts once, at the contact's birth (its
//!   first approaching step), with its mass-specific energy `E_i` (J/kg): the kinetic
//!   energy of the normal relative motion in the centre-of-mass frame per total mass,
//!   `E_i = ½ m* v_n² / (m_i + m_j)` for two particles (`m* = m_i m_j / (m_i + m_j)`, the
//!   same for both), `E_i = ½ v_n²` against a wall (the definition of the open
//!   `hertz/break` law of LIGGGHTS-PFM); `v_n` is the normal approach speed at birth;
//! - **threshold**: an impact counts only above `E_0 = breakageE0timesD / d` (d the
//!   particle's diameter: the size dependence of the threshold, Vogel & Peukert's
//!   `x W_m,min`), and then by its excess, `W = Σ (E_i − E_0)`;
//! - **probability**: `P = 1 − exp(−f_Mat d W)` with `f_Mat` = `breakageProbabilityParam`
//!   (kg/(J m));
//! - **fragment size**: `t10 = A P` (%) with `A` = `breakageSizeParam` (%), the mass
//!   percentage of the fragments finer than a tenth of the parent's size;
//! - **fracture energy** (defined here: the vendor does not publish it): a fraction
//!   η = `energyDissipationCoeff` ∈ [0, 1] of each counted impact's excess energy,
//!   `η m (E_i − E_0)`, goes into new surface, at most the particle's share of what the
//!   impact's damping dissipates, `m (1 − e²) E_i` (e the contact's restitution; the two
//!   shares of a pair impact add to `½ m* v_n² (1 − e²)`): `m min(η (E_i − E_0), (1 − e²)
//!   E_i)`. It is taken from the heat the impact's damping gives the particle and reported
//!   as breakage energy.
//!
//! The breakage of a particle is drawn at the end of each step in which it had counted
//! impacts: with `P_old` before and `P_new` after them, it breaks with the conditional
//! probability `(P_new − P_old) / (1 − P_old)`, so that the probability of having broken
//! after any sequence of impacts is `P(W)`. The draw is a hash of the particle's id and
//! the step ([`unit`]): the same for any thread count and on restart. After a breakage
//! the particle's accumulated energy starts again from zero.
//!
//! Unresolved (`unresolved_fragmentation = "on"`), the particle stays and its breakage
//! state ([`BreakState`]) is an output. Resolved (the default), a broken particle is
//! replaced between two steps, as soon as its free radius allows, by fragments
//! ([`fragments`]).

use super::normal::{Hertz, NormalCoeffs, NormalLaw};
use super::pair::PairCoeff;
use super::V3;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// The law: Hertz's forces, the impact speed at the contact's birth in its state.
#[derive(Debug, Clone, Copy, Default)]
pub struct HertzFragmentation;

impl NormalLaw for HertzFragmentation {
    const NAME: &'static str = "hertz/fragmentation/bruchmueller";
    /// The normal approach speed at the contact's birth: 0 until the contact first
    /// approaches, `+v_n` in the step of its birth (the impact is counted then), `−v_n`
    /// in the later steps.
    type State = f64;
    #[inline(always)]
    fn advance(&self, s: f64, vn: f64) -> f64 {
        if s != 0.0 {
            -s.abs()
        } else {
            (-vn).max(0.0)
        }
    }
    #[inline(always)]
    fn coeffs(&self, p: &PairCoeff, delta: f64, r_star: f64, m_star: f64) -> NormalCoeffs {
        Hertz.coeffs(p, delta, r_star, m_star)
    }
    fn stored_energy(&self, p: &PairCoeff, delta: f64, r_star: f64, m_star: f64) -> f64 {
        Hertz.stored_energy(p, delta, r_star, m_star)
    }
    #[inline(always)]
    fn dkt_ddelta(&self, c: &NormalCoeffs, delta: f64) -> f64 {
        Hertz.dkt_ddelta(c, delta)
    }
    #[inline(always)]
    fn impact_speed(&self, s: &f64) -> f64 {
        s.max(0.0)
    }
}

/// The mass-specific impact energy of a particle–particle impact at normal approach speed
/// `vn` (J/kg): `½ m* v_n² / (m_i + m_j)`.
#[inline]
pub fn pair_impact_energy(mi: f64, mj: f64, vn: f64) -> f64 {
    let m_star = mi * mj / (mi + mj);
    0.5 * m_star * vn * vn / (mi + mj)
}

/// The mass-specific impact energy of a particle–wall impact (J/kg): `½ v_n²`.
#[inline]
pub fn wall_impact_energy(vn: f64) -> f64 {
    0.5 * vn * vn
}

/// A material's breakage parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BreakageParams {
    /// `breakageE0timesD` (J m/kg): the threshold energy times the diameter.
    pub e0_times_d: f64,
    /// `breakageProbabilityParam` f_Mat (kg/(J m)).
    pub f_mat: f64,
    /// `breakageSizeParam` A (%): `t10 = A P`.
    pub size_param: f64,
    /// `energyDissipationCoeff` η: the fraction of a counted impact's excess energy the
    /// fracture takes.
    pub dissipation: f64,
}

impl BreakageParams {
    /// The threshold `E_0 = breakageE0timesD / d` (J/kg) of diameter `d` (m).
    #[inline]
    pub fn threshold(&self, d: f64) -> f64 {
        self.e0_times_d / d
    }
    /// `P = 1 − exp(−f_Mat d W)` at diameter `d` (m) and accumulated excess energy `w` (J/kg).
    #[inline]
    pub fn probability(&self, d: f64, w: f64) -> f64 {
        -(-self.f_mat * d * w).exp_m1()
    }
    /// `t10 = A P` (%).
    #[inline]
    pub fn t10(&self, p: f64) -> f64 {
        self.size_param * p
    }
}

/// The breakage of a run: the parameters by material (`None`: the material does not
/// break), which contacts count impacts, and the mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Fragmentation {
    /// Breakage parameters by material index.
    pub materials: Vec<Option<BreakageParams>>,
    /// The particle contact model is the law: its impacts count.
    pub pair: bool,
    /// The wall contact model is the law: its impacts count.
    pub wall: bool,
    /// `unresolved_fragmentation = "off"`: broken particles are replaced by fragments.
    pub resolved: bool,
}

/// One particle's breakage state (only with the law).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BreakState {
    /// Accumulated excess impact energy `W = Σ (E_i − E_0)` since the particle's last
    /// breakage (J/kg).
    pub energy: f64,
    /// Breakage probability `P(W)` of that energy.
    pub probability: f64,
    /// `t10` of the particle's last breakage (%; 0 before any).
    pub t10: f64,
    /// Breakages of the particle (unresolved), or generations of breakage it descends
    /// from (resolved: 1 for a fragment, which does not break again).
    pub count: u32,
}

impl BreakState {
    /// The state as the frames write it: W (J/kg), P, t10 (%), count.
    pub fn columns(&self) -> [f64; 4] {
        [self.energy, self.probability, self.t10, self.count as f64]
    }
}

/// What the impacts of one step did to a particle.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepOutcome {
    /// The particle broke in this step.
    pub broke: bool,
    /// The fracture energy of the step's counted impacts, `m Σ min(η (E_i − E_0), (1 −
    /// e_i²) E_i)` (J).
    pub fracture_energy: f64,
}

/// A number in [0, 1) from the particle id and the step: a SplitMix64 hash (Steele, Lea &
/// Flood 2014) of the two, its top 53 bits.
pub fn unit(id: u64, step: u64) -> f64 {
    let mut z = id
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(step.wrapping_mul(0xD1B5_4A32_D192_ED03))
        .wrapping_add(0x2545_F491_4F6C_DD1D);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The impacts of one step on a particle of diameter `d` (m) and mass `m` (kg), id `id`, in
/// state `s`, each its energy `E_i` (J/kg) and its contact's restitution `e_i`: the counted
/// ones accumulated, the probability updated and the breakage drawn (see the module's
/// documentation), the fracture energy capped by each impact's dissipation. On a breakage
/// the state records `t10` and the count, and its energy starts again.
pub fn step(
    b: &BreakageParams,
    s: &mut BreakState,
    impacts: &[(f64, f64)],
    d: f64,
    m: f64,
    id: u64,
    step: u64,
) -> StepOutcome {
    let e0 = b.threshold(d);
    let excess: f64 = impacts.iter().map(|&(e, _)| (e - e0).max(0.0)).sum();
    if excess.is_nan() || excess <= 0.0 {
        return StepOutcome::default();
    }
    let fracture: f64 = impacts
        .iter()
        .filter(|&&(e, _)| e > e0)
        .map(|&(e, cor)| (b.dissipation * (e - e0)).min((1.0 - cor * cor) * e))
        .sum();
    let p_old = s.probability;
    s.energy += excess;
    let p_new = b.probability(d, s.energy);
    s.probability = p_new;
    let q = (p_new - p_old) / (1.0 - p_old);
    let broke = unit(id, step) < q;
    if broke {
        s.t10 = b.t10(p_new);
        s.count += 1;
        s.energy = 0.0;
        s.probability = 0.0;
    }
    StepOutcome {
        broke,
        fracture_energy: m * fracture,
    }
}

/// The fragment arrangements: unit directions of the fragments' centres (vertices of a
/// polyhedron centred on the parent's centre, so that their mass centre is the parent's)
/// and the least distance between two of them.
const ARRANGEMENTS: [(&[[f64; 3]], f64); 5] = [
    (&[[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]], 2.0),
    (
        &[
            [1.0, 0.0, 0.0],
            [-0.5, 0.866_025_403_784_438_6, 0.0],
            [-0.5, -0.866_025_403_784_438_6, 0.0],
        ],
        1.732_050_807_568_877_2,
    ),
    (
        &[
            [
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
            [
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
        ],
        1.632_993_161_855_452,
    ),
    (
        &[
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
        ],
        std::f64::consts::SQRT_2,
    ),
    (
        &[
            [
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
            [
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
            [
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
            [
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                0.577_350_269_189_625_8,
            ],
            [
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
                -0.577_350_269_189_625_8,
            ],
        ],
        1.154_700_538_379_251_5,
    ),
];

/// The fragments' radii are this fraction of the radius at which neighbouring fragments
/// would touch: a gap between them, so that they start without contact.
pub const GAP: f64 = 0.999;

/// The least free radius, as a fraction of the parent's radius, in which a particle is
/// broken: a parent overlapping a neighbour by more keeps waiting for a later build.
pub const MIN_FREE: f64 = 0.5;

/// The number of fragments of a breakage of size `t10` (%): the equal fragments whose size
/// is the median of a Gaudin–Schuhmann distribution through `t10` (mass passing size x
/// `F(x) = (x/d)^α`, `F(d/10) = t10`: `α = log10(100 / t10)`, median `x50 = d 2^(−1/α)`,
/// count `(d / x50)³ = 2^(3/α)`), rounded down to an arrangement (2, 3, 4, 6 or 8).
pub fn fragment_count(t10: f64) -> usize {
    let alpha = (100.0 / t10).log10();
    let target = if alpha > 0.0 {
        (3.0 / alpha).exp2()
    } else {
        f64::INFINITY
    };
    ARRANGEMENTS
        .iter()
        .map(|a| a.0.len())
        .filter(|&n| n as f64 <= target)
        .max()
        .unwrap_or(2)
}

/// The fragments' radius as a fraction of the free radius, for `n` fragments.
fn radius_fraction(n: usize) -> (&'static [[f64; 3]], f64, f64) {
    let (dirs, s) = ARRANGEMENTS
        .iter()
        .find(|a| a.0.len() == n)
        .copied()
        .unwrap_or(ARRANGEMENTS[0]);
    // centres at c = R' − r, neighbours at s c = 2 r: r = s R' / (2 + s)
    let r_touch = s / (2.0 + s);
    (dirs, r_touch, GAP * r_touch)
}

/// The equivalent radius, as a fraction of the parent's, of the smallest fragments a
/// breakage can give (`n` up to that of `t10_max`, free radius [`MIN_FREE`] R) for the
/// time-step analysis: the fragments keep the parent's mass in a smaller volume, so their
/// density is `ρ R³ / (n r³)`; a Rayleigh or Hertz time `∝ r sqrt(ρ_f)` is that of a
/// particle of the parent's density and radius `sqrt(R³ / (n r))`.
pub fn smallest_equivalent_radius(t10_max: f64) -> f64 {
    let n_max = fragment_count(t10_max.max(1e-300));
    ARRANGEMENTS
        .iter()
        .map(|a| a.0.len())
        .filter(|&n| n <= n_max)
        .map(|n| {
            let r = MIN_FREE * radius_fraction(n).2;
            (1.0 / (n as f64 * r)).sqrt()
        })
        .fold(1.0, f64::min)
}

/// One fragment of a breakage, relative to its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fragment {
    /// Centre relative to the parent's centre (m).
    pub offset: V3,
    /// Radius (m).
    pub radius: f64,
    /// Mass (kg): the parent's over the count.
    pub mass: f64,
    /// Moment of inertia, `2/5 m r²` (kg m²).
    pub inertia: f64,
    /// Velocity (m/s).
    pub v: V3,
    /// Angular velocity (rad/s).
    pub omega: V3,
}

/// The fragments of a parent of mass `m`, inertia `inertia`, velocity `v` and spin `omega`
/// broken with `t10`, placed in the sphere of radius `free` about its centre, and the
/// change of kinetic energy (J, after − before).
///
/// [`fragment_count`] equal fragments of mass `m / n`, their centres on the vertices of an
/// arrangement centred on the parent's centre, their radius such that they lie inside
/// `free` with a gap between each other ([`GAP`]). They move as one rigid body: `v_f = v +
/// ω' × r_f`, spin `ω'`, with `ω' = J⁻¹ I ω` (J the fragments' inertia tensor about the
/// centre, their own spins included) so that they keep the parent's momentum (`Σ m_f r_f
/// = 0`) and angular momentum `I ω` (about the centre; about any point with the
/// momentum). Their kinetic energy is `½ m v² + ½ ω'·J ω'`: the change
/// `½ (Iω)·(J⁻¹ − I⁻¹)(Iω)` is returned, for the breakage energy.
pub fn fragments(
    t10: f64,
    free: f64,
    m: f64,
    inertia: f64,
    v: V3,
    omega: V3,
) -> (Vec<Fragment>, f64) {
    let n = fragment_count(t10);
    let (dirs, r_touch, r_frac) = radius_fraction(n);
    let r = r_frac * free;
    let c = free * (1.0 - r_touch);
    let mf = m / n as f64;
    let i_f = 0.4 * mf * r * r;
    let offsets: Vec<V3> = dirs.iter().map(|d| V3::new(d[0], d[1], d[2]) * c).collect();
    let mut j = Matrix3::identity() * (i_f * n as f64);
    for o in &offsets {
        j += (Matrix3::identity() * o.norm_squared() - o * o.transpose()) * mf;
    }
    let l = omega * inertia;
    let w = j.try_inverse().map_or(omega, |ji| ji * l);
    let ke_change = 0.5 * w.dot(&(j * w)) - 0.5 * inertia * omega.norm_squared();
    let frags = offsets
        .iter()
        .map(|&o| Fragment {
            offset: o,
            radius: r,
            mass: mf,
            inertia: i_f,
            v: v + w.cross(&o),
            omega: w,
        })
        .collect();
    (frags, ke_change)
}

#[cfg(test)]
mod tests {
    use super::*;

    const B: BreakageParams = BreakageParams {
        e0_times_d: 0.2,
        f_mat: 3.0,
        size_param: 40.0,
        dissipation: 0.1,
    };

    #[test]
    fn the_probability_follows_vogel_and_peukert() {
        let d = 0.01;
        assert_eq!(B.threshold(d), 20.0);
        let w = 15.0;
        assert!((B.probability(d, w) - (1.0 - (-3.0 * 0.01 * 15.0f64).exp())).abs() < 1e-15);
        assert_eq!(B.t10(0.5), 20.0);
        // the impact energies: the centre-of-mass kinetic energy per total mass
        let (mi, mj, v) = (2.0, 3.0, 4.0);
        let ecm = 0.5 * (mi * mj / (mi + mj)) * v * v;
        assert!((pair_impact_energy(mi, mj, v) - ecm / (mi + mj)).abs() < 1e-14);
        assert_eq!(wall_impact_energy(3.0), 4.5);
    }

    #[test]
    fn impacts_below_the_threshold_do_not_count() {
        let mut s = BreakState::default();
        let o = step(&B, &mut s, &[(19.0, 0.5), (20.0, 0.5)], 0.01, 1.0, 7, 1);
        assert_eq!(o, StepOutcome::default());
        assert_eq!(s, BreakState::default());
        // two counted impacts: their excesses add, the fracture energy η m ΣΔE
        let o = step(
            &B,
            &mut s,
            &[(25.0, 0.5), (22.0, 0.5), (3.0, 0.5)],
            0.01,
            2.0,
            7,
            2,
        );
        if !o.broke {
            assert_eq!(s.energy, 7.0);
            assert!((s.probability - B.probability(0.01, 7.0)).abs() < 1e-16);
        }
        assert!((o.fracture_energy - 0.1 * 2.0 * 7.0).abs() < 1e-14);
    }

    #[test]
    fn the_fracture_energy_is_at_most_the_impact_s_dissipation() {
        // η = 0.9 of the excess 5 J/kg at E = 25 J/kg: 4.5 J/kg; an impact at e = 0.95
        // dissipates (1 − 0.9025) 25 = 2.4375 J/kg, one at e = 0.5 18.75 J/kg
        let b = BreakageParams {
            dissipation: 0.9,
            ..B
        };
        let mut s = BreakState::default();
        let o = step(&b, &mut s, &[(25.0, 0.95), (25.0, 0.5)], 0.01, 2.0, 7, 3);
        assert!((o.fracture_energy - 2.0 * (2.4375 + 4.5)).abs() < 1e-12);
    }

    #[test]
    fn the_draws_are_uniform() {
        // the mean and the fraction below 0.3 of 10⁵ draws, against their binomial 4σ
        let n = 100_000;
        let u: Vec<f64> = (0..n).map(|k| unit(k as u64, 12_345)).collect();
        assert!(u.iter().all(|&x| (0.0..1.0).contains(&x)));
        let mean = u.iter().sum::<f64>() / n as f64;
        assert!(
            (mean - 0.5).abs() < 4.0 * (1.0 / 12.0 / n as f64).sqrt(),
            "{mean}"
        );
        let below = u.iter().filter(|&&x| x < 0.3).count() as f64 / n as f64;
        assert!(
            (below - 0.3).abs() < 4.0 * (0.21 / n as f64).sqrt(),
            "{below}"
        );
    }

    #[test]
    fn the_count_follows_the_median_of_the_size_distribution() {
        // 2^(3/α), α = log10(100/t10): t10 = 10 % gives 8, 1 % gives 2.83, 5 % 4.9
        assert_eq!(fragment_count(10.0), 8);
        assert_eq!(fragment_count(1.0), 2);
        assert_eq!(fragment_count(5.0), 4);
        assert_eq!(fragment_count(2.0), 3);
        assert_eq!(fragment_count(0.0), 2);
        assert_eq!(fragment_count(100.0), 8);
    }

    #[test]
    fn fragments_keep_mass_momentum_and_angular_momentum_and_lie_apart_inside() {
        let (m, r) = (0.01, 0.005);
        let i = 0.4 * m * r * r;
        let v = V3::new(1.0, -2.0, 0.5);
        let w = V3::new(30.0, -10.0, 70.0);
        for t10 in [0.5, 2.0, 5.0, 8.0, 30.0] {
            let free = 0.8 * r;
            let (f, dke) = fragments(t10, free, m, i, v, w);
            let mass: f64 = f.iter().map(|f| f.mass).sum();
            assert!((mass / m - 1.0).abs() < 1e-15, "{t10}");
            let p: V3 = f.iter().map(|f| f.v * f.mass).sum();
            assert!((p - v * m).norm() < 1e-15 * m * v.norm(), "{t10}");
            let l: V3 = f
                .iter()
                .map(|f| f.offset.cross(&f.v) * f.mass + f.omega * f.inertia)
                .sum();
            assert!(
                (l - w * i).norm() < 1e-12 * i * w.norm(),
                "{t10}: {l} vs {}",
                w * i
            );
            let ke0 = 0.5 * m * v.norm_squared() + 0.5 * i * w.norm_squared();
            let ke1: f64 = f
                .iter()
                .map(|f| {
                    0.5 * f.mass * f.v.norm_squared() + 0.5 * f.inertia * f.omega.norm_squared()
                })
                .sum();
            assert!((ke1 - ke0 - dke).abs() < 1e-12 * ke0, "{t10}");
            for (a, fa) in f.iter().enumerate() {
                assert!(fa.offset.norm() + fa.radius < free, "{t10}: outside");
                for fb in &f[a + 1..] {
                    let gap = (fa.offset - fb.offset).norm() - fa.radius - fb.radius;
                    assert!(gap > 0.0, "{t10}: fragments overlap by {}", -gap);
                }
            }
        }
    }

    #[test]
    fn a_contact_counts_its_impact_once_at_its_birth() {
        let law = HertzFragmentation;
        let s = law.advance(0.0, 0.2);
        assert_eq!(law.impact_speed(&s), 0.0);
        let s = law.advance(s, -2.0);
        assert_eq!(law.impact_speed(&s), 2.0);
        let s = law.advance(s, -3.0);
        assert_eq!(law.impact_speed(&s), 0.0);
        assert_eq!(s, -2.0);
        assert_eq!(law.impact_speed(&law.advance(s, 1.0)), 0.0);
    }
}
