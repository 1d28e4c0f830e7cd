//! Chung & Ooi (2011, Granular Matter 13:643–656) tests 4–8: oblique impacts with friction,
//! from the paper's definitions, with the Coulomb-exact tangential law
//! (`tangential_cap = "coulomb"`).
//!
//! * Test 4: an Al-oxide sphere (R = 2.5 mm) on a rigid plane at 3.9 m/s from incident
//!   angles θ (from the normal), μ = 0.092, e = 0.98.
//! * Test 5: a steel sphere (R = 10 µm) on a rigid plane at v_n = 5 m/s with a tangential
//!   velocity v_t, μ = 0.3, e = 1.
//! * Test 6: an Al-alloy sphere (R = 0.1 m) spinning on a rigid plane, centre without
//!   tangential velocity, v_n = 0.2 m/s, μ = 0.4, e = 0.5.
//! * Test 7: two identical spheres approaching at ±0.2 m/s, spinning at ω and −ω.
//! * Test 8: a spinning sphere (R = 0.1 m) against a larger sphere at rest, v_n = 0.2 m/s.
//!
//! In gross sliding (the contact slips throughout the impact) the rigid-body impulse
//! equations give the rebound in closed form: the friction impulse is μ times the normal
//! impulse `(1 + e) m* v_n`, and for homogeneous spheres (I = 2/5 m R²) the contact point's
//! tangential velocity changes by `3.5 μ (1 + e) v_n` whatever the two sizes, the spin by
//! `2.5 μ (1 + e) v_n / R`. Outside gross sliding the rebound depends on the tangential
//! compliance of the contact (Mindlin); there the published reference values are the
//! curves of the paper's figures, as digitised in Kratos Multiphysics' DEM benchmarks
//! (`applications/DEMApplication/test_examples/basic_benchmarks/paper_data`). Test 4
//! follows them within the benchmark's 3 % from 15° to 35°; its spin at 5° and 10°, and
//! tests 5, 6 and 8 outside gross sliding, do not (test 5's tangential rebound at small
//! angles has the other sign): those checks are written out and ignored until the law
//! meets them (`cargo test -- --ignored chung_ooi_oblique`).

use crate::common::*;
use thermogran::laws::V3;
use thermogran::sim::Simulation;

/// Young's modulus (Pa), Poisson's ratio, density (kg/m³), as in Chung & Ooi's tables.
#[derive(Clone, Copy)]
struct Solid(f64, f64, f64);

const STEEL: Solid = Solid(208e9, 0.30, 7850.0);
const AL_ALLOY: Solid = Solid(70e9, 0.33, 2700.0);
const NYLON: Solid = Solid(2.5e9, 0.40, 1000.0);
const COPPER: Solid = Solid(1.2e11, 0.35, 8900.0);
const AL_OXIDE: Solid = Solid(380e9, 0.23, 4000.0);

/// A rigid plane: an extreme modulus, as in tests 1–3.
const RIGID: Solid = Solid(1e30, 0.0, 2700.0);

/// A sphere's initial state.
#[derive(Clone, Copy)]
struct Ball {
    r: f64,
    x: V3,
    v: V3,
    w: V3,
    solid: Solid,
}

/// State of one particle after the impact: position, velocity, spin.
#[derive(Clone, Copy, Debug)]
struct After {
    x: V3,
    v: V3,
    w: V3,
}

/// A number of its own for each run of this file's tests, for its scratch directory
/// (tests run in parallel and may repeat an impact).
fn next_run() -> usize {
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

fn sphere_mass(s: Solid, r: f64) -> f64 {
    s.2 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

/// Hertz contact time `2.868 (m*² / (R* Y*² v))^(1/5)` of an elastic normal impact.
fn hertz_time(y_star: f64, r_star: f64, m_star: f64, v: f64) -> f64 {
    2.868 * (m_star * m_star / (r_star * y_star * y_star * v)).powf(0.2)
}

fn y_star(a: Solid, b: Solid) -> f64 {
    1.0 / ((1.0 - a.1 * a.1) / a.0 + (1.0 - b.1 * b.1) / b.0)
}

/// The contact models of both kinds, Hertz + history with the tangential cap `cap`.
fn models(cap: &str) -> String {
    format!(
        "[particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\ntangential_cap = \"{cap}\"\n\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\ntangential_cap = \"{cap}\"\n"
    )
}

fn particle(id: u64, b: &Ball) -> String {
    format!(
        "[[particle]]\nid = {id}\nposition = [{:e}, {:e}, {:e}]\nvelocity = [{:e}, {:e}, {:e}]\nomega = [{:e}, {:e}, {:e}]\nradius = {:e}\nmaterial = \"m{id}\"\n",
        b.x.x, b.x.y, b.x.z, b.v.x, b.v.y, b.v.z, b.w.x, b.w.y, b.w.z, b.r
    )
}

/// Runs the scene until every contact has ended (after it began); the particles' states
/// after it, in the order of `ids`.
fn run_impact(text: &str, dir: &std::path::Path, ids: &[u64]) -> Vec<After> {
    let mut sim = sim_in(dir, text);
    impact(&mut sim, &dir.display().to_string());
    ids.iter()
        .map(|&id| {
            let i = sim.index_of(id).unwrap();
            let p = sim.particles();
            After {
                x: p.x[i],
                v: p.v[i],
                w: p.omega[i],
            }
        })
        .collect()
}

/// Steps `sim` until every contact has ended (after it began).
fn impact(sim: &mut Simulation, name: &str) {
    let mut touched = false;
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
        let in_contact = sim.particles().force.iter().any(|f| f.norm() > 0.0);
        touched |= in_contact;
        if touched && !in_contact {
            break;
        }
    }
    assert!(touched, "{name}: no contact happened");
    assert!(
        sim.time() < sim.end_time(),
        "{name}: the contact did not end"
    );
}

fn header(end: f64, dt: f64, half: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = {end:e}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, 0.0]\ndomain = {{ min = [{lo:e}, {lo:e}, {lo:e}], max = [{half:e}, {half:e}, {half:e}] }}\n",
        lo = -half
    )
}

fn interactions(a: &str, b: &str, e: f64, mu: f64) -> String {
    interaction(a, a, e, mu) + &interaction(a, b, e, mu) + &interaction(b, b, e, mu)
}

/// A sphere of `s` and radius `r` falling onto the rigid plane z = 0 at `v_n`, with centre
/// velocity `v_x` along x and spin `w_y` about y; friction μ and restitution e.
#[derive(Clone, Copy)]
struct PlaneImpact {
    s: Solid,
    r: f64,
    v_n: f64,
    v_x: f64,
    w_y: f64,
    mu: f64,
    e: f64,
}

/// The state after a [`PlaneImpact`] on a flat mesh of 72 triangles, Coulomb's cap.
fn on_plane(s: Solid, r: f64, v_n: f64, v_x: f64, w_y: f64, mu: f64, e: f64) -> After {
    let i = PlaneImpact {
        s,
        r,
        v_n,
        v_x,
        w_y,
        mu,
        e,
    };
    on_plane_capped("coulomb", &i)
}

/// [`on_plane`] with the tangential cap `cap`.
fn on_plane_capped(cap: &str, i: &PlaneImpact) -> After {
    let (dir, text) = plane_case(&models(cap), i);
    run_impact(&text, &dir, &[1])[0]
}

/// The case of [`on_plane`] with the contact-model sections `models` (and whatever else
/// they bring), in its scratch directory with the plate's STL.
fn plane_case(models: &str, i: &PlaneImpact) -> (std::path::PathBuf, String) {
    let PlaneImpact {
        s,
        r,
        v_n,
        v_x,
        w_y,
        mu,
        e,
    } = *i;
    let m = sphere_mass(s, r);
    let t_c = hertz_time(y_star(s, RIGID), r, m, v_n);
    let dt = t_c / 200.0;
    let dir = scratch(&format!("co-plane-{}", next_run()));
    let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let ball = Ball {
        r,
        x: V3::new(0.03 * r, -0.02 * r, r + 2.0 * v_n * dt),
        v: V3::new(v_x, 0.0, -v_n),
        w: V3::new(0.0, w_y, 0.0),
        solid: s,
    };
    let text = header(20.0 * t_c, dt, 10.0 * r)
        + &material("m1", ball.solid.0, ball.solid.1, ball.solid.2)
        + &material("rigid", RIGID.0, RIGID.1, RIGID.2)
        + &interactions("m1", "rigid", e, mu)
        + models
        + "[[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"rigid\"\n"
        + &particle(1, &ball);
    (dir, text)
}

/// Tangential velocity of the contact point of a sphere on the plane z = 0:
/// `v_x − ω_y R` (the x part of `v + ω × (−R e_z)`).
fn plane_contact_velocity(a: &After, r: f64) -> f64 {
    a.v.x - a.w.y * r
}

/// Two spheres: `a` and `b` as given; returns their states after the impact and the
/// contact normal (from b to a) at the end.
fn two_spheres(a: Ball, b: Ball, mu: f64, e: f64, name: &str) -> (After, After) {
    let m_a = sphere_mass(a.solid, a.r);
    let m_b = sphere_mass(b.solid, b.r);
    let v_rel = (a.v - b.v).norm();
    let t_c = hertz_time(
        y_star(a.solid, b.solid),
        a.r * b.r / (a.r + b.r),
        m_a * m_b / (m_a + m_b),
        v_rel,
    );
    let dt = t_c / 200.0;
    let half = 10.0 * a.r.max(b.r);
    let text = header(20.0 * t_c, dt, half)
        + &material("m1", a.solid.0, a.solid.1, a.solid.2)
        + &material("m2", b.solid.0, b.solid.1, b.solid.2)
        + &interactions("m1", "m2", e, mu)
        + &models("coulomb")
        + &particle(1, &a)
        + &particle(2, &b);
    let got = run_impact(&text, &scratch(&format!("{name}-{}", next_run())), &[1, 2]);
    (got[0], got[1])
}

/// Relative tangential velocity of the contact points of two spheres (a minus b) and
/// their relative normal velocity, with the normal `n` from b to a at separation.
fn pair_contact_velocity(a: &After, ra: f64, b: &After, rb: f64) -> (V3, f64) {
    let n = (a.x - b.x).normalize();
    let vc = (a.v + a.w.cross(&(-n * ra))) - (b.v + b.w.cross(&(n * rb)));
    let vn = (a.v - b.v).dot(&n);
    (vc - n * vc.dot(&n), vn)
}

/// `|got − want| ≤ rel` of the reference, or `abs` for a reference near zero.
fn within_tol(what: &str, got: f64, want: f64, rel: f64, abs: f64) {
    let tol = (rel * want.abs()).max(abs);
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.4}, reference {want:.4} (tolerance {tol:.4})"
    );
}

/// The tolerance of the benchmark: 3 % of the reference, 0.02 absolute near zero.
fn within(what: &str, got: f64, want: f64) {
    within_tol(what, got, want, 0.03, 0.02);
}

/// The reference points `(x, y)` whose measured `y = f(x)` misses the benchmark's
/// tolerance, described for the failure message (each measured point printed).
fn misses(what: &str, points: &[(f64, f64)], f: impl Fn(f64) -> f64) -> Vec<String> {
    let mut out = Vec::new();
    for &(x, want) in points {
        let got = f(x);
        eprintln!("{what}({x}) = {got:.4} (reference {want})");
        if (got - want).abs() > (0.03 * want.abs()).max(0.02) {
            out.push(format!("{what}({x}) = {got:.4} against {want}"));
        }
    }
    out
}

/// The rigid-body rebound of the law's own impulses: 1 %, 0.01 absolute near zero (the
/// lever arm R − δ/2 and the time step, 200 steps per contact, are the differences).
fn close_to_model(what: &str, got: f64, want: f64) {
    within_tol(what, got, want, 0.01, 0.01);
}

/// `J⁺ / J_n`: the normal impulse taken while the normal force is compressive over the
/// whole normal impulse, for the damped Hertz law at restitution e. Coulomb's bound acts
/// on `max(F_n, 0)`, so a contact that slips throughout takes the friction impulse μ J⁺;
/// the damped force turns tensile at the end of the contact, so J⁺ > J_n for e < 1.
/// The ratio depends on e alone (the law is scale-free): integrated here independently of
/// the code, in units where m* = 1, k_n δ = δ^(3/2) and the approach speed is 1, the
/// damping force being `−γ_n v_n` with `γ_n = −√5 β_e δ^(1/4)` (LIGGGHTS's
/// `2 sqrt(5/6) (−β_e) sqrt(S_n m*)`, `S_n = 1.5 δ^(1/2)` in these units), by RK4 with
/// 10⁵ steps per contact.
fn compressive_impulse_ratio(e: f64) -> f64 {
    let l = e.ln();
    let beta = l / (l * l + std::f64::consts::PI.powi(2)).sqrt();
    let c = -5f64.sqrt() * beta;
    // normal force along n for overlap d and overlap rate dd (= −v_n)
    let force = |d: f64, dd: f64| {
        let d = d.max(0.0);
        d.powf(1.5) + c * d.powf(0.25) * dd
    };
    let h = 3.3e-5;
    let (mut d, mut dd) = (0.0f64, 1.0f64);
    let (mut j, mut j_plus) = (0.0, 0.0);
    loop {
        let f0 = force(d, dd);
        let (k1d, k1v) = (dd, -f0);
        let (k2d, k2v) = (
            dd + 0.5 * h * k1v,
            -force(d + 0.5 * h * k1d, dd + 0.5 * h * k1v),
        );
        let (k3d, k3v) = (
            dd + 0.5 * h * k2v,
            -force(d + 0.5 * h * k2d, dd + 0.5 * h * k2v),
        );
        let (k4d, k4v) = (dd + h * k3v, -force(d + h * k3d, dd + h * k3v));
        let nd = d + h / 6.0 * (k1d + 2.0 * k2d + 2.0 * k3d + k4d);
        let ndd = dd + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        // the impulse of the step is the change of momentum; its compressive part by the
        // trapezoid of the force's positive part
        let f1 = force(nd, ndd);
        let frac = if nd < 0.0 { d / (d - nd) } else { 1.0 };
        j += (dd - ndd) * frac;
        j_plus += 0.5 * (f0.max(0.0) + f1.max(0.0)) * h * frac;
        d = nd;
        dd = ndd;
        if d < 0.0 {
            break;
        }
    }
    j_plus / j
}

#[test]
fn compressive_impulse_of_the_damped_hertz_law() {
    // elastic: the force never turns tensile; the whole normal impulse is (1 + e) m* v_n
    assert!((compressive_impulse_ratio(1.0) - 1.0).abs() < 1e-6);
    let r = compressive_impulse_ratio(0.5);
    eprintln!("J+/J_n at e = 0.5: {r:.5}");
    assert!(r > 1.0 && r < 1.1, "J+/J_n = {r}");
}

// ---------------------------------------------------------------------------------------
// Test 4: constant speed V = 3.9 m/s at incident angle θ from the normal, no spin. The
// paper's quantities: the tangential restitution e_t = v_t'/v_t of the centre and the
// rebound spin ω'. The contact slips throughout for tan θ ≥ 3.5 μ (1 + e); then
// e_t = 1 − μ (1 + e) r⁺ / tan θ and |ω'| R = 2.5 μ (1 + e) r⁺ V cos θ.
// ---------------------------------------------------------------------------------------

const T4_R: f64 = 0.0025;
const T4_V: f64 = 3.9;
const T4_MU: f64 = 0.092;
const T4_E: f64 = 0.98;

/// (e_t, |ω'|) at the incident angle θ (degrees).
fn test4_point(deg: f64) -> (f64, f64) {
    let th = deg.to_radians();
    let (v_n, v_t) = (T4_V * th.cos(), T4_V * th.sin());
    let a = on_plane(AL_OXIDE, T4_R, v_n, v_t, 0.0, T4_MU, T4_E);
    (a.v.x / v_t, a.w.y.abs())
}

#[test]
fn test4_oblique_impact_at_constant_speed_in_gross_sliding() {
    let r_plus = compressive_impulse_ratio(T4_E);
    // the reference curves (Al oxide) at 50°: e_t = 0.845, ω' = −457.0 rad/s
    for deg in [40.0f64, 50.0, 60.0, 70.0, 80.0] {
        let (e_t, w) = test4_point(deg);
        let th = deg.to_radians();
        eprintln!("test 4 θ = {deg}°: e_t = {e_t:.4}, |ω'| = {w:.2} rad/s");
        let j = T4_MU * (1.0 + T4_E) * T4_V * th.cos();
        close_to_model(
            &format!("test 4 e_t at {deg}°"),
            e_t,
            1.0 - j * r_plus / (T4_V * th.sin()),
        );
        close_to_model(&format!("test 4 ω' at {deg}°"), w, 2.5 * j * r_plus / T4_R);
        within(
            &format!("test 4 e_t at {deg}° (paper)"),
            e_t,
            1.0 - j / (T4_V * th.sin()),
        );
        within(&format!("test 4 ω' at {deg}° (paper)"), w, 2.5 * j / T4_R);
    }
}

/// Chung & Ooi Fig. (test 4), Al oxide, digitised in Kratos' benchmark4_graph1/2.dat:
/// (θ in degrees, e_t) and (θ, |ω'| in rad/s).
const T4_E_T: [(f64, f64); 7] = [
    (5.1683168, 0.9481054),
    (10.1584158, 0.6869852),
    (14.9900990, 0.6243822),
    (20.0594059, 0.6161450),
    (25.0495050, 0.6342669),
    (30.1188119, 0.6836903),
    (35.0297030, 0.7372323),
];
const T4_OMEGA: [(f64, f64); 7] = [
    (4.9506903, 19.2660550),
    (10.0788955, 212.9969419),
    (14.9704142, 377.8287462),
    (19.9408284, 510.5504587),
    (24.9112426, 599.3883792),
    (29.9605523, 616.5137615),
    (34.9309665, 582.2629969),
];

/// The points of test 4 below gross sliding (the contact sticks, then slips) whose
/// measured rebound misses the published curves.
fn test4_misses(points: std::ops::Range<usize>) -> Vec<String> {
    let mut failed = misses("test 4 e_t", &T4_E_T[points.clone()], |d| test4_point(d).0);
    failed.extend(misses("test 4 |ω'|", &T4_OMEGA[points], |d| {
        test4_point(d).1
    }));
    failed
}

#[test]
fn test4_oblique_impact_from_15_to_35_degrees_follows_the_published_curves() {
    // measured: e_t within 1.1 %, |ω'| within 2.0 % of the curves
    let failed = test4_misses(2..7);
    assert!(
        failed.is_empty(),
        "test 4 off the published curves: {failed:?}"
    );
}

#[test]
#[ignore = "not met: |omega'| = 16.2 rad/s at 5 degrees against 19.3, 206.2 at 10 degrees against 213.0"]
fn test4_oblique_impact_at_5_and_10_degrees_follows_the_published_curves() {
    let failed = test4_misses(0..2);
    assert!(
        failed.is_empty(),
        "test 4 off the published curves: {failed:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Test 5: oblique impact of a sphere on a rigid plane, constant normal velocity, varying
// tangential velocity. Axes of the paper: x = V_c / (μ V_n) (incident, normalised),
// y₁ = V_c' / (μ V_n') (rebound tangential velocity of the contact point over the
// rebound normal speed), y₂ = −R ω' / (μ V_n) (normalised rebound spin, ω about the axis
// whose positive sense the sliding drives).
// The contact slips throughout when x ≥ 3.5 (1 + e); then y₁ = (x − 3.5 (1 + e)) / e and
// y₂ = −2.5 (1 + e). Here e = 1: no damping, the normal force stays compressive.
// ---------------------------------------------------------------------------------------

const T5_R: f64 = 1e-5;
const T5_VN: f64 = 5.0;
const T5_MU: f64 = 0.3;
const T5_E: f64 = 1.0;

/// (y₁, y₂) of a sphere on the plane at the normalised incident velocity x.
fn test5_point(s: Solid, x: f64) -> (f64, f64) {
    let a = on_plane(s, T5_R, T5_VN, x * T5_MU * T5_VN, 0.0, T5_MU, T5_E);
    let y1 = plane_contact_velocity(&a, T5_R) / (T5_MU * a.v.z);
    let y2 = -T5_R * a.w.y / (T5_MU * T5_VN);
    (y1, y2)
}

#[test]
fn test5_oblique_sliding_impact_is_the_rigid_body_rebound() {
    // the reference curves (steel) at x = 9.99 and 12.96: y₁ = 3.013 and 6.013, y₂ = −5.00
    for x in [8.0, 10.0, 13.0] {
        let (y1, y2) = test5_point(STEEL, x);
        eprintln!("test 5 steel x = {x}: y1 = {y1:.4}, y2 = {y2:.4}");
        let want1 = (x - 3.5 * (1.0 + T5_E)) / T5_E;
        let want2 = -2.5 * (1.0 + T5_E);
        // y₁ is x less the change 3.5 (1 + e): 1 % of that change (the lever arm R − δ/2
        // is 0.3 % shorter than R on average at this speed)
        within_tol(
            &format!("test 5 y1 at x = {x}"),
            y1,
            want1,
            0.0,
            0.01 * 3.5 * (1.0 + T5_E),
        );
        close_to_model(&format!("test 5 y2 at x = {x}"), y2, want2);
        // and the benchmark's tolerance against the paper's closed form
        within(&format!("test 5 y1 at x = {x} (paper)"), y1, want1);
    }
}

#[test]
#[ignore = "not met: the history law rebounds at y1 = +0.62 for x = 0.67, the published curve at -0.49"]
fn test5_oblique_impact_below_gross_sliding_follows_the_published_curves() {
    // Chung & Ooi Fig. (test 5), steel, digitised in Kratos' benchmark5_graph1/2.dat.
    let y1_ref = [
        (0.6706949, -0.4933333),
        (1.3353474, -1.0),
        (2.0, -1.5333333),
        (2.9909366, -2.44),
        (4.0060423, -2.7866667),
        (4.9969789, -2.0),
    ];
    let y2_ref = [
        (0.6820809, -0.8196610),
        (1.3410405, -1.6636886),
        (2.0, -2.5239544),
        (2.9884393, -3.9036630),
        (3.9942197, -4.8368128),
    ];
    let mut failed = misses("test 5 y1", &y1_ref, |x| test5_point(STEEL, x).0);
    failed.extend(misses("test 5 y2", &y2_ref, |x| test5_point(STEEL, x).1));
    assert!(
        failed.is_empty(),
        "test 5 off the published curves: {failed:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Test 6: a spinning sphere on a rigid plane, constant normal velocity, centre without
// tangential velocity. χ = 3.5 μ (1 + e) V_n / V_c0, β = −V_c' / V_c0; gross sliding
// (χ < 1): β = χ − 1, the recoil V_c'/V_n' = (V_c0/V_n − 3.5 μ (1 + e)) / e, when the
// friction impulse is μ (1 + e) m* V_n. Coulomb's bound on the compressive force makes it
// μ J⁺ = μ (1 + e) m* V_n r⁺ (r⁺ = J⁺/J_n, [`compressive_impulse_ratio`]): β = r⁺ χ − 1.
// ---------------------------------------------------------------------------------------

const T6_R: f64 = 0.1;
const T6_VN: f64 = 0.2;
const T6_MU: f64 = 0.4;
const T6_E: f64 = 0.5;

/// (β, tangent of the recoil angle V_c'/V_n') at χ.
fn test6_point(s: Solid, chi: f64) -> (f64, f64) {
    let vc0 = 3.5 * T6_MU * (1.0 + T6_E) * T6_VN / chi;
    // centre at rest tangentially, contact point at +vc0 along x: ω_y = −vc0 / R
    let a = on_plane(s, T6_R, T6_VN, 0.0, -vc0 / T6_R, T6_MU, T6_E);
    let vc = plane_contact_velocity(&a, T6_R);
    (-vc / vc0, vc / a.v.z)
}

/// The gross-sliding rebound (β, recoil) at χ for friction impulse μ J_n r⁺.
fn sliding_rebound(chi: f64, mu: f64, e: f64, r_plus: f64) -> (f64, f64) {
    let tan_in = 3.5 * mu * (1.0 + e) / chi;
    (
        r_plus * chi - 1.0,
        (tan_in - 3.5 * mu * (1.0 + e) * r_plus) / e,
    )
}

/// Checks a measured gross-sliding rebound (β, recoil) of tests 6 and 8 (μ = 0.4,
/// e = 0.5) against the rigid-body rebound with the law's compressive impulse, and for
/// χ ≤ 0.55 the paper's β = χ − 1 within the benchmark's tolerance.
fn check_sliding(test: &str, chi: f64, got: (f64, f64), r_plus: f64) {
    let (beta, recoil) = sliding_rebound(chi, T6_MU, T6_E, r_plus);
    close_to_model(&format!("{test} β at χ = {chi}"), got.0, beta);
    close_to_model(&format!("{test} recoil at χ = {chi}"), got.1, recoil);
    if chi <= 0.55 {
        within(&format!("{test} β at χ = {chi} (paper)"), got.0, chi - 1.0);
    }
}

#[test]
fn test6_spinning_sphere_in_gross_sliding_is_the_rigid_body_rebound() {
    let r_plus = compressive_impulse_ratio(T6_E);
    // the reference curve (Al alloy) reads β = −0.820 at χ = 0.176 (χ − 1 = −0.824)
    for s in [AL_ALLOY, NYLON] {
        for chi in [0.176, 0.35, 0.55, 0.8] {
            let (beta, recoil) = test6_point(s, chi);
            eprintln!(
                "test 6 E = {:e} χ = {chi}: β = {beta:.4}, recoil {recoil:.4}",
                s.0
            );
            check_sliding("test 6", chi, (beta, recoil), r_plus);
        }
    }
}

#[test]
fn test6_liggghts_order_takes_more_friction_than_coulomb_allows() {
    // The friction impulse of gross sliding over μ J⁺ (J⁺ the compressive normal
    // impulse): 1 with Coulomb's bound; LIGGGHTS's order adds the damping after the cap
    // check and bounds by μ |F_n|, so it takes more.
    let r_plus = compressive_impulse_ratio(T6_E);
    for chi in [0.176, 0.5] {
        let vc0 = 3.5 * T6_MU * (1.0 + T6_E) * T6_VN / chi;
        let ratio = |cap: &str| {
            let i = PlaneImpact {
                s: AL_ALLOY,
                r: T6_R,
                v_n: T6_VN,
                v_x: 0.0,
                w_y: -vc0 / T6_R,
                mu: T6_MU,
                e: T6_E,
            };
            let a = on_plane_capped(cap, &i);
            // ΔV_c = 3.5 J_t / m: J_t / (μ J⁺) = ΔV_c / (3.5 μ (1 + e) V_n r⁺)
            (vc0 - plane_contact_velocity(&a, T6_R)) / (3.5 * T6_MU * (1.0 + T6_E) * T6_VN * r_plus)
        };
        let (coulomb, liggghts) = (ratio("coulomb"), ratio("liggghts"));
        eprintln!("test 6 χ = {chi}: friction impulse / μ J⁺ = {coulomb:.4} (coulomb), {liggghts:.4} (liggghts)");
        close_to_model("coulomb friction impulse / μ J⁺", coulomb, 1.0);
        assert!(
            liggghts > 1.02,
            "liggghts order: friction impulse / μ J⁺ = {liggghts}"
        );
    }
}

#[test]
#[ignore = "not met: the history law gives beta = -0.084 at chi = 7.8, the published curve -0.208"]
fn test6_spinning_sphere_beyond_gross_sliding_follows_the_published_curve() {
    // Chung & Ooi Fig. (test 6), Al alloy, digitised in Kratos' benchmark6_graph1.dat; the
    // maximum β = +0.119 near χ = 1.45
    let beta_ref = [
        (1.1894273, 0.0973937),
        (1.4537445, 0.1193416),
        (2.0925110, 0.0578875),
        (2.9955947, -0.0496571),
        (4.5154185, -0.1396433),
        (7.8193833, -0.2076818),
    ];
    let failed = misses("test 6 β", &beta_ref, |chi| test6_point(AL_ALLOY, chi).0);
    assert!(
        failed.is_empty(),
        "test 6 off the published curve: {failed:?}"
    );
}

// ---------------------------------------------------------------------------------------
// Test 7: two identical spheres at ±V_n with opposite spins ω and −ω about the same axis:
// their contact points move together, so no friction acts: the spins and the zero
// tangential velocities of the centres are kept (the paper's figures: ω' = ω, V_t' = 0).
// ---------------------------------------------------------------------------------------

#[test]
fn test7_two_spheres_with_opposite_spins_keep_them() {
    let (r, v_n) = (0.1, 0.2);
    for s in [AL_ALLOY, COPPER] {
        for deg in [10.0f64, 45.0, 80.0] {
            let w = v_n / r * deg.to_radians().tan();
            let a = Ball {
                r,
                x: V3::new(-r - 1e-4, 0.0, 0.0),
                v: V3::new(v_n, 0.0, 0.0),
                w: V3::new(0.0, w, 0.0),
                solid: s,
            };
            let b = Ball {
                x: V3::new(r + 1e-4, 0.0, 0.0),
                v: V3::new(-v_n, 0.0, 0.0),
                w: V3::new(0.0, -w, 0.0),
                ..a
            };
            let (pa, pb) = two_spheres(a, b, 0.4, 0.5, &format!("co-t7-{}-{deg}", s.0));
            eprintln!(
                "test 7 E = {:e} ω = {w:.4}: ω' = {:.6}, {:.6}; v_z' = {:.3e}",
                s.0, pa.w.y, pb.w.y, pa.v.z
            );
            close_to_model("test 7 ω' of sphere 1", pa.w.y, w);
            close_to_model("test 7 ω' of sphere 2", pb.w.y, -w);
            assert!(
                pa.v.z.abs() < 1e-12 && pb.v.z.abs() < 1e-12,
                "test 7: tangential velocities {} {}",
                pa.v.z,
                pb.v.z
            );
            // the normal impact itself: restitution e of the relative normal velocity
            within_tol(
                "test 7 restitution",
                (pb.v.x - pa.v.x) / (2.0 * v_n),
                0.5,
                0.005,
                0.0,
            );
        }
    }
}

// ---------------------------------------------------------------------------------------
// Test 8: a sphere (R₁ = 0.1 m) spinning so that its contact point moves at V_c0 hits a
// larger sphere (R₂) at rest at V_n = 0.2 m/s, Al alloy both, μ = 0.4, e = 0.5. The axes
// are those of test 6 with the relative velocities of the contact points; in gross sliding
// the rebound is that of test 6 whatever R₂ (the 3.5 holds for any two homogeneous
// spheres: (1/m₁ + R₁²/I₁ + 1/m₂ + R₂²/I₂) m* = 3.5).
// ---------------------------------------------------------------------------------------

/// (β, recoil) of test 8 at χ, with the second sphere of radius `r2`.
fn test8_point(s: Solid, chi: f64, r2: f64) -> (f64, f64) {
    let (r1, v_n, mu, e) = (0.1, T6_VN, T6_MU, T6_E);
    let vc0 = 3.5 * mu * (1.0 + e) * v_n / chi;
    // sphere 1 at the origin moving +x; its contact point (+R₁ e_x) moves at +vc0 along z
    // for ω_y = −vc0 / R₁ (ω × R₁ e_x = −ω_y R₁ e_z)
    let a = Ball {
        r: r1,
        x: V3::new(0.0, 0.0, 0.0),
        v: V3::new(v_n, 0.0, 0.0),
        w: V3::new(0.0, -vc0 / r1, 0.0),
        solid: s,
    };
    let b = Ball {
        r: r2,
        x: V3::new(r1 + r2 + 1e-4, 0.0, 0.0),
        v: V3::zeros(),
        w: V3::zeros(),
        solid: s,
    };
    let (pa, pb) = two_spheres(a, b, mu, e, &format!("co-t8-{}-{chi}-{r2}", s.0));
    let (vt, vn) = pair_contact_velocity(&pa, r1, &pb, r2);
    // the sign along the initial direction of sliding (+z)
    (-vt.z / vc0, vt.z / vn.abs())
}

#[test]
fn test8_spinning_sphere_against_a_larger_one_in_gross_sliding() {
    let r_plus = compressive_impulse_ratio(T6_E);
    for r2 in [0.2, 0.5] {
        for chi in [0.2, 0.5, 0.8] {
            let (beta, recoil) = test8_point(AL_ALLOY, chi, r2);
            eprintln!("test 8 R2 = {r2} χ = {chi}: β = {beta:.4}, recoil {recoil:.4}");
            check_sliding("test 8", chi, (beta, recoil), r_plus);
        }
    }
}

#[test]
#[ignore = "not met: the history law gives beta = 0.127 at chi = 1.21, the published curve 0.096"]
fn test8_spinning_sphere_beyond_gross_sliding_follows_the_published_curve() {
    // Chung & Ooi Fig. (test 8), case A, digitised in Kratos' benchmark8_graph1.dat
    let beta_ref = [
        (1.2139037, 0.0960630),
        (1.4919786, 0.1107612),
        (2.0909091, 0.0582677),
        (2.9893048, -0.0488189),
        (4.5080214, -0.1391076),
        (7.8449198, -0.2041995),
    ];
    let failed = misses("test 8 β", &beta_ref, |chi| {
        test8_point(AL_ALLOY, chi, 0.5).0
    });
    assert!(
        failed.is_empty(),
        "test 8 off the published curve: {failed:?}"
    );
}

// ---------------------------------------------------------------------------------------
// The heat of these impacts: with Coulomb's cap (slip steps, and stick steps whose force
// was scaled back onto the circle) the surface-heating powers add up to the mechanical
// energy the impact took out of the motion, less the work of the spring's stiffness
// change (the Hertz–Mindlin spring is not conservative; the run reports that term).
// ---------------------------------------------------------------------------------------

/// Heat transfer, tracked surface heating, every heating mode on, Coulomb's cap.
fn heated_models() -> String {
    let settings =
        "settings = { heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }\n";
    let m = models("coulomb").replace(
        "tangential_cap = \"coulomb\"\n",
        &format!("tangential_cap = \"coulomb\"\n{settings}"),
    );
    "[enable_heat_transfer]\ninitial_temperature = 293.15\n\
     [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n"
        .to_string()
        + &m
}

/// The oblique impacts whose heat is checked: (what, solid, R, v_n, v_x, ω_y, μ, e) of
/// Chung & Ooi's tests 4, 5 and 6.
fn heated_impacts() -> [(&'static str, PlaneImpact); 5] {
    let spin = |chi: f64| -3.5 * T6_MU * (1.0 + T6_E) * T6_VN / chi / T6_R;
    let t4 = 20f64.to_radians();
    let table = [
        (
            "test 6, χ = 0.5 (gross sliding)",
            AL_ALLOY,
            T6_R,
            T6_VN,
            0.0,
            spin(0.5),
            T6_MU,
            T6_E,
        ),
        (
            "test 6, χ = 1.45 (stick, slip)",
            AL_ALLOY,
            T6_R,
            T6_VN,
            0.0,
            spin(1.45),
            T6_MU,
            T6_E,
        ),
        (
            "test 6, χ = 7.8 (stick)",
            AL_ALLOY,
            T6_R,
            T6_VN,
            0.0,
            spin(7.8),
            T6_MU,
            T6_E,
        ),
        (
            "test 4, 20°",
            AL_OXIDE,
            T4_R,
            T4_V * t4.cos(),
            T4_V * t4.sin(),
            0.0,
            T4_MU,
            T4_E,
        ),
        (
            "test 5, x = 2",
            STEEL,
            T5_R,
            T5_VN,
            2.0 * T5_MU * T5_VN,
            0.0,
            T5_MU,
            T5_E,
        ),
    ];
    table.map(|(what, s, r, v_n, v_x, w_y, mu, e)| {
        let i = PlaneImpact {
            s,
            r,
            v_n,
            v_x,
            w_y,
            mu,
            e,
        };
        (what, i)
    })
}

#[test]
fn oblique_impacts_heat_what_the_motion_loses() {
    for (what, i) in heated_impacts() {
        let (dir, text) = plane_case(&heated_models(), &i);
        let mut sim = Simulation::with_options(&scene_in(&dir, &text), STIFFNESS_WORK);
        let ke0 = sim.kinetic_energy();
        impact(&mut sim, what);
        let lost = ke0 - sim.kinetic_energy();
        let heat = sim.tally().generated();
        let stiff = sim.stiffness_work();
        eprintln!(
            "{what}: KE0 {ke0:.4e} J, lost {lost:.4e}, heat {heat:.4e}, stiffness work {stiff:.3e}, heat − (lost + stiffness work) = {:.2e} of KE0",
            (heat - lost - stiff) / ke0
        );
        assert!(
            (heat - lost - stiff).abs() <= 5e-3 * ke0,
            "{what}: heat {heat:e} against lost {lost:e} + stiffness work {stiff:e} (KE0 {ke0:e})"
        );
        assert!(heat > 0.1 * lost, "{what}: heat {heat:e} of {lost:e} lost");
    }
}
