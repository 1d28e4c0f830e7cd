//! The thermal limits predicted before step 1 and the sub-stepped thermal update: the two
//! hard cases (a thin tracked foil under a particle, tiny highly conductive particles) run
//! to the end with finite temperatures, within the bounds of the initial temperatures
//! (the maximum principle of conduction), and with the thermal energy conserved to 1e-9
//! relative; with the sub-stepping switched off the foil stops with a thermal message
//! that names the body.

use crate::common::*;
use std::path::Path;
use thermogran::setup::Scene;
use thermogran::sim::{Options, Simulation};

fn mat(name: &str, y: f64, rho: f64, lambda: f64, c: f64) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = {y:e}\npoissonsRatio = 0.3\ndensity = {rho}\nthermalConductivity = {lambda:e}\nthermalCapacity = {c}\nelectricalResistivity = 1.0\n"
    )
}

/// A cube domain of half-width `half` around the origin, gravity, the given time step.
fn header(timestep: &str, half: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = {timestep}\ngravity = [0.0, 0.0, -9.81]\n\
         domain = {{ min = [-{half}, -{half}, -{half}], max = [{half}, {half}, {half}] }}\n"
    )
}

/// The scene of a hard case (`case` writes its text and meshes into a scratch directory),
/// its time-step analysis printed.
fn hard_scene(name: &str, tag: &str, ts: &str, case: fn(&Path, &str) -> String) -> Scene {
    let dir = scratch(&format!("thermal-{name}-{tag}"));
    let scene = scene_in(&dir, &case(&dir, ts));
    eprintln!("{tag}: {}", scene.timestep);
    scene
}

/// Particle material "p" and wall material "w" alike (ν = 0.3, c = 840), their
/// interactions, and conduction only at 300 K.
fn materials(y: f64, rho: f64, lambda: f64) -> String {
    mat("p", y, rho, lambda, 840.0)
        + &mat("w", y, rho, lambda, 840.0)
        + &interaction("p", "w", 0.3, 0.3)
        + &interaction("p", "p", 0.3, 0.3)
        + &conduction_only(300.0)
}

/// Thermal energy: Σ C T of the particles and of the tracked triangles, plus the heat
/// conducted into the untracked walls (J).
fn thermal_energy(sim: &Simulation) -> f64 {
    let th = sim.particles().thermal.as_ref().unwrap();
    let mut e: f64 = th
        .capacity
        .iter()
        .zip(&th.temperature)
        .map(|(c, t)| c * t)
        .sum();
    for m in sim.meshes() {
        let wt = m.thermal.as_ref().unwrap();
        e += match &wt.tracked {
            Some(tr) => tr
                .capacity
                .iter()
                .zip(&wt.temperature)
                .map(|(c, t)| c * t)
                .sum(),
            None => wt.conduction.iter().sum::<f64>(),
        };
    }
    e
}

/// All particle and tracked-triangle temperatures.
fn temperatures(sim: &Simulation) -> Vec<f64> {
    let mut t = sim
        .particles()
        .thermal
        .as_ref()
        .unwrap()
        .temperature
        .clone();
    for m in sim.meshes() {
        let wt = m.thermal.as_ref().unwrap();
        if wt.tracked.is_some() {
            t.extend_from_slice(&wt.temperature);
        }
    }
    t
}

/// Runs `steps` in stretches, checking finiteness, the bounds `lo..hi` and the energy.
fn run_conserving(sim: &mut Simulation, steps: u64, lo: f64, hi: f64, what: &str) -> f64 {
    let e0 = thermal_energy(sim);
    let mut worst: f64 = 0.0;
    let stretch = 100;
    for _ in 0..steps / stretch {
        sim.run_steps(stretch)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        for t in temperatures(sim) {
            assert!(t.is_finite(), "{what}: a temperature is {t}");
            // conduction cannot leave the bounds of the initial temperatures
            assert!(
                t >= lo - 1e-9 && t <= hi + 1e-9,
                "{what}: a temperature {t} left [{lo}, {hi}] at step {}",
                sim.steps_done()
            );
        }
        let drift = (thermal_energy(sim) - e0).abs() / e0;
        worst = worst.max(drift);
        assert!(
            drift <= 1e-9,
            "{what}: thermal energy drifted by {drift:.3e} relative at step {}",
            sim.steps_done()
        );
    }
    worst
}

/// A glass-like sphere R = 1 mm resting on a 4 mm plate of 128 tracked triangles of a
/// 50 nm foil: the particle's contact alone gives dt h_c / C ≈ 10 for the triangle under it.
fn foil_case(dir: &Path, timestep: &str) -> String {
    foil_of(dir, timestep, 5e-8)
}

fn foil_of(dir: &Path, timestep: &str, thickness: f64) -> String {
    let plate = thermogran::mesh::generate::flat_plate(4e-3, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("foil.stl"), &plate, "foil").unwrap();
    format!(
        "{h}{m}\
         [[mesh]]\nid = \"foil\"\nfile = \"foil.stl\"\nmaterial = \"w\"\ntemperature = 300.0\n\
         heat_transfer = {{ thickness = {thickness:e}, in_plane_conduction = true }}\n\
         [[particle]]\nid = 1\nposition = [0.0003, 0.0002, 0.001]\nradius = 0.001\nmaterial = \"p\"\ntemperature = 400.0\n",
        h = header(timestep, 0.005),
        m = materials(1e7, 2800.0, 100.0),
    )
}

#[test]
fn thin_foil_is_sub_stepped_and_conserves_energy() {
    for (tag, ts) in [("auto", "\"auto\""), ("explicit", "1.0e-5")] {
        let scene = hard_scene("foil", tag, ts, foil_case);
        let limits = scene.timestep.thermal.as_ref().expect("thermal limits");
        let tri = &limits.triangles_by_particles[0];
        // the foil's limit is a vertex's (in-plane conduction): its lumped capacity is a
        // third of C = ρ c t A of each triangle around it
        let area = 4e-3 * 4e-3 / 128.0;
        let v = tri.vertex.expect("a vertex's limit") as usize;
        let topo = &scene.meshes[0].topo;
        let fan = (topo.vertex_tris_start[v + 1] - topo.vertex_tris_start[v]) as f64;
        let cap = 2800.0 * 840.0 * 5e-8 * area * fan / 3.0;
        assert!(
            (tri.capacity - cap).abs() < 1e-6 * cap,
            "{} vs {cap}",
            tri.capacity
        );
        assert!(tri.particle_limit() < scene.dt, "the foil needs sub-steps");
        let mut sim = Simulation::new(&scene);
        assert!(sim.thermal_substeps() > 1, "sub-stepped");
        let worst = run_conserving(&mut sim, 2000, 300.0, 400.0, tag);
        let th = sim.particles().thermal.as_ref().unwrap();
        let t_foil = &sim.meshes()[0].thermal.as_ref().unwrap().temperature;
        let hottest = t_foil.iter().cloned().fold(f64::MIN, f64::max);
        eprintln!(
            "{tag}: dt = {:.4e} s, {} sub-steps; after {} steps T_p = {:.6} K, hottest triangle {hottest:.6} K, energy drift {worst:.3e}",
            sim.dt(),
            sim.thermal_substeps(),
            sim.steps_done(),
            th.temperature[0]
        );
        // heat went from the particle into the foil
        assert!(th.temperature[0] < 400.0 && hottest > 300.0);
    }
}

#[test]
fn thin_foil_without_sub_steps_stops_naming_the_thermal_cause() {
    // 10 nm: the vertex under the particle at dt h_c / (3 C_v) ≈ 8, beyond stability
    let dir = scratch("thermal-foil-plain");
    let plain = Options {
        thermal_substeps: Some(1),
        ..Options::default()
    };
    let mut sim = Simulation::with_options(&scene_in(&dir, &foil_of(&dir, "1.0e-5", 1e-8)), plain);
    let err = sim
        .run_steps(3000)
        .expect_err("an unstable foil must stop")
        .to_string();
    eprintln!("{err}");
    assert!(err.contains("thermal update"), "{err}");
    assert!(
        err.contains("mesh \"foil\"") || err.contains("particle 1"),
        "{err}"
    );
    assert!(!err.contains("contact forces"), "{err}");
}

/// Four spheres R = 50 µm with λ = 1e4 W/(m K), a row of three on an untracked plate and
/// one on top, at 300–450 K.
fn tiny_case(dir: &Path, timestep: &str) -> String {
    let plate = thermogran::mesh::generate::flat_plate(1e-3, 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let r: f64 = 5e-5;
    let d = 1.99 * r;
    let top = r + (d * d - (0.5 * d) * (0.5 * d)).sqrt();
    let mut parts = String::new();
    for (k, (x, z, t)) in [
        (-d, r, 350.0),
        (0.0, r, 400.0),
        (d, r, 450.0),
        (0.5 * d, top, 300.0),
    ]
    .iter()
    .enumerate()
    {
        parts += &format!(
            "[[particle]]\nid = {}\nposition = [{x:e}, 0.0001, {z:e}]\nradius = {r:e}\nmaterial = \"p\"\ntemperature = {t}\n",
            k + 1
        );
    }
    format!(
        "{h}{m}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"w\"\ntemperature = 300.0\n{parts}",
        h = header(timestep, 0.0005),
        m = materials(5e6, 2500.0, 1e4),
    )
}

#[test]
fn tiny_conductive_particles_are_sub_stepped_and_conserve_energy() {
    for (tag, ts) in [("auto", "\"auto\""), ("explicit", "1.0e-6")] {
        let scene = hard_scene("tiny", tag, ts, tiny_case);
        let limits = scene.timestep.thermal.as_ref().expect("thermal limits");
        let p = limits.particle.as_ref().expect("a particle limit");
        // m c of R = 50 µm, ρ = 2500, c = 840, independently
        let mc = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * 1.25e-13 * 840.0;
        assert!((p.capacity - mc).abs() < 1e-12 * mc);
        assert!(p.limit() < scene.dt, "{} vs {}", p.limit(), scene.dt);
        let mut sim = Simulation::new(&scene);
        assert!(sim.thermal_substeps() > 1);
        let worst = run_conserving(&mut sim, 3000, 300.0, 450.0, tag);
        let th = sim.particles().thermal.as_ref().unwrap();
        let spread = th.temperature.iter().cloned().fold(f64::MIN, f64::max)
            - th.temperature.iter().cloned().fold(f64::MAX, f64::min);
        eprintln!(
            "{tag}: dt = {:.4e} s, {} sub-steps, after {} steps spread {spread:.4e} K, energy drift {worst:.3e}",
            sim.dt(),
            sim.thermal_substeps(),
            sim.steps_done()
        );
        // in contact the four relax towards each other and the plate
        assert!(spread < 150.0);
    }
}

/// A 1 mm square plate of tracked triangles with a 1 nm wide sliver across its middle,
/// tracked with in-plane conduction: the sliver's links need far more than the bound of
/// sub-steps, and the case is refused before step 1 with the mesh, the triangle, its size
/// and the fix.
#[test]
fn sliver_triangle_is_refused_before_step_1() {
    let dir = scratch("thermal-sliver");
    let (l, w, eps) = (1e-3, 1e-3, 1e-9);
    let (a, b, c) = (
        [0.0, 0.5 * w, 0.0],
        [l, 0.5 * w, 0.0],
        [0.5 * l, 0.5 * w - eps, 0.0],
    );
    let mesh = thermogran::mesh::import::RawMesh {
        vertices: vec![
            [0.0, 0.0, 0.0],
            [l, 0.0, 0.0],
            b,
            a,
            c,
            [l, w, 0.0],
            [0.0, w, 0.0],
        ],
        // three triangles below the sliver, the sliver a–c–b (triangle 3), two above
        triangles: vec![
            [0, 1, 4],
            [1, 2, 4],
            [0, 4, 3],
            [3, 4, 2],
            [3, 2, 5],
            [3, 5, 6],
        ],
    };
    thermogran::mesh::import::write_binary_stl(&dir.join("strip.stl"), &mesh, "strip").unwrap();
    let text = format!(
        "{h}{m}\
         [[mesh]]\nid = \"strip\"\nfile = \"strip.stl\"\nmaterial = \"w\"\ntemperature = 300.0\n\
         heat_transfer = {{ thickness = 1e-3, in_plane_conduction = true }}\n\
         [[particle]]\nid = 1\nposition = [0.0005, 0.0005, 0.002]\nradius = 0.0005\nmaterial = \"p\"\n",
        h = header("1.0e-5", 0.005),
        m = materials(1e7, 2800.0, 100.0),
    );
    let path = dir.join("case.toml");
    std::fs::write(&path, &text).unwrap();
    let case = thermogran::case::parse_case(&text, &path).unwrap();
    let err = thermogran::setup::build_scene(case)
        .expect_err("a sliver needing > 1000 sub-steps must be refused")
        .to_string();
    eprintln!("{err}");
    for want in [
        "mesh[0].heat_transfer",
        "mesh \"strip\"",
        "triangle 3",
        "smallest height ",
        "remesh the wall without slivers",
        "1000",
    ] {
        assert!(err.contains(want), "lacks {want:?}: {err}");
    }
    // the sliver's height as the STL's single precision keeps it
    let h: f64 = err
        .split("smallest height ")
        .nth(1)
        .unwrap()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((h - eps).abs() < 0.1 * eps, "{h:e}");
}

/// The sub-stepped foil at dt = 1e-5 s against the same scene at a 10× smaller mechanical
/// step: the heat that left the particle after 10 ms agrees within 1 %.
#[test]
fn sub_stepped_foil_agrees_with_a_ten_times_smaller_step() {
    let heat_out = |ts: &str, steps: u64| {
        let scene = hard_scene("foil-converge", ts, ts, foil_case);
        let mut sim = Simulation::new(&scene);
        sim.run_steps(steps).unwrap();
        let th = sim.particles().thermal.as_ref().unwrap();
        (
            th.capacity[0] * (400.0 - th.temperature[0]),
            sim.thermal_substeps(),
        )
    };
    let (coarse, k1) = heat_out("1.0e-5", 1000);
    let (fine, k2) = heat_out("1.0e-6", 10000);
    let r = (coarse - fine).abs() / fine;
    eprintln!("heat out of the particle in 10 ms: {coarse:.6e} J ({k1} sub-steps) vs {fine:.6e} J ({k2} sub-steps) at dt/10: {r:.3e}");
    assert!(fine > 0.0 && r < 0.01, "{coarse} vs {fine}");
}

/// A tracked plate cooling through h_out alone (no contact, no in-plane gradient):
/// `T − T_out = (T0 − T_out) exp(−h_out t / (ρ c thickness))`, within 1e-3 relative.
#[test]
fn plate_cools_through_h_out_exponentially() {
    let dir = scratch("thermal-h-out");
    let plate = thermogran::mesh::generate::flat_plate(4e-3, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let (h, th, t0, t_out) = (1e5, 1e-3, 400.0, 300.0);
    let text = format!(
        "{hd}{m}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"w\"\ntemperature = {t0}\n\
         heat_transfer = {{ thickness = {th:e}, in_plane_conduction = true, h_out = {h:e}, t_out = {t_out} }}\n\
         [[particle]]\nid = 1\nposition = [0.0, 0.0, 0.003]\nradius = 0.001\nmaterial = \"p\"\n",
        hd = header("\"auto\"", 0.005).replace("-9.81", "0.0"),
        m = materials(1e7, 2800.0, 100.0),
    );
    let mut sim = sim_in(&dir, &text);
    let tau = 2800.0 * 840.0 * th / h;
    let mut worst: f64 = 0.0;
    while sim.time() < tau {
        sim.run_steps(100).unwrap();
        let want = (-sim.time() / tau).exp();
        for t in &sim.meshes()[0].thermal.as_ref().unwrap().temperature {
            let got = (t - t_out) / (t0 - t_out);
            worst = worst.max((got - want).abs() / want);
        }
    }
    eprintln!("h_out cooling over τ = {tau:.4e} s in {} steps of {:.4e} s: worst relative error {worst:.3e}", sim.steps_done(), sim.dt());
    assert!(worst < 1e-3, "{worst}");
}
