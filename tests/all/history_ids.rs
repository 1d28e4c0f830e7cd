//! Contact history follows the contacts, identified by stable ids (a pair by its two
//! particle ids, a wall contact by particle id, mesh and patch): a neighbour build that
//! re-sorts the particles, one that drops particles removed while in contact, and a
//! restart all keep every live contact's spring, bit for bit; and a run built again at
//! every step has the springs of an independent run built only when needed.

use crate::common::*;
use std::collections::BTreeMap;
use thermogran::sim::Simulation;

/// A contact by ids: `(smaller id, larger id, u32::MAX)` for a pair, `(particle id, mesh,
/// patch)` for a wall contact.
pub type Key = (u64, u64, u32);

/// Every non-zero spring of the simulation by contact ids, as bit patterns, read from the
/// history store's flat form (what a checkpoint holds): a pair's spring is the displacement
/// of its smaller id relative to the larger.
pub fn springs_by_id(sim: &Simulation) -> BTreeMap<Key, [u64; 3]> {
    let bits = |s: &nalgebra::Vector3<f64>| [s.x.to_bits(), s.y.to_bits(), s.z.to_bits()];
    springs(sim)
        .into_iter()
        .map(|(k, s)| (k, bits(&s)))
        .collect()
}

/// Every non-zero spring by contact ids.
pub fn springs(sim: &Simulation) -> BTreeMap<Key, nalgebra::Vector3<f64>> {
    let st = sim.state();
    let mut out = BTreeMap::new();
    for ([a, b], s) in st.contacts.pairs.springs() {
        assert!(a < b, "pair ({a}, {b}) not ordered");
        if s != nalgebra::Vector3::zeros() {
            assert!(out.insert((a, b, u32::MAX), s).is_none(), "pair twice");
        }
    }
    for ((id, mesh, patch), s) in st.contacts.walls.springs() {
        if s != nalgebra::Vector3::zeros() {
            let key = (id, mesh as u64, patch);
            assert!(out.insert(key, s).is_none(), "wall contact {key:?} twice");
        }
    }
    out
}

/// 150 spheres poured into a frictional open box (μ = 0.5, 16 mm × 16 mm floor).
pub fn pour() -> (thermogran::setup::Scene, Simulation) {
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
        let order = sim.particles().id.clone();
        sim.rebuild();
        let after = springs_by_id(&sim);
        if sim.particles().id != order {
            resorted += 1;
        }
        assert_eq!(
            before,
            after,
            "step {}: springs changed by a build",
            sim.steps_done()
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
    let leaving: std::collections::BTreeSet<u64> = (0..sim.particles().len())
        .filter(|&k| sim.particles().x[k].x > 0.0)
        .map(|k| sim.particles().id[k])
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
    let (lo, mut hi) = sim.domain();
    hi.x = 0.0;
    sim.set_domain(lo, hi);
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
    assert_eq!(sim.particles().len() + leaving.len(), 150);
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

/// Largest difference between two runs' springs of the same contacts, relative to the
/// largest spring, and the contacts found in one run only.
fn compare(
    a: &BTreeMap<Key, nalgebra::Vector3<f64>>,
    b: &BTreeMap<Key, nalgebra::Vector3<f64>>,
) -> (f64, usize, usize) {
    let scale = a.values().map(|s| s.norm()).fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    let mut only = 0;
    for (k, s) in a {
        match b.get(k) {
            Some(t) => worst = worst.max((s - t).norm() / scale),
            None => only += 1,
        }
    }
    only += b.keys().filter(|k| !a.contains_key(k)).count();
    (worst, only, a.len())
}

#[test]
fn a_run_built_again_at_every_step_keeps_the_histories_of_an_independent_run() {
    // A: a neighbour build (spatial re-sort, new list, the states taken by ids) after
    // every step; B: the same scene with builds only when the skin requires them. The two
    // sum the forces in different orders, so they differ by rounding, which the flow
    // amplifies; a state lost or given to the wrong contact at a build differs by the
    // spring itself (relative difference of order 1)
    let (_, mut a) = pour();
    let (_, mut b) = pour();
    let (mut resorted, mut most) = (0, 0);
    for k in 1..=4000 {
        a.step().unwrap();
        let order = a.particles().id.clone();
        a.rebuild();
        resorted += usize::from(a.particles().id != order);
        if k % 500 == 0 {
            b.advance(500).unwrap();
            let (worst, only, n) = compare(&springs(&a), &springs(&b));
            eprintln!("step {k}: {n} springs, {only} in one run only, worst relative difference {worst:.3e}, {resorted} re-sorting builds, B: {} builds", b.neighbor_list().builds);
            assert_eq!(only, 0, "step {k}: contacts with a spring in one run only");
            // rounding: 0 up to step 3000, 2e-16 at 3500, 2e-12 at 4000
            assert!(
                worst < 1e-9,
                "step {k}: springs differ by {worst:.3e} of the largest"
            );
            most = most.max(n);
        }
    }
    assert!(
        resorted > 300,
        "only {resorted} builds re-sorted the particles"
    );
    assert!(most > 50, "too few contacts with a spring: {most}");
}

#[test]
fn a_state_that_does_not_fit_the_case_is_refused_with_what_differs() {
    use thermogran::contact::history::HistoryMismatch;
    use thermogran::sim::StateMismatch;
    let (scene, mut sim) = pour();
    sim.advance(2000).unwrap();
    // contact states of another width than the case's laws keep (a rolling spring)
    let mut st = sim.state();
    let want = st.contacts.pairs.layout;
    st.contacts.pairs.layout.rolling += 3;
    match Simulation::from_state(&scene, st) {
        Err(StateMismatch::History(HistoryMismatch::Layout { found, want: w })) => {
            assert_eq!((found.rolling, w), (want.rolling + 3, want));
        }
        other => panic!("expected a layout mismatch, got {:?}", other.err()),
    }
    // one pair's values cut off
    let mut st = sim.state();
    st.contacts.pairs.values.pop();
    assert_eq!(
        Simulation::from_state(&scene, st).err(),
        Some(StateMismatch::History(HistoryMismatch::Truncated))
    );
    // a particle array shorter than the others
    let mut st = sim.state();
    st.particles.radius.pop();
    assert_eq!(
        Simulation::from_state(&scene, st).err(),
        Some(StateMismatch::Particles)
    );
    // no mesh where the case has one
    let mut st = sim.state();
    st.walls.clear();
    assert_eq!(
        Simulation::from_state(&scene, st).err(),
        Some(StateMismatch::MeshCount {
            checkpoint: 0,
            case: 1
        })
    );
}
