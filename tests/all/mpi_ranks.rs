//! The `--features mpi` binary under `mpirun`: one rank gives the single process's output
//! bit for bit (three_particles, and drum_short and hopper_short cut short, with 2 threads),
//! so does the binary started without mpirun (MPI's singleton world). The feature binary is built by the test
//! (`cargo build --features mpi`, in `target/mpi`); without `mpirun` on the PATH the tests
//! say so and pass, except under CI (`CI` set), where `.ci/run` installs OpenMPI and a
//! missing `mpirun` is a failure.

use crate::mpirun::{mpi_build, mpirun};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The feature binary, built once per test run; `None` without mpirun (outside CI).
fn mpi_binary() -> Option<&'static PathBuf> {
    mpi_build().map(|b| &b.thermogran)
}

fn scratch(name: &str) -> PathBuf {
    let d = crate::common::scratch(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `thermogran run case.toml --output out --threads 2 --quiet` in `dir`, by `launcher`
/// (the binary and its leading arguments).
fn run(dir: &Path, launcher: &[&str]) -> Output {
    let mut c = Command::new(launcher[0]);
    c.args(&launcher[1..])
        .args([
            "run",
            "case.toml",
            "--output",
            "out",
            "--threads",
            "2",
            "--quiet",
            "--overwrite",
        ])
        .current_dir(dir);
    c.output().unwrap()
}

/// The files a run writes that hold its results.
const RESULTS: [&str; 4] = ["status.csv", "probes.csv", "removed.csv", "checkpoint.bin"];

/// The single process's results and the feature binary's (under `mpirun -np 1` and
/// alone) for a case text: each file the same bytes.
fn same_as_single_process(name: &str, text: &str) {
    let Some(bin) = mpi_binary() else { return };
    let single = env!("CARGO_BIN_EXE_thermogran");
    let one = mpirun("1", bin);
    let alone = [bin.display().to_string()];
    let mut outs = Vec::new();
    for (k, l) in [vec![single.to_string()], one, alone.to_vec()]
        .iter()
        .enumerate()
    {
        let dir = scratch(&format!("mpi-{name}-{k}"));
        std::fs::write(dir.join("case.toml"), text).unwrap();
        let l: Vec<&str> = l.iter().map(|s| s.as_str()).collect();
        let o = run(&dir, &l);
        assert!(o.status.success(), "{name}, {l:?}: {}", stderr(&o));
        outs.push(dir.join("out"));
    }
    for f in RESULTS {
        let read = |d: &PathBuf| std::fs::read(d.join(f)).ok();
        let base = read(&outs[0]);
        if f != "removed.csv" {
            assert!(base.is_some(), "{name}: no {f}");
        }
        for o in &outs[1..] {
            assert!(
                read(o) == base,
                "{name}: {f} of {} differs from the single process's",
                o.display()
            );
        }
    }
}

/// One test, so that while it builds the feature binary it holds one test thread, not
/// two.
#[test]
fn one_rank_gives_the_single_process_results_bitwise() {
    let three = std::fs::read_to_string("cases/three_particles.toml").unwrap();
    same_as_single_process("three_particles", &three);
    let drum = crate::common::edited_case("drum_short", &[("end_time", "end_time = 0.01")]);
    same_as_single_process("drum_short", &drum);
    let hopper = crate::common::edited_case("hopper_short", &[("end_time", "end_time = 0.01")]);
    same_as_single_process("hopper_short", &hopper);
}
