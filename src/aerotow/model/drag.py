"""Aerodynamic drag of a body: linear and quadratic, translational and rotational coefficients.

The simulator applies, per axis k (world axes for translation: the bodies stay near level; body
axes for rotation),

    F_k = -(c_lin,k + c_quad,k |v_k|) v_k,     tau_k = -(c_rot,k + c_rotquad,k |w_k|) w_k,

the linear parts as MuJoCo joint damping (integrated implicitly, inside every step), the quadratic
parts as applied forces refreshed at the motion-capture rate (they are small: c |v| dt / m < 1e-3).

Quadratic coefficients of a payload come from its shape by the cross-flow (strip) model: every
element of area dA (a plate, normal n) or of length ds and diameter d (a rod, direction t) feels
0.5 rho C_d |u_n| u_n, u_n the part of its velocity normal to it (u n n for a plate, u - (u t) t for
a rod). For a unit translation u = e_k or a unit rotation u = e_k x r this sums to

    c_k = sum 0.5 rho C_d w |u_n|^3     (w = dA or d ds),

because the drag's component along the motion is |u_n|^3 per unit of w. Air density 1.2 kg/m^3,
C_d = 1.17 for a flat plate broadside and 1.2 for a cylinder in cross flow (subcritical Reynolds
numbers, 1e3-1e5: a 2 cm rod at 0.1-5 m/s).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from aerotow.errors import fail, require_finite

#: Air density, kg/m^3 (sea level, 20 C).
AIR_DENSITY = 1.2
#: Drag coefficients: flat plate broadside, circular cylinder in cross flow.
CD_PLATE, CD_ROD = 1.17, 1.2
#: Rod diameter assumed for a frame payload's drag, m (the paper does not give it).
FRAME_ROD_DIAMETER = 0.02


def _vec3(name: str, v) -> tuple[float, float, float]:
    a = np.broadcast_to(require_finite(name, v), (3,)).astype(float)
    if np.any(a < 0):
        fail(name, a.tolist(), "drag coefficients must be non-negative")
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class Drag:
    """linear: (3,) N s/m; quadratic: (3,) N s^2/m^2 (world axes); rotational: (3,) N m s/rad;
    rotational_quadratic: (3,) N m s^2/rad^2 (body axes). All non-negative; zeros: no drag."""

    linear: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quadratic: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotational: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotational_quadratic: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for k in ("linear", "quadratic", "rotational", "rotational_quadratic"):
            object.__setattr__(self, k, _vec3(f"drag.{k}", getattr(self, k)))

    @property
    def any_quadratic(self) -> bool:
        return any(self.quadratic) or any(self.rotational_quadratic)


def strip_drag(
    elements: np.ndarray, weights: np.ndarray, axes: np.ndarray, rod: bool, cd: float
) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic drag coefficients (translational (3,), rotational (3,)) of elements by the
    cross-flow model (module docstring).

    elements: (k, 3) positions relative to the centre of mass, m; weights: (k,) dA (m^2) or
    d ds (m^2); axes: (k, 3) plate normals or rod directions (unit); rod: which of the two."""

    def coef(u: np.ndarray) -> float:
        along = np.sum(u * axes, axis=1)
        un = u - along[:, None] * axes if rod else along[:, None] * axes
        return float(np.sum(0.5 * AIR_DENSITY * cd * weights * np.linalg.norm(un, axis=1) ** 3))

    eye = np.eye(3)
    trans = np.array([coef(np.broadcast_to(e, elements.shape)) for e in eye])
    rot = np.array([coef(np.cross(e, elements)) for e in eye])
    return trans, rot


def payload_drag(payload, samples: int = 200) -> Drag:
    """Default drag of a payload from its shape (``payload.inertia_model``): rods of
    ``FRAME_ROD_DIAMETER`` along the outline for a frame, a thin plate over it otherwise; quadratic
    coefficients in body axes about the centre of mass, no linear drag (air's viscous drag at
    these Reynolds numbers is three orders below the pressure drag)."""
    from aerotow.model.payload import hull_ring

    att = payload.attachments
    if att.shape[0] < 3:
        return Drag()
    ring = hull_ring(att) - payload.com
    s = (np.arange(samples) + 0.5) / samples
    if payload.inertia_model == "frame":
        ends = np.roll(ring, -1, axis=0)
        pts, w, ax = [], [], []
        for a, b in zip(ring, ends, strict=True):
            length = float(np.linalg.norm(b - a))
            pts.append(a + s[:, None] * (b - a))
            w.append(np.full(samples, FRAME_ROD_DIAMETER * length / samples))
            ax.append(np.broadcast_to((b - a) / length, (samples, 3)))
        trans, rot = strip_drag(
            np.concatenate(pts), np.concatenate(w), np.concatenate(ax), True, CD_ROD
        )
    else:
        # triangle fan, midpoint rule on a barycentric grid of each triangle
        pts, w = [], []
        u, v = np.meshgrid(s, s)
        keep = u + v < 1.0
        u, v = u[keep], v[keep]
        a = ring[0]
        for b, c in itertools.pairwise(ring[1:]):
            area = 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
            pts.append(a + u[:, None] * (b - a) + v[:, None] * (c - a))
            w.append(np.full(len(u), area / len(u)))
        normal = np.broadcast_to(payload.normal, (sum(len(p) for p in pts), 3))
        trans, rot = strip_drag(np.concatenate(pts), np.concatenate(w), normal, False, CD_PLATE)
    return Drag(quadratic=tuple(trans), rotational_quadratic=tuple(rot))
