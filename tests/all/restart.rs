//! Restart (docs/architecture.md#checkpoint): N steps, checkpoint, restart, N steps is
//! bit-identical to 2N steps, with everything that carries state: a discharging hopper
//! (particles removed at the outlet, a gate removed mid-run, contact histories, a tracked
//! wall temperature field, tracked surface heating) and a rotating drum (mesh pose,
//! tracked lining).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use thermogran::driver::{run, RunOptions, RunSummary};
use thermogran::output::checkpoint;

/// cases/<name>.toml made small: `count` particles, explicit dt 1e-5 s (so that status
/// rows, frames and the restart point fall on the same steps), meshes by absolute path.
fn small_case(name: &str, count: usize, end_time: f64) -> String {
    let text = std::fs::read_to_string(format!("cases/{name}.toml")).unwrap();
    let meshes = std::fs::canonicalize("meshes").unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let l = if line.starts_with("end_time") {
            format!("end_time = {end_time}")
        } else if line.starts_with("timestep ") {
            "timestep = 1.0e-5".to_string()
        } else if line.starts_with("count") {
            format!("count = {count}")
        } else if line.starts_with("remove_at") {
            "remove_at = 0.03".to_string()
        } else if line.starts_with("probes") {
            "probes = [1, 2, 3]".to_string()
        } else {
            line.replace("../meshes/", &format!("{}/", meshes.display()))
        };
        out.push_str(&l);
        out.push('\n');
    }
    out
}

fn run_in(
    dir: &Path,
    text: &str,
    restart: bool,
    stop: bool,
) -> thermogran::error::Result<RunSummary> {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    let case = thermogran::case::parse_case(text, &path)?;
    let scene = thermogran::setup::build_scene(case)?;
    let opts = RunOptions {
        output: Some(dir.join("out")),
        overwrite: !restart,
        quiet: true,
        restart,
    };
    run(&scene, &opts, Arc::new(AtomicBool::new(stop)))
}

fn state(dir: &Path) -> thermogran::sim::SimState {
    checkpoint::read(&dir.join("out")).unwrap().sim
}

fn file(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join("out").join(name)).unwrap()
}

/// Bitwise comparison of two states, field by field (f64 `==` would let −0 = +0 pass and
/// NaN fail, so compare the bit patterns through the debug form of `to_bits`).
fn assert_same_state(a: &thermogran::sim::SimState, b: &thermogran::sim::SimState) {
    assert_eq!(a.step, b.step);
    assert_eq!(a.time.to_bits(), b.time.to_bits());
    let bits3 = |v: &[nalgebra::Vector3<f64>]| -> Vec<[u64; 3]> {
        v.iter()
            .map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
            .collect()
    };
    let bits = |v: &[f64]| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
    let (p, q) = (&a.particles, &b.particles);
    assert_eq!(p.id, q.id, "particle ids / order");
    assert_eq!(bits3(&p.x), bits3(&q.x), "positions");
    assert_eq!(bits3(&p.v), bits3(&q.v), "velocities");
    assert_eq!(bits3(&p.omega), bits3(&q.omega), "angular velocities");
    let (tp, tq) = (p.thermal.as_ref().unwrap(), q.thermal.as_ref().unwrap());
    assert_eq!(bits(&tp.temperature), bits(&tq.temperature), "temperatures");
    let h = |v: &[[f64; 6]]| -> Vec<u64> { v.iter().flatten().map(|x| x.to_bits()).collect() };
    assert_eq!(
        h(p.heating.as_ref().unwrap()),
        h(q.heating.as_ref().unwrap()),
        "tracked energies"
    );
    let (ca, cb) = (&a.contacts, &b.contacts);
    assert_eq!(ca.pairs.ids, cb.pairs.ids, "live pair contacts");
    assert_eq!(
        bits(&ca.pairs.values),
        bits(&cb.pairs.values),
        "pair states"
    );
    assert_eq!(ca.walls.keys, cb.walls.keys, "live wall contacts");
    assert_eq!(
        bits(&ca.walls.values),
        bits(&cb.walls.values),
        "wall states"
    );
    assert_eq!(bits3(&a.x_build), bits3(&b.x_build), "neighbour build");
    assert_eq!(
        a.t_build.to_bits(),
        b.t_build.to_bits(),
        "time of the neighbour build"
    );
    assert_eq!(a.walls, b.walls, "wall fields");
    let tally = |t: &thermogran::heat::HeatTally| format!("{t:?}");
    assert_eq!(tally(&a.tally), tally(&b.tally));
    assert_eq!(a.removed, b.removed, "removed particles");
}

fn scratch(name: &str) -> PathBuf {
    let d = crate::common::scratch(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn hopper_n_plus_restart_plus_n_equals_2n_bitwise() {
    let (one, two) = (scratch("restart-straight"), scratch("restart-split"));
    let full = small_case("hopper_short", 400, 0.2);
    let half = small_case("hopper_short", 400, 0.1);
    let straight = run_in(&one, &full, false, false).unwrap();
    let first = run_in(&two, &half, false, false).unwrap();
    assert_eq!(first.steps, 10_000);
    let second = run_in(&two, &full, true, false).unwrap();
    assert_eq!(
        second.steps, 10_000,
        "the restart continues from step 10,000"
    );
    // the same builds in both: each part reports its own (not the checkpoint's as well)
    assert!(first.builds > 1 && second.builds > 0);
    assert_eq!(first.builds + second.builds, straight.builds);
    let (a, b) = (state(&one), state(&two));
    assert!(
        !a.removed.is_empty(),
        "the test must cover the outlet: some particles leave"
    );
    assert!(a.walls.iter().any(|w| w.removed), "and the gate's removal");
    assert_same_state(&a, &b);
    // every output row after the restart point is the same, byte for byte
    for f in ["status.csv", "probes.csv", "removed.csv"] {
        assert_eq!(file(&one, f), file(&two, f), "{f}");
    }
}

#[test]
fn drum_stopped_with_ctrl_c_continues_bitwise() {
    let (one, two) = (
        scratch("restart-drum-straight"),
        scratch("restart-drum-split"),
    );
    let text = small_case("drum_short", 150, 0.2);
    run_in(&one, &text, false, false).unwrap();
    // the stop flag is already set: the run stops after its first step, checkpointed
    let stopped = run_in(&two, &text, false, true).unwrap();
    assert!(stopped.interrupted && stopped.steps == 1);
    let rest = run_in(&two, &text, true, false).unwrap();
    assert_eq!(rest.steps, 19_999);
    let (a, b) = (state(&one), state(&two));
    assert_same_state(&a, &b);
    // the drum turned: its lining was heated by the bed (the tracked field is exercised)
    let lining = a.walls[0].thermal.as_ref().unwrap();
    assert!(lining.heat_received.iter().flatten().any(|&e| e > 0.0));
}

#[test]
fn restart_refuses_a_changed_case_a_missing_checkpoint_and_a_finished_run() {
    let dir = scratch("restart-refusals");
    let text = small_case("drum_short", 50, 0.002);
    let e = run_in(&dir, &text, true, false).unwrap_err().to_string();
    assert!(
        e.contains("cannot continue the run") && e.contains("checkpoint.bin"),
        "{e}"
    );
    run_in(&dir, &text, false, false).unwrap();
    let e = run_in(&dir, &text, true, false).unwrap_err().to_string();
    assert!(e.contains("raise end_time"), "{e}");
    let changed = text.replace("coefficientFriction = 0.5", "coefficientFriction = 0.3");
    let e = run_in(&dir, &changed, true, false).unwrap_err().to_string();
    assert!(e.contains("may change only simulation.end_time"), "{e}");
    let k = text
        .split("[[interaction]]")
        .position(|part| part.contains("coefficientFriction = 0.5"))
        .expect("an interaction with friction 0.5")
        - 1;
    assert!(
        e.contains(&format!(
            "(first at `interaction[{k}].coefficientFriction`)"
        )),
        "{e}"
    );
    // a checkpoint that decodes but whose arrays disagree (one particle's 1/m missing) is
    // refused before the run, not an index panic during it
    let longer = small_case("drum_short", 50, 0.004);
    let good = checkpoint::read(&dir.join("out")).unwrap();
    let mut bad = good.clone();
    bad.sim.particles.inv_mass.pop();
    checkpoint::write(&dir.join("out"), &bad).unwrap();
    let e = run_in(&dir, &longer, true, false).unwrap_err().to_string();
    assert!(
        e.contains("particle state does not fit") && e.contains("checkpoint"),
        "{e}"
    );
    checkpoint::write(&dir.join("out"), &good).unwrap();
    // a damaged checkpoint is a clear error, not a panic
    let ck = dir.join("out").join(checkpoint::CHECKPOINT_FILE);
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, &bytes[..bytes.len() / 2]).unwrap();
    let e = run_in(&dir, &longer, true, false).unwrap_err().to_string();
    assert!(e.contains("damaged"), "{e}");
}

/// `cases/<name>.toml` with 150 particles run straight to 0.12 s, and to 0.06 s then
/// restarted to 0.12 s: the two directories and their final states, which must be the
/// same bitwise.
fn straight_and_split(
    name: &str,
    tag: &str,
) -> (
    PathBuf,
    PathBuf,
    thermogran::sim::SimState,
    thermogran::sim::SimState,
) {
    let (one, two) = (
        scratch(&format!("restart-{tag}-straight")),
        scratch(&format!("restart-{tag}-split")),
    );
    let full = small_case(name, 150, 0.12);
    let half = small_case(name, 150, 0.06);
    run_in(&one, &full, false, false).unwrap();
    run_in(&two, &half, false, false).unwrap();
    run_in(&two, &full, true, false).unwrap();
    let (a, b) = (state(&one), state(&two));
    assert_same_state(&a, &b);
    (one, two, a, b)
}

/// With `history/attrition` shrinking the particles: the worn masses, radii and totals
/// continue bitwise, and the restart's neighbour list is built with the current radii.
#[test]
fn a_wearing_drum_continues_bitwise_with_its_shrunk_particles() {
    let (one, two, a, b) = straight_and_split("drum_attrition", "attrition");
    let bits = |v: &[f64]| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
    let (p, q) = (&a.particles, &b.particles);
    assert_eq!(bits(&p.radius), bits(&q.radius), "radii");
    assert_eq!(bits(&p.mass), bits(&q.mass), "masses");
    let worn = p.attrition.as_ref().unwrap();
    assert_eq!(bits(worn), bits(q.attrition.as_ref().unwrap()), "worn mass");
    assert!(worn.iter().any(|&w| w > 0.0), "the particles wore");
    assert_eq!(a.attrition_removed.to_bits(), b.attrition_removed.to_bits());
    assert_eq!(a.attrition_energy.to_bits(), b.attrition_energy.to_bits());
    assert_eq!(file(&one, "status.csv"), file(&two, "status.csv"));
}

/// With `history/powder`: the compaction states continue bitwise (they are in the
/// checkpoint and follow the particles through the sorts of the neighbour builds).
#[test]
fn a_compacting_powder_drum_continues_bitwise() {
    let (one, two, a, b) = straight_and_split("drum_powder", "powder");
    let bits = |v: &[f64]| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
    let alpha = a.particles.compaction.as_ref().unwrap();
    let beta = b.particles.compaction.as_ref().unwrap();
    assert_eq!(bits(alpha), bits(beta), "compaction states");
    assert!(alpha.iter().any(|&x| x > 0.5), "the particles compacted");
    assert_eq!(file(&one, "status.csv"), file(&two, "status.csv"));
}
