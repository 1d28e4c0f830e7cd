//! The study's scenes, each with its independent reference (`docs/verification.md`):
//!
//! * Chung & Ooi tests 1–3: elastic head-on impacts of two spheres (T1), a sphere on a
//!   rigid mesh plane (T2) and the rebound restitution with damping (T3), against the
//!   closed forms of the model: Hertz (`docs/verification.md#chung-and-ooi-tests-1-to-3`) or,
//!   for `hooke` with its characteristic velocity set to the impact speed, the linear
//!   oscillator (`ω = sqrt(k/m*)`, `δmax = v/ω`, `Fmax = k δmax`, `t_c = π/ω`, rebound `e`).
//! * Impact heat: a head-on impact with surface heating must generate `½ m* v² (1 − e²)`
//!   (`docs/verification.md#impact-heat`), two glass spheres and a steel sphere on a copper
//!   plate.
//! * Energy budget: spheres thrown into an open box and settled; `KE + PE + elastic +
//!   heat` must stay at its initial value (the error is its largest drift, relative to
//!   the initial KE plus the potential energy released).
//! * Hopper discharge and drum heating: small versions of `cases/hopper_short.toml` and
//!   `cases/drum_short.toml`, referred to the finest time step of the same model.

use super::setting::{Dt, Normal, Setting, DEFAULT_SKIN};
use super::StudyError;
use crate::error::{Error, Result};
use crate::mesh::generate::{box_open_top, flat_plate, write_project_meshes};
use crate::mesh::import::write_binary_stl;
use crate::setup::MaterialProps;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use toml::Table;

/// The groups of scenes; each has its own panel in the plot and table in the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Family {
    /// Chung & Ooi tests 1 and 2: δmax, Fmax, t_c.
    ChungOoi,
    /// Chung & Ooi test 3: rebound restitution.
    Restitution,
    ImpactHeat,
    Budget,
    Hopper,
    Drum,
}

impl Family {
    pub const ALL: [Family; 6] = [
        Family::ChungOoi,
        Family::Restitution,
        Family::ImpactHeat,
        Family::Budget,
        Family::Hopper,
        Family::Drum,
    ];

    pub fn title(self) -> &'static str {
        match self {
            Family::ChungOoi => "Chung & Ooi tests 1-2",
            Family::Restitution => "Chung & Ooi test 3: restitution",
            Family::ImpactHeat => "Impact heat vs ½ m* v² (1 − e²)",
            Family::Budget => "Energy budget of a settling pile",
            Family::Hopper => "Hopper discharge rate",
            Family::Drum => "Drum temperature rise",
        }
    }

    /// References come from the finest time step of the same model (not a closed form).
    pub fn self_referenced(self) -> bool {
        matches!(self, Family::Hopper | Family::Drum)
    }
}

/// A material with every property the case keys need (the resolved form of setup).
pub type Material = MaterialProps;

/// The `[[material]]` table of `m`.
fn material_toml(m: &Material) -> String {
    format!(
        "[[material]]\nname = \"{}\"\nyoungsModulus = {:e}\npoissonsRatio = {}\ndensity = {}\nthermalConductivity = {:e}\nthermalCapacity = {:e}\nelectricalResistivity = {:e}\n",
        m.name, m.youngs, m.poisson, m.density, m.conductivity, m.capacity, m.resistivity
    )
}

fn sphere_mass(m: &Material, r: f64) -> f64 {
    m.density * 4.0 / 3.0 * PI * r * r * r
}

fn interaction(a: &str, b: &str, e: f64, mu: f64) -> String {
    format!("[[interaction]]\nmaterials = [\"{a}\", \"{b}\"]\ncoefficientRestitution = {e}\ncoefficientFriction = {mu}\n")
}

const HEATING: &str = "[enable_heat_transfer]\ninitial_temperature = 293.15\n\
     [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n";

fn contact_models(heating: bool) -> String {
    let settings = if heating {
        "settings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }\n"
    } else {
        ""
    };
    format!(
        "[particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n{settings}\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n{settings}"
    )
}

/// Chung & Ooi and heating materials (`docs/verification.md`): name, E (Pa), ν, ρ (kg/m³),
/// λ (W/(m K)), c (J/(kg K)), ρ_e (Ω m). The thermal values matter only for the heat
/// impacts; "rigid" is a plane with the E* of the sphere alone.
const MATERIALS: [(&str, [f64; 6]); 9] = [
    ("glass", [48e9, 0.20, 2800.0, 1.0, 840.0, 1.0]),
    ("limestone", [20e9, 0.25, 2500.0, 1.0, 840.0, 1.0]),
    ("al_alloy", [70e9, 0.33, 2700.0, 1.0, 840.0, 1.0]),
    ("mg_alloy", [40e9, 0.35, 1800.0, 1.0, 840.0, 1.0]),
    ("al_oxide", [380e9, 0.23, 4000.0, 1.0, 840.0, 1.0]),
    ("cast_iron", [100e9, 0.25, 7000.0, 1.0, 840.0, 1.0]),
    ("rigid", [1e30, 0.0, 7800.0, 1.0, 840.0, 1.0]),
    ("steel", [200e9, 0.3, 7800.0, 50.0, 470.0, 1.0e-7]),
    ("copper", [120e9, 0.34, 8960.0, 400.0, 385.0, 1.7e-8]),
];

/// A material of [`MATERIALS`] by name.
fn material(name: &str) -> Material {
    let (_, [youngs, poisson, density, conductivity, capacity, resistivity]) = MATERIALS
        .iter()
        .find(|m| m.0 == name)
        .copied()
        .expect("a material of the table");
    Material {
        name: name.into(),
        youngs,
        youngs_original: youngs,
        poisson,
        density,
        conductivity,
        capacity,
        resistivity,
    }
}

/// What an impact scene is measured for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ImpactKind {
    /// δmax, Fmax, t_c (elastic, e = 1).
    Shape,
    /// Rebound restitution.
    Restitution,
    /// Heat generated (surface heating on).
    Heat,
}

/// A head-on impact: two equal spheres at ±v (wall = None) or a sphere at v onto a
/// mesh plane of material `wall`.
#[derive(Debug, Clone)]
pub struct Impact {
    pub kind: ImpactKind,
    pub particle: Material,
    pub wall: Option<Material>,
    pub r: f64,
    /// Speed of each body (m/s); the relative approach speed is 2v for two spheres.
    pub v: f64,
    pub restitution: f64,
}

/// Closed-form figures of an impact for one normal law.
#[derive(Debug, Clone, Copy)]
pub struct ImpactReference {
    pub delta_max: f64,
    pub f_max: f64,
    pub t_c: f64,
    pub restitution: f64,
    pub heat: f64,
}

impl Impact {
    pub fn new(
        kind: ImpactKind,
        particle: Material,
        wall: Option<Material>,
        r: f64,
        v: f64,
        restitution: f64,
    ) -> Self {
        Impact {
            kind,
            particle,
            wall,
            r,
            v,
            restitution,
        }
    }

    pub fn v_rel(&self) -> f64 {
        if self.wall.is_some() {
            self.v
        } else {
            2.0 * self.v
        }
    }

    /// E*, R*, m* (`docs/physics.md#effective-parameters`), written out here independently
    /// of `laws::pair`.
    pub fn effective(&self) -> (f64, f64, f64) {
        let p = &self.particle;
        let w = self.wall.as_ref().unwrap_or(p);
        let e_star = 1.0
            / ((1.0 - p.poisson * p.poisson) / p.youngs + (1.0 - w.poisson * w.poisson) / w.youngs);
        let m = sphere_mass(p, self.r);
        match self.wall {
            Some(_) => (e_star, self.r, m),
            None => (e_star, 0.5 * self.r, 0.5 * m),
        }
    }

    /// The closed forms of `normal` (the Hooke stiffness with V = the impact speed).
    pub fn reference(&self, normal: Normal) -> ImpactReference {
        let (e, r, m) = self.effective();
        let v = self.v_rel();
        let heat = 0.5 * m * v * v * (1.0 - self.restitution * self.restitution);
        match normal {
            Normal::Hertz => {
                let d = (15.0 * m * v * v / (16.0 * e * r.sqrt())).powf(0.4);
                ImpactReference {
                    delta_max: d,
                    f_max: 4.0 / 3.0 * e * r.sqrt() * d.powf(1.5),
                    t_c: 2.868 * (m * m / (r * e * e * v)).powf(0.2),
                    restitution: self.restitution,
                    heat,
                }
            }
            Normal::Hooke => {
                let k = 16.0 / 15.0
                    * r.sqrt()
                    * e
                    * (15.0 * m * v * v / (16.0 * r.sqrt() * e)).powf(0.2);
                let w = (k / m).sqrt();
                ImpactReference {
                    delta_max: v / w,
                    f_max: k * v / w,
                    t_c: PI / w,
                    restitution: self.restitution,
                    heat,
                }
            }
        }
    }

    /// The case text: bodies a quarter of the contact time apart, run for 3¼ contact times.
    fn case(&self) -> String {
        let t_c = self.reference(Normal::Hertz).t_c;
        let gap = self.v * 0.25 * t_c;
        let (p, r, v) = (&self.particle, self.r, self.v);
        let heating = self.kind == ImpactKind::Heat;
        let mut s = format!(
            "version = 1\n[simulation]\nend_time = {end:e}\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\ncharacteristic_velocity = {vr}\n{m}{models}",
            end = 3.5 * t_c,
            vr = self.v_rel(),
            m = material_toml(p),
            models = contact_models(heating),
        );
        if heating {
            s += HEATING;
        }
        s += &interaction(&p.name, &p.name, self.restitution, 0.0);
        match &self.wall {
            Some(w) => {
                s += &material_toml(w);
                s += &interaction(&p.name, &w.name, self.restitution, 0.0);
                s += &format!(
                    "[[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"{}\"\n\
                     [[particle]]\nid = 1\nposition = [{:e}, {:e}, {:e}]\nvelocity = [0.0, 0.0, {}]\nradius = {r}\nmaterial = \"{}\"\n",
                    w.name, 0.12 * r, -0.08 * r, r + gap, -v, p.name
                );
            }
            None => {
                for (id, sign) in [(1, -1.0), (2, 1.0)] {
                    s += &format!(
                        "[[particle]]\nid = {id}\nposition = [{:e}, 0.0, 0.0]\nvelocity = [{}, 0.0, 0.0]\nradius = {r}\nmaterial = \"{}\"\n",
                        sign * (r + gap),
                        -sign * v,
                        p.name
                    );
                }
            }
        }
        s
    }
}

/// How a scene is measured.
#[derive(Debug, Clone)]
pub enum Probe {
    Impact(Impact),
    /// Budget closure.
    Budget,
    Hopper,
    Drum,
}

/// One scene of the study: a base case (hertz, auto dt) and what to measure.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub family: Family,
    /// Case label in the tables, e.g. "T1 glass".
    pub label: String,
    pub case: Table,
    /// Where the case file is placed (meshes are found relative to it).
    pub dir: PathBuf,
    pub probe: Probe,
    /// Settings to run.
    pub settings: Vec<super::setting::Setting>,
}

/// Sizes of the scenes: the full study or the `--quick` subset.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    pub quick: bool,
}

impl Plan {
    pub fn fractions(&self, dense: bool) -> Vec<f64> {
        if self.quick && dense {
            vec![0.1, 0.2, 0.4]
        } else {
            super::setting::FRACTIONS.to_vec()
        }
    }

    /// Spheres and end time of the settling pile.
    pub fn pile(&self) -> (usize, f64) {
        if self.quick {
            (60, 0.05)
        } else {
            (400, 0.15)
        }
    }

    /// Spheres of the hopper.
    pub fn hopper(&self) -> usize {
        if self.quick {
            100
        } else {
            800
        }
    }

    /// Spheres and end time of the drum.
    pub fn drum(&self) -> (usize, f64) {
        if self.quick {
            (80, 0.2)
        } else {
            (600, 0.8)
        }
    }

    pub fn skins(&self) -> Vec<f64> {
        if self.quick {
            vec![1.0]
        } else {
            super::setting::SKINS
                .iter()
                .copied()
                .filter(|&s| s != DEFAULT_SKIN)
                .collect()
        }
    }
}

fn parse_table(text: &str, what: &str) -> Result<Table> {
    text.parse::<Table>().map_err(|cause| {
        StudyError::CaseText {
            what: what.into(),
            cause,
        }
        .into()
    })
}

fn write_mesh(dir: &Path, mesh: &crate::mesh::import::RawMesh, file: &str) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let path = dir.join(file);
    write_binary_stl(&path, mesh, file).map_err(|e| Error::io(&path, e))
}

/// A labelled impact scene of a family.
type LabelledImpact = (Family, String, Impact);

/// The impact scenes, in table order.
pub fn impacts(plan: &Plan) -> Vec<LabelledImpact> {
    let full = !plan.quick;
    let mut out = Vec::new();
    shape_impacts(full, &mut out);
    restitution_impacts(full, &mut out);
    heat_impacts(&mut out);
    out
}

/// Adds the scene `imp` with its family and label to `out` when `on`.
fn add_impact(out: &mut Vec<LabelledImpact>, on: bool, family: Family, label: &str, imp: Impact) {
    if on {
        out.push((family, label.to_string(), imp));
    }
}

/// Chung & Ooi's shape tests: T1 (equal spheres: glass, and with `full` limestone) and
/// T2 (a sphere on a rigid wall: Al alloy, and with `full` Mg alloy).
fn shape_impacts(full: bool, out: &mut Vec<LabelledImpact>) {
    use ImpactKind::Shape;
    let co = Family::ChungOoi;
    let t1 = |m: &str| Impact::new(Shape, material(m), None, 0.01, 10.0, 1.0);
    add_impact(out, true, co, "T1 glass", t1("glass"));
    add_impact(out, full, co, "T1 limestone", t1("limestone"));
    let t2 = |m: &str| Impact::new(Shape, material(m), Some(material("rigid")), 0.1, 0.2, 1.0);
    add_impact(out, true, co, "T2 Al alloy", t2("al_alloy"));
    add_impact(out, full, co, "T2 Mg alloy", t2("mg_alloy"));
}

/// Chung & Ooi's T3 restitution tests: Al oxide and cast iron at e = 0.1, 0.5, 0.9, on a
/// rigid wall and as a pair; without `full` only cast iron at e = 0.5.
fn restitution_impacts(full: bool, out: &mut Vec<LabelledImpact>) {
    for (m, name) in [
        (material("al_oxide"), "Al oxide"),
        (material("cast_iron"), "cast iron"),
    ] {
        for e in [0.1, 0.5, 0.9] {
            for (wall, on) in [(Some(material("rigid")), "wall"), (None, "pair")] {
                let imp = Impact::new(ImpactKind::Restitution, m.clone(), wall, 0.0025, 3.9, e);
                let quick = name == "cast iron" && e == 0.5;
                add_impact(
                    out,
                    full || quick,
                    Family::Restitution,
                    &format!("T3 {name} {on} e={e}"),
                    imp,
                );
            }
        }
    }
}

/// The impact-heat scenes: a glass pair at ±10 m/s and a steel sphere on copper at 1 m/s.
fn heat_impacts(out: &mut Vec<LabelledImpact>) {
    use ImpactKind::Heat;
    let h = Family::ImpactHeat;
    let glass = Impact::new(Heat, material("glass"), None, 0.01, 10.0, 0.5);
    add_impact(out, true, h, "glass pair ±10 m/s", glass);
    let copper = Some(material("copper"));
    let steel = Impact::new(Heat, material("steel"), copper, 0.005, 1.0, 0.5);
    add_impact(out, true, h, "steel on copper 1 m/s", steel);
}

/// The settings of an impact scene: for each normal law the time steps at the Rayleigh
/// fractions `fr`, then `auto`.
fn impact_settings(fr: Vec<f64>) -> Vec<Setting> {
    let mut v = Vec::new();
    for n in Normal::ALL {
        v.extend(fr.iter().map(|&f| Setting::new(n, Dt::Rayleigh(f))));
        v.push(Setting::new(n, Dt::Auto));
    }
    v
}

/// The settings of a dense scene: those of an impact at the plan's dense fractions, the
/// plan's skins (hertz, `auto`) and, with `seed2`, the second insertion seed.
fn dense_settings(plan: &Plan, seed2: bool) -> Vec<Setting> {
    let mut v = impact_settings(plan.fractions(true));
    for &skin in &plan.skins() {
        v.push(Setting {
            skin,
            ..Setting::new(Normal::Hertz, Dt::Auto)
        });
    }
    if seed2 {
        v.push(Setting {
            seed: 2,
            ..Setting::new(Normal::Hertz, Dt::Auto)
        });
    }
    v
}

/// Every scene of the plan, with its files written under `scratch`.
pub fn scenarios(plan: &Plan, scratch: &Path) -> Result<Vec<Scenario>> {
    let mut out = Vec::new();
    let dir = scratch.join("impacts");
    for (k, (family, label, imp)) in impacts(plan).into_iter().enumerate() {
        let d = dir.join(format!("{k}"));
        if imp.wall.is_some() {
            write_mesh(&d, &flat_plate(4.0 * imp.r, 6), "plate.stl")?;
        }
        out.push(Scenario {
            family,
            label,
            case: parse_table(&imp.case(), "impact")?,
            dir: d,
            probe: Probe::Impact(imp),
            settings: impact_settings(plan.fractions(false)),
        });
    }
    pile_scenarios(plan, scratch, &mut out)?;
    shipped_scenarios(plan, scratch, &mut out)?;
    Ok(out)
}

/// The energy-budget piles (μ = 0.5 and 0), in an open box written under `scratch`.
fn pile_scenarios(plan: &Plan, scratch: &Path, out: &mut Vec<Scenario>) -> Result<()> {
    let pile = scratch.join("pile");
    write_mesh(
        &pile,
        &box_open_top([-0.02, -0.02, 0.0], [0.02, 0.02, 0.06], 4),
        "box.stl",
    )?;
    let (count, end) = plan.pile();
    for mu in [0.5, 0.0] {
        out.push(Scenario {
            family: Family::Budget,
            label: format!("pile μ={mu}"),
            case: parse_table(&pile_case(count, end, mu), "pile")?,
            dir: pile.clone(),
            probe: Probe::Budget,
            settings: dense_settings(plan, false),
        });
    }
    Ok(())
}

/// The shipped `hopper_short` and `drum_short` with the plan's counts (and the drum's
/// end time), in `scratch/cases` beside the project meshes in `scratch/meshes`.
fn shipped_scenarios(plan: &Plan, scratch: &Path, out: &mut Vec<Scenario>) -> Result<()> {
    // the shipped cases name their meshes as ../meshes/…
    let cases = scratch.join("cases");
    std::fs::create_dir_all(&cases).map_err(|e| Error::io(&cases, e))?;
    write_project_meshes(&scratch.join("meshes")).map_err(|e| Error::io(scratch, e))?;
    let hop = plan.hopper();
    let (drum, drum_end) = plan.drum();
    let mut h = shipped_case(
        include_str!("../../cases/hopper_short.toml"),
        "hopper_short",
    )?;
    set_count(&mut h, hop);
    out.push(Scenario {
        family: Family::Hopper,
        label: format!("hopper_short with {hop} spheres"),
        case: h,
        dir: cases.clone(),
        probe: Probe::Hopper,
        settings: dense_settings(plan, true),
    });
    let mut d = shipped_case(include_str!("../../cases/drum_short.toml"), "drum_short")?;
    set_count(&mut d, drum);
    if let Some(s) = d.get_mut("simulation").and_then(|s| s.as_table_mut()) {
        s.insert("end_time".into(), toml::Value::Float(drum_end));
    }
    out.push(Scenario {
        family: Family::Drum,
        label: format!("drum_short with {drum} spheres for {drum_end} s"),
        case: d,
        dir: cases,
        probe: Probe::Drum,
        settings: dense_settings(plan, true),
    });
    Ok(())
}

/// A shipped case without its `[output]` (its probes name ids of the full count).
fn shipped_case(text: &str, what: &str) -> Result<Table> {
    let mut t = parse_table(text, what)?;
    t.remove("output");
    Ok(t)
}

fn set_count(t: &mut Table, n: usize) {
    if let Some(toml::Value::Array(list)) = t.get_mut("insertion") {
        if let Some(ins) = list.first_mut().and_then(|v| v.as_table_mut()) {
            ins.insert("count".into(), toml::Value::Integer(n as i64));
        }
    }
}

/// Glass spheres (r 1.5–2 mm, E = 1e7 Pa, e = 0.6) thrown into an open steel box
/// 4 × 4 cm, all heating on and tracked, the wall's temperature tracked: the budget test
/// scene of `tests/all/heating.rs`, narrower and longer so that the spheres settle into
/// a bed of several layers.
fn pile_case(count: usize, end: f64, mu: f64) -> String {
    let glass = Material {
        youngs: 1e7,
        poisson: 0.3,
        density: 2500.0,
        resistivity: 1e3,
        ..material("glass")
    };
    let steel = Material {
        youngs: 2e8,
        poisson: 0.29,
        conductivity: 45.0,
        resistivity: 1.7e-7,
        ..material("steel")
    };
    format!(
        "version = 1\n[simulation]\nend_time = {end}\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.2, -0.2, -0.2], max = [0.2, 0.2, 0.2] }}\n\
         {g}{s}{i}{models}{HEATING}\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\nheat_transfer = {{ thickness = 0.002 }}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.017, -0.017, 0.005], max = [0.017, 0.017, 0.055] }} }}\ncount = {count}\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 1\nvelocity = [0.3, -0.2, -0.5]\n",
        g = material_toml(&glass),
        s = material_toml(&steel),
        i = interaction("glass", "glass", 0.6, mu) + &interaction("glass", "steel", 0.6, mu),
        models = contact_models(true),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_closed_forms_match_validation_tables() {
        // Chung & Ooi (2011), docs/verification.md: T1 glass 274.11 µm, 10.697 kN, 40.34 µs;
        // T2 Al 49.31 µm, 11.468 kN, 725.6 µs; T3 cast iron 17.189 µm, 506.8 N, 12.971 µs
        let plan = Plan { quick: false };
        let all = impacts(&plan);
        let find = |l: &str| all.iter().find(|(_, n, _)| n == l).unwrap().2.clone();
        let mut t3 = find("T3 cast iron wall e=0.5");
        t3.restitution = 1.0;
        for (imp, d, f, t) in [
            (find("T1 glass"), 274.11e-6, 10.697e3, 40.34e-6),
            (find("T2 Al alloy"), 49.31e-6, 11.468e3, 725.6e-6),
            (t3, 17.189e-6, 506.8, 12.971e-6),
        ] {
            let r = imp.reference(Normal::Hertz);
            assert!((r.delta_max - d).abs() < 2e-3 * d, "{}", r.delta_max);
            assert!((r.f_max - f).abs() < 2e-3 * f, "{}", r.f_max);
            assert!((r.t_c - t).abs() < 2e-3 * t, "{}", r.t_c);
            // Hooke with V = v: same δmax, 0.8 Fmax, t_c = π δmax / v
            let h = imp.reference(Normal::Hooke);
            assert!((h.delta_max - r.delta_max).abs() < 1e-12 * d);
            assert!((h.f_max - 0.8 * r.f_max).abs() < 1e-9 * f);
            assert!((h.t_c - PI * h.delta_max / imp.v_rel()).abs() < 1e-12 * t);
        }
        // docs/verification.md#impact-heat: two glass spheres at ±10 m/s, e = 0.5: 0.8796459 J
        let heat = find("glass pair ±10 m/s").reference(Normal::Hertz).heat;
        assert!((heat - 0.8796459).abs() < 1e-6);
    }
}
