"""``drivecycle run`` over a fleet of logs on Apache Spark, with the same answer.

The work that grows with the fleet runs in Spark tasks, each calling the Rust library; the
driver only puts the pieces together in order and writes the run folder:

1. **ingest** -- one task per slice of the input files; each file is read and cleaned by the
   library exactly as ``drivecycle run`` reads it (``ingest_file``). Each task writes its
   files' clean traces as Parquet, one partition per trace
   (``OUT/parquet/traces/source=NAME/part-0.parquet``, the layout of
   ``drivecycle ingest DIR -o OUT --format parquet``), and the cleaning reports become a table
   (``OUT/parquet/reports``, written by Spark).
2. **statistics** -- the population (the files' results assembled in the inputs' order,
   walking and cycling set aside) is broadcast; one task per slice of members computes each
   member's additive sums and SAFD seconds and its micro-trips (``OUT/parquet/microtrips``).
   The driver adds the parts in member order (``reduce_stats``): every statistic but the SAFD
   bit for bit as one machine adds them, the SAFD to rounding.
3. **candidate search** -- the candidate indices ``0..N`` are cut into ranges, one task each;
   candidate ``i`` is drawn from its own random stream (seed, stream ``i``), so a range is
   searched the same anywhere. Each task keeps its best candidates; the driver merges them
   (lowest score, ties by lowest index) and checks that every range came back once.
4. **the rest** -- on the driver, the library's own ``drivecycle run`` job from those results
   (``finish_run``: build from the merged search, statistics, analysis, simulation, sweeps,
   report), so ``cycle.csv`` and ``stats.json`` equal ``drivecycle run``'s for the same
   inputs, ``--candidates`` and ``--seed``, and ``drivecycle report OUT`` reads the folder.

Spark's retries are safe: every task is a pure function of its inputs, and the files a task
writes are written to a temporary name and renamed.

Command line (also under ``spark-submit``)::

    python -m drivecycle.spark run INPUT... -o OUT [--candidates N] [--seed S] [--master URL]

The default master is ``local[*]``; under ``spark-submit`` the master it was given is used.
An input is a file or folder on a file system every worker sees (local, NFS, a mounted
bucket), read by the tasks from its path; or a URI with a scheme (``s3a://bucket/logs``,
``hdfs://namenode/fleet``, ``file:///data/logs``), listed on the driver through Spark's Hadoop
file system (a folder gives its own log files, not hidden, sorted by name, as a folder path
does) and read by Spark (``binaryFiles``), so object storage needs no mount: only the
connector and credentials the cluster already has for it. A log from a URI is named by its
URI in ``ingest.json`` and the report.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from typing import Any, Dict, List, Optional, Sequence

import drivecycle
from drivecycle import _native

__all__ = ["run", "main"]


def _one_thread() -> None:
    # Spark runs as many tasks as it has cores; the library's own thread pool in each would
    # oversubscribe them.
    os.environ.setdefault("RAYON_NUM_THREADS", "1")


def _fail_once(marker_dir: Optional[str], stage: str, index: int) -> None:
    """Fails the first attempt of task ``index`` of ``stage`` when ``marker_dir`` is set: the
    test of Spark's retry (a marker file records that the attempt was made)."""
    if not marker_dir:
        return
    marker = os.path.join(marker_dir, f"{stage}-{index}")
    if not os.path.exists(marker):
        open(marker, "w").close()
        raise RuntimeError(f"drivecycle.spark: first attempt of {stage} task {index} fails (test)")


def _write_atomic(path: str, data: bytes) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _parquet_bytes(table) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="snappy")
    return sink.getvalue().to_pybytes()


def _sources(files: Sequence[str]) -> List[str]:
    """A hive partition value for each input file: its name reduced to letters, digits, ``-``
    and ``_``, made unique with ``_2``, ``_3``, ... in input order."""
    out, used = [], set()
    for f in files:
        base = "".join(c if c.isalnum() or c in "-_" else "_" for c in os.path.basename(f))
        base = base.strip("_") or "file"
        name, k = base, 2
        while name in used:
            name, k = f"{base}_{k}", k + 1
        used.add(name)
        out.append(name)
    return out


def _report_rows(index: int, path: str, source: str, entry: Dict[str, Any],
                 parts: List[str]) -> List[Dict[str, Any]]:
    """The rows of the reports table for one file: one per trace, or one for a file that gave
    none."""
    rows = []
    for tr, part in zip(entry["traces"], parts):
        r = tr.get("report") or {}
        dropped = r.get("dropped") or {}
        rows.append({
            "input_index": index, "file": path, "source": part, "trace": tr["name"],
            "status": "ok", "reason": entry.get("error"),
            "fixes_read": r.get("fixes_read"), "fixes_kept": r.get("fixes_kept"),
            "fixes_dropped": sum(int(x) for x in dropped.values()) if dropped else None,
            "samples": r.get("samples"), "distance_m": r.get("distance_m"),
            "duration_s": r.get("duration_s"), "max_speed_kmh": r.get("max_speed_kmh"),
            "filled_share": r.get("filled_share"),
        })
    if not rows:
        rows.append({
            "input_index": index, "file": path, "source": None, "trace": None,
            "status": "failed", "reason": entry.get("error"), "fixes_read": None,
            "fixes_kept": None, "fixes_dropped": None, "samples": None, "distance_m": None,
            "duration_s": None, "max_speed_kmh": None, "filled_share": None,
        })
    return rows


_REPORT_SCHEMA = (
    "input_index LONG, file STRING, source STRING, trace STRING, status STRING, reason STRING, "
    "fixes_read LONG, fixes_kept LONG, fixes_dropped LONG, samples LONG, distance_m DOUBLE, "
    "duration_s DOUBLE, max_speed_kmh DOUBLE, filled_share DOUBLE"
)


def _is_uri(p: str) -> bool:
    """A URI with a scheme of two or more characters (``C:/logs`` is a path)."""
    return re.match(r"^[A-Za-z][A-Za-z0-9+.-]+://", p) is not None


def _list_uri(sc, uri: str) -> List[str]:
    """The log files a URI names, through Spark's Hadoop file system: a file as it is; a
    folder's own files that ``drivecycle run`` would take from it, sorted by name."""
    jvm = sc._jvm
    path = jvm.org.apache.hadoop.fs.Path(uri)
    try:
        fs = path.getFileSystem(sc._jsc.hadoopConfiguration())
        status = fs.getFileStatus(path)
        if not status.isDirectory():
            return [status.getPath().toString()]
        entries = fs.listStatus(path)
    except Exception as e:  # py4j wraps the JVM's FileNotFoundException, IOException, ...
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise drivecycle.DrivecycleError(f"listing {uri}: {msg}") from None
    names = [st.getPath().toString() for st in entries
             if st.isFile() and _native.is_log_name(st.getPath().getName())]
    return sorted(names)


def _expand(sc, inputs: Sequence[str]) -> List[tuple]:
    """The input files in ``drivecycle run``'s order, each with whether Spark reads it (it
    came from a URI: Hadoop writes ``file:///x`` back as ``file:/x``): each input in turn, a
    folder (path or URI) by its files."""
    files: List[tuple] = []
    for p in inputs:
        if _is_uri(p):
            files.extend((f, True) for f in _list_uri(sc, p))
        else:
            files.extend((f, False) for f in _native.expand_inputs([p]))
    return files


def _ranges(n: int, parts: int) -> List[tuple]:
    parts = max(1, min(parts, n)) if n else 1
    cuts = [n * k // parts for k in range(parts + 1)]
    return [(cuts[k], cuts[k + 1]) for k in range(parts)]


def session(master: Optional[str] = None, app: str = "drivecycle"):
    """The active SparkSession, or a new one on ``master`` (default ``local[*]`` unless
    ``spark-submit`` set one)."""
    from pyspark.sql import SparkSession

    # Workers run this interpreter (the one with drivecycle installed) unless told otherwise.
    os.environ.setdefault("PYSPARK_PYTHON", sys.executable)
    b = SparkSession.builder.appName(app)
    # Under spark-submit the JVM is already up (its gateway port is in the environment) with
    # the master it was given.
    if master:
        b = b.master(master)
    elif "PYSPARK_GATEWAY_PORT" not in os.environ:
        b = b.master("local[*]")
    return b.getOrCreate()


def run(inputs: Sequence[str], out_dir: str, *, candidates: int = 20_000, seed: int = 1,
        duration_s: Optional[float] = None, step_s: float = 1.0, keep_non_driving: bool = False,
        vehicle: Optional[str] = None, spark=None, master: Optional[str] = None,
        ingest_tasks: Optional[int] = None, search_tasks: Optional[int] = None,
        _fail_once_dir: Optional[str] = None) -> Dict[str, Any]:
    """The whole run on Spark (see the module documentation); returns what
    :func:`drivecycle.run` returns, with ``"spark"``: the tasks, timings per stage (s) and the
    population's statistics as reduced on Spark."""
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    inputs = [os.fspath(p) for p in inputs]
    spark = spark or session(master)
    sc = spark.sparkContext
    out_dir = os.fspath(out_dir)
    os.makedirs(out_dir, exist_ok=True)
    pq_dir = os.path.join(os.path.abspath(out_dir), "parquet")
    timings: Dict[str, float] = {}

    t0 = time.perf_counter()
    listed = _expand(sc, inputs)
    files = [f for f, _ in listed]
    if not files:
        raise drivecycle.DrivecycleError(f"no input files in {inputs}")
    sources = _sources(files)
    cwd = os.getcwd()
    n_ingest = ingest_tasks or min(len(files), max(2, sc.defaultParallelism * 4))
    fail_dir = _fail_once_dir

    def ingest_one(i, path, source, data=None):
        if data is not None:
            blob, entry, tables = _native.ingest_bytes(path, data, step_s=step_s)
        else:
            # The library names the file as given (as `drivecycle run` does): a relative path
            # is read from the driver's working directory.
            prev = os.getcwd()
            if not os.path.isabs(path):
                os.chdir(cwd)
            try:
                blob, entry, tables = _native.ingest_file(path, step_s=step_s)
            finally:
                os.chdir(prev)
        parts = []
        for k, (slug, table) in enumerate(tables):
            part = source if len(tables) == 1 else f"{source}_{k + 1}"
            parts.append(part)
            _write_atomic(os.path.join(pq_dir, "traces", f"source={part}", "part-0.parquet"),
                          _parquet_bytes(table))
        return (i, blob, json.dumps(_report_rows(i, path, source, entry, parts)))

    def ingest_part(index_part, rows):
        _one_thread()
        _fail_once(fail_dir, "ingest", index_part)
        return [ingest_one(i, path, source) for i, path, source in rows]

    rows = [(i, f, s) for i, (f, s) in enumerate(zip(files, sources))]
    from_uri = [r for r, (_, uri) in zip(rows, listed) if uri]
    by_uri = {f: (i, s) for i, f, s in from_uri}
    if len(by_uri) != len(from_uri):
        raise drivecycle.DrivecycleError("a URI's file is given twice: "
                                         + next(f for f in by_uri if files.count(f) > 1))

    def ingest_uri_part(index_part, pairs):
        _one_thread()
        _fail_once(fail_dir, "ingest-uri", index_part)
        out = []
        for path, data in pairs:
            if path not in by_uri:
                raise drivecycle.DrivecycleError(f"Spark read {path}, which was not listed")
            i, source = by_uri[path]
            out.append(ingest_one(i, path, source, data))
        return out

    local = [r for r, (_, uri) in zip(rows, listed) if not uri]
    rdds = []
    if local:
        rdds.append(sc.parallelize(local, min(n_ingest, len(local)))
                    .mapPartitionsWithIndex(ingest_part))
    if by_uri:
        if any("," in f for f in by_uri):
            # binaryFiles takes its paths joined by commas.
            raise drivecycle.DrivecycleError(
                "a URI with a comma in it: " + next(f for f in by_uri if "," in f))
        rdds.append(sc.binaryFiles(",".join(by_uri), minPartitions=min(n_ingest, len(by_uri)))
                    .mapPartitionsWithIndex(ingest_uri_part))
    got = (rdds[0] if len(rdds) == 1 else sc.union(rdds)).collect()
    got.sort(key=lambda x: x[0])
    if [g[0] for g in got] != list(range(len(files))):
        raise drivecycle.DrivecycleError("the ingest tasks did not return every file once")
    blobs = [g[1] for g in got]
    reports = [r for g in got for r in json.loads(g[2])]
    spark.createDataFrame(reports, _REPORT_SCHEMA).coalesce(1).write.mode("overwrite").parquet(
        os.path.join(pq_dir, "reports"))
    timings["ingest_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    pop, n_members, set_aside = _native.population(blobs, keep_non_driving=keep_non_driving)
    pop_bc = sc.broadcast(pop)
    n_stats = min(n_members, max(2, sc.defaultParallelism * 2))

    def stats_part(index_part, ranges):
        _one_thread()
        _fail_once(fail_dir, "stats", index_part)
        import pyarrow as pa

        out = []
        for a, b in ranges:
            parts = _native.member_stats(pop_bc.value, a, b)
            if parts:
                trips = pa.concat_tables([t for _, _, t in parts])
                _write_atomic(os.path.join(pq_dir, "microtrips", f"part-{a:06d}.parquet"),
                              _parquet_bytes(trips))
            out.extend((k, json.dumps(p)) for k, p, _ in parts)
        return out

    member_parts = (sc.parallelize(_ranges(n_members, n_stats), n_stats)
                    .mapPartitionsWithIndex(stats_part).collect())
    member_parts.sort(key=lambda x: x[0])
    if [k for k, _ in member_parts] != list(range(n_members)):
        raise drivecycle.DrivecycleError("the statistics tasks did not return every member once")
    population_stats = _native.reduce_stats([json.loads(p) for _, p in member_parts])
    timings["stats_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    n_search = search_tasks or max(sc.defaultParallelism * 2, -(-candidates // 250_000))
    search_ranges = _ranges(candidates, n_search)

    def search_part(index_part, ranges):
        _one_thread()
        _fail_once(fail_dir, "search", index_part)
        return [json.dumps(_native.search_range(pop_bc.value, a, b, candidates=candidates,
                                                seed=seed, duration_s=duration_s))
                for a, b in ranges]

    parts = (sc.parallelize(search_ranges, len(search_ranges))
             .mapPartitionsWithIndex(search_part).collect())
    merged = _native.merge_search([json.loads(p) for p in parts], candidates=candidates,
                                  seed=seed, duration_s=duration_s)
    timings["search_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # With URIs among the inputs the job is given the listed files (nothing to open here).
    result = _native.finish_run(files if by_uri else inputs, out_dir, blobs, merged,
                                vehicle=vehicle, candidates=candidates, seed=seed,
                                duration_s=duration_s, step_s=step_s,
                                keep_non_driving=keep_non_driving, listed=bool(by_uri))
    timings["finish_s"] = time.perf_counter() - t0
    pop_bc.unpersist()
    result["spark"] = {
        "master": sc.master,
        "files": len(files),
        "members": n_members,
        "set_aside": set_aside,
        "tasks": {"ingest": n_ingest, "stats": n_stats, "search": len(search_ranges)},
        "timings_s": timings,
        "population_stats": population_stats,
    }
    with open(os.path.join(out_dir, "parquet", "spark.json"), "w") as f:
        json.dump({k: v for k, v in result["spark"].items()}, f, indent=1)
    return result


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m drivecycle.spark",
                                description="drivecycle run over many logs on Apache Spark")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="ingest, statistics, candidate search on Spark; the run "
                                   "folder drivecycle run writes")
    r.add_argument("inputs", nargs="+", help="log files or folders of them")
    r.add_argument("-o", "--out", required=True, help="run folder")
    r.add_argument("--candidates", type=int, default=20_000)
    r.add_argument("--seed", type=int, default=1)
    r.add_argument("--duration", type=float, default=None, help="target cycle duration, s")
    r.add_argument("--vehicle", default=None, help="vehicle file (TOML)")
    r.add_argument("--step", type=float, default=1.0, help="resampling step, s")
    r.add_argument("--keep-non-driving", action="store_true")
    r.add_argument("--master", default=None, help="Spark master URL (default local[*])")
    r.add_argument("--search-tasks", type=int, default=None)
    a = p.parse_args(argv)
    try:
        res = run(a.inputs, a.out, candidates=a.candidates, seed=a.seed, duration_s=a.duration,
                  vehicle=a.vehicle, step_s=a.step, keep_non_driving=a.keep_non_driving,
                  master=a.master, search_tasks=a.search_tasks)
    except drivecycle.DrivecycleError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    s = res["spark"]
    st = res["stats"]
    print(f"spark        {s['master']}: {s['files']} file(s), {s['members']} member(s); tasks "
          f"{s['tasks']}")
    print(f"cycle        score {st['score']:.2f} % (best of {a.candidates})")
    print("timings      " + ", ".join(f"{k} {v:.2f}" for k, v in s["timings_s"].items()))
    print(f"wrote        {res['report']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
