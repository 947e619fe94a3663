#!/usr/bin/env python3
"""drivecycle from Python against the Python tools people use, in one run:

1. `drivecycle.simulate("udds")` (summary only, and with the steps table) against FASTSim 3's
   `SimDrive.run()` on the same UDDS trace (cycles/udds.csv), a fresh SimDrive built outside
   the timer, as scripts/fastsim_bench.py does. The vehicles differ (the study's truck here,
   FASTSim's bundled Renault Zoe there): this times one forward run over 1370 samples each.
2. Reading a ULog's GPS topic into pyarrow: `drivecycle.read_ulog(path, topics=[GPS])` against
   `pyulog.ULog(path, [GPS])` plus building a pyarrow table of its arrays (what a notebook
   needs to get to the same table). And every topic: `drivecycle.read_ulog(path)` against
   `pyulog.ULog(path)` and a table of each of its datasets.

Prints median and min of N runs for each and the ratios. Needs `pip install fastsim pyulog`
and the package installed (scripts/python-test.sh or `maturin develop --release` in python/).

Usage: python3 scripts/bench-python.py [--runs N] [--ulog FILE] [--topic NAME]
"""
import argparse
import csv
import statistics
import sys
import time
from pathlib import Path

import pyarrow as pa

import drivecycle

REPO = Path(__file__).resolve().parent.parent


def timed(f, runs, setup=None):
    out = []
    for _ in range(runs):
        arg = setup() if setup else None
        t0 = time.perf_counter()
        f(arg)
        out.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(out), min(out)


def line(what, med, mn):
    print(f"  {what:<52} median {med:9.3f} ms   min {mn:9.3f} ms")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--ulog", default=str(REPO / "data" / "kathmandu-demo.ulg"))
    ap.add_argument("--topic", default="vehicle_gps_position")
    a = ap.parse_args()

    print(f"simulate on UDDS, {a.runs} runs")
    drivecycle.simulate("udds", steps=False)
    ours = timed(lambda _: drivecycle.simulate("udds", steps=False), a.runs)
    line("drivecycle.simulate('udds', steps=False)", *ours)
    ours_steps = timed(lambda _: drivecycle.simulate("udds"), a.runs)
    line("drivecycle.simulate('udds') (+ steps table)", *ours_steps)
    try:
        import fastsim as fsim
    except ImportError:
        print("  fastsim not installed (pip install fastsim): no comparison")
        fs = None
    else:
        t, v = [], []
        with open(REPO / "cycles" / "udds.csv", newline="") as f:
            for row in csv.DictReader(f):
                t.append(float(row["time_s"]))
                v.append(float(row["speed_kmh"]) / 3.6)
        cyc = fsim.Cycle.from_dict({"time_seconds": t, "speed_meters_per_second": v})
        veh = fsim.Vehicle.from_resource("2022_Renault_Zoe_ZE50_R135.yaml")
        fsim.SimDrive(veh, cyc).run()
        fs = timed(lambda sd: sd.run(), a.runs, setup=lambda: fsim.SimDrive(veh, cyc))
        line("fastsim SimDrive.run() (Renault Zoe)", *fs)
        print(f"  ratio FASTSim / drivecycle (median): {fs[0] / ours[0]:.1f}x summary only, "
              f"{fs[0] / ours_steps[0]:.1f}x with steps")

    ulog = Path(a.ulog)
    if not ulog.is_file():
        ulog = REPO / "data" / "kathmandu-demo.ulg"
    print(f"\n{a.topic} of {ulog.name} ({ulog.stat().st_size / 1e6:.1f} MB) into pyarrow, {a.runs} runs")
    t = drivecycle.read_ulog(ulog, topics=[a.topic])[a.topic]
    ours = timed(lambda _: drivecycle.read_ulog(ulog, topics=[a.topic]), a.runs)
    line(f"drivecycle.read_ulog ({t.num_rows} rows x {t.num_columns} columns)", *ours)
    try:
        import pyulog
    except ImportError:
        print("  pyulog not installed: no comparison")
        return 0

    def with_pyulog(_):
        u = pyulog.ULog(str(ulog), [a.topic])
        d = u.get_dataset(a.topic)
        return pa.table({k: v for k, v in d.data.items() if not k.startswith("_padding")})

    with_pyulog(None)
    py = timed(with_pyulog, a.runs)
    line("pyulog.ULog(path, [topic]) + pa.table(data)", *py)
    print(f"  ratio pyulog / drivecycle (median): {py[0] / ours[0]:.1f}x")

    every = drivecycle.read_ulog(ulog)
    rows = sum(t.num_rows for t in every.values())
    print(f"\nevery topic of {ulog.name} into pyarrow ({len(every)} tables, {rows} rows), {a.runs} runs")
    ours = timed(lambda _: drivecycle.read_ulog(ulog), a.runs)
    line("drivecycle.read_ulog(path)", *ours)

    def every_with_pyulog(_):
        u = pyulog.ULog(str(ulog))
        return {
            d.name if d.multi_id == 0 else f"{d.name}_{d.multi_id}": pa.table(
                {k: v for k, v in d.data.items() if not k.startswith("_padding")}
            )
            for d in u.data_list
        }

    every_with_pyulog(None)
    py = timed(every_with_pyulog, a.runs)
    line("pyulog.ULog(path) + pa.table(data) of each dataset", *py)
    print(f"  ratio pyulog / drivecycle (median): {py[0] / ours[0]:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
