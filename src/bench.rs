//! The settling benchmark (`bench/README.md`): 10,000 spheres (r = 1 mm, ρ = 2500,
//! E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5, hertz + history, dt = 1e-5 s) poured into an
//! open STL box and settled, then timed. Reports particle-steps per second. The case goes
//! through the public path (case text → validation → scene), so it measures what users run.

use crate::case::schema::Fill;
use crate::error::{Error, Result};
use crate::mesh::generate::box_open_top;
use crate::mesh::import::write_binary_stl;
use crate::sim::{Simulation, StageTimes};
use std::path::PathBuf;
use std::time::Instant;

/// Measured figures of one benchmark run.
#[derive(Debug, Clone)]
pub struct BenchResult {
    pub particles: usize,
    pub steps: u64,
    pub seconds: f64,
    pub particle_steps_per_second: f64,
    pub pair_contacts: usize,
    pub wall_contacts: usize,
    /// Wall time per stage of the timed steps.
    pub stages: StageTimes,
    /// Neighbour-list builds during the timed steps.
    pub builds: u64,
    /// Pairs in the neighbour list at the end.
    pub listed_pairs: usize,
    /// CPU time of the calling thread over the timed steps (s): the cost of the run when
    /// it is on one thread, whatever else the machine is doing.
    pub thread_cpu_seconds: Option<f64>,
}

impl BenchResult {
    /// The wall time per stage, one line.
    pub fn stage_line(&self) -> String {
        let t = &self.stages;
        format!(
            "stages: neighbour {:.3} s ({} builds), walls {:.3} s, pairs {:.3} s, {} listed pairs, integrate {:.3} s, heat {:.3} s",
            t.neighbor.as_secs_f64(),
            self.builds,
            t.walls.as_secs_f64(),
            t.pairs.as_secs_f64(),
            self.listed_pairs,
            t.integrate.as_secs_f64(),
            t.heat.as_secs_f64()
        )
    }
}

impl std::fmt::Display for BenchResult {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} particles, {} steps in {:.2} s: {:.3e} particle-steps/s ({} pair contacts, {} wall contacts)",
                        self.particles, self.steps, self.seconds, self.particle_steps_per_second, self.pair_contacts, self.wall_contacts
        )?;
        if let Some(c) = self.thread_cpu_seconds {
            // one thread's CPU time: the speed of an idle core when the run has one thread
            write!(
                f,
                "; {c:.2} s of the calling thread's CPU: {:.3e} particle-steps per CPU second",
                self.particles as f64 * self.steps as f64 / c
            )?;
        }
        Ok(())
    }
}

/// CPU time consumed by the calling thread so far (s): `clock_gettime` of
/// `CLOCK_THREAD_CPUTIME_ID` (exact, unlike `/proc/thread-self/schedstat`, which moves in
/// scheduler ticks). None where the clock is not available.
#[cfg(any(target_os = "linux", target_os = "macos"))]
pub fn thread_cpu_seconds() -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime only writes the timespec, which lives for the call.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

#[cfg(not(any(target_os = "linux", target_os = "macos")))]
pub fn thread_cpu_seconds() -> Option<f64> {
    None
}

/// The thermal variants of the benchmark, from nothing to everything:
/// `off` (mechanics only), `conduction` (heat transfer), `heating` (surface heating,
/// untracked), `tracked_no_wall` (surface heating with the six energies per particle,
/// `track_heating = "yes"`), `tracked` (that plus the box's per-triangle temperature
/// field, `heat_transfer` on the mesh).
/// A `--heat` value that is none of [`HEAT_VARIANTS`].
#[derive(Debug, thiserror::Error)]
#[error("bench --heat: expected one of {}, found \"{}\"", HEAT_VARIANTS.join(", "), .0)]
pub struct UnknownHeatVariant(pub String);

pub const HEAT_VARIANTS: [&str; 5] = ["off", "conduction", "heating", "tracked_no_wall", "tracked"];

/// Steps the benchmark pours and settles before it times (0.1 s).
pub const SETTLE_STEPS: u64 = 10_000;

/// Sphere radius of the benchmark (m).
const BENCH_RADIUS: f64 = 0.001;

/// The benchmark scene: `particles` spheres, a thermal variant of [`HEAT_VARIANTS`], how
/// the box is filled, and the steps of settling before the timed ones.
#[derive(Debug, Clone)]
pub struct BenchScene {
    pub particles: usize,
    pub heat: String,
    pub fill: Fill,
    pub settle_steps: u64,
}

impl BenchScene {
    /// The standard benchmark: random fill, [`SETTLE_STEPS`] of settling.
    pub fn new(particles: usize, heat: &str) -> Self {
        BenchScene {
            particles,
            heat: heat.to_string(),
            fill: Fill::Random,
            settle_steps: SETTLE_STEPS,
        }
    }

    /// Side of the square box and height of the insertion region (m). Random fill: the
    /// region holds the spheres at a volume fraction of 0.30, 4 cm wide up to 10,000
    /// spheres, and beyond that growing in all directions at a height of 2.2 sides (so the
    /// free fall from its top, and with it the fastest impact, grows as n^(1/6) and not as
    /// n). Lattice fill: the layers of the jittered lattice ([`crate::setup::insertion`])
    /// in a box about as high as it is wide, centred in it.
    pub fn extent(&self) -> (f64, f64) {
        let n = self.particles as f64;
        match self.fill {
            Fill::Random => {
                // 4.19e-9 m³: the volume of a sphere of 1 mm (the figure the scene has always used)
                let volume = n * 4.19e-9 / 0.30;
                let side = (volume / 2.2).cbrt().max(0.04);
                (side, (volume / (side * side)).max(0.01))
            }
            Fill::Lattice => {
                let (d, margin) = crate::setup::insertion::lattice_pitch(BENCH_RADIUS);
                // a whole number of lattice steps across (about n^(1/3), 4 cm at least):
                // the sites span the box from one margin to the other, so the lattice is
                // centred and each wall is as near to it as its opposite one (the slack
                // of 1e-9 steps keeps the last site in when the division rounds down)
                let steps = n.cbrt().round().max(((0.04 - 2.0 * margin) / d).ceil());
                let side = steps * d * (1.0 + 1e-9) + 2.0 * margin;
                let per_layer = steps + 1.0;
                let layers = (n / (per_layer * per_layer)).ceil().max(1.0);
                (side, (layers - 1.0) * d + 2.0 * margin + 1e-3 * d)
            }
        }
    }

    /// The case text.
    pub fn case_text(&self) -> Result<String> {
        bench_case_text(self)
    }
}

/// The benchmark case text; `heat`: one of [`HEAT_VARIANTS`].
pub fn bench_case(n: usize, heat: &str) -> Result<String> {
    bench_case_text(&BenchScene::new(n, heat))
}

fn bench_case_text(scene: &BenchScene) -> Result<String> {
    let (n, heat) = (scene.particles, scene.heat.as_str());
    let (side, height) = scene.extent();
    let fill = match scene.fill {
        Fill::Random => "",
        Fill::Lattice => "fill = \"lattice\"",
    };
    let thermal = match heat {
        "off" => "",
        "conduction" => "[enable_heat_transfer]\ninitial_temperature = 293.15\n",
        "heating" => "[enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"no\"\n",
        "tracked" | "tracked_no_wall" => "[enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n",
        other => return Err(Error::Application(Box::new(UnknownHeatVariant(other.into())))),
    };
    let settings = if matches!(heat, "heating" | "tracked" | "tracked_no_wall") {
        "settings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }"
    } else {
        ""
    };
    let wall_ht = if heat == "tracked" {
        "heat_transfer = { thickness = 0.002 }"
    } else {
        ""
    };
    Ok(format!(
        r#"version = 1
[simulation]
end_time = 1.0
timestep = 1.0e-5
gravity = [0.0, 0.0, -9.81]
domain = {{ min = [{dlo}, {dlo}, -0.01], max = [{dhi}, {dhi}, {top}] }}
[[material]]
name = "glass"
youngsModulus = 1.0e7
poissonsRatio = 0.3
density = 2500.0
thermalConductivity = 1.0
thermalCapacity = 840.0
electricalResistivity = 1.0e12
[[material]]
name = "steel"
youngsModulus = 1.0e7
poissonsRatio = 0.3
density = 7800.0
thermalConductivity = 50.0
thermalCapacity = 500.0
electricalResistivity = 1.0e-7
[[interaction]]
materials = ["glass", "glass"]
coefficientRestitution = 0.5
coefficientFriction = 0.5
[[interaction]]
materials = ["glass", "steel"]
coefficientRestitution = 0.5
coefficientFriction = 0.5
[particle_contact_model]
normal = "hertz"
tangential = "history"
{settings}
[wall_contact_model]
normal = "hertz"
tangential = "history"
{settings}
{thermal}
[[mesh]]
id = "box"
file = "box.stl"
material = "steel"
{wall_ht}
[[insertion]]
region = {{ box = {{ min = [{lo}, {lo}, 0.0], max = [{hi}, {hi}, {height}] }} }}
count = {n}
radius = {{ constant = {BENCH_RADIUS} }}
material = "glass"
seed = 1
{fill}
"#,
        top = height + 0.05,
        dlo = -side / 2.0 - 0.01,
        dhi = side / 2.0 + 0.01,
        lo = -side / 2.0,
        hi = side / 2.0,
    ))
}

/// Build the benchmark simulation in a scratch directory.
pub fn bench_simulation(n: usize, heat: &str) -> Result<Simulation> {
    scene_simulation(&BenchScene::new(n, heat))
}

/// Build the simulation of a benchmark scene in a scratch directory.
pub fn scene_simulation(scene: &BenchScene) -> Result<Simulation> {
    let (_, mut built) = built_scene(scene)?;
    Ok(Simulation::take(&mut built))
}

/// The engine's scene of a benchmark scene, built from its case in a scratch directory;
/// with that directory.
fn built_scene(scene: &BenchScene) -> Result<(PathBuf, crate::setup::Scene)> {
    static RUN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let run = RUN.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir: PathBuf =
        std::env::temp_dir().join(format!("thermogran-bench-{}-{run}", std::process::id()));
    let case_path = write_scene(scene, &dir)?;
    let text = scene.case_text()?;
    let case = crate::case::parse_case(&text, &case_path)?;
    Ok((dir, crate::setup::build_scene(case)?))
}

/// Write the scene's case (`bench.toml`) and its box (`box.stl`) into `dir`, so that the
/// scene can be run as a case or by another code; the path of the case.
pub fn write_scene(scene: &BenchScene, dir: &std::path::Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let (side, height) = scene.extent();
    // 8 divisions per 4 cm side
    let divisions = ((8.0 * side / 0.04).round() as usize).max(8);
    let mesh = box_open_top(
        [-side / 2.0, -side / 2.0, 0.0],
        [side / 2.0, side / 2.0, (height + 0.05).max(0.2)],
        divisions,
    );
    let stl = dir.join("box.stl");
    write_binary_stl(&stl, &mesh, "bench box").map_err(|e| Error::io(&stl, e))?;
    let case_path = dir.join("bench.toml");
    let text = scene.case_text()?;
    std::fs::write(&case_path, &text).map_err(|e| Error::io(&case_path, e))?;
    Ok(case_path)
}

/// Settle (pour) for 0.1 s, then time `steps` steps in the current rayon pool.
pub fn settle_benchmark(n: usize, steps: u64, heat: &str) -> Result<BenchResult> {
    settle_benchmark_best_of(n, steps, heat, 1)
}

/// [`settle_benchmark`] with `repeats` timed stretches of `steps` steps in a row, of
/// which the fastest (by the thread's CPU time where known) is kept: on a shared machine
/// the best of a few sheds most of the other jobs' interference.
pub fn settle_benchmark_best_of(
    n: usize,
    steps: u64,
    heat: &str,
    repeats: usize,
) -> Result<BenchResult> {
    scene_benchmark_best_of(&BenchScene::new(n, heat), steps, repeats)
}

/// [`settle_benchmark_best_of`] of any benchmark scene.
pub fn scene_benchmark_best_of(
    scene: &BenchScene,
    steps: u64,
    repeats: usize,
) -> Result<BenchResult> {
    let mut sim = scene_simulation(scene)?;
    sim.run_steps(scene.settle_steps)?;
    let mut best: Option<BenchResult> = None;
    for _ in 0..repeats.max(1) {
        keep_fastest(&mut best, timed_stretch(&mut sim, steps)?);
    }
    let r = best.expect("at least one repeat");
    Ok(r)
}

/// Several benchmark scenes, each settled first, then timed `repeats` times in turn: one
/// stretch of `steps` steps per scene per round, the order of the scenes reversed every
/// other round (A B C, C B A, A B C, …), the fastest stretch of each scene kept. Every scene
/// sees the same minutes of the machine, so the ratios of their costs do not depend on how
/// busy the machine was while one of them ran. Every stretch starts from the scene's
/// settled state (restored as a restart restores it, bit for bit), so every round of a
/// scene times the same steps, and scenes whose mechanics agree (the heat variants) time
/// the same contacts and neighbour builds. Returns one result per scene, in order.
pub fn interleaved_best_of(
    scenes: &[BenchScene],
    steps: u64,
    repeats: usize,
) -> Result<Vec<BenchResult>> {
    let mut settled = Vec::with_capacity(scenes.len());
    for scene in scenes {
        let (dir, built) = built_scene(scene)?;
        let mut sim = Simulation::new(&built);
        sim.run_steps(scene.settle_steps)?;
        settled.push((dir, built, sim.state()));
    }
    let mut best: Vec<Option<BenchResult>> = vec![None; scenes.len()];
    for round in 0..repeats.max(1) {
        let order: Vec<usize> = if round % 2 == 0 {
            (0..settled.len()).collect()
        } else {
            (0..settled.len()).rev().collect()
        };
        for k in order {
            let (dir, built, state) = &settled[k];
            let mut sim =
                Simulation::from_state(built, state.clone()).map_err(|m| Error::Restart {
                    dir: dir.clone(),
                    reason: crate::error::RestartError::State(m),
                })?;
            keep_fastest(&mut best[k], timed_stretch(&mut sim, steps)?);
        }
    }
    Ok(best.into_iter().flatten().collect())
}

/// `best` becomes `r` if `r` took less CPU time of the calling thread (wall time where
/// that clock is missing).
fn keep_fastest(best: &mut Option<BenchResult>, r: BenchResult) {
    let cost = |r: &BenchResult| r.thread_cpu_seconds.unwrap_or(r.seconds);
    if best.as_ref().is_none_or(|b| cost(&r) < cost(b)) {
        *best = Some(r);
    }
}

/// `steps` more steps of `sim`, timed (wall and thread CPU time, the stages' times).
fn timed_stretch(sim: &mut Simulation, steps: u64) -> Result<BenchResult> {
    sim.reset_stage_times();
    let builds0 = sim.neighbor_list().builds;
    let cpu0 = thread_cpu_seconds();
    let start = Instant::now();
    sim.run_steps(steps)?;
    let seconds = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
    Ok(BenchResult {
        particles: sim.particles().len(),
        steps,
        seconds,
        particle_steps_per_second: sim.particles().len() as f64 * steps as f64 / seconds,
        pair_contacts: sim.quantity("contacts").unwrap_or(0.0) as usize,
        wall_contacts: sim.quantity("wall_contacts").unwrap_or(0.0) as usize,
        stages: sim.stage_times(),
        builds: sim.neighbor_list().builds - builds0,
        listed_pairs: sim.neighbor_list().pairs.len(),
        thread_cpu_seconds: cpu,
    })
}

/// Steps per stretch of [`interleaved_benchmark`]. Each change of turn costs the incoming
/// pool its caches and the wake-up of its workers, which short stretches make a visible
/// part of the time (and lower the measured speed-up); stretches of a few hundred steps
/// make it negligible while still interleaving the thread counts within minutes.
pub const STRETCH_STEPS: u64 = 500;

/// One settled benchmark timed on several thread counts in turn: `steps` steps for each,
/// in stretches of `stretch` steps, one stretch per thread count per round (the results
/// are the same for any thread count, so the run goes on from where the last stretch
/// left it). Every thread count sees the same minutes of the machine, so the ratio of
/// their speeds does not depend on how busy the machine was while one of them ran (on a
/// shared virtual machine one thread's speed moves from minute to minute by more than the
/// difference being measured). The order of the turns is reversed every other round
/// (1, 2, 2, 1, 1, 2, …): the settled pile still changes (its steps get slowly dearer as
/// it compacts), and in a fixed order the later turn of each round would always get the
/// dearer steps.
pub fn interleaved_benchmark(
    scene: &BenchScene,
    steps: u64,
    threads: &[usize],
    stretch: u64,
) -> Result<Vec<BenchResult>> {
    let Some(&widest) = threads.iter().max() else {
        return Ok(Vec::new());
    };
    let mut sim = thread_pool(widest)?.install(|| -> Result<Simulation> {
        let mut sim = scene_simulation(scene)?;
        sim.run_steps(scene.settle_steps)?;
        Ok(sim)
    })?;
    time_in_turns(&mut sim, steps, threads, stretch)
}

/// A rayon pool of `threads` threads (0: one per core).
pub fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|cause| Error::ThreadPool { threads, cause })
}

/// `steps` steps of `sim` for each thread count of `threads`, taking turns in stretches of
/// `stretch` steps (see [`interleaved_benchmark`]); the simulation goes on through all of
/// them (`steps × threads.len()` steps in all).
pub fn time_in_turns(
    sim: &mut Simulation,
    steps: u64,
    threads: &[usize],
    stretch: u64,
) -> Result<Vec<BenchResult>> {
    let pools = threads
        .iter()
        .map(|&t| thread_pool(t))
        .collect::<Result<Vec<_>>>()?;
    let stretch = stretch.max(1);
    let mut out: Vec<BenchResult> = threads
        .iter()
        .map(|_| BenchResult {
            particles: sim.particles().len(),
            steps: 0,
            seconds: 0.0,
            particle_steps_per_second: 0.0,
            pair_contacts: 0,
            wall_contacts: 0,
            stages: StageTimes::default(),
            builds: 0,
            listed_pairs: 0,
            thread_cpu_seconds: Some(0.0),
        })
        .collect();
    // particle-steps per thread count (the particle count changes as particles leave)
    let mut work = vec![0.0; threads.len()];
    let mut done = 0;
    let mut turns: Vec<usize> = (0..threads.len()).collect();
    while done < steps {
        let len = stretch.min(steps - done);
        for &t in &turns {
            let (pool, r, work) = (&pools[t], &mut out[t], &mut work[t]);
            sim.reset_stage_times();
            let builds0 = sim.neighbor_list().builds;
            let (seconds, cpu) = pool.install(|| -> Result<(f64, Option<f64>)> {
                let cpu0 = thread_cpu_seconds();
                let start = Instant::now();
                sim.run_steps(len)?;
                let seconds = start.elapsed().as_secs_f64();
                Ok((seconds, thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a)))
            })?;
            r.steps += len;
            r.seconds += seconds;
            *work += sim.particles().len() as f64 * len as f64;
            r.stages.add(&sim.stage_times());
            r.builds += sim.neighbor_list().builds - builds0;
            r.thread_cpu_seconds = r.thread_cpu_seconds.zip(cpu).map(|(a, b)| a + b);
        }
        done += len;
        turns.reverse();
    }
    for (r, work) in out.iter_mut().zip(work) {
        r.particle_steps_per_second = if r.seconds > 0.0 {
            work / r.seconds
        } else {
            0.0
        };
        r.particles = sim.particles().len();
        r.pair_contacts = sim.quantity("contacts").unwrap_or(0.0) as usize;
        r.wall_contacts = sim.quantity("wall_contacts").unwrap_or(0.0) as usize;
        r.listed_pairs = sim.neighbor_list().pairs.len();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The heat variants share their mechanics, and every stretch starts from the settled
    /// state as a restart restores it: every round of every variant times the contacts and
    /// list builds of the first stretch after settling.
    #[test]
    fn interleaved_stretches_time_the_same_steps() {
        let mut scenes = vec![BenchScene::new(300, "off"), BenchScene::new(300, "tracked")];
        for s in &mut scenes {
            s.settle_steps = 2000;
        }
        let r = interleaved_best_of(&scenes, 400, 2).unwrap();
        let seen = |r: &BenchResult| (r.pair_contacts, r.wall_contacts, r.builds);
        assert_eq!(seen(&r[0]), seen(&r[1]));
        // the first stretch after settling, run straight on
        let mut sim = scene_simulation(&scenes[0]).unwrap();
        sim.run_steps(scenes[0].settle_steps).unwrap();
        let first = timed_stretch(&mut sim, 400).unwrap();
        assert!(first.pair_contacts > 0, "a settling bed has contacts");
        assert_eq!(seen(&first), seen(&r[0]));
    }
}
