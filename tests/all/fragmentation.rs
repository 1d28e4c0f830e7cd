//! `hertz/fragmentation/bruchmueller` against independent expectations: the fraction of
//! many independent spheres broken by one impact each on a plate is the breakage
//! probability `P = 1 − exp(−f_Mat d (E − E_0))` of Vogel & Peukert within its binomial
//! 3σ (unresolved mode), and the unbroken ones carry that P; a resolved breakage keeps the
//! mass, momentum, angular momentum and heat of the parent to rounding and its fragments
//! start without contact; the energy budget closes with the breakage energy; the results
//! are the same on 1 and 2 threads and across a restart.

use crate::common::*;
use thermogran::sim::Simulation;

const R: f64 = 0.005;
const RHO: f64 = 2500.0;
/// Breakage parameters: `E_0 = E0D / d = 0.5 J/kg` at d = 1 cm.
const E0D: f64 = 0.005;
const FMAT: f64 = 34.0;

fn mat(name: &str, extra: &str) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = 1e7\npoissonsRatio = 0.3\ndensity = {RHO}\nthermalConductivity = 1.0\nthermalCapacity = 840.0\nelectricalResistivity = 1.0\n{extra}"
    )
}

/// What the cases of these tests vary: the spheres `particles` (their `[[particle]]`
/// tables), the contact models' extra `settings`, the restitution `e`, the glass's
/// breakage keys `breakage`, and heat transfer with surface heating when `heat`.
struct Scene<'a> {
    particles: &'a str,
    settings: &'a str,
    e: f64,
    breakage: String,
    heat: bool,
}

impl<'a> Scene<'a> {
    /// Unresolved breakage (the broken particles stay) with restitution `e`.
    fn unresolved(particles: &'a str, e: f64, breakage: String, heat: bool) -> Self {
        Scene {
            particles,
            settings: "unresolved_fragmentation = \"on\"",
            e,
            breakage,
            heat,
        }
    }
}

/// A case of `scene`: a steel plate at z = 0, both contact models
/// `hertz/fragmentation/bruchmueller` + history, no gravity, 1 s.
fn case(dir: &std::path::Path, scene: &Scene) -> String {
    let Scene {
        particles,
        settings,
        e,
        ref breakage,
        heat,
    } = *scene;
    let plate = thermogran::mesh::generate::flat_plate(1.0, 8);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let (heat_keys, heat_settings) = if heat {
        (
            "[enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n",
            "heating_normal_hertz = \"on\", heating_tangential_history = \"on\"",
        )
    } else {
        ("", "")
    };
    let all: Vec<&str> = [heat_settings, settings]
        .into_iter()
        .filter(|s| !s.is_empty())
        .collect();
    let model = format!(
        "normal = \"hertz/fragmentation/bruchmueller\"\ntangential = \"history\"\nsettings = {{ {} }}\n",
        all.join(", ")
    );
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 1e-5\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [-1.0, -1.0, -1.0], max = [1.0, 1.0, 1.0] }}\n\
         {mg}{ms}[[interaction]]\nmaterials = [\"glass\", \"steel\"]\ncoefficientRestitution = {e}\ncoefficientFriction = 0.3\n\
         [[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = {e}\ncoefficientFriction = 0.3\n\
         {heat_keys}[particle_contact_model]\n{model}[wall_contact_model]\n{model}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"steel\"\n{particles}",
        mg = mat("glass", breakage),
        ms = mat("steel", ""),
    )
}

fn particle(id: usize, x: [f64; 3], v: [f64; 3], r: f64) -> String {
    format!(
        "[[particle]]\nid = {id}\nposition = [{:e}, {:e}, {:e}]\nvelocity = [{:e}, {:e}, {:e}]\nradius = {r:e}\nmaterial = \"glass\"\n",
        x[0], x[1], x[2], v[0], v[1], v[2]
    )
}

fn breakage_keys(a: f64, eta: f64) -> String {
    format!(
        "breakageE0timesD = {E0D}\nbreakageProbabilityParam = {FMAT}\nbreakageSizeParam = {a}\nenergyDissipationCoeff = {eta}\n"
    )
}

/// P of one wall impact at speed v: `E = ½ v²`.
fn p_of(v: f64) -> f64 {
    let d = 2.0 * R;
    1.0 - (-FMAT * d * (0.5 * v * v - E0D / d)).exp()
}

#[test]
fn the_fraction_broken_by_one_impact_is_the_breakage_probability() {
    // 30 × 30 spheres 2.5 cm apart, each hitting the plate once (no gravity; the rebound
    // at e = 0.4 goes away, and its energy would be below E_0 anyway at the slower speed);
    // the even rows at 2 m/s, the odd rows at 3 m/s; the gaps differ so that the impacts
    // fall on different steps
    let dir = scratch("frag-binomial");
    let speeds = [2.0, 3.0];
    let mut ps = String::new();
    let side = 30;
    for a in 0..side {
        for b in 0..side {
            let id = a * side + b + 1;
            let x = -0.3625 + 0.025 * a as f64;
            let y = -0.3625 + 0.025 * b as f64;
            let gap = 1e-4 * (1 + (id * 7) % 13) as f64;
            ps += &particle(id, [x, y, R + gap], [0.0, 0.0, -speeds[a % 2]], R);
        }
    }
    let text = case(
        &dir,
        &Scene::unresolved(&ps, 0.4, breakage_keys(40.0, 0.0), false),
    );
    let mut sim = sim_in(&dir, &text);
    sim.run_steps(200).unwrap();
    let p = sim.particles();
    assert_eq!(p.len(), side * side, "unresolved: the particles stay");
    let states = p.breakage.as_ref().expect("breakage state");
    for (g, &v) in speeds.iter().enumerate() {
        let want = p_of(v);
        let group: Vec<usize> = (0..p.len())
            .filter(|&k| ((p.id[k] as usize - 1) / side) % 2 == g)
            .collect();
        // every sphere hit once and left the plate
        assert!(
            group.iter().all(|&k| p.v[k].z > 0.0),
            "{v} m/s: all rebounded"
        );
        let broken = group.iter().filter(|&&k| states[k].count > 0).count();
        let n = group.len() as f64;
        let frac = broken as f64 / n;
        let sigma = (want * (1.0 - want) / n).sqrt();
        eprintln!(
            "{v} m/s: broken {broken}/{n} = {frac:.4}, P = {want:.4}, ({:.2} σ)",
            (frac - want) / sigma
        );
        assert!(
            (frac - want).abs() < 3.0 * sigma,
            "{v} m/s: {frac} vs {want}"
        );
        for &k in &group {
            let s = states[k];
            if s.count == 0 {
                // the unbroken ones carry P of their one impact
                assert!(
                    (s.probability - want).abs() < 1e-9,
                    "{} vs {want}",
                    s.probability
                );
                assert!((s.energy - (0.5 * v * v - E0D / (2.0 * R))).abs() < 1e-9);
            } else {
                // broken: t10 = A P, the energy counted again from zero
                assert!((s.t10 - 40.0 * want).abs() < 1e-7, "{}", s.t10);
                assert_eq!(s.energy, 0.0);
                assert_eq!(s.count, 1);
            }
        }
    }
    assert_eq!(
        sim.quantity("broken").unwrap() as usize,
        states.iter().filter(|s| s.count > 0).count()
    );
}

/// The totals a resolved breakage must keep: mass, momentum, angular momentum about the
/// origin, heat `Σ m c T`.
fn totals(sim: &Simulation) -> (f64, [f64; 3], [f64; 3], f64) {
    let p = sim.particles();
    let (mut m, mut mom, mut l, mut q) = (0.0, [0.0; 3], [0.0; 3], 0.0);
    let th = p.thermal.as_ref().unwrap();
    for k in 0..p.len() {
        m += p.mass[k];
        let pk = p.v[k] * p.mass[k];
        let lk = p.x[k].cross(&pk) + p.omega[k] * p.inertia[k];
        for a in 0..3 {
            mom[a] += pk[a];
            l[a] += lk[a];
        }
        q += th.capacity[k] * th.temperature[k];
    }
    (m, mom, l, q)
}

/// The fragments of `sim` (after the build that replaced their parent): new ids, the
/// parent's temperature `t_parent`, overlapping neither the plate at z = 0 nor each other.
fn assert_fragments_placed(sim: &Simulation, tag: &str, t_parent: f64) {
    let p = sim.particles();
    let n = p.len();
    let th = p.thermal.as_ref().unwrap();
    for k in 0..n {
        assert!(p.id[k] > 1, "{tag}: new ids");
        assert_eq!(
            th.temperature[k], t_parent,
            "{tag}: the parent's temperature"
        );
        assert!(
            p.x[k].z - p.radius[k] > 0.0,
            "{tag}: fragment {k} overlaps the plate"
        );
        for j in k + 1..n {
            let gap = (p.x[k] - p.x[j]).norm() - p.radius[k] - p.radius[j];
            assert!(gap > 0.0, "{tag}: fragments {k} and {j} overlap");
        }
    }
}

#[test]
fn a_resolved_breakage_keeps_mass_momentum_angular_momentum_and_heat() {
    // a spinning sphere hits the plate obliquely with a breakage all but certain (P ≈ 1);
    // the build that replaces it (called at once, while it still presses on the plate)
    // keeps the totals to rounding, and its fragments overlap neither the plate nor each
    // other
    for (t10_max, tag) in [(30.0, "eight"), (2.5, "three")] {
        let dir = scratch(&format!("frag-resolved-{tag}"));
        let ps = particle(1, [0.0, 0.0, R + 1e-4], [0.7, -0.3, -6.0], R)
            + "omega = [40.0, -25.0, 60.0]\n";
        let text = case(
&dir,
&Scene { particles: &ps, settings: "", e: 0.5, breakage: format!(
                "breakageE0timesD = {E0D}\nbreakageProbabilityParam = 1000.0\nbreakageSizeParam = {t10_max}\n"
            ), heat: true },
);
        let mut sim = sim_in(&dir, &text);
        for _ in 0..200 {
            sim.step().unwrap();
            if !sim.breakage().pending.is_empty() {
                break;
            }
        }
        assert_eq!(
            sim.breakage().pending,
            [1],
            "{tag}: the sphere broke at its impact"
        );
        let overlap = R - sim.particles().x[0].z;
        assert!(overlap > 0.0, "{tag}: still on the plate");
        let (m0, p0, l0, q0) = totals(&sim);
        let t_parent = sim.particles().thermal.as_ref().unwrap().temperature[0];
        sim.rebuild();
        let (m1, p1, l1, q1) = totals(&sim);
        let n = sim.particles().len();
        eprintln!(
            "{tag}: {n} fragments; mass {:.1e}, momentum {:.1e}, angular momentum {:.1e}, heat {:.1e} (relative)",
            (m1 - m0).abs() / m0,
            (0..3).map(|a| (p1[a] - p0[a]).abs()).fold(0.0, f64::max) / p0[2].abs(),
            (0..3).map(|a| (l1[a] - l0[a]).abs()).fold(0.0, f64::max)
                / (0..3).map(|a| l0[a].abs()).fold(0.0, f64::max),
            (q1 - q0).abs() / q0
        );
        assert!(n > 1, "{tag}: replaced by fragments");
        assert!((m1 - m0).abs() <= 1e-15 * m0, "{tag}: mass");
        let pn = (p0[0].powi(2) + p0[1].powi(2) + p0[2].powi(2)).sqrt();
        let ln = (l0[0].powi(2) + l0[1].powi(2) + l0[2].powi(2)).sqrt();
        for a in 0..3 {
            assert!((p1[a] - p0[a]).abs() <= 1e-14 * pn, "{tag}: momentum {a}");
            assert!(
                (l1[a] - l0[a]).abs() <= 1e-12 * ln,
                "{tag}: angular momentum {a}"
            );
        }
        assert!((q1 - q0).abs() <= 1e-14 * q0, "{tag}: heat");
        assert_fragments_placed(&sim, tag, t_parent);
        let want = if tag == "eight" { 8 } else { 3 };
        assert_eq!(n, want, "{tag}: the count of t10");
        assert_eq!(sim.quantity("fragments").unwrap() as usize, n);
        assert!(sim.removed().len() == 1 && sim.removed()[0].broken);
        assert_eq!(
            sim.quantity("removed").unwrap(),
            0.0,
            "a breakage is no outflow"
        );
        // the fragments fly on and do not break again
        sim.run_steps(200).unwrap();
        assert_eq!(sim.particles().len(), n);
    }
}

/// Σ m c (T − T₀) of the particles (J).
fn particle_heat(sim: &Simulation) -> f64 {
    let th = sim.particles().thermal.as_ref().unwrap();
    th.capacity
        .iter()
        .zip(&th.temperature)
        .map(|(c, t)| c * (t - 293.15))
        .sum()
}

/// The energy budget of one breaking impact at time step `dt`: a sphere breaks at its
/// impact on the plate (P ≈ 1) with a fracture energy (η = 0.3), resolved (replaced by 8
/// fragments on its rebound) or unresolved. Returns (heat + breakage energy − mechanical
/// energy lost) / lost and the steps the sphere touched the plate.
fn breaking_impact_budget(unresolved: bool, dt: f64) -> (f64, usize) {
    let dir = scratch(&format!("frag-budget-{unresolved}-{dt:e}"));
    let ps = particle(1, [0.0, 0.0, R + 1e-4], [0.3, 0.0, -6.0], R);
    let setting = if unresolved {
        "unresolved_fragmentation = \"on\""
    } else {
        ""
    };
    let text = case(
&dir,
&Scene { particles: &ps, settings: setting, e: 0.5, breakage: format!(
            "breakageE0timesD = {E0D}\nbreakageProbabilityParam = 1000.0\nbreakageSizeParam = 30.0\nenergyDissipationCoeff = 0.3\n"
        ), heat: true },
);
    let text = text.replace("timestep = 1e-5", &format!("timestep = {dt:e}"));
    let mut sim = sim_in(&dir, &text);
    let mech = |s: &Simulation| s.kinetic_energy() + s.potential_energy() + s.elastic_energy();
    let e0 = mech(&sim);
    let steps = (0.006 / dt).ceil() as usize;
    let mut touching = 0;
    for _ in 0..steps {
        sim.step().unwrap();
        let p = &sim.particles();
        touching += usize::from((0..p.len()).any(|k| p.x[k].z < p.radius[k]));
    }
    let lost = e0 - mech(&sim);
    let heat = particle_heat(&sim) + sim.quantity("heat_to_walls").unwrap();
    let broke = sim.quantity("breakage_energy").unwrap();
    let m = sim.particles().mass.iter().sum::<f64>();
    let fracture = 0.3 * m * (18.0 - E0D / (2.0 * R));
    let budget = (heat + broke - lost) / lost;
    eprintln!(
        "unresolved {unresolved}, dt {dt:e}: {touching} steps on the plate; lost {lost:.6e} J, heat {heat:.6e} J, breakage {broke:.6e} J (fracture {fracture:.6e}), budget {budget:.2e}",
    );
    assert_eq!(sim.quantity("broken").unwrap(), 1.0);
    assert_eq!(sim.particles().len() > 1, !unresolved);
    assert!(
        broke >= fracture * (1.0 - 1e-12),
        "the fracture energy is in it"
    );
    (budget, touching)
}

/// The mechanical energy lost is the heat in the particles and the plate plus the
/// breakage energy, within 0.5 % at 50 steps per contact (the steps of the unresolved
/// impact). The error is second order in dt: resolved −5.6e-3, −1.8e-3, −4.8e-4 at 26, 50
/// and 89 steps per contact (unresolved −2.7e-3, −3.1e-4, 6.0e-5).
#[test]
fn the_energy_budget_closes_with_the_breakage_energy() {
    let dt = 1.8e-5;
    let (unresolved, steps) = breaking_impact_budget(true, dt);
    assert!((45..=50).contains(&steps), "{steps} steps per contact");
    let (resolved, _) = breaking_impact_budget(false, dt);
    for (budget, mode) in [(unresolved, "unresolved"), (resolved, "resolved")] {
        assert!(budget.abs() < 0.005, "{mode}: {budget:.2e}");
    }
}

#[test]
fn the_fracture_energy_is_capped_by_the_impact_s_dissipation() {
    // two equal spheres meet head on at 4 m/s (E = v²/8 = 2 J/kg each, E_0 = 0.5 J/kg) at
    // e = 0.9 with η = 1: uncapped the fracture would take m (E − E_0) = 1.5 m each,
    // three quarters of the kinetic energy and four times the damping heat, and cool them;
    // capped it is the impact's dissipation ½ m* v² (1 − e²), the damping heat, so the
    // spheres end at their temperature
    let dir = scratch("frag-cap");
    let v = 4.0;
    let ps = particle(1, [-R - 1e-4, 0.0, 0.5], [0.5 * v, 0.0, 0.0], R)
        + &particle(2, [R + 1e-4, 0.0, 0.5], [-0.5 * v, 0.0, 0.0], R);
    let text = case(
        &dir,
        &Scene::unresolved(&ps, 0.9, breakage_keys(20.0, 1.0), true),
    );
    let mut sim = sim_in(&dir, &text);
    sim.run_steps(300).unwrap();
    assert_eq!(sim.quantity("contacts").unwrap(), 0.0, "the impact is over");
    let m = sim.particles().mass[0];
    let dissipated = 0.5 * (0.5 * m) * v * v * (1.0 - 0.81);
    let uncapped = 2.0 * m * (v * v / 8.0 - E0D / (2.0 * R));
    let broke = sim.quantity("breakage_energy").unwrap();
    let heat = particle_heat(&sim);
    eprintln!(
        "cap: breakage {broke:.6e} J, ½ m* v² (1 − e²) {dissipated:.6e} J, uncapped {uncapped:.6e} J, heat left {heat:.3e} J"
    );
    assert!(uncapped > 3.9 * dissipated);
    assert!((broke - dissipated).abs() < 1e-12 * dissipated, "capped");
    // the damping heat is the dissipation within 0.5 %: the spheres neither heat nor cool
    // by more than that
    assert!(heat.abs() < 0.005 * dissipated, "heat left {heat:e} J");
}

/// A 10 × 10 grid of spheres 1 mm apart falling onto the plate with sideways speeds, so
/// that they also hit each other; resolved breakage with heat.
fn crowd_case(dir: &std::path::Path) -> String {
    let mut ps = String::new();
    for a in 0..10 {
        for b in 0..10 {
            let id = a * 10 + b + 1;
            let x = -0.05 + 0.011 * a as f64;
            let y = -0.05 + 0.011 * b as f64;
            let z = R + 1e-4 * (1 + id % 5) as f64;
            let vx = if (a + b) % 2 == 0 { 1.0 } else { -1.0 };
            ps += &particle(id, [x, y, z], [vx, 0.0, -2.5], R);
        }
    }
    case(
dir,
&Scene { particles: &ps, settings: "", e: 0.5, breakage: format!(
            "breakageE0timesD = {E0D}\nbreakageProbabilityParam = {FMAT}\nbreakageSizeParam = 30.0\nenergyDissipationCoeff = 0.1\n"
        ), heat: true },
)
}

fn fingerprint(sim: &Simulation) -> (Vec<u64>, Vec<u64>, String) {
    let p = sim.particles();
    let bits: Vec<u64> = (0..p.len())
        .flat_map(|k| {
            let t = p.thermal.as_ref().unwrap().temperature[k];
            [
                p.x[k].x,
                p.x[k].y,
                p.x[k].z,
                p.v[k].x,
                p.v[k].y,
                p.v[k].z,
                p.omega[k].z,
                t,
            ]
        })
        .map(f64::to_bits)
        .collect();
    let states = format!("{:?} {:?}", p.breakage, sim.breakage());
    (p.id.clone(), bits, states)
}

#[test]
fn fragmentation_is_the_same_on_one_and_two_threads_and_across_a_restart() {
    let dir = scratch("frag-crowd");
    let text = crowd_case(&dir);
    let run = |threads: usize| {
        on_threads(threads, || {
            let mut sim = sim_in(&dir, &text);
            sim.run_steps(500).unwrap();
            fingerprint(&sim)
        })
    };
    let one = run(1);
    let two = run(2);
    let broken = one.2.matches("count: 1").count();
    eprintln!(
        "crowd: {} particles after 500 steps, {broken} broken or fragments",
        one.0.len()
    );
    assert!(one.0.len() > 100, "some spheres broke into fragments");
    assert_eq!(one, two, "1 vs 2 threads");
    // 250 steps, a new simulation from the state a checkpoint keeps, 250 more
    let scene = scene_in(&dir, &text);
    let mut first = Simulation::new(&scene);
    first.run_steps(250).unwrap();
    let mut second = Simulation::from_state(&scene, first.state()).unwrap();
    second.run_steps(250).unwrap();
    assert_eq!(fingerprint(&second), one, "restart");
}
