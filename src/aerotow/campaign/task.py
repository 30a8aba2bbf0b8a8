"""One run of a campaign, as a Dask task: read back when its folder holds a summary, otherwise
simulated into a temporary folder beside ``OUT/runs/<run_id>`` and renamed into place (so a
partial run never counts as done); an exception in the run is its result, not raised."""

from __future__ import annotations

import errno
import json
import os
import shutil
import time
import uuid
from pathlib import Path
from typing import Any

import pandas as pd

from aerotow.errors import AerotowError
from aerotow.io import atomic_write


def _json_write(path: Path, obj: Any) -> None:
    atomic_write(path, lambda f: f.write(json.dumps(obj, indent=2, default=str)), "w")


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if isinstance(err, AerotowError) else f"{type(err).__name__}: {text}"


def _read_done(final: Path, scenario: dict, modal: bool) -> dict:
    """A finished run's result, read by the one reader of run folders (a damaged summary is an
    ``AerotowError`` naming the file and the field)."""
    from aerotow.sim.folders import read_summary

    summary = read_summary(final / "summary.json").to_dict()
    out = {"status": "ok", "error": "", "summary": summary, "executed": False}
    if modal:
        out["modal"] = _modal(final, scenario)
    return out


def _modal(folder: Path, scenario: dict) -> dict | None:
    """The modal fit of a run, read from modal.json or computed from its log and written ({} for a
    run without a push; {"error": ...} when the fit itself fails)."""
    f = folder / "modal.json"
    if f.is_file():
        from aerotow.sim.folders import read_json_object

        return read_json_object(f, "modal fit")
    from aerotow.campaign.modal_fit import run_modal_decay
    from aerotow.sim.scenario import Scenario

    try:
        log = pd.read_parquet(folder / "log.parquet")
        fit = run_modal_decay(Scenario.model_validate(scenario), log) or {}
    except Exception as err:  # the run stands; its modal columns stay empty, with the reason
        fit = {"error": _one_line(err)}
    _json_write(f, fit)
    return fit


_FULL = (errno.ENOSPC, errno.EDQUOT)


def _disk_full(err: BaseException) -> bool:
    """Whether a run failed because its folder's file system is full (no run can succeed then)."""
    if isinstance(err, OSError) and err.errno in _FULL:
        return True
    text = str(err)
    return any(os.strerror(e) in text for e in _FULL)


class DiskFullError(AerotowError):
    """The campaign's folder filled up: the campaign stops (every further run would fail too),
    keeping the runs finished, without a results table of the part done."""


def execute_run(run_id: str, scenario: dict, out: str, modal: bool = False) -> dict:
    """One run of a campaign, as a Dask task; safe to repeat and to kill.

    Skipped (read back) when ``out/runs/<run_id>/summary.json`` exists; otherwise simulated into
    a temporary folder beside it (``.<run_id>.<random>.tmp``), with the modal fit if asked, and
    renamed into place, so a partial run never counts as done and a twin of the task that
    finished first wins.

    Args:
        run_id: the run's id (``ResolvedRun.run_id``), its folder name.
        scenario: the resolved scenario as JSON types (``ResolvedRun.scenario``).
        out: the campaign's folder (shared by every worker).
        modal: also fit the payload's modes (``modal.json``).

    Returns:
        result: a dict with ``status`` ("ok" or "failed"), ``error`` (one line, "" when ok),
            ``summary`` (summary.json's mapping; absent when failed), ``modal`` (the fit, None
            without ``modal``), ``executed`` (False when read back), ``worker_pid`` and
            ``task_s`` (s spent in this call). An exception in the run is returned as
            ``failed``, not raised.
    """
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import Scenario

    t0 = time.perf_counter()
    runs = Path(out) / "runs"
    final = runs / run_id
    if (final / "summary.json").is_file():
        try:
            return {
                **_read_done(final, scenario, modal),
                "worker_pid": os.getpid(),
                "task_s": time.perf_counter() - t0,
            }
        except AerotowError:
            shutil.rmtree(final, ignore_errors=True)  # a damaged run is not done: run it again
    tmp = runs / f".{run_id}.{uuid.uuid4().hex[:8]}.tmp"
    tmp.mkdir(parents=True)
    try:
        res = run_scenario(Scenario.model_validate(scenario), tmp, progress=False)
        fit = _modal(tmp, scenario) if modal else None
        try:
            os.rename(tmp, final)
        except OSError:
            if (final / "summary.json").is_file():
                shutil.rmtree(tmp, ignore_errors=True)  # a twin of this task finished first
            else:
                shutil.rmtree(final)  # a folder without a summary is not a run: replace it
                os.rename(tmp, final)
        return {
            "status": "ok",
            "error": "",
            "summary": res.summary.to_dict(),
            "modal": fit,
            "executed": True,
            "worker_pid": os.getpid(),
            "task_s": time.perf_counter() - t0,
        }
    except Exception as err:
        shutil.rmtree(tmp, ignore_errors=True)
        return {
            "status": "failed",
            "error": _one_line(err),
            "disk_full": _disk_full(err),
            "executed": True,
            "worker_pid": os.getpid(),
            "task_s": time.perf_counter() - t0,
        }
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _warm_worker() -> None:
    """A 50 ms hover run without files: imports the simulator and loads numba's cache."""
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import scenario_from_dict

    run_scenario(scenario_from_dict({"duration": 0.05}), None, progress=False)
