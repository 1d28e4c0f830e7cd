//! Stage 2: from a validated case to a resolved [`Scene`]: materials and the pair table,
//! meshes loaded through the doctor, particles inserted, the time step chosen and checked.
//! Everything is checked here once, before step 1.

pub mod insertion;
pub mod timestep;

use crate::case::schema::{self, CaseFile};
use crate::case::{Case, CaseError};
use crate::error::{Error, Result};
use crate::laws::conduction::lambda_factor;
use crate::laws::pair::PairCoeff;
use crate::laws::partition::beta;
use crate::laws::V3;
use crate::mesh::import::{load_stl, DoctorReport, LoadOptions};
use crate::mesh::motion::{Motion, Rotation, Translation};
use crate::mesh::wall::{InPlane, TrackedWall, WallMesh, WallThermal};
use crate::particles::{ParticleSizes, ParticleThermal, Particles};
use nalgebra::Unit;
use std::path::{Path, PathBuf};

use crate::laws::attrition::{Attrition, WearMode, WearSeverity};
use crate::laws::fragmentation::{BreakageParams, Fragmentation};
use crate::laws::powder::{Compaction, Powder};
/// Normal law of a contact model (the registry's enum).
pub use crate::laws::registry::NormalModel as NormalKind;
use crate::laws::registry::RollingModel;
/// Tangential law of a contact model (the registry's enum).
pub use crate::laws::registry::TangentialModel as TangentialKind;
use crate::laws::table::Table;
use crate::laws::tangential::{TangentialCap, TangentialSpring};
use crate::laws::tempdep::TempFriction;
use crate::laws::time_dependent::{CoeffSchedule, ScheduledModulus, ScheduledPair};

/// A resolved contact model (`particle_contact_model` or `wall_contact_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModelSpec {
    /// The normal law (`normal`).
    pub normal: NormalKind,
    /// The tangential law (`tangential`).
    pub tangential: TangentialKind,
    /// `tangential_cap`: how Coulomb bounds the tangential force.
    pub cap: TangentialCap,
    /// `tangential_spring`: what the history law's spring does on unloading.
    pub spring: TangentialSpring,
    /// `rolling_friction`.
    pub rolling: RollingModel,
    /// `heating_normal_hertz` / `heating_normal_hooke` on.
    pub heat_normal: bool,
    /// `heating_tangential_history` on.
    pub heat_tangential: bool,
    /// `heating_rolling` on (only with rolling friction).
    pub heat_rolling: bool,
}

/// Resolved material.
#[derive(Debug, Clone, PartialEq)]
pub struct MaterialProps {
    /// The material's name.
    pub name: String,
    /// Young's modulus Y used by the mechanics (Pa, `youngsModulus`).
    pub youngs: f64,
    /// `youngsModulusOriginal`, the real modulus when `youngs` is softened (Pa); `youngs`
    /// when the material gives none.
    pub youngs_original: f64,
    /// Poisson's ratio ν.
    pub poisson: f64,
    /// Density ρ (kg/m³).
    pub density: f64,
    /// Thermal conductivity λ (W/(m K); 0 when not given).
    pub conductivity: f64,
    /// Specific heat capacity c (J/(kg K); 0 when not given).
    pub capacity: f64,
    /// Electrical resistivity (Ω m; 0 when not given), for the heat partition.
    pub resistivity: f64,
}

/// The resolved heat-transfer settings (`[enable_heat_transfer]`, `[enable_surface_heating]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatSpec {
    /// Temperature of every particle and mesh without its own (K).
    pub initial_temperature: f64,
    /// surface heating on
    pub heating: bool,
    /// track_heating = yes
    pub track: bool,
}

/// The resolved `[output]` settings, defaults filled in.
#[derive(Debug, Clone)]
pub struct OutputSpec {
    /// Output directory (`directory`, default `out/<case file stem>`; the command line's `--output` overrides it).
    pub directory: PathBuf,
    /// Time between HDF5 frames (s).
    pub every: f64,
    /// Time between status rows and lines (s).
    pub status_every: f64,
    /// Status quantities, in column order.
    pub status: Vec<String>,
    /// Particle ids written to `probes.csv`.
    pub probes: Vec<u64>,
    /// Time between restart checkpoints (s); `None`: at every frame.
    pub checkpoint_every: Option<f64>,
}

/// Everything the simulation needs, checked.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The validated case it was built from, with its text and path.
    pub case: Case,
    /// The materials, in case order (material indices refer to it).
    pub materials: Vec<MaterialProps>,
    /// Pair table over all materials (n × n, symmetric in the mechanical terms; `beta_i` is
    /// the share of the row material). `None` where no interaction was given.
    pub pairs: Vec<Option<PairCoeff>>,
    /// The particle–particle contact model.
    pub particle_model: ModelSpec,
    /// The particle–wall contact model.
    pub wall_model: ModelSpec,
    /// Gravitational acceleration (m/s²).
    pub gravity: V3,
    /// Lower corner of the domain (m).
    pub domain_min: V3,
    /// Upper corner of the domain (m).
    pub domain_max: V3,
    /// The periodic axes of the domain box (`simulation.periodic`).
    pub periodic: [bool; 3],
    /// `simulation.sum_order = "partner"`: the contact sums in an order of the particle ids
    /// (bitwise the same on any number of ranks), else in list order (the default).
    pub sum_by_partner: bool,
    /// The time step (s), as `timestep` chose it.
    pub dt: f64,
    /// Simulated time to reach (s).
    pub end_time: f64,
    /// The time-step analysis: the step, the limits it was chosen from, the thermal limits.
    pub timestep: timestep::TimestepReport,
    /// Verlet skin of the neighbour list (m): `simulation.skin` × the largest radius.
    pub skin: f64,
    /// `clip_normal_force`: the total normal force is clipped at zero.
    pub clip_normal_force: bool,
    /// Characteristic velocity V of `hooke` (m/s).
    pub hooke_velocity: f64,
    /// The restitution tables of `hertz/vel_dependent` (`PairCoeff::cor` indexes them).
    pub cor_tables: &'static [crate::laws::hertz_vel_dependent::CorTable],
    /// Heat-transfer settings; `None` without heat transfer.
    pub heat: Option<HeatSpec>,
    /// Name of the per-particle heating property (`enable_surface_heating.id`).
    pub heating_id: String,
    /// The particles at t = 0: explicit ones, then the inserted ones.
    pub particles: Particles,
    /// The id after the last inserted particle's.
    pub next_id: u64,
    /// The wall meshes, in case order.
    pub meshes: Vec<WallMesh>,
    /// What the mesh doctor found and repaired in each mesh's STL file.
    pub mesh_reports: Vec<DoctorReport>,
    /// The resolved output settings.
    pub output: OutputSpec,
    /// Warnings of the set-up (time step, units, meshes, ...), one sentence each, for `check` and `run` to print.
    pub warnings: Vec<String>,
    /// The pair-table entries whose coefficients change in time (`hertz/time_dependent`,
    /// `history/time_dependent`); empty without these laws.
    pub schedule: CoeffSchedule,
    /// The temperature-dependent friction of the particle and the wall contact model
    /// (`history/tempdep`).
    pub pair_friction: Option<TempFriction>,
    /// The wear of `history/attrition` (`None` without the law).
    pub attrition: Option<Attrition>,
    /// The breakage of `hertz/fragmentation/bruchmueller` (`None` without the law).
    pub fragmentation: Option<Fragmentation>,
    /// The wall contact model's temperature-dependent friction.
    pub wall_friction: Option<TempFriction>,
    /// The compaction of `history/powder` (`None` without the law).
    pub powder: Option<Powder>,
}

impl Scene {
    /// The contact coefficients of materials `a` and `b` (panics when the pair has no interaction; set-up checks every pair that can touch).
    #[inline]
    pub fn pair(&self, a: u16, b: u16) -> &PairCoeff {
        self.pairs[a as usize * self.materials.len() + b as usize]
            .as_ref()
            .expect("pair checked at setup")
    }
}

/// A modifier of the case file as a table.
fn table(m: &schema::Modifier) -> Table {
    match m {
        schema::Modifier::Number(v) => Table::Constant(*v),
        schema::Modifier::Table(rows) => Table::from_rows(rows),
    }
}

/// The wear of the run from its contact models with `history/attrition` (validated: when
/// both wear, their limit and settings agree).
fn attrition(f: &CaseFile) -> Option<Attrition> {
    fn wear(m: &Option<schema::ContactModel>) -> Option<&schema::ContactModel> {
        m.as_ref()
            .filter(|m| m.tangential.unwrap_or_default().wears())
    }
    let (pm, wm) = (wear(&f.particle_contact_model), wear(&f.wall_contact_model));
    let any = pm.or(wm)?;
    let severity = |m: Option<&schema::ContactModel>| {
        m.map(|m| WearSeverity {
            abrasive: m.abrasive_wear_severity.unwrap_or(0.0),
            erosive: m.erosive_wear_severity.unwrap_or(0.0),
        })
    };
    let mode = if on(&any.settings, "changeParticleSize") {
        WearMode::Size
    } else if on(&any.settings, "changeParticleMass") {
        WearMode::Mass
    } else {
        WearMode::Record
    };
    Some(Attrition {
        pair: severity(pm),
        wall: severity(wm),
        limit: any.attrition_limit.unwrap_or(0.0),
        mode,
    })
}

/// The compaction of the run when a contact model is `history/powder`: each material's
/// parameters (validated: present for every particle material), by material index.
fn powder(f: &CaseFile) -> Option<Powder> {
    let compacts = |m: &Option<schema::ContactModel>| {
        m.as_ref()
            .is_some_and(|m| m.tangential.unwrap_or_default().compacts())
    };
    let (pair, wall) = (
        compacts(&f.particle_contact_model),
        compacts(&f.wall_contact_model),
    );
    if !pair && !wall {
        return None;
    }
    let materials = f
        .material
        .iter()
        .map(|m| {
            Some(Compaction {
                alpha_min: m.alpha_min?,
                compressibility: m.compressibility?,
                dilatability: m.dilatability.unwrap_or(0.0),
                relaxation_time: m.alpha_relaxation_time?,
                youngs_modulus: m.youngs_modulus,
            })
        })
        .collect();
    Some(Powder {
        materials,
        pair,
        wall,
    })
}

/// The breakage of the run from its contact models with
/// `hertz/fragmentation/bruchmueller` and its materials' breakage parameters (validated).
fn fragmentation(f: &CaseFile) -> Option<Fragmentation> {
    fn breaks(m: &Option<schema::ContactModel>) -> Option<&schema::ContactModel> {
        m.as_ref().filter(|m| m.normal.unwrap_or_default().breaks())
    }
    let (pm, wm) = (
        breaks(&f.particle_contact_model),
        breaks(&f.wall_contact_model),
    );
    let any = pm.or(wm)?;
    let materials = f
        .material
        .iter()
        .map(|m| {
            let f_mat = m.breakage_probability_param.unwrap_or(0.0);
            (f_mat > 0.0).then(|| BreakageParams {
                e0_times_d: m.breakage_e0_times_d.unwrap_or(0.0),
                f_mat,
                size_param: m.breakage_size_param.unwrap_or(0.0),
                dissipation: m.energy_dissipation_coeff.unwrap_or(0.0),
            })
        })
        .collect();
    Some(Fragmentation {
        materials,
        pair: pm.is_some(),
        wall: wm.is_some(),
        resolved: !on(&any.settings, crate::laws::registry::FRAGMENTATION_SETTING),
    })
}

/// The temperature-dependent friction of a contact model with `history/tempdep`.
fn friction(m: &Option<schema::ContactModel>) -> Option<TempFriction> {
    let m = m.as_ref()?;
    if !m.tangential.unwrap_or_default().temperature_dependent() {
        return None;
    }
    m.lut_friction.as_ref().map(|rows| TempFriction {
        lut: Table::from_rows(rows),
    })
}

/// The materials and pairs with the moduli scaled by the modifiers' largest (`pick` =
/// `Table::max`) or smallest value the schedule reaches, for the time-step analysis (the
/// Rayleigh and Hertz times are shortest at the stiffest modulus, the thermal limits at the
/// softest).
fn extreme_moduli(
    f: &CaseFile,
    materials: &[MaterialProps],
    pairs: &[Option<PairCoeff>],
    schedule: &CoeffSchedule,
    pick: fn(&Table) -> f64,
) -> (Vec<MaterialProps>, Vec<Option<PairCoeff>>) {
    let mut mats = materials.to_vec();
    let mut pairs = pairs.to_vec();
    if schedule.pairs.iter().all(|p| p.moduli.is_none()) {
        return (mats, pairs);
    }
    for (m, fm) in mats.iter_mut().zip(&f.material) {
        if let Some(y) = &fm.y_modifier {
            m.youngs *= pick(&table(y));
        }
    }
    for p in &schedule.pairs {
        if let Some([a, b]) = &p.moduli {
            let scaled = |s: &ScheduledModulus| s.youngs * s.modifier.as_ref().map_or(1.0, pick);
            let (ya, yb) = (scaled(a), scaled(b));
            let c = pairs[p.index].as_mut().expect("scheduled pairs exist");
            c.y_star = crate::laws::pair::effective_youngs(ya, a.poisson, yb, b.poisson);
            c.g_star = crate::laws::pair::effective_shear(ya, a.poisson, yb, b.poisson);
        }
    }
    (mats, pairs)
}

fn on(settings: &std::collections::BTreeMap<String, String>, key: &str) -> bool {
    settings.get(key).map(|v| v == "on").unwrap_or(false)
}

fn model(m: &Option<schema::ContactModel>) -> ModelSpec {
    let Some(m) = m else {
        return ModelSpec {
            normal: NormalKind::default(),
            tangential: TangentialKind::default(),
            cap: TangentialCap::default(),
            spring: TangentialSpring::default(),
            rolling: RollingModel::default(),
            heat_normal: false,
            heat_tangential: false,
            heat_rolling: false,
        };
    };
    let normal = m.normal.unwrap_or_default();
    let tangential = m.tangential.unwrap_or_default();
    ModelSpec {
        normal,
        tangential,
        cap: m.tangential_cap.unwrap_or_default(),
        spring: m.tangential_spring.unwrap_or_default(),
        rolling: m.rolling_friction.unwrap_or_default(),
        heat_normal: on(&m.settings, normal.heating_key()),
        heat_tangential: tangential.heating_key().is_some_and(|k| on(&m.settings, k)),
        heat_rolling: on(&m.settings, RollingModel::HEATING_KEY),
    }
}

/// Resolve a validated case into a scene: load meshes, insert particles, choose dt. The
/// steps run in the order of their refusals: everything that can refuse the case is
/// checked before the first sphere is inserted.
pub fn build_scene(case: Case) -> Result<Scene> {
    let f: &CaseFile = &case.file;
    let materials = materials(f);
    let r = Resolve {
        f,
        file: &case.path,
        materials: &materials,
    };
    let (mut c, planned) = r.contacts(&case.dir)?;
    let periodic = r.refuse_planned(&c, planned)?;
    let next_id = r.populate(&mut c)?;
    let ts = r.time_step(&c)?;
    let s = &f.simulation;
    let r_max = c.particles.radius.iter().cloned().fold(0.0, f64::max);
    let skin = s.skin.unwrap_or(0.5) * if r_max > 0.0 { r_max } else { 1e-3 };
    let output = output_spec(f, &case.path);
    let mut warnings = ts.warnings.clone();
    warnings.extend(crate::case::validate::temperature_warnings(f));
    warnings.extend(interval_warnings(&output, &ts));
    Ok(Scene {
        heating_id: f
            .enable_surface_heating
            .as_ref()
            .and_then(|s| s.id.clone())
            .unwrap_or_else(|| "surfaceHeating".into()),
        materials,
        pairs: c.pairs,
        particle_model: c.particle_model,
        wall_model: c.wall_model,
        gravity: c.gravity,
        domain_min: c.domain_min,
        domain_max: c.domain_max,
        periodic,
        sum_by_partner: s.sum_order.as_deref() == Some("partner"),
        dt: ts.dt,
        end_time: s.end_time,
        timestep: ts,
        skin,
        clip_normal_force: s.clip_normal_force.unwrap_or(false),
        hooke_velocity: c.laws.hooke_velocity,
        cor_tables: crate::laws::hertz_vel_dependent::intern(c.cor_tables),
        heat: c.heat,
        particles: c.particles,
        next_id,
        meshes: c.meshes,
        mesh_reports: c.mesh_reports,
        output,
        warnings,
        schedule: c.schedule,
        pair_friction: friction(&f.particle_contact_model),
        attrition: c.wear,
        fragmentation: c.breakage,
        wall_friction: friction(&f.wall_contact_model),
        powder: c.compaction,
        case,
    })
}

/// What a case resolves to before its insertions run: the contact setup, the meshes, the
/// explicit particles and the laws' parameters.
struct Checked {
    /// The pair table, in interaction order.
    pairs: Vec<Option<PairCoeff>>,
    /// The restitution tables of `hertz/vel_dependent`.
    cor_tables: CorTables,
    /// The particle–particle contact model.
    particle_model: ModelSpec,
    /// The particle–wall contact model.
    wall_model: ModelSpec,
    /// Heat transfer, `None` without.
    heat: Option<HeatSpec>,
    /// Gravitational acceleration (m/s²).
    gravity: V3,
    /// Lower corner of the domain (m).
    domain_min: V3,
    /// Upper corner of the domain (m).
    domain_max: V3,
    /// The initial temperature of particles and walls that name none (K).
    t0: f64,
    /// The wall meshes.
    meshes: Vec<WallMesh>,
    /// The mesh doctor's report of each mesh.
    mesh_reports: Vec<DoctorReport>,
    /// The explicit particles; the inserted ones follow them once inserted.
    particles: Particles,
    /// The particles' initial temperatures (K), in particle order.
    temps: Vec<f64>,
    /// The materials of the explicit and the inserted particles.
    pmats: Vec<u16>,
    /// The normal laws of the two contact models.
    laws: timestep::NormalLaws,
    /// The time-dependent coefficients.
    schedule: CoeffSchedule,
    /// The moduli the time-step analysis takes.
    extremes: Extremes,
    /// `history/attrition`.
    wear: Option<Attrition>,
    /// `hertz/fragmentation/bruchmueller`.
    breakage: Option<Fragmentation>,
    /// `history/powder`.
    compaction: Option<Powder>,
}

/// The materials and pair tables of the time-step analysis: the time step for the stiffest
/// moduli the run reaches, the impact overlap and the thermal limits for the softest (the
/// largest overlaps and conductances).
struct Extremes {
    /// The materials at the stiffest moduli.
    materials: Vec<MaterialProps>,
    /// The pair table at the stiffest moduli.
    pairs: Vec<Option<PairCoeff>>,
    /// The pair table at the softest moduli.
    soft_pairs: Vec<Option<PairCoeff>>,
}

impl Checked {
    /// The time-step analysis of the particle sizes `sizes` at the extreme moduli.
    fn analyse(&self, r: &Resolve, sizes: &ParticleSizes) -> Result<timestep::TimestepReport> {
        let setting = timestep::Setting {
            materials: &self.extremes.materials,
            pairs: &self.extremes.pairs,
            soft_pairs: &self.extremes.soft_pairs,
            domain_min: self.domain_min,
            domain_max: self.domain_max,
            gravity: self.gravity,
            laws: self.laws,
        };
        timestep::analyse(r.f, r.file, &setting, sizes, &self.meshes)
    }
}

/// The case's materials, in case order.
fn materials(f: &CaseFile) -> Vec<MaterialProps> {
    f.material
        .iter()
        .map(|m| MaterialProps {
            name: m.name.clone(),
            youngs: m.youngs_modulus,
            youngs_original: m.youngs_modulus_original.unwrap_or(m.youngs_modulus),
            poisson: m.poissons_ratio,
            density: m.density,
            conductivity: m.thermal_conductivity.unwrap_or(0.0),
            capacity: m.thermal_capacity.unwrap_or(0.0),
            resistivity: m.electrical_resistivity.unwrap_or(0.0),
        })
        .collect()
}

/// The restitution tables of `hertz/vel_dependent` (`cor_lookup`), in interaction order.
type CorTables = Vec<crate::laws::hertz_vel_dependent::CorTable>;

/// The contacts the run can have, for the time-dependent schedule: the particle materials,
/// the meshes (with their materials), and the two contact models.
struct Contacts<'a> {
    /// The materials of the explicit and the inserted particles.
    pmats: &'a [u16],
    /// The wall meshes.
    meshes: &'a [WallMesh],
    /// The particle–particle contact model.
    particle: ModelSpec,
    /// The particle–wall contact model.
    wall: ModelSpec,
}

/// The optional per-particle states of the run, from its laws and its heat transfer.
struct Optional<'a> {
    /// Heat transfer, `None` without.
    heat: Option<HeatSpec>,
    /// The particles' initial temperatures (K), in particle order.
    temperatures: Vec<f64>,
    /// `history/powder`.
    compaction: Option<&'a Powder>,
    /// `history/attrition`.
    wear: Option<&'a Attrition>,
    /// `hertz/fragmentation/bruchmueller`.
    breakage: Option<&'a Fragmentation>,
}

/// The particles' optional states at t = 0: temperatures and heat capacities, the tracked
/// heating columns, the compaction, the worn mass and the breakage state.
fn per_particle_states(particles: &mut Particles, materials: &[MaterialProps], o: Optional) {
    if let Some(h) = &o.heat {
        particles.thermal = Some(ParticleThermal {
            capacity: (0..particles.len())
                .map(|k| particles.mass[k] * materials[particles.material[k] as usize].capacity)
                .collect(),
            temperature: o.temperatures,
            dq: vec![0.0; particles.len()],
            conductance: vec![0.0; particles.len()],
        });
        if h.track {
            particles.heating = Some(vec![[0.0; 6]; particles.len()]);
        }
    }
    if let Some(pw) = o.compaction {
        // every particle starts uncompacted
        particles.compaction = Some(particles.material.iter().map(|&m| pw.initial(m)).collect());
    }
    if o.wear.is_some() {
        particles.attrition = Some(vec![0.0; particles.len()]);
    }
    if o.breakage.is_some() {
        particles.breakage = Some(vec![Default::default(); particles.len()]);
    }
}

/// The `[output]` settings with their defaults (the directory `out/<case file stem>`, a
/// hundred frames and status rows to the end time).
fn output_spec(f: &CaseFile, path: &Path) -> OutputSpec {
    let (out, end_time) = (f.output.as_ref(), f.simulation.end_time);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "case".into());
    OutputSpec {
        directory: PathBuf::from(
            out.and_then(|o| o.directory.clone())
                .unwrap_or_else(|| format!("out/{stem}")),
        ),
        every: out.and_then(|o| o.every).unwrap_or(end_time / 100.0),
        status_every: out.and_then(|o| o.status_every).unwrap_or(end_time / 100.0),
        status: out.and_then(|o| o.status.clone()).unwrap_or_else(|| {
            vec![
                "time".into(),
                "step".into(),
                "particles".into(),
                "kinetic_energy".into(),
            ]
        }),
        probes: out.map(|o| o.probes.clone()).unwrap_or_default(),
        checkpoint_every: out.and_then(|o| o.checkpoint_every),
    }
}

/// An output interval below the time step is met every step: a warning for each, with
/// what it writes.
fn interval_warnings(output: &OutputSpec, ts: &timestep::TimestepReport) -> Vec<String> {
    let steps = ts.steps;
    [
        ("output.every", Some(output.every), "result frame"),
        (
            "output.status_every",
            Some(output.status_every),
            "status row",
        ),
        (
            "output.checkpoint_every",
            output.checkpoint_every,
            "checkpoint",
        ),
    ]
    .into_iter()
    .filter_map(|(key, every, what)| {
        every.filter(|&e| e < ts.dt).map(|e| {
            format!(
                "{key}: {e:e} s is shorter than the time step {:.4e} s: a {what} is written every step ({steps:.0} of them to end_time)",
                ts.dt
            )
        })
    })
    .collect()
}

/// What the set-up's steps read: the case, its file (named in every error) and its
/// materials (the material indices refer to them).
struct Resolve<'a> {
    /// The validated case.
    f: &'a CaseFile,
    /// The case file.
    file: &'a Path,
    /// The resolved materials, in case order.
    materials: &'a [MaterialProps],
}

impl Resolve<'_> {
    /// A refusal of the value at `key`.
    fn invalid(&self, key: String, rule: String) -> Error {
        Error::Case(CaseError::invalid(self.file, key, rule))
    }

    /// The index of the material `name`, given at `key`.
    fn material(&self, name: &str, key: String) -> Result<u16> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|p| p as u16)
            .ok_or_else(|| self.invalid(key, format!("no [[material]] named \"{name}\"")))
    }

    /// The pair table over all materials (`None` where no interaction is given; both
    /// orders of an interaction, the share `beta_i` that of the row material) and the
    /// restitution tables it indexes.
    fn pair_table(&self) -> Result<(Vec<Option<PairCoeff>>, CorTables)> {
        let nm = self.materials.len();
        let mut pairs: Vec<Option<PairCoeff>> = vec![None; nm * nm];
        let mut cor_tables = Vec::new();
        for (k, it) in self.f.interaction.iter().enumerate() {
            let cor = match &it.cor_lookup {
                Some(t) => {
                    cor_tables.push(t.clone().into_boxed_slice());
                    cor_tables.len() as u32 - 1
                }
                None => crate::laws::hertz_vel_dependent::NO_TABLE,
            };
            let a = self.material(&it.materials[0], format!("interaction[{k}].materials"))?;
            let b = self.material(&it.materials[1], format!("interaction[{k}].materials"))?;
            for (i, j) in [(a, b), (b, a)] {
                let (mi, mj) = (&self.materials[i as usize], &self.materials[j as usize]);
                let mixed = PairCoeff::mix(
                    mi.youngs,
                    mi.poisson,
                    mj.youngs,
                    mj.poisson,
                    it.coefficient_restitution,
                    it.coefficient_friction,
                    beta(
                        mi.resistivity,
                        mi.conductivity,
                        mj.resistivity,
                        mj.conductivity,
                    ),
                    lambda_factor(mi.conductivity, mj.conductivity) * area_correction(mi, mj),
                );
                pairs[i as usize * nm + j as usize] = Some(PairCoeff {
                    mu_r: it.coefficient_rolling_friction.unwrap_or(0.0),
                    cor,
                    ..mixed
                });
            }
        }
        Ok((pairs, cor_tables))
    }

    /// The heat-transfer settings; surface heating needs heat transfer.
    fn heat_spec(&self) -> Result<Option<HeatSpec>> {
        let f = self.f;
        let heating = f.enable_surface_heating.is_some();
        if heating && f.enable_heat_transfer.is_none() {
            return Err(self.invalid(
                "enable_surface_heating".into(),
                "surface heating needs heat transfer: add an [enable_heat_transfer] section".into(),
            ));
        }
        Ok(f.enable_heat_transfer.as_ref().map(|h| HeatSpec {
            initial_temperature: h.initial_temperature.unwrap_or(293.15),
            heating,
            track: f
                .enable_surface_heating
                .as_ref()
                .and_then(|s| s.track_heating.as_deref())
                .map(|t| t == "yes")
                .unwrap_or(false),
        }))
    }

    /// The wall meshes, in case order, each loaded through the doctor (files relative to
    /// `dir`, the case's directory) with its motion and, with heat transfer, its thermal
    /// field at the temperature `t0` unless it gives its own; and the doctor's reports.
    fn meshes(
        &self,
        dir: &Path,
        heat_on: bool,
        t0: f64,
    ) -> Result<(Vec<WallMesh>, Vec<DoctorReport>)> {
        let coplanar = self.f.simulation.coplanar_tolerance.unwrap_or(0.25);
        let mut meshes = Vec::new();
        let mut mesh_reports = Vec::new();
        for (k, m) in self.f.mesh.iter().enumerate() {
            let material = self.material(&m.material, format!("mesh[{k}].material"))?;
            let path = dir.join(&m.file);
            let opts = LoadOptions {
                scale: m.scale.unwrap_or(1.0),
                rotate: m.rotate.as_ref().map(|r| (r.axis, r.angle)),
                translate: m.translate.unwrap_or([0.0; 3]),
                weld_tolerance: m.weld_tolerance,
            };
            // a missing or corrupt file is named with the case file and the key that points to it
            let (raw, report) = load_stl(&path, &opts).map_err(|cause| {
                Error::Case(CaseError::Mesh {
                    file: self.file.into(),
                    key: format!("mesh[{k}].file"),
                    cause: Box::new(cause),
                })
            })?;
            let motion = self.motion(m, k)?;
            let mut wall =
                WallMesh::new(m.id.clone(), material, &raw, coplanar, motion).map_err(|cause| {
                    Error::WallBuild {
                        file: path.clone(),
                        cause,
                    }
                })?;
            wall.remove_at = m.remove_at;
            if heat_on {
                let temp = m.temperature.unwrap_or(t0);
                let tracked = match &m.heat_transfer {
                    None => None,
                    Some(h) => Some(tracked_wall(
                        &wall,
                        &self.materials[material as usize],
                        h,
                        temp,
                        self.file,
                        k,
                    )?),
                };
                wall.thermal = Some(wall_thermal(wall.triangle_count(), temp, tracked));
            }
            meshes.push(wall);
            mesh_reports.push(report);
        }
        Ok((meshes, mesh_reports))
    }

    /// The motion of mesh `k` (`m`): its rotation and translation, if any.
    fn motion(&self, m: &schema::Mesh, k: usize) -> Result<Motion> {
        let mut motion = Motion::default();
        let Some(mo) = &m.motion else {
            return Ok(motion);
        };
        if let Some(r) = &mo.rotation {
            let axis = V3::from(r.axis);
            if !axis.norm().is_finite() || axis.norm() <= 0.0 {
                return Err(self.invalid(
                    format!("mesh[{k}].motion.rotation.axis"),
                    "must be a non-zero vector".into(),
                ));
            }
            motion.rotation = Some(Rotation {
                axis: Unit::new_normalize(axis),
                origin: V3::from(r.origin),
                omega: r.angular_velocity,
                start: r.start_time.unwrap_or(0.0),
            });
        }
        if let Some(t) = &mo.translation {
            motion.translation = Some(Translation {
                velocity: V3::from(t.velocity),
                start: t.start_time.unwrap_or(0.0),
            });
        }
        Ok(motion)
    }

    /// The explicit particles (`[[particle]]`), in file order, and their temperatures
    /// (`t0` unless they give their own).
    fn explicit_particles(&self, t0: f64) -> Result<(Particles, Vec<f64>)> {
        let mut particles = Particles::default();
        let explicit_ids = crate::case::validate::explicit_particle_ids(self.f);
        let mut temps = Vec::new();
        for (k, p) in self.f.particle.iter().enumerate() {
            let material = self.material(&p.material, format!("particle[{k}].material"))?;
            NewParticle {
                id: explicit_ids[k],
                x: V3::from(p.position),
                v: V3::from(p.velocity.unwrap_or([0.0; 3])),
                omega: V3::from(p.omega.unwrap_or([0.0; 3])),
                radius: p.radius,
                material,
            }
            .push(&mut particles, self.materials);
            temps.push(p.temperature.unwrap_or(t0));
        }
        Ok((particles, temps))
    }

    /// The sizes of the explicit `particles` with what the insertions will add, by
    /// material, so that every check that can refuse the case runs before the insertion's
    /// work (minutes for millions of spheres).
    fn planned_sizes(&self, particles: &Particles, thermal: bool) -> Result<ParticleSizes> {
        let mut planned = ParticleSizes::of(particles, self.materials.len());
        planned.thermal = thermal;
        for (k, ins) in self.f.insertion.iter().enumerate() {
            let material = self.material(&ins.material, format!("insertion[{k}].material"))?;
            let (lo, hi) = insertion::radius_bounds(&ins.radius);
            let v = V3::from(ins.velocity.unwrap_or([0.0; 3])).norm();
            planned.add(material as usize, lo, hi, ins.count, v);
        }
        Ok(planned)
    }

    /// Every pair that can touch (two particle materials, a particle material and a mesh's)
    /// needs an interaction.
    fn check_interactions(
        &self,
        pairs: &[Option<PairCoeff>],
        pmats: &[u16],
        meshes: &[WallMesh],
    ) -> Result<()> {
        let (nm, mats) = (self.materials.len(), self.materials);
        for &a in pmats {
            for &b in pmats.iter().chain(meshes.iter().map(|m| &m.material)) {
                if pairs[a as usize * nm + b as usize].is_none() {
                    return Err(self.invalid(
                        "interaction".into(),
                        format!("no [[interaction]] for the pair \"{}\" – \"{}\": add one with coefficientRestitution and coefficientFriction", mats[a as usize].name, mats[b as usize].name),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The pair-table entries whose coefficients change in time. An entry between two particle
    /// materials follows the particle contact model, one between a particle material and a
    /// mesh material the wall contact model; an entry used by both must have the same
    /// time-dependent laws in both models.
    fn schedule(&self, pairs: &[Option<PairCoeff>], c: &Contacts) -> Result<CoeffSchedule> {
        let (f, file, materials) = (self.f, self.file, self.materials);
        let (pmats, meshes, pm, wm) = (c.pmats, c.meshes, c.particle, c.wall);
        let nm = materials.len();
        let modifier = |a: usize| f.material[a].y_modifier.as_ref().map(table);
        let friction_modifier = |a: usize, b: usize| {
            f.interaction
                .iter()
                .find(|it| {
                    let (x, y) = (&it.materials[0], &it.materials[1]);
                    let (na, nb) = (&materials[a].name, &materials[b].name);
                    (x == na && y == nb) || (x == nb && y == na)
                })
                .and_then(|it| it.coefficient_friction_modifier.as_ref().map(table))
        };
        let mut out = CoeffSchedule::default();
        for a in 0..nm {
            for b in 0..nm {
                let Some(base) = pairs[a * nm + b] else {
                    continue;
                };
                let (am, bm) = (a as u16, b as u16);
                let by_pairs = pmats.contains(&am) && pmats.contains(&bm);
                let by_walls = pmats.contains(&am) && meshes.iter().any(|m| m.material == bm);
                let laws =
                    |m: ModelSpec| (m.normal.time_dependent(), m.tangential.time_dependent());
                let (y, mu) = match (by_pairs, by_walls) {
                    (true, true) if laws(pm) != laws(wm) => {
                        return Err(Error::Case(CaseError::invalid(
                            file,
                            "wall_contact_model",
                            format!(
                                "material \"{}\" is both a particle and a mesh material, so its contacts with \"{}\" follow both contact models: give both the same time-dependent laws (hertz/time_dependent, history/time_dependent) or neither, or give the mesh its own material",
                                materials[b].name, materials[a].name
                            ),
                        )))
                    }
                    (true, _) => laws(pm),
                    (false, true) => laws(wm),
                    (false, false) => (false, false),
                };
                let moduli = if y {
                    let m = |k: usize| ScheduledModulus {
                        youngs: materials[k].youngs,
                        poisson: materials[k].poisson,
                        modifier: modifier(k),
                    };
                    Some([m(a), m(b)])
                        .filter(|m| m[0].modifier.is_some() || m[1].modifier.is_some())
                } else {
                    None
                };
                let friction = if mu { friction_modifier(a, b) } else { None };
                if moduli.is_some() || friction.is_some() {
                    out.pairs.push(ScheduledPair {
                        index: a * nm + b,
                        base,
                        moduli,
                        friction,
                    });
                }
            }
        }
        Ok(out)
    }

    /// With heat transfer, every particle material needs a heat capacity.
    fn check_capacities(&self, pmats: &[u16]) -> Result<()> {
        for &a in pmats {
            let m = &self.materials[a as usize];
            if m.capacity.is_nan() || m.capacity <= 0.0 {
                return Err(self.invalid(
                    format!("material \"{}\".thermalCapacity", m.name),
                    "heat transfer needs thermalCapacity > 0 for every particle material".into(),
                ));
            }
        }
        Ok(())
    }

    /// The contact setup and the explicit particles, refused in this order: the pair
    /// table, the heat transfer, the meshes, the explicit particles and their overlaps with
    /// the meshes, the planned sizes, the interactions the run has and the time-dependent
    /// schedule. Returns them with the planned particle sizes (explicit and inserted).
    fn contacts(&self, dir: &Path) -> Result<(Checked, ParticleSizes)> {
        let f = self.f;
        let (pairs, cor_tables) = self.pair_table()?;
        let particle_model = model(&f.particle_contact_model);
        let wall_model = model(&f.wall_contact_model);
        let heat = self.heat_spec()?;
        let s = &f.simulation;
        let t0 = heat.map(|h| h.initial_temperature).unwrap_or(293.15);
        let (meshes, mesh_reports) = self.meshes(dir, heat.is_some(), t0)?;
        let (particles, temps) = self.explicit_particles(t0)?;
        explicit_mesh_overlaps(self.file, &particles, &meshes)?;
        let planned = self.planned_sizes(&particles, heat.is_some())?;
        let pmats: Vec<u16> = (0..self.materials.len() as u16)
            .filter(|&m| planned.count[m as usize] > 0)
            .collect();
        self.check_interactions(&pairs, &pmats, &meshes)?;
        let contacts = Contacts {
            pmats: &pmats,
            meshes: &meshes,
            particle: particle_model,
            wall: wall_model,
        };
        let schedule = self.schedule(&pairs, &contacts)?;
        let (stiff_materials, stiff_pairs) =
            extreme_moduli(f, self.materials, &pairs, &schedule, Table::max);
        let (_, soft_pairs) = extreme_moduli(f, self.materials, &pairs, &schedule, Table::min);
        let checked = Checked {
            extremes: Extremes {
                materials: stiff_materials,
                pairs: stiff_pairs,
                soft_pairs,
            },
            pairs,
            cor_tables,
            particle_model,
            wall_model,
            heat,
            gravity: V3::from(s.gravity.unwrap_or([0.0, 0.0, -9.81])),
            domain_min: V3::from(s.domain.min),
            domain_max: V3::from(s.domain.max),
            t0,
            meshes,
            mesh_reports,
            particles,
            temps,
            pmats,
            laws: timestep::NormalLaws {
                particle: particle_model.normal,
                wall: wall_model.normal,
                hooke_velocity: s.characteristic_velocity.unwrap_or(1.0),
            },
            schedule,
            wear: attrition(f),
            breakage: fragmentation(f),
            compaction: powder(f),
        };
        Ok((checked, planned))
    }

    /// The refusals of the planned sizes, shrunk as wear and breakage can shrink them: the
    /// time-step analysis refuses what the inserted particles would, then the periodic axes
    /// and, with heat transfer, the heat capacities. Returns the periodic axes.
    fn refuse_planned(&self, c: &Checked, mut planned: ParticleSizes) -> Result<[bool; 3]> {
        shrink_for_wear(&mut planned, c.wear.as_ref());
        shrink_for_fragments(&mut planned, c.breakage.as_ref());
        c.analyse(self, &planned)?;
        let periodic = periodic_axes(
            self.f,
            self.file,
            &planned,
            &c.meshes,
            c.domain_min,
            c.domain_max,
        )?;
        if c.heat.is_some() {
            self.check_capacities(&c.pmats)?;
        }
        Ok(periodic)
    }

    /// The insertions' particles after the explicit ones and every particle's optional
    /// states at t = 0. Returns the id after the last inserted particle's.
    fn populate(&self, c: &mut Checked) -> Result<u64> {
        let next_id =
            self.insert_all(&c.meshes, c.gravity, c.t0, &mut c.particles, &mut c.temps)?;
        per_particle_states(
            &mut c.particles,
            self.materials,
            Optional {
                heat: c.heat,
                temperatures: std::mem::take(&mut c.temps),
                compaction: c.compaction.as_ref(),
                wear: c.wear.as_ref(),
                breakage: c.breakage.as_ref(),
            },
        );
        Ok(next_id)
    }

    /// The time step of the radii actually drawn (shrunk as wear and breakage can shrink
    /// them), its thermal limits with the note on a softened conduction.
    fn time_step(&self, c: &Checked) -> Result<timestep::TimestepReport> {
        let mut sizes = ParticleSizes::of(&c.particles, self.materials.len());
        shrink_for_wear(&mut sizes, c.wear.as_ref());
        shrink_for_fragments(&mut sizes, c.breakage.as_ref());
        let mut ts = c.analyse(self, &sizes)?;
        if let Some(t) = ts.thermal.as_mut() {
            let mut used = c.pmats.clone();
            used.extend(c.meshes.iter().map(|m| m.material));
            used.sort_unstable();
            used.dedup();
            t.note = softened_conduction_note(self.f, self.materials, &used);
        }
        Ok(ts)
    }

    /// The insertions' particles after the explicit ones in `particles` (their
    /// temperatures onto `temps`): every insertion's own refusals first (a count that
    /// cannot fit, a region thinner than a sphere), then the placing, the lattice fill
    /// going up against `gravity`. Returns the id after the last inserted particle's.
    fn insert_all(
        &self,
        meshes: &[WallMesh],
        gravity: V3,
        t0: f64,
        particles: &mut Particles,
        temps: &mut Vec<f64>,
    ) -> Result<u64> {
        let f = self.f;
        for (k, ins) in f.insertion.iter().enumerate() {
            insertion::precheck(ins, k, self.file)?;
        }
        particles.reserve(f.insertion.iter().map(|ins| ins.count).sum());
        temps.reserve(f.insertion.iter().map(|ins| ins.count).sum());
        let up = if gravity.norm() > 0.0 {
            -gravity
        } else {
            V3::z()
        };
        let mut next_id = *crate::case::validate::inserted_particle_ids(f).start();
        for (k, ins) in f.insertion.iter().enumerate() {
            let material = self.material(&ins.material, format!("insertion[{k}].material"))?;
            let placed = insertion::insert(ins, k, self.file, particles, meshes, up)?;
            for (x, r) in placed {
                NewParticle {
                    id: next_id,
                    x,
                    v: V3::from(ins.velocity.unwrap_or([0.0; 3])),
                    omega: V3::zeros(),
                    radius: r,
                    material,
                }
                .push(particles, self.materials);
                temps.push(ins.temperature.unwrap_or(t0));
                next_id += 1;
            }
        }
        Ok(next_id)
    }
}

/// The periodic axes of `simulation.periodic`, refused when the ghost layer cannot work:
/// along a periodic axis the box must be at least twice the reach of a particle's pairs
/// (largest diameter + skin), so that a particle meets at most one image of another and
/// never its own, and no mesh may reach past the box (a mesh that ends at the faces, like a
/// chute floor spanning the period, is the normal case). The meshes are checked at their
/// pose at the start.
fn periodic_axes(
    f: &CaseFile,
    file: &Path,
    planned: &ParticleSizes,
    meshes: &[WallMesh],
    lo: V3,
    hi: V3,
) -> Result<[bool; 3]> {
    let s = &f.simulation;
    let mut axes = [false; 3];
    for a in s.periodic.iter().flatten() {
        axes[["x", "y", "z"]
            .iter()
            .position(|n| n == a)
            .expect("validated axis")] = true;
    }
    let key = "simulation.periodic";
    let fail = |rule: String| Err(Error::Case(CaseError::invalid(file, key, rule)));
    let r_max = (0..planned.count.len())
        .filter(|&m| planned.count[m] > 0)
        .map(|m| planned.rmax[m])
        .fold(0.0, f64::max);
    let skin = s.skin.unwrap_or(0.5) * if r_max > 0.0 { r_max } else { 1e-3 };
    let reach = 2.0 * r_max + skin;
    for (a, name) in ["x", "y", "z"].iter().enumerate() {
        if !axes[a] {
            continue;
        }
        let l = hi[a] - lo[a];
        if l < 2.0 * reach {
            return fail(format!(
                "the domain along periodic axis {name} is {l:.4e} m, shorter than twice the reach of a contact pair (2 × (largest diameter {:.4e} m + skin {skin:.4e} m) = {:.4e} m): a particle could touch two images of another; make the domain longer along {name} or leave {name} out",
                2.0 * r_max,
                2.0 * reach
            ));
        }
        // STL coordinates are single precision: a mesh ending at a face is within
        // their rounding of it
        let tol = 1e-6 * l.max(lo[a].abs()).max(hi[a].abs());
        for m in meshes {
            let (m_lo, m_hi) = m
                .ref_vertices
                .iter()
                .fold((f64::MAX, f64::MIN), |(a0, a1), v| {
                    let w = m.pose.apply(v)[a];
                    (a0.min(w), a1.max(w))
                });
            if m_lo < lo[a] - tol || m_hi > hi[a] + tol {
                return fail(format!(
                    "mesh \"{}\" reaches from {name} = {m_lo:.6} to {m_hi:.6} m, past the periodic faces of the domain at {name} = {:.6} and {:.6} m: along a periodic axis a mesh must lie inside the domain (it may end at the faces); cut the mesh to the domain or leave {name} out",
                    m.id, lo[a], hi[a]
                ));
            }
        }
    }
    Ok(axes)
}

/// Below this Young's modulus (Pa) a material counts as softened for the conduction
/// note: real solids that take part in heat transfer are stiffer (polymers 1–4 GPa, glass
/// and metals 50–400 GPa); DEM models soften them 100–1000× to 1e6–1e8 Pa. A material
/// that is really this soft (rubber, foam) says so with youngsModulusOriginal equal to
/// youngsModulus.
pub const SOFT_MODULUS: f64 = 1e8;

/// Conductance factor of a pair for softened moduli (LIGGGHTS's `area_correction`): the
/// contact conductance grows with the contact radius, and the Hertz radius at a given
/// normal force is `a ∝ (F R / Y*)^(1/3)`; with each material's youngsModulusOriginal
/// (or its youngsModulus when it gives none) the radius for heat is that of the real
/// moduli, `a_real = a (Y* / Y*_orig)^(1/3)`. Exactly 1 when neither material gives one.
pub fn area_correction(mi: &MaterialProps, mj: &MaterialProps) -> f64 {
    if mi.youngs_original == mi.youngs && mj.youngs_original == mj.youngs {
        return 1.0;
    }
    let y = crate::laws::pair::effective_youngs(mi.youngs, mi.poisson, mj.youngs, mj.poisson);
    let y_orig = crate::laws::pair::effective_youngs(
        mi.youngs_original,
        mi.poisson,
        mj.youngs_original,
        mj.poisson,
    );
    (y / y_orig).cbrt()
}

/// The once-per-run note on conduction with softened moduli: the conducting materials in
/// use (particles and meshes) below [`SOFT_MODULUS`] without youngsModulusOriginal.
fn softened_conduction_note(
    f: &CaseFile,
    materials: &[MaterialProps],
    used: &[u16],
) -> Option<String> {
    let soft: Vec<String> = used
        .iter()
        .filter(|&&m| f.material[m as usize].youngs_modulus_original.is_none())
        .map(|&m| &materials[m as usize])
        .filter(|m| m.youngs < SOFT_MODULUS && m.conductivity > 0.0)
        .map(|m| format!("\"{}\" ({:e} Pa)", m.name, m.youngs))
        .collect();
    (!soft.is_empty()).then(|| {
        format!(
            "conduction uses the softened youngsModulus of {}: the contact radius grows as Y^(-1/3), so a modulus softened 1000x conducts 10x too much; give the real modulus as youngsModulusOriginal (or youngsModulusOriginal = youngsModulus if the material really is that soft)",
            soft.join(", ")
        )
    })
}

/// An explicit particle must not overlap a mesh by more than
/// [`MAX_INITIAL_OVERLAP`](crate::case::validate::MAX_INITIAL_OVERLAP) of its radius (a
/// centre on a triangle is a full radius): the first step would be a violent impact.
/// `particles` holds the explicit particles in file order.
fn explicit_mesh_overlaps(file: &Path, particles: &Particles, meshes: &[WallMesh]) -> Result<()> {
    use crate::case::validate::MAX_INITIAL_OVERLAP;
    let mut cands = Vec::new();
    for k in 0..particles.len() {
        let (x, r) = (particles.x[k], particles.radius[k]);
        let Some((m, t, dist)) = insertion::closest_mesh_triangle(meshes, &x, r, &mut cands) else {
            continue;
        };
        let depth = (r - dist) / r;
        if depth > MAX_INITIAL_OVERLAP {
            return Err(Error::Case(CaseError::invalid(
                file,
                format!("particle[{k}].position"),
                format!(
                    "particle[{k}] (id {}) at [{}, {}, {}] overlaps mesh \"{}\" (triangle {t}) by {:.3e} m, {:.0} % of its radius {r:.3e} m (limit {:.0} %): the first step would be a violent impact; move it at least {:.3e} m further from the mesh",
                    particles.id[k],
                    x.x,
                    x.y,
                    x.z,
                    meshes[m].id,
                    r - dist,
                    100.0 * depth,
                    100.0 * MAX_INITIAL_OVERLAP,
                    r - dist - MAX_INITIAL_OVERLAP * r
                ),
            )));
        }
    }
    Ok(())
}

/// With resolved fragmentation, the smallest radii become those of the smallest fragments
/// the breakage can give, for the time step.
fn shrink_for_fragments(sizes: &mut ParticleSizes, breakage: Option<&Fragmentation>) {
    if let Some(b) = breakage.filter(|b| b.resolved) {
        for (m, r) in sizes.rmin.iter_mut().enumerate() {
            if let Some(p) = b.materials[m] {
                *r *= crate::laws::fragmentation::smallest_equivalent_radius(p.size_param);
            }
        }
    }
}

/// With wear that shrinks the particles, the smallest radius of `sizes` lowered to the
/// smallest the wear can leave (the time step must hold for it).
fn shrink_for_wear(sizes: &mut ParticleSizes, wear: Option<&Attrition>) {
    if let Some(a) = wear.filter(|a| a.mode == WearMode::Size) {
        let shrink = a.limit.max(crate::laws::attrition::MIN_FRACTION).cbrt();
        sizes.rmin.iter_mut().for_each(|r| *r *= shrink);
    }
}

/// A sphere to add at t = 0: where, how fast, how large, of which material.
struct NewParticle {
    /// Its id.
    id: u64,
    /// Position (m).
    x: V3,
    /// Velocity (m/s).
    v: V3,
    /// Angular velocity (rad/s).
    omega: V3,
    /// Radius (m).
    radius: f64,
    /// Index into the materials.
    material: u16,
}

impl NewParticle {
    /// Append it to `p`, with its mass m = ρ 4/3 π r³ and moment of inertia 2/5 m r² from
    /// its material in `mats`, and no force or torque.
    fn push(self, p: &mut Particles, mats: &[MaterialProps]) {
        let r = self.radius;
        let m = mats[self.material as usize].density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        p.id.push(self.id);
        p.x.push(self.x);
        p.v.push(self.v);
        p.omega.push(self.omega);
        p.force.push(V3::zeros());
        p.torque.push(V3::zeros());
        p.radius.push(r);
        p.mass.push(m);
        p.inertia.push(0.4 * m * r * r);
        p.inv_mass.push(1.0 / m);
        p.inv_inertia.push(1.0 / (0.4 * m * r * r));
        p.material.push(self.material);
    }
}

/// A wall's thermal field at t = 0: `nt` triangles at `temp` (K), nothing received yet;
/// with in-plane conduction, its vertices at `temp` too.
fn wall_thermal(nt: usize, temp: f64, tracked: Option<TrackedWall>) -> WallThermal {
    WallThermal {
        temperature: vec![temp; nt],
        heat_received: vec![[0.0; 3]; nt],
        conduction: vec![0.0; nt],
        step_in: vec![0.0; nt],
        since_frame: vec![0.0; nt],
        vertex_temperature: match tracked.as_ref().and_then(|t| t.in_plane.as_ref()) {
            Some(ip) => vec![temp; ip.capacity.len()],
            None => Vec::new(),
        },
        outside_heat: 0.0,
        tracked,
        non_finite: None,
    }
}

fn tracked_wall(
    wall: &WallMesh,
    mat: &MaterialProps,
    h: &schema::WallHeatTransfer,
    temp: f64,
    file: &Path,
    k: usize,
) -> Result<TrackedWall> {
    if mat.capacity.is_nan() || mat.capacity <= 0.0 {
        return Err(Error::Case(CaseError::invalid(
            file,
            format!("mesh[{k}].heat_transfer"),
            format!(
                "a tracked wall needs thermalCapacity > 0 in material \"{}\"",
                mat.name
            ),
        )));
    }
    let topo = &wall.topo;
    let capacity: Vec<f64> = topo
        .area
        .iter()
        .map(|a| mat.density * mat.capacity * h.thickness * a)
        .collect();
    let h_out = h.h_out.unwrap_or(0.0);
    let outside: Vec<f64> = if h_out > 0.0 {
        topo.area.iter().map(|a| h_out * a).collect()
    } else {
        Vec::new()
    };
    let in_plane = h.in_plane_conduction.unwrap_or(false).then(|| {
        InPlane::build(
            &wall.ref_vertices,
            &wall.triangles,
            &capacity,
            &outside,
            mat.conductivity * h.thickness,
        )
    });
    Ok(TrackedWall {
        capacity,
        outside,
        t_out: h.t_out.unwrap_or(temp),
        substeps: 1,
        in_plane,
    })
}
