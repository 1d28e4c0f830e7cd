//! The communication of a run across ranks, behind one small trait: [`Comm`] moves bytes
//! between the ranks (each rank's buffers to every other rank, and every rank's buffer to
//! all), and the typed helpers built on it ([`all_f64`], [`any`], [`max`]) are what the
//! exchange uses. [`Single`] is the one-process run, where every call hands the buffers
//! back without copying anything; [`Local`] runs several ranks as threads of one process
//! (the exchange's tests, and a check of a decomposition without MPI); the MPI world
//! implements it in [`super::mpi`] (feature `mpi`).
//!
//! Every call is collective: all ranks make the same calls in the same order, from the
//! thread that drives the run (with MPI, the thread that started it).

use super::Ranks;
use std::sync::{Arc, Barrier, Mutex};

/// Bytes between ranks. All calls are collective.
pub trait Comm {
    /// This process's rank and the number of ranks.
    fn ranks(&self) -> Ranks;

    /// Send `out[r]` to rank `r` (`out` has one buffer per rank; this rank's own comes back
    /// as it is) and return what each rank sent to this one, in rank order.
    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>>;

    /// Every rank's `mine`, in rank order, on every rank.
    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>>;

    /// [`Comm::exchange`] where this rank knows how many bytes each rank sends it
    /// (`recv[r]` from rank `r`, as the senders' `out` have them): the byte counts need not
    /// travel (with MPI one collective instead of two).
    fn exchange_sized(&self, out: Vec<Vec<u8>>, recv: &[usize]) -> Vec<Vec<u8>> {
        let _ = recv;
        self.exchange(out)
    }

    /// [`Comm::all_gather`] of buffers of the same length on every rank: the lengths need
    /// not travel (with MPI one collective instead of two).
    fn all_gather_sized(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        self.all_gather(mine)
    }
}

/// One process: the run is its own only rank.
#[derive(Debug, Clone, Copy, Default)]
pub struct Single;

impl Comm for Single {
    fn ranks(&self) -> Ranks {
        Ranks::SINGLE
    }

    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        out
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        vec![mine]
    }
}

/// `f64`s as bytes (little-endian), what [`Comm`] carries.
pub fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// The `f64`s of [`f64_bytes`].
pub fn bytes_f64(b: &[u8]) -> Vec<f64> {
    b.chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
        .collect()
}

/// Every rank's values, in rank order, on every rank.
pub fn all_f64(c: &dyn Comm, mine: &[f64]) -> Vec<Vec<f64>> {
    c.all_gather(f64_bytes(mine))
        .iter()
        .map(|b| bytes_f64(b))
        .collect()
}

/// Whether any rank's `mine` is true (e.g. a neighbour rebuild wanted by one rank).
pub fn any(c: &dyn Comm, mine: bool) -> bool {
    c.all_gather(vec![mine as u8]).iter().any(|b| b[0] != 0)
}

/// The largest of the ranks' values, on every rank (exact, so the same on every rank for
/// any order).
pub fn max(c: &dyn Comm, mine: f64) -> f64 {
    all_f64(c, &[mine])
        .iter()
        .map(|v| v[0])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// What a [`Tally`] counts of one kind of call.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CallTally {
    /// Calls made.
    pub calls: u64,
    /// Bytes this rank sent to the other ranks.
    pub sent: u64,
    /// Bytes this rank received from the other ranks.
    pub received: u64,
    /// Time spent in the calls, the waiting for the other ranks included.
    pub time: std::time::Duration,
}

/// A [`Comm`] that passes every call on to another and counts, per kind of call, the
/// calls, the bytes and the time spent in them: a profile of what a run on ranks
/// exchanges. The kinds, in [`Tally::kinds`] order: `exchange`, `exchange_sized`,
/// `all_gather`, `all_gather_sized`.
pub struct Tally<'a> {
    inner: &'a dyn Comm,
    kinds: std::cell::RefCell<[CallTally; 4]>,
}

impl<'a> Tally<'a> {
    /// The names of the kinds of call, in the order of [`Tally::kinds`].
    pub const NAMES: [&'static str; 4] = [
        "exchange",
        "exchange_sized",
        "all_gather",
        "all_gather_sized",
    ];

    /// Count the calls made to `inner`.
    pub fn new(inner: &'a dyn Comm) -> Tally<'a> {
        Tally {
            inner,
            kinds: Default::default(),
        }
    }

    /// The counts so far, per kind of call.
    pub fn kinds(&self) -> [CallTally; 4] {
        *self.kinds.borrow()
    }

    /// `f`'s call of kind `k`, with what this rank sends (`sent` bytes, `own` of them to
    /// itself), counted.
    fn count(
        &self,
        k: usize,
        sent: usize,
        own: usize,
        f: impl FnOnce() -> Vec<Vec<u8>>,
    ) -> Vec<Vec<u8>> {
        let t0 = std::time::Instant::now();
        let got = f();
        let me = self.inner.ranks().rank;
        let received: usize = (got.iter().enumerate())
            .filter(|(r, _)| *r != me)
            .map(|(_, b)| b.len())
            .sum();
        let mut all = self.kinds.borrow_mut();
        let t = &mut all[k];
        t.calls += 1;
        t.sent += (sent - own) as u64;
        t.received += received as u64;
        t.time += t0.elapsed();
        got
    }
}

impl Comm for Tally<'_> {
    fn ranks(&self) -> Ranks {
        self.inner.ranks()
    }

    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let (n, own) = (out.iter().map(Vec::len).sum(), out[self.ranks().rank].len());
        self.count(0, n, own, || self.inner.exchange(out))
    }

    fn exchange_sized(&self, out: Vec<Vec<u8>>, recv: &[usize]) -> Vec<Vec<u8>> {
        let (n, own) = (out.iter().map(Vec::len).sum(), out[self.ranks().rank].len());
        self.count(1, n, own, || self.inner.exchange_sized(out, recv))
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let n = mine.len() * (self.ranks().size - 1);
        self.count(2, n, 0, || self.inner.all_gather(mine))
    }

    fn all_gather_sized(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let n = mine.len() * (self.ranks().size - 1);
        self.count(3, n, 0, || self.inner.all_gather_sized(mine))
    }
}

/// Ranks as threads of one process: [`Local::run`] starts `size` threads, each with its
/// own [`Local`] communicator, and returns their results in rank order.
pub struct Local {
    ranks: Ranks,
    shared: Arc<Mailbox>,
}

/// Slot `[to][from]` holds the bytes rank `from` sends to rank `to`; the barrier separates
/// the posting from the collecting, and the collecting from the next call's posting.
struct Mailbox {
    slots: Mutex<Vec<Vec<Option<Vec<u8>>>>>,
    barrier: Barrier,
}

impl Local {
    /// Run `f` on `size` ranks, one thread each; the results in rank order.
    pub fn run<T: Send>(size: usize, f: impl Fn(&Local) -> T + Sync) -> Vec<T> {
        let size = size.max(1);
        let shared = Arc::new(Mailbox {
            slots: Mutex::new(vec![vec![None; size]; size]),
            barrier: Barrier::new(size),
        });
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..size)
                .map(|rank| {
                    let c = Local {
                        ranks: Ranks { rank, size },
                        shared: shared.clone(),
                    };
                    let f = &f;
                    s.spawn(move || f(&c))
                })
                .collect();
            handles
                .into_iter()
                .map(|h| h.join().expect("a rank's thread panicked"))
                .collect()
        })
    }

    fn post(&self, to: usize, b: Vec<u8>) {
        let mut s = self.shared.slots.lock().expect("mailbox");
        s[to][self.ranks.rank] = Some(b);
    }

    fn collect(&self) -> Vec<Vec<u8>> {
        self.shared.barrier.wait();
        let got = {
            let mut s = self.shared.slots.lock().expect("mailbox");
            s[self.ranks.rank]
                .iter_mut()
                .map(|b| b.take().expect("every rank posts to every rank"))
                .collect()
        };
        self.shared.barrier.wait();
        got
    }
}

impl Comm for Local {
    fn ranks(&self) -> Ranks {
        self.ranks
    }

    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        assert_eq!(out.len(), self.ranks.size, "one buffer per rank");
        for (to, b) in out.into_iter().enumerate() {
            self.post(to, b);
        }
        self.collect()
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        for to in 0..self.ranks.size {
            self.post(to, mine.clone());
        }
        self.collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_ranks_deliver_each_buffer_to_its_rank_and_gather_in_rank_order() {
        for size in 1..=3 {
            let got = Local::run(size, |c| {
                let r = c.ranks().rank;
                // rank r sends [r, to] to rank `to`, twice over to check the slots are reused
                let mut seen = Vec::new();
                for round in 0..2u8 {
                    let out = (0..size).map(|to| vec![r as u8, to as u8, round]).collect();
                    seen.push(c.exchange(out));
                }
                let all = all_f64(c, &[r as f64, 0.5]);
                (seen, all, any(c, r == size - 1), max(c, -(r as f64)))
            });
            for (to, (seen, all, some, top)) in got.iter().enumerate() {
                for (round, s) in seen.iter().enumerate() {
                    let want: Vec<Vec<u8>> = (0..size)
                        .map(|from| vec![from as u8, to as u8, round as u8])
                        .collect();
                    assert_eq!(s, &want);
                }
                let want: Vec<Vec<f64>> = (0..size).map(|r| vec![r as f64, 0.5]).collect();
                assert_eq!(all, &want);
                assert!(some);
                assert_eq!(*top, 0.0);
            }
        }
        assert_eq!(Single.exchange(vec![vec![7]]), vec![vec![7]]);
        assert!(!any(&Single, false));
    }
}
