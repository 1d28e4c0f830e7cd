//! The library's error type. Every message names the file, the key and the rule, or, for a
//! stopped run, the particle, the step and what went wrong.

use crate::case::CaseError;
use crate::mesh::import::MeshError;
use crate::output::checkpoint::CheckpointError;
use crate::output::OutputError;
use std::path::PathBuf;

/// The library's error: a case, mesh, run, file or output error.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The case file is unreadable or breaks a rule.
    #[error(transparent)]
    Case(#[from] CaseError),
    /// An STL file is unreadable or unusable.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The run stopped: non-finite value, unstable step, tunnelling risk.
    #[error("run stopped at step {step} (t = {time:.6e} s): {message}")]
    Stopped {
        /// Step at which the run stopped.
        step: u64,
        /// Simulated time at which it stopped (s).
        time: f64,
        /// What went wrong, naming the particle or triangle.
        message: String,
    },
    /// A file could not be read or written (`cause` is in the message, not in the error
    /// chain: printed once).
    #[error("{}: {cause}", file.display())]
    Io {
        /// The file concerned.
        file: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The output directory of a run cannot be used.
    #[error("{}: {problem}", dir.display())]
    OutputDir {
        /// The output directory (`[output] directory` or `--output`).
        dir: PathBuf,
        /// Why not.
        problem: OutputDirError,
    },
    /// A CSV output of the run being continued is shorter than the checkpoint recorded:
    /// it was changed after the checkpoint was written.
    #[error("{}: is {have} bytes long, but the checkpoint expects at least {expected}: it was changed after the checkpoint", file.display())]
    OutputShortened {
        /// The CSV file.
        file: PathBuf,
        /// Its length (bytes).
        have: u64,
        /// The length the checkpoint recorded (bytes).
        expected: u64,
    },
    /// A mesh read from `file` was refused by the collision library.
    #[error("{}: {cause}", file.display())]
    WallBuild {
        /// The STL file.
        file: PathBuf,
        /// The mesh and the library's reason.
        cause: crate::mesh::wall::WallBuildError,
    },
    /// Writing or reading `result.h5` (and its XDMF) failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Writing or reading a checkpoint failed.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// A run cannot continue from the checkpoint in the output directory `dir` (the message
    /// names the checkpoint file).
    #[error("cannot continue the run from {}: {reason}", dir.join(crate::output::checkpoint::CHECKPOINT_FILE).display())]
    Restart {
        /// The run's output directory.
        dir: PathBuf,
        /// Why.
        reason: RestartError,
    },
    /// The run cannot go on across the ranks it was started on.
    #[error(transparent)]
    Across(#[from] crate::parallel::step::AcrossError),
    /// The worker threads could not be started (rayon's reason is in the message, not in
    /// the error chain: printed once).
    #[error("a pool of {threads} threads: {cause}")]
    ThreadPool {
        /// The number of threads asked for.
        threads: usize,
        /// rayon's error.
        cause: rayon::ThreadPoolBuildError,
    },
    /// An error of the program driving the engine (the application's study or plots), kept
    /// as its own type so that a caller can downcast it.
    #[error(transparent)]
    Application(Box<dyn std::error::Error + Send + Sync>),
}

/// Why a run cannot continue from its checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum RestartError {
    /// The checkpoint cannot be read.
    #[error(transparent)]
    Read(CheckpointError),
    /// The checkpoint is at or past the case's end.
    #[error("the checkpoint is at t = {time:.6} s (step {step}), the case ends at simulation.end_time = {end_time} s: raise end_time to continue the run")]
    AtEnd {
        /// The checkpoint's simulated time (s).
        time: f64,
        /// The checkpoint's step.
        step: u64,
        /// The case's `simulation.end_time` (s).
        end_time: f64,
    },
    /// The case text stored in the checkpoint does not parse with this version.
    #[error("the case stored in the checkpoint no longer parses: {0}")]
    CaseUnparsable(Box<CaseError>),
    /// The case differs from the stored one in more than `simulation.end_time`.
    #[error("the case differs from the one the checkpoint was written with{}; a restart may change only simulation.end_time", first.as_ref().map(|k| format!(" (first at `{k}`)")).unwrap_or_default())]
    CaseChanged {
        /// The first key that differs, if one was found.
        first: Option<String>,
    },
    /// The stored state does not fit the scene the case builds.
    #[error("{0}")]
    State(crate::sim::StateMismatch),
}

/// Why the output directory of a run cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    /// A file stands where the directory should be.
    #[error("is a file, not a directory: the output directory ([output] directory or --output) must be a directory or not exist yet")]
    NotADirectory,
    /// It holds an earlier run's output and the run was not asked to replace or continue it.
    #[error("holds the output of an earlier run; choose another --output directory, pass --overwrite, or continue it with --restart")]
    EarlierRun,
    /// It could not be created (the operating system's error is in the message).
    #[error("cannot create the output directory: {0}")]
    Create(std::io::Error),
}

impl Error {
    /// An [`Error::Io`] for `file` with the operating system's error `cause`.
    pub fn io(file: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Error::Io {
            file: file.into(),
            cause,
        }
    }

    /// An [`Error::OutputDir`] for the output directory `dir`.
    pub fn output_dir(dir: impl Into<PathBuf>, problem: OutputDirError) -> Self {
        Error::OutputDir {
            dir: dir.into(),
            problem,
        }
    }
}

/// Result with the library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
