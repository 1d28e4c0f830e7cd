//! The results table of `cases/README.md` cannot go stale: the rows of the short cases are
//! rerun here and every figure must be what a fresh run prints, to the digits written
//! (the runs are deterministic, bitwise for any thread count). When the physics changes
//! on purpose, the failure message gives the row to paste.

use std::collections::HashMap;

/// The cells of the table row of `case` (without the case name).
fn readme_row(case: &str) -> Vec<String> {
    let text = std::fs::read_to_string("cases/README.md").unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("| `{case}` |")) && l.matches('|').count() == 10)
        .unwrap_or_else(|| panic!("cases/README.md has no results row for {case}"));
    line.split('|')
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .skip(1)
        .map(String::from)
        .collect()
}

/// `v` written as `like` is: the same number of significant digits (counts with
/// thousands separators).
fn as_written(v: f64, like: &str) -> String {
    if !like.contains('.') {
        let n = format!("{}", v.round() as i64);
        let mut out = String::new();
        for (i, c) in n.chars().enumerate() {
            if i > 0 && (n.len() - i) % 3 == 0 && like.contains(',') {
                out.push(',');
            }
            out.push(c);
        }
        return out;
    }
    let decimals = like.split('.').nth(1).unwrap().len();
    format!("{v:.decimals$}")
}

fn last_row(dir: &std::path::Path) -> HashMap<String, f64> {
    let text = std::fs::read_to_string(dir.join("out/status.csv")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let last = lines.last().unwrap();
    names
        .into_iter()
        .map(String::from)
        .zip(last.split(',').map(|v| v.trim().parse::<f64>().unwrap()))
        .collect()
}

fn check(case: &str) {
    let row = readme_row(&format!("{case}.toml"));
    let dir = crate::common::scratch(&format!("readme-{case}"));
    let text = crate::common::edited_case(case, &[]);
    crate::common::run_text(&dir, &text, false, false);
    let s = last_row(&dir);
    let (t_mean, t_max) = row[7].split_once(" / ").unwrap();
    let fresh = [
        format!("{} s", as_written(s["time"], row[0].trim_end_matches(" s"))),
        as_written(s["particles"], &row[1]),
        as_written(s["removed"], &row[2]),
        as_written(s["heat_generated"], &row[3]),
        as_written(s["heat_to_particles"], &row[4]),
        as_written(s["heat_to_walls"], &row[5]),
        as_written(s["wall_heat"], &row[6]),
        format!(
            "{} / {}",
            as_written(s["mean_temperature"], t_mean),
            as_written(s["max_temperature"], t_max)
        ),
    ];
    assert_eq!(
        row,
        fresh,
        "cases/README.md is stale; a fresh run gives the row\n| `{case}.toml` | {} |",
        fresh.join(" | ")
    );
}

#[test]
fn readme_results_of_hopper_short_are_a_fresh_run() {
    check("hopper_short");
}

#[test]
fn readme_results_of_drum_short_are_a_fresh_run() {
    check("drum_short");
}

#[test]
fn numbers_are_written_as_in_the_table() {
    assert_eq!(as_written(1119.0, "1,119"), "1,119");
    assert_eq!(as_written(381.0, "381"), "381");
    assert_eq!(as_written(0.0103449, "0.0103"), "0.0103");
    assert_eq!(as_written(293.15063, "293.1506"), "293.1506");
}

/// The README's example error is the message the code gives, and its hopper has the
/// sphere count the README says.
#[test]
fn readme_examples_are_what_the_code_says() {
    let readme = std::fs::read_to_string("README.md").unwrap();
    let example = readme
        .lines()
        .find(|l| l.starts_with("cases/bad.toml: "))
        .expect("the README's example error");
    let good = std::fs::read_to_string("tests/golden/good_case.toml").unwrap();
    let bad = good.replacen("poissonsRatio = 0.3", "poissonsRatio = 0.5", 1);
    let e = thermogran::case::parse_case(&bad, std::path::Path::new("cases/bad.toml"))
        .unwrap_err()
        .to_string();
    assert_eq!(e, example);
    assert!(readme.contains("~10,000 spheres"));
    let hopper = std::fs::read_to_string("cases/hopper.toml").unwrap();
    assert!(
        hopper.lines().any(|l| l.trim() == "count = 10000"),
        "the hopper's count changed"
    );
}
