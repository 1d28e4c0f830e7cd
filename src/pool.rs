//! Keeping a pool's other workers awake through a run of short parallel passes.
//!
//! A step is a few parallel passes of 0.1–0.5 ms with short serial stretches between them.
//! An idle rayon worker yields a few dozen times and then sleeps; on this kind of virtual
//! machine waking it again costs 50–100 µs, a large part of a pass, so that two threads
//! gained only 1.5× over one on the hopper discharge. [`KeepWarm`] gives every other worker
//! of the current pool a job that looks for work (`rayon::yield_now`, which runs stolen jobs)
//! until the guard is dropped: the workers never sleep between the passes of a step
//! (OpenMP's "active" wait policy). Results do not depend on it: which thread runs a task
//! never changes what a task computes.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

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
            while !seen.load(Ordering::Acquire) {
                if rayon::yield_now() != Some(rayon::Yield::Executed) {
                    std::hint::spin_loop();
                }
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
        // after the guard, both workers run a broadcast job again (the spinner has ended
        // or runs it for its thread: either way every thread answers)
        assert_eq!(two.broadcast(|c| c.index()), vec![0, 1]);
    }
}
