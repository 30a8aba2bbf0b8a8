"""``aerotow plan`` and ``aerotow missions``: planning in Q_M from the command line."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from aerotow.cli.options import emit_json

console = Console(stderr=True)
missions_app = typer.Typer(help="Built-in planning missions.", no_args_is_help=True)


def plan(
    mission: Annotated[str, typer.Argument(help="Mission YAML file or built-in mission name.")],
    out: Annotated[Path, typer.Option("--out", help="Directory for the plan's files.")] = Path(
        "plan"
    ),
    seed: Annotated[int | None, typer.Option(help="Planner seed (overrides the mission).")] = None,
    planner: Annotated[
        str | None,
        typer.Option(
            help="RRTConnect, RRTstar, BITstar, AORRTC or PRMstar (overrides the mission)."
        ),
    ] = None,
    time_limit: Annotated[
        float | None,
        typer.Option(
            help="Planning time limit per leg, s of the planner's CPU time (so a loaded machine "
            "finds the same path, later; overrides the mission)."
        ),
    ] = None,
    export: Annotated[
        tuple[str, Path] | None,
        typer.Option(help="FORMAT DIR: also write per-robot trajectories (FORMAT: crazyswarm)."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print plan.json on stdout.")] = False,
) -> None:
    """Plan a payload motion through Q_M for any team of 3 or more robots (state: the payload
    pose and the 3n - 6 free coordinates of the cable forces; taut, bounded cables, thrust within
    f_max, a stable payload, robots apart, clear of the room and obstacles) with OMPL, time it
    with the payload's dynamics (timing.model: dynamic; or quasi-static), and write DIR/plan.parquet,
    plan.json, plan.png and scenario.yaml (fly it: aerotow simulate DIR/scenario.yaml --out
    DIR/flight). Exit 1 when no plan is found in the time limit, 2 on bad input."""
    from aerotow._children import Helper
    from aerotow.plan import uniqueness
    from aerotow.report import plan_figures

    # helper processes forked first, so they import (matplotlib; the direct problem) on the other
    # core while this one imports, searches and times, at a lower priority
    # (aerotow._children.HELPER_NICE); the checks begin when the plan is timed, the figure when
    # the files may be written. The flight's length (scenario.yaml) is the simulator's schedule
    # without MuJoCo: computed here
    helpers = {
        "figure": Helper(plan_figures.plan_figure, plan_figures.preload),
        "unique": Helper(uniqueness.uniqueness_summary, uniqueness.preload_uniqueness),
    }
    try:
        _plan(mission, out, seed, planner, time_limit, export, as_json, helpers)
    finally:
        for h in helpers.values():
            h.close()


def _plan(
    mission: str,
    out: Path,
    seed: int | None,
    planner: str | None,
    time_limit: float | None,
    export: tuple[str, Path] | None,
    as_json: bool,
    helpers: dict,
) -> None:
    """``aerotow plan``'s steps, with its helper processes (``helpers``: the figure's and the
    uniqueness check's; the caller closes them)."""
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from aerotow.errors import AerotowError, check_int, check_number
    from aerotow.io import check_output
    from aerotow.limits import MAX_SEED
    from aerotow.plan.mission import load_mission
    from aerotow.plan.planner import PlanningFailedError
    from aerotow.plan.run import plan_mission

    if seed is not None:
        check_int("--seed", seed, 0, MAX_SEED)
    if time_limit is not None:
        check_number("--time-limit", time_limit, 0.0, 3600.0, lo_open=True, unit="s")
    check_output(out, "--out", "dir")
    from aerotow.sim.outdir import held_kind

    held = held_kind(out)
    if held is not None and held[0] != "plan":  # before planning: refused at once
        raise AerotowError(
            f"--out {out}: holds a {held[0]} ({held[1]}); a plan there would mix with it: "
            "choose another folder"
        )
    if export is not None:
        check_output(export[1], "--export DIR", "dir")
    ms = load_mission(mission)
    upd = {}
    if seed is not None:
        upd["seed"] = seed
    if planner is not None:
        upd["name"] = planner
    if time_limit is not None:
        upd["time_limit_s"] = time_limit
    if upd:
        from aerotow.plan.mission import PlannerSpec, mission_from_dict

        spec = {**ms.planner.model_dump(), **upd}
        try:
            PlannerSpec.model_validate(spec)
        except Exception:
            data = ms.model_dump()
            data["planner"] = spec
            mission_from_dict(data, "command line")  # raises the one-line error
        ms = ms.model_copy(update={"planner": PlannerSpec.model_validate(spec)})
    if export is not None and export[0] != "crazyswarm":
        raise AerotowError(f"--export = {export[0]!r}: unknown format (have: crazyswarm)")
    from aerotow.plan.run import (
        UNIQUE_SAMPLES,
        flight_duration,
        kernels_built,
        unique_samples_of,
        write_documents,
        write_table,
    )

    cols = (SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn())
    with Progress(*cols, console=console, transient=True, disable=not console.is_terminal) as prog:
        desc = f"planning {ms.name} ({ms.planner.name})"
        task = prog.add_task(desc if kernels_built() else "compiling the planner's kernels (once)")
        team = []

        def on_stage(name: str, value: object) -> None:
            if name == "kernels":
                team.append(value.team)
                prog.update(task, description=f"searching ({ms.planner.name})")
            elif name == "path":
                prog.update(task, description="timing the path")
            elif name == "timed":
                helpers["unique"].submit(team[0], *unique_samples_of(value, UNIQUE_SAMPLES))
                prog.update(task, description="checking the clearance")

        try:
            # the uniqueness: in its helper
            p = plan_mission(ms, unique_samples=0, on_stage=on_stage)
        except PlanningFailedError as err:
            prog.stop()
            sys.stderr.write(f"error: {err}\n")
            raise typer.Exit(1) from None
        prog.update(task, description="writing plan files")
        from aerotow.sim.outdir import PLAN_OUTPUTS, claim, clear_outputs

        # the folder is this plan's while it is written (a second plan, a run or a replay
        # there is refused), holds no other kind of result, and keeps nothing of an
        # earlier plan
        with claim(out, kind="plan"):
            clear_outputs(out, PLAN_OUTPUTS)
            Path(out).mkdir(parents=True, exist_ok=True)
            helpers["figure"].submit(p, Path(out) / "plan.png")
            write_table(p, out)
            duration = flight_duration(p)
            extra = helpers["unique"].result()
            summary = write_documents(p, out, duration, extra)
            prog.update(task, description="drawing plan.png")
            try:
                helpers["figure"].result()
            except AerotowError:
                raise
            except Exception as err:
                raise AerotowError(f"plan.png: {type(err).__name__}: {err}") from None
        if export is not None:
            from aerotow.plan.export import export_crazyswarm

            prog.update(task, description="exporting for crazyswarm")
            export_crazyswarm(p, export[1])
    if as_json:
        emit_json(summary.to_dict())
    else:
        s = summary.to_dict()
        f = s["min_natural_frequency_hz"]
        freq = "rigid (six or more taut cables)" if f is None else f"{f:.3f} Hz"
        console.print(
            f"{ms.name}: {s['robots']} robots, {s['planner']} planned in "
            f"{s['planning_time_s'] * 1e3:.0f} ms, timed {s['timing_model']}: "
            f"{s['duration_s']:.1f} s long (lower bound {s['duration_lower_bound_s']:.1f} s); "
            f"separation >= {s['min_separation_m']:.3f} m, tensions "
            f"{s['min_tension_n']:.3f}-{s['max_tension_n']:.3f} N, clearance >= "
            f"{s['min_clearance_m']:.3f} m, smallest natural frequency {freq}; files in {out}"
        )


@missions_app.command("list")
def missions_list(
    as_json: Annotated[
        bool, typer.Option("--json", help="Names and descriptions as JSON.")
    ] = False,
) -> None:
    """List the built-in missions with their descriptions."""
    from aerotow.plan.mission import builtin_names, load_mission

    items = {name: " ".join(load_mission(name).description.split()) for name in builtin_names()}
    if as_json:
        emit_json({"missions": items})
        return
    for name, text in items.items():
        Console().print(f"{name:16s} {text}")


@missions_app.command("show")
def missions_show(
    name: Annotated[str, typer.Argument(help="Mission name.")],
    as_json: Annotated[bool, typer.Option("--json", help="Every field as JSON.")] = False,
) -> None:
    """Print a built-in mission's YAML (copy it to a file to change it)."""
    from aerotow.plan.mission import builtin_text, load_mission

    text = builtin_text(name)
    if as_json:
        emit_json(load_mission(name).model_dump())
        return
    sys.stdout.write(text)


def connectivity(
    grid: Annotated[int, typer.Option(help="Points per normalized axis, in [-1.5, 1.5].")] = 41,
    angles: Annotated[
        int, typer.Option(help="Roll and pitch values, each in [-0.5, 0.5] rad.")
    ] = 11,
    lambda_max_frac: Annotated[float, typer.Option(help="Tension bound, of m g.")] = 0.5,
    min_separation: Annotated[float, typer.Option(help="Robot separation, m.")] = 1.0,
    plot: Annotated[Path | None, typer.Option(help="Write the figure (PNG) here.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the counts as JSON.")] = False,
) -> None:
    """Check the paper's claim that Q_M is simply connected: components, cavities and tunnels of
    Q_M in (x_hat1, y_hat1, y_hat2) for a grid of payload orientations (paper's team)."""
    import numpy as np

    from aerotow.errors import check_int, check_number
    from aerotow.io import check_output
    from aerotow.model import paper_team
    from aerotow.plan.connectivity import connectivity as run_connectivity

    # the grid's cells are labelled at every orientation: 201^3 x 4 bytes, 32 MB each
    check_int("--grid", grid, 5, 201)
    check_int("--angles", angles, 1, 41)
    check_number("--lambda-max-frac", lambda_max_frac, 0.0, 1e3, lo_open=True)
    check_number("--min-separation", min_separation, 0.0, 1e3, unit="m")
    if plot is not None:
        check_output(plot, "--plot", "file")
    team = paper_team()
    ang = np.linspace(-0.5, 0.5, angles)
    res = run_connectivity(team, lambda_max_frac * team.weight, min_separation, ang, ang, grid)
    if plot is not None:
        from aerotow.plan.connectivity import q_m_mask
        from aerotow.plan.mission import Scene
        from aerotow.plan.validator import Checker
        from aerotow.report.plan_figures import connectivity_figure

        scene = Scene(np.array([[-1e6] * 3, [1e6] * 3]), np.zeros((0, 2, 3)))
        chk = Checker.build(team, scene, 0.0, lambda_max_frac * team.weight, min_separation, 0.0)
        axis = np.linspace(-1.5, 1.5, grid)
        connectivity_figure(res, plot, q_m_mask(chk, 0.0, 0.0, axis)[0], axis)
    out = {
        "grid": grid,
        "rolls": res.rolls.tolist(),
        "pitches": res.pitches.tolist(),
        "components": res.components.tolist(),
        "grid_components": res.grid_components.tolist(),
        "cavities": res.cavities.tolist(),
        "tunnels": res.tunnels.tolist(),
        "disconnected": res.disconnected(),
        "with_tunnels": [
            [float(res.rolls[a]), float(res.pitches[b]), int(res.tunnels[a, b])]
            for a, b in zip(*np.nonzero(res.tunnels), strict=True)
        ],
    }
    if as_json:
        emit_json(out)
        return
    Console().print(
        f"Q_M on a {grid}^3 grid at {angles * angles} orientations: disconnected at "
        f"{len(out['disconnected'])}, tunnels at {len(out['with_tunnels'])} "
        f"({out['with_tunnels'][:4]}{' ...' if len(out['with_tunnels']) > 4 else ''})"
    )


def register(app: typer.Typer) -> None:
    app.command("plan")(plan)
    app.command("connectivity")(connectivity)
    app.add_typer(missions_app, name="missions")
