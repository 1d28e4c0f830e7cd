//! The `run` command as a user meets it: refused options and output paths, the mesh
//! doctor's warnings, Ctrl-C (exit 130, and a restart that does not keep the interruption's
//! status row), and the last frame at the end time.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_thermogran"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d = crate::common::scratch(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn three_particles() -> String {
    std::fs::read_to_string("cases/three_particles.toml").unwrap()
}

#[test]
fn zero_threads_are_refused() {
    let o = bin()
        .args(["run", "cases/three_particles.toml", "--threads", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("--threads") && e.contains("must be at least 1"),
        "{e}"
    );
}

#[test]
fn an_output_path_that_is_a_file_is_refused_in_words() {
    let dir = scratch("output-is-a-file");
    let file = dir.join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let o = bin()
        .args(["run", "cases/three_particles.toml", "--quiet", "--output"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("not_a_dir") && e.contains("is a file, not a directory"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(&file).unwrap(),
        "x",
        "the file is untouched"
    );
}

/// `check` says a mesh looks like millimetres; `run` must say it too (before, it simulated a
/// 300 m plate in silence).
#[test]
fn run_prints_the_mesh_doctors_unit_warning() {
    let dir = scratch("millimetre-run");
    let o = bin()
        .args([
            "run",
            "tests/golden/scene_cases/millimetre_mesh.toml",
            "--quiet",
            "--output",
        ])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    let w = e
        .lines()
        .find(|l| l.starts_with("warning:") && l.contains("looks like millimetres"))
        .unwrap_or_else(|| panic!("no unit warning in:\n{e}"));
    assert!(
        w.contains("millimetre_mesh.toml")
            && w.contains("`mesh[0].file`")
            && w.contains("scale = 0.001"),
        "{w}"
    );
}

/// SIGINT (Ctrl-C) stops the run after the current step, closes the files and exits with
/// 130 = 128 + SIGINT, the shell's convention, so scripts see the run did not finish.
#[test]
fn ctrl_c_exits_130() {
    let dir = scratch("sigint");
    // three spheres for 1000 s: minutes of steps, stopped long before
    let case = dir.join("case.toml");
    std::fs::write(
        &case,
        three_particles().replace("end_time = 0.06", "end_time = 1000.0"),
    )
    .unwrap();
    let out = dir.join("out");
    let child = bin()
        .arg("run")
        .arg(&case)
        .arg("--output")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // wait for the run to be under way (a few status rows written)
    let started = std::time::Instant::now();
    loop {
        let rows = std::fs::read_to_string(out.join("status.csv"))
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if rows > 3 {
            break;
        }
        assert!(started.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on the child's pid, which is alive until waited for
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(e.contains("interrupted after"), "{e}");
    assert!(out.join("checkpoint.bin").exists());
}

fn run_case(dir: &Path, text: &str, restart: bool, stop: bool) -> thermogran::driver::RunSummary {
    crate::common::run_text(dir, text, restart, stop).1
}

/// A run stopped between status times writes a row for the moment it stopped; a restart
/// drops it, so the continued run's status.csv is byte for byte that of a run that never
/// stopped (before, the interruption row stayed in the middle of the series).
#[test]
fn a_restart_drops_the_interruption_row() {
    let (one, two) = (scratch("interrupt-straight"), scratch("interrupt-split"));
    let text = three_particles();
    run_case(&one, &text, false, false);
    // the stop flag already set: stopped after the first step, off the status grid
    let stopped = run_case(&two, &text, false, true);
    assert!(stopped.interrupted && stopped.steps == 1);
    let rows = |d: &Path| std::fs::read_to_string(d.join("out/status.csv")).unwrap();
    assert_eq!(
        rows(&two).lines().count(),
        3,
        "header, t = 0 and the stop:\n{}",
        rows(&two)
    );
    run_case(&two, &text, true, false);
    assert_eq!(rows(&one), rows(&two));
    assert_eq!(
        std::fs::read_to_string(one.join("out/probes.csv")).unwrap(),
        std::fs::read_to_string(two.join("out/probes.csv")).unwrap()
    );
}

/// The last frame is the state at end_time even when the frame interval does not divide
/// it (frames every ≈ 0.025 s, then the end at 0.06 s).
#[test]
fn the_last_frame_is_at_end_time() {
    let dir = scratch("last-frame");
    let text = three_particles().replace("[output]\n", "[output]\nevery = 0.025\n");
    let sum = run_case(&dir, &text, false, false);
    let file = hdf5_pure::File::open(dir.join("out/result.h5")).unwrap();
    let frames = file.group("particles/frames").unwrap().groups().unwrap();
    let times: Vec<f64> = frames
        .iter()
        .map(|f| {
            match file
                .group(&format!("particles/frames/{f}"))
                .unwrap()
                .attrs()
                .unwrap()["time"]
            {
                hdf5_pure::AttrValue::F64(t) => t,
                ref other => panic!("time attribute {other:?}"),
            }
        })
        .collect();
    assert_eq!(times.len(), 4, "{times:?}");
    let last = *times.last().unwrap();
    assert_eq!(
        last.to_bits(),
        sum.time.to_bits(),
        "the last frame is the run's last state"
    );
    let dt = thermogran::case::parse_case(&text, &dir.join("case.toml"))
        .map(|c| thermogran::setup::build_scene(c).unwrap().dt)
        .unwrap();
    assert!(
        (last - 0.06).abs() <= 0.5 * dt,
        "last frame at {last} s, dt {dt}"
    );
    // the frames before it are on their grid of round(0.025 s / dt) steps
    assert!((times[2] - 2.0 * times[1]).abs() <= 1e-12, "{times:?}");
    assert!(times[3] - times[2] < times[1], "{times:?}");
}

/// `map --rise`: the temperature above the first frame's. At frame 0 it is 0 on every
/// triangle; at the end of a short hopper run (heating only: no outside cooling, no
/// conduction in the wall) it is never negative and somewhere positive. `--view` takes
/// the named views and refuses others, listing them.
#[test]
fn map_rise_and_view_choices() {
    let dir = scratch("map-rise");
    let text = crate::common::edited_case(
        "hopper_short",
        &[
            ("end_time", "end_time = 0.1"),
            ("count", "count = 300"),
            ("probes", "probes = [1]"),
        ],
    );
    crate::common::run_text(&dir, &text, false, false);
    let map = |extra: &[&str]| {
        let o = bin()
            .args(["map"])
            .arg(dir.join("out"))
            .args(["--mesh", "hopper", "-o"])
            .arg(dir.join("m.png"))
            .args(extra)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            stderr(&o),
        )
    };
    // "wrote … (view; temperature rise MIN .. MAX)"
    let range = |s: &str| -> (f64, f64) {
        let r = s
            .rsplit("temperature rise ")
            .next()
            .unwrap()
            .trim()
            .trim_end_matches(')');
        let (a, b) = r.split_once(" .. ").unwrap();
        (a.parse().unwrap(), b.parse().unwrap())
    };
    let (code, first, e) = map(&["--rise", "--frame", "0"]);
    assert_eq!(code, Some(0), "{e}");
    assert_eq!(range(&first), (0.0, 0.0), "{first}");
    let (code, last, e) = map(&["--rise", "--view", "side"]);
    assert_eq!(code, Some(0), "{e}");
    assert!(last.contains("orthographic along (1, 0, 0)"), "{last}");
    let (lo, hi) = range(&last);
    assert!(lo >= 0.0 && hi > 0.0, "{last}");
    let (code, _, e) = map(&["--view", "isometric"]);
    assert_eq!(code, Some(1));
    assert!(
        e.contains("\"isometric\" is not a view") && e.contains("unrolled-z"),
        "{e}"
    );
    let (code, _, e) = map(&["--rise", "--quantity", "heat_flux"]);
    assert_eq!(code, Some(1));
    assert!(
        e.contains("--rise: only with --quantity temperature"),
        "{e}"
    );
}
