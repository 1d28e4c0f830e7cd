//! Time-step analysis (DESIGN.md §1.8).
//!
//! * Rayleigh time `t_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766)`, `G = Y / (2(1+ν))`,
//!   minimum over the particle materials with their smallest radius.
//! * Hertz contact time `t_H = 2.87 (m*² / (R* Y*² v_max))^(1/5)`, minimum over the
//!   particle–particle and particle–wall pairs present.
//! * `auto`: `dt = min(f t_R, t_H / n_c)` with `f = timestep_fraction` (default 0.15) and
//!   `n_c = steps_per_contact` (default 20).
//! * Safe limit for an explicit dt: `min(0.25 t_R, t_H / 8)`; above it the case is refused
//!   (or warned, with `allow_unsafe_timestep = true`).

use super::MaterialProps;
use crate::case::schema::{CaseFile, Timestep};
use crate::case::CaseError;
use crate::error::{Error, Result};
use crate::laws::pair::PairCoeff;
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::particles::Particles;
use std::path::Path;

pub const SAFE_RAYLEIGH_FRACTION: f64 = 0.25;
pub const SAFE_STEPS_PER_CONTACT: f64 = 8.0;
pub const DEFAULT_RAYLEIGH_FRACTION: f64 = 0.15;
pub const DEFAULT_STEPS_PER_CONTACT: f64 = 20.0;

#[derive(Debug, Clone, PartialEq)]
pub struct TimestepReport {
    pub dt: f64,
    pub rayleigh: f64,
    pub hertz: f64,
    pub v_max: f64,
    pub safe: f64,
    pub auto: bool,
    pub warnings: Vec<String>,
}

impl std::fmt::Display for TimestepReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "time step: {:.4e} s ({})",
            self.dt,
            if self.auto { "auto" } else { "explicit" }
        )?;
        writeln!(
            f,
            "  Rayleigh time t_R = {:.4e} s (dt = {:.3} t_R)",
            self.rayleigh,
            self.dt / self.rayleigh
        )?;
        writeln!(
            f,
            "  Hertz contact time t_H = {:.4e} s at v_max = {:.3} m/s ({:.1} steps per contact)",
            self.hertz,
            self.v_max,
            self.hertz / self.dt
        )?;
        write!(f, "  safe limit min({SAFE_RAYLEIGH_FRACTION} t_R, t_H/{SAFE_STEPS_PER_CONTACT}) = {:.4e} s", self.safe)
    }
}

/// Rayleigh time of a sphere of radius `r` (s).
pub fn rayleigh_time(r: f64, youngs: f64, poisson: f64, density: f64) -> f64 {
    let g = youngs / (2.0 * (1.0 + poisson));
    std::f64::consts::PI * r * (density / g).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact time `2.87 (m*² / (R* Y*² v))^(1/5)` (s).
pub fn hertz_time(m_star: f64, r_star: f64, y_star: f64, v: f64) -> f64 {
    2.87 * (m_star * m_star / (r_star * y_star * y_star * v)).powf(0.2)
}

#[allow(clippy::too_many_arguments)]
pub fn analyse(
    f: &CaseFile,
    file: &Path,
    materials: &[MaterialProps],
    pairs: &[Option<PairCoeff>],
    p: &Particles,
    meshes: &[WallMesh],
    dmin: V3,
    dmax: V3,
    g: V3,
) -> Result<TimestepReport> {
    let s = &f.simulation;
    let nm = materials.len();
    // smallest radius per particle material
    let mut rmin = vec![f64::INFINITY; nm];
    let mut vmax0: f64 = 0.0;
    for k in 0..p.len() {
        let m = p.material[k] as usize;
        rmin[m] = rmin[m].min(p.radius[k]);
        vmax0 = vmax0.max(p.v[k].norm());
    }
    let mut t_r = f64::INFINITY;
    for (m, r) in rmin.iter().enumerate() {
        if r.is_finite() {
            let mp = &materials[m];
            t_r = t_r.min(rayleigh_time(*r, mp.youngs, mp.poisson, mp.density));
        }
    }
    // velocity scale: initial speeds + free fall over the domain + wall speeds
    let extent = dmax - dmin;
    let gn = g.norm();
    let fall = if gn > 0.0 {
        (2.0 * gn * (extent.dot(&g.abs()) / gn)).sqrt()
    } else {
        0.0
    };
    let wall_speed = meshes
        .iter()
        .map(|m| {
            m.motion
                .rotation
                .map(|r| r.omega.abs() * m.reach)
                .unwrap_or(0.0)
                + m.motion
                    .translation
                    .map(|t| t.velocity.norm())
                    .unwrap_or(0.0)
        })
        .fold(0.0, f64::max);
    let v_max = s
        .max_velocity
        .unwrap_or((vmax0 + fall + wall_speed).max(0.1));
    let mass =
        |m: usize, r: f64| materials[m].density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let mut t_h = f64::INFINITY;
    for a in 0..nm {
        if !rmin[a].is_finite() {
            continue;
        }
        for b in 0..nm {
            if let Some(pc) = &pairs[a * nm + b] {
                if rmin[b].is_finite() {
                    let (ma, mb) = (mass(a, rmin[a]), mass(b, rmin[b]));
                    t_h = t_h.min(hertz_time(
                        ma * mb / (ma + mb),
                        rmin[a] * rmin[b] / (rmin[a] + rmin[b]),
                        pc.y_star,
                        v_max,
                    ));
                }
                if meshes.iter().any(|m| m.material as usize == b) {
                    t_h = t_h.min(hertz_time(mass(a, rmin[a]), rmin[a], pc.y_star, v_max));
                }
            }
        }
    }
    let safe = (SAFE_RAYLEIGH_FRACTION * t_r).min(t_h / SAFE_STEPS_PER_CONTACT);
    let frac = s.timestep_fraction.unwrap_or(DEFAULT_RAYLEIGH_FRACTION);
    let n_c = s.steps_per_contact.unwrap_or(DEFAULT_STEPS_PER_CONTACT);
    let auto_dt = (frac * t_r).min(t_h / n_c);
    let mut warnings = Vec::new();
    let (dt, auto) = match &s.timestep {
        None => (auto_dt, true),
        Some(Timestep::Word(w)) if w == "auto" => (auto_dt, true),
        Some(Timestep::Word(w)) => {
            return Err(Error::Case(CaseError::invalid(
                file,
                "simulation.timestep",
                format!("must be \"auto\" or a time in seconds, found \"{w}\""),
            )));
        }
        Some(Timestep::Seconds(dt)) => {
            if !(*dt > 0.0) || !dt.is_finite() {
                return Err(Error::Case(CaseError::invalid(
                    file,
                    "simulation.timestep",
                    format!("must be a positive time in seconds, found {dt}"),
                )));
            }
            if *dt > safe {
                let msg = format!(
                    "{dt:.4e} s is above the safe limit {safe:.4e} s = min({SAFE_RAYLEIGH_FRACTION} × Rayleigh time {t_r:.4e} s, Hertz contact time {t_h:.4e} s / {SAFE_STEPS_PER_CONTACT} at {v_max:.3} m/s); use a smaller timestep, \"auto\", or allow_unsafe_timestep = true"
                );
                if s.allow_unsafe_timestep.unwrap_or(false) {
                    warnings.push(format!("simulation.timestep: {msg}"));
                } else {
                    return Err(Error::Case(CaseError::invalid(
                        file,
                        "simulation.timestep",
                        msg,
                    )));
                }
            }
            (*dt, false)
        }
    };
    let dt = if dt.is_finite() {
        dt
    } else {
        s.end_time / 1000.0
    };
    Ok(TimestepReport {
        dt,
        rayleigh: t_r,
        hertz: t_h,
        v_max,
        safe,
        auto,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_glass_one_centimetre() {
        // validation.md §D: glass R = 1 cm (48 GPa, 0.2, 2800): 12.93 µs
        let t = rayleigh_time(0.01, 48e9, 0.2, 2800.0);
        assert!((t - 12.93e-6).abs() < 0.01e-6, "{t}");
    }

    #[test]
    fn hertz_time_matches_chung_ooi_glass() {
        // T1 two glass spheres at ±10 m/s (relative 20 m/s): t_c = 40.34 µs
        let m = 2800.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
        let y = 48e9 / (2.0 * (1.0 - 0.04));
        let t = hertz_time(m / 2.0, 0.005, y, 20.0);
        assert!((t - 40.34e-6).abs() / 40.34e-6 < 2e-3, "{t}");
    }
}
