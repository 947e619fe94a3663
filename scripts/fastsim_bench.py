#!/usr/bin/env python3
"""Time NREL FASTSim 3 (PyPI fastsim 3.1.0) on the same drive cycles as `drivecycle sim`.

One of FASTSim's bundled BEVs runs `SimDrive.run()` on each cycle read from this repository's
`cycles/*.csv` (time_s, speed_kmh), so both tools see identical traces. Only `run()` is timed
(a fresh SimDrive is built before each run, outside the timer). Prints one JSON object per
cycle: {"cycle", "vehicle", "samples", "runs", "median_ms", "min_ms", "median_cpu_ms",
"peak_rss_mb"} (the last the process's peak resident memory so far, from getrusage):
wall-clock time, and the process's CPU time (`time.process_time`), which a loaded machine
inflates far less (a run of 60 ms is preempted there; drivecycle's 0.2 ms mostly is not).

Usage: python3 scripts/fastsim_bench.py [--runs N] [--vehicle NAME.yaml] CYCLE...
"""
import argparse
import csv
import json
import resource
import statistics
import sys
import time
from pathlib import Path

import fastsim as fsim

REPO = Path(__file__).resolve().parent.parent


def load_cycle(name: str) -> "fsim.Cycle":
    path = REPO / "cycles" / f"{name}.csv"
    t, v = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            t.append(float(row["time_s"]))
            v.append(float(row["speed_kmh"]) / 3.6)
    return fsim.Cycle.from_dict({"time_seconds": t, "speed_meters_per_second": v})


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cycles", nargs="+")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--vehicle", default="2022_Renault_Zoe_ZE50_R135.yaml")
    a = ap.parse_args()
    veh = fsim.Vehicle.from_resource(a.vehicle)
    for name in a.cycles:
        cyc = load_cycle(name)
        # One untimed run to warm caches and check that the vehicle follows the cycle.
        sd = fsim.SimDrive(veh, cyc)
        sd.run()
        times, cpu = [], []
        for _ in range(a.runs):
            sd = fsim.SimDrive(veh, cyc)
            t0, c0 = time.perf_counter(), time.process_time()
            sd.run()
            times.append((time.perf_counter() - t0) * 1e3)
            cpu.append((time.process_time() - c0) * 1e3)
        print(json.dumps({
            "cycle": name,
            "vehicle": a.vehicle,
            "samples": cyc.len(),
            "runs": a.runs,
            "median_ms": statistics.median(times),
            "min_ms": min(times),
            "median_cpu_ms": statistics.median(cpu),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
