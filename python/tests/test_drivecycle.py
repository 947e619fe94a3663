"""The Python binding, checked against sources: pyulog's arrays, the study's tables, the bundled
cycles' provenance, and the CLI (the reference front end of the same library)."""

import json
import math
import os
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

import drivecycle

REPO = Path(__file__).resolve().parents[2]
SHARED = REPO.parent / "shared"
ULOGS = SHARED / "data" / "ulog"


def cli():
    """The drivecycle binary of this checkout (built by `cargo build`), or skip."""
    for p in [os.environ.get("DRIVECYCLE_BIN"), REPO / "target" / "debug" / "drivecycle",
              REPO / "target" / "release" / "drivecycle"]:
        if p and Path(p).is_file():
            return str(p)
    pytest.skip("no drivecycle binary: run `cargo build -p drivecycle-cli` first")


def shared_ulogs():
    if not ULOGS.is_dir():
        return []
    return sorted(ULOGS.glob("*.ulg"))


# --- read_ulog against pyulog ----------------------------------------------------------------

@pytest.mark.parametrize("path", shared_ulogs() or [None], ids=lambda p: p.name if p else "none")
def test_read_ulog_equals_pyulog(path):
    if path is None:
        pytest.skip(f"{ULOGS} is absent")
    pyulog = pytest.importorskip("pyulog")
    ref = pyulog.ULog(str(path))
    ours = drivecycle.read_ulog(path)
    keys = set()
    for d in ref.data_list:
        key = d.name if d.multi_id == 0 else f"{d.name}_{d.multi_id}"
        keys.add(key)
        assert key in ours, f"{path.name}: topic {key} missing"
        t = ours[key]
        assert t.schema.metadata[b"multi_id"] == str(d.multi_id).encode()
        fields = [f for f in d.data if not f.startswith("_padding")]
        assert t.column_names == fields, key
        assert t.num_rows == len(d.data["timestamp"]), key
        for f in fields:
            a = t.column(f).to_numpy(zero_copy_only=False)
            b = d.data[f]
            if f == "timestamp":
                assert t.schema.field(f).type == pa.int64()
            if b.dtype.kind == "f":
                assert a.dtype == b.dtype, f"{key}.{f}"
                assert np.array_equal(a, b, equal_nan=True), f"{key}.{f}"
            else:
                assert np.array_equal(a.astype(np.int64), b.astype(np.int64)), f"{key}.{f}"
    assert set(ours) == keys


def test_read_ulog_topic_filter():
    ours = drivecycle.read_ulog(REPO / "data" / "kathmandu-demo.ulg", topics=["vehicle_gps_position"])
    assert list(ours) == ["vehicle_gps_position"]
    t = ours["vehicle_gps_position"]
    # GPS timestamps increase (the logger's clock).
    ts = t.column("timestamp").to_numpy()
    assert len(ts) > 100 and (np.diff(ts) > 0).all()


def test_read_ulog_bad_file_names_file_and_offset(tmp_path):
    p = tmp_path / "not-a-log.ulg"
    p.write_bytes(b"this is not a ULog file at all\n" * 4)
    with pytest.raises(drivecycle.DrivecycleError) as e:
        drivecycle.read_ulog(p)
    msg = str(e.value)
    assert str(p) in msg and "byte 0" in msg, msg
    assert isinstance(e.value, ValueError)


def test_read_ulog_missing_file():
    with pytest.raises(drivecycle.DrivecycleError, match="no-such.ulg"):
        drivecycle.read_ulog("no-such.ulg")


# --- stats, micro-trips, analysis: the study's tables and the cycles' provenance ---------------

def test_stats_of_hwfet_match_provenance():
    s = drivecycle.stats("hwfet")
    # PROVENANCE.md (and tests/cycles.rs): HWFET is 765 s and 16.50655 km.
    assert s["duration_s"] == 765.0
    assert abs(s["distance_m"] - 16506.55) < 0.01


def test_stats_of_kathmandu_match_table_13():
    s = drivecycle.stats("kathmandu")
    # Table 13 (as tests/cycle.rs checks it): 1406 s; 6.064 km from the appendix trace;
    # 15.53 km/h; max 53.315 km/h; 1.766 m/s²; 15 stops in 6 micro-trips.
    assert s["duration_s"] == 1406.0
    assert abs(s["distance_m"] - 6064.07) < 0.01
    assert abs(s["avg_speed_mps"] * 3.6 - 15.53) < 0.005
    assert abs(s["max_speed_mps"] * 3.6 - 53.315) < 1e-9
    assert abs(s["max_accel_mps2"] - 1.766) < 0.0005
    assert s["stops"] == 15
    assert s["microtrips"] == 6


def test_stats_of_a_table_equal_stats_of_its_name():
    t = drivecycle.load_cycle("udds")
    assert t.column_names[:2] == ["time_s", "speed_kmh"]
    # UDDS (PROVENANCE.md): 1369 s, 31.53 km/h.
    a = drivecycle.stats(t)
    assert a["duration_s"] == 1369.0
    assert abs(a["avg_speed_mps"] * 3.6 - 31.53) < 0.005
    assert a["distance_m"] == pytest.approx(drivecycle.stats("udds")["distance_m"], rel=1e-12)


def test_microtrips_of_kathmandu():
    m = drivecycle.microtrips("kathmandu")
    # Six, checked by eye on the plot (tests/cycle.rs, crates/cycle/src/microtrip.rs). The last
    # starts at 1071 s, not 1063 s: at 1063 s the speed line is below 1 km/h for only 1.56 s,
    # short of the minimum stop.
    assert m.column("start_s").to_pylist() == [0.0, 93.0, 465.5, 675.0, 753.5, 1071.0]
    assert abs(sum(m.column("distance_m").to_pylist()) - 6064.07) < 0.01


def test_analyze_hwfet_matches_tables_6_and_7():
    a = drivecycle.analyze("hwfet")
    # Table 6: speed at 6000 rpm per gear, truncated to two decimals by the study.
    v = [math.floor(g["speed_at_max_rpm_kmh"] * 100) / 100 for g in a["gear_speeds"]]
    assert v == [65.25, 114.01, 165.37, 216.63, 257.90]
    # Table 7: HWFET max torque per gear, 67, 117, 169, 222, 264 N·m, rounded by the study;
    # docs/validation.md accounts for a difference of at most 0.5 %.
    study = [67, 117, 169, 222, 264]
    ours = [g["max_torque_nm"] for g in a["gears"]]
    assert all(abs(o - s) / s <= 0.005 for o, s in zip(ours, study)), ours


# --- simulate against the CLI ----------------------------------------------------------------

def test_simulate_summary_equals_cli():
    out = subprocess.run([cli(), "sim", "hwfet", "--json"], check=True, capture_output=True,
                         text=True).stdout
    ref = json.loads(out)
    summary, steps = drivecycle.simulate("hwfet")
    assert summary == ref
    # Table 10: HWFET peak power 28.5 kW (docs/validation.md).
    assert abs(steps.column("motor_power_kw").to_numpy().max() - 28.5) < 0.6
    assert steps.num_rows == 766  # 765 s at 1 s plus the start state
    assert steps.column("soc_pct")[steps.num_rows - 1].as_py() == pytest.approx(ref["soc_final_pct"])


def test_simulate_without_steps_and_options():
    s, steps = drivecycle.simulate("wltc2", gear=3, regen_share=0.0, steps=False)
    assert steps is None and s["gear"] == 3 and s["regen_share"] == 0.0
    assert s["energy"]["regen_kwh"] == 0.0


def test_simulate_bad_gear_raises():
    with pytest.raises(drivecycle.DrivecycleError, match="gear"):
        drivecycle.simulate("hwfet", gear=9)


def test_unknown_cycle_raises_with_the_library_message():
    with pytest.raises(drivecycle.DrivecycleError) as e:
        drivecycle.stats("nope")
    # The library's message lists the bundled cycles (as tests/cycles.rs checks the CLI's).
    assert "nope" in str(e.value) and "hwfet" in str(e.value)


# --- ingest, build, run ----------------------------------------------------------------------

def test_ingest_demo_ulog_to_trace_table():
    [(t, report)] = drivecycle.ingest(REPO / "data" / "kathmandu-demo.ulg", step_s=1.0)
    assert t.column_names == ["time_s", "speed_kmh", "segment", "lat_deg", "lon_deg",
                              "altitude_m", "grade_pct", "fix_type", "filled"]
    ts = t.column("time_s").to_numpy()
    # A 1 s grid from the first fix, plus one sample at the last fix (1405.998899 s: the grid
    # covers the whole segment, docs/ingest.md).
    steps = np.diff(ts[t.column("segment").to_numpy() == 0])
    assert np.allclose(steps[:-1], 1.0) and 0.0 < steps[-1] <= 1.0
    assert report["part"].startswith("vehicle_gps_position")


def test_ingest_equals_cli_trace(tmp_path):
    log = REPO / "data" / "kathmandu-demo.ulg"
    out = tmp_path / "t.csv"
    subprocess.run([cli(), "ingest", str(log), "-o", str(out)], check=True, capture_output=True)
    import csv
    with open(out, newline="") as f:
        rows = list(csv.DictReader(f))
    [(t, _)] = drivecycle.ingest(log)
    assert t.num_rows == len(rows)
    # The CSV rounds speed to 1e-6 km/h (crates/trace/src/write.rs).
    ours = t.column("speed_kmh").to_numpy()
    theirs = np.array([float(r["speed_kmh"]) for r in rows])
    assert np.abs(ours - theirs).max() <= 1e-6


def test_ingest_bad_file_raises_with_the_cli_message(tmp_path):
    p = tmp_path / "broken.gpx"
    p.write_text('<?xml version="1.0"?>\n<gpx version="1.1">\n<trk><trkseg>\n<trkpt lat="x"')
    with pytest.raises(drivecycle.DrivecycleError) as e:
        drivecycle.ingest(p)
    msg = str(e.value)
    assert str(p) in msg, msg
    r = subprocess.run([cli(), "ingest", str(p), "-o", str(tmp_path / "o.csv")],
                       capture_output=True, text=True)
    # The CLI's table wraps long messages at 80 columns: compare word for word.
    words = " ".join((r.stdout + r.stderr).split())
    assert r.returncode != 0 and " ".join(msg.split()) in words, (msg, r.stdout, r.stderr)


def test_build_is_reproducible_and_near_the_population():
    pop = ["kathmandu", drivecycle.load_cycle("udds")]
    a = drivecycle.build(pop, candidates=300, seed=7, duration_s=1200)
    b = drivecycle.build(pop, candidates=300, seed=7, duration_s=1200)
    assert a["cycle"].equals(b["cycle"])
    c = a["cycle"]
    dur = c.column("time_s")[c.num_rows - 1].as_py() - c.column("time_s")[0].as_py()
    # Within the default ±5 % tolerance of the target (BuildOptions::tolerance).
    assert abs(dur - 1200) <= 0.05 * 1200 + 1e-9
    # The population statistics are those of the two cycles taken as one.
    assert a["population"]["duration_s"] == 1406.0 + 1369.0


def test_run_writes_the_data_files(tmp_path):
    r = drivecycle.run(REPO / "data" / "kathmandu-demo.ulg", tmp_path / "out", candidates=200)
    out = tmp_path / "out"
    for f in ["cycle.csv", "build.json", "vehicle.toml", "analysis.json", "sim_summary.json"]:
        assert (out / f).is_file(), f
    assert json.loads((out / "sim_summary.json").read_text()) == r["summary"]
    assert r["steps"].num_rows == r["cycle"].num_rows
    # The simulation ran on the built cycle, which starts at 0 s.
    assert r["cycle"].column("time_s")[0].as_py() == 0.0
    assert r["summary"]["cycle"] == "built cycle"
    # The folder is a complete run folder: the CLI's `report` checks every file against
    # run.json's manifest and draws the same page again.
    html = (out / "report.html").read_bytes()
    subprocess.run([cli(), "report", str(out), "--no-png"], check=True, capture_output=True)
    assert (out / "report.html").read_bytes() == html
    assert set(r["files"]) >= {"run.json", "ingest.json", "sweep.json", "report.html"}
