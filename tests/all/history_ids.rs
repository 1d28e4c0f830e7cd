//! Contact history follows the contacts, identified by stable ids (a pair by its two
//! particle ids, a wall contact by particle id, mesh and patch): a neighbour build that
//! re-sorts the particles, one that drops particles removed while in contact, and a
//! restart all keep every live contact's spring, bit for bit.

use crate::common::*;
use std::collections::BTreeMap;
use thermogran::sim::Simulation;

/// A contact by ids: `(smaller id, larger id, u32::MAX)` for a pair, `(particle id, mesh,
/// patch)` for a wall contact.
type Key = (u64, u64, u32);

/// Every non-zero spring of the simulation by contact ids, as bit patterns. A pair's
/// spring is the displacement of its first body relative to the second: it is stored
/// here for the smaller id as first body.
fn springs_by_id(sim: &Simulation) -> BTreeMap<Key, [u64; 3]> {
    let st = sim.state();
    let id = &st.particles.id;
    let bits = |s: &nalgebra::Vector3<f64>| [s.x.to_bits(), s.y.to_bits(), s.z.to_bits()];
    let mut out = BTreeMap::new();
    assert_eq!(st.pair_history.len(), st.nl.pairs.len());
    for (&[i, j], s) in st.nl.pairs.iter().zip(&st.pair_history) {
        if *s == nalgebra::Vector3::zeros() {
            continue;
        }
        let (a, b) = (id[i as usize], id[j as usize]);
        let (key, s) = if a < b {
            ((a, b, u32::MAX), *s)
        } else {
            ((b, a, u32::MAX), -*s)
        };
        assert!(out.insert(key, bits(&s)).is_none(), "pair {key:?} twice");
    }
    for (k, springs) in st.wall_history.iter().enumerate() {
        for w in springs {
            if w.spring == nalgebra::Vector3::zeros() {
                continue;
            }
            let key = (id[k], w.mesh as u64, w.patch);
            assert!(
                out.insert(key, bits(&w.spring)).is_none(),
                "wall contact {key:?} twice"
            );
        }
    }
    out
}

/// 150 spheres poured into a frictional open box (μ = 0.5, 16 mm × 16 mm floor).
fn pour() -> (thermogran::setup::Scene, Simulation) {
    let dir = scratch("history-ids");
    let walls =
        thermogran::mesh::generate::box_open_top([-0.008, -0.008, 0.0], [0.008, 0.008, 0.03], 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("box.stl"), &walls, "box").unwrap();
    let text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = \"auto\"\ngravity = [0.0, 0.0, -9.81]\n\
         domain = {{ min = [-0.03, -0.03, -0.01], max = [0.03, 0.03, 0.05] }}\n{m}{i}\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"m\"\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.0068, -0.0068, 0.0012], max = [0.0068, 0.0068, 0.025] }} }}\n\
         count = 150\nradius = {{ uniform = [0.0008, 0.0012] }}\nmaterial = \"m\"\nseed = 7\nvelocity = [0.05, -0.03, -0.5]\n",
        m = material("m", 1e7, 0.3, 2500.0),
        i = interaction("m", "m", 0.5, 0.5),
    );
    let scene = scene_in(&dir, &text);
    let sim = Simulation::new(&scene);
    (scene, sim)
}

/// Pairs and wall contacts among the springs.
fn kinds(m: &BTreeMap<Key, [u64; 3]>) -> (usize, usize) {
    let pairs = m.keys().filter(|k| k.2 == u32::MAX).count();
    (pairs, m.len() - pairs)
}

#[test]
fn a_build_that_resorts_the_particles_keeps_every_spring_by_ids() {
    let (_, mut sim) = pour();
    let (mut resorted, mut checked) = (0, 0);
    let mut most = (0, 0);
    for k in 0..8000 {
        sim.step().unwrap();
        if k % 20 != 19 {
            continue;
        }
        let before = springs_by_id(&sim);
        let order = sim.particles.id.clone();
        sim.rebuild();
        let after = springs_by_id(&sim);
        if sim.particles.id != order {
            resorted += 1;
        }
        assert_eq!(
            before, after,
            "step {}: springs changed by a build",
            sim.step
        );
        let n = kinds(&before);
        most = (most.0.max(n.0), most.1.max(n.1));
        checked += 1;
    }
    eprintln!("{checked} builds checked, {resorted} re-sorted the particles, up to {most:?} pair / wall springs");
    assert!(
        resorted > checked / 10,
        "only {resorted} of {checked} builds re-sorted"
    );
    assert!(
        most.0 > 50 && most.1 > 20,
        "too few contacts with history: {most:?}"
    );
}

#[test]
fn removing_particles_in_contact_keeps_the_other_contacts_springs() {
    let (_, mut sim) = pour();
    sim.advance(6000).unwrap();
    // cut the domain through the pile: the particles beyond x = 0 leave at the next build
    // while in contact with the ones that stay and with the box
    let before = springs_by_id(&sim);
    let leaving: std::collections::BTreeSet<u64> = (0..sim.particles.len())
        .filter(|&k| sim.particles.x[k].x > 0.0)
        .map(|k| sim.particles.id[k])
        .collect();
    let kept: BTreeMap<Key, [u64; 3]> = before
        .iter()
        .filter(|(k, _)| !leaving.contains(&k.0) && (k.2 != u32::MAX || !leaving.contains(&k.1)))
        .map(|(k, v)| (*k, *v))
        .collect();
    let cut = before
        .keys()
        .filter(|k| k.2 == u32::MAX && (leaving.contains(&k.0) != leaving.contains(&k.1)))
        .count();
    sim.domain_max.x = 0.0;
    sim.rebuild();
    let after = springs_by_id(&sim);
    eprintln!(
        "{} particles removed, {cut} pair springs across the cut, {} of {} springs kept ({:?} pair / wall before)",
        leaving.len(),
        kept.len(),
        before.len(),
        kinds(&before)
    );
    assert!(
        leaving.len() > 20 && cut > 3,
        "the cut removed too little: {cut} pair springs across it"
    );
    assert_eq!(sim.particles.len() + leaving.len(), 150);
    assert_eq!(kept, after, "springs of the remaining contacts changed");
}

#[test]
fn a_restart_keeps_every_spring_by_ids() {
    let (scene, mut sim) = pour();
    sim.advance(6000).unwrap();
    let mut restarted = Simulation::from_state(&scene, sim.state()).unwrap();
    let here = springs_by_id(&sim);
    assert_eq!(here, springs_by_id(&restarted));
    let n = kinds(&here);
    assert!(n.0 > 50 && n.1 > 20, "too few contacts with history: {n:?}");
    // and both go on the same: the same contacts with the same springs
    sim.advance(500).unwrap();
    restarted.advance(500).unwrap();
    assert_eq!(springs_by_id(&sim), springs_by_id(&restarted));
}
