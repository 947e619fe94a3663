#!/usr/bin/env bash
# drivecycle against NREL FASTSim 3 (PyPI fastsim 3.1.0) on FASTSim's own vehicle, in one run:
# the 2022 Renault Zoe ZE50 that `fastsim` ships, written out by FASTSim (`to_yaml()`) and
# imported by drivecycle as `drivecycle vehicle import` does, on UDDS and HWFET. In-process:
# our `simulate_summary` (crates/sim/examples/sim_time.rs, median of RUNS) against FASTSim's
# `SimDrive.run()` (scripts/fastsim_bench.py, median of 20; its wall-clock time and its CPU time,
# which a loaded machine inflates far less: a 60 ms run is preempted, a 0.2 ms one mostly not,
# so on a busy machine compare against the CPU time), each with the vehicle's defaults
# (ours: adaptive sub-steps, docs/vehicle.md `[solver]`) and ours also at one step per sample.
# As a user runs it: `drivecycle sim CYCLE --vehicle zoe.toml --json` against a Python process
# that imports fastsim, loads the vehicle and the cycle and runs, with peak memory (GNU time).
#   scripts/bench-fastsim.sh          (RUNS=300 by default)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}"
runs=${RUNS:-300}
python3 -c 'import fastsim' 2>/dev/null || python3 -m pip install --quiet 'fastsim==3.1.0'
out=$(mkdir -p "$CARGO_TARGET_DIR/bench-fastsim" && realpath "$CARGO_TARGET_DIR/bench-fastsim")
zoe=2022_Renault_Zoe_ZE50_R135.yaml
python3 scripts/fastsim_reference.py --write-yaml "$out" --vehicle "$zoe" --cycle cycles/udds.csv >/dev/null
cargo build -q --release -p drivecycle-sim --example sim_time
cargo build -q --release -p drivecycle-cli
bin=$CARGO_TARGET_DIR/release
"$bin/drivecycle" vehicle import "$out/$zoe" -o "$out/zoe.toml" 2>/dev/null
echo "load $(cut -d' ' -f1 /proc/loadavg) on $(nproc) cores"
printf '%-8s %-34s %12s\n' cycle what median
# The bench process's peak RSS (GNU time), beside its times.
source scripts/lib-rss.sh
for cycle in udds hwfet; do
    ours=$(peak_kb "$out/rss" "$bin/examples/sim_time" "$out/$zoe" "$cycle" "$runs"); ours_kb=$(cat "$out/rss")
    one=$(peak_kb "$out/rss" "$bin/examples/sim_time" "$out/$zoe" "$cycle" "$runs" 0); one_kb=$(cat "$out/rss")
    theirs=$(python3 scripts/fastsim_bench.py --runs 20 --vehicle "$zoe" "$cycle")
    python3 - "$cycle" "$ours" "$one" "$theirs" "$ours_kb" "$one_kb" <<'PY'
import json, sys
cycle = sys.argv[1]
ours, one, theirs = (json.loads(a) for a in sys.argv[2:5])
ours_mb, one_mb = (int(k) / 1024 for k in sys.argv[5:7])
fs, fs_cpu = theirs["median_ms"] * 1000, theirs["median_cpu_ms"] * 1000
for what, us, mb in [("drivecycle, adaptive sub-steps", ours["median_us"], ours_mb),
                     ("drivecycle, one step per sample", one["median_us"], one_mb)]:
    print(f"{cycle:<8} {what:<34} {us:9.1f} µs  {fs / us:6.0f}× FASTSim wall, {fs_cpu / us:4.0f}× CPU, peak RSS {mb:.1f} MB")
print(f"{cycle:<8} {'FASTSim 3.1 SimDrive.run()':<34} {fs:9.1f} µs wall, {fs_cpu:.1f} µs CPU, "
      f"peak RSS {theirs['peak_rss_mb']:.0f} MB (its Python process)")
PY
done
# Command against command: the whole process, as a user runs each.
cat > "$out/fastsim_udds.py" <<PY
import csv, fastsim as fsim
t, v = [], []
with open("cycles/udds.csv", newline="") as f:
    for r in csv.DictReader(f):
        t.append(float(r["time_s"])); v.append(float(r["speed_kmh"]) / 3.6)
cyc = fsim.Cycle.from_dict({"time_seconds": t, "speed_meters_per_second": v})
sd = fsim.SimDrive(fsim.Vehicle.from_resource("$zoe"), cyc)
sd.run()
PY
# each CMD…: mean wall seconds over 10 runs (clock in ns), then one run's peak RSS in KB.
each() {
    local t0 t1
    t0=$(date +%s%N)
    for _ in $(seq 10); do "$@" >/dev/null 2>&1; done
    t1=$(date +%s%N)
    peak_kb "$out/time" "$@" >/dev/null 2>&1
    echo "$(awk "BEGIN{printf \"%.4f\", ($t1 - $t0) / 1e10}") $(cat "$out/time")"
}
read -r ds dk <<<"$(each "$bin/drivecycle" sim udds --vehicle "$out/zoe.toml" --json)"
read -r fs fk <<<"$(each python3 "$out/fastsim_udds.py")"
echo "command, UDDS, mean of 10: drivecycle sim ${ds} s, ${dk} KB peak RSS; python fastsim ${fs} s, ${fk} KB peak RSS; $(awk "BEGIN{printf \"%.0f\", $fs / $ds}")×"
