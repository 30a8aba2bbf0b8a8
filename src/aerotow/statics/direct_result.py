"""The result of the direct problem as data: every rest with its stability, and whether a design
pose is the only stable one (the ``aerotow direct --json`` contract)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from aerotow.model import Pose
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
        "family": None if e.family is None else e.family.to_dict(),
        "indeterminate": e.indeterminate,
    }


@dataclass(frozen=True)
class DesignMatch:
    """Whether an intended pose is one of the rests found, and the only stable one.

    Attributes:
        index: the rest within 1 cm / 0.01 rad of the pose (numbers typed on a command line are
            rounded), or None.
        distance: its largest coordinate difference (m or rotation-matrix entry), or None.
        stable: whether that rest is stable.
        unique: whether it is the only stable rest.
        other_stable_indices: the other stable rests.
    """

    index: int | None
    distance: float | None
    stable: bool
    unique: bool
    other_stable_indices: list[int]

    @property
    def found(self) -> bool:
        """Whether the pose is a rest."""
        return self.index is not None

    def to_dict(self) -> dict:
        """The ``design`` object of ``aerotow direct --json``."""
        return {
            "found": self.found,
            "index": self.index,
            "distance": self.distance,
            "stable": self.stable,
            "unique": self.unique,
            "other_stable_indices": list(self.other_stable_indices),
        }


@dataclass(frozen=True)
class DirectResult:
    """Every rest of the payload for robots held at ``robots``.

    Attributes:
        robots: (n, 3) robot positions, m.
        rests: the rests found, each with its stability.
        design: the match of an intended pose, or None when none was given.
    """

    robots: np.ndarray
    rests: list[Rest]
    design: DesignMatch | None = None

    @property
    def stable_count(self) -> int:
        """How many rests are stable."""
        return sum(r.stability.stable for r in self.rests)

    @property
    def all_taut_count(self) -> int:
        """How many rests have every cable taut."""
        return sum(bool(r.equilibrium.taut.all()) for r in self.rests)

    @classmethod
    def of(cls, robots: np.ndarray, found: list[Rest], design: Pose | None = None) -> DirectResult:
        """The result of ``found`` (from ``stability.rests``), matched against ``design``.

        Args:
            robots: (n, 3) robot positions the rests were found for, m.
            found: the rests.
            design: an intended pose, or None.

        Returns:
            The typed result; ``to_dict()`` gives the ``aerotow direct --json`` object.
        """
        return cls(
            np.asarray(robots), list(found), None if design is None else _match(found, design)
        )

    def to_dict(self) -> dict:
        """The ``aerotow direct --json`` object (arrays as lists)."""
        out = {
            "robots": self.robots.tolist(),
            "equilibria": [_jsonable(_rest_json(r)) for r in self.rests],
            "stable_count": self.stable_count,
            "all_taut_count": self.all_taut_count,
        }
        if self.design is not None:
            out["design"] = self.design.to_dict()
        return out


def _jsonable(d: dict) -> dict:
    return {k: v.tolist() if isinstance(v, np.ndarray | np.generic) else v for k, v in d.items()}


def _match(found: list[Rest], design: Pose) -> DesignMatch:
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
    return DesignMatch(
        index=mine,
        distance=None if mine is None else float(dist[mine]),
        stable=mine is not None and bool(found[mine].stability.stable),
        unique=mine is not None and stable_idx == [mine],
        other_stable_indices=[k for k in stable_idx if k != mine],
    )
