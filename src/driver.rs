//! Running a case end to end: the step loop, status lines (progress bar with ETA on a
//! terminal, plain lines otherwise), `status.csv`, `probes.csv`, `removed.csv`, and a clean
//! stop on Ctrl-C after the current step.
//!
//! On several ranks ([`run_on`] with the MPI world as the [`Comm`]) every rank runs the
//! step; rank 0 alone writes the outputs and the checkpoint, in the files and layout of one
//! process, from what each output needs of all ranks: a status row the quantities summed
//! over them ([`Simulation::quantity_on`]) with the probes and the newly removed particles
//! ([`Simulation::status_on`]), a frame the particle fields it writes
//! ([`Simulation::frame_on`]), a checkpoint the whole state ([`Simulation::state_on`]),
//! which also serves the frame and the status row of its step. An error on any rank (a
//! failed step, a file rank 0 cannot write) fails every rank at the same point.

use crate::error::{Error, OutputDirError, RestartError, Result};
use crate::output::checkpoint::{self, Checkpoint, CheckpointRef};
use crate::output::csv::{fmt_row, probe_rows, probes_header, CsvOut};
use crate::parallel::comm::{all_f64, any, Comm, Single, Tally};
use crate::parallel::step::AcrossError;
use crate::particles::Particles;
use crate::setup::Scene;
use crate::sim::{Removed, SimState, Simulation};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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
    /// The particles in the domain at the end on each rank, in rank order (one count on
    /// one process): the balance of the decomposition.
    pub rank_particles: Vec<usize>,
}

impl RunSummary {
    pub fn particle_steps_per_second(&self, mean_particles: f64) -> f64 {
        mean_particles * self.steps as f64 / self.wall_seconds
    }
}

/// The CSV outputs of a run and the status series, written together at every status time.
struct Rows {
    status: CsvOut,
    probes: Option<CsvOut>,
    removed: CsvOut,
    /// Status rows so far (the HDF5 status series).
    rows: Vec<Vec<f64>>,
    /// Removed particles already in `removed.csv`.
    written_removed: usize,
}

/// An output interval in steps (at least one).
fn steps_of(interval: f64, dt: f64) -> u64 {
    ((interval / dt).round() as u64).max(1)
}

/// The mass of the particles `removed` (in step order) that left the domain since the
/// previous status row over the time since it (kg/s; 0 at the first row), at step `s` of
/// `dt` (s). Status rows fall every `every` steps, and at the end or a stop between them
/// (a row a restart drops): the previous row is the last step of the grid before this one.
fn mass_flow_rate(removed: &[Removed], s: u64, dt: f64, every: u64) -> f64 {
    if s == 0 {
        return 0.0;
    }
    let prev = if s.is_multiple_of(every) {
        s - every
    } else {
        s / every * every
    };
    let mass: f64 = removed
        .iter()
        .rev()
        .take_while(|r| r.step > prev)
        .filter(|r| !r.broken)
        .map(|r| r.mass)
        .sum();
    mass / ((s - prev) as f64 * dt)
}

impl Rows {
    const REMOVED_HEADER: &'static str = "time,step,id,x,y,z,vx,vy,vz,mass,broken";

    fn create(dir: &Path, scene: &Scene, sim: &Simulation) -> Result<Rows> {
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
            status: CsvOut::create(&dir.join("status.csv"), &scene.output.status.join(","))?,
            probes,
            removed: CsvOut::create(&dir.join("removed.csv"), Self::REMOVED_HEADER)?,
            rows: Vec::new(),
            written_removed: 0,
        })
    }

    /// Continue the files of a checkpointed run, cut back to their checkpoint lengths.
    fn resume(dir: &Path, scene: &Scene, ck: &Checkpoint) -> Result<Rows> {
        let [ls, lp, lr] = ck.csv_len;
        Ok(Rows {
            status: CsvOut::append(&dir.join("status.csv"), ls)?,
            probes: if scene.output.probes.is_empty() {
                None
            } else {
                Some(CsvOut::append(&dir.join("probes.csv"), lp)?)
            },
            removed: CsvOut::append(&dir.join("removed.csv"), lr)?,
            rows: ck.rows.clone(),
            written_removed: ck.written_removed,
        })
    }

    /// Write the status row `row` of the quantities `names`, the rows of the probes
    /// `probes` and the particles of `removed` (all removed so far) since the last call.
    fn write(
        &mut self,
        names: &[String],
        row: Vec<f64>,
        probes: &[String],
        removed: &[Removed],
    ) -> Result<()> {
        self.status.line(&fmt_row(names, &row))?;
        self.rows.push(row);
        if let Some(pr) = self.probes.as_mut() {
            for r in probes {
                pr.line(r)?;
            }
        }
        for r in &removed[self.written_removed..] {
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
        self.written_removed = removed.len();
        Ok(())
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

/// Rank 0's output files: the HDF5 frames and the CSV rows.
struct Files {
    frames: Frames,
    rows: Rows,
}

impl Files {
    /// Write a checkpoint of the state `st`; everything it points to (the HDF5 frames,
    /// the CSV rows) goes to stable storage first.
    fn save(&mut self, dir: &Path, scene: &Scene, st: &SimState) -> Result<()> {
        self.frames.writer.sync()?;
        let csv_len = self.rows.sync()?;
        let ck = CheckpointRef {
            version: env!("CARGO_PKG_VERSION"),
            case_text: &scene.case.text,
            sim: st,
            next_frame: self.frames.writer.next_frame(),
            last_frame_time: self.frames.last_time,
            rows: &self.rows.rows,
            csv_len,
            written_removed: self.rows.written_removed,
        };
        Ok(checkpoint::write_parts(dir, &ck)?)
    }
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

/// `r` on one rank; across ranks the same outcome on every rank (each calls it at the same
/// point): an error of any rank fails all of them, the failing ranks with their own error,
/// the others with the first failing rank's message ([`AcrossError::OnRank`]).
fn agree<T>(c: &dyn Comm, r: Result<T>) -> Result<T> {
    if c.ranks().size == 1 {
        return r;
    }
    let mine = match &r {
        Ok(_) => Vec::new(),
        Err(e) => [b"!".as_slice(), e.to_string().as_bytes()].concat(),
    };
    let all = c.all_gather(mine);
    let v = r?;
    match all.iter().position(|m| !m.is_empty()) {
        None => Ok(v),
        Some(rank) => Err(AcrossError::OnRank {
            rank,
            message: String::from_utf8_lossy(&all[rank][1..]).into_owned(),
        }
        .into()),
    }
}

/// `f` on rank 0 (`None` on the others), its outcome agreed by all ranks ([`agree`]).
fn on_rank_zero<T>(c: &dyn Comm, f: impl FnOnce() -> Result<T>) -> Result<Option<T>> {
    let r = if c.ranks().rank == 0 {
        f().map(Some)
    } else {
        Ok(None)
    };
    agree(c, r)
}

/// The sum of `mine` over the ranks (`mine` on one rank), on every rank.
fn sum_on(c: &dyn Comm, mine: f64) -> f64 {
    if c.ranks().size == 1 {
        return mine;
    }
    all_f64(c, &[mine]).iter().map(|v| v[0]).sum()
}

/// Every rank's count `mine`, in rank order (`[mine]` on one rank), on every rank.
fn rank_counts(c: &dyn Comm, mine: usize) -> Vec<usize> {
    if c.ranks().size == 1 {
        return vec![mine];
    }
    all_f64(c, &[mine as f64])
        .iter()
        .map(|v| v[0] as usize)
        .collect()
}

/// The whole state of a run on several ranks, gathered once for a checkpoint and used by
/// the frame and the status row of the same step: rank 0's (`None` on the others).
type Whole = Option<SimState>;

/// The output intervals of a run, in steps, and its last step.
struct Plan {
    frame_every: u64,
    status_every: u64,
    checkpoint_every: u64,
    total_steps: u64,
}

impl Plan {
    fn of(scene: &Scene, dt: f64) -> Plan {
        let frame_every = steps_of(scene.output.every, dt);
        Plan {
            frame_every,
            status_every: steps_of(scene.output.status_every, dt),
            checkpoint_every: scene
                .output
                .checkpoint_every
                .map(|c| steps_of(c, dt))
                .unwrap_or(frame_every),
            total_steps: (scene.end_time / dt).round() as u64,
        }
    }

    /// The step to advance to from step `s`: the next output or the end, at most
    /// [`POLL_STEPS`] on (one step when a stop is asked), to see an interrupt soon.
    fn next_stop(&self, s: u64, stopping: bool) -> u64 {
        let next = |every: u64| (s / every + 1) * every;
        let poll = if stopping { 1 } else { POLL_STEPS };
        next(self.frame_every)
            .min(next(self.status_every))
            .min(next(self.checkpoint_every))
            .min(self.total_steps)
            .min(s + poll)
    }
}

/// What a run shows on rank 0: a progress bar on a terminal, else a line per status row;
/// nothing with `--quiet` nor on the other ranks.
struct Progress {
    bar: ProgressBar,
    terminal: bool,
    lines: bool,
}

impl Progress {
    fn new(c: &dyn Comm, opts: &RunOptions, total_steps: u64, first: u64) -> Progress {
        let shown = c.ranks().rank == 0 && !opts.quiet;
        let terminal = shown && std::io::stderr().is_terminal();
        Progress {
            bar: if terminal {
                progress_bar(total_steps, first)
            } else {
                ProgressBar::hidden()
            },
            terminal,
            lines: shown && !terminal,
        }
    }

    /// A status row `row` of the quantities `names`, with `particles` in the domain.
    fn show(&self, names: &[String], row: &[f64], particles: usize) {
        if self.terminal {
            self.bar.set_message(format!("{particles} particles"));
        } else if self.lines {
            let line = names
                .iter()
                .zip(row)
                .map(|(n, v)| format!("{n}={}", crate::output::csv::fmt_terminal(n, *v)))
                .collect::<Vec<_>>()
                .join(" ");
            eprintln!("{line}");
        }
    }
}

/// A progress bar of `total_steps` from step `first`, with the ETA of [`eta_seconds`].
fn progress_bar(total_steps: u64, first: u64) -> ProgressBar {
    let b = ProgressBar::with_draw_target(Some(total_steps), ProgressDrawTarget::stderr());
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
}

/// Run a scene to its end time, writing the outputs into the output directory.
pub fn run(scene: &Scene, opts: &RunOptions, stop: Arc<AtomicBool>) -> Result<RunSummary> {
    run_on(&Single, scene, opts, stop)
}

/// The environment variable that makes a run on ranks print, per rank at its end, the
/// calls it made to the other ranks, their bytes and the time spent in them (per step),
/// and its own stage times: a profile of the communication and of the balance of work.
pub const COMM_TIMES_VAR: &str = "THERMOGRAN_COMM_TIMES";

/// [`run`] on this rank of `c`: every rank calls it with the same scene and options; rank
/// 0 writes the outputs and the progress. The summary's counts are the whole run's, its
/// stage times this rank's. With [`COMM_TIMES_VAR`] set, on several ranks, each rank
/// prints its calls to the others at the end (on stderr).
pub fn run_on(
    c: &dyn Comm,
    scene: &Scene,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary> {
    if c.ranks().size == 1 || std::env::var_os(COMM_TIMES_VAR).is_none() {
        return run_ranks(c, scene, opts, stop);
    }
    let t = Tally::new(c);
    let r = run_ranks(&t, scene, opts, stop);
    let steps = r.as_ref().map_or(0, |s| s.steps).max(1) as f64;
    let mut line = format!("rank {}: per step of {steps}:", c.ranks().rank);
    for (name, k) in Tally::NAMES.iter().zip(t.kinds()) {
        line.push_str(&format!(
            " {name} {:.2} calls, {:.0} B sent, {:.0} B received, {:.1} µs;",
            k.calls as f64 / steps,
            k.sent as f64 / steps,
            k.received as f64 / steps,
            k.time.as_secs_f64() * 1e6 / steps
        ));
    }
    if let Ok(sum) = &r {
        let t = &sum.stage_times;
        let st = [t.neighbor, t.walls, t.pairs, t.integrate, t.heat];
        let st: Vec<String> = st
            .iter()
            .map(|d| format!("{:.2}", d.as_secs_f64()))
            .collect();
        line.push_str(&format!(
            " stages (lists, walls, pairs, integration, heat, output) s: {}, {:.2}",
            st.join(", "),
            sum.output_seconds
        ));
    }
    eprintln!("{line}");
    r
}

/// [`run_on`] without the tally.
fn run_ranks(
    c: &dyn Comm,
    scene: &Scene,
    opts: &RunOptions,
    stop: Arc<AtomicBool>,
) -> Result<RunSummary> {
    let dir = opts
        .output
        .clone()
        .unwrap_or_else(|| scene.output.directory.clone());
    on_rank_zero(c, || {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::output_dir(&dir, OutputDirError::NotADirectory));
        }
        Ok(())
    })?;
    let (sim, files) = if opts.restart {
        resume(c, scene, &dir)?
    } else {
        start(c, scene, opts, &dir)?
    };
    let plan = Plan::of(scene, sim.dt());
    if opts.restart && sim.steps_done() >= plan.total_steps {
        return Err(Error::Restart {
            dir: dir.to_path_buf(),
            reason: RestartError::AtEnd {
                time: sim.time(),
                step: sim.steps_done(),
                end_time: scene.end_time,
            },
        });
    }
    let particles = sum_on(c, sim.particles().len() as f64) as usize;
    if c.ranks().rank == 0 && !opts.quiet {
        announce(scene, &sim, &plan, particles, opts.restart, &dir);
    }
    let run = Run {
        c,
        scene,
        progress: Progress::new(c, opts, plan.total_steps, sim.steps_done()),
        plan,
        dir,
        last_status: opts.restart.then(|| sim.steps_done()),
        removed_sent: sim.removed().len(),
        removed: if c.ranks().size > 1 && c.ranks().rank == 0 {
            sim.removed().to_vec()
        } else {
            Vec::new()
        },
        sim,
        files,
        saved_at: None,
        output_time: Duration::ZERO,
    };
    run.go(&stop, opts.restart)
}

/// The plan first, on stderr: a run whose step count is far off shows it at once.
fn announce(
    scene: &Scene,
    sim: &Simulation,
    plan: &Plan,
    particles: usize,
    restart: bool,
    dir: &Path,
) {
    eprintln!(
        "{} particles, {} meshes: {} steps of {:.4e} s to t = {} s{}; output in {}",
        particles,
        scene.meshes.len(),
        plan.total_steps - sim.steps_done(),
        sim.dt(),
        scene.end_time,
        if restart {
            format!(" (from the checkpoint at step {})", sim.steps_done())
        } else {
            String::new()
        },
        dir.display()
    );
    if let Some(t) = &scene.timestep.thermal {
        eprintln!(
            "{t}\n  {}",
            crate::setup::timestep::thermal_plan(t, sim.dt())
        );
    }
}

/// A new run: rank 0 readies the output directory (refusing an earlier run's unless
/// `overwrite`, and removing its checkpoint), every rank sets the scene up, rank 0 creates
/// the files.
fn start(
    c: &dyn Comm,
    scene: &Scene,
    opts: &RunOptions,
    dir: &Path,
) -> Result<(Simulation, Option<Files>)> {
    on_rank_zero(c, || {
        if dir.join("status.csv").exists() && !opts.overwrite {
            return Err(Error::output_dir(dir, OutputDirError::EarlierRun));
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| Error::output_dir(dir, OutputDirError::Create(e)))?;
        // a checkpoint of the run being replaced must not be continued later
        let old = dir.join(checkpoint::CHECKPOINT_FILE);
        if old.exists() {
            std::fs::remove_file(&old).map_err(|e| Error::io(&old, e))?;
        }
        Ok(())
    })?;
    let sim = Simulation::new_on(c, scene)?;
    let files = on_rank_zero(c, || {
        Ok(Files {
            frames: Frames::create(dir, &scene.case.text, &sim, opts.overwrite)?,
            rows: Rows::create(dir, scene, &sim)?,
        })
    })?;
    Ok((sim, files))
}

/// A run continued from the checkpoint in its output directory: rank 0 reads it (and
/// opens the HDF5 file with the frames after it dropped, the CSV files cut back to their
/// checkpoint lengths), every rank continues from the state it holds.
fn resume(c: &dyn Comm, scene: &Scene, dir: &Path) -> Result<(Simulation, Option<Files>)> {
    let restart = |reason| Error::Restart {
        dir: dir.to_path_buf(),
        reason,
    };
    let opened = on_rank_zero(c, || {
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
        let rows = Rows::resume(dir, scene, &ck)?;
        let writer = crate::output::ResultWriter::append(dir, ck.next_frame)?;
        let frames = Frames {
            writer,
            last_time: ck.last_frame_time,
        };
        Ok((ck.sim, Files { frames, rows }))
    })?;
    let (st, files) = opened.unzip();
    let sim = Simulation::from_state_on(c, scene, st).map_err(|e| match e {
        Error::Across(AcrossError::State(m)) => restart(RestartError::State(m)),
        e => e,
    })?;
    Ok((sim, files))
}

/// A run under way on this rank.
struct Run<'a> {
    c: &'a dyn Comm,
    scene: &'a Scene,
    dir: PathBuf,
    sim: Simulation,
    /// Rank 0's output files (`None` on the other ranks).
    files: Option<Files>,
    plan: Plan,
    progress: Progress,
    /// The step of the last status row (on every rank: its quantities are summed over
    /// the ranks).
    last_status: Option<u64>,
    /// The step of the last checkpoint.
    saved_at: Option<u64>,
    /// On several ranks: how many of this rank's removed particles went to rank 0 already.
    removed_sent: usize,
    /// On several ranks, rank 0's: the removed particles of all ranks so far, by step, then
    /// id (on one process the simulation's own list).
    removed: Vec<Removed>,
    /// Time spent writing the outputs.
    output_time: Duration,
}

impl Run<'_> {
    /// The steps to the end (or a stop), the outputs on the way, the closing checkpoint
    /// and the files closed; a new run starts with a status row and a frame.
    fn go(mut self, stop: &AtomicBool, restart: bool) -> Result<RunSummary> {
        let start = Instant::now();
        let step0 = self.sim.steps_done();
        let builds0 = if restart {
            self.sim.neighbor_list().builds
        } else {
            0
        };
        if !restart {
            self.status(None)?;
            self.frame(None)?;
        }
        let (interrupted, failure) = self.steps(stop)?;
        self.progress.bar.finish_and_clear();
        // a finished or interrupted run can be continued from where it stopped; after a
        // failure the last good checkpoint stays
        if failure.is_none() && self.saved_at != Some(self.sim.steps_done()) {
            self.sim.drop_retired_on(self.c)?;
            self.save(None)?;
        }
        // whatever happened, close the files so every finished frame and row stays readable
        let names = &self.scene.output.status;
        let closed = match self.files.take() {
            Some(f) => f.frames.finish(names, &f.rows.rows),
            None => Ok(()),
        };
        agree(self.c, closed)?;
        if let Some(e) = failure {
            return Err(e);
        }
        let (c, sim) = (self.c, &self.sim);
        let removed = sim.removed().iter().filter(|r| !r.broken).count();
        Ok(RunSummary {
            steps: sim.steps_done() - step0,
            time: sim.time(),
            wall_seconds: start.elapsed().as_secs_f64(),
            particles: sum_on(c, sim.particles().len() as f64) as usize,
            removed: sum_on(c, removed as f64) as usize,
            interrupted,
            directory: self.dir.clone(),
            stage_times: sim.stage_times(),
            builds: sim.neighbor_list().builds - builds0,
            output_seconds: self.output_time.as_secs_f64(),
            rank_particles: rank_counts(c, sim.particles().len()),
        })
    }

    /// Whether a stop (Ctrl-C) was asked on any rank.
    fn stopping(&self, stop: &AtomicBool) -> bool {
        let mine = stop.load(Ordering::Relaxed);
        if self.c.ranks().size == 1 {
            return mine;
        }
        any(self.c, mine)
    }

    /// The steps to the end, or to the first stop or failure, with the outputs on the
    /// way: whether the run was interrupted, and the step's failure if it failed.
    fn steps(&mut self, stop: &AtomicBool) -> Result<(bool, Option<Error>)> {
        while self.sim.steps_done() < self.plan.total_steps {
            // the steps of one call share their kick sweeps (see `Simulation::advance`)
            let s = self.sim.steps_done();
            let to = self.plan.next_stop(s, self.stopping(stop));
            if let Err(e) = self.sim.advance_on(self.c, to - s) {
                return Ok((false, Some(e)));
            }
            self.progress.bar.set_position(self.sim.steps_done());
            let t_out = Instant::now();
            let interrupted = self.stopping(stop);
            self.outputs(interrupted)?;
            self.output_time += t_out.elapsed();
            if interrupted {
                return Ok((true, None));
            }
        }
        Ok((false, None))
    }

    /// The outputs due at the current step. The end of the run, or a stop, between output
    /// times gets a frame and a status row of its own, written after the checkpoint: a run
    /// continued from it drops them (as a run that never stopped has none there) and the
    /// checkpoint holds the state before the frame resets the walls' heat-flux tallies.
    fn outputs(&mut self, interrupted: bool) -> Result<()> {
        let (s, p) = (self.sim.steps_done(), &self.plan);
        let closing = s == p.total_steps || interrupted;
        let (frame, status, checkpoint) = (
            s.is_multiple_of(p.frame_every),
            s.is_multiple_of(p.status_every),
            s.is_multiple_of(p.checkpoint_every) || closing,
        );
        if frame || status || checkpoint {
            // what is written holds only the particles in the domain
            self.sim.drop_retired_on(self.c)?;
        }
        // on ranks, the checkpoint's whole state serves the frame and the status row
        let mut whole = if checkpoint && self.c.ranks().size > 1 {
            Some(self.sim.state_on(self.c)?)
        } else {
            None
        };
        if frame {
            self.frame(whole.as_ref())?;
        }
        if status {
            self.status(whole.as_ref())?;
        }
        if checkpoint {
            self.save(whole.take())?;
        }
        if closing && !frame {
            self.frame(None)?;
        }
        if closing && !status {
            self.status(None)?;
        }
        Ok(())
    }

    /// Write the current state as a frame (rank 0, from the whole run's particles: on
    /// ranks those of `whole` if it was gathered, else the frame's fields gathered), and
    /// tell the simulation ([`Simulation::frame_written`]).
    fn frame(&mut self, whole: Option<&Whole>) -> Result<()> {
        let (c, sim) = (self.c, &self.sim);
        let written = if c.ranks().size == 1 {
            self.files
                .as_mut()
                .map_or(Ok(()), |f| f.frames.write_particles(sim, sim.particles()))
        } else if let Some(st) = whole {
            match (self.files.as_mut(), st) {
                (Some(f), Some(st)) => f.frames.write_particles(sim, &st.particles),
                _ => Ok(()),
            }
        } else {
            match (self.files.as_mut(), sim.frame_on(c)?) {
                (Some(f), Some(p)) => f.frames.write(sim, &p.frame()),
                _ => Ok(()),
            }
        };
        agree(c, written)?;
        self.sim.frame_written();
        Ok(())
    }

    /// The status row of the current step (once per step): its quantities over all ranks,
    /// written by rank 0 with the probes and the newly removed particles (on ranks from
    /// `whole` if it was gathered), and shown.
    fn status(&mut self, whole: Option<&Whole>) -> Result<()> {
        let (c, sim) = (self.c, &self.sim);
        if self.last_status == Some(sim.steps_done()) {
            return Ok(());
        }
        self.last_status = Some(sim.steps_done());
        let names = &self.scene.output.status;
        let mut row: Vec<f64> = names
            .iter()
            .map(|n| sim.quantity_on(c, n).unwrap_or(f64::NAN))
            .collect();
        let ids = &self.scene.output.probes;
        // the particle count, the probes' rows and the removed particles of the whole run
        // (on ranks, rank 0's; the other ranks write nothing)
        let (count, probes, removed): (usize, Vec<String>, &[Removed]) = if c.ranks().size == 1 {
            let p = sim.particles();
            (p.len(), probe_rows(p, sim.time(), ids), sim.removed())
        } else if let Some(st) = whole {
            // the gathered state holds every removed particle: none is left to send
            self.removed_sent = sim.removed().len();
            match st {
                Some(st) => {
                    self.removed.clone_from(&st.removed);
                    let p = &st.particles;
                    (p.len(), probe_rows(p, sim.time(), ids), &self.removed)
                }
                None => (0, Vec::new(), &self.removed),
            }
        } else {
            let parts = sim.status_on(c, ids, self.removed_sent)?;
            self.removed_sent = sim.removed().len();
            match parts {
                Some(parts) => {
                    self.removed.extend(parts.removed);
                    self.removed.sort_by_key(|r| (r.step, r.id));
                    (parts.particles, parts.probes, &self.removed)
                }
                None => (0, Vec::new(), &self.removed),
            }
        };
        if let Some(i) = names.iter().position(|n| n == "mass_flow_rate") {
            let every = self.plan.status_every;
            row[i] = mass_flow_rate(removed, sim.steps_done(), sim.dt(), every);
        }
        self.progress.show(names, &row, count);
        let written = match self.files.as_mut() {
            Some(f) => f.rows.write(names, row, &probes, removed),
            None => Ok(()),
        };
        agree(c, written)
    }

    /// A checkpoint of the whole run's state, written by rank 0: on ranks `whole` if it
    /// was gathered at this step (with the walls' state of now: a frame since resets
    /// their tallies), else gathered now.
    fn save(&mut self, whole: Option<Whole>) -> Result<()> {
        let (dir, scene) = (&self.dir, self.scene);
        let st = if self.c.ranks().size == 1 {
            // one process: the simulation's own particles, lent, not copied
            let saved = match self.files.as_mut() {
                Some(f) => self.sim.with_state(|st| f.save(dir, scene, st)),
                None => Ok(()),
            };
            return self.saved(saved);
        } else if let Some(st) = whole {
            st.map(|mut st| {
                st.walls = self.sim.wall_states();
                st
            })
        } else {
            self.sim.state_on(self.c)?
        };
        let saved = match (self.files.as_mut(), st) {
            (Some(f), Some(st)) => f.save(dir, scene, &st),
            _ => Ok(()),
        };
        self.saved(saved)
    }

    /// The checkpoint `saved` agreed over the ranks, and its step kept.
    fn saved(&mut self, saved: Result<()>) -> Result<()> {
        agree(self.c, saved)?;
        self.saved_at = Some(self.sim.steps_done());
        Ok(())
    }
}

/// A wall's fields of a frame, owned: its vertices now and, per triangle, its
/// temperature, the heat it received per mode, the heat conducted and the heat flux
/// since the last frame (a mesh without a temperature field: NaN and zeros).
struct WallData {
    vertices: Vec<[f64; 3]>,
    temperature: Vec<f64>,
    heat: Vec<[f64; 3]>,
    conduction: Vec<f64>,
    flux: Vec<f64>,
}

/// The [`WallData`] of the meshes still in the run, `elapsed` seconds after the last frame.
fn wall_data(sim: &Simulation, elapsed: f64) -> Vec<WallData> {
    sim.meshes()
        .iter()
        .filter(|m| !m.removed)
        .map(|m| {
            let nt = m.triangle_count();
            let vertices = m.current_vertices();
            let Some(th) = m.thermal.as_ref() else {
                return WallData {
                    vertices,
                    temperature: vec![f64::NAN; nt],
                    heat: vec![[0.0; 3]; nt],
                    conduction: vec![0.0; nt],
                    flux: vec![0.0; nt],
                };
            };
            // the energy received since the last frame over the area and the time
            let flux = (th.since_frame.iter().zip(&m.topo.area))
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
        })
        .collect()
}

/// HDF5 frames of a running simulation.
pub struct Frames {
    writer: crate::output::ResultWriter,
    last_time: f64,
}

impl Frames {
    pub fn create(dir: &Path, case_text: &str, sim: &Simulation, overwrite: bool) -> Result<Self> {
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

    /// [`Frames::write`] of the particles `p` (the simulation's, or the whole run's
    /// gathered from its ranks).
    pub fn write_particles(&mut self, sim: &Simulation, p: &Particles) -> Result<()> {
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
        self.write(sim, &frame)
    }

    /// Write the current state as a frame, the particles of `frame` with the simulation's
    /// walls; the heat flux is the energy received since the previous frame over the
    /// triangle area and the elapsed time (the caller then tells the simulation,
    /// [`Simulation::frame_written`]).
    pub fn write(
        &mut self,
        sim: &Simulation,
        frame: &crate::output::ParticleFrame<'_>,
    ) -> Result<()> {
        let data = wall_data(sim, sim.time() - self.last_time);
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
            .write_frame(sim.time(), sim.steps_done(), frame, &walls)?;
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
