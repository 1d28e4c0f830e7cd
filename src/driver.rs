//! Running a case end to end: the step loop, status lines (progress bar with ETA on a
//! terminal, plain lines otherwise), `status.csv`, `probes.csv`, `removed.csv`, and a clean
//! stop on Ctrl-C after the current step.

use crate::error::{Error, Result};
use crate::output::csv::{fmt_row, probe_rows, probes_header, status_row, CsvOut};
use crate::setup::Scene;
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory (overrides the case's).
    pub output: Option<PathBuf>,
    pub overwrite: bool,
    /// Print status lines (default true in the CLI).
    pub quiet: bool,
}

#[derive(Debug, Clone)]
pub struct RunSummary {
    pub steps: u64,
    pub time: f64,
    pub wall_seconds: f64,
    pub particles: usize,
    pub removed: usize,
    pub interrupted: bool,
    pub directory: PathBuf,
}

impl RunSummary {
    pub fn particle_steps_per_second(&self, mean_particles: f64) -> f64 {
        mean_particles * self.steps as f64 / self.wall_seconds
    }
}

/// Run a scene to its end time, writing the outputs into the output directory.
pub fn run(scene: &Scene, opts: &RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary> {
    let dir = opts.output.clone().unwrap_or_else(|| scene.output.directory.clone());
    let status_path = dir.join("status.csv");
    if status_path.exists() && !opts.overwrite {
        return Err(Error::io(&dir, "holds the output of an earlier run; choose another --output directory or pass --overwrite"));
    }
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut sim = Simulation::new(scene);
    let names = scene.output.status.clone();
    let mut status = CsvOut::create(&status_path, &names.join(","))?;
    let mut probes = if scene.output.probes.is_empty() {
        None
    } else {
        Some(CsvOut::create(&dir.join("probes.csv"), &probes_header(sim.particles.thermal.is_some(), sim.particles.heating.is_some()))?)
    };
    let mut removed = CsvOut::create(&dir.join("removed.csv"), "time,step,id,x,y,z,vx,vy,vz")?;
    let dt = sim.dt();
    let total_steps = (scene.end_time / dt).round() as u64;
    let status_every = ((scene.output.status_every / dt).round() as u64).max(1);
    let terminal = std::io::stderr().is_terminal() && !opts.quiet;
    let bar = if terminal {
        let b = ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr());
        b.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} steps  {elapsed_precise} ETA {eta_precise}  {msg}").unwrap_or_else(|_| ProgressStyle::default_bar()));
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let mut written_removed = 0;
    let write_status = |sim: &Simulation, status: &mut CsvOut, probes: &mut Option<CsvOut>, removed: &mut CsvOut, written: &mut usize| -> Result<()> {
        let row = status_row(sim, &names);
        status.line(&fmt_row(&row))?;
        if let Some(pr) = probes.as_mut() {
            for r in probe_rows(sim, &scene.output.probes) {
                pr.line(&r)?;
            }
        }
        for r in &sim.removed[*written..] {
            removed.line(&format!("{:.10e},{},{},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e},{:.10e}", r.time, r.step, r.id, r.x.x, r.x.y, r.x.z, r.v.x, r.v.y, r.v.z))?;
        }
        *written = sim.removed.len();
        let line = names.iter().zip(&row).map(|(n, v)| format!("{n}={v:.6e}")).collect::<Vec<_>>().join(" ");
        if terminal {
            bar.set_position(sim.step);
            bar.set_message(format!("{} particles", sim.particles.len()));
        } else if !opts.quiet {
            eprintln!("{line}");
        }
        Ok(())
    };
    write_status(&sim, &mut status, &mut probes, &mut removed, &mut written_removed)?;
    let mut interrupted = false;
    while sim.step < total_steps {
        sim.step()?;
        if sim.step % status_every == 0 || sim.step == total_steps {
            write_status(&sim, &mut status, &mut probes, &mut removed, &mut written_removed)?;
        }
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            write_status(&sim, &mut status, &mut probes, &mut removed, &mut written_removed)?;
            break;
        }
    }
    bar.finish_and_clear();
    Ok(RunSummary {
        steps: sim.step,
        time: sim.time,
        wall_seconds: start.elapsed().as_secs_f64(),
        particles: sim.particles.len(),
        removed: sim.removed.len(),
        interrupted,
        directory: dir,
    })
}
