//! The two tangential springs of the history law (`tangential_spring = "mindlin"` and
//! `"mindlin_rescale"`) against the energy balance: the heat generated equals the
//! mechanical energy lost plus the stiffness work (the energy the spring `F = −k_t(δ) s`
//! puts in as its stiffness changes), with the rescale's removed spring energy counted as
//! slip heat. Measured on a 30° oblique impact of two spheres and of a sphere on a mesh
//! plate, and on a settling bed; the heat in excess of the mechanical energy lost is
//! printed for both springs (run with `--nocapture`). The rescaled run is bitwise the same
//! on 1 and 2 threads.

use crate::common::*;
use thermogran::setup::Scene;
use thermogran::sim::Simulation;

/// E, ν, ρ of the spheres (glass) and the wall (steel).
const GLASS: (f64, f64, f64) = (48e9, 0.2, 2800.0);
const STEEL: (f64, f64, f64) = (2e11, 0.29, 7800.0);
const R: f64 = 0.005;
const V: f64 = 1.0;
const ANGLE: f64 = 30.0;

fn materials() -> String {
    material("glass", GLASS.0, GLASS.1, GLASS.2) + &material("steel", STEEL.0, STEEL.1, STEEL.2)
}

/// Heat transfer, tracked surface heating, both contact models hertz + history with the
/// spring `spring` and every heating mode on.
fn models(spring: &str) -> String {
    let m = format!(
        "normal = \"hertz\"\ntangential = \"history\"\ntangential_spring = \"{spring}\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n"
    );
    format!(
        "[enable_heat_transfer]\ninitial_temperature = 293.15\n\
         [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n\
         [particle_contact_model]\n{m}[wall_contact_model]\n{m}"
    )
}

fn header(end: f64, dt: f64, g: f64, half: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = {end:e}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [{lo}, {lo}, {lo}], max = [{half}, {half}, {half}] }}\n",
        lo = -half
    )
}

/// Hertz contact time `2.868 (m*² / (R* Y*² v))^(1/5)`.
fn hertz_time(y_star: f64, r_star: f64, m_star: f64, v: f64) -> f64 {
    2.868 * (m_star * m_star / (r_star * y_star * y_star * v)).powf(0.2)
}

/// The energies of one run, J.
#[derive(Debug, Clone, Copy)]
struct Energies {
    /// Initial kinetic energy plus the potential energy released.
    supplied: f64,
    /// Mechanical energy lost: supplied less the kinetic and elastic energy at the end.
    lost: f64,
    heat: f64,
    /// Tangential damping + slip heat (particles' and walls' shares).
    tangential: f64,
    stiffness_work: f64,
}

impl Energies {
    fn excess(&self) -> f64 {
        self.heat - self.lost
    }
    fn report(&self, what: &str) {
        eprintln!(
            "{what}: supplied {:.5e} J, lost {:.5e}, heat {:.5e} (tangential {:.4e}), stiffness work {:.4e}; heat − lost = {:+.3e} J = {:+.2} % of the heat, {:+.2} % of the tangential heat; budget residual {:.2e} of the loss",
            self.supplied,
            self.lost,
            self.heat,
            self.tangential,
            self.stiffness_work,
            self.excess(),
            100.0 * self.excess() / self.heat,
            100.0 * self.excess() / self.tangential,
            (self.heat - self.lost - self.stiffness_work) / self.lost
        );
    }
}

/// Runs `scene` to its end time with the stiffness work summed.
fn energies(scene: Scene) -> (Energies, Simulation) {
    let mut sim = Simulation::with_options(&scene, STIFFNESS_WORK);
    let e0 = sim.kinetic_energy() + sim.potential_energy();
    while sim.time() < sim.end_time() {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
    }
    let t = sim.tally();
    let e = Energies {
        supplied: e0 - sim.potential_energy(),
        lost: e0 - sim.kinetic_energy() - sim.potential_energy() - sim.elastic_energy(),
        heat: t.generated(),
        tangential: t.particle_columns[1]
            + t.particle_columns[2]
            + t.particle_columns[4]
            + t.particle_columns[5]
            + t.wall_modes[1]
            + t.wall_modes[2],
        stiffness_work: sim.stiffness_work(),
    };
    (e, sim)
}

/// Two glass spheres meeting at relative speed V, 30° from their line of centres;
/// μ = 0.5, e = 0.6 (the contact sticks and slips), 200 steps per contact.
fn pair_impact(spring: &str) -> Energies {
    let m = GLASS.2 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let y_star = GLASS.0 / (2.0 * (1.0 - GLASS.1 * GLASS.1));
    let t_c = hertz_time(y_star, R / 2.0, m / 2.0, V * ANGLE.to_radians().cos());
    let dt = t_c / 200.0;
    let (vx, vy) = (
        0.5 * V * ANGLE.to_radians().cos(),
        0.5 * V * ANGLE.to_radians().sin(),
    );
    let dir = scratch(&format!("rescale-pair-{spring}"));
    let text = format!(
        "{h}{m}{i}{models}\
         [[particle]]\nid = 1\nposition = [{x1:e}, 0.0, 0.0]\nvelocity = [{vx:e}, {vy:e}, 0.0]\nradius = {R}\nmaterial = \"glass\"\n\
         [[particle]]\nid = 2\nposition = [{x2:e}, 0.0, 0.0]\nvelocity = [{mvx:e}, {mvy:e}, 0.0]\nradius = {R}\nmaterial = \"glass\"\n",
        h = header(4.0 * t_c, dt, 0.0, 1.0),
        m = materials(),
        i = interaction("glass", "glass", 0.6, 0.5) + &interaction("glass", "steel", 0.6, 0.5),
        models = models(spring),
        x1 = -R - 2.0 * vx * dt,
        x2 = R + 2.0 * vx * dt,
        mvx = -vx,
        mvy = -vy,
    );
    energies(scene_in(&dir, &text)).0
}

/// A glass sphere onto a steel plate at V, 30° from the normal; μ = 0.5, e = 0.6.
fn wall_impact(spring: &str) -> Energies {
    let m = GLASS.2 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let y_star = 1.0 / ((1.0 - GLASS.1 * GLASS.1) / GLASS.0 + (1.0 - STEEL.1 * STEEL.1) / STEEL.0);
    let v_n = V * ANGLE.to_radians().cos();
    let dt = hertz_time(y_star, R, m, v_n) / 200.0;
    let dir = scratch(&format!("rescale-wall-{spring}"));
    let plate = thermogran::mesh::generate::flat_plate(8.0 * R, 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let text = format!(
        "{h}{m}{i}{models}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"steel\"\n\
         [[particle]]\nid = 1\nposition = [0.0, 0.0, {z:e}]\nvelocity = [{vx:e}, 0.0, {vz:e}]\nradius = {R}\nmaterial = \"glass\"\n",
        h = header(4.0 * hertz_time(y_star, R, m, v_n), dt, 0.0, 1.0),
        m = materials(),
        i = interaction("glass", "glass", 0.6, 0.5) + &interaction("glass", "steel", 0.6, 0.5),
        models = models(spring),
        z = R + 2.0 * v_n * dt,
        vx = V * ANGLE.to_radians().sin(),
        vz = -v_n,
    );
    energies(scene_in(&dir, &text)).0
}

/// `count` glass spheres thrown into an open steel box under gravity (μ = 0.5, e = 0.6),
/// for `end` seconds.
fn bed(spring: &str, tag: &str, count: usize, end: f64) -> Scene {
    let dir = scratch(&format!("rescale-bed-{tag}-{spring}"));
    let bx = thermogran::mesh::generate::box_open_top([-0.03, -0.03, 0.0], [0.03, 0.03, 0.04], 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("box.stl"), &bx, "box").unwrap();
    let soft = material("glass", 1e7, 0.3, 2500.0) + &material("steel", 2e8, 0.29, 7800.0);
    let text = format!(
        "{h}{soft}{i}{models}\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\nheat_transfer = {{ thickness = 0.002 }}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.025, -0.025, 0.005], max = [0.025, 0.025, 0.035] }} }}\ncount = {count}\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 7\nvelocity = [0.3, -0.2, -0.5]\n",
        h = header(end, 5e-6, -9.81, 0.2),
        i = interaction("glass", "glass", 0.6, 0.5) + &interaction("glass", "steel", 0.6, 0.5),
        models = models(spring),
    );
    scene_in(&dir, &text)
}

/// The balance `heat = lost + stiffness work` within 0.5 % of the mechanical energy lost,
/// for both springs, with the tangential heat a real part of the whole.
fn balanced(what: &str, mindlin: Energies, rescale: Energies) {
    for (spring, e) in [("mindlin", mindlin), ("mindlin_rescale", rescale)] {
        e.report(&format!("{what}, {spring}"));
        let residual = e.heat - e.lost - e.stiffness_work;
        assert!(
            residual.abs() <= 5e-3 * e.lost,
            "{what}, {spring}: heat {:e} J against lost {:e} + stiffness work {:e}",
            e.heat,
            e.lost,
            e.stiffness_work
        );
        assert!(e.tangential > 0.1 * e.heat, "{what}, {spring}: {e:?}");
    }
}

#[test]
fn oblique_impacts_heat_is_the_loss_plus_the_stiffness_work_for_both_springs() {
    balanced(
        "30° pair",
        pair_impact("mindlin"),
        pair_impact("mindlin_rescale"),
    );
    balanced(
        "30° wall",
        wall_impact("mindlin"),
        wall_impact("mindlin_rescale"),
    );
}

#[test]
fn settling_bed_heat_is_the_loss_plus_the_stiffness_work_for_both_springs() {
    let run = |spring: &str| {
        let (e, sim) = energies(bed(spring, "balance", 300, 0.08));
        assert!(sim.removed().is_empty(), "{spring}: spheres left the box");
        e
    };
    balanced(
        "settling bed of 300",
        run("mindlin"),
        run("mindlin_rescale"),
    );
}

#[test]
fn rescaled_run_is_bitwise_identical_on_1_and_2_threads() {
    // 600 spheres so that the parallel loops split
    let run = |threads: usize| {
        on_threads(threads, || {
            let mut s =
                Simulation::new(&bed("mindlin_rescale", &format!("det{threads}"), 600, 0.03));
            while s.time() < s.end_time() {
                s.step().unwrap();
            }
            assert!(s.tally().particle_columns[2] > 0.0);
            crate::heating::fingerprint(&s)
        })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.len(), b.len());
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "1 and 2 threads differ first at word {first:?}"
    );
}
