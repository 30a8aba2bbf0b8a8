"""Collision avoidance between robots: a potential field on the point-robot model (Sect. V-B).

Each robot is a sphere of radius R_i. For a pair at distance d with clearance c = d - R_i - R_j
below the influence distance rho, robot i is pushed away from j with acceleration

    a = k (1/c - 1/rho) / c^2  along (q_i - q_j)/d,

the gradient of the classic barrier k (1/c - 1/rho)^2 / 2, which grows without bound as the spheres
touch, so a robot that follows the field (with damping) never reaches c = 0. Compiled
(``_kernels.repulsion_field``, a loop over pairs); tests check it against a numpy reference.
"""

from __future__ import annotations

import numpy as np

from aerotow.control._kernels import repulsion_field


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
    q = np.ascontiguousarray(positions, dtype=float)
    v = np.zeros_like(q) if velocities is None else np.ascontiguousarray(velocities, dtype=float)
    return repulsion_field(
        q,
        np.ascontiguousarray(np.broadcast_to(radii, (len(q),)), dtype=float),
        float(influence),
        float(gain),
        v,
        velocities is not None,
        float(damping),
        float(max_accel),
    )
