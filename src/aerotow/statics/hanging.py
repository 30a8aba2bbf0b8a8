"""The payload hanging from one taut cable: centre of mass directly below (or above) the
attachment, free to yaw about the vertical through the cable, so a one-parameter family of rests
per cable and side, reported once with the yaw intervals where no slack cable is over-long."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from aerotow.model.team import Team
from aerotow.statics.equilibrium import Equilibrium, make_equilibrium


@dataclass(frozen=True)
class HangingFamily:
    """A one-parameter family of rests: the payload hanging from one taut cable, free to yaw
    about the vertical through it (``Equilibrium.family``; the rest reported is one member).

    Attributes:
        cable: the taut cable's index.
        side: ``"below"`` (centre of mass under its attachment: the stable side) or ``"above"``.
        valid_yaw_intervals_rad: [start, end] yaw intervals, rad, where no slack cable would be
            over-long (empty: none).
        yaw_rad: the yaw of the member reported, rad (the middle of the first interval).
    """

    cable: int
    side: Literal["below", "above"]
    valid_yaw_intervals_rad: list[list[float]]
    yaw_rad: float

    #: every member differs only in its yaw about the vertical
    free_yaw = True

    @property
    def kind(self) -> str:
        """What the family is, in words."""
        return f"hanging from cable {self.cable}, centre of mass {self.side} its attachment"

    def to_dict(self) -> dict[str, Any]:
        """The ``family`` object of ``aerotow direct --json``: ``kind``, ``free_yaw``,
        ``valid_yaw_intervals_rad``, ``yaw_rad``."""
        return {
            "kind": self.kind,
            "free_yaw": self.free_yaw,
            "valid_yaw_intervals_rad": [list(i) for i in self.valid_yaw_intervals_rad],
            "yaw_rad": self.yaw_rad,
        }


def single_cable_families(team: Team, q: np.ndarray) -> list[Equilibrium]:
    """Payload hanging from one cable: CoM directly below (or above) the attachment, free yaw."""
    # imported here: scipy.spatial costs 0.3 CPU-s, which the checks that want no slack
    # cables (a plan's uniqueness) need not pay
    from scipy.spatial.transform import Rotation

    out = []
    a = team.payload.attachments - team.payload.com
    e3 = np.array([0.0, 0.0, 1.0])
    psi = np.linspace(0.0, 2 * np.pi, 721)[:-1]
    for i in range(team.n):
        na = float(np.linalg.norm(a[i]))
        if na < 1e-9:
            continue
        p_i = q[i] - team.cable_lengths[i] * e3
        for sign, label in ((1.0, "below"), (-1.0, "above")):
            # a rotation taking a_i to sign * |a_i| e3, then any yaw psi about the vertical
            base, _ = Rotation.align_vectors([sign * e3], [a[i] / na])
            R0 = base.as_matrix()
            r = p_i - sign * na * e3
            Rz = Rotation.from_euler("z", psi[:, None]).as_matrix()
            Rs = np.einsum("kij,jl->kil", Rz, R0)
            p = r + np.einsum("kij,nj->kni", Rs, a)
            dist = np.linalg.norm(q[None] - p, axis=2)
            others = np.delete(np.arange(team.n), i)
            slack_ok = np.all(dist[:, others] <= team.cable_lengths[others], axis=1)
            intervals = _intervals(psi, slack_ok)
            pick = (
                0
                if not intervals
                else int(np.argmin(np.abs(psi - 0.5 * (intervals[0][0] + intervals[0][1]))))
            )
            fam = HangingFamily(i, label, intervals, float(psi[pick]))
            eq = make_equilibrium(team, q, r, Rs[pick], np.array([team.weight]), np.array([i]), fam)
            out.append(eq)
    return out


def _intervals(psi: np.ndarray, ok: np.ndarray) -> list[list[float]]:
    if ok.all():
        return [[0.0, float(2 * np.pi)]]
    out = []
    start = None
    step = psi[1] - psi[0]
    for k, flag in enumerate(ok):
        if flag and start is None:
            start = psi[k]
        if not flag and start is not None:
            out.append([float(start), float(psi[k - 1] + 0 * step)])
            start = None
    if start is not None:
        out.append([float(start), float(psi[-1])])
    return out
