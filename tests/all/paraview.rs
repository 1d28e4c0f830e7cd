//! The XDMF files as ParaView's default reader (Xdmf3ReaderS, ParaView 5.11) sees them:
//! every array of every particle and wall frame arrives, with the values h5py reads
//! (`tests/check_paraview.py`). Skipped with a note where `pvpython` is missing, unless
//! the environment variable `CI` is set: then a missing reader is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

fn found(program: &str) -> bool {
    Command::new(program)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn python_with_h5py() -> Option<PathBuf> {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    [venv, PathBuf::from("python3")].into_iter().find(|py| {
        Command::new(py)
            .args(["-c", "import h5py, numpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// The short hopper made tiny: 100 spheres for 0.03 s, the gate removed at 0.02 s (so
/// one mesh's frames stop early), surface heating tracked, the hopper's wall field on.
fn tiny_hopper() -> String {
    crate::common::edited_case(
        "hopper_short",
        &[
            ("end_time", "end_time = 0.03"),
            ("count", "count = 100"),
            ("remove_at", "remove_at = 0.02"),
            ("every", "every = 0.005"),
            ("probes", "probes = [1]"),
        ],
    )
}

#[test]
fn paraview_default_reader_reads_every_array_of_every_frame() {
    let in_ci = std::env::var_os("CI").is_some();
    if !found("pvpython") {
        assert!(
            !in_ci,
            "CI is set but pvpython is missing: install python3-paraview (see .ci/run)"
        );
        eprintln!(
            "note: pvpython not found (apt-get install python3-paraview): ParaView check skipped"
        );
        return;
    }
    let py = python_with_h5py();
    assert!(
        py.is_some() || !in_ci,
        "CI is set but no Python has h5py (run .ci/setup_python.sh)"
    );
    let Some(py) = py else {
        eprintln!("note: h5py not available (run .ci/setup_python.sh): ParaView check skipped");
        return;
    };
    let dir = crate::common::scratch("paraview");
    crate::common::run_text(&dir, &tiny_hopper(), false, false);
    let out = dir.join("out");
    let json = dir.join("paraview.json");
    let dump = Command::new("pvpython")
        .arg("tests/check_paraview.py")
        .arg("dump")
        .arg(&out)
        .arg(&json)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&dump.stderr);
    assert!(dump.status.success(), "pvpython failed:\n{err}");
    // the reader says so when it drops an array it does not understand
    assert!(!err.contains("Skipping unrecognized array"), "{err}");
    let cmp = Command::new(py)
        .arg("tests/check_paraview.py")
        .arg("compare")
        .arg(&out)
        .arg(&json)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&cmp.stdout),
        String::from_utf8_lossy(&cmp.stderr)
    );
    assert!(cmp.status.success(), "{said}");
    // every frame of result.h5 was found (the script fails otherwise), both meshes too
    assert!(
        said.contains("particle frames, 2 meshes compared"),
        "{said}"
    );
}
