"""The planning space: payload pose x the free normalized coordinates (three robots).

A state is s = (x, y, z, roll, pitch, yaw, x_hat1, y_hat1, y_hat2) in R^9 (m, rad, normalized
units); edges are straight lines in these coordinates, so orientations are interpolated in the
paper's Euler angles (|roll|, |pitch| are bounded by the mission's max_tilt_rad, far from the
chart's singularity). Yaw is not wrapped: the bounds span the start and goal yaw plus pi either
way. Teams of other sizes are refused with one line (the closed form is for three robots).

Where a mission leaves a configuration out, ``pick_configuration`` takes, among the valid points
of a 31^3 grid of (x_hat1, y_hat1, y_hat2) in [-1.5, 1.5]^3 at that pose, the one nearest the
reference configuration that lies at least three cells (0.3 units) inside the valid set (or as
deep as the set allows). A pose with no valid configuration fails naming the binding constraint:
the one whose relaxation alone makes some configuration valid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import distance_transform_edt

from aerotow.errors import AerotowError, InfeasibleError, fmt
from aerotow.model.team import Team
from aerotow.plan import _validity_kernel as vk
from aerotow.plan.mission import Mission, Scene
from aerotow.plan.validator import NAMES, Checker, reason

COORD_RANGE = 1.5
GRID = 31
PAPER_CONFIG = (-0.2724, -0.3054, -0.3054)


@dataclass(frozen=True)
class Space:
    """lo, hi: (9,) state bounds."""

    lo: np.ndarray
    hi: np.ndarray


def require_three(team: Team) -> None:
    if team.n != 3:
        raise AerotowError(
            f"team: has {team.n} robots; the planner works in the normalized coordinates of the "
            "three-robot closed form (teams of other sizes are not planned yet)"
        )


def space_bounds(mission: Mission, poses: np.ndarray) -> Space:
    """Bounds of the state space for a mission whose key poses are ``poses`` (k, 6)."""
    room = np.array([mission.room.min, mission.room.max])
    tilt = mission.limits.max_tilt_rad
    yaw = poses[:, 5]
    lo = np.concatenate([room[0], [-tilt, -tilt, yaw.min() - np.pi], [-COORD_RANGE] * 3])
    hi = np.concatenate([room[1], [tilt, tilt, yaw.max() + np.pi], [COORD_RANGE] * 3])
    if np.any(np.abs(poses[:, 3:5]) > tilt):
        bad = poses[np.argmax(np.abs(poses[:, 3:5]).max(axis=1))]
        raise AerotowError(
            f"pose = {fmt(bad)}: roll or pitch beyond limits.max_tilt_rad = {tilt:g} rad"
        )
    return Space(lo, hi)


def _grid_states(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ax = np.linspace(-COORD_RANGE, COORD_RANGE, GRID)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    S = np.concatenate([np.broadcast_to(pose, (len(X), 6)), X], axis=1)
    return S, X


def _relaxed(checker: Checker, what: str) -> Checker:
    sc = checker.scene
    big = np.array([[-1e6] * 3, [1e6] * 3])
    args = dict(
        lambda_min=checker.lambda_min,
        lambda_max=checker.lambda_max,
        d_min=checker.d_min,
        clearance=checker.clearance,
    )
    scene = sc
    if what == "tension_max":
        args["lambda_max"] = np.inf
    elif what == "separation":
        args["d_min"] = 0.0
    elif what == "obstacles":
        scene = Scene(sc.room, np.zeros((0, 2, 3)))
    elif what == "room":
        scene = Scene(big, sc.boxes)
    return Checker.build(checker.team, scene, **args)


_RELAX_LABEL = {
    "tension_max": "the tension bound lambda_max (limits.lambda_max_frac)",
    "separation": "the robot separation (limits.min_separation_m)",
    "obstacles": "clearance from the obstacles",
    "room": "the room (walls, floor, ceiling)",
}


def pick_configuration(
    checker: Checker, pose: np.ndarray, reference: np.ndarray, field: str
) -> np.ndarray:
    """A valid (x_hat1, y_hat1, y_hat2) at ``pose`` (6,) near ``reference`` (3,), or fail naming
    the binding constraint."""
    S, X = _grid_states(pose)
    codes = checker.codes(S)
    ok = codes == vk.OK
    if not ok.any():
        raise InfeasibleError(f"{field}.pose = {fmt(pose)}: {binding(checker, S, codes)}")
    depth = distance_transform_edt(ok.reshape((GRID,) * 3)).ravel()
    need = min(3.0, depth.max())
    cand = np.flatnonzero(depth >= need)
    best = cand[np.argmin(np.linalg.norm(X[cand] - reference, axis=1))]
    return X[best]


def binding(checker: Checker, S: np.ndarray, codes: np.ndarray) -> str:
    """Why no state of S is valid: the constraint whose relaxation alone admits some state."""
    counts = np.bincount(codes, minlength=10)
    for what in ("tension_max", "separation", "obstacles", "room"):
        n_ok = int((_relaxed(checker, what).codes(S) == vk.OK).sum())
        if n_ok:
            return (
                f"no configuration in Q_M; binding constraint: {_RELAX_LABEL[what]} (relaxing it "
                f"alone admits {n_ok} of {len(S)} configurations of the {GRID}^3 grid)"
            )
    top = np.argsort(-counts)[:2]
    return "no configuration in Q_M; failing: " + "; ".join(
        f"{NAMES[int(c)]} ({counts[c]} of {len(S)}): {reason(int(c))}" for c in top if counts[c]
    )


def describe_invalid(checker: Checker, state: np.ndarray) -> str:
    """One line: what is wrong with an invalid state, naming robots, cables and obstacles."""
    from aerotow.plan.reference import geometry

    code = int(checker.codes(state[None])[0])
    text = reason(code)
    if code in (vk.OBST_ROBOT, vk.OBST_CABLE, vk.OBST_PLATE, vk.ROOM, vk.SEPARATION, vk.OVERLOAD):
        g = geometry(checker.team, state[None])
        if code == vk.OVERLOAD:
            i = int(np.argmax(g.tensions[0]))
            text += f" (cable {i}: {g.tensions[0, i]:.4g} N > {checker.lambda_max:.4g} N)"
        elif code == vk.SEPARATION:
            q = g.robots[0]
            d = np.linalg.norm(q[:, None] - q[None], axis=-1) + np.eye(3) * 1e9
            i, j = np.unravel_index(np.argmin(d), d.shape)
            text += f" (robots {i} and {j}: {d[i, j]:.4g} m < {checker.d_min:g} m)"
        elif code == vk.ROOM:
            pass
        else:
            part = {vk.OBST_ROBOT: "robot", vk.OBST_CABLE: "cable", vk.OBST_PLATE: "plate"}[code]
            from aerotow.plan.reference import clearances

            cl = clearances(checker, g)  # dict of (1, n, k) arrays
            key = {"robot": "robots", "cable": "cables", "plate": "plate"}[part]
            arr = cl[key][0]
            idx = np.unravel_index(np.argmin(arr), arr.shape)
            who = f"{part} {idx[0]}" if part != "plate" else "the payload plate"
            text += f" ({who} is {arr[idx]:.3g} m from obstacle {idx[-1]})"
    return text


def initial_states(checker: Checker, mission: Mission) -> list[np.ndarray]:
    """Start state then every goal state (9,), with configurations picked where left out; fails
    with one line if the start is invalid (naming what collides) or a goal lies outside Q_M."""
    start = np.array(mission.start.pose, dtype=float)
    ref = np.array(mission.start.normalized or PAPER_CONFIG, dtype=float)
    conf = (
        pick_configuration(checker, start, ref, "start")
        if mission.start.normalized is None
        else ref
    )
    s0 = np.concatenate([start, conf])
    code = int(checker.codes(s0[None])[0])
    if code != vk.OK:
        raise InfeasibleError(
            f"start = {fmt(s0)}: the start is not in Q_M: {describe_invalid(checker, s0)}"
        )
    goals = [mission.goal] if mission.goal.waypoints is None else list(mission.goal.waypoints)
    out = [s0]
    for j, g in enumerate(goals):
        field = "goal" if mission.goal.waypoints is None else f"goal.waypoints.{j}"
        pose = np.array(g.pose, dtype=float)
        if g.normalized is None:
            conf = pick_configuration(checker, pose, out[-1][6:], field)
        else:
            conf = np.array(g.normalized, dtype=float)
        s = np.concatenate([pose, conf])
        if int(checker.codes(s[None])[0]) != vk.OK:
            raise InfeasibleError(
                f"{field} = {fmt(s)}: the goal is outside Q_M: {describe_invalid(checker, s)}"
            )
        out.append(s)
    return out
