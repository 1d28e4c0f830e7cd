//! Surface heating and conduction against independent expectations (docs/verification.md#impact-heat,
//! #heat-partition, #conduction; docs/physics.md#surface-heating): impact heat = ½ m* v² (1 − e²), the Nguyen partition, the
//! exponential relaxation of a resting sphere, the bookkeeping identity, the energy budget,
//! tracked vs untracked walls and determinism across thread counts.

use crate::common::*;
use std::f64::consts::PI;
use thermogran::setup::Scene;
use thermogran::sim::Simulation;

/// A material with all thermal properties given.
fn mat(name: &str, e: f64, nu: f64, rho: f64, lambda: f64, c: f64, rho_e: f64) -> String {
    format!(
        "[[material]]\nname = \"{name}\"\nyoungsModulus = {e:e}\npoissonsRatio = {nu}\ndensity = {rho}\nthermalConductivity = {lambda:e}\nthermalCapacity = {c:e}\nelectricalResistivity = {rho_e:e}\n"
    )
}

fn header(end: f64, dt: f64, g: f64, lo: f64, hi: f64) -> String {
    format!(
        "version = 1\n[simulation]\nend_time = {end:e}\ntimestep = {dt:e}\nallow_unsafe_timestep = true\ngravity = [0.0, 0.0, {g}]\ndomain = {{ min = [{lo}, {lo}, {lo}], max = [{hi}, {hi}, {hi}] }}\n"
    )
}

/// Heat transfer at `t0`, surface heating tracked, every heating mode on in both models.
fn heating_on(t0: f64) -> String {
    format!(
        "[enable_heat_transfer]\ninitial_temperature = {t0}\n\
         [enable_surface_heating]\nid = \"surfaceHeating\"\ntrack_heating = \"yes\"\n\
         [particle_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n\
         [wall_contact_model]\nnormal = \"hertz\"\ntangential = \"history\"\nsettings = {{ heating_normal_hertz = \"on\", heating_tangential_history = \"on\" }}\n"
    )
}

fn sphere_mass(rho: f64, r: f64) -> f64 {
    rho * 4.0 / 3.0 * PI * r * r * r
}

/// Hertz contact time of an impact at relative speed v (Chung & Ooi closed form).
fn hertz_time(e_star: f64, r_star: f64, m_star: f64, v: f64) -> f64 {
    2.868 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2)
}

/// Nguyen partition, written out: β_i = ½ (ρ_i/(ρ_i+ρ_j) + λ_i/(λ_i+λ_j)).
fn beta_closed(rho_i: f64, l_i: f64, rho_j: f64, l_j: f64) -> f64 {
    0.5 * (rho_i / (rho_i + rho_j) + l_i / (l_i + l_j))
}

fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        rel(got, want) <= tol,
        "{what}: got {got:.9e}, want {want:.9e} (relative {:.3e} > {tol})",
        rel(got, want)
    );
}

struct Run {
    sim: Simulation,
    /// ½ m* v² (1 − e²)
    expected: f64,
    ke0: f64,
    ke_loss: f64,
    /// particle mass
    m: f64,
    c: f64,
}

const GLASS: (f64, f64, f64, f64) = (48e9, 0.2, 2800.0, 840.0); // E, ν, ρ, c

/// Two glass spheres R = 0.01 at ±v head on (docs/verification.md#impact-heat).
fn pp_impact(rest: f64, spc: f64, v: f64, tag: &str) -> Run {
    let (e, nu, rho, c) = GLASS;
    let r = 0.01;
    let m = sphere_mass(rho, r);
    let t_c = hertz_time(e / (2.0 * (1.0 - nu * nu)), r / 2.0, m / 2.0, 2.0 * v);
    let dt = t_c / spc;
    let dir = scratch(&format!("heat-pp-{tag}-{rest}-{spc}"));
    let text = format!(
        "{h}{m}{i}{heat}\
         [[particle]]\nid = 1\nposition = [{x1:e}, 0.0, 0.0]\nvelocity = [{v}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n\
         [[particle]]\nid = 2\nposition = [{x2:e}, 0.0, 0.0]\nvelocity = [{mv}, 0.0, 0.0]\nradius = {r}\nmaterial = \"glass\"\n",
        h = header(3.0 * t_c, dt, 0.0, -1.0, 1.0),
        m = mat("glass", e, nu, rho, 1.0, c, 1.0),
        i = interaction("glass", "glass", rest, 0.0),
        heat = heating_on(293.15),
        x1 = -r - 2.0 * v * dt,
        x2 = r + 2.0 * v * dt,
        mv = -v,
    );
    let mut sim = sim_in(&dir, &text);
    let ke0 = sim.kinetic_energy();
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
    }
    let ke_loss = ke0 - sim.kinetic_energy() - sim.elastic_energy();
    let m_star = m / 2.0;
    let expected = 0.5 * m_star * (2.0 * v) * (2.0 * v) * (1.0 - rest * rest);
    Run {
        sim,
        expected,
        ke0,
        ke_loss,
        m,
        c,
    }
}

// Steel particle on a copper wall (docs/verification.md#heat-partition).
const STEEL: (f64, f64, f64, f64, f64, f64) = (200e9, 0.3, 7800.0, 50.0, 470.0, 1.0e-7); // E ν ρ λ c ρ_e
const COPPER: (f64, f64, f64, f64, f64, f64) = (120e9, 0.34, 8960.0, 400.0, 385.0, 1.7e-8);

/// A steel sphere R = 5 mm falling at v onto a copper flat_plate at z = 0.
fn wall_impact(rest: f64, spc: f64, v: f64, tracked: bool, tag: &str) -> Run {
    let (ep, nup, rhop, lp, cp, rep) = STEEL;
    let (ew, nuw, rhow, lw, cw, rew) = COPPER;
    let r = 0.005;
    let m = sphere_mass(rhop, r);
    let e_star = 1.0 / ((1.0 - nup * nup) / ep + (1.0 - nuw * nuw) / ew);
    let t_c = hertz_time(e_star, r, m, v);
    let dt = t_c / spc;
    let dir = scratch(&format!("heat-wall-{tag}-{rest}-{spc}-{tracked}"));
    let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let ht = if tracked {
        "heat_transfer = { thickness = 0.003 }\n"
    } else {
        ""
    };
    let text = format!(
        "{h}{mp}{mw}{i}{heat}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"copper\"\ntemperature = 293.15\n{ht}\
         [[particle]]\nid = 1\nposition = [0.0016, 0.0005, {z:e}]\nvelocity = [0.0, 0.0, {mv}]\nradius = {r}\nmaterial = \"steel\"\n",
        h = header(3.0 * t_c, dt, 0.0, -1.0, 1.0),
        mp = mat("steel", ep, nup, rhop, lp, cp, rep),
        mw = mat("copper", ew, nuw, rhow, lw, cw, rew),
        i = interaction("steel", "copper", rest, 0.0) + &interaction("steel", "steel", rest, 0.0),
        heat = heating_on(293.15),
        z = r + 2.0 * v * dt,
        mv = -v,
    );
    let mut sim = sim_in(&dir, &text);
    let ke0 = sim.kinetic_energy();
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
    }
    let ke_loss = ke0 - sim.kinetic_energy() - sim.elastic_energy();
    let expected = 0.5 * m * v * v * (1.0 - rest * rest);
    Run {
        sim,
        expected,
        ke0,
        ke_loss,
        m,
        c: cp,
    }
}

fn wall_modes(sim: &Simulation) -> [f64; 3] {
    let mut s = [0.0; 3];
    for m in sim.meshes() {
        if let Some(t) = &m.thermal {
            for h in &t.heat_received {
                for c in 0..3 {
                    s[c] += h[c];
                }
            }
        }
    }
    s
}

#[test]
fn normal_impact_two_spheres_heat_is_restitution_loss_split_in_halves() {
    let run = pp_impact(0.5, 100.0, 10.0, "t1");
    let sim = &run.sim;
    let q = sim.tally().generated();
    eprintln!(
        "pp e=0.5: heat {q:.7e} J, expected {:.7e}, KE loss {:.7e}, KE0 {:.4e}",
        run.expected, run.ke_loss, run.ke0
    );
    // docs/verification.md#impact-heat: 0.8796459 J, 4.464286e-2 K each
    close(
        "closed form vs the published value",
        run.expected,
        0.8796459,
        1e-6,
    );
    close("heat generated", q, run.expected, 0.005);
    close("heat generated vs the published value", q, 0.8796459, 0.005);
    close("KE loss vs heat", run.ke_loss, q, 0.005);
    let cols = sim.tally().particle_columns;
    assert_eq!(sim.tally().to_walls(), 0.0, "no wall in the case");
    for (c, col) in cols.iter().enumerate().skip(1) {
        assert!(
            col.abs() <= 1e-12 * q,
            "column {} = {:e}, want 0",
            c + 1,
            col
        );
    }
    let h = sim
        .particles()
        .heating
        .as_ref()
        .expect("track_heating = yes");
    let (a, b) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
    for (c, (ha, hb)) in h[a].iter().zip(&h[b]).enumerate().skip(1) {
        assert!(
            ha.abs() <= 1e-12 * q && hb.abs() <= 1e-12 * q,
            "column {}: {:e} {:e}",
            c + 1,
            ha,
            hb
        );
    }
    close("particle 1 share = ½", h[a][0], 0.5 * q, 1e-12);
    close("particle 2 share = ½", h[b][0], 0.5 * q, 1e-12);
    close("column 1 = Σ particles", h[a][0] + h[b][0], cols[0], 1e-12);
    let th = sim.particles().thermal.as_ref().unwrap();
    for k in [a, b] {
        let dt_k = th.temperature[k] - 293.15;
        eprintln!(
            "particle {}: ΔT = {dt_k:.7e} K (share {:.7e} J)",
            sim.particles().id[k],
            h[k][0]
        );
        close("ΔT vs the published value", dt_k, 4.464286e-2, 0.005);
        close("ΔT = share / (m c)", dt_k, h[k][0] / (run.m * run.c), 1e-9);
    }
}

#[test]
fn sphere_on_mesh_wall_heat_partitioned_by_beta() {
    let (_, _, _, lp, _, rep) = STEEL;
    let (_, _, _, lw, _, rew) = COPPER;
    let beta = beta_closed(rep, lp, rew, lw);
    assert!((beta - 0.482906).abs() < 5e-7, "β_p = {beta}");
    for tracked in [false, true] {
        let run = wall_impact(0.5, 100.0, 1.0, tracked, "t2");
        let sim = &run.sim;
        let q = sim.tally().generated();
        let h = sim.particles().heating.as_ref().unwrap();
        let p_share = h[0][3];
        let w = wall_modes(sim);
        eprintln!(
            "wall (tracked {tracked}): heat {q:.7e}, expected {:.7e}, KE loss {:.7e}, particle {p_share:.7e}, wall {:.7e}, ratio {:.9}",
            run.expected,
            run.ke_loss,
            w[0],
            p_share / q
        );
        close("heat generated", q, run.expected, 0.005);
        close("KE loss vs heat", run.ke_loss, q, 0.005);
        for c in [0, 1, 2, 4, 5] {
            assert!(
                h[0][c].abs() <= 1e-12 * q,
                "particle column {} = {:e}",
                c + 1,
                h[0][c]
            );
        }
        assert!(
            w[1].abs() <= 1e-12 * q && w[2].abs() <= 1e-12 * q,
            "wall tangential modes {:e} {:e}",
            w[1],
            w[2]
        );
        close("particle + wall = generated", p_share + w[0], q, 1e-12);
        close("wall modes tally", sim.tally().wall_modes[0], w[0], 1e-12);
        close("particle share / total = β_p", p_share / q, beta, 1e-12);
        // the particle's thermal energy: its heating share plus what the wall conducted in
        let th = sim.particles().thermal.as_ref().unwrap();
        let gained = (th.temperature[0] - 293.15) * run.m * run.c;
        close(
            "m c ΔT = share + conduction",
            gained,
            p_share + sim.tally().wall_conduction_to_particles,
            1e-8,
        );
        let wt = sim.meshes()[0].thermal.as_ref().unwrap();
        if tracked {
            let (_, _, rhow, _, cw, _) = COPPER;
            let stored: f64 = wt
                .temperature
                .iter()
                .zip(&sim.meshes()[0].topo.area)
                .map(|(t, a)| (t - 293.15) * rhow * cw * 0.003 * a)
                .sum();
            let received: f64 = wt
                .heat_received
                .iter()
                .map(|h| h[0] + h[1] + h[2])
                .sum::<f64>()
                + wt.conduction.iter().sum::<f64>();
            close(
                "tracked wall: Σ C ΔT = received + conducted",
                stored,
                received,
                1e-8,
            );
        } else {
            assert!(
                wt.temperature.iter().all(|&t| t == 293.15),
                "untracked wall temperature changed"
            );
        }
    }
}

#[test]
fn elastic_impacts_generate_no_heat() {
    let pp = pp_impact(1.0, 100.0, 10.0, "t3");
    let w = wall_impact(1.0, 100.0, 1.0, true, "t3");
    for (what, run) in [("pp", &pp), ("wall", &w)] {
        let q = run.sim.tally().generated();
        eprintln!("{what} e = 1: heat {q:e} J of KE0 {:e} J", run.ke0);
        assert!(
            q.abs() < 1e-9 * run.ke0,
            "{what}: heat {q:e} with e = 1 (KE0 {:e})",
            run.ke0
        );
    }
}

/// The heat error is the energy-consistency error of docs/physics.md#energy-consistency, |heat − mechanical
/// loss| / loss; it must converge as dt → 0. The error against ½ m* v² (1 − e²) is also
/// kept below 0.5 %, but it does not go to zero: the Hertz damping coefficient from ln e
/// realises e only to ~2e-4 (a property of the model, not of the heating).
#[test]
fn impact_heat_converges_with_dt() {
    let mut errs = Vec::new();
    for spc in [50.0, 200.0, 800.0] {
        let pp = pp_impact(0.5, spc, 10.0, "t4");
        let w = wall_impact(0.5, spc, 1.0, false, "t4");
        let (ep, ew) = (
            rel(pp.sim.tally().generated(), pp.expected),
            rel(w.sim.tally().generated(), w.expected),
        );
        let (mp, mw) = (
            rel(pp.sim.tally().generated(), pp.ke_loss),
            rel(w.sim.tally().generated(), w.ke_loss),
        );
        eprintln!("{spc} steps/contact: |heat − loss|/loss pp {mp:.3e}, wall {mw:.3e}; |heat − ½m*v²(1−e²)|/… pp {ep:.3e}, wall {ew:.3e}; KE loss vs closed form pp {:.3e}", rel(pp.ke_loss, pp.expected));
        assert!(
            ep < 0.005 && ew < 0.005,
            "heat vs closed form beyond 0.5 % at {spc} steps per contact"
        );
        assert!(
            mp < 0.005 && mw < 0.005,
            "energy consistency: heat vs loss within 0.5 % at {spc} steps per contact"
        );
        errs.push((mp, mw));
    }
    for k in 1..errs.len() {
        assert!(
            errs[k].0 < errs[k - 1].0,
            "pp heat error does not decrease: {errs:?}"
        );
        assert!(
            errs[k].1 < errs[k - 1].1,
            "wall heat error does not decrease: {errs:?}"
        );
    }
}

// Soft, very conductive, low-capacity spheres: the relaxation takes milliseconds.
const SOFT: (f64, f64, f64) = (1e7, 0.3, 2800.0);

#[test]
fn resting_sphere_relaxes_to_wall_temperature() {
    let (e, nu, rho) = SOFT;
    let (r, lp, lw, c) = (0.005, 100.0, 400.0, 1.0);
    let (t_w, t0) = (300.0, 400.0);
    let dt = 1e-5;
    let dir = scratch("heat-relax-wall");
    let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let text = format!(
        "{h}{mp}{mw}{i}{heat}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"w\"\ntemperature = {t_w}\n\
         [[particle]]\nid = 1\nposition = [0.0016, 0.0005, {r}]\nradius = {r}\nmaterial = \"p\"\ntemperature = {t_w}\n",
        h = header(1.0, dt, -9.81, -1.0, 1.0),
        mp = mat("p", e, nu, rho, lp, c, 1.0),
        mw = mat("w", e, nu, rho, lw, c, 1.0),
        i = interaction("p", "w", 0.1, 0.0) + &interaction("p", "p", 0.1, 0.0),
        heat = conduction_only(t_w),
    );
    let mut sim = sim_in(&dir, &text);
    sim.run_steps(5000).unwrap(); // 50 ms: settled
    let v = sim.particles().v[0].norm();
    assert!(v < 1e-6, "not settled: |v| = {v:e}");
    let z = sim.particles().x[0].z;
    let delta = r - z;
    let a2 = r * r - (r - delta) * (r - delta);
    let h_c = 4.0 * lp * lw / (lp + lw) * (PI * a2).sqrt();
    let cap = sphere_mass(rho, r) * c;
    let tau = cap / h_c;
    eprintln!("settled: δ = {delta:.5e} m, a = {:.5e} m, h_c = {h_c:.5e} W/K, m c = {cap:.5e} J/K, τ = {tau:.5e} s", a2.sqrt());
    assert!(delta > 0.0);
    let id = sim.particles().id[0];
    assert!(sim.set_temperature(id, t0));
    let start = sim.time();
    let mut worst: f64 = 0.0;
    while sim.time() - start < 2.0 * tau {
        sim.step().unwrap();
        if sim.steps_done().is_multiple_of(100) {
            let t = sim.time() - start;
            let got = (sim.particles().thermal.as_ref().unwrap().temperature[0] - t_w) / (t0 - t_w);
            let want = (-t / tau).exp();
            worst = worst.max(rel(got, want));
            assert!(
                rel(got, want) < 0.01,
                "t = {t:.4e}: (T − T_w)/(T0 − T_w) = {got:.6}, want {want:.6}"
            );
        }
    }
    let delta_end = r - sim.particles().x[0].z;
    eprintln!(
        "relaxation over 2τ: worst relative error {worst:.3e}; overlap drift {:.2e}",
        rel(delta_end, delta)
    );
}

/// Two spheres R = 5 mm (λ = 100, c = 1) stacked on a non-conducting plate, the lower at
/// 300 K, the upper at `t2`.
fn stacked_pair(tag: &str, t2: f64) -> Simulation {
    let (e, nu, rho) = SOFT;
    let (r, lp, c) = (0.005, 100.0, 1.0);
    let dir = scratch(tag);
    let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
    thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate").unwrap();
    let text = format!(
        "{h}{mp}{mw}{i}{heat}\
         [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"w\"\ntemperature = 300.0\n\
         [[particle]]\nid = 1\nposition = [0.0016, 0.0005, {r}]\nradius = {r}\nmaterial = \"p\"\ntemperature = 300.0\n\
         [[particle]]\nid = 2\nposition = [0.0016, 0.0005, {z2}]\nradius = {r}\nmaterial = \"p\"\ntemperature = {t2}\n",
        h = header(1.0, 1e-5, -9.81, -1.0, 1.0),
        mp = mat("p", e, nu, rho, lp, c, 1.0),
        mw = mat("w", e, nu, rho, 0.0, c, 1.0),
        i = interaction("p", "w", 0.1, 0.0) + &interaction("p", "p", 0.1, 0.0),
        heat = conduction_only(300.0),
        z2 = 3.0 * r,
    );
    sim_in(&dir, &text)
}

#[test]
fn stacked_spheres_conserve_thermal_energy() {
    let (_, _, rho) = SOFT;
    let (r, c) = (0.005, 1.0);
    let mut sim = stacked_pair("heat-relax-stack", 400.0);
    let energy = |s: &Simulation| {
        let th = s.particles().thermal.as_ref().unwrap();
        th.capacity
            .iter()
            .zip(&th.temperature)
            .map(|(c, t)| c * t)
            .sum::<f64>()
    };
    let e0 = energy(&sim);
    let cap = sphere_mass(rho, r) * c;
    close(
        "capacity = m c",
        sim.particles().thermal.as_ref().unwrap().capacity[0],
        cap,
        1e-12,
    );
    let mut worst: f64 = 0.0;
    for _ in 0..50 {
        sim.run_steps(100).unwrap();
        worst = worst.max(rel(energy(&sim), e0));
        assert!(
            rel(energy(&sim), e0) <= 1e-12,
            "Σ m c T drifted by {:.3e} relative",
            rel(energy(&sim), e0)
        );
    }
    let th = sim.particles().thermal.as_ref().unwrap();
    let (a, b) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
    let dtemp = th.temperature[b] - th.temperature[a];
    eprintln!("stack after 50 ms: T1 = {:.6}, T2 = {:.6}, ΔT = {dtemp:.4e} (from 100), worst Σ m c T drift {worst:.3e}", th.temperature[a], th.temperature[b]);
    assert!(
        dtemp > 0.0 && dtemp < 50.0,
        "the spheres did not relax: ΔT = {dtemp}"
    );
}

/// Two equal spheres resting on each other on a non-conducting plate, settled: their
/// temperature difference relaxes as `ΔT(t) = ΔT(0) exp(−h_c (1/C_1 + 1/C_2) t)`, with the
/// contact conductance `h_c = 4 λ λ / (λ + λ) · sqrt(π a²)`, `a² = R² − (d/2)²` from the
/// settled centre distance d (within 1 % over 2τ).
#[test]
fn stacked_spheres_relax_as_the_exact_exponential() {
    let (_, _, rho) = SOFT;
    let (r, lp, c) = (0.005, 100.0, 1.0);
    let mut sim = stacked_pair("heat-relax-stack-exp", 300.0);
    sim.run_steps(5000).unwrap(); // 50 ms: settled
    let (a, b) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
    let v = sim.particles().v[b].norm();
    assert!(v < 1e-6, "not settled: |v| = {v:e}");
    let d = (sim.particles().x[b] - sim.particles().x[a]).norm();
    let a2 = r * r - 0.25 * d * d;
    assert!(a2 > 0.0, "the spheres do not touch");
    let h_c = 4.0 * lp * lp / (lp + lp) * (PI * a2).sqrt();
    let cap = sphere_mass(rho, r) * c;
    let tau = 1.0 / (h_c * 2.0 / cap);
    assert!(sim.set_temperature(1, 300.0) && sim.set_temperature(2, 400.0));
    let start = sim.time();
    let mut worst: f64 = 0.0;
    while sim.time() - start < 2.0 * tau {
        sim.run_steps(100).unwrap();
        let t = sim.time() - start;
        let th = sim.particles().thermal.as_ref().unwrap();
        let got = (th.temperature[b] - th.temperature[a]) / 100.0;
        let want = (-t / tau).exp();
        worst = worst.max(rel(got, want));
        assert!(
            rel(got, want) < 0.01,
            "t = {t:.4e}: ΔT/ΔT0 = {got:.6}, want {want:.6}"
        );
    }
    eprintln!("stacked pair: d = {d:.6e} m, a = {:.4e} m, h_c = {h_c:.4e} W/K, τ = {tau:.4e} s: worst relative error over 2τ {worst:.3e}", a2.sqrt());
}

/// The knobs of [`pile`]; the default is the standard pile.
struct Pile<'a> {
    count: usize,
    end: f64,
    dt: f64,
    /// The box has a tracked temperature field.
    tracked: bool,
    wall_lambda: f64,
    wall_c: f64,
    /// Initial temperature of the particles and the box (K).
    t0: f64,
    mu: f64,
    rest: f64,
    normal: &'a str,
    wall_rho_e: f64,
}

impl Default for Pile<'_> {
    fn default() -> Self {
        Pile {
            count: 300,
            end: 0.08,
            dt: PILE_DT,
            tracked: true,
            wall_lambda: 45.0,
            wall_c: 470.0,
            t0: 293.15,
            mu: 0.5,
            rest: 0.6,
            normal: "hertz",
            wall_rho_e: 1.7e-7,
        }
    }
}

/// `count` spheres thrown into an open steel box, all heating on.
fn pile(tag: &str, knobs: &Pile) -> Simulation {
    Simulation::new(&pile_scene(tag, knobs))
}

/// The scene of [`pile`].
fn pile_scene(tag: &str, knobs: &Pile) -> Scene {
    let Pile {
        count,
        end,
        dt,
        tracked,
        wall_lambda,
        wall_c,
        t0,
        mu,
        rest,
        normal,
        wall_rho_e,
    } = *knobs;
    let dir = scratch(&format!("heat-pile-{tag}"));
    let bx = thermogran::mesh::generate::box_open_top([-0.03, -0.03, 0.0], [0.03, 0.03, 0.04], 4);
    thermogran::mesh::import::write_binary_stl(&dir.join("box.stl"), &bx, "box").unwrap();
    let ht = if tracked {
        "heat_transfer = { thickness = 0.002 }\n"
    } else {
        ""
    };
    let text = format!(
        "{h}{mp}{mw}{i}{heat}\
         [[mesh]]\nid = \"box\"\nfile = \"box.stl\"\nmaterial = \"steel\"\ntemperature = {t0}\n{ht}\
         [[insertion]]\nregion = {{ box = {{ min = [-0.025, -0.025, 0.005], max = [0.025, 0.025, 0.035] }} }}\ncount = {count}\nradius = {{ uniform = [0.0015, 0.002] }}\nmaterial = \"glass\"\nseed = 7\nvelocity = [0.3, -0.2, -0.5]\n",
        h = header(end, dt, -9.81, -0.2, 0.2),
        mp = mat("glass", 1e7, 0.3, 2500.0, 1.0, 840.0, 1e3),
        mw = mat("steel", 2e8, 0.29, 7800.0, wall_lambda, wall_c, wall_rho_e),
        i = interaction("glass", "glass", rest, mu) + &interaction("glass", "steel", rest, mu),
        heat = heating_on(t0).replace("hertz", normal),
    );
    scene_in(&dir, &text)
}

const PILE_DT: f64 = 5e-6;

fn shares(sim: &Simulation) -> (f64, f64) {
    let p: f64 = sim
        .particles()
        .heating
        .as_ref()
        .unwrap()
        .iter()
        .map(|h| h.iter().sum::<f64>())
        .sum();
    let w = wall_modes(sim);
    (p, w[0] + w[1] + w[2])
}

#[test]
fn particle_and_triangle_shares_sum_to_generated() {
    let mut sim = pile("identity", &Pile::default());
    assert_eq!(sim.particles().len(), 300);
    while sim.time() < sim.end_time() {
        sim.step().unwrap();
    }
    assert!(
        sim.removed().is_empty(),
        "particles left the domain: {:?}",
        sim.removed().len()
    );
    let (p, w) = shares(&sim);
    let g = sim.tally().generated();
    let c = sim.tally().particle_columns;
    eprintln!("pile: generated {g:.6e} J; particles {p:.6e}, triangles {w:.6e}; columns {c:?}; wall modes {:?}", sim.tally().wall_modes);
    for k in 0..6 {
        assert!(c[k] > 0.0, "column {} never heated: {c:?}", k + 1);
    }
    close(
        "Σ particle shares + Σ triangle shares = generated",
        p + w,
        g,
        1e-12,
    );
    close(
        "Σ particle shares = tally.to_particles",
        p,
        sim.tally().to_particles(),
        1e-12,
    );
    close(
        "Σ triangle shares = tally.to_walls",
        w,
        sim.tally().to_walls(),
        1e-12,
    );
}

/// Largest |KE + PE + elastic + heat − initial| over the run, and the initial kinetic
/// energy (the budget must close to 0.5 % of it).
fn budget(dt: f64, tag: &str, mu: f64, normal: &str) -> (f64, f64) {
    let knobs = Pile {
        dt,
        mu,
        normal,
        ..Pile::default()
    };
    // the energy the tangential stiffness change put in is reported, not hidden (docs/physics.md#stiffness-work)
    let mut sim = Simulation::with_options(&pile_scene(tag, &knobs), STIFFNESS_WORK);
    let total = |s: &Simulation| {
        s.kinetic_energy() + s.potential_energy() + s.elastic_energy() + s.tally().generated()
            - s.stiffness_work()
    };
    let (e0, ke0, pe0) = (total(&sim), sim.kinetic_energy(), sim.potential_energy());
    let every = (2e-4 / dt).round() as u64;
    let mut worst: f64 = 0.0;
    while sim.time() < sim.end_time() {
        sim.run_steps(every).unwrap();
        worst = worst.max((total(&sim) - e0).abs());
    }
    let reference = ke0;
    eprintln!(
        "budget {normal} μ = {mu} dt = {dt:e}: KE0 {ke0:.4e}, PE released {:.4e}, heat {:.4e}, stiffness work {:.4e}, KE end {:.3e}, elastic end {:.3e}, worst |ΔE| {worst:.4e} = {:.3e} of KE0",
        pe0 - sim.potential_energy(),
        sim.tally().generated(),
        sim.stiffness_work(),
        sim.kinetic_energy(),
        sim.elastic_energy(),
        worst / reference
    );
    (worst, reference)
}

fn budget_closes_and_converges(mu: f64, normal: &str, converge: bool) {
    let (w1, r1) = budget(PILE_DT, &format!("budget1-{normal}-{mu}"), mu, normal);
    let (w2, r2) = budget(PILE_DT / 2.0, &format!("budget2-{normal}-{mu}"), mu, normal);
    // 0.5 % of the initial kinetic energy at the finer step; the coarser one must meet it
    // too unless the error is shown to shrink with dt
    assert!(
        converge || w1 <= 0.005 * r1,
        "energy budget error {:.3e} of the initial kinetic energy at dt = {PILE_DT:e}",
        w1 / r1
    );
    assert!(
        w2 <= 0.005 * r2,
        "energy budget error {:.3e} of the initial kinetic energy at dt/2",
        w2 / r2
    );
    if converge {
        assert!(
            w2 / r2 < w1 / r1,
            "budget error does not shrink with dt: {:.3e} → {:.3e}",
            w1 / r1,
            w2 / r2
        );
    }
}

/// The multi-particle budget with every heating mode and μ = 0.5 under Hertz–Mindlin.
#[test]
fn energy_budget_closes_and_converges() {
    budget_closes_and_converges(0.5, "hertz", true);
}

/// Frictionless Hertz pile (normal damping only): the budget closes and converges.
#[test]
fn energy_budget_frictionless_closes_and_converges() {
    budget_closes_and_converges(0.0, "hertz", true);
}

/// Friction with a constant tangential stiffness (Hooke): the heating accounts for the
/// loss within 0.5 % of the initial kinetic energy at dt/2, and the error shrinks with dt
/// (with the Coulomb order's slip energies, evaluated with the force pass's velocities, the
/// coarse step's residual is first order in dt).
#[test]
fn energy_budget_with_friction_hooke_closes() {
    budget_closes_and_converges(0.5, "hooke", true);
}

#[test]
fn tracked_wall_temperature_is_received_energy_over_capacity() {
    // λ_wall = 0: no conduction with the walls, so the wall temperature cannot act back on
    // the particles and the two runs are the same mechanically. T0 = 1e-30 K keeps the
    // rounding of T below the rise of even the least heated triangle (at 293 K one ulp is
    // 6e-14 K, and some triangles rise by 1e-12 K).
    let (rho_w, c_w, thick, t0) = (7800.0, 1.0, 0.002, 1e-30);
    let run = |tracked: bool| {
        // wall resistivity = the particles': the wall takes β_w = ¼ of the heat
        let mut s = pile(
            &format!("tracked-{tracked}"),
            &Pile {
                end: 0.06,
                tracked,
                wall_lambda: 0.0,
                wall_c: c_w,
                t0,
                wall_rho_e: 1e3,
                ..Pile::default()
            },
        );
        while s.time() < s.end_time() {
            s.step().unwrap();
        }
        s
    };
    let tr = run(true);
    let un = run(false);
    let (wt, wu) = (
        tr.meshes()[0].thermal.as_ref().unwrap(),
        un.meshes()[0].thermal.as_ref().unwrap(),
    );
    let area = &tr.meshes()[0].topo.area;
    let (mut worst, mut heated, mut max_dt): (f64, usize, f64) = (0.0, 0, 0.0);
    for (k, &area_k) in area.iter().enumerate() {
        assert_eq!(
            wt.conduction[k], 0.0,
            "triangle {k}: conduction with λ_wall = 0"
        );
        let q = wt.heat_received[k][0] + wt.heat_received[k][1] + wt.heat_received[k][2];
        let want = q / (rho_w * c_w * thick * area_k);
        let got = wt.temperature[k] - t0;
        if q == 0.0 {
            assert_eq!(got, 0.0, "triangle {k} warmed without heat");
            continue;
        }
        heated += 1;
        max_dt = max_dt.max(got);
        worst = worst.max(rel(got, want));
        assert!(
            rel(got, want) <= 1e-9,
            "triangle {k}: ΔT {got:.12e}, received / C {want:.12e}"
        );
        assert_eq!(
            wu.temperature[k], t0,
            "untracked triangle {k} changed temperature"
        );
        assert_eq!(
            wu.heat_received[k], wt.heat_received[k],
            "triangle {k}: untracked and tracked runs received different heat"
        );
    }
    eprintln!("tracked wall: {heated} of {} triangles heated, max ΔT {max_dt:.4e} K, worst relative ΔT error {worst:.3e}", area.len());
    assert!(heated > 0);
    assert!(
        wu.heat_received.iter().any(|h| h[0] + h[1] + h[2] > 0.0),
        "untracked wall recorded nothing"
    );
    assert_eq!(tr.tally(), un.tally(), "tallies differ");
    let th = (
        tr.particles().thermal.as_ref().unwrap(),
        un.particles().thermal.as_ref().unwrap(),
    );
    assert_eq!(
        th.0.temperature, th.1.temperature,
        "particle temperatures differ"
    );
}

/// Every particle array (sorted by id) and every wall accumulator, as bits.
pub(crate) fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    let th = p.thermal.as_ref().unwrap();
    let h = p.heating.as_ref().unwrap();
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| p.id[k]);
    let mut out = Vec::new();
    for k in order {
        out.push(p.id[k]);
        for a in 0..3 {
            out.extend([p.x[k][a], p.v[k][a], p.omega[k][a]].map(f64::to_bits));
        }
        out.extend([p.radius[k], p.mass[k], th.temperature[k]].map(f64::to_bits));
        out.extend(h[k].map(f64::to_bits));
    }
    for m in sim.meshes() {
        let t = m.thermal.as_ref().unwrap();
        for k in 0..t.temperature.len() {
            out.extend([t.temperature[k], t.conduction[k]].map(f64::to_bits));
            out.extend(t.heat_received[k].map(f64::to_bits));
        }
    }
    let tl = sim.tally();
    out.extend(tl.particle_columns.map(f64::to_bits));
    out.extend(tl.wall_modes.map(f64::to_bits));
    out.push(tl.wall_conduction_to_particles.to_bits());
    out
}

#[test]
fn heated_run_is_bitwise_identical_on_1_and_2_threads() {
    // 600 particles so that the parallel loops really split (min chunk 256).
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut s = pile(
                    &format!("det-{threads}"),
                    &Pile {
                        count: 600,
                        end: 0.04,
                        ..Pile::default()
                    },
                );
                while s.time() < s.end_time() {
                    s.step().unwrap();
                }
                assert!(s.tally().to_walls() > 0.0 && s.tally().particle_columns[2] > 0.0);
                fingerprint(&s)
            })
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.len(), b.len());
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(
        first.is_none(),
        "1 and 2 threads differ first at word {first:?} of {}",
        a.len()
    );
}

/// A sphere resting on an untracked plate, both materials softened 1000× with
/// youngsModulusOriginal: the contact conductance is that of the real moduli at the same
/// force, `h_c = 4 λ_p λ_w / (λ_p + λ_w) √(π a²)` with `a² = 2Rδ − δ²` and δ the real
/// Hertz overlap under the weight, `δ = (3 m g / (4 Y*_real √R))^(2/3)`. Measured from one
/// explicit step: `ΔT_p = h_c (T_w − T_p) dt / (m c)`.
#[test]
fn softened_modulus_with_original_conducts_as_the_real_one() {
    let (nu, rho) = (0.3, 2800.0);
    let (y_soft, y_real) = (1e7, 1e10);
    let (r, lp, lw, c, g) = (0.002, 100.0, 400.0, 840.0, 9.81);
    let t_w = 300.0;
    let dt = 1e-5;
    let run = |original: Option<f64>, tag: &str| -> (f64, Option<String>) {
        let dir = scratch(&format!("heat-soft-{tag}"));
        let plate = thermogran::mesh::generate::flat_plate(4.0 * r, 6);
        thermogran::mesh::import::write_binary_stl(&dir.join("plate.stl"), &plate, "plate")
            .unwrap();
        let orig = original
            .map(|y| format!("youngsModulusOriginal = {y:e}\n"))
            .unwrap_or_default();
        let text = format!(
            "{h}{mp}{orig}{mw}{orig}{i}{heat}\
             [[mesh]]\nid = \"plate\"\nfile = \"plate.stl\"\nmaterial = \"w\"\ntemperature = {t_w}\n\
             [[particle]]\nid = 1\nposition = [0.0006, 0.0002, {r}]\nradius = {r}\nmaterial = \"p\"\ntemperature = {t_w}\n",
            h = header(1.0, dt, -g, -1.0, 1.0),
            mp = mat("p", y_soft, nu, rho, lp, c, 1.0),
            mw = mat("w", y_soft, nu, rho, lw, c, 1.0),
            i = interaction("p", "w", 0.1, 0.0) + &interaction("p", "p", 0.1, 0.0),
            heat = conduction_only(t_w),
        );
        let scene = scene_in(&dir, &text);
        let note = scene.timestep.thermal.as_ref().unwrap().note.clone();
        let mut sim = Simulation::new(&scene);
        sim.run_steps(5000).unwrap(); // 50 ms: settled
        let v = sim.particles().v[0].norm();
        assert!(v < 1e-6, "not settled: |v| = {v:e}");
        let t0 = t_w + 100.0;
        let id = sim.particles().id[0];
        assert!(sim.set_temperature(id, t0));
        sim.step().unwrap();
        let th = sim.particles().thermal.as_ref().unwrap();
        let h_c = th.capacity[0] * (th.temperature[0] - t0) / ((t_w - t0) * dt);
        (h_c, note)
    };
    let closed = |y: f64| {
        let y_star = 1.0 / (2.0 * (1.0 - nu * nu) / y);
        let f = sphere_mass(rho, r) * g;
        let delta = (3.0 * f / (4.0 * y_star * r.sqrt())).powf(2.0 / 3.0);
        let a2 = 2.0 * r * delta - delta * delta;
        4.0 * lp * lw / (lp + lw) * (PI * a2).sqrt()
    };
    let (h_corr, w_corr) = run(Some(y_real), "original");
    let (h_soft, w_soft) = run(None, "softened");
    eprintln!(
        "h_c: corrected {h_corr:.6e} W/K (closed form real {:.6e}), softened {h_soft:.6e} (closed form {:.6e})",
        closed(y_real),
        closed(y_soft)
    );
    close(
        "h_c with youngsModulusOriginal",
        h_corr,
        closed(y_real),
        1e-3,
    );
    close(
        "h_c with the softened modulus",
        h_soft,
        closed(y_soft),
        1e-3,
    );
    // the note (stated once with the thermal limits), only without youngsModulusOriginal
    let n = w_soft.expect("a note on the softened modulus");
    assert!(
        n.contains("softened youngsModulus") && n.contains("\"p\" (1e7 Pa)"),
        "{n}"
    );
    assert_eq!(w_corr, None);
}
