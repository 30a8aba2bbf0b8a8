"""Cable wrenches, the gravity wrench, the wrench matrix and tensions (Sect. II-A, eq. (2)).

Moments are taken about the payload's centre of mass C, so the gravity wrench has no moment part.
This is the paper's eq. (2) with the moment reference moved from the world origin to C; both forms
have the same solutions (a wrench's moment changes by r x f under a change of reference point, on
both sides of the equation), and the C form keeps the numbers well scaled far from the origin.

Every function takes a leading batch axis ``...``.
"""

from __future__ import annotations

import numpy as np


def cable_directions(robots: np.ndarray, attachments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors from attachment point to robot, and the distances.

    robots, attachments: (..., n, 3) world positions, m. Returns (u (..., n, 3), d (..., n) m).
    """
    diff = np.asarray(robots, dtype=float) - np.asarray(attachments, dtype=float)
    d = np.linalg.norm(diff, axis=-1)
    return diff / d[..., None], d


def wrench_matrix(robots: np.ndarray, attachments: np.ndarray, com: np.ndarray) -> np.ndarray:
    """The 6 x n matrix of unit cable wrenches [u_i; (p_i - r) x u_i].

    robots, attachments: (..., n, 3) world, m; com: (..., 3) world position r of C, m.
    Returns (..., 6, n): rows 0-2 force per newton of tension, rows 3-5 moment about C (m).
    """
    u, _ = cable_directions(robots, attachments)
    arm = np.asarray(attachments, dtype=float) - np.asarray(com, dtype=float)[..., None, :]
    return np.concatenate([u, np.cross(arm, u)], axis=-1).swapaxes(-1, -2)


def gravity_wrench(
    mass: float | np.ndarray, gravity: float, batch_shape: tuple[int, ...] = ()
) -> np.ndarray:
    """Gravity wrench about C: [-m g e3; 0]. mass: kg, a number or an array that broadcasts to
    ``batch_shape``. Returns (..., 6), N and N m."""
    w = np.zeros(batch_shape + (6,))
    if np.shape(mass) and np.broadcast_shapes(np.shape(mass), batch_shape) != tuple(batch_shape):
        from aerotow.errors import fail

        fail("mass", np.shape(mass), f"must broadcast to batch_shape {tuple(batch_shape)}")
    w[..., 2] = -np.asarray(mass, dtype=float) * gravity
    return w


def solve_tensions(W: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares tensions of W lambda = -g, and the absolute wrench residual.

    W: (..., 6, n); g: (..., 6). Returns (lambda (..., n) N, residual (...) = |W lambda + g|).
    Uses the Moore-Penrose inverse as the paper does (lambda = -W^+ g). Negative entries mean a
    cable would have to push: the configuration is not an equilibrium of cables.
    """
    lam = -np.einsum("...ij,...j->...i", np.linalg.pinv(W), g)
    res = np.linalg.norm(np.einsum("...ij,...j->...i", W, lam) + g, axis=-1)
    return lam, res


def equilibrium_residual(
    robots: np.ndarray,
    attachments: np.ndarray,
    com: np.ndarray,
    mass: float,
    gravity: float,
    tensions: np.ndarray,
) -> np.ndarray:
    """Net wrench on the payload relative to its weight, |sum_i lambda_i w_i + g| / (m g).

    Force and moment parts are combined as one 6-vector; the moment (N m) is divided by m g as well,
    so the number is in metres of lever arm per unit weight for the moment part.
    robots, attachments: (..., n, 3) m; com: (..., 3) m; tensions: (..., n) N. Returns (...).
    """
    W = wrench_matrix(robots, attachments, com)
    g = gravity_wrench(mass, gravity, W.shape[:-2])
    net = np.einsum("...ij,...j->...i", W, np.asarray(tensions, dtype=float)) + g
    return np.linalg.norm(net, axis=-1) / (mass * gravity)


def tensions_from_positions(
    robots: np.ndarray, attachments: np.ndarray, com: np.ndarray, mass: float, gravity: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tensions that hold the payload for given robot and attachment positions, by least squares.

    Returns (lambda (..., n) N, relative residual (...)); a residual well above 1e-12 says the
    positions are not an equilibrium at all.
    """
    W = wrench_matrix(robots, attachments, com)
    g = gravity_wrench(mass, gravity, W.shape[:-2])
    lam, res = solve_tensions(W, g)
    return lam, res / (mass * gravity)
