"""What the commands share: the option types and their defaults, the parsers of numbers typed on
the command line, the one JSON emitter and the console.

Imports typer and rich only: ``aerotow --help`` loads no numerical library (numpy and the YAML
reader load on first use).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console

from aerotow._lazy import LazyModule
from aerotow.errors import AerotowError, check_number, fail
from aerotow.limits import MAX_COMPONENT, MAX_NORMALIZED

np = LazyModule("numpy")  # loaded by the commands that compute, not for --help
aio = LazyModule("aerotow.io")  # YAML and pydantic: loaded by the commands that read files

if TYPE_CHECKING:
    from aerotow.model import Pose, Team
    from aerotow.statics import Limits

#: The defaults of every command, defined once: the paper's Fig. 9(a) (lambda_i <= m g/2,
#: |q_i - q_j| > 1 m, the level payload at 1.5 m) and one grid for every workspace map.
DEFAULT_POSE = (0.0, 0.0, 1.5, 0.0, 0.0, 0.0)
DEFAULT_LAMBDA_MAX_FRAC = 0.5
DEFAULT_MIN_SEPARATION = 1.0
DEFAULT_GRID = 151
#: Largest coarse grid of ``choose`` (101^3 points, each classified; the valid ones ranked).
MAX_CHOOSE_GRID = 101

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

console = Console(stderr=False)
if not console.is_terminal:
    console.width = 160  # tables printed into files or pipes keep their rows on one line


def emit_json(obj: Any) -> None:
    """Print ``obj`` as one JSON object on one line of stdout (what every ``--json`` prints).

    numpy arrays and scalars become lists and numbers, paths strings; anything else that JSON
    cannot hold is an error of the caller (TypeError), not silently turned into its repr."""

    def default(o):
        if type(o).__module__ == "numpy":
            return o.tolist() if hasattr(o, "shape") and o.shape else o.item()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON: {type(o).__name__}")

    sys.stdout.write(json.dumps(obj, default=default) + "\n")


def lambda_frac(value: float) -> float:
    """``--lambda-max-frac``: a positive fraction of m g."""
    return check_number("--lambda-max-frac", value, 0.0, 1e3, lo_open=True)


def min_sep(value: float) -> float:
    """``--min-separation``, m."""
    return check_number("--min-separation", value, 0.0, MAX_COMPONENT, unit="m")


def fig9_limits(
    team: Team, lambda_max_frac: float, min_separation: float, room: bool = False
) -> Limits:
    """Limits from the CLI's fraction-of-weight tension bound (defaults: the paper's Fig. 9(a))."""
    from aerotow.statics import Limits, RoomBounds

    return Limits(
        lambda_max=lambda_frac(lambda_max_frac) * team.weight,
        d_min=min_sep(min_separation),
        box=RoomBounds.paper_room() if room else None,
    )


def pose(values, option: str = "--pose") -> Pose:
    """A pose from X Y Z ROLL PITCH YAW, every number finite and within +-MAX_COMPONENT."""
    from aerotow.model import Pose

    names = ("x", "y", "z", "roll", "pitch", "yaw")
    v = [
        check_number(f"{option} {n}", x, -MAX_COMPONENT, MAX_COMPONENT)
        for n, x in zip(names, values, strict=True)
    ]
    return Pose.from_vector(np.array(v))


def normalized(values) -> tuple[float, float, float]:
    """``--normalized XH1 YH1 YH2``, each within +-MAX_NORMALIZED."""
    return tuple(
        check_number(f"--normalized {n}", x, -MAX_NORMALIZED, MAX_NORMALIZED)
        for n, x in zip(("XH1", "YH1", "YH2"), values, strict=True)
    )


def team(payload: Path | None) -> Team:
    """The team of ``--payload`` (the paper's when None)."""
    from aerotow.model import load_team, paper_team

    return paper_team() if payload is None else load_team(payload)


def read_points(path: Path):
    """Robot positions from a text file, one 'x y z' (m) per line: a flat (3 n,) array."""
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
    bad = ~np.isfinite(q) | (np.abs(q) > MAX_COMPONENT)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        fail(
            f"{path}: position {k + 1} {'xyz'[j]}",
            q[k, j],
            f"must be finite, |x| <= {MAX_COMPONENT:g} m",
        )
    return q.ravel()
