//! Keeping a pool's other workers awake through a run of short parallel passes, and
//! running a pass with each chunk first offered to the worker whose cache holds its data
//! (`docs/architecture.md#parallel-scheduling`).
//!
//! A step is a few parallel passes of a fraction of a millisecond with short serial
//! stretches between them. An idle rayon worker yields a few dozen times and then sleeps,
//! and on a virtual machine waking it again costs a sizeable part of such a pass.
//! [`KeepWarm`] gives every other worker of the current pool a job that looks for work
//! (`rayon::yield_now`, which runs stolen jobs) until the guard is dropped: the workers do
//! not sleep between the passes of a step (OpenMP's "active" wait policy). Results do not
//! depend on it: which thread runs a task never changes what a task computes.
//!
//! The spinning job also gives up after [`IDLE_LIMIT`] without finding work. That bounds
//! the one case where it could block: a worker that stole a task of a pass before it saw
//! the spinning job may pick the job up while that task waits for a subtask; the task then
//! resumes only when the job returns, and the pass waits for the task. With the limit this
//! costs at most one `IDLE_LIMIT` (the pass has no work left to give); without it, it would
//! wait until the guard is dropped, which needs the pass to end: a deadlock.
//!
//! # Task size
//! The CPUs of a shared virtual machine need not run at one speed: for seconds at a time
//! one of them may get through the same work markedly slower than the other. Rayon's
//! adaptive splitting cuts a pass into about two leaf tasks per thread, each run start to
//! end by the thread that took it, so the fast thread would find nothing left while the
//! slow one works through its leaf. The pair pass, the longest, is therefore cut into
//! tasks of one block (`with_max_len(1)`): the fast thread takes over the slow one's
//! remaining blocks. The sweeps and the neighbour build are short and memory-bound, and
//! finer tasks there cost more than they gain: the build stays at rayon's splitting, a
//! sweep at one cost-balanced task per thread until the pair pass has run, then at the
//! owner-affine chunks below.
//!
//! # Where the data is
//! A sweep reads what the pair pass before it wrote (forces, torques, reverse shares), and
//! a cache line written by the other CPU costs a transfer between the caches. The pair
//! pass therefore records which thread ran each block
//! ([`crate::contact::pair_stage::Reverse::owner`]), and the sweep offers each chunk of
//! [`AFFINE_BLOCKS`] blocks first to that thread ([`run_affine`]: rayon's `broadcast`, each
//! thread taking its own chunks from the front and what is left of the others' from the
//! back). The wall pass, which runs right after the sweep, splits its near-wall particles
//! the same way.

use crate::neighbor::NEWTON_BLOCK;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Blocks of the pair pass per chunk of an owner-affine pass (see "Where the data is").
pub const AFFINE_BLOCKS: usize = 2;

/// A slot-indexed buffer shared by the tasks of a pass: its base pointer and its length,
/// made from a mutable borrow of the whole buffer ([`SlotWriter::new`]). Every access is
/// bounds-checked in debug builds (and so in the tests); in release builds the caller's
/// bound stands, as the `# Safety` sections say.
pub(crate) struct SlotWriter<T> {
    ptr: *mut T,
    len: usize,
}
impl<T> Clone for SlotWriter<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for SlotWriter<T> {}
// SAFETY: every user hands each slot to exactly one task of a pass (pairs: every pair k is
// handled by one task, and `PartnerOrder::slot` maps the pairs' bodies one-to-one onto the
// share slots; walls: `near` holds distinct particles; restore: the stored contacts have
// distinct id pairs (checked for a store read from a checkpoint), so a pair of the new
// list gets at most one), and nobody else reads the buffer during the pass. A value moved into a
// slot by another thread must itself be sendable, hence `T: Send` for both.
unsafe impl<T: Send> Send for SlotWriter<T> {}
unsafe impl<T: Send> Sync for SlotWriter<T> {}
impl<T> SlotWriter<T> {
    /// The writer of `buf`; `buf` must outlive the pass and not be touched otherwise during it.
    #[inline(always)]
    pub(crate) fn new(buf: &mut [T]) -> Self {
        Self {
            ptr: buf.as_mut_ptr(),
            len: buf.len(),
        }
    }
    /// # Safety
    /// `slot < len` (asserted in debug builds) and the slot is written by this task only
    /// (see above).
    #[inline(always)]
    pub(crate) unsafe fn put(self, slot: usize, v: T) {
        debug_assert!(slot < self.len, "slot {slot} of {}", self.len);
        // SAFETY: the caller guarantees `slot < len` (inside the buffer `new` took, which
        // outlives the pass) and that this task alone writes the slot.
        unsafe { *self.ptr.add(slot) = v };
    }
    /// # Safety
    /// `slot < len` (asserted in debug builds) and the slot is used by this task only (see
    /// above); the reference must not outlive the pass.
    #[inline(always)]
    #[allow(
        clippy::mut_from_ref,
        reason = "the writer is a copy of a pointer to a buffer the pass borrows mutably; each task gets the slots it alone uses"
    )]
    pub(crate) unsafe fn get<'a>(self, slot: usize) -> &'a mut T {
        debug_assert!(slot < self.len, "slot {slot} of {}", self.len);
        // SAFETY: the caller guarantees `slot < len`, so the pointer stays inside the buffer
        // `new` took, which outlives the pass, and that no other task uses this slot while
        // the reference lives, so it is the only reference to it.
        unsafe { &mut *self.ptr.add(slot) }
    }
}

/// Whether a pass over `n` particles on the current pool should follow `owner` (the
/// workers of the last pair pass, one per block): on two or more threads, and only while
/// the blocks are the ones `owner` was recorded for.
pub fn follow_owners(owner: &[u8], n: usize) -> bool {
    rayon::current_num_threads() > 1 && owner.len() == n.div_ceil(NEWTON_BLOCK)
}

/// Runs `chunks` on the current pool's threads, each thread first its own chunks (`owner`:
/// the worker that last wrote the chunk's data; out-of-range owners count as the last
/// worker) from the front, then what is left of the others' from the back, and merges the
/// results with `merge` from `identity`. Each chunk runs once; `merge` must be exact in
/// any order (max, or, lowest index, or no result at all).
pub fn run_affine<C: Send, R: Send + Copy + Sync>(
    chunks: Vec<C>,
    owner: impl Fn(&C) -> usize + Sync,
    run: impl Fn(C) -> R + Sync,
    identity: R,
    merge: fn(R, R) -> R,
) -> R {
    use std::sync::Mutex;
    let nt = rayon::current_num_threads().max(1);
    let mut mine: Vec<Vec<usize>> = vec![Vec::new(); nt];
    for (k, c) in chunks.iter().enumerate() {
        mine[owner(c).min(nt - 1)].push(k);
    }
    let slots: Vec<Mutex<Option<C>>> = chunks.into_iter().map(|c| Mutex::new(Some(c))).collect();
    // a poisoned lock only follows a panic in `run`, which the broadcast passes on anyway
    let take = |k: usize| slots[k].lock().unwrap_or_else(|e| e.into_inner()).take();
    rayon::broadcast(|ctx| {
        let me = ctx.index().min(nt - 1);
        let mut r = identity;
        for &k in &mine[me] {
            if let Some(c) = take(k) {
                r = merge(r, run(c));
            }
        }
        for other in (0..nt).filter(|&o| o != me) {
            for &k in mine[other].iter().rev() {
                if let Some(c) = take(k) {
                    r = merge(r, run(c));
                }
            }
        }
        r
    })
    .into_iter()
    .fold(identity, merge)
}

/// How long a spinning job looks for work without finding any before it returns (the
/// worker then idles and sleeps as rayon's own workers do). Longer than the serial
/// stretches of a step (tens of µs), shorter than anything a user would notice.
pub const IDLE_LIMIT: Duration = Duration::from_millis(1);

/// While alive, the current pool's other workers spin looking for work instead of
/// sleeping. Costs CPU time on the otherwise idle workers, no wall time.
pub struct KeepWarm {
    stop: Arc<AtomicBool>,
}

impl KeepWarm {
    /// Starts on the worker thread of a pool with two or more threads; `None` (nothing to
    /// do) on one thread or outside a pool.
    pub fn start() -> Option<KeepWarm> {
        let me = rayon::current_thread_index()?;
        if rayon::current_num_threads() < 2 {
            return None;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let seen = Arc::clone(&stop);
        rayon::spawn_broadcast(move |ctx| {
            // the calling thread gets its copy when it next looks for work: it returns at once
            if ctx.index() == me {
                return;
            }
            let mut idle_since: Option<Instant> = None;
            while !seen.load(Ordering::Acquire) {
                if rayon::yield_now() == Some(rayon::Yield::Executed) {
                    idle_since = None;
                    continue;
                }
                if idle_since.get_or_insert_with(Instant::now).elapsed() > IDLE_LIMIT {
                    return;
                }
                std::hint::spin_loop();
            }
        });
        Some(KeepWarm { stop })
    }
}

impl Drop for KeepWarm {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn only_a_worker_of_a_multi_thread_pool_keeps_the_others_warm() {
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert!(KeepWarm::start().is_none(), "the test thread is no worker");
        assert!(one.install(KeepWarm::start).is_none());
        // the passes run while the other worker spins in its job: the same sums as without
        let (warm, sum) = two.install(|| {
            let w = KeepWarm::start();
            let s: u64 = (0..100_000u64).into_par_iter().map(|k| k * k % 7).sum();
            (w.is_some(), s)
        });
        assert!(warm);
        assert_eq!(sum, (0..100_000u64).map(|k| k * k % 7).sum::<u64>());
        // many guards back to back around passes with nested joins (the tasks a worker
        // steals wait for their own subtasks): never blocked for good (without the idle
        // limit a few thousand rounds can deadlock, see the module comment), the same
        // sums. Run on a thread of its own so that a hang fails the test instead of
        // stalling the suite.
        let rounds = |round: u64, par: bool| -> u64 {
            let inner = |a: u64| -> u64 {
                if par {
                    (0..256u64)
                        .into_par_iter()
                        .map(|b| (a * b + round) % 11)
                        .sum()
                } else {
                    (0..256u64).map(|b| (a * b + round) % 11).sum()
                }
            };
            if par {
                (0..64u64).into_par_iter().map(inner).sum()
            } else {
                (0..64u64).map(inner).sum()
            }
        };
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let total: u64 = two.install(|| {
                (0..20_000u64)
                    .map(|round| {
                        let _w = KeepWarm::start();
                        rounds(round, true)
                    })
                    .sum()
            });
            let _ = tx.send(total);
        });
        let nested = rx
            .recv_timeout(Duration::from_secs(60))
            .expect("passes under KeepWarm did not finish: a worker blocked");
        let serial: u64 = (0..20_000u64).map(|round| rounds(round, false)).sum();
        assert_eq!(nested, serial);
    }

    #[test]
    fn owner_affine_runs_every_chunk_once_and_merges_exactly() {
        use std::sync::atomic::AtomicUsize;
        let n = 40;
        // (largest chunk, lowest chunk above 20): merges exact in any order
        type R = (usize, Option<usize>);
        fn merge(a: R, b: R) -> R {
            (a.0.max(b.0), a.1.into_iter().chain(b.1).min())
        }
        // owners: all on one thread, alternating, out of range (a pool that shrank)
        let layouts: [fn(usize) -> usize; 3] = [|_| 1, |k| k % 2, |k| 5 + k];
        for threads in [2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for owner in layouts {
                let runs: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
                let r = pool.install(|| {
                    run_affine(
                        (0..n).collect(),
                        |&k: &usize| owner(k),
                        |k: usize| {
                            runs[k].fetch_add(1, Ordering::Relaxed);
                            (k, (k > 20).then_some(k))
                        },
                        (0, None),
                        merge,
                    )
                });
                assert!(runs.iter().all(|c| c.load(Ordering::Relaxed) == 1));
                assert_eq!(r, (n - 1, Some(21)));
            }
        }
    }
}
