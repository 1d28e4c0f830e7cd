//! Parsing with key-naming messages, and the value rules.
//!
//! [`parse`] gives the shape (unknown keys, wrong types, missing keys) with the line, the
//! key path and a suggestion; [`validate`] checks every value and every cross-reference,
//! and returns the first broken rule in file order as [`CaseError::Invalid`] with the full
//! dotted key (`material[1].poissonsRatio`) and a sentence giving the rule and the value.

use super::schema::*;
use super::{CaseError, CaseFile};
use crate::laws::registry::{
    heating_settings, Named, NormalModel, RollingModel, TangentialModel, FRAGMENTATION_SETTING,
    WEAR_SETTINGS,
};
use std::collections::{BTreeSet, HashMap};
use std::path::Path;

/// Parse TOML into the raw schema.
pub fn parse(text: &str, path: &Path) -> Result<CaseFile, CaseError> {
    toml::from_str(text).map_err(|e| CaseError::Syntax {
        file: path.to_path_buf(),
        message: super::syntax::message(text, &e),
    })
}

/// Check every value against its rule.
pub fn validate(file: &CaseFile, path: &Path) -> Result<(), CaseError> {
    let v = Checker { path };
    v.version(file)?;
    v.simulation(&file.simulation)?;
    v.materials(file)?;
    v.interactions(file)?;
    v.contact_models(file)?;
    v.heat_sections(file)?;
    v.meshes(file)?;
    v.insertions(file)?;
    v.particles(file)?;
    v.particle_overlaps(file)?;
    v.required_interactions(file)?;
    v.thermal_properties(file)?;
    v.output(file)?;
    Ok(())
}

/// Below this (K) a temperature is more likely in °C than in kelvin (a cryogenic process
/// is possible, so it is a warning, not an error).
pub const CELSIUS_SUSPECT_KELVIN: f64 = 150.0;

/// Every temperature the case gives, with its key.
pub fn temperatures(file: &CaseFile) -> Vec<(String, f64)> {
    let mut t = Vec::new();
    if let Some(v) = file
        .enable_heat_transfer
        .as_ref()
        .and_then(|h| h.initial_temperature)
    {
        t.push(("enable_heat_transfer.initial_temperature".to_string(), v));
    }
    for (i, m) in file.mesh.iter().enumerate() {
        if let Some(v) = m.temperature {
            t.push((format!("mesh[{i}].temperature"), v));
        }
        if let Some(v) = m.heat_transfer.as_ref().and_then(|h| h.t_out) {
            t.push((format!("mesh[{i}].heat_transfer.t_out"), v));
        }
    }
    for (i, ins) in file.insertion.iter().enumerate() {
        if let Some(v) = ins.temperature {
            t.push((format!("insertion[{i}].temperature"), v));
        }
    }
    for (i, p) in file.particle.iter().enumerate() {
        if let Some(v) = p.temperature {
            t.push((format!("particle[{i}].temperature"), v));
        }
    }
    t
}

/// A warning for every temperature below [`CELSIUS_SUSPECT_KELVIN`], naming its key.
pub fn temperature_warnings(file: &CaseFile) -> Vec<String> {
    temperatures(file)
        .into_iter()
        .filter(|(_, v)| *v < CELSIUS_SUSPECT_KELVIN)
        .map(|(key, v)| {
            format!(
                "`{key}`: {} K is below {CELSIUS_SUSPECT_KELVIN} K: is it in °C? Temperatures are in kelvin ({} °C is {} K)",
                num(v),
                num(v),
                num(v + 273.15)
            )
        })
        .collect()
}

/// The candidate closest to `word` by edit distance (case-insensitive), if close enough to
/// be a plausible typo: at most 1 + (longer length) / 4 edits. Ties go to the first candidate.
pub fn nearest<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let w: Vec<char> = word.to_lowercase().chars().collect();
    let mut best: Option<(usize, &'a str)> = None;
    for &c in candidates {
        let cl: Vec<char> = c.to_lowercase().chars().collect();
        let d = levenshtein(&w, &cl);
        let limit = 1 + w.len().max(cl.len()) / 4;
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

fn levenshtein(a: &[char], b: &[char]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The ids of the explicit `[[particle]]` entries, in file order: the id given, or the
/// 1-based position in the file when none is given.
pub fn explicit_particle_ids(file: &CaseFile) -> Vec<u64> {
    file.particle
        .iter()
        .enumerate()
        .map(|(i, p)| p.id.unwrap_or(i as u64 + 1))
        .collect()
}

/// The ids inserted particles get: the next free ids after the largest explicit id, in
/// insertion order (`insertion[0]` first). Returns the inclusive range, empty if no insertion.
pub fn inserted_particle_ids(file: &CaseFile) -> std::ops::RangeInclusive<u64> {
    let first = explicit_particle_ids(file)
        .into_iter()
        .max()
        .unwrap_or(0)
        .saturating_add(1);
    let total = file
        .insertion
        .iter()
        .fold(0u64, |sum, i| sum.saturating_add(i.count as u64));
    if total == 0 {
        #[allow(
            clippy::reversed_empty_ranges,
            reason = "the empty inclusive range: no particle is inserted"
        )]
        return 1..=0;
    }
    first..=first.saturating_add(total - 1)
}

/// Largest initial overlap of two explicit particles, or of an explicit particle with a
/// mesh (checked in `setup`), as a fraction of the smaller radius. Beyond it the first
/// contact force is that of a violent impact: the placement is an error, not a start.
pub const MAX_INITIAL_OVERLAP: f64 = 0.1;

/// Status quantities of `[output] status`.
pub const STATUS_QUANTITIES: &[&str] = &[
    "time",
    "step",
    "particles",
    "kinetic_energy",
    "potential_energy",
    "stiffness_work",
    "rolling_dissipation",
    "heat_to_particles",
    "heat_to_walls",
    "heat_generated",
    "surfaceHeating_1",
    "surfaceHeating_2",
    "surfaceHeating_3",
    "surfaceHeating_4",
    "surfaceHeating_5",
    "surfaceHeating_6",
    "surfaceHeating_7",
    "surfaceHeating_8",
    "mean_temperature",
    "max_temperature",
    "removed",
    "removed_mass",
    "removed_mass_attrition",
    "attrition_energy",
    "broken",
    "fragments",
    "breakage_energy",
    "mass_flow_rate",
    "wall_heat",
    "elastic_energy",
    "contacts",
    "wall_contacts",
    "ghosts",
];

/// Per-mesh status quantities, `mesh:<id>:<quantity>`.
pub const MESH_QUANTITIES: &[&str] = &["heat", "force_x", "force_y", "force_z", "torque", "power"];

type R = Result<(), CaseError>;

struct Checker<'p> {
    path: &'p Path,
}

/// `0.5`, `1e-12`, `inf`: floats as a user reads them.
fn num(v: f64) -> String {
    format!("{v:?}")
}

fn quoted_list(items: &[&str]) -> String {
    items
        .iter()
        .map(|s| format!("\"{s}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

fn did_you_mean(word: &str, candidates: &[&str]) -> String {
    match nearest(word, candidates) {
        Some(n) => format!("; did you mean \"{n}\"?"),
        None => String::new(),
    }
}

const AXES: [&str; 3] = ["x", "y", "z"];
/// The values of `simulation.sum_order`.
const SUM_ORDERS: [&str; 2] = ["list", "partner"];

impl Checker<'_> {
    fn err(&self, key: impl Into<String>, rule: impl Into<String>) -> CaseError {
        CaseError::invalid(self.path, key, rule)
    }

    fn finite(&self, key: &str, v: f64) -> R {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.err(key, format!("must be a finite number (found {})", num(v))))
        }
    }

    fn finite3(&self, key: &str, v: &[f64]) -> R {
        for (i, x) in v.iter().enumerate() {
            self.finite(&format!("{key}[{i}]"), *x)?;
        }
        Ok(())
    }

    fn positive(&self, key: &str, v: f64) -> R {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be positive (found {})", num(v))))
        }
    }

    /// An absolute temperature: finite and above 0 K.
    fn kelvin(&self, key: &str, v: f64) -> R {
        self.finite(key, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(
                key,
                format!(
                    "must be an absolute temperature above 0 K (found {} K); temperatures are in kelvin: 20 °C is 293.15 K",
                    num(v)
                ),
            ))
        }
    }

    fn non_negative(&self, key: &str, v: f64) -> R {
        self.finite(key, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.err(key, format!("must be zero or positive (found {})", num(v))))
        }
    }

    fn opt<T: Copy>(&self, key: &str, v: Option<T>, f: impl Fn(&Self, &str, T) -> R) -> R {
        match v {
            Some(x) => f(self, key, x),
            None => Ok(()),
        }
    }

    /// A table `[[x, y], …]` of a law: at least two rows, finite, x strictly increasing
    /// (`x` names the abscissa for the message).
    fn table(&self, key: &str, rows: &[[f64; 2]], x: &str) -> R {
        if rows.len() < 2 {
            return Err(self.err(
                key,
                format!(
                    "a table needs at least two rows [{x}, value] (found {}); give a single number for a constant",
                    rows.len()
                ),
            ));
        }
        for (r, row) in rows.iter().enumerate() {
            self.finite(&format!("{key}[{r}][0]"), row[0])?;
            self.finite(&format!("{key}[{r}][1]"), row[1])?;
            // both are finite (checked above), so `<=` is the negation of `>`
            if r > 0 && row[0] <= rows[r - 1][0] {
                return Err(self.err(
                    format!("{key}[{r}][0]"),
                    format!(
                        "the {x} of a table must increase from row to row (found {} after {})",
                        num(row[0]),
                        num(rows[r - 1][0])
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A scale factor of a law over time: a number or a table over time, every value > 0.
    fn modifier(&self, key: &str, m: &Modifier) -> R {
        let positive = |k: &str, v: f64| -> R {
            if v > 0.0 {
                Ok(())
            } else {
                Err(self.err(
                    k,
                    format!(
                        "a modifier is a scale factor and must be above 0 (found {})",
                        num(v)
                    ),
                ))
            }
        };
        match m {
            Modifier::Number(v) => {
                self.finite(key, *v)?;
                positive(key, *v)
            }
            Modifier::Table(rows) => {
                self.table(key, rows, "time")?;
                for (r, row) in rows.iter().enumerate() {
                    positive(&format!("{key}[{r}][1]"), row[1])?;
                }
                Ok(())
            }
        }
    }

    fn nonzero_axis(&self, key: &str, axis: &[f64; 3]) -> R {
        self.finite3(key, axis)?;
        if axis.iter().all(|x| *x == 0.0) {
            return Err(self.err(key, "must be a non-zero vector (found [0, 0, 0])"));
        }
        Ok(())
    }

    fn min_below_max(&self, key: &str, min: &[f64; 3], max: &[f64; 3]) -> R {
        self.finite3(&format!("{key}.min"), min)?;
        self.finite3(&format!("{key}.max"), max)?;
        for i in 0..3 {
            if min[i] >= max[i] {
                return Err(self.err(
                    key,
                    format!(
                        "min must be below max in every coordinate, but in {} min = {} and max = {}",
                        AXES[i],
                        num(min[i]),
                        num(max[i])
                    ),
                ));
            }
        }
        Ok(())
    }

    /// An insertion region must lie inside the domain: particles outside it are removed
    /// at the first step. Called after the region's own rules.
    fn region_in_domain(
        &self,
        key: &str,
        region: &crate::case::schema::Region,
        sim: &Simulation,
    ) -> R {
        let (lo, hi, what) = match (&region.box_, &region.cylinder) {
            (Some(b), _) => (b.min, b.max, "box"),
            (None, Some(c)) => {
                let a = AXES.iter().position(|x| *x == c.axis).unwrap_or(2);
                let others: Vec<usize> = (0..3).filter(|&i| i != a).collect();
                let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
                (lo[a], hi[a]) = (c.zmin, c.zmax);
                for (j, &i) in others.iter().enumerate() {
                    lo[i] = c.center[j] - c.radius;
                    hi[i] = c.center[j] + c.radius;
                }
                (lo, hi, "cylinder")
            }
            (None, None) => return Ok(()),
        };
        let (dmin, dmax) = (&sim.domain.min, &sim.domain.max);
        for i in 0..3 {
            let out = if lo[i] < dmin[i] {
                Some(("min", lo[i], "below", dmin[i]))
            } else if hi[i] > dmax[i] {
                Some(("max", hi[i], "above", dmax[i]))
            } else {
                None
            };
            if let Some((end, v, side, d)) = out {
                return Err(self.err(
                    key,
                    format!(
                        "must lie inside simulation.domain (particles outside it are removed at once), but the {what} reaches {} = {} {side} the domain's {end} {} = {}",
                        AXES[i],
                        num(v),
                        AXES[i],
                        num(d)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn material_exists(&self, key: &str, name: &str, file: &CaseFile) -> R {
        if file.material.iter().any(|m| m.name == name) {
            return Ok(());
        }
        let names: Vec<&str> = file.material.iter().map(|m| m.name.as_str()).collect();
        let known = if names.is_empty() {
            "no [[material]] is defined".to_string()
        } else {
            format!("the materials are {}", quoted_list(&names))
        };
        Err(self.err(
            key,
            format!(
                "unknown material \"{name}\"; {known}{}",
                did_you_mean(name, &names)
            ),
        ))
    }

    fn version(&self, file: &CaseFile) -> R {
        if file.version != 1 {
            return Err(self.err(
                "version",
                format!(
                    "must be 1 (found {}); this version of thermogran reads case files of version 1",
                    file.version
                ),
            ));
        }
        Ok(())
    }

    fn simulation(&self, s: &Simulation) -> R {
        self.positive("simulation.end_time", s.end_time)?;
        match &s.timestep {
            None => {}
            Some(Timestep::Seconds(dt)) => {
                let key = "simulation.timestep";
                if !(dt.is_finite() && *dt > 0.0) {
                    return Err(self.err(
                        key,
                        format!(
                            "must be \"auto\" or a positive time step in seconds (found {})",
                            num(*dt)
                        ),
                    ));
                }
            }
            Some(Timestep::Word(w)) if w == "auto" => {}
            Some(Timestep::Word(w)) => {
                return Err(self.err(
                    "simulation.timestep",
                    format!(
                        "must be \"auto\" or a positive time step in seconds, e.g. 1e-5 (found \"{w}\"){}",
                        did_you_mean(w, &["auto"])
                    ),
                ));
            }
        }
        if let Some(f) = s.timestep_fraction {
            let key = "simulation.timestep_fraction";
            self.finite(key, f)?;
            if !(f > 0.0 && f <= 1.0) {
                return Err(self.err(
                    key,
                    format!("must be above 0 and at most 1 (found {})", num(f)),
                ));
            }
        }
        if let Some(n) = s.steps_per_contact {
            let key = "simulation.steps_per_contact";
            self.finite(key, n)?;
            if n < 1.0 {
                return Err(self.err(
                    key,
                    format!(
                        "must be at least 1 time step per Hertz contact time (found {})",
                        num(n)
                    ),
                ));
            }
        }
        if let Some(g) = &s.gravity {
            self.finite3("simulation.gravity", g)?;
        }
        self.min_below_max("simulation.domain", &s.domain.min, &s.domain.max)?;
        self.opt("simulation.skin", s.skin, Self::positive)?;
        if let Some(order) = &s.sum_order {
            self.sum_order(order)?;
        }
        if let Some(axes) = &s.periodic {
            self.periodic_axes(axes)?;
        }
        self.opt(
            "simulation.characteristic_velocity",
            s.characteristic_velocity,
            Self::positive,
        )?;
        self.opt("simulation.max_velocity", s.max_velocity, Self::positive)?;
        if let Some(t) = s.coplanar_tolerance {
            let key = "simulation.coplanar_tolerance";
            self.finite(key, t)?;
            if !(0.0..=10.0).contains(&t) {
                return Err(self.err(
                    key,
                    format!("must be between 0 and 10 degrees (found {})", num(t)),
                ));
            }
        }
        Ok(())
    }

    /// The `field` of entry `i` of the list `section` (`material[i].name`, `mesh[i].id`):
    /// a non-empty name, not that of an earlier entry (`seen`: the names so far).
    fn unique_name<'a>(
        &self,
        seen: &mut HashMap<&'a str, usize>,
        (section, field): (&str, &str),
        i: usize,
        name: &'a str,
    ) -> R {
        let key = format!("{section}[{i}].{field}");
        if name.trim().is_empty() {
            return Err(self.err(key, "must be a non-empty name"));
        }
        if let Some(j) = seen.insert(name, i) {
            return Err(self.err(
                key,
                format!(
                    "{section} {field}s must be unique, but \"{name}\" is also the {field} of {section}[{j}]"
                ),
            ));
        }
        Ok(())
    }

    fn materials(&self, file: &CaseFile) -> R {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, m) in file.material.iter().enumerate() {
            let k = |f: &str| format!("material[{i}].{f}");
            self.unique_name(&mut seen, ("material", "name"), i, &m.name)?;
            self.positive(&k("youngsModulus"), m.youngs_modulus)?;
            self.opt(
                &k("youngsModulusOriginal"),
                m.youngs_modulus_original,
                Self::positive,
            )?;
            let nu = m.poissons_ratio;
            self.finite(&k("poissonsRatio"), nu)?;
            if nu >= 0.5 {
                return Err(self.err(
                    k("poissonsRatio"),
                    format!(
                        "must be below 0.5 (found {}); ν ≥ 0.5 makes the contact stiffness undefined",
                        num(nu)
                    ),
                ));
            }
            if nu <= -1.0 {
                return Err(self.err(
                    k("poissonsRatio"),
                    format!("must be above -1 (found {})", num(nu)),
                ));
            }
            self.positive(&k("density"), m.density)?;
            self.opt(
                &k("thermalConductivity"),
                m.thermal_conductivity,
                Self::non_negative,
            )?;
            self.opt(&k("thermalCapacity"), m.thermal_capacity, Self::positive)?;
            self.opt(
                &k("electricalResistivity"),
                m.electrical_resistivity,
                Self::non_negative,
            )?;
            if let Some(y) = &m.y_modifier {
                let law = NormalModel::HertzTimeDependent;
                let has = Self::any_model(file, |c| c.normal.unwrap_or_default() == law);
                self.time_modifier(&k("YModifier"), y, has, "normal", law.name())?;
            }
            self.powder(file, i, m)?;
            self.breakage_parameters(file, i, m)?;
        }
        Ok(())
    }

    /// The compaction parameters of `history/powder` in material `i`: only with the law,
    /// each within its rule, and the required ones present for a particle material.
    fn powder(&self, file: &CaseFile, i: usize, m: &Material) -> R {
        let k = |f: &str| format!("material[{i}].{f}");
        let law = TangentialModel::HistoryPowder;
        let has = Self::any_model(file, |c| c.tangential.unwrap_or_default() == law);
        let params = [
            ("alphaI_min", m.alpha_min),
            ("compressibility", m.compressibility),
            ("dilatability", m.dilatability),
            ("alpha_relaxation_time", m.alpha_relaxation_time),
        ];
        if !has {
            return match params.iter().find(|p| p.1.is_some()) {
                Some((name, _)) => Err(self.err(
                    k(name),
                    format!(
                        "belongs to the tangential model \"history/powder\", which no contact model has: set tangential = \"history/powder\" or remove {name}"
                    ),
                )),
                None => Ok(()),
            };
        }
        if let Some(a) = m.alpha_min {
            self.finite(&k("alphaI_min"), a)?;
            if !(0.0..1.0).contains(&a) {
                return Err(self.err(
                    k("alphaI_min"),
                    format!("alphaI_min {}: must be in [0, 1) (the compaction state of an uncompacted particle; 1 is fully compacted, and μ = μ₀ (α − α_min)/(1 − α_min) needs α_min < 1)", num(a)),
                ));
            }
        }
        self.opt(&k("compressibility"), m.compressibility, Self::positive)?;
        self.opt(
            &k("alpha_relaxation_time"),
            m.alpha_relaxation_time,
            Self::positive,
        )?;
        if let Some(d) = m.dilatability {
            self.finite(&k("dilatability"), d)?;
            if d < 0.0 {
                return Err(self.err(
                    k("dilatability"),
                    format!("dilatability {}: must be at least 0 (the rate of decompaction relative to compaction; 0 keeps the compaction)", num(d)),
                ));
            }
        }
        if Self::particle_materials(file).contains(&m.name.as_str()) {
            for (name, v) in [params[0], params[1], params[3]] {
                if v.is_none() {
                    return Err(self.err(
                        k(name),
                        format!(
                            "missing: tangential = \"history/powder\" needs alphaI_min, compressibility and alpha_relaxation_time for the particles of material \"{}\"",
                            m.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The breakage parameters of material `i`: only with `hertz/fragmentation/bruchmueller`,
    /// each within its range (`breakageSizeParam` at most 100 %: `t10 = A P` must stay a
    /// percentage); a fracture energy is taken from the impacts' heat, so
    /// `energyDissipationCoeff` > 0 needs surface heating.
    fn breakage_parameters(&self, file: &CaseFile, i: usize, m: &Material) -> R {
        let law = NormalModel::HertzFragmentation;
        let given: Vec<_> = m
            .breakage_keys()
            .into_iter()
            .filter(|p| p.1.is_some())
            .collect();
        let Some((first, _)) = given.first() else {
            return Ok(());
        };
        if !Self::any_model(file, |c| c.normal.unwrap_or_default().breaks()) {
            return Err(self.err(
                format!("material[{i}].{first}"),
                format!(
                    "belongs to the normal model \"{}\", which no contact model has: set normal = \"{}\" or remove {first}",
                    law.name(),
                    law.name()
                ),
            ));
        }
        for (name, v) in given {
            let v = v.unwrap_or_default();
            let key = format!("material[{i}].{name}");
            self.finite(&key, v)?;
            let rule = match name {
                "breakageSizeParam" if !(0.0..=100.0).contains(&v) => Some(
                    "must be in [0, 100] %: t10 = breakageSizeParam × P reaches breakageSizeParam as the breakage probability P approaches 1, and t10, the mass percentage of fragments finer than a tenth of the parent's size, cannot exceed 100 %",
                ),
                "energyDissipationCoeff" if !(0.0..=1.0).contains(&v) => Some(
                    "must be in [0, 1] (the fraction of an impact's energy above the threshold that the fracture takes)",
                ),
                "breakageE0timesD" if v < 0.0 => Some(
                    "must be at least 0 (the breakage threshold energy times the diameter, J m/kg)",
                ),
                "breakageProbabilityParam" if v < 0.0 => Some(
                    "must be at least 0 (f_Mat of P = 1 − exp(−f_Mat d Σ(E_i − E_0)), kg/(J m))",
                ),
                _ => None,
            };
            if let Some(rule) = rule {
                return Err(self.err(key, format!("{} (found {})", rule, num(v))));
            }
            if name == "energyDissipationCoeff" && v > 0.0 && file.enable_surface_heating.is_none()
            {
                return Err(self.err(
                    key,
                    "a fracture energy above 0 is taken from the heat the impacts' damping gives the particle, which the surface-heating pass evaluates: add `[enable_surface_heating]` (and `[enable_heat_transfer]`) or set energyDissipationCoeff = 0",
                ));
            }
        }
        Ok(())
    }

    /// `unresolved_fragmentation` only with `hertz/fragmentation/bruchmueller`, "on" or
    /// "off", and the same in both contact models when both break the particles.
    fn fragmentation(&self, file: &CaseFile, section: &str, m: &ContactModel) -> R {
        let Some(v) = m.settings.get(FRAGMENTATION_SETTING) else {
            return Ok(());
        };
        let key = format!("{section}.settings.{FRAGMENTATION_SETTING}");
        let normal = m.normal.unwrap_or_default();
        if !normal.breaks() {
            return Err(self.err(
                key,
                format!(
                    "belongs to the normal model \"{}\", but this model has normal = \"{}\"; remove it or set normal = \"{}\"",
                    NormalModel::HertzFragmentation.name(),
                    normal.name(),
                    NormalModel::HertzFragmentation.name()
                ),
            ));
        }
        if v != "on" && v != "off" {
            return Err(self.err(key, format!("must be \"on\" or \"off\" (found \"{v}\")")));
        }
        fn setting(m: &Option<ContactModel>) -> Option<&str> {
            m.as_ref()
                .filter(|m| m.normal.unwrap_or_default().breaks())
                .map(|m| {
                    m.settings
                        .get(FRAGMENTATION_SETTING)
                        .map_or("off", |v| v.as_str())
                })
        }
        if let (Some(p), Some(w)) = (
            setting(&file.particle_contact_model),
            setting(&file.wall_contact_model),
        ) {
            if p != w {
                return Err(self.err(
                    key,
                    "both contact models break the particles: unresolved_fragmentation must be the same in both",
                ));
            }
        }
        Ok(())
    }

    /// A modifier of a time-dependent law (`kind` "normal" or "tangential", `law` its name):
    /// valid, and only where a contact model has the law (`has`).
    fn time_modifier(&self, key: &str, m: &Modifier, has: bool, kind: &str, law: &str) -> R {
        self.modifier(key, m)?;
        if has {
            return Ok(());
        }
        let name = key.rsplit('.').next().unwrap_or(key);
        Err(self.err(
            key,
            format!(
                "belongs to the {kind} model \"{law}\", which no contact model has: set {kind} = \"{law}\" or remove {name}"
            ),
        ))
    }

    /// Whether a contact model given in the case satisfies `f`.
    fn any_model(file: &CaseFile, f: impl Fn(&ContactModel) -> bool) -> bool {
        [&file.particle_contact_model, &file.wall_contact_model]
            .into_iter()
            .flatten()
            .any(f)
    }

    fn interactions(&self, file: &CaseFile) -> R {
        let mut seen: HashMap<(String, String), usize> = HashMap::new();
        for (i, it) in file.interaction.iter().enumerate() {
            let k = |f: &str| format!("interaction[{i}].{f}");
            for (j, name) in it.materials.iter().enumerate() {
                self.material_exists(&k(&format!("materials[{j}]")), name, file)?;
            }
            let e = it.coefficient_restitution;
            self.finite(&k("coefficientRestitution"), e)?;
            if !(e > 0.0 && e <= 1.0) {
                return Err(self.err(
                    k("coefficientRestitution"),
                    format!(
                        "must be above 0 and at most 1 (found {}); use a small value such as 0.01 for an almost plastic contact",
                        num(e)
                    ),
                ));
            }
            self.non_negative(&k("coefficientFriction"), it.coefficient_friction)?;
            self.opt(
                &k("coefficientRollingFriction"),
                it.coefficient_rolling_friction,
                Self::non_negative,
            )?;
            if let Some(f) = &it.coefficient_friction_modifier {
                let law = TangentialModel::HistoryTimeDependent;
                let has = Self::any_model(file, |c| c.tangential.unwrap_or_default() == law);
                let key = k("coefficientFrictionModifier");
                self.time_modifier(&key, f, has, "tangential", law.name())?;
            }
            let [a, b] = &it.materials;
            let pair = if a <= b {
                (a.clone(), b.clone())
            } else {
                (b.clone(), a.clone())
            };
            if let Some(j) = seen.insert(pair, i) {
                return Err(self.err(
                    k("materials"),
                    format!(
                        "the pair (\"{a}\", \"{b}\") is already given by interaction[{j}]; give each material pair once (pairs are symmetric)"
                    ),
                ));
            }
        }
        Ok(())
    }

    fn has_interaction(file: &CaseFile, a: &str, b: &str) -> bool {
        file.interaction.iter().any(|it| {
            let [x, y] = &it.materials;
            (x == a && y == b) || (x == b && y == a)
        })
    }

    /// Materials of particles (insertions, then explicit particles), in order of appearance.
    fn particle_materials(file: &CaseFile) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        let names = file
            .insertion
            .iter()
            .map(|i| i.material.as_str())
            .chain(file.particle.iter().map(|p| p.material.as_str()));
        for n in names {
            if !out.contains(&n) {
                out.push(n);
            }
        }
        out
    }

    fn required_interactions(&self, file: &CaseFile) -> R {
        let pm = Self::particle_materials(file);
        let missing = |a: &str, b: &str, what: String| {
            self.err(
                "interaction",
                format!(
                    "no [[interaction]] for the material pair (\"{a}\", \"{b}\"), which come into contact ({what}); add an [[interaction]] with materials = [\"{a}\", \"{b}\"], coefficientRestitution and coefficientFriction"
                ),
            )
        };
        for (i, a) in pm.iter().enumerate() {
            for b in &pm[i..] {
                if !Self::has_interaction(file, a, b) {
                    return Err(missing(a, b, "particle against particle".into()));
                }
            }
        }
        for a in &pm {
            for mesh in &file.mesh {
                let b = mesh.material.as_str();
                if !Self::has_interaction(file, a, b) {
                    return Err(missing(
                        a,
                        b,
                        format!("particles of \"{a}\" against mesh \"{}\"", mesh.id),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Both contact models: each model's own keys and settings, then the per-interaction
    /// keys the models' choices call for (rolling coefficients, restitution tables).
    fn contact_models(&self, file: &CaseFile) -> R {
        for (section, model) in [
            ("particle_contact_model", &file.particle_contact_model),
            ("wall_contact_model", &file.wall_contact_model),
        ] {
            let Some(m) = model else { continue };
            self.contact_model(file, section, m)?;
        }
        self.rolling_coefficients(file)?;
        self.cor_tables(file)?;
        Ok(())
    }

    /// One contact model: its laws' parameters, a `tangential_spring` only with a history
    /// law, and every entry of its `settings`.
    fn contact_model(&self, file: &CaseFile, section: &str, m: &ContactModel) -> R {
        let tangential = m.tangential.unwrap_or_default();
        self.temperature_friction(file, section, m)?;
        if m.tangential_spring.is_some() && !tangential.has_history() {
            return Err(self.err(
                format!("{section}.tangential_spring"),
                format!(
                    "has no effect without a tangential spring: tangential = \"{}\" keeps none; use a history law (e.g. tangential = \"history\") or remove `tangential_spring`",
                    tangential.name()
                ),
            ));
        }
        self.attrition(file, section, m)?;
        self.fragmentation(file, section, m)?;
        let mut settings = heating_settings();
        settings.extend(WEAR_SETTINGS);
        settings.push(FRAGMENTATION_SETTING);
        for (key, value) in &m.settings {
            if WEAR_SETTINGS.contains(&key.as_str()) || key == FRAGMENTATION_SETTING {
                // checked with the law's parameters
                continue;
            }
            self.heating_setting(file, section, m, (key, value), &settings)?;
        }
        Ok(())
    }

    /// A heating setting of a contact model: a known key, "on" or "off", belonging to a
    /// law (or the rolling friction) the model has, and "on" only with surface heating.
    fn heating_setting(
        &self,
        file: &CaseFile,
        section: &str,
        m: &ContactModel,
        (key, value): (&str, &str),
        settings: &[&str],
    ) -> R {
        let full = format!("{section}.settings.{key}");
        if !settings.contains(&key) {
            let hint = match nearest(key, settings) {
                Some(n) => format!("; did you mean `{n}`?"),
                None => String::new(),
            };
            return Err(self.err(
                full,
                format!(
                    "unknown setting `{key}`; the settings are {}{hint}",
                    settings
                        .iter()
                        .map(|s| format!("`{s}`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
        if value != "on" && value != "off" {
            return Err(self.err(
                full,
                format!("must be \"on\" or \"off\" (found \"{value}\")"),
            ));
        }
        if key == RollingModel::HEATING_KEY {
            if m.rolling_friction.unwrap_or_default() == RollingModel::Off {
                return Err(self.err(
                    full,
                    format!(
                        "`{key}` heats with the rolling-resistance dissipation, but this model has no rolling friction: set `rolling_friction` = \"cdt\" or \"epsd2\" in `{section}`, or remove `{key}`"
                    ),
                ));
            }
        } else {
            self.heating_law(m, key, &full)?;
        }
        if value == "on" && file.enable_surface_heating.is_none() {
            return Err(self.err(
                full,
                format!(
                    "`{key}` = \"on\" needs surface heating: add an `[enable_surface_heating]` section (which also needs `[enable_heat_transfer]`), or set it to \"off\""
                ),
            ));
        }
        Ok(())
    }

    /// A law's heating key (`full` in the file) only in a model that has that law: the
    /// normal law's key with its normal law, the tangential law's with its tangential law.
    fn heating_law(&self, m: &ContactModel, key: &str, full: &str) -> R {
        let normal = m.normal.unwrap_or_default();
        let tangential = m.tangential.unwrap_or_default();
        let (belongs, model_key, current, owner) =
            if NormalModel::TABLE.iter().any(|e| e.0.heating_key() == key) {
                let owner = NormalModel::TABLE
                    .iter()
                    .find(|e| e.0.heating_key() == key)
                    .map_or("", |e| e.1);
                (normal.heating_key() == key, "normal", normal.name(), owner)
            } else {
                let owner = TangentialModel::TABLE
                    .iter()
                    .find(|e| e.0.heating_key() == Some(key))
                    .map_or("", |e| e.1);
                (
                    tangential.heating_key() == Some(key),
                    "tangential",
                    tangential.name(),
                    owner,
                )
            };
        if !belongs {
            return Err(self.err(
                full,
                format!(
                    "`{key}` belongs to the {model_key} model \"{owner}\", but this model has {model_key} = \"{current}\"; remove `{key}` or set {model_key} = \"{owner}\""
                ),
            ));
        }
        Ok(())
    }

    /// A per-interaction key that goes with a contact model's choice: `need` is the message
    /// when the choice is made and the key is not `given`, `stray` the one when it is given
    /// without the choice.
    fn goes_with(
        &self,
        key: &str,
        given: bool,
        need: Option<String>,
        stray: impl FnOnce() -> String,
    ) -> R {
        match (need, given) {
            (Some(m), false) => Err(self.err(key.to_string(), m)),
            (None, true) => Err(self.err(key.to_string(), stray())),
            _ => Ok(()),
        }
    }

    /// `normal = "hertz/vel_dependent"` and `cor_lookup` go together: the law needs the
    /// restitution table of every interaction, and a table without the law does nothing.
    /// A table has at least two rows `[v, e]`, impact speeds v ≥ 0 increasing from row to
    /// row, restitutions in (0, 1].
    fn cor_tables(&self, file: &CaseFile) -> R {
        let law = NormalModel::HertzVelDependent;
        let uses = [
            ("particle_contact_model", &file.particle_contact_model),
            ("wall_contact_model", &file.wall_contact_model),
        ]
        .into_iter()
        .find(|(_, m)| m.as_ref().and_then(|m| m.normal) == Some(law))
        .map(|(section, _)| section);
        for (k, it) in file.interaction.iter().enumerate() {
            let key = format!("interaction[{k}].cor_lookup");
            self.goes_with(
                &key,
                it.cor_lookup.is_some(),
                uses.map(|section| format!(
                    "missing: `{section}.normal` = \"{}\" needs the restitution table of every interaction, `cor_lookup = [[v, e], …]` (impact speed v in m/s, restitution e)",
                    law.name()
                )),
                || format!(
                    "has no effect: only `normal = \"{}\"` reads a restitution table; set it in a contact model or remove the table",
                    law.name()
                ),
            )?;
            let Some(t) = &it.cor_lookup else { continue };
            if t.len() < 2 {
                return Err(self.err(
                    key,
                    format!(
                        "needs at least two rows [v, e] (found {}); for one restitution at every speed use `normal = \"hertz\"` with coefficientRestitution",
                        t.len()
                    ),
                ));
            }
            for (r, &[v, e]) in t.iter().enumerate() {
                let row = format!("{key}[{r}]");
                self.finite(&row, v)?;
                self.finite(&row, e)?;
                if v < 0.0 {
                    return Err(self.err(
                        row,
                        format!("impact speed v = {} m/s: must be at least 0", num(v)),
                    ));
                }
                if r > 0 && v <= t[r - 1][0] {
                    return Err(self.err(
                        row,
                        format!(
                            "impact speed v = {} m/s after {} m/s: the speeds must increase from row to row",
                            num(v),
                            num(t[r - 1][0])
                        ),
                    ));
                }
                if !(e > 0.0 && e <= 1.0) {
                    return Err(self.err(
                        row,
                        format!("restitution e = {}: must be above 0 and at most 1", num(e)),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `history/tempdep` and its `LUTfriction` go together, and the law needs the
    /// temperatures of heat transfer.
    fn temperature_friction(&self, file: &CaseFile, section: &str, m: &ContactModel) -> R {
        let tangential = m.tangential.unwrap_or_default();
        let key = format!("{section}.LUTfriction");
        match (&m.lut_friction, tangential.temperature_dependent()) {
            (Some(_), false) => Err(self.err(
                key,
                format!(
                    "belongs to the tangential model \"history/tempdep\", but this model has tangential = \"{}\"; remove LUTfriction or set tangential = \"history/tempdep\"",
                    tangential.name()
                ),
            )),
            (None, true) => Err(self.err(
                key,
                "missing: tangential = \"history/tempdep\" needs LUTfriction = [[T, Δμ], …], the addition to the friction coefficient over the temperature (K)",
            )),
            (Some(rows), true) => {
                self.table(&key, rows, "temperature")?;
                if file.enable_heat_transfer.is_none() {
                    return Err(self.err(
                        format!("{section}.tangential"),
                        "\"history/tempdep\" takes the friction from the temperatures of the bodies: it needs heat transfer; add an [enable_heat_transfer] section",
                    ));
                }
                // μ₀ + Δμ ≥ 0 for every interaction and every temperature
                let low = rows.iter().map(|r| r[1]).fold(f64::INFINITY, f64::min);
                for (k, it) in file.interaction.iter().enumerate() {
                    if it.coefficient_friction + low < 0.0 {
                        return Err(self.err(
                            key.clone(),
                            format!(
                                "the friction coefficient μ₀ + Δμ must not be negative: interaction[{k}] has coefficientFriction = {} and the table goes down to Δμ = {}",
                                num(it.coefficient_friction),
                                num(low)
                            ),
                        ));
                    }
                }
                Ok(())
            }
            (None, false) => Ok(()),
        }
    }

    /// `history/attrition` and its parameters go together; its wear energies are those of
    /// the surface-heating pass, so it needs surface heating; the limit and the settings of
    /// the two contact models agree when both wear (they act on the same particles).
    fn attrition(&self, file: &CaseFile, section: &str, m: &ContactModel) -> R {
        let tangential = m.tangential.unwrap_or_default();
        let params = [
            ("abrasiveWearSeverity", m.abrasive_wear_severity),
            ("erosiveWearSeverity", m.erosive_wear_severity),
            ("attritionLimit", m.attrition_limit),
        ];
        let settings = WEAR_SETTINGS.map(|k| (k, m.settings.get(k)));
        if !tangential.wears() {
            let stray = params
                .iter()
                .filter(|p| p.1.is_some())
                .map(|p| format!("{section}.{}", p.0))
                .chain(
                    settings
                        .iter()
                        .filter(|s| s.1.is_some())
                        .map(|s| format!("{section}.settings.{}", s.0)),
                )
                .next();
            return match stray {
                Some(key) => Err(self.err(
                    key,
                    format!(
                        "belongs to the tangential model \"history/attrition\", but this model has tangential = \"{}\"; remove it or set tangential = \"history/attrition\"",
                        tangential.name()
                    ),
                )),
                None => Ok(()),
            };
        }
        for (name, v) in &params[..2] {
            let Some(v) = *v else { continue };
            let key = format!("{section}.{name}");
            self.finite(&key, v)?;
            if v < 0.0 {
                return Err(self.err(
                    key,
                    format!("wear severity {} kg/J: must be at least 0 (the mass worn off per joule dissipated)", num(v)),
                ));
            }
        }
        if let Some(l) = m.attrition_limit {
            let key = format!("{section}.attritionLimit");
            self.finite(&key, l)?;
            if !(0.0..=1.0).contains(&l) {
                return Err(self.err(
                    key,
                    format!("attrition limit {}: must be in [0, 1] (the fraction of its initial mass a particle keeps at least)", num(l)),
                ));
            }
        }
        self.wear_settings(section, settings)?;
        if file.enable_surface_heating.is_none() {
            return Err(self.err(
                format!("{section}.tangential"),
                "\"history/attrition\" wears the particles by the energies the contacts dissipate, which the surface-heating pass evaluates: it needs surface heating; add `[enable_surface_heating]` (and `[enable_heat_transfer]`)",
            ));
        }
        self.shared_wear(file, section)
    }

    /// The wear settings of `section`: each "on" or "off", and changeParticleSize "on"
    /// only with changeParticleMass "on".
    fn wear_settings(&self, section: &str, settings: [(&str, Option<&String>); 2]) -> R {
        for (name, v) in &settings {
            let Some(v) = v else { continue };
            if *v != "on" && *v != "off" {
                return Err(self.err(
                    format!("{section}.settings.{name}"),
                    format!("must be \"on\" or \"off\" (found \"{v}\")"),
                ));
            }
        }
        if let [(_, Some(mass)), (_, Some(size))] = settings {
            if mass == "off" && size == "on" {
                return Err(self.err(
                    format!("{section}.settings.changeParticleSize"),
                    "\"on\" takes the worn mass off the particle (its radius following at a fixed density), but changeParticleMass = \"off\" keeps the mass; set changeParticleMass = \"on\" or remove it",
                ));
            }
        }
        Ok(())
    }

    /// When both contact models wear (checked at `wall_contact_model`), the particles have
    /// one attrition limit and one mode: the two models must give the same.
    fn shared_wear(&self, file: &CaseFile, section: &str) -> R {
        // both models wear: one limit and one mode for the particles
        let (pm, wm) = (&file.particle_contact_model, &file.wall_contact_model);
        if let (Some(p), Some(w)) = (pm, wm) {
            let wears = |m: &ContactModel| m.tangential.unwrap_or_default().wears();
            if section == "wall_contact_model" && wears(p) && wears(w) {
                let same = p.attrition_limit.unwrap_or(0.0) == w.attrition_limit.unwrap_or(0.0)
                    && WEAR_SETTINGS.iter().all(|k| {
                        p.settings.get(*k).map_or("off", |v| v)
                            == w.settings.get(*k).map_or("off", |v| v)
                    });
                if !same {
                    return Err(self.err(
                        "wall_contact_model.attritionLimit",
                        "both contact models wear the particles: attritionLimit and the settings changeParticleMass and changeParticleSize must be the same in both",
                    ));
                }
            }
        }
        Ok(())
    }

    /// `rolling_friction` and `coefficientRollingFriction` go together: a model with rolling
    /// friction needs μ_r in every interaction, and μ_r without such a model does nothing.
    fn rolling_coefficients(&self, file: &CaseFile) -> R {
        let rolling = [
            ("particle_contact_model", &file.particle_contact_model),
            ("wall_contact_model", &file.wall_contact_model),
        ]
        .into_iter()
        .find_map(|(section, m)| {
            m.as_ref()
                .and_then(|m| m.rolling_friction)
                .filter(|r| *r != RollingModel::Off)
                .map(|r| (section, r))
        });
        for (k, it) in file.interaction.iter().enumerate() {
            let key = format!("interaction[{k}].coefficientRollingFriction");
            self.goes_with(
                &key,
                it.coefficient_rolling_friction.is_some(),
                rolling.map(|(section, r)| format!(
                    "missing: `{section}.rolling_friction` = \"{}\" needs the coefficient of rolling friction of every interaction (0 for none)",
                    r.name()
                )),
                || "has no effect without rolling friction: set `rolling_friction` = \"cdt\" or \"epsd2\" in a contact model, or remove it".to_string(),
            )?;
        }
        Ok(())
    }

    fn heat_sections(&self, file: &CaseFile) -> R {
        if let Some(h) = &file.enable_heat_transfer {
            self.opt(
                "enable_heat_transfer.initial_temperature",
                h.initial_temperature,
                Self::kelvin,
            )?;
        }
        if let Some(s) = &file.enable_surface_heating {
            if file.enable_heat_transfer.is_none() {
                return Err(self.err(
                    "enable_surface_heating",
                    "surface heating requires heat transfer: add an `[enable_heat_transfer]` section (e.g. with initial_temperature = 293.15)",
                ));
            }
            if let Some(id) = &s.id {
                let ok =
                    !id.is_empty() && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                if !ok {
                    return Err(self.err(
                        "enable_surface_heating.id",
                        format!(
                            "must be a non-empty name of letters, digits and underscores (found \"{id}\")"
                        ),
                    ));
                }
            }
            if let Some(t) = &s.track_heating {
                if t != "yes" && t != "no" {
                    return Err(self.err(
                        "enable_surface_heating.track_heating",
                        format!("must be \"yes\" or \"no\" (found \"{t}\")"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `simulation.sum_order`: one of [`SUM_ORDERS`].
    fn sum_order(&self, order: &str) -> R {
        if SUM_ORDERS.contains(&order) {
            return Ok(());
        }
        Err(self.err(
            "simulation.sum_order",
            format!(
                "is the order of each particle's contact sums, one of {}, not \"{order}\"{}",
                quoted_list(&SUM_ORDERS),
                did_you_mean(order, &SUM_ORDERS)
            ),
        ))
    }

    /// `simulation.periodic`: each of "x", "y", "z" at most once.
    fn periodic_axes(&self, axes: &[String]) -> R {
        let key = "simulation.periodic";
        let names = AXES;
        for (k, a) in axes.iter().enumerate() {
            if !names.contains(&a.as_str()) {
                return Err(self.err(
                    key,
                    format!(
                        "lists the periodic axes of the domain box, each one of {}, but entry {k} is \"{a}\"{}",
                        quoted_list(&names),
                        did_you_mean(a, &names)
                    ),
                ));
            }
            if axes[..k].contains(a) {
                return Err(self.err(
                    key,
                    format!("names each periodic axis once, but \"{a}\" is listed twice"),
                ));
            }
        }
        Ok(())
    }

    fn meshes(&self, file: &CaseFile) -> R {
        let mut seen: HashMap<&str, usize> = HashMap::new();
        for (i, m) in file.mesh.iter().enumerate() {
            let k = |f: &str| format!("mesh[{i}].{f}");
            self.unique_name(&mut seen, ("mesh", "id"), i, &m.id)?;
            if m.file.trim().is_empty() {
                return Err(self.err(
                    k("file"),
                    "must name an STL file (relative to the case file)",
                ));
            }
            self.material_exists(&k("material"), &m.material, file)?;
            self.opt(&k("scale"), m.scale, Self::positive)?;
            if let Some(r) = &m.rotate {
                self.nonzero_axis(&k("rotate.axis"), &r.axis)?;
                self.finite(&k("rotate.angle"), r.angle)?;
            }
            if let Some(t) = &m.translate {
                self.finite3(&k("translate"), t)?;
            }
            self.opt(&k("weld_tolerance"), m.weld_tolerance, Self::non_negative)?;
            self.opt(&k("temperature"), m.temperature, Self::kelvin)?;
            if let Some(h) = &m.heat_transfer {
                if file.enable_heat_transfer.is_none() {
                    return Err(self.err(
                        k("heat_transfer"),
                        "tracking the wall temperature needs heat transfer: add an `[enable_heat_transfer]` section, or remove heat_transfer from this mesh",
                    ));
                }
                self.positive(&k("heat_transfer.thickness"), h.thickness)?;
                self.opt(&k("heat_transfer.h_out"), h.h_out, Self::non_negative)?;
                self.opt(&k("heat_transfer.t_out"), h.t_out, Self::kelvin)?;
            }
            if let Some(mo) = &m.motion {
                if let Some(r) = &mo.rotation {
                    self.nonzero_axis(&k("motion.rotation.axis"), &r.axis)?;
                    self.finite3(&k("motion.rotation.origin"), &r.origin)?;
                    self.finite(&k("motion.rotation.angular_velocity"), r.angular_velocity)?;
                    self.opt(
                        &k("motion.rotation.start_time"),
                        r.start_time,
                        Self::non_negative,
                    )?;
                }
                if let Some(t) = &mo.translation {
                    self.finite3(&k("motion.translation.velocity"), &t.velocity)?;
                    self.opt(
                        &k("motion.translation.start_time"),
                        t.start_time,
                        Self::non_negative,
                    )?;
                }
            }
            self.opt(&k("remove_at"), m.remove_at, Self::non_negative)?;
        }
        Ok(())
    }

    fn insertions(&self, file: &CaseFile) -> R {
        for (i, ins) in file.insertion.iter().enumerate() {
            let k = |f: &str| format!("insertion[{i}].{f}");
            self.insertion_region(i, &ins.region)?;
            self.region_in_domain(&k("region"), &ins.region, &file.simulation)?;
            if ins.count < 1 {
                return Err(self.err(k("count"), "must be at least 1 (found 0)"));
            }
            self.material_exists(&k("material"), &ins.material, file)?;
            self.insertion_radius(i, &ins.radius)?;
            if let Some(v) = &ins.velocity {
                self.finite3(&k("velocity"), v)?;
            }
            self.opt(&k("temperature"), ins.temperature, Self::kelvin)?;
        }
        Ok(())
    }

    /// `insertion[i].region`: exactly one of a box (min below max) and a cylinder (an axis
    /// x, y or z, a finite centre, a positive radius, finite zmin below zmax).
    fn insertion_region(&self, i: usize, region: &Region) -> R {
        let k = |f: &str| format!("insertion[{i}].{f}");
        match (&region.box_, &region.cylinder) {
            (Some(_), Some(_)) => {
                return Err(self.err(
                    k("region"),
                    "give exactly one of `box` and `cylinder` (found both)",
                ))
            }
            (None, None) => {
                return Err(self.err(
                    k("region"),
                    "give exactly one of `box` and `cylinder` (found neither)",
                ))
            }
            (Some(b), None) => self.min_below_max(&k("region.box"), &b.min, &b.max)?,
            (None, Some(c)) => {
                if !AXES.contains(&c.axis.as_str()) {
                    return Err(self.err(
                        k("region.cylinder.axis"),
                        format!("must be \"x\", \"y\" or \"z\" (found \"{}\")", c.axis),
                    ));
                }
                self.finite3(&k("region.cylinder.center"), &c.center)?;
                self.positive(&k("region.cylinder.radius"), c.radius)?;
                self.finite(&k("region.cylinder.zmin"), c.zmin)?;
                self.finite(&k("region.cylinder.zmax"), c.zmax)?;
                if c.zmin >= c.zmax {
                    return Err(self.err(
                        k("region.cylinder"),
                        format!(
                            "zmin must be below zmax (found zmin = {}, zmax = {})",
                            num(c.zmin),
                            num(c.zmax)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// `insertion[i].radius`: exactly one of `constant` (positive), `uniform` (positive
    /// lo ≤ hi) and `discrete` (a non-empty list of positive [radius, weight] pairs).
    fn insertion_radius(&self, i: usize, r: &RadiusDistribution) -> R {
        let k = |f: &str| format!("insertion[{i}].{f}");
        let given = [
            r.constant.is_some(),
            r.uniform.is_some(),
            r.discrete.is_some(),
        ]
        .iter()
        .filter(|b| **b)
        .count();
        if given != 1 {
            return Err(self.err(
                k("radius"),
                format!(
                    "give exactly one of `constant`, `uniform` and `discrete` (found {})",
                    if given == 0 { "none" } else { "several" }
                ),
            ));
        }
        if let Some(c) = r.constant {
            self.positive(&k("radius.constant"), c)?;
        }
        if let Some([lo, hi]) = r.uniform {
            self.positive(&k("radius.uniform[0]"), lo)?;
            self.positive(&k("radius.uniform[1]"), hi)?;
            if lo > hi {
                return Err(self.err(
                    k("radius.uniform"),
                    format!(
                        "is [lo, hi] with lo ≤ hi, but lo = {} > hi = {}",
                        num(lo),
                        num(hi)
                    ),
                ));
            }
        }
        if let Some(d) = &r.discrete {
            if d.is_empty() {
                return Err(self.err(
                    k("radius.discrete"),
                    "must list at least one [radius, weight] pair",
                ));
            }
            for (j, [rad, w]) in d.iter().enumerate() {
                self.positive(&k(&format!("radius.discrete[{j}][0]")), *rad)?;
                self.positive(&k(&format!("radius.discrete[{j}][1]")), *w)?;
            }
        }
        Ok(())
    }

    fn particles(&self, file: &CaseFile) -> R {
        let ids = explicit_particle_ids(file);
        let mut seen: HashMap<u64, usize> = HashMap::new();
        for (i, p) in file.particle.iter().enumerate() {
            let k = |f: &str| format!("particle[{i}].{f}");
            self.finite3(&k("position"), &p.position)?;
            if let Some(v) = &p.velocity {
                self.finite3(&k("velocity"), v)?;
            }
            if let Some(w) = &p.omega {
                self.finite3(&k("omega"), w)?;
            }
            self.positive(&k("radius"), p.radius)?;
            self.material_exists(&k("material"), &p.material, file)?;
            self.opt(&k("temperature"), p.temperature, Self::kelvin)?;
            if p.id == Some(0) {
                return Err(self.err(k("id"), "must be at least 1 (found 0)"));
            }
            let id = ids[i];
            if let Some(j) = seen.insert(id, i) {
                let how = if p.id.is_some() {
                    String::new()
                } else {
                    format!(" (particle[{i}] has no id, so it gets {id}, its position in the file)")
                };
                return Err(self.err(
                    k("id"),
                    format!(
                        "particle ids must be unique, but id {id} is also the id of particle[{j}]{how}"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Explicit particles must not share a centre (the contact normal is undefined) nor
    /// overlap by more than [`MAX_INITIAL_OVERLAP`] of the smaller radius. Sweep along x;
    /// the message names the first offending pair in file order.
    fn particle_overlaps(&self, file: &CaseFile) -> R {
        let ps = &file.particle;
        let ids = explicit_particle_ids(file);
        let mut order: Vec<usize> = (0..ps.len()).collect();
        let lo = |i: usize| ps[i].position[0] - ps[i].radius;
        order.sort_by(|&a, &b| lo(a).total_cmp(&lo(b)).then(a.cmp(&b)));
        // the first offending pair in file order: smallest later index, then earlier index
        let mut found: Option<(usize, usize, f64)> = None;
        for (k, &i) in order.iter().enumerate() {
            let hi = ps[i].position[0] + ps[i].radius;
            for &j in order[k + 1..].iter().take_while(|&&j| lo(j) < hi) {
                let (a, b) = (i.min(j), i.max(j));
                let (pa, pb) = (&ps[a], &ps[b]);
                let d2: f64 = (0..3)
                    .map(|c| (pa.position[c] - pb.position[c]).powi(2))
                    .sum();
                let reach = pa.radius + pb.radius;
                if d2 >= reach * reach {
                    continue;
                }
                let depth = (reach - d2.sqrt()) / pa.radius.min(pb.radius);
                if depth > MAX_INITIAL_OVERLAP && found.is_none_or(|(fa, fb, _)| (b, a) < (fb, fa))
                {
                    found = Some((a, b, depth));
                }
            }
        }
        let Some((a, b, depth)) = found else {
            return Ok(());
        };
        let (pa, pb) = (&ps[a], &ps[b]);
        let key = format!("particle[{b}].position");
        let at = |p: &[f64; 3]| format!("[{}, {}, {}]", num(p[0]), num(p[1]), num(p[2]));
        if pa.position == pb.position {
            return Err(self.err(
                key,
                format!(
                    "particle[{b}] (id {}) and particle[{a}] (id {}) have the same centre {}: the contact normal is undefined; move one of them",
                    ids[b],
                    ids[a],
                    at(&pa.position)
                ),
            ));
        }
        let overlap = depth * pa.radius.min(pb.radius);
        Err(self.err(
            key,
            format!(
                "particle[{b}] (id {}) at {} overlaps particle[{a}] (id {}) at {} by {overlap:.3e} m, {:.0} % of the smaller radius (limit {:.0} %): the first step would be a violent impact; place their centres at least {:.3e} m apart",
                ids[b],
                at(&pb.position),
                ids[a],
                at(&pa.position),
                100.0 * depth,
                100.0 * MAX_INITIAL_OVERLAP,
                pa.radius + pb.radius - MAX_INITIAL_OVERLAP * pa.radius.min(pb.radius)
            ),
        ))
    }

    fn thermal_properties(&self, file: &CaseFile) -> R {
        let heat = file.enable_heat_transfer.is_some();
        let surf = file.enable_surface_heating.is_some();
        if !heat && !surf {
            return Ok(());
        }
        let find = |name: &str| file.material.iter().position(|m| m.name == name);
        let need = |name: &str, what: &str, key: &str, unit: &str, why: &str| -> R {
            let Some(i) = find(name) else { return Ok(()) };
            let m = &file.material[i];
            let present = match key {
                "thermalConductivity" => m.thermal_conductivity.is_some(),
                "thermalCapacity" => m.thermal_capacity.is_some(),
                _ => m.electrical_resistivity.is_some(),
            };
            if present {
                return Ok(());
            }
            Err(self.err(
                format!("material[{i}].{key}"),
                format!(
                    "{why}, and material \"{name}\" is used by {what}: add {key} ({unit}) to it"
                ),
            ))
        };
        const HT: &str = "heat transfer is on ([enable_heat_transfer])";
        const SH: &str = "surface heating is on ([enable_surface_heating]; the partition of the heat uses electricalResistivity and thermalConductivity)";
        let pm = Self::particle_materials(file);
        if heat {
            for name in &pm {
                need(name, "particles", "thermalConductivity", "W/(m K)", HT)?;
                need(name, "particles", "thermalCapacity", "J/(kg K)", HT)?;
            }
            for mesh in &file.mesh {
                let what = format!("mesh \"{}\"", mesh.id);
                need(&mesh.material, &what, "thermalConductivity", "W/(m K)", HT)?;
                if mesh.heat_transfer.is_some() {
                    let what = format!("mesh \"{}\", which has heat_transfer", mesh.id);
                    need(&mesh.material, &what, "thermalCapacity", "J/(kg K)", HT)?;
                }
            }
        }
        if surf {
            let involved = pm
                .iter()
                .map(|n| (n.to_string(), "particles".to_string()))
                .chain(
                    file.mesh
                        .iter()
                        .map(|m| (m.material.clone(), format!("mesh \"{}\"", m.id))),
                );
            for (name, what) in involved {
                need(&name, &what, "electricalResistivity", "Ω m", SH)?;
                need(&name, &what, "thermalConductivity", "W/(m K)", SH)?;
            }
        }
        Ok(())
    }

    /// The `[output]` section: a non-empty directory, positive intervals, the status
    /// quantities and the probes.
    fn output(&self, file: &CaseFile) -> R {
        let Some(o) = &file.output else {
            return Ok(());
        };
        if let Some(d) = &o.directory {
            if d.trim().is_empty() {
                return Err(self.err("output.directory", "must be a non-empty path"));
            }
        }
        self.opt("output.every", o.every, Self::positive)?;
        self.opt("output.status_every", o.status_every, Self::positive)?;
        self.opt(
            "output.checkpoint_every",
            o.checkpoint_every,
            Self::positive,
        )?;
        let mut seen = BTreeSet::new();
        for (i, q) in o.status.iter().flatten().enumerate() {
            let key = format!("output.status[{i}]");
            let mesh = q.strip_prefix("mesh:");
            match mesh {
                Some(rest) => self.mesh_quantity(file, &key, q, rest)?,
                None => self.status_quantity(&key, q)?,
            }
            if !seen.insert(q.as_str()) {
                return Err(self.err(key, format!("\"{q}\" is listed twice")));
            }
            if mesh.is_none() {
                self.status_needs(file, &key, q)?;
            }
        }
        self.probes(file, &o.probes)
    }

    /// A status quantity `mesh:<id>:<quantity>` (`rest` after `mesh:`), listed as `key`:
    /// an existing mesh, a known quantity, the torque only of a mesh with a rotation, the
    /// heat only with heat transfer.
    fn mesh_quantity(&self, file: &CaseFile, key: &str, q: &str, rest: &str) -> R {
        let Some((id, what)) = rest.rsplit_once(':') else {
            return Err(self.err(
                key,
                format!(
                    "\"{q}\": a mesh quantity is `mesh:<id>:<quantity>`, e.g. \"mesh:hopper:heat\""
                ),
            ));
        };
        let Some(mesh) = file.mesh.iter().find(|m| m.id == id) else {
            let ids: Vec<&str> = file.mesh.iter().map(|m| m.id.as_str()).collect();
            return Err(self.err(
                key,
                format!(
                    "\"{q}\": no [[mesh]] has the id \"{id}\" (the ids are {}){}",
                    quoted_list(&ids),
                    did_you_mean(id, &ids)
                ),
            ));
        };
        if what == "torque"
            && mesh
                .motion
                .as_ref()
                .and_then(|m| m.rotation.as_ref())
                .is_none()
        {
            return Err(self.err(
                key,
                format!(
                    "\"{q}\": the torque is taken about the mesh's rotation axis through its rotation origin, and mesh \"{id}\" has no `motion = {{ rotation = ... }}`; give it one (angular_velocity = 0.0 holds it still) or ask for mesh:{id}:force_x|_y|_z"
                ),
            ));
        }
        if !MESH_QUANTITIES.contains(&what) {
            return Err(self.err(
                key,
                format!(
                    "\"{q}\": unknown mesh quantity \"{what}\" (known: {}){}",
                    MESH_QUANTITIES.join(", "),
                    did_you_mean(what, MESH_QUANTITIES)
                ),
            ));
        }
        if what == "heat" && file.enable_heat_transfer.is_none() {
            return Err(self.err(
                key,
                format!("\"{q}\" needs heat transfer: add an `[enable_heat_transfer]` section"),
            ));
        }
        Ok(())
    }

    /// A status quantity other than a mesh's, listed as `key`: one of
    /// [`STATUS_QUANTITIES`].
    fn status_quantity(&self, key: &str, q: &str) -> R {
        if !STATUS_QUANTITIES.contains(&q) {
            return Err(self.err(
                key,
                format!(
                    "unknown status quantity \"{q}\"; the quantities are {} and per mesh mesh:<id>:{}{}",
                    STATUS_QUANTITIES.join(", "),
                    MESH_QUANTITIES.join("|"),
                    did_you_mean(q, STATUS_QUANTITIES)
                ),
            ));
        }
        Ok(())
    }

    /// The effect a status quantity needs: tracked surface heating for the
    /// `surfaceHeating_*` energies, surface heating for `heat_*`, heat transfer for the
    /// temperatures and `wall_heat`.
    fn status_needs(&self, file: &CaseFile, key: &str, q: &str) -> R {
        let heat = file.enable_heat_transfer.is_some();
        let surf = file.enable_surface_heating.as_ref();
        let tracked = surf.and_then(|s| s.track_heating.as_deref()) == Some("yes");
        let needs = if q.starts_with("surfaceHeating_") {
            (!tracked).then_some(
                "needs tracked surface heating: add `[enable_surface_heating]` with track_heating = \"yes\"",
            )
        } else if q.starts_with("heat_") {
            surf.is_none()
                .then_some("needs surface heating: add an `[enable_surface_heating]` section")
        } else if q == "mean_temperature" || q == "max_temperature" || q == "wall_heat" {
            (!heat).then_some("needs heat transfer: add an `[enable_heat_transfer]` section")
        } else {
            None
        };
        match needs {
            Some(n) => Err(self.err(key, format!("\"{q}\" {n}"))),
            None => Ok(()),
        }
    }

    /// `output.probes`: ids that a particle of the case has, each once.
    fn probes(&self, file: &CaseFile, probes: &[u64]) -> R {
        let explicit = explicit_particle_ids(file);
        let inserted = inserted_particle_ids(file);
        let mut seen = BTreeSet::new();
        for (i, id) in probes.iter().enumerate() {
            let key = format!("output.probes[{i}]");
            if !explicit.contains(id) && !inserted.contains(id) {
                return Err(self.err(
                    key,
                    format!(
                        "no particle has id {id}: {}",
                        particle_ids(&explicit, &inserted)
                    ),
                ));
            }
            if !seen.insert(*id) {
                return Err(self.err(key, format!("particle {id} is probed twice")));
            }
        }
        Ok(())
    }
}

/// The ids the particles of a case have, for a message: the first ten `[[particle]]` ids
/// and the range of the inserted ones.
fn particle_ids(explicit: &[u64], inserted: &std::ops::RangeInclusive<u64>) -> String {
    let mut have = Vec::new();
    if !explicit.is_empty() {
        let mut e = explicit.to_vec();
        e.sort_unstable();
        let list: Vec<String> = e.iter().take(10).map(|x| x.to_string()).collect();
        let more = if e.len() > 10 { ", …" } else { "" };
        have.push(format!(
            "the [[particle]] ids are {}{more}",
            list.join(", ")
        ));
    }
    if !inserted.is_empty() {
        have.push(format!(
            "inserted particles get ids {} to {}",
            inserted.start(),
            inserted.end()
        ));
    }
    if have.is_empty() {
        "the case has no particles".to_string()
    } else {
        have.join(" and ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::OUTPUT_DOC;

    /// Every status quantity has a row (unit, meaning, source) in the status table of
    /// `docs/output.md`.
    #[test]
    fn every_status_quantity_has_a_row_in_docs_output_md() {
        let rows: Vec<&str> = OUTPUT_DOC
            .lines()
            .filter(|l| l.starts_with("| `"))
            .collect();
        let has_row = |q: &str| {
            let cell = format!("`{q}`");
            rows.iter().any(|r| {
                let first = r.split(" | ").next().unwrap_or("");
                let cols = r.matches(" | ").count();
                cols >= 3
                    && first
                        .split(", ")
                        .any(|c| c.trim_start_matches("| ") == cell)
            })
        };
        let mut names: Vec<String> = STATUS_QUANTITIES.iter().map(|q| q.to_string()).collect();
        names.extend(MESH_QUANTITIES.iter().map(|q| format!("mesh:<id>:{q}")));
        let missing: Vec<&String> = names.iter().filter(|q| !has_row(q)).collect();
        assert!(
            missing.is_empty(),
            "status quantities without a row in docs/output.md: {missing:?}"
        );
    }

    #[test]
    fn nearest_basics() {
        assert_eq!(nearest("glas", &["steel", "glass"]), Some("glass"));
        assert_eq!(nearest("fast", &["auto"]), None);
        assert_eq!(nearest("x", &[]), None);
    }
}
