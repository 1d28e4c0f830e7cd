//! The time- and temperature-dependent contact laws against closed forms and an independent
//! integration: the Hertz contact time under a modulus factor α (`t_H ∝ α^(−2/5)`), the
//! time from sliding to rolling of a sphere launched on a plate (`2 v₀ / (7 μ g)`, and for a
//! μ that changes in time the time at which `∫ μ g dt = 2 v₀ / 7`), a friction set by the
//! temperature of a hot or a cold plate, the slide whose own slip heat raises the friction
//! (against a Runge–Kutta integration of v, ω and T written here), the energy budget and
//! determinism across thread counts.

use crate::common::*;
use std::f64::consts::PI;
use thermogran::sim::Simulation;

const G: f64 = 9.81;

fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

fn mat(name: &str, y: f64, lambda: f64, c: f64, extra: &str) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = {y:e}\npoissonsRatio = 0.3\ndensity = 2500.0\nthermalConductivity = {lambda:e}\nthermalCapacity = {c:e}\nelectricalResistivity = 1.0\n{extra}"
    )
}

fn header(end: f64, dt: f64, g: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = {end:e}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n"
    )
}

/// Steps of a head-on impact of two equal spheres (R = 5 mm, Y = 1e7 Pa, e = 1, 0.5 m/s
/// each) during which they overlap, with the material line `extra` (a `YModifier`) and
/// the impact starting at `t_start`.
fn contact_steps(extra: &str, dt: f64, t_start: f64, tag: &str) -> u64 {
    let (r, v) = (0.005, 0.5);
    let gap = 2.0 * v * dt;
    // the spheres close the gap at 2 v from x = ±(r + gap/2 + v t_start)
    let x = r + 0.5 * gap + v * t_start;
    let text = format!(
        "{h}{m}{i}[particle_contact_model]\nnormal = \"hertz/time_dependent\"\n\
         [[particle]]\nid = 1\nposition = [{x1:e}, 0.0, 0.0]\nvelocity = [{v}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n\
         [[particle]]\nid = 2\nposition = [{x:e}, 0.0, 0.0]\nvelocity = [{mv}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n",
        h = header(1.0, dt, 0.0),
        m = mat("glass", 1e7, 1.0, 840.0, extra),
        i = interaction("glass", "glass", 1.0, 0.0),
        x1 = -x,
        mv = -v,
    );
    let mut sim = sim_in(&scratch(&format!("laws-th-{tag}")), &text);
    let (mut steps, mut touched) = (0, false);
    for _ in 0..2_000_000 {
        sim.step().unwrap();
        let p = sim.particles();
        let d = (p.x[0] - p.x[1]).norm();
        if d < 2.0 * r {
            steps += 1;
            touched = true;
        } else if touched {
            return steps;
        }
    }
    panic!("{tag}: the contact did not end");
}

#[test]
fn hertz_contact_time_scales_with_the_modulus_factor_to_the_minus_two_fifths() {
    // t_H = 2.87 (m*² / (R* Y*² v))^(1/5): Y* → α Y* gives α^(−2/5)
    let (r, v, y) = (0.005, 0.5, 1e7);
    let m = 2500.0 * 4.0 / 3.0 * PI * r * r * r;
    let y_star = y / (2.0 * (1.0 - 0.09));
    let t_h = 2.87 * ((m / 2.0).powi(2) / (r / 2.0 * y_star * y_star * 2.0 * v)).powf(0.2);
    let dt = t_h / 400.0;
    let base = contact_steps("YModifier = 1.0\n", dt, 0.0, "one") as f64;
    assert!(
        rel(base * dt, t_h) < 0.01,
        "α = 1: {:.4e} s vs {t_h:.4e} s",
        base * dt
    );
    // a number, and a table whose ramp is over before the impact (held at its last row)
    let t0 = 200.0 * dt;
    for (alpha, extra, start) in [
        (4.0, "YModifier = 4.0\n".to_string(), 0.0),
        (0.25, "YModifier = 0.25\n".to_string(), 0.0),
        (
            4.0,
            format!("YModifier = [[0.0, 1.0], [{:e}, 4.0]]\n", 0.5 * t0),
            t0,
        ),
    ] {
        let n = contact_steps(&extra, dt, start, &format!("{alpha}-{start}")) as f64;
        let want = base * f64::powf(alpha, -0.4);
        eprintln!("α = {alpha}: {n} steps vs {want:.1} (α = 1: {base}, t_H/dt = 400)");
        assert!(
            rel(n, want) < 0.01,
            "α = {alpha}: {n} steps, closed form {want:.1} (relative {:.2e})",
            rel(n, want)
        );
    }
}

#[test]
fn time_dependent_modulus_impact_heat_is_the_energy_lost() {
    // two spheres head on at ±0.5 m/s, e = 0.5, both moduli scaled by 4, 50 steps per
    // contact time of the scaled modulus: heat generated = kinetic energy lost
    // = ½ m* v² (1 − e²)
    let (r, v, y, e, alpha) = (0.005, 0.5, 1e7, 0.5, 4.0);
    let m = 2500.0 * 4.0 / 3.0 * PI * r * r * r;
    let y_star = alpha * y / (2.0 * (1.0 - 0.09));
    let t_h = 2.87 * ((m / 2.0).powi(2) / (r / 2.0 * y_star * y_star * 2.0 * v)).powf(0.2);
    let dt = t_h / 50.0;
    let x = r + 2.0 * v * dt;
    let text = format!(
        "{h}{mat}{i}[enable_heat_transfer]\n[enable_surface_heating]\n\
         [particle_contact_model]\nnormal = \"hertz time dependent\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [[particle]]\nid = 1\nposition = [{x1:e}, 0.0, 0.0]\nvelocity = [{v}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n\
         [[particle]]\nid = 2\nposition = [{x:e}, 0.0, 0.0]\nvelocity = [{mv}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n",
        h = header(3.0 * t_h, dt, 0.0),
        mat = mat("glass", y, 1.0, 840.0, "YModifier = 4.0\n"),
        i = interaction("glass", "glass", e, 0.3),
        x1 = -x,
        mv = -v,
    );
    let mut sim = sim_in(&scratch("laws-td-heat"), &text);
    let ke0 = sim.kinetic_energy();
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
    }
    let lost = ke0 - sim.kinetic_energy() - sim.elastic_energy();
    let heat = sim.tally().generated();
    let closed = 0.5 * (m / 2.0) * (2.0 * v) * (2.0 * v) * (1.0 - e * e);
    eprintln!("α = 4 impact: heat {heat:.6e} J, lost {lost:.6e} J, closed form {closed:.6e} J");
    assert!(rel(heat, lost) < 0.005, "heat {heat:e} vs lost {lost:e}");
    assert!(
        rel(heat, closed) < 0.005,
        "heat {heat:e} vs ½ m* v² (1 − e²) = {closed:e}"
    );
}

/// Two glass spheres (R = 2 mm, modulus `y`, material line `extra`) with the particle
/// normal law `model`, heat transfer on, `v_max` given: for the time-step analysis.
fn two_spheres(y: f64, extra: &str, model: &str, v_max: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\nmax_velocity = {v_max}\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n{m}{i}[enable_heat_transfer]\n[particle_contact_model]\nnormal = \"{model}\"\n\
         [[particle]]\nposition = [0.0, 0.0, 0.0]\nvelocity = [0.0, 0.0, -1.0]\nradius = 0.002\nmaterial = \"glass\"\n[[particle]]\nposition = [0.1, 0.0, 0.0]\nradius = 0.002\nmaterial = \"glass\"\n",
        m = mat("glass", y, 100.0, 840.0, extra),
        i = interaction("glass", "glass", 0.5, 0.3),
    )
}

#[test]
fn the_time_step_is_chosen_for_the_stiffest_modulus_of_the_run() {
    // "auto" with a modifier that reaches 4 gives the time step of 4 Y without modifier
    let dt_of = |y: f64, extra: &str, model: &str, tag: &str| {
        scene_in(
            &scratch(&format!("laws-dt-{tag}")),
            &two_spheres(y, extra, model, 1.0),
        )
        .dt
    };
    let stiff = dt_of(
        1e7,
        "YModifier = [[0.0, 0.5], [1.0, 4.0], [2.0, 1.0]]\n",
        "hertz/time_dependent",
        "mod",
    );
    let plain = dt_of(4e7, "", "hertz", "plain");
    assert!(rel(stiff, plain) < 1e-12, "{stiff:e} vs {plain:e}");
    assert!(dt_of(1e7, "", "hertz", "soft") > 1.2 * plain);
}

#[test]
fn the_thermal_limits_are_taken_at_the_softest_modulus_of_the_run() {
    // a modulus softening to ¼: the contacts' conductance limit is that of Y/4 (the
    // largest overlap), the time step that of Y; v_max = 1 m/s
    let text = two_spheres;
    let scene = |y: f64, extra: &str, model: &str, tag: &str| {
        scene_in(
            &scratch(&format!("laws-thermal-{tag}")),
            &text(y, extra, model, 1.0),
        )
    };
    // the impact-overlap check too is taken at the softest modulus: at 7 m/s the modulus
    // softened to 2.5e6 Pa would overlap by more than half the radius
    let path = scratch("laws-thermal-deep").join("case.toml");
    let deep = text(
        1e7,
        "YModifier = [[0.0, 1.0], [1.0, 0.25]]\n",
        "hertz/time_dependent",
        7.0,
    );
    let case = thermogran::case::parse_case(&deep, &path).unwrap();
    let err = thermogran::setup::build_scene(case)
        .unwrap_err()
        .to_string();
    assert!(err.contains("would overlap by"), "{err}");
    scene_in(
        &scratch("laws-thermal-deep-plain"),
        &text(1e7, "", "hertz", 7.0),
    );
    let conductance = |s: &thermogran::setup::Scene| {
        s.timestep
            .thermal
            .as_ref()
            .unwrap()
            .particle
            .as_ref()
            .unwrap()
            .conductance
    };
    let soft = scene(
        1e7,
        "YModifier = [[0.0, 1.0], [1.0, 0.25]]\n",
        "hertz/time_dependent",
        "mod",
    );
    let plain_soft = scene(2.5e6, "", "hertz", "soft");
    let plain_stiff = scene(1e7, "", "hertz", "stiff");
    assert!(rel(conductance(&soft), conductance(&plain_soft)) < 1e-12);
    assert!(conductance(&plain_soft) > 1.2 * conductance(&plain_stiff));
    assert!(rel(soft.dt, plain_stiff.dt) < 1e-12);
}

/// A sphere (R = 5 mm, ρ = 2500, Y = 1e7 Pa, e = 0.5) resting on a flat plate at its
/// static Hertz overlap, launched along x at `v0` without spin, with heat transfer and
/// wall surface heating; `particle` and `plate` are the two material lines (their
/// thermal properties), `model` the wall contact model's law lines, `extra` anything
/// else (an interaction modifier). Its lever arm, `R − δ₀`.
struct Slide {
    sim: Simulation,
    lever: f64,
    v0: f64,
}

const R: f64 = 0.005;

/// A glass sphere launched sliding on a steel plate: speed `v0` (m/s), friction `mu0` of
/// the interaction, the plate's and the sphere's temperatures (K) and the sphere's heat
/// capacity `c_p` (J/(kg K)).
#[derive(Debug, Clone, Copy)]
struct Launch {
    v0: f64,
    mu0: f64,
    t_plate: f64,
    t_particle: f64,
    c_p: f64,
}

impl Default for Launch {
    fn default() -> Self {
        Launch {
            v0: 0.5,
            mu0: 0.2,
            t_plate: 293.15,
            t_particle: 293.15,
            c_p: 840.0,
        }
    }
}

/// The sphere of `launch` sliding with the wall model `model` (`extra`: more interaction
/// keys), resting at its static overlap.
fn slide(launch: &Launch, model: &str, extra: &str, tag: &str) -> Slide {
    let Launch {
        v0,
        mu0,
        t_plate,
        t_particle,
        c_p,
    } = *launch;
    let m = 2500.0 * 4.0 / 3.0 * PI * R * R * R;
    let y_star = 1e7 / (2.0 * (1.0 - 0.09));
    let delta0 = (3.0 * m * G / (4.0 * y_star * R.sqrt())).powf(2.0 / 3.0);
    let dir = scratch(&format!("laws-slide-{tag}"));
    let plate = thermogran::mesh::generate::flat_plate(0.4, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let text = format!(
        "{h}{mp}{mw}[[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = 0.5\ncoefficientFriction = {mu0}\n{extra}{i}\
         [enable_heat_transfer]\ninitial_temperature = {t_particle}\n\
         [enable_surface_heating]\ntrack_heating = \"yes\"\n\
         [wall_contact_model]\n{model}settings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"steel\"\ntemperature = {t_plate}\n\
         [[particle]]\nid = 1\nposition = [-0.1, 0.0, {z:e}]\nvelocity = [{v0}, 0.0, 0.0]\nradius = {R}\nmaterial = \"glass\"\n",
        h = header(1.0, 1e-5, -G),
        mp = mat("glass", 1e7, 0.0, c_p, ""),
        mw = mat("steel", 1e7, 1.0, 500.0, ""),
        i = interaction("glass", "glass", 0.5, mu0),
        z = R - delta0,
    );
    Slide {
        sim: sim_in(&dir, &text),
        lever: R - delta0,
        v0,
    }
}

impl Slide {
    /// Step until the contact point stops slipping, `v_x − ω_y c ≤ 10⁻⁴ v₀`: the time.
    fn time_to_rolling(&mut self) -> f64 {
        for _ in 0..1_000_000 {
            self.sim.step().unwrap();
            let p = self.sim.particles();
            if p.v[0].x - p.omega[0].y * self.lever <= 1e-4 * self.v0 {
                return self.sim.time();
            }
        }
        panic!("never rolled");
    }

    /// Heat generated against the mechanical energy lost since the launch (KE at v0, the
    /// static overlap's elastic energy nearly the same at both ends).
    fn budget(&self, ke0: f64, el0: f64) -> (f64, f64) {
        let s = &self.sim;
        let lost = ke0 + el0 - s.kinetic_energy() - s.elastic_energy();
        (s.tally().generated(), lost)
    }
}

/// `2 v₀ / (7 μ g)`, measured with μ as the law gives it, and the heat of the slide equal
/// to the mechanical energy it took (0.5 %).
fn check_rolling(s: &mut Slide, mu: f64, what: &str) {
    let want = 2.0 * s.v0 / (7.0 * mu * G);
    check_rolling_at(s, want, what);
}

/// The slide reaches rolling at `want` (s, within 1 %) and its heat equals the mechanical
/// energy it took (0.5 %).
fn check_rolling_at(s: &mut Slide, want: f64, what: &str) {
    let (ke0, el0) = (s.sim.kinetic_energy(), s.sim.elastic_energy());
    let t = s.time_to_rolling();
    assert!(
        rel(t, want) < 0.01,
        "{what}: rolling after {t:.5e} s, closed form {want:.5e} s"
    );
    let (heat, lost) = s.budget(ke0, el0);
    eprintln!(
        "{what}: t_roll {t:.5e} s vs {want:.5e} s ({:.2e}); heat/lost − 1 = {:.2e}",
        rel(t, want),
        heat / lost - 1.0
    );
    assert!(
        rel(heat, lost) < 0.005,
        "{what}: heat {heat:.6e} J vs energy lost {lost:.6e} J"
    );
}

const PLAIN: &str = "normal = \"hertz\"\ntangential = \"history/time_dependent\"\n";

#[test]
fn time_dependent_friction_rolls_after_two_v0_over_seven_mu_g() {
    // a number: μ = 1.5 μ₀
    let mut s = slide(
        &Launch::default(),
        PLAIN,
        "coefficientFrictionModifier = 1.5\n",
        "td-num",
    );
    check_rolling(&mut s, 0.3, "f = 1.5");
    // a ramp μ(t) = μ₀ (1 + t/T₁) for t < T₁: rolling where ∫ μ g dt = 2 v₀ / 7, i.e.
    // μ₀ g (t + t²/(2 T₁)) = 2 v₀ / 7
    let (mu0, t1, v0) = (0.3, 0.05, 0.5);
    let ramp = format!("coefficientFrictionModifier = [[0.0, 1.0], [{t1}, 2.0]]\n");
    let launch = Launch {
        v0,
        mu0,
        ..Launch::default()
    };
    let mut s = slide(&launch, PLAIN, &ramp, "td-ramp");
    let q = 2.0 * v0 / (7.0 * mu0 * G);
    let want = (-1.0 + (1.0 + 2.0 * q / t1).sqrt()) * t1;
    assert!(want < t1);
    check_rolling_at(&mut s, want, "ramp");
}

const TEMPDEP: &str = "normal = \"hertz\"\ntangential = \"history/tempdep\"\nLUTfriction = [[300.0, 0.0], [400.0, 0.3]]\n";

#[test]
fn tempdep_friction_at_a_hot_and_a_cold_plate() {
    // μ = μ₀ + Δμ((T_p + T_w)/2), the particle not conducting (λ = 0) and so heated only
    // by its share of the slip, which a large capacity makes negligible
    let mu0 = 0.2;
    for (t_plate, dmu) in [(300.0, 0.0), (500.0, 0.3), (400.0, 0.15)] {
        let launch = Launch {
            mu0,
            t_plate,
            t_particle: 300.0,
            c_p: 1e6,
            ..Launch::default()
        };
        let mut s = slide(&launch, TEMPDEP, "", &format!("temp-{t_plate}"));
        check_rolling(&mut s, mu0 + dmu, &format!("plate at {t_plate} K"));
    }
}

/// The slide with its own heat feeding back, integrated here (RK4) from the rigid-body
/// equations: `dv/dt = −μ g`, `d(ω c)/dt = (5/2) μ g c²/R²`, the particle's share of the
/// slip power `m c_p dT/dt = β μ m g (v − ω c)` with β the Nguyen share, and
/// `μ = μ₀ + Δμ((T + T_w)/2)` (T_w the plate's temperature, `lever` = c); until `v = ω c`.
/// The time and temperature rise at rolling.
fn coupled(launch: &Launch, beta: f64, lever: f64, lut: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let Launch {
        v0,
        mu0,
        t_plate: t_w,
        t_particle: t0,
        c_p,
    } = *launch;
    let mu = |t: f64| mu0 + lut(0.5 * (t + t_w));
    let f = |y: [f64; 3]| {
        let m = mu(y[2]);
        [
            -m * G,
            2.5 * m * G * lever * lever / (R * R),
            beta * m * G * (y[0] - y[1]) / c_p,
        ]
    };
    let h = 1e-6;
    let (mut y, mut t) = ([v0, 0.0, t0], 0.0);
    while y[0] > y[1] {
        let k1 = f(y);
        let at = |k: [f64; 3], s: f64| [y[0] + s * k[0], y[1] + s * k[1], y[2] + s * k[2]];
        let k2 = f(at(k1, 0.5 * h));
        let k3 = f(at(k2, 0.5 * h));
        let k4 = f(at(k3, h));
        let prev = y;
        for c in 0..3 {
            y[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
        }
        if y[0] <= y[1] {
            // linear interpolation of the crossing inside the last step
            let (a, b) = (prev[0] - prev[1], y[0] - y[1]);
            let frac = a / (a - b);
            return (t + frac * h, prev[2] + frac * (y[2] - prev[2]) - t0);
        }
        t += h;
    }
    (t, y[2] - t0)
}

#[test]
fn tempdep_slide_heated_by_its_own_slip_follows_the_coupled_equations() {
    // β = ½ (ρ_p/(ρ_p+ρ_w) + λ_p/(λ_p+λ_w)) with ρ_p = ρ_w, λ_p = 0: ¼; c_p small enough
    // for the slip to heat the particle by about 100 K, which raises μ by about 0.15
    let (v0, mu0, t_w, t0, c_p) = (1.0, 0.2, 293.15, 293.15, 4e-4);
    let beta = 0.5 * (0.5 + 0.0);
    let launch = Launch {
        v0,
        mu0,
        t_plate: t_w,
        t_particle: t0,
        c_p,
    };
    let mut s = slide(&launch, TEMPDEP, "", "feedback");
    let lever = s.lever;
    let lut = |t: f64| (0.3 * (t - 300.0) / 100.0).clamp(0.0, 0.3);
    let (t_want, dt_want) = coupled(&launch, beta, lever, &lut);
    let (ke0, el0) = (s.sim.kinetic_energy(), s.sim.elastic_energy());
    let t = s.time_to_rolling();
    let temp = s.sim.particles().thermal.as_ref().unwrap().temperature[0] - t0;
    // the feedback matters: μ₀ alone would roll later
    let t_const = 2.0 * v0 / (7.0 * mu0 * G);
    assert!(t_want < 0.95 * t_const, "{t_want} vs {t_const}");
    assert!(
        rel(t, t_want) < 0.01,
        "rolling after {t:.5e} s, coupled equations {t_want:.5e} s"
    );
    assert!(
        rel(temp, dt_want) < 0.01,
        "temperature rise {temp:.4} K, coupled equations {dt_want:.4} K"
    );
    let (heat, lost) = s.budget(ke0, el0);
    eprintln!("feedback: t_roll {t:.5e} s vs {t_want:.5e} s, ΔT {temp:.4} K vs {dt_want:.4} K, μ₀ alone {t_const:.5e} s; heat/lost − 1 = {:.2e}", heat / lost - 1.0);
    assert!(
        rel(heat, lost) < 0.005,
        "heat {heat:.6e} J vs energy lost {lost:.6e} J"
    );
}

/// The whole particle state and every wall temperature, written out exactly (`{:?}`
/// prints the shortest decimal that reads back to the same bits).
fn fingerprint(sim: &Simulation) -> String {
    let walls: Vec<_> = sim
        .meshes()
        .iter()
        .map(|m| &m.thermal.as_ref().unwrap().temperature)
        .collect();
    format!("{:?}\n{walls:?}", sim.particles())
}

/// The pour of `text` into the box (in scratch directory `tag`) on `threads` threads to
/// its end time, and what `finish` makes of it.
fn pour(
    tag: &str,
    text: &str,
    threads: usize,
    finish: impl Fn(&Simulation) -> String + Sync,
) -> String {
    let dir = scratch(tag);
    write_pour_box(&dir);
    on_threads(threads, || {
        let mut s = sim_in(&dir, text);
        while s.time() < s.end_time() {
            s.step().unwrap();
        }
        finish(&s)
    })
}

#[test]
fn time_temperature_and_velocity_dependent_laws_are_bitwise_identical_on_1_and_2_threads() {
    // 600 spheres poured into a heated box; each law in one of the two contact models, and
    // hertz/vel_dependent in both
    let models = [
        (
            "hertz/time_dependent",
            "history/tempdep",
            "hertz/time_dependent",
            "history/time_dependent",
        ),
        (
            "hertz",
            "history/time_dependent",
            "hertz time dependent",
            "history tempdep",
        ),
        (
            "hertz/vel_dependent",
            "history/time_dependent",
            "hertz vel dependent",
            "history tempdep",
        ),
    ];
    for (k, (pn, pt, wn, wt)) in models.into_iter().enumerate() {
        let lut = |t: &str| {
            if t.contains("tempdep") {
                "LUTfriction = [[290.0, 0.0], [330.0, 0.2]]\n"
            } else {
                ""
            }
        };
        let y = if pn.contains("time") || wn.contains("time") {
            "YModifier = [[0.0, 1.0], [0.02, 2.0]]\n"
        } else {
            ""
        };
        let cor = if pn.contains("vel") {
            "cor_lookup = [[0.1, 0.8], [0.5, 0.6], [1.5, 0.4]]\n"
        } else {
            ""
        };
        let text = format!(
            "version = 1\n[simulation]\nend_time = 0.03\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.2] }}\n\
             {mp}{mw}[[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n{cor}coefficientFrictionModifier = [[0.0, 1.0], [0.03, 1.5]]\n\
             [[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n{cor}coefficientFrictionModifier = 0.8\n\
             [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n\
             [particle_contact_model]\nnormal = \"{pn}\"\ntangential = \"{pt}\"\n{lp}settings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
             [wall_contact_model]\nnormal = \"{wn}\"\ntangential = \"{wt}\"\n{lw}settings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
             [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\ntemperature = 360.0\nheat_transfer = {{ thickness = 0.002 }}\n\
             [[insertion]]\nregion = {{ box = {{ min = [-0.03, -0.03, 0.005], max = [0.03, 0.03, 0.08] }} }}\ncount = 600\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 3\nvelocity = [0.3, -0.2, -0.5]\n",
            mp = mat("glass", 1e7, 1.0, 840.0, y),
            mw = mat("steel", 2e8, 45.0, 470.0, y),
            lp = lut(pt),
            lw = lut(wt),
        );
        let run = |threads: usize| {
            pour(&format!("laws-det-{k}-{threads}"), &text, threads, |s| {
                assert!(s.tally().generated() > 0.0);
                fingerprint(s)
            })
        };
        let (a, b) = (run(1), run(2));
        assert!(a == b, "models {k}: 1 and 2 threads differ");
    }
}

#[test]
fn hooke_and_unresolved_fragmentation_are_bitwise_identical_on_1_and_2_threads() {
    // the two laws the other 1-vs-2-threads tests leave out, heated: 600 spheres poured
    // into a heated box, breaking unresolved at their pair impacts
    // (hertz/fragmentation/bruchmueller between particles, E_0 ≈ 3 mJ/kg, P ≈ 0.35 for a
    // head-on impact at 1 m/s), the walls hooke
    let breakage = "breakageE0timesD = 1e-5\nbreakageProbabilityParam = 1000.0\nbreakageSizeParam = 20.0\nenergyDissipationCoeff = 0.1\n";
    let text = format!(
        "version = 1\n[simulation]\nend_time = 0.03\ngravity = [0.0, 0.0, -9.81]\ndomain = {{ min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.2] }}\n\
         {mp}{mw}[[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n\
         [[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = 0.6\ncoefficientFriction = 0.3\n\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n\
         [particle_contact_model]\nnormal = \"hertz fragmentation bruchmueller\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\", unresolved_fragmentation = \"on\" }}\n\
         [wall_contact_model]\nnormal = \"hooke\"\ntangential = \"history\"\nsettings = {{ heating_normal_hooke = \"on\", heating_tangential_history = \"on\" }}\n\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\ntemperature = 360.0\nheat_transfer = {{ thickness = 0.002 }}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.03, -0.03, 0.005], max = [0.03, 0.03, 0.08] }} }}\ncount = 600\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 3\nvelocity = [0.3, -0.2, -0.5]\n",
        mp = mat("glass", 1e7, 1.0, 840.0, breakage),
        mw = mat("steel", 2e8, 45.0, 470.0, ""),
    );
    let run = |threads: usize| {
        pour(
            &format!("laws-det-hooke-frag-{threads}"),
            &text,
            threads,
            |s| {
                let generated = s.tally().generated();
                let broken = s.breakage().broken;
                eprintln!(
                    "hooke walls, unresolved pairs: {broken} breakages, heat {generated:.4e} J"
                );
                assert!(generated > 0.0 && broken > 0, "heated and broken");
                format!("{}\n{:?}", fingerprint(s), s.breakage())
            },
        )
    };
    let (a, b) = (run(1), run(2));
    assert!(a == b, "1 and 2 threads differ");
}
