//! The `--quick` accuracy study: it writes the report, the run table and the plot, and its
//! errors behave as the physics demands.

use crate::common::scratch;
use std::time::Instant;
use thermogran::study::series::{Series, Sweep};
use thermogran::study::setting::{Dt, Normal};
use thermogran::study::{accuracy, AccuracyOptions, AccuracyReport};

fn series<'a>(r: &'a AccuracyReport, q: &str, n: Normal) -> &'a Series {
    r.series(q, n, Sweep::Dt)
        .unwrap_or_else(|| panic!("no series {q} ({})", n.name()))
}

/// Errors by fraction of t_R, coarsest first.
fn errors(s: &Series) -> Vec<(f64, f64)> {
    s.fractions().map(|(f, p)| (f, p.error)).collect()
}

/// The finer half of the time steps are all more accurate than the coarser half, and the
/// finest at least 10× more than the coarsest.
fn converges(s: &Series) {
    let e = errors(s);
    assert!(e.len() >= 3, "{}: {e:?}", s.label());
    assert!(
        e.windows(2).all(|w| w[0].0 > w[1].0),
        "not coarsest first: {e:?}"
    );
    let (n, h) = (e.len(), e.len() / 2);
    let fine = e[n - h..].iter().map(|x| x.1).fold(0.0, f64::max);
    let coarse = e[..h].iter().map(|x| x.1).fold(f64::INFINITY, f64::min);
    assert!(
        fine < coarse && e[n - 1].1 * 10.0 < e[0].1,
        "{}: the error does not shrink with dt: {e:?}",
        s.label()
    );
}

#[test]
fn quick_accuracy_study_errors_behave_as_physics_demands() {
    let dir = scratch("study-quick");
    let t0 = Instant::now();
    let r = accuracy(&AccuracyOptions {
        quick: true,
        output: dir.clone(),
        progress: false,
    })
    .unwrap();
    let seconds = t0.elapsed().as_secs_f64();
    // printed, not asserted: a speed figure belongs to a benchmark, not to a test
    eprintln!("quick study: {} runs in {seconds:.1} s", r.records.len());

    written_beside(&dir, &r);
    impacts_and_pile_converge(&r);
    dense_scenes_differ_from_their_finest_step(&r);
    unsafe_steps_only_where_allowed(&r);
    skin_changes_the_cost_not_the_result(&r);
    std::fs::remove_dir_all(&dir).ok();
}

/// The report, the run table and the plot are written into `dir`.
fn written_beside(dir: &std::path::Path, r: &AccuracyReport) {
    let md = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
    for needle in [
        "![error against cost](accuracy.png)",
        "## The defaults, and why",
        "## Every run",
        "[accuracy_runs.csv](accuracy_runs.csv)",
    ] {
        assert!(md.contains(needle), "accuracy.md lacks {needle:?}");
    }
    // every run in the CSV beside it: one row per run and quantity (one for a failed run)
    let runs = std::fs::read_to_string(dir.join("accuracy_runs.csv")).unwrap();
    assert!(runs.starts_with(thermogran::study::report::RUNS_HEADER));
    assert!(runs.contains("\nChung & Ooi tests 1-2,T1 glass,hertz,0.02 t_R,0.5,1,"));
    let rows: usize = r.records.iter().map(|x| x.measures.len().max(1)).sum();
    assert_eq!(runs.lines().count(), rows + 1);
    let png = image::open(dir.join("accuracy.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1800, 1160));
    assert!(
        r.records.iter().all(|x| x.failure.is_none()),
        "a run failed"
    );
}

/// Chung & Ooi: δmax, Fmax, t_c and e converge with dt under both laws, and the
/// rebound restitution at the finest dt is the input e within 0.5 %; the impact heat and
/// the frictionless pile's budget converge too.
fn impacts_and_pile_converge(r: &AccuracyReport) {
    for n in Normal::ALL {
        for q in ["δmax", "Fmax", "t_c", "e=0.5", "heat, two spheres"] {
            converges(series(r, q, n));
        }
        let e = errors(series(r, "e=0.5", n));
        let (f, finest) = *e.last().unwrap();
        assert_eq!(f, 0.02);
        assert!(
            finest <= 0.005,
            "{}: restitution error {finest} at 0.02 t_R",
            n.name()
        );
        converges(series(r, "budget μ=0", n));
    }
    // Hertz at 0.02 t_R: the heat is the restitution loss within 0.5 %
    // (docs/physics.md#energy-consistency), and the frictionless pile's budget closes
    // within 1 % at 0.1 t_R.
    for q in ["heat, two spheres", "heat, sphere on wall"] {
        let e = series(r, q, Normal::Hertz)
            .at(Dt::Rayleigh(0.02))
            .unwrap()
            .error;
        assert!(e <= 0.005, "{q}: {e}");
    }
    let b = series(r, "budget μ=0", Normal::Hertz)
        .at(Dt::Rayleigh(0.1))
        .unwrap()
        .error;
    assert!(b <= 0.01, "frictionless budget {b}");
}

/// Hopper and drum are referred to their finest time step (0.1 t_R in --quick), whose
/// own error is zero by construction and says nothing: the two coarser steps must
/// differ from it. The heat is a sum over many contacts and converges with the step:
/// the nearer step (0.2 t_R) is closer than the farther (0.4 t_R). The discharge rate
/// of a short discharge is a count of particles in a chaotic flow: its difference
/// between steps is the flow's scatter, not a discretisation error that shrinks with
/// the step, so it is only bounded (a dense flow's rate does not depend on the step).
fn dense_scenes_differ_from_their_finest_step(r: &AccuracyReport) {
    for q in ["discharge rate", "ΔT particles", "ΔT wall"] {
        let s = series(r, q, Normal::Hertz);
        let mid = s.at(Dt::Rayleigh(0.2)).unwrap().error;
        let coarse = s.at(Dt::Rayleigh(0.4)).unwrap().error;
        eprintln!("{q}: error against 0.1 t_R {mid:.4e} at 0.2 t_R, {coarse:.4e} at 0.4 t_R");
        assert!(mid.is_finite() && mid > 0.0, "{q}: {mid}");
        if q == "discharge rate" {
            assert!(
                mid < 0.1 && coarse < 0.1,
                "{q}: {mid} at 0.2 t_R, {coarse} at 0.4 t_R"
            );
        } else {
            assert!(mid < coarse, "{q}: {mid} at 0.2 t_R, {coarse} at 0.4 t_R");
        }
    }
}

/// Explicit steps above min(0.25 t_R, t_H/8) ran with `allow_unsafe_timestep`, `auto` never.
fn unsafe_steps_only_where_allowed(r: &AccuracyReport) {
    for x in &r.records {
        match x.setting.dt {
            Dt::Rayleigh(f) if f <= 0.2 => assert!(!x.unsafe_dt, "{} at {f}", x.label),
            Dt::Auto => assert!(!x.unsafe_dt && x.dt <= x.base.safe, "{} auto", x.label),
            _ => {}
        }
    }
}

/// The skin changes the cost, not the result: the pile's budget closes the same, and a
/// larger skin rebuilds less often.
fn skin_changes_the_cost_not_the_result(r: &AccuracyReport) {
    for x in r.records.iter().filter(|x| x.setting.skin != 0.5) {
        let same = r
            .records
            .iter()
            .find(|o| o.label == x.label && o.setting.skin == 0.5 && o.setting.in_skin_sweep())
            .unwrap();
        if x.label.starts_with("pile") {
            let (a, b) = (x.measures[0].error(), same.measures[0].error());
            assert!(
                (a - b).abs() <= 1e-3,
                "{}: skin {} changed the budget error from {b} to {a}",
                x.label,
                x.setting.skin
            );
        }
        let fewer = x.builds_per_step() < same.builds_per_step();
        assert_eq!(
            fewer,
            x.setting.skin > 0.5,
            "{}: skin {} rebuilds {} per step, 0.5 {}",
            x.label,
            x.setting.skin,
            x.builds_per_step(),
            same.builds_per_step()
        );
    }
}
