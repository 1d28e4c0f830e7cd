//! Helpers shared by the physics tests: build scenes from case text through the public path.

use std::path::PathBuf;
use thermogran::setup::{build_scene, Scene};
use thermogran::sim::{Options, Simulation};

/// A scratch directory unique to the test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thermogran-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `f` run in a pool of `threads` threads (for the bitwise checks across thread counts).
pub fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// Parse, validate and resolve a case text placed in `dir`.
pub fn scene_in(dir: &std::path::Path, text: &str) -> Scene {
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    let case = thermogran::case::parse_case(text, &path).unwrap_or_else(|e| panic!("{e}"));
    build_scene(case).unwrap_or_else(|e| panic!("{e}"))
}

pub fn sim_in(dir: &std::path::Path, text: &str) -> Simulation {
    Simulation::new(&scene_in(dir, text))
}

/// The options of an energy budget: the stiffness work summed, whatever the case's status.
pub const STIFFNESS_WORK: Options = Options {
    stiffness_work: true,
    thermal_substeps: None,
};

/// Two materials, one interaction each way; `extra` is appended (meshes, particles, models).
pub fn material(name: &str, e: f64, nu: f64, rho: f64) -> String {
    format!("[[material]]\nname = \"{name}\"\nyoungsModulus = {e:e}\npoissonsRatio = {nu}\ndensity = {rho}\nthermalConductivity = 1.0\nthermalCapacity = 840.0\nelectricalResistivity = 1.0\n")
}

pub fn interaction(a: &str, b: &str, e: f64, mu: f64) -> String {
    format!("[[interaction]]\nmaterials = [\"{a}\", \"{b}\"]\ncoefficientRestitution = {e}\ncoefficientFriction = {mu}\n")
}

/// Heat transfer at `t0` without surface heating, hertz/history in both contact models.
pub fn conduction_only(t0: f64) -> String {
    format!(
        "[enable_heat_transfer]\ninitial_temperature = {t0}\n\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n"
    )
}

/// `cases/<name>.toml` with the lines that start with an edit's key replaced by its line,
/// and the meshes referred to by absolute path (so the text runs from any directory).
pub fn edited_case(name: &str, edits: &[(&str, &str)]) -> String {
    let meshes = std::fs::canonicalize("meshes").unwrap();
    let text = std::fs::read_to_string(format!("cases/{name}.toml")).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        match edits.iter().find(|(key, _)| line.starts_with(key)) {
            Some((_, new)) => out.push_str(new),
            None => out.push_str(&line.replace("../meshes/", &format!("{}/", meshes.display()))),
        }
        out.push('\n');
    }
    out
}

/// Run a case text written to `dir/case.toml` through the run driver into `dir/out`
/// (quiet; overwriting unless it is a restart); the scene and the summary.
pub fn run_text(
    dir: &std::path::Path,
    text: &str,
    restart: bool,
    stop: bool,
) -> (Scene, thermogran::driver::RunSummary) {
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    let case = thermogran::case::parse_case(text, &path).unwrap_or_else(|e| panic!("{e}"));
    let scene = build_scene(case).unwrap_or_else(|e| panic!("{e}"));
    let opts = thermogran::driver::RunOptions {
        output: Some(dir.join("out")),
        overwrite: !restart,
        quiet: true,
        restart,
    };
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(stop));
    let sum = thermogran::driver::run(&scene, &opts, stop).unwrap_or_else(|e| panic!("{e}"));
    (scene, sum)
}

/// The open-top box of the determinism pours (70 × 70 × 100 mm) as `box.stl` in `dir`.
pub fn write_pour_box(dir: &std::path::Path) {
    let bx =
        thermogran::mesh::generate::box_open_top([-0.035, -0.035, 0.0], [0.035, 0.035, 0.1], 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("box.stl"), &bx, "box").unwrap();
}
