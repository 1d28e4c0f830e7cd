//! Status quantities of what leaves and what the walls receive: `removed_mass`,
//! `mass_flow_rate` (over the last status interval) and `mesh:<id>:heat`.

fn run_case(name: &str, text: &str) -> (std::path::PathBuf, thermogran::setup::Scene) {
    let dir = crate::common::scratch(name);
    let (scene, _) = crate::common::run_text(&dir, text, false, false);
    (dir.join("out"), scene)
}

/// Columns of a CSV file by header name.
fn columns(path: &std::path::Path) -> std::collections::HashMap<String, Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: std::collections::HashMap<String, Vec<f64>> =
        names.iter().map(|n| (n.clone(), Vec::new())).collect();
    for l in lines {
        for (n, v) in names.iter().zip(l.split(',')) {
            cols.get_mut(n).unwrap().push(v.trim().parse().unwrap());
        }
    }
    cols
}

const DENSITY: f64 = 2500.0;
const G: f64 = 9.81;
const FLOOR: f64 = -0.1;

/// Twenty spheres of different sizes dropped from rest at different heights, far enough
/// apart never to touch, fall out through the domain's floor one after the other.
fn falling_column() -> String {
    let mut t = format!(
        "version = 1\n[simulation]\nend_time = 0.3\ngravity = [0.0, 0.0, -{G}]\n\
         domain = {{ min = [-0.5, -0.5, {FLOOR}], max = [0.5, 0.5, 0.5] }}\n\
         [[material]]\nname = \"glass\"\nyoungsModulus = 5.0e6\npoissonsRatio = 0.3\n\
         density = {DENSITY}\n\
         [[interaction]]\nmaterials = [\"glass\", \"glass\"]\ncoefficientRestitution = 0.5\n\
         coefficientFriction = 0.5\n"
    );
    for k in 0..20 {
        t.push_str(&format!(
            "[[particle]]\nposition = [{}, 0.0, {}]\nradius = {}\nmaterial = \"glass\"\n",
            -0.4 + 0.04 * k as f64,
            0.01 * k as f64,
            0.002 + 0.0001 * k as f64
        ));
    }
    t.push_str(
        "[output]\nstatus_every = 0.01\nstatus = [\"time\", \"removed\", \"removed_mass\", \"mass_flow_rate\"]\n",
    );
    t
}

#[test]
fn removed_mass_is_the_sum_of_the_removed_masses_and_the_rate_integrates_to_it() {
    let (out, scene) = run_case("mass-flow", &falling_column());
    let dt = scene.dt;
    let status = columns(&out.join("status.csv"));
    let removed = columns(&out.join("removed.csv"));
    assert_eq!(removed["id"].len(), 20, "every sphere has left by 0.3 s");
    // each left when its free fall reached the floor: t = sqrt(2 (z0 - floor) / g)
    let mut expected_mass = 0.0;
    for (i, &id) in removed["id"].iter().enumerate() {
        let k = id as usize - 1;
        let (z0, r) = (0.01 * k as f64, 0.002 + 0.0001 * k as f64);
        let t_out = (2.0 * (z0 - FLOOR) / G).sqrt();
        assert!(
            (removed["time"][i] - t_out).abs() <= 2.0 * dt,
            "sphere {id} left at {} s, free fall says {t_out} s",
            removed["time"][i]
        );
        let m = DENSITY * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        // (the CSV files hold 11 significant digits)
        assert!(
            (removed["mass"][i] - m).abs() <= 1e-10 * m,
            "removed.csv mass of {id}"
        );
        expected_mass += m;
    }
    let (time, mass, rate) = (
        &status["time"],
        &status["removed_mass"],
        &status["mass_flow_rate"],
    );
    let last = *mass.last().unwrap();
    assert!(
        (last - expected_mass).abs() <= 1e-10 * expected_mass,
        "removed_mass {last} kg, the spheres' masses add up to {expected_mass} kg"
    );
    // the rate over each status interval, integrated, is the removed mass at every row
    assert_eq!(rate[0], 0.0);
    let mut integral = 0.0;
    for i in 1..time.len() {
        integral += rate[i] * (time[i] - time[i - 1]);
        assert!(
            (integral - mass[i]).abs() <= 1e-9 * expected_mass,
            "row {i}: ∫ rate dt = {integral} kg, removed_mass = {} kg",
            mass[i]
        );
        assert!(rate[i] >= 0.0);
    }
    // and the flow happened where free fall puts it (0.143 s to 0.243 s): no rate before
    let first_out = (2.0 * (0.0 - FLOOR) / G).sqrt();
    for i in 0..time.len() {
        if time[i] < first_out - 0.01 {
            assert_eq!(rate[i], 0.0, "flow at t = {} s", time[i]);
        }
    }
}

/// `mesh:<id>:heat` splits the walls' received heat per mesh: the two add up to
/// `wall_heat`, both are heated by the bed landing on them, and the gate's stops growing
/// once it is removed.
#[test]
fn mesh_heat_splits_the_wall_heat_per_mesh() {
    let text = crate::common::edited_case(
        "hopper_short",
        &[
            ("end_time", "end_time = 0.2"),
            ("count", "count = 200"),
            ("remove_at", "remove_at = 0.16"),
            ("probes", "probes = [1]"),
        ],
    );
    let text = text.replace(
        "status = [\n",
        "status = [\"mesh:hopper:heat\", \"mesh:gate:heat\",\n",
    );
    let (out, _) = run_case("mesh-heat", &text);
    let s = columns(&out.join("status.csv"));
    let (h, g, w, t) = (
        &s["mesh:hopper:heat"],
        &s["mesh:gate:heat"],
        &s["wall_heat"],
        &s["time"],
    );
    for i in 0..t.len() {
        assert!(
            (h[i] + g[i] - w[i]).abs() <= 1e-10 * w[i].abs().max(1e-30),
            "t = {}: {} + {} J, wall_heat {} J",
            t[i],
            h[i],
            g[i],
            w[i]
        );
    }
    let n = t.len() - 1;
    assert!(
        h[n] > 0.0 && g[n] > 0.0,
        "hopper {} J, gate {} J",
        h[n],
        g[n]
    );
    let removed = t.iter().position(|&x| x > 0.1601).unwrap();
    assert!(
        g[removed..].iter().all(|&x| x == g[removed]),
        "{:?}",
        &g[removed..]
    );
}
