//! A real run end to end: the three-particle seed case through the run driver, then the
//! independent reader (h5py, tests/check_h5.py) checks the HDF5 file against probes.csv.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

#[test]
fn three_particle_run_is_read_by_h5py() {
    let case =
        thermogran::case::load_case(std::path::Path::new("cases/three_particles.toml")).unwrap();
    let scene = thermogran::setup::build_scene(case).unwrap();
    let dir = crate::common::scratch("run-output");
    let opts = thermogran::driver::RunOptions {
        output: Some(dir.clone()),
        overwrite: true,
        quiet: true,
        restart: false,
    };
    let sum = thermogran::driver::run(&scene, &opts, Arc::new(AtomicBool::new(false))).unwrap();
    assert!(sum.steps > 0 && !sum.interrupted);
    // a second run into the same directory is refused without --overwrite
    let again = thermogran::driver::RunOptions {
        output: Some(dir.clone()),
        overwrite: false,
        quiet: true,
        restart: false,
    };
    assert!(thermogran::driver::run(&scene, &again, Arc::new(AtomicBool::new(false))).is_err());
    let py = std::path::Path::new(".venv/bin/python");
    if !py.exists() {
        eprintln!("note: .venv/bin/python missing (run .ci/setup_python.sh): h5py check skipped");
        return;
    }
    let out = std::process::Command::new(py)
        .arg("tests/check_h5.py")
        .arg(&dir)
        .arg("--probes")
        .arg(dir.join("probes.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_h5.py failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
