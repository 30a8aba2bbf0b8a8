"""The ``aerotow`` command line.

Every command has ``--help``. ``--json`` prints exactly one JSON object on stdout. Bad input ends
with one ``error: ...`` line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import gc
import json
import math
import os
import signal
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.table import Table

from aerotow._lazy import LazyModule
from aerotow.errors import AerotowError, check_int, check_number, fail

np = LazyModule("numpy")  # loaded by the commands that compute, not for --help
aio = LazyModule("aerotow.io")  # YAML and pydantic: loaded by the commands that read files

if TYPE_CHECKING:
    from aerotow.model import Pose, Team
    from aerotow.report.figure_process import FigureProcess

app = typer.Typer(
    help="Cooperative aerial manipulation and transport with cable-suspended payloads.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

#: The defaults of every command, defined once: the paper's Fig. 9(a) (lambda_i <= m g/2,
#: |q_i - q_j| > 1 m, the level payload at 1.5 m) and one grid for every workspace map.
DEFAULT_POSE = (0.0, 0.0, 1.5, 0.0, 0.0, 0.0)
DEFAULT_LAMBDA_MAX_FRAC = 0.5
DEFAULT_MIN_SEPARATION = 1.0
DEFAULT_GRID = 151
#: Largest |normalized coordinate| accepted: a cable 0.06 degrees from the horizontal.
MAX_NORMALIZED = 1e3
#: Longest simulated run accepted by --duration (a day), s.
MAX_DURATION = 86_400.0
#: Largest seed (a signed 64-bit integer, as logs and JSON store it).
MAX_SEED = 2**63 - 1
#: Most seeds one --seeds campaign runs, and most worker processes.
MAX_SEEDS = 100_000
#: Largest coarse grid of ``choose`` (101^3 points, each classified; the valid ones ranked).
MAX_CHOOSE_GRID = 101
MAX_WORKERS = 1024

PoseOpt = Annotated[
    tuple[float, float, float, float, float, float],
    typer.Option(
        "--pose",
        metavar="X Y Z ROLL PITCH YAW",
        help="Payload pose: centre of mass X Y Z (m) and ROLL PITCH YAW (rad, "
        "R = Rz(yaw) Ry(pitch) Rx(roll)).",
    ),
]
PayloadOpt = Annotated[
    Path | None,
    typer.Option(
        "--payload",
        help="Team YAML file (payload, cables, robots); default: the paper's "
        "0.25 kg triangle on 1 m cables.",
    ),
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object on stdout.")]
LambdaFracOpt = Annotated[
    float,
    typer.Option(
        "--lambda-max-frac", help="Tension bound as a fraction of m g (Fig. 9(a): m g/2)."
    ),
]
MinSepOpt = Annotated[
    float,
    typer.Option(
        "--min-separation", help="Robots must be more than this far apart, m (Fig. 9(a): 1 m)."
    ),
]
SeedOpt = Annotated[int, typer.Option("--seed", help="Seed of the start set.")]


def _lambda_frac(value: float) -> float:
    return check_number("--lambda-max-frac", value, 0.0, 1e3, lo_open=True)


def _min_sep(value: float) -> float:
    return check_number("--min-separation", value, 0.0, aio.MAX_COMPONENT, unit="m")


def _fig9_limits(team: Team, lambda_max_frac: float, min_separation: float, room: bool = False):
    """Limits from the CLI's fraction-of-weight tension bound (defaults: the paper's Fig. 9(a))."""
    from aerotow.statics import Box, Limits

    return Limits(
        lambda_max=_lambda_frac(lambda_max_frac) * team.weight,
        d_min=_min_sep(min_separation),
        box=Box.paper_room() if room else None,
    )


def _pose(values, option: str = "--pose") -> Pose:
    """A pose from X Y Z ROLL PITCH YAW, every number finite and within +-aio.MAX_COMPONENT."""
    from aerotow.model import Pose

    names = ("x", "y", "z", "roll", "pitch", "yaw")
    v = [
        check_number(f"{option} {n}", x, -aio.MAX_COMPONENT, aio.MAX_COMPONENT)
        for n, x in zip(names, values, strict=True)
    ]
    return Pose.from_vector(np.array(v))


def _normalized(values) -> tuple[float, float, float]:
    return tuple(
        check_number(f"--normalized {n}", x, -MAX_NORMALIZED, MAX_NORMALIZED)
        for n, x in zip(("XH1", "YH1", "YH2"), values, strict=True)
    )


console = Console(stderr=False)
if not console.is_terminal:
    console.width = 160  # tables printed into files or pipes keep their rows on one line


def _team(payload: Path | None) -> Team:
    from aerotow.model import load_team, paper_team

    return paper_team() if payload is None else load_team(payload)


def _read_points(path: Path) -> np.ndarray:
    text = aio.read_text(path, "robots file")
    rows = [line.split("#")[0].replace(",", " ").split() for line in text.splitlines()]
    rows = [r for r in rows if r]
    if not rows:
        raise AerotowError(f"{path}: robots file holds no positions (one 'x y z' per line, m)")
    for k, r in enumerate(rows):
        if len(r) != 3:
            raise AerotowError(
                f"{path}: position {k + 1} has {len(r)} numbers; every line must hold three, x y z (m)"
            )
    try:
        q = np.array([[float(v) for v in r] for r in rows], dtype=float)
    except ValueError:
        raise AerotowError(f"{path}: every line must hold three numbers x y z (m)") from None
    bad = ~np.isfinite(q) | (np.abs(q) > aio.MAX_COMPONENT)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        fail(
            f"{path}: position {k + 1} {'xyz'[j]}",
            q[k, j],
            f"must be finite, |x| <= {aio.MAX_COMPONENT:g} m",
        )
    return q.ravel()


def _emit_json(obj: dict) -> None:
    def default(o):
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, np.generic):
            return o.item()
        raise TypeError(type(o).__name__)

    sys.stdout.write(json.dumps(obj, default=default) + "\n")


@app.command()
def inverse(
    pose: PoseOpt,
    normalized: Annotated[
        tuple[float, float, float] | None,
        typer.Option(
            "--normalized",
            metavar="XH1 YH1 YH2",
            help="Free normalized coordinates XH1 YH1 YH2 (three robots, "
            "closed form of the paper's (6)).",
        ),
    ] = None,
    allocate: Annotated[
        bool,
        typer.Option(
            "--allocate",
            help="Any n >= 3: choose tensions by a convex "
            "program, then place the robots along the cables.",
        ),
    ] = False,
    lambda_max: Annotated[
        float | None,
        typer.Option(
            "--lambda-max",
            help="Upper tension bound, N, checked and (with --allocate) imposed "
            "(default: --lambda-max-frac times m g).",
        ),
    ] = None,
    lambda_max_frac: LambdaFracOpt = DEFAULT_LAMBDA_MAX_FRAC,
    lambda_min: Annotated[
        float | None,
        typer.Option(
            "--lambda-min", help="Lower tension bound for --allocate, N (default: 1% of m g)."
        ),
    ] = None,
    max_angle: Annotated[
        float,
        typer.Option(
            "--max-angle",
            help="Largest cable angle from the vertical for --allocate, rad.",
            show_default="pi/3",
        ),
    ] = math.pi / 3,
    objective: Annotated[
        str,
        typer.Option(
            "--objective",
            help="--allocate objective: sum_squares (sum of squared tensions) or max_tension.",
        ),
    ] = "sum_squares",
    min_separation: MinSepOpt = DEFAULT_MIN_SEPARATION,
    payload: PayloadOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Problem 1: robot positions that hold the payload at a pose, with tensions and validity.

    Validity uses the same limits as workspace and choose (the paper's Fig. 9(a)): every tension
    at most m g/2 and robots more than 1 m apart, unless --lambda-max / --min-separation say
    otherwise.
    """
    from aerotow.statics import allocate as run_allocation
    from aerotow.statics import equilibrium_residual, solve_normalized, violations
    from aerotow.statics import min_separation as min_sep

    team = _team(payload)
    p = _pose(pose)
    if allocate == (normalized is not None):
        raise AerotowError("inverse: give exactly one of --normalized XH1 YH1 YH2 or --allocate")
    if lambda_max is None:
        lambda_max = _lambda_frac(lambda_max_frac) * team.weight
    lambda_max = check_number("--lambda-max", lambda_max, 0.0, 1e6, lo_open=True, unit="N")
    if lambda_min is not None:
        lambda_min = check_number(
            "--lambda-min", lambda_min, 0.0, lambda_max, hi_open=True, unit="N (below --lambda-max)"
        )
    max_angle = check_number("--max-angle", max_angle, 0.0, np.pi / 2, lo_open=True, hi_open=True)
    if objective not in ("sum_squares", "max_tension"):
        fail("--objective", objective, "must be sum_squares or max_tension")
    d_min = _min_sep(min_separation)
    if allocate:
        sol = run_allocation(
            team,
            p,
            lambda_min=lambda_min,
            lambda_max=lambda_max,
            max_angle=max_angle,
            objective=objective,
        )
        robots, att, tens = sol.robots, sol.attachments, sol.tensions
        method, extra = "allocation", {"objective": objective, "objective_value": sol.objective}
        qh = None
        if team.n == 3:
            from aerotow.statics import normalized_from_robots

            qh = normalized_from_robots(team, p.position, p.rotation, robots)
    else:
        sol = solve_normalized(team, p.position, p.rotation, *_normalized(normalized))
        robots, att, tens, qh = sol.robots, sol.attachments, sol.tensions, sol.normalized
        method, extra = "closed-form", {}
    res = float(
        equilibrium_residual(robots, att, p.position, team.payload.mass, team.gravity, tens)
    )
    viol = violations(robots, tens, lambda_max=lambda_max, d_min=d_min)
    out = {
        "method": method,
        "robots": robots,
        "attachments": att,
        "tensions": tens,
        "normalized": qh,
        "residual": res,
        "valid": not viol,
        "violations": viol,
        "min_separation_m": float(min_sep(robots)),
        "limits": {"lambda_max": lambda_max, "d_min": d_min},
        **extra,
    }
    if as_json:
        _emit_json(out)
        return
    table = Table(title=f"inverse problem ({method}), payload {team.payload.name}")
    for col in ("robot", "x (m)", "y (m)", "z (m)", "tension (N)", "x_hat", "y_hat"):
        table.add_column(col, justify="right")
    for i in range(team.n):
        nh = ("-", "-") if qh is None else (f"{qh[i, 0]:.4f}", f"{qh[i, 1]:.4f}")
        table.add_row(str(i), *(f"{v:.4f}" for v in robots[i]), f"{tens[i]:.4f}", *nh)
    console.print(table)
    console.print(
        f"residual {res:.2e} (relative to m g = {team.weight:.4g} N); "
        f"min separation {out['min_separation_m']:.4f} m"
    )
    console.print("valid" if not viol else "not valid:\n  " + "\n  ".join(viol))


@app.command()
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

    team = _team(payload)
    p = _pose(pose)
    limits = _fig9_limits(team, lambda_max_frac, min_separation, room)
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
    result = {
        "points": wmap.points,
        "valid_points": wmap.valid_points,
        "valid_fraction": wmap.valid_fraction,
        "valid_volume": wmap.valid_volume,
        "seconds": wmap.seconds,
        "points_per_second": wmap.points / max(wmap.seconds, 1e-12),
        "lambda_max": limits.lambda_max,
        "d_min": limits.d_min,
    }
    if as_json:
        _emit_json(result)
        return
    console.print(
        f"{wmap.valid_points:,} of {wmap.points:,} points valid "
        f"({100 * wmap.valid_fraction:.3f}%), volume {wmap.valid_volume:.4f} "
        f"(normalized units^3), {wmap.seconds * 1e3:.1f} ms"
    )
    for f in (out, plot):
        if f is not None:
            console.print(f"wrote {f}")


@app.command()
def direct(
    robots: Annotated[
        tuple[float, float, float, float, float, float, float, float, float] | None,
        typer.Option(
            "--robots",
            metavar="X1 Y1 Z1 X2 Y2 Z2 X3 Y3 Z3",
            help="Three robot positions X1 Y1 Z1 X2 Y2 Z2 X3 Y3 Z3 (m, world).",
        ),
    ] = None,
    robots_file: Annotated[
        Path | None,
        typer.Option(
            "--robots-file",
            help="Any n: a text file with one robot position 'x y z' (m) per line, in cable order.",
        ),
    ] = None,
    payload: PayloadOpt = None,
    samples: Annotated[
        int,
        typer.Option(
            "--samples", help="Sampled orientations per taut set (more: slower, more certain)."
        ),
    ] = 128,
    seed: SeedOpt = 0,
    taut_only: Annotated[
        bool, typer.Option("--taut-only", help="Only rests with every cable taut.")
    ] = False,
    design: Annotated[
        tuple[float, float, float, float, float, float] | None,
        typer.Option(
            "--design",
            metavar="X Y Z ROLL PITCH YAW",
            help="Intended pose X Y Z ROLL PITCH YAW: say whether it is the only stable rest.",
        ),
    ] = None,
    plot: Annotated[
        Path | None, typer.Option("--plot", help="Write a Fig. 4(b)-style figure (.png).")
    ] = None,
    table: Annotated[
        Path | None, typer.Option("--table", help="Write a Table I-style table (.md).")
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Problem 2: every rest of the payload for robots held still, with stability and frequencies."""
    from aerotow.cli.direct_output import direct_json, print_direct
    from aerotow.statics.direct import check_direct_size
    from aerotow.statics.stability import rests as find_rests

    team = _team(payload)
    if (robots is None) == (robots_file is None):
        raise AerotowError("direct: give exactly one of --robots (three robots) or --robots-file")
    if robots is not None:
        q = np.array(
            [
                check_number(
                    f"--robots {k + 1}", v, -aio.MAX_COMPONENT, aio.MAX_COMPONENT, unit="m"
                )
                for k, v in enumerate(robots)
            ]
        )
    else:
        q = _read_points(robots_file)
    if q.size != 3 * team.n:
        raise AerotowError(
            f"--robots: got {q.size} numbers; the payload has {team.n} cables, so give "
            f"{3 * team.n} (X Y Z per robot)"
        )
    check_int("--seed", seed, 0, MAX_SEED)
    check_direct_size(team.n, samples, include_slack=not taut_only, field="--samples")
    design_pose = None if design is None else _pose(design, "--design")
    for f, option in ((plot, "--plot"), (table, "--table")):
        if f is not None:
            aio.check_output(f, option)
    q = q.reshape(team.n, 3)
    found = find_rests(team, q, samples=samples, seed=seed, include_slack=not taut_only)
    out = direct_json(team, q, found, design_pose)
    if plot is not None:
        from aerotow.report import plot_equilibria

        plot_equilibria(q, found, plot)
    if table is not None:
        from aerotow.io import atomic_write
        from aerotow.report import table_markdown

        atomic_write(table, lambda f: f.write(table_markdown(found)), "w")
    if as_json:
        _emit_json(out)
        return
    print_direct(console, team, out)


scenarios_app = typer.Typer(help="Built-in simulation scenarios.", no_args_is_help=True)
app.add_typer(scenarios_app, name="scenarios")


@scenarios_app.command("list")
def scenarios_list(as_json: JsonOpt = False) -> None:
    """List the built-in scenarios with their descriptions."""
    from aerotow.sim.scenario import builtin_names, load_scenario

    rows = {name: " ".join(load_scenario(name).description.split()) for name in builtin_names()}
    if as_json:
        _emit_json({"scenarios": rows})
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
        _emit_json(load_scenario(name).model_dump())
        return
    if full:
        import yaml

        text = yaml.safe_dump(
            load_scenario(name).model_dump(), sort_keys=False, default_flow_style=None
        )
    sys.stdout.write(text)


@app.command()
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
    from aerotow.cli import exit_on_interrupt

    with exit_on_interrupt():  # nothing is written yet: an interrupt while loading ends at once
        from aerotow.sim.interrupts import Terminated
        from aerotow.sim.outdir import claim
        from aerotow.sim.runner import run as run_scenario
        from aerotow.sim.scenario import check_scenario_team, load_scenario

        sc = load_scenario(scenario)
    if duration is not None:
        # at least one log period: a shorter run logs and summarises nothing
        duration = check_number("--duration", duration, 1 / sc.rates.log_hz, MAX_DURATION, unit="s")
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
        _emit_json(sm.to_dict())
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


@app.command()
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

    team = _team(payload)
    p = _pose(pose)
    limits = _fig9_limits(team, lambda_max_frac, min_separation)
    check_int("--grid", grid, 2, MAX_CHOOSE_GRID)
    c = choose_configuration(team, p, limits, grid=grid)
    out = {
        "normalized": c.normalized,
        "robots": c.robots,
        "tensions": c.tensions,
        "natural_frequencies_hz": c.frequencies_hz,
        "natural_frequencies_rad_s": 2 * np.pi * c.frequencies_hz,
        "paper_hessian_min_eigenvalue": c.paper_min_eigenvalue,
        "unique_stable_rest": c.unique,
        "evaluated": c.evaluated,
    }
    if as_json:
        _emit_json(out)
        return
    console.print(
        f"normalized (x_hat1, y_hat1, y_hat2) = {np.round(c.normalized, 4).tolist()}; natural "
        f"frequencies {np.round(c.frequencies_hz, 4).tolist()} Hz; tensions "
        f"{np.round(c.tensions, 4).tolist()} N; only stable rest: {'yes' if c.unique else 'no'}"
    )


@app.command()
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
    from aerotow.cli.demo import JsonOutput, run_demo
    from aerotow.statics.workspace import check_grid

    check_grid(grid, "kernel", "--grid")
    aio.check_output(out, "--out", "dir", create=True)
    # with --json: no tables (the module's console otherwise); run_demo then prints the JSON
    console = JsonOutput() if as_json else globals()["console"]
    from aerotow.sim.outdir import claim

    with claim(out):  # the folder is this demo's while it writes (a second one is refused)
        run_demo(out, grid, console)


# the 3D replay and HTML reports (aerotow/cli/replay_cmd.py)
from aerotow.cli import replay_cmd  # noqa: E402

replay_cmd.register(app)

from aerotow.cli.campaign_cmd import campaign as _campaign  # noqa: E402

app.command("campaign")(_campaign)

# planning in Q_M, missions, Crazyswarm export (aerotow/cli/plan_cmd.py)
from aerotow.cli.plan_cmd import register as _register_plan  # noqa: E402

_register_plan(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point: runs the typer app and turns bad input into one error line."""
    from aerotow.sim.interrupts import raise_terminated

    # the commands never render: MuJoCo need not load an OpenGL backend (a tenth of a second)
    os.environ.setdefault("MUJOCO_GL", "disable")
    # from here on Ctrl-C raises KeyboardInterrupt and SIGTERM Terminated (a run keeps its log)
    saved = {}
    if threading.current_thread() is threading.main_thread():
        for sig, handler in (
            (signal.SIGINT, signal.default_int_handler),
            (signal.SIGTERM, raise_terminated),
        ):
            saved[sig] = signal.signal(sig, handler)
    try:
        return _main(argv)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _main(argv: list[str] | None) -> int:
    from aerotow.cli import exit_on_interrupt

    with exit_on_interrupt():  # an interrupt while these load: one line, not a traceback
        from typer._click.exceptions import NoArgsIsHelpError

        from aerotow.cli.guard import check_arity, printable_streams, stdout_closed
        from aerotow.io import os_error_message
        from aerotow.sim.interrupts import Terminated

        printable_streams()
        cmd = typer.main.get_command(app)
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        check_arity(cmd, args)
        # without standalone mode, an Exit raised in a command comes back as its exit code
        code = cmd.main(args=args, prog_name="aerotow", standalone_mode=False)
    except AerotowError as err:
        sys.stderr.write(f"error: {' '.join(str(err).split())}\n")
        return 2
    except BrokenPipeError:
        return stdout_closed()
    except NoArgsIsHelpError as err:
        # `aerotow` (or `aerotow scenarios`) alone: the help, as --help prints it
        sys.stdout.write(err.ctx.get_help() + "\n")
        return 0
    except OSError as err:
        # a file system refusal not caught where it happened (disk full, a path that vanished)
        sys.stderr.write(f"error: {' '.join(os_error_message(err).split())}\n")
        return 2
    except MemoryError:
        sys.stderr.write("error: out of memory; ask for a smaller problem\n")
        return 2
    except typer.Exit as err:
        return err.exit_code
    except typer.TyperException as err:
        # typer's own parser errors (unknown option, wrong number of values, bad type)
        message = err.format_message() if hasattr(err, "format_message") else str(err)
        sys.stderr.write(f"error: {' '.join(message.split())}\n")
        return int(getattr(err, "exit_code", 2))
    except (typer.Abort, KeyboardInterrupt) as err:
        sys.stderr.write("interrupted\n")
        # click turns an interrupt into Abort; the signal is its cause
        return 143 if isinstance(err, Terminated) or isinstance(err.__cause__, Terminated) else 130
    return code if isinstance(code, int) else 0


def run() -> None:
    """Console-script wrapper: exit with ``main``'s status."""
    code = main()
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        from aerotow.cli.guard import stdout_closed

        code = stdout_closed()
    # everything is written and closed: the collections while the interpreter shuts down would
    # only walk the objects numba, MuJoCo and pydantic left (a tenth of a second after a run)
    gc.freeze()
    sys.exit(code)


if __name__ == "__main__":
    run()
