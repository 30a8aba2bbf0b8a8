"""Cable forces of any team (n >= 3) as an affine function of 3n - 6 free coordinates.

In the payload's body frame (axes of the body, moments about the centre of mass C) the n cable
forces f_i (on the payload, from attachment point P_i toward robot i) balance a wrench w = (F, M)
when

    sum_i f_i = F,    sum_i b_i x f_i = M,    b_i = P_i - C (body),

six linear equations A f = w with a constant 6 x 3n matrix A (it does not depend on the pose:
that is why the body frame is used). For a payload at rest F = R^T m g e3 and M = 0; for a moving
payload F = R^T m (a + g e3) and M = I omega_dot + omega x I omega (body rates). Every solution is

    f = A^+ w + m g N z,

A^+ the Moore-Penrose inverse (the smallest forces, orthogonal to the null space), N an
orthonormal 3n x (3n - 6) basis of A's null space (constant, from the SVD) and z the free
coordinates in units of the payload's weight m g. Tensions are |f_i|, cable directions
f_i / |f_i|, robots q_i = p_i + l_i R f_i / |f_i|. For n = 3 the paper's normalized coordinates
(x_hat1, y_hat1, y_hat2) are another chart of the same set: ``free_from_normalized`` maps one to
the other (an affine map for a given pose). Because N is orthonormal and A^+ w is orthogonal to
it, the balanced forces nearest any wanted forces f_d are A^+ w + N N^T f_d, so z = N^T f_d / (m g).

Every function takes a leading batch axis ``...``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.model.pose import skew
from aerotow.model.team import Team


@dataclass(frozen=True)
class ForceMap:
    """A: (6, 3n) body wrench map; pinv: (3n, 6); null: (3n, 3n - 6) orthonormal; arms: (n, 3)
    b_i = P_i - C in the body frame, m; weight: m g, N."""

    A: np.ndarray
    pinv: np.ndarray
    null: np.ndarray
    arms: np.ndarray
    weight: float

    @property
    def n(self) -> int:
        return self.arms.shape[0]

    @property
    def dim(self) -> int:
        """Number of free coordinates, 3n - 6."""
        return self.null.shape[1]


def force_map(team: Team) -> ForceMap:
    """The constant body-frame wrench map of ``team`` and its null space (n >= 3 attachment
    points that span a plane, so A has rank 6)."""
    arms = np.asarray(team.payload.attachments - team.payload.com, dtype=float)
    n = len(arms)
    A = np.zeros((6, 3 * n))
    for i in range(n):
        A[:3, 3 * i : 3 * i + 3] = np.eye(3)
        A[3:, 3 * i : 3 * i + 3] = skew(arms[i])
    U, s, Vt = np.linalg.svd(A)
    if s[-1] <= 1e-12 * s[0]:
        raise ValueError("payload.attachments: the wrench map has rank below 6 (collinear points)")
    pinv = (Vt[:6].T / s) @ U.T
    null = Vt[6:].T.copy()
    # a sign convention per column (largest entry positive) so the basis is reproducible
    sign = np.sign(null[np.argmax(np.abs(null), axis=0), np.arange(null.shape[1])])
    null *= np.where(sign == 0, 1.0, sign)
    return ForceMap(A, pinv, null, arms, float(team.weight))


def static_wrench(fm: ForceMap, rotation: np.ndarray) -> np.ndarray:
    """(..., 6) body wrench (N, N m) that holds the payload at rest: (R^T m g e3, 0)."""
    R = np.asarray(rotation, dtype=float)
    w = np.zeros(R.shape[:-2] + (6,))
    w[..., :3] = fm.weight * R[..., 2, :]  # R^T e3 is the last row of R
    return w


def dynamic_wrench(
    team: Team,
    rotation: np.ndarray,
    acceleration: np.ndarray,
    omega_body: np.ndarray,
    omega_dot_body: np.ndarray,
) -> np.ndarray:
    """(..., 6) body wrench the cables must supply to a payload accelerating at ``acceleration``
    (..., 3) world, m/s^2, turning at ``omega_body`` with ``omega_dot_body`` (..., 3) body, rad/s
    and rad/s^2: (R^T m (a + g e3), I omega_dot + omega x I omega), N and N m."""
    R = np.asarray(rotation, dtype=float)
    m, g, inertia = team.payload.mass, team.gravity, team.payload.inertia
    acc = np.asarray(acceleration, dtype=float) + np.array([0.0, 0.0, g])
    w = np.empty(R.shape[:-2] + (6,))
    w[..., :3] = m * np.einsum("...ji,...j->...i", R, acc)
    Iw = np.einsum("ij,...j->...i", inertia, omega_body)
    w[..., 3:] = np.einsum("ij,...j->...i", inertia, omega_dot_body) + np.cross(omega_body, Iw)
    return w


def forces_body(fm: ForceMap, wrench: np.ndarray, z: np.ndarray) -> np.ndarray:
    """(..., n, 3) cable forces in the body frame, N, for body wrench (..., 6) and free
    coordinates z (..., 3n - 6) (units of m g)."""
    f = np.einsum("ij,...j->...i", fm.pinv, wrench) + fm.weight * np.einsum(
        "ij,...j->...i", fm.null, z
    )
    return f.reshape(f.shape[:-1] + (fm.n, 3))


def free_from_forces(fm: ForceMap, forces: np.ndarray) -> np.ndarray:
    """(..., 3n - 6) the free coordinates of balanced body forces (..., n, 3), or of the balanced
    forces nearest unbalanced ones."""
    f = np.asarray(forces, dtype=float)
    f = f.reshape(f.shape[:-2] + (3 * fm.n,))
    return np.einsum("ji,...j->...i", fm.null, f) / fm.weight


def wrench_residual(fm: ForceMap, forces: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """(...) |A f - w| / (m g) for body forces (..., n, 3) and body wrench (..., 6)."""
    f = np.asarray(forces, dtype=float)
    f = f.reshape(f.shape[:-2] + (3 * fm.n,))
    return np.linalg.norm(np.einsum("ij,...j->...i", fm.A, f) - wrench, axis=-1) / fm.weight


@dataclass(frozen=True)
class Configuration:
    """Robots and cables of a force solution. robots, attachments: (..., n, 3) world, m;
    tensions: (..., n) N; forces: (..., n, 3) world, N (on the payload, toward the robots)."""

    robots: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    forces: np.ndarray


def configuration(
    team: Team,
    fm: ForceMap,
    position: np.ndarray,
    rotation: np.ndarray,
    z: np.ndarray,
    wrench: np.ndarray | None = None,
) -> Configuration:
    """Robots one cable length along the forces of (wrench, z) at pose (position (..., 3),
    rotation (..., 3, 3)); wrench: (..., 6) body, default the static one."""
    R = np.asarray(rotation, dtype=float)
    w = static_wrench(fm, R) if wrench is None else wrench
    fb = forces_body(fm, w, z)
    fw = np.einsum("...ij,...nj->...ni", R, fb)
    t = np.linalg.norm(fw, axis=-1)
    att = np.asarray(position, dtype=float)[..., None, :] + np.einsum("...ij,nj->...ni", R, fm.arms)
    robots = att + team.cable_lengths[:, None] * fw / t[..., None]
    return Configuration(robots, att, t, fw)


def free_from_normalized(
    team: Team, position: np.ndarray, rotation: np.ndarray, normalized: np.ndarray
) -> np.ndarray:
    """(3,) free coordinates of the three-robot configuration with the paper's normalized
    coordinates (x_hat1, y_hat1, y_hat2) at one pose (the closed form of
    ``aerotow.statics.normalized``): its chart in the null-space coordinates."""
    from aerotow.statics.normalized import solve_normalized

    fm = force_map(team)
    sol = solve_normalized(team, position, rotation, *np.asarray(normalized, dtype=float))
    u = sol.robots - sol.attachments
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    fw = sol.tensions[:, None] * u
    return free_from_forces(fm, fw @ np.asarray(rotation, dtype=float))
