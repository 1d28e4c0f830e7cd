//! Rolling resistance (`rolling_friction = "cdt"` and `"epsd2"`) against the rigid-body
//! closed forms of a sphere rolling without slip on a plane:
//! - on a level plane under a constant resisting torque `μ_r R N`, the centre decelerates
//!   at `a = μ_r g R² m / (I + m R²) = 5/7 μ_r g` (solid sphere, I = 2/5 m R²), and the
//!   kinetic energy lost is the energy the resistance dissipated;
//! - on an incline of angle θ the resisting torque can hold the sphere while
//!   `m g sin θ R ≤ μ_r R m g cos θ`, i.e. below `tan θ = μ_r`; above, the sphere rolls
//!   down at `a = 5/7 g (sin θ − μ_r cos θ)`.
//!
//! The plane is a flat STL plate; the incline is the same plate with the gravity tilted.

use crate::common::*;
use thermogran::laws::V3;
use thermogran::sim::Simulation;

const R: f64 = 0.005;
const RHO: f64 = 2500.0;
const Y: f64 = 1e8;
const NU: f64 = 0.3;
const G: f64 = 9.81;

/// A sphere resting on a plate (at its static Hertz overlap, so that it does not bounce),
/// moving at `v0` along x and rolling without slip, under gravity `g`.
fn rolling_sphere(name: &str, model: &str, mu_r: f64, v0: f64, g: V3) -> Simulation {
    rolling_sphere_heated(name, model, mu_r, v0, g, false)
}

/// [`rolling_sphere`], with `heated` the rolling resistance alone heating (heat transfer,
/// tracked surface heating, `heating_rolling = "on"`, the other heating modes off).
fn rolling_sphere_heated(
    name: &str,
    model: &str,
    mu_r: f64,
    v0: f64,
    g: V3,
    heated: bool,
) -> Simulation {
    let dir = scratch(&format!("rolling-{name}"));
    let plate = thermogran::mesh::generate::flat_plate(0.4, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    // rigid plate: Y* = Y/(1 − ν²); static overlap m g_n = 4/3 Y* sqrt(R) δ^1.5
    let y_star = Y / (1.0 - NU * NU);
    let delta = (m * g.z.abs() / (4.0 / 3.0 * y_star * R.sqrt())).powf(2.0 / 3.0);
    let mu_r = if model == "off" {
        String::new()
    } else {
        format!("coefficientRollingFriction = {mu_r}\n")
    };
    let text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = \"auto\"\ngravity = [{gx:e}, 0.0, {gz:e}]\ndomain = {{ min = [-0.3, -0.3, -0.1], max = [0.3, 0.3, 0.1] }}\n{m1}{w}\
         [[interaction]]\nmaterials = [\"m\", \"rigid\"]\ncoefficientRestitution = 0.5\ncoefficientFriction = 0.8\n{mu_r}\
         [[interaction]]\nmaterials = [\"m\", \"m\"]\ncoefficientRestitution = 0.5\ncoefficientFriction = 0.8\n{mu_r}\
         [wall_contact_model]\nrolling_friction = \"{model}\"\n{heat}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"rigid\"\n\
         [[particle]]\nposition = [0.0, 0.0, {z:e}]\nvelocity = [{v0}, 0.0, 0.0]\nomega = [0.0, {w0}, 0.0]\nradius = {R}\nmaterial = \"m\"\n\
         [output]\nstatus = [\"time\", \"kinetic_energy\", \"rolling_dissipation\"{sh}]\n",
        heat = if heated {
            "settings = { heating_rolling = \"on\" }\n\
             [enable_heat_transfer]\ninitial_temperature = 293.15\n\
             [enable_surface_heating]\ntrack_heating = \"yes\"\n"
        } else {
            ""
        },
        sh = if heated { ", \"surfaceHeating_8\"" } else { "" },
        gx = g.x,
        gz = g.z,
        m1 = material("m", Y, NU, RHO),
        w = material("rigid", 1e30, 0.0, RHO),
        z = R - delta,
        w0 = v0 / (R - delta),
    );
    sim_in(&dir, &text)
}

fn run_until(sim: &mut Simulation, t: f64) {
    while sim.time() < t {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn cdt_decelerates_at_five_sevenths_mu_r_g_and_dissipates_the_energy_lost() {
    let (mu_r, v0) = (0.05, 0.2);
    let mut sim = rolling_sphere("cdt", "cdt", mu_r, v0, V3::new(0.0, 0.0, -G));
    let a = 5.0 / 7.0 * mu_r * G;
    // measure over the first half of the way to rest (the torque turns with ω; at rest
    // a constant torque has no direction)
    let (t0, t1) = (0.02, 0.5 * v0 / a);
    run_until(&mut sim, t0);
    let (v_a, e_a, d_a) = (
        sim.particles().v[0].x,
        sim.kinetic_energy(),
        sim.quantity("rolling_dissipation").unwrap(),
    );
    let ta = sim.time();
    run_until(&mut sim, t1);
    let (v_b, e_b, d_b) = (
        sim.particles().v[0].x,
        sim.kinetic_energy(),
        sim.quantity("rolling_dissipation").unwrap(),
    );
    let measured = (v_a - v_b) / (sim.time() - ta);
    assert!(
        (measured - a).abs() < 0.01 * a,
        "deceleration {measured} m/s², closed form 5/7 μ_r g = {a}"
    );
    // the spin follows the rolling: the contact point does not slip
    let slip = sim.particles().v[0].x - sim.particles().omega[0].y * R;
    assert!(slip.abs() < 1e-3 * v_b, "contact point slips at {slip} m/s");
    let lost = e_a - e_b;
    assert!(lost > 0.0);
    assert!(
        ((d_b - d_a) - lost).abs() < 0.01 * lost,
        "rolling dissipation {} J against kinetic energy lost {lost} J",
        d_b - d_a
    );
}

/// `heating_rolling`: a sphere rolling on a flat mesh with `cdt` until nearly at rest
/// (5/7 μ_r g deceleration); the rolling heat, the particle's share (`surfaceHeating_8`)
/// plus the wall's, equals the kinetic energy lost within 0.5 %, and the particle's share
/// is its partition β = ½ (both materials have the same conductivity and resistivity).
#[test]
fn cdt_rolling_heat_is_the_kinetic_energy_lost() {
    let (mu_r, v0) = (0.05, 0.2);
    let mut sim = rolling_sphere_heated("cdt-heat", "cdt", mu_r, v0, V3::new(0.0, 0.0, -G), true);
    let a = 5.0 / 7.0 * mu_r * G;
    let heat = |s: &Simulation| s.quantity("heat_generated").unwrap();
    run_until(&mut sim, 0.02);
    let (e_a, q_a) = (sim.kinetic_energy(), heat(&sim));
    // to 3 % of the initial speed
    run_until(&mut sim, 0.97 * v0 / a);
    let (e_b, q_b) = (sim.kinetic_energy(), heat(&sim));
    assert!(
        sim.particles().v[0].x < 0.05 * v0,
        "not near rest: {}",
        sim.particles().v[0].x
    );
    let lost = e_a - e_b;
    let particle = sim.quantity("surfaceHeating_8").unwrap();
    let walls = sim.quantity("heat_to_walls").unwrap();
    eprintln!(
        "cdt rolling heat: KE lost {lost:.6e} J, heat {:.6e} J (particle {particle:.6e}, wall {walls:.6e}), relative {:.2e}",
        q_b - q_a,
        (q_b - q_a - lost) / lost
    );
    assert!(
        ((q_b - q_a) - lost).abs() < 0.005 * lost,
        "rolling heat {} J against kinetic energy lost {lost} J",
        q_b - q_a
    );
    assert!((particle + walls - heat(&sim)).abs() <= 1e-12 * heat(&sim));
    assert!((particle - 0.5 * heat(&sim)).abs() <= 1e-12 * heat(&sim));
}

#[test]
fn without_rolling_friction_the_sphere_rolls_on() {
    let v0 = 0.2;
    let mut sim = rolling_sphere("none", "off", 0.0, v0, V3::new(0.0, 0.0, -G));
    run_until(&mut sim, 0.1);
    let v = sim.particles().v[0].x;
    assert!((v - v0).abs() < 1e-3 * v0, "speed {v} m/s, started at {v0}");
    assert_eq!(sim.quantity("rolling_dissipation"), Some(0.0));
}

/// Displacement along x after `t` seconds of a sphere at rest on an incline of angle θ.
fn incline(name: &str, mu_r: f64, theta: f64, t: f64) -> f64 {
    let g = V3::new(G * theta.sin(), 0.0, -G * theta.cos());
    let mut sim = rolling_sphere(name, "epsd2", mu_r, 0.0, g);
    run_until(&mut sim, t);
    sim.particles().x[0].x
}

#[test]
fn epsd2_holds_a_sphere_below_the_critical_angle_and_lets_it_roll_above() {
    let mu_r: f64 = 0.1;
    let critical = mu_r.atan();
    let t = 0.2;
    // below: the rolling spring takes the gravity torque; the centre creeps only by the
    // spring's deflection (far below a millimetre)
    let held = incline("below", mu_r, 0.5 * critical, t);
    assert!(held.abs() < 1e-5, "moved {held} m below the critical angle");
    // above: the torque sits at its bound and the sphere rolls down at
    // 5/7 g (sin θ − μ_r cos θ)
    let theta = 2.0 * critical;
    let rolled = incline("above", mu_r, theta, t);
    let a = 5.0 / 7.0 * G * (theta.sin() - mu_r * theta.cos());
    let want = 0.5 * a * t * t;
    assert!(
        (rolled - want).abs() < 0.03 * want,
        "rolled {rolled} m in {t} s, closed form {want} m"
    );
}

/// `heating_rolling` between two particles: two equal spheres meet head on (no gravity,
/// e = 1, μ = 0) spinning in opposite senses about an axis across the line of centres, so
/// that only the rolling resistance (`cdt`) dissipates. Energy conservation: the kinetic
/// energy (translation + rotation) lost equals `surfaceHeating_7` and the rolling
/// dissipation within 0.5 %; the two spheres' temperatures rise by the same amount
/// (partition β = ½ for equal materials), together `surfaceHeating_7 / (m c)`; the total
/// angular momentum is conserved (the rolling torques are equal and opposite). The rolling
/// dissipation is first order in dt against the energy lost (excess 3.9 % at the automatic
/// step of this short impact, 0.37 % at 2 µs, 0.19 % at 1 µs, 0.09 % at 0.5 µs): the test
/// runs at 1 µs, and checks the heat against the dissipation to rounding.
#[test]
fn cdt_rolling_heat_between_two_particles_is_the_kinetic_energy_lost() {
    let dir = scratch("rolling-pair-heat");
    let (v0, w0, mu_r) = (0.3, 40.0, 0.2);
    let text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 1e-6\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [-0.1, -0.1, -0.1], max = [0.1, 0.1, 0.1] }}\n{m}\
         [[interaction]]\nmaterials = [\"m\", \"m\"]\ncoefficientRestitution = 1.0\ncoefficientFriction = 0.0\ncoefficientRollingFriction = {mu_r}\n\
         [particle_contact_model]\nrolling_friction = \"cdt\"\nsettings = {{ heating_rolling = \"on\" }}\n\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n\
         [enable_surface_heating]\ntrack_heating = \"yes\"\n\
         [[particle]]\nposition = [{xa:e}, 0.0, 0.0]\nvelocity = [{v0}, 0.0, 0.0]\nomega = [0.0, 0.0, {w0}]\nradius = {R}\nmaterial = \"m\"\n\
         [[particle]]\nposition = [{xb:e}, 0.0, 0.0]\nvelocity = [-{v0}, 0.0, 0.0]\nomega = [0.0, 0.0, -{w0}]\nradius = {R}\nmaterial = \"m\"\n\
         [output]\nstatus = [\"time\", \"kinetic_energy\", \"rolling_dissipation\", \"surfaceHeating_7\"]\n",
        m = material("m", Y, NU, RHO),
        xa = -1.05 * R,
        xb = 1.05 * R,
    );
    let mut sim = sim_in(&dir, &text);
    let temps = |s: &Simulation| s.particles().thermal.as_ref().unwrap().temperature.clone();
    let (e0, t0) = (sim.kinetic_energy(), temps(&sim)[0]);
    let spin = |s: &Simulation| s.particles().omega[0] + s.particles().omega[1];
    let l0 = spin(&sim);
    // meet after 0.05 R / v0 each way, part again after the contact (well under 1 ms here)
    run_until(&mut sim, 0.02);
    let gap = sim.particles().x[1].x - sim.particles().x[0].x - 2.0 * R;
    assert!(gap > 0.0, "the spheres are still in contact (gap {gap} m)");
    let lost = e0 - sim.kinetic_energy();
    let heat = sim.quantity("surfaceHeating_7").unwrap();
    let rolled = sim.quantity("rolling_dissipation").unwrap();
    eprintln!(
        "pair rolling heat: KE lost {lost:.6e} J, surfaceHeating_7 {heat:.6e} J, rolling dissipation {rolled:.6e} J"
    );
    assert!(
        lost > 1e-3 * e0,
        "the rolling resistance did next to nothing: {lost} J of {e0} J"
    );
    assert!(
        (heat - lost).abs() <= 5e-3 * lost,
        "heat {heat} J, kinetic energy lost {lost} J"
    );
    assert!(
        (rolled - lost).abs() <= 5e-3 * lost,
        "rolling dissipation {rolled} J, lost {lost} J"
    );
    assert!(
        (heat - rolled).abs() <= 1e-12 * rolled,
        "heat {heat} J, dissipated {rolled} J"
    );
    let m = RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let dt: Vec<f64> = temps(&sim).iter().map(|t| t - t0).collect();
    let rise = heat / (2.0 * m * 840.0);
    for (k, d) in dt.iter().enumerate() {
        assert!(
            (d - rise).abs() <= 1e-6 * rise,
            "sphere {k}: ΔT {d} K, expected {rise} K"
        );
    }
    assert!(
        (spin(&sim) - l0).norm() <= 1e-9 * w0,
        "angular momentum changed"
    );
}
