//! `hertz/vel_dependent`: the restitution of an impact is the table's `e(v₀)` at the
//! impact speed v₀ kept from the contact's birth, and the normal damping turns
//! `½ m* v₀² (1 − e(v₀)²)` into heat (energy balance of a frictionless head-on impact);
//! at 50 steps per contact the heat is the kinetic energy the impact took within 0.5 %.

use crate::common::*;
use thermogran::mesh::generate::flat_plate;
use thermogran::mesh::import::write_binary_stl;
use thermogran::sim::Simulation;

const TABLE: [[f64; 2]; 3] = [[0.5, 0.9], [1.5, 0.7], [3.0, 0.5]];

/// The table read as the law defines it (linear between rows, held at the ends), written
/// out here independently of the code.
fn e_of(v: f64) -> f64 {
    if v <= TABLE[0][0] {
        return TABLE[0][1];
    }
    for w in TABLE.windows(2) {
        if v <= w[1][0] {
            return w[0][1] + (w[1][1] - w[0][1]) * (v - w[0][0]) / (w[1][0] - w[0][0]);
        }
    }
    TABLE[2][1]
}

/// What an impact gave.
struct Impact {
    /// The rebound ratio.
    e: f64,
    /// The heat generated (J).
    heat: f64,
    /// `½ m* v² (1 − e(v)²)` of the table (J).
    expected: f64,
    /// The kinetic energy lost (J; the contact has ended).
    lost: f64,
    /// The steps in contact.
    steps: usize,
}

/// The run's impact of relative speed `v` (two spheres head on, or a sphere on a plate)
/// until the contact ends, at `spc` steps per Hertz time (the automatic time step).
fn impact(v: f64, wall: bool, spc: f64) -> Impact {
    let r = 0.005;
    let dir = scratch(&format!("vel-dependent-{v}-{wall}-{spc}"));
    write_binary_stl(&dir.join("plate.stl"), &flat_plate(0.05, 4), "plate").unwrap();
    let rows = TABLE.map(|[v, e]| format!("[{v:?}, {e:?}]")).join(", ");
    let model = |s: &str| {
        format!("[{s}]\nnormal = \"hertz/vel_dependent\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"off\" }}\n")
    };
    let mut text = format!(
        "version = 1\n[simulation]\nend_time = 1.0\ntimestep = \"auto\"\nsteps_per_contact = {spc:?}\ngravity = [0.0, 0.0, 0.0]\n\
         domain = {{ min = [-0.5, -0.5, -0.5], max = [0.5, 0.5, 0.5] }}\n{m}{i}cor_lookup = [{rows}]\n{pm}{wm}\
         [enable_heat_transfer]\ninitial_temperature = 293.15\n[enable_surface_heating]\n",
        m = material("m", 1e7, 0.3, 2500.0),
        i = interaction("m", "m", 0.3, 0.0),
        pm = model("particle_contact_model"),
        wm = model("wall_contact_model"),
    );
    let p = |id: u64, x: [f64; 3], u: [f64; 3]| {
        format!(
            "[[particle]]\nid = {id}\nposition = [{:e}, {:e}, {:e}]\nvelocity = [{:e}, {:e}, {:e}]\nradius = {r:e}\nmaterial = \"m\"\n",
            x[0], x[1], x[2], u[0], u[1], u[2]
        )
    };
    let gap = 0.02 * r;
    if wall {
        text += "[[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"m\"\n";
        text += &p(1, [0.0013, 0.0007, r + gap], [0.0, 0.0, -v]);
    } else {
        text += &p(1, [-r - gap, 0.0, 0.0], [0.5 * v, 0.0, 0.0]);
        text += &p(2, [r + gap, 0.0, 0.0], [-0.5 * v, 0.0, 0.0]);
    }
    let mut sim = sim_in(&dir, &text);
    let what = if wall { "wall_contacts" } else { "contacts" };
    let m = sim.particles().mass[0];
    let m_star = if wall { m } else { 0.5 * m };
    let ke0 = sim.kinetic_energy();
    let mut steps = 0;
    for _ in 0..2_000_000 {
        sim.step().unwrap();
        let c = sim.quantity(what).unwrap() > 0.0;
        steps += usize::from(c);
        if steps > 0 && !c {
            break;
        }
    }
    assert!(steps > 0, "no contact");
    Impact {
        e: rebound(&sim, wall) / v,
        heat: sim.tally().generated(),
        expected: 0.5 * m_star * v * v * (1.0 - e_of(v).powi(2)),
        lost: ke0 - sim.kinetic_energy(),
        steps,
    }
}

/// The relative normal speed after the impact (separating, > 0).
fn rebound(sim: &Simulation, wall: bool) -> f64 {
    let p = sim.particles();
    if wall {
        p.v[0].z
    } else {
        let (a, b) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
        p.v[b].x - p.v[a].x
    }
}

#[test]
fn drops_at_several_speeds_rebound_with_the_table_s_restitution_and_heat_its_loss() {
    // 0.3 m/s below the table (held), 1.0 and 2.25 between rows, 4.0 above it
    // at 400 steps per Hertz time, against the table; at 46 (at most 50 steps in contact),
    // the heat against the energy the impact took
    for v in [0.3, 1.0, 2.25, 4.0] {
        for wall in [false, true] {
            let Impact {
                e, heat, expected, ..
            } = impact(v, wall, 400.0);
            let want = e_of(v);
            eprintln!(
                "v = {v} m/s, wall {wall}: e = {e:.5} (table {want:.5}), heat {heat:.6e} J, ½ m* v² (1 − e²) = {expected:.6e} J"
            );
            assert!(
                (e - want).abs() <= 0.01 * want,
                "v = {v}, wall {wall}: e = {e:.5}, table {want:.5}"
            );
            assert!(
                (heat - expected).abs() <= 0.005 * expected,
                "v = {v}, wall {wall}: heat {heat:.6e} J, expected {expected:.6e} J"
            );
            let coarse = impact(v, wall, 46.0);
            let budget = coarse.heat / coarse.lost - 1.0;
            eprintln!(
                "  at {} steps in contact: e = {:.5}, heat/lost − 1 = {budget:.2e}",
                coarse.steps, coarse.e
            );
            assert!(coarse.steps <= 50, "{} steps in contact", coarse.steps);
            assert!(budget.abs() <= 0.005, "v = {v}, wall {wall}: {budget:.2e}");
        }
    }
}
