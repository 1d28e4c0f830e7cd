//! One scenario at one setting: build the scene through the public path, step it with
//! the wall clock running, and measure what the scenario is about.

use super::scenes::{Family, Impact, ImpactKind, Probe, Scenario};
use super::setting::{apply, Dt, Normal, Setting};
use super::StudyError;
use crate::bench::thread_cpu_seconds;
use crate::error::Result;
use crate::sim::{Options, Simulation};
use std::time::Instant;

/// What the stepping cost (scene building excluded).
#[derive(Debug, Clone, Copy, Default)]
pub struct Cost {
    /// Wall time (s).
    pub wall_seconds: f64,
    /// CPU time of the stepping thread (s): the wall time the run takes on an idle core.
    /// The wall time where the thread's CPU time cannot be read.
    pub seconds: f64,
    pub steps: u64,
    /// Σ over the steps of the particles in the scene.
    pub particle_steps: f64,
    /// Neighbour-list builds during the run.
    pub builds: u64,
}

impl Cost {
    /// Particle-steps per CPU second.
    pub fn particle_steps_per_second(&self) -> f64 {
        self.particle_steps / self.seconds
    }
}

/// The clocks running over a stretch of steps.
struct Clock {
    wall: Instant,
    cpu: Option<f64>,
    builds: u64,
}

impl Clock {
    fn start(sim: &Simulation) -> Self {
        Clock {
            wall: Instant::now(),
            cpu: thread_cpu_seconds(),
            builds: sim.neighbor_list().builds,
        }
    }

    fn stop(self, sim: &Simulation, cost: &mut Cost) {
        let wall = self.wall.elapsed().as_secs_f64();
        cost.wall_seconds += wall;
        cost.seconds += match (self.cpu, thread_cpu_seconds()) {
            (Some(a), Some(b)) => b - a,
            _ => wall,
        };
        cost.builds += sim.neighbor_list().builds - self.builds;
    }
}

/// One measured figure and its reference; the error is `|value − reference| / scale`.
#[derive(Debug, Clone)]
pub struct Measure {
    pub quantity: String,
    pub value: f64,
    /// NaN until a self-referenced family's finest run has been measured.
    pub reference: f64,
    pub scale: f64,
}

impl Measure {
    fn relative(quantity: impl Into<String>, value: f64, reference: f64) -> Self {
        Measure {
            quantity: quantity.into(),
            value,
            reference,
            scale: reference.abs(),
        }
    }

    pub fn error(&self) -> f64 {
        (self.value - self.reference).abs() / self.scale
    }
}

/// The time-step analysis of a scenario's base case (`auto`, hertz).
#[derive(Debug, Clone, Copy)]
pub struct Base {
    pub rayleigh: f64,
    pub hertz: f64,
    pub safe: f64,
    pub auto_dt: f64,
}

/// One run: a scenario at a setting.
#[derive(Debug, Clone)]
pub struct Record {
    pub family: Family,
    pub label: String,
    pub setting: Setting,
    pub dt: f64,
    pub base: Base,
    /// The contact time that `steps_per_contact` refers to: the closed-form t_c of the
    /// model for impacts, the scene's Hertz time t_H (at v_max) otherwise.
    pub contact_time: f64,
    /// The explicit dt is above the safe limit (run with `allow_unsafe_timestep`).
    pub unsafe_dt: bool,
    /// The figures of the run (of its first repeat, see [`REPEATS`]).
    pub measures: Vec<Measure>,
    /// Why the run stopped, a figure could not be measured or a repeat gave other figures.
    pub failure: Option<String>,
    /// What the stepping cost (the cheapest repeat).
    pub cost: Cost,
}

impl Record {
    pub fn steps_per_contact(&self) -> f64 {
        self.contact_time / self.dt
    }

    /// Neighbour-list builds per step.
    pub fn builds_per_step(&self) -> f64 {
        self.cost.builds as f64 / self.cost.steps.max(1) as f64
    }

    pub fn measure(&self, quantity: &str) -> Option<&Measure> {
        self.measures.iter().find(|m| m.quantity == quantity)
    }
}

fn build(s: &Scenario, case: &toml::Table) -> Result<crate::setup::Scene> {
    let text = toml::to_string(case).map_err(|cause| StudyError::CaseWrite {
        label: s.label.clone(),
        cause,
    })?;
    let path = s.dir.join("case.toml");
    let case = crate::case::parse_case(&text, &path)?;
    crate::setup::build_scene(case)
}

/// The `auto` analysis of the scenario's base case.
pub fn base(s: &Scenario) -> Result<Base> {
    let scene = build(s, &s.case)?;
    let t = &scene.timestep;
    Ok(Base {
        rayleigh: t.rayleigh,
        hertz: t.hertz,
        safe: t.safe,
        auto_dt: t.dt,
    })
}

/// One step, counted.
fn step(sim: &mut Simulation, cost: &mut Cost) -> Result<()> {
    sim.step()?;
    cost.steps += 1;
    cost.particle_steps += sim.particles().len() as f64;
    Ok(())
}

/// Step until `sim.time` reaches `until` (at most `max_steps` steps), on the clock.
fn advance(sim: &mut Simulation, until: f64, max_steps: u64, cost: &mut Cost) -> Result<()> {
    let clock = Clock::start(sim);
    let mut n = 0;
    let out = loop {
        if sim.time() >= until || n == max_steps {
            break Ok(());
        }
        if let Err(e) = step(sim, cost) {
            break Err(e);
        }
        n += 1;
    };
    clock.stop(sim, cost);
    out
}

/// Run `s` at `setting`. A run that stops (or whose figure cannot be measured) is a
/// record with a failure, not an error of the study.
pub fn run(s: &Scenario, setting: &Setting, base: &Base) -> Result<Record> {
    let case = apply(&s.case, setting, base.rayleigh, base.safe);
    let scene = build(s, &case)?;
    let dt = scene.dt;
    let contact_time = match &s.probe {
        Probe::Impact(imp) => imp.reference(setting.normal).t_c,
        _ => base.hertz,
    };
    let mut rec = Record {
        family: s.family,
        label: s.label.clone(),
        setting: *setting,
        dt,
        base: *base,
        contact_time,
        unsafe_dt: matches!(setting.dt, Dt::Rayleigh(_)) && dt > base.safe,
        measures: Vec::new(),
        failure: None,
        cost: Cost::default(),
    };
    // The dense scenes at `auto` are compared with each other at the 10 % level (skin,
    // normal law): they are timed best of REPEATS, which sheds most of the interference
    // of other jobs on a shared machine. The repeats must give the same figures, bit for bit.
    let dense = matches!(s.family, Family::Budget | Family::Hopper | Family::Drum);
    let repeats = if dense && setting.dt == Dt::Auto {
        REPEATS
    } else {
        1
    };
    // the energy budget sums the stiffness work, which its cases do not ask for
    let options = Options {
        stiffness_work: matches!(s.probe, Probe::Budget),
        ..Options::default()
    };
    for k in 0..repeats {
        let mut sim = Simulation::with_options(&scene, options);
        let mut cost = Cost::default();
        let measured = match &s.probe {
            Probe::Impact(imp) => impact(&mut sim, imp, setting.normal, &mut cost),
            Probe::Budget => budget(&mut sim, &s.label, &mut cost),
            Probe::Hopper => hopper(&mut sim, &mut cost),
            Probe::Drum => drum(&mut sim, &mut cost),
        };
        if k == 0 || cost.seconds < rec.cost.seconds {
            rec.cost = cost;
        }
        match measured {
            Ok(m) if k == 0 => rec.measures = m,
            Ok(m) => {
                let bits = |v: &[Measure]| v.iter().map(|m| m.value.to_bits()).collect::<Vec<_>>();
                if bits(&m) != bits(&rec.measures) {
                    rec.failure = Some("a repeated run gave other figures".into());
                }
            }
            Err(e) => {
                rec.failure = Some(e.to_string());
                break;
            }
        }
    }
    Ok(rec)
}

/// Timed runs of a dense scene at `auto` (see [`run`]).
pub const REPEATS: usize = 3;

fn impact(
    sim: &mut Simulation,
    imp: &Impact,
    normal: Normal,
    cost: &mut Cost,
) -> Result<Vec<Measure>> {
    let (r, v) = (imp.r, imp.v);
    // overlap, contact force, rebound restitution
    let probe = |s: &Simulation| -> (f64, f64, f64) {
        let p = s.particles();
        match imp.wall {
            Some(_) => (r - p.x[0].z, p.force[0].norm(), p.v[0].z / v),
            None => {
                let (a, b) = (s.index_of(1).unwrap_or(0), s.index_of(2).unwrap_or(1));
                (
                    2.0 * r - (p.x[a] - p.x[b]).norm(),
                    p.force[a].norm(),
                    (p.v[b].x - p.v[a].x) / (2.0 * v),
                )
            }
        }
    };
    let dt = sim.dt();
    let (mut dmax, mut fmax) = (0.0f64, 0.0f64);
    let (mut start, mut end, mut rebound) = (None, None, f64::NAN);
    let mut prev = probe(sim).0;
    // the probe runs on the clock too: it is a few vector operations per step
    let clock = Clock::start(sim);
    while sim.time() < sim.end_time() && end.is_none() {
        if let Err(e) = step(sim, cost) {
            clock.stop(sim, cost);
            return Err(e);
        }
        let (delta, f, e) = probe(sim);
        // δ = 0 crossings, linearly interpolated
        let crossing = sim.time() - dt * delta / (delta - prev);
        if delta > 0.0 {
            start.get_or_insert(crossing);
            dmax = dmax.max(delta);
            fmax = fmax.max(f);
        } else if start.is_some() {
            end = Some(crossing);
            rebound = e;
        }
        prev = delta;
    }
    clock.stop(sim, cost);
    // the heat is complete once the contact has ended
    let (Some(t0), Some(t1)) = (start, end) else {
        return Err(StudyError::ContactIncomplete {
            which: if start.is_none() { "start" } else { "end" },
            time: sim.time(),
        }
        .into());
    };
    let want = imp.reference(normal);
    Ok(match imp.kind {
        ImpactKind::Shape => vec![
            Measure::relative("δmax", dmax, want.delta_max),
            Measure::relative("Fmax", fmax, want.f_max),
            Measure::relative("t_c", t1 - t0, want.t_c),
        ],
        ImpactKind::Restitution => vec![Measure::relative(
            format!("e={}", imp.restitution),
            rebound,
            want.restitution,
        )],
        ImpactKind::Heat => {
            let q = if imp.wall.is_some() {
                "heat, sphere on wall"
            } else {
                "heat, two spheres"
            };
            vec![Measure::relative(q, sim.tally().generated(), want.heat)]
        }
    })
}

/// Largest |KE + PE + elastic + heat − stiffness work − initial| over the run (sampled
/// every 0.2 ms), relative to the initial KE plus the potential energy released. The
/// stiffness work is the energy the Hertz–Mindlin spring F = −k_t(δ) s puts in
/// (`docs/physics.md#stiffness-work`), which the engine reports when `sim` is built with
/// [`Options::stiffness_work`].
fn budget(sim: &mut Simulation, label: &str, cost: &mut Cost) -> Result<Vec<Measure>> {
    let total = |s: &Simulation| {
        s.kinetic_energy() + s.potential_energy() + s.elastic_energy() + s.tally().generated()
            - s.stiffness_work()
    };
    let (e0, ke0, pe0) = (total(sim), sim.kinetic_energy(), sim.potential_energy());
    let every = ((2e-4 / sim.dt()).round() as u64).max(1);
    let mut worst: f64 = 0.0;
    while sim.time() < sim.end_time() {
        advance(sim, sim.end_time(), every, cost)?;
        worst = worst.max((total(sim) - e0).abs());
    }
    let scale = ke0 + pe0 - sim.potential_energy();
    let q = format!("budget {}", label.trim_start_matches("pile "));
    Ok(vec![Measure {
        quantity: q,
        value: worst,
        reference: 0.0,
        scale,
    }])
}

/// Discharge rate (particles/s) between the removal of 10 % and of 50 % of the spheres.
fn hopper(sim: &mut Simulation, cost: &mut Cost) -> Result<Vec<Measure>> {
    let n0 = sim.particles().len();
    let end = sim.end_time();
    advance(sim, end, u64::MAX, cost)?;
    let (i10, i50) = ((n0 as f64 * 0.1).ceil() as usize, n0 / 2);
    let times: Vec<f64> = sim.removed().iter().map(|r| r.time).collect();
    if times.len() < i50 || i50 <= i10 {
        return Err(StudyError::HopperTooSlow {
            left: times.len(),
            count: n0,
            end,
            need: i50,
        }
        .into());
    }
    let rate = (i50 - i10) as f64 / (times[i50 - 1] - times[i10 - 1]);
    Ok(vec![Measure {
        quantity: "discharge rate".into(),
        value: rate,
        reference: f64::NAN,
        scale: f64::NAN,
    }])
}

/// Area-weighted mean temperature of the tracked walls (K).
fn wall_temperature(sim: &Simulation) -> f64 {
    let (mut at, mut a) = (0.0, 0.0);
    for m in sim.meshes() {
        if let Some(th) = m.thermal.as_ref().filter(|t| t.tracked.is_some()) {
            for (t, area) in th.temperature.iter().zip(&m.topo.area) {
                at += t * area;
                a += area;
            }
        }
    }
    at / a
}

/// Mean temperature rise of the particles and of the drum wall (K).
fn drum(sim: &mut Simulation, cost: &mut Cost) -> Result<Vec<Measure>> {
    let mean = |s: &Simulation| s.quantity("mean_temperature").unwrap_or(f64::NAN);
    let (tp0, tw0) = (mean(sim), wall_temperature(sim));
    let end = sim.end_time();
    advance(sim, end, u64::MAX, cost)?;
    let m = |q: &str, v: f64| Measure {
        quantity: q.into(),
        value: v,
        reference: f64::NAN,
        scale: f64::NAN,
    };
    Ok(vec![
        m("ΔT particles", mean(sim) - tp0),
        m("ΔT wall", wall_temperature(sim) - tw0),
    ])
}
