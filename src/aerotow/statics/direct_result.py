"""The result of the direct problem as data: every rest with its stability, and whether a design
pose is the only stable one (the ``aerotow direct --json`` contract)."""

from __future__ import annotations

import warnings

import numpy as np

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
