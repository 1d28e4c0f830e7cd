//! `history/powder` against closed forms: a column of spheres compacted by its own weight,
//! each at the mean pressure of its contacts (the weight above it, from statics), follows
//! `α(t) = α_eq − (α_eq − α_min) e^(−t/τ)` with Heckel's `α_eq = 1 − (1 − α_min) e^(−c p/Y)`;
//! a sphere launched sliding on a plate while its own weight compacts it rolls when
//! `∫ μ g dt` reaches the rigid-body value, μ = μ₀ (α − α_min)/(1 − α_min) following α,
//! with the slide's heat equal to the mechanical energy lost; the law bitwise on 1 and 2
//! threads.

use crate::common::*;
use std::f64::consts::PI;
use thermogran::sim::Simulation;

const G: f64 = 9.81;
/// Radius (m), Young's modulus (Pa) and Poisson's ratio of the spheres and the plate.
const R: f64 = 0.005;
const Y: f64 = 1e7;
const NU: f64 = 0.3;
const RHO: f64 = 2500.0;

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * PI * R * R * R
}

/// The Hertz overlap carrying `f` (N) at effective radius `r_star` between two bodies of
/// modulus Y: `f = 4/3 Y* √R* δ^(3/2)`, `Y* = Y / (2 (1 − ν²))`.
fn hertz_overlap(f: f64, r_star: f64) -> f64 {
    let y_star = Y / (2.0 * (1.0 - NU * NU));
    (3.0 * f / (4.0 * y_star * r_star.sqrt())).powf(2.0 / 3.0)
}

fn powder_material(name: &str, alpha_min: f64, c: f64, tau: f64) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = {Y:e}\npoissonsRatio = {NU}\ndensity = {RHO}\nthermalConductivity = 0.0\nthermalCapacity = 1.0e6\nelectricalResistivity = 1.0\nalphaI_min = {alpha_min}\ncompressibility = {c:e}\nalpha_relaxation_time = {tau:e}\n"
    )
}

const STEEL: &str = "[[material]]\nname = \"steel\"\nyoungsModulus = 1.0e7\npoissonsRatio = 0.3\ndensity = 2500.0\nthermalConductivity = 1.0\nthermalCapacity = 500.0\nelectricalResistivity = 1.0\n";

/// A case of powder spheres on a flat plate at z = 0 (surface heating tracked, both
/// contact models `history/powder`), with the particles `particles`.
fn plate_case(dir: &std::path::Path, dt: f64, mu0: f64, material: &str, particles: &str) -> String {
    let plate = thermogran::mesh::generate::flat_plate(0.4, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let model = "normal = \"hertz\"\ntangential = \"history/powder\"\nsettings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }\n";
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n\
         {material}{STEEL}{i}{w}\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\ntrack_heating = \"yes\"\n\
         [particle_contact_model]\n{model}[wall_contact_model]\n{model}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"steel\"\n{particles}",
        g = -G,
        i = interaction("powder", "powder", 0.5, mu0),
        w = interaction("powder", "steel", 0.5, mu0),
    )
}

/// `n` spheres stacked on the plate at their static Hertz overlaps, ids 1 (bottom) to n
/// (top): the contact above sphere k + 1 from the top carries k m g.
fn column(n: usize) -> String {
    let m = mass();
    let mut z = R - hertz_overlap(n as f64 * m * G, R);
    let mut zs = vec![z];
    for k in (1..n).rev() {
        z += 2.0 * R - hertz_overlap(k as f64 * m * G, 0.5 * R);
        zs.push(z);
    }
    zs.iter()
        .enumerate()
        .map(|(k, z)| {
            format!(
                "[[particle]]\nid = {}\nposition = [0.0, 0.0, {z:e}]\nradius = {R}\nmaterial = \"powder\"\n",
                k + 1
            )
        })
        .collect()
}

#[test]
fn a_column_compacted_by_its_weight_follows_the_relaxation_to_heckel_s_state() {
    // five spheres stacked on the plate at their static overlaps: sphere k (from the top,
    // 1..5) carries the weight of the k − 1 above it on its upper contact and k m g on
    // its lower one, so its mean pressure is (2k − 1) m g / (4π R²)
    let (n, alpha_min, c, tau) = (5usize, 0.5, 1e5, 0.01);
    let m = mass();
    let particles = column(n);
    let dir = scratch("powder-column");
    let text = plate_case(
        &dir,
        1e-5,
        0.5,
        &powder_material("powder", alpha_min, c, tau),
        &particles,
    );
    let mut sim = sim_in(&dir, &text);
    let mut worst: f64 = 0.0;
    for t_check in [0.005, 0.01, 0.03] {
        while sim.time() < t_check - 1e-12 {
            sim.step().unwrap();
        }
        let p = sim.particles();
        let alpha = p.compaction.as_ref().unwrap();
        for (k, &id) in p.id.iter().enumerate() {
            // id 1 is the bottom sphere: k_top = n + 1 − id
            let from_top = (n + 1 - id as usize) as f64;
            let pressure = (2.0 * from_top - 1.0) * m * G / (4.0 * PI * R * R);
            let eq = 1.0 - (1.0 - alpha_min) * (-c * pressure / Y).exp();
            let want = eq - (eq - alpha_min) * (-sim.time() / tau).exp();
            let err = (alpha[k] - want).abs() / (want - alpha_min);
            worst = worst.max(err);
            assert!(
                err < 1e-9,
                "t = {:.4} s, sphere {from_top} from the top: α = {:.9}, closed form {want:.9}",
                sim.time(),
                alpha[k]
            );
        }
    }
    eprintln!("column: worst relative error of α − α_min {worst:.2e}");
    // the law is dissipative only through the contacts: the column stays at rest
    assert!(sim.kinetic_energy() < 1e-12, "{}", sim.kinetic_energy());
}

#[test]
fn a_pair_contact_slips_with_the_mean_friction_of_its_two_compacted_particles() {
    // two spheres stacked on the plate, compacted for 20 τ by the weight (top: p = m g,
    // bottom: 3 m g over 4π R²); the top one is then spun about a horizontal axis, and its
    // contact with the bottom one slips: I dω/dt = −μ F_n c with F_n = m g, c = R − δ/2
    // and μ = μ₀ (s_top + s_bottom)/2, s = 1 − e^(−c p/Y) (the states at 20 τ)
    let (alpha_min, c, tau, mu0) = (0.4, 1e5, 1e-3, 0.3);
    let m = mass();
    let dir = scratch("powder-pair-slip");
    let mat = powder_material("powder", alpha_min, c, tau);
    let mut sim = sim_in(&dir, &plate_case(&dir, 1e-6, mu0, &mat, &column(2)));
    while sim.time() < 20.0 * tau - 1e-12 {
        sim.step().unwrap();
    }
    let t_compact = sim.time();
    let level = |k: f64| {
        let eq = 1.0 - (-c * k * m * G / (4.0 * PI * R * R) / Y).exp();
        eq * (1.0 - (-t_compact / tau).exp())
    };
    let mu = mu0 * 0.5 * (level(1.0) + level(3.0));
    let mut w = sim.particles().omega[sim.index_of(2).unwrap()];
    w.y = 20.0;
    assert!(sim.set_angular_velocity(2, w));
    let spin = |sim: &mut Simulation, until: f64| {
        while sim.time() < until - 1e-12 {
            sim.step().unwrap();
        }
        let k = sim.index_of(2).unwrap();
        (sim.time(), sim.particles().omega[k].y)
    };
    // past the spring's loading to the Coulomb bound (about 0.1 ms)
    let t0 = sim.time();
    let (t1, w1) = spin(&mut sim, t0 + 3e-4);
    let (t2, w2) = spin(&mut sim, t0 + 1.3e-3);
    let lever = R - 0.5 * hertz_overlap(m * G, 0.5 * R);
    let want = mu * m * G * lever / (0.4 * m * R * R);
    let got = -(w2 - w1) / (t2 - t1);
    eprintln!(
        "pair slip: spin-down {got:.5e} rad/s² vs {want:.5e} ({:.2e}); μ = {mu:.4} (top alone {:.4}, bottom alone {:.4})",
        got / want - 1.0,
        mu0 * level(1.0),
        mu0 * level(3.0)
    );
    assert!(
        (got - want).abs() / want < 0.01,
        "spin-down {got:.5e} rad/s², closed form {want:.5e} rad/s²"
    );
}

/// The lever arm of a sphere resting on the plate under its weight, `R − δ₀`.
fn lever() -> f64 {
    R - hertz_overlap(mass() * G, R)
}

/// A sphere launched at `v0` on the plate, its friction μ₀ s(t) rising as its weight
/// compacts it: `s(t) = s_eq (1 − e^(−t/τ))`, `s_eq = 1 − e^(−c p/Y)`, p = m g/(4π R²).
/// Sliding ends when the contact point stops, `v − ω c = 0`, i.e. when
/// `G(t) = ∫ μ g dt = v₀ / (1 + 5/2 c²/R²)` (rigid-body equations `dv/dt = −μ g`,
/// `d(ω c)/dt = 5/2 μ g c²/R²`), with `G(t) = μ₀ g s_eq (t − τ (1 − e^(−t/τ)))`, solved
/// here by bisection.
fn rolling_time(v0: f64, mu0: f64, c: f64, tau: f64) -> f64 {
    let p = mass() * G / (4.0 * PI * R * R);
    let s_eq = 1.0 - (-c * p / Y).exp();
    let l = lever();
    let target = v0 / (1.0 + 2.5 * l * l / (R * R));
    let g_of = |t: f64| mu0 * G * s_eq * (t - tau * (1.0 - (-t / tau).exp()));
    let (mut lo, mut hi) = (0.0, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g_of(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_sliding_sphere_rolls_when_the_friction_of_its_compaction_has_stopped_it() {
    let (v0, mu0, alpha_min, c, tau) = (0.3, 0.6, 0.4, 1e5, 0.02);
    let z = lever();
    let particle = format!(
        "[[particle]]\nid = 1\nposition = [-0.1, 0.0, {z:e}]\nvelocity = [{v0}, 0.0, 0.0]\nradius = {R}\nmaterial = \"powder\"\n"
    );
    let dir = scratch("powder-slide");
    let mat = powder_material("powder", alpha_min, c, tau);
    let mut sim = sim_in(&dir, &plate_case(&dir, 1e-5, mu0, &mat, &particle));
    let (ke0, el0) = (sim.kinetic_energy(), sim.elastic_energy());
    let t = time_to_rolling(&mut sim, v0);
    let want = rolling_time(v0, mu0, c, tau);
    // with the compacted friction from the start it would roll much earlier
    let p = mass() * G / (4.0 * PI * R * R);
    let s_eq = 1.0 - (-c * p / Y).exp();
    let t_compacted = 2.0 * v0 / (7.0 * mu0 * s_eq * G);
    assert!(want > t_compacted + 0.5 * tau, "{want} vs {t_compacted}");
    assert!(
        (t - want).abs() / want < 0.01,
        "rolling after {t:.5e} s, closed form {want:.5e} s"
    );
    // μ follows α at the end: the particle's state is the relaxation's
    let alpha = sim.particles().compaction.as_ref().unwrap()[0];
    let eq = 1.0 - (1.0 - alpha_min) * (-c * p / Y).exp();
    let a_want = eq - (eq - alpha_min) * (-sim.time() / tau).exp();
    assert!(
        ((alpha - a_want) / (a_want - alpha_min)).abs() < 1e-3,
        "α {alpha} vs {a_want}"
    );
    let lost = ke0 + el0 - sim.kinetic_energy() - sim.elastic_energy();
    let heat = sim.tally().generated();
    eprintln!(
        "powder slide: t_roll {t:.5e} s vs {want:.5e} s ({:.2e}), compacted from the start {t_compacted:.4e} s; heat/lost − 1 = {:.2e}",
        (t - want) / want,
        heat / lost - 1.0
    );
    assert!(
        (heat - lost).abs() / lost < 0.005,
        "heat {heat:.6e} J vs energy lost {lost:.6e} J"
    );
}

/// Step until the contact point stops slipping, `v_x − ω_y c ≤ 10⁻⁴ v₀`: the time.
fn time_to_rolling(sim: &mut Simulation, v0: f64) -> f64 {
    let l = lever();
    for _ in 0..1_000_000 {
        sim.step().unwrap();
        let p = sim.particles();
        if p.v[0].x - p.omega[0].y * l <= 1e-4 * v0 {
            return sim.time();
        }
    }
    panic!("never rolled");
}

#[test]
fn powder_compaction_is_bitwise_identical_on_1_and_2_threads() {
    // 500 spheres poured into a box, the pair model with the seed's spaced spelling
    let text = format!(
        "version = 1\n[simulation]\nend_time = 0.04\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.2] }}\n\
         {mp}{STEEL}{i}{w}\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n\
         [particle_contact_model]\ntangential = \"history powder\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [wall_contact_model]\ntangential = \"history/powder\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.03, -0.03, 0.005], max = [0.03, 0.03, 0.08] }} }}\ncount = 500\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"powder\"\nseed = 3\nvelocity = [0.3, -0.2, -0.5]\n",
        mp = powder_material("powder", 0.3, 3e4, 0.005).replace(
            "alpha_relaxation_time",
            "dilatability = 0.5\nalpha_relaxation_time"
        ),
        i = interaction("powder", "powder", 0.6, 0.5),
        w = interaction("powder", "steel", 0.6, 0.5),
    );
    let run = |threads: usize| {
        let dir = scratch(&format!("powder-det-{threads}"));
        write_pour_box(&dir);
        on_threads(threads, || {
            let mut s = sim_in(&dir, &text);
            while s.time() < s.end_time() {
                s.step().unwrap();
            }
            let alpha = s.particles().compaction.as_ref().unwrap();
            assert!(alpha.iter().any(|&a| a > 0.35), "the bed compacted");
            format!("{:?}\n{:?}", s.particles(), s.tally())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "1 and 2 threads differ");
}
