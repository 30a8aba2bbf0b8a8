"""``aerotow simulate`` and ``aerotow scenarios``: a run from the command line (the simulator runs,
this parses, claims the folder, starts the figure's process and prints)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from aerotow.cli.options import (
    JsonOpt,
    aio,
    console,
    emit_json,
    np,
)
from aerotow.errors import check_int, check_number
from aerotow.limits import MAX_SEED, MAX_SEEDS, MAX_TIME, MAX_WORKERS

if TYPE_CHECKING:
    from aerotow.report.figure_process import FigureProcess

scenarios_app = typer.Typer(help="Built-in simulation scenarios.", no_args_is_help=True)


@scenarios_app.command("list")
def scenarios_list(as_json: JsonOpt = False) -> None:
    """List the built-in scenarios with their descriptions."""
    from aerotow.sim.scenario import builtin_names, load_scenario

    rows = {name: " ".join(load_scenario(name).description.split()) for name in builtin_names()}
    if as_json:
        emit_json({"scenarios": rows})
        return
    for name, description in rows.items():
        console.print(f"{name:18s} {description}")


@scenarios_app.command("show")
def scenarios_show(
    name: Annotated[str, typer.Argument(help="Scenario name.")],
    full: Annotated[bool, typer.Option("--full", help="Every field, defaults included.")] = False,
    as_json: JsonOpt = False,
) -> None:
    """Print a built-in scenario's YAML (copy it to a file to change it); --json: every field."""
    from aerotow.sim.scenario import builtin_text, load_scenario

    text = builtin_text(name)
    if as_json:
        emit_json(load_scenario(name).model_dump())
        return
    if full:
        import yaml

        text = yaml.safe_dump(
            load_scenario(name).model_dump(), sort_keys=False, default_flow_style=None
        )
    sys.stdout.write(text)


def simulate(
    scenario: Annotated[
        str, typer.Argument(help="A built-in scenario name or a scenario YAML file.")
    ],
    out: Annotated[Path, typer.Option("--out", help="Folder for log.parquet and summary.json.")],
    duration: Annotated[
        float | None,
        typer.Option("--duration", help="Simulated seconds (default: the scenario's)."),
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option("--seed", help="Seed of noise and gusts (default: the scenario's)."),
    ] = None,
    plot: Annotated[
        bool, typer.Option("--plot/--no-plot", help="Write DIR/run.png (Fig. 8 style).")
    ] = True,
    seeds: Annotated[
        int | None,
        typer.Option(
            "--seeds",
            help="Run N seeds (from --seed or the scenario's) as a campaign (see 'aerotow "
            "campaign'): DIR/runs/<run_id>/, DIR/results.parquet and DIR/seeds.json (every "
            "summary and the median, min and max of each number; no run.png). Resumes.",
        ),
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", help="Processes for --seeds (default: CPU count).")
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Simulate a scenario in MuJoCo: team, cables, payload, the paper's controllers at their rates."""
    from aerotow.report.figure_process import FigureProcess

    # first of all: the figure's process imports matplotlib while this one loads and simulates
    figure = FigureProcess() if plot and seeds is None else None
    try:
        _simulate(scenario, out, duration, seed, seeds, workers, as_json, figure)
    finally:
        if figure is not None:
            figure.close()


def _simulate(
    scenario: str,
    out: Path,
    duration: float | None,
    seed: int | None,
    seeds: int | None,
    workers: int | None,
    as_json: bool,
    figure: FigureProcess | None,
) -> None:
    from aerotow.cli import exit_on_interrupt, loading

    # nothing is written yet: an interrupt while loading ends at once; no garbage collection
    # walks the run's modules as they load (``aerotow.cli``)
    with exit_on_interrupt(), loading():
        from aerotow.sim.interrupts import Terminated
        from aerotow.sim.outdir import claim
        from aerotow.sim.runner import run as run_scenario
        from aerotow.sim.scenario import check_scenario_team, load_scenario

        sc = load_scenario(scenario)
    if duration is not None:
        # at least one log period: a shorter run logs and summarises nothing
        duration = check_number("--duration", duration, 1 / sc.rates.log_hz, MAX_TIME, unit="s")
    if seed is not None:
        check_int("--seed", seed, 0, MAX_SEED)
    if seeds is not None:
        check_int("--seeds", seeds, 1, MAX_SEEDS)
    if workers is not None:
        check_int("--workers", workers, 1, MAX_WORKERS)
    check_scenario_team(sc, source=scenario)
    aio.check_output(out, "--out", "dir")
    if seeds is not None:
        from aerotow.cli.campaign_cmd import simulate_seeds

        first = sc.seed if seed is None else seed
        simulate_seeds(scenario, out, duration, first, seeds, workers, as_json, console)
        return
    try:
        # the folder is this run's until its figure is written: a second run is refused
        with claim(out, kind="run"):
            result = run_scenario(sc, out, progress=not as_json, duration=duration, seed=seed)
            if figure is not None:
                from aerotow.report.timeline import phases

                figure.draw(
                    out / "log.parquet",
                    out / "run.png",
                    f"{sc.name} (dashed: commanded)",
                    phases(sc, result.schedule),
                )
    except KeyboardInterrupt as err:
        log = out / "log.parquet"
        where = f"the log so far is in {log}" if log.is_file() else "before the run, no log written"
        sys.stderr.write(f"interrupted: {where}\n")
        raise typer.Exit(143 if isinstance(err, Terminated) else 130) from None
    sm = result.summary
    if as_json:
        emit_json(sm.to_dict())
        return
    console.print(
        f"{sc.name}: {sm.sim_time_s:.2f} s simulated in {sm.wall_time_s:.2f} s "
        f"({sm.real_time_factor:.1f}x real time); payload error rms "
        f"{1e3 * sm.payload_position_error_rms_m:.1f} mm / "
        f"{np.degrees(sm.payload_orientation_error_rms_rad):.2f} deg; max tension "
        f"{sm.max_tension_n:.3f} N; min separation {sm.min_separation_m:.3f} m; "
        f"slack events {sm.slack_events}"
    )
    nf = sm.natural_frequencies_hz
    if nf is not None:
        console.print(
            "natural frequencies (robots held): measured "
            + " / ".join(f"{f:.4f}" for f in nf.measured)
            + " Hz, predicted by the stability analysis "
            + " / ".join(f"{f:.4f}" for f in nf.predicted)
            + f" Hz (spectral resolution {nf.spectral_resolution_hz:.2g} Hz before zero padding)"
        )
    console.print(
        f"wrote {out / 'scenario.yaml'}, {out / 'log.parquet'}, {out / 'summary.json'}"
        + (f", {out / 'run.png'}" if figure is not None else "")
    )


def register(app: typer.Typer) -> None:
    """Add simulate and the scenarios group to the aerotow app."""
    app.add_typer(scenarios_app, name="scenarios")
    app.command("simulate")(simulate)
