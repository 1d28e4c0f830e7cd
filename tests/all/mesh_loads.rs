//! Loads on meshes against independent expectations: a bed at rest on a floor pushes it
//! with its weight (the force status quantity and the sum of the per-triangle normal loads
//! of the frame); the pressure map shows the load where the bed lies and none elsewhere;
//! the work a drum's drive puts in over a revolution is the heat generated plus the change
//! of mechanical energy.

use crate::common::*;
use std::f64::consts::PI;
use std::path::Path;
use thermogran::mesh::import::{write_binary_stl, RawMesh};
use thermogran::sim::Simulation;

const G: f64 = 9.81;
const GLASS_RHO: f64 = 2500.0;

/// Four vertical walls, no floor: the sides of the box `min`..`max`.
fn side_walls(min: [f64; 3], max: [f64; 3]) -> RawMesh {
    let [x0, y0, z0] = min;
    let [x1, y1, z1] = max;
    let corners = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    let mut vertices = Vec::new();
    for z in [z0, z1] {
        for [x, y] in corners {
            vertices.push([x, y, z]);
        }
    }
    let mut triangles = Vec::new();
    for k in 0..4u32 {
        let k1 = (k + 1) % 4;
        triangles.push([k, k1, k1 + 4]);
        triangles.push([k, k1 + 4, k + 4]);
    }
    RawMesh {
        vertices,
        triangles,
    }
}

fn glass() -> String {
    material("glass", 1e7, 0.3, GLASS_RHO)
}

/// 200 glass spheres settled for `end` s in a frictionless-walled pen over the half x < 0
/// of a steel floor plate [−0.03, 0.03]² (12 × 12 squares); status and frames as asked.
fn bed_case(dir: &Path, end: f64, every: f64) -> String {
    let floor = thermogran::mesh::generate::flat_plate(0.06, 12);
    write_binary_stl(&dir.join("floor.stl"), &floor, "floor").unwrap();
    let pen = side_walls([-0.03, -0.015, 0.0], [0.0, 0.015, 0.04]);
    write_binary_stl(&dir.join("pen.stl"), &pen, "pen").unwrap();
    format!(
        "version = 1\n[simulation]\nend_time = {end}\ntimestep = \"auto\"\ngravity = [0.0, 0.0, -{G}]\n\
         domain = {{ min = [-0.1, -0.1, -0.05], max = [0.1, 0.1, 0.1] }}\n\
         {m1}{m2}{m3}{i1}{i2}{i3}\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\n\
         [[mesh]]\nid = \"floor\"\nfile = \"floor.stl\"\nmaterial = \"steel\"\n\
         [[mesh]]\nid = \"pen\"\nfile = \"pen.stl\"\nmaterial = \"ice\"\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.027, -0.012, 0.003], max = [-0.003, 0.012, 0.03] }} }}\ncount = 200\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 3\n\
         [output]\nevery = {every}\nstatus_every = {every}\n\
         status = [\"time\", \"kinetic_energy\", \"mesh:floor:force_x\", \"mesh:floor:force_y\", \"mesh:floor:force_z\", \"mesh:pen:force_z\"]\n",
        m1 = glass(),
        m2 = material("steel", 2e8, 0.3, 7800.0),
        m3 = material("ice", 2e8, 0.3, 900.0),
        i1 = interaction("glass", "glass", 0.3, 0.5),
        i2 = interaction("glass", "steel", 0.3, 0.5),
        i3 = interaction("glass", "ice", 0.3, 0.0),
    )
}

fn last(series: &[thermogran::output::StatusSeries], name: &str) -> f64 {
    let s = series
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("no status series {name}"));
    *s.values.last().unwrap()
}

/// A settled bed pushes the floor down with its weight m g: `mesh:floor:force_z` = −W and
/// the triangles' normal loads of the last frame add up to W, each within 0.5 %; the
/// frictionless pen carries none of it; the floor under the empty half x > 0 has no load,
/// and the pressure map shows it (the colour of zero there, of load under the bed).
#[test]
fn settled_bed_pushes_the_floor_with_its_weight_and_the_pressure_map_shows_where() {
    let dir = scratch("mesh-loads-bed");
    let text = bed_case(&dir, 0.5, 0.05);
    let (scene, sum) = run_text(&dir, &text, false, false);
    assert_eq!(sum.removed, 0);
    // the weight from the radii and the density (not the code's masses)
    let w: f64 = scene
        .particles
        .radius
        .iter()
        .map(|r| GLASS_RHO * 4.0 / 3.0 * PI * r.powi(3) * G)
        .sum();
    let h5 = dir.join("out/result.h5");
    floor_carries_the_weight(&h5, w);
    let floor = Floor::read(&h5);
    floor.loaded_only_under_the_pen();
    floor.mean_pressure_under_the_pen_is(w / (0.03 * 0.03));
    floor.map_shows_the_load_under_the_bed(&dir.join("pressure.png"));
}

/// The floor's force along z, and the sum of its triangles' loads, are the bed's weight `w`
/// within 0.5 %; the frictionless pen carries none of it.
fn floor_carries_the_weight(h5: &Path, w: f64) {
    let st = thermogran::output::read_status(h5).unwrap();
    let fz = last(&st, "mesh:floor:force_z");
    let pen = last(&st, "mesh:pen:force_z");
    let (_, _, load) =
        thermogran::output::read_wall_frame(h5, "floor", "normal_load", None).unwrap();
    let total: f64 = load.iter().sum();
    eprintln!(
        "bed: W = {w:.6e} N; floor force_z {fz:.6e} ({:+.3e} of W), Σ triangle loads {total:.6e} ({:+.3e}), pen force_z {pen:.3e}, force_x {:.3e}, force_y {:.3e}, KE {:.3e} J",
        (-fz - w) / w,
        (total - w) / w,
        last(&st, "mesh:floor:force_x"),
        last(&st, "mesh:floor:force_y"),
        last(&st, "kinetic_energy"),
    );
    assert!((-fz - w).abs() <= 0.005 * w, "force_z {fz} vs −W = {}", -w);
    assert!((total - w).abs() <= 0.005 * w, "Σ loads {total} vs W = {w}");
    assert!(
        pen.abs() <= 1e-9 * w,
        "the frictionless pen carries {pen} N"
    );
}

/// The floor's last frame as written: its triangles with their loads and pressures.
struct Floor {
    time: f64,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[u32; 3]>,
    load: Vec<f64>,
    pressure: Vec<f64>,
}

impl Floor {
    fn read(h5: &Path) -> Floor {
        let info = thermogran::output::read_wall_info(h5, "floor").unwrap();
        let (_, _, load) =
            thermogran::output::read_wall_frame(h5, "floor", "normal_load", None).unwrap();
        let (time, vertices, pressure) =
            thermogran::output::read_wall_frame(h5, "floor", "pressure", None).unwrap();
        Floor {
            time,
            vertices,
            triangles: info.triangles,
            load,
            pressure,
        }
    }

    /// Coordinate `a` of the centre of triangle `t`.
    fn centre(&self, t: &[u32; 3], a: usize) -> f64 {
        t.iter().map(|&k| self.vertices[k as usize][a]).sum::<f64>() / 3.0
    }

    /// Whether triangle `t` lies under the pen (x < 0, |y| < 15 mm).
    fn in_pen(&self, t: &[u32; 3]) -> bool {
        self.centre(t, 0) < 0.0 && self.centre(t, 1).abs() < 0.015
    }

    /// No triangle outside the pen carries a load.
    fn loaded_only_under_the_pen(&self) {
        for (t, l) in self.triangles.iter().zip(&self.load) {
            if !self.in_pen(t) {
                assert_eq!(
                    *l,
                    0.0,
                    "a triangle at {:?} outside the pen",
                    (self.centre(t, 0), self.centre(t, 1))
                );
            }
        }
    }

    /// The mean pressure under the pen (6 × 6 squares of equal area) is `expected` (the
    /// weight over its floor area) within 1 %.
    fn mean_pressure_under_the_pen_is(&self, expected: f64) {
        let under: Vec<f64> = self
            .pressure
            .iter()
            .zip(&self.triangles)
            .filter(|(_, t)| self.in_pen(t))
            .map(|(p, _)| *p)
            .collect();
        assert_eq!(under.len(), 72);
        let under = under.iter().sum::<f64>() / 72.0;
        assert!(
            (under - expected).abs() <= 0.01 * expected,
            "mean pressure under the pen {under} Pa, W / A = {expected} Pa"
        );
    }

    /// The pressure map (top view) at `png`: zero's colour beside the pen, load's under
    /// the bed at two thirds of the points or more (a few triangles under the bed carry no
    /// sphere).
    fn map_shows_the_load_under_the_bed(&self, png: &Path) {
        let p_max = self.pressure.iter().cloned().fold(0.0, f64::max);
        let mut req = crate::map_png::request(
            &self.vertices,
            &self.triangles,
            &self.pressure,
            thermogran::post::map::View::Orthographic {
                normal: [0.0, 0.0, 1.0],
            },
        );
        req.quantity = "pressure";
        req.units = thermogran::output::wall_quantity_unit("pressure");
        req.mesh_id = "floor";
        req.time = self.time;
        let m = thermogran::post::map::render_map(&req, png).unwrap();
        assert_eq!((m.min, m.max), (0.0, p_max));
        let img = image::open(png).unwrap().to_rgb8();
        let colour_at = |x: f64, y: f64| {
            let (px, py) = crate::map_png::pixel_at(&m, [x, y, 0.0]);
            crate::map_png::pixel(&img, (px, py))
        };
        let (lo, hi) = m.bar_range;
        let zero_at = (0.0 - lo) / (hi - lo);
        let zero = thermogran::post::map::colormap(zero_at);
        let (mut loaded, mut n) = (0, 0);
        for i in 0..12 {
            for j in 0..12 {
                let (x, y) = (0.0025 + 0.0025 * i as f64, -0.0135 + 0.0025 * j as f64);
                let c = colour_at(x, y);
                assert!(
                    crate::map_png::close(c, zero, 3),
                    "({x}, {y}) beside the pen: {c:?}, zero is {zero:?}"
                );
                let c = colour_at(-x, y);
                n += 1;
                if crate::map_png::colour_index(c) > zero_at + 0.005 {
                    loaded += 1;
                }
            }
        }
        assert!(
            loaded * 3 >= n * 2,
            "only {loaded} of {n} points under the bed show a load"
        );
    }
}

/// A drum of radius 40 mm turning once (2π rad/s for 1 s) with 150 glass spheres, every
/// heating mode on: ∫ power dt of the drive (the status quantity sampled every step, the
/// rectangle rule) = heat generated + Δ(kinetic + potential + elastic) − stiffness work,
/// within 1 % of the work; and P = −ω τ at every step.
#[test]
fn drum_drive_work_over_a_revolution_is_heat_plus_mechanical_energy() {
    let dir = scratch("mesh-loads-drum");
    let drum = thermogran::mesh::generate::drum(0.04, 0.02, 48, 2);
    write_binary_stl(&dir.join("drum.stl"), &drum, "drum").unwrap();
    let omega = 2.0 * PI;
    let text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = \"auto\"\ngravity = [0.0, 0.0, -{G}]\n\
         domain = {{ min = [-0.05, -0.02, -0.05], max = [0.05, 0.02, 0.05] }}\n\
         {m1}{m2}{i1}{i2}\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n\
         [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [[mesh]]\nid = \"drum\"\nfile = \"drum.stl\"\nmaterial = \"steel\"\n\
         motion = {{ rotation = {{ axis = [0.0, 1.0, 0.0], origin = [0.0, 0.0, 0.0], angular_velocity = {omega} }} }}\n\
         [[insertion]]\nregion = {{ box = {{ min = [-0.025, -0.007, -0.03], max = [0.025, 0.007, 0.0] }} }}\ncount = 150\nradius = {{ uniform = [0.0018, 0.0022] }}\nmaterial = \"glass\"\nseed = 5\n\
         [output]\nstatus = [\"time\", \"stiffness_work\", \"mesh:drum:power\", \"mesh:drum:torque\"]\n",
        m1 = glass(),
        m2 = material("steel", 2e8, 0.3, 7800.0),
        i1 = interaction("glass", "glass", 0.5, 0.5),
        i2 = interaction("glass", "steel", 0.5, 0.4),
    );
    let mut sim: Simulation = sim_in(&dir, &text);
    assert_eq!(sim.particles().len(), 150);
    let mech = |s: &Simulation| s.kinetic_energy() + s.potential_energy() + s.elastic_energy();
    let e0 = mech(&sim);
    let dt = sim.dt();
    let steps = (1.0 / dt).round() as u64;
    let mut work = 0.0;
    for _ in 0..steps {
        sim.step().unwrap();
        let p = sim.quantity("mesh:drum:power").unwrap();
        let tau = sim.quantity("mesh:drum:torque").unwrap();
        assert!(
            (p + omega * tau).abs() <= 1e-9 * p.abs() + 1e-12,
            "step {}: power {p} W, −ω τ = {} W",
            sim.steps_done(),
            -omega * tau
        );
        work += p * dt;
    }
    assert!(sim.removed().is_empty());
    let heat = sim.tally().generated();
    let de = mech(&sim) - e0;
    // the case asks for `stiffness_work`: it is summed
    assert!(sim.stiffness_work() != 0.0, "stiffness_work is asked for");
    let rhs = heat + de - sim.stiffness_work();
    eprintln!(
        "drum: {steps} steps of {dt:.3e} s; drive work {work:.6e} J; heat {heat:.6e} J, ΔE_mech {de:.6e} J, stiffness work {:.3e} J: residual {:.3e} of the work",
        sim.stiffness_work(),
        (work - rhs) / work
    );
    assert!(work > 0.0 && heat > 0.1 * work, "work {work}, heat {heat}");
    assert!(
        (work - rhs).abs() <= 0.01 * work,
        "drive work {work} J vs heat + ΔE − stiffness work = {rhs} J"
    );
}

/// The loads are summed in particle order: the same bits on 1 and 2 threads.
#[test]
fn mesh_loads_are_bitwise_equal_on_one_and_two_threads() {
    let bits = |threads: usize| {
        let dir = scratch(&format!("mesh-loads-threads-{threads}"));
        let text = bed_case(&dir, 0.5, 0.05);
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut sim = sim_in(&dir, &text);
                sim.run_steps(3000).unwrap();
                let mut b = Vec::new();
                for l in &sim.loads().meshes {
                    b.extend(l.force.iter().map(|x| x.to_bits()));
                    b.push(l.torque.to_bits());
                    b.push(l.power.to_bits());
                    b.extend(l.triangle.iter().map(|x| x.to_bits()));
                }
                assert!(
                    sim.loads().meshes[0].force.z < 0.0,
                    "the bed presses on the floor"
                );
                b
            })
    };
    assert!(
        bits(1) == bits(2),
        "the loads differ between 1 and 2 threads"
    );
}
