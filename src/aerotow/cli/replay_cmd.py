"""``aerotow replay DIR`` and ``aerotow report DIR``: the 3D replay and the HTML report of a folder."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from aerotow.cli.options import JsonOpt, emit_json

console = Console(soft_wrap=True)

DirArg = Annotated[
    Path,
    typer.Argument(
        metavar="DIR",
        help="A run folder (log.parquet, from aerotow simulate), a plan folder (plan.parquet), "
        "a campaign folder (results.parquet; report only) or, for report, a folder holding such "
        "folders (e.g. aerotow-demo).",
    ),
]
OutOpt = Annotated[
    Path | None, typer.Option("--out", help="Write the page here instead of into DIR.")
]


def _held(folder: Path, out: Path | None):
    """DIR's lock while it is read and its page written: a run or plan being written there is
    refused in one line rather than read half old, half new (a folder only read, with the page
    written elsewhere, is not locked when it cannot be written)."""
    import contextlib
    import os

    from aerotow.sim.outdir import claim

    if not folder.is_dir() or (out is not None and not os.access(folder, os.W_OK)):
        return contextlib.nullcontext()
    return claim(folder, option="DIR")


def replay(folder: DirArg, out: OutOpt = None, as_json: JsonOpt = False) -> None:
    """Write DIR/replay.html: a self-contained 3D replay (three.js, no network, opens from file://).

    It draws the floor, the room and obstacles (plans), the payload plate with its attachment points,
    the robots oriented as logged, the cables coloured by tension (dashed when slack) and the
    commanded payload pose as a green ghost; a time slider, play/pause, speeds 0.25x-4x, orbit,
    follow, side and top cameras; an overlay with t, tensions and errors; phases, faults, pushes and
    snaps as marks on the timeline. The URL opens a moment: replay.html?t=12.5&paused=1&camera=side
    (also speed=2).
    """
    from aerotow.io import atomic_write
    from aerotow.report.replay import replay_data_of, replay_html

    target = out if out is not None else folder / "replay.html"
    with _held(folder, out):
        data = replay_data_of(folder)
        page = replay_html(data)
        # complete or absent: a temporary file renamed into place
        atomic_write(target, lambda f: f.write(page.encode("utf-8")))
    info = {
        "path": str(target),
        "kind": data["kind"],
        "bytes": target.stat().st_size,
        "frames": data["frames"],
        "frame_step_s": round(data["dt"], 9),
        "t0": round(data["t0"], 9),
        "t_end": round(data["t0"] + (data["frames"] - 1) * data["dt"], 9),
        "robots": data["n"],
        "events": len(data["events"]),
    }
    if as_json:
        emit_json(info)
        return
    console.print(
        f"wrote {target} ({info['bytes'] / 1e6:.2f} MB, {info['frames']} frames every "
        f"{1e3 * info['frame_step_s']:.0f} ms); open it in a browser"
    )


def report(folder: DirArg, out: OutOpt = None, as_json: JsonOpt = False) -> None:
    """Write DIR/report.html: one self-contained page with everything in DIR.

    For a run: the scenario YAML, the summary (holds, recoveries, snaps), run.png and the 3D replay;
    for a plan: its figures, plan.json and the replay; for a campaign: the results table (click a
    header to sort) and its plots; for a folder of results (aerotow-demo): its summary, tables and
    figures, then a section for every run, plan or campaign in it (a damaged one is named in a
    warning and in the page, and left out). Its replays load one at a time: the first is shown,
    a button shows another.
    """
    from aerotow.report.html import write_report

    skipped: list[str] = []
    with _held(folder, out):
        target = write_report(folder, out, skipped=skipped)
    for line in skipped:
        # a damaged result in a folder of results: named, left out, the others reported
        sys.stderr.write(f"warning: skipped {line}\n")
    info = {"path": str(target), "bytes": target.stat().st_size, "skipped": skipped}
    if as_json:
        emit_json(info)
        return
    console.print(f"wrote {target} ({info['bytes'] / 1e6:.2f} MB)")


def register(app: typer.Typer) -> None:
    """Add the replay and report commands to the aerotow app."""
    app.command("replay")(replay)
    app.command("report")(report)
