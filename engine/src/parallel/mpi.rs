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

impl World {
    /// End every rank of the run now with the status `code` (`MPI_Abort`): after an error
    /// that this rank alone found ([`super::step::AcrossError::unshared`]), which the other
    /// ranks, waiting at their next collective call, would otherwise wait for forever.
    pub fn abort(&self, code: i32) -> ! {
        self._universe.world().abort(code)
    }
}

/// Why a run cannot start on the ranks `mpirun` gave it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RanksError {
    /// MPI did not start (already started, or without the threading level the run needs).
    #[error("MPI could not be started with MPI_THREAD_FUNNELED (rayon threads compute inside each rank, the thread that started MPI alone calls it)")]
    Start,
}

/// The MPI world of a `run`: the ranks `mpirun -np N` started (one without mpirun). Every
/// rank runs the step; a rank count the domain cannot be cut into is refused when the
/// scene is set up ([`super::decomp::DecompError`], naming the rule). Call it from the
/// thread that then drives the run (it alone calls MPI).
pub fn start_run() -> Result<World, RanksError> {
    World::init().ok_or(RanksError::Start)
}

impl super::comm::Comm for World {
    fn ranks(&self) -> Ranks {
        self.ranks
    }

    /// `MPI_Alltoall` of the byte counts, then `MPI_Alltoallv` of the bytes.
    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let send_counts = counts(out.iter().map(Vec::len));
        let mut recv_counts: Vec<Count> = vec![0; self.ranks.size];
        w.all_to_all_into(&send_counts[..], &mut recv_counts[..]);
        self.all_to_all(out, &send_counts, &recv_counts)
    }

    /// `MPI_Alltoallv` of the bytes, the counts known.
    fn exchange_sized(&self, out: Vec<Vec<u8>>, recv: &[usize]) -> Vec<Vec<u8>> {
        let send_counts = counts(out.iter().map(Vec::len));
        self.all_to_all(out, &send_counts, &counts(recv.iter().copied()))
    }

    /// `MPI_Allgather` of the bytes, every rank's as long.
    fn all_gather_sized(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let n = mine.len();
        if n == 0 {
            return vec![Vec::new(); self.ranks.size];
        }
        let mut recv = zeros(n * self.ranks.size);
        w.all_gather_into(&mine[..], &mut recv[..]);
        recv.chunks_exact(n).map(<[u8]>::to_vec).collect()
    }

    /// `MPI_Allgather` of the byte counts, then `MPI_Allgatherv` of the bytes.
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let n = counts([mine.len()])[0];
        let mut recv_counts: Vec<Count> = vec![0; self.ranks.size];
        w.all_gather_into(&n, &mut recv_counts[..]);
        let send = if mine.capacity() == 0 {
            allocated(0)
        } else {
            mine
        };
        let rd = offsets(&recv_counts);
        let mut recv = zeros(total(&recv_counts));
        {
            let mut r = PartitionMut::new(&mut recv[..], &recv_counts[..], &rd[..]);
            w.all_gather_varcount_into(&send[..], &mut r);
        }
        split(&recv, &recv_counts)
    }
}

impl World {
    /// `MPI_Alltoallv` of the buffers `out` of `send_counts` bytes, `recv_counts` bytes
    /// from each rank.
    fn all_to_all(
        &self,
        out: Vec<Vec<u8>>,
        send_counts: &[Count],
        recv_counts: &[Count],
    ) -> Vec<Vec<u8>> {
        let w = self._universe.world();
        let mut send = allocated(total(send_counts));
        for b in &out {
            send.extend_from_slice(b);
        }
        let (sd, rd) = (offsets(send_counts), offsets(recv_counts));
        let mut recv = zeros(total(recv_counts));
        {
            let s = Partition::new(&send[..], send_counts, &sd[..]);
            let mut r = PartitionMut::new(&mut recv[..], recv_counts, &rd[..]);
            w.all_to_all_varcount_into(&s, &mut r);
        }
        split(&recv, recv_counts)
    }
}

/// The byte counts of buffers, as MPI counts them (a rank's messages of one call are
/// limited to 2 GiB in all).
fn counts(lens: impl IntoIterator<Item = usize>) -> Vec<Count> {
    lens.into_iter()
        .map(|n| Count::try_from(n).expect("a message under 2 GiB"))
        .collect()
}

/// The sum of counts, which must itself be a count (the last displacement is one).
fn total(c: &[Count]) -> usize {
    let t = c.iter().try_fold(0 as Count, |a, &n| a.checked_add(n));
    t.expect("the messages of one call under 2 GiB in all") as usize
}

/// An empty buffer with room for `n` bytes and at least one: the pointer MPI is given is
/// then that of an allocation. An empty `Vec<u8>` that never allocated points at address
/// 1, which is OpenMPI's `MPI_IN_PLACE`: passed as a send or receive buffer of no bytes it
/// is taken for "in place" (`MPI_Alltoallv` refuses it with `MPI_ERR_ARG`,
/// `MPI_Allgatherv` would read the receive buffer instead).
fn allocated(n: usize) -> Vec<u8> {
    Vec::with_capacity(n + 1)
}

/// `n` zero bytes in an [`allocated`] buffer.
fn zeros(n: usize) -> Vec<u8> {
    let mut v = allocated(n);
    v.resize(n, 0);
    v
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
