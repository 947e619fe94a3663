#!/usr/bin/env python3
"""drivecycle.spark against the native `drivecycle run` on the same generated fleet.

Generates N logs (default 2000; drivecycle.fleet, the project's own ULog and trace writers),
then times on the same machine:

  native   target/release/drivecycle run FLEET -o native --candidates C --seed S --no-png
  spark    python -m drivecycle.spark run FLEET -o spark --candidates C --seed S --master M

(default C = 10^6, M = local[2]), each with the peak memory of its whole process tree (the
Spark run: driver, JVM and Python workers, sampled from /proc every 0.2 s). Prints both, the
overhead ratio, Spark's time per stage and per log, and checks that cycle.csv and stats.json
are the same bytes.

Needs release builds for meaningful numbers: `cargo build --release -p drivecycle-cli` and
`cd python && maturin develop --release` (in the venv that has pyspark); the script says which
builds it ran.

    python/.venv/bin/python scripts/bench-spark.py [--n 2000] [--candidates 1000000]
        [--master 'local[2]'] [--dir /tmp/drivecycle-bench-spark] [--keep]
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def tree_rss_bytes(root_pid):
    """Resident memory of a process and all its descendants, from /proc."""
    children = {}
    rss = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                stat = f.read()
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{d}/statm") as f:
                rss[int(d)] = int(f.read().split()[1]) * page
        except (OSError, ValueError, IndexError):
            continue
        children.setdefault(ppid, []).append(int(d))
    total, todo = 0, [root_pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo.extend(children.get(p, []))
    return total


def timed(cmd, cwd, env=None):
    """(wall s, peak tree RSS bytes, stdout) of a command."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    peak = [0]
    done = threading.Event()

    def sample():
        while not done.is_set():
            peak[0] = max(peak[0], tree_rss_bytes(p.pid))
            done.wait(0.2)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    out, err = p.communicate()
    wall = time.perf_counter() - t0
    done.set()
    th.join()
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{err[-3000:]}")
    return wall, peak[0], out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="logs in the fleet")
    ap.add_argument("--candidates", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--master", default="local[2]")
    ap.add_argument("--dir", default="/tmp/drivecycle-bench-spark")
    ap.add_argument("--keep", action="store_true", help="keep the fleet and both run folders")
    a = ap.parse_args()

    import drivecycle
    from drivecycle.fleet import make_fleet

    native = next((p for p in [REPO / "target" / "release" / "drivecycle",
                               REPO / "target" / "debug" / "drivecycle"] if p.is_file()), None)
    if native is None:
        sys.exit("no drivecycle binary: cargo build --release -p drivecycle-cli")
    ext = Path(drivecycle._native.__file__)
    work = Path(a.dir)
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    t0 = time.perf_counter()
    made = make_fleet(str(work / "fleet"), a.n, seed=a.seed)
    size = sum(os.path.getsize(f) for f in made["files"])
    print(f"fleet        {a.n} logs, {size / 1e6:.1f} MB ({len(made['damaged'])} damaged), "
          f"made in {time.perf_counter() - t0:.1f} s")
    print(f"builds       native {native.relative_to(REPO)}; python extension {ext} "
          f"({ext.stat().st_size / 2**20:.0f} MiB: a debug build is several times larger)")
    print(f"machine      {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")

    common = ["--candidates", str(a.candidates), "--seed", str(a.seed)]
    n_wall, n_rss, _ = timed([str(native), "run", "fleet", "-o", "native", "--no-png", *common],
                             cwd=work)
    env = dict(os.environ, PYSPARK_PYTHON=sys.executable)
    s_wall, s_rss, s_out = timed([sys.executable, "-m", "drivecycle.spark", "run", "fleet", "-o",
                                  "spark", "--master", a.master, *common], cwd=work, env=env)
    spark = json.loads((work / "spark" / "parquet" / "spark.json").read_text())
    same = all((work / "native" / f).read_bytes() == (work / "spark" / f).read_bytes()
               for f in ["cycle.csv", "stats.json"])

    print(f"native       {n_wall:8.2f} s   peak {n_rss / 2**20:7.0f} MiB   "
          f"({n_wall / a.n * 1e3:.2f} ms per log, whole run)")
    print(f"spark        {s_wall:8.2f} s   peak {s_rss / 2**20:7.0f} MiB   "
          f"({s_wall / a.n * 1e3:.2f} ms per log, whole run incl. JVM start) on {a.master}")
    st = spark["timings_s"]
    print("spark stages " + ", ".join(f"{k} {v:.2f}" for k, v in st.items())
          + f"; tasks {spark['tasks']}")
    print(f"per log      spark ingest {st['ingest_s'] / a.n * 1e3:.2f} ms, statistics "
          f"{st['stats_s'] / a.n * 1e3:.2f} ms; search {st['search_s'] / a.candidates * 1e6:.2f} "
          f"µs per candidate")
    print(f"overhead     spark / native = {s_wall / n_wall:.2f}× wall, "
          f"{s_rss / max(n_rss, 1):.1f}× peak memory")
    print(f"same answer  cycle.csv and stats.json identical: {same}")
    if not a.keep:
        shutil.rmtree(work)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
