import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import pyarrow as pa

_Path = Union[str, os.PathLike[str]]
# A bundled cycle's name, a CSV path, a table (pyarrow, pandas, dict of columns) with
# time_s and speed_kmh, or an (table, report) pair from ingest().
Cycle = Union[str, os.PathLike[str], pa.Table, pa.RecordBatch, Mapping[str, Any],
              Tuple[pa.Table, Dict[str, Any]], Any]

class DrivecycleError(ValueError):
    """An input drivecycle cannot use; the message is the Rust library's, naming the file."""

def read_ulog(path: _Path, topics: Optional[Sequence[str]] = None) -> Dict[str, pa.Table]: ...
def ingest(
    path: _Path,
    *,
    format: Optional[str] = None,
    topic: Optional[str] = None,
    multi_id: Optional[int] = None,
    step_s: Optional[float] = 1.0,
    min_fix_type: Optional[int] = None,
    max_speed_mps: Optional[float] = None,
    split_gap_s: Optional[float] = None,
) -> List[Tuple[pa.Table, Dict[str, Any]]]: ...
def load_cycle(name: _Path) -> pa.Table: ...
def stats(cycle: Union[Cycle, Sequence[Cycle]]) -> Dict[str, Any]: ...
def microtrips(cycles: Union[Cycle, Sequence[Cycle]]) -> pa.Table: ...
def build(
    population: Union[Cycle, Sequence[Cycle]],
    *,
    candidates: int = 20000,
    seed: int = 1,
    duration_s: Optional[float] = None,
    top: Optional[int] = None,
) -> Dict[str, Any]: ...
def analyze(cycle: Cycle, vehicle: Optional[_Path] = None) -> Dict[str, Any]: ...
def simulate(
    cycle: Cycle,
    vehicle: Optional[_Path] = None,
    *,
    gear: Optional[int] = None,
    regen_share: Optional[float] = None,
    steps: bool = True,
) -> Tuple[Dict[str, Any], Optional[pa.Table]]: ...
def run(
    inputs: Union[_Path, Sequence[_Path]],
    out_dir: _Path,
    *,
    vehicle: Optional[_Path] = None,
    candidates: int = 20000,
    seed: int = 1,
    duration_s: Optional[float] = None,
    step_s: float = 1.0,
    keep_non_driving: bool = False,
) -> Dict[str, Any]: ...

# Fleet scale: the pieces drivecycle.spark runs in its tasks (docs/python.md).
def expand_inputs(inputs: Sequence[_Path]) -> List[str]:
    """The input files, folders expanded, in the order ``drivecycle run`` reads them."""
def ingest_file(path: _Path, *, step_s: float = 1.0) -> Tuple[bytes, Dict[str, Any], List[Tuple[str, pa.Table]]]:
    """One file read and cleaned as ``drivecycle run`` does: (result bytes, its ingest.json
    entry, [(trace slug, trace table)])."""
def ingest_bytes(name: _Path, data: bytes, *, step_s: float = 1.0) -> Tuple[bytes, Dict[str, Any], List[Tuple[str, pa.Table]]]:
    """:func:`ingest_file` on a file's bytes (fetched from object storage), ``name`` naming
    it as its path would."""
def is_log_name(name: str) -> bool:
    """True for a folder entry a run takes from the folder: not hidden, a log's extension."""
def population(files: Sequence[bytes], *, keep_non_driving: bool = False) -> Tuple[bytes, int, List[str]]:
    """The files' results (in input order) assembled: (population bytes, members, set aside)."""
def member_stats(population: bytes, start: int, end: int) -> List[Tuple[int, Dict[str, Any], pa.Table]]:
    """Members start..end: (member index, statistics part, micro-trips table) each."""
def reduce_stats(parts: Sequence[Mapping[str, Any]]) -> Dict[str, Any]:
    """The population's statistics from every member's part, in member order."""
def search_range(population: bytes, start: int, end: int, *, candidates: int, seed: int = 1,
                 duration_s: Optional[float] = None) -> Dict[str, Any]:
    """Candidates start..end of the run's search: {ranges, rejected, best: [(score, index)]}."""
def merge_search(parts: Sequence[Mapping[str, Any]], *, candidates: int, seed: int = 1,
                 duration_s: Optional[float] = None) -> Dict[str, Any]:
    """Search parts merged (any order gives the same)."""
def finish_run(inputs: Sequence[_Path], out_dir: _Path, files: Sequence[bytes],
               search: Mapping[str, Any], *, vehicle: Optional[_Path] = None,
               candidates: int = 20000, seed: int = 1, duration_s: Optional[float] = None,
               step_s: float = 1.0, keep_non_driving: bool = False,
               listed: bool = False) -> Dict[str, Any]:
    """The rest of the run from the files' results and the merged search: run()'s folder.
    ``listed``: ``inputs`` are the files themselves (URIs read elsewhere), not opened here."""
