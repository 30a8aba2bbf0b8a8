"""The one reader of what runs and plans leave on disk.

Every tool that reads a run folder (``load_run``, the replay, the report, run.png, a campaign
resuming its finished runs) or a plan folder (the replay, the report) reads it here, so a damaged
folder gives the same one-line ``AerotowError`` everywhere, naming the file and the field, and
nothing read can make a later step hang or run out of memory:

* ``summary.json``: a JSON object of at most ``MAX_JSON_BYTES``, validated as ``RunSummary``
  (wrong types, a ``snaps`` list of numbers: refused naming the field);
* ``scenario.yaml``: UTF-8 text read with ``aerotow.io``'s limits, validated as a ``Scenario``;
* ``log.parquet`` (or the stream a killed run left): a readable Parquet file of numeric columns
  with a ``t`` column; at least one row; times finite, increasing and within
  ``MAX_LOG_TIME_S`` (a log with times of 1e300 would ask a replay for 1e302 frames); every
  quaternion (``payload_qw..qz``, ``robot{i}_qw..qz``) of non-zero norm. The table handed back
  owns its memory (writable arrays, whatever buffers the file was read into);
* a plan folder: ``plan.parquet`` (the same checks) and ``plan.json`` (its ``team``, ``room``,
  ``obstacles`` and ``radius`` typed); a folder with ``plan.json`` and no ``plan.parquet`` is not
  a plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from aerotow.errors import AerotowError
from aerotow.io import (
    Vec3,
    pydantic_message,
    read_json_object,
    read_text,
    shown_path,
)

if TYPE_CHECKING:
    import pandas as pd
    import pyarrow as pa

    from aerotow.sim.results import RunSummary
    from aerotow.sim.scenario import Scenario

SUMMARY = "summary.json"
SCENARIO = "scenario.yaml"
PLAN_LOG = "plan.parquet"
PLAN_JSON = "plan.json"

#: Largest absolute time in a log, s: ten days, beyond the longest run a scenario allows (one day).
MAX_LOG_TIME_S = 864_000.0
#: Norm below which a logged quaternion is no rotation at all.
MIN_QUATERNION_NORM = 1e-6


def _bad(path: Path, message: str) -> AerotowError:
    return AerotowError(f"{shown_path(path)}: {message}")


def read_summary(path: str | Path) -> RunSummary:
    """summary.json validated as ``RunSummary`` (one line naming the file and the field)."""
    from aerotow.sim.results import RunSummary

    return RunSummary.read(Path(path))


def read_scenario(path: str | Path) -> Scenario:
    """A run's or a plan's scenario.yaml (UTF-8, ``aerotow.io``'s limits), validated. A team or
    trajectory named relative to the file is found beside it."""
    from aerotow.sim.scenario import load_scenario

    path = Path(path)
    read_text(path, "scenario file")  # not UTF-8, binary, oversized: one line naming the file
    return load_scenario(str(path))


def _numeric(table: pa.Table, path: Path) -> pa.Table:
    import pyarrow as pa

    for name, typ in zip(table.column_names, table.schema.types, strict=True):
        if not (pa.types.is_floating(typ) or pa.types.is_integer(typ)):
            raise _bad(path, f"column {name} is of type {typ}, not numbers")
    return table


def check_log(table: pa.Table, path: str | Path, min_rows: int = 1) -> pa.Table:
    """Refuse a log table no reader can use: no ``t`` column, fewer than ``min_rows`` rows, times
    not finite, not increasing or beyond ``MAX_LOG_TIME_S``, non-numeric columns, zero-norm
    quaternions. Returns the table (float64 columns owning their memory)."""
    import pyarrow as pa

    from aerotow.sim.log import float_values

    path = Path(path)
    _numeric(table, path)
    if "t" not in table.column_names:
        raise _bad(path, "column t (time, s) is missing")
    rows = table.num_rows
    if rows < min_rows:
        raise _bad(
            path,
            f"t: {rows} rows; needs at least {min_rows} (the run stopped before it logged "
            f"{'a sample' if min_rows == 1 else 'enough samples'})",
        )
    # one copy into memory this process owns (a buffer read from a file may be read-only)
    # (read from the Arrow buffers: ``to_numpy`` and ``pa.array`` would import pandas first, half
    # a second before run.png can be drawn)
    cols = {name: np.array(float_values(table.column(name))) for name in table.column_names}
    t = cols["t"]
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise _bad(path, f"t = {t[bad[0]]} at row {bad[0]}: times must be finite numbers")
    big = np.flatnonzero(np.abs(t) > MAX_LOG_TIME_S)
    if big.size:
        raise _bad(
            path,
            f"t = {t[big[0]]:.6g} at row {big[0]}: beyond {MAX_LOG_TIME_S:g} s (no run is that "
            "long)",
        )
    if rows > 1:
        back = np.flatnonzero(np.diff(t) <= 0)
        if back.size:
            k = int(back[0]) + 1
            raise _bad(
                path,
                f"t = {t[k]:.6g} at row {k}: times must increase (row {k - 1}: {t[k - 1]:.6g})",
            )
    for prefix in _quaternion_prefixes(cols):
        q = np.stack([cols[f"{prefix}_q{a}"] for a in "wxyz"], axis=1)
        norm = np.linalg.norm(q, axis=1)
        # non-finite values are a diverged run's business (its log is kept); only a finite
        # quaternion of zero norm is no rotation at all
        zero = np.flatnonzero(np.isfinite(norm) & (norm < MIN_QUATERNION_NORM))
        if zero.size:
            raise _bad(
                path,
                f"{prefix}_qw..qz at row {zero[0]} (t = {t[zero[0]]:.6g} s): a quaternion of "
                f"norm {norm[zero[0]]:.3g}, not a rotation",
            )
    arrays = [
        pa.Array.from_buffers(pa.float64(), len(v), [None, pa.py_buffer(v)]) for v in cols.values()
    ]
    return pa.Table.from_arrays(arrays, names=list(cols))


def _quaternion_prefixes(cols: dict[str, Any]) -> list[str]:
    return [
        name[:-3]
        for name in cols
        if name.endswith("_qw") and all(f"{name[:-3]}_q{a}" in cols for a in "xyz")
    ]


def read_parquet_log(path: str | Path, min_rows: int = 1) -> pa.Table:
    """A Parquet log (run or plan) read and checked (``check_log``)."""
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise _bad(path, "missing")
    try:
        with pq.ParquetFile(path) as f:
            table = f.read()
    except Exception as err:  # pyarrow raises several types for unreadable files
        reason = " ".join(str(err).split())[:160]
        raise _bad(path, f"not a readable Parquet file ({reason})") from None
    return check_log(table, path, min_rows)


class LoadedRun(NamedTuple):
    """A run folder read back by ``load_run``: the log and the summary.

    Attributes:
        log: one row per log sample (columns: ``aerotow.sim.columns``; times in s, positions in
            m, tensions in N).
        summary: the run's summary; None for a run that was killed (its log then holds every
            block completed before the kill).
    """

    log: pd.DataFrame
    summary: RunSummary | None


def load_run(folder: str | Path) -> LoadedRun:
    """Read a run folder: ``log, summary = load_run("runs/hover")``.

    The scenario as run is ``aerotow.sim.load_scenario(folder / "scenario.yaml")``. Every file is
    checked as it is read (``read_run``). A run killed outright left its log as a stream
    (``log.partial.arrows``): every complete block of it is recovered.

    Args:
        folder: the run folder (``aerotow.sim.run``'s ``out``).

    Returns:
        The log as a pandas table and the summary (None for a killed run).

    Raises:
        AerotowError: a damaged or missing folder or file: one line naming the file and the
            field.
    """
    run = read_run(folder, scenario=False)
    return LoadedRun(run.frame(), run.summary)


@dataclass(frozen=True)
class RunFolder:
    """A run folder, read and checked (``read_run``).

    Attributes:
        folder: the folder.
        log: the table (columns ``aerotow.sim.columns``).
        complete: False for a run killed outright (its log is every block written before the
            kill; summary is then None).
        summary: summary.json, None when absent.
        scenario: scenario.yaml, else the built-in scenario the summary names, else None.
    """

    folder: Path
    log: pa.Table
    complete: bool
    summary: RunSummary | None
    scenario: Scenario | None

    def frame(self) -> pd.DataFrame:
        """The log as a pandas table (writable columns)."""
        return self.log.to_pandas()

    def summary_dict(self) -> dict:
        """The summary as plain values ({} when there is none)."""
        return {} if self.summary is None else self.summary.to_dict()


def is_run_folder(folder: str | Path) -> bool:
    from aerotow.sim.log import LOG, STREAM

    folder = Path(folder)
    return (folder / LOG).is_file() or (folder / STREAM).is_file()


def read_run(folder: str | Path, min_rows: int = 1, scenario: bool = True) -> RunFolder:
    """Read a run folder, every file checked: the tools' common reader.

    Reads ``log.parquet`` (or a killed run's stream), ``summary.json`` and ``scenario.yaml``.

    Args:
        folder: the run folder.
        min_rows: fewer logged rows are refused (a replay needs two).
        scenario: read the scenario too (False: ``RunFolder.scenario`` is None).

    Returns:
        The folder's log, completeness, summary and scenario.

    Raises:
        AerotowError: not a folder, no log, or a damaged file: one line naming the file and the
            field.
    """
    from aerotow.sim.log import LOG, STREAM, read_stream

    folder = Path(folder)
    if not folder.is_dir():
        raise _bad(folder, "not a folder")
    complete = True
    table = None
    if (folder / STREAM).is_file():
        schema, batches = read_stream(folder / STREAM)
        if schema is not None:
            import pyarrow as pa

            table = check_log(
                pa.Table.from_batches(batches, schema=schema), folder / STREAM, min_rows
            )
            complete = False
    if table is None:
        if not (folder / LOG).is_file():
            raise _bad(folder, f"not a run folder (no {LOG})")
        table = read_parquet_log(folder / LOG, min_rows)
    summary = read_summary(folder / SUMMARY) if (folder / SUMMARY).is_file() else None
    sc = scenario_of_run(folder, summary) if scenario else None
    return RunFolder(folder, table, complete, summary if complete else None, sc)


def scenario_of_run(
    folder: str | Path, summary: RunSummary | dict | None = None
) -> Scenario | None:
    """The scenario of a run folder: its scenario.yaml (the resolved scenario) if present, else the
    built-in scenario named in the summary, in the control mode the summary records
    (``control_mode``; None when neither is available: a summary's name is read only as a
    built-in scenario's, never parsed)."""
    from aerotow.sim.scenario import builtin_names, load_scenario

    folder = Path(folder)
    if (folder / SCENARIO).is_file():
        return read_scenario(folder / SCENARIO)
    if summary is None and (folder / SUMMARY).is_file():
        summary = read_summary(folder / SUMMARY)
    if isinstance(summary, dict):
        name, mode = summary.get("scenario"), summary.get("control_mode")
    else:
        name = getattr(summary, "scenario", None)
        mode = getattr(summary, "control_mode", None)
    if not (isinstance(name, str) and name in builtin_names()):
        return None
    sc = load_scenario(name)
    if mode is None:
        return sc
    from aerotow.sim.experiments import with_mode
    from aerotow.sim.scenario import ControlMode

    if mode not in set(ControlMode):
        return None
    # the mode as the summary records it; the name as the summary has it
    return with_mode(sc, mode).model_copy(update={"name": name})


# ---- plan folders ------------------------------------------------------------------------------


class _Box(BaseModel):
    model_config = ConfigDict(extra="ignore")
    center: Vec3
    size: Vec3


class _Room(BaseModel):
    model_config = ConfigDict(extra="ignore")
    min: Vec3
    max: Vec3


class PlanMeta(BaseModel):
    """What the replay and the report read of plan.json (other keys are kept as they are):
    team (None: the paper's; a team file; an inline team mapping), room, obstacles, robots'
    radius (one number or one per robot, m)."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    team: str | dict | None = None
    room: _Room | None = None
    obstacles: list[_Box] = Field(default_factory=list, max_length=100_000)
    radius: float | list[float] | None = None
    robot_radius: float | list[float] | None = None


@dataclass(frozen=True)
class PlanFolder:
    """A plan folder, read and checked (``read_plan``).

    Attributes:
        folder: the folder.
        log: the samples (``plan.parquet``).
        meta: ``plan.json``'s typed keys, None when absent.
        raw: ``plan.json``'s raw values (for the report; empty when absent).
    """

    folder: Path
    log: pa.Table
    meta: PlanMeta | None
    raw: dict = field(default_factory=dict)


def is_plan_folder(folder: str | Path) -> bool:
    return (Path(folder) / PLAN_LOG).is_file()


def read_plan(folder: str | Path, min_rows: int = 1) -> PlanFolder:
    """Read a plan folder (``plan.parquet``, ``plan.json``), every file checked.

    Args:
        folder: the plan folder (``aerotow plan``'s output).
        min_rows: fewer samples are refused.

    Returns:
        The samples, the typed meta and the raw plan.json.

    Raises:
        AerotowError: not a folder, no plan.parquet (a plan.json alone is not a plan), a damaged
            file, an obstacle of non-positive size or a room whose min is not below its max: one
            line naming the file and the field.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise _bad(folder, "not a folder")
    if not (folder / PLAN_LOG).is_file():
        if (folder / PLAN_JSON).is_file():
            raise _bad(folder, f"holds {PLAN_JSON} but no {PLAN_LOG}: not a complete plan folder")
        raise _bad(folder, f"not a plan folder (no {PLAN_LOG})")
    table = read_parquet_log(folder / PLAN_LOG, min_rows)
    meta, raw = None, {}
    if (folder / PLAN_JSON).is_file():
        raw = read_json_object(folder / PLAN_JSON, "plan summary")
        try:
            meta = PlanMeta.model_validate(raw)
        except ValidationError as err:
            raise AerotowError(pydantic_message(err, shown_path(folder / PLAN_JSON))) from None
        for k, box in enumerate(meta.obstacles):
            if min(box.size) <= 0 or not all(math.isfinite(v) for v in box.size):
                raise _bad(
                    folder / PLAN_JSON, f"obstacles.{k}.size = {box.size}: must be positive (m)"
                )
        if meta.room is not None and not all(
            a < b for a, b in zip(meta.room.min, meta.room.max, strict=True)
        ):
            raise _bad(
                folder / PLAN_JSON,
                f"room = {meta.room.min} .. {meta.room.max}: min must lie below max on every axis",
            )
    return PlanFolder(folder, table, meta, raw)


__all__ = [
    "LoadedRun",
    "PlanFolder",
    "PlanMeta",
    "RunFolder",
    "check_log",
    "is_plan_folder",
    "is_run_folder",
    "load_run",
    "read_json_object",
    "read_parquet_log",
    "read_plan",
    "read_run",
    "read_scenario",
    "read_summary",
    "scenario_of_run",
]
