//! Particles leaving the domain (the `domain` key, cases/README.md#simulation-required):
//! removed and reported with their ids at the step they leave, inert from then on, dropped
//! from the arrays at the next neighbour build or before any output, and never the cause
//! of a build themselves.

use crate::common::{interaction, material, scratch, sim_in};

/// A, 0.1 mm above the floor of the domain, moving down at 1 m/s (no gravity), leaves
/// before it has moved half the skin (0.25 mm); B and C rest far from it and from each
/// other.
fn case(r: f64) -> String {
    let p = |id: u32, x: [f64; 3], vz: f64| {
        format!(
            "[[particle]]\nid = {id}\nposition = [{:e}, {:e}, {:e}]\nvelocity = [0.0, 0.0, {vz:e}]\nradius = {r:e}\nmaterial = \"m\"\n",
            x[0], x[1], x[2]
        )
    };
    format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 1.0e-6\ngravity = [0.0, 0.0, 0.0]\nskin = 0.5\n\
         domain = {{ min = [-0.05, -0.05, -0.05], max = [0.05, 0.05, 0.05] }}\n{m}{i}\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n{a}{b}{c}",
        m = material("m", 1e7, 0.3, 2500.0),
        i = interaction("m", "m", 0.5, 0.5),
        a = p(1, [0.0, 0.0, -0.0499], -1.0),
        b = p(2, [0.02, 0.0, 0.0], 0.0),
        c = p(3, [-0.02, 0.0, 0.0], 0.0),
    )
}

#[test]
fn a_particle_leaving_is_reported_at_its_step_and_causes_no_build() {
    let r = 0.001;
    let dir = scratch("domain-exit");
    let mut sim = sim_in(&dir, &case(r));
    let dt = sim.dt();
    assert_eq!(dt, 1e-6);
    // first step after the centre crosses z = −0.05: 0.1 mm at 1 m/s = 100 µs
    let t_cross = 1e-4 / 1.0;
    let builds0 = sim.neighbor_list().builds;
    let mut left_at = None;
    for _ in 0..200 {
        sim.step().unwrap();
        if left_at.is_none() && !sim.removed().is_empty() {
            left_at = Some(sim.time());
            // reported once, with its id, at the step it left: not before the crossing
            // and at most one step after
            let rec = &sim.removed()[0];
            assert_eq!(rec.id, 1);
            assert!(
                rec.time >= t_cross - 1e-12 && rec.time <= t_cross + dt + 1e-12,
                "{}",
                rec.time
            );
            assert!(
                rec.x.z < -0.05 && rec.x.z > -0.05 - dt * 1.0 - 1e-12,
                "{:?}",
                rec.x
            );
            // no build for it: it is inert until the next one
            assert_eq!(
                sim.neighbor_list().builds,
                builds0,
                "a leaving particle must not force a build"
            );
            assert_eq!(sim.retired(), 1);
        }
    }
    assert!(left_at.is_some(), "A must have left");
    // the resting particles felt nothing
    let (b, c) = (sim.index_of(2).unwrap(), sim.index_of(3).unwrap());
    for k in [b, c] {
        assert_eq!(sim.particles().v[k].norm(), 0.0);
    }
    // until A has moved half the skin (0.25 mm, 250 steps) no build happens at all; then one
    // build drops it, and it is not reported again
    for _ in 200..400 {
        sim.step().unwrap();
    }
    assert_eq!(sim.neighbor_list().builds, builds0 + 1);
    assert_eq!(sim.retired(), 0);
    assert_eq!(sim.particles().len(), 2);
    assert_eq!(sim.removed().len(), 1);
}

#[test]
fn before_any_output_the_particles_that_left_are_dropped() {
    let dir = scratch("domain-exit-drop");
    let mut sim = sim_in(&dir, &case(0.001));
    for _ in 0..150 {
        sim.step().unwrap();
    }
    assert_eq!((sim.particles().len(), sim.retired()), (3, 1));
    sim.drop_retired();
    assert_eq!(
        (sim.particles().len(), sim.retired(), sim.removed().len()),
        (2, 0, 1)
    );
    assert!(sim.index_of(1).is_none());
    // and `run_steps` ends with the particles in the domain only
    let mut sim = sim_in(&dir, &case(0.001));
    sim.run_steps(150).unwrap();
    assert_eq!((sim.particles().len(), sim.removed().len()), (2, 1));
}

/// In the short hopper: the first time particles have left, dropping them (the build before
/// an output) leaves what the step computed as it was: the contact counts and the stored
/// elastic energy; the leavers are not recorded a second time; only the particle count
/// falls, by the retired ones.
#[test]
fn dropping_the_particles_that_left_keeps_the_step_s_contacts() {
    let case =
        thermogran::case::load_case(std::path::Path::new("cases/hopper_short.toml")).unwrap();
    let scene = thermogran::setup::build_scene(case).unwrap();
    let mut sim = thermogran::sim::Simulation::new(&scene);
    let mut steps = 0;
    while sim.retired() == 0 {
        sim.step().unwrap();
        steps += 1;
        assert!(steps < 40_000, "no particle left the hopper");
    }
    let q = |s: &thermogran::sim::Simulation| {
        ["contacts", "wall_contacts", "removed"].map(|n| s.quantity(n).unwrap())
    };
    let (before, e_before, n_before, retired) = (
        q(&sim),
        sim.elastic_energy(),
        sim.particles().len(),
        sim.retired(),
    );
    assert!(before[0] > 50.0 && before[1] > 10.0, "{before:?}");
    sim.drop_retired();
    assert_eq!(q(&sim), before);
    let e_after = sim.elastic_energy();
    assert!(
        (e_after - e_before).abs() <= 1e-12 * e_before,
        "{e_before} -> {e_after}"
    );
    assert_eq!(sim.particles().len(), n_before - retired);
}
