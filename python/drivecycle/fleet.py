"""A generated fleet of vehicle logs, written by the project's own writers: PX4 ULogs (the ULog
writer, GPS at 1 Hz) and trace CSVs (the trace writer), some of them damaged on purpose.

For tests and benchmarks of fleet-scale runs (``drivecycle.spark``): the same ``n`` and
``seed`` give the same files. Each log is one drive of stop-and-go micro-trips (idle 8–40 s,
a ramp at 0.8–2.2 m/s² to 20–70 km/h, a cruise, a ramp down to rest) along a heading from a
point near Kathmandu; positions are the speed integrated along that heading, so the cleaner
sees consistent fixes. About one log in twelve is damaged, in one of five ways listed in
:data:`DAMAGE`.
"""

from __future__ import annotations

import math
import os
import random
from typing import Dict, List

from . import _native

#: How a damaged log is damaged, in turn: a ULog cut short mid-message, bytes that are no log
#: at all under a ``.ulg`` name, a trace CSV with a cell that is not a number, an empty CSV,
#: and a ULog in which no fix has a 3D fix.
DAMAGE = ("truncated_ulog", "garbage_ulog", "bad_csv_cell", "empty_csv", "no_fix_ulog")

_EARTH_RADIUS_M = 6_371_008.8


def _drive(rng: random.Random, duration_s: int) -> List[float]:
    """Speeds (m/s) at 1 Hz: micro-trips from rest to rest until ``duration_s``."""
    v: List[float] = [0.0]
    while len(v) < duration_s:
        v.extend([0.0] * rng.randint(8, 40))
        peak = rng.uniform(20.0, 70.0) / 3.6
        up, down = rng.uniform(0.8, 2.2), rng.uniform(0.8, 2.5)
        s = 0.0
        while s < peak:
            s = min(peak, s + up)
            v.append(s)
        v.extend(peak + rng.uniform(-0.4, 0.4) for _ in range(rng.randint(5, 90)))
        s = v[-1]
        while s > 0.0:
            s = max(0.0, s - down)
            v.append(s)
    v.extend([0.0] * 10)
    return v


def _track(rng: random.Random, v: List[float]):
    """Positions (degrees) and altitudes (m) along a heading, from the speeds."""
    lat0 = 27.70 + rng.uniform(-0.05, 0.05)
    lon0 = 85.32 + rng.uniform(-0.05, 0.05)
    heading = rng.uniform(0.0, 2.0 * math.pi)
    m_per_deg_lat = _EARTH_RADIUS_M * math.pi / 180.0
    m_per_deg_lon = m_per_deg_lat * math.cos(math.radians(lat0))
    lat, lon, alt = [], [], []
    s = 0.0
    for k, x in enumerate(v):
        if k:
            s += 0.5 * (x + v[k - 1])
        lat.append(lat0 + s * math.cos(heading) / m_per_deg_lat)
        lon.append(lon0 + s * math.sin(heading) / m_per_deg_lon)
        alt.append(1300.0 + 0.01 * s)
    return lat, lon, alt


def make_fleet(out_dir: str, n: int = 200, *, seed: int = 1, csv_share: float = 0.3,
               duration_s: tuple = (400, 900)) -> Dict[str, object]:
    """Writes ``n`` logs into ``out_dir`` (``veh0001.ulg``, ``veh0002.csv``, ...).

    Returns ``{"files": [paths], "damaged": {path: kind}}``. ``csv_share`` of the logs are trace
    CSVs, the rest ULogs; every twelfth log (from the seventh) is damaged.
    """
    os.makedirs(out_dir, exist_ok=True)
    files: List[str] = []
    damaged: Dict[str, str] = {}
    for i in range(n):
        rng = random.Random(seed * 1_000_003 + i)
        v = _drive(rng, rng.randint(*duration_s))
        t = [float(k) for k in range(len(v))]
        lat, lon, alt = _track(rng, v)
        kind = DAMAGE[(i // 12) % len(DAMAGE)] if i % 12 == 6 else None
        is_csv = kind in ("bad_csv_cell", "empty_csv") or (
            kind is None and rng.random() < csv_share)
        path = os.path.join(out_dir, f"veh{i + 1:04d}.{'csv' if is_csv else 'ulg'}")
        if is_csv:
            _native.write_trace_csv(path, t, v, lat, lon, alt)
        else:
            fix = [0 if kind == "no_fix_ulog" else 3] * len(v)
            _native.write_gps_ulog(path, t, lat, lon, alt, v, fix)
        if kind == "truncated_ulog":
            with open(path, "r+b") as f:
                f.truncate(int(os.path.getsize(path) * 0.4) + 3)
        elif kind == "garbage_ulog":
            with open(path, "wb") as f:
                f.write(bytes(rng.randrange(256) for _ in range(3000)))
        elif kind == "bad_csv_cell":
            with open(path) as f:
                lines = f.read().splitlines(True)
            row = len(lines) // 2
            lines[row] = lines[row].replace(",", ",x", 1)
            with open(path, "w") as f:
                f.writelines(lines)
        elif kind == "empty_csv":
            open(path, "w").close()
        files.append(path)
        if kind:
            damaged[path] = kind
    return {"files": files, "damaged": damaged}
