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

from aerotow.cli.options import emit_json
from aerotow.errors import AerotowError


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
        from aerotow.campaign.table import metric_column, statistics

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
        emit_json(info)
    else:
        console = Console()
        cols = [metric_column(m) for m in sp.metrics if metric_column(m) in df]
        table = Table(
            title=f"{sp.name}: {info['runs']} runs ({info['ok']} ok, {info['failed']} failed)"
        )
        for c in ("metric", "median", "min", "max"):
            table.add_column(c)
        for c, st in statistics(df, cols).items():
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
        from aerotow.campaign.task import RunStatus

        failed = df["status"] == RunStatus.FAILED.value
        for line in df.loc[failed, ["run_id", "error"]].itertuples():
            sys.stderr.write(f"failed: run {line.run_id}: {line.error}\n")
    if info["failed"]:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the campaign command to the aerotow app."""
    app.command("campaign")(campaign)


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
    """``simulate SCENARIO --seeds N``: ``campaign.seeds.run_seeds`` (runs/, results.parquet,
    campaign.json, seeds.json) and its statistics printed."""
    from aerotow.campaign.seeds import run_seeds

    try:
        res = run_seeds(
            scenario,
            out,
            first=first,
            count=count,
            duration=duration,
            workers=workers,
            progress=not as_json,
        )
    except KeyboardInterrupt as err:  # before the cluster was up: one line
        _interrupted(out, err)
    if res.interrupted_by is not None:
        sys.stderr.write(
            f"interrupted: {len(res.seeds)} of {count} runs finished, in {out}; run the same "
            "command again to finish\n"
        )
        raise typer.Exit(143 if res.interrupted_by == "SIGTERM" else 130)
    for seed, error in res.failed:
        sys.stderr.write(f"failed: seed {seed}: {error}\n")
    if as_json:
        emit_json(res.to_dict(runs=False))
    else:
        first_seed, last_seed = res.requested[0], res.requested[-1]
        table = Table(title=f"{res.scenario}: {len(res.seeds)} seeds ({first_seed}-{last_seed})")
        for col in ("", "median", "min", "max"):
            table.add_column(col)
        for key, st in res.statistics.items():
            table.add_row(key, *(f"{st[c]:.4g}" for c in ("median", "min", "max")))
        console.print(table)
        console.print(
            f"wrote {out / 'seeds.json'}, {out / 'results.parquet'} and {len(res.seeds)} run folders"
        )
    if res.failed:
        raise typer.Exit(1)
