//! The decomposition over ranks without MPI: slabs cut by particle count on a hopper that
//! has half drained (each rank's count within 10 % of the others'), ghosts that cover every
//! pair within reach across a cut (checked against all pairs), the refusal of more ranks
//! than the domain can be cut into, and particles that migrate while in contact: their
//! packets (state and contact history by ids, through bytes) merged on the receiving side
//! continue the run bitwise as if nothing had moved.

use crate::common::*;
use crate::history_ids::{pour, springs_by_id};
use thermogran::neighbor::{cell_key, ghost::Ghosts, spatial_order};
use thermogran::parallel::decomp::{append, imbalance, merge_history, Packet, Slabs};
use thermogran::sim::{SimState, Simulation};

/// hopper_short run until half its 1,500 particles have left through the outlet.
fn half_drained() -> Simulation {
    let dir = scratch("ranks-hopper");
    let mut sim = sim_in(&dir, &edited_case("hopper_short", &[]));
    while sim.removed().len() < 750 {
        sim.advance(200).unwrap();
        assert!(
            sim.time() < 0.3,
            "the hopper did not half drain by t = 0.3 s"
        );
    }
    sim.drop_retired();
    sim
}

#[test]
fn slabs_balance_a_half_drained_hopper_and_their_ghosts_cover_every_pair_across_a_cut() {
    let sim = half_drained();
    let p = sim.particles();
    let keep = vec![true; p.len()];
    // the ghost reach of the neighbour grid: the largest diameter + skin
    let reach = sim.cell();
    for ranks in 2..=4 {
        let s =
            Slabs::balance(&p.x, &keep, &sim.domain().0, &sim.domain().1, ranks, reach).unwrap();
        assert_eq!(s.axis, 2, "the hopper's longest axis is z");
        let counts = s.counts(&p.x, &keep);
        assert_eq!(counts.iter().sum::<usize>(), p.len());
        assert!(
            imbalance(&counts) <= 0.10,
            "{ranks} ranks: counts {counts:?} differ by more than 10 %"
        );
        // slabs of equal height would not balance this bed (the test's scene is uneven)
        let lo = sim.domain().0.z;
        let h = (sim.domain().1.z - lo) / ranks as f64;
        let even = Slabs {
            axis: 2,
            cuts: (1..ranks).map(|r| lo + h * r as f64).collect(),
            reach,
        };
        let uneven = imbalance(&even.counts(&p.x, &keep));
        assert!(uneven > 0.5, "equal slabs: spread {uneven}");
        let ghosts = s.ghost_sources(&p.x, &keep);
        let across = pairs_across_the_cuts_are_ghosts(&sim, &s, &ghosts);
        assert!(across > 10, "{ranks} ranks: {across} pairs across the cuts");
        // the figures of docs/scaling.md: ghosts per rank and the bytes of their records
        let record = |idx: &[u32]| {
            let mut q = p.clone();
            q.permute(idx);
            Packet {
                particles: q,
                contacts: Default::default(),
            }
            .to_bytes()
            .len()
        };
        let sizes: Vec<usize> = ghosts.iter().map(|g| record(g)).collect();
        eprintln!(
            "{ranks} ranks: particles {counts:?}, ghosts {:?}, ghost records at a build {sizes:?} B, {across} pairs across the cuts",
            ghosts.iter().map(|g| g.len()).collect::<Vec<_>>()
        );
        remote_ghosts_in_spatial_order(&sim, &ghosts[0]);
    }
}

/// Every pair within contact reach (surfaces closer than the skin) of `sim` whose
/// particles are on different ranks of `s`: each particle is among the other rank's
/// `ghosts`. Returns the number of such pairs.
fn pairs_across_the_cuts_are_ghosts(sim: &Simulation, s: &Slabs, ghosts: &[Vec<u32>]) -> usize {
    let p = sim.particles();
    let mut across = 0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (ri, rj) = (s.rank_of(&p.x[i]), s.rank_of(&p.x[j]));
            let gap = (p.x[i] - p.x[j]).norm() - p.radius[i] - p.radius[j];
            if ri != rj && gap < sim.skin() {
                across += 1;
                assert!(ghosts[ri].binary_search(&(j as u32)).is_ok());
                assert!(ghosts[rj].binary_search(&(i as u32)).is_ok());
            }
        }
    }
    across
}

/// The particles `sent` of `sim`, sent as a packet and received as remote ghosts: in the
/// spatial order the ghost pairs' search needs, unshifted, each the copy of its owner.
fn remote_ghosts_in_spatial_order(sim: &Simulation, sent: &[u32]) {
    let p = sim.particles();
    let mut got = Packet::of(p, &sim.state().contacts, sent).particles;
    got = Packet::from_bytes(
        &Packet {
            particles: got,
            contacts: Default::default(),
        }
        .to_bytes(),
    )
    .unwrap()
    .particles;
    let g = Ghosts::remote(&got, &sim.domain().0, sim.cell());
    assert_eq!(g.len(), sent.len());
    let keys: Vec<u64> =
        g.x.iter()
            .map(|x| cell_key(x, &sim.domain().0, sim.cell()))
            .collect();
    assert!(keys.windows(2).all(|w| w[0] <= w[1]));
    assert!(g.shift.iter().all(|s| *s == nalgebra::Vector3::zeros()));
    for (k, &o) in g.owner.iter().enumerate() {
        assert_eq!(
            (g.id[k], g.x[k], g.v[k]),
            (got.id[o as usize], got.x[o as usize], got.v[o as usize])
        );
    }
}

#[test]
fn more_ranks_than_the_domain_can_be_cut_into_are_refused() {
    let lo = nalgebra::Vector3::new(0.0, 0.0, 0.0);
    let hi = nalgebra::Vector3::new(0.01, 0.02, 0.05);
    let x = vec![nalgebra::Vector3::new(0.005, 0.01, 0.025); 3];
    let keep = vec![true; 3];
    // 0.05 m along z at a reach of 0.011 m: four slabs, not five
    assert_eq!(
        Slabs::balance(&x, &keep, &lo, &hi, 4, 0.011)
            .unwrap()
            .ranks(),
        4
    );
    let e = Slabs::balance(&x, &keep, &lo, &hi, 5, 0.011)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "5 ranks cannot share the domain: slabs along its longest axis (z, 0.0500 m) must each be at least the ghost reach (0.0110 m = largest particle diameter + skin) thick, so at most 4 ranks fit; run with fewer ranks"
    );
    // all particles at one height: the cuts still leave every slab a reach thick
    let s = Slabs::balance(&x, &keep, &lo, &hi, 4, 0.011).unwrap();
    assert!(s.cuts.windows(2).all(|w| w[1] - w[0] >= 0.011 - 1e-15));
}

#[test]
fn particles_migrating_while_in_contact_keep_their_history() {
    let (scene, mut sim) = pour();
    sim.advance(6000).unwrap();
    // a build: where particles change rank
    sim.rebuild();
    let st = sim.state();
    let p = &st.particles;
    let keep = vec![true; p.len()];
    let s = Slabs::balance(&p.x, &keep, &sim.domain().0, &sim.domain().1, 2, sim.cell()).unwrap();
    let on = |r: usize| -> Vec<u32> {
        (0..p.len() as u32)
            .filter(|&k| s.rank_of(&p.x[k as usize]) == r)
            .collect()
    };
    let (a, b) = (on(0), on(1));
    assert!(
        a.len() > 40 && b.len() > 40,
        "{} and {} particles",
        a.len(),
        b.len()
    );
    // each rank's particles as they travel: bytes
    let wire: Vec<Vec<u8>> = [&b, &a]
        .iter()
        .map(|idx| Packet::of(p, &st.contacts, idx).to_bytes())
        .collect();
    let got: Vec<Packet> = wire
        .iter()
        .map(|w| Packet::from_bytes(w).unwrap())
        .collect();
    let ids_b: std::collections::HashSet<u64> = b.iter().map(|&k| p.id[k as usize]).collect();
    let ids_a: std::collections::HashSet<u64> = a.iter().map(|&k| p.id[k as usize]).collect();
    let spanning = st
        .contacts
        .pairs
        .springs()
        .filter(|(i, sp)| {
            *sp != nalgebra::Vector3::zeros() && ids_a.contains(&i[0]) != ids_a.contains(&i[1])
        })
        .count();
    assert!(spanning > 5, "{spanning} springs across the cut");
    assert!(got[0].particles.id.iter().all(|i| ids_b.contains(i)));
    // merged on the receiving side, then in its spatial order (what its build does)
    let mut merged = got[0].particles.clone();
    append(&mut merged, got[1].particles.clone());
    let history = merge_history(&got[0].contacts, &got[1].contacts);
    // every contact once, sorted by ids: the history sent
    assert_eq!(history, merge_history(&st.contacts, &st.contacts));
    let order = spatial_order(
        &merged.x,
        &merged.id,
        &vec![true; merged.len()],
        &sim.domain().0,
        sim.cell(),
    );
    merged.permute(&order);
    assert_eq!(merged.id, p.id);
    let moved = SimState {
        x_build: merged.x.clone(),
        particles: merged,
        contacts: history,
        ..st
    };
    let mut there = Simulation::from_state(&scene, moved).unwrap();
    assert_eq!(springs_by_id(&there), springs_by_id(&sim));
    sim.advance(500).unwrap();
    there.advance(500).unwrap();
    assert_eq!(springs_by_id(&there), springs_by_id(&sim));
    let bits = |s: &Simulation| -> Vec<[u64; 3]> {
        s.particles()
            .v
            .iter()
            .map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
            .collect()
    };
    assert_eq!(bits(&there), bits(&sim));
}
