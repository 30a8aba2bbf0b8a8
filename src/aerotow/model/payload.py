"""Rigid payload: attachment points, mass, centre of mass and inertia, in the payload body frame.

The body frame is the user's choice; every quantity of a ``Payload`` is expressed in it (metres,
kilograms, kg m^2). The built-in paper payload uses the paper's frame B: origin at P1, x toward P2,
z normal to the attachment plane (Sect. II-B).

Uniform plate inertia
---------------------
For a flat plate of uniform areal density whose outline is the convex hull of the attachment points,
the second moment of one triangle (a, b, c) of the outline about any origin is

    S = integral x x^T dA = A/12 * (a a^T + b b^T + c c^T + s s^T),   s = a + b + c,

with A its area. Summing over a fan of triangles and scaling by m / A_total gives
C = integral x x^T dm; shifting to the centroid, C_c = C - m c c^T, and the inertia tensor about
the centre of mass is I = trace(C_c) * 1 - C_c. For a triangle about its centroid this reduces to
I = trace(C_c) 1 - C_c with C_c = m/12 * sum_k v_k v_k^T (v_k vertices relative to the centroid).
A plate satisfies I_zz = I_xx + I_yy (perpendicular axes), the edge of the triangle inequality
that physics engines accept.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from aerotow.errors import fail, require_finite

#: Relative tolerance below which attachment points count as collinear / coplanar.
GEOMETRY_RTOL = 1e-9


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


def attachment_plane(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Best-fit plane of attachment points.

    points: (n, 3), m. Returns (centroid (3,), unit normal (3,), flatness), where flatness is the
    largest distance of a point from the plane divided by the points' extent (0 for a flat set).
    The normal's sign is chosen so that it points along the body +z side (dot(normal, e_z) >= 0).
    """
    centroid = points.mean(axis=0)
    _, s, vt = np.linalg.svd(points - centroid)
    normal = vt[2] if vt.shape[0] == 3 else np.cross(vt[0], vt[1])
    if normal[2] < 0:
        normal = -normal
    extent = max(s[0], 1e-300)
    flatness = (
        float(np.max(np.abs((points - centroid) @ normal)) / extent) if len(points) > 3 else 0.0
    )
    return centroid, normal, flatness


def _plane_basis(normal: np.ndarray) -> np.ndarray:
    """(2, 3) orthonormal in-plane axes for a unit normal."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(normal, u)])


def plate_mass_properties(outline: np.ndarray, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia of a uniform flat plate bounded by the convex hull of ``outline``.

    outline: (n, 3) coplanar points, m; mass: kg. Returns (com (3,), inertia (3, 3) about com, kg m^2).
    """
    centroid, normal, _ = attachment_plane(outline)
    basis = _plane_basis(normal)
    uv = (outline - centroid) @ basis.T
    hull = ConvexHull(uv)
    ring = outline[hull.vertices]  # counter-clockwise in the plane basis
    a0 = ring[0]
    area_total = 0.0
    first = np.zeros(3)
    second = np.zeros((3, 3))
    for b, c in itertools.pairwise(ring[1:]):
        area = 0.5 * np.linalg.norm(np.cross(b - a0, c - a0))
        s = a0 + b + c
        area_total += area
        first += area * s / 3.0
        second += (
            area / 12.0 * (np.outer(a0, a0) + np.outer(b, b) + np.outer(c, c) + np.outer(s, s))
        )
    com = first / area_total
    cov = mass * (second / area_total - np.outer(com, com))
    inertia = np.trace(cov) * np.eye(3) - cov
    return com, inertia


@dataclass(frozen=True)
class Payload:
    """A rigid payload.

    attachments: (n, 3) cable attachment points P_i in the body frame, m.
    mass: kg. com: (3,) centre of mass C in the body frame, m.
    inertia: (3, 3) inertia tensor about C in body axes, kg m^2.
    """

    attachments: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    name: str = "payload"
    _normal: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        att = require_finite("payload.attachments", self.attachments)
        if att.ndim != 2 or att.shape[1] != 3:
            fail("payload.attachments", att, "must be a list of [x, y, z] points")
        if att.shape[0] < 2:
            fail("payload.attachments", att, "needs at least 2 attachment points")
        mass = float(require_finite("payload.mass", self.mass))
        if mass <= 0:
            fail("payload.mass", mass, "must be positive (kg)")
        com = require_finite("payload.com", self.com)
        if com.shape != (3,):
            fail("payload.com", com, "must be one [x, y, z] point")
        inertia = require_finite("payload.inertia", self.inertia)
        if inertia.shape != (3, 3):
            fail("payload.inertia", inertia, "must be a 3 x 3 matrix")
        if not np.allclose(inertia, inertia.T, rtol=1e-9, atol=1e-12):
            fail("payload.inertia", inertia, "must be symmetric")
        eig = np.linalg.eigvalsh(inertia)
        if eig[0] <= 0:
            fail("payload.inertia", eig, "principal moments must be positive")
        if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
            fail(
                "payload.inertia", eig, "principal moments break the triangle inequality A + B >= C"
            )
        extent = np.ptp(att, axis=0).max()
        centered = att - att.mean(axis=0)
        sv = np.linalg.svd(centered, compute_uv=False)
        if att.shape[0] >= 3 and sv[1] <= GEOMETRY_RTOL * max(sv[0], 1e-300):
            fail("payload.attachments", att, "points are collinear; they must span a plane")
        if extent <= 0:
            fail("payload.attachments", att, "points coincide")
        _, normal, flatness = attachment_plane(att)
        if att.shape[0] >= 3 and flatness <= 1e-9:
            self._check_com_inside(att, com, normal)
        object.__setattr__(self, "attachments", _frozen(att))
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "com", _frozen(com))
        object.__setattr__(self, "inertia", _frozen(inertia))
        object.__setattr__(self, "_normal", _frozen(normal))

    @staticmethod
    def _check_com_inside(att: np.ndarray, com: np.ndarray, normal: np.ndarray) -> None:
        # With the payload level (plane normal vertical) only the vertical cable force components
        # carry moment about C, so positive tensions need C's projection strictly inside the hull.
        basis = _plane_basis(normal)
        uv = (att - att.mean(axis=0)) @ basis.T
        c = (com - att.mean(axis=0)) @ basis.T
        try:
            hull = ConvexHull(uv)
        except QhullError:
            fail("payload.attachments", att, "points do not enclose an area")
        scale = np.ptp(uv, axis=0).max()
        # hull.equations: a . x + b <= 0 inside; margin > 0 means strictly inside.
        margin = -(hull.equations[:, :2] @ c + hull.equations[:, 2]).max()
        if margin <= 1e-9 * scale:
            fail(
                "payload.com",
                com,
                "centre of mass is not strictly inside the attachment polygon; "
                "no set of positive cable tensions can hold the payload level",
            )

    @property
    def n(self) -> int:
        """Number of attachment points."""
        return int(self.attachments.shape[0])

    @property
    def normal(self) -> np.ndarray:
        """(3,) unit normal of the attachment plane in the body frame, on the body +z side."""
        return self._normal

    @classmethod
    def plate(
        cls,
        attachments: np.ndarray,
        mass: float,
        com: np.ndarray | None = None,
        name: str = "plate",
    ) -> Payload:
        """A uniform flat plate whose outline is the convex hull of coplanar ``attachments``.

        com defaults to the plate's area centroid; the inertia is always the uniform plate's about
        the given com (parallel-axis shift when com is moved).
        """
        att = require_finite("payload.attachments", attachments)
        if att.ndim != 2 or att.shape[1] != 3 or att.shape[0] < 3:
            fail("payload.attachments", att, "a plate needs at least 3 [x, y, z] points")
        mass_f = float(require_finite("payload.mass", mass))
        if mass_f <= 0:
            fail("payload.mass", mass_f, "must be positive (kg)")
        sv = np.linalg.svd(att - att.mean(axis=0), compute_uv=False)
        if sv[1] <= GEOMETRY_RTOL * max(sv[0], 1e-300):
            fail("payload.attachments", att, "points are collinear; they must span a plane")
        _, _, flatness = attachment_plane(att)
        if flatness > 1e-9:
            fail(
                "payload.attachments",
                att,
                "points are not coplanar, so they cannot outline a plate",
            )
        c0, inertia0 = plate_mass_properties(att, mass_f)
        if com is None:
            return cls(att, mass_f, c0, inertia0, name)
        c = require_finite("payload.com", com)
        d = c - c0
        # Parallel-axis theorem: inertia about the moved point (the plate itself is unchanged).
        inertia = inertia0 + mass_f * (d @ d * np.eye(3) - np.outer(d, d))
        return cls(att, mass_f, c, inertia, name)


#: Attachment points of the paper's payload (Sect. IV-C, Fig. 5), paper frame B, m.
PAPER_ATTACHMENTS = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, 0.87, 0.0))
PAPER_MASS = 0.25


def paper_payload() -> Payload:
    """The paper's triangular payload: m = 0.25 kg, P = (0,0,0), (1,0,0), (0.5,0.87,0) m, uniform plate."""
    return Payload.plate(np.array(PAPER_ATTACHMENTS), PAPER_MASS, name="paper-triangle")


def regular_polygon_payload(n: int, circumradius: float, mass: float) -> Payload:
    """A uniform regular n-gon plate centred at the origin with one vertex on +x, attachments at its vertices."""
    if n < 3:
        fail("n", n, "a polygon needs at least 3 vertices")
    ang = 2 * np.pi * np.arange(n) / n
    att = np.stack([circumradius * np.cos(ang), circumradius * np.sin(ang), np.zeros(n)], axis=1)
    return Payload.plate(att, mass, name=f"{n}-gon")
