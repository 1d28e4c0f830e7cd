//! The MPI world of a run (feature `mpi`, the `mpi` crate): started once by the
//! application, kept for the whole run (dropping it finalises MPI).
//!
//! MPI is started with `MPI_THREAD_FUNNELED`: rayon's worker threads compute inside each
//! rank, and only the thread that started MPI calls it. The world is the run's
//! [`super::comm::Comm`].

use super::Ranks;
use ::mpi::datatype::{Partition, PartitionMut};
use ::mpi::environment::Universe;
use ::mpi::traits::{Communicator, CommunicatorCollectives};
use ::mpi::{Count, Threading};

/// The MPI world: the universe (finalised when dropped) and this process's place in it.
pub struct World {
    /// Kept alive for the run: MPI is finalised when it is dropped.
    _universe: Universe,
    /// This process's rank and the number of ranks.
    pub ranks: Ranks,
}

impl World {
    /// Start MPI. Under `mpirun -np N` the world has N ranks; a binary started without
    /// `mpirun` gets MPI's singleton world of one rank. `None` if MPI was already started
    /// or does not give the threading level the run needs.
    pub fn init() -> Option<World> {
        let (universe, level) = ::mpi::initialize_with_threading(Threading::Funneled)?;
        if level < Threading::Funneled {
            return None;
        }
        let w = universe.world();
        let ranks = Ranks {
            rank: w.rank() as usize,
            size: w.size() as usize,
        };
        Some(World {
            _universe: universe,
            ranks,
        })
    }
}

/// Why a run cannot start on the ranks `mpirun` gave it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RanksError {
    /// MPI did not start (already started, or without the threading level the run needs).
    #[error("MPI could not be started with MPI_THREAD_FUNNELED (rayon threads compute inside each rank, the main thread alone calls MPI)")]
    Start,
    /// More than one rank: the time step does not yet run across ranks.
    #[error("mpirun started {size} ranks, but this version computes a run on one rank (the decomposition across ranks is not yet part of the time step); run it with `mpirun -np 1` or without mpirun, and use --threads for the cores of one machine")]
    Several {
        /// The ranks started.
        size: usize,
        /// This process's rank (rank 0 reports the error, the others only stop).
        rank: usize,
    },
}

/// The MPI world of a `run`: one rank (under `mpirun -np 1`, or started without mpirun);
/// more ranks are refused with [`RanksError::Several`].
pub fn start_run() -> Result<World, RanksError> {
    let w = World::init().ok_or(RanksError::Start)?;
    if w.ranks.size > 1 {
        return Err(RanksError::Several {
            size: w.ranks.size,
            rank: w.ranks.rank,
        });
    }
    Ok(w)
}

impl super::comm::Comm for World {
    fn ranks(&self) -> Ranks {
        self.ranks
    }

    /// `MPI_Alltoall` of the byte counts, then `MPI_Alltoallv` of the bytes.
    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let send_counts = counts(&out);
        let mut recv_counts: Vec<Count> = vec![0; self.ranks.size];
        w.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        let send = out.concat();
        let mut recv = vec![0u8; total(&recv_counts)];
        let (sd, rd) = (offsets(&send_counts), offsets(&recv_counts));
        {
            let s = Partition::new(&send[..], &send_counts[..], &sd[..]);
            let mut r = PartitionMut::new(&mut recv[..], &recv_counts[..], &rd[..]);
            w.all_to_all_varcount_into(&s, &mut r);
        }
        split(&recv, &recv_counts)
    }

    /// `MPI_Allgather` of the byte counts, then `MPI_Allgatherv` of the bytes.
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let n = Count::try_from(mine.len()).expect("a message under 2 GiB");
        let mut recv_counts: Vec<Count> = vec![0; self.ranks.size];
        w.all_gather_into(&n, &mut recv_counts[..]);
        let mut recv = vec![0u8; total(&recv_counts)];
        let rd = offsets(&recv_counts);
        {
            let mut r = PartitionMut::new(&mut recv[..], &recv_counts[..], &rd[..]);
            w.all_gather_varcount_into(&mine[..], &mut r);
        }
        split(&recv, &recv_counts)
    }
}

/// The byte count of each buffer, as MPI counts them.
fn counts(b: &[Vec<u8>]) -> Vec<Count> {
    b.iter()
        .map(|b| Count::try_from(b.len()).expect("a message under 2 GiB"))
        .collect()
}

fn total(c: &[Count]) -> usize {
    c.iter().map(|&c| c as usize).sum()
}

/// Where each buffer starts in the concatenation.
fn offsets(c: &[Count]) -> Vec<Count> {
    c.iter()
        .scan(0, |at, &n| {
            let o = *at;
            *at += n;
            Some(o)
        })
        .collect()
}

/// The concatenation cut back into its buffers.
fn split(all: &[u8], c: &[Count]) -> Vec<Vec<u8>> {
    let mut at = 0;
    c.iter()
        .map(|&n| {
            let b = all[at..at + n as usize].to_vec();
            at += n as usize;
            b
        })
        .collect()
}
