//! The time step across ranks inside one process (ranks as threads, `Local`):
//! three_particles and drum_short cut short on 1, 2 and 3 ranks of 1 and 2 threads
//! against the single process (`Simulation::advance`), bit for bit: every particle's
//! state gathered on rank 0, the walls' temperature field (the same on every rank) and
//! the status counts; the status sums over particles and contacts to rounding (each
//! rank's sum, added over the ranks).

use crate::common::*;
use thermogran::parallel::comm::{Comm, Local};
use thermogran::sim::{SimState, Simulation};

/// Per particle (sorted by id): id, position, velocity, angular velocity, temperature.
type Bodies = Vec<(u64, [f64; 10])>;

fn bodies(st: &SimState) -> Bodies {
    let p = &st.particles;
    let mut b: Bodies = (0..p.len())
        .map(|k| {
            let t = p.thermal.as_ref().map_or(0.0, |t| t.temperature[k]);
            let (x, v, w) = (p.x[k], p.v[k], p.omega[k]);
            (p.id[k], [x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, t])
        })
        .collect();
    b.sort_by_key(|e| e.0);
    b
}

/// What a run gives: the particles, the walls' temperatures (every rank's), the status
/// quantities `names` after the last stretch, and the largest imbalance of the ranks'
/// counts over the run.
struct Outcome {
    bodies: Bodies,
    walls: Vec<Vec<f64>>,
    status: Vec<f64>,
}

/// The status quantities compared: the counts and the walls' heat (from the field all
/// ranks share) first, bit for bit; then the sums over particles and contacts, to
/// rounding (from `EXACT` on).
const STATUS: [&str; 8] = [
    "particles",
    "wall_contacts",
    "contacts",
    "wall_heat",
    "kinetic_energy",
    "elastic_energy",
    "heat_generated",
    "heat_to_walls",
];
const EXACT: usize = 4;

/// `cases/<name>.toml` with its contact sums by partner id (`simulation.sum_order`).
fn by_partner(name: &str) -> String {
    edited_case(
        name,
        &[("[simulation]", "[simulation]\nsum_order = \"partner\"")],
    )
}

/// The bits of every value of `b`, to compare bit for bit.
fn bits(b: &Bodies) -> Vec<(u64, [u64; 10])> {
    b.iter().map(|(id, v)| (*id, v.map(f64::to_bits))).collect()
}

fn wall_temperatures(sim: &Simulation) -> Vec<f64> {
    sim.meshes()
        .iter()
        .filter_map(|m| m.thermal.as_ref())
        .flat_map(|t| t.temperature.iter().copied())
        .collect()
}

/// `stretches` calls of `advance_on(steps)` on `size` ranks of `threads` threads each.
fn on_ranks(
    text: &str,
    name: &str,
    (size, threads): (usize, usize),
    stretches: usize,
    steps: u64,
) -> Outcome {
    let scene = scene_in(&scratch(name), text);
    let got = Local::run(size, |c| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = Simulation::new_on(c, &scene).unwrap();
            for _ in 0..stretches {
                sim.advance_on(c, steps).unwrap();
            }
            sim.drop_retired_on(c).unwrap();
            let status: Vec<f64> = STATUS
                .iter()
                .map(|q| sim.quantity_on(c, q).unwrap())
                .collect();
            let st = sim.state_on(c).unwrap();
            assert_eq!(st.is_some(), c.ranks().rank == 0);
            (st, wall_temperatures(&sim), status)
        })
    });
    Outcome {
        bodies: bodies(got[0].0.as_ref().unwrap()),
        walls: got.iter().map(|g| g.1.clone()).collect(),
        status: got[0].2.clone(),
    }
}

fn single(text: &str, name: &str, stretches: usize, steps: u64) -> Outcome {
    let mut sim = sim_in(&scratch(name), text);
    for _ in 0..stretches {
        sim.advance(steps).unwrap();
    }
    sim.drop_retired();
    let status = STATUS.iter().map(|q| sim.quantity(q).unwrap()).collect();
    Outcome {
        bodies: bodies(&sim.state()),
        walls: vec![wall_temperatures(&sim)],
        status,
    }
}

/// The largest difference of the ranks' run from the single process's, relative to
/// `scale` per column (position: the largest radius; velocities: the largest speed ...).
fn worst(a: &Bodies, b: &Bodies) -> [f64; 4] {
    assert_eq!(a.len(), b.len(), "the same particles");
    let scale = |k: usize| {
        b.iter()
            .map(|e| e.1[k].abs())
            .fold(f64::MIN_POSITIVE, f64::max)
    };
    let col = [(0..3), (3..6), (6..9), (9..10)];
    let mut out = [0.0; 4];
    for (c, r) in col.iter().enumerate() {
        let s = r.clone().map(scale).fold(f64::MIN_POSITIVE, f64::max);
        for (x, y) in a.iter().zip(b) {
            assert_eq!(x.0, y.0, "the same ids");
            for k in r.clone() {
                out[c] = f64::max(out[c], (x.1[k] - y.1[k]).abs() / s);
            }
        }
    }
    out
}

/// The run on 1, 2 and 3 ranks of 1 and 2 threads against the single process: bit for bit
/// (the sums over particles and contacts in the status to a relative 1e-12).
fn compare(text: &str, name: &str, stretches: usize, steps: u64) {
    let base = single(text, &format!("{name}-single"), stretches, steps);
    // the drum's run is one of contacts: pairs (across the cuts too) and walls
    assert!(
        base.status[1] > 10.0 && base.status[2] > 100.0 || !name.contains("drum"),
        "{name}: {:?}",
        base.status
    );
    for threads in [1, 2] {
        for size in 1..=3 {
            let run = format!("{name}, {size} ranks of {threads} threads");
            let got = on_ranks(
                text,
                &format!("{name}-{size}-{threads}"),
                (size, threads),
                stretches,
                steps,
            );
            let w = worst(&got.bodies, &base.bodies);
            eprintln!("{run}: largest relative difference x, v, ω, T: {w:?}");
            assert!(bits(&got.bodies) == bits(&base.bodies), "{run}: {w:?}");
            // the walls' field is the same on every rank, and the single process's
            for (r, t) in got.walls.iter().enumerate() {
                let same = t
                    .iter()
                    .zip(&base.walls[0])
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(
                    same && t.len() == base.walls[0].len(),
                    "{run}: rank {r}'s wall field"
                );
            }
            for (k, (a, b)) in got.status.iter().zip(&base.status).enumerate() {
                let q = STATUS[k];
                if k < EXACT {
                    assert_eq!(a.to_bits(), b.to_bits(), "{run}, {q}: {a} vs {b}");
                } else {
                    let d = (a - b).abs() / b.abs().max(f64::MIN_POSITIVE);
                    assert!(d <= 1e-12 || a == b, "{run}, {q}: {a} vs {b}");
                }
            }
        }
    }
}

/// The three spheres collide across the cut between the ranks' slabs (the first pair
/// meets at x = 0, the third sphere follows): a pair across a cut is evaluated on both
/// ranks with the same body first (the smaller id), and each particle sums its shares by
/// partner id, so the ranks give the single process's bits.
#[test]
fn three_particles_on_1_2_3_local_ranks_give_the_single_process_results() {
    compare(&by_partner("three_particles"), "ranks-step-three", 6, 1000);
}

/// drum_short until its 1,000 spheres have landed on the turning drum (surface heating
/// into the tracked wall): a dense bed with many pairs across the cuts, the walls'
/// field summed from every rank's contacts: the single process's bits.
#[test]
fn drum_short_on_1_2_3_local_ranks_gives_the_single_process_results() {
    compare(&by_partner("drum_short"), "ranks-step-drum", 8, 500);
}

/// The pair springs of a state by ids, and the largest spring.
fn springs(st: &SimState) -> (std::collections::BTreeMap<[u64; 2], [f64; 3]>, f64) {
    let m: std::collections::BTreeMap<[u64; 2], [f64; 3]> = st
        .contacts
        .pairs
        .springs()
        .map(|(k, s)| (k, [s.x, s.y, s.z]))
        .collect();
    let top = m
        .values()
        .flat_map(|s| s.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    (m, top)
}

/// The state of drum_short after `steps` on `size` ranks, gathered on rank 0.
fn drum_state(scene: &thermogran::setup::Scene, size: usize, steps: u64) -> SimState {
    let got = Local::run(size, |c| {
        let mut sim = Simulation::new_on(c, scene).unwrap();
        sim.advance_on(c, steps).unwrap();
        sim.drop_retired_on(c).unwrap();
        sim.state_on(c).unwrap()
    });
    got[0].clone().unwrap()
}

/// The state gathered from 2 and 3 ranks is that of one process: the particles in the
/// single process's order (the spatial order of the last build, which all ranks make at the
/// same steps) and the contacts' springs by ids, which survive the particles' migration
/// between the slabs as the bed moves, bit for bit (a pair across a cut keeps its spring
/// on both ranks, by id); the heat totals to rounding. A checkpoint of 2 ranks then
/// continues on 1 and on 3 ranks and ends where the uninterrupted run ends, bit for bit.
#[test]
fn a_state_of_2_ranks_is_the_single_process_state_and_continues_on_1_and_3_ranks() {
    let three = scene_in(
        &scratch("ranks-state-three"),
        &by_partner("three_particles"),
    );
    let mut one = Simulation::new(&three);
    one.advance(2000).unwrap();
    for size in [2, 3] {
        let got = Local::run(size, |c| {
            let mut sim = Simulation::new_on(c, &three).unwrap();
            sim.advance_on(c, 2000).unwrap();
            sim.state_on(c).unwrap()
        });
        let st = got[0].clone().unwrap();
        let want = one.state();
        assert_eq!(
            st.particles.id, want.particles.id,
            "{size} ranks: the order"
        );
        assert_eq!(bodies(&st), bodies(&want), "{size} ranks");
        assert_eq!(st.x_build, want.x_build, "{size} ranks");
        assert_eq!(st.contacts, want.contacts, "{size} ranks");
        // the heat totals are each rank's running sums added at the end, not one
        // running sum: equal to rounding
        let (a, b) = (st.tally.particle_columns, want.tally.particle_columns);
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 1e-12 * y.abs(),
                "{size} ranks: {a:?} vs {b:?}"
            );
        }
    }

    let drum = scene_in(&scratch("ranks-state-drum"), &by_partner("drum_short"));
    let (n, m) = (3000, 1000);
    let mut whole = Simulation::new(&drum);
    whole.advance(n).unwrap();
    whole.drop_retired();
    let (want_springs, top) = springs(&whole.state());
    let saved = drum_state(&drum, 2, n);
    let (got_springs, _) = springs(&saved);
    assert!(
        want_springs.len() > 100 && top > 0.0,
        "{} springs",
        want_springs.len()
    );
    assert_eq!(
        got_springs.keys().collect::<Vec<_>>(),
        want_springs.keys().collect::<Vec<_>>(),
        "the same contacts"
    );
    for (k, s) in &want_springs {
        let same = (0..3).all(|a| got_springs[k][a].to_bits() == s[a].to_bits());
        assert!(same, "spring {k:?}: {:?} vs {s:?}", got_springs[k]);
    }
    whole.advance(m).unwrap();
    whole.drop_retired();
    let end = bodies(&whole.state());
    let mut on_one = Simulation::from_state(&drum, saved.clone()).unwrap();
    on_one.advance(m).unwrap();
    on_one.drop_retired();
    let w = worst(&bodies(&on_one.state()), &end);
    eprintln!("2 ranks then 1: {w:?}");
    assert!(
        bits(&bodies(&on_one.state())) == bits(&end),
        "2 ranks then 1: {w:?}"
    );
    let got = Local::run(3, |c| {
        let st = (c.ranks().rank == 0).then(|| saved.clone());
        let mut sim = Simulation::from_state_on(c, &drum, st).unwrap();
        sim.advance_on(c, m).unwrap();
        sim.drop_retired_on(c).unwrap();
        sim.state_on(c).unwrap()
    });
    let on_three = bodies(got[0].as_ref().unwrap());
    let w = worst(&on_three, &end);
    eprintln!("2 ranks then 3: {w:?}");
    assert!(bits(&on_three) == bits(&end), "2 ranks then 3: {w:?}");
}
