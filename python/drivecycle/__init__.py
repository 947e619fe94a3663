"""drivecycle: drive cycles from real vehicle logs, and an EV simulated on them.

The Rust library crates (ULog reader, GPS ingest, cycle statistics and candidate search,
forward simulation) called in-process: tables come back as ``pyarrow.Table`` (built in Rust,
handed over through the Arrow C data interface without copying the columns), results as
dicts. Units are in every column and key name (``time_s``, ``speed_kmh``, ``wh_per_km``).

A *cycle* argument is a bundled cycle's name (``"udds"``, ``"hwfet"``, ``"wltc2"``, ...), the
path of a CSV with ``time_s,speed_kmh`` columns, or a table (pyarrow, pandas, or a dict of
columns) with ``time_s`` and ``speed_kmh`` and optionally ``segment``, ``altitude_m``,
``grade_pct`` -- the trace tables :func:`ingest` returns are such tables.

Every error from the library is raised as :class:`DrivecycleError` (a ``ValueError``) with the
library's own message, which names the file and the line or byte offset.
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import pyarrow as pa

from . import _native
from ._native import DrivecycleError

__all__ = [
    "DrivecycleError",
    "read_ulog",
    "ingest",
    "load_cycle",
    "stats",
    "microtrips",
    "build",
    "analyze",
    "simulate",
    "run",
]

_TABLE_COLUMNS = ("time_s", "speed_kmh", "segment", "altitude_m", "grade_pct")


def _columns(table: Any) -> Dict[str, Any]:
    """The columns of a pyarrow table, a pandas DataFrame or a dict, as lists for the native side."""
    if isinstance(table, tuple) and len(table) == 2 and isinstance(table[1], dict):
        table = table[0]  # an (table, report) pair from ingest()
    if isinstance(table, pa.RecordBatch):
        table = pa.Table.from_batches([table])
    if isinstance(table, pa.Table):
        meta = table.schema.metadata or {}
        name = meta.get(b"name", b"table").decode("utf-8", "replace")
        cols = {c: table.column(c).to_pylist() for c in _TABLE_COLUMNS if c in table.column_names}
        return {"name": name, **cols}
    if hasattr(table, "columns") and hasattr(table, "__getitem__"):  # pandas-like
        cols = {c: [None if v != v else v for v in table[c].tolist()]
                for c in _TABLE_COLUMNS if c in table.columns}
        return {"name": str(getattr(table, "name", None) or "table"), **cols}
    if isinstance(table, dict):
        return {"name": table.get("name", "table"),
                **{c: list(table[c]) for c in _TABLE_COLUMNS if c in table}}
    raise TypeError(
        "a cycle is a bundled cycle's name, a CSV path, or a table with time_s and speed_kmh, "
        f"not {type(table).__name__}"
    )


def _cycle(c: Any) -> Any:
    if isinstance(c, (str, os.PathLike)):
        return os.fspath(c)
    return _columns(c)


def _many(cs: Any) -> Any:
    if isinstance(cs, (list, tuple)) and not (
        isinstance(cs, tuple) and len(cs) == 2 and isinstance(cs[1], dict)
    ):
        return [_cycle(c) for c in cs]
    return [_cycle(cs)]


def read_ulog(path: Union[str, os.PathLike], topics: Optional[Sequence[str]] = None) -> Dict[str, pa.Table]:
    """Reads a PX4 ULog file: one ``pyarrow.Table`` per topic instance.

    Keys are topic names (``"vehicle_gps_position"``), with ``_N`` appended for instance
    (multi_id) N > 0, as pyulog's ``ulog2csv`` names its files. There is one column per
    flattened field with pyulog's names (``"q[0]"``, ``"esc[1].rpm"``), ``_padding`` fields left
    out; ``timestamp`` is int64 µs; integer and float fields keep their C types; ``bool`` is an
    Arrow boolean; ``char`` a uint8. Each table's schema metadata holds ``topic``,
    ``multi_id`` and ``msg_id``. ``topics`` limits decoding to the topics named.

    A damaged log is read as far as it can be (as pyulog does); a file that is not a ULog
    raises :class:`DrivecycleError` naming the file and byte offset.
    """
    return _native.read_ulog(os.fspath(path), None if topics is None else list(topics))


def ingest(path: Union[str, os.PathLike], **options: Any) -> List[Tuple[pa.Table, Dict[str, Any]]]:
    """Reads any GPS log (ULog, MCAP, GPX, NMEA, GPS CSV; detected from its content) and cleans
    it into speed traces: a list of ``(trace, report)``, one per track in the file.

    ``trace`` has the trace CSV's columns: ``time_s``, ``speed_kmh``, ``segment``, ``lat_deg``,
    ``lon_deg``, ``altitude_m``, ``grade_pct``, ``fix_type``, ``filled`` (missing values are
    nulls); ``report`` says what cleaning did, plus ``part``, the track's name within the file.

    Options (keyword only): ``format`` (``"ulog"``, ``"mcap"``, ``"gpx"``, ``"nmea"``,
    ``"csv"``: force instead of detecting), ``topic`` and ``multi_id`` (the ULog topic or MCAP
    channel to read), ``step_s`` (resampling step, s; default 1.0 as ``drivecycle ingest``; ``None``: the
    fixes as cleaned), ``min_fix_type``,
    ``max_speed_mps``, ``split_gap_s`` (cleaning limits; defaults as ``drivecycle ingest``).

    A file that cannot be read raises :class:`DrivecycleError`; a track that fails beside
    others that clean is reported with ``warnings.warn``.
    """
    return _native.ingest(os.fspath(path), **options)


def load_cycle(name: Union[str, os.PathLike]) -> pa.Table:
    """A bundled standard cycle (``"udds"``, ``"hwfet"``, ``"wltc2"``, ``"kathmandu"``...) or a
    cycle CSV as a table of ``time_s``, ``speed_kmh`` (and ``grade_pct`` when it has one)."""
    return _native.load_cycle(os.fspath(name))


def stats(cycle: Any) -> Dict[str, Any]:
    """The statistics of a cycle as ``drivecycle stats --json`` gives them (SI units: m, s,
    m/s, m/s²; shares in %). A list of cycles gives the population's statistics, taken as one."""
    if isinstance(cycle, (list, tuple)) and not (
        isinstance(cycle, tuple) and len(cycle) == 2 and isinstance(cycle[1], dict)
    ):
        return _native.stats([_cycle(c) for c in cycle])
    return _native.stats(_cycle(cycle))


def microtrips(cycles: Any) -> pa.Table:
    """The micro-trips (rest to rest) of a cycle or of a list of cycles, one row each:
    ``trace``, ``trace_name``, ``index``, ``start_s``, ``end_s``, ``duration_s``,
    ``distance_m``, ``avg_speed_kmh``, ``max_speed_kmh``, ``idle_s``, ``starts_at_rest``,
    ``ends_at_rest``, ``ends_in_stop``, ``group`` (0 here: groups are assigned by :func:`build`)."""
    return _native.microtrips(_many(cycles))


def build(population: Any, *, candidates: int = 20_000, seed: int = 1,
          duration_s: Optional[float] = None, top: Optional[int] = None) -> Dict[str, Any]:
    """The candidate search: the cycle that best represents the population.

    ``population`` is a list of cycles (each trace segment is one member). Returns
    ``drivecycle build --json``'s result as a dict (``population`` and ``chosen``
    statistics, ``assessment``, ``ranked``, ``microtrips``, ``groups``, ``warnings``...) plus
    ``cycle``, the chosen cycle as a table. The same seed gives the same cycle.
    """
    return _native.build(_many(population), candidates=candidates, seed=seed,
                         duration_s=duration_s, top=top)


def analyze(cycle: Any, vehicle: Optional[Union[str, os.PathLike]] = None) -> Dict[str, Any]:
    """Quasi-static analysis of the vehicle on a cycle, per gear (torque, power and speed
    demand against the motor's limits), as ``drivecycle analyze --json``. ``vehicle`` is a
    vehicle TOML file; default: the study's Nissan Frontier EV."""
    return _native.analyze(_cycle(cycle), None if vehicle is None else os.fspath(vehicle))


def simulate(cycle: Any, vehicle: Optional[Union[str, os.PathLike]] = None, *,
             gear: Optional[int] = None, regen_share: Optional[float] = None,
             steps: bool = True) -> Tuple[Dict[str, Any], Optional[pa.Table]]:
    """Forward simulation of the vehicle on a cycle: ``(summary, steps)``.

    ``summary`` is ``drivecycle sim --json``'s dict (``wh_per_km``, ``energy`` flows in kWh,
    SOC, peaks...). ``steps`` is a table with one row per sample (``time_s``,
    ``speed_kmh``, ``torque_nm``, ``motor_power_kw``, ``soc_pct``, ...), or ``None`` with
    ``steps=False`` (faster). ``gear`` and ``regen_share`` override the vehicle file's.
    """
    return _native.simulate(_cycle(cycle), None if vehicle is None else os.fspath(vehicle),
                            gear=gear, regen_share=regen_share, steps=steps)


def run(inputs: Union[str, os.PathLike, Sequence[Union[str, os.PathLike]]],
        out_dir: Union[str, os.PathLike], *, vehicle: Optional[Union[str, os.PathLike]] = None,
        candidates: int = 20_000, seed: int = 1, duration_s: Optional[float] = None,
        step_s: float = 1.0, keep_non_driving: bool = False) -> Dict[str, Any]:
    """The whole job on logs (files or folders of them): ingest -> population (walking and
    cycling set aside unless ``keep_non_driving``) -> build -> statistics -> quasi-static
    analysis (beside HWFET and WLTC-2) -> forward simulation (and at regeneration shares 0,
    30, 50, 80 %, and in every gear) -> sweeps -> report: ``drivecycle run``'s own job (the
    ``drivecycle-pipeline`` crate), not a copy of it.

    Writes into ``out_dir`` the run folder ``drivecycle run -o`` writes (docs/report.md):
    ``run.json`` with its manifest, ``ingest.json``, ``traces/NN-NAME.csv``, ``cycle.csv``,
    ``build.json``, ``stats.json``, ``vehicle.toml``, ``analysis.json``, ``sim_summary.json``,
    ``sim_steps.csv``, ``regen.json``, ``sim_regen.csv``, ``sim_gears.csv``, ``sweep.json``,
    ``charts/*.svg`` (no PNG copies) and ``report.html``. Files are written in place (no
    staging folder or lock, as the CLI has). Returns a dict: ``out_dir``, ``files``,
    ``report`` (its path), ``inputs`` (``ingest.json``'s entries), ``set_aside``, ``cycle``
    (table), ``build`` (the build result, with both statistics), ``stats``, ``analysis`` (per
    cycle), ``summary``, ``steps`` (table), ``regen``, ``sweeps``.
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    return _native.run([os.fspath(p) for p in inputs], os.fspath(out_dir),
                       vehicle=None if vehicle is None else os.fspath(vehicle),
                       candidates=candidates, seed=seed, duration_s=duration_s,
                       step_s=step_s, keep_non_driving=keep_non_driving)


# The pieces of a run that a cluster spreads over its workers (drivecycle.spark uses them; see
# docs/python.md, "Fleet scale"). Bytes cross between tasks; the driver assembles in order.
from ._native import (  # noqa: E402
    expand_inputs,
    finish_run,
    ingest_bytes,
    ingest_file,
    is_log_name,
    member_stats,
    merge_search,
    population,
    reduce_stats,
    search_range,
)

__all__ += [
    "expand_inputs",
    "ingest_file",
    "ingest_bytes",
    "is_log_name",
    "population",
    "member_stats",
    "reduce_stats",
    "search_range",
    "merge_search",
    "finish_run",
]
