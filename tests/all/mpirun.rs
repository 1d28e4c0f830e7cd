//! What the tests under `mpirun` share: the `--features mpi` build (the `thermogran`
//! binary and the engine's `mpi_exchange` check, built once per test run by one `cargo
//! build` into `target/mpi`, so that it does not take the lock of the suite's own target
//! directory nor replace its binary) and the `mpirun` command line. Without `mpirun` on the
//! PATH the MPI tests say so and pass, except under CI (`CI` set), where `.ci/run` installs
//! OpenMPI and a missing `mpirun` is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The programs of the `--features mpi` build.
pub struct MpiBuild {
    /// The application, `target/mpi/debug/thermogran`.
    pub thermogran: PathBuf,
    /// The exchange check, `target/mpi/debug/examples/mpi_exchange`.
    pub exchange_check: PathBuf,
}

/// The `--features mpi` build, made once per test run; `None` without mpirun (outside CI).
pub fn mpi_build() -> Option<&'static MpiBuild> {
    static BUILD: OnceLock<Option<MpiBuild>> = OnceLock::new();
    BUILD
        .get_or_init(|| {
            let found = Command::new("mpirun")
                .arg("--version")
                .output()
                .is_ok_and(|o| o.status.success());
            if !found {
                assert!(
                    std::env::var_os("CI").is_none(),
                    "CI: mpirun is not installed (.ci/run installs openmpi-bin)"
                );
                eprintln!("mpirun not found: the MPI tests are skipped");
                return None;
            }
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let o = Command::new(cargo)
                .args([
                    "build",
                    "--locked",
                    "--features",
                    "mpi",
                    "--bin",
                    "thermogran",
                ])
                .args(["--example", "mpi_exchange", "--target-dir", "target/mpi"])
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "building the mpi binaries: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let at = |p: &str| std::fs::canonicalize(Path::new("target/mpi/debug").join(p));
            Some(MpiBuild {
                thermogran: at("thermogran").unwrap(),
                exchange_check: at("examples/mpi_exchange").unwrap(),
            })
        })
        .as_ref()
}

/// `mpirun` of `np` ranks of `bin` (as root, more ranks than cores allowed), as the
/// launcher's words.
pub fn mpirun(np: &str, bin: &Path) -> Vec<String> {
    [
        "mpirun",
        "--allow-run-as-root",
        "--oversubscribe",
        "-np",
        np,
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([bin.display().to_string()])
    .collect()
}
