"""``aerotow workspace`` and ``aerotow choose``: the valid set Q_M from the command line (the
statics and plan layers compute, these parse, call and print)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from aerotow.cli import options as opt
from aerotow.cli.options import (
    DEFAULT_GRID,
    DEFAULT_LAMBDA_MAX_FRAC,
    DEFAULT_MIN_SEPARATION,
    DEFAULT_POSE,
    MAX_CHOOSE_GRID,
    JsonOpt,
    LambdaFracOpt,
    MinSepOpt,
    PayloadOpt,
    PoseOpt,
    aio,
    console,
    emit_json,
    np,
)
from aerotow.errors import check_int, check_number, fail
from aerotow.limits import MAX_NORMALIZED

if TYPE_CHECKING:
    pass


def workspace(
    pose: PoseOpt = DEFAULT_POSE,
    grid: Annotated[
        int,
        typer.Option(
            "--grid",
            help="Points per axis of the cube of normalized coordinates (x_hat1, y_hat1, y_hat2).",
        ),
    ] = DEFAULT_GRID,
    range_: Annotated[
        tuple[float, float], typer.Option("--range", metavar="LO HI", help="LO HI of each axis.")
    ] = (-1.5, 1.5),
    lambda_max_frac: LambdaFracOpt = DEFAULT_LAMBDA_MAX_FRAC,
    min_separation: MinSepOpt = DEFAULT_MIN_SEPARATION,
    room: Annotated[
        bool,
        typer.Option(
            "--room",
            help="Also keep every robot's sphere inside the "
            "paper's 6.7 x 4.4 x 2.75 m room (floor z = 0).",
        ),
    ] = False,
    method: Annotated[
        str, typer.Option("--method", help="kernel (compiled) or numpy (plain reference).")
    ] = "kernel",
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the mask and axes (.npz).")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Write a Fig. 9(a)-style figure (.png).")
    ] = None,
    payload: PayloadOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Workspace map: valid normalized coordinates at a pose (tension bound, collisions, room)."""
    from aerotow.statics import workspace_map
    from aerotow.statics.workspace import check_grid

    team = opt.team(payload)
    p = opt.pose(pose)
    limits = opt.fig9_limits(team, lambda_max_frac, min_separation, room)
    if method not in ("kernel", "numpy"):
        fail("--method", method, "must be kernel or numpy")
    check_grid(grid, method, "--grid")
    lo, hi = (check_number("--range", v, -MAX_NORMALIZED, MAX_NORMALIZED) for v in range_)
    if not hi > lo:
        fail("--range", [lo, hi], "needs LO < HI")
    for f, option in ((out, "--out"), (plot, "--plot")):
        if f is not None:
            aio.check_output(f, option)
    wmap = workspace_map(team, p, limits, grid=grid, lo=lo, hi=hi, method=method)
    if out is not None:
        wmap.save(out)
    if plot is not None:
        from aerotow.report import plot_workspace

        plot_workspace(
            [wmap], plot, [f"lambda <= {lambda_max_frac:g} m g, d > {min_separation:g} m"]
        )
    if as_json:
        emit_json(wmap.to_dict())
        return
    console.print(
        f"{wmap.valid_points:,} of {wmap.points:,} points valid "
        f"({100 * wmap.valid_fraction:.3f}%), volume {wmap.valid_volume:.4f} "
        f"(normalized units^3), {wmap.seconds * 1e3:.1f} ms"
    )
    for f in (out, plot):
        if f is not None:
            console.print(f"wrote {f}")


def choose(
    pose: PoseOpt = DEFAULT_POSE,
    lambda_max_frac: LambdaFracOpt = DEFAULT_LAMBDA_MAX_FRAC,
    min_separation: MinSepOpt = DEFAULT_MIN_SEPARATION,
    grid: Annotated[
        int,
        typer.Option(
            "--grid",
            help="Points per axis of the coarse search over Q_M (each point solves a direct "
            "problem, so far fewer than a workspace map's).",
        ),
    ] = 21,
    payload: PayloadOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Choose the configuration in Q_M whose smallest natural frequency is largest."""
    from aerotow.plan import choose_configuration

    team = opt.team(payload)
    p = opt.pose(pose)
    limits = opt.fig9_limits(team, lambda_max_frac, min_separation)
    check_int("--grid", grid, 2, MAX_CHOOSE_GRID)
    c = choose_configuration(team, p, limits, grid=grid)
    if as_json:
        emit_json(c.to_dict())
        return
    console.print(
        (
            f"normalized (x_hat1, y_hat1, y_hat2) = {np.round(c.normalized, 4).tolist()}"
            if c.normalized is not None
            else f"free force coordinates (m g) = {np.round(c.free, 4).tolist()}"
        )
        + "; natural "
        f"frequencies {np.round(c.frequencies_hz, 4).tolist()} Hz; tensions "
        f"{np.round(c.tensions, 4).tolist()} N; only stable rest: {'yes' if c.unique else 'no'}"
    )


def register(app: typer.Typer) -> None:
    """Add the workspace and choose commands to the aerotow app."""
    app.command("workspace")(workspace)
    app.command("choose")(choose)
