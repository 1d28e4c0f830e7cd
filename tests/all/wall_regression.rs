//! Wall heating end to end: the short fixed-seed hopper and drum cases
//! (`cases/hopper_short.toml`, `cases/drum_short.toml`) run through the driver, and what
//! they write must satisfy the identities that hold for any run: the heat generated is
//! split between particles and walls, the triangles' shares add up to the walls' share, and
//! in the closed drum (particles and the tracked drum start at 293.15 K) the thermal energy
//! stored, `Σ m c ΔT + Σ C ΔT_triangle`, is the heat generated (conduction only moves it).
//! Values recorded from the code's own output are not compared.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

struct Measured {
    heat_generated: f64,
    heat_to_walls: f64,
    /// Σ over all meshes' triangles of the heating shares received, at the end.
    triangles_end: f64,
    heat_to_particles: f64,
    mean_rise: f64,
    removed: f64,
    /// Of the tracked mesh's last frame: Σ and max of heat_received_total (J), largest
    /// temperature rise (K), fraction of triangles that received heat.
    map_total: f64,
    map_max: f64,
    wall_max_rise: f64,
    heated_fraction: f64,
    /// Σ m c (T − 293.15) of the particles + Σ C (T − 293.15) of the tracked triangles
    /// + what the untracked walls received (J), at the end.
    stored: f64,
}

/// The last status row, by quantity name.
fn last_status(dir: &Path) -> std::collections::HashMap<String, f64> {
    let text = std::fs::read_to_string(dir.join("status.csv")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    let row = rows.last().unwrap();
    names
        .into_iter()
        .map(String::from)
        .zip(row.iter().copied())
        .collect()
}

fn run_case(name: &str, mesh: &str) -> (Measured, std::path::PathBuf) {
    let case = thermogran::case::load_case(Path::new(&format!("cases/{name}.toml"))).unwrap();
    let scene = thermogran::setup::build_scene(case).unwrap();
    let dir = crate::common::scratch(&format!("regression-{name}"));
    let opts = thermogran::driver::RunOptions {
        output: Some(dir.clone()),
        overwrite: true,
        quiet: true,
        restart: false,
    };
    thermogran::driver::run(&scene, &opts, Arc::new(AtomicBool::new(false))).unwrap();
    let s = last_status(&dir);
    let h5 = dir.join(thermogran::output::RESULT_FILE);
    let (_, _, heat) =
        thermogran::output::read_wall_frame(&h5, mesh, "heat_received_total", None).unwrap();
    // the final state (the checkpoint written at the end): all meshes' received heating
    let end = thermogran::output::checkpoint::read(&dir).unwrap().sim;
    let triangles_end: f64 = end
        .walls
        .iter()
        .filter_map(|w| w.thermal.as_ref())
        .flat_map(|t| t.heat_received.iter().flatten())
        .sum();
    let (_, _, temp) = thermogran::output::read_wall_frame(&h5, mesh, "temperature", None).unwrap();
    let t0 = 293.15;
    let th = end.particles.thermal.as_ref().unwrap();
    let mut stored: f64 = th
        .capacity
        .iter()
        .zip(&th.temperature)
        .map(|(c, t)| c * (t - t0))
        .sum();
    for (w, m) in end.walls.iter().zip(&scene.meshes) {
        let wt = w.thermal.as_ref().unwrap();
        stored += match m.thermal.as_ref().and_then(|t| t.tracked.as_ref()) {
            Some(tr) => tr
                .capacity
                .iter()
                .zip(&wt.temperature)
                .map(|(c, t)| c * (t - t0))
                .sum::<f64>(),
            None => {
                wt.conduction.iter().sum::<f64>() + wt.heat_received.iter().flatten().sum::<f64>()
            }
        };
    }
    let m = Measured {
        heat_generated: s["heat_generated"],
        heat_to_walls: s["heat_to_walls"],
        triangles_end,
        heat_to_particles: s["heat_to_particles"],
        mean_rise: s["mean_temperature"] - 293.15,
        removed: s["removed"],
        map_total: heat.iter().sum(),
        map_max: heat.iter().cloned().fold(0.0, f64::max),
        wall_max_rise: temp.iter().cloned().fold(f64::MIN, f64::max) - 293.15,
        heated_fraction: heat.iter().filter(|&&e| e > 0.0).count() as f64 / heat.len() as f64,
        stored,
    };
    println!(
        "measured {name}: heat_generated {:.6e} J, heat_to_walls {:.6e} J, mean rise {:.6e} K, removed {}, map total {:.6e} J, map max {:.6e} J, wall max rise {:.6e} K, heated fraction {:.4}, stored {:.6e} J",
        m.heat_generated, m.heat_to_walls, m.mean_rise, m.removed, m.map_total, m.map_max, m.wall_max_rise, m.heated_fraction, m.stored
    );
    (m, dir)
}

/// Identities that hold for any run: the heat generated is split between particles and
/// walls; the heating shares the triangles of all meshes received add up to the walls'
/// share.
fn check_identities(m: &Measured) {
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    assert!(
        rel(m.heat_to_particles + m.heat_to_walls, m.heat_generated) < 1e-9,
        "particles + walls = generated"
    );
    assert!(
        rel(m.triangles_end, m.heat_to_walls) < 1e-9,
        "Σ triangles {} = walls' share {}",
        m.triangles_end,
        m.heat_to_walls
    );
    assert!(m.map_total <= m.triangles_end * (1.0 + 1e-12));
    assert!(m.heat_generated > 0.0 && m.map_max > 0.0 && m.wall_max_rise > 0.0);
}

fn within(name: &str, got: f64, want: f64, tol: f64) {
    let r = (got - want).abs() / want.abs();
    assert!(
        r <= tol,
        "{name}: {got:.9e} vs {want:.9e} ({r:.3e} off, tolerance {tol:e})"
    );
}

#[test]
fn drum_short_stores_all_the_heat_generated() {
    let (m, dir) = run_case("drum_short", "drum");
    check_identities(&m);
    assert_eq!(m.removed, 0.0, "nothing leaves a closed drum");
    // closed: the heat generated is all stored (the drum is the only mesh, tracked)
    within("stored thermal energy", m.stored, m.heat_generated, 1e-9);
    assert!(m.mean_rise > 0.0 && m.heated_fraction > 0.0 && m.heated_fraction <= 1.0);
    // the map of this run: requested size, the hottest triangle in the top colour of the bar
    let h5 = dir.join(thermogran::output::RESULT_FILE);
    let info = thermogran::output::read_wall_info(&h5, "drum").unwrap();
    let (time, vertices, values) =
        thermogran::output::read_wall_frame(&h5, "drum", "heat_received_total", None).unwrap();
    let png = dir.join("map.png");
    let req = thermogran::post::map::MapRequest {
        vertices: &vertices,
        triangles: &info.triangles,
        values: &values,
        quantity: "heat_received_total",
        units: thermogran::output::wall_quantity_unit("heat_received_total"),
        mesh_id: "drum",
        time,
        view: thermogran::post::map::View::Auto,
        width: 900,
        height: 600,
        range: None,
    };
    let mi = thermogran::post::map::render_map(&req, &png).unwrap();
    let img = image::open(&png).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (900, 600));
    assert_eq!(mi.max, m.map_max);
    // the unrolled view draws the lining, not the end caps (normals along the axis y)
    let lining = |k: usize| {
        let [a, b, c] = info.triangles[k].map(|v| nalgebra::Vector3::from(vertices[v as usize]));
        (b - a).cross(&(c - a)).normalize().y.abs() < 0.5
    };
    let hottest = (0..values.len())
        .filter(|&k| lining(k))
        .max_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap();
    let c = crate::map_png::centroid(&vertices, &info.triangles[hottest]);
    let colour = crate::map_png::pixel(&img, crate::map_png::pixel_at(&mi, c));
    let t = crate::map_png::colour_index(colour);
    let want = mi.value_to_t(values[hottest]);
    assert!(
        (t - want).abs() < 0.03,
        "the hottest lining triangle is drawn at {t:.3} of the bar, its value is at {want:.3}"
    );
}

#[test]
fn hopper_short_wall_heating_adds_up() {
    let (m, _) = run_case("hopper_short", "hopper");
    // the gate (untracked, removed at 0.12 s) also received heat: the hopper's map holds
    // part of the walls' share
    check_identities(&m);
    assert!(
        m.removed > 0.0 && m.mean_rise > 0.0,
        "the hopper discharges and heats"
    );
}
