//! The exchange of a run across ranks, checked on the MPI world (feature `mpi`). Run it
//! under `mpirun -np N` (the integration test `mpi_world` runs 1, 2 and 3 ranks) or alone
//! (MPI's singleton world of one rank):
//!
//! ```text
//! cargo build --features mpi --example mpi_exchange
//! mpirun -np 3 target/debug/examples/mpi_exchange
//! ```
//!
//! First the communicator itself: buffers of different lengths to each rank (empty ones
//! among them), nothing at all, and a few megabytes to every rank, each byte checked on
//! arrival. Then, on deterministic jittered lattices of spheres with heat transfer and a
//! contact history (a spring per lattice neighbour, a wall contact per sphere of the
//! bottom layer), the operations of a neighbour build and a step: `cut`, `migrate`,
//! `Domain::build`, `Domain::refresh` after the owners moved, `sum_by_key` and `gather`.
//! Every rank holds the whole lattice and works out on its own what it must end with: its
//! slab's particles with their contacts, the other ranks' particles within its reach
//! refreshed to their owners' new state, the sums in key-then-id order, and on rank 0 the
//! whole state. For the smaller sets it also runs the same operations on the same number
//! of ranks as threads of this process ([`Local`]) and requires the same bytes. The sets:
//! particles dealt round robin (nearly all change rank), all on the last rank (the others
//! start empty), one particle (the other ranks hold none), none at all (every buffer
//! empty), and 108,000 particles (messages of megabytes).
//!
//! Rank 0 prints, per set, the ghosts and the bytes each rank sent to the others in each
//! operation (what the communication model of `docs/scaling.md` is built on). A rank that
//! finds a difference prints it; the program then exits with a failure on every rank.

use std::cell::Cell;
use std::collections::HashSet;
use std::process::ExitCode;
use thermogran_engine::contact::history::{ContactHistory, Layout, PairTable, WallTable};
use thermogran_engine::laws::V3;
use thermogran_engine::parallel::comm::{all_f64, any, Comm, Local};
use thermogran_engine::parallel::decomp::{Packet, Slabs};
use thermogran_engine::parallel::exchange::{cut, gather, migrate, sum_by_key, Domain};
use thermogran_engine::parallel::mpi::World;
use thermogran_engine::parallel::step::AcrossError;
use thermogran_engine::parallel::Ranks;
use thermogran_engine::particles::{ParticleThermal, Particles};

/// The spheres' radius (m).
const R: f64 = 1e-3;
/// The lattice spacing (m).
const D: f64 = 2.1 * R;
/// The ghost reach (m): a diameter and a skin of 0.75 mm.
const REACH: f64 = 2.0 * R + 0.75e-3;
/// The keys of the sums.
const KEYS: usize = 7;
/// The largest set that is also run on ranks as threads.
const LOCAL_MAX: usize = 10_000;

/// A communicator that counts the bytes this rank sends to the other ranks.
struct Counted<'a> {
    inner: &'a dyn Comm,
    sent: Cell<usize>,
}

impl Counted<'_> {
    /// The bytes sent since the last call.
    fn take(&self) -> f64 {
        self.sent.replace(0) as f64
    }
}

impl Comm for Counted<'_> {
    fn ranks(&self) -> Ranks {
        self.inner.ranks()
    }

    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let me = self.ranks().rank;
        let n: usize = (out.iter().enumerate())
            .filter(|(r, _)| *r != me)
            .map(|(_, b)| b.len())
            .sum();
        self.sent.set(self.sent.get() + n);
        self.inner.exchange(out)
    }

    fn all_gather(&self, mine: Vec<u8>) -> Vec<Vec<u8>> {
        let n = mine.len() * (self.ranks().size - 1);
        self.sent.set(self.sent.get() + n);
        self.inner.all_gather(mine)
    }
}

/// What a rank found wrong.
#[derive(Default)]
struct Failures(Vec<String>);

impl Failures {
    fn check(&mut self, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            self.0.push(what());
        }
    }
}

/// The bytes rank `from` sends to rank `to` in round `round` of the communicator checks:
/// lengths 0 to 3000 (some buffers empty), each byte made from the three.
fn pattern(from: usize, to: usize, round: usize, len: usize) -> Vec<u8> {
    (0..len)
        .map(|k| (from * 31 + to * 17 + round * 5 + k % 251) as u8)
        .collect()
}

fn check_comm(c: &dyn Comm, f: &mut Failures) {
    let Ranks { rank: me, size } = c.ranks();
    let len = |from: usize, to: usize, round: usize| ((from * 7 + to * 3 + round) % 4) * 1000;
    for round in 0..4 {
        let out = (0..size).map(|to| pattern(me, to, round, len(me, to, round)));
        let got = c.exchange(out.collect());
        let want: Vec<Vec<u8>> = (0..size)
            .map(|from| pattern(from, me, round, len(from, me, round)))
            .collect();
        f.check(got == want, || {
            format!("exchange, round {round}: wrong bytes")
        });
    }
    let got = c.exchange(vec![Vec::new(); size]);
    f.check(got == vec![Vec::<u8>::new(); size], || {
        "exchange of empty buffers".into()
    });
    // rank 0 gathers nothing, rank r 1000 r bytes
    let got = c.all_gather(pattern(me, 0, 9, 1000 * me));
    let want: Vec<Vec<u8>> = (0..size).map(|r| pattern(r, 0, 9, 1000 * r)).collect();
    f.check(got == want, || "all_gather: wrong bytes".into());
    // a few megabytes to every rank, and gathered from every rank
    const BIG: usize = 3 << 20;
    let out = (0..size).map(|to| pattern(me, to, 7, BIG + to));
    let got = c.exchange(out.collect());
    let want: Vec<Vec<u8>> = (0..size).map(|r| pattern(r, me, 7, BIG + me)).collect();
    f.check(got == want, || "exchange of 3 MB buffers".into());
    let got = c.all_gather(pattern(me, 1, 8, 2 * BIG - me));
    let want: Vec<Vec<u8>> = (0..size).map(|r| pattern(r, 1, 8, 2 * BIG - r)).collect();
    f.check(got == want, || "all_gather of 6 MB buffers".into());
}

/// An `n[0] × n[1] × n[2]` lattice of spheres of spacing [`D`] from the origin, each jittered
/// by up to 0.05 R per axis, with ids scrambled against their index, velocities, spins and
/// temperatures made from the index.
fn lattice(n: [usize; 3]) -> Particles {
    let count = n[0] * n[1] * n[2];
    let ijk = |k: usize| [k % n[0], k / n[0] % n[1], k / (n[0] * n[1])];
    let jitter = |k: usize, a: usize| 0.05 * R * (((k * 7 + a * 13) % 11) as f64 / 5.0 - 1.0);
    Particles {
        id: (0..count as u64)
            .map(|k| k * 7919 % 1_000_003 + 1)
            .collect(),
        x: (0..count)
            .map(|k| V3::from_fn(|a, _| (ijk(k)[a] as f64 + 0.5) * D + jitter(k, a)))
            .collect(),
        v: (0..count)
            .map(|k| V3::new(0.0, 0.0, -0.01 * (k % 13) as f64))
            .collect(),
        omega: (0..count)
            .map(|k| V3::new((k % 5) as f64, 0.0, 1.0))
            .collect(),
        force: vec![V3::zeros(); count],
        torque: vec![V3::zeros(); count],
        radius: vec![R; count],
        mass: vec![1e-5; count],
        inertia: vec![4e-12; count],
        inv_mass: vec![1e5; count],
        inv_inertia: vec![2.5e11; count],
        material: (0..count).map(|k| (k % 2) as u16).collect(),
        thermal: Some(ParticleThermal {
            temperature: (0..count).map(|k| 300.0 + (k % 17) as f64).collect(),
            capacity: vec![1e-3; count],
            dq: vec![0.0; count],
            conductance: vec![0.0; count],
        }),
        ..Particles::default()
    }
}

/// The contacts of a lattice: a tangential spring between each pair of lattice neighbours
/// and a wall contact for each sphere of the bottom layer, values made from the ids, sorted
/// by key.
fn contacts(p: &Particles, n: [usize; 3]) -> ContactHistory {
    let layout = Layout {
        normal: 0,
        tangential: 3,
        rolling: 0,
    };
    let mut pairs: Vec<[u64; 2]> = Vec::new();
    for k in 0..p.len() {
        let ijk = [k % n[0], k / n[0] % n[1], k / (n[0] * n[1])];
        for (a, step) in [1, n[0], n[0] * n[1]].into_iter().enumerate() {
            if ijk[a] + 1 < n[a] {
                let (i, j) = (p.id[k], p.id[k + step]);
                pairs.push([i.min(j), i.max(j)]);
            }
        }
    }
    pairs.sort_unstable();
    let mut walls: Vec<(u64, u16, u32)> = (0..p.len().min(n[0] * n[1]))
        .map(|k| (p.id[k], 0, (p.id[k] % 11) as u32))
        .collect();
    walls.sort_unstable();
    ContactHistory {
        pairs: PairTable {
            layout,
            values: pairs
                .iter()
                .flat_map(|i| [i[0] as f64, i[1] as f64, 0.25])
                .collect(),
            ids: pairs,
        },
        walls: WallTable {
            layout,
            values: walls.iter().flat_map(|k| [k.0 as f64, 1.0, 2.0]).collect(),
            keys: walls,
        },
    }
}

/// Where the particles start.
#[derive(Clone, Copy, Debug)]
enum Start {
    /// Index k on rank k mod size.
    RoundRobin,
    /// All on the last rank.
    Last,
}

/// An owner's state after it moved: velocity, radius and temperature made from its id.
fn moved(id: u64) -> (V3, f64, f64) {
    (
        V3::new(id as f64, -1.0, 0.5),
        0.9 * R,
        400.0 + (id % 29) as f64,
    )
}

/// A particle's contribution to the sums: to key id mod [`KEYS`], values whose sum depends
/// on the order they are added in.
fn contribution(id: u64) -> (u32, u64, f64) {
    let v = match id % 4 {
        0 => 1e16,
        1 => 1.0 + id as f64 * 1e-3,
        2 => -1e16,
        _ => 0.1 * id as f64,
    };
    ((id % KEYS as u64) as u32, id, v)
}

/// What a rank holds at the end of a set's operations, and the bytes it sent to the other
/// ranks in each.
struct Held {
    slabs: Slabs,
    own: Packet,
    ghosts: Particles,
    sums: Vec<f64>,
    root: Option<Packet>,
    sent: [f64; 6],
}

impl Held {
    /// Everything but the byte counts, as bytes (the comparison with [`Local`]).
    fn bytes(&self) -> Vec<u8> {
        let root = self.root.as_ref().map(Packet::to_bytes);
        postcard::to_stdvec(&(
            &self.slabs,
            self.own.to_bytes(),
            &self.ghosts,
            &self.sums,
            root,
        ))
        .expect("plain numbers serialise")
    }
}

/// A set's build and step on `comm`: the particles `start` gives this rank, cut, migrated
/// with their contacts, their ghosts built, moved and refreshed, their contributions
/// summed, and gathered on rank 0.
fn operations(
    comm: &dyn Comm,
    all: &Particles,
    full: &ContactHistory,
    (lo, hi): (&V3, &V3),
    start: Start,
) -> Result<Held, AcrossError> {
    let c = Counted {
        inner: comm,
        sent: Cell::new(0),
    };
    let Ranks { rank: me, size } = c.ranks();
    let idx: Vec<u32> = match start {
        Start::RoundRobin => (0..all.len() as u32)
            .filter(|k| *k as usize % size == me)
            .collect(),
        Start::Last if me + 1 == size => (0..all.len() as u32).collect(),
        Start::Last => Vec::new(),
    };
    let Packet {
        particles: mut p,
        contacts: h,
    } = Packet::of(all, full, &idx);
    let s = cut(&c, &p.x, &vec![1; p.len()], lo, hi, REACH, None)?;
    let cut_bytes = c.take();
    let h = migrate(&c, &s, &mut p, &h)?;
    let migrate_bytes = c.take();
    let mut d = Domain::build(&c, s.clone(), &p)?;
    let build_bytes = c.take();
    for k in 0..p.len() {
        let (v, r, t) = moved(p.id[k]);
        p.v[k] = v;
        p.radius[k] = r;
        if let Some(th) = p.thermal.as_mut() {
            th.temperature[k] = t;
        }
    }
    d.refresh(&c, &p)?;
    let refresh_bytes = c.take();
    let contrib: Vec<(u32, u64, f64)> = p.id.iter().map(|&i| contribution(i)).collect();
    let sums = sum_by_key(&c, &contrib, KEYS);
    let sum_bytes = c.take();
    let root = gather(&c, p.clone(), h.clone())?.map(|(particles, contacts)| Packet {
        particles,
        contacts,
    });
    let gather_bytes = c.take();
    Ok(Held {
        slabs: s,
        own: Packet {
            particles: p,
            contacts: h,
        },
        ghosts: d.remote,
        sums,
        root,
        sent: [
            cut_bytes,
            migrate_bytes,
            build_bytes,
            refresh_bytes,
            sum_bytes,
            gather_bytes,
        ],
    })
}

/// The entries of `h` that involve a particle of `ids`, in `h`'s order.
fn entries_of(h: &ContactHistory, ids: &HashSet<u64>) -> (Vec<[u64; 2]>, Vec<u64>) {
    let pairs = (h.pairs.ids.iter())
        .filter(|i| ids.contains(&i[0]) || ids.contains(&i[1]))
        .copied()
        .collect();
    let walls = (h.walls.keys.iter())
        .filter(|k| ids.contains(&k.0))
        .map(|k| k.0)
        .collect();
    (pairs, walls)
}

/// The bits of a particle's position, by id.
fn positions(p: &Particles) -> Vec<(u64, [u64; 3])> {
    let mut v: Vec<(u64, [u64; 3])> = (p.id.iter().zip(&p.x))
        .map(|(&i, x)| (i, x.map(f64::to_bits).into()))
        .collect();
    v.sort_unstable();
    v
}

/// Whether `p` holds the particles `idx` of `all`, each once, at their positions.
fn same_particles(p: &Particles, all: &Particles, idx: &[usize]) -> bool {
    let mut want: Vec<(u64, [u64; 3])> = idx
        .iter()
        .map(|&k| (all.id[k], all.x[k].map(f64::to_bits).into()))
        .collect();
    want.sort_unstable();
    positions(p) == want
}

/// Whether particle `k` of `p` holds the state [`moved`] gives its id.
fn is_moved(p: &Particles, k: usize) -> bool {
    let (v, r, t) = moved(p.id[k]);
    let th = p.thermal.as_ref().map(|th| th.temperature[k]);
    p.v[k] == v && p.radius[k] == r && th == Some(t)
}

/// What this rank must hold after [`operations`] on the whole set `all`, worked out from
/// it alone.
fn check_held(
    c: &dyn Comm,
    name: &str,
    all: &Particles,
    full: &ContactHistory,
    (lo, hi): (&V3, &V3),
    got: &Held,
    f: &mut Failures,
) {
    let Ranks { rank: me, size } = c.ranks();
    let mut fail = |ok: bool, what: &str| f.check(ok, || format!("{name}: {what}"));
    let Ok(slabs) = Slabs::balance(&all.x, &vec![true; all.len()], lo, hi, size, REACH) else {
        fail(false, "the one-process cut refused the set");
        return;
    };
    fail(
        got.slabs == slabs,
        "the slabs differ from the one-process cut",
    );
    let mine: Vec<usize> = (0..all.len())
        .filter(|&k| slabs.rank_of(&all.x[k]) == me)
        .collect();
    let ids: HashSet<u64> = mine.iter().map(|&k| all.id[k]).collect();
    let own = &got.own.particles;
    fail(
        same_particles(own, all, &mine),
        "not the particles of its slab",
    );
    fail((0..own.len()).all(|k| is_moved(own, k)), "own state");
    let h = &got.own.contacts;
    let (pairs, walls) = entries_of(full, &ids);
    let got_walls: Vec<u64> = h.walls.keys.iter().map(|k| k.0).collect();
    fail(
        h.pairs.ids == pairs && got_walls == walls,
        "not the contacts of its particles",
    );
    let values_ok = (h.pairs.ids.iter().enumerate())
        .all(|(e, i)| h.pairs.values[3 * e..3 * e + 3] == [i[0] as f64, i[1] as f64, 0.25]);
    fail(values_ok, "the springs' values changed on the way");
    // its ghosts: exactly the other ranks' particles within its reach, each once
    let g = &got.ghosts;
    let want: Vec<usize> = (0..all.len())
        .filter(|&k| slabs.rank_of(&all.x[k]) != me && slabs.near(me, &all.x[k]))
        .collect();
    fail(
        same_particles(g, all, &want),
        "not the ghosts within its reach",
    );
    fail(
        (0..g.len()).all(|k| is_moved(g, k)),
        "ghosts not refreshed to their owners' state",
    );
    // the sums: every contribution, each key's in id order
    let mut contrib: Vec<(u32, u64, f64)> = all.id.iter().map(|&i| contribution(i)).collect();
    contrib.sort_unstable_by_key(|e| (e.0, e.1));
    let mut sums = vec![0.0f64; KEYS];
    for (k, _, v) in contrib {
        sums[k as usize] += v;
    }
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    fail(bits(&got.sums) == bits(&sums), "the sums' bits");
    match (&got.root, me) {
        (Some(root), 0) => {
            let q = &root.particles;
            fail(positions(q) == positions(all), "the gathered positions");
            fail((0..q.len()).all(|k| is_moved(q, k)), "the gathered state");
            fail(root.contacts == *full, "the gathered contacts");
        }
        (None, 0) => fail(false, "rank 0 gathered nothing"),
        (Some(_), _) => fail(false, "a rank other than 0 gathered the state"),
        (None, _) => {}
    }
}

/// A set's operations on the world, checked; rank 0 prints the ghost counts and bytes sent.
fn check_set(w: &World, name: &str, n: [usize; 3], count: usize, start: Start, f: &mut Failures) {
    let mut all = lattice(n);
    let full_lattice = contacts(&all, n);
    let lo = V3::zeros();
    let hi = V3::from_fn(|a, _| n[a] as f64 * D);
    let keep: Vec<u32> = (0..count as u32).collect();
    let full = {
        let pk = Packet::of(&all, &full_lattice, &keep);
        all = pk.particles;
        pk.contacts
    };
    let bx = (&lo, &hi);
    let got = match operations(w, &all, &full, bx, start) {
        Ok(g) => g,
        Err(e) => {
            f.check(false, || format!("{name}: {e}"));
            return;
        }
    };
    check_held(w, name, &all, &full, bx, &got, f);
    let size = w.ranks.size;
    if all.len() <= LOCAL_MAX {
        let on_threads = Local::run(size, |c| {
            operations(c, &all, &full, bx, start).map(|h| h.bytes())
        });
        f.check(on_threads[w.ranks.rank] == Ok(got.bytes()), || {
            format!("{name}: not what the same ranks as threads of one process hold")
        });
    }
    let mut figures = got.sent.to_vec();
    figures.push(got.own.particles.len() as f64);
    figures.push(got.ghosts.len() as f64);
    let per_rank = all_f64(w, &figures);
    if w.ranks.rank == 0 {
        let col = |i: usize| {
            let v: Vec<String> = per_rank.iter().map(|r| format!("{}", r[i])).collect();
            v.join("/")
        };
        println!(
            "{name} ({} particles, {start:?}), {size} rank(s): own {}, ghosts {}; bytes sent to other ranks: cut {}, migrate {}, build {}, refresh {}, sums {}, gather {}",
            all.len(),
            col(6),
            col(7),
            col(0),
            col(1),
            col(2),
            col(3),
            col(4),
            col(5)
        );
    }
}

fn main() -> ExitCode {
    let Some(w) = World::init() else {
        eprintln!("mpi_exchange: MPI could not be started with MPI_THREAD_FUNNELED");
        return ExitCode::FAILURE;
    };
    let mut f = Failures::default();
    check_comm(&w, &mut f);
    let small = [20, 20, 15];
    check_set(&w, "lattice", small, 6000, Start::RoundRobin, &mut f);
    check_set(&w, "lattice", small, 6000, Start::Last, &mut f);
    check_set(&w, "one particle", small, 1, Start::RoundRobin, &mut f);
    check_set(&w, "no particles", small, 0, Start::Last, &mut f);
    check_set(
        &w,
        "large lattice",
        [60, 60, 30],
        108_000,
        Start::RoundRobin,
        &mut f,
    );
    let me = w.ranks;
    for e in &f.0 {
        eprintln!("mpi_exchange: rank {} of {}: {e}", me.rank, me.size);
    }
    if any(&w, !f.0.is_empty()) {
        return ExitCode::FAILURE;
    }
    if me.writes() {
        println!("mpi_exchange: {} rank(s): every check passed", me.size);
    }
    ExitCode::SUCCESS
}
