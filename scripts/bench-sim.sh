#!/usr/bin/env bash
# Benchmarks of the simulator: criterion (crates/sim/benches/sim.rs) and, side by side in the same
# run, NREL FASTSim 3 (PyPI fastsim 3.1.0, installed here if missing) on the same cycles.
# Prints our µs per run, FASTSim's ms per run and the ratio.
set -euo pipefail
cd "$(dirname "$0")/.."
target="${CARGO_TARGET_DIR:-target}"

python3 -c 'import fastsim' 2>/dev/null || python3 -m pip install --quiet 'fastsim==3.1.0'

# Criterion's defaults, shortened a little so `make bench` stays quick.
source scripts/lib-rss.sh
bench_rss drivecycle-sim sim --warm-up-time 1 --measurement-time 4 --noplot

python3 scripts/fastsim_bench.py --runs 30 udds wltc2 > "$target/fastsim_bench.jsonl"

python3 - "$target" <<'PY'
import json, os, sys
target = sys.argv[1]
def est(bench_id):
    p = os.path.join(target, "criterion", bench_id, "new", "estimates.json")
    with open(p) as f:
        e = json.load(f)
    return e["median"]["point_estimate"]  # ns
fs = {}
with open(os.path.join(target, "fastsim_bench.jsonl")) as f:
    for line in f:
        r = json.loads(line)
        fs[r["cycle"]] = r
print()
print("Forward simulation, one run (full model: driver, motor envelope and losses, brakes, battery current)")
print(f"{'cycle':<7} {'samples':>7} {'ours µs/run':>12} {'ours+steps µs':>14} {'0.1 s sub-steps µs':>19} {'FASTSim 3 ms/run':>17} {'ratio':>8} {'ratio 0.1 s':>12}")
for c in ["udds", "wltc2"]:
    ours = est(f"sim_{c}_summary") / 1e3
    steps = est(f"sim_{c}_steps") / 1e3
    fine = est(f"sim_{c}_substeps") / 1e3
    f3 = fs[c]["median_ms"]
    print(f"{c:<7} {fs[c]['samples']:>7} {ours:>12.1f} {steps:>14.1f} {fine:>19.1f} {f3:>17.2f} {f3 * 1e3 / ours:>7.0f}× {f3 * 1e3 / fine:>11.0f}×")
print("ours: the study vehicle (one step per sample, limits reported); 0.1 s sub-steps: a new vehicle file's defaults (limits enforced)")
print(f"FASTSim vehicle: {fs['udds']['vehicle']} (SimDrive.run(), median of {fs['udds']['runs']} runs)")
print("peak RSS: " + ", ".join(f"FASTSim after {c} {fs[c]['peak_rss_mb']:.0f} MB (its Python process's peak so far)" for c in ["udds", "wltc2"]))
sweep = est("sweep/udds_mass_kg_10000") / 1e9
print(f"Sweep: 10 000 UDDS runs (mass_kg, quasi-static + forward per row) on {os.cpu_count()} cores: "
      f"{sweep:.2f} s = {sweep / 1e4 * 1e6:.1f} µs/run")
PY
