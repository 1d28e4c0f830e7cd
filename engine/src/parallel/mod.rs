//! Running across processes (ranks): the spatial decomposition ([`decomp`]: slabs cut by
//! particle count, the ghosts each rank needs, particles migrating with their contact
//! history), what the ranks exchange ([`exchange`]: the build's cut, migration and
//! ghosts, the step's ghost refresh, decomposition-independent sums, the gather to rank 0)
//! over a small communication trait ([`comm::Comm`]: a no-op for one process, threads of
//! one process for tests) and, with the cargo feature `mpi`, the MPI communicator
//! ([`mpi`]).
//!
//! A build without the feature has no MPI code and runs as one rank; so does a
//! `--features mpi` binary started without `mpirun` (MPI's singleton start gives a world of
//! one rank).

pub mod comm;
pub mod decomp;
pub mod exchange;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod step;

/// Where this process stands among the processes of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ranks {
    /// This process's rank, 0 ..= `size − 1`.
    pub rank: usize,
    /// The number of ranks.
    pub size: usize,
}

impl Ranks {
    /// A run of one process.
    pub const SINGLE: Ranks = Ranks { rank: 0, size: 1 };

    /// Whether this process writes the outputs (rank 0).
    pub fn writes(&self) -> bool {
        self.rank == 0
    }
}

impl Default for Ranks {
    fn default() -> Self {
        Ranks::SINGLE
    }
}
