#!/usr/bin/env python3
"""Helper of bench/compare_liggghts.sh (standard library only).

  compare.py prepare CASE OUT_CASE MESH_DIR
      Read the thermogran case, apply the COMPARE_N / COMPARE_T_GATE / COMPARE_T_END
      overrides from the environment, point the meshes at MESH_DIR, write OUT_CASE and
      print the LIGGGHTS variables (`-var NAME VALUE ...`) of the same scene.

  compare.py timed JSON CMD ARGS...
      Run CMD, then write its wall time, CPU time (user + sys of the process and its
      children) and the load averages before and after into JSON. Exits with CMD's code.

  compare.py report OUT_CASE LIGGGHTS_LOG TG1_DIR TG2_DIR
      Parse LIGGGHTS' log (thermo rows, "Loop time" lines) and thermogran's status.csv
      and run summary (TG*_DIR/stderr.txt), print speed and physics side by side.

Particle-steps are counted the same way for both codes: the particle count at each
status/thermo row times the steps to the next row (trapezoid), over the timed loop only.
"""
import csv
import json
import os
import re
import resource
import subprocess
import sys
import time
import tomllib

# window of the "steady part" of the discharge: between the times at which these
# fractions of the inserted particles have left the domain
STEADY_FROM, STEADY_TO = 0.10, 0.50


def prepare(case_path, out_case, mesh_dir):
    text = open(case_path).read()
    case = tomllib.loads(text)
    sim = case["simulation"]
    n = int(os.environ.get("COMPARE_N", case["insertion"][0]["count"]))
    gate = next(m for m in case["mesh"] if m["id"] == "gate")
    hopper = next(m for m in case["mesh"] if m["id"] == "hopper")
    t_gate = float(os.environ.get("COMPARE_T_GATE", gate["remove_at"]))
    t_end = float(os.environ.get("COMPARE_T_END", sim["end_time"]))
    dt = float(sim["timestep"])
    t0 = float(case["enable_heat_transfer"]["initial_temperature"])
    if hopper["temperature"] != gate["temperature"]:
        sys.exit("compare.py: hopper and gate must have the same temperature (one Twall in LIGGGHTS)")
    t_wall = float(hopper["temperature"])
    status_every = float(case["output"]["status_every"])

    def sub(pattern, repl, s):
        s2, k = re.subn(pattern, repl, s, flags=re.M)
        if k != 1:
            sys.exit(f"compare.py: expected one match of {pattern!r} in {case_path}, found {k}")
        return s2

    text = sub(r"^count = .*$", f"count = {n}", text)
    text = sub(r"^remove_at = .*$", f"remove_at = {t_gate!r}", text)
    text = sub(r"^end_time = .*$", f"end_time = {t_end!r}", text)
    text = sub(r"^every = .*$", f"every = {t_end!r}", text)
    text = sub(r'^file = "meshes/hopper.stl"', f'file = "{mesh_dir}/hopper.stl"', text)
    text = sub(r'^file = "meshes/hopper_gate.stl"', f'file = "{mesh_dir}/hopper_gate.stl"', text)
    open(out_case, "w").write(text)

    steps = lambda t: int(round(t / dt))
    lvars = {
        "N": n,
        "dt": repr(dt),
        "nsettle": steps(t_gate),
        "nend": steps(t_end),
        "T0": repr(t0),
        "Twall": repr(t_wall),
        "hopper": f"{mesh_dir}/hopper_ascii.stl",
        "gate": f"{mesh_dir}/hopper_gate_ascii.stl",
        "nthermo": steps(status_every),
    }
    print(" ".join(f"-var {k} {v}" for k, v in lvars.items()))


def timed(json_path, cmd):
    load0 = os.getloadavg()
    t0 = time.monotonic()
    rc = subprocess.call(cmd)
    wall = time.monotonic() - t0
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    info = {"wall": wall, "cpu": ru.ru_utime + ru.ru_stime, "load_before": load0,
            "load_after": os.getloadavg(), "rc": rc}
    json.dump(info, open(json_path, "w"))
    sys.exit(rc)


# ---------------------------------------------------------------------------------------


def read_liggghts(log_path):
    """Thermo rows (dicts, by step; the first row of each run repeats the last one of the
    previous run and is dropped) and the Loop time lines (seconds, steps, atoms)."""
    rows, loops, header = {}, [], None
    for line in open(log_path, errors="replace"):
        w = line.split()
        if w[:2] == ["Step", "Atoms"]:
            header = w
            continue
        m = re.match(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", line)
        if m:
            loops.append(
                {"seconds": float(m.group(1)), "procs": int(m.group(2)),
                 "steps": int(m.group(3)), "atoms": int(m.group(4))}
            )
            header = None
            continue
        if header and len(w) == len(header):
            try:
                vals = [float(x) for x in w]
            except ValueError:
                header = None
                continue
            r = dict(zip(header, vals))
            rows.setdefault(int(r["Step"]), r)
    series = [rows[k] for k in sorted(rows)]
    return series, loops


def read_thermogran(dirname):
    with open(os.path.join(dirname, "status.csv")) as f:
        series = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    err = open(os.path.join(dirname, "stderr.txt")).read()
    m = re.search(r"finished (\d+) steps to t = (\S+) s in (\S+) s", err)
    if not m:
        sys.exit(f"compare.py: no run summary in {dirname}/stderr.txt:\n{err[-2000:]}")
    return series, {"steps": int(m.group(1)), "seconds": float(m.group(3))}


def particle_steps(steps, counts, lo, hi):
    """Sum over rows with lo <= step <= hi of the trapezoid of the particle count."""
    tot = 0.0
    for k in range(len(steps) - 1):
        if steps[k] >= lo and steps[k + 1] <= hi:
            tot += 0.5 * (counts[k] + counts[k + 1]) * (steps[k + 1] - steps[k])
    return tot


def crossing(t, removed, level):
    """First time (linear interpolation) at which removed(t) reaches level, or None."""
    for k in range(1, len(t)):
        if removed[k] >= level > removed[k - 1] or (removed[k] >= level and k == 1):
            r0, r1 = removed[k - 1], removed[k]
            return t[k - 1] + (level - r0) / (r1 - r0) * (t[k] - t[k - 1]) if r1 > r0 else t[k]
    return None


def slope(t, y):
    n = len(t)
    mt, my = sum(t) / n, sum(y) / n
    sxx = sum((a - mt) ** 2 for a in t)
    return sum((a - mt) * (b - my) for a, b in zip(t, y)) / sxx if sxx > 0 else float("nan")


def discharge(t, removed, n):
    ta, tb = crossing(t, removed, STEADY_FROM * n), crossing(t, removed, STEADY_TO * n)
    if ta is None or tb is None:
        return None
    sel = [(a, b) for a, b in zip(t, removed) if ta <= a <= tb]
    if len(sel) < 3:
        return {"rate": (STEADY_TO - STEADY_FROM) * n / (tb - ta), "ta": ta, "tb": tb}
    return {"rate": slope([a for a, _ in sel], [b for _, b in sel]), "ta": ta, "tb": tb}


def at_time(t, y, when):
    k = min(range(len(t)), key=lambda i: abs(t[i] - when))
    return y[k], t[k]


def rel(a, b):
    return (a - b) / b if b else float("nan")


def report(case_path, log_path, tg1, tg2):
    case = tomllib.load(open(case_path, "rb"))
    dt = float(case["simulation"]["timestep"])
    n = int(case["insertion"][0]["count"])
    t_gate = float(next(m for m in case["mesh"] if m["id"] == "gate")["remove_at"])
    t_end = float(case["simulation"]["end_time"])
    t0 = float(case["enable_heat_transfer"]["initial_temperature"])

    # ---- LIGGGHTS
    lser, loops = read_liggghts(log_path)
    if len(loops) != 3:
        sys.exit(f"compare.py: expected 3 runs in {log_path} (insert, settle, discharge), found {len(loops)}")
    timed = loops[1:]  # run 1 only inserts the particles
    l_first = int(lser[0]["Step"]) + loops[0]["steps"]
    l_last = l_first + sum(lp["steps"] for lp in timed)
    lser = [r for r in lser if r["Step"] >= l_first]
    l_steps = [int(r["Step"]) for r in lser]
    l_count = [r["Atoms"] for r in lser]
    if l_count[0] != n:
        print(f"WARNING: LIGGGHTS inserted {l_count[0]:.0f} particles, not {n}")
    l_ps = particle_steps(l_steps, l_count, l_first, l_last)
    l_sec = sum(lp["seconds"] for lp in timed)
    l_t = [s * dt for s in l_steps]
    l_removed = [n - c for c in l_count]
    l_T = [r["Tmean"] for r in lser]
    l_ke = [r["KinEng"] + r["rke"] for r in lser]

    # ---- thermogran
    t1, s1 = read_thermogran(tg1)
    t2, s2 = read_thermogran(tg2)
    g_steps = [int(r["step"]) for r in t1]
    g_count = [r["particles"] for r in t1]
    g_ps = particle_steps(g_steps, g_count, 0, s1["steps"])
    g_t = [r["time"] for r in t1]
    g_removed = [r["removed"] for r in t1]
    g_T = [r["mean_temperature"] for r in t1]
    g_ke = [r["kinetic_energy"] for r in t1]
    same = open(os.path.join(tg1, "status.csv")).read() == open(os.path.join(tg2, "status.csv")).read()

    l_rate, g_rate = l_ps / l_sec, g_ps / s1["seconds"]
    g2_rate = g_ps / s2["seconds"]

    print()
    print(f"=== hopper discharge, {n} spheres, dt = {dt:g} s, gate removed at {t_gate:g} s, end {t_end:g} s")
    print()
    print("--- speed (timed loop only; particle-steps = sum of particles x steps)")
    print(f"LIGGGHTS   1 core : {l_ps:.4e} particle-steps in {l_sec:8.2f} s -> {l_rate:.4e} particle-steps/s "
          f"(Loop time {timed[0]['seconds']:.2f} s settle + {timed[1]['seconds']:.2f} s discharge)")
    print(f"thermogran 1 thread: {g_ps:.4e} particle-steps in {s1['seconds']:8.2f} s -> {g_rate:.4e} particle-steps/s")
    print(f"thermogran 2 threads: {g_ps:.4e} particle-steps in {s2['seconds']:8.2f} s -> {g2_rate:.4e} particle-steps/s")
    print(f"ratio thermogran / LIGGGHTS, one core     : {g_rate / l_rate:.3f}")
    print(f"thermogran speed-up 2 threads / 1 thread  : {s1['seconds'] / s2['seconds']:.3f}")
    print(f"thermogran 1- and 2-thread status.csv bitwise identical: {'yes' if same else 'NO'}")
    # the machine may be shared: CPU time (whole process, setup included) and load averages
    procs = [("LIGGGHTS", os.path.join(os.path.dirname(log_path), "process.json"), l_ps),
             ("thermogran 1 thread", os.path.join(tg1, "process.json"), g_ps),
             ("thermogran 2 threads", os.path.join(tg2, "process.json"), g_ps)]
    print("process wall / CPU time (user + sys, whole process incl. setup), load average before -> after:")
    cpu_rate = {}
    for name, path, ps in procs:
        if not os.path.exists(path):
            print(f"   {name}: no {path}")
            continue
        p = json.load(open(path))
        cpu_rate[name] = ps / p["cpu"]
        print(f"   {name:21s}: wall {p['wall']:8.2f} s, CPU {p['cpu']:8.2f} s ({p['cpu'] / p['wall']:.2f} cores busy), "
              f"load {p['load_before'][0]:.2f} -> {p['load_after'][0]:.2f}; "
              f"{ps / p['cpu']:.4e} particle-steps per CPU-second")
    if "LIGGGHTS" in cpu_rate and "thermogran 1 thread" in cpu_rate:
        print(f"ratio thermogran / LIGGGHTS per CPU-second (insensitive to other load): "
              f"{cpu_rate['thermogran 1 thread'] / cpu_rate['LIGGGHTS']:.3f}")
    print()
    print("--- physics")
    lq, gq = discharge(l_t, l_removed, n), discharge(g_t, g_removed, n)

    def fmt_q(q):
        if q is None:
            return "n/a (fewer than %.0f%% discharged)" % (100 * STEADY_TO)
        return f"{q['rate']:9.1f} particles/s  (window {q['ta']:.3f}-{q['tb']:.3f} s)"

    first = lambda t, r: next((a for a, b in zip(t, r) if b > 0), float("nan"))
    print(f"first particle removed at   : LIGGGHTS {first(l_t, l_removed):.3f} s, thermogran {first(g_t, g_removed):.3f} s")
    print(f"discharge rate, {100*STEADY_FROM:.0f}-{100*STEADY_TO:.0f}% of N out:")
    print(f"   LIGGGHTS   {fmt_q(lq)}")
    print(f"   thermogran {fmt_q(gq)}")
    if lq and gq:
        print(f"   thermogran vs LIGGGHTS: {100 * rel(gq['rate'], lq['rate']):+.1f} %")
    lr_end, _ = at_time(l_t, l_removed, t_end)
    gr_end, _ = at_time(g_t, g_removed, t_end)
    print(f"removed by t = {t_end:g} s   : LIGGGHTS {lr_end:.0f}, thermogran {gr_end:.0f} "
          f"({100 * rel(gr_end, lr_end):+.1f} %)")
    lke, _ = at_time(l_t, l_ke, t_gate)
    gke, _ = at_time(g_t, g_ke, t_gate)
    print(f"kinetic energy at gate opening (settledness): LIGGGHTS {lke:.3e} J, thermogran {gke:.3e} J")
    for label, when in (("gate opening (settled bed)", t_gate), ("end", t_end)):
        lT, lt = at_time(l_t, l_T, when)
        gT, gt = at_time(g_t, g_T, when)
        lc, _ = at_time(l_t, l_count, when)
        gc, _ = at_time(g_t, g_count, when)
        if lc == 0 or gc == 0:
            print(f"mean particle temperature at {label}: n/a (no particles left)")
            continue
        print(f"mean particle temperature at {label}, t = {gt:.3f} s "
              f"(LIGGGHTS {lc:.0f}, thermogran {gc:.0f} particles in the domain):")
        print(f"   LIGGGHTS {lT:.5f} K (rise {lT - t0:.5f} K), thermogran {gT:.5f} K (rise {gT - t0:.5f} K); "
              f"rise thermogran vs LIGGGHTS {100 * rel(gT - t0, lT - t0):+.1f} %")
    # one CSV with both time series, for plots
    out = os.path.join(os.path.dirname(os.path.abspath(tg1)), "series.csv")
    with open(out, "w") as f:
        f.write("time,liggghts_particles,liggghts_mean_temperature,thermogran_particles,thermogran_mean_temperature\n")
        lmap = {round(a, 9): (c, T) for a, c, T in zip(l_t, l_count, l_T)}
        for a, c, T in zip(g_t, g_count, g_T):
            lc, lT = lmap.get(round(a, 9), (float("nan"), float("nan")))
            f.write(f"{a:.5f},{lc:.0f},{lT:.6f},{c:.0f},{T:.6f}\n")
    print()
    print(f"time series of both codes: {out}")


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "prepare":
        prepare(*sys.argv[2:])
    elif len(sys.argv) >= 4 and sys.argv[1] == "timed":
        timed(sys.argv[2], sys.argv[3:])
    elif len(sys.argv) == 6 and sys.argv[1] == "report":
        report(*sys.argv[2:])
    else:
        sys.exit(__doc__)
