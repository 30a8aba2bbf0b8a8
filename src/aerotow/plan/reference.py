"""Plain numpy routes for planning states: geometry through the statics modules, exact Euclidean
clearances, and validity codes state by state (the baseline of ``bench/plan.py`` and the
independent check of the compiled kernel in the tests).

Clearances are exact distances between convex pieces and the obstacle boxes: a robot's sphere
(centre distance minus radius), a cable segment (the distance to a box is convex along the
segment: golden-section search), and the payload plate (the closest pair between a triangle and a
box lies on a triangle edge against the box, or on a box edge or corner against the triangle).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.model.pose import rotation_from_euler
from aerotow.model.team import Team
from aerotow.sim.obstacles import (
    point_box_distance,
    segment_box_distance,
    triangle_box_distance,
)
from aerotow.statics.direct import Equilibrium
from aerotow.statics.normalized import solve_normalized
from aerotow.statics.stability import analyze


@dataclass(frozen=True)
class Geometry:
    """robots, attachments: (N, 3, 3) world, m; tensions: (N, 3) N; position: (N, 3) m;
    rotation: (N, 3, 3) body to world."""

    robots: np.ndarray
    attachments: np.ndarray
    tensions: np.ndarray
    position: np.ndarray
    rotation: np.ndarray


def geometry(team: Team, states: np.ndarray) -> Geometry:
    """Robots, attachment points and tensions of states (N, 9) by the closed form."""
    S = np.asarray(states, dtype=float).reshape(-1, 9)
    R = rotation_from_euler(S[:, 3], S[:, 4], S[:, 5])
    sol = solve_normalized(team, S[:, :3], R, S[:, 6], S[:, 7], S[:, 8])
    return Geometry(sol.robots, sol.attachments, sol.tensions, S[:, :3], R)


def clearances(checker, g: Geometry, triangles=None) -> dict:
    """Exact clearances (m) of geometry g from the checker's obstacles and room.

    Returns robots (N, n, k), cables (N, n, k), plate (N, 1, k) from the boxes (k of them; the
    robots' from their sphere surfaces), and room (N,): the smallest distance of a robot sphere or
    an attachment point from a wall, the floor or the ceiling (negative: outside). triangles:
    (t, 3) attachment indices of the plate's fan (None: the three points are the plate)."""
    lo, hi = checker.scene.boxes[:, 0], checker.scene.boxes[:, 1]
    N, n = g.robots.shape[:2]
    k = len(lo)
    if k:
        rob = point_box_distance(g.robots, lo, hi) - checker.radius
        cab = segment_box_distance(g.robots, g.attachments, lo, hi)
        if triangles is None:
            plate = triangle_box_distance(g.attachments, lo, hi)[:, None]
        else:
            fan = [triangle_box_distance(g.attachments[:, t], lo, hi) for t in triangles]
            plate = np.min(fan, axis=0)[:, None]
    else:
        rob = cab = np.full((N, n, 0), np.inf)
        plate = np.full((N, 1, 0), np.inf)
    room = checker.scene.room_clearance(g.robots, g.attachments, checker.radius)
    return {"robots": rob, "cables": cab, "plate": plate, "room": room}


def min_clearance(checker, g: Geometry) -> np.ndarray:
    """(N,) the smallest clearance of any robot sphere, cable or the plate from the obstacles and
    the room, m."""
    from aerotow.plan.validator import smallest_clearance

    return smallest_clearance(clearances(checker, g))


def frequencies_batch(team: Team, g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(positive definite (N,), smallest natural frequency (N,) Hz) of the all-taut rests, batched:
    the Lagrangian Hessian of ``aerotow.statics.hessian`` and the mass metric reduced to the
    tangent space dr = K dtheta (K = -E^-1 C, rows e_i and b_i x e_i of the taut constraints),
    then the generalised eigenproblem by Cholesky."""
    q, p, r = g.robots, g.attachments, g.position
    e, b = p - q, p - r[:, None]
    w = g.tensions / team.cable_lengths
    N = len(q)
    C = np.cross(b, e)
    K = -np.linalg.solve(e, C)  # (N, 3, 3)
    eye = np.eye(3)

    def skew(v):
        z = np.zeros(v.shape[:-1])
        return np.stack(
            [
                np.stack([z, -v[..., 2], v[..., 1]], -1),
                np.stack([v[..., 2], z, -v[..., 0]], -1),
                np.stack([-v[..., 1], v[..., 0], z], -1),
            ],
            -2,
        )

    Bx = skew(b)  # (N, n, 3, 3)
    bb = np.einsum("nki,nki->nk", b, b)
    eb = np.einsum("nki,nki->nk", e, b)
    Htt = np.einsum("nk,nkij->nij", w, -Bx @ Bx) + np.einsum(
        "nk,nkij->nij",
        w,
        0.5 * (e[..., :, None] * b[..., None, :] + b[..., :, None] * e[..., None, :])
        - eb[..., None, None] * eye,
    )
    del bb
    Hrt = -np.einsum("nk,nkij->nij", w, Bx)
    s = w.sum(axis=1)[:, None, None]
    KT = np.swapaxes(K, 1, 2)
    Hr = s * KT @ K + KT @ Hrt + np.swapaxes(Hrt, 1, 2) @ K + Htt
    Hr = 0.5 * (Hr + np.swapaxes(Hr, 1, 2))
    Iw = g.rotation @ team.payload.inertia @ np.swapaxes(g.rotation, 1, 2)
    Mr = team.payload.mass * KT @ K + Iw
    L = np.linalg.cholesky(Mr)
    Li = np.linalg.inv(L)
    w2 = np.linalg.eigvalsh(Li @ Hr @ np.swapaxes(Li, 1, 2))
    pd = np.linalg.eigvalsh(Hr)[:, 0] > 0
    fmin = np.where(w2[:, 0] > 0, np.sqrt(np.abs(w2[:, 0])) / (2 * np.pi), np.nan)
    del N
    return pd, fmin


def stable_and_frequency(team: Team, g: Geometry) -> tuple[np.ndarray, np.ndarray]:
    """(stable (N,) bool, smallest natural frequency (N,) Hz) of the all-taut rest of each state,
    by ``aerotow.statics.stability.analyze`` (SVD null space, generalised eigenproblem)."""
    N = len(g.robots)
    stable = np.zeros(N, bool)
    fmin = np.full(N, np.nan)
    for j in range(N):
        eq = Equilibrium(
            g.position[j], g.rotation[j], g.attachments[j], g.tensions[j],
            np.ones(team.n, bool), True, 0.0, 0.0, 0.0,
        )  # fmt: skip
        st = analyze(team, g.robots[j], eq)
        stable[j] = st.stable
        if len(st.frequencies_hz):
            fmin[j] = st.frequencies_hz.min()
    return stable, fmin


def reference_codes(checker, states: np.ndarray) -> np.ndarray:
    """Validity codes (N,) state by state in numpy (same order of tests as the kernel; cables and
    plate against boxes grown by the clearance along each axis, as the kernel does, by linear
    feasibility in closed form for segments and by sampling-free separating axes for the plate)."""
    from aerotow.plan import _validity_kernel as vk
    from aerotow.statics.normalized import affine_normalized

    team = checker.team
    out = np.zeros(len(states), dtype=np.int64)
    for j, s in enumerate(np.asarray(states, dtype=float)):
        R = rotation_from_euler(s[3], s[4], s[5])
        try:
            aff = affine_normalized(team, s[:3], R)
        except Exception as err:  # the statics refuse flipped or pushing poses
            out[j] = vk.FLIPPED if "faces down" in str(err) else vk.SLACK
            continue
        del aff
        g = geometry(team, s[None])
        lam, q, p = g.tensions[0], g.robots[0], g.attachments[0]
        if np.any(lam <= checker.lambda_min):
            out[j] = vk.SLACK
        elif np.any(lam > checker.lambda_max):
            out[j] = vk.OVERLOAD
        elif np.min(np.linalg.norm(q[:, None] - q[None], axis=-1)[np.triu_indices(3, 1)]) <= (
            checker.d_min
        ):
            out[j] = vk.SEPARATION
        elif (
            np.any(q - checker.radius - checker.clearance < checker.scene.room[0])
            or np.any(q + checker.radius + checker.clearance > checker.scene.room[1])
            or np.any(p - checker.clearance < checker.scene.room[0])
            or np.any(p + checker.clearance > checker.scene.room[1])
        ):
            out[j] = vk.ROOM
        else:
            out[j] = _obstacle_code(checker, q, p)
            if out[j] == vk.OK:
                stable, _ = stable_and_frequency(team, g)
                out[j] = vk.OK if stable[0] else vk.UNSTABLE
    return out


def _obstacle_code(checker, q: np.ndarray, p: np.ndarray) -> int:
    from aerotow.plan import _validity_kernel as vk

    c = checker.clearance
    for lo, hi in checker.scene.boxes:
        d = point_box_distance(q, lo[None], hi[None])[:, 0]
        if np.any(d <= checker.radius + c):
            return vk.OBST_ROBOT
        L, H = lo - c, hi + c
        for i in range(len(q)):
            a, b = q[i], p[i]
            # t-interval where a + t (b - a) lies in [L, H] on every axis
            with np.errstate(divide="ignore", invalid="ignore"):
                d_ = b - a
                t1 = np.where(d_ != 0, (L - a) / d_, np.where((a >= L) & (a <= H), -np.inf, np.inf))
                t2 = np.where(d_ != 0, (H - a) / d_, np.where((a >= L) & (a <= H), np.inf, -np.inf))
            lo_t = max(0.0, float(np.minimum(t1, t2).max()))
            hi_t = min(1.0, float(np.maximum(t1, t2).min()))
            if lo_t <= hi_t:
                return vk.OBST_CABLE
        if _tri_box_sat(p, L, H):
            return vk.OBST_PLATE
    return vk.OK


def _tri_box_sat(tri: np.ndarray, L: np.ndarray, H: np.ndarray) -> bool:
    ctr, h = (L + H) / 2, (H - L) / 2
    v = tri - ctr
    e = np.roll(v, -1, axis=0) - v
    axes = [np.eye(3)[k] for k in range(3)] + [np.cross(e[0], e[1])]
    axes += [np.cross(e[i], np.eye(3)[k]) for i in range(3) for k in range(3)]
    for ax in axes:
        pr = v @ ax
        r = h @ np.abs(ax)
        if pr.min() > r or pr.max() < -r:
            return False
    return True


def _obstacle_code_n(checker, q: np.ndarray, p: np.ndarray, triangles: np.ndarray) -> int:
    """0 clear, 1 a robot sphere, 2 a cable, 3 a plate triangle within the clearance of a box
    (any n; the same grown-box tests as ``_obstacle_code``)."""
    c = checker.clearance
    for lo, hi in checker.scene.boxes:
        d = point_box_distance(q, lo[None], hi[None])[:, 0]
        if np.any(d <= checker.radius + c):
            return 1
        L, H = lo - c, hi + c
        for i in range(len(q)):
            a, b = q[i], p[i]
            with np.errstate(divide="ignore", invalid="ignore"):
                d_ = b - a
                inside = (a >= L) & (a <= H)
                t1 = np.where(d_ != 0, (L - a) / d_, np.where(inside, -np.inf, np.inf))
                t2 = np.where(d_ != 0, (H - a) / d_, np.where(inside, np.inf, -np.inf))
            if max(0.0, float(np.minimum(t1, t2).max())) <= min(
                1.0, float(np.maximum(t1, t2).min())
            ):
                return 2
        for t in triangles:
            if _tri_box_sat(p[t], L, H):
                return 3
    return 0
