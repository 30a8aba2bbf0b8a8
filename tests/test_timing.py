"""The dynamic timing's local repair against one bound for the whole path, on the same legs.

The path is transport-arena-fast's (robots 2 m/s, 2 m/s^2, a 1.4 m gap where the formation
turns): the repaired law must pass every check at every sample (speeds, accelerations and
thrust by finite differences of the dynamic robots, Q_M with each sample's wrench) and be
clearly faster than lowering one acceleration bound until the worst corner passes; only the
stretches around the corners that bind are slowed, so somewhere the repaired law keeps the
full bound.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from aerotow.plan import evaluation, pathopt, planner, timing
from aerotow.plan.forces import ForceChecker, load_kernels
from aerotow.plan.mission import load_mission
from aerotow.plan.planner import plan_path
from aerotow.plan.run import mission_team
from aerotow.plan.smoothing import _smooth_leg
from aerotow.plan.space import initial_states, space_bounds


@pytest.fixture(scope="module")
def fast_legs():
    ms = load_mission("transport-arena-fast")
    checker = ForceChecker.of(mission_team(ms), ms, ms.limits.tracking_margin_m)
    load_kernels(checker)
    states = initial_states(checker, ms)
    space = space_bounds(checker, ms, np.array([s[:6] for s in states]))
    p = ms.planner
    path = plan_path(checker, space, states, p.name, p.time_limit_s, p.simplify, 0, p.range)
    flown = checker.with_clearance(checker.clearance - 0.01)
    W = path.waypoints
    cuts = sorted({0, len(W) - 1, *path.leg_ends})
    legs = [
        leg for i0, i1 in itertools.pairwise(cuts) for leg in _smooth_leg(checker, W[i0 : i1 + 1])
    ]
    return ms, flown, legs, checker, W, cuts


def test_local_repair_beats_one_bound_and_passes_everywhere(fast_legs):
    ms, flown, legs, *_ = fast_legs
    v, a = ms.robot_limits.v_max, ms.robot_limits.a_max
    dt = 1.0 / (ms.timing.rate_hz * timing.OVERSAMPLE)
    margin = ms.timing.margin
    ev, smallest = timing._repair(flown, legs, v, a, margin, timing.DYNAMIC_SMOOTH_S, dt)
    assert ev is not None
    # every sample within the limits, recomputed here from the evaluation's robots
    vel = np.gradient(ev.g.robots, dt, axis=0)
    acc = np.gradient(vel, dt, axis=0)
    assert np.linalg.norm(vel, axis=2).max() <= v
    assert np.linalg.norm(acc, axis=2)[1:-1].max() <= a * 1.001
    assert ev.thrust.max() <= flown.f_max
    assert (flown.codes(ev.states, ev.wrench) == 0).all()
    assert evaluation._passes(flown, ev, v, a)
    # one bound for the whole path (bisection, the previous method) on the same legs
    one, _lam, beta = timing._attempt(
        flown, legs, v, a, a, margin, timing.DYNAMIC_SMOOTH_S, dt, "dynamic"
    )
    assert one is not None and evaluation._passes(flown, one, v, a)
    assert ev.t[-1] < 0.8 * one.t[-1], (ev.t[-1], one.t[-1])
    # slowed locally: the smallest local bound is well below the single one somewhere, yet the
    # robots reach more of their acceleration limit than under the single bound
    assert smallest < beta
    assert np.linalg.norm(ev.racc, axis=2).max() > np.linalg.norm(one.racc, axis=2).max()


def test_reshaped_path_times_within_a_third_of_quasi_static(fast_legs):
    """Step 0 (``aerotow.plan.pathopt``) on the same planner path: the re-shaped polyline keeps
    its ends, stays valid vertex by vertex and edge by edge (at the planner's refined check),
    and its dynamic timing lasts at most a third of the planner's path timed quasi-statically
    (the issue's bar; 10.1 s, 0.40 of it, without the re-shaping) and clearly less than the
    planner's path timed dynamically."""
    ms, flown, _legs, checker, W, cuts = fast_legs
    v, a, tm = ms.robot_limits.v_max, ms.robot_limits.a_max, ms.timing
    assert tm.reshape_moves > 0
    W2, cuts2, c0, c1 = pathopt.reshape_path(
        checker,
        W,
        cuts,
        lambda P: timing._coarse_cost(checker, flown, P, v, a, tm.margin, timing.DYNAMIC_SMOOTH_S),
        tm.reshape_moves,
    )
    assert c1 < 0.85 * c0, (c0, c1)
    # deterministic: the same search again (fewer moves, to keep the test short) gives the same
    # vertices twice
    again = [
        pathopt.reshape_path(
            checker,
            W,
            cuts,
            lambda P: timing._coarse_cost(
                checker, flown, P, v, a, tm.margin, timing.DYNAMIC_SMOOTH_S
            ),
            12,
        )[0]
        for _ in range(2)
    ]
    assert np.array_equal(again[0], again[1])
    assert W2.shape == W.shape and cuts2 == cuts
    assert np.array_equal(W2[cuts], W[cuts])  # the stops never move
    assert (checker.codes(W2) == 0).all()
    assert all(checker.edge(p, q, planner.REFINE)[0] == 0 for p, q in itertools.pairwise(W2))
    args = (v, a)
    rest = (tm.quasi_static_m, tm.margin, tm.rate_hz, tuple(cuts[1:]))
    fast = timing.time_path(checker, W, *args, "dynamic", *rest, reshape=tm.reshape_moves)
    plain = timing.time_path(checker, W, *args, "dynamic", *rest)
    slow = timing.time_path(checker, W, *args, "quasi-static", *rest)
    # the timed plan is the re-shaped path's (the same search, deterministic)
    assert np.allclose(fast.states[0], W[0]) and np.allclose(fast.states[-1], W[-1])
    assert fast.t[-1] <= slow.t[-1] / 3.0, (fast.t[-1], slow.t[-1])
    assert fast.t[-1] < 0.85 * plain.t[-1], (fast.t[-1], plain.t[-1])
    assert (flown.codes(fast.states, fast.wrenches) == 0).all()


def test_repair_goes_on_while_no_law_has_passed(fast_legs, monkeypatch):
    """Stopped after REPAIR_ITERS iterations with no law passed, the repair gives up (the
    mission then falls back to one bound and a time scale: hexagon seed 48 gave a 220 s plan
    that way); allowed to go on while none has passed, it finds a law that passes everywhere,
    and then stops REPAIR_AFTER iterations after the first one that passed."""
    ms, flown, legs, *_ = fast_legs
    v, a = ms.robot_limits.v_max, ms.robot_limits.a_max
    dt = 1.0 / (ms.timing.rate_hz * timing.OVERSAMPLE)
    args = (flown, legs, v, a, ms.timing.margin, timing.DYNAMIC_SMOOTH_S, dt)
    evals = []
    evaluate = timing._evaluate

    def count(*a, **kw):
        evals.append(1)
        return evaluate(*a, **kw)

    monkeypatch.setattr(timing, "_evaluate", count)
    monkeypatch.setattr(timing, "REPAIR_ITERS", 1)  # the first law (no local bound) fails here
    monkeypatch.setattr(timing, "REPAIR_MAX_ITERS", 1)
    assert timing._repair(*args) == (None, 0.0)
    monkeypatch.setattr(timing, "REPAIR_MAX_ITERS", 120)
    evals.clear()
    ev, smallest = timing._repair(*args)
    assert ev is not None and 0.0 < smallest < 1.0
    assert evaluation._passes(flown, ev, v, a)
    assert (flown.codes(ev.states, ev.wrench) == 0).all()
    assert timing.REPAIR_AFTER < len(evals) < 120
