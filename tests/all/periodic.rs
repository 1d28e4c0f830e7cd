//! Periodic boundaries (`simulation.periodic`): a collision across a periodic face is the
//! same collision as in the interior (velocities, spins, temperatures and the tangential
//! spring, within rounding, through the particles' wrapping and the rebuilds during the
//! contact); a periodic elastic gas conserves momentum to rounding and energy to the
//! integrator's error; a run translated by a fraction of the period is the same run; one
//! and two threads are bitwise equal, and so is a restart from the checkpointed state.

use crate::common::*;
use nalgebra::Vector3;
use thermogran::sim::Simulation;

type V3 = Vector3<f64>;

/// Two spheres (2 mm, 4.4 mm apart in x, 1.1 mm in y) that collide obliquely while both drift
/// at 8 m/s along x: the pair centred on `centre` (x), with heat transfer, surface heating
/// and friction; `periodic` makes x periodic in the 60 mm box [0, 0.06].
fn collision(centre: f64, periodic: bool) -> Simulation {
    let dir = scratch(&format!(
        "periodic-collision-{}-{periodic}",
        (centre * 1e4) as i64
    ));
    let (lo, hi) = if periodic { (0.0, 0.06) } else { (-0.2, 0.2) };
    let wrap = |x: f64| if periodic { x.rem_euclid(0.06) } else { x };
    let text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 2e-7\ngravity = [0.0, 0.0, 0.0]\n\
         domain = {{ min = [{lo}, -0.02, -0.02], max = [{hi}, 0.02, 0.02] }}\n{per}\
         {m}{i}\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n\
         settings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [enable_heat_transfer]\ninitial_temperature = 300.0\n\
         [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n\
         [[particle]]\nposition = [{xa}, 0.0, 0.0]\nvelocity = [9.0, 0.1, 0.0]\nomega = [0.0, 0.0, 30.0]\nradius = 0.002\nmaterial = \"m\"\ntemperature = 400.0\n\
         [[particle]]\nposition = [{xb}, 0.0011, 0.0]\nvelocity = [7.0, -0.1, 0.0]\nradius = 0.002\nmaterial = \"m\"\ntemperature = 300.0\n",
        per = if periodic {
            "periodic = [\"x\"]\n"
        } else {
            ""
        },
        m = material("m", 1e7, 0.3, 2500.0),
        i = interaction("m", "m", 0.6, 0.4),
        xa = wrap(centre - 0.0022),
        xb = wrap(centre + 0.0022),
    );
    sim_in(&dir, &text)
}

/// (id, x wrapped into [0, 0.06) relative to `centre`, v, ω, temperature) by id.
fn bodies(sim: &Simulation, centre: f64) -> Vec<(u64, V3, V3, V3, f64)> {
    let p = sim.particles();
    let th = p.thermal.as_ref().unwrap();
    let mut out: Vec<_> = (0..p.len())
        .map(|k| {
            let mut x = p.x[k];
            x.x = (x.x - centre + 0.03).rem_euclid(0.06) - 0.03;
            (p.id[k], x, p.v[k], p.omega[k], th.temperature[k])
        })
        .collect();
    out.sort_by_key(|b| b.0);
    out
}

/// The one pair spring of the run (zero when no contact).
fn spring(sim: &Simulation) -> V3 {
    let st = sim.state();
    let s = st.contacts.pairs.springs().map(|(_, s)| s).next();
    s.unwrap_or_else(V3::zeros)
}

/// Whether the listed pair in contact is one with a ghost.
fn touching_ghost_pairs(sim: &Simulation) -> usize {
    let (p, nl) = (sim.particles(), sim.neighbor_list());
    let n = p.len();
    nl.pairs
        .iter()
        .filter(|pr| pr[1] as usize >= n)
        .filter(|pr| {
            let (i, g) = (pr[0] as usize, pr[1] as usize - n);
            (p.x[i] - nl.ghosts.x[g]).norm() < p.radius[i] + nl.ghosts.radius[g]
        })
        .count()
}

#[test]
fn a_collision_across_a_periodic_face_is_the_interior_collision() {
    // the periodic pair starts 2.2 mm either side of x = 0.0595: the first crosses the face
    // x = 0.06 during the contact (8 m/s over a contact of about 0.1 ms)
    let mut across = collision(0.0595, true);
    let mut inside = collision(0.0295, false);
    let (mut in_contact, mut ghost_contact, mut wrapped) = (0, 0, false);
    let builds0 = across.neighbor_list().builds;
    for step in 0..4000 {
        across.step().unwrap();
        inside.step().unwrap();
        let (sa, si) = (spring(&across), spring(&inside));
        if si != V3::zeros() {
            in_contact += 1;
            // the spring of the same contact (oriented from the smaller id) within rounding
            assert!(
                (sa - si).norm() <= 1e-9 * si.norm() + 1e-15,
                "step {step}: spring across {sa:?} inside {si:?}"
            );
            ghost_contact += usize::from(touching_ghost_pairs(&across) > 0);
        } else {
            assert_eq!(sa, V3::zeros(), "step {step}: contact only across the face");
        }
        // the first sphere (smallest id, starting at x = 0.0573) brought back past x = 0
        let first = across.particles().id.iter().min().copied().unwrap();
        let k = across.index_of(first).unwrap();
        wrapped |= across.particles().x[k].x < 0.03;
    }
    assert!(in_contact > 100, "a real contact ({in_contact} steps)");
    assert!(
        ghost_contact > 10,
        "the contact ran through a ghost ({ghost_contact} steps)"
    );
    assert!(wrapped, "the particles were wrapped through the face");
    assert!(
        across.neighbor_list().builds > builds0 + 3,
        "rebuilt during the run"
    );
    let (a, b) = (
        bodies(&across, 0.0595 + 4000.0 * 2e-7 * 8.0),
        bodies(&inside, 0.0295 + 4000.0 * 2e-7 * 8.0),
    );
    for (pa, pb) in a.iter().zip(&b) {
        assert_eq!(pa.0, pb.0);
        let scale = 10.0;
        assert!((pa.1 - pb.1).norm() < 1e-12, "position {pa:?} {pb:?}");
        assert!(
            (pa.2 - pb.2).norm() < 1e-10 * scale,
            "velocity {pa:?} {pb:?}"
        );
        assert!((pa.3 - pb.3).norm() < 1e-10 * 1e3, "spin {pa:?} {pb:?}");
        assert!((pa.4 - pb.4).abs() < 1e-9, "temperature {pa:?} {pb:?}");
    }
    // the collision changed the velocities and heated the spheres (it is not trivial)
    assert!((a[0].2.x - 9.0).abs() > 0.5, "{:?}", a[0].2);
    let t_sum = a[0].4 + a[1].4;
    assert!(
        t_sum > 700.0 + 1e-6,
        "surface heating warmed the pair: {t_sum}"
    );
    assert!(a[1].4 > 300.0 + 1e-6, "heat reached the cooler sphere");
}

/// The periodic gas: 216 spheres (1 mm) on a jittered lattice in a 24 mm cube periodic in
/// x, y and z, random velocities of about 1 m/s with no net momentum, e = 1 without
/// friction, no gravity; positions shifted by `shift` (wrapped into the box).
fn gas(name: &str, shift: [f64; 3]) -> Simulation {
    Simulation::new(&gas_scene(name, shift))
}

fn gas_scene(name: &str, shift: [f64; 3]) -> thermogran::setup::Scene {
    let dir = scratch(&format!("periodic-gas-{name}"));
    let l = 0.024;
    let mut s = 12345u64;
    let mut rnd = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut parts = Vec::new();
    for a in 0..6 {
        for b in 0..6 {
            for c in 0..6 {
                let x = [a, b, c].map(|k| (k as f64 + 0.5) * l / 6.0);
                let x = [0, 1, 2].map(|d| x[d] + 0.0005 * (rnd() - 0.5));
                let v = [0, 1, 2].map(|_| 2.0 * (rnd() - 0.5));
                parts.push((x, v));
            }
        }
    }
    let n = parts.len() as f64;
    let mean: Vec<f64> = (0..3)
        .map(|d| parts.iter().map(|p| p.1[d]).sum::<f64>() / n)
        .collect();
    let mut text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = 5e-7\ngravity = [0.0, 0.0, 0.0]\n\
         domain = {{ min = [0.0, 0.0, 0.0], max = [{l}, {l}, {l}] }}\nperiodic = [\"x\", \"y\", \"z\"]\n{m}{i}",
        m = material("m", 1e7, 0.3, 2500.0),
        i = interaction("m", "m", 1.0, 0.0),
    );
    for (x, v) in &parts {
        let x = [0, 1, 2].map(|d| (x[d] + shift[d]).rem_euclid(l));
        let v = [0, 1, 2].map(|d| v[d] - mean[d]);
        text.push_str(&format!(
            "[[particle]]\nposition = [{:?}, {:?}, {:?}]\nvelocity = [{:?}, {:?}, {:?}]\nradius = 0.001\nmaterial = \"m\"\n",
            x[0], x[1], x[2], v[0], v[1], v[2]
        ));
    }
    scene_in(&dir, &text)
}

fn momentum(sim: &Simulation) -> (V3, f64) {
    let p = sim.particles();
    let total = (0..p.len()).map(|k| p.v[k] * p.mass[k]).sum();
    let scale = (0..p.len()).map(|k| p.v[k].norm() * p.mass[k]).sum();
    (total, scale)
}

#[test]
fn a_periodic_elastic_gas_conserves_momentum_and_energy_across_the_faces() {
    let mut sim = gas("conserve", [0.0; 3]);
    let (p0, scale) = momentum(&sim);
    let e0 = sim.kinetic_energy() + sim.elastic_energy();
    let (mut ghost_contacts, mut worst) = (0, 0.0f64);
    for _ in 0..100 {
        sim.advance(40).unwrap();
        ghost_contacts += touching_ghost_pairs(&sim);
        let e = sim.kinetic_energy() + sim.elastic_energy();
        worst = worst.max((e - e0).abs() / e0);
    }
    let (p1, _) = momentum(&sim);
    // the particles' travel: about 4 mm each (1/6 of the period) in 2 ms
    assert!(
        sim.neighbor_list().builds > 5,
        "builds {}",
        sim.neighbor_list().builds
    );
    assert!(
        ghost_contacts > 20,
        "contacts across the faces ({ghost_contacts} seen)"
    );
    assert!(
        (p1 - p0).norm() < 1e-13 * scale,
        "momentum {p0:?} → {p1:?} (scale {scale:e})"
    );
    // velocity Verlet with e = 1 and no friction: the energy of the contacts returns to
    // kinetic energy to O(dt²); a pair lost or counted twice across a face would break it
    assert!(worst < 1e-3, "energy drift {worst:e}");
    assert_eq!(
        sim.particles().len(),
        216,
        "no particle leaves a periodic box"
    );
}

/// Per id: the position (relative to the translation, wrapped) and the velocity.
fn gas_state(sim: &Simulation, shift: [f64; 3]) -> Vec<(u64, V3, V3)> {
    let p = sim.particles();
    let l = 0.024;
    let mut out: Vec<_> = (0..p.len())
        .map(|k| {
            let x = V3::from_fn(|d, _| (p.x[k][d] - shift[d]).rem_euclid(l));
            (p.id[k], x, p.v[k])
        })
        .collect();
    out.sort_by_key(|s| s.0);
    out
}

#[test]
fn a_periodic_gas_translated_by_a_fraction_of_the_period_is_the_same_run() {
    let shift = [0.3 * 0.024, 0.55 * 0.024, 0.8 * 0.024];
    let mut a = gas("translate-a", [0.0; 3]);
    let mut b = gas("translate-b", shift);
    a.advance(3000).unwrap();
    b.advance(3000).unwrap();
    let (sa, sb) = (gas_state(&a, [0.0; 3]), gas_state(&b, shift));
    let mut worst = (0.0f64, 0.0f64);
    for (pa, pb) in sa.iter().zip(&sb) {
        assert_eq!(pa.0, pb.0);
        let dx = (pa.1 - pb.1).map(|d| d.abs().min((0.024 - d.abs()).abs()));
        worst.0 = worst.0.max(dx.norm());
        worst.1 = worst.1.max((pa.2 - pb.2).norm());
    }
    assert!(worst.0 < 1e-12, "positions differ by {:e} m", worst.0);
    assert!(worst.1 < 1e-9, "velocities differ by {:e} m/s", worst.1);
    // the velocities changed: there were collisions in the interval
    let changed = sa
        .iter()
        .zip(gas_state(&gas("translate-c", [0.0; 3]), [0.0; 3]))
        .filter(|(s, s0)| (s.2 - s0.2).norm() > 1e-3)
        .count();
    assert!(changed > 10, "{changed} particles collided");
}

fn bits(sim: &Simulation) -> Vec<(u64, [u64; 6])> {
    let p = sim.particles();
    let mut out: Vec<_> = (0..p.len())
        .map(|k| {
            let (x, v) = (p.x[k], p.v[k]);
            (p.id[k], [x.x, x.y, x.z, v.x, v.y, v.z].map(f64::to_bits))
        })
        .collect();
    out.sort_by_key(|b| b.0);
    out
}

#[test]
fn a_periodic_gas_on_one_and_two_threads_is_bitwise_equal() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = gas(&format!("threads-{threads}"), [0.0; 3]);
            sim.advance(1200).unwrap();
            (bits(&sim), sim.kinetic_energy().to_bits())
        })
    };
    assert_eq!(run(1), run(2));
}

#[test]
fn a_periodic_run_restarted_from_its_checkpoint_is_bitwise_the_continuous_run() {
    // the state a checkpoint stores (particles, positions of the last build, contacts by
    // ids), written to a checkpoint file and read back: the ghosts are built again from it
    let scene = gas_scene("restart", [0.0; 3]);
    let dir = scratch("periodic-restart-ck");
    let mut cont = Simulation::new(&scene);
    // the checkpoint taken while a contact runs across a face
    let mut steps = 0;
    while touching_ghost_pairs(&cont) == 0 {
        cont.advance(20).unwrap();
        steps += 20;
        assert!(steps < 20_000, "no contact across the faces");
    }
    let ck = thermogran::output::checkpoint::Checkpoint {
        version: String::new(),
        case_text: String::new(),
        sim: cont.state(),
        next_frame: 0,
        last_frame_time: 0.0,
        rows: Vec::new(),
        csv_len: [0; 3],
        written_removed: 0,
    };
    thermogran::output::checkpoint::write(&dir, &ck).unwrap();
    let st = thermogran::output::checkpoint::read(&dir).unwrap().sim;
    let mut restarted = Simulation::from_state(&scene, st).unwrap();
    assert_eq!(
        restarted.neighbor_list().ghosts.id,
        cont.neighbor_list().ghosts.id,
        "the same ghosts"
    );
    assert_eq!(
        restarted.neighbor_list().pairs,
        cont.neighbor_list().pairs,
        "the same list"
    );
    cont.advance(700).unwrap();
    restarted.advance(700).unwrap();
    assert_eq!(bits(&cont), bits(&restarted));
}
