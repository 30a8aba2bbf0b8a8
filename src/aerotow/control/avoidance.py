"""Collision avoidance between robots: a potential field on the point-robot model (Sect. V-B).

Each robot is a sphere of radius R_i. For a pair at distance d with clearance c = d - R_i - R_j
below the influence distance rho, robot i is pushed away from j with acceleration

    a = k (1/c - 1/rho) / c^2  along (q_i - q_j)/d,

the gradient of the classic barrier k (1/c - 1/rho)^2 / 2, which grows without bound as the spheres
touch, so a robot that follows the field (with damping) never reaches c = 0.

The barrier's default influence rho = 0.4 m is the paper's separation bound d_min = 1 m less
2R = 0.6 m: a configuration that satisfies the bound (every clearance above d_min - 2R) feels no
barrier, so avoidance does not shift a valid hold at rest (with 1.2 m it pushed the Fig. 9(b)
hold, clearance 0.90 m, by about 0.1 m/s^2 and moved the disturbance experiment's settling). The
damping of closing speed, which is zero for robots at rest, still reaches out to
``brake_influence`` (1.2 m), so fast approaches are braked early. Compiled
(``_kernels.repulsion_field``, a loop over pairs; ``_twins.repulsion_field``, its pure-Python
twin, gives the same numbers without loading numba); tests check it against a numpy reference.
"""

from __future__ import annotations

import numpy as np


def repulsion(
    positions: np.ndarray,
    radii: np.ndarray,
    influence: float = 0.4,
    gain: float = 0.3,
    velocities: np.ndarray | None = None,
    damping: float = 3.0,
    max_accel: float = 30.0,
    brake_influence: float = 1.2,
    *,
    compiled: bool = True,
) -> np.ndarray:
    """Repulsive accelerations between robots: a barrier on clearance plus braking of approaches.

    For a pair with clearance c = d - R_i - R_j below rho, robot i is pushed away from j with
    k (1/c - 1/rho) / c^2 (the gradient of a barrier that grows without bound as the spheres
    touch; c is floored at 1 mm). Coincident robots have no direction and push nothing.

    Args:
        positions: (n, 3) robot positions, world frame, m.
        radii: (n,) robot radii R_i, m (a scalar broadcasts).
        influence: clearance rho where the barrier starts, m (default 0.4: the paper's d_min = 1 m
            less 2R = 0.6 m, so a valid hold at rest feels nothing).
        gain: barrier gain k, m^4/s^2.
        velocities: (n, 3) robot velocities, m/s; if given, the closing speed of each pair is
            damped, scaled by how deep the pair is inside ``brake_influence``, so fast approaches
            are braked early (None: no braking).
        damping: gain on the closing speed, 1/s.
        max_accel: bound on each robot's total repulsive acceleration, m/s^2.
        brake_influence: clearance where the braking starts, m (when it is larger than
            ``influence``; otherwise braking acts within ``influence``).
        compiled: the compiled field (numba); False: its pure-Python twin, the same numbers bit
            for bit without loading numba (for short runs, ``aerotow.sim.kernels``).

    Returns:
        acc: (n, 3) repulsive accelerations, world frame, m/s^2.
    """
    if compiled:
        from aerotow.control._kernels import braked_repulsion_field, repulsion_field
    else:
        from aerotow.control._twins import repulsion_field
    q = np.ascontiguousarray(positions, dtype=float)
    v = np.zeros_like(q) if velocities is None else np.ascontiguousarray(velocities, dtype=float)
    r = radii
    if not (
        isinstance(r, np.ndarray)
        and r.shape == (len(q),)
        and r.dtype == float
        and r.flags.c_contiguous
    ):
        r = np.ascontiguousarray(np.broadcast_to(radii, (len(q),)), dtype=float)
    use_v = velocities is not None
    if brake_influence <= influence or not use_v:
        return repulsion_field(
            q, r, float(influence), float(gain), v, use_v, float(damping), float(max_accel)
        )
    if compiled:  # the combination below in one compiled call (the same numbers, test)
        return braked_repulsion_field(
            q, r, float(influence), float(gain), v, float(brake_influence), float(damping),
            float(max_accel),
        )  # fmt: skip
    # barrier within ``influence``, damping of closing speed within ``brake_influence``
    barrier = repulsion_field(q, r, float(influence), float(gain), v, False, 0.0, np.inf)
    brake = repulsion_field(q, r, float(brake_influence), 0.0, v, True, float(damping), np.inf)
    acc = barrier + brake
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return acc * np.minimum(1.0, max_accel / np.maximum(norm, 1e-300))


def repulsion_teams(
    positions: np.ndarray,
    radii: np.ndarray,
    influence: float = 0.4,
    gain: float = 0.3,
    velocities: np.ndarray | None = None,
    damping: float = 3.0,
    max_accel: float = 30.0,
    brake_influence: float = 1.2,
) -> np.ndarray:
    """``repulsion`` of E teams at once (robots push only the robots of their own team): one
    compiled call instead of one per team, the same numbers.

    Args:
        positions: (E, n, 3) robot positions, world frame, m.
        radii: (n,) robot radii, m (a scalar broadcasts).
        influence, gain, damping, max_accel, brake_influence: as ``repulsion``.
        velocities: (E, n, 3) robot velocities, m/s (None: no braking).

    Returns:
        acc: (E, n, 3) repulsive accelerations, world frame, m/s^2.
    """
    from aerotow.control._kernels import repulsion_fields

    q = np.ascontiguousarray(positions, dtype=float)
    v = np.zeros_like(q) if velocities is None else np.ascontiguousarray(velocities, dtype=float)
    r = np.ascontiguousarray(np.broadcast_to(radii, (q.shape[1],)), dtype=float)
    use_v = velocities is not None
    if brake_influence <= influence or not use_v:
        return repulsion_fields(
            q, r, float(influence), float(gain), v, use_v, float(damping), float(max_accel)
        )
    barrier = repulsion_fields(q, r, float(influence), float(gain), v, False, 0.0, np.inf)
    brake = repulsion_fields(q, r, float(brake_influence), 0.0, v, True, float(damping), np.inf)
    acc = barrier + brake
    norm = np.linalg.norm(acc, axis=-1, keepdims=True)
    return acc * np.minimum(1.0, max_accel / np.maximum(norm, 1e-300))
