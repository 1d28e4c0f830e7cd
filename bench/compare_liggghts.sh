#!/usr/bin/env bash
# Run the same hopper discharge in LIGGGHTS and in thermogran on this machine and print
# the speed (particle-steps/s, thermogran/LIGGGHTS on one core, thermogran's 2-thread
# speed-up) and the physics (discharge rate, mean particle temperature) of both.
# See bench/README.md.
#
#   bash bench/compare_liggghts.sh            the full comparison (10,000 spheres, 1.0 s)
#
# Environment (all optional):
#   COMPARE_N=2000        particles (default: the case's count, 10000)
#   COMPARE_T_GATE=0.3    time the gate is removed (default: the case's remove_at)
#   COMPARE_T_END=1.0     end time (default: the case's end_time)
#   COMPARE_OUT=DIR       output directory (default: out/compare_liggghts)
#   COMPARE_NICE=10       niceness of the runs (default 10; the machine is shared)
#   COMPARE_SKIP=liggghts,tg2   skip runs whose output is already in COMPARE_OUT
set -euo pipefail

bench="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$bench")"
out="${COMPARE_OUT:-$root/out/compare_liggghts}"
nice_cmd=(nice -n "${COMPARE_NICE:-10}")
skip="${COMPARE_SKIP:-}"
t_script=$(date +%s)

say() { printf '\n[compare] %s\n' "$*" >&2; }
skipped() { [[ ",$skip," == *",$1,"* ]]; }

# ---- 1. LIGGGHTS (Debian package `liggghts`, binary /usr/bin/liggghts)
if ! command -v liggghts >/dev/null 2>&1; then
    say "LIGGGHTS not found: installing the Debian package liggghts"
    if [[ $(id -u) -eq 0 ]]; then
        apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q liggghts
    elif command -v sudo >/dev/null 2>&1; then
        sudo apt-get update -q && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -q liggghts
    else
        echo "compare_liggghts.sh: liggghts is not installed and neither root nor sudo is available" >&2
        echo "  install it with: apt-get install liggghts" >&2
        exit 1
    fi
fi
command -v python3 >/dev/null || { echo "compare_liggghts.sh: needs python3 (3.11+, for tomllib)" >&2; exit 1; }

# ---- 2. thermogran, release build
say "building thermogran (release)"
(cd "$root" && "${nice_cmd[@]}" cargo build --release --locked --quiet)
tg="$root/target/release/thermogran"

# ---- 3. meshes: the project's generators (metres), and ASCII copies for LIGGGHTS
mkdir -p "$out"
"$tg" make-meshes "$bench/meshes" >/dev/null
python3 "$bench/stl_to_ascii.py" "$bench/meshes/hopper.stl" "$bench/meshes/hopper_ascii.stl" >&2
python3 "$bench/stl_to_ascii.py" "$bench/meshes/hopper_gate.stl" "$bench/meshes/hopper_gate_ascii.stl" >&2

# ---- 4. the scene: a copy of the case with the overrides, and LIGGGHTS' variables
case="$out/hopper_compare.toml"
read -r -a lvars <<<"$(python3 "$bench/compare.py" prepare "$bench/hopper_compare.toml" "$case" "$bench/meshes")"
"$tg" check "$case" | sed -n '1,6p' >&2

# ---- 5. LIGGGHTS, serial
if ! skipped liggghts; then
    say "LIGGGHTS, 1 process, OMP_NUM_THREADS=1: ${lvars[*]}"
    rm -rf "$out/liggghts" && mkdir -p "$out/liggghts"
    t=$(date +%s)
    (cd "$out/liggghts" && OMP_NUM_THREADS=1 python3 "$bench/compare.py" timed process.json \
        "${nice_cmd[@]}" liggghts -in "$bench/liggghts/in.hopper_compare" \
        -log log.liggghts -echo none "${lvars[@]}" >screen.txt 2>&1) || {
        tail -20 "$out/liggghts/screen.txt" >&2; exit 1; }
    say "LIGGGHTS done in $(( $(date +%s) - t )) s"
fi

# ---- 6. thermogran, 1 thread and 2 threads
for n in 1 2; do
    if skipped "tg$n"; then continue; fi
    say "thermogran --threads $n"
    t=$(date +%s)
    OMP_NUM_THREADS=1 python3 "$bench/compare.py" timed "$out/tg$n.json" \
        "${nice_cmd[@]}" "$tg" run "$case" --threads "$n" --output "$out/tg$n" \
        --overwrite --quiet 2>"$out/tg$n.stderr" || { tail -20 "$out/tg$n.stderr" >&2; exit 1; }
    cp "$out/tg$n.stderr" "$out/tg$n/stderr.txt"
    cp "$out/tg$n.json" "$out/tg$n/process.json"
    tail -1 "$out/tg$n.stderr" >&2
    say "thermogran --threads $n done in $(( $(date +%s) - t )) s"
done

# ---- 7. the figures
python3 "$bench/compare.py" report "$case" "$out/liggghts/log.liggghts" "$out/tg1" "$out/tg2" | tee "$out/report.txt"
echo "whole script: $(( $(date +%s) - t_script )) s (load average at the end: $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$out/report.txt"
