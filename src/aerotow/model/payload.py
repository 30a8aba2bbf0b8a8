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

Frame inertia
-------------
The paper's payload is "a rigid frame" (Sect. IV-C): uniform rods along the edges of the outline,
of equal linear density (mass in proportion to length). A rod from a to b of mass m_r has

    C_rod = integral x x^T dm = m_r ((a a^T + b b^T) / 3 + (a b^T + b a^T) / 6),

and the frame's inertia follows as for the plate, I = trace(C_c) 1 - C_c. For an equilateral
triangle of side L about its centroid, I_zz = m L^2 / 6 (twice the plate's m L^2 / 12), so the
frame's yaw mode is slower by about sqrt(2).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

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


def convex_hull_2d(uv: np.ndarray) -> np.ndarray:
    """Indices of the vertices of the convex hull of points ``uv`` (n, 2), counter-clockwise,
    starting from the lowest index. Points on an edge (within 1e-12 of the points' extent) are
    not vertices. Raises ValueError when the points do not enclose an area.

    Andrew's monotone chain: sort by (u, v), then keep left turns going along the lower chain and
    back along the upper one; n is small here (attachment points), so plain Python is enough."""
    uv = np.asarray(uv, dtype=float)
    scale = float(np.ptp(uv, axis=0).max()) if len(uv) else 0.0
    tol = 1e-12 * scale * scale
    order = sorted(range(len(uv)), key=lambda k: (uv[k, 0], uv[k, 1]))

    def turn(o: int, a: int, b: int) -> float:
        return float(
            (uv[a, 0] - uv[o, 0]) * (uv[b, 1] - uv[o, 1])
            - (uv[a, 1] - uv[o, 1]) * (uv[b, 0] - uv[o, 0])
        )

    def chain(ids: list[int]) -> list[int]:
        out: list[int] = []
        for k in ids:
            while len(out) >= 2 and turn(out[-2], out[-1], k) <= tol:
                out.pop()
            out.append(k)
        return out[:-1]

    ring = chain(order) + chain(order[::-1])
    if scale == 0.0 or len(ring) < 3:
        raise ValueError("the points do not enclose an area")
    start = ring.index(min(ring))
    return np.array(ring[start:] + ring[:start])


def hull_indices(outline: np.ndarray) -> np.ndarray:
    """Indices of the points of coplanar ``outline`` (n, 3) on its convex hull, counter-clockwise
    about the plane's normal (:func:`attachment_plane`), starting from the lowest index."""
    centroid, normal, _ = attachment_plane(outline)
    return convex_hull_2d((outline - centroid) @ _plane_basis(normal).T)


def plate_mass_properties(outline: np.ndarray, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia of a uniform flat plate bounded by the convex hull of ``outline``.

    outline: (n, 3) coplanar points, m; mass: kg. Returns (com (3,), inertia (3, 3) about com, kg m^2).
    """
    ring = outline[hull_indices(outline)]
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


def frame_mass_properties(outline: np.ndarray, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass and inertia of a frame of uniform rods along the convex hull of ``outline``.

    outline: (n, 3) coplanar points, m; mass: kg (shared by the rods in proportion to their
    length). Returns (com (3,), inertia (3, 3) about com, kg m^2).
    """
    ring = hull_ring(outline)
    ends = np.roll(ring, -1, axis=0)
    lengths = np.linalg.norm(ends - ring, axis=1)
    rod_mass = mass * lengths / lengths.sum()
    com = (rod_mass[:, None] * 0.5 * (ring + ends)).sum(axis=0) / mass
    second = np.zeros((3, 3))
    for m_r, a, b in zip(rod_mass, ring, ends, strict=True):
        second += m_r * (
            (np.outer(a, a) + np.outer(b, b)) / 3 + (np.outer(a, b) + np.outer(b, a)) / 6
        )
    cov = second - mass * np.outer(com, com)
    return com, np.trace(cov) * np.eye(3) - cov


def hull_ring(outline: np.ndarray) -> np.ndarray:
    """(k, 3) the vertices of the convex hull of coplanar ``outline`` (n, 3), in order around it."""
    return outline[hull_indices(outline)]


#: How a payload's inertia was obtained: a uniform plate, a frame of rods, or given explicitly.
INERTIA_MODELS = ("plate", "frame", "given")


@dataclass(frozen=True)
class Payload:
    """A rigid payload: attachment points, mass, centre of mass and inertia in its body frame.

    Validated on construction, so every ``Payload`` in the library is physical: the arrays are
    stored as read-only float copies. Build one from an outline with ``plate`` or
    ``frame`` (they compute the inertia), or give the inertia explicitly.

    Attributes:
        attachments: (n, 3) cable attachment points P_i in the body frame, m (n >= 2; at least
            three must span a plane when n >= 3).
        mass: payload mass, kg (> 0).
        com: (3,) centre of mass C in the body frame, m. For a flat set of attachment points its
            projection must lie strictly inside their polygon (otherwise no positive tensions
            hold the payload level).
        inertia: (3, 3) inertia tensor about C in body axes, kg m^2: symmetric, positive definite,
            principal moments obeying the triangle inequality A + B >= C (MuJoCo refuses others).
        name: a label for reports and files.
        inertia_model: the body's shape, "plate" or "frame" ("given": not said; treated as a
            plate), from which ``plate``/``frame`` compute the inertia (an explicit inertia
            overrides it); the simulator gives a plate a thin slab as contact geometry and a frame
            rods along its edges, and the default drag follows the shape.

    Raises:
        AerotowError: an attribute is not finite, has the wrong shape, or is unphysical (mass
            <= 0, inertia not symmetric positive definite or breaking the triangle inequality,
            collinear or coincident attachments, com outside the attachment polygon, unknown
            ``inertia_model``); the message names the field (``payload.mass`` ...).
    """

    attachments: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    name: str = "payload"
    inertia_model: str = "given"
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
        if self.inertia_model not in INERTIA_MODELS:
            fail("payload.inertia_model", self.inertia_model, "must be plate or frame")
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
            ring = uv[convex_hull_2d(uv)]
        except ValueError:
            fail("payload.attachments", att, "points do not enclose an area")
        scale = np.ptp(uv, axis=0).max()
        # distance of c from each edge, positive on the inner (left) side of the counter-clockwise
        # ring; margin > 0 means strictly inside.
        edge = np.roll(ring, -1, axis=0) - ring
        rel = c - ring
        margin = ((edge[:, 0] * rel[:, 1] - edge[:, 1] * rel[:, 0]) / np.hypot(*edge.T)).min()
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

        The inertia is always the uniform plate's, about the given com (a parallel-axis shift when
        com is moved away from the centroid: the body is unchanged, only the reference point).

        Args:
            attachments: (n, 3) coplanar attachment points in the body frame, n >= 3, m.
            mass: plate mass, kg.
            com: (3,) centre of mass, m; default: the plate's area centroid.
            name: a label for reports and files.

        Returns:
            The payload, with ``inertia_model="plate"``.

        Raises:
            AerotowError: fewer than 3 points, collinear or non-coplanar points, mass <= 0, or a
                com the constructor refuses.
        """
        return cls.from_outline(attachments, mass, "plate", com, name)

    @classmethod
    def frame(
        cls,
        attachments: np.ndarray,
        mass: float,
        com: np.ndarray | None = None,
        name: str = "frame",
    ) -> Payload:
        """A frame of uniform rods along the edges of the convex hull of coplanar ``attachments``.

        The paper's payload is such a "rigid frame" (Sect. IV-C); the rods share the mass in
        proportion to their length. com and inertia as for ``plate``.

        Args:
            attachments: (n, 3) coplanar attachment points in the body frame, n >= 3, m.
            mass: frame mass, kg.
            com: (3,) centre of mass, m; default: the frame's centroid (of the rods' mass).
            name: a label for reports and files.

        Returns:
            The payload, with ``inertia_model="frame"``.

        Raises:
            AerotowError: as for ``plate``.
        """
        return cls.from_outline(attachments, mass, "frame", com, name)

    @classmethod
    def from_outline(
        cls,
        attachments: np.ndarray,
        mass: float,
        model: str,
        com: np.ndarray | None = None,
        name: str = "payload",
    ) -> Payload:
        """A plate or frame on the outline of coplanar ``attachments``.

        Args:
            attachments: (n, 3) coplanar attachment points in the body frame, n >= 3, m.
            mass: payload mass, kg.
            model: "plate" (uniform slab) or "frame" (uniform rods along the hull's edges).
            com: (3,) centre of mass, m; default: the shape's centroid.
            name: a label for reports and files.

        Returns:
            The payload, its inertia computed for ``model`` about ``com``.

        Raises:
            AerotowError: ``model`` is neither "plate" nor "frame", fewer than 3 points, collinear
                or non-coplanar points, mass <= 0, or a com the constructor refuses.
        """
        if model not in ("plate", "frame"):
            fail("payload.inertia_model", model, "must be plate or frame")
        att = require_finite("payload.attachments", attachments)
        if att.ndim != 2 or att.shape[1] != 3 or att.shape[0] < 3:
            fail("payload.attachments", att, f"a {model} needs at least 3 [x, y, z] points")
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
                f"points are not coplanar, so they cannot outline a {model}",
            )
        props = plate_mass_properties if model == "plate" else frame_mass_properties
        c0, inertia0 = props(att, mass_f)
        if com is None:
            return cls(att, mass_f, c0, inertia0, name, model)
        c = require_finite("payload.com", com)
        d = c - c0
        # Parallel-axis theorem: inertia about the moved point (the body itself is unchanged).
        inertia = inertia0 + mass_f * (d @ d * np.eye(3) - np.outer(d, d))
        return cls(att, mass_f, c, inertia, name, model)


#: Attachment points of the paper's payload (Sect. IV-C, Fig. 5), paper frame B, m.
PAPER_ATTACHMENTS = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.5, 0.87, 0.0))
PAPER_MASS = 0.25


def paper_payload(inertia_model: str = "plate") -> Payload:
    """The paper's triangular payload (Sect. IV-C, Fig. 5) in the paper's frame B.

    m = 0.25 kg, P = (0, 0, 0), (1, 0, 0), (0.5, 0.87, 0) m, com at the shape's centroid (the
    plate's area centroid (0.5, 0.29, 0) m; the frame's rods' centre of mass, 0.3 mm higher in y).

    Args:
        inertia_model: "plate" (default: a uniform plate, the statics' reference numbers) or
            "frame" (the paper's "rigid frame": uniform rods along the three edges; the simulated
            experiments).

    Returns:
        The payload, named "paper-triangle".

    Raises:
        AerotowError: ``inertia_model`` is neither "plate" nor "frame".
    """
    return Payload.from_outline(
        np.array(PAPER_ATTACHMENTS), PAPER_MASS, inertia_model, name="paper-triangle"
    )


def regular_polygon_payload(n: int, circumradius: float, mass: float) -> Payload:
    """A uniform regular n-gon plate centred at the origin, attachments at its vertices.

    The vertices lie in the body plane z = 0, the first on +x, counter-clockwise; a quick way to
    build n-robot teams for sweeps over n.

    Args:
        n: number of vertices (= attachment points = robots), >= 3.
        circumradius: distance of each vertex from the centre, m.
        mass: plate mass, kg.

    Returns:
        The payload, named "{n}-gon", with ``inertia_model="plate"``.

    Raises:
        AerotowError: n < 3, or a circumradius or mass the constructor refuses.
    """
    if n < 3:
        fail("n", n, "a polygon needs at least 3 vertices")
    ang = 2 * np.pi * np.arange(n) / n
    att = np.stack([circumradius * np.cos(ang), circumradius * np.sin(ang), np.zeros(n)], axis=1)
    return Payload.plate(att, mass, name=f"{n}-gon")
