"""Export a plan for real robots (Crazyswarm).

Per robot: ``robot{i}.csv`` with the samples (t, x, y, z, vx, vy, vz, ax, ay, az, yaw; s, m, m/s,
m/s^2, rad) and ``robot{i}_poly.csv``, piecewise 7th-order polynomials in the layout Crazyswarm's
``uav_trajectory`` reads: one row per piece, ``Duration, x^0..x^7, y^0..y^7, z^0..z^7,
yaw^0..yaw^7`` (coefficients of ascending powers of the time since the piece's start). Each piece
matches the plan's position, velocity and acceleration at both of its ends (so the pieces join
with continuous acceleration) and fits the positions between them by least squares; a piece is
halved until it reproduces every plan sample within 0.5 mm. Robots do not yaw (yaw = 0).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerotow.io import atomic_write

if TYPE_CHECKING:
    from aerotow.plan.run import Plan

TOLERANCE_M = 5e-4


def _basis(t: np.ndarray, d: int) -> np.ndarray:
    """(len(t), 8) d-th derivative of [1, t, ..., t^7]."""
    out = np.zeros((len(t), 8))
    for k in range(d, 8):
        c = np.prod(np.arange(k - d + 1, k + 1)) if d else 1.0
        out[:, k] = c * t ** (k - d)
    return out


def fit_piece(t: np.ndarray, x: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Coefficients (8, 3) of a 7th-order polynomial in t - t[0] through samples x (k, 3) with
    the end positions, velocities and accelerations v, a imposed."""
    tau = t - t[0]
    ends = np.array([0, len(t) - 1])
    C = np.vstack([_basis(tau[ends], 0), _basis(tau[ends], 1), _basis(tau[ends], 2)])
    rhs = np.vstack([x[ends], v[ends], a[ends]])
    A = _basis(tau, 0)
    # equality-constrained least squares by the KKT system
    kkt = np.block([[2 * A.T @ A, C.T], [C, np.zeros((6, 6))]])
    sol = np.linalg.lstsq(kkt, np.vstack([2 * A.T @ x, rhs]), rcond=None)[0]
    return sol[:8]


def fit_polynomials(
    t: np.ndarray, x: np.ndarray, v: np.ndarray, a: np.ndarray, piece_s: float = 1.0
) -> list[tuple[float, np.ndarray]]:
    """Pieces (duration s, coefficients (8, 3)) covering samples t (k,), x, v, a (k, 3)."""
    pieces = []
    i = 0
    while i < len(t) - 1:
        j = int(np.searchsorted(t, t[i] + piece_s - 1e-9))
        j = min(max(j, i + 1), len(t) - 1)
        while True:
            c = fit_piece(t[i : j + 1], x[i : j + 1], v[i : j + 1], a[i : j + 1])
            err = np.abs(_basis(t[i : j + 1] - t[i], 0) @ c - x[i : j + 1]).max()
            if err <= TOLERANCE_M or j - i <= 8:
                break
            j = i + (j - i) // 2
        pieces.append((float(t[j] - t[i]), c))
        i = j
    return pieces


def evaluate(pieces: list[tuple[float, np.ndarray]], t: np.ndarray) -> np.ndarray:
    """Positions (len(t), 3) of the polynomial pieces at times t from the first piece's start."""
    starts = np.concatenate([[0.0], np.cumsum([d for d, _ in pieces])])
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(pieces) - 1)
    out = np.empty((len(t), 3))
    for j in np.unique(k):
        sel = k == j
        out[sel] = _basis(t[sel] - starts[j], 0) @ pieces[j][1]
    return out


def read_polynomials(path: Path) -> list[tuple[float, np.ndarray]]:
    """Read a ``robot{i}_poly.csv`` back (x, y, z coefficients)."""
    rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return [(float(r[0]), np.stack([r[1:9], r[9:17], r[17:25]], axis=1)) for r in rows]


def export_crazyswarm(plan: Plan, out: Path) -> list[Path]:
    """Write both files per robot into ``out``; returns their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tp = plan.timed
    written = []
    head = "Duration," + ",".join(f"{ax}^{k}" for ax in ("x", "y", "z", "yaw") for k in range(8))
    for i in range(plan.team.n):
        x, v, a = tp.robots[:, i], tp.velocities[:, i], tp.accelerations[:, i]
        table = np.column_stack([tp.t, x, v, a, np.zeros(len(tp.t))])
        p = out / f"robot{i}.csv"
        atomic_write(
            p,
            lambda f, table=table: np.savetxt(
                f, table, delimiter=",", fmt="%.9g", header="t,x,y,z,vx,vy,vz,ax,ay,az,yaw",
                comments="",
            ),
            "w",
        )  # fmt: skip
        pieces = fit_polynomials(tp.t, x, v, a)
        rows = np.array(
            [np.concatenate([[d], c[:, 0], c[:, 1], c[:, 2], np.zeros(8)]) for d, c in pieces]
        )
        q = out / f"robot{i}_poly.csv"
        atomic_write(
            q,
            lambda f, rows=rows: np.savetxt(
                f, rows, delimiter=",", fmt="%.12g", header=head, comments=""
            ),
            "w",
        )
        written += [p, q]
    return written
