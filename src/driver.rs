//! Running a case end to end: the step loop, status lines (progress bar with ETA on a
//! terminal, plain lines otherwise), `status.csv`, `probes.csv`, `removed.csv`, and a clean
//! stop on Ctrl-C after the current step.

use crate::error::{Error, RestartError, Result};
use crate::output::checkpoint::{self, Checkpoint};
use crate::output::csv::{fmt_row, probe_rows, probes_header, status_row, CsvOut};
use crate::setup::Scene;
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Most steps between two looks at an interrupt (Ctrl-C) request.
const POLL_STEPS: u64 = 100;

#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output directory (overrides the case's).
    pub output: Option<PathBuf>,
    pub overwrite: bool,
    /// Print status lines (default true in the CLI).
    pub quiet: bool,
    /// Continue the run in the output directory from its last checkpoint.
    pub restart: bool,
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
    /// Time per stage of the simulation, neighbour-list builds, and the time spent writing
    /// output (frames, rows, checkpoints).
    pub stage_times: crate::sim::StageTimes,
    /// Neighbour-list builds of this run (a restart counts from its checkpoint, as `steps`
    /// and the stage times do).
    pub builds: u64,
    pub output_seconds: f64,
}

impl RunSummary {
    pub fn particle_steps_per_second(&self, mean_particles: f64) -> f64 {
        mean_particles * self.steps as f64 / self.wall_seconds
    }
}

/// The CSV outputs of a run and the status series, written together at every status time.
struct Rows {
    names: Vec<String>,
    probe_ids: Vec<u64>,
    status: CsvOut,
    probes: Option<CsvOut>,
    removed: CsvOut,
    /// Status rows so far (the HDF5 status series).
    rows: Vec<Vec<f64>>,
    /// Removed particles already in `removed.csv`.
    written_removed: usize,
    /// Step of the last row written.
    last_step: Option<u64>,
    /// Steps between status rows.
    status_every: u64,
}

/// An output interval in steps (at least one).
fn steps_of(interval: f64, dt: f64) -> u64 {
    ((interval / dt).round() as u64).max(1)
}

/// The mass that left the domain since the previous status row over the time since it
/// (kg/s; 0 at the first row). Status rows fall every `every` steps, and at the end or a
/// stop between them (a row a restart drops): the previous row is the last step of the
/// grid before this one.
fn mass_flow_rate(sim: &Simulation, every: u64) -> f64 {
    let s = sim.steps_done();
    if s == 0 {
        return 0.0;
    }
    let prev = if s.is_multiple_of(every) {
        s - every
    } else {
        s / every * every
    };
    // removals are recorded in step order
    let mass: f64 = sim
        .removed()
        .iter()
        .rev()
        .take_while(|r| r.step > prev)
        .filter(|r| !r.broken)
        .map(|r| r.mass)
        .sum();
    mass / ((s - prev) as f64 * sim.dt())
}

impl Rows {
    const REMOVED_HEADER: &'static str = "time,step,id,x,y,z,vx,vy,vz,mass,broken";

    fn create(dir: &std::path::Path, scene: &Scene, sim: &Simulation) -> Result<Rows> {
        let names = scene.output.status.clone();
        let probes = if scene.output.probes.is_empty() {
            None
        } else {
            Some(CsvOut::create(
                &dir.join("probes.csv"),
                &probes_header(
                    sim.particles().thermal.is_some(),
                    sim.particles().heating.is_some(),
                ),
            )?)
        };
        Ok(Rows {
            status: CsvOut::create(&dir.join("status.csv"), &names.join(","))?,
            names,
            probe_ids: scene.output.probes.clone(),
            probes,
            removed: CsvOut::create(&dir.join("removed.csv"), Self::REMOVED_HEADER)?,
            rows: Vec::new(),
            written_removed: 0,
            last_step: None,
            status_every: steps_of(scene.output.status_every, sim.dt()),
        })
    }

    /// Continue the files of a checkpointed run, cut back to their checkpoint lengths.
    fn resume(dir: &std::path::Path, scene: &Scene, ck: &Checkpoint) -> Result<Rows> {
        let [ls, lp, lr] = ck.csv_len;
        Ok(Rows {
            names: scene.output.status.clone(),
            probe_ids: scene.output.probes.clone(),
            status: CsvOut::append(&dir.join("status.csv"), ls)?,
            probes: if scene.output.probes.is_empty() {
                None
            } else {
                Some(CsvOut::append(&dir.join("probes.csv"), lp)?)
            },
            removed: CsvOut::append(&dir.join("removed.csv"), lr)?,
            rows: ck.rows.clone(),
            written_removed: ck.written_removed,
            last_step: Some(ck.sim.step),
            status_every: steps_of(scene.output.status_every, scene.dt),
        })
    }

    /// Write the status row, the probes and the newly removed particles of the current
    /// step (once per step); returns the status row.
    fn write(&mut self, sim: &Simulation) -> Result<Option<Vec<f64>>> {
        if self.last_step == Some(sim.steps_done()) {
            return Ok(None);
        }
        self.last_step = Some(sim.steps_done());
        let mut row = status_row(sim, &self.names);
        if let Some(i) = self.names.iter().position(|n| n == "mass_flow_rate") {
            row[i] = mass_flow_rate(sim, self.status_every);
        }
        self.status.line(&fmt_row(&self.names, &row))?;
        self.rows.push(row.clone());
        if let Some(pr) = self.probes.as_mut() {
            for r in probe_rows(sim, &self.probe_ids) {
                pr.line(&r)?;
            }
        }
        for r in &sim.removed()[self.written_removed..] {
            let n = crate::output::csv::fmt_number;
            let (x, v) = (r.x, r.v);
            self.removed.line(&format!(
                "{},{},{},{},{},{},{},{},{},{},{}",
                n(r.time),
                r.step,
                r.id,
                n(x.x),
                n(x.y),
                n(x.z),
                n(v.x),
                n(v.y),
                n(v.z),
                n(r.mass),
                u8::from(r.broken)
            ))?;
        }
        self.written_removed = sim.removed().len();
        Ok(Some(row))
    }

    /// Sync the files to stable storage; their byte lengths (status, probes, removed).
    fn sync(&mut self) -> Result<[u64; 3]> {
        self.status.sync()?;
        self.removed.sync()?;
        let probes_len = match self.probes.as_mut() {
            Some(p) => {
                p.sync()?;
                p.len()?
            }
            None => 0,
        };
        Ok([self.status.len()?, probes_len, self.removed.len()?])
    }
}

/// Write a checkpoint of the current state; everything it points to (the HDF5 frames, the
/// CSV rows) goes to stable storage first.
fn save(
    dir: &std::path::Path,
    scene: &Scene,
    sim: &Simulation,
    frames: &mut Frames,
    out: &mut Rows,
) -> Result<()> {
    frames.writer.sync()?;
    let csv_len = out.sync()?;
    let ck = Checkpoint {
        version: env!("CARGO_PKG_VERSION").to_string(),
        case_text: scene.case.text.clone(),
        sim: sim.state(),
        next_frame: frames.writer.next_frame(),
        last_frame_time: frames.last_time,
        rows: out.rows.clone(),
        csv_len,
        written_removed: out.written_removed,
    };
    Ok(checkpoint::write(dir, &ck)?)
}

/// The scene's warnings, each naming the case file; with `doctor`, also the mesh doctor's
/// warnings about each mesh (e.g. a mesh in millimetres), naming its `mesh[i].file` key.
pub fn warnings(scene: &Scene, doctor: bool) -> Vec<String> {
    let case = scene.case.path.display();
    let mut all: Vec<String> = scene
        .warnings
        .iter()
        .map(|w| format!("{case}: {w}"))
        .collect();
    if doctor {
        for (k, r) in scene.mesh_reports.iter().enumerate() {
            for w in &r.warnings {
                all.push(format!(
                    "{case}: `mesh[{k}].file` ({}): {w}",
                    r.file.display()
                ));
            }
        }
    }
    all
}

/// Estimated time to the end from the mean speed of this invocation so far (steps done
/// since `first` over the time elapsed): steady from the start, unlike a recent-rate
/// estimate that the first, cheap steps throw off. `None` until there is a measure.
fn eta_seconds(first: u64, pos: u64, len: u64, elapsed: f64) -> Option<f64> {
    let done = pos.saturating_sub(first);
    if done == 0 || elapsed < 0.5 {
        return None;
    }
    Some(elapsed * len.saturating_sub(pos) as f64 / done as f64)
}

/// Run a scene to its end time, writing the outputs into the output directory.
pub fn run(scene: &Scene, opts: &RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary> {
    let dir = opts
        .output
        .clone()
        .unwrap_or_else(|| scene.output.directory.clone());
    if dir.exists() && !dir.is_dir() {
        return Err(Error::io(
            &dir,
            "is a file, not a directory: the output directory ([output] directory or --output) must be a directory or not exist yet",
        ));
    }
    let (mut sim, mut frames, mut out) = if opts.restart {
        resume(scene, &dir)?
    } else {
        if dir.join("status.csv").exists() && !opts.overwrite {
            return Err(Error::io(&dir, "holds the output of an earlier run; choose another --output directory, pass --overwrite, or continue it with --restart"));
        }
        std::fs::create_dir_all(&dir)
            .map_err(|e| Error::io(&dir, format!("cannot create the output directory: {e}")))?;
        // a checkpoint of the run being replaced must not be continued later
        let old = dir.join(checkpoint::CHECKPOINT_FILE);
        if old.exists() {
            std::fs::remove_file(&old).map_err(|e| Error::io(&old, e))?;
        }
        let sim = Simulation::new(scene);
        let frames = Frames::create(&dir, &scene.case.text, &sim, opts.overwrite)?;
        let out = Rows::create(&dir, scene, &sim)?;
        (sim, frames, out)
    };
    let dt = sim.dt();
    let frame_every = steps_of(scene.output.every, dt);
    let checkpoint_every = scene
        .output
        .checkpoint_every
        .map(|c| steps_of(c, dt))
        .unwrap_or(frame_every);
    let total_steps = (scene.end_time / dt).round() as u64;
    if opts.restart && sim.steps_done() >= total_steps {
        return Err(Error::Restart {
            dir: dir.to_path_buf(),
            reason: RestartError::AtEnd {
                time: sim.time(),
                step: sim.steps_done(),
                end_time: scene.end_time,
            },
        });
    }
    let status_every = steps_of(scene.output.status_every, dt);
    let terminal = std::io::stderr().is_terminal() && !opts.quiet;
    if !opts.quiet {
        // the plan first: a run whose step count is far off shows it at once
        eprintln!(
            "{} particles, {} meshes: {} steps of {:.4e} s to t = {} s{}; output in {}",
            sim.particles().len(),
            scene.meshes.len(),
            total_steps - sim.steps_done(),
            dt,
            scene.end_time,
            if opts.restart {
                format!(" (from the checkpoint at step {})", sim.steps_done())
            } else {
                String::new()
            },
            dir.display()
        );
        if let Some(t) = &scene.timestep.thermal {
            eprintln!("{t}\n  {}", crate::setup::timestep::thermal_plan(t, dt));
        }
    }
    let bar = if terminal {
        let b = ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr());
        let first = sim.steps_done();
        b.set_style(
            ProgressStyle::with_template(
                "{bar:40} {pos}/{len} steps  {elapsed_precise} ETA {mean_eta}  {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key(
                "mean_eta",
                move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let eta = eta_seconds(
                        first,
                        s.pos(),
                        s.len().unwrap_or(0),
                        s.elapsed().as_secs_f64(),
                    );
                    let _ = match eta {
                        Some(t) => {
                            let t = t.round() as u64;
                            write!(w, "{:02}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
                        }
                        None => write!(w, "--:--:--"),
                    };
                },
            ),
        );
        b.set_position(first);
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let step0 = sim.steps_done();
    let builds0 = if opts.restart {
        sim.neighbor_list().builds
    } else {
        0
    };
    // a status row to the files, and to the progress bar or the terminal
    let write_status = |sim: &Simulation, out: &mut Rows| -> Result<()> {
        let Some(row) = out.write(sim)? else {
            return Ok(());
        };
        if terminal {
            bar.set_message(format!("{} particles", sim.particles().len()));
        } else if !opts.quiet {
            let line = out
                .names
                .iter()
                .zip(&row)
                .map(|(n, v)| format!("{n}={}", crate::output::csv::fmt_terminal(n, *v)))
                .collect::<Vec<_>>()
                .join(" ");
            eprintln!("{line}");
        }
        Ok(())
    };
    if !opts.restart {
        write_status(&sim, &mut out)?;
        frames.write(&sim)?;
        sim.frame_written();
    }
    let mut interrupted = false;
    let mut failure = None;
    let mut saved_at = None;
    let mut output_time = std::time::Duration::ZERO;
    while sim.steps_done() < total_steps {
        // up to the next output (or at most `POLL_STEPS`, to see an interrupt soon): the
        // steps of one call share their kick sweeps (see `Simulation::advance`)
        let next = |every: u64| (sim.steps_done() / every + 1) * every;
        let poll = if stop.load(Ordering::Relaxed) {
            1
        } else {
            POLL_STEPS
        };
        let to = next(frame_every)
            .min(next(status_every))
            .min(next(checkpoint_every))
            .min(total_steps)
            .min(sim.steps_done() + poll);
        if let Err(e) = sim.advance(to - sim.steps_done()) {
            failure = Some(e);
            break;
        }
        bar.set_position(sim.steps_done());
        let t_out = Instant::now();
        interrupted = stop.load(Ordering::Relaxed);
        // the end of the run, or a stop, between output times gets a frame and a status
        // row of its own, written after the checkpoint: a run continued from it drops
        // them (as a run that never stopped has none there) and the checkpoint holds the
        // state before the frame resets the walls' heat-flux tallies
        let closing = sim.steps_done() == total_steps || interrupted;
        let (frame, status, checkpoint) = (
            sim.steps_done() % frame_every == 0,
            sim.steps_done() % status_every == 0,
            sim.steps_done() % checkpoint_every == 0 || closing,
        );
        if frame || status || checkpoint {
            // what is written holds only the particles in the domain
            sim.drop_retired();
        }
        if frame {
            frames.write(&sim)?;
            sim.frame_written();
        }
        if status {
            write_status(&sim, &mut out)?;
        }
        if checkpoint {
            save(&dir, scene, &sim, &mut frames, &mut out)?;
            saved_at = Some(sim.steps_done());
        }
        if closing && !frame {
            frames.write(&sim)?;
            sim.frame_written();
        }
        if closing && !status {
            write_status(&sim, &mut out)?;
        }
        output_time += t_out.elapsed();
        if interrupted {
            break;
        }
    }
    bar.finish_and_clear();
    // a finished or interrupted run can be continued from where it stopped; after a
    // failure the last good checkpoint stays
    if failure.is_none() && saved_at != Some(sim.steps_done()) {
        sim.drop_retired();
        save(&dir, scene, &sim, &mut frames, &mut out)?;
    }
    // whatever happened, close the files so every finished frame and row stays readable
    frames.finish(&out.names, &out.rows)?;
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(RunSummary {
        steps: sim.steps_done() - step0,
        time: sim.time(),
        wall_seconds: start.elapsed().as_secs_f64(),
        particles: sim.particles().len(),
        removed: sim.removed().iter().filter(|r| !r.broken).count(),
        interrupted,
        directory: dir,
        stage_times: sim.stage_times(),
        builds: sim.neighbor_list().builds - builds0,
        output_seconds: output_time.as_secs_f64(),
    })
}

/// Open a run's output directory at its checkpoint: the state, the HDF5 file with the
/// frames after the checkpoint dropped, the CSV files cut back to their checkpoint lengths.
fn resume(scene: &Scene, dir: &std::path::Path) -> Result<(Simulation, Frames, Rows)> {
    let restart = |reason| Error::Restart {
        dir: dir.to_path_buf(),
        reason,
    };
    let ck = checkpoint::read(dir).map_err(|e| restart(RestartError::Read(e)))?;
    let earlier = crate::case::parse_case(&ck.case_text, &scene.case.path)
        .map_err(|e| restart(RestartError::CaseUnparsable(Box::new(e))))?;
    let mut a = earlier.file.clone();
    a.simulation.end_time = scene.case.file.simulation.end_time;
    if format!("{a:?}") != format!("{:?}", scene.case.file) {
        let first = crate::case::first_difference(
            &ck.case_text,
            &scene.case.text,
            &["simulation.end_time"],
        );
        return Err(restart(RestartError::CaseChanged { first }));
    }
    let out = Rows::resume(dir, scene, &ck)?;
    let writer = crate::output::ResultWriter::append(dir, ck.next_frame)?;
    let frames = Frames {
        writer,
        last_time: ck.last_frame_time,
    };
    let sim = Simulation::from_state(scene, ck.sim).map_err(|m| restart(RestartError::State(m)))?;
    Ok((sim, frames, out))
}

/// HDF5 frames of a running simulation.
pub struct Frames {
    writer: crate::output::ResultWriter,
    last_time: f64,
}

impl Frames {
    pub fn create(
        dir: &std::path::Path,
        case_text: &str,
        sim: &Simulation,
        overwrite: bool,
    ) -> Result<Self> {
        let verts: Vec<Vec<[f64; 3]>> = sim
            .meshes()
            .iter()
            .map(|m| m.ref_vertices.iter().map(|v| [v.x, v.y, v.z]).collect())
            .collect();
        let geoms: Vec<crate::output::WallGeometry> = sim
            .meshes()
            .iter()
            .zip(&verts)
            .map(|(m, v)| crate::output::WallGeometry {
                id: &m.id,
                vertices: v,
                triangles: &m.triangles,
            })
            .collect();
        let writer = crate::output::ResultWriter::create(dir, case_text, &geoms, overwrite)?;
        Ok(Frames {
            writer,
            last_time: 0.0,
        })
    }

    /// Write the current state as a frame; the heat flux is the energy received since the
    /// previous frame over the triangle area and the elapsed time (the caller then tells
    /// the simulation, [`Simulation::frame_written`]).
    pub fn write(&mut self, sim: &Simulation) -> Result<()> {
        let p = sim.particles();
        let arr = |v: &[crate::laws::V3]| -> Vec<[f64; 3]> {
            v.iter().map(|x| [x.x, x.y, x.z]).collect()
        };
        let (x, v, w) = (arr(&p.x), arr(&p.v), arr(&p.omega));
        let frame = crate::output::ParticleFrame {
            ids: &p.id,
            position: &x,
            velocity: &v,
            omega: &w,
            radius: &p.radius,
            temperature: p.thermal.as_ref().map(|t| &t.temperature[..]),
            surface_heating: p.heating.as_deref(),
            removed_mass_attrition: p.attrition.as_deref(),
            compaction: p.compaction.as_deref(),
            breakage: p.breakage.as_deref(),
        };
        let elapsed = sim.time() - self.last_time;
        struct WallData {
            vertices: Vec<[f64; 3]>,
            temperature: Vec<f64>,
            heat: Vec<[f64; 3]>,
            conduction: Vec<f64>,
            flux: Vec<f64>,
        }
        let data: Vec<WallData> = sim
            .meshes()
            .iter()
            .filter(|m| !m.removed)
            .map(|m| {
                let nt = m.triangle_count();
                let vertices = m.current_vertices();
                match m.thermal.as_ref() {
                    Some(th) => {
                        let flux = th
                            .since_frame
                            .iter()
                            .zip(&m.topo.area)
                            .map(|(e, a)| {
                                if elapsed > 0.0 && *a > 0.0 {
                                    e / (a * elapsed)
                                } else {
                                    0.0
                                }
                            })
                            .collect();
                        WallData {
                            vertices,
                            temperature: th.temperature.clone(),
                            heat: th.heat_received.clone(),
                            conduction: th.conduction.clone(),
                            flux,
                        }
                    }
                    None => WallData {
                        vertices,
                        temperature: vec![f64::NAN; nt],
                        heat: vec![[0.0; 3]; nt],
                        conduction: vec![0.0; nt],
                        flux: vec![0.0; nt],
                    },
                }
            })
            .collect();
        // the normal load of the step that led to this frame (zero before the first step)
        let walls: Vec<crate::output::WallFrame> = sim
            .meshes()
            .iter()
            .zip(&sim.loads().meshes)
            .filter(|(m, _)| !m.removed)
            .zip(&data)
            .map(|((m, l), d)| crate::output::WallFrame {
                id: &m.id,
                vertices: &d.vertices,
                temperature: &d.temperature,
                heat_received: &d.heat,
                conduction: &d.conduction,
                heat_flux: &d.flux,
                normal_load: &l.triangle,
            })
            .collect();
        self.writer
            .write_frame(sim.time(), sim.steps_done(), &frame, &walls)?;
        self.last_time = sim.time();
        Ok(())
    }

    pub fn finish(mut self, names: &[String], rows: &[Vec<f64>]) -> Result<()> {
        let units: Vec<&str> = names
            .iter()
            .map(|n| crate::output::csv::unit_of(n))
            .collect();
        self.writer.write_status(names, &units, rows)?;
        Ok(self.writer.finish()?)
    }
}
