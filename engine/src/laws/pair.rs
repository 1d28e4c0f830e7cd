//! Effective material parameters of a pair, LIGGGHTS conventions
//! (docs/physics.md#effective-parameters).

/// Effective Young's modulus `1/Y* = (1−ν_i²)/Y_i + (1−ν_j²)/Y_j` (Pa).
pub fn effective_youngs(y_i: f64, nu_i: f64, y_j: f64, nu_j: f64) -> f64 {
    1.0 / ((1.0 - nu_i * nu_i) / y_i + (1.0 - nu_j * nu_j) / y_j)
}

/// Effective shear modulus `1/G* = 2(2−ν_i)(1+ν_i)/Y_i + 2(2−ν_j)(1+ν_j)/Y_j` (Pa).
pub fn effective_shear(y_i: f64, nu_i: f64, y_j: f64, nu_j: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / y_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / y_j)
}

/// Damping ratio factor `β_e = ln e / sqrt(ln² e + π²)` (≤ 0; 0 for e = 1).
pub fn beta_e(e: f64) -> f64 {
    let l = e.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// `R* = R_i R_j / (R_i + R_j)`; pass `f64::INFINITY` for a wall to get `R_i`.
pub fn effective_radius(r_i: f64, r_j: f64) -> f64 {
    if r_j.is_infinite() {
        r_i
    } else {
        r_i * r_j / (r_i + r_j)
    }
}

/// `m* = m_i m_j / (m_i + m_j)`; pass `f64::INFINITY` for a wall to get `m_i`.
pub fn effective_mass(m_i: f64, m_j: f64) -> f64 {
    if m_j.is_infinite() {
        m_i
    } else {
        m_i * m_j / (m_i + m_j)
    }
}

/// Everything a contact needs about a material pair, mixed once at start-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoeff {
    /// Y* (Pa)
    pub y_star: f64,
    /// G* (Pa)
    pub g_star: f64,
    /// ln e / sqrt(ln²e + π²)
    pub beta_e: f64,
    /// coefficient of restitution e
    pub e: f64,
    /// coefficient of friction μ
    pub mu: f64,
    /// coefficient of rolling friction μ_r (`coefficientRollingFriction`; 0 when not given)
    pub mu_r: f64,
    /// Nguyen partition: share of the first body (docs/physics.md#nguyen-partition)
    pub beta_i: f64,
    /// Contact conductance factor `4 λ_i λ_j / (λ_i + λ_j)` (W/(m K)); 0 when unknown.
    pub lambda_eff: f64,
    /// Hertz damping factors, precomputed: sqrt(2 Y*), sqrt(8 G*).
    pub sqrt_2y: f64,
    /// sqrt(8 G*) (sqrt(Pa)), the tangential damping factor of Hertz–Mindlin.
    pub sqrt_8g: f64,
    /// The pair's restitution table of `hertz/vel_dependent` (`cor_lookup`), an index into
    /// the law's tables; [`crate::laws::hertz_vel_dependent::NO_TABLE`] without one.
    pub cor: u32,
}

impl PairCoeff {
    /// Mix a pair from the two materials' (Y, ν), the pair's e and μ, the partition share
    /// of body i and the conductance factor.
    #[allow(
        clippy::too_many_arguments,
        reason = "the two materials' (Y, ν) and the pair's four values, each a different quantity; called by the set-up and the tests"
    )]
    pub fn mix(
        y_i: f64,
        nu_i: f64,
        y_j: f64,
        nu_j: f64,
        e: f64,
        mu: f64,
        beta_i: f64,
        lambda_eff: f64,
    ) -> Self {
        let y_star = effective_youngs(y_i, nu_i, y_j, nu_j);
        let g_star = effective_shear(y_i, nu_i, y_j, nu_j);
        PairCoeff {
            y_star,
            g_star,
            beta_e: beta_e(e),
            e,
            mu,
            mu_r: 0.0,
            beta_i,
            lambda_eff,
            sqrt_2y: (2.0 * y_star).sqrt(),
            sqrt_8g: (8.0 * g_star).sqrt(),
            cor: crate::laws::hertz_vel_dependent::NO_TABLE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glass_pair_matches_hand_computation() {
        // Chung & Ooi T1 glass: E = 48 GPa, ν = 0.2: Y* = E / (2 (1 − ν²)) = 25 GPa.
        let y = effective_youngs(48e9, 0.2, 48e9, 0.2);
        assert!((y - 25e9).abs() < 1e-3);
        // G*: 1/G* = 2·2·(1.8·1.2)/48e9 → G* = 48e9 / 8.64
        let g = effective_shear(48e9, 0.2, 48e9, 0.2);
        assert!((g - 48e9 / 8.64).abs() / g < 1e-14);
        assert_eq!(beta_e(1.0), 0.0);
        // e = 0.5: ln 0.5 = −0.6931472; β = −0.6931472 / sqrt(0.4804530 + 9.8696044) = −0.2154538
        assert!((beta_e(0.5) + 0.215_453_8).abs() < 1e-7);
        assert_eq!(effective_radius(0.01, f64::INFINITY), 0.01);
        assert_eq!(effective_radius(0.01, 0.01), 0.005);
    }
}
