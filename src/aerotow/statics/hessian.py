"""The exact Hessian of the Lagrangian of a payload on rigid rods, and the Morse index.

Coordinates x = (dr, dtheta) (centre-of-mass shift, m; rotation vector, rad, world axes). With
g_i = (|p_i - q_i|^2 - l_i^2)/2 for taut cable i and mu_i = lambda_i / l_i,

    d2 g_i = J_i^T J_i + [[0, 0], [0, (e b^T + b e^T)/2 - (e . b) 1]],   J_i = [1, -[b]x],

e = p_i - q_i, b = p_i - r; V = m g z_C is linear in x. See ``aerotow.statics.stability``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from aerotow.model.pose import skew
from aerotow.model.team import Team


def lagrangian_hessian(team: Team, robots: np.ndarray, eq) -> tuple[np.ndarray, np.ndarray]:
    """(H (6, 6), A (k, 6)): Lagrangian Hessian and the taut-constraint Jacobian at ``eq``."""
    r = eq.position
    H = np.zeros((6, 6))
    rows = []
    for i in np.flatnonzero(eq.taut):
        p = eq.attachments[i]
        e = p - robots[i]
        b = p - r
        Ji = np.hstack([np.eye(3), -skew(b)])
        Hi = Ji.T @ Ji
        Hi[3:, 3:] += 0.5 * (np.outer(e, b) + np.outer(b, e)) - (e @ b) * np.eye(3)
        H += eq.tensions[i] / team.cable_lengths[i] * Hi
        rows.append(np.concatenate([e, np.cross(b, e)]))
    A = np.array(rows) if rows else np.zeros((0, 6))
    return H, A


def tangent_basis(A: np.ndarray) -> np.ndarray:
    """(6, d) orthonormal basis of the null space of A (k, 6)."""
    if A.shape[0] == 0:
        return np.eye(6)
    return scipy.linalg.null_space(A, rcond=1e-12)


def reduced_eigenvalues(team: Team, robots: np.ndarray, eq) -> np.ndarray:
    """Eigenvalues of the reduced Hessian Z^T H Z (orthonormal Z), J per unit of (m, rad)."""
    H, A = lagrangian_hessian(team, robots, eq)
    Z = tangent_basis(A)
    Hr = Z.T @ H @ Z
    return np.linalg.eigvalsh(0.5 * (Hr + Hr.T))


def morse_index(team: Team, robots: np.ndarray, eq, zero_tol: float = 1e-8) -> int | None:
    """Number of negative reduced-Hessian eigenvalues, or None if the rest is degenerate."""
    ev = reduced_eigenvalues(team, robots, eq)
    Ls = max(float(np.linalg.norm(team.payload.attachments - team.payload.com, axis=1).max()), 1e-3)
    tol = zero_tol * team.weight * Ls
    if np.any(np.abs(ev) <= tol):
        return None
    return int(np.sum(ev < 0))
