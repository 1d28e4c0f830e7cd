//! Bitwise-identical results for any thread count: 2,000 spheres settling into an STL box.

use thermogran::sim::Simulation;

fn state(sim: &Simulation) -> Vec<(u64, [u64; 9])> {
    let p = sim.particles();
    let mut s: Vec<(u64, [u64; 9])> = (0..p.len())
        .map(|k| {
            let b = |x: f64| x.to_bits();
            (
                p.id[k],
                [
                    b(p.x[k].x),
                    b(p.x[k].y),
                    b(p.x[k].z),
                    b(p.v[k].x),
                    b(p.v[k].y),
                    b(p.v[k].z),
                    b(p.omega[k].x),
                    b(p.omega[k].y),
                    b(p.omega[k].z),
                ],
            )
        })
        .collect();
    s.sort_unstable();
    s
}

fn settle(threads: usize) -> Vec<(u64, [u64; 9])> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = thermogran::bench::bench_simulation(2000, "off").unwrap();
        sim.run_steps(3000).unwrap();
        assert!(
            sim.quantity("contacts").unwrap() > 500.0,
            "the pile is in contact"
        );
        state(&sim)
    })
}

#[test]
fn two_thousand_particles_one_and_two_threads_bitwise_equal() {
    let a = settle(1);
    let b = settle(2);
    assert_eq!(a.len(), 2000);
    assert!(a == b, "states differ between 1 and 2 threads");
}

/// Every bit of a run's state that a step changes: particles (kinematics, temperatures,
/// tracked energies), the heat tally and the wall temperatures.
fn full_state(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    let mut s: Vec<u64> = p.id.clone();
    for k in 0..p.len() {
        for a in [p.x[k], p.v[k], p.omega[k]] {
            s.extend(a.iter().map(|x| x.to_bits()));
        }
    }
    if let Some(th) = &p.thermal {
        s.extend(th.temperature.iter().map(|t| t.to_bits()));
    }
    if let Some(h) = &p.heating {
        s.extend(h.iter().flatten().map(|e| e.to_bits()));
    }
    let t = sim.tally();
    s.extend(
        t.particle_columns
            .iter()
            .chain(&t.wall_modes)
            .map(|e| e.to_bits()),
    );
    s.push(t.wall_conduction_to_particles.to_bits());
    for m in sim.meshes() {
        if let Some(wt) = &m.thermal {
            s.extend(wt.temperature.iter().map(|e| e.to_bits()));
        }
    }
    s.push(sim.steps_done());
    s
}

/// `advance(k)` fuses the end of each step with the start of the next into one sweep: it
/// must give bitwise the state of k single steps, in every thermal mode (no heat; conduction,
/// where the temperature update joins the kicks; surface heating with a tracked wall, where
/// the second half-kick stays before the heat pass), whatever the split into calls.
#[test]
fn advance_in_chunks_equals_single_steps_bitwise() {
    for mode in ["off", "conduction", "tracked"] {
        let build = || {
            let mut sim = thermogran::bench::bench_simulation(800, mode).unwrap();
            // a temperature field that conduction acts on
            if sim.particles().thermal.is_some() {
                let ids = sim.particles().id.clone();
                for (k, id) in ids.into_iter().enumerate() {
                    assert!(sim.set_temperature(id, 280.0 + (k % 17) as f64));
                }
            }
            sim
        };
        let (mut a, mut b) = (build(), build());
        let steps = 5000;
        for _ in 0..steps {
            a.step().unwrap();
        }
        for k in [1, 2, 97, 400] {
            b.advance(k).unwrap();
        }
        b.advance(steps - 500).unwrap();
        assert!(
            a.quantity("contacts").unwrap() > 100.0,
            "{mode}: the pile is in contact"
        );
        if mode != "off" {
            let th = a.particles().thermal.as_ref().unwrap();
            let spread = th.temperature.iter().fold(0.0f64, |m, t| m.max(*t))
                - th.temperature.iter().fold(f64::MAX, |m, t| m.min(*t));
            assert!(spread > 1.0, "{mode}: temperatures still differ");
        }
        assert!(
            full_state(&a) == full_state(&b),
            "{mode}: advance in chunks differs from single steps"
        );
    }
}

/// The benchmark's thread counts taking turns on one simulation (`bench --threads 1,2`)
/// measure the same physics as one pool running all the steps: the state after the turns
/// is bitwise that of the same number of steps on two threads, with conduction (the
/// temperature update and reverse shares cross the pool changes).
#[test]
fn turns_of_thread_counts_leave_the_run_bitwise_unchanged() {
    let build = || {
        let mut sim = thermogran::bench::bench_simulation(800, "conduction").unwrap();
        if sim.particles().thermal.is_some() {
            let ids = sim.particles().id.clone();
            for (k, id) in ids.into_iter().enumerate() {
                assert!(sim.set_temperature(id, 280.0 + (k % 13) as f64));
            }
        }
        sim.run_steps(3000).unwrap();
        sim
    };
    let mut turns = build();
    let rs = thermogran::bench::time_in_turns(&mut turns, 300, &[1, 2], 70).unwrap();
    assert_eq!(rs.len(), 2);
    for r in &rs {
        assert_eq!(r.steps, 300, "every thread count runs the steps asked for");
        assert!(r.seconds > 0.0 && r.particle_steps_per_second > 0.0);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let mut one = build();
    pool.install(|| one.run_steps(600)).unwrap();
    assert!(
        one.quantity("contacts").unwrap() > 100.0,
        "the pile is in contact"
    );
    assert!(
        full_state(&turns) == full_state(&one),
        "turns of 1 and 2 threads differ from one run on 2 threads"
    );
}
