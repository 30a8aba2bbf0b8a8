"""Validity of planning states for any team (n >= 3): payload pose x free force coordinates.

A state is s = (x, y, z, roll, pitch, yaw, z_1 .. z_{3n-6}) in R^{3n} (m, rad, units of m g): the
payload pose and the free coordinates of the cable forces (``aerotow.statics.nullspace``): the
forces f = A^+ w + m g N z balance the payload's wrench w for every z; tensions are their
magnitudes, cables their directions, robots one cable length along them. One code path serves
every n; for n = 3 the paper's normalized coordinates are a chart of the same set
(``aerotow.statics.nullspace.free_from_normalized``). A state is valid when

- every cable leaves on the robots' side of the attachment plane (the paper's (a));
- lambda_min < lambda_i <= lambda_max (c), and each robot's thrust |m_r g e3 + f_i| (its weight
  and the pull of its cable) is at most the vehicle's f_max;
- the robots are more than d_min apart (d);
- every robot's sphere (radius + clearance) and every attachment point (clearance) is inside the
  room, and no robot sphere, cable segment or triangle of the payload polygon (a fan of its
  convex hull) comes within the clearance of an obstacle box (cables and plate against the box
  grown by the clearance along each axis, exact slab and separating-axis tests: conservative by
  at most sqrt(3) near a box's corners);
- the all-taut rest is stable (b): the Lagrangian Hessian of ``aerotow.statics.hessian`` reduced
  to the tangent space of the taut cables is positive definite; for n >= 6 cables of rank 6 the
  rest is rigid.

``ForceChecker.codes`` runs the compiled kernel (``aerotow.plan._forces_kernel``) on a batch,
optionally with a body wrench per state (timed samples of a moving payload); ``edge`` checks a
straight edge at 1 cm, 0.01 rad and 0.01 / (n l) units of m g (a robot moves about n l per unit)
in one call. ``reference_codes`` is a numpy route through the statics modules, for the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aerotow._aot import Bound, Lazy
from aerotow.model.pose import rotation_from_euler
from aerotow.model.team import Team
from aerotow.plan import codes as vc
from aerotow.plan.mission import Mission, Scene
from aerotow.plan.validator import edge_steps
from aerotow.statics.nullspace import ForceMap, configuration, force_map

# the kernels, compiled ahead of time where built (aerotow._aot: no numba in the process)
FORCES_KERNEL = "aerotow.plan._forces_kernel"
fk = Lazy(FORCES_KERNEL)

REASONS = {
    vc.BELOW: "a cable leaves below the attachment plane (a robot under the payload's plane)",
    vc.SLACK: "a cable tension is not above lambda_min (a cable would go slack)",
    vc.OVERLOAD: "a cable tension exceeds lambda_max",
    vc.THRUST: "a robot would need more thrust than f_max (its weight plus its cable's pull)",
    vc.SEPARATION: "two robots are closer than the minimum separation",
    vc.UNSTABLE: "the all-taut rest is not stable (reduced Hessian not positive definite)",
    vc.ROOM: "a robot, cable or the payload leaves the room (walls, floor or ceiling, with clearance)",
    vc.OBST_ROBOT: "a robot comes within the clearance of an obstacle",
    vc.OBST_CABLE: "a cable comes within the clearance of an obstacle",
    vc.OBST_PLATE: "the payload plate comes within the clearance of an obstacle",
}
NAMES = {
    vc.OK: "valid",
    vc.BELOW: "below_plane",
    vc.SLACK: "tension_min",
    vc.OVERLOAD: "tension_max",
    vc.THRUST: "thrust",
    vc.SEPARATION: "separation",
    vc.UNSTABLE: "stability",
    vc.ROOM: "room",
    vc.OBST_ROBOT: "obstacle_robot",
    vc.OBST_CABLE: "obstacle_cable",
    vc.OBST_PLATE: "obstacle_plate",
}

POSITION_RESOLUTION_M = 0.01
ANGLE_RESOLUTION_RAD = 0.01
EMPTY_WRENCH = np.zeros((0, 6))


def plate_triangles(team: Team) -> np.ndarray:
    """(n_hull - 2, 3) attachment indices: a fan over the convex hull of the attachment points
    (the payload polygon)."""
    from aerotow.model.payload import hull_indices

    h = np.asarray(hull_indices(team.payload.attachments), dtype=np.int64)
    return np.array([[h[0], h[k], h[k + 1]] for k in range(1, len(h) - 1)], dtype=np.int64)


def vehicle_f_max() -> float:
    """The default vehicle's thrust limit f_max, N (``aerotow/data/hummingbird.yaml``)."""
    from aerotow.vehicle.params import load_quadrotor

    return float(load_quadrotor().f_max)


@dataclass(frozen=True)
class ForceChecker:
    """Packed constants of the kernel for one team and mission (immutable)."""

    team: Team
    scene: Scene
    fm: ForceMap
    lambda_min: float
    lambda_max: float
    d_min: float
    radius: float
    clearance: float
    f_max: float
    consts: tuple
    resolution: np.ndarray  # (3n,) state units per check step

    @property
    def dim(self) -> int:
        """State dimension 6 + (3n - 6) = 3n."""
        return 6 + self.fm.dim

    @classmethod
    def of(cls, team: Team, mission: Mission, margin_m: float = 0.0) -> ForceChecker:
        """The mission's checker; ``margin_m`` is added to the clearance (room for tracking
        error: the plan keeps clearance_m + margin_m, the flight must keep clearance_m)."""
        lim = mission.limits
        f_max = mission.robot_limits.f_max
        return cls.build(
            team,
            Scene.of(mission),
            lim.lambda_min_n,
            lim.lambda_max_frac * team.weight,
            lim.min_separation_m,
            lim.clearance_m + margin_m,
            vehicle_f_max() if f_max is None else float(f_max),
        )

    @classmethod
    def build(
        cls,
        team: Team,
        scene: Scene,
        lambda_min: float,
        lambda_max: float,
        d_min: float,
        clearance: float,
        f_max: float = math.inf,
    ) -> ForceChecker:
        fm = force_map(team)
        Ls = max(float(np.linalg.norm(fm.arms, axis=1).max()), 1e-3)
        lmax_c = float(team.cable_lengths.max())
        radius = float(team.radii.max())
        lim = np.array(
            [
                team.weight,
                lambda_min,
                lambda_max,
                d_min,
                radius,
                clearance,
                1e-9 * team.weight * Ls,
                min(f_max, 1e300),
                1e-9 * lmax_c**2 * max(1.0, Ls) ** 2,
            ]
        )
        mrg = np.array([r.mass * team.gravity for r in team.robots])
        consts = (
            np.ascontiguousarray(fm.pinv),
            np.ascontiguousarray(fm.null),
            np.ascontiguousarray(fm.arms),
            np.ascontiguousarray(team.payload.normal, dtype=float),
            np.ascontiguousarray(team.cable_lengths, dtype=float),
            mrg,
            plate_triangles(team),
            lim,
            np.ascontiguousarray(scene.room, dtype=float),
            np.ascontiguousarray(scene.boxes, dtype=float).reshape(-1, 2, 3),
        )
        res = np.array(
            [POSITION_RESOLUTION_M] * 3
            + [ANGLE_RESOLUTION_RAD] * 3
            + [0.01 / (lmax_c * team.n)] * fm.dim
        )
        return cls(
            team, scene, fm, lambda_min, lambda_max, d_min, radius, clearance, f_max, consts, res
        )

    def codes(self, states: np.ndarray, wrenches: np.ndarray | None = None) -> np.ndarray:
        """states: (N, 3n); wrenches: (N, 6) body wrenches (N, N m) the cables supply (default:
        the static ones). Returns (N,) int codes (0 valid; see ``REASONS``). Batches of more than
        2^18 states run on numba's threads."""
        S = np.ascontiguousarray(np.asarray(states, dtype=float).reshape(-1, self.dim))
        W = EMPTY_WRENCH if wrenches is None else np.ascontiguousarray(wrenches, dtype=float)
        if len(S) > 1 << 18:
            return fk.states_codes_parallel(S, W, *self.consts)
        return self._bound("states_codes")(S, W)

    def valid(self, states: np.ndarray) -> np.ndarray:
        return self.codes(states) == vc.OK

    def steps(self, s1: np.ndarray, s2: np.ndarray) -> int:
        """Number of check intervals along s1 -> s2 at the resolution."""
        return edge_steps(s1, s2, self.resolution)

    def edge(self, s1: np.ndarray, s2: np.ndarray, refine: int = 1) -> tuple[int, int]:
        """(code, index of the first invalid state or -1) along the straight edge s1 -> s2,
        checked at the resolution divided by ``refine``."""
        a = np.ascontiguousarray(s1, dtype=float)
        b = np.ascontiguousarray(s2, dtype=float)
        return self._bound("edge_code")(a, b, self.steps(a, b) * int(refine))

    def _bound(self, name: str) -> Bound:
        """The kernel ``name`` with this checker's constants bound (``aerotow._aot.Bound``:
        checked once), kept on the checker: OMPL calls it once per state and edge."""
        got = self.__dict__.get("_bound_" + name)
        if got is None:
            got = Bound(FORCES_KERNEL, name, *self.consts)
            object.__setattr__(self, "_bound_" + name, got)  # a cache, not a field
        return got

    def with_clearance(self, clearance: float) -> ForceChecker:
        """The same checker with another clearance, m."""
        return ForceChecker.build(
            self.team, self.scene, self.lambda_min, self.lambda_max, self.d_min, clearance,
            self.f_max,
        )  # fmt: skip

    def relaxed(self, what: str) -> ForceChecker:
        """The same checker with one constraint family switched off (for binding messages)."""
        sc = self.scene
        args = dict(
            lambda_min=self.lambda_min,
            lambda_max=self.lambda_max,
            d_min=self.d_min,
            clearance=self.clearance,
            f_max=self.f_max,
        )
        scene = sc
        if what == "tension_max":
            args["lambda_max"] = np.inf
        elif what == "separation":
            args["d_min"] = 0.0
        elif what == "thrust":
            args["f_max"] = np.inf
        elif what == "obstacles":
            scene = Scene(sc.room, np.zeros((0, 2, 3)))
        elif what == "room":
            scene = Scene(np.array([[-1e6] * 3, [1e6] * 3]), sc.boxes)
        return ForceChecker.build(self.team, scene, **args)


def reason(code: int) -> str:
    return REASONS.get(int(code), "valid")


# the compiled kernels a plan uses (the last: its uniqueness check's direct problem)
KERNEL_MODULES = (
    FORCES_KERNEL,
    "aerotow.plan._clearance_kernel",
    "aerotow.plan._topp_kernel",
    "aerotow.plan._evaluate_kernel",
    "aerotow.statics._direct_kernel",
)


def load_kernels(checker: ForceChecker) -> None:
    """Build (the first time: ahead of time, ``aerotow._aot``) or load every kernel a plan uses
    before anything is timed, then run the validity kernels once."""
    from aerotow._aot import load

    for module in KERNEL_MODULES:
        load(module)
    s = np.zeros((1, checker.dim))
    s[0, 2] = 1.5
    checker.codes(s)
    checker.codes(s, np.zeros((1, 6)))
    checker.edge(s[0], s[0])


@dataclass(frozen=True)
class Geometry:
    """robots, attachments: (N, n, 3) world, m; tensions: (N, n) N; forces: (N, n, 3) world N;
    position: (N, 3) m; rotation: (N, 3, 3) body to world."""

    robots: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    forces: np.ndarray
    position: np.ndarray
    rotation: np.ndarray


def geometry(
    checker: ForceChecker, states: np.ndarray, wrenches: np.ndarray | None = None
) -> Geometry:
    """Robots, attachment points, tensions and forces of states (N, 3n) (numpy, through
    ``aerotow.statics.nullspace``); wrenches (N, 6) body, default static."""
    S = np.asarray(states, dtype=float).reshape(-1, checker.dim)
    R = rotation_from_euler(S[:, 3], S[:, 4], S[:, 5])
    c = configuration(checker.team, checker.fm, S[:, :3], R, S[:, 6:], wrenches)
    return Geometry(c.robots, c.attachments, c.tensions, c.forces, S[:, :3], R)


def clearances(checker: ForceChecker, g: Geometry) -> dict:
    """Exact clearances (m) of geometry g from the checker's obstacles and room (compiled:
    ``aerotow.plan._clearance_kernel``): robots (N, n, k) from their sphere surfaces, cables
    (N, n, k), plate (N, 1, k) (the nearest of its fan triangles), room (N,): the smallest
    distance of a robot sphere or an attachment point from a wall, the floor or the ceiling
    (negative: outside)."""
    from aerotow._aot import load

    compiled = load("aerotow.plan._clearance_kernel").clearances

    lo, hi = checker.scene.boxes[:, 0], checker.scene.boxes[:, 1]
    N, n = g.robots.shape[:2]
    if len(lo):
        rob, cab, plate = compiled(
            np.ascontiguousarray(g.robots),
            np.ascontiguousarray(g.attachments),
            checker.consts[6],
            np.ascontiguousarray(lo),
            np.ascontiguousarray(hi),
        )
        rob, plate = rob - checker.radius, plate[:, None]
    else:
        rob = cab = np.full((N, n, 0), np.inf)
        plate = np.full((N, 1, 0), np.inf)
    room = checker.scene.room_clearance(g.robots, g.attachments, checker.radius)
    return {"robots": rob, "cables": cab, "plate": plate, "room": room}


def reference_clearances(checker: ForceChecker, g: Geometry) -> dict:
    """``clearances`` by the numpy routes of ``aerotow.sim.obstacles`` (the tests' check of the
    compiled kernel; the plate's distance beyond 0.5 m is a lower bound there).
    Exact clearances (m) of geometry g from the checker's obstacles and room: robots (N, n, k)
    from their sphere surfaces, cables (N, n, k), plate (N, 1, k) (the nearest of its fan
    triangles), room (N,): the smallest distance of a robot sphere or an attachment point from
    a wall, the floor or the ceiling (negative: outside)."""
    from aerotow.plan.reference import clearances as fan_clearances

    return fan_clearances(checker, g, triangles=checker.consts[6])


def min_clearance(checker: ForceChecker, g: Geometry) -> np.ndarray:
    """(N,) the smallest clearance of any robot sphere, cable or the plate from the obstacles and
    the room, m: ``smallest_clearance(clearances(checker, g))``, by the compiled search that skips
    the parts too far to be the smallest (``aerotow.plan._clearance_kernel.smallest``: the same
    numbers, bit for bit)."""
    from aerotow._aot import load

    room = checker.scene.room_clearance(g.robots, g.attachments, checker.radius)
    boxes = checker.scene.boxes
    if not len(boxes):
        return room
    near = load("aerotow.plan._clearance_kernel").smallest(
        g.robots, g.attachments, checker.consts[6], boxes[:, 0], boxes[:, 1], checker.radius
    )
    return np.minimum(room, near)


def stability(team: Team, g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(stable (N,), smallest natural frequency (N,) Hz; nan where rigid) of the all-taut rest of
    each state by ``aerotow.statics.stability.analyze`` (SVD null space, generalised
    eigenproblem): the three-robot reference route's function, which reads only the geometry's
    robots, pose, attachments and tensions, so it serves any n."""
    from aerotow.plan.reference import stable_and_frequency

    return stable_and_frequency(team, g)


def frequencies(team: Team, g: Geometry) -> np.ndarray:
    """(N,) smallest natural frequency of the all-taut rest, Hz, batched (nan where rigid or not
    stable): the Lagrangian Hessian and the mass metric on the tangent space of the taut cables
    (an orthonormal basis from the SVD of the constraint rows), then the generalised
    eigenproblem."""
    q, p, r = g.robots, g.attachments, g.position
    e, b = p - q, p - r[:, None]
    w = g.tensions / team.cable_lengths
    N, n = q.shape[:2]
    if n >= 6:
        return np.full(N, np.nan)
    J = np.concatenate([e, np.cross(b, e)], axis=-1)  # (N, n, 6)
    _, _, Vt = np.linalg.svd(J)
    K = np.swapaxes(Vt[:, n:], 1, 2)  # (N, 6, 6 - n)
    z0 = np.zeros(b.shape[:-1])
    Bx = np.stack(
        [
            np.stack([z0, -b[..., 2], b[..., 1]], -1),
            np.stack([b[..., 2], z0, -b[..., 0]], -1),
            np.stack([-b[..., 1], b[..., 0], z0], -1),
        ],
        -2,
    )
    eye = np.eye(3)
    H = np.zeros((N, 6, 6))
    H[:, :3, :3] = w.sum(axis=1)[:, None, None] * eye
    Hrt = -np.einsum("nk,nkij->nij", w, Bx)
    H[:, :3, 3:] = Hrt
    H[:, 3:, :3] = np.swapaxes(Hrt, 1, 2)
    eb = np.einsum("nki,nki->nk", e, b)
    H[:, 3:, 3:] = np.einsum("nk,nkij->nij", w, -Bx @ Bx) + np.einsum(
        "nk,nkij->nij",
        w,
        0.5 * (e[..., :, None] * b[..., None, :] + b[..., :, None] * e[..., None, :])
        - eb[..., None, None] * eye,
    )
    M = np.zeros((N, 6, 6))
    M[:, :3, :3] = team.payload.mass * eye
    M[:, 3:, 3:] = g.rotation @ team.payload.inertia @ np.swapaxes(g.rotation, 1, 2)
    KT = np.swapaxes(K, 1, 2)
    Hr = KT @ H @ K
    Mr = KT @ M @ K
    Hr = 0.5 * (Hr + np.swapaxes(Hr, 1, 2))
    Mr = 0.5 * (Mr + np.swapaxes(Mr, 1, 2))
    Li = np.linalg.inv(np.linalg.cholesky(Mr))
    w2 = np.linalg.eigvalsh(Li @ Hr @ np.swapaxes(Li, 1, 2))[:, 0]
    return np.where(w2 > 0, np.sqrt(np.abs(w2)) / (2 * np.pi), np.nan)


def reference_codes(
    checker: ForceChecker, states: np.ndarray, wrenches: np.ndarray | None = None
) -> np.ndarray:
    """Validity codes (N,) state by state in numpy, in the kernel's order of tests: forces by
    ``aerotow.statics.nullspace``, stability by ``aerotow.statics.stability.analyze``, cables and
    plate against the grown boxes by closed-form slab and separating-axis tests."""
    from aerotow.plan.reference import _obstacle_code_n

    team = checker.team
    S = np.asarray(states, dtype=float).reshape(-1, checker.dim)
    g = geometry(checker, S, wrenches)
    out = np.zeros(len(S), dtype=np.int64)
    nrm = team.payload.normal
    mrg = np.array([r.mass * team.gravity for r in team.robots])
    sc = checker.scene
    for j in range(len(S)):
        fb = g.forces[j] @ g.rotation[j]  # body forces
        lam, q, p = g.tensions[j], g.robots[j], g.attachments[j]
        thrust = np.linalg.norm(g.forces[j] + mrg[:, None] * np.array([0.0, 0.0, 1.0]), axis=1)
        d = np.linalg.norm(q[:, None] - q[None], axis=-1)[np.triu_indices(team.n, 1)]
        if np.any(fb @ nrm <= 0):
            out[j] = vc.BELOW
        elif np.any(lam <= checker.lambda_min):
            out[j] = vc.SLACK
        elif np.any(lam > checker.lambda_max):
            out[j] = vc.OVERLOAD
        elif np.any(thrust > checker.f_max):
            out[j] = vc.THRUST
        elif np.min(d) <= checker.d_min:
            out[j] = vc.SEPARATION
        elif (
            np.any(q - checker.radius - checker.clearance < sc.room[0])
            or np.any(q + checker.radius + checker.clearance > sc.room[1])
            or np.any(p - checker.clearance < sc.room[0])
            or np.any(p + checker.clearance > sc.room[1])
        ):
            out[j] = vc.ROOM
        else:
            code = _obstacle_code_n(checker, q, p, checker.consts[6])
            out[j] = {0: vc.OK, 1: vc.OBST_ROBOT, 2: vc.OBST_CABLE, 3: vc.OBST_PLATE}[code]
            if out[j] == vc.OK:
                one = Geometry(
                    g.robots[j : j + 1], g.attachments[j : j + 1], g.tensions[j : j + 1],
                    g.forces[j : j + 1], g.position[j : j + 1], g.rotation[j : j + 1],
                )  # fmt: skip
                stable, _ = stability(team, one)
                out[j] = vc.OK if stable[0] else vc.UNSTABLE
    return out
