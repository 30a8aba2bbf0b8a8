"""Obstacles and the room as MuJoCo geometry, their contact gate, and clearances.

Obstacles are axis-aligned boxes (scenario ``obstacles``: center, size, m); a ``room`` adds its
four walls and the ceiling as boxes 0.2 m thick outside it (the floor is the ground plane). Each
robot gets a sphere of its radius and the payload a plate (its attachment polygon as a 1 cm prism),
both contact-only (no mass), paired explicitly with every box, like the ground pairs in
``aerotow.sim.mjcf``. Cables are tendons and pass through boxes: their clearance is computed from
the log instead (``flight_clearance``).

Contact work against boxes is skipped while no robot sphere or the plate can come within 0.1 m of
a box before the next motion-capture sample (``ObstacleGate``), as the ground contact is.

Distances (m) are exact Euclidean distances between convex pieces: point-box in closed form,
segment-box by golden-section search (the distance is convex along the segment), triangle-box
over the feature pairs where the closest points can lie.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aerotow.model.team import Team
from aerotow.sim.index import ContactKind

WALL = 0.2


@dataclass(frozen=True)
class Boxes:
    """lo, hi: (k, 3) corners, m; names: (k,) geom names (obstacle{j} or wall_{side})."""

    lo: np.ndarray
    hi: np.ndarray
    names: tuple[str, ...]


def scenario_boxes(obstacles: list, room: object | None) -> Boxes:
    """Boxes of a scenario's ``obstacles`` (objects with center, size) and ``room`` (min, max, or
    None): obstacles first, then the walls and the ceiling."""
    lo, hi, names = [], [], []
    for j, o in enumerate(obstacles):
        c, s = np.asarray(o.center, float), np.asarray(o.size, float)
        lo.append(c - s / 2)
        hi.append(c + s / 2)
        names.append(f"obstacle{j}")
    if room is not None:
        a, b = np.asarray(room.min, float), np.asarray(room.max, float)
        big = 1.0
        for k, side in ((0, "x"), (1, "y")):
            for sign, edge in ((-1, a), (1, b)):
                blo, bhi = a - big, b + big
                blo[2], bhi[2] = a[2], b[2] + WALL
                if sign < 0:
                    blo[k], bhi[k] = edge[k] - WALL, edge[k]
                else:
                    blo[k], bhi[k] = edge[k], edge[k] + WALL
                lo.append(blo)
                hi.append(bhi)
                names.append(f"wall_{'-' if sign < 0 else '+'}{side}")
        clo, chi = a - big, b + big
        clo[2], chi[2] = b[2], b[2] + WALL
        lo.append(clo)
        hi.append(chi)
        names.append("ceiling")
    return Boxes(np.array(lo).reshape(-1, 3), np.array(hi).reshape(-1, 3), tuple(names))


def _f(v) -> str:
    return " ".join(f"{x:.12g}" for x in np.atleast_1d(v))


@dataclass(frozen=True)
class ObstacleMjcf:
    """MJCF lines: asset, inside the payload body, inside robot i's body, worldbody, contact; and
    the contact kind of the geoms named (``aerotow.sim.index.ContactKind``)."""

    asset: list[str]
    payload: list[str]
    robot: list[list[str]]
    world: list[str]
    contact: list[str]
    kinds: dict[str, ContactKind] = field(default_factory=dict)


def obstacle_mjcf(team: Team, boxes: Boxes, robots_fixed: bool) -> ObstacleMjcf:
    """The geometry and contact pairs for ``boxes`` (empty lists when there are none)."""
    n = team.n
    if len(boxes.lo) == 0:
        return ObstacleMjcf([], [], [[] for _ in range(n)], [], [])
    # boxes are counted apart; the plate is the payload's; the robots' spheres are not counted
    kinds = {"payload_plate": ContactKind.PAYLOAD} | dict.fromkeys(
        boxes.names, ContactKind.OBSTACLE
    )
    p = team.payload
    a = p.attachments - p.com
    normal = p.normal / np.linalg.norm(p.normal)
    verts = np.concatenate([a + 0.005 * normal, a - 0.005 * normal])
    asset = [f'    <mesh name="payload_plate" vertex="{_f(verts.ravel())}"/>']
    payload = [
        '      <geom name="payload_plate" type="mesh" mesh="payload_plate" mass="0" '
        'contype="0" conaffinity="0" rgba="0.8 0.6 0.2 0.3"/>'
    ]
    robot = [
        []
        if robots_fixed
        else [
            f'      <geom name="robot{i}_hull" type="sphere" size="{team.radii[i]:.12g}" mass="0" '
            'contype="0" conaffinity="0" rgba="0.2 0.4 0.8 0.15"/>'
        ]
        for i in range(n)
    ]
    world, contact = [], []
    for j, name in enumerate(boxes.names):
        c, h = (boxes.lo[j] + boxes.hi[j]) / 2, (boxes.hi[j] - boxes.lo[j]) / 2
        world.append(
            f'    <geom name="{name}" type="box" pos="{_f(c)}" size="{_f(h)}" contype="0" '
            'conaffinity="0" rgba="0.5 0.5 0.5 0.4"/>'
        )
        contact.append(f'    <pair geom1="{name}" geom2="payload_plate"/>')
        for i in range(n):
            contact.append(f'    <pair geom1="{name}" geom2="payload_foot{i}"/>')
            if not robots_fixed:
                contact.append(f'    <pair geom1="{name}" geom2="robot{i}_hull"/>')
    return ObstacleMjcf(asset, payload, robot, world, contact, kinds)


class ObstacleGate:
    """Decides at each motion-capture sample whether contact against a box is possible before
    the next one (robot spheres and the plate's bounding sphere, 0.1 m margin)."""

    def __init__(self, model, boxes: Boxes):
        import mujoco

        self.lo, self.hi = boxes.lo, boxes.hi
        names = ["payload_plate"] + [
            model.geom(i).name for i in range(model.ngeom) if model.geom(i).name.endswith("_hull")
        ]
        self.ids = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, s) for s in names])
        self.rb = model.geom_rbound[self.ids]
        box_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, s) for s in boxes.names]
        self.box_ids = np.array(box_ids)

    def near(self, geom_xpos: np.ndarray, speed: float, period: float) -> bool:
        d = point_box_distance(geom_xpos[self.ids], self.lo, self.hi) - self.rb[:, None]
        return bool(d.min() < speed * period + 0.1)

    def touching(self, data) -> bool:
        """True when a contact involves a box geom."""
        if data.ncon == 0:
            return False
        g = data.contact.geom[: data.ncon]
        return bool(np.isin(g, self.box_ids).any())


def point_box_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """p: (..., 3); lo, hi: (k, 3). Returns (..., k) Euclidean distances, m."""
    p = np.asarray(p)[..., None, :]
    d = np.maximum(np.maximum(lo - p, 0.0), p - hi)
    return np.linalg.norm(d, axis=-1)


def _golden(f, shape, iterations: int = 45) -> np.ndarray:
    """Minimum over t in [0, 1] of a convex f(t), elementwise on arrays of ``shape``."""
    a, b = np.zeros(shape), np.ones(shape)
    g = (np.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iterations):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        c, d = b - g * (b - a), a + g * (b - a)
        fc, fd = f(c), f(d)
    return np.minimum(np.minimum(f(np.zeros(shape)), f(np.ones(shape))), np.minimum(fc, fd))


def segment_box_distance(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Segments p -> q (..., 3) against boxes (k, 3). Returns (..., k), m."""
    p, q = np.asarray(p)[..., None, :], np.asarray(q)[..., None, :]
    shape = np.broadcast_shapes(p.shape[:-1], lo.shape[:-1])

    def f(t):
        x = p + t[..., None] * (q - p)
        return np.linalg.norm(np.maximum(np.maximum(lo - x, 0.0), x - hi), axis=-1)

    return _golden(f, shape)


def point_triangle_distance(x: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """x: (..., 3); tri: (..., 3, 3) broadcastable. Returns (...), m."""
    a, b, c = tri[..., 0, :], tri[..., 1, :], tri[..., 2, :]
    n = np.cross(b - a, c - a)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    h = np.einsum("...i,...i->...", x - a, n)
    y = x - h[..., None] * n
    s1 = np.einsum("...i,...i->...", np.cross(b - a, y - a), n)
    s2 = np.einsum("...i,...i->...", np.cross(c - b, y - b), n)
    s3 = np.einsum("...i,...i->...", np.cross(a - c, y - c), n)
    inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))

    def seg(u, v):
        t = np.clip(np.einsum("...i,...i->...", x - u, v - u) / np.sum((v - u) ** 2, -1), 0, 1)
        return np.linalg.norm(x - (u + t[..., None] * (v - u)), axis=-1)

    edge = np.minimum(np.minimum(seg(a, b), seg(b, c)), seg(c, a))
    return np.where(inside, np.abs(h), edge)


def _box_corners_edges(lo: np.ndarray, hi: np.ndarray):
    """(k, 8, 3) corners and (k, 12, 2, 3) edges of boxes lo, hi (k, 3)."""
    bits = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])
    corners = np.where(bits[None].astype(bool), hi[:, None], lo[:, None])
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    edges = np.stack([corners[:, [i, j]] for i, j in pairs], axis=1)
    return corners, edges


def triangle_box_distance(
    tri: np.ndarray, lo: np.ndarray, hi: np.ndarray, far_m: float = 0.5
) -> np.ndarray:
    """tri: (N, 3, 3) world vertices; boxes lo, hi (k, 3). Returns (N, k), m: the smallest of the
    triangle's edges against the box and the box's corners and edges against the triangle (0 when
    they intersect: then an edge of one crosses the other). Triangles farther than far_m from
    every box get a lower bound of their distance instead (at least far_m)."""
    N, k = len(tri), len(lo)
    # far pieces: a lower bound (centroid distance minus circumradius) where it exceeds far_m
    ctr = tri.mean(axis=1)
    rad = np.linalg.norm(tri - ctr[:, None], axis=2).max(axis=1)
    lb = point_box_distance(ctr, lo, hi) - rad[:, None]
    near = (lb < far_m).any(axis=1)
    if not near.all():
        res = np.maximum(lb, 0.0)
        if near.any():
            res[near] = triangle_box_distance(tri[near], lo, hi, np.inf)
        return res
    out = np.full((N, k), np.inf)
    for i in range(3):
        out = np.minimum(out, segment_box_distance(tri[:, i], tri[:, (i + 1) % 3], lo, hi))
    corners, edges = _box_corners_edges(lo, hi)
    T = tri[:, None, None]  # (N, 1, 1, 3, 3)
    out = np.minimum(out, point_triangle_distance(corners[None], T).min(axis=-1))
    u, v = edges[None, :, :, 0], edges[None, :, :, 1]  # (1, k, 12, 3)

    def f(t):
        return point_triangle_distance(u + t[..., None] * (v - u), T)

    return np.minimum(out, _golden(f, (N, k, 12)).min(axis=-1))


def flight_clearance(
    team: Team, boxes: Boxes, robots: np.ndarray, position: np.ndarray, quat: np.ndarray
) -> dict:
    """Clearances over a flight log. robots: (k, n, 3) m; position: (k, 3) m; quat: (k, 4) w x y z.
    Returns the smallest distance of any robot sphere, cable and the plate (the attachment
    triangle; for n > 3 the fan of triangles from the first point) from the boxes, m."""
    from aerotow.model.pose import rotation_from_quaternion

    R = rotation_from_quaternion(quat)
    att = position[:, None] + np.einsum(
        "kij,nj->kni", R, team.payload.attachments - team.payload.com
    )
    rob = point_box_distance(robots, boxes.lo, boxes.hi) - team.radii[None, :, None]
    cab = segment_box_distance(robots, att, boxes.lo, boxes.hi)
    n = team.n
    plate = np.min(
        [triangle_box_distance(att[:, [0, j, j + 1]], boxes.lo, boxes.hi) for j in range(1, n - 1)],
        axis=0,
    )
    return {
        "robots_m": float(rob.min()),
        "cables_m": float(cab.min()),
        "plate_m": float(plate.min()),
        "min_clearance_m": float(min(rob.min(), cab.min(), plate.min())),
    }
