//! The exchange across ranks on the MPI world: the engine's `mpi_exchange` check (built
//! with `--features mpi`) under `mpirun` with 1, 2 and 3 ranks (oversubscribed on a
//! machine of fewer cores) and started alone (MPI's singleton world of one rank). On each
//! rank it checks the communicator (empty buffers, buffers of megabytes) and a neighbour
//! build and step of the exchange (cut, migration with history, ghosts, their refresh,
//! sums by key, the gather on rank 0) on lattices of 0 to 108,000 spheres, against what the
//! rank works out from the whole set on its own and, for the smaller sets, against the same
//! ranks run as threads of one process. Skipped without `mpirun`, except under CI.

use crate::mpirun::{mpi_build, mpirun};
use std::process::Command;

#[test]
fn the_exchange_on_1_2_and_3_mpi_ranks_and_alone_holds_what_each_rank_should() {
    let Some(b) = mpi_build() else { return };
    let bin = b.exchange_check.display().to_string();
    let launchers: Vec<(String, Vec<String>)> = (1..=3)
        .map(|np| {
            let mut l = mpirun(&np.to_string(), &b.exchange_check);
            // a rank that hangs in a collective ends the job instead of the test run
            l.splice(1..1, ["--timeout".to_string(), "600".to_string()]);
            (format!("{np} rank(s)"), l)
        })
        .chain([("1 rank(s)".to_string(), vec![bin])])
        .collect();
    for (ranks, l) in launchers {
        let o = Command::new(&l[0]).args(&l[1..]).output().unwrap();
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert!(o.status.success(), "{l:?}:\n{out}\n{err}");
        let passed = format!("mpi_exchange: {ranks}: every check passed");
        assert_eq!(out.matches(&passed).count(), 1, "{l:?}:\n{out}\n{err}");
    }
}
