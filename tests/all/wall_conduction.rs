//! In-plane conduction of tracked walls against closed forms: a fin (held at one end,
//! losing heat through `h_out`) on deliberately irregular triangulations, flat and folded
//! by 90°, converging under refinement; a plate with one edge held against the 1-D
//! transient conduction series; the corner of a box conserving energy while heat crosses
//! its folds; a drum run with λ_wall > 0, in-plane conduction and `h_out` whose stored heat
//! plus the heat given to the outside equals the heat generated.

use crate::common::*;
use std::f64::consts::PI;
use thermogran::heat::limits::link_substeps;
use thermogran::mesh::import::RawMesh;
use thermogran::mesh::wall::{triangle_mean, InPlane, TrackedWall, WallMesh, WallThermal};
use thermogran::sim::Simulation;

/// A deterministic generator in [0, 1) (64-bit LCG, Knuth's constants).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A strip `[0, l] × [0, w]` of `nx × ny` quads, each split along a random diagonal, the
/// vertices moved by up to ±30 % of the spacing (the boundary ones only along their
/// boundary; the column `fold` not along x, so a fold there stays straight), then mapped
/// by `place` from the plane (x = arc length along the strip) into space.
fn irregular_strip(
    l: f64,
    w: f64,
    nx: usize,
    ny: usize,
    fold: Option<usize>,
    place: impl Fn(f64, f64) -> [f64; 3],
) -> RawMesh {
    let mut rng = Lcg(0x5eed + nx as u64);
    let (dx, dy) = (l / nx as f64, w / ny as f64);
    let mut vertices = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let mut x = i as f64 * dx;
            let mut y = j as f64 * dy;
            if i > 0 && i < nx && Some(i) != fold {
                x += 0.6 * (rng.next() - 0.5) * dx;
            }
            if j > 0 && j < ny {
                y += 0.6 * (rng.next() - 0.5) * dy;
            }
            vertices.push(place(x, y));
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut triangles = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rng.next() < 0.5 {
                triangles.push([a, b, c]);
                triangles.push([a, c, d]);
            } else {
                triangles.push([a, b, d]);
                triangles.push([b, c, d]);
            }
        }
    }
    RawMesh {
        vertices,
        triangles,
    }
}

/// A tracked wall with in-plane conduction: `rho_c_t` = ρ c · thickness (J/(m² K)),
/// `lambda_t` = λ · thickness (W/K), `h_out` to `t_out`, everything at `t0`.
fn tracked(
    raw: &RawMesh,
    rho_c_t: f64,
    lambda_t: f64,
    h_out: f64,
    t0: f64,
    t_out: f64,
) -> WallMesh {
    let mut m = WallMesh::new("w".into(), 0, raw, 1.0, Default::default()).unwrap();
    let capacity: Vec<f64> = m.topo.area.iter().map(|a| rho_c_t * a).collect();
    let outside: Vec<f64> = if h_out > 0.0 {
        m.topo.area.iter().map(|a| h_out * a).collect()
    } else {
        Vec::new()
    };
    let ip = InPlane::build(&m.ref_vertices, &m.triangles, &capacity, &outside, lambda_t);
    let (nv, nt) = (ip.capacity.len(), m.triangle_count());
    m.thermal = Some(WallThermal {
        temperature: vec![t0; nt],
        heat_received: vec![[0.0; 3]; nt],
        conduction: vec![0.0; nt],
        step_in: vec![0.0; nt],
        since_frame: vec![0.0; nt],
        tracked: Some(TrackedWall {
            capacity,
            outside,
            t_out,
            substeps: 1,
            in_plane: Some(ip),
        }),
        vertex_temperature: vec![t0; nv],
        outside_heat: 0.0,
        non_finite: None,
    });
    m
}

/// Sub-steps of the wall for steps of `dt` (the wall's own limit).
fn set_substeps(m: &mut WallMesh, dt: f64) -> u32 {
    let tr = m.thermal.as_ref().unwrap().tracked.as_ref().unwrap();
    let k = link_substeps(m, tr, dt).0;
    m.thermal
        .as_mut()
        .unwrap()
        .tracked
        .as_mut()
        .unwrap()
        .substeps = k;
    k
}

/// Hold the vertices of `at_edge` at `t`: they become a reservoir (a heat capacity 1e15
/// times the wall's), the triangles' means follow.
fn hold_edge(m: &mut WallMesh, at_edge: &[bool], t: f64) {
    let th = m.thermal.as_mut().unwrap();
    let ip = th.tracked.as_mut().unwrap().in_plane.as_mut().unwrap();
    let total: f64 = ip.capacity.iter().sum();
    for (v, &e) in at_edge.iter().enumerate() {
        if e {
            th.vertex_temperature[v] = t;
            ip.capacity[v] = 1e15 * total;
        }
    }
    for (tt, tri) in th.temperature.iter_mut().zip(&m.triangles) {
        *tt = triangle_mean(&th.vertex_temperature, tri);
    }
}

/// Σ C T of the triangles (J).
fn energy(m: &WallMesh) -> f64 {
    let th = m.thermal.as_ref().unwrap();
    let tr = th.tracked.as_ref().unwrap();
    tr.capacity
        .iter()
        .zip(&th.temperature)
        .map(|(c, t)| c * t)
        .sum()
}

/// Steady fin of length `l` and width `w` (λ t = 1 W/K, m L = 2), held at θ0 = 1 K above
/// `T_out` at x = 0, insulated elsewhere: `θ(x) = θ0 cosh(m (L − x)) / cosh(m L)`,
/// `m = sqrt(h_out / (λ t))` (Incropera & DeWitt, *Fundamentals of Heat and Mass
/// Transfer*, the fin with an adiabatic tip). Returns the largest error of the triangles'
/// temperatures against θ at their centroids' arc length, over θ0, and the relative error
/// of the heat given to the outside against `λ t w m θ0 tanh(m L)`.
fn fin(nx: usize, folded: bool) -> (f64, f64) {
    let (l, w, lt) = (1.0, 0.2, 1.0);
    let mm = 2.0 / l;
    let h = mm * mm * lt;
    let ny = (nx / 5).max(2);
    let half = l / 2.0;
    let place = |x: f64, y: f64| {
        if folded && x > half {
            [half, y, x - half]
        } else {
            [x, y, 0.0]
        }
    };
    let raw = irregular_strip(l, w, nx, ny, Some(nx / 2), place);
    // arc length of each vertex (the map from the plane is an isometry)
    let arc: Vec<f64> = raw
        .vertices
        .iter()
        .map(|p| {
            if folded && p[2] > 0.0 {
                half + p[2]
            } else {
                p[0]
            }
        })
        .collect();
    let at_edge: Vec<bool> = arc.iter().map(|&x| x == 0.0).collect();
    let mut m = tracked(&raw, 1.0, lt, h, 0.0, 0.0);
    hold_edge(&mut m, &at_edge, 1.0);
    let dt = 1e-3;
    set_substeps(&mut m, dt);
    // relaxation time of the slowest mode ρ c t / (h + λ t (π / 2L)²) < 0.16 s: 5 s is
    // more than 30 of them
    for _ in 0..5000 {
        m.update_temperature(dt);
    }
    let exact = |x: f64| (mm * (l - x)).cosh() / (mm * l).cosh();
    let th = m.thermal.as_ref().unwrap();
    let mut worst: f64 = 0.0;
    for (t, tri) in th.temperature.iter().zip(&m.triangles) {
        let x = tri.iter().map(|&v| arc[v as usize]).sum::<f64>() / 3.0;
        worst = worst.max((t - exact(x)).abs());
    }
    // the heat the fin gives to the outside per unit time, from its nodes
    let ip = th.tracked.as_ref().unwrap().in_plane.as_ref().unwrap();
    let q: f64 = ip
        .outside
        .iter()
        .zip(&th.vertex_temperature)
        .map(|(g, t)| g * t)
        .sum();
    let q_exact = lt * w * mm * (mm * l).tanh();
    (worst, (q - q_exact).abs() / q_exact)
}

#[test]
fn fin_on_irregular_triangles_converges_to_the_closed_form() {
    for folded in [false, true] {
        let mut last = f64::INFINITY;
        for nx in [10, 20, 40] {
            let (e, eq) = fin(nx, folded);
            eprintln!(
                "fin{}: {nx} × {} quads, irregular: worst |T − θ| / θ0 = {e:.3e}, heat out {eq:.3e} relative",
                if folded { " folded by 90°" } else { "" },
                (nx / 5).max(2)
            );
            assert!(e < 0.6 * last, "no convergence: {e:e} after {last:e}");
            last = e;
            if nx == 40 {
                assert!(e < 0.01 && eq < 0.01, "finest: {e:e}, heat {eq:e}");
            }
        }
    }
}

/// A plate `[0, 1] × [0, 0.5]` (α = λ / (ρ c) = 1 m²/s) at θ = 0, its edge x = 0 held at
/// θ = 1 from t = 0, the other edges insulated: the 1-D series
/// `θ = 1 − Σ 4 / ((2n+1) π) sin(k_n x) exp(−k_n² α t)`, `k_n = (2n+1) π / (2L)` (Carslaw &
/// Jaeger, *Conduction of Heat in Solids*, §3.3). Largest error of the triangles at
/// t = 0.1 s, over the held step.
fn held_edge(nx: usize) -> f64 {
    let (l, w) = (1.0, 0.5);
    let raw = irregular_strip(l, w, nx, nx / 2, None, |x, y| [x, y, 0.0]);
    let at_edge: Vec<bool> = raw.vertices.iter().map(|p| p[0] == 0.0).collect();
    let mut m = tracked(&raw, 1.0, 1.0, 0.0, 0.0, 0.0);
    hold_edge(&mut m, &at_edge, 1.0);
    let dt = 1e-4;
    let k = set_substeps(&mut m, dt);
    let steps = 1000;
    for _ in 0..steps {
        m.update_temperature(dt);
    }
    let t = steps as f64 * dt;
    let exact = |x: f64| {
        1.0 - (0..200)
            .map(|n| {
                let kn = (2 * n + 1) as f64 * PI / (2.0 * l);
                4.0 / ((2 * n + 1) as f64 * PI) * (kn * x).sin() * (-kn * kn * t).exp()
            })
            .sum::<f64>()
    };
    let th = m.thermal.as_ref().unwrap();
    let worst = th
        .temperature
        .iter()
        .zip(&m.triangles)
        .map(|(tt, tri)| {
            let x = tri
                .iter()
                .map(|&v| m.ref_vertices[v as usize].x)
                .sum::<f64>()
                / 3.0;
            (tt - exact(x)).abs()
        })
        .fold(0.0, f64::max);
    eprintln!(
        "held edge: {nx} × {} quads, {k} sub-steps per step: worst error at t = {t} s: {worst:.3e}",
        nx / 2
    );
    worst
}

#[test]
fn plate_with_a_held_edge_follows_the_one_dimensional_solution() {
    let coarse = held_edge(20);
    let fine = held_edge(40);
    assert!(fine < 0.01, "{fine:e}");
    assert!(fine < 0.6 * coarse, "no convergence: {coarse:e} → {fine:e}");
}

/// An open box (floor and four sides, 10 × 10 quads each): heat put into a floor
/// triangle at a corner for 100 steps spreads up the walls, across the folds; the
/// energy Σ C T stays the initial plus what was put in to 1e-12, and the box ends at the
/// uniform temperature that energy gives.
#[test]
fn box_corner_conserves_energy_across_its_folds() {
    let raw = thermogran::mesh::generate::box_open_top([0.0; 3], [0.1, 0.1, 0.1], 10);
    let mut m = tracked(&raw, 1.0, 1.0, 0.0, 300.0, 0.0);
    let dt = 1e-5;
    let k = set_substeps(&mut m, dt);
    let e0 = energy(&m);
    // the floor triangle nearest the corner (0, 0, 0)
    let hot = (0..m.triangle_count())
        .filter(|&t| m.topo.centroid[t].z == 0.0)
        .min_by(|&a, &b| {
            m.topo.centroid[a]
                .norm()
                .total_cmp(&m.topo.centroid[b].norm())
        })
        .unwrap();
    let q = 1e-4;
    let mut put = 0.0;
    let mut worst: f64 = 0.0;
    for step in 0..20000 {
        if step < 100 {
            m.thermal.as_mut().unwrap().step_in[hot] += q;
            put += q;
        }
        m.update_temperature(dt);
        let drift = (energy(&m) - e0 - put).abs() / e0;
        worst = worst.max(drift);
    }
    let th = m.thermal.as_ref().unwrap();
    let side = |t: usize| m.topo.centroid[t].z > 0.0;
    let t_side = (0..m.triangle_count())
        .filter(|&t| side(t))
        .map(|t| th.temperature[t])
        .fold(f64::MIN, f64::max);
    let c_total: f64 = th.tracked.as_ref().unwrap().capacity.iter().sum();
    let uniform = 300.0 + put / c_total;
    let spread = th
        .temperature
        .iter()
        .map(|t| (t - uniform).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "box corner: {k} sub-steps per step, energy drift {worst:.3e} relative, hottest side triangle {t_side:.9} K, largest deviation from the uniform {uniform:.9} K: {spread:.3e} K"
    );
    assert!(worst < 1e-12, "{worst:e}");
    assert!(
        t_side > 300.0 + 0.5 * (uniform - 300.0),
        "heat crossed the folds"
    );
    assert!(spread < 1e-3 * (uniform - 300.0), "{spread:e}");
}

/// The drum of `cases/drum_short.toml` with its tracked lining conducting in-plane
/// (λ_wall > 0) and losing heat through h_out: the heat stored in the particles and the
/// lining plus the heat given to the outside equals the heat generated. The exchange is
/// conservative exactly; what is left is the rounding of the temperatures themselves:
/// every vertex of the lining (Σ C ≈ 1e3 J/K) is updated every step at ≈ 293 K, where a
/// temperature's last bit is 5.7e-14 K, so over 20000 steps the budget closes to ≈ 1e-7
/// relative of the 0.2 J generated, not to 1e-9 as for walls without links.
#[test]
fn drum_with_in_plane_conduction_and_h_out_keeps_its_energy_budget() {
    let text = edited_case(
        "drum_short",
        &[(
            "heat_transfer",
            "heat_transfer = { thickness = 0.003, in_plane_conduction = true, h_out = 50.0, t_out = 293.15 }",
        )],
    );
    let dir = scratch("wall-conduction-drum");
    let mut sim = sim_in(&dir, &text);
    let th = sim.particles().thermal.as_ref().unwrap();
    let stored = |s: &Simulation| -> f64 {
        let th = s.particles().thermal.as_ref().unwrap();
        let mut e: f64 = th
            .capacity
            .iter()
            .zip(&th.temperature)
            .map(|(c, t)| c * (t - 293.15))
            .sum();
        for m in s.meshes() {
            let wt = m.thermal.as_ref().unwrap();
            let tr = wt.tracked.as_ref().expect("the lining is tracked");
            assert!(tr.in_plane.is_some());
            e += tr
                .capacity
                .iter()
                .zip(&wt.temperature)
                .map(|(c, t)| c * (t - 293.15))
                .sum::<f64>();
            e += wt.outside_heat;
        }
        e
    };
    assert!(th.capacity.len() > 10);
    let e0 = stored(&sim);
    sim.run_steps(20000).unwrap();
    let generated = sim.tally().generated();
    let e = stored(&sim) - e0;
    let wt = sim.meshes()[0].thermal.as_ref().unwrap();
    eprintln!(
        "drum: generated {generated:.9e} J, stored + outside {e:.9e} J (outside {:.3e} J)",
        wt.outside_heat
    );
    assert!(generated > 0.0 && wt.outside_heat != 0.0);
    assert!(
        (e - generated).abs() <= 1e-6 * generated,
        "{e:e} vs {generated:e}"
    );
}
