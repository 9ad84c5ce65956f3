"""Sweep results on disk: a directory of Parquet part files, one per finished chunk.

Each part file is written whole to a hidden temporary name and then renamed,
so a sweep killed at any moment leaves only complete part files (pyarrow and
pandas skip names starting with ``.`` or ``_``). Rows are keyed by the design
key (:func:`cageopt.sweep.grid.design_key`); when a key appears in several
part files (a design retried after an error) the newest row wins. The
directory reads as one table with :func:`read_sweep`, ``pandas.read_parquet``
or ``pyarrow.dataset``.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from cageopt.errors import MissingFileError, ProblemError

#: File describing the sweep (problem, grid, settings) in the output directory.
MANIFEST = "_sweep.json"
_PART_PREFIX = "part-"

#: Columns every row has (besides the varied fields), in this order.
RESULT_COLUMNS = ("key", "design", "shape", "fingers", "links", "status", "caged", "margin",
                  "clearance", "theta", "object_position", "object_quaternion", "binding",
                  "reason", "error", "warm", "solves", "attempts", "time_s", "hold",
                  "escape_lower", "escape_upper", "verdict", "verify_time_s")


def _schema_fields() -> list[Any]:
    import pyarrow as pa

    floats = pa.list_(pa.float64())
    types = {"key": pa.string(), "design": pa.int64(), "shape": pa.string(),
             "fingers": pa.int64(), "links": pa.int64(), "status": pa.string(),
             "caged": pa.bool_(), "margin": pa.float64(), "clearance": pa.float64(),
             "theta": floats, "object_position": floats, "object_quaternion": floats,
             "binding": pa.string(), "reason": pa.string(), "error": pa.string(),
             "warm": pa.bool_(), "solves": pa.int64(), "attempts": pa.int64(),
             "time_s": pa.float64(), "hold": pa.string(), "escape_lower": pa.float64(),
             "escape_upper": pa.float64(), "verdict": pa.string(),
             "verify_time_s": pa.float64()}
    return [pa.field(name, types[name]) for name in RESULT_COLUMNS]


def load_table_library() -> None:
    """Import pyarrow and pandas now [about 0.8 s]: a sweep calls this while its
    workers boot, so the table is not waited for after the last design."""
    import pandas  # noqa: F401
    import pyarrow  # noqa: F401


def rows_table(rows: Sequence[Mapping[str, Any]], varied: Sequence[str]) -> Any:
    """A pyarrow Table of result rows: fixed columns typed, varied fields inferred,
    plus ``theta_1 … theta_L`` for plotting."""
    import pyarrow as pa

    fields = _schema_fields()
    arrays = [pa.array([row.get(f.name) for row in rows], type=f.type) for f in fields]
    names = [f.name for f in fields]
    for name in varied:
        arrays.append(pa.array([row.get(name) for row in rows]))
        names.append(name)
    links = max((len(row["theta"]) for row in rows if row.get("theta") is not None), default=0)
    for j in range(links):
        arrays.append(pa.array([row["theta"][j] if row.get("theta") is not None
                                and j < len(row["theta"]) else None for row in rows],
                               type=pa.float64()))
        names.append(f"theta_{j + 1}")
    return pa.Table.from_arrays(arrays, names=names)


class SweepStore:
    """The output directory of a sweep.

    Args:
        path: directory (created if missing); an existing file is refused.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise ProblemError("out", f"{self.path} is a file; sweep results are a directory "
                               "of Parquet parts")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise ProblemError("out", f"cannot create {self.path} ({error.strerror})") from None

    def parts(self) -> list[Path]:
        """Finished part files, oldest first."""
        return sorted(p for p in self.path.glob(f"{_PART_PREFIX}*.parquet") if p.is_file())

    def write(self, rows: Sequence[Mapping[str, Any]], varied: Sequence[str], chunk: str
              ) -> Path:
        """Write one finished chunk atomically; returns the part file."""
        import pyarrow.parquet as pq

        name = f"{_PART_PREFIX}{time.time_ns():020d}-{os.getpid()}-{chunk}.parquet"
        final = self.path / name
        temporary = self.path / f".{name}.tmp"
        pq.write_table(rows_table(rows, varied), temporary)
        with open(temporary, "rb") as handle:  # durable before it becomes visible
            os.fsync(handle.fileno())
        os.replace(temporary, final)
        return final

    def write_manifest(self, manifest: Mapping[str, Any]) -> None:
        temporary = self.path / f".{MANIFEST}.tmp"
        temporary.write_text(json.dumps(manifest, indent=2, default=str) + "\n")
        os.replace(temporary, self.path / MANIFEST)


def check_same_problem(path: str | os.PathLike[str], problem: Any) -> None:
    """Refuse to add rows of ``problem`` (a :class:`cageopt.problem.Problem`) to
    the sweep directory ``path`` when its manifest is of another problem: the
    rows would mix, and read or plotted together they would be a false table."""
    manifest = Path(path) / MANIFEST
    if not manifest.is_file():
        return
    try:
        earlier = json.loads(manifest.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ProblemError("out", f"{manifest}: cannot read the sweep's manifest ({error})"
                           ) from None
    ours = json.loads(json.dumps(problem.to_dict(), default=str))  # as the manifest has it
    if not isinstance(earlier, dict) or earlier.get("problem") == ours:
        return
    theirs = earlier.get("source") or earlier.get("name") or "another problem"
    mine = problem.source or problem.name
    same = " (another version of that file)" if theirs == mine else ""
    raise ProblemError("out", f"{path} holds a sweep of {theirs}{same}, not of {mine}; "
                       "give another --out, or remove that folder")


def read_sweep(path: str | os.PathLike[str]) -> Any:
    """Every row of a sweep directory (or one Parquet file) as a pandas DataFrame.

    Part files may have different varied fields or θ̄ lengths (sweeps sharing a
    directory); their columns are unioned. The newest row of each key is kept.
    """
    source = Path(path)
    if not source.exists():
        raise MissingFileError("sweep", f"{source}: not found")
    files = SweepStore(source).parts() if source.is_dir() else [source]
    return newest_rows([read_part(file) for file in files])


def read_part(file: Path) -> Any:
    """One part file as a pandas DataFrame, or a ProblemError naming it."""
    import pyarrow.parquet as pq

    try:
        return pq.read_table(file).to_pandas()
    except Exception as error:  # a foreign or damaged file: say which one
        raise ProblemError("sweep", f"{file}: cannot read Parquet ({error})") from None


def newest_rows(frames: Sequence[Any]) -> Any:
    """The rows of ``frames`` (oldest first) in one DataFrame, columns unioned,
    the newest row of each key kept, sorted by design."""
    import pandas as pd

    if not frames:
        return pd.DataFrame(columns=list(RESULT_COLUMNS))
    frame = pd.concat(frames, ignore_index=True)
    if "key" in frame.columns:
        frame = frame.drop_duplicates("key", keep="last")
    if "design" in frame.columns:
        frame = frame.sort_values("design", kind="stable")
    return frame.reset_index(drop=True)


def smallest_caged(frame: Any, along: str, size: str) -> Any:
    """For every value of ``along``, the smallest ``size`` whose design is caged
    (a DataFrame with both columns, sorted by ``along``)."""
    caged = frame[frame["caged"].astype(bool)]
    return caged.groupby(along, as_index=False)[size].min().sort_values(along)
