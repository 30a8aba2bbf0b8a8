"""Formatting of ``aerotow direct`` results: the JSON object and the terminal table."""

from __future__ import annotations

import warnings

import numpy as np
from rich.console import Console
from rich.table import Table

from aerotow.model import Pose, Team
from aerotow.model.pose import euler_from_rotation
from aerotow.statics.stability import Rest


def _euler_rpy(R: np.ndarray) -> np.ndarray:
    with warnings.catch_warnings():
        # a rest hanging from one cable can sit at pitch = +-pi/2, where yaw and roll merge
        warnings.simplefilter("ignore", UserWarning)
        return euler_from_rotation(R)


def _rest_json(rest: Rest) -> dict:
    e, st = rest.equilibrium, rest.stability
    return {
        "position": e.position,
        "rotation": e.rotation,
        "euler_rpy_rad": _euler_rpy(e.rotation),
        "attachments": e.attachments,
        "tensions": e.tensions,
        "taut": e.taut,
        "valid": e.valid,
        "flipped": rest.flipped,
        "signature": list(st.signature[:2]),
        "zero_eigenvalues": st.signature[2],
        "hessian_eigenvalues": st.paper_eigenvalues,
        "omega_squared": st.omega_squared,
        "natural_frequencies_rad_s": st.frequencies_rad_s,
        "natural_frequencies_hz": st.frequencies_hz,
        "stable": st.stable,
        "neutral": st.neutral,
        "force_residual": e.force_residual,
        "moment_residual": e.moment_residual,
        "constraint_error_m": e.constraint_error,
        "family": e.family,
        "indeterminate": e.indeterminate,
    }


def direct_json(team: Team, robots: np.ndarray, found: list[Rest], design: Pose | None) -> dict:
    """The ``--json`` object of ``aerotow direct``."""
    out = {
        "robots": robots,
        "equilibria": [_rest_json(r) for r in found],
        "stable_count": sum(r.stability.stable for r in found),
        "all_taut_count": sum(bool(r.equilibrium.taut.all()) for r in found),
    }
    if design is not None:
        # numbers typed on a command line are rounded: match the nearest rest within 1 cm / 0.01 rad
        dist = [
            max(
                np.abs(r.equilibrium.position - design.position).max(),
                np.abs(r.equilibrium.rotation - design.rotation).max(),
            )
            for r in found
        ]
        stable_idx = [k for k, r in enumerate(found) if r.stability.stable]
        mine = int(np.argmin(dist)) if dist and min(dist) < 1e-2 else None
        out["design"] = {
            "found": mine is not None,
            "index": mine,
            "distance": None if mine is None else float(dist[mine]),
            "stable": mine is not None and found[mine].stability.stable,
            "unique": mine is not None and stable_idx == [mine],
            "other_stable_indices": [k for k in stable_idx if k != mine],
        }
    return out


def print_direct(console: Console, team: Team, out: dict) -> None:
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
