//! `thermogran study`: what the numerical settings cost and what they buy.
//!
//! * [`accuracy`] sweeps the time step (fractions 0.02–0.4 of the Rayleigh time, and
//!   `auto`), the normal model (hertz, hooke) and the neighbour skin over scenes with
//!   independent references (see [`scenes`]) and writes `accuracy.md` (the findings and
//!   the tables per family), `accuracy_runs.csv` (every run) and `accuracy.png` (error
//!   against cost, log–log).
//! * [`effects`] times the 10,000-sphere settling scene of `thermogran bench` with each
//!   thermal effect switched on in turn (1 thread) and writes `effects.md`.
//!
//! Every run goes through the public path (case text → validation → scene →
//! [`Simulation`](crate::sim::Simulation)) and runs on one thread; the cost of a point is
//! the wall time of its step loop.

pub mod effects;
pub mod measure;
pub mod plot;
pub mod report;
pub mod scenes;
pub mod series;
pub mod setting;

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// What can go wrong in the study itself (beyond the engine's errors). A cause from another
/// library is in the message, not in the error chain, so that it is printed once.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A scene's case text (built by the study) does not parse as TOML.
    #[error("study: the {what} case does not parse: {cause}")]
    CaseText {
        what: String,
        cause: toml::de::Error,
    },
    /// A scenario's case could not be written as TOML.
    #[error("study: writing the case of {label}: {cause}")]
    CaseWrite {
        label: String,
        cause: toml::ser::Error,
    },
    /// The measured impact did not start or end within the run.
    #[error("the contact did not {which} by t = {time:.3e} s")]
    ContactIncomplete { which: &'static str, time: f64 },
    /// Too few spheres left the hopper for the discharge rate.
    #[error(
        "only {left} of {count} spheres left the hopper by t = {end} s (the rate needs {need})"
    )]
    HopperTooSlow {
        left: usize,
        count: usize,
        end: f64,
        need: usize,
    },
    /// The plot could not be drawn or written.
    #[error("{}", file.display())]
    Plot {
        file: PathBuf,
        #[source]
        cause: crate::post::DrawError,
    },
}

impl From<StudyError> for Error {
    fn from(e: StudyError) -> Self {
        Error::Application(Box::new(e))
    }
}
use std::time::Instant;

/// `thermogran study …`
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    pub what: StudyCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum StudyCommand {
    /// Error against cost of the time step, normal model and skin: DIR/accuracy.md, .png and
    /// DIR/accuracy_runs.csv.
    Accuracy {
        /// A much smaller subset (under a minute), e.g. for a test.
        #[arg(long)]
        quick: bool,
        /// Directory for accuracy.md, accuracy_runs.csv and accuracy.png.
        #[arg(short = 'o', long = "output", default_value = "docs")]
        output: PathBuf,
    },
    /// Particle-steps/s of the bench scene with each thermal effect: DIR/effects.md.
    Effects {
        #[arg(long, default_value_t = 10000)]
        particles: usize,
        /// Steps to time (after settling).
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        #[arg(short = 'o', long = "output", default_value = "docs")]
        output: PathBuf,
    },
}

/// Run a `study` command; returns the lines to print.
pub fn run(args: &StudyArgs) -> Result<Vec<String>> {
    match &args.what {
        StudyCommand::Accuracy { quick, output } => {
            let r = accuracy(&AccuracyOptions {
                quick: *quick,
                output: output.clone(),
                progress: true,
            })?;
            Ok(vec![format!(
                "wrote {}, {} and {} ({} runs in {:.1} s)",
                r.markdown.display(),
                r.runs.display(),
                r.plot.display(),
                r.records.len(),
                r.seconds
            )])
        }
        StudyCommand::Effects {
            particles,
            steps,
            output,
        } => {
            let path = effects::effects(*particles, *steps, output)?;
            Ok(vec![format!("wrote {}", path.display())])
        }
    }
}

#[derive(Debug, Clone)]
pub struct AccuracyOptions {
    pub quick: bool,
    pub output: PathBuf,
    /// One line per run on stderr.
    pub progress: bool,
}

/// What [`accuracy`] measured and wrote.
#[derive(Debug, Clone)]
pub struct AccuracyReport {
    pub records: Vec<measure::Record>,
    pub series: Vec<series::Series>,
    /// Wall time of the whole study (s).
    pub seconds: f64,
    pub markdown: PathBuf,
    /// Every run, one row per run and quantity ([`report::runs_csv`]).
    pub runs: PathBuf,
    pub plot: PathBuf,
}

impl AccuracyReport {
    /// The series of `quantity` for `normal` in `sweep`.
    pub fn series(
        &self,
        quantity: &str,
        normal: setting::Normal,
        sweep: series::Sweep,
    ) -> Option<&series::Series> {
        self.series
            .iter()
            .find(|s| s.quantity == quantity && s.normal == normal && s.sweep == sweep)
    }
}

/// A scratch directory removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(what: &str) -> Result<Self> {
        static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let d = std::env::temp_dir().join(format!(
            "thermogran-study-{what}-{}-{n}",
            std::process::id()
        ));
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        Ok(Scratch(d))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Run `f` on a rayon pool of one thread (the study's cost is per core).
fn one_thread<T: Send>(f: impl FnOnce() -> Result<T> + Send) -> Result<T> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|cause| Error::ThreadPool { threads: 1, cause })?
        .install(f)
}

/// 1-minute load average of the machine, if known (the study's timings are shared).
fn load_average() -> Option<f64> {
    std::fs::read_to_string("/proc/loadavg")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// The accuracy study: run every scenario at every setting, write the report and the plot.
pub fn accuracy(opts: &AccuracyOptions) -> Result<AccuracyReport> {
    let start = Instant::now();
    let load_start = load_average();
    let plan = scenes::Plan { quick: opts.quick };
    let scratch = Scratch::new("accuracy")?;
    let scenarios = scenes::scenarios(&plan, &scratch.0)?;
    let total: usize = scenarios.iter().map(|s| s.settings.len()).sum();
    let mut records = Vec::with_capacity(total);
    one_thread(|| {
        for s in &scenarios {
            let base = measure::base(s)?;
            for setting in &s.settings {
                let r = measure::run(s, setting, &base)?;
                if opts.progress {
                    eprintln!(
                        "[{}/{total}] {} | {} {} skin {} seed {}: dt {:.3e} s, {:.2} s{}",
                        records.len() + 1,
                        s.label,
                        setting.normal.name(),
                        setting.dt,
                        setting.skin,
                        setting.seed,
                        r.dt,
                        r.cost.seconds,
                        r.failure
                            .as_ref()
                            .map(|f| format!(" FAILED: {f}"))
                            .unwrap_or_default()
                    );
                }
                records.push(r);
            }
        }
        Ok(())
    })?;
    series::fill_references(&mut records);
    let series = series::build(&records);
    let floors = series::seed_floors(&records);
    std::fs::create_dir_all(&opts.output).map_err(|e| Error::io(&opts.output, e))?;
    let plot = opts.output.join("accuracy.png");
    plot::render(&series, &floors, &series::skin_costs(&records), &plot)?;
    let markdown = opts.output.join("accuracy.md");
    let runs = opts.output.join("accuracy_runs.csv");
    let seconds = start.elapsed().as_secs_f64();
    let ctx = report::Context {
        quick: opts.quick,
        seconds,
        load: (load_start, load_average()),
        plot_file: file_name(&plot),
        runs_file: file_name(&runs),
    };
    let text = report::markdown(&records, &series, &floors, &ctx);
    std::fs::write(&markdown, text).map_err(|e| Error::io(&markdown, e))?;
    std::fs::write(&runs, report::runs_csv(&records)).map_err(|e| Error::io(&runs, e))?;
    Ok(AccuracyReport {
        records,
        series,
        seconds,
        markdown,
        runs,
        plot,
    })
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default()
}
