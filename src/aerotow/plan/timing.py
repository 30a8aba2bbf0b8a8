"""Timing a geometric path for any team: a payload trajectory smooth to its fourth derivative,
the cable forces that carry its motion, and the robots that follow from them.

Two models (``timing.model``):

- ``dynamic`` (default): the cables supply the wrench the moving payload needs,
  w = (R^T m (a + g e3), I omega_dot + omega x I omega) in the body frame, so the forces are
  f = A^+ w + m g N z and the robots sit one cable length along them (the system is flat in the
  payload pose and z: Sreenath and Kumar, RSS 2013); the robots' accelerations then involve the
  payload's fourth derivative, which the smoothing below keeps continuous.
- ``quasi-static``: the forces hold the payload as if at rest (w = (R^T m g e3, 0)) and the
  motion is kept slow relative to the payload's swing: a pendulum of natural frequency omega
  driven by an acceleration a lags by about a / omega^2, so the robots' acceleration bound is
  min(a_max, quasi_static_m omega_min^2), omega_min the smallest natural frequency along the path.

Steps, per leg between the mission's waypoints (the robots stop at each):

1. Geometry (``aerotow.plan.smoothing``): the polyline, resampled uniformly in u (a step of u
   moves no coordinate more than its checking resolution), is convolved along u with quintic
   B-spline kernels (C4) of half-widths 2-128 checking steps; each sample takes the widest level
   valid around it (at the planned clearance), the levels are blended with a C4 step and
   every sample is checked; where no smoothing is valid the leg falls back to its polyline,
   flown edge by edge with a stop at every corner (straight edges the planner checked: the
   path never leaves Q_M).
2. Time law (``aerotow.plan.timelaw``): a time-optimal path speed bounds every quasi-static
   robot's speed and acceleration as vectors (``margin`` of the limits), and its u(t) is
   convolved in time with a quintic B-spline of ``smooth_s``: a C4 rest-to-rest law.
3. Check (``aerotow.plan.evaluation``): the trajectory is evaluated at 5x the plan rate; the
   robots (from the forces of the model) must keep every sample in Q_M (the validator with the
   sample's wrench: tensions, the plane side, separation, room, obstacles, stability), their
   speeds (finite differences) <= v_max, accelerations <= a_max and thrust
   |m_r (q_dd + g e3) + f_i| <= f_max.
4. Repair. dynamic: the robots that swing with their cables accelerate more than the
   quasi-static ones the law bounds, most where the payload's acceleration changes fast (at the
   corners where the formation reconfigures), so the acceleration bound of step 2 is a function
   of u, lowered only around the samples that fail and raised back where a passing law has
   slack (``_repair``; one bound for the whole mission made one corner slow all of it). Where
   that finds no law (and always for quasi-static), one bound is lowered by bisection and then
   the time scale lambda (u(lambda t)).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError
from aerotow.plan.evaluation import (
    FIXED_POINT,
    MIN_SCALE,
    _dynamic_robots,
    _Eval,
    _evaluate,
    _fastest,
    _passes,
)
from aerotow.plan.forces import ForceChecker, frequencies, geometry
from aerotow.plan.pathopt import reshape_path
from aerotow.plan.smoothing import _polyline_legs, _smooth_leg
from aerotow.plan.splines import minimum_filter1d
from aerotow.plan.timelaw import LAW_GRID, _time_law, leg_grid

OVERSAMPLE = 5


@dataclass(frozen=True)
class TimedPlan:
    """t: (k,) s; states: (k, 3n); robots, velocities, accelerations: (k, n, 3) m, m/s, m/s^2;
    tensions: (k, n) N; forces: (k, n, 3) world N; attachments: (k, n, 3) m; rotation:
    (k, 3, 3); wrenches: (k, 6) body N, N m; payload_acceleration: (k, 3) m/s^2; thrust: (k, n)
    N; fmin_hz: (k,) smallest natural frequency of the all-taut rest (nan: rigid); a_bound: the
    smallest robots' acceleration bound given to the time-optimal pass, m/s^2; blend: the smallest smoothing half-width
    kept (state-resolution steps; 0: a polyline leg); scale: the time scale lambda kept."""

    t: np.ndarray
    states: np.ndarray
    robots: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    tensions: np.ndarray
    forces: np.ndarray
    attachments: np.ndarray
    rotation: np.ndarray
    wrenches: np.ndarray
    payload_acceleration: np.ndarray
    thrust: np.ndarray
    fmin_hz: np.ndarray
    a_bound: float
    blend: float
    scale: float
    model: str


def _attempt(checker, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model):
    """(evaluation, lambda, beta). The time-optimal law of ``topp`` bounds the quasi-static
    robots; where the trajectory fails, the acceleration bound is lowered by beta (bisection in
    [0.15, 1] to 5%: the swing of the dynamic robots adds to their acceleration), and where even
    0.15 fails the time scale lambda. For the dynamic model the law found is then re-timed on
    the robots' dynamic paths (the robots of that evaluation as functions of u, FIXED_POINT
    times), kept where it passes and is faster."""

    def law(beta, Qs=None):
        a = margin * a_bound * beta
        return [
            _time_law(checker, leg, margin * v_max, a, smooth_s, dt,
                      robots=None if Qs is None else Qs[j])
            for j, leg in enumerate(legs)
        ]  # fmt: skip

    def run(beta):
        laws = law(beta)
        ev = _evaluate(checker, legs, laws, 1.0, dt, model)
        return laws, ev, _passes(checker, ev, v_max, a_max)

    laws, ev, ok = run(1.0)
    beta, lam = 1.0, 1.0
    if not ok:
        lo, hi = 0.15, 1.0
        laws, ev, ok = run(lo)
        if not ok:
            ev, lam = _fastest(checker, legs, laws, dt, model, v_max, a_max)
            return ev, lam, lo
        while hi - lo > 0.05:
            mid = 0.5 * (lo + hi)
            m_laws, e, ok = run(mid)
            if ok:
                lo, laws, ev = mid, m_laws, e
            else:
                hi = mid
        beta = lo
    for _ in range(FIXED_POINT if model == "dynamic" else 0):
        laws2 = law(beta, _dynamic_robots(checker, ev, legs))
        e = _evaluate(checker, legs, laws2, 1.0, dt, model)
        if e.t[-1] < ev.t[-1] and _passes(checker, e, v_max, a_max):
            ev = e
    return ev, lam, beta


REPAIR_ITERS = 30

# while no law has passed, the repair goes on past REPAIR_ITERS up to this many iterations:
# where the planned path touches a limit that any motion pushes across (hexagon, planner seed 48:
# two robots 1.0006 m apart against the minimum 1.0 m), the bound there must fall to about
# 0.006 of a_max, some 35 lowering steps at REPAIR_STEP; stopping at 30 sent that seed to the
# global time scale (a 220 s plan where the repair then finds 25.6 s and the quasi-static
# timing 22.2 s). Plans whose repair passed within REPAIR_ITERS are unchanged.
REPAIR_MAX_ITERS = 120

REPAIR_AFTER = 10  # iterations after a first law that passed past REPAIR_ITERS (to raise)

# the repair stops this many iterations after its fastest law so far: past its first passing
# law it alternates between laws that pass and laws that fail (raising where there is slack,
# lowering where that failed), and a faster one comes rarely and by little. Traced on the
# dynamic plans of planner seeds 0-99 of every built-in mission (docs/planning.md): 86 of the
# 600 plans (no seed 0) end 0.34% longer on average (at most 1.6%) than after every iteration
# the repair ran before, and it runs 36% fewer iterations (transport-arena seed 0: 11, not 30)
REPAIR_PATIENCE = 6

REPAIR_FLOOR = 0.7  # the most one repair step lowers a local bound (factor)

REPAIR_STEP = 0.85  # the least it lowers one that fails in Q_M only

REPAIR_RAISE = 1.1  # the most one step raises a local bound where every sample has slack

DYNAMIC_SMOOTH_S = 1.3  # time-smoothing width of the dynamic law, s

QUASI_STATIC_SMOOTH_S = 1.0


def _ratios(
    checker, ev: _Eval, v_max: float, a_max: float, compiled: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """(K,) each sample's largest ratio of a robot's speed, acceleration or thrust to its
    limit, and (K,) whether the sample with its wrench leaves Q_M. The ratios are compiled
    (``aerotow.plan._evaluate_kernel.largest_ratio``: numpy's norms, maxima and divisions in
    its order, the same bits) where ``compiled``."""
    if compiled:
        from aerotow._aot import load

        largest_ratio = load("aerotow.plan._evaluate_kernel").largest_ratio

        r = largest_ratio(
            np.ascontiguousarray(ev.vel), np.ascontiguousarray(ev.racc),
            np.ascontiguousarray(ev.thrust), float(v_max), float(a_max), float(checker.f_max),
        )  # fmt: skip
        return r, checker.codes(ev.states, ev.wrench) != 0
    r = np.linalg.norm(ev.vel, axis=2).max(axis=1) / v_max
    r = np.maximum(r, np.linalg.norm(ev.racc, axis=2).max(axis=1) / a_max)
    r = np.maximum(r, ev.thrust.max(axis=1) / checker.f_max)
    return r, checker.codes(ev.states, ev.wrench) != 0


def _repair(
    checker,
    legs,
    v_max,
    a_max,
    margin,
    smooth_s,
    dt,
    shortcuts: bool = True,
    iters: int | None = None,
):
    """(evaluation, smallest local bound factor) of the fastest dynamic law found by a local
    repair, or (None, 0): the time-optimal pass of ``topp`` is given a per-sample acceleration
    bound s(u) a (s = 1 at first); the law is evaluated with the dynamic robots, and where a
    sample fails (speed, acceleration or thrust over its limit, or outside Q_M) s is lowered by
    the sample's ratio to its limit (between REPAIR_FLOOR and REPAIR_STEP) over the u the
    time smoothing mixes into it (half its width each side), and where a passing law has slack
    everywhere within that window s is raised by up to REPAIR_RAISE (never above 1). Each law
    is C4 (the time smoothing), so only the corners that bind are slowed, not the mission.

    An iteration is a function of the bounds alone, so the repair stops as soon as the bounds
    are ones it met before (a fixed point, or a cycle: from there it would only repeat
    evaluations it has seen, none of them faster than the best), a leg whose bound did not
    change keeps its law, and each leg's robots and their path derivatives are computed once
    (``leg_grid``): the result is the one of all REPAIR_ITERS iterations (REPAIR_MAX_ITERS while
    none passed), bit for bit.
    ``shortcuts=False`` computes every iteration in full, by numpy (the tests' reference).
    ``iters``: at most this many iterations instead (the path re-shaping's coarse cost; without
    REPAIR_PATIENCE, which otherwise ends the repair that many iterations after its best law)."""
    m = LAW_GRID
    scales = [np.ones(m) for _ in legs]
    win = 2 * max(1, round(0.5 * smooth_s / dt)) + 1
    best, best_scale = None, 0.0
    grids = [leg_grid(checker, leg) for leg in legs]
    laws: list = [None] * len(legs)
    used: list = [None] * len(legs)  # the bound each law was made with
    seen: set[bytes] = set()
    passed = 0  # the iteration whose law passed first
    best_it = 0  # the iteration of the fastest law so far
    n_iters = REPAIR_ITERS if iters is None else iters
    for it in range(REPAIR_MAX_ITERS if iters is None else iters):
        late = passed >= n_iters  # the first law passed only past REPAIR_ITERS
        if best is not None and it >= (passed + REPAIR_AFTER if late else n_iters):
            break
        if best is not None and iters is None and it - best_it > REPAIR_PATIENCE:
            break
        key = b"".join(sc.tobytes() for sc in scales)
        if key in seen and shortcuts:
            break
        seen.add(key)
        for j, leg in enumerate(legs):
            if not shortcuts or used[j] is None or not np.array_equal(used[j], scales[j]):
                a = margin * a_max * scales[j]
                laws[j] = _time_law(
                    checker, leg, margin * v_max, a, smooth_s, dt, 0.0,
                    grid=grids[j] if shortcuts else None,
                )  # fmt: skip
                used[j] = scales[j].copy()
        ev = _evaluate(checker, legs, laws, 1.0, dt, "dynamic", compiled=shortcuts)
        r, outside = _ratios(checker, ev, v_max, a_max, compiled=shortcuts)
        bad = (r > 1.0) | outside
        if not bad.any():
            if best is None:
                passed = it
            if best is None or ev.t[-1] < best.t[-1]:
                best, best_scale, best_it = ev, float(min(s.min() for s in scales)), it
            f = np.clip(1.0 / np.maximum(r, 1e-9), 1.0, REPAIR_RAISE)
        else:
            f = np.where(bad, np.clip(1.0 / np.maximum(r, 1e-9), REPAIR_FLOOR, REPAIR_STEP), 1.0)
        f = minimum_filter1d(f, win)
        for j, leg in enumerate(legs):
            sel = ev.leg == j
            idx = np.clip(np.round(ev.u[sel] / leg.U * (m - 1)).astype(int), 0, m - 1)
            fac = np.full(m, np.inf)
            np.minimum.at(fac, idx, f[sel])
            fac = minimum_filter1d(fac, 5)  # grid points between two samples
            fac[~np.isfinite(fac)] = 1.0
            scales[j] = np.minimum(scales[j] * fac, 1.0)
    return best, best_scale


RESHAPE_DT = 0.04  # the coarse time step of the re-shaping's cost, s

RESHAPE_REPAIR_ITERS = 10  # its repair steps


def _coarse_cost(checker, flown, P, v_max, a_max, margin, smooth_s) -> float:
    """Duration (s) the dynamic timing finds for the leg polyline P (k, 3n) on a coarse time
    grid (RESHAPE_DT, RESHAPE_REPAIR_ITERS repair steps; inf where it finds none or the
    smoothing falls back to the polyline): the cost of ``pathopt``'s search."""
    legs = _smooth_leg(checker, P)
    if any(leg.half <= 0 for leg in legs):
        return float("inf")
    ev, _ = _repair(
        flown, legs, v_max, a_max, margin, smooth_s, RESHAPE_DT, iters=RESHAPE_REPAIR_ITERS
    )
    return float("inf") if ev is None else float(ev.t[-1])


def time_path(
    checker: ForceChecker,
    W: np.ndarray,
    v_max: float,
    a_max: float,
    model: str = "dynamic",
    quasi_static_m: float = 0.02,
    margin: float = 0.9,
    rate_hz: float = 100.0,
    fixed: tuple[int, ...] = (),
    smooth_s: float | None = None,
    deviation_m: float = 0.01,
    reshape: int = 0,
) -> TimedPlan:
    """Time the planned polyline W (k, 3n) (see the module docstring); ``fixed``: indices of
    waypoints the path must pass (the robots stop there); smooth_s: the time-smoothing width
    (None: DYNAMIC_SMOOTH_S or QUASI_STATIC_SMOOTH_S); reshape: the dynamic model's vertex
    moves per leg before timing (step 0, ``aerotow.plan.pathopt``; 0: the planner's path)."""
    if model not in ("dynamic", "quasi-static"):
        raise AerotowError(f"timing.model = {model!r}: must be dynamic or quasi-static")
    team = checker.team
    if smooth_s is None:
        smooth_s = DYNAMIC_SMOOTH_S if model == "dynamic" else QUASI_STATIC_SMOOTH_S
    # the timed samples may give up deviation_m of the planned clearance (the dynamic robots
    # swing); the smoothed geometry may not (checked at the planned clearance: a geometry at
    # the reduced one flew square-plate at 0.093 m against clearance_m 0.1)
    flown = checker.with_clearance(max(0.0, checker.clearance - deviation_m))
    cuts = sorted({0, len(W) - 1, *fixed})
    dt = 1.0 / (rate_hz * OVERSAMPLE)
    candidates = [(W, cuts)]
    if model == "dynamic" and reshape > 0:
        # step 0: move the polyline's corners where the robots turn faster (the quasi-static
        # model keeps the planner's path: its swing bound, not the corners, sets its pace)
        W2, cuts2, c0, c1 = reshape_path(
            checker,
            W,
            cuts,
            lambda P: _coarse_cost(checker, flown, P, v_max, a_max, margin, smooth_s),
            reshape,
        )
        if c1 < c0:
            candidates.insert(0, (W2, cuts2))
    ev = None
    for Wc, cc in candidates:
        legs = []
        for i0, i1 in itertools.pairwise(cc):
            legs += _smooth_leg(checker, Wc[i0 : i1 + 1])
        if not legs:
            raise AerotowError("plan: start and goal coincide; nothing to time")
        a_bound = a_max
        if model == "quasi-static":
            us = np.concatenate([leg.spline(np.linspace(0, leg.U, 60)) for leg in legs])
            f = frequencies(team, geometry(checker, us))
            if np.isfinite(f).any():
                a_bound = min(a_max, quasi_static_m * (2 * np.pi * float(np.nanmin(f))) ** 2)
        if model == "dynamic":
            ev, beta = _repair(flown, legs, v_max, a_max, margin, smooth_s, dt)
            scale = 1.0
        if ev is None:
            ev, scale, beta = _attempt(
                flown, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model
            )
        if ev is not None:
            break  # a re-shaped path that cannot be timed in Q_M falls back to the planner's
    if ev is None and any(leg.half > 0 for leg in legs):
        # the smoothed legs cannot be timed in Q_M: fly the polyline, edge by edge
        legs = [p for i0, i1 in itertools.pairwise(cuts)
                for p in _polyline_legs(checker, W[i0 : i1 + 1])]  # fmt: skip
        ev, scale, beta = _attempt(flown, legs, v_max, a_max, a_bound, margin, smooth_s, dt, model)
    if ev is None:
        raise AerotowError(
            f"plan: no time scale down to {MIN_SCALE:g} keeps the {model} trajectory in Q_M and "
            "within the robots' limits"
        )
    k = np.arange(0, len(ev.t), OVERSAMPLE)
    if k[-1] != len(ev.t) - 1:
        k = np.append(k, len(ev.t) - 1)
    g = ev.g
    states = ev.states[k]
    states[0, :], states[-1, :] = W[0], W[-1]
    fmin = frequencies(team, geometry(checker, states))
    return TimedPlan(
        ev.t[k],
        states,
        g.robots[k],
        ev.vel[k],
        ev.racc[k],
        g.tensions[k],
        g.forces[k],
        g.attachments[k],
        g.rotation[k],
        ev.wrench[k],
        ev.acc[k],
        ev.thrust[k],
        fmin,
        a_bound * beta,
        float(min(leg.half for leg in legs)),
        float(scale),
        model,
    )


def rest_to_rest_time(d: np.ndarray, v: float, a: float) -> np.ndarray:
    """Shortest time (s) to move a distance d (m) from rest to rest with speed <= v and
    acceleration <= a: a bang-bang or trapezoidal speed profile."""
    d = np.asarray(d, dtype=float)
    return np.where(d > v * v / a, d / v + v / a, 2.0 * np.sqrt(np.maximum(d, 0.0) / a))


def duration_lower_bound(robots_at_stops: np.ndarray, v_max: float, a_max: float) -> float:
    """A lower bound on any plan's duration (s): robots_at_stops (k, n, 3) are the robots at the
    start, each waypoint where they stop and the goal; each leg takes at least the time its
    farthest-moving robot needs on a straight line at v_max, a_max."""
    d = np.linalg.norm(np.diff(robots_at_stops, axis=0), axis=2)  # (k - 1, n)
    return float(rest_to_rest_time(d, v_max, a_max).max(axis=1).sum())
