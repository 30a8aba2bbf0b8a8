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
    """Unit vectors from each attachment point to its robot, and the distances.

    A taut cable pulls the payload along u_i with its tension; d_i equals the cable length only
    when the cable is taut.

    Args:
        robots: (..., n, 3) robot positions q_i, world frame, m.
        attachments: (..., n, 3) attachment points p_i, world frame, m.

    Returns:
        u: (..., n, 3) unit vectors (q_i - p_i) / |q_i - p_i| (NaN for a robot on its
            attachment point).
        d: (..., n) distances |q_i - p_i|, m.
    """
    diff = np.asarray(robots, dtype=float) - np.asarray(attachments, dtype=float)
    d = np.linalg.norm(diff, axis=-1)
    return diff / d[..., None], d


def wrench_matrix(robots: np.ndarray, attachments: np.ndarray, com: np.ndarray) -> np.ndarray:
    """The 6 x n matrix W of unit cable wrenches [u_i; (p_i - r) x u_i] (eq. (2)).

    Column i is the wrench on the payload per newton of tension in cable i, with the moment taken
    about the centre of mass C, so equilibrium reads W lambda + g = 0 (``gravity_wrench``).

    Args:
        robots: (..., n, 3) robot positions q_i, world frame, m.
        attachments: (..., n, 3) attachment points p_i, world frame, m.
        com: (..., 3) world position r of the centre of mass C, m.

    Returns:
        W: (..., 6, n) rows 0-2 force per newton of tension (dimensionless), rows 3-5 moment
            about C per newton of tension (m).
    """
    u, _ = cable_directions(robots, attachments)
    arm = np.asarray(attachments, dtype=float) - np.asarray(com, dtype=float)[..., None, :]
    return np.concatenate([u, np.cross(arm, u)], axis=-1).swapaxes(-1, -2)


def gravity_wrench(
    mass: float | np.ndarray, gravity: float, batch_shape: tuple[int, ...] = ()
) -> np.ndarray:
    """Gravity wrench on the payload about its centre of mass: [-m g e3; 0].

    Args:
        mass: payload mass m, kg (a scalar, or an array broadcasting with ``batch_shape``).
        gravity: g, m/s^2, acting along -z of the world.
        batch_shape: leading shape of the result.

    Returns:
        g: (*batch_shape, 6) force (N, entries 0-2) and moment (N m, entries 3-5, zero about C).
    """
    w = np.zeros(batch_shape + (6,))
    if np.shape(mass) and np.broadcast_shapes(np.shape(mass), batch_shape) != tuple(batch_shape):
        from aerotow.errors import fail

        fail("mass", np.shape(mass), f"must broadcast to batch_shape {tuple(batch_shape)}")
    w[..., 2] = -np.asarray(mass, dtype=float) * gravity
    return w


def solve_tensions(W: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares tensions of W lambda = -g, and the absolute wrench residual.

    Uses the Moore-Penrose inverse as the paper does (lambda = -W^+ g): for n > 6 the smallest
    tensions in the least-squares sense; for fewer independent columns the best fit, whose
    residual says whether the configuration is an equilibrium at all.

    Args:
        W: (..., 6, n) wrench matrix (``wrench_matrix``), force rows dimensionless, moment rows m.
        g: (..., 6) external wrench to balance (``gravity_wrench``), N and N m.

    Returns:
        lam: (..., n) tensions lambda, N. Negative entries mean a cable would have to push: the
            configuration is not an equilibrium of cables.
        residual: (...) |W lambda + g|, N (the force and moment parts combined).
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

    The check every solver's output goes through: of order 1e-16 for an exact equilibrium. Force
    and moment parts are combined as one 6-vector; the moment (N m) is divided by m g as well, so
    the number is in metres of lever arm per unit weight for the moment part.

    Args:
        robots: (..., n, 3) robot positions, world frame, m.
        attachments: (..., n, 3) attachment points, world frame, m.
        com: (..., 3) centre of mass, world frame, m.
        mass: payload mass, kg.
        gravity: g, m/s^2.
        tensions: (..., n) cable tensions, N.

    Returns:
        residual: (...) relative residual (dimensionless; m per unit weight for the moment part).
    """
    W = wrench_matrix(robots, attachments, com)
    g = gravity_wrench(mass, gravity, W.shape[:-2])
    net = np.einsum("...ij,...j->...i", W, np.asarray(tensions, dtype=float)) + g
    return np.linalg.norm(net, axis=-1) / (mass * gravity)


def tensions_from_positions(
    robots: np.ndarray, attachments: np.ndarray, com: np.ndarray, mass: float, gravity: float
) -> tuple[np.ndarray, np.ndarray]:
    """Tensions that hold the payload for given robot and attachment positions, by least squares.

    ``wrench_matrix``, ``gravity_wrench`` and ``solve_tensions`` in one call, with the residual
    made relative to the weight.

    Args:
        robots: (..., n, 3) robot positions, world frame, m.
        attachments: (..., n, 3) attachment points, world frame, m.
        com: (..., 3) centre of mass, world frame, m.
        mass: payload mass, kg.
        gravity: g, m/s^2.

    Returns:
        lam: (..., n) tensions lambda, N; a negative one says a cable would have to push.
        residual: (...) |W lambda + g| / (m g); well above 1e-12 says the positions are not an
            equilibrium at all.
    """
    W = wrench_matrix(robots, attachments, com)
    g = gravity_wrench(mass, gravity, W.shape[:-2])
    lam, res = solve_tensions(W, g)
    return lam, res / (mass * gravity)
