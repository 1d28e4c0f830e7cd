//! Time-step analysis (docs/physics.md#time-step).
//!
//! * Rayleigh time `t_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766)`, `G = Y / (2(1+ν))`,
//!   minimum over the particle materials with their smallest radius.
//! * Hertz contact time `t_H = 2.87 (m*² / (R* Y*² v_max))^(1/5)`, minimum over the
//!   particle–particle and particle–wall pairs present.
//! * `f = timestep_fraction` (default 0.15) and `n_c = steps_per_contact` (default 20).
//! * Travel: a particle at `v_max` must not move more than
//!   [`MAX_TRAVEL_FRACTION`] of the smallest radius per step (the run stops when one
//!   does, since it could tunnel through a thin wall); `auto` keeps half of that,
//!   `dt ≤ ½ · 0.2 R_min / v_max`.
//! * `auto`: `dt = min(f t_R, t_H / n_c, ½ · 0.2 R_min / v_max)`.
//! * Safe limit for an explicit dt: `min(0.25 t_R, t_H / 8, 0.2 R_min / v_max)`; above it
//!   the case is refused (or warned, with `allow_unsafe_timestep = true`).
//! * Overlap: the largest overlap of an elastic impact at `v_max`
//!   (hertz: `δ = (15 m* v² / (16 Y* √R*))^(2/5)`, hooke: `δ = v √(m*/k_n)`) must stay below
//!   [`MAX_IMPACT_OVERLAP`] of the smaller radius of every pair that can touch; beyond it a
//!   sphere would pass through a thin wall (its centre crosses the triangle at δ = R) and
//!   the contact law is far outside its range, so the case is refused.

use super::MaterialProps;
use crate::case::schema::{CaseFile, Simulation, Timestep};
use crate::case::CaseError;
use crate::error::{Error, Result};
use crate::heat::limits::{
    link_substeps, predict, smallest_height, substeps_for, Inputs, ThermalLimits, MAX_SUBSTEPS,
};
use crate::integrate::MAX_TRAVEL_FRACTION;
use crate::laws::normal::Hooke;
use crate::laws::pair::PairCoeff;
use crate::laws::V3;
use crate::mesh::wall::WallMesh;
use crate::particles::ParticleSizes;
use std::path::Path;

/// Largest explicit time step accepted without `allow_unsafe_timestep`, as a fraction of the Rayleigh time t_R.
pub const SAFE_RAYLEIGH_FRACTION: f64 = 0.25;
/// An explicit time step must leave at least this many steps per Hertz contact time t_H (at `v_max`).
pub const SAFE_STEPS_PER_CONTACT: f64 = 8.0;
/// Default `timestep_fraction`: the fraction of t_R that `timestep = "auto"` uses.
pub const DEFAULT_RAYLEIGH_FRACTION: f64 = 0.15;
/// Default `steps_per_contact`: the steps per t_H that `timestep = "auto"` guarantees.
pub const DEFAULT_STEPS_PER_CONTACT: f64 = 20.0;
/// Share of the travel limit [`MAX_TRAVEL_FRACTION`] that `auto` uses at `v_max`.
pub const AUTO_TRAVEL_SHARE: f64 = 0.5;
/// Largest overlap of an elastic impact at `v_max`, as a fraction of the smaller radius.
pub const MAX_IMPACT_OVERLAP: f64 = 0.5;

/// The time step chosen for a case and the limits it was chosen from (printed by `check` and `run`).
#[derive(Debug, Clone, PartialEq)]
pub struct TimestepReport {
    /// The time step (s).
    pub dt: f64,
    /// Smallest Rayleigh time t_R over the particle sizes and materials (s).
    pub rayleigh: f64,
    /// Smallest Hertz contact time t_H at `v_max` over the contact pairs (s).
    pub hertz: f64,
    /// Largest velocity expected (m/s): `max_velocity`, or the estimate (cases/README.md, Time step).
    pub v_max: f64,
    /// Time to travel [`MAX_TRAVEL_FRACTION`] of the smallest radius at `v_max` (s).
    pub travel: f64,
    /// Safe limit min(0.25 t_R, t_H/8, t_v) that an explicit step must not exceed (s).
    pub safe: f64,
    /// Whether the step was chosen by `timestep = "auto"` (else given explicitly).
    pub auto: bool,
    /// Steps from t = 0 to `simulation.end_time`.
    pub steps: f64,
    /// Simulated time to reach (s, `simulation.end_time`).
    pub end_time: f64,
    /// Warnings of the analysis (an unsafe step allowed, a very large step count, ...), one sentence each.
    pub warnings: Vec<String>,
    /// The thermal limits (with heat transfer).
    pub thermal: Option<ThermalLimits>,
}

/// More steps than this to `end_time` gets a warning: a step costs about a microsecond even
/// for a handful of particles (1e9 steps: a quarter of an hour and more) and ~1.5e-7 s per
/// particle on one core (10,000 particles: 17 days); such a count is nearly always a unit
/// slip (a radius in m given in mm, a modulus in Pa given in GPa, ...).
pub const MANY_STEPS: f64 = 1e9;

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
        writeln!(
            f,
            "  travel of {MAX_TRAVEL_FRACTION} R_min at v_max t_v = {:.4e} s",
            self.travel
        )?;
        writeln!(f, "  safe limit min({SAFE_RAYLEIGH_FRACTION} t_R, t_H/{SAFE_STEPS_PER_CONTACT}, t_v) = {:.4e} s", self.safe)?;
        write!(
            f,
            "  {:.0} steps to simulation.end_time = {} s",
            self.steps, self.end_time
        )?;
        if let Some(t) = &self.thermal {
            write!(f, "\n{t}\n  {}", thermal_plan(t, self.dt))?;
        }
        Ok(())
    }
}

/// How the thermal update runs at the step `dt`, one line.
pub fn thermal_plan(t: &ThermalLimits, dt: f64) -> String {
    let k = t.substeps(dt);
    if k > 1 {
        format!(
            "thermal update: {k} sub-steps of {:.4e} s per time step (the step is above the thermal limit {:.4e} s of the particle contacts; the step's heat sources held, the temperatures advanced in sub-steps)",
            dt / k as f64,
            t.coupling_limit()
        )
    } else {
        format!(
            "thermal update: once per time step (dt = {:.3e} of the smallest thermal limit of the particle contacts)",
            dt / t.coupling_limit()
        )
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

/// Largest overlap of an elastic Hertz impact at speed `v` (m):
/// `δ = (15 m* v² / (16 Y* √R*))^(2/5)`.
pub fn hertz_overlap(m_star: f64, r_star: f64, y_star: f64, v: f64) -> f64 {
    (15.0 * m_star * v * v / (16.0 * y_star * r_star.sqrt())).powf(0.4)
}

/// The normal laws of the two contact models, for the overlap estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalLaws {
    /// Normal law of the particle–particle contact model.
    pub particle: super::NormalKind,
    /// Normal law of the particle–wall contact model.
    pub wall: super::NormalKind,
    /// `characteristic_velocity` of `hooke` (m/s).
    pub hooke_velocity: f64,
}

impl NormalLaws {
    /// Largest overlap of an elastic impact at speed `v` under `kind` (m).
    fn overlap(&self, kind: super::NormalKind, pc: &PairCoeff, m: f64, r: f64, v: f64) -> f64 {
        match kind {
            super::NormalKind::Hertz
            | super::NormalKind::HertzTimeDependent
            | super::NormalKind::HertzVelDependent
            | super::NormalKind::HertzFragmentation => hertz_overlap(m, r, pc.y_star, v),
            super::NormalKind::Hooke => {
                let law = Hooke {
                    characteristic_velocity: self.hooke_velocity,
                };
                v * (m / law.k_n(pc, r, m)).sqrt()
            }
        }
    }
}

/// A speed for a message (m/s): three decimals, or three significant digits with an
/// exponent when it is absurdly large.
fn speed(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{v:.3}")
    } else {
        format!("{v:.3e}")
    }
}

/// What the time-step analysis takes besides the case, the particle sizes and the meshes.
#[derive(Debug, Clone, Copy)]
pub struct Setting<'a> {
    /// The materials, at the stiffest moduli the run reaches.
    pub materials: &'a [MaterialProps],
    /// The pair table at the stiffest moduli (the mechanical limits).
    pub pairs: &'a [Option<PairCoeff>],
    /// The pair table at the softest moduli (the impact overlap and the thermal limits).
    pub soft_pairs: &'a [Option<PairCoeff>],
    /// Lower corner of the domain (m).
    pub domain_min: V3,
    /// Upper corner of the domain (m).
    pub domain_max: V3,
    /// Gravitational acceleration (m/s²).
    pub gravity: V3,
    /// The normal laws of the two contact models.
    pub laws: NormalLaws,
}

/// The time-step limits are taken with the setting's `materials` and `pairs`, the impact overlap and the
/// thermal limits of the contacts with `soft_pairs` (with a modulus that changes in time:
/// the stiffest moduli for the former, the softest, whose overlaps and conductances are the
/// largest, for the latter). In order: the Rayleigh time, the velocity scale, the Hertz
/// contact time with the impact-overlap check, the sanity of both time scales, the step
/// (automatic or the case's, checked against the safe limit), the thermal limits.
pub fn analyse(
    f: &CaseFile,
    file: &Path,
    setting: &Setting,
    p: &ParticleSizes,
    meshes: &[WallMesh],
) -> Result<TimestepReport> {
    let s = &f.simulation;
    let a = Analysis {
        file,
        materials: setting.materials,
        pairs: setting.pairs,
        soft_pairs: setting.soft_pairs,
        p,
        meshes,
        laws: setting.laws,
    };
    let t_r = a.rayleigh_time();
    let extent = setting.domain_max - setting.domain_min;
    let vs = VelocityScale::new(s, p, meshes, extent, setting.gravity);
    let t_h = a.hertz_time(&vs)?;
    a.check_time_scales(t_r, t_h)?;
    let r_all = p.rmin.iter().cloned().fold(f64::INFINITY, f64::min);
    let travel = MAX_TRAVEL_FRACTION * r_all / vs.v_max;
    let safe = (SAFE_RAYLEIGH_FRACTION * t_r)
        .min(t_h / SAFE_STEPS_PER_CONTACT)
        .min(travel);
    let frac = s.timestep_fraction.unwrap_or(DEFAULT_RAYLEIGH_FRACTION);
    let n_c = s.steps_per_contact.unwrap_or(DEFAULT_STEPS_PER_CONTACT);
    let auto_dt = (frac * t_r).min(t_h / n_c).min(AUTO_TRAVEL_SHARE * travel);
    let mut warnings = Vec::new();
    let limits = StepLimits {
        t_r,
        t_h,
        travel,
        safe,
    };
    let (dt, auto) = choose_step(file, s, auto_dt, &limits, &vs, &mut warnings)?;
    let steps = (s.end_time / dt).round();
    if steps > MANY_STEPS {
        warnings.push(format!(
            "simulation.end_time: {} s at a time step of {dt:.4e} s is {steps:.3e} steps (more than {MANY_STEPS:.0e}: a quarter of an hour at the very least, days for thousands of particles); check the units of the radii (smallest {r_all:.4e} m), youngsModulus and density",
            s.end_time
        ));
    }
    let thermal = if p.thermal {
        Some(a.thermal_limits(vs.v_max, dt)?)
    } else {
        None
    };
    Ok(TimestepReport {
        thermal,
        dt,
        rayleigh: t_r,
        hertz: t_h,
        v_max: vs.v_max,
        travel,
        safe,
        auto,
        steps,
        end_time: s.end_time,
        warnings,
    })
}

/// What the time-step analysis reads: the materials, the contact coefficients, the
/// particle sizes and the meshes.
struct Analysis<'a> {
    file: &'a Path,
    materials: &'a [MaterialProps],
    pairs: &'a [Option<PairCoeff>],
    soft_pairs: &'a [Option<PairCoeff>],
    p: &'a ParticleSizes,
    meshes: &'a [WallMesh],
    laws: NormalLaws,
}

/// The largest speed a contact is expected to see (m/s) and where it comes from (for the
/// messages that refuse a case because of it).
struct VelocityScale {
    v_max: f64,
    origin: String,
}

impl VelocityScale {
    /// `simulation.max_velocity`, else initial speeds + free fall over the domain (extent
    /// along gravity) + the fastest wall point, at least 0.1 m/s.
    fn new(s: &Simulation, p: &ParticleSizes, meshes: &[WallMesh], extent: V3, g: V3) -> Self {
        let gn = g.norm();
        let fall = if gn > 0.0 {
            (2.0 * gn * (extent.dot(&g.abs()) / gn)).sqrt()
        } else {
            0.0
        };
        // the fastest wall point, and its mesh
        let (wall_speed, fastest) = meshes
            .iter()
            .map(|m| {
                let v = m
                    .motion
                    .rotation
                    .map(|r| r.omega.abs() * m.reach)
                    .unwrap_or(0.0)
                    + m.motion
                        .translation
                        .map(|t| t.velocity.norm())
                        .unwrap_or(0.0);
                (v, Some(m.id.as_str()))
            })
            .fold((0.0, None), |a, b| if b.0 > a.0 { b } else { a });
        let v_max = s
            .max_velocity
            .unwrap_or((p.v_max + fall + wall_speed).max(0.1));
        let origin = match (s.max_velocity, fastest) {
            (Some(_), _) => "simulation.max_velocity".to_string(),
            (None, wall) => format!(
                "initial speeds {} + free fall over the domain {} + walls {}{} m/s, at least 0.1",
                speed(p.v_max),
                speed(fall),
                speed(wall_speed),
                wall.map(|id| format!(" (mesh \"{id}\")"))
                    .unwrap_or_default()
            ),
        };
        VelocityScale { v_max, origin }
    }
}

/// The time scales that bound the step (s).
struct StepLimits {
    /// Rayleigh time of the smallest particle of each material (smallest of them).
    t_r: f64,
    /// Hertz contact time at `v_max` (smallest over the contact pairs).
    t_h: f64,
    /// Time to travel [`MAX_TRAVEL_FRACTION`] of the smallest radius at `v_max`.
    travel: f64,
    /// The safe limit: min(SAFE_RAYLEIGH_FRACTION t_r, t_h / SAFE_STEPS_PER_CONTACT, travel).
    safe: f64,
}

impl Analysis<'_> {
    /// The smallest Rayleigh time over the materials' smallest particles (s).
    fn rayleigh_time(&self) -> f64 {
        let mut t_r = f64::INFINITY;
        for (m, r) in self.p.rmin.iter().enumerate() {
            if r.is_finite() {
                let mp = &self.materials[m];
                t_r = t_r.min(rayleigh_time(*r, mp.youngs, mp.poisson, mp.density));
            }
        }
        t_r
    }

    /// Mass of a sphere of material `m` and radius `r` (kg).
    fn mass(&self, m: usize, r: f64) -> f64 {
        self.materials[m].density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }

    /// The smallest Hertz contact time at `v_max` over the particle–particle pairs that can
    /// meet and the particle–wall pairs of the meshes (s). Refuses an elastic impact at
    /// `v_max` that would overlap by more than [`MAX_IMPACT_OVERLAP`] of the smaller radius
    /// (under the soft moduli).
    fn hertz_time(&self, vs: &VelocityScale) -> Result<f64> {
        let (rmin, count) = (&self.p.rmin, &self.p.count);
        let nm = self.materials.len();
        let v_max = vs.v_max;
        let mut t_h = f64::INFINITY;
        for a in 0..nm {
            if !rmin[a].is_finite() {
                continue;
            }
            for b in 0..nm {
                let Some(pc) = &self.pairs[a * nm + b] else {
                    continue;
                };
                let soft = self.soft_pairs[a * nm + b].as_ref().unwrap_or(pc);
                // a particle–particle contact needs two particles
                if rmin[b].is_finite() && (a != b || count[a] > 1) {
                    let (ma, mb) = (self.mass(a, rmin[a]), self.mass(b, rmin[b]));
                    let (m_star, r_star) =
                        (ma * mb / (ma + mb), rmin[a] * rmin[b] / (rmin[a] + rmin[b]));
                    t_h = t_h.min(hertz_time(m_star, r_star, pc.y_star, v_max));
                    let delta = self
                        .laws
                        .overlap(self.laws.particle, soft, m_star, r_star, v_max);
                    let r_small = rmin[a].min(rmin[b]);
                    if delta > MAX_IMPACT_OVERLAP * r_small {
                        let what = format!("on \"{}\" particles", self.materials[b].name);
                        return Err(self.too_deep(a, &what, r_small, delta, vs));
                    }
                }
                if let Some(mesh) = self.meshes.iter().find(|m| m.material as usize == b) {
                    let ma = self.mass(a, rmin[a]);
                    t_h = t_h.min(hertz_time(ma, rmin[a], pc.y_star, v_max));
                    let delta = self.laws.overlap(self.laws.wall, soft, ma, rmin[a], v_max);
                    if delta > MAX_IMPACT_OVERLAP * rmin[a] {
                        let what = format!("on mesh \"{}\"", mesh.id);
                        return Err(self.too_deep(a, &what, rmin[a], delta, vs));
                    }
                }
            }
        }
        Ok(t_h)
    }

    /// The refusal of an impact of material `a`'s particles `what` (on which particles or
    /// mesh) that overlaps by `delta` (m) against the smaller radius `r_small` (m).
    fn too_deep(
        &self,
        a: usize,
        what: &str,
        r_small: f64,
        delta: f64,
        vs: &VelocityScale,
    ) -> Error {
        let mp = &self.materials[a];
        Error::Case(CaseError::invalid(
            self.file,
            format!("material[{a}].youngsModulus"),
            format!(
                "an elastic impact of \"{}\" particles {what} at v_max = {} m/s ({}) would overlap by {delta:.3e} m = {:.2} of the radius {r_small:.3e} m (limit {MAX_IMPACT_OVERLAP}): a sphere would pass through a thin wall and the contact law is far outside its range; use a stiffer material (youngsModulus = {:e} Pa now) or lower speeds, or give the real largest speed as simulation.max_velocity",
                mp.name,
                speed(vs.v_max),
                vs.origin,
                delta / r_small,
                mp.youngs
            ),
        ))
    }

    /// Materials or radii beyond double precision (youngsModulus = 1e308 Pa: Y*² overflows)
    /// give a zero, subnormal or NaN time scale, and a run that never advances: refused,
    /// naming the stiffest material in use (the likeliest culprit).
    fn check_time_scales(&self, t_r: f64, t_h: f64) -> Result<()> {
        let (rmin, count) = (&self.p.rmin, &self.p.count);
        let nm = self.materials.len();
        for (what, t) in [("Rayleigh time", t_r), ("Hertz contact time", t_h)] {
            if !(t.is_normal() && t > 0.0) && t != f64::INFINITY {
                let used: Vec<String> = (0..nm)
                    .filter(|&m| count[m] > 0)
                    .map(|m| {
                        let mp = &self.materials[m];
                        format!(
                            "\"{}\": youngsModulus {:e} Pa, density {:e} kg/m³, smallest radius {:e} m",
                            mp.name, mp.youngs, mp.density, rmin[m]
                        )
                    })
                    .collect();
                let stiffest = (0..nm)
                    .filter(|&m| count[m] > 0)
                    .max_by(|&a, &b| {
                        self.materials[a]
                            .youngs
                            .total_cmp(&self.materials[b].youngs)
                    })
                    .unwrap_or(0);
                return Err(Error::Case(CaseError::invalid(
                    self.file,
                    format!("material[{stiffest}].youngsModulus"),
                    format!(
                        "the {what} of the particles comes out as {t:e} s: the materials are outside the range a time step can be computed in ({}); check their units",
                        used.join("; ")
                    ),
                )));
            }
        }
        Ok(())
    }

    /// The thermal limits of the contacts and walls at step `dt` (overlaps of impacts at
    /// `v_max` under the soft moduli), refused if they need too many sub-steps.
    fn thermal_limits(&self, v_max: f64, dt: f64) -> Result<ThermalLimits> {
        let names: Vec<String> = self.materials.iter().map(|m| m.name.clone()).collect();
        let density: Vec<f64> = self.materials.iter().map(|m| m.density).collect();
        let capacity: Vec<f64> = self.materials.iter().map(|m| m.capacity).collect();
        let laws = self.laws;
        let overlap = |pp: bool, pc: &PairCoeff, m: f64, r: f64| {
            laws.overlap(if pp { laws.particle } else { laws.wall }, pc, m, r, v_max)
        };
        let t = predict(&Inputs {
            names: &names,
            density: &density,
            capacity: &capacity,
            pairs: self.soft_pairs,
            sizes: self.p,
            meshes: self.meshes,
            overlap: &overlap,
        });
        check_substeps(self.file, &t, self.meshes, dt)?;
        Ok(t)
    }
}

/// The step: the automatic one, or the case's `simulation.timestep` checked against the
/// safe limit (above it: refused, or a warning with `allow_unsafe_timestep`). Returns the
/// step and whether it is automatic; a step that came out infinite (no contact at all) is
/// end_time / 1000.
fn choose_step(
    file: &Path,
    s: &Simulation,
    auto_dt: f64,
    l: &StepLimits,
    vs: &VelocityScale,
    warnings: &mut Vec<String>,
) -> Result<(f64, bool)> {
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
            if !dt.is_finite() || *dt <= 0.0 {
                return Err(Error::Case(CaseError::invalid(
                    file,
                    "simulation.timestep",
                    format!("must be a positive time in seconds, found {dt}"),
                )));
            }
            if *dt > l.safe {
                let v = speed(vs.v_max);
                let (safe, t_r, t_h, travel) = (l.safe, l.t_r, l.t_h, l.travel);
                let msg = format!(
                    "{dt:.4e} s is above the safe limit {safe:.4e} s = min({SAFE_RAYLEIGH_FRACTION} × Rayleigh time {t_r:.4e} s, Hertz contact time {t_h:.4e} s / {SAFE_STEPS_PER_CONTACT} at {v} m/s, time {travel:.4e} s to travel {MAX_TRAVEL_FRACTION} of the smallest radius at {v} m/s; v_max = {}); use a smaller timestep, \"auto\", or allow_unsafe_timestep = true",
                    vs.origin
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
    Ok((dt, auto))
}

/// More than [`MAX_SUBSTEPS`] thermal sub-steps per step is refused before step 1, naming
/// the body and the fix: the coupled update when the particle contacts need sub-steps,
/// else each tracked wall's own in-plane and outside exchange.
fn check_substeps(file: &Path, t: &ThermalLimits, meshes: &[WallMesh], dt: f64) -> Result<()> {
    let refuse = |key: String, rule: String| Err(Error::Case(CaseError::invalid(file, key, rule)));
    let fix_mesh = "remesh the wall without slivers (triangles of tiny height: the in-plane link across a short height is very strong) or coarser, make heat_transfer.thickness larger, or use a smaller timestep";
    let coupled = t.substeps(dt) > 1;
    if coupled {
        let p_lim = t.particle.as_ref().map_or(f64::INFINITY, |p| p.limit());
        let worst_tri = t
            .triangles
            .iter()
            .min_by(|a, b| a.limit().total_cmp(&b.limit()));
        let tri_lim = worst_tri.map_or(f64::INFINITY, |w| w.limit());
        let k = substeps_for(dt, p_lim.min(tri_lim));
        if k > MAX_SUBSTEPS as f64 {
            if let (Some(w), true) = (worst_tri, tri_lim <= p_lim) {
                return refuse(
                    format!("mesh[{}].heat_transfer", w.mesh_index),
                    format!(
                        "{}triangle {} of mesh \"{}\" (area {:.3e} m², smallest height {:.3e} m, C = {:.3e} J/K{}) has the thermal limit ½ C / Σh = {:.3e} s (particles that can touch it {:.3e} W/K, in-plane {:.3e} W/K, outside {:.3e} W/K): at the time step {dt:.4e} s its update would need {k:.3e} sub-steps per step (limit {MAX_SUBSTEPS}); {fix_mesh}",
                        w.vertex.map_or(String::new(), |v| format!("vertex {v} of ")),
                        w.triangle, w.mesh, w.area, w.height, w.capacity,
                        if w.vertex.is_some() { ", the vertex's share" } else { "" },
                        w.limit(), w.particles, w.in_plane, w.outside
                    ),
                );
            }
            let p = t.particle.as_ref().expect("the particles set the limit");
            return refuse(
                format!("material \"{}\".thermalConductivity", p.material),
                format!(
                    "particles of \"{}\" with R = {:.3e} m (m c = {:.3e} J/K) can reach Σh_c = {:.3e} W/K ({} contacts at an overlap of {:.3e} m, and 3 walls): their thermal limit ½ m c / Σh_c = {:.3e} s would need {k:.3e} thermal sub-steps per time step of {dt:.4e} s (limit {MAX_SUBSTEPS}); use a smaller timestep, a smaller thermalConductivity, or, if youngsModulus is softened, youngsModulusOriginal (the contacts for heat are then those of the real modulus)",
                    p.material, p.radius, p.capacity, p.conductance, p.coordination, p.overlap, p.limit()
                ),
            );
        }
        return Ok(());
    }
    for (k, m) in meshes.iter().enumerate() {
        let Some(tr) = m.thermal.as_ref().and_then(|t| t.tracked.as_ref()) else {
            continue;
        };
        let (n, Some(w)) = link_substeps(m, tr, dt) else {
            continue;
        };
        if n > MAX_SUBSTEPS {
            let t = w.triangle as usize;
            let height = smallest_height(m, t);
            let g = w.conductance;
            let body = if tr.in_plane.is_some() {
                format!(
                    "vertex {} of triangle {t} of mesh \"{}\" (area {:.3e} m², smallest height {height:.3e} m; the vertex's share of the heat capacity C = {:.3e} J/K)",
                    w.node, m.id, m.topo.area[t], w.capacity
                )
            } else {
                format!(
                    "triangle {t} of mesh \"{}\" (area {:.3e} m², smallest height {height:.3e} m, C = {:.3e} J/K)",
                    m.id, m.topo.area[t], w.capacity
                )
            };
            return refuse(
                format!("mesh[{k}].heat_transfer"),
                format!(
                    "{body} exchanges {g:.3e} W/K with its neighbours and the outside: thermal limit ½ C / ΣG = {:.3e} s, so at the time step {dt:.4e} s the wall's update would need more than {MAX_SUBSTEPS} sub-steps per step; {fix_mesh}",
                    0.5 * w.capacity / g
                ),
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rayleigh_glass_one_centimetre() {
        // docs/verification.md#time-step-criteria: glass R = 1 cm (48 GPa, 0.2, 2800): 12.93 µs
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
