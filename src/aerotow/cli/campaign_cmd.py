"""``aerotow campaign``: a sweep x seeds of any scenario on Dask; and ``simulate --seeds``, which is
a campaign over seeds."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from aerotow._lazy import LazyModule
from aerotow.errors import AerotowError

np = LazyModule("numpy")  # not loaded for --help


def _emit(obj: dict) -> None:
    sys.stdout.write(json.dumps(obj, default=str) + "\n")


def _stats(df, columns: list[str]) -> dict[str, dict[str, float]]:
    ok = df[df["status"] == "ok"]
    out = {}
    for c in columns:
        v = ok[c].to_numpy(float)
        v = v[np.isfinite(v)]
        if v.size:
            out[c] = {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
    return out


def _interrupted(out: Path, err: KeyboardInterrupt) -> None:
    """One line for an interrupted campaign, then exit 130 (Ctrl-C) or 143 (SIGTERM)."""
    from aerotow.sim.interrupts import Terminated

    try:
        info = json.loads((out / "campaign.json").read_text())
        done = f"{info['ok'] + info['failed']} of {info['runs']} runs done, in {out}"
        sys.stderr.write(f"interrupted: {done}; run the same command again to finish\n")
    except (OSError, ValueError, KeyError, TypeError):
        sys.stderr.write("interrupted: before any run finished\n")
    raise typer.Exit(143 if isinstance(err, Terminated) else 130) from None


def campaign(
    spec: Annotated[
        str,
        typer.Argument(
            help="A campaign YAML file or a built-in campaign (fig10-sensitivity).",
            metavar="CAMPAIGN",
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help="Folder for runs/<run_id>/ (log.parquet, summary.json), results.parquet, "
            "campaign.json and plots/. Run again with the same folder to resume.",
        ),
    ],
    scheduler: Annotated[
        str | None,
        typer.Option(
            "--scheduler",
            help="Address of a running 'dask scheduler' (tcp://HOST:PORT); its workers need "
            "aerotow and the same --out folder. Default: a local cluster.",
        ),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Local worker processes (default: the CPU count)."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object (campaign.json) on stdout.")
    ] = False,
) -> None:
    """Run a campaign: every combination of the values in its grid, zip and random blocks, times
    its seeds, each run a full simulation in a Dask worker.

    Each run's folder is named by a hash of its resolved scenario and renamed into place when the
    run is complete: runs already done are skipped, so an interrupted campaign (Ctrl-C, a killed
    client, a killed worker) finishes when the same command is run again, and adding seeds or
    values runs only the new ones. A run that fails is recorded with its error and the campaign
    goes on (exit status 1 when any failed; 130 when interrupted).
    """
    if scheduler is not None and workers is not None:
        raise AerotowError("--workers: sets a local cluster's size; not with --scheduler")
    try:
        from aerotow.campaign import load_campaign
        from aerotow.campaign import run as run_campaign
        from aerotow.campaign.table import metric_column

        sp = load_campaign(spec)
        df = run_campaign(sp, out, scheduler=scheduler, workers=workers, progress=not as_json)
    except KeyboardInterrupt as err:
        # at any moment (loading, the cluster starting, runs, the cluster closing): one line
        _interrupted(out, err)
    info = json.loads((out / "campaign.json").read_text())
    if info.get("missing_metrics"):
        names = ", ".join(info["missing_metrics"])
        sys.stderr.write(f"warning: metrics = {names}: not columns of the results table\n")
    if as_json:
        _emit(info)
    else:
        console = Console()
        cols = [metric_column(m) for m in sp.metrics if metric_column(m) in df]
        table = Table(
            title=f"{sp.name}: {info['runs']} runs ({info['ok']} ok, {info['failed']} failed)"
        )
        for c in ("metric", "median", "min", "max"):
            table.add_column(c)
        for c, st in _stats(df, cols).items():
            table.add_row(c, *(f"{st[k]:.4g}" for k in ("median", "min", "max")))
        console.print(table)
        for cv in (info.get("crossover") or {}).get("curves", []):
            where = "none" if cv["crossover"] is None else f"{cv['crossover']:.3g}"
            label = (
                ""
                if cv["series"] is None
                else f" at {info['crossover']['series']} = {cv['series']}"
            )
            console.print(f"crossover{label}: {info['crossover']['x']} = {where}")
        console.print(
            f"{info['executed']} runs simulated, {info['already_done']} already done, "
            f"{info['wall_time_s']:.1f} s; wrote {out / 'results.parquet'}, "
            f"{out / 'campaign.json'}, {len(info.get('plots', []))} plots in {out / 'plots'}"
        )
        for line in df.loc[df["status"] == "failed", ["run_id", "error"]].itertuples():
            sys.stderr.write(f"failed: run {line.run_id}: {line.error}\n")
    if info["failed"]:
        raise typer.Exit(1)


def simulate_seeds(
    scenario: str,
    out: Path,
    duration: float | None,
    first: int,
    count: int,
    workers: int | None,
    as_json: bool,
    console: Console,
) -> None:
    """``simulate SCENARIO --seeds N``: a campaign over seeds first..first+N-1 into ``out`` (runs/,
    results.parquet, campaign.json) and ``out/seeds.json``: the median, min and max of every
    number, each seed's summary and its folder."""
    from aerotow.campaign import CampaignSpec, expand
    from aerotow.campaign import run as run_campaign
    from aerotow.campaign.table import TIMING_COLUMNS
    from aerotow.io import atomic_write

    if count < 1:
        raise AerotowError(f"--seeds = {count}: must be at least 1")
    seeds = list(range(first, first + count))
    spec = CampaignSpec(
        name="seeds",
        scenario=scenario,
        seeds=seeds,
        set={} if duration is None else {"duration": duration},
    )
    interrupted = False
    try:
        df = run_campaign(spec, out, workers=workers, progress=not as_json)
    except KeyboardInterrupt as err:
        import pandas as pd

        if not (out / "results.parquet").is_file():
            _interrupted(out, err)  # before the cluster was up: one line
        interrupted = True
        df = pd.read_parquet(out / "results.parquet")
    folders = {r.seed: r.run_id for r in expand(spec)}
    ok = df[df["status"] == "ok"]
    numbers = [c for c in df.columns[4:] if c not in TIMING_COLUMNS or c == "wall_time_s"]
    stats = _stats(df, numbers)
    runs = {}
    for rid, seed in zip(ok["run_id"], ok["seed"], strict=True):
        runs[str(int(seed))] = json.loads((out / "runs" / rid / "summary.json").read_text())
    name = runs[next(iter(runs))]["scenario"] if runs else scenario
    report = {
        "scenario": name,
        "seeds": [int(s) for s in ok["seed"]],
        "statistics": stats,
        "folders": {str(k): f"runs/{v}" for k, v in folders.items()},
        "runs": runs,
    }
    atomic_write(out / "seeds.json", lambda f: f.write(json.dumps(report, indent=2)), "w")
    if interrupted:
        sys.stderr.write(
            f"interrupted: {len(ok)} of {count} runs finished, in {out}; run the same command "
            "again to finish\n"
        )
        raise typer.Exit(130)
    failed = df[df["status"] == "failed"]
    for line in failed.itertuples():
        sys.stderr.write(f"failed: seed {line.seed}: {line.error}\n")
    if as_json:
        _emit({k: v for k, v in report.items() if k != "runs"})
    else:
        table = Table(title=f"{name}: {len(ok)} seeds ({seeds[0]}-{seeds[-1]})")
        for col in ("", "median", "min", "max"):
            table.add_column(col)
        for key, st in stats.items():
            table.add_row(key, *(f"{st[c]:.4g}" for c in ("median", "min", "max")))
        console.print(table)
        console.print(
            f"wrote {out / 'seeds.json'}, {out / 'results.parquet'} and {len(ok)} run folders"
        )
    if len(failed):
        raise typer.Exit(1)
