#!/usr/bin/env python3
"""Scaling runs of the lattice-filled settled box (bench/README.md, "Scaling"): thermogran
with 1 and 2 threads (each its own process) and LIGGGHTS with 1 and 2 MPI ranks (`mpirun
-np 1` and `-np 2`), on the same scene, for each particle count given; with --mpi-ranks,
also thermogran's `--features mpi` binary running the scene's case (`thermogran run`) under
`mpirun -np R`, one thread per rank, and alone with 2 threads. Appends one row per run to
bench/scaling.csv and prints it: the wall-time speed of the timed steps, and the
particle-steps of the whole run (settling and timed steps) per CPU second of the whole
process (user + system, all threads and ranks), which the other jobs of a shared machine
change far less than the wall time. Standard library only (python 3.11+, for tomllib).

  python3 bench/scaling.py [--settle S] [--steps M] [--skip-liggghts] [--skip-thermogran]
                           [--mpi-ranks 1,2 [--mpi-binary PATH] [--output-every K]]
                           N [N ...]

The ranks' case (`out/scaling/N/ranks.toml`) runs S + M steps and writes what a production
run writes, rarely enough that the run measures the step: a frame (the particles' and the
walls' fields in result.h5) and a checkpoint every K steps (default 250), a status row
(`status.csv`: time, step, particles, kinetic energy) every K / 2 steps, and the closing
frame, row and checkpoint at the end.

The rank comparison on its own, as the lead retakes it (both particle counts, 1 rank, 2
ranks and 2 threads, in that order):

  python3 bench/scaling.py --skip-liggghts --skip-thermogran --settle 200 --steps 800 \
      --mpi-ranks 1,2 10000 100000

Needs target/release/thermogran (cargo build --release) and, unless --skip-liggghts,
LIGGGHTS (Debian package liggghts) with mpirun; --mpi-ranks needs the `--features mpi`
binary (cargo build --release --features mpi --target-dir target/mpi, the default
--mpi-binary) and mpirun. A rank count the scene's domain cannot be cut into is reported
and skipped.
"""
import argparse
import csv
import datetime
import math
import os
import re
import subprocess
import sys
import tomllib

BENCH = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(BENCH)
TG = os.path.join(ROOT, "target", "release", "thermogran")
CSV = os.path.join(BENCH, "scaling.csv")
COLUMNS = ["date", "code", "particles", "ranks", "threads", "settle_steps", "timed_steps",
           "seconds", "particle_steps_per_s", "peak_rss_kb", "bytes_per_particle",
           "load_before", "pair_contacts", "cpu_seconds", "particle_steps_per_cpu_s"]
# the lattice of `fill = "lattice"` (engine/src/setup/insertion.rs): spacing 2.1 r, jitter 0.05 r
RADIUS = 0.001
SPACING = 2.1 * RADIUS
JITTER = 0.05 * RADIUS
MARGIN = RADIUS + JITTER


def timed(cmd, cwd=None):
    """Run cmd under /usr/bin/time -v; its output, the peak resident set (kB) and the CPU
    seconds (user + system)."""
    out, rss, cpu, _ = timed_run(cmd, cwd)
    return out, rss, cpu


def timed_run(cmd, cwd=None, refused=None):
    """timed(), and the wall seconds. A failure exits, unless its output matches the
    pattern `refused`: then None."""
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd, cwd=cwd, capture_output=True, text=True)
    if p.returncode != 0:
        if refused and re.search(refused, p.stderr):
            return None
        sys.stderr.write(p.stdout[-3000:] + p.stderr[-3000:])
        raise SystemExit(f"scaling.py: {' '.join(cmd[:3])} … failed ({p.returncode})")
    rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr).group(1))
    cpu = sum(float(re.search(rf"{k} time \(seconds\): ([\d.]+)", p.stderr).group(1))
              for k in ("User", "System"))
    clock = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", p.stderr)
    wall = 0.0
    for part in clock.group(1).split(":"):
        wall = 60 * wall + float(part)
    return p.stdout + p.stderr, rss, cpu, wall


MPIRUN = ["mpirun", "--allow-run-as-root", "--oversubscribe"]


def liggghts_vars(case, box_ascii, n, settle, steps):
    """The -var arguments of in.settled_box for the thermogran bench case `case`."""
    dom = case["simulation"]["domain"]
    reg = case["insertion"][0]["region"]["box"]
    lo, hi = reg["min"], reg["max"]
    per_axis = [math.floor((hi[k] - lo[k] - 2 * MARGIN) / SPACING) + 1 for k in range(2)]
    per_layer = per_axis[0] * per_axis[1]
    layers = max(1, round(n / per_layer))
    first = [lo[k] + MARGIN for k in range(3)]
    last = [first[0] + (per_axis[0] - 1) * SPACING, first[1] + (per_axis[1] - 1) * SPACING,
            first[2] + (layers - 1) * SPACING]
    v = {
        "xlo": dom["min"][0], "xhi": dom["max"][0], "ylo": dom["min"][1],
        "yhi": dom["max"][1], "zlo": dom["min"][2],
        # LIGGGHTS drops mesh elements outside its box: reach above the box's top
        # (src/bench.rs: max(region top + 0.05, 0.2)); no sphere goes there
        "zhi": max(dom["max"][2], max(hi[2] + 0.05, 0.2) + 0.001),
        "ilo": first[0] - SPACING / 2, "ihi": last[0] + SPACING / 2,
        "jlo": first[1] - SPACING / 2, "jhi": last[1] + SPACING / 2,
        "klo": first[2] - SPACING / 2, "khi": last[2] + SPACING / 2,
        "d": SPACING, "jit": JITTER, "box": box_ascii, "nsettle": settle, "nsteps": steps,
    }
    # lattice points at (i + origin) d: put them on the first sites
    origin = [(first[k] / SPACING) % 1.0 for k in range(3)]
    args = []
    for k, val in v.items():
        args += ["-var", k, str(val)]
    return args, origin, layers * per_layer


def load():
    return open("/proc/loadavg").read().split()[0]


def row(code, n, ranks, threads, settle, steps, seconds, rss, cpu, contacts=""):
    rate = n * steps / seconds if seconds > 0 else 0.0
    r = {
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M"),
        "code": code, "particles": n, "ranks": ranks, "threads": threads,
        "settle_steps": settle, "timed_steps": steps, "seconds": f"{seconds:.3f}",
        "particle_steps_per_s": f"{rate:.4e}", "peak_rss_kb": rss,
        "bytes_per_particle": f"{rss * 1024 / n:.0f}", "load_before": LOAD[0],
        "pair_contacts": contacts, "cpu_seconds": f"{cpu:.1f}",
        "particle_steps_per_cpu_s": f"{n * (settle + steps) / cpu:.4e}",
    }
    new = not os.path.exists(CSV)
    with open(CSV, "a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        if new:
            w.writeheader()
        w.writerow(r)
    print(", ".join(f"{k}={r[k]}" for k in COLUMNS), flush=True)


LOAD = ["?"]


def thermogran(n, settle, steps):
    """thermogran on 1 and 2 threads, each its own process (its own peak memory and CPU
    time): a row each."""
    for t in (1, 2):
        LOAD[0] = load()
        out, rss, cpu = timed([TG, "bench", "--particles", str(n), "--fill", "lattice",
                               "--settle", str(settle), "--steps", str(steps),
                               "--threads", str(t)])
        m = re.search(rf"^{t} thread\(s\): (\d+) particles, (\d+) steps in [\d.]+ s: "
                      r"([\d.e+-]+) particle-steps/s \((\d+) pair contacts", out, re.M)
        n_t, timed_steps, rate = int(m.group(1)), int(m.group(2)), float(m.group(3))
        row("thermogran", n_t, 1, t, settle, timed_steps, n_t * timed_steps / rate, rss, cpu,
            m.group(4))


def thermogran_ranks(n, settle, steps, ranks, binary, work, every):
    """The `--features mpi` binary on the scene's case, cut to settle + steps steps, with a
    frame and a checkpoint every `every` steps and a status row every `every` / 2: under
    `mpirun -np R` with one thread per rank (a row per rank count that runs, a line for
    one it refuses), then alone with 2 threads (one process, a row). The speed is that of
    the run loop (the summary's "finished … in X s": all steps and outputs, without the
    scene's set-up), the CPU time the whole process's."""
    text = open(os.path.join(work, "bench.toml")).read()
    case = tomllib.loads(text)
    dt = case["simulation"]["timestep"]
    end = (settle + steps) * dt
    text = re.sub(r"(?m)^end_time = .*$", f"end_time = {end!r}", text, count=1)
    text += (f"\n[output]\nevery = {every * dt!r}\n"
             f"status_every = {max(1, every // 2) * dt!r}\n")
    path = os.path.join(work, "ranks.toml")
    open(path, "w").write(text)
    n_case = sum(i["count"] for i in case["insertion"])
    runs = [(r, 1, MPIRUN + ["-np", str(r), binary]) for r in ranks] + [(1, 2, [binary])]
    for r, t, launcher in runs:
        LOAD[0] = load()
        cmd = launcher + ["run", path, "--output", f"ranks-{r}-{t}", "--threads", str(t), "--quiet",
                          "--overwrite"]
        got = timed_run(cmd, cwd=work, refused=r"error: \d+ ranks cannot share the domain")
        if got is None:
            print(f"scaling.py: the scene's domain cannot be cut into {r} ranks: no row",
                  flush=True)
            continue
        out, rss, cpu, _ = got
        m = re.search(r"finished (\d+) steps to t = [\d.]+ s in ([\d.]+) s", out)
        stages = re.search(r"time per stage: (.*)", out)
        if stages:
            print(f"  {r} rank(s), {t} thread(s), rank 0: {stages.group(1)}", flush=True)
        row("thermogran run", n_case, r, t, 0, int(m.group(1)), float(m.group(2)), rss, cpu)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--settle", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--skip-liggghts", action="store_true")
    ap.add_argument("--skip-thermogran", action="store_true")
    ap.add_argument("--mpi-ranks", default="",
                    help="comma-separated rank counts for the --features mpi binary")
    ap.add_argument("--mpi-binary",
                    default=os.path.join(ROOT, "target", "mpi", "release", "thermogran"))
    ap.add_argument("--output-every", type=int, default=250,
                    help="steps between the ranks' case's frames and checkpoints "
                         "(status rows every half of it)")
    ap.add_argument("counts", type=int, nargs="+")
    a = ap.parse_args()
    for n in a.counts:
        work = os.path.join(ROOT, "out", "scaling", str(n))
        os.makedirs(work, exist_ok=True)
        subprocess.run([TG, "bench", "--particles", str(n), "--fill", "lattice",
                        "--write-case", work], check=True, capture_output=True)
        case = tomllib.load(open(os.path.join(work, "bench.toml"), "rb"))
        if not a.skip_thermogran:
            thermogran(n, a.settle, a.steps)
        if a.mpi_ranks:
            ranks = [int(r) for r in a.mpi_ranks.split(",")]
            thermogran_ranks(n, a.settle, a.steps, ranks, os.path.abspath(a.mpi_binary), work,
                             a.output_every)
        if a.skip_liggghts:
            continue
        box = os.path.join(work, "box_ascii.stl")
        subprocess.run([sys.executable, os.path.join(BENCH, "stl_to_ascii.py"),
                        os.path.join(work, "box.stl"), box], check=True, capture_output=True)
        args, origin, n_l = liggghts_vars(case, box, n, a.settle, a.steps)
        script = open(os.path.join(BENCH, "liggghts", "in.settled_box")).read()
        script = script.replace("origin 0.0 0.0 0.0", "origin " + " ".join(f"{o:.9f}" for o in origin))
        inp = os.path.join(work, "in.settled_box")
        open(inp, "w").write(script)
        for ranks in (1, 2):
            LOAD[0] = load()
            cmd = MPIRUN + ["-np", str(ranks), "liggghts", "-in", inp, "-log", f"log.{ranks}",
                            "-echo", "none"] + args
            out, rss, cpu = timed(cmd, cwd=work)
            loops = re.findall(r"Loop time of ([\d.e+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", out)
            sec, _, steps, atoms = loops[-1]
            row("liggghts", int(atoms), ranks, 1, a.settle, int(steps), float(sec), rss, cpu)


if __name__ == "__main__":
    main()
