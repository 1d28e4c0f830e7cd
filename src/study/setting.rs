//! The numerical settings the study sweeps, and how one is written into a case.
//!
//! A setting is what a user would write in a case file: `simulation.timestep` (an
//! explicit fraction of the scene's Rayleigh time, with `allow_unsafe_timestep = true`
//! where that is above the safe limit, or `"auto"`), the `normal` law of both contact
//! models (the heating switch `heating_normal_<law>` follows the law), the neighbour
//! `simulation.skin` and the insertion `seed`. The edited case goes through the public
//! path (validation → scene) like any other.

use toml::{Table, Value};

/// Time-step fractions of the Rayleigh time swept by the full study.
pub const FRACTIONS: [f64; 5] = [0.02, 0.05, 0.1, 0.2, 0.4];
/// Neighbour skins (fractions of the largest radius) swept by the full study.
pub const SKINS: [f64; 4] = [0.1, 0.25, 0.5, 1.0];
/// The project's default skin (`simulation.skin`).
pub const DEFAULT_SKIN: f64 = 0.5;

/// The normal contact law of both contact models.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Normal {
    Hertz,
    Hooke,
}

impl Normal {
    pub const ALL: [Normal; 2] = [Normal::Hertz, Normal::Hooke];

    /// The case-file name (`normal = "hertz"`).
    pub fn name(self) -> &'static str {
        match self {
            Normal::Hertz => "hertz",
            Normal::Hooke => "hooke",
        }
    }
}

/// How the time step is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dt {
    /// `timestep = "auto"`: the project default, `min(0.15 t_R, t_H / 20)`.
    Auto,
    /// An explicit `timestep` of this fraction of the scene's Rayleigh time.
    Rayleigh(f64),
}

impl std::fmt::Display for Dt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Dt::Auto => write!(f, "auto"),
            Dt::Rayleigh(x) => write!(f, "{x} t_R"),
        }
    }
}

/// One point of the sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setting {
    pub normal: Normal,
    pub dt: Dt,
    pub skin: f64,
    pub seed: u64,
}

impl Setting {
    pub fn new(normal: Normal, dt: Dt) -> Self {
        Setting {
            normal,
            dt,
            skin: DEFAULT_SKIN,
            seed: 1,
        }
    }

    /// Part of the time-step sweep: default skin, first seed.
    pub fn in_dt_sweep(&self) -> bool {
        self.skin == DEFAULT_SKIN && self.seed == 1
    }

    /// Part of the skin sweep: automatic time step, first seed.
    pub fn in_skin_sweep(&self) -> bool {
        self.dt == Dt::Auto && self.seed == 1
    }
}

/// A sub-table of `t`, created if missing.
fn table_mut<'a>(t: &'a mut Table, key: &str) -> &'a mut Table {
    t.entry(key)
        .or_insert_with(|| Value::Table(Table::new()))
        .as_table_mut()
        .expect("case sections are tables")
}

/// The case `case` with setting `s` written in. `t_rayleigh` and `safe` are the Rayleigh
/// time and the safe explicit limit of the scene (from its `auto` analysis).
pub fn apply(case: &Table, s: &Setting, t_rayleigh: f64, safe: f64) -> Table {
    let mut t = case.clone();
    let sim = table_mut(&mut t, "simulation");
    sim.remove("allow_unsafe_timestep");
    match s.dt {
        Dt::Auto => {
            sim.insert("timestep".into(), Value::String("auto".into()));
        }
        Dt::Rayleigh(f) => {
            let dt = f * t_rayleigh;
            sim.insert("timestep".into(), Value::Float(dt));
            if dt > safe {
                sim.insert("allow_unsafe_timestep".into(), Value::Boolean(true));
            }
        }
    }
    sim.insert("skin".into(), Value::Float(s.skin));
    for key in ["particle_contact_model", "wall_contact_model"] {
        let m = table_mut(&mut t, key);
        m.insert("normal".into(), Value::String(s.normal.name().into()));
        if let Some(Value::Table(settings)) = m.get_mut("settings") {
            let hertz = settings.remove("heating_normal_hertz");
            let hooke = settings.remove("heating_normal_hooke");
            if let Some(v) = hertz.or(hooke) {
                settings.insert(format!("heating_normal_{}", s.normal.name()), v);
            }
        }
    }
    if let Some(Value::Array(list)) = t.get_mut("insertion") {
        for ins in list.iter_mut().filter_map(Value::as_table_mut) {
            ins.insert("seed".into(), Value::Integer(s.seed as i64));
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setting_is_written_as_a_user_would() {
        let case: Table = "[simulation]\nend_time = 1.0\n[particle_contact_model]\nnormal = \"hertz\"\nsettings = { heating_normal_hertz = \"on\" }\n[[insertion]]\ncount = 3\n"
            .parse()
            .unwrap();
        let s = Setting {
            normal: Normal::Hooke,
            dt: Dt::Rayleigh(0.4),
            skin: 0.25,
            seed: 2,
        };
        let t = apply(&case, &s, 1e-4, 2.5e-5);
        let sim = t["simulation"].as_table().unwrap();
        assert_eq!(sim["timestep"].as_float(), Some(0.4 * 1e-4));
        assert_eq!(sim["allow_unsafe_timestep"].as_bool(), Some(true));
        assert_eq!(sim["skin"].as_float(), Some(0.25));
        let pm = t["particle_contact_model"].as_table().unwrap();
        assert_eq!(pm["normal"].as_str(), Some("hooke"));
        let set = pm["settings"].as_table().unwrap();
        assert_eq!(set.len(), 1);
        assert_eq!(set["heating_normal_hooke"].as_str(), Some("on"));
        assert_eq!(t["wall_contact_model"]["normal"].as_str(), Some("hooke"));
        assert_eq!(t["insertion"][0]["seed"].as_integer(), Some(2));
        // below the safe limit: no flag
        let t = apply(
            &case,
            &Setting::new(Normal::Hertz, Dt::Rayleigh(0.1)),
            1e-4,
            2.5e-5,
        );
        assert!(t["simulation"].get("allow_unsafe_timestep").is_none());
    }
}
