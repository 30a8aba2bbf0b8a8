"""``aerotow inverse`` and ``aerotow direct``: problems 1 and 2 from the command line (the statics
compute, these parse, call and print)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from aerotow.cli import options as opt
from aerotow.cli.options import (
    DEFAULT_LAMBDA_MAX_FRAC,
    DEFAULT_MIN_SEPARATION,
    JsonOpt,
    LambdaFracOpt,
    MinSepOpt,
    PayloadOpt,
    PoseOpt,
    SeedOpt,
    aio,
    console,
    emit_json,
    np,
)
from aerotow.errors import AerotowError, check_int, check_number, fail
from aerotow.limits import MAX_COMPONENT, MAX_LAMBDA, MAX_SEED

if TYPE_CHECKING:
    from aerotow.model import Team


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
    from aerotow.statics.inverse import solve_inverse

    team = opt.team(payload)
    p = opt.pose(pose)
    if allocate == (normalized is not None):
        raise AerotowError("inverse: give exactly one of --normalized XH1 YH1 YH2 or --allocate")
    if lambda_max is None:
        lambda_max = opt.lambda_frac(lambda_max_frac) * team.weight
    lambda_max = check_number("--lambda-max", lambda_max, 0.0, MAX_LAMBDA, lo_open=True, unit="N")
    if lambda_min is not None:
        lambda_min = check_number(
            "--lambda-min", lambda_min, 0.0, lambda_max, hi_open=True, unit="N (below --lambda-max)"
        )
    max_angle = check_number("--max-angle", max_angle, 0.0, np.pi / 2, lo_open=True, hi_open=True)
    if objective not in ("sum_squares", "max_tension"):
        fail("--objective", objective, "must be sum_squares or max_tension")
    r = solve_inverse(
        team,
        p,
        normalized=None if allocate else opt.normalized(normalized),
        lambda_max=lambda_max,
        d_min=opt.min_sep(min_separation),
        lambda_min=lambda_min,
        max_angle=max_angle,
        objective=objective,
    )
    if as_json:
        emit_json(r.to_dict())
        return
    qh = r.normalized
    table = Table(title=f"inverse problem ({r.method}), payload {team.payload.name}")
    for col in ("robot", "x (m)", "y (m)", "z (m)", "tension (N)", "x_hat", "y_hat"):
        table.add_column(col, justify="right")
    for i in range(team.n):
        nh = ("-", "-") if qh is None else (f"{qh[i, 0]:.4f}", f"{qh[i, 1]:.4f}")
        table.add_row(str(i), *(f"{v:.4f}" for v in r.robots[i]), f"{r.tensions[i]:.4f}", *nh)
    console.print(table)
    console.print(
        f"residual {r.residual:.2e} (relative to m g = {team.weight:.4g} N); "
        f"min separation {r.min_separation_m:.4f} m"
    )
    console.print("valid" if r.valid else "not valid:\n  " + "\n  ".join(r.violations))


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
    from aerotow.statics.direct import check_direct_size
    from aerotow.statics.direct_result import DirectResult
    from aerotow.statics.stability import rests as find_rests

    team = opt.team(payload)
    if (robots is None) == (robots_file is None):
        raise AerotowError("direct: give exactly one of --robots (three robots) or --robots-file")
    if robots is not None:
        q = np.array(
            [
                check_number(f"--robots {k + 1}", v, -MAX_COMPONENT, MAX_COMPONENT, unit="m")
                for k, v in enumerate(robots)
            ]
        )
    else:
        q = opt.read_points(robots_file)
    if q.size != 3 * team.n:
        raise AerotowError(
            f"--robots: got {q.size} numbers; the payload has {team.n} cables, so give "
            f"{3 * team.n} (X Y Z per robot)"
        )
    check_int("--seed", seed, 0, MAX_SEED)
    check_direct_size(team.n, samples, include_slack=not taut_only, field="--samples")
    design_pose = None if design is None else opt.pose(design, "--design")
    for f, option in ((plot, "--plot"), (table, "--table")):
        if f is not None:
            aio.check_output(f, option)
    q = q.reshape(team.n, 3)
    found = find_rests(team, q, samples=samples, seed=seed, include_slack=not taut_only)
    out = DirectResult.of(q, found, design_pose).to_dict()
    if plot is not None:
        from aerotow.report import plot_equilibria

        plot_equilibria(q, found, plot)
    if table is not None:
        from aerotow.io import atomic_write
        from aerotow.report import table_markdown

        atomic_write(table, lambda f: f.write(table_markdown(found)), "w")
    if as_json:
        emit_json(out)
        return
    print_direct(team, out)


def print_direct(team: Team, out: dict) -> None:
    """Terminal table, one row per equilibrium."""
    table = Table(
        title=f"direct problem: {len(out['equilibria'])} equilibria, "
        f"{out['stable_count']} stable (payload {team.payload.name})"
    )
    for col in (
        "#",
        "taut",
        "centre of mass (m)",
        "roll pitch yaw (rad)",
        "tensions (N)",
        "valid",
        "sig (+,-)",
        "stable",
        "f min (Hz)",
    ):
        table.add_column(col)
    for k, e in enumerate(out["equilibria"]):
        taut = "".join("T" if t else "s" for t in e["taut"])
        fam = " *" if e["family"] else ""
        fmin = (
            f"{min(e['natural_frequencies_hz']):.3f}" if len(e["natural_frequencies_hz"]) else "-"
        )
        table.add_row(
            str(k),
            taut + fam,
            " ".join(f"{v:+.3f}" for v in e["position"]),
            " ".join(f"{v:+.3f}" for v in e["euler_rpy_rad"]),
            " ".join(f"{v:.3f}" for v in e["tensions"]),
            # "no flip" read as "not flipped": say flipped in words of its own
            ("yes" if e["valid"] else "no") + (", flipped" if e["flipped"] else ""),
            str(tuple(e["signature"])),
            ("YES" if e["stable"] else "no")
            + (f" (neutral: {e['neutral']})" if e.get("neutral") else ""),
            fmin,
        )
    console.print(table)
    console.print("taut: T taut, s slack; * a family with free yaw about the vertical (one shown)")
    if "design" in out:
        d = out["design"]
        if not d["found"]:
            console.print("design pose: not an equilibrium for these robot positions")
        else:
            console.print(
                f"design pose: equilibrium #{d['index']}, "
                f"{'stable' if d['stable'] else 'not stable'}; "
                + (
                    "it is the only stable rest"
                    if d["unique"]
                    else f"other stable rests: {d['other_stable_indices']}"
                )
            )


def register(app: typer.Typer) -> None:
    """Add the statics commands to the aerotow app."""
    app.command("inverse")(inverse)
    app.command("direct")(direct)
