//! Helpers shared by the physics tests: build scenes from case text through the public path.

use std::path::PathBuf;
use thermogran::setup::{build_scene, Scene};
use thermogran::sim::Simulation;

/// A scratch directory unique to the test.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("thermogran-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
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
