"""The results table: one row per run, the varied values and every number of its summary.

Columns: run_id, status (``ok`` or ``failed``: ``task.RunStatus``'s values, as text), error (one
line, empty when ok), seed, one column per varied path (named by the path; lists and mappings as
JSON text), then every scalar and flag of the summary (recoveries and holds flattened:
``recovery0_peak_error_m``, ``recovery0_returned_within_5cm``, ``hold0_robot_error_m``; a metric
that did not happen is null) and, with ``modal_fit``, the modal fit's
(``modal_decay_rate_dominant_1_s``, ...).
"""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from aerotow.campaign.task import RunResult, RunStatus
from aerotow.io import atomic_write

#: Columns that differ between two runs of the same scenario (not results).
TIMING_COLUMNS = ("wall_time_s", "real_time_factor")
#: The leading columns of every results table, before the varied paths and the numbers.
LEAD_COLUMNS = ("run_id", "status", "error", "seed")


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _scalar(v: Any) -> bool:
    """A number, a flag, a string or None (a metric that did not happen): one cell."""
    return v is None or isinstance(v, (int, float, bool, str))


def _flat(prefix: str, value: Any, out: dict) -> None:
    """Scalars of nested mappings as ``prefix_key`` columns; lists of numbers one column each
    (``prefix_0``...); lists of records (snaps) are left to the summary."""
    if isinstance(value, dict):
        for k, v in value.items():
            _flat(f"{prefix}_{k}", v, out)
    elif isinstance(value, (list, tuple)):
        if all(_number(v) for v in value):
            for i, v in enumerate(value):
                out[f"{prefix}_{i}"] = v
    elif _scalar(value):
        out[prefix] = value


def summary_numbers(sm: dict | Any) -> dict[str, Any]:
    """Every scalar and flag of a run summary, flat, as the results table's cells.

    Numbers, flags (bool), names (str) and the metrics that did not happen (None: null, with the
    summary's flag beside them); recoveries and holds flattened (``recovery0_peak_error_m``,
    ``recovery0_returned_within_5cm``), nested records by their keys
    (``contacts_robot_floor_onsets``, ``natural_frequencies_hz_measured_0``). Units are those of
    the summary's keys (their suffixes: ``_m``, ``_s``, ``_n``...).

    Args:
        sm: summary.json's mapping, or a ``RunSummary`` (anything with ``to_dict()``).

    Returns:
        cells: column name -> number, flag, name or None.
    """
    if hasattr(sm, "to_dict"):
        sm = sm.to_dict()
    out: dict[str, Any] = {}
    for k, v in sm.items():
        if k in ("recoveries", "holds", "snaps"):
            continue
        if k == "scenario" and not isinstance(v, str):
            continue
        if isinstance(v, (dict, list, tuple)):
            _flat(k, v, out)
        elif _scalar(v):
            out[k] = v
    for j, rec in enumerate(sm.get("recoveries", [])):
        out.update({f"recovery{j}_{k}": v for k, v in rec.items() if _scalar(v) and k != "t"})
        out[f"recovery{j}_t"] = rec.get("t")
    for h in sm.get("holds", []):
        out.update({f"hold{h['hold']}_{k}": v for k, v in h.items() if _scalar(v) and k != "hold"})
    return out


def metric_column(name: str) -> str:
    """A metric as a column name: ``recoveries.0.x`` -> ``recovery0_x``, ``holds.0.x`` ->
    ``hold0_x``, ``modal.x`` -> ``modal_x``; column names pass unchanged."""
    parts = name.split(".")
    if len(parts) == 3 and parts[0] in ("recoveries", "holds") and parts[1].isdigit():
        return f"{'recovery' if parts[0] == 'recoveries' else 'hold'}{parts[1]}_{parts[2]}"
    if len(parts) == 2 and parts[0] == "modal":
        return f"modal_{parts[1]}"
    return name


def _cell(v: Any) -> Any:
    return json.dumps(v) if isinstance(v, (list, dict, tuple)) else v


def row(run_id: str, seed: int, values: dict, result: RunResult) -> dict:
    """One table row from a run's result: its status as text, error, summary numbers, modal fit."""
    out = {
        "run_id": run_id,
        "status": result.status.value,
        "error": result.error,
        "seed": seed,
    }
    out.update({p: _cell(v) for p, v in values.items()})
    if result.summary is not None:
        # the varied values and the run's identity keep their columns (a varied ``scenario``
        # names what was asked for, the summary's the scenario's own name)
        out.update({k: v for k, v in summary_numbers(result.summary).items() if k not in out})
    for k, v in (result.modal or {}).items():
        if _number(v):
            out[f"modal_{k}"] = v
    return out


def make_table(rows: list[dict], varied: list[str]) -> pd.DataFrame:
    """Rows in order; the leading columns first. A column of numbers is float (a missing or
    censored number is NaN), a column of flags is pandas' nullable boolean (missing: <NA>), a
    column of names is text."""
    df = pd.DataFrame(rows)
    # a varied ``seed`` path is the seed column itself
    lead = list(dict.fromkeys([*LEAD_COLUMNS, *varied]))
    for col in lead:
        if col not in df:
            df[col] = pd.Series(dtype=object)
    rest = [c for c in df.columns if c not in lead]
    df = df[lead + rest]
    for c in rest:
        present = df[c].dropna()
        if len(present) and all(isinstance(v, (bool, np.bool_)) for v in present):
            df[c] = df[c].astype("boolean")
        elif len(present) and all(isinstance(v, str) for v in present):
            df[c] = df[c].astype(object).where(df[c].notna(), None)
        else:
            df[c] = pd.to_numeric(df[c], errors="coerce").astype(float)
    df["error"] = df["error"].fillna("").astype(str)
    return df


def write_table(df: pd.DataFrame, path: Path) -> None:
    """Parquet, written to a temporary file and renamed."""
    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False), buf)
    atomic_write(path, lambda f: f.write(buf.getvalue()))


def same_results(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    """Equal tables, timing columns aside (NaN equal to NaN; a text column equal whether pandas
    holds it as objects or as its string type, as a table read back from parquet may)."""
    keep = [c for c in a.columns if c not in TIMING_COLUMNS]
    if list(a.columns) != list(b.columns) or len(a) != len(b):
        return False

    def plain(df: pd.DataFrame) -> pd.DataFrame:
        out = df[keep].astype(object)
        return out.where(df[keep].notna(), None).reset_index(drop=True)

    return bool(plain(a).equals(plain(b)))


def median_range(df: pd.DataFrame, by: list[str], metric: str) -> pd.DataFrame:
    """Median, min and max of ``metric`` over the ok rows of each group of ``by``."""
    ok = df[df["status"] == RunStatus.OK.value]
    g = ok.groupby(by, sort=True, dropna=False)[metric]
    return pd.DataFrame({"median": g.median(), "min": g.min(), "max": g.max(), "n": g.count()})


def number_columns(df: pd.DataFrame, varied: list[str]) -> list[str]:
    """The result columns of a table made by ``make_table`` with ``varied``: everything after the
    leading columns and the varied paths (the summaries' and modal fits' numbers)."""
    lead = {*LEAD_COLUMNS, *varied}
    return [c for c in df.columns if c not in lead]


def statistics(df: pd.DataFrame, columns: list[str]) -> dict[str, dict[str, float]]:
    """Median, min and max of each of ``columns`` over the ok rows, NaN left out; a column with
    no finite value is left out.

    Args:
        df: a results table.
        columns: the columns to summarise.

    Returns:
        column -> {"median", "min", "max"}."""
    ok = df[df["status"] == RunStatus.OK.value]
    out = {}
    for c in columns:
        if ok[c].dtype != float:
            continue  # flags and names (the table holds every scalar of the summary)
        v = ok[c].to_numpy(float)
        v = v[np.isfinite(v)]
        if v.size:
            out[c] = {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
    return out


def as_float(values) -> np.ndarray | None:
    """``values`` as floats, or None when some are not numbers."""
    try:
        return np.asarray([float(v) for v in values])
    except (TypeError, ValueError):
        return None
