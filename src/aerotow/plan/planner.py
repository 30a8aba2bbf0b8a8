"""Planning in Q_M with OMPL (PyPI ``ompl`` 2.0.1): a geometric path of states through the
mission's start and goals.

Space: R^{3n} (``aerotow.plan.space``: payload pose and the free force coordinates), which every
planner accepts (BIT* refuses compound SE3 x R^3 spaces). States are checked by the compiled
kernel (a plain Python callable, one state), edges by a ``MotionValidator`` subclass that
interpolates the whole edge at the checking resolution and checks it in one compiled call.
Planners: RRTConnect (default), RRTstar, BITstar, AORRTC, PRMstar (the asymptotically optimal
ones use their whole time limit). Solutions are simplified by OMPL's path simplifier, which
checks its shortcuts with the same validator.

Seeds: OMPL's generator can be seeded once per process, and every planner and simplifier draws
its own seed from it. So each planning query runs in a forked child that seeds OMPL first and
returns the path through a pipe: the same seed gives the same path whatever ran before in the
parent (which never touches OMPL's generator). Ctrl-C in the parent ends the child and re-raises.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aerotow.errors import AerotowError
from aerotow.plan.forces import ForceChecker as Checker
from aerotow.plan.space import Space


class PlanningFailedError(AerotowError):
    """No path within the time limit (exit status 1 at the CLI)."""


@dataclass(frozen=True)
class GeometricPath:
    """waypoints: (k, 3n) states, the first the start, the last the goal. planning_time_s: OMPL's
    solve (and simplify) time, summed over the legs."""

    waypoints: np.ndarray
    planning_time_s: float
    planner: str
    edges_checked: int
    leg_ends: tuple[int, ...] = ()  # indices into waypoints of the goals reached by each leg


def _solve_leg(
    checker: Checker,
    space: Space,
    s0: np.ndarray,
    s1: np.ndarray,
    planner: str,
    time_limit: float,
    simplify: bool,
    step: float,
) -> tuple[np.ndarray | None, float, int]:
    """Runs in the child: one OMPL query. Returns (waypoints or None, seconds, edges checked)."""
    from ompl import base as ob
    from ompl import geometric as og

    d = len(space.lo)
    # OMPL works in coordinates scaled to one checking resolution of 0.01 each (metres, radians,
    # and the free force coordinates times n l, about a robot's motion), so its range and its
    # distances weigh every coordinate alike
    k = 0.01 / np.asarray(checker.resolution, dtype=float)
    sp = ob.RealVectorStateSpace(d)
    b = ob.RealVectorBounds(d)
    for i in range(d):
        b.setLow(i, float(space.lo[i] * k[i]))
        b.setHigh(i, float(space.hi[i] * k[i]))
    sp.setBounds(b)
    si = ob.SpaceInformation(sp)
    codes = checker.codes
    edge = checker.edge
    count = [0]
    refine = [1]

    def state_valid(s) -> bool:
        return bool(codes(np.array(s[0:d]) / k)[0] == 0)

    class EdgeValidator(ob.MotionValidator):
        def checkMotion(self, a, c, *rest) -> bool:  # noqa: N802 - OMPL's name
            count[0] += 1
            return edge(np.array(a[0:d]) / k, np.array(c[0:d]) / k, refine[0])[0] == 0

    si.setStateValidityChecker(state_valid)
    mv = EdgeValidator(si)
    si.setMotionValidator(mv)
    si.setup()
    ss = og.SimpleSetup(si)
    st, gl = si.allocState(), si.allocState()
    for i in range(d):
        st[i] = float(s0[i] * k[i])
        gl[i] = float(s1[i] * k[i])
    ss.setStartAndGoalStates(st, gl)
    pl = getattr(og, planner)(si)
    if step > 0 and hasattr(pl, "setRange"):
        pl.setRange(step)  # a short range keeps edges inside narrow passages
    ss.setPlanner(pl)
    t0 = time.perf_counter()
    for refine[0] in (1, REFINE):
        W = _search(ss, d, k, s0, s1, time_limit, simplify)
        # an edge checked at the resolution can cross a sliver of invalid states thinner than
        # one step (transport-arena, seed 86: robots closer than the minimum separation over
        # 0.4 of a step, which no timing of the path could then avoid); the path's edges are
        # checked again REFINE times finer, and where one fails the leg is searched again
        # with its edges checked that finely
        if W is None or all(edge(a, b, REFINE)[0] == 0 for a, b in itertools.pairwise(W)):
            break
        ss.clear()
    else:
        W = None
    return W, time.perf_counter() - t0, count[0]


REFINE = 4  # how much finer than the resolution a solved path's edges are checked again


def _search(
    ss, d: int, k: np.ndarray, s0, s1, time_limit: float, simplify: bool
) -> np.ndarray | None:
    """One OMPL solve (and simplification) of the set-up leg: the waypoints (m, 3n) in the
    state's own coordinates, or None."""
    from ompl import base as ob

    # the limit is on this process's CPU time, not the wall clock: on a loaded machine (a
    # campaign, a test suite, other users) the search gets the same work done, so a seed that
    # solves on a quiet machine solves there too and gives the same path. OMPL evaluates the
    # condition in a thread of its own every 10 ms (the planners' threads, PRM's roadmap
    # thread among them, only read its flag); the condition is kept until the child ends with
    # os._exit: destroying it joins that thread, which may be waiting for the GIL
    c0 = time.process_time()
    ptc = ob.PlannerTerminationCondition(lambda: time.process_time() - c0 > time_limit, 0.01)
    _KEEP.append(ptc)
    ss.solve(ptc)
    if not ss.haveExactSolutionPath():
        return None
    if simplify:
        ss.simplifySolution()
    path = ss.getSolutionPath()
    W = np.array([path.getState(i)[0:d] for i in range(path.getStateCount())]) / k
    # the ends are the exact start and goal (OMPL copies them; guard against rounding anyway)
    W[0], W[-1] = s0, s1
    return W


_KEEP: list = []  # the children's termination conditions, never destroyed (see _solve_leg)


def _child(
    conn, checker, space, states, planner, time_limit, simplify, seed, step, parent_pid
) -> None:
    from aerotow._children import end_with_parent

    end_with_parent(parent_pid)  # a parent killed outright (SIGKILL) takes this child along
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides about Ctrl-C
    try:
        from ompl import util as ou

        ou.setLogLevel(ou.LogLevel.LOG_ERROR)
        ou.RNG.setSeed(int(seed) + 1)  # OMPL treats 0 as "no seed"
        legs, total, edges = [], 0.0, 0
        for j in range(len(states) - 1):
            W, dt, n = _solve_leg(
                checker, space, states[j], states[j + 1], planner, time_limit, simplify, step
            )
            total += dt
            edges += n
            if W is None:
                conn.send(("fail", j, total, edges))
                return
            legs.append(W if j == 0 else W[1:])
        ends = tuple(int(x) for x in np.cumsum([len(w) for w in legs]) - 1)
        conn.send(("ok", np.concatenate(legs), total, edges, ends))
    except BaseException as err:  # report anything to the parent rather than die silently
        conn.send(("error", f"{type(err).__name__}: {err}", 0.0, 0))
    finally:
        conn.close()
        os._exit(0)  # skip interpreter teardown (nanobind's leak report, inherited handlers)


def plan_path(
    checker: Checker,
    space: Space,
    states: list[np.ndarray],
    planner: str = "RRTConnect",
    time_limit: float = 1.0,
    simplify: bool = True,
    seed: int = 0,
    step: float = 0.25,
    while_searching: Callable[[], object] | None = None,
) -> GeometricPath:
    """A path through ``states`` (start, then each goal; (3n,) each), leg by leg, each leg within
    ``time_limit`` s; ``step``: the planner's range (state units; 0: OMPL's default);
    ``while_searching``: called in this process once the search runs in its child (work for the
    idle caller, e.g. the timing's imports). Raises PlanningFailedError when a leg has no exact
    solution in time."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(
        target=_child,
        args=(
            child,
            checker,
            space,
            states,
            planner,
            time_limit,
            simplify,
            seed,
            step,
            os.getpid(),
        ),
        daemon=True,
    )
    proc.start()
    child.close()
    try:
        if while_searching is not None:
            while_searching()
        msg = parent.recv()
    except KeyboardInterrupt:
        proc.kill()
        proc.join()
        raise
    except EOFError:
        proc.join()
        raise AerotowError(
            f"planner: the planning process died (exit code {proc.exitcode})"
        ) from None
    proc.join()
    kind = msg[0]
    if kind == "error":
        raise AerotowError(f"planner: {msg[1]}")
    if kind == "fail":
        leg = msg[1]
        raise PlanningFailedError(
            f"planner.time_limit_s = {time_limit:g}: {planner} found no path for leg {leg} "
            f"(state {leg} -> {leg + 1}) within the time limit; raise it or relax the limits"
        )
    return GeometricPath(msg[1], msg[2], planner, msg[3], msg[4])
