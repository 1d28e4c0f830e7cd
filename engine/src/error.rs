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
    /// A file could not be read or written.
    #[error("{file}: {message}")]
    Io {
        /// The file concerned.
        file: PathBuf,
        /// What went wrong.
        message: String,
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

impl Error {
    /// An [`Error::Io`] for `file` with the message of `e`.
    pub fn io(file: impl Into<PathBuf>, e: impl std::fmt::Display) -> Self {
        Error::Io {
            file: file.into(),
            message: e.to_string(),
        }
    }
}

/// Result with the library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
