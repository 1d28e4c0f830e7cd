//! Bitwise-identical results for any thread count: 2,000 spheres settling into an STL box.

use thermogran::sim::Simulation;

fn state(sim: &Simulation) -> Vec<(u64, [u64; 9])> {
    let p = &sim.particles;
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
