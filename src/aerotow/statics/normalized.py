"""The paper's frame B and normalized coordinates for three-robot teams (Sect. II-B, III-A).

Frame B: origin at P1, x toward P2, z the attachment-plane normal on the payload's +z side (the side
the robots are on), y = z x x. In B, P1 = 0, P2 = (a2, 0, 0), P3 = (a3, b3, 0); b3 may be negative
when the attachment points run clockwise, which the paper's ``y3 > 0`` excludes and we do not.

Normalized coordinates q_hat_i = (x_hat_i, y_hat_i, 1) give the cable direction from P_i in B,
scaled to unit height above the plane; the robot sits at q~_i = l_i q_hat_i / |q_hat_i| + P_i.

Closed form of (6)
------------------
Write G = m g R_WB^T e3 (the cable force total in B) and mu_i = lambda_i / |q_hat_i|. Equilibrium
sum_i mu_i q_hat_i = G and sum_i mu_i P_i x q_hat_i = c x G (moments about P1, c = C in B) reads,
row by row, with P_i = (a_i, b_i, 0):

    z force:   mu1 + mu2 + mu3           = G_z
    x moment:  sum mu_i b_i              = c_y G_z - c_z G_y
    y moment:  sum mu_i a_i              = c_x G_z - c_z G_x
    x force:   sum mu_i x_hat_i          = G_x
    y force:   sum mu_i y_hat_i          = G_y
    z moment:  sum mu_i (a_i y_hat_i - b_i x_hat_i) = c_x G_y - c_y G_x

The first three do not involve the normalized coordinates: mu is G_z times the barycentric
coordinates, in the attachment triangle, of the point where the line of gravity through C pierces
the attachment plane. So positive tensions exist at a pose exactly when that point is inside the
triangle, and then every choice of (x_hat1, y_hat1, y_hat2) gives positive tensions. The last three
are linear in (x_hat2, x_hat3, y_hat3) given (x_hat1, y_hat1, y_hat2):

    y_hat3 = (G_y - mu1 y_hat1 - mu2 y_hat2) / mu3
    x_hat3 = (mu2 a2 y_hat2 + mu3 a3 y_hat3 - (c_x G_y - c_y G_x)) / (mu3 b3)
    x_hat2 = (G_x - mu1 x_hat1 - mu3 x_hat3) / mu2

an affine map, which is what makes workspace maps cheap. Tensions are lambda_i = mu_i |q_hat_i|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError, fail, fmt, require_finite
from aerotow.model.payload import Payload
from aerotow.model.pose import Pose
from aerotow.model.team import Team


@dataclass(frozen=True)
class PaperFrame:
    """Frame B of a three-point payload.

    origin: (3,) P1 in body coordinates, m. rotation: (3, 3) R_bB, columns are B's axes in body
    coordinates. attachments: (3, 3) P_i in B (rows), m. com: (3,) C in B, m.
    """

    origin: np.ndarray
    rotation: np.ndarray
    attachments: np.ndarray
    com: np.ndarray


def paper_frame(payload: Payload) -> PaperFrame:
    """The paper's frame B of a payload with exactly three attachment points (Sect. II-B).

    Origin at P1, x toward P2, z the attachment-plane normal on the robots' side, y = z x x; in B,
    P1 = 0, P2 = (a2, 0, 0), P3 = (a3, b3, 0) (b3 < 0 when the points run clockwise).

    Args:
        payload: a payload with n = 3.

    Returns:
        frame: ``PaperFrame`` with origin (3,) P1 in body coordinates (m), rotation (3, 3) R_bB
            (columns: B's axes in body coordinates), attachments (3, 3) P_i in B (rows, m) and
            com (3,) C in B (m).

    Raises:
        AerotowError: the payload does not have exactly 3 attachment points (use ``allocate``).
    """
    if payload.n != 3:
        raise AerotowError(
            f"payload.attachments: has {payload.n} points; the closed form (normalized coordinates) "
            "needs exactly 3; use the tension allocation for other n"
        )
    P = payload.attachments
    x = P[1] - P[0]
    x /= np.linalg.norm(x)
    z = payload.normal - (payload.normal @ x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=1)
    att = (P - P[0]) @ R
    # Exact zeros by construction of B; rounding would otherwise leak 1e-17 terms into (6).
    att[0] = 0.0
    att[1, 1:] = 0.0
    att[2, 2] = 0.0
    com = (payload.com - P[0]) @ R
    return PaperFrame(P[0].copy(), R, att, com)


@dataclass(frozen=True)
class AffineNormalized:
    """Solution of (6) at a batch of poses as an affine map.

    mu: (..., 3) tension per unit |q_hat_i|, N. A: (..., 3, 3), b: (..., 3) with
    (x_hat2, x_hat3, y_hat3) = A @ (x_hat1, y_hat1, y_hat2) + b. R_WB: (..., 3, 3) B to world.
    P1_world: (..., 3) world position of P1, m.
    """

    mu: np.ndarray
    A: np.ndarray
    b: np.ndarray
    R_WB: np.ndarray
    P1_world: np.ndarray


def affine_normalized(team: Team, position: np.ndarray, rotation: np.ndarray) -> AffineNormalized:
    """Closed-form coefficients of the paper's eq. (6) for a batch of poses.

    At a pose, the tensions per unit |q_hat_i| (mu) are fixed, and the three dependent normalized
    coordinates are an affine function of the three free ones (the module docstring derives it):
    this is what makes workspace maps cheap.

    Args:
        team: a three-robot team.
        position: (..., 3) centre of mass, world frame, m.
        rotation: (..., 3, 3) body-to-world rotations.

    Returns:
        aff: ``AffineNormalized`` with mu (..., 3) tension per unit |q_hat_i| (N), A (..., 3, 3)
            and b (..., 3) such that (x_hat2, x_hat3, y_hat3) = A @ (x_hat1, y_hat1, y_hat2) + b,
            R_WB (..., 3, 3) frame B to world, and P1_world (..., 3) world position of P1 (m).

    Raises:
        AerotowError: the team does not have 3 robots, a pose is not finite, a pose tips the
            attachment plane over (``pose``), or the line of gravity through C misses the
            attachment triangle (no positive tensions exist at that pose).
    """
    frame = paper_frame(team.payload)
    position = require_finite("pose.position", position)
    rotation = require_finite("pose.rotation", rotation)
    R_WB = rotation @ frame.rotation
    G = team.weight * R_WB[..., 2, :]  # m g R_WB^T e3, the cable force total in B
    if np.any(G[..., 2] <= 0):
        idx = np.unravel_index(np.argmin(G[..., 2]), G.shape[:-1])
        fail(
            "pose",
            np.asarray(rotation)[idx],
            "the attachment plane faces down (the payload is flipped)",
        )
    (a1, b1), (a2, _), (a3, b3) = frame.attachments[:, :2]
    c = frame.com
    M3 = np.array([[1.0, 1.0, 1.0], [a1, a2, a3], [b1, 0.0, b3]])
    rhs = np.stack(
        [G[..., 2], c[0] * G[..., 2] - c[2] * G[..., 0], c[1] * G[..., 2] - c[2] * G[..., 1]],
        axis=-1,
    )
    mu = np.linalg.solve(M3, rhs[..., None])[..., 0]
    if np.any(mu <= 0):
        idx = np.unravel_index(np.argmin(mu.min(axis=-1)), mu.shape[:-1])
        w = mu[idx] / G[idx + (2,)]
        raise AerotowError(
            f"pose = {fmt(np.asarray(position)[idx])}: the line of gravity through the centre of mass "
            f"misses the attachment triangle (barycentric weights {fmt(w)}), so some cable would have "
            "to push; no positive tensions exist at this orientation"
        )
    mu1, mu2, mu3 = mu[..., 0], mu[..., 1], mu[..., 2]
    Mz = c[0] * G[..., 1] - c[1] * G[..., 0]
    A = np.zeros(mu.shape[:-1] + (3, 3))
    bvec = np.zeros(mu.shape)
    # y_hat3 row
    A[..., 2, 1] = -mu1 / mu3
    A[..., 2, 2] = -mu2 / mu3
    bvec[..., 2] = G[..., 1] / mu3
    # x_hat3 row: substitute y_hat3
    k = a3 / b3
    A[..., 1, 1] = k * A[..., 2, 1]
    A[..., 1, 2] = mu2 * a2 / (mu3 * b3) + k * A[..., 2, 2]
    bvec[..., 1] = k * bvec[..., 2] - Mz / (mu3 * b3)
    # x_hat2 row: substitute x_hat3
    A[..., 0, 0] = -mu1 / mu2
    A[..., 0, 1] = -mu3 / mu2 * A[..., 1, 1]
    A[..., 0, 2] = -mu3 / mu2 * A[..., 1, 2]
    bvec[..., 0] = (G[..., 0] - mu3 * bvec[..., 1]) / mu2
    # World position of P1 = r + R_WB (0 - c_B)
    P1_world = position - np.einsum("...ij,j->...i", R_WB, c)
    return AffineNormalized(mu, A, bvec, R_WB, P1_world)


@dataclass(frozen=True)
class NormalizedSolution:
    """Inverse-problem solution for a batch of poses (three robots), from ``solve_normalized``.

    Attributes:
        robots: (..., 3, 3) robot positions q~_i, world frame, m (row i: robot i).
        attachments: (..., 3, 3) attachment points P_i, world frame, m.
        tensions: (..., 3) cable tensions lambda_i, N (all positive).
        normalized: (..., 3, 3) normalized coordinates, rows (x_hat_i, y_hat_i, 1).
        robots_B: (..., 3, 3) robot positions in the paper's frame B, m.
    """

    robots: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    normalized: np.ndarray
    robots_B: np.ndarray


def complete_normalized(
    aff: AffineNormalized, xh1: np.ndarray, yh1: np.ndarray, yh2: np.ndarray
) -> np.ndarray:
    """All normalized coordinates from the three free ones. Returns (..., 3, 3) rows (x_hat, y_hat, 1)."""
    free = np.stack(np.broadcast_arrays(xh1, yh1, yh2), axis=-1)
    dep = np.einsum("...ij,...j->...i", aff.A, free) + aff.b
    qh = np.empty(dep.shape[:-1] + (3, 3))
    qh[..., 0, 0], qh[..., 0, 1] = free[..., 0], free[..., 1]
    qh[..., 1, 0], qh[..., 1, 1] = dep[..., 0], free[..., 2]
    qh[..., 2, 0], qh[..., 2, 1] = dep[..., 1], dep[..., 2]
    qh[..., 2] = 1.0
    return qh


def solve_normalized(
    team: Team,
    position: np.ndarray,
    rotation: np.ndarray,
    xh1: np.ndarray,
    yh1: np.ndarray,
    yh2: np.ndarray,
) -> NormalizedSolution:
    """The inverse problem (the paper's Problem 1) for three robots in closed form.

    Given the payload pose and the three free normalized coordinates (x_hat1, y_hat1, y_hat2),
    the other three follow from eq. (6) (``affine_normalized``) and the robots sit at
    q~_i = l_i q_hat_i / |q_hat_i| + P_i. Every choice of the free coordinates gives positive
    tensions when the line of gravity pierces the attachment triangle; the tension bounds and the
    collision limits are checked separately (``violations``, ``classify_points``).

    Args:
        team: a three-robot team.
        position: (..., 3) centre of mass, world frame, m.
        rotation: (..., 3, 3) body-to-world rotations.
        xh1: (...) free normalized coordinate x_hat_1 (dimensionless; broadcasts with the poses).
        yh1: (...) free normalized coordinate y_hat_1.
        yh2: (...) free normalized coordinate y_hat_2.

    Returns:
        solution: robots, attachments, tensions and normalized coordinates, batched.

    Raises:
        AerotowError: a free coordinate or pose is not finite, or as ``affine_normalized`` (not 3
            robots, a flipped pose, no positive tensions at that orientation).
    """
    xh1 = require_finite("normalized.x_hat1", xh1)
    yh1 = require_finite("normalized.y_hat1", yh1)
    yh2 = require_finite("normalized.y_hat2", yh2)
    aff = affine_normalized(team, position, rotation)
    qh = complete_normalized(aff, xh1, yh1, yh2)
    frame = paper_frame(team.payload)
    norm = np.linalg.norm(qh, axis=-1)
    tensions = aff.mu * norm
    robots_B = frame.attachments + team.cable_lengths[:, None] * qh / norm[..., None]
    world = lambda x: aff.P1_world[..., None, :] + np.einsum("...ij,...nj->...ni", aff.R_WB, x)  # noqa: E731
    return NormalizedSolution(
        world(robots_B),
        world(np.broadcast_to(frame.attachments, robots_B.shape)),
        tensions,
        qh,
        robots_B,
    )


def normalized_from_robots(
    team: Team, position: np.ndarray, rotation: np.ndarray, robots: np.ndarray
) -> np.ndarray:
    """Normalized coordinates of given robot positions at a pose (the map back from q_i to q_hat_i).

    The inverse of the placement in ``solve_normalized``: q_hat_i is the direction from P_i to
    robot i in frame B, scaled to unit height above the attachment plane.

    Args:
        team: a three-robot team.
        position: (..., 3) centre of mass, world frame, m.
        rotation: (..., 3, 3) body-to-world rotations.
        robots: (..., 3, 3) robot positions, world frame, m.

    Returns:
        normalized: (..., 3, 3) rows (x_hat_i, y_hat_i, 1), dimensionless.

    Raises:
        AerotowError: the team does not have 3 robots, or a robot is not above the attachment
            plane (the paper's assumption 4).
    """
    frame = paper_frame(team.payload)
    R_WB = np.asarray(rotation) @ frame.rotation
    P1_world = np.asarray(position) - np.einsum("...ij,j->...i", R_WB, frame.com)
    q_B = np.einsum("...ji,...nj->...ni", R_WB, np.asarray(robots) - P1_world[..., None, :])
    d = q_B - frame.attachments
    if np.any(d[..., 2] <= 0):
        fail(
            "robots",
            robots,
            "a robot is not above the attachment plane (assumption 4 of the paper)",
        )
    return d / d[..., 2:3]


def sample_designs(
    team: Team,
    k: int,
    seed: int,
    *,
    height: float = 1.5,
    max_tilt: float = 0.4,
    coord_range: float = 1.0,
    max_tension_frac: float = 0.6,
    min_separation: float = 0.7,
) -> list[tuple[Pose, NormalizedSolution]]:
    """Random valid three-robot configurations: inverse solutions at random poses.

    Poses: centre of mass at (0, 0, height) m, |roll|, |pitch| < max_tilt rad, any yaw; free
    normalized coordinates uniform in [-coord_range, coord_range]; kept when every tension is below
    max_tension_frac * m g and the robots are more than min_separation m apart. Seeded.
    """
    from aerotow.statics.validity import min_separation as min_sep

    rng = np.random.default_rng(seed)
    out: list[tuple[Pose, NormalizedSolution]] = []
    for _ in range(1000 * k):
        if len(out) == k:
            break
        roll, pitch = rng.uniform(-max_tilt, max_tilt, 2)
        pose = Pose.from_euler([0.0, 0.0, height], roll, pitch, rng.uniform(-np.pi, np.pi))
        sol = solve_normalized(
            team, pose.position, pose.rotation, *rng.uniform(-coord_range, coord_range, 3)
        )
        if (
            sol.tensions.max() < max_tension_frac * team.weight
            and min_sep(sol.robots) > min_separation
        ):
            out.append((pose, sol))
    if len(out) < k:
        raise AerotowError(
            f"sample_designs: only {len(out)} of {k} samples met the limits; relax them"
        )
    return out
