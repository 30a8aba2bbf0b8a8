"""``aerotow demo``: the paper reproduced and checked, from the command line."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from aerotow.cli.options import DEFAULT_GRID, aio, console, emit_json


def demo(
    out: Annotated[
        Path, typer.Option("--out", help="Folder for figures, mask and summary.")
    ] = Path("aerotow-demo"),
    grid: Annotated[
        int, typer.Option("--grid", help="Points per axis of the workspace maps.")
    ] = DEFAULT_GRID,
    as_json: Annotated[
        bool,
        typer.Option(
            "--json",
            help="Print summary.json's object on stdout (no tables; status lines stay on stderr).",
        ),
    ] = False,
) -> None:
    """The main job: the paper's statics, direct problem and experiments, reproduced and checked.

    Inverse problem and validity of the Figure 9 configurations, workspace figures 3 and 9(a), every
    rest of the payload with stability (Figure 4(b), Table I), the pose-sequence experiment in the
    simulator, and both control modes on the paper's experiments.
    """
    from rich.console import Console

    from aerotow.report.demo import run_demo
    from aerotow.statics.workspace import check_grid

    check_grid(grid, "kernel", "--grid")
    aio.check_output(out, "--out", "dir", create=True)
    # with --json: no tables (the shared console otherwise), then summary.json's object
    from aerotow.sim.outdir import claim

    with claim(out):  # the folder is this demo's while it writes (a second one is refused)
        result = run_demo(out, grid, Console(quiet=True) if as_json else console)
    if as_json:
        emit_json(result.to_dict())


def register(app: typer.Typer) -> None:
    """Add the demo command to the aerotow app."""
    app.command("demo")(demo)
