"""The ``aerotow`` command line.

Every command has ``--help``. ``--json`` prints exactly one JSON object on stdout. Bad input ends
with one ``error: ...`` line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from aerotow.errors import AerotowError
from aerotow.model import Pose, Team, load_team, paper_team

app = typer.Typer(
    help="Cooperative aerial manipulation and transport with cable-suspended payloads.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)

PoseOpt = Annotated[
    tuple[float, float, float, float, float, float],
    typer.Option(
        "--pose",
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
    float, typer.Option("--lambda-max-frac", help="Tension bound as a fraction of m g.")
]
MinSepOpt = Annotated[
    float, typer.Option("--min-separation", help="Robots must be more than this far apart, m.")
]


def _fig9_limits(team: Team, lambda_max_frac: float, min_separation: float, room: bool = False):
    """Limits from the CLI's fraction-of-weight tension bound (defaults: the paper's Fig. 9(a))."""
    from aerotow.statics import Box, Limits

    if not lambda_max_frac > 0:
        raise AerotowError(f"--lambda-max-frac = {lambda_max_frac:.6g}: must be positive")
    return Limits(
        lambda_max=lambda_max_frac * team.weight,
        d_min=min_separation,
        box=Box.paper_room() if room else None,
    )


console = Console(stderr=False)
if not console.is_terminal:
    console.width = 160  # tables printed into files or pipes keep their rows on one line


def _team(payload: Path | None) -> Team:
    return paper_team() if payload is None else load_team(payload)


def _read_points(path: Path) -> np.ndarray:
    try:
        rows = [
            line.split("#")[0].replace(",", " ").split() for line in path.read_text().splitlines()
        ]
    except OSError as err:
        raise AerotowError(f"{path}: cannot read file: {err.strerror}") from None
    rows = [r for r in rows if r]
    try:
        q = np.array([[float(v) for v in r] for r in rows], dtype=float)
    except ValueError:
        raise AerotowError(f"{path}: every line must hold three numbers x y z (m)") from None
    if q.ndim != 2 or q.shape[1] != 3:
        raise AerotowError(f"{path}: every line must hold three numbers x y z (m)")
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
        float | None, typer.Option("--lambda-max", help="Upper tension bound, N (default: none).")
    ] = None,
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
    ] = float(np.pi / 3),
    objective: Annotated[
        str,
        typer.Option(
            "--objective",
            help="--allocate objective: sum_squares (sum of squared tensions) or max_tension.",
        ),
    ] = "sum_squares",
    min_separation: Annotated[
        float | None,
        typer.Option(
            "--min-separation", help="Robots must be more than this far apart, m (default: 2 R)."
        ),
    ] = None,
    payload: PayloadOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Problem 1: robot positions that hold the payload at a pose, with tensions and validity."""
    from aerotow.statics import allocate as run_allocation
    from aerotow.statics import equilibrium_residual, solve_normalized, violations
    from aerotow.statics import min_separation as min_sep

    team = _team(payload)
    p = Pose.from_vector(np.array(pose))
    if allocate == (normalized is not None):
        raise AerotowError("inverse: give exactly one of --normalized XH1 YH1 YH2 or --allocate")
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
        sol = solve_normalized(team, p.position, p.rotation, *normalized)
        robots, att, tens, qh = sol.robots, sol.attachments, sol.tensions, sol.normalized
        method, extra = "closed-form", {}
    d_min = 2 * float(team.radii.max()) if min_separation is None else min_separation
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
    pose: PoseOpt = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
    grid: Annotated[
        int,
        typer.Option(
            "--grid",
            help="Points per axis of the cube of normalized coordinates (x_hat1, y_hat1, y_hat2).",
        ),
    ] = 101,
    range_: Annotated[tuple[float, float], typer.Option("--range", help="LO HI of each axis.")] = (
        -1.5,
        1.5,
    ),
    lambda_max_frac: LambdaFracOpt = 0.5,
    min_separation: MinSepOpt = 1.0,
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

    team = _team(payload)
    p = Pose.from_vector(np.array(pose))
    limits = _fig9_limits(team, lambda_max_frac, min_separation, room)
    wmap = workspace_map(team, p, limits, grid=grid, lo=range_[0], hi=range_[1], method=method)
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
            "--robots", help="Three robot positions X1 Y1 Z1 X2 Y2 Z2 X3 Y3 Z3 (m, world)."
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
    seed: Annotated[int, typer.Option("--seed", help="Seed of the start set.")] = 0,
    taut_only: Annotated[
        bool, typer.Option("--taut-only", help="Only rests with every cable taut.")
    ] = False,
    design: Annotated[
        tuple[float, float, float, float, float, float] | None,
        typer.Option(
            "--design",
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
    from aerotow.statics.stability import rests as find_rests

    team = _team(payload)
    if (robots is None) == (robots_file is None):
        raise AerotowError("direct: give exactly one of --robots (three robots) or --robots-file")
    q = np.array(robots, dtype=float) if robots is not None else _read_points(robots_file)
    if q.size != 3 * team.n:
        raise AerotowError(
            f"--robots: got {q.size} numbers; the payload has {team.n} cables, so give "
            f"{3 * team.n} (X Y Z per robot)"
        )
    if samples < 8:
        raise AerotowError(f"--samples = {samples}: must be at least 8")
    q = q.reshape(team.n, 3)
    found = find_rests(team, q, samples=samples, seed=seed, include_slack=not taut_only)
    design_pose = None if design is None else Pose.from_vector(np.array(design))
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
def scenarios_list() -> None:
    """List the built-in scenarios with their descriptions."""
    from aerotow.sim.scenario import builtin_names, load_scenario

    for name in builtin_names():
        sc = load_scenario(name)
        console.print(f"{name:18s} {' '.join(sc.description.split())}")


@scenarios_app.command("show")
def scenarios_show(
    name: Annotated[str, typer.Argument(help="Scenario name.")],
    full: Annotated[bool, typer.Option("--full", help="Every field, defaults included.")] = False,
) -> None:
    """Print a built-in scenario's YAML (copy it to a file to change it)."""
    from aerotow.sim.scenario import builtin_text, load_scenario

    text = builtin_text(name)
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
            help="Run N seeds (from --seed or the scenario's) in parallel into DIR/seed<k>/ and "
            "write DIR/seeds.json: every summary and the median, min and max of each number "
            "(no run.png).",
        ),
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", help="Processes for --seeds (default: CPU count).")
    ] = None,
    as_json: JsonOpt = False,
) -> None:
    """Simulate a scenario in MuJoCo: team, cables, payload, the paper's controllers at their rates."""
    from aerotow.sim.runner import run as run_scenario
    from aerotow.sim.scenario import load_scenario

    sc = load_scenario(scenario)
    if duration is not None and not duration > 0:
        raise AerotowError(f"--duration = {duration:.6g}: must be positive (s)")
    if seeds is not None:
        _simulate_seeds(
            sc, out, duration, sc.seed if seed is None else seed, seeds, workers, as_json
        )
        return
    try:
        result = run_scenario(sc, out, progress=not as_json, duration=duration, seed=seed)
    except KeyboardInterrupt:
        sys.stderr.write(f"interrupted: the log so far is in {out / 'log.parquet'}\n")
        raise typer.Exit(130) from None
    if plot:
        from aerotow.report import plot_run

        plot_run(out / "log.parquet", out / "run.png", f"{sc.name} (dashed: commanded)")
    if as_json:
        _emit_json(result.summary)
        return
    sm = result.summary
    console.print(
        f"{sc.name}: {sm['sim_time_s']:.2f} s simulated in {sm['wall_time_s']:.2f} s "
        f"({sm['real_time_factor']:.1f}x real time); payload error rms "
        f"{1e3 * sm['payload_position_error_rms_m']:.1f} mm / "
        f"{np.degrees(sm['payload_orientation_error_rms_rad']):.2f} deg; max tension "
        f"{sm['max_tension_n']:.3f} N; min separation {sm['min_separation_m']:.3f} m; "
        f"slack events {sm['slack_events']}"
    )
    if "natural_frequencies_hz" in sm:
        nf = sm["natural_frequencies_hz"]
        console.print(
            "natural frequencies (robots held): measured "
            + " / ".join(f"{f:.4f}" for f in nf["measured"])
            + " Hz, predicted by the stability analysis "
            + " / ".join(f"{f:.4f}" for f in nf["predicted"])
            + f" Hz (spectral resolution {nf['spectral_resolution_hz']:.2g} Hz before zero padding)"
        )
    console.print(
        f"wrote {out / 'log.parquet'}, {out / 'summary.json'}"
        + (f", {out / 'run.png'}" if plot else "")
    )


def _summary_numbers(sm: dict) -> dict[str, float]:
    """The numbers of a run summary, recoveries and holds flattened (recovery0_peak_error_m...)."""

    def num(v) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    out = {k: v for k, v in sm.items() if num(v)}
    for j, rec in enumerate(sm.get("recoveries", [])):
        out.update({f"recovery{j}_{k}": v for k, v in rec.items() if num(v) and k != "t"})
    for h in sm.get("holds", []):
        out.update({f"hold{h['hold']}_{k}": v for k, v in h.items() if num(v) and k != "hold"})
    return out


def _simulate_seeds(
    sc, out: Path, duration, first: int, count: int, workers, as_json: bool
) -> None:
    from aerotow.io import atomic_write
    from aerotow.sim.batch import run_many

    if count < 1:
        raise AerotowError(f"--seeds = {count}: must be at least 1")
    seeds = list(range(first, first + count))
    runs = [sc.model_copy(update={"seed": k}) for k in seeds]
    summaries = run_many(
        runs, [out / f"seed{k}" for k in seeds], workers, duration, progress=not as_json
    )
    done = [(k, sm) for k, sm in zip(seeds, summaries, strict=True) if sm is not None]
    flat = [_summary_numbers(sm) for _, sm in done]
    stats = {}
    for key in sorted({key for f in flat for key in f}):
        v = np.array([f[key] for f in flat if key in f], dtype=float)
        stats[key] = {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
    report = {"scenario": sc.name, "seeds": [k for k, _ in done], "statistics": stats}
    report["runs"] = {str(k): sm for k, sm in done}
    atomic_write(out / "seeds.json", lambda f: f.write(json.dumps(report, indent=2)), "w")
    if len(done) < len(seeds):
        sys.stderr.write(f"interrupted: {len(done)} of {len(seeds)} runs finished, in {out}\n")
        raise typer.Exit(130)
    if as_json:
        _emit_json({k: v for k, v in report.items() if k != "runs"})
        return
    table = Table(title=f"{sc.name}: {len(done)} seeds ({seeds[0]}-{seeds[-1]})")
    for col in ("", "median", "min", "max"):
        table.add_column(col)
    for key, st in stats.items():
        table.add_row(key, *(f"{st[c]:.4g}" for c in ("median", "min", "max")))
    console.print(table)
    console.print(f"wrote {out / 'seeds.json'} and {len(done)} run folders")


@app.command()
def choose(
    pose: PoseOpt = (0.0, 0.0, 1.5, 0.0, 0.0, 0.0),
    lambda_max_frac: LambdaFracOpt = 0.5,
    min_separation: MinSepOpt = 1.0,
    grid: Annotated[int, typer.Option("--grid", help="Points per axis of the coarse search.")] = 21,
    payload: PayloadOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Choose the configuration in Q_M whose smallest natural frequency is largest."""
    from aerotow.plan import choose_configuration

    team = _team(payload)
    p = Pose.from_vector(np.array(pose))
    c = choose_configuration(
        team, p, _fig9_limits(team, lambda_max_frac, min_separation), grid=grid
    )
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
    ] = 151,
) -> None:
    """The main job: the paper's statics, direct problem and experiments, reproduced and checked.

    Inverse problem and validity of the Figure 9 configurations, workspace figures 3 and 9(a), every
    rest of the payload with stability (Figure 4(b), Table I), the pose-sequence experiment in the
    simulator, and both control modes on the paper's experiments.
    """
    from aerotow.cli.demo import run_demo

    run_demo(out, grid, console)


from aerotow.cli.plan_cmd import register as _register_plan  # noqa: E402

_register_plan(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point: runs the typer app and turns bad input into one error line."""
    cmd = typer.main.get_command(app)
    try:
        # without standalone mode, an Exit raised in a command comes back as its exit code
        code = cmd.main(args=argv, prog_name="aerotow", standalone_mode=False)
    except AerotowError as err:
        sys.stderr.write(f"error: {err}\n")
        return 2
    except typer.Exit as err:
        return err.exit_code
    except typer.TyperException as err:
        # typer's own parser errors (unknown option, wrong number of values, bad type)
        message = err.format_message() if hasattr(err, "format_message") else str(err)
        sys.stderr.write(f"error: {' '.join(message.split())}\n")
        return int(getattr(err, "exit_code", 2))
    except (typer.Abort, KeyboardInterrupt):
        sys.stderr.write("interrupted\n")
        return 130
    return code if isinstance(code, int) else 0


def run() -> None:
    """Console-script wrapper: exit with ``main``'s status."""
    sys.exit(main())


if __name__ == "__main__":
    run()
