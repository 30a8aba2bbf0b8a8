"""Collision avoidance between robots: a potential field on the point-robot model (Sect. V-B).

Each robot is a sphere of radius R_i. For a pair at distance d with clearance c = d - R_i - R_j
below the influence distance rho, robot i is pushed away from j with acceleration

    a = k (1/c - 1/rho) / c^2  along (q_i - q_j)/d,

the gradient of the classic barrier k (1/c - 1/rho)^2 / 2, which grows without bound as the spheres
touch, so a robot that follows the field (with damping) never reaches c = 0. Vectorised over robots.
"""

from __future__ import annotations

import numpy as np


def repulsion(
    positions: np.ndarray,
    radii: np.ndarray,
    influence: float = 1.2,
    gain: float = 0.3,
    velocities: np.ndarray | None = None,
    damping: float = 3.0,
    max_accel: float = 30.0,
) -> np.ndarray:
    """(n, 3) repulsive accelerations, m/s^2.

    positions: (n, 3) m; radii: (n,) m; influence: clearance rho where the field starts, m.
    velocities: (n, 3) m/s; if given, the closing speed of each pair inside the field is damped
    (damping 1/s, scaled by how deep the pair is inside), so fast approaches are braked early.
    """
    q = np.asarray(positions, dtype=float)
    diff = q[:, None, :] - q[None, :, :]
    d = np.linalg.norm(diff, axis=-1)
    np.fill_diagonal(d, np.inf)
    unit = diff / d[..., None]
    clear = d - radii[:, None] - radii[None, :]
    active = clear < influence
    c = np.maximum(clear, 1e-3)
    mag = np.where(active, gain * (1.0 / c - 1.0 / influence) / c**2, 0.0)
    if velocities is not None:
        v = np.asarray(velocities, dtype=float)
        closing = -np.einsum("ijk,ijk->ij", v[:, None, :] - v[None, :, :], unit)  # > 0: approaching
        depth = np.clip(1.0 - clear / influence, 0.0, 1.0)
        mag = mag + np.where(active, damping * depth * np.maximum(closing, 0.0), 0.0)
    acc = np.sum(mag[..., None] * unit, axis=1)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(norm > max_accel, acc * max_accel / np.maximum(norm, 1e-300), acc)
