"""The planning space for any team: payload pose x the 3n - 6 free force coordinates.

A state is s = (x, y, z, roll, pitch, yaw, z_1 .. z_{3n-6}) in R^{3n} (m, rad, units of m g;
``aerotow.plan.forces``); edges are straight lines in these coordinates, so orientations are
interpolated in the paper's Euler angles (|roll|, |pitch| are bounded by the mission's
max_tilt_rad, far from the chart's singularity). Yaw is not wrapped: the bounds span the start
and goal yaw plus pi either way. Each free coordinate is bounded by what the tension bound
allows: z_k = N_k . f / (m g) (the particular solution is orthogonal to the null space), so
|z_k| <= lambda_max / (m g) sum_i |N_k on cable i|.

Where a mission leaves a configuration out, ``pick_configuration`` draws candidates at that pose
(a family of splayed formations, each cable tilted phi from the plane's normal, outward from the
attachment polygon's centroid and turned by psi, projected onto the balanced forces; points
around the reference; points uniform in the bounds; a fixed seed), keeps the valid ones, scores
each by the share of 64 perturbations of radius 0.1 m g that stay valid (its depth inside Q_M),
and takes the one nearest the reference among the deepest (share >= 0.95, or the best there
is). For three robots a mission may give the paper's normalized coordinates instead (a chart:
``aerotow.statics.nullspace.free_from_normalized``). A pose with no valid candidate fails naming
the binding constraint: the one whose relaxation alone makes some candidate valid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError, InfeasibleError, fmt
from aerotow.model.pose import rotation_from_euler
from aerotow.plan import codes as vc
from aerotow.plan.forces import NAMES, ForceChecker, reason
from aerotow.plan.mission import Mission, Waypoint

PAPER_CONFIG = (-0.2724, -0.3054, -0.3054)
DEPTH_RADIUS = 0.1
DEPTH_SAMPLES = 64


@dataclass(frozen=True)
class Space:
    """lo, hi: (3n,) state bounds."""

    lo: np.ndarray
    hi: np.ndarray


def free_bounds(checker: ForceChecker) -> np.ndarray:
    """(3n - 6,) the largest |z_k| any state within the tension bound can have."""
    N = checker.fm.null
    n = checker.team.n
    per_cable = np.linalg.norm(N.reshape(n, 3, -1), axis=1).sum(axis=0)
    lmax = checker.lambda_max if np.isfinite(checker.lambda_max) else 3.0 * checker.team.weight
    return lmax / checker.team.weight * per_cable


def check_tilt(mission: Mission) -> None:
    """One line if a start, goal or waypoint pose tilts beyond limits.max_tilt_rad."""
    poses = [mission.start.pose]
    poses += [mission.goal.pose] if mission.goal.waypoints is None else [
        w.pose for w in mission.goal.waypoints
    ]  # fmt: skip
    P = np.array(poses, dtype=float)
    tilt = mission.limits.max_tilt_rad
    if np.any(np.abs(P[:, 3:5]) > tilt):
        bad = P[np.argmax(np.abs(P[:, 3:5]).max(axis=1))]
        raise AerotowError(
            f"pose = {fmt(bad)}: roll or pitch beyond limits.max_tilt_rad = {tilt:g} rad"
        )


def space_bounds(checker: ForceChecker, mission: Mission, poses: np.ndarray) -> Space:
    """Bounds of the state space for a mission whose key poses are ``poses`` (k, 6)."""
    room = np.array([mission.room.min, mission.room.max])
    tilt = mission.limits.max_tilt_rad
    yaw = poses[:, 5]
    zb = free_bounds(checker)
    lo = np.concatenate([room[0], [-tilt, -tilt, yaw.min() - np.pi], -zb])
    hi = np.concatenate([room[1], [tilt, tilt, yaw.max() + np.pi], zb])
    if np.any(np.abs(poses[:, 3:5]) > tilt):
        bad = poses[np.argmax(np.abs(poses[:, 3:5]).max(axis=1))]
        raise AerotowError(
            f"pose = {fmt(bad)}: roll or pitch beyond limits.max_tilt_rad = {tilt:g} rad"
        )
    return Space(lo, hi)


def splayed(checker: ForceChecker, phi: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """(k, 3n - 6) free coordinates of splayed formations: cable i tilted phi (k,) rad from the
    attachment plane's normal, outward from the polygon's centroid, turned psi (k,) rad about
    the normal; each the balanced forces nearest that wish (any pose: the wish is in the body)."""
    fm, team = checker.fm, checker.team
    nrm = team.payload.normal
    rel = fm.arms - fm.arms.mean(axis=0)
    out = rel - np.outer(rel @ nrm, nrm)
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    tan = np.cross(nrm, out)
    phi, psi = np.asarray(phi, float)[:, None, None], np.asarray(psi, float)[:, None, None]
    d = np.cos(phi) * nrm + np.sin(phi) * (np.cos(psi) * out + np.sin(psi) * tan)
    f = (fm.weight / team.n) / np.cos(phi) * d  # (k, n, 3)
    return f.reshape(len(f), -1) @ fm.null / fm.weight


def _candidates(checker: ForceChecker, reference: np.ndarray, rng) -> np.ndarray:
    zb = free_bounds(checker)
    m = checker.fm.dim
    P, Q = np.meshgrid(np.linspace(0.0, 1.3, 27), np.linspace(-0.6, 0.6, 7), indexing="ij")
    parts = [splayed(checker, P.ravel(), Q.ravel()), reference[None]]
    for sigma in (0.03, 0.1, 0.3):
        parts.append(reference + sigma * rng.standard_normal((400, m)))
    parts.append(rng.uniform(-zb, zb, (1200, m)))
    return np.clip(np.concatenate(parts), -zb, zb)


def _states(pose: np.ndarray, Z: np.ndarray) -> np.ndarray:
    return np.concatenate([np.broadcast_to(pose, (len(Z), 6)), Z], axis=1)


def pick_configuration(
    checker: ForceChecker, pose: np.ndarray, reference: np.ndarray, field: str
) -> np.ndarray:
    """Valid free coordinates (3n - 6,) at ``pose`` (6,) near ``reference``, deep inside Q_M, or
    fail naming the binding constraint (see the module docstring)."""
    rng = np.random.default_rng(0)
    Z = _candidates(checker, np.asarray(reference, float), rng)
    S = _states(pose, Z)
    codes = checker.codes(S)
    ok = np.flatnonzero(codes == vc.OK)
    if not len(ok):
        raise InfeasibleError(f"{field}.pose = {fmt(pose)}: {binding(checker, S, codes)}")
    dist = np.linalg.norm(Z[ok] - reference, axis=1)
    near = ok[np.argsort(dist)[:200]]
    u = rng.standard_normal((DEPTH_SAMPLES, checker.fm.dim))
    u *= DEPTH_RADIUS / np.linalg.norm(u, axis=1, keepdims=True)
    P = (Z[near][:, None] + u[None]).reshape(-1, checker.fm.dim)
    share = (checker.codes(_states(pose, P)) == vc.OK).reshape(len(near), -1).mean(axis=1)
    deep = near[share >= min(0.95, share.max())]
    return Z[deep[np.argmin(np.linalg.norm(Z[deep] - reference, axis=1))]]


_RELAX = {
    "tension_max": "the tension bound lambda_max (limits.lambda_max_frac)",
    "thrust": "the robots' thrust f_max (robot_limits.f_max or the vehicle's)",
    "separation": "the robot separation (limits.min_separation_m)",
    "obstacles": "clearance from the obstacles",
    "room": "the room (walls, floor, ceiling)",
}


def binding(checker: ForceChecker, S: np.ndarray, codes: np.ndarray) -> str:
    """Why no state of S is valid: the constraint whose relaxation alone admits some state."""
    counts = np.bincount(codes, minlength=vc.NCODES)
    for what, label in _RELAX.items():
        n_ok = int((checker.relaxed(what).codes(S) == vc.OK).sum())
        if n_ok:
            return (
                f"no configuration in Q_M; binding constraint: {label} (relaxing it alone admits "
                f"{n_ok} of {len(S)} candidate configurations)"
            )
    top = np.argsort(-counts)[:2]
    return "no configuration in Q_M; failing: " + "; ".join(
        f"{NAMES[int(c)]} ({counts[c]} of {len(S)}): {reason(int(c))}" for c in top if counts[c]
    )


def describe_invalid(checker: ForceChecker, state: np.ndarray) -> str:
    """One line: what is wrong with an invalid state, naming robots, cables and obstacles."""
    from aerotow.plan.forces import clearances, geometry

    code = int(checker.codes(state[None])[0])
    text = reason(code)
    g = geometry(checker, state[None])
    n = checker.team.n
    if code == vc.OVERLOAD:
        i = int(np.argmax(g.tensions[0]))
        text += f" (cable {i}: {g.tensions[0, i]:.4g} N > {checker.lambda_max:.4g} N)"
    elif code == vc.SLACK:
        i = int(np.argmin(g.tensions[0]))
        text += f" (cable {i}: {g.tensions[0, i]:.4g} N)"
    elif code == vc.THRUST:
        mrg = np.array([r.mass * checker.team.gravity for r in checker.team.robots])
        u = np.linalg.norm(g.forces[0] + mrg[:, None] * [0.0, 0.0, 1.0], axis=1)
        i = int(np.argmax(u))
        text += f" (robot {i}: {u[i]:.4g} N > f_max = {checker.f_max:.4g} N)"
    elif code == vc.SEPARATION:
        q = g.robots[0]
        d = np.linalg.norm(q[:, None] - q[None], axis=-1) + np.eye(n) * 1e9
        i, j = np.unravel_index(np.argmin(d), d.shape)
        text += f" (robots {i} and {j}: {d[i, j]:.4g} m < {checker.d_min:g} m)"
    elif code in (vc.OBST_ROBOT, vc.OBST_CABLE, vc.OBST_PLATE):
        part = {vc.OBST_ROBOT: "robot", vc.OBST_CABLE: "cable", vc.OBST_PLATE: "plate"}[code]
        key = {"robot": "robots", "cable": "cables", "plate": "plate"}[part]
        arr = clearances(checker, g)[key][0]
        idx = np.unravel_index(np.argmin(arr), arr.shape)
        who = f"{part} {idx[0]}" if part != "plate" else "the payload plate"
        text += f" ({who} is {arr[idx]:.3g} m from obstacle {idx[-1]})"
    return text


def _given(checker: ForceChecker, wp: Waypoint, pose: np.ndarray, field: str) -> np.ndarray | None:
    """The free coordinates a waypoint gives (``free``, or ``normalized`` for three robots)."""
    if wp.free is not None:
        if len(wp.free) != checker.fm.dim:
            raise AerotowError(
                f"{field}.free = {fmt(np.array(wp.free))}: needs {checker.fm.dim} values "
                f"(3n - 6 for {checker.team.n} robots)"
            )
        return np.array(wp.free, dtype=float)
    if wp.normalized is not None:
        if checker.team.n != 3:
            raise AerotowError(
                f"{field}.normalized: normalized coordinates need three robots; the team has "
                f"{checker.team.n} (give {field}.free instead)"
            )
        from aerotow.statics.nullspace import free_from_normalized

        R = rotation_from_euler(*pose[3:])
        try:
            return free_from_normalized(checker.team, pose[:3], R, np.array(wp.normalized))
        except AerotowError as err:
            raise AerotowError(f"{field}.normalized: {err}") from None
    return None


def default_reference(checker: ForceChecker, pose: np.ndarray) -> np.ndarray:
    """The reference configuration for a start left out: Fig. 9(b)'s normalized coordinates for
    three robots (where the chart exists at that pose), else a splayed formation (0.6 rad)."""
    if checker.team.n == 3:
        from aerotow.statics.nullspace import free_from_normalized

        try:
            R = rotation_from_euler(*pose[3:])
            return free_from_normalized(checker.team, pose[:3], R, np.array(PAPER_CONFIG))
        except AerotowError:
            pass
    return splayed(checker, np.array([0.6]), np.array([0.0]))[0]


def initial_states(checker: ForceChecker, mission: Mission) -> list[np.ndarray]:
    """Start state then every goal state (3n,), with configurations picked where left out; fails
    with one line if the start is invalid (naming what collides) or a goal lies outside Q_M."""
    start = np.array(mission.start.pose, dtype=float)
    given = _given(checker, mission.start, start, "start")
    conf = (
        pick_configuration(checker, start, default_reference(checker, start), "start")
        if given is None
        else given
    )
    s0 = np.concatenate([start, conf])
    if int(checker.codes(s0[None])[0]) != vc.OK:
        raise InfeasibleError(
            f"start = {fmt(s0[:6])}: the start is not in Q_M: {describe_invalid(checker, s0)}"
        )
    if mission.goal.waypoints is None:
        goals = [Waypoint(pose=mission.goal.pose, normalized=mission.goal.normalized,
                          free=mission.goal.free)]  # fmt: skip
    else:
        goals = list(mission.goal.waypoints)
    out = [s0]
    for j, g in enumerate(goals):
        field = "goal" if mission.goal.waypoints is None else f"goal.waypoints.{j}"
        pose = np.array(g.pose, dtype=float)
        given = _given(checker, g, pose, field)
        conf = pick_configuration(checker, pose, out[-1][6:], field) if given is None else given
        s = np.concatenate([pose, conf])
        if int(checker.codes(s[None])[0]) != vc.OK:
            raise InfeasibleError(
                f"{field} = {fmt(s[:6])}: the goal is outside Q_M: {describe_invalid(checker, s)}"
            )
        out.append(s)
    return out
