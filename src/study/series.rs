//! From runs to what the report and the plot show: references of the self-referenced
//! families, and per quantity and model the error and cost of each setting.

use super::measure::Record;
use super::scenes::Family;
use super::setting::{Dt, Normal, Setting, DEFAULT_SKIN};

/// Which sweep a series belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sweep {
    /// Time step (fractions of t_R, and `auto`) at the default skin.
    Dt,
    /// Skin at the automatic time step.
    Skin,
}

/// A setting's figures for one quantity: the worst error over the cases that measure it,
/// and their summed cost.
#[derive(Debug, Clone, Copy)]
pub struct Point {
    pub setting: Setting,
    /// Worst error over the cases; NaN if one of them failed.
    pub error: f64,
    /// CPU seconds (see [`Cost::seconds`](super::measure::Cost)).
    pub seconds: f64,
    pub wall_seconds: f64,
    pub particle_steps: f64,
    /// Mean dt / t_R over the cases (for `auto`, where the default landed).
    pub fraction: f64,
    /// The fewest steps per contact time among the cases.
    pub min_steps_per_contact: f64,
    pub cases: usize,
}

impl Point {
    pub fn particle_steps_per_second(&self) -> f64 {
        self.particle_steps / self.seconds
    }
}

#[derive(Debug, Clone)]
pub struct Series {
    pub family: Family,
    pub quantity: String,
    pub normal: Normal,
    pub sweep: Sweep,
    /// Dt: coarsest first, `auto` last; Skin: smallest skin first.
    pub points: Vec<Point>,
}

impl Series {
    pub fn label(&self) -> String {
        format!("{} ({})", self.quantity, self.normal.name())
    }

    /// The point at fraction `f` of t_R (Dt sweep).
    pub fn at(&self, dt: Dt) -> Option<&Point> {
        self.points.iter().find(|p| p.setting.dt == dt)
    }

    /// The fraction-of-t_R points, coarsest first.
    pub fn fractions(&self) -> impl Iterator<Item = (f64, &Point)> {
        self.points.iter().filter_map(|p| match p.setting.dt {
            Dt::Rayleigh(f) => Some((f, p)),
            Dt::Auto => None,
        })
    }
}

/// The finest fraction of t_R among the runs of case `label`.
pub fn finest(records: &[Record], label: &str) -> Option<f64> {
    records
        .iter()
        .filter(|r| r.label == label)
        .filter_map(|r| match r.setting.dt {
            Dt::Rayleigh(f) => Some(f),
            Dt::Auto => None,
        })
        .min_by(f64::total_cmp)
}

/// Give every measure of a self-referenced family the value of the same case, model and
/// quantity at the case's finest time step (default skin, first seed) as its reference.
pub fn fill_references(records: &mut [Record]) {
    let mut refs = Vec::new();
    for r in records.iter().filter(|r| r.family.self_referenced()) {
        let f = finest(records, &r.label);
        if f.map(Dt::Rayleigh) == Some(r.setting.dt)
            && r.setting.in_dt_sweep()
            && r.failure.is_none()
        {
            for m in &r.measures {
                refs.push((
                    r.label.clone(),
                    r.setting.normal,
                    m.quantity.clone(),
                    m.value,
                ));
            }
        }
    }
    for r in records.iter_mut().filter(|r| r.family.self_referenced()) {
        for m in &mut r.measures {
            let hit = refs
                .iter()
                .find(|(l, n, q, _)| *l == r.label && *n == r.setting.normal && *q == m.quantity);
            let v = hit.map(|h| h.3).unwrap_or(f64::NAN);
            m.reference = v;
            m.scale = v.abs();
        }
    }
}

/// The quantities of a family, in the order they first appear.
pub fn quantities(records: &[Record], family: Family) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in records.iter().filter(|r| r.family == family) {
        for m in &r.measures {
            if !out.contains(&m.quantity) {
                out.push(m.quantity.clone());
            }
        }
    }
    out
}

/// Which quantities a case label measures (from any successful run of it).
fn case_quantities(records: &[Record], family: Family, label: &str) -> Vec<String> {
    records
        .iter()
        .filter(|r| r.family == family && r.label == label)
        .flat_map(|r| r.measures.iter().map(|m| m.quantity.clone()))
        .collect()
}

/// The point of `quantity` at `setting`, over every case of the family that measures it.
pub fn point(
    records: &[Record],
    family: Family,
    quantity: &str,
    setting: &Setting,
) -> Option<Point> {
    let runs: Vec<&Record> = records
        .iter()
        .filter(|r| r.family == family && r.setting == *setting)
        .filter(|r| {
            case_quantities(records, family, &r.label)
                .iter()
                .any(|q| q == quantity)
        })
        .collect();
    if runs.is_empty() {
        return None;
    }
    let mut error: f64 = 0.0;
    for r in &runs {
        match (r.failure.is_some(), r.measure(quantity)) {
            (false, Some(m)) => error = error.max(m.error()),
            _ => error = f64::NAN,
        }
        if error.is_nan() {
            break;
        }
    }
    Some(Point {
        setting: *setting,
        error,
        seconds: runs.iter().map(|r| r.cost.seconds).sum(),
        wall_seconds: runs.iter().map(|r| r.cost.wall_seconds).sum(),
        particle_steps: runs.iter().map(|r| r.cost.particle_steps).sum(),
        fraction: runs.iter().map(|r| r.dt / r.base.rayleigh).sum::<f64>() / runs.len() as f64,
        min_steps_per_contact: runs
            .iter()
            .map(|r| r.steps_per_contact())
            .fold(f64::INFINITY, f64::min),
        cases: runs.len(),
    })
}

/// Every series of the records.
pub fn build(records: &[Record]) -> Vec<Series> {
    let mut settings: Vec<Setting> = Vec::new();
    for r in records {
        if !settings.contains(&r.setting) {
            settings.push(r.setting);
        }
    }
    let order = |s: &Setting| match s.dt {
        Dt::Rayleigh(f) => -f,
        Dt::Auto => f64::INFINITY,
    };
    settings.sort_by(|a, b| {
        order(a)
            .total_cmp(&order(b))
            .then(a.skin.total_cmp(&b.skin))
    });
    let mut out = Vec::new();
    for family in Family::ALL {
        for quantity in quantities(records, family) {
            for normal in Normal::ALL {
                for sweep in [Sweep::Dt, Sweep::Skin] {
                    let points: Vec<Point> = settings
                        .iter()
                        .filter(|s| s.normal == normal)
                        .filter(|s| match sweep {
                            Sweep::Dt => s.in_dt_sweep(),
                            Sweep::Skin => s.in_skin_sweep(),
                        })
                        .filter_map(|s| point(records, family, &quantity, s))
                        .collect();
                    // a skin "sweep" of one skin is no sweep
                    if points.len() < 2 {
                        continue;
                    }
                    out.push(Series {
                        family,
                        quantity: quantity.clone(),
                        normal,
                        sweep,
                        points,
                    });
                }
            }
        }
    }
    out
}

/// Seed-to-seed differences of the self-referenced quantities: the second insertion seed
/// against the first, both hertz at the `auto` time step, relative to the reference.
pub fn seed_floors(records: &[Record]) -> Vec<super::plot::Floor> {
    let auto = |seed| Setting {
        seed,
        ..Setting::new(Normal::Hertz, Dt::Auto)
    };
    let mut out = Vec::new();
    for r2 in records
        .iter()
        .filter(|r| r.setting == auto(2) && r.failure.is_none())
    {
        let Some(r1) = records
            .iter()
            .find(|r| r.label == r2.label && r.setting == auto(1) && r.failure.is_none())
        else {
            continue;
        };
        for m2 in &r2.measures {
            if let Some(m1) = r1.measure(&m2.quantity) {
                out.push(super::plot::Floor {
                    family: r2.family,
                    quantity: m2.quantity.clone(),
                    error: (m2.value - m1.value).abs() / m1.scale,
                });
            }
        }
    }
    out
}

/// CPU time of a case at each skin, relative to the default skin (hertz, `auto`).
#[derive(Debug, Clone)]
pub struct SkinCost {
    pub label: String,
    /// (skin, CPU time / CPU time at skin 0.5), by skin.
    pub points: Vec<(f64, f64)>,
}

/// The skin sweep's cost per case.
pub fn skin_costs(records: &[Record]) -> Vec<SkinCost> {
    let sweep = |r: &&Record| {
        r.setting.in_skin_sweep() && r.setting.normal == Normal::Hertz && r.failure.is_none()
    };
    let mut out: Vec<SkinCost> = Vec::new();
    for r in records.iter().filter(sweep) {
        if out.iter().any(|c| c.label == r.label) {
            continue;
        }
        let runs: Vec<&Record> = records
            .iter()
            .filter(sweep)
            .filter(|o| o.label == r.label)
            .collect();
        let Some(def) = runs.iter().find(|o| o.setting.skin == DEFAULT_SKIN) else {
            continue;
        };
        let mut points: Vec<(f64, f64)> = runs
            .iter()
            .map(|o| (o.setting.skin, o.cost.seconds / def.cost.seconds))
            .collect();
        if points.len() < 2 {
            continue;
        }
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        out.push(SkinCost {
            label: r.label.clone(),
            points,
        });
    }
    out
}
