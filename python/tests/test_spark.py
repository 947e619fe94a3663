"""drivecycle.spark on a real Spark (PySpark, local[2]) against the single-machine
`drivecycle run` (the CLI, the reference front end of the same library) on a generated fleet of
210 logs: ULogs and trace CSVs written by the project's own writers, some damaged."""

import json
import os
import subprocess
from pathlib import Path

import pyarrow.dataset as ds
import pytest

import drivecycle
from drivecycle.fleet import make_fleet

pyspark = pytest.importorskip("pyspark", reason="pyspark is not installed (pip install pyspark)")

from drivecycle import spark as dspark  # noqa: E402

from test_drivecycle import cli  # noqa: E402

N_LOGS = 210
# Enough candidates for several search tasks of uneven size; kept small for a debug build.
CANDIDATES = 3000
SEED = 11


@pytest.fixture(scope="module")
def spark_session():
    # local[2, 2]: two cores, and a failed task is tried again once (local mode otherwise
    # gives up on the first failure).
    s = dspark.session("local[2,2]", app="drivecycle-tests")
    s.sparkContext.setLogLevel("ERROR")
    yield s
    s.stop()


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet")
    made = make_fleet(str(root / "fleet"), N_LOGS, seed=5)
    # The single-machine reference, from the same working directory and input spelling.
    subprocess.run([cli(), "run", "fleet", "-o", "cli", "--candidates", str(CANDIDATES),
                    "--seed", str(SEED), "--no-png"], cwd=root, check=True,
                   capture_output=True)
    return root, made


def spark_run(spark_session, root, out, monkeypatch, **kw):
    monkeypatch.chdir(root)
    return dspark.run(["fleet"], out, candidates=CANDIDATES, seed=SEED, spark=spark_session,
                      search_tasks=5, **kw)


@pytest.fixture(scope="module")
def spark_out(spark_session, fleet):
    root, _ = fleet
    mp = pytest.MonkeyPatch()
    try:
        res = spark_run(spark_session, root, "spark", mp)
    finally:
        mp.undo()
    return root, res


def test_the_fleet_is_mixed_and_partly_damaged(fleet):
    root, made = fleet
    files = made["files"]
    assert len(files) == N_LOGS
    ulg = [f for f in files if f.endswith(".ulg")]
    csv = [f for f in files if f.endswith(".csv")]
    assert len(ulg) > 100 and len(csv) > 30
    # Every twelfth from the seventh (i = 6, 18, …, 198): 17 of 210, each of the five kinds
    # three or four times.
    kinds = list(made["damaged"].values())
    assert len(kinds) == 17
    assert all(kinds.count(k) >= 3 for k in set(kinds)) and len(set(kinds)) == 5


def test_cycle_and_stats_equal_drivecycle_run(spark_out):
    root, res = spark_out
    for name in ["cycle.csv", "stats.json", "build.json", "ingest.json"]:
        a = (root / "cli" / name).read_bytes()
        b = (root / "spark" / name).read_bytes()
        assert a == b, f"{name} differs from drivecycle run's"
    traces = sorted(p.name for p in (root / "cli" / "traces").iterdir())
    assert traces == sorted(p.name for p in (root / "spark" / "traces").iterdir())
    # Several search tasks really ran, and several ingest tasks.
    assert res["spark"]["tasks"]["search"] == 5
    assert res["spark"]["tasks"]["ingest"] > 1


def test_damaged_logs_are_reported_not_fatal(spark_out, fleet):
    root, made = spark_out[0], fleet[1]
    ingest = json.loads((root / "spark" / "ingest.json").read_text())
    failed = {Path(i["path"]).name for i in ingest["inputs"] if i["error"]}
    damaged = {Path(p).name for p in made["damaged"]}
    # The unreadable ones fail with the file named; a truncated ULog still gives its first
    # part (the reader stops at the cut), so it need not fail.
    must_fail = {Path(p).name for p, k in made["damaged"].items() if k != "truncated_ulog"}
    assert must_fail <= failed <= damaged
    for i in ingest["inputs"]:
        if Path(i["path"]).name in must_fail:
            assert Path(i["path"]).name in i["error"] or "line" in i["error"], i["error"]


def test_population_statistics_reduced_on_spark_equal_one_machine_s(spark_out):
    root, res = spark_out
    want = json.loads((root / "cli" / "stats.json").read_text())["population"]
    got = res["spark"]["population_stats"]
    assert got["name"] == want["name"] and got["samples"] == want["samples"]
    for k, v in want.items():
        if isinstance(v, float):
            assert got[k] == v, k  # the sums are added in member order: bit for bit
    # SAFD seconds added per member rather than per interval: equal to rounding.
    for a, b in zip(got["safd"]["time_pct"], want["safd"]["time_pct"]):
        assert abs(a - b) <= 1e-9 * max(1.0, abs(b))


def test_parquet_tables_hold_every_trace_and_report(spark_out):
    root, _ = spark_out
    ingest = json.loads((root / "cli" / "ingest.json").read_text())
    n_traces = sum(len(i["traces"]) for i in ingest["inputs"])
    t = ds.dataset(root / "spark" / "parquet" / "traces", format="parquet",
                   partitioning="hive").to_table()
    assert len(set(t.column("source").to_pylist())) == n_traces
    # Rows: every trace CSV's data lines.
    rows = sum(len((root / "cli" / tr["csv"]).read_text().splitlines()) - 1
               for i in ingest["inputs"] for tr in i["traces"])
    assert t.num_rows == rows
    rep = ds.dataset(root / "spark" / "parquet" / "reports", format="parquet").to_table()
    files = set(rep.column("file").to_pylist())
    assert len(files) == N_LOGS
    failed = {r["file"] for r in rep.to_pylist() if r["status"] == "failed"}
    assert failed == {i["path"] for i in ingest["inputs"] if not i["traces"]}


def test_drivecycle_report_reads_the_spark_run(spark_out):
    root, _ = spark_out
    subprocess.run([cli(), "report", str(root / "spark"), "--no-png"], check=True,
                   capture_output=True)
    assert (root / "spark" / "report.html").stat().st_size > 10_000


def test_a_task_that_fails_once_is_retried_and_the_answer_is_the_same(spark_session, fleet,
                                                                      tmp_path, monkeypatch):
    root, _ = fleet
    markers = tmp_path / "markers"
    markers.mkdir()
    spark_run(spark_session, root, "retry", monkeypatch, _fail_once_dir=str(markers))
    # One task of each stage failed on its first attempt (the marker says it was made).
    made = sorted(p.name for p in markers.iterdir())
    assert {m.split("-")[0] for m in made} == {"ingest", "stats", "search"}
    for name in ["cycle.csv", "stats.json"]:
        assert (root / "cli" / name).read_bytes() == (root / "retry" / name).read_bytes(), name


def test_the_command_line_entry_point(spark_session, fleet, monkeypatch, capsys):
    root, _ = fleet
    monkeypatch.chdir(root)
    # The active session is reused (as under spark-submit).
    rc = dspark.main(["run", "fleet", "-o", "cmd", "--candidates", str(CANDIDATES), "--seed",
                      str(SEED), "--search-tasks", "3"])
    assert rc == 0
    assert (root / "cli" / "cycle.csv").read_bytes() == (root / "cmd" / "cycle.csv").read_bytes()
    assert "spark" in capsys.readouterr().out


def test_uri_inputs_are_listed_and_read_by_spark_with_the_same_answer(spark_session, fleet,
                                                                      tmp_path):
    # A file:// URI takes the route an s3a:// or hdfs:// one takes: listed on the driver by
    # Hadoop's file system, the bytes read by binaryFiles, ingested from memory in the tasks.
    root, made = fleet
    uri = (root / "fleet").as_uri()
    out = tmp_path / "uri"
    res = dspark.run([uri], str(out), candidates=CANDIDATES, seed=SEED, spark=spark_session,
                     search_tasks=5)
    for name in ["cycle.csv", "stats.json"]:
        assert (root / "cli" / name).read_bytes() == (out / name).read_bytes(), name
    # Every log of the folder, in the folder's order, each named by its URI.
    ingest = json.loads((out / "ingest.json").read_text())
    paths = [i["path"] for i in ingest["inputs"]]
    assert len(paths) == N_LOGS and all(p.startswith("file:/") for p in paths)
    assert [Path(p).name for p in paths] == sorted(Path(f).name for f in made["files"])
    cli_ingest = json.loads((root / "cli" / "ingest.json").read_text())
    assert ([bool(i["error"]) for i in ingest["inputs"]]
            == [bool(i["error"]) for i in cli_ingest["inputs"]])
    assert res["spark"]["files"] == N_LOGS


def test_a_uri_that_names_nothing_is_an_error_naming_it(spark_session, tmp_path):
    missing = (tmp_path / "nowhere").as_uri()
    with pytest.raises(drivecycle.DrivecycleError, match="listing file:.*nowhere"):
        dspark.run([missing], str(tmp_path / "out"), candidates=10, spark=spark_session)


def test_a_search_that_misses_a_range_is_refused(fleet):
    root, _ = fleet
    files = drivecycle.expand_inputs([str(root / "fleet")])[:40]
    blobs = [drivecycle.ingest_file(f)[0] for f in files]
    pop, n, _ = drivecycle.population(blobs)
    assert n > 0
    a = drivecycle.search_range(pop, 0, 100, candidates=300, seed=1)
    c = drivecycle.search_range(pop, 200, 300, candidates=300, seed=1)
    merged = drivecycle.merge_search([a, c], candidates=300, seed=1)
    with pytest.raises(drivecycle.DrivecycleError, match="not 0..300 once each"):
        drivecycle.finish_run(files, str(root / "partial"), blobs, merged, candidates=300)


def test_duckdb_reads_the_parquet_traces_as_one_table(spark_out):
    duckdb = pytest.importorskip("duckdb", reason="duckdb is not installed (pip install duckdb)")
    root, _ = spark_out
    ingest = json.loads((root / "cli" / "ingest.json").read_text())
    # Expected from drivecycle run's own trace CSVs: samples and the sum of speed_kmh per trace.
    want = {}
    for i in ingest["inputs"]:
        for tr in i["traces"]:
            lines = (root / "cli" / tr["csv"]).read_text().splitlines()[1:]
            want[tr["name"]] = (len(lines), sum(float(x.split(",")[1]) for x in lines))
    glob = str(root / "spark" / "parquet" / "traces" / "**" / "*.parquet")
    con = duckdb.connect()
    n, sources, speed = con.execute(
        f"SELECT count(*), count(DISTINCT source), sum(speed_kmh) FROM "
        f"read_parquet('{glob}', hive_partitioning = true)").fetchone()
    assert n == sum(v[0] for v in want.values())
    assert sources == len(want)
    # The CSV rounds speed to 3 decimals: within 0.0005 km/h a sample.
    assert abs(speed - sum(v[1] for v in want.values())) <= 5e-4 * n
    failed = con.execute(
        f"SELECT count(*) FROM read_parquet('{root / 'spark' / 'parquet' / 'reports'}/*.parquet')"
        " WHERE status = 'failed'").fetchone()[0]
    assert failed == sum(1 for i in ingest["inputs"] if not i["traces"])
