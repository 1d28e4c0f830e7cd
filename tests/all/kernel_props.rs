//! Properties of the contact kernel over many random contacts: Coulomb's law bounds the
//! whole tangential force, `|F_t| ≤ μ max(F_n, 0)`, at every step of loading, unloading,
//! turning normals and contact onset at tiny overlaps, with `tangential_cap = "coulomb"`;
//! LIGGGHTS's order (`"liggghts"`) is shown to break that bound at onset, so the check
//! discriminates. With rolling friction (`cdt`, `epsd2`) the rolling torque stays within
//! `μ_r R* max(F_n, 0)` at every step too.

use rand::Rng;
use rand_pcg::Pcg64;
use thermogran::contact::kernel::{contact, ContactOut, Geometry, KernelCtx};
use thermogran::heat::Heated;
use thermogran::laws::normal::Hertz;
use thermogran::laws::pair::PairCoeff;
use thermogran::laws::registry::RollingModel;
use thermogran::laws::rolling::{NoRolling, Rolling, RollingMode};
use thermogran::laws::tangential::{
    History, NoHistory, TangentialCap, TangentialLaw, TangentialSpring,
};
use thermogran::laws::V3;

/// A random unit vector.
fn unit(rng: &mut Pcg64) -> V3 {
    loop {
        let v = V3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        let n2 = v.norm_squared();
        if n2 > 1e-4 && n2 <= 1.0 {
            return v / n2.sqrt();
        }
    }
}

/// `10^u` for u uniform in `[lo, hi)`.
fn log_uniform(rng: &mut Pcg64, lo: f64, hi: f64) -> f64 {
    10f64.powf(rng.gen_range(lo..hi))
}

/// Outcome of one sweep of random contacts.
#[derive(Debug, Default)]
struct Sweep {
    steps: usize,
    /// Steps with a compressive normal force and a tangential force above μ F_n.
    above: usize,
    /// Steps with a tensile normal force and a non-zero tangential force.
    tensile_friction: usize,
    /// Largest `|F_t| / (μ max(F_n, 0))` seen (∞ when a tensile step has friction).
    worst: f64,
    /// Steps that slipped or were scaled back onto the Coulomb circle.
    on_circle: usize,
    /// Steps whose rolling torque exceeded `μ_r R* max(F_n, 0)`, and those at that bound.
    rolling_above: usize,
    rolling_on_bound: usize,
}

impl Sweep {
    /// Count one step's output `o` of a contact with normal `n`, friction `mu` and rolling
    /// friction `mu_r R*` (with `R::ON`): against the Coulomb bound `μ max(F_n, 0)` on the
    /// tangential force as the bodies receive it, and the rolling bound on the torque.
    fn count<R: RollingMode>(&mut self, o: &ContactOut, n: V3, mu: f64, mu_r_r_star: f64) {
        let f_n = o.f.dot(&n);
        // the tangential force as the bodies receive it, less the rounding of taking the
        // normal part out of the total force (a few ulps of |F|)
        let f_t = ((o.f - n * f_n).norm() - 1e-14 * o.f.norm()).max(0.0);
        let bound = mu * f_n.max(0.0);
        self.steps += 1;
        if R::ON {
            let r_bound = mu_r_r_star * f_n.max(0.0);
            let m = o.m_r.norm();
            if m > r_bound * (1.0 + 1e-12) {
                self.rolling_above += 1;
            }
            if r_bound > 0.0 && m > r_bound * (1.0 - 1e-12) {
                self.rolling_on_bound += 1;
            }
        }
        if f_n <= 0.0 {
            if f_t > 0.0 {
                self.tensile_friction += 1;
                self.worst = f64::INFINITY;
            }
        } else if bound > 0.0 {
            let ratio = f_t / bound;
            self.worst = self.worst.max(ratio);
            if ratio > 1.0 + 1e-12 {
                self.above += 1;
            }
            if ratio > 1.0 - 1e-12 {
                self.on_circle += 1;
            }
        } else if f_t > 0.0 {
            self.above += 1;
            self.worst = f64::INFINITY;
        }
    }
}

/// One random contact of a sweep: the pair, the kernel's settings and the scales its
/// motion is drawn at.
struct RandomContact {
    pc: PairCoeff,
    ctx: KernelCtx<Hertz>,
    /// Radius of body i (m).
    r: f64,
    r_star: f64,
    m_star: f64,
    /// Impact speed scale (m/s).
    v_scale: f64,
}

/// The `c`-th contact of a sweep: materials, size, e, μ, μ_r and a time step of 1/20 to
/// 1/2000 of the Hertz contact time at its speed scale, half of them against a wall;
/// every other one with the `mindlin_rescale` spring.
fn random_contact(
    rng: &mut Pcg64,
    c: usize,
    cap: TangentialCap,
    rolling: RollingModel,
) -> RandomContact {
    let y = log_uniform(rng, 5.0, 11.5);
    let nu = rng.gen_range(0.0..0.49);
    let e = if rng.gen_bool(0.2) {
        1.0
    } else {
        rng.gen_range(0.02..1.0)
    };
    let mu = if rng.gen_bool(0.1) {
        0.0
    } else {
        rng.gen_range(0.01..1.2)
    };
    let wall = rng.gen_bool(0.5);
    let (y_j, nu_j) = if wall { (1e30, 0.0) } else { (y, nu) };
    let pc = PairCoeff {
        mu_r: rng.gen_range(0.0..0.3),
        ..PairCoeff::mix(y, nu, y_j, nu_j, e, mu, 0.5, 1.0)
    };
    let r = log_uniform(rng, -5.0, -1.0);
    let rho = rng.gen_range(500.0..9000.0);
    let m = rho * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let (r_star, m_star) = if wall { (r, m) } else { (0.5 * r, 0.5 * m) };
    let v_scale = log_uniform(rng, -2.0, 1.5);
    let t_c = 2.868 * (m_star * m_star / (r_star * pc.y_star * pc.y_star * v_scale)).powf(0.2);
    let dt = t_c / log_uniform(rng, 1.3, 3.3);
    let ctx = KernelCtx {
        law: Hertz,
        dt,
        f_n_min: thermogran::laws::normal::normal_force_min(rng.gen_bool(0.3)),
        stiffness_work: true,
        cap,
        // every other contact with the rescaled spring (it must keep the bound too)
        spring: if c % 2 == 1 {
            TangentialSpring::MindlinRescale
        } else {
            TangentialSpring::Mindlin
        },
        rolling,
    };
    RandomContact {
        pc,
        ctx,
        r,
        r_star,
        m_star,
        v_scale,
    }
}

/// `contacts` random contacts of `steps` steps each ([`random_contact`]); the overlap
/// starts at 1e-14 to 1e-8 of R* and is loaded, held and unloaded at random rates (v_n
/// consistent with the overlap's change, plus noise), the normal turns a little every step
/// and sometimes a lot, the tangential velocity is random in the tangent plane.
fn sweep<T: TangentialLaw, R: RollingMode>(
    cap: TangentialCap,
    rolling: RollingModel,
    seed: u64,
    contacts: usize,
    steps: usize,
) -> Sweep {
    let mut rng = Pcg64::new(seed as u128, 0x0a02_bdbf_7bb3_c0a7u128);
    let mut out = Sweep::default();
    for c in 0..contacts {
        let RandomContact {
            pc,
            ctx,
            r,
            r_star,
            m_star,
            v_scale,
        } = random_contact(&mut rng, c, cap, rolling);
        let mut n = unit(&mut rng);
        let mut delta = r_star * log_uniform(&mut rng, -14.0, -8.0);
        let delta_max =
            (15.0 * m_star * v_scale * v_scale / (16.0 * pc.y_star * r_star.sqrt())).powf(0.4);
        let (mut s, mut roll) = (V3::zeros(), V3::zeros());
        let w_scale = v_scale / r * log_uniform(&mut rng, -2.0, 0.5);
        let mut rate = v_scale * rng.gen_range(0.0..1.0);
        for k in 0..steps {
            // a new phase now and then: load, hold, unload
            if k % 25 == 0 {
                rate = v_scale * rng.gen_range(-1.0..1.0);
            }
            let vn = -rate + v_scale * 0.05 * rng.gen_range(-1.0..1.0);
            // turn the normal: a little, and now and then a lot
            let turn = if rng.gen_bool(0.02) { 0.5 } else { 1e-3 };
            n = (n + unit(&mut rng) * turn).normalize();
            let t = unit(&mut rng);
            let vt = (t - n * t.dot(&n)) * (v_scale * log_uniform(&mut rng, -3.0, 0.7));
            let g = Geometry {
                n,
                delta,
                r_star,
                m_star,
                vn,
                vt,
                a2: r_star * delta,
                wr: unit(&mut rng) * (w_scale * rng.gen_range(0.0..1.0)),
            };
            let (o, ()) = contact::<Hertz, T, Heated<true>, R>(&ctx, &pc, &g, s, roll, ());
            s = o.s;
            roll = o.roll;
            out.count::<R>(&o, n, pc.mu, pc.mu_r * r_star);
            // advance the overlap by the step's rate, keeping it a contact
            delta = (delta + rate * ctx.dt).clamp(r_star * 1e-14, 2.0 * delta_max);
        }
    }
    out
}

#[test]
fn coulomb_bounds_the_whole_tangential_force_at_every_step() {
    for seed in [1, 2, 3] {
        let w =
            sweep::<History, NoRolling>(TangentialCap::Coulomb, RollingModel::Off, seed, 400, 200);
        eprintln!("history, coulomb, seed {seed}: {w:?}");
        assert_eq!(
            w.above, 0,
            "seed {seed}: |F_t| > μ F_n in {} of {} steps, worst ratio {}",
            w.above, w.steps, w.worst
        );
        assert_eq!(
            w.tensile_friction, 0,
            "seed {seed}: friction with a tensile normal force"
        );
        // the sweep reaches the bound (slip and capped sticking), so it tests something
        assert!(
            w.on_circle > w.steps / 20,
            "seed {seed}: only {} of {} steps on the Coulomb circle",
            w.on_circle,
            w.steps
        );
        let v = sweep::<NoHistory, NoRolling>(
            TangentialCap::Coulomb,
            RollingModel::Off,
            seed,
            200,
            100,
        );
        eprintln!("no_history, coulomb, seed {seed}: {v:?}");
        assert_eq!(
            v.above + v.tensile_friction,
            0,
            "no_history, seed {seed}: {v:?}"
        );
    }
}

#[test]
fn liggghts_order_exceeds_coulomb_at_onset_so_the_bound_is_a_real_check() {
    let w = sweep::<History, NoRolling>(TangentialCap::Liggghts, RollingModel::Off, 1, 400, 200);
    eprintln!("history, liggghts: {w:?}");
    assert!(
        w.above + w.tensile_friction > 0,
        "LIGGGHTS's order never exceeded μ F_n: the sweep does not reach contact onset"
    );
    assert!(w.worst > 1.01, "worst ratio {}", w.worst);
}

#[test]
fn rolling_torque_stays_within_its_bound_and_reaches_it() {
    for model in [RollingModel::Cdt, RollingModel::Epsd2] {
        let w = sweep::<History, Rolling>(TangentialCap::Coulomb, model, 7, 300, 200);
        eprintln!("history + rolling {model:?}: {w:?}");
        assert_eq!(w.rolling_above, 0, "{model:?}: {w:?}");
        assert_eq!(w.above + w.tensile_friction, 0, "{model:?}: {w:?}");
        assert!(
            w.rolling_on_bound > w.steps / 50,
            "{model:?}: the sweep rarely reaches the rolling bound: {w:?}"
        );
    }
}
