"""One run of a campaign, as a Dask task: read back when its folder holds a summary, otherwise
simulated into a temporary folder beside ``OUT/runs/<run_id>`` and renamed into place (so a
partial run never counts as done); an exception in the run is its result, not raised."""

from __future__ import annotations

import dataclasses
import errno
import json
import os
import shutil
import time
import uuid
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pandas as pd

from aerotow.errors import AerotowError
from aerotow.io import atomic_write

if TYPE_CHECKING:
    from aerotow.sim.results import RunSummary


class RunStatus(StrEnum):
    """How one run of a campaign ended: the values of the results table's ``status`` column (its
    cells hold ``status.value``, plain text, so pandas and parquet readers see strings)."""

    #: simulated (or read back from its folder), its summary written
    OK = "ok"
    #: the run raised (an invalid scenario, diverged physics, a full disk...) or its worker was
    #: lost more often than Dask allows; ``RunResult.error`` says why in one line
    FAILED = "failed"


@dataclass(frozen=True)
class RunResult:
    """The result of one campaign task (``execute_run``), what the engine tabulates.

    Attributes:
        status: how the run ended.
        error: why it failed, one line; "" when ok.
        summary: the run's summary (the object of its summary.json); None when failed.
        modal: the modal fit (modal.json's mapping: {} without a push, {"error": ...} when the
            fit failed); None when not asked for or failed.
        executed: False when the run was read back from its folder, not simulated.
        worker_pid: the process that ran the task; None when the task never returned (its
            worker lost).
        task_s: wall time spent in the task, s.
        disk_full: it failed because the campaign's file system is full (the campaign stops).
    """

    status: RunStatus
    error: str = ""
    summary: RunSummary | None = None
    modal: dict | None = None
    executed: bool = True
    worker_pid: int | None = None
    task_s: float = 0.0
    disk_full: bool = False

    @property
    def ok(self) -> bool:
        """Whether the run succeeded."""
        return self.status is RunStatus.OK

    @classmethod
    def failed(cls, err: BaseException, **kw: Any) -> RunResult:
        """A failed result: ``err`` as one line (``one_line``)."""
        return cls(RunStatus.FAILED, one_line(err), disk_full=_disk_full(err), **kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON types: ``status`` as its text, ``summary`` as summary.json's object (or None)."""
        return {
            "status": self.status.value,
            "error": self.error,
            "summary": None if self.summary is None else self.summary.to_dict(),
            "modal": self.modal,
            "executed": self.executed,
            "worker_pid": self.worker_pid,
            "task_s": self.task_s,
            "disk_full": self.disk_full,
        }


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as indented JSON at ``path``, through a temporary file (never half-written)."""
    atomic_write(path, lambda f: f.write(json.dumps(obj, indent=2, default=str)), "w")


def one_line(err: BaseException) -> str:
    """An error as one line: an ``AerotowError``'s message, else prefixed by its type."""
    text = " ".join(str(err).split()) or type(err).__name__
    return text if isinstance(err, AerotowError) else f"{type(err).__name__}: {text}"


def read_done(final: Path, scenario: dict, modal: bool, **kw: Any) -> RunResult:
    """A finished run's result, read by the one reader of run folders (a damaged summary is an
    ``AerotowError`` naming the file and the field)."""
    from aerotow.sim.folders import read_summary

    summary = read_summary(final / "summary.json")
    fit = _modal(final, scenario) if modal else None
    return RunResult(RunStatus.OK, summary=summary, modal=fit, executed=False, **kw)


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
        fit = {"error": one_line(err)}
    write_json(f, fit)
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


def execute_run(run_id: str, scenario: dict, out: str, modal: bool = False) -> RunResult:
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
        result: its status (ok or failed) with a one-line error, the summary, the modal fit,
            whether it was simulated or read back, the worker's pid and the time spent. An
            exception in the run is returned as ``RunStatus.FAILED``, not raised.
    """
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import Scenario

    t0 = time.perf_counter()
    runs = Path(out) / "runs"
    final = runs / run_id
    if (final / "summary.json").is_file():
        try:
            done = read_done(final, scenario, modal, worker_pid=os.getpid())
            return dataclasses.replace(done, task_s=time.perf_counter() - t0)
        except AerotowError:
            shutil.rmtree(final, ignore_errors=True)  # a damaged run is not done: run it again
    tmp = runs / f".{run_id}.{uuid.uuid4().hex[:8]}.tmp"
    tmp.mkdir(parents=True)
    try:
        # numba's kernels whatever the duration: a worker runs many tasks, and loads them once
        res = run_scenario(Scenario.model_validate(scenario), tmp, progress=False, compiled=True)
        fit = _modal(tmp, scenario) if modal else None
        try:
            os.rename(tmp, final)
        except OSError:
            if (final / "summary.json").is_file():
                shutil.rmtree(tmp, ignore_errors=True)  # a twin of this task finished first
            else:
                shutil.rmtree(final)  # a folder without a summary is not a run: replace it
                os.rename(tmp, final)
        return RunResult(
            RunStatus.OK,
            summary=res.summary,
            modal=fit,
            worker_pid=os.getpid(),
            task_s=time.perf_counter() - t0,
        )
    except Exception as err:
        shutil.rmtree(tmp, ignore_errors=True)
        return RunResult.failed(err, worker_pid=os.getpid(), task_s=time.perf_counter() - t0)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def warm_worker() -> None:
    """A 50 ms hover run without files: imports the simulator and loads numba's cache."""
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import scenario_from_dict

    run_scenario(scenario_from_dict({"duration": 0.05}), None, progress=False, compiled=True)
