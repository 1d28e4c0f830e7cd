//! Case-file errors: every bad case under `tests/golden/bad_cases/NAME.toml` must fail with
//! a message that names the file and contains every line of `NAME.expected`; the good case
//! must pass.

use std::path::{Path, PathBuf};
use thermogran::case::validate::nearest;
use thermogran::case::{parse_case, CaseError};

fn golden() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// The `.toml` files of `tests/golden/<sub>`, sorted; at least `min` of them.
fn golden_cases(sub: &str, min: usize) -> Vec<PathBuf> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(golden().join(sub))
        .unwrap_or_else(|e| panic!("tests/golden/{sub}: {e}"))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= min, "only {} cases in {sub}", names.len());
    names
}

fn good_text() -> String {
    std::fs::read_to_string(golden().join("good_case.toml")).expect("good_case.toml")
}

#[test]
fn good_case_passes() {
    let path = golden().join("good_case.toml");
    let case = parse_case(&good_text(), &path);
    assert!(case.is_ok(), "good case rejected: {}", case.unwrap_err());
}

#[test]
fn bad_cases_fail_with_the_expected_message() {
    let names = golden_cases("bad_cases", 20);
    let mut failures = Vec::new();
    for case in &names {
        let text = std::fs::read_to_string(case).expect("bad case");
        let expected_path = case.with_extension("expected");
        let expected = std::fs::read_to_string(&expected_path)
            .unwrap_or_else(|_| panic!("missing {}", expected_path.display()));
        let msg = match parse_case(&text, case) {
            Ok(_) => {
                failures.push(format!("{}: accepted", case.display()));
                continue;
            }
            Err(e) => e.to_string(),
        };
        let file_name = case.file_name().unwrap().to_string_lossy().to_string();
        if !msg.contains(&file_name) {
            failures.push(format!(
                "{}: message does not name the file:\n{msg}",
                case.display()
            ));
        }
        for line in expected.lines().map(str::trim).filter(|l| !l.is_empty()) {
            if !msg.contains(line) {
                failures.push(format!(
                    "{}: message lacks {line:?}; message:\n{msg}",
                    case.display()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n\n"));
}

#[test]
fn invalid_errors_carry_the_dotted_key() {
    let text = good_text()
        .replace("probes = [1, 2, 3, 112]", "probes = [50, 51]")
        .replace("poissonsRatio = 0.29", "poissonsRatio = 0.7");
    match parse_case(&text, Path::new("x.toml")) {
        Err(CaseError::Invalid { key, rule, file }) => {
            assert_eq!(key, "material[1].poissonsRatio");
            assert!(rule.contains("below 0.5") && rule.contains("0.7"), "{rule}");
            assert_eq!(file, PathBuf::from("x.toml"));
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn syntax_error_names_line_and_key_path() {
    let text = good_text()
        .replace("probes = [1, 2, 3, 112]", "probes = [50, 51]")
        .replace("thermalCapacity = 470.0", "thermalCapacty = 470.0");
    let line = text
        .lines()
        .position(|l| l.starts_with("thermalCapacty"))
        .unwrap()
        + 1;
    match parse_case(&text, Path::new("x.toml")) {
        Err(CaseError::Syntax { message, .. }) => {
            assert!(
                message.contains(&format!("line {line}, column 1")),
                "{message}"
            );
            assert!(
                message.contains("unknown key `thermalCapacty` in `material[1]`; did you mean `thermalCapacity`?"),
                "{message}"
            );
        }
        other => panic!("expected Syntax, got {other:?}"),
    }
}

#[test]
fn never_panics_on_mangled_cases() {
    let good = good_text();
    let lines: Vec<&str> = good.lines().collect();
    let path = Path::new("mangled.toml");
    for i in 0..lines.len() {
        // The file cut after line i, line i removed, and line i's value replaced.
        let _ = parse_case(&lines[..i].join("\n"), path);
        let mut without = lines.clone();
        without.remove(i);
        let _ = parse_case(&without.join("\n"), path);
        if let Some((key, _)) = lines[i].split_once('=') {
            for v in [
                "-1",
                "0",
                "nan",
                "inf",
                "-inf",
                "\"x\"",
                "[]",
                "{}",
                "1979-05-27",
                "[1e400]",
                "9223372036854775807",
            ] {
                let mut changed = lines.clone();
                let replaced = format!("{key}= {v}");
                changed[i] = &replaced;
                let _ = parse_case(&changed.join("\n"), path);
            }
        }
    }
    for text in [
        "",
        "\u{0}",
        "[",
        "version = 1\n[simulation",
        "é = 1",
        "a.b.c = 1\n[a]\n",
    ] {
        assert!(parse_case(text, path).is_err());
    }
}

#[test]
fn nearest_suggests_plausible_typos() {
    let keys = ["name", "youngsModulus", "poissonsRatio", "density"];
    assert_eq!(nearest("youngModulus", &keys), Some("youngsModulus"));
    assert_eq!(nearest("poissonRatio", &keys), Some("poissonsRatio"));
    assert_eq!(nearest("Density", &keys), Some("density"));
    assert_eq!(nearest("densty", &keys), Some("density"));
    assert_eq!(nearest("name", &keys), Some("name"));
    assert_eq!(nearest("colour", &keys), None);
    assert_eq!(nearest("fast", &["auto"]), None);
    assert_eq!(nearest("hertzz", &["hertz", "hooke"]), Some("hertz"));
    assert_eq!(
        nearest(
            "kinetic_enrgy",
            &["time", "kinetic_energy", "potential_energy"]
        ),
        Some("kinetic_energy")
    );
    assert_eq!(nearest("anything", &[]), None);
    // Ties go to the first candidate.
    assert_eq!(nearest("ab", &["ax", "ay"]), Some("ax"));
}

#[test]
fn particle_id_rules() {
    use thermogran::case::validate::{explicit_particle_ids, inserted_particle_ids};
    let case = parse_case(&good_text(), Path::new("good.toml")).expect("good case");
    assert_eq!(explicit_particle_ids(&case.file), vec![1, 2]);
    assert_eq!(inserted_particle_ids(&case.file), 3..=112);
    // Explicit ids move the inserted range past the largest one.
    let text = good_text()
        .replace("probes = [1, 2, 3, 112]", "probes = [50, 51]")
        .replace(
            "[[particle]]\nposition = [0.01",
            "[[particle]]\nid = 50\nposition = [0.01",
        );
    let case = parse_case(&text, Path::new("ids.toml")).expect("ids case");
    assert_eq!(explicit_particle_ids(&case.file), vec![1, 50]);
    assert_eq!(inserted_particle_ids(&case.file), 51..=160);
}

/// The text of `cases/three_particles.toml`.
fn three_particles() -> String {
    std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("cases/three_particles.toml"),
    )
    .unwrap()
}

/// A run of more than `MANY_STEPS` steps is warned about, with the step count and the
/// smallest radius (the usual slip: a radius in mm written as m); the case as written is not.
#[test]
fn an_absurd_step_count_is_warned_about() {
    use thermogran::setup::timestep::MANY_STEPS;
    let dir = crate::common::scratch("many-steps");
    let text = three_particles();
    let scene = crate::common::scene_in(&dir, &text);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let steps = scene.timestep.steps;
    assert!(steps < MANY_STEPS);
    // one sphere a million times smaller: every time-step limit (t_R, t_H and the travel
    // time are all ∝ R at a given material and speed) and with it the count scale a
    // million-fold
    let tiny = text.replacen("radius = 0.005", "radius = 0.005e-6", 1);
    let scene = crate::common::scene_in(&dir, &tiny);
    let ts = &scene.timestep;
    let ratio = ts.steps / steps;
    assert!(
        (ratio / 1e6 - 1.0).abs() < 1e-3,
        "{} / {steps} steps",
        ts.steps
    );
    assert!(ts.steps > MANY_STEPS, "{} steps", ts.steps);
    let w = scene
        .warnings
        .iter()
        .find(|w| w.starts_with("simulation.end_time"))
        .unwrap_or_else(|| panic!("no warning in {:?}", scene.warnings));
    assert!(w.contains("steps") && w.contains("5.0000e-9 m"), "{w}");
}

/// A modulus beyond double precision's range (Y*² overflows, t_H = 0) is refused before
/// the run, naming the material's key, instead of a run of zero-length steps.
#[test]
fn a_modulus_that_overflows_the_time_step_is_refused() {
    use thermogran::setup::build_scene;
    let dir = crate::common::scratch("overflow-modulus");
    let text = three_particles().replace("youngsModulus = 5.0e6", "youngsModulus = 1e308");
    let path = dir.join("case.toml");
    let case = parse_case(&text, &path).expect("valid as a case file");
    let msg = match build_scene(case) {
        Ok(s) => panic!("accepted with dt = {:e} s", s.timestep.dt),
        Err(e) => e.to_string(),
    };
    for needle in [
        "case.toml",
        "material[0].youngsModulus",
        "Hertz contact time",
        "1e308 Pa",
    ] {
        assert!(msg.contains(needle), "lacks {needle:?}: {msg}");
    }
}

/// An output interval below the time step writes every step: a warning names the key and
/// the count (the three-particle case has 1024 steps of 5.86e-5 s to 0.06 s).
#[test]
fn an_output_interval_below_the_time_step_is_warned_about() {
    let dir = crate::common::scratch("short-interval");
    let text = three_particles();
    assert!(crate::common::scene_in(&dir, &text).warnings.is_empty());
    let short = text.replace("status_every = 0.001", "status_every = 1e-9");
    let scene = crate::common::scene_in(&dir, &short);
    let steps = (0.06 / scene.timestep.dt).round();
    assert!(scene.timestep.dt > 1e-9);
    let w = scene
        .warnings
        .iter()
        .find(|w| w.starts_with("output.status_every"))
        .unwrap_or_else(|| panic!("no warning in {:?}", scene.warnings));
    assert!(
        w.contains("every step") && w.contains(&format!("{steps:.0} of them")),
        "{w}"
    );
}

/// A file that cannot be read: the message names it and gives the system's reason once,
/// also as the command line prints it (the error with its chain of causes, `{:#}`).
#[test]
fn an_unreadable_file_is_named_with_its_reason_once() {
    let missing = std::env::temp_dir().join("thermogran-test-no-such-case.toml");
    let case = thermogran::case::load_case(&missing).expect_err("no such file");
    let stl = thermogran::mesh::import::read_stl_triangles(&missing.with_extension("stl"))
        .expect_err("no such file");
    for (msg, name) in [
        (format!("{:#}", anyhow::Error::new(case)), "toml"),
        (format!("{:#}", anyhow::Error::new(stl)), "stl"),
    ] {
        assert!(
            msg.contains(&format!("thermogran-test-no-such-case.{name}")),
            "{msg}"
        );
        // ENOENT's reason, once
        assert_eq!(msg.matches("(os error 2)").count(), 1, "{msg}");
    }
}

/// A cause from another library (the collision library refusing a wall's triangles, TOML
/// refusing a study's case text, rayon refusing a pool) is in the message and not also in
/// the error chain: as the command line prints an error (`{:#}`), it appears once.
#[test]
fn a_cause_from_another_library_is_printed_once() {
    use thermogran::mesh::{import::RawMesh, motion::Motion, wall::WallMesh};
    let empty = RawMesh {
        vertices: vec![[0.0; 3]; 3],
        triangles: Vec::new(),
    };
    let wall = WallMesh::new("plate".into(), 0, &empty, 0.25, Motion::default())
        .expect_err("a wall without triangles");
    let wall_reason = wall.cause.to_string();
    let not_toml = "= 1".parse::<toml::Table>().expect_err("not TOML");
    let toml_reason = not_toml.to_string();
    let study = thermogran::study::StudyError::CaseText {
        what: "drum".into(),
        cause: not_toml,
    };
    // a pool can be installed as the global one once only
    let _ = rayon::ThreadPoolBuilder::new().build_global();
    let pool = rayon::ThreadPoolBuilder::new()
        .build_global()
        .expect_err("a second global pool");
    let pool_reason = pool.to_string();
    let pool = thermogran::error::Error::ThreadPool {
        threads: 2,
        cause: pool,
    };
    for (e, reason) in [
        (anyhow::Error::new(wall), wall_reason),
        (anyhow::Error::new(study), toml_reason),
        (anyhow::Error::new(pool), pool_reason),
    ] {
        let msg = format!("{e:#}");
        assert!(!reason.is_empty());
        assert_eq!(msg.matches(&reason).count(), 1, "{msg}");
    }
}

/// Cases that parse but fail or warn once their meshes are loaded and the scene is built:
/// `tests/golden/scene_cases/NAME.toml` with `NAME.expected`, whose first line is `error`
/// or `warning` and whose other lines must all be in the error message, or in one of the
/// warnings `run` prints (each of which must name the case file).
#[test]
fn scene_cases_fail_or_warn_with_the_expected_message() {
    let names = golden_cases("scene_cases", 4);
    let mut failures = Vec::new();
    for case in &names {
        let expected = std::fs::read_to_string(case.with_extension("expected")).expect("expected");
        let mut lines = expected.lines().map(str::trim).filter(|l| !l.is_empty());
        let kind = lines.next().expect("first line: error or warning");
        let built = thermogran::case::load_case(case)
            .map_err(thermogran::error::Error::from)
            .and_then(thermogran::setup::build_scene);
        let texts: Vec<String> = match (kind, built) {
            ("error", Err(e)) => vec![format!("{:#}", anyhow::Error::new(e))],
            ("warning", Ok(scene)) => thermogran::driver::warnings(&scene, true),
            (k, Ok(_)) => {
                failures.push(format!("{}: built, expected {k}", case.display()));
                continue;
            }
            (k, Err(e)) => {
                failures.push(format!("{}: expected {k}, failed: {e}", case.display()));
                continue;
            }
        };
        let name = case.file_name().unwrap().to_string_lossy().to_string();
        let wanted: Vec<&str> = lines.collect();
        let hit = texts
            .iter()
            .any(|t| t.contains(&name) && wanted.iter().all(|l| t.contains(l)));
        if !hit {
            failures.push(format!(
                "{}: no {kind} naming the file with all of {wanted:?}; got:\n{}",
                case.display(),
                texts.join("\n")
            ));
        }
    }
    assert!(failures.is_empty(), "\n{}", failures.join("\n\n"));
}
