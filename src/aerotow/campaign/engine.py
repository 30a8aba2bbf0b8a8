"""The campaign engine: every run of a campaign as a Dask task, results on disk, one table.

Each run's folder is ``OUT/runs/<run_id>`` (the hash of its resolved scenario). A task first looks
there: a run whose summary exists is done and is read, never recomputed. Otherwise it simulates
into a temporary folder beside it (``.<run_id>.<random>.tmp``), adds the modal fit, and renames
the folder into place, so a partial run never counts as done. So a campaign resumes after
Ctrl-C, after its client is killed, and after seeds or values are added; a worker killed
mid-run has its run re-done elsewhere by Dask (``distributed.scheduler.allowed-failures``
times), and results already written are never recomputed. A run that raises is recorded as
``failed`` with its one-line error and the campaign goes on (it is tried again on resume).

Local by default: a ``LocalCluster`` of worker processes with one thread each; or any running
``dask scheduler`` by address (workers there need the same aerotow and a shared ``OUT``).
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from aerotow.campaign.cluster import check_scheduler, kill_workers
from aerotow.campaign.compare import crossover
from aerotow.campaign.expand import ResolvedRun, expand
from aerotow.campaign.spawn import main_hidden_from_spawn
from aerotow.campaign.spec import CampaignSpec, load_campaign, spec_from_dict
from aerotow.campaign.status import StatusLines, progress_bar
from aerotow.campaign.table import make_table, metric_column, row, write_table
from aerotow.campaign.task import (
    DiskFullError,
    RunResult,
    RunStatus,
    execute_run,
    one_line,
    read_done,
    warm_worker,
    write_json,
)
from aerotow.errors import AerotowError
from aerotow.io import atomic_write, signals_deferred


def _as_spec(spec: CampaignSpec | dict | str | Path) -> CampaignSpec:
    if isinstance(spec, CampaignSpec):
        return spec
    if isinstance(spec, dict):
        return spec_from_dict(spec)
    return load_campaign(spec)


def _unique(runs: list[ResolvedRun]) -> list[ResolvedRun]:
    seen, out = set(), []
    for r in runs:
        if r.run_id not in seen:
            seen.add(r.run_id)
            out.append(r)
    return out


def run(
    spec: CampaignSpec | dict | str | Path,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """Run a campaign on Dask; returns the results table (also ``out/results.parquet``).

    Resumable: runs whose results are in ``out/runs`` are read, not recomputed, so a campaign
    goes on after Ctrl-C, a killed client or added seeds and values. A run that fails is a
    ``failed`` row with its one-line error; the campaign goes on. The folder is locked for the
    campaign's duration. Writes ``out/campaign.yaml`` (the spec), ``out/campaign.json`` (spec,
    counts, timings, crossover) and ``out/plots/``.

    Args:
        spec: a ``CampaignSpec``, its dict, a campaign file or a built-in name.
        out: the campaign's folder (created if missing).
        scheduler: the address of a running ``dask scheduler`` (``tcp://host:port``; its workers
            need the same aerotow and a shared ``out``); None: a local cluster of ``workers``
            processes with one thread each.
        workers: local worker processes (>= 1; default: the CPU count, at most one per run to
            do); ignored with ``scheduler``.
        progress: show a rich progress bar on stderr.

    Returns:
        table: one row per run in ``expand`` order: ``run_id``, ``status``, ``error``, ``seed``,
            one column per varied path, then the summary's numbers (``summary_numbers``) and
            ``modal_*`` columns.

    Raises:
        AerotowError: a bad ``spec`` (as ``load_campaign``/``spec_from_dict``), ``workers`` < 1,
            ``out`` held by another live campaign or run, or a ``scheduler`` that cannot be
            reached.
        KeyboardInterrupt: re-raised after the table of what finished has been written.
    """
    from aerotow.limits import MAX_WORKERS

    t0 = time.perf_counter()
    spec = _as_spec(spec)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)):
        raise AerotowError(f"workers = {workers!r}: must be a whole number")
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise AerotowError(
            f"workers = {workers}: must be in [1, {MAX_WORKERS}] (local worker processes; "
            "a larger cluster is given by --scheduler)"
        )
    if scheduler is not None:
        # refused before the folder is made: a wrong or unreachable address leaves nothing
        scheduler = check_scheduler(scheduler)
    from aerotow.sim.outdir import claim

    # the folder is this campaign's until its table is written: a second one is refused at once,
    # naming the first (both would run the same runs and write one table)
    with claim(out, kind="campaign"):
        return _run(spec, Path(out), scheduler, workers, progress, t0)


def _run(
    spec: CampaignSpec,
    out: Path,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    t0: float,
) -> pd.DataFrame:
    runs = expand(spec)
    unique = _unique(runs)
    results: dict[str, RunResult] = {}
    for r in unique:
        final = out / "runs" / r.run_id
        if (final / "summary.json").is_file() and (
            not spec.modal_fit or (final / "modal.json").is_file()
        ):
            # a run whose files are damaged is not done: its task runs it again
            with contextlib.suppress(AerotowError):
                results[r.run_id] = read_done(final, r.scenario, spec.modal_fit)
    todo = [r for r in unique if r.run_id not in results]
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(
        out / "campaign.yaml",
        lambda f: f.write(yaml.safe_dump(spec.model_dump(), sort_keys=False)),
        "w",
    )
    info: dict[str, Any] = {"scheduler": scheduler or "local", "workers": 0}
    interrupted = False
    try:
        if todo:
            _compute(todo, out, spec.modal_fit, scheduler, workers, progress, results, info)
    except KeyboardInterrupt:
        interrupted = True
    df = make_table(
        [row(r.run_id, r.seed, r.values, results[r.run_id]) for r in runs if r.run_id in results],
        spec.varied,
    )
    write_table(df, out / "results.parquet")
    executed = sum(1 for r in unique if r.run_id in results and results[r.run_id].executed)
    report: dict[str, Any] = {
        "name": spec.name,
        "spec": spec.model_dump(),
        "runs": len(runs),
        "unique_runs": len(unique),
        "ok": int((df["status"] == RunStatus.OK.value).sum()),
        "failed": int((df["status"] == RunStatus.FAILED.value).sum()),
        "missing": len(runs) - len(df),
        "executed": executed,
        "already_done": sum(1 for r in unique if r.run_id in results) - executed,
        "interrupted": interrupted,
        # time inside the tasks, summed (compute_s minus this, per worker, is the scheduler's)
        "task_time_s": sum(results[r.run_id].task_s for r in todo if r.run_id in results),
        **info,
    }
    missing_metrics = [m for m in spec.metrics if metric_column(m) not in df]
    if missing_metrics and not df.empty:
        report["missing_metrics"] = missing_metrics
    if not interrupted and not df.empty:
        from aerotow.campaign.plots import plot_campaign, plot_crossover

        figures = plot_campaign(df, spec, out / "plots")
        if spec.compare is not None:
            report["crossover"] = crossover(df, spec.compare)
            figures.append(
                plot_crossover(
                    report["crossover"], out / "plots" / "crossover.png", spec.compare.labels
                )
            )
        report["plots"] = [str(p.relative_to(out)) for p in figures]
    wall = time.perf_counter() - t0
    report["wall_time_s"] = wall
    report["runs_per_s"] = executed / wall if wall > 0 else None
    write_json(out / "campaign.json", report)
    if interrupted:
        raise KeyboardInterrupt
    return df


def _compute(
    todo: list[ResolvedRun],
    out: Path,
    modal: bool,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    results: dict[str, RunResult],
    info: dict,
) -> None:
    from distributed import Client, LocalCluster, wait
    from distributed.client import FutureCancelledError

    t_cluster = time.perf_counter()
    status = StatusLines(len(todo)) if progress and not sys.stderr.isatty() else None
    with contextlib.ExitStack() as stack:
        if status:
            stack.callback(status.stop)
        stack.enter_context(main_hidden_from_spawn())
        if scheduler is None:
            n = max(1, min(workers or os.cpu_count() or 1, len(todo)))
            if status:
                status.start(f"{len(todo)} runs to do; starting {n} local worker processes")
            # the scheduler runs in this process: its log handlers stay at CRITICAL until the
            # cluster has closed (LocalCluster restores them inside its own close, and an
            # interrupt's closed comms are then logged as multi-line tracebacks)
            from distributed.utils import silence_logging_cmgr

            stack.enter_context(silence_logging_cmgr(logging.CRITICAL))
            held = stack.enter_context(contextlib.ExitStack())
            # Dask cannot close a cluster that is half started (it prints tracebacks at exit);
            # a started one it closes cleanly: an interrupt meanwhile is held until it is up
            held.enter_context(signals_deferred())
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    # workers log nothing below CRITICAL: a run's error comes back as its result,
                    # and a worker whose scheduler closed (an interrupt) would print tracebacks
                    silence_logs=50,
                    # no dashboard; its HTTP server on a free port of the loopback, not on 8787
                    # (taken by any other cluster running: a multi-line warning)
                    scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                )
            )
            client = stack.enter_context(Client(cluster))
            held.close()  # an interrupt held meanwhile is raised here, with the cluster up
        else:
            if status:
                status.start(f"{len(todo)} runs to do; connecting to {scheduler}")
            try:
                with signals_deferred():
                    client = stack.enter_context(Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError) as err:
                raise AerotowError(
                    f"scheduler = {scheduler!r}: cannot connect ({one_line(err)})"
                ) from None
        # every worker imports the simulator and loads its compiled kernels once, up front
        if status:
            status.stage = "workers up; loading the simulator in each"
            status.say(status.stage)
        try:
            client.run(warm_worker)
        except KeyboardInterrupt:
            if scheduler is None:
                kill_workers(cluster)
                with signals_deferred():
                    stack.close()
            raise
        info["cluster_start_s"] = time.perf_counter() - t_cluster
        threads = sum(client.nthreads().values())
        info["workers"] = len(client.nthreads())
        info["threads"] = threads
        t_submit = time.perf_counter()
        futures = {
            client.submit(
                execute_run,
                r.run_id,
                r.scenario,
                str(out.resolve()),
                modal,
                key=f"aerotow-run-{r.run_id}",
                pure=False,
            ): r.run_id
            for r in todo
        }
        prog = progress_bar(progress)
        task = prog.add_task("runs", total=len(futures), detail="") if prog else None
        t_start = time.perf_counter()
        if status:
            status.runs_started()
        ok = failed = 0
        pending = set(futures)
        try:
            if prog:
                prog.start()
            while pending:
                try:
                    done, pending = wait(pending, timeout=0.5, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()  # nothing finished in the last half second: refresh the bar
                for fut in done:
                    rid = futures[fut]
                    try:
                        res = fut.result()
                    except FutureCancelledError:
                        continue
                    except Exception as err:  # KilledWorker after the allowed failures
                        res = RunResult(RunStatus.FAILED, one_line(err))
                    if res.disk_full:
                        client.cancel(list(pending))
                        done_runs = sum(1 for r in results.values() if r.ok)
                        raise DiskFullError(
                            f"--out {out}: no space left on the device ({done_runs} of "
                            f"{len(todo)} runs finished, kept in {out / 'runs'}); free space and "
                            "run the same command again to finish"
                        )
                    results[rid] = res
                    ok += res.status is RunStatus.OK
                    failed += res.status is RunStatus.FAILED
                if status:
                    status.update(ok, failed)
                if prog:
                    running = min(len(pending), threads)
                    rate = (ok + failed) / max(time.perf_counter() - t_start, 1e-9)
                    prog.update(
                        task,
                        completed=ok + failed,
                        detail=f"{ok} ok, {failed} failed, {running} running, {rate:.2f} runs/s",
                    )
            info["compute_s"] = time.perf_counter() - t_submit
        except (KeyboardInterrupt, DiskFullError):
            client.cancel(list(pending))
            if scheduler is None:
                kill_workers(cluster)
            raise
        finally:
            if prog:
                prog.stop()
            if status:
                status.stop(final=not pending)  # no status line after an interrupt
            if scheduler is None:
                # our workers are gone with the cluster: their unfinished temporary folders too
                t_close = time.perf_counter()
                with signals_deferred():  # a cluster interrupted while it closes hangs at exit
                    stack.close()
                info["cluster_close_s"] = time.perf_counter() - t_close
                for r in todo:
                    for tmp in (out / "runs").glob(f".{r.run_id}.*.tmp"):
                        shutil.rmtree(tmp, ignore_errors=True)
