//! Hard cases (docs/verification.md#hard_cases): impacts that could tunnel through a thin
//! wall, extreme stiffnesses, a 10:1 mixture in a drum, a long settling pile, contacts at
//! vertices, edges and grazing angles, degenerate geometry, an unstable thermal update and
//! bad placements. Every expectation is independent of the code under test: a closed form,
//! a conservation law or an analytic surface, never a recorded value.

use crate::common::*;
use parry3d_f64::math::Point;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Triangle;
use std::f64::consts::PI;
use std::path::Path;
use thermogran::case::parse_case;
use thermogran::contact::triangle::Feature;
use thermogran::contact::wall::sphere_mesh_contacts;
use thermogran::laws::V3;
use thermogran::mesh::generate::{box_open_top, drum, flat_plate};
use thermogran::mesh::import::{write_binary_stl, RawMesh};
use thermogran::setup::{build_scene, Scene};
use thermogran::sim::{Options, Simulation};

// ---------------------------------------------------------------------------------------
// helpers

/// Parse and resolve a case text placed in `dir`; the error as its message.
fn try_scene(dir: &Path, text: &str) -> Result<Scene, String> {
    let path = dir.join("case.toml");
    std::fs::write(&path, text).unwrap();
    let case = parse_case(text, &path).map_err(|e| e.to_string())?;
    build_scene(case).map_err(|e| e.to_string())
}

fn refused(dir: &Path, text: &str) -> String {
    match try_scene(dir, text) {
        Ok(_) => panic!("the case was accepted"),
        Err(msg) => msg,
    }
}

/// `msg` contains every one of `parts`.
fn assert_names(msg: &str, parts: &[&str]) {
    for part in parts {
        assert!(msg.contains(part), "message lacks {part:?}: {msg}");
    }
}

/// The number that follows the first `marker` in `msg` (up to the next space).
fn number_after(msg: &str, marker: &str) -> Option<f64> {
    msg.split(marker).nth(1)?.split(' ').next()?.parse().ok()
}

fn write_mesh(dir: &Path, name: &str, raw: &RawMesh) {
    write_binary_stl(&dir.join(format!("{name}.stl")), raw, name).unwrap();
}

/// `[simulation]` with `timestep = "auto"`, gravity along z and a cubic domain.
fn header(end: f64, g: f64, half: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = {end:e}\ntimestep = \"auto\"\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [-{half}, -{half}, -{half}], max = [{half}, {half}, {half}] }}\n"
    )
}

fn mesh_section(id: &str, mat: &str) -> String {
    format!("[[mesh]]\nid = \"{id}\"\nfile = \"{id}.stl\"\nmaterial = \"{mat}\"\n")
}

fn particle(id: u64, x: [f64; 3], v: [f64; 3], r: f64, mat: &str) -> String {
    format!(
        "[[particle]]\nid = {id}\nposition = [{:e}, {:e}, {:e}]\nvelocity = [{:e}, {:e}, {:e}]\nradius = {r:e}\nmaterial = \"{mat}\"\n",
        x[0], x[1], x[2], v[0], v[1], v[2]
    )
}

/// A material with all thermal properties given (ν = 0.3).
fn tmat(name: &str, e: f64, rho: f64, lambda: f64, c: f64) -> String {
    format!("[[material]]\nname = \"{name}\"\nyoungsModulus = {e:e}\npoissonsRatio = 0.3\ndensity = {rho}\nthermalConductivity = {lambda:e}\nthermalCapacity = {c:e}\nelectricalResistivity = 1.0\n")
}

fn sphere_mass(rho: f64, r: f64) -> f64 {
    rho * 4.0 / 3.0 * PI * r * r * r
}

/// `1/Y* = (1−ν_i²)/Y_i + (1−ν_j²)/Y_j` (docs/physics.md#effective-parameters).
fn y_star(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / ((1.0 - nu_i * nu_i) / e_i + (1.0 - nu_j * nu_j) / e_j)
}

/// Largest overlap of an elastic Hertz impact at speed v: `(15 m* v² / (16 Y* √R*))^(2/5)`.
fn hertz_depth(y: f64, r_star: f64, m_star: f64, v: f64) -> f64 {
    (15.0 * m_star * v * v / (16.0 * y * r_star.sqrt())).powf(0.4)
}

/// The Hertz normal force of docs/physics.md#hertz, written out:
/// `F = 4/3 Y* √(R* δ) δ − γ_n v_n`, `γ_n = −2 √(5/6) β √(2 Y* √(R* δ) m*)`,
/// `β = ln e / √(ln² e + π²)`.
fn hertz_force(y: f64, r_star: f64, m_star: f64, e: f64, delta: f64, v_n: f64) -> f64 {
    let beta = e.ln() / (e.ln().powi(2) + PI * PI).sqrt();
    let s_n = 2.0 * y * (r_star * delta).sqrt();
    let gamma = -2.0 * (5.0f64 / 6.0).sqrt() * beta * (s_n * m_star).sqrt();
    4.0 / 3.0 * y * (r_star * delta).sqrt() * delta - gamma * v_n
}

fn run_until(sim: &mut Simulation, mut done: impl FnMut(&Simulation) -> bool, max: u64) {
    for _ in 0..max {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        if done(sim) {
            return;
        }
    }
    panic!("not done after {max} steps");
}

/// Closest point of a triangle mesh to `c`, by parry's triangle projection: the independent
/// reference the hand-written closest point is checked against
/// (docs/physics.md#mesh-contacts).
fn closest_on(raw: &RawMesh, c: &V3) -> V3 {
    let p = |i: u32| Point::from(raw.vertices[i as usize]);
    raw.triangles
        .iter()
        .map(|t| {
            Triangle::new(p(t[0]), p(t[1]), p(t[2]))
                .project_local_point(&Point::from(*c), true)
                .point
                .coords
        })
        .min_by(|a, b| (a - c).norm().total_cmp(&(b - c).norm()))
        .unwrap()
}

// ---------------------------------------------------------------------------------------
// 1. a 50 m/s impact on a plate of two triangles

const V_IMPACT: f64 = 50.0;

fn impact_case(dir: &Path, e: f64, rho: f64) -> String {
    write_mesh(dir, "plate", &flat_plate(0.1, 1));
    format!(
        "{h}{m}{i}{mesh}{p}",
        h = header(0.002, 0.0, 0.2),
        m = tmat("m", e, rho, 1.0, 840.0),
        i = interaction("m", "m", 0.5, 0.3),
        mesh = mesh_section("plate", "m"),
        p = particle(1, [0.001, 0.002, 0.02], [0.0, 0.0, -V_IMPACT], 0.005, "m"),
    )
}

/// A wall speed far beyond any contact law (a plate spinning at 1e300 rad/s): refused
/// before the run, and the message says that v_max comes from that mesh, in a readable
/// number (not v_max with 300 digits).
#[test]
fn an_absurd_wall_speed_is_refused_naming_the_mesh() {
    let dir = scratch("hard-wall-speed");
    let text = impact_case(&dir, 2e11, 7800.0).replace(
        "file = \"plate.stl\"\n",
        "file = \"plate.stl\"\nmotion = { rotation = { axis = [0.0, 0.0, 1.0], origin = [0.0, 0.0, 0.0], angular_velocity = 1e300 } }\n",
    );
    let msg = refused(&dir, &text);
    assert_names(
        &msg,
        &[
            "`material[0].youngsModulus`",
            "(initial speeds 50.000 + free fall over the domain 0.000 + walls ",
            "(mesh \"plate\") m/s",
        ],
    );
    let v = number_after(&msg, "v_max = ").expect("v_max in the message");
    // the plate's corners at 0.05 √2 m from the axis, printed to four digits
    let want = 1e300 * 0.05 * 2f64.sqrt();
    assert!(
        (v - want).abs() <= 1e-3 * want,
        "v_max {v:e}, want {want:e}"
    );
    assert!(msg.len() < 1000, "{} characters: {msg}", msg.len());
}

#[test]
fn fifty_m_s_impact_on_a_thin_plate_bounces_or_is_refused() {
    let r = 0.005;
    // Soft glass: the elastic Hertz overlap at 50 m/s is (closed form) 2.4 radii, so
    // the centre would cross the plate: the case must be refused before the run.
    let (e, rho) = (5e6, 2500.0);
    let ys = y_star(e, 0.3, e, 0.3);
    let depth = hertz_depth(ys, r, sphere_mass(rho, r), V_IMPACT);
    assert!(depth > r, "closed form {depth:e}: not a tunnelling case");
    let dir = scratch("hard-impact-soft");
    let msg = refused(&dir, &impact_case(&dir, e, rho));
    assert_names(
        &msg,
        &[
            "case.toml",
            "`material[0].youngsModulus`",
            "on mesh \"plate\"",
            "v_max = 50.000 m/s (initial speeds 50.000 + free fall over the domain",
            "limit 0.5",
            "pass through a thin wall",
        ],
    );
    // Stiff enough to bounce (elastic overlap 0.38 R and 0.05 R): the sphere must never
    // reach the plane, overlap at most the elastic closed form, and leave upwards.
    for (e, rho) in [(5e8, 2500.0), (2e11, 7800.0)] {
        let dir = scratch(&format!("hard-impact-{e}"));
        let ys = y_star(e, 0.3, e, 0.3);
        let depth = hertz_depth(ys, r, sphere_mass(rho, r), V_IMPACT);
        let mut sim = sim_in(&dir, &impact_case(&dir, e, rho));
        let mut deepest: f64 = 0.0;
        while sim.time() < sim.end_time() {
            sim.step().unwrap_or_else(|e| panic!("{e}"));
            let z = sim.particles().x[0].z;
            assert!(
                z > 0.0,
                "E = {e:e}: the centre reached the far side, z = {z:e}"
            );
            deepest = deepest.max(r - z);
            assert!(sim.quantity("wall_contacts").unwrap() <= 1.0);
        }
        let p = sim.particles();
        assert!(
            deepest <= depth && deepest > 0.5 * depth,
            "E = {e:e}: deepest overlap {deepest:e}, elastic closed form {depth:e}"
        );
        assert!(
            p.x[0].z > r && p.v[0].z > 0.0,
            "E = {e:e}: did not bounce back: z = {:e}, v_z = {:e}",
            p.x[0].z,
            p.v[0].z
        );
    }
}

// ---------------------------------------------------------------------------------------
// 2. restitution of very stiff and very soft materials at the automatic time step

/// Rebound ratios (particle–particle head on at ±v, sphere on a mesh wall at v) for a
/// frictionless Hertz contact of restitution `rest`: `e_out = v_after / v_before`. The
/// bodies start `gap` radii apart: the contact starts at a different phase of a step.
fn rebound(e_mod: f64, rho: f64, v: f64, rest: f64, extra: &str, gap: f64) -> (f64, f64) {
    let r = 0.005;
    let dir = scratch(&format!("hard-rest-{e_mod:e}-{rest}-{gap}"));
    write_mesh(&dir, "plate", &flat_plate(0.05, 4));
    let base = format!(
        "{h}{extra}{m}{i}",
        h = header(1.0, 0.0, 0.5),
        m = tmat("m", e_mod, rho, 1.0, 840.0),
        i = interaction("m", "m", rest, 0.0),
    );
    let gap = gap * r;
    let pp = base.clone()
        + &particle(1, [-r - gap, 0.0, 0.0], [v, 0.0, 0.0], r, "m")
        + &particle(2, [r + gap, 0.0, 0.0], [-v, 0.0, 0.0], r, "m");
    let wall = base
        + &mesh_section("plate", "m")
        + &particle(1, [0.0013, 0.0007, r + gap], [0.0, 0.0, -v], r, "m");
    let mut out = [0.0; 2];
    for (k, (text, what)) in [(pp, "contacts"), (wall, "wall_contacts")]
        .iter()
        .enumerate()
    {
        let mut sim = sim_in(&dir, text);
        let mut touched = false;
        run_until(
            &mut sim,
            |s| {
                let c = s.quantity(what).unwrap() > 0.0;
                touched |= c;
                touched && !c
            },
            1_000_000,
        );
        let p = sim.particles();
        out[k] = match sim.index_of(2) {
            Some(b) => (p.v[b].x - p.v[sim.index_of(1).unwrap()].x) / (2.0 * v),
            None => p.v[0].z / v,
        };
    }
    (out[0], out[1])
}

/// Every rebound of `rest` within 1 % over three phases of the contact start.
fn restitution_within_one_percent(rest: f64, extra: &str) {
    for (e_mod, rho, v) in [(2e11, 7800.0, 1.0), (1e5, 2500.0, 0.3)] {
        for gap in [0.01, 0.05, 0.13] {
            let (pp, wall) = rebound(e_mod, rho, v, rest, extra, gap);
            eprintln!("E = {e_mod:e} Pa, e = {rest} {extra:?}, gap {gap} R: e_out pp {pp:.5}, wall {wall:.5}");
            for (what, got) in [("particle–particle", pp), ("particle–wall", wall)] {
                assert!(
                    (got - rest).abs() <= 0.01 * rest,
                    "E = {e_mod:e}, {what}, {extra:?}, gap {gap} R: e_out = {got:.5}, set {rest}"
                );
            }
        }
    }
}

#[test]
fn restitution_of_steel_and_of_a_very_soft_material_within_one_percent() {
    restitution_within_one_percent(1.0, "");
    restitution_within_one_percent(0.9, "");
    restitution_within_one_percent(0.8, "");
    // At lower e the damping force is still large when the overlap returns to zero and
    // the first-order error of the explicit step grows (worst over five starting phases at
    // the default 20 steps per contact: e = 0.5 2.3 %, e = 0.3 6.2 %, e = 0.1 17 %, see
    // cases/README.md): checked with the finer steps that `steps_per_contact` asks for.
    restitution_within_one_percent(0.5, "steps_per_contact = 100.0\n");
    restitution_within_one_percent(0.3, "steps_per_contact = 200.0\n");
    restitution_within_one_percent(0.1, "steps_per_contact = 1000.0\n");
}

#[test]
#[ignore = "ENGINE: at timestep = \"auto\" (20 steps per Hertz time at v_max) e = 0.5 rebounds up to 2.3 % off (1.25 % here, steel pair, gap 0.01 R): first order in dt, the contact ends between steps while the damping force is large; an end-of-step velocity estimate in the damping does not fix it without making dense flows worse; more steps per contact for low e in setup/timestep.rs would cost dense flows 2-3x (docs/physics.md#mechanical-limits, cases/README.md#time-step, docs/accuracy.md)"]
fn restitution_half_at_auto_timestep_within_one_percent() {
    restitution_within_one_percent(0.5, "");
}

// ---------------------------------------------------------------------------------------
// 3. a 10:1 mixture in a small drum

/// KE + PE + elastic energy stored in the contacts (J).
fn mechanical(s: &Simulation) -> f64 {
    s.kinetic_energy() + s.potential_energy() + s.elastic_energy()
}

/// Tracks the largest rise of a quantity above its running minimum.
#[derive(Default)]
struct Rise {
    min: f64,
    worst: f64,
    started: bool,
}

impl Rise {
    fn push(&mut self, e: f64) {
        if !self.started {
            (self.min, self.started) = (e, true);
        }
        self.worst = self.worst.max(e - self.min);
        self.min = self.min.min(e);
    }
}

/// Every centre inside the drum of radius `rd`, length `len` and `segments` faces by at
/// least half its radius. The inner faces of the polygon lie at R cos(π/segments) from the
/// axis, with normals at the mid-angles 2π(j + ½)/segments; the caps at y = ±L/2. A
/// resting small particle pressed by the big ones overlaps a face by ~2 % of its radius, a
/// tunnelling one would have its centre outside.
fn assert_inside_drum(s: &Simulation, rd: f64, len: f64, segments: usize) {
    let apothem = rd * (PI / segments as f64).cos();
    let p = s.particles();
    for k in 0..p.len() {
        // in the drum's frame (the drum turns about y after the settling)
        let x = s.meshes()[0].pose.inverse_apply(&p.x[k]);
        let slack = p.radius[k] * 0.5;
        for j in 0..segments {
            let a = 2.0 * PI * (j as f64 + 0.5) / segments as f64;
            let out = x.x * a.cos() + x.z * a.sin() - (apothem - slack);
            assert!(
                out <= 0.0,
                "particle {} beyond face {j} by {out:e} m at t = {}",
                p.id[k],
                s.time()
            );
        }
        assert!(
            x.y.abs() <= 0.5 * len - slack,
            "particle {} beyond a cap at t = {}",
            p.id[k],
            s.time()
        );
    }
}

#[test]
fn drum_with_a_ten_to_one_mixture_loses_no_particle_and_gains_no_energy() {
    let dir = scratch("hard-drum");
    let (rd, len, segments) = (0.03, 0.02, 48);
    write_mesh(&dir, "drum", &drum(rd, len, segments, 2));
    let (settle, r_big, r_small) = (0.15, 0.003, 0.0003);
    let text = format!(
        "version = 1\n[simulation]\nend_time = 0.25\ntimestep = \"auto\"\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.04, -0.02, -0.04], max = [0.04, 0.02, 0.04] }}\n{m}{w}{i}{mesh}\
         motion = {{ rotation = {{ axis = [0.0, 1.0, 0.0], origin = [0.0, 0.0, 0.0], angular_velocity = 3.0, start_time = {settle} }} }}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.02, -0.009, -0.012], max = [0.02, 0.009, 0.015] }} }}\ncount = 6\nradius = {{ constant = {r_big} }}\nmaterial = \"m\"\nseed = 3\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.02, -0.009, -0.015], max = [0.02, 0.009, 0.015] }} }}\ncount = 120\nradius = {{ constant = {r_small} }}\nmaterial = \"m\"\nseed = 4\n",
        m = tmat("m", 1e7, 2500.0, 1.0, 840.0),
        w = tmat("w", 2e8, 7800.0, 45.0, 470.0),
        i = interaction("m", "m", 0.5, 0.4) + &interaction("m", "w", 0.5, 0.4),
        mesh = mesh_section("drum", "w"),
    );
    let mut sim = sim_in(&dir, &text);
    let n0 = sim.particles().len();
    assert_eq!(n0, 126);
    let inside = |s: &Simulation| assert_inside_drum(s, rd, len, segments);
    let mut rise = Rise::default();
    rise.push(mechanical(&sim));
    let e0 = mechanical(&sim);
    while sim.time() < settle {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        rise.push(mechanical(&sim));
        assert_eq!(
            sim.particles().len(),
            n0,
            "lost a particle at t = {}",
            sim.time()
        );
    }
    inside(&sim);
    let released = e0 - mechanical(&sim);
    assert!(released > 0.0);
    // The drum is at rest: nothing does work on the bed, and damping and friction only
    // dissipate. What the explicit step may add is its integration error, O((dt/t_c)²) of
    // a contact's energy: 1e-3 of the released energy is generous.
    assert!(
        rise.worst <= 1e-3 * released,
        "mechanical energy rose by {:e} J (released {released:e} J)",
        rise.worst
    );
    eprintln!(
        "drum settling: {} steps, largest rise of KE + PE + elastic {:.3e} J = {:.2e} of the released {released:.3e} J",
        sim.steps_done(),
        rise.worst,
        rise.worst / released
    );
    // then the drum turns at 3 rad/s: still every particle inside
    while sim.time() < sim.end_time() {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            sim.particles().len(),
            n0,
            "lost a particle at t = {}",
            sim.time()
        );
        if sim.steps_done().is_multiple_of(100) {
            inside(&sim);
        }
    }
    inside(&sim);
    assert_eq!(sim.removed().len(), 0);
    let r_max = sim.particles().radius.iter().cloned().fold(0.0, f64::max);
    let r_min = sim.particles().radius.iter().cloned().fold(1.0, f64::min);
    assert_eq!((r_max, r_min), (r_big, r_small));
}

// ---------------------------------------------------------------------------------------
// 4. a dense pile settling for 2e5 steps, with heat transfer and surface heating

#[test]
fn dense_pile_settles_for_2e5_steps_without_energy_gain_or_temperature_overshoot() {
    let dir = scratch("hard-pile");
    write_mesh(
        &dir,
        "box",
        &box_open_top([-0.0125, -0.0125, 0.0], [0.0125, 0.0125, 0.06], 2),
    );
    let (t_cold, t_hot, t_wall) = (300.0, 350.0, 320.0);
    let heat = "[enable_heat_transfer]\ninitial_temperature = 300.0\n\
         [enable_surface_heating]\ntrack_heating = \"yes\"\n\
         [particle_contact_model]\nsettings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }\n\
         [wall_contact_model]\nsettings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }\n";
    let text = format!(
        "version = 1\n[simulation]\nend_time = 100.0\ntimestep = \"auto\"\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.02, -0.02, -0.01], max = [0.02, 0.02, 0.07] }}\n{m}{w}{i}{heat}{mesh}temperature = {t_wall}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.012, -0.012, 0.001], max = [0.012, 0.012, 0.03] }} }}\ncount = 50\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"m\"\nseed = 5\ntemperature = {t_cold}\nvelocity = [0.1, -0.2, -0.3]\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.012, -0.012, 0.03], max = [0.012, 0.012, 0.055] }} }}\ncount = 50\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"m\"\nseed = 6\ntemperature = {t_hot}\n",
        m = tmat("m", 1e7, 2500.0, 1.0, 840.0),
        w = tmat("w", 2e8, 7800.0, 45.0, 470.0),
        i = interaction("m", "m", 0.5, 0.5) + &interaction("m", "w", 0.5, 0.5),
        mesh = mesh_section("box", "w"),
    );
    let mut sim = sim_in(&dir, &text);
    let th = sim.particles().thermal.as_ref().unwrap();
    let c_min = th.capacity.iter().cloned().fold(f64::INFINITY, f64::min);
    let e0 = mechanical(&sim);
    let mut rise = Rise::default();
    rise.push(e0);
    let (mut t_lo, mut t_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for _ in 0..200_000 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        rise.push(mechanical(&sim));
        // Maximum principle: conduction mixes temperatures (the wall's lies between the
        // initial ones), heating only adds; so every temperature stays in
        // [min T0, max T0 + Q/C_min], Q the heat the particles received so far.
        let upper = t_hot + sim.tally().to_particles() / c_min;
        for &t in &sim.particles().thermal.as_ref().unwrap().temperature {
            assert!(
                t >= t_cold && t <= upper,
                "T = {t} outside [{t_cold}, {upper}] at step {}",
                sim.steps_done()
            );
            t_lo = t_lo.min(t);
            t_hi = t_hi.max(t);
        }
    }
    let released = e0 - mechanical(&sim);
    assert!(sim.kinetic_energy() < 1e-6 * released, "not settled");
    assert_eq!(sim.particles().len(), 100);
    assert!(
        rise.worst <= 1e-3 * released,
        "mechanical energy rose by {:e} J above its running minimum (released {released:e} J)",
        rise.worst
    );
    assert!(sim.tally().to_particles() > 0.0 && t_hi > t_lo);
    eprintln!(
        "pile: largest rise of KE + PE + elastic {:.3e} J = {:.2e} of the released {released:.3e} J; T in [{t_lo}, {t_hi}], bound [{t_cold}, {:.4}]",
        rise.worst,
        rise.worst / released,
        t_hot + sim.tally().to_particles() / c_min
    );
}

// ---------------------------------------------------------------------------------------
// 5. one contact and a continuous force at a vertex fan, along an edge, at a grazing angle

/// A cone of `n` triangles around an apex at the origin, rim radius `rim`, falling away
/// from the apex at `slope_deg` (convex seen from +z).
fn fan(n: usize, rim: f64, slope_deg: f64) -> RawMesh {
    let zr = -rim * slope_deg.to_radians().tan();
    let mut vertices = vec![[0.0, 0.0, 0.0]];
    for k in 0..n {
        let a = 2.0 * PI * k as f64 / n as f64;
        vertices.push([rim * a.cos(), rim * a.sin(), zr]);
    }
    let triangles = (0..n as u32)
        .map(|k| [0, 1 + k, 1 + (k + 1) % n as u32])
        .collect();
    RawMesh {
        vertices,
        triangles,
    }
}

/// A roof along x: ridge on the x axis, faces falling away at `slope_deg`, `n` quads of two
/// triangles per face along x (so ridge vertices are shared by up to six triangles).
fn roof(length: f64, width: f64, n: usize, slope_deg: f64) -> RawMesh {
    let zw = -width * slope_deg.to_radians().tan();
    let mut vertices = Vec::new();
    for i in 0..=n {
        let x = -0.5 * length + length * i as f64 / n as f64;
        vertices.extend([[x, -width, zw], [x, 0.0, 0.0], [x, width, zw]]);
    }
    let id = |i: usize, j: usize| (3 * i + j) as u32;
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in 0..2 {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if (i + j) % 2 == 0 {
                triangles.extend([[a, b, c], [a, c, d]]);
            } else {
                triangles.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    RawMesh {
        vertices,
        triangles,
    }
}

#[derive(Default)]
struct FeatureRun {
    /// Steps in contact.
    contact_steps: usize,
    /// Features of the closest points met while in contact.
    features: Vec<&'static str>,
    /// Triangles of the contacts met.
    tris: Vec<u32>,
    /// Largest |F_sim − F_analytic| / (|F_analytic| + m g).
    worst: f64,
}

impl FeatureRun {
    /// The run met every feature of `want`, was in contact for more than `steps` steps and
    /// touched at least `tris` triangles.
    fn met(&self, tag: &str, want: &[&str], steps: usize, tris: usize) {
        for f in want {
            assert!(self.features.contains(f), "{tag}: met {:?}", self.features);
        }
        assert!(
            self.contact_steps > steps,
            "{tag}: {} contact steps",
            self.contact_steps
        );
        assert!(
            self.tris.len() >= tris,
            "{tag}: triangles met {:?}",
            self.tris
        );
    }

    /// Record the features and triangles of the contacts of the sphere at `x` (radius `r`)
    /// with the first mesh of `sim`, as the contact search finds them.
    fn record_contacts(&mut self, sim: &Simulation, x: &V3, r: f64) {
        let mesh = &sim.meshes()[0];
        let (mut raw_hits, mut hits, mut cands) = (Vec::new(), Vec::new(), Vec::new());
        mesh.candidates(x, r, &mut cands);
        sphere_mesh_contacts(mesh, x, r, &cands, &mut raw_hits, &mut hits);
        for h in &hits {
            let name = match h.feature {
                Feature::Face => "face",
                Feature::Edge(_) => "edge",
                Feature::Vertex(_) => "vertex",
            };
            if !self.features.contains(&name) {
                self.features.push(name);
            }
            if !self.tris.contains(&h.tri) {
                self.tris.push(h.tri);
            }
        }
    }
}

/// Where a sphere starts (m), at what velocity (m/s), and for at most how many steps.
#[derive(Debug, Clone, Copy)]
struct Shot {
    x0: [f64; 3],
    v0: [f64; 3],
    steps: usize,
}

/// The sphere and wall of a feature run: R (m), ρ (kg/m³), the sphere's and the wall's
/// Young's moduli (Pa), the restitution and gravity (m/s²).
const FEATURE_SPHERE: (f64, f64, f64, f64, f64, f64) = (0.005, 2500.0, 1e7, 2e8, 0.5, 9.81);

/// `raw` as the simulation reads it: STL stores f32, so the reference surface is the one
/// of the rounded vertices.
fn as_stored(raw: &RawMesh) -> RawMesh {
    RawMesh {
        vertices: raw
            .vertices
            .iter()
            .map(|v| v.map(|c| c as f32 as f64))
            .collect(),
        triangles: raw.triangles.clone(),
    }
}

/// The simulation of a feature run: the sphere of [`FEATURE_SPHERE`], frictionless, at
/// `shot.x0` with `shot.v0` over the wall `raw` in a domain of half-width `half`.
fn feature_sim(tag: &str, raw: &RawMesh, half: f64, shot: &Shot) -> Simulation {
    let (r, rho, e_p, e_w, rest, g) = FEATURE_SPHERE;
    let dir = scratch(&format!("hard-feature-{tag}"));
    write_mesh(&dir, "wall", raw);
    let text = format!(
        "{h}{m}{w}{i}{mesh}{p}",
        h = header(10.0, -g, half),
        m = tmat("m", e_p, rho, 1.0, 840.0),
        w = tmat("w", e_w, 7800.0, 1.0, 840.0),
        i = interaction("m", "w", rest, 0.0) + &interaction("m", "m", rest, 0.0),
        mesh = mesh_section("wall", "w"),
        p = particle(1, shot.x0, shot.v0, r, "m"),
    );
    sim_in(&dir, &text)
}

/// The sphere's position, the wall's force on it (the total less its weight) and the
/// analytic Hertz force of the closest point `q` with the half-step velocity, and the
/// overlap R − |x − q|.
fn wall_force_and_analytic(sim: &Simulation, q: impl Fn(&V3) -> V3) -> (V3, V3, V3, f64) {
    let (r, rho, e_p, e_w, rest, g) = FEATURE_SPHERE;
    let m = sphere_mass(rho, r);
    let p = sim.particles();
    let (x, f) = (p.x[0], p.force[0]);
    let f_wall = f - V3::new(0.0, 0.0, -g) * m;
    let v_half = p.v[0] - f * (0.5 * sim.dt() / m);
    let q = q(&x);
    let d = (x - q).norm();
    let delta = r - d;
    let n = (x - q) / d;
    let want = if delta > 0.0 {
        n * hertz_force(
            y_star(e_p, 0.3, e_w, 0.3),
            r,
            m,
            rest,
            delta,
            v_half.dot(&n),
        )
    } else {
        V3::zeros()
    };
    (x, f_wall, want, delta)
}

/// A frictionless sphere (R = 5 mm, e = 0.5) on `raw` from `shot.x0` at `shot.v0`, under
/// gravity, for at most `shot.steps` steps. At every step the wall force of the simulation must be, to
/// 1e-8 of the force (rounding), the Hertz force of the analytic closest point
/// (`closest(mesh, x)`, from the geometry, not from the code under test) with the
/// half-step velocity; so must its change from the step before (no jump that the smooth
/// motion does not imply); and the number of wall contacts must be 1 when that point is
/// within R and 0 otherwise. The run ends when the sphere leaves |x|, |y| < `bound` or
/// falls below the mesh.
fn feature_run(
    tag: &str,
    raw: &RawMesh,
    half: f64,
    bound: f64,
    shot: Shot,
    closest: impl Fn(&RawMesh, &V3) -> V3,
) -> FeatureRun {
    let (r, rho, _, _, _, g) = FEATURE_SPHERE;
    let raw = as_stored(raw);
    let mut sim = feature_sim(tag, &raw, half, &shot);
    let weight = sphere_mass(rho, r) * g;
    let mut run = FeatureRun::default();
    let mut last: Option<(V3, V3)> = None;
    for _ in 0..shot.steps {
        sim.step().unwrap_or_else(|e| panic!("{tag}: {e}"));
        if sim.particles().is_empty() {
            break;
        }
        let (x, f_wall, want, delta) = wall_force_and_analytic(&sim, |x| closest(&raw, x));
        let count = sim.quantity("wall_contacts").unwrap();
        if delta.abs() > 1e-9 * r {
            let expect = if delta > 0.0 { 1.0 } else { 0.0 };
            assert_eq!(
                count,
                expect,
                "{tag}: {count} contacts at step {} (δ = {delta:e}, x = {x:?})",
                sim.steps_done()
            );
        }
        if count > 0.0 {
            run.contact_steps += 1;
            run.record_contacts(&sim, &x, r);
        }
        let err = (f_wall - want).norm() / (want.norm() + weight);
        run.worst = run.worst.max(err);
        // continuity: the step-to-step change of the force is the analytic one
        if let Some((f0, w0)) = last {
            let jump = ((f_wall - f0) - (want - w0)).norm() / (want.norm() + weight);
            assert!(
                jump < 1e-8,
                "{tag}: force jump {:e} N against analytic {:e} N at step {}",
                (f_wall - f0).norm(),
                (want - w0).norm(),
                sim.steps_done()
            );
        }
        last = Some((f_wall, want));
        if x.z < -0.05 || x.x.abs().max(x.y.abs()) > bound {
            break;
        }
    }
    assert!(
        run.worst < 1e-8,
        "{tag}: wall force differs from the analytic Hertz force by {:e} of it",
        run.worst
    );
    run
}

#[test]
fn vertex_of_a_32_triangle_fan_one_contact_and_continuous_force() {
    let r = 0.005;
    for slope in [3.0, 0.05] {
        // 3°: adjacent faces differ by 0.59° (sharp edges, an owned apex); 0.05°: by 0.01°,
        // within the coplanar tolerance, yet the apex is still the closest point.
        let mesh = fan(32, 0.03, slope);
        // resting exactly on the apex
        let run = feature_run(
            &format!("apex-{slope}"),
            &mesh,
            0.06,
            1.0,
            Shot {
                x0: [0.0, 0.0, r + 1e-6],
                v0: [0.0; 3],
                steps: 3000,
            },
            closest_on,
        );
        run.met(&format!("apex-{slope}"), &["vertex"], 2900, 1);
        assert_eq!(run.features, ["vertex"], "{slope}°");
    }
    let mesh = fan(32, 0.03, 3.0);
    // off the apex along a radial edge of the fan, and towards the middle of a face
    for (tag, angle, want) in [
        ("fan-edge", 0.0, &["vertex", "edge"][..]),
        ("fan-face", PI / 32.0, &["vertex", "face"][..]),
    ] {
        let o = 2e-5;
        let run = feature_run(
            tag,
            &mesh,
            0.06,
            1.0,
            Shot {
                x0: [o * f64::cos(angle), o * f64::sin(angle), r + 1e-6],
                v0: [0.0; 3],
                steps: 20_000,
            },
            closest_on,
        );
        run.met(tag, want, 1000, 1);
    }
}

#[test]
fn sliding_along_and_off_a_ridge_one_contact_and_continuous_force() {
    let r = 0.005;
    // On the ridge line the closest point is an edge (a ridge vertex only at exactly
    // x = x_i): the contact passes from edge to edge across the ridge vertices.
    for (slope, y0, want) in [
        (3.0, 0.0, &["edge"][..]),
        (3.0, 2e-5, &["edge", "face"][..]),
        // dihedral 0.1°, within the coplanar tolerance: the ridge is still the closest point
        (0.05, 0.0, &["edge"][..]),
    ] {
        let mesh = roof(0.1, 0.03, 10, slope);
        let tag = format!("ridge-{slope}-{y0}");
        let run = feature_run(
            &tag,
            &mesh,
            0.08,
            1.0,
            Shot {
                x0: [-0.045, y0, r + 1e-6],
                v0: [0.3, 0.0, 0.0],
                steps: 6000,
            },
            closest_on,
        );
        run.met(&tag, want, 1000, 8);
    }
}

#[test]
fn grazing_across_a_fine_mesh_one_contact_and_continuous_force() {
    // 40 × 40 squares of 5 mm with alternating diagonals; the sphere comes down at 3° and
    // runs at 1° to the grid lines, starting on one: it passes over edges, diagonals and
    // vertices. The reference is the plane z = 0.
    let r = 0.005;
    let mesh = flat_plate(0.2, 40);
    let (s, a) = (0.8, 1f64.to_radians());
    let run = feature_run(
        "grazing",
        &mesh,
        0.12,
        0.1 - 0.005,
        Shot {
            x0: [-0.09, 0.0, r + 3e-4],
            v0: [s * a.cos(), s * a.sin(), -s * 3f64.to_radians().tan()],
            steps: 100_000,
        },
        |_, c| V3::new(c.x, c.y, 0.0),
    );
    run.met("grazing", &["face"], 1000, 40);
    assert_eq!(run.features, ["face"]);
}

// ---------------------------------------------------------------------------------------
// 6. degenerate geometry

fn two_glass(x1: [f64; 3], x2: [f64; 3], r: f64) -> String {
    format!(
        "{h}{m}{i}{a}{b}",
        h = header(1.0, 0.0, 0.5),
        m = tmat("g", 1e7, 2500.0, 1.0, 840.0),
        i = interaction("g", "g", 0.5, 0.5),
        a = particle(1, x1, [0.0; 3], r, "g"),
        b = particle(2, x2, [0.0; 3], r, "g"),
    )
}

#[test]
fn coincident_centres_are_an_error_before_the_run() {
    let dir = scratch("hard-coincident");
    let msg = refused(&dir, &two_glass([0.01, 0.0, 0.0], [0.01, 0.0, 0.0], 0.002));
    assert_names(
        &msg,
        &[
            "case.toml",
            "`particle[1].position`",
            "particle[1] (id 2) and particle[0] (id 1) have the same centre",
            "contact normal is undefined",
        ],
    );
}

#[test]
fn zero_velocity_and_exactly_touching_contacts_stay_finite() {
    let r = 0.002;
    // exactly touching (δ = 0) at rest, no gravity: no contact, nothing moves
    let dir = scratch("hard-touching");
    let mut sim = sim_in(&dir, &two_glass([-r, 0.0, 0.0], [r, 0.0, 0.0], r));
    sim.run_steps(500).unwrap();
    assert_eq!(sim.quantity("contacts"), Some(0.0));
    let p = sim.particles();
    let (a, b) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
    assert_eq!((p.x[a].x, p.x[b].x), (-r, r));
    assert_eq!(p.v[a].norm() + p.v[b].norm(), 0.0);
    // zero velocity, overlap 1 % of R (friction on, v_t = 0, empty spring): the stored
    // energy 8/15 Y* √R* δ^(5/2) turns into at most as much kinetic energy, momentum stays 0
    let delta = 0.01 * r;
    let dir = scratch("hard-zero-velocity");
    let mut sim = sim_in(
        &dir,
        &two_glass([-r + 0.5 * delta, 0.0, 0.0], [r - 0.5 * delta, 0.0, 0.0], r),
    );
    let stored = 8.0 / 15.0 * y_star(1e7, 0.3, 1e7, 0.3) * (0.5 * r).sqrt() * delta.powf(2.5);
    let e_el = sim.elastic_energy();
    assert!((e_el - stored).abs() <= 1e-9 * stored, "{e_el} vs {stored}");
    run_until(&mut sim, |s| s.quantity("contacts") == Some(0.0), 10_000);
    sim.run_steps(10).unwrap();
    let p = sim.particles();
    assert!(p
        .x
        .iter()
        .chain(&p.v)
        .chain(&p.omega)
        .all(|v| v.iter().all(|c| c.is_finite())));
    let ke = sim.kinetic_energy();
    assert!(
        ke > 0.0 && ke <= stored * (1.0 + 1e-3),
        "KE {ke:e} from stored {stored:e}"
    );
    let momentum: V3 = (0..p.len()).map(|k| p.v[k] * p.mass[k]).sum();
    assert!(momentum.norm() <= 1e-12 * (p.mass[0] * p.v[0].norm()));
}

#[test]
fn centre_on_a_triangle_plane() {
    let r = 0.005;
    let dir = scratch("hard-on-plane");
    write_mesh(&dir, "plate", &flat_plate(0.02, 2));
    let case = |x: [f64; 3]| {
        format!(
            "{h}{m}{w}{i}{mesh}{p}",
            h = header(1.0, 0.0, 0.1),
            m = tmat("m", 1e7, 2500.0, 1.0, 840.0),
            w = tmat("w", 2e8, 7800.0, 1.0, 840.0),
            i = interaction("m", "w", 0.5, 0.3) + &interaction("m", "m", 0.5, 0.3),
            mesh = mesh_section("plate", "w"),
            p = particle(1, x, [0.0; 3], r, "m"),
        )
    };
    // centre in the plate, on its plane: overlap = R, refused before the run
    let msg = refused(&dir, &case([0.003, 0.001, 0.0]));
    assert_names(
        &msg,
        &[
            "`particle[0].position`",
            "particle[0] (id 1)",
            "overlaps mesh \"plate\"",
            "100 % of its radius",
            "limit 10 %",
        ],
    );
    // centre on the plane z = 0 but beside the plate, 0.95 R from its edge x = 0.01:
    // an edge contact with an in-plane normal; the sphere is pushed along +x only
    let mut sim = sim_in(&dir, &case([0.01 + 0.95 * r, 0.002, 0.0]));
    assert_eq!(sim.particles().x[0].z, 0.0);
    run_until(
        &mut sim,
        |s| s.quantity("wall_contacts") == Some(0.0),
        10_000,
    );
    let p = sim.particles();
    assert!(p.v[0]
        .iter()
        .chain(p.omega[0].iter())
        .all(|c| c.is_finite()));
    assert!(
        p.v[0].x > 0.0 && p.v[0].y == 0.0 && p.v[0].z == 0.0,
        "v = {:?}",
        p.v[0]
    );
    // and the contact routine itself, centre exactly in a triangle: one contact, a unit
    // normal along ±z, distance 0
    let mesh = &sim.meshes()[0];
    let cands: Vec<u32> = (0..mesh.triangle_count() as u32).collect();
    let (mut raw, mut out) = (Vec::new(), Vec::new());
    for c in [
        V3::new(0.003, 0.001, 0.0),
        V3::new(0.005, 0.005, 0.0),
        V3::zeros(),
    ] {
        sphere_mesh_contacts(mesh, &c, r, &cands, &mut raw, &mut out);
        assert_eq!(out.len(), 1, "at {c:?}: {out:?}");
        let h = &out[0];
        assert_eq!(h.dist, 0.0);
        assert!(
            (h.normal.z.abs() - 1.0).abs() < 1e-15,
            "normal {:?}",
            h.normal
        );
    }
}

// ---------------------------------------------------------------------------------------
// 7. an unstable explicit thermal update

/// Tiny (R = 0.1 mm), very conductive (2000 W/(m K)), low-capacity spheres at 300 K and
/// 400 K closing at 4 cm/s: the conductance of the growing contact soon exceeds m c / dt.
/// The limit is predicted before step 1 and the thermal update sub-stepped; with
/// `plain` the sub-stepping is switched off and the run-time guard must stop the run.
/// Runs 3000 steps or until the run stops (the message); `each` sees the temperatures
/// (ids 1, 2) after every step.
fn conductive_pair(plain: bool, mut each: impl FnMut(u64, f64, f64)) -> Option<String> {
    let r = 1e-4;
    let dir = scratch("hard-thermal");
    let text = format!(
        "{h}{m}{i}[enable_heat_transfer]\ninitial_temperature = 300.0\n{a}temperature = 300.0\n{b}temperature = 400.0\n",
        h = header(1.0, 0.0, 0.5),
        m = tmat("m", 1e5, 2500.0, 2000.0, 50.0),
        i = interaction("m", "m", 0.5, 0.0),
        a = particle(1, [-r, 0.0, 0.0], [0.02, 0.0, 0.0], r, "m"),
        b = particle(2, [r, 0.0, 0.0], [-0.02, 0.0, 0.0], r, "m"),
    );
    let scene = scene_in(&dir, &text);
    assert!(
        Simulation::new(&scene).thermal_substeps() > 1,
        "the limit is predicted"
    );
    let options = Options {
        thermal_substeps: plain.then_some(1),
        ..Options::default()
    };
    let mut sim = Simulation::with_options(&scene, options);
    while sim.steps_done() < 3000 {
        if let Err(e) = sim.step() {
            return Some(e.to_string());
        }
        let t = &sim.particles().thermal.as_ref().unwrap().temperature;
        each(
            sim.steps_done(),
            t[sim.index_of(1).unwrap()],
            t[sim.index_of(2).unwrap()],
        );
    }
    None
}

#[test]
fn unstable_thermal_update_stops_the_run_before_temperatures_leave_their_bounds() {
    let bounds = |step, t1, t2| {
        for t in [t1, t2] {
            assert!((300.0..=400.0).contains(&t), "T = {t} at step {step}");
        }
    };
    // sub-stepped: the run goes on, within the bounds
    assert_eq!(conductive_pair(false, bounds), None);
    // without the sub-steps the run-time guard stops it, naming the cause
    let err = conductive_pair(true, bounds).expect("the guard stops the plain update");
    assert_names(
        &err,
        &[
            "run stopped at step",
            "explicit temperature update of particle",
            "is unstable: dt Σh_c / (m c) =",
            "use a timestep below",
        ],
    );
}

#[test]
fn unstable_thermal_update_never_reverses_a_temperature_difference() {
    for plain in [false, true] {
        conductive_pair(plain, |step, t1, t2| {
            assert!(
                t1 <= t2,
                "the colder particle became the hotter one at step {step}: {t1} > {t2}"
            );
        });
    }
}

// ---------------------------------------------------------------------------------------
// 8. bad placement: large initial overlaps

#[test]
fn large_initial_overlap_is_an_error_naming_the_particles() {
    let r = 0.002;
    let dir = scratch("hard-overlap");
    // three particles; the third overlaps the first by half a radius
    let text = two_glass([0.0, 0.0, 0.0], [0.01, 0.0, 0.0], r)
        + &particle(3, [0.003, 0.0, 0.0], [0.0; 3], r, "g");
    let msg = refused(&dir, &text);
    assert_names(
        &msg,
        &[
            "`particle[2].position`",
            "particle[2] (id 3) at [0.003, 0.0, 0.0] overlaps particle[0] (id 1) at [0.0, 0.0, 0.0]",
            "by 1.000e-3 m, 50 % of the smaller radius (limit 10 %)",
        ],
    );
    // below the limit (8 %) the run starts and nothing explodes: the kinetic energy after
    // the separation is at most the stored elastic energy of the initial overlap
    let delta = 0.08 * r;
    let mut sim = sim_in(
        &dir,
        &two_glass([-r + 0.5 * delta, 0.0, 0.0], [r - 0.5 * delta, 0.0, 0.0], r),
    );
    let stored = 8.0 / 15.0 * y_star(1e7, 0.3, 1e7, 0.3) * (0.5 * r).sqrt() * delta.powf(2.5);
    run_until(&mut sim, |s| s.quantity("contacts") == Some(0.0), 10_000);
    let ke = sim.kinetic_energy();
    assert!(
        ke > 0.0 && ke <= stored * (1.0 + 1e-3),
        "KE {ke:e} from stored {stored:e}"
    );
}

/// An insertion that cannot fit: a count whose spheres' volume alone exceeds the region's
/// is refused before any attempt, with both volumes; a count below that bound but above
/// what random insertion can place (about a third of the volume: the jamming of random
/// sequential addition) is refused once the region stops taking spheres; a count well
/// below fits. All in well under a second (a mistyped count must not try for hours).
#[test]
fn an_insertion_that_cannot_fit_is_refused_naming_the_count() {
    let dir = scratch("hard-insertion");
    // a 10 mm cube and spheres of radius 1 mm: at most 1e-6 / (4/3 π 1e-9) = 238 by volume
    let case = |count: usize| {
        format!(
            "{h}{m}{i}[[insertion]]\nregion = {{ box = {{ min = [0.0, 0.0, 0.0], max = [0.01, 0.01, 0.01] }} }}\ncount = {count}\nradius = {{ constant = 0.001 }}\nmaterial = \"g\"\n",
            h = header(1.0, 0.0, 0.5),
            m = tmat("g", 1e7, 2500.0, 1.0, 840.0),
            i = interaction("g", "g", 0.5, 0.5),
        )
    };
    let bound = 1e-6 / (4.0 / 3.0 * std::f64::consts::PI * 1e-9);
    let msg = refused(&dir, &case(bound.ceil() as usize));
    assert_names(
        &msg,
        &[
            "`insertion[0].count`",
            "239 spheres of radius at least 1.000e-3 m have a volume of at least 1.001e-6 m³, more than the region's 1.000e-6 m³",
        ],
    );
    // centres within [r, 9 mm]: an 8 mm cube of centres, spheres 2 mm across; random
    // insertion jams well below the volume bound
    let msg = refused(&dir, &case(bound.floor() as usize));
    assert_names(&msg, &["`insertion[0].count`", "of 238 particles fit"]);
    let placed = number_after(&msg, "only ").expect("the count placed") as usize;
    // the jamming density of random sequential addition of equal spheres is 0.38 (Torquato,
    // Uche & Stillinger 2006, Phys. Rev. E 74, 061308); the walls lower it in a small box
    let fraction = placed as f64 / bound;
    assert!(
        (0.15..0.40).contains(&fraction),
        "{placed} placed: {fraction:.3} of the region's volume"
    );
    let scene = try_scene(&dir, &case(placed / 2)).expect("half the jammed count fits");
    assert_eq!(scene.particles.len(), placed / 2);
}

/// Newton's third law for the pair contacts, with pairs inside a block of the pair pass
/// (shares added in place) and across blocks (reverse slots) both present: two clouds of
/// 700 spheres each (hertz + history, friction, no gravity, no walls) thrown into each
/// other. Every pair force and torque is equal and opposite (the torques' lever arms add
/// up to the centre distance), and velocity Verlet conserves the discrete linear and
/// angular momentum (orbital + spin) of pairwise antisymmetric interactions exactly: both
/// stay at their initial values up to rounding while the collision dissipates energy.
#[test]
fn two_colliding_clouds_conserve_linear_and_angular_momentum() {
    let dir = scratch("hard-clouds");
    let cloud = |x0: f64, x1: f64, v: [f64; 3], seed: u64| {
        format!(
            "[[insertion]]\nregion = {{ box = {{ min = [{x0}, -0.01, -0.01], max = [{x1}, 0.01, 0.01] }} }}\ncount = 700\nradius = {{ uniform = [0.0008, 0.0012] }}\nmaterial = \"g\"\nseed = {seed}\nvelocity = [{:e}, {:e}, {:e}]\n",
            v[0], v[1], v[2]
        )
    };
    let text = format!(
        "{h}{m}{i}{a}{b}",
        h = header(1.0, 0.0, 0.2),
        m = tmat("g", 1e7, 2500.0, 1.0, 840.0),
        i = interaction("g", "g", 0.5, 0.5),
        a = cloud(-0.021, -0.0005, [1.0, 0.2, 0.0], 11),
        b = cloud(0.0005, 0.021, [-0.6, 0.0, 0.3], 12),
    );
    let mut sim = sim_in(&dir, &text);
    let n = sim.particles().len();
    assert_eq!(n, 1400);
    let moments = |s: &Simulation| {
        let p = s.particles();
        let (mut lin, mut ang, mut scale_p, mut scale_l) = (V3::zeros(), V3::zeros(), 0.0, 0.0);
        for k in 0..p.len() {
            let mv = p.v[k] * p.mass[k];
            lin += mv;
            ang += p.x[k].cross(&mv) + p.omega[k] * p.inertia[k];
            scale_p += mv.norm();
            scale_l += p.x[k].norm() * mv.norm() + p.inertia[k] * p.omega[k].norm();
        }
        (lin, ang, scale_p, scale_l)
    };
    let (p0, l0, sp, sl) = moments(&sim);
    let ke0 = sim.kinetic_energy();
    let mut most_contacts = 0.0f64;
    for _ in 0..40 {
        sim.run_steps(100).unwrap();
        most_contacts = most_contacts.max(sim.quantity("contacts").unwrap());
        let (p, l, _, _) = moments(&sim);
        assert!(
            (p - p0).norm() <= 1e-12 * sp,
            "linear momentum {p:?} vs {p0:?}"
        );
        assert!(
            (l - l0).norm() <= 1e-12 * sl,
            "angular momentum {l:?} vs {l0:?}"
        );
    }
    assert_eq!(sim.particles().len(), n, "no particle left the domain");
    assert!(
        most_contacts > 300.0,
        "the clouds collided ({most_contacts} contacts at most)"
    );
    let ke = sim.kinetic_energy();
    assert!(
        ke < 0.9 * ke0,
        "the collision dissipated energy: {ke:e} of {ke0:e} J"
    );
    // the spins took up angular momentum from the orbits: the torques did act
    let spin: f64 = (0..n)
        .map(|k| (sim.particles().omega[k] * sim.particles().inertia[k]).norm())
        .sum();
    assert!(spin > 1e-6 * sl, "spin angular momentum {spin:e}");
}
