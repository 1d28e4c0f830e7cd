//! Chung & Ooi (2011) tests 1–3 against the Hertz closed forms
//! (docs/verification.md#chung-and-ooi-tests-1-to-3), for particle–particle contacts and for
//! a sphere on a mesh wall.

use crate::common::*;
use thermogran::laws::V3;

struct Impact {
    delta_max: f64,
    f_max: f64,
    t_c: f64,
    restitution: f64,
}

fn hertz_closed_form(e_star: f64, r_star: f64, m_star: f64, v: f64) -> (f64, f64, f64) {
    let d = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let f = 4.0 / 3.0 * e_star * r_star.sqrt() * d.powf(1.5);
    let t = 2.868 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2);
    (d, f, t)
}

/// The spheres of a test: Young's modulus (Pa), Poisson's ratio, density (kg/m³) and
/// radius (m).
struct Sphere {
    e: f64,
    nu: f64,
    rho: f64,
    r: f64,
}

/// Two spheres of radius r at ±v along x (restitution `rest`, `steps_per_contact` steps of
/// the contact time `t_c`). Returns the measured impact.
fn pp_impact(sphere: &Sphere, v: f64, rest: f64, steps_per_contact: f64, t_c: f64) -> Impact {
    let Sphere { e, nu, rho, r } = *sphere;
    let dir = scratch(&format!("pp-{e}-{rest}"));
    let dt = t_c / steps_per_contact;
    let text = format!(
        "version = 1\n[simulation]\nend_time = {end}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n{m}{i}\
         [[particle]]\nposition = [{x1}, 0.0, 0.0]\nvelocity = [{v}, 0.0, 0.0]\nradius = {r}\nmaterial = \"m\"\n\
         [[particle]]\nposition = [{x2}, 0.0, 0.0]\nvelocity = [{mv}, 0.0, 0.0]\nradius = {r}\nmaterial = \"m\"\n",
        end = 3.0 * t_c,
        m = material("m", e, nu, rho),
        i = interaction("m", "m", rest, 0.0),
        x1 = -r - 2.0 * v * dt,
        x2 = r + 2.0 * v * dt,
        mv = -v,
    );
    let mut sim = sim_in(&dir, &text);
    measure(&mut sim, |s| {
        let (a, b) = (s.index_of(1).unwrap(), s.index_of(2).unwrap());
        let p = s.particles();
        let delta = 2.0 * r - (p.x[a] - p.x[b]).norm();
        (delta, p.force[a].norm(), (p.v[b].x - p.v[a].x) / (2.0 * v))
    })
}

/// A sphere falling at v onto a mesh wall (plane z = 0 of many triangles), rigid wall.
/// Restitution `rest`, `steps_per_contact` steps of the contact time `t_c`.
fn wall_impact(sphere: &Sphere, v: f64, rest: f64, steps_per_contact: f64, t_c: f64) -> Impact {
    let Sphere { e, nu, rho, r } = *sphere;
    let dir = scratch(&format!("wall-{e}-{rest}"));
    let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let dt = t_c / steps_per_contact;
    let text = format!(
        "version = 1\n[simulation]\nend_time = {end}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n{m}{w}{i}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"rigid\"\n\
         [[particle]]\nposition = [0.0003, -0.0002, {z}]\nvelocity = [0.0, 0.0, {mv}]\nradius = {r}\nmaterial = \"m\"\n",
        end = 3.0 * t_c,
        m = material("m", e, nu, rho),
        w = material("rigid", 1e30, 0.0, rho),
        i = interaction("m", "rigid", rest, 0.0) + &interaction("m", "m", rest, 0.0),
        z = r + 2.0 * v * dt,
        mv = -v,
    );
    let mut sim = sim_in(&dir, &text);
    measure(&mut sim, |s| {
        let p = s.particles();
        (r - p.x[0].z, p.force[0].norm(), p.v[0].z / v)
    })
}

fn measure(
    sim: &mut thermogran::sim::Simulation,
    probe: impl Fn(&thermogran::sim::Simulation) -> (f64, f64, f64),
) -> Impact {
    let (mut dmax, mut fmax) = (0.0f64, 0.0f64);
    let (mut t_start, mut t_end) = (None, None);
    let mut rest = 0.0;
    let dt = sim.dt();
    let mut prev_delta = -1.0;
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
        let (delta, f, e) = probe(sim);
        if delta > 0.0 {
            // linear interpolation of the crossing of δ = 0 for the contact start and end
            if t_start.is_none() {
                t_start = Some(sim.time() - dt * delta / (delta - prev_delta));
            }
            dmax = dmax.max(delta);
            fmax = fmax.max(f);
        } else if t_start.is_some() && t_end.is_none() {
            t_end = Some(sim.time() - dt * delta / (delta - prev_delta));
            rest = e;
        }
        prev_delta = delta;
    }
    let _ = V3::zeros();
    Impact {
        delta_max: dmax,
        f_max: fmax,
        t_c: t_end.unwrap() - t_start.unwrap(),
        restitution: rest,
    }
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * want.abs(),
        "{what}: got {got:.6e}, want {want:.6e} (tolerance {tol})"
    );
}

#[test]
fn test1_two_spheres_glass_and_limestone() {
    // docs/verification.md#chung-and-ooi-tests-1-to-3: glass 274.11 µm, 10.697 kN, 40.34 µs;
    // limestone 368.30 µm, 7.108 kN, 54.20 µs
    for (e, nu, rho, dm, fm, tc) in [
        (48e9, 0.20, 2800.0, 274.11e-6, 10.697e3, 40.34e-6),
        (20e9, 0.25, 2500.0, 368.30e-6, 7.108e3, 54.20e-6),
    ] {
        let r = 0.01;
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let (d, f, t) = hertz_closed_form(e / (2.0 * (1.0 - nu * nu)), r / 2.0, m / 2.0, 20.0);
        close("closed-form δmax vs published", d, dm, 2e-3);
        close("closed-form Fmax vs published", f, fm, 2e-3);
        close("closed-form t_c vs published", t, tc, 2e-3);
        let got = pp_impact(&Sphere { e, nu, rho, r }, 10.0, 1.0, 200.0, t);
        close("δmax", got.delta_max, d, 0.01);
        close("Fmax", got.f_max, f, 0.01);
        close("t_c", got.t_c, t, 0.01);
        close("elastic restitution", got.restitution, 1.0, 0.005);
    }
}

#[test]
fn test2_sphere_on_rigid_mesh_wall() {
    // docs/verification.md#chung-and-ooi-tests-1-to-3: Al 49.31 µm, 11.468 kN, 725.6 µs;
    // Mg 52.12 µm, 7.233 kN, 767.0 µs
    for (e, nu, rho, dm, fm, tc) in [
        (70e9, 0.33, 2700.0, 49.31e-6, 11.468e3, 725.6e-6),
        (40e9, 0.35, 1800.0, 52.12e-6, 7.233e3, 767.0e-6),
    ] {
        let r = 0.1;
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let (d, f, t) = hertz_closed_form(e / (1.0 - nu * nu), r, m, 0.2);
        close("closed-form δmax vs published", d, dm, 2e-3);
        close("closed-form Fmax vs published", f, fm, 2e-3);
        close("closed-form t_c vs published", t, tc, 2e-3);
        let got = wall_impact(&Sphere { e, nu, rho, r }, 0.2, 1.0, 200.0, t);
        close("δmax", got.delta_max, d, 0.01);
        close("Fmax", got.f_max, f, 0.01);
        close("t_c", got.t_c, t, 0.01);
    }
}

#[test]
fn test3_restitution_pp_and_wall() {
    // docs/verification.md#chung-and-ooi-tests-1-to-3, test 3: Al oxide and cast iron at
    // 3.9 m/s, μ = 0: rebound e = input e
    for (e, nu, rho) in [(380e9, 0.23, 4000.0), (100e9, 0.25, 7000.0)] {
        let r = 0.0025;
        let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let (_, _, t_wall) = hertz_closed_form(e / (1.0 - nu * nu), r, m, 3.9);
        let (_, _, t_pp) = hertz_closed_form(e / (2.0 * (1.0 - nu * nu)), r / 2.0, m / 2.0, 7.8);
        // At e = 0.1 the damping force is still large when δ returns to 0, and the first-order
        // error of the contact's end is 0.9 % at 200 steps per contact (the same in an
        // independent velocity-Verlet script); 1000 steps bring it to 0.2 %.
        for (rest, spc) in [(0.1, 1000.0), (0.5, 200.0), (0.9, 200.0)] {
            let w = wall_impact(&Sphere { e, nu, rho, r }, 3.9, rest, spc, t_wall);
            close(
                &format!("wall restitution e = {rest}"),
                w.restitution,
                rest,
                0.005,
            );
            let p = pp_impact(&Sphere { e, nu, rho, r }, 3.9, rest, spc, t_pp);
            close(
                &format!("pp restitution e = {rest}"),
                p.restitution,
                rest,
                0.005,
            );
        }
    }
}
