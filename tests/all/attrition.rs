//! `history/attrition` against closed forms: the mass a sliding sphere wears off
//! (Archard's law in its energy form, `Δm = k_a W_slip` with `W_slip = μ m g s = m v₀²/7`
//! from the launch to rolling), and with the mass falling as it wears
//! (`m = m₀ exp(−k_a μ g s)`) the slide still rolls after `2 v₀ / (7 μ g)` (the particle
//! keeps its velocity: the debris takes its own momentum); the mass repeated impacts wear
//! off (`Δm = k_e E_damp`, `E_damp = ½ m v² (1 − e²)` per impact); the attrition limit; the
//! shrinking at a fixed density; the energy budget with the removed mass's energy; and
//! determinism across thread counts.

use crate::common::*;
use std::f64::consts::PI;
use thermogran::sim::Simulation;

const G: f64 = 9.81;
const R: f64 = 0.005;
const RHO: f64 = 2500.0;

fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * PI * R * R * R
}

fn mat(name: &str, y: f64) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = {y:e}\npoissonsRatio = 0.3\ndensity = {RHO}\nthermalConductivity = 1.0\nthermalCapacity = 840.0\nelectricalResistivity = 1.0\n"
    )
}

/// The scene of [`case`]: the heights of flat steel plates (m), gravity along z
/// (m/s²), the restitution and friction of both interactions.
struct Plates<'a> {
    heights: &'a [f64],
    g: f64,
    e: f64,
    mu: f64,
}

/// A case with one glass sphere (`particle`: its position and velocity lines) against
/// the steel `plates` (written as STL files in `dir`), the wall contact model `model`
/// (its lines before the settings) and `settings` beyond the heating keys.
fn case(
    dir: &std::path::Path,
    plates: &Plates,
    model: &str,
    settings: &str,
    particle: &str,
) -> String {
    let Plates { heights, g, e, mu } = *plates;
    let plate = thermogran::mesh::generate::flat_plate(0.4, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let meshes: String = heights
        .iter()
        .enumerate()
        .map(|(k, z)| {
            format!(
                "[[mesh]]\nid = \"plate{k}\"\nfile = \"plate.stl\"\nmaterial = \"steel\"\ntranslate = [0.0, 0.0, {z:e}]\n"
            )
        })
        .collect();
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 1e-5\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n\
         {mp}{mw}[[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = {e}\ncoefficientFriction = {mu}\n\
         [[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = {e}\ncoefficientFriction = {mu}\n\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n\
         [wall_contact_model]\n{model}settings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\"{settings} }}\n\
         {meshes}[[particle]]\nid = 1\n{particle}radius = {R}\nmaterial = \"glass\"\n",
        mp = mat("glass", 1e7),
        mw = mat("steel", 1e7),
    )
}

/// The static overlap of the sphere resting on a plate (Hertz, `m g = 4/3 Y* sqrt(R) δ^(3/2)`).
fn static_overlap() -> f64 {
    let y_star = 1e7 / (2.0 * (1.0 - 0.09));
    (3.0 * mass() * G / (4.0 * y_star * R.sqrt())).powf(2.0 / 3.0)
}

/// The sphere launched sliding at v0 on a plate with the wall model `model`: the simulation
/// and the lever arm of the contact.
fn slide(v0: f64, mu: f64, model: &str, settings: &str, tag: &str) -> (Simulation, f64) {
    let dir = scratch(&format!("attrition-slide-{tag}"));
    let d0 = static_overlap();
    let text = case(
        &dir,
        &Plates {
            heights: &[0.0],
            g: -G,
            e: 0.5,
            mu,
        },
        model,
        settings,
        &format!(
            "position = [-0.1, 0.0, {:e}]\nvelocity = [{v0}, 0.0, 0.0]\n",
            R - d0
        ),
    );
    (sim_in(&dir, &text), R - d0)
}

/// Step until the contact point stops slipping, `v_x − ω_y c ≤ 10⁻⁴ v₀`: the time.
fn time_to_rolling(sim: &mut Simulation, lever: f64, v0: f64) -> f64 {
    for _ in 0..1_000_000 {
        sim.step().unwrap();
        let p = sim.particles();
        if p.v[0].x - p.omega[0].y * lever <= 1e-4 * v0 {
            return sim.time();
        }
    }
    panic!("never rolled");
}

/// The slide rolls after `2 v₀ / (7 μ g)` (1 %) having worn off `want` (kg, 1 %): the mass
/// worn off.
fn rolls_worn(sim: &mut Simulation, lever: f64, v0: f64, mu: f64, want: f64, what: &str) -> f64 {
    let t = time_to_rolling(sim, lever, v0);
    let t_want = 2.0 * v0 / (7.0 * mu * G);
    let got = sim.quantity("removed_mass_attrition").unwrap();
    eprintln!(
        "{what}: t_roll {t:.5e} s vs {t_want:.5e} s; removed {got:.5e} kg vs {want:.5e} kg ({:.2e})",
        rel(got, want)
    );
    assert!(
        rel(t, t_want) < 0.01,
        "{what}: rolling after {t} s, closed form {t_want} s"
    );
    assert!(
        rel(got, want) < 0.01,
        "{what}: removed {got:e} kg, closed form {want:e} kg"
    );
    got
}

fn total_energy(s: &Simulation) -> f64 {
    s.kinetic_energy() + s.potential_energy() + s.elastic_energy()
}

#[test]
fn a_slide_wears_off_the_abrasive_severity_times_the_friction_work() {
    // recorded only: the slide is that of `history`, W_slip = μ m g s = m v₀²/7
    let (v0, mu, ka) = (0.5, 0.3, 2e-6);
    let model = format!(
        "normal = \"hertz\"\ntangential = \"history/attrition\"\nabrasiveWearSeverity = {ka:e}\n"
    );
    let (mut sim, lever) = slide(v0, mu, &model, "", "record");
    let want = ka * mass() * v0 * v0 / 7.0;
    let got = rolls_worn(&mut sim, lever, v0, mu, want, "abrasive slide");
    // the per-particle record is the total, and the mass is unchanged
    assert_eq!(sim.particles().attrition.as_ref().unwrap()[0], got);
    assert_eq!(sim.particles().mass[0], mass());
}

#[test]
fn a_slide_losing_mass_keeps_its_velocity_and_rolls_after_two_v0_over_seven_mu_g() {
    // the mass falls as it wears, dm = −k_a μ m g ds: m = m₀ exp(−k_a μ g s), s = v₀²/(7 μ g)
    // from the launch to rolling; dv/dt = −μ g whatever the mass (the particle keeps its
    // velocity as it loses mass), so the rolling time is that of a constant mass
    let (v0, mu) = (0.5, 0.3);
    let ka = -(0.7f64).ln() * 7.0 / (v0 * v0); // 30 % of the mass off by rolling
    let model = format!(
        "normal = \"hertz\"\ntangential = \"history/attrition\"\nabrasiveWearSeverity = {ka:e}\n"
    );
    let (mut sim, lever) = slide(v0, mu, &model, ", changeParticleMass = \"on\"", "mass");
    let e0 = total_energy(&sim);
    let want = mass() * (1.0 - (-ka * v0 * v0 / 7.0).exp());
    let got = rolls_worn(&mut sim, lever, v0, mu, want, "slide losing mass");
    let p = sim.particles();
    assert!(rel(p.mass[0] + got, mass()) < 1e-12);
    assert_eq!(p.radius[0], R);
    assert!(rel(p.inertia[0], 0.4 * p.mass[0] * R * R) < 1e-12);
    // the rolling speed 5/7 v₀ (as with a constant mass)
    assert!(rel(p.v[0].x, 5.0 / 7.0 * v0) < 0.01, "v = {}", p.v[0].x);
    // energy: what the particle has + the heat + what the debris took = at the launch
    let e1 =
        total_energy(&sim) + sim.tally().generated() + sim.quantity("attrition_energy").unwrap();
    eprintln!("budget with wear: {:.2e}", e1 / e0 - 1.0);
    assert!(
        (e1 - e0).abs() < 0.005 * mass() * v0 * v0 / 7.0,
        "energy now {e1:e} J, at the launch {e0:e} J"
    );
}

#[test]
fn repeated_impacts_wear_off_the_erosive_severity_times_the_damping_energy() {
    // no gravity, two plates: the sphere bounces between them, losing ½ m v² (1 − e²) to
    // the normal damping at each impact
    let (v0, e, ke) = (0.5, 0.7, 3e-6);
    let dir = scratch("attrition-impacts");
    let h = 0.03;
    let text = case(
        &dir,
        &Plates {
            heights: &[0.0, h],
            g: 0.0,
            e,
            mu: 0.3,
        },
        &format!("normal = \"hertz\"\ntangential = \"history attrition\"\nerosiveWearSeverity = {ke:e}\n"),
        "",
        &format!("position = [0.0, 0.0, {:e}]\nvelocity = [0.0, 0.0, {}]\n", 0.5 * h, -v0),
    );
    let mut sim = sim_in(&dir, &text);
    // the speed after each impact (when the sphere is out of contact again)
    let mut vs = vec![v0];
    let mut touching = false;
    while vs.len() < 5 {
        sim.step().unwrap();
        let z = sim.particles().x[0].z;
        let now = z < R || z > h - R;
        if touching && !now {
            vs.push(sim.particles().v[0].z.abs());
        }
        touching = now;
        assert!(sim.time() < 1.0, "too few impacts");
    }
    let want: f64 = vs
        .windows(2)
        .map(|w| 0.5 * mass() * (w[0] * w[0] - w[1] * w[1]))
        .sum();
    let got = sim.quantity("removed_mass_attrition").unwrap();
    // the energy each impact took, from the speeds before and after, against the closed
    // form with the interaction's e
    let closed = 0.5 * mass() * v0 * v0 * (1.0 - e.powi(8)) * ke;
    eprintln!(
        "impacts: speeds {vs:?}; removed {got:.6e} kg, k_e ΔKE {:.6e} kg ({:.2e}), closed form {closed:.6e} kg ({:.2e})",
        ke * want,
        rel(got, ke * want),
        rel(got, closed)
    );
    assert!(
        rel(got, ke * want) < 0.005,
        "removed {got:e} kg vs k_e ΔKE {:e} kg",
        ke * want
    );
    assert!(
        rel(got, closed) < 0.03,
        "removed {got:e} kg vs closed form {closed:e} kg"
    );
}

#[test]
fn a_shrinking_particle_stops_at_the_attrition_limit_with_its_density() {
    let (v0, mu, limit) = (0.5, 0.3, 0.8);
    // far more wear than the limit allows: the limit is reached early in the slide
    let model = format!(
        "normal = \"hertz\"\ntangential = \"history/attrition\"\nabrasiveWearSeverity = 100.0\nerosiveWearSeverity = 100.0\nattritionLimit = {limit}\n"
    );
    let (mut sim, _) = slide(
        v0,
        mu,
        &model,
        ", changeParticleMass = \"on\", changeParticleSize = \"on\"",
        "limit",
    );
    for _ in 0..20_000 {
        sim.step().unwrap();
    }
    let p = sim.particles();
    let removed = sim.quantity("removed_mass_attrition").unwrap();
    assert!(
        rel(removed, (1.0 - limit) * mass()) < 1e-12,
        "removed {removed:e} kg"
    );
    assert!(rel(p.mass[0], limit * mass()) < 1e-12);
    assert!(
        rel(p.radius[0], R * limit.cbrt()) < 1e-12,
        "radius {}",
        p.radius[0]
    );
    let rho = p.mass[0] / (4.0 / 3.0 * PI * p.radius[0].powi(3));
    assert!(rel(rho, RHO) < 1e-12);
    // it rests on the plate with its smaller radius, still in contact
    assert!(
        p.x[0].z < p.radius[0] && p.x[0].z > 0.9 * p.radius[0],
        "z = {}",
        p.x[0].z
    );
    assert_eq!(sim.quantity("wall_contacts"), Some(1.0));
}

fn fingerprint(sim: &Simulation) -> String {
    format!(
        "{:?}\n{:?} {:?}",
        sim.particles(),
        sim.quantity("removed_mass_attrition"),
        sim.quantity("attrition_energy")
    )
}

#[test]
fn attrition_is_bitwise_identical_on_1_and_2_threads() {
    // 400 spheres poured into a box, wearing at every contact and shrinking
    let wear = "abrasiveWearSeverity = 2e-6\nerosiveWearSeverity = 1e-6\nattritionLimit = 0.5\n";
    let s = ", changeParticleMass = \"on\", changeParticleSize = \"on\"";
    let text = format!(
        "version = 1\n[simulation]\nend_time = 0.03\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.2] }}\n\
         {mp}{mw}[[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n\
         [[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n\
         [particle_contact_model]\ntangential = \"history/attrition\"\n{wear}settings = {{ heating_normal_hertz = \"on\"{s} }}\n\
         [wall_contact_model]\ntangential = \"history/attrition\"\n{wear}settings = {{ heating_tangential_history = \"on\"{s} }}\n\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.03, -0.03, 0.005], max = [0.03, 0.03, 0.08] }} }}\ncount = 400\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 3\nvelocity = [0.3, -0.2, -0.5]\n",
        mp = mat("glass", 1e7),
        mw = mat("steel", 2e8),
    );
    let run = |threads: usize| {
        let dir = scratch(&format!("attrition-det-{threads}"));
        write_pour_box(&dir);
        on_threads(threads, || {
            let mut s = sim_in(&dir, &text);
            while s.time() < s.end_time() {
                s.step().unwrap();
            }
            assert!(s.quantity("removed_mass_attrition").unwrap() > 0.0);
            fingerprint(&s)
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "1 and 2 threads differ");
}
