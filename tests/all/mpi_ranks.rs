//! The `--features mpi` binary under `mpirun`: `thermogran run` on 1, 2 and 3 ranks
//! (oversubscribed, 2 threads per rank) against the single process.
//!
//! - One rank gives the single process's output bit for bit (three_particles, and
//!   drum_short and hopper_short cut short), and so does the binary started without
//!   mpirun (MPI's singleton world).
//! - 2 and 3 ranks give the single process's `result.h5` (every frame's particle datasets
//!   by id, every wall field) and `status.csv` to [`RANKS_TOL`] in the default sum order,
//!   and bit for bit with `simulation.sum_order = "partner"` ([`PARTNER`]).
//! - A checkpoint written by 2 ranks continues on 1 and on 3 ranks to the uninterrupted
//!   run's results (same tolerance).
//! - After a hopper has half drained, the ranks' particle counts differ by at most 10 %.
//! - A rank count the domain cannot be cut into is refused with one clear message.
//!
//! The feature binary is built by the test (`cargo build --features mpi`, in
//! `target/mpi`); without `mpirun` on the PATH the tests say so and pass, except under CI
//! (`CI` set), where `.ci/run` installs OpenMPI and a missing `mpirun` is a failure.

use crate::mpirun::{mpi_build, mpirun};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The relative tolerance of a run on several ranks against the single process, of each
/// value against the largest magnitude of its dataset or status column. A pair across a
/// cut is evaluated on both of its ranks, and each rank sums its particles' forces and
/// heat in the order of its own list (the spatial order of its slab and its ghosts), not
/// that of the single process: the sums agree to rounding, and rounding grows in a dense
/// bed over a run. Summed by partner id the runs agree bit for bit ([`PARTNER`]).
const RANKS_TOL: f64 = 1e-6;

/// How close a run on several ranks must come to the single process: `values` for the
/// particle datasets, wall fields, probes and removed rows; `status` for the status
/// columns, of which the pair sums ([`DOUBLE_COUNTED`]) only when `pairs_once`.
struct Tol {
    values: f64,
    status: f64,
    pairs_once: bool,
}

/// The default sum order (`simulation.sum_order = "list"`): see [`RANKS_TOL`].
const LIST: Tol = Tol {
    values: RANKS_TOL,
    status: RANKS_TOL,
    pairs_once: false,
};

/// Sums by partner id: every particle value and wall field bit for bit; the status sums
/// over particles and pairs are each rank's sum added over the ranks, so they agree to
/// rounding only (relative 1e-12), and a pair across a cut is counted once.
const PARTNER: Tol = Tol {
    values: 0.0,
    status: 1e-12,
    pairs_once: true,
};

/// Status quantities summed over the pairs of each rank: in the default sum order a pair
/// across a cut is counted on both of its ranks, so these are left out of that comparison
/// of several ranks (on one rank they are compared bit for bit); by partner id a pair is
/// counted once, on the rank of its first body, and they are compared like the others.
const DOUBLE_COUNTED: [&str; 3] = ["contacts", "elastic_energy", "stiffness_work"];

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

/// `thermogran run case.toml --output out --threads 2 --quiet` in `dir` (with `extra`
/// arguments), by `launcher` (the binary and its leading arguments).
fn run_in(dir: &Path, launcher: &[String], extra: &[&str]) -> Output {
    let mut c = Command::new(&launcher[0]);
    c.args(&launcher[1..])
        .args([
            "run",
            "case.toml",
            "--output",
            "out",
            "--threads",
            "2",
            "--quiet",
        ])
        .args(extra)
        .current_dir(dir);
    c.output().unwrap()
}

/// The case `text` run in a new directory `name` by `launcher`; its output directory.
fn run_case(name: &str, text: &str, launcher: &[String]) -> PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("case.toml"), text).unwrap();
    let o = run_in(&dir, launcher, &["--overwrite"]);
    assert!(o.status.success(), "{name}, {launcher:?}: {}", stderr(&o));
    dir.join("out")
}

/// `mpirun -np np` of the feature binary, as launcher words.
fn ranks(bin: &Path, np: usize) -> Vec<String> {
    mpirun(&np.to_string(), bin)
}

/// The files a run writes that hold its results.
const RESULTS: [&str; 4] = ["status.csv", "probes.csv", "removed.csv", "checkpoint.bin"];

/// Each result file of `got` the same bytes as `base`'s.
fn same_bytes(name: &str, base: &Path, got: &Path) {
    for f in RESULTS.iter().chain(&["result.h5"]) {
        let read = |d: &Path| std::fs::read(d.join(f)).ok();
        let b = read(base);
        if *f != "removed.csv" && *f != "probes.csv" {
            assert!(b.is_some(), "{name}: no {f}");
        }
        assert!(
            read(got) == b,
            "{name}: {f} of {} differs from the single process's",
            got.display()
        );
    }
}

/// A frame of `result.h5`: its time and step, each particle's values by id (every
/// dataset of the frame but the ids, in name order), each wall field by mesh and name.
#[derive(Debug)]
struct Frame {
    time: f64,
    step: u64,
    bodies: BTreeMap<u64, Vec<f64>>,
    /// The names of the particle values, per dataset (and its width).
    columns: Vec<(String, usize)>,
    walls: BTreeMap<String, Vec<f64>>,
}

fn attr_f64(a: &hdf5_pure::AttrValue) -> f64 {
    match a {
        hdf5_pure::AttrValue::F64(t) => *t,
        other => panic!("a float attribute, found {other:?}"),
    }
}

fn attr_u64(a: &hdf5_pure::AttrValue) -> u64 {
    match a {
        hdf5_pure::AttrValue::U64(t) => *t,
        other => panic!("an integer attribute, found {other:?}"),
    }
}

/// The frames of the `result.h5` in `out`.
fn frames(out: &Path) -> Vec<Frame> {
    let file = hdf5_pure::File::open(out.join("result.h5")).unwrap();
    let names = file.group("particles/frames").unwrap().groups().unwrap();
    let meshes = file.group("walls").unwrap().groups().unwrap();
    let mut all = Vec::new();
    for f in names {
        let g = format!("particles/frames/{f}");
        let attrs = file.group(&g).unwrap().attrs().unwrap();
        let ids = file
            .dataset(&format!("{g}/id"))
            .unwrap()
            .read_u64()
            .unwrap();
        let n = ids.len();
        let mut bodies: BTreeMap<u64, Vec<f64>> = ids.iter().map(|&i| (i, Vec::new())).collect();
        let mut columns = Vec::new();
        let mut sets = file.group(&g).unwrap().datasets().unwrap();
        sets.sort();
        for d in sets
            .iter()
            .filter(|d| !["id", "index"].contains(&d.as_str()))
        {
            let v = file
                .dataset(&format!("{g}/{d}"))
                .unwrap()
                .read_f64()
                .unwrap();
            let w = v.len().checked_div(n).unwrap_or(1);
            for (k, id) in ids.iter().enumerate() {
                bodies
                    .get_mut(id)
                    .unwrap()
                    .extend_from_slice(&v[w * k..w * (k + 1)]);
            }
            columns.push((d.clone(), w));
        }
        let mut walls = BTreeMap::new();
        for m in &meshes {
            let wg = format!("walls/{m}/frames/{f}");
            let Ok(group) = file.group(&wg) else { continue };
            for d in group.datasets().unwrap() {
                let v = file
                    .dataset(&format!("{wg}/{d}"))
                    .unwrap()
                    .read_f64()
                    .unwrap();
                walls.insert(format!("{m}/{d}"), v);
            }
        }
        all.push(Frame {
            time: attr_f64(&attrs["time"]),
            step: attr_u64(&attrs["step"]),
            bodies,
            columns,
            walls,
        });
    }
    all
}

/// `status.csv` of `out`: the column names and the rows.
fn status(out: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(out.join("status.csv")).unwrap();
    let mut lines = text.lines();
    let names = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (names, rows)
}

/// Whether `a` is `b` to `tol` of `scale` (equal when `tol` is 0, NaN matching NaN).
fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    a == b || (a.is_nan() && b.is_nan()) || (a - b).abs() <= tol * scale
}

/// The largest magnitude of `v` (at least the smallest positive number).
fn scale(v: impl Iterator<Item = f64>) -> f64 {
    v.map(f64::abs)
        .filter(|x| x.is_finite())
        .fold(f64::MIN_POSITIVE, f64::max)
}

/// The run in `got` gives the results of `base` to `tol`: the same frames (time, step,
/// particles by id, every particle value and wall field) and status rows.
fn same_results(name: &str, base: &Path, got: &Path, tol: &Tol) {
    let (fb, fg) = (frames(base), frames(got));
    assert_eq!(fb.len(), fg.len(), "{name}: frames");
    for (k, (b, g)) in fb.iter().zip(&fg).enumerate() {
        same_frame(&format!("{name}: frame {k}"), b, g, tol);
    }
    same_status(name, base, got, tol);
    // the probes and the removed particles by id (the rows of one id in time order;
    // particles that leave in the same step may be listed in another order)
    for f in ["probes.csv", "removed.csv"] {
        same_by_id(&format!("{name}: {f}"), &base.join(f), &got.join(f), tol);
    }
}

/// Frame `g` is frame `b` to `tol`: time, step, particles by id, every particle value and
/// wall field; `what` names the frame in the messages.
fn same_frame(what: &str, b: &Frame, g: &Frame, tol: &Tol) {
    assert_eq!((b.time, b.step), (g.time, g.step), "{what}");
    assert_eq!(
        b.bodies.keys().collect::<Vec<_>>(),
        g.bodies.keys().collect::<Vec<_>>(),
        "{what}'s particles"
    );
    assert_eq!(b.columns, g.columns, "{what}'s datasets");
    let mut at = 0;
    for (col, w) in &b.columns {
        let s = scale(b.bodies.values().flat_map(|v| v[at..at + w].to_vec()));
        for (id, vb) in &b.bodies {
            let vg = &g.bodies[id];
            for j in at..at + w {
                assert!(
                    close(vg[j], vb[j], s, tol.values),
                    "{what}, particle {id}, {col}: {} vs {}",
                    vg[j],
                    vb[j]
                );
            }
        }
        at += w;
    }
    assert_eq!(
        b.walls.keys().collect::<Vec<_>>(),
        g.walls.keys().collect::<Vec<_>>(),
        "{what}'s wall fields"
    );
    for (f, vb) in &b.walls {
        let s = scale(vb.iter().copied());
        for (x, y) in g.walls[f].iter().zip(vb) {
            assert!(close(*x, *y, s, tol.values), "{what}, {f}: {x} vs {y}");
        }
    }
}

/// The status rows of the run in `got` are those of `base` to `tol` (the quantities that
/// ranks count twice only with `tol.pairs_once`).
fn same_status(name: &str, base: &Path, got: &Path, tol: &Tol) {
    let ((nb, rb), (ng, rg)) = (status(base), status(got));
    assert_eq!(nb, ng, "{name}: status columns");
    assert_eq!(rb.len(), rg.len(), "{name}: status rows");
    for (c, q) in nb.iter().enumerate() {
        if !tol.pairs_once && DOUBLE_COUNTED.contains(&q.as_str()) {
            continue;
        }
        let s = scale(rb.iter().map(|r| r[c]));
        for (k, (x, y)) in rg.iter().zip(&rb).enumerate() {
            assert!(
                close(x[c], y[c], s, tol.status),
                "{name}: status row {k}, {q}: {} vs {}",
                x[c],
                y[c]
            );
        }
    }
}

/// The CSV file `got` has the rows of `base` by id to `tol`; `what` names it in the
/// messages.
fn same_by_id(what: &str, base: &Path, got: &Path, tol: &Tol) {
    let (b, g) = (by_id(base), by_id(got));
    assert_eq!(
        b.keys().collect::<Vec<_>>(),
        g.keys().collect::<Vec<_>>(),
        "{what}: the rows"
    );
    let width = b.values().next().map_or(0, Vec::len);
    for c in 0..width {
        let s = scale(b.values().map(|r| r[c]));
        for (k, r) in &b {
            assert!(
                close(g[k][c], r[c], s, tol.values),
                "{what}, particle {k:?}, column {c}: {} vs {}",
                g[k][c],
                r[c]
            );
        }
    }
}

/// The rows of a CSV file with an `id` column (none if there is no file) by id and the
/// row's place among that id's rows.
fn by_id(path: &Path) -> BTreeMap<(u64, usize), Vec<f64>> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return BTreeMap::new();
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = header.iter().position(|h| *h == "id").unwrap();
    let mut rows = BTreeMap::new();
    let mut seen: BTreeMap<u64, usize> = BTreeMap::new();
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let id = v[at] as u64;
        let k = seen.entry(id).or_default();
        rows.insert((id, *k), v);
        *k += 1;
    }
    rows
}

/// The case texts of the comparisons: three_particles (its spheres collide across the cut
/// at x = 0), drum_short cut short when its spheres have landed in the turning drum (a
/// bed of some 230 pair and 60 wall contacts, surface heating into the tracked wall) and
/// hopper_short cut short while its spheres settle onto the closed gate (the first pair
/// and wall contacts).
fn cases() -> [(&'static str, String); 3] {
    [
        (
            "three_particles",
            std::fs::read_to_string("cases/three_particles.toml").unwrap(),
        ),
        (
            "drum_short",
            crate::common::edited_case("drum_short", &[("end_time", "end_time = 0.1")]),
        ),
        (
            "hopper_short",
            crate::common::edited_case("hopper_short", &[("end_time", "end_time = 0.1")]),
        ),
    ]
}

/// One test, so that while it builds the feature binary it holds one test thread, and
/// its runs under mpirun take the cores one after the other.
#[test]
fn runs_on_1_2_and_3_mpi_ranks_give_the_single_process_results() {
    let Some(bin) = mpi_binary() else { return };
    let single = vec![env!("CARGO_BIN_EXE_thermogran").to_string()];
    let alone = vec![bin.display().to_string()];
    let mut drum = None;
    for (name, text) in cases() {
        let base = run_case(&format!("mpi-{name}-single"), &text, &single);
        let own = run_case(&format!("mpi-{name}-alone"), &text, &alone);
        same_bytes(&format!("{name}, alone"), &base, &own);
        for np in 1..=3 {
            let got = run_case(&format!("mpi-{name}-{np}"), &text, &ranks(bin, np));
            if np == 1 {
                same_bytes(&format!("{name}, 1 rank"), &base, &got);
            } else {
                same_results(&format!("{name}, {np} ranks"), &own, &got, &LIST);
            }
        }
        if name == "drum_short" {
            drum = Some((text, own));
        }
    }
    let (text, whole) = drum.unwrap();
    a_checkpoint_of_2_ranks_continues_on_1_and_3(bin, &text, &whole);
    summed_by_partner_2_and_3_ranks_are_the_single_process_bit_for_bit(bin, &text);
    a_half_drained_hopper_is_balanced(bin);
    a_rank_count_the_domain_cannot_take_is_refused(bin);
}

/// drum_short to half its cut-short end on 2 ranks, then continued from its checkpoint on
/// 1 and on 3 ranks: the uninterrupted run's results (`whole`).
fn a_checkpoint_of_2_ranks_continues_on_1_and_3(bin: &Path, text: &str, whole: &Path) {
    let half = text.replace("end_time = 0.1", "end_time = 0.05");
    assert_ne!(half, text);
    let first = run_case("mpi-restart-2", &half, &ranks(bin, 2));
    for np in [1, 3] {
        let dir = scratch(&format!("mpi-restart-2-{np}"));
        let out = dir.join("out");
        std::fs::create_dir_all(&out).unwrap();
        for f in std::fs::read_dir(&first).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, out.join(f.file_name().unwrap())).unwrap();
        }
        std::fs::write(dir.join("case.toml"), text).unwrap();
        let o = run_in(&dir, &ranks(bin, np), &["--restart"]);
        assert!(o.status.success(), "restart on {np} ranks: {}", stderr(&o));
        same_results(&format!("2 ranks, then {np}"), whole, &out, &LIST);
    }
}

/// drum_short cut short (surface heating into the tracked wall) with its sums by partner
/// id: on 2 and 3 ranks every frame's particles and wall fields are the single process's
/// bits ([`PARTNER`]).
fn summed_by_partner_2_and_3_ranks_are_the_single_process_bit_for_bit(bin: &Path, text: &str) {
    let text = text.replace("[simulation]", "[simulation]\nsum_order = \"partner\"");
    let single = run_case("mpi-partner-alone", &text, &[bin.display().to_string()]);
    for np in [2, 3] {
        let got = run_case(&format!("mpi-partner-{np}"), &text, &ranks(bin, np));
        same_results(&format!("by partner, {np} ranks"), &single, &got, &PARTNER);
    }
}

/// A hopper of 400 spheres with its gate opened at once, run until about half have
/// left: the particles still in on each of 3 ranks differ by at most 10 % (the slabs are
/// cut by the particle count at every neighbour build).
fn a_half_drained_hopper_is_balanced(bin: &Path) {
    let text = crate::common::edited_case(
        "hopper_short",
        &[
            ("end_time", "end_time = 0.18"),
            ("count", "count = 400"),
            ("remove_at", "remove_at = 0.02"),
            ("probes", "probes = []"),
            ("every", "every = 0.06"),
            ("status_every", "status_every = 0.02"),
        ],
    );
    let dir = scratch("mpi-hopper-balance");
    std::fs::write(dir.join("case.toml"), &text).unwrap();
    let o = run_in(&dir, &ranks(bin, 3), &["--overwrite"]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let (names, rows) = status(&dir.join("out"));
    let left = rows.last().unwrap()[names.iter().position(|n| n == "particles").unwrap()];
    assert!(
        (100.0..=300.0).contains(&left),
        "{left} of 400 left: not half drained"
    );
    let line = e
        .lines()
        .find_map(|l| l.strip_prefix("particles per rank at the end: "))
        .unwrap_or_else(|| panic!("no count per rank: {e}"));
    let n: Vec<f64> = line.split(' ').map(|v| v.parse().unwrap()).collect();
    assert_eq!(n.len(), 3, "{line}");
    assert_eq!(n.iter().sum::<f64>(), left, "{line}");
    let (lo, hi) = (
        n.iter().copied().fold(f64::MAX, f64::min),
        n.iter().copied().fold(0.0, f64::max),
    );
    assert!(hi - lo <= 0.1 * hi, "the ranks' particles: {line}");
}

/// three_particles with spheres of 9 mm radius: slabs must each be a diameter and the skin
/// thick, so its 10 cm wide domain takes at most 5 ranks; 6 are refused by rank 0 with
/// the rule, once, every rank failing.
fn a_rank_count_the_domain_cannot_take_is_refused(bin: &Path) {
    let dir = scratch("mpi-refused");
    let text = std::fs::read_to_string("cases/three_particles.toml")
        .unwrap()
        .replace("radius = 0.005", "radius = 0.009")
        .replace(
            "domain = { min = [-0.5, -0.5, -0.5], max = [0.5, 0.5, 0.5] }",
            "domain = { min = [-0.07, -0.02, -0.02], max = [0.03, 0.02, 0.02] }",
        );
    std::fs::write(dir.join("case.toml"), text).unwrap();
    let o = run_in(&dir, &ranks(bin, 6), &["--overwrite"]);
    assert!(!o.status.success(), "6 ranks ran");
    let e = stderr(&o);
    let msg = "error: 6 ranks cannot share the domain: slabs along its longest axis (x";
    assert_eq!(e.matches(msg).count(), 1, "{e}");
    assert!(e.contains("run with fewer ranks"), "{e}");
    assert!(!dir.join("out").join("status.csv").exists());
}
