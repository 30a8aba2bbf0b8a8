"""Benchmark: planning in Q_M (OMPL 2.0.1 + the compiled validator).

1. ``transport-arena`` and ``reorient`` planned with RRTConnect over seeds 0..N-1: OMPL's solve
   and simplify time (``planning_time_s``, what the issue's < 1 s bar is about) and the success
   rate; also the whole ``plan_mission`` (timing with toppra, uniqueness checks) once.
2. The batched validator in states per second on (a) the states of a planned path's edges at the
   checking resolution (all valid: every test runs, stability included) and (b) states drawn
   uniformly in the planning bounds (most fail early), against a simple per-state baseline: the
   numpy route through the statics modules (``aerotow.plan.reference.reference_codes``), one
   state at a time, on a subsample, in the same run. The codes must agree.

    python bench/plan.py [--seeds 20] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time

import numba
import numpy as np

from aerotow.model import paper_team
from aerotow.plan import _validity_kernel as vk
from aerotow.plan.mission import load_mission
from aerotow.plan.planner import PlanningFailedError, plan_path
from aerotow.plan.reference import reference_codes
from aerotow.plan.run import plan_mission
from aerotow.plan.space import initial_states, space_bounds
from aerotow.plan.validator import Checker, load_kernels


def planning(name: str, seeds: int) -> dict:
    ms = load_mission(name)
    chk = Checker.of(paper_team(), ms)
    load_kernels(chk)
    st = initial_states(chk, ms)
    sp = space_bounds(ms, np.array([s[:6] for s in st]))
    times, fails, paths = [], 0, []
    for seed in range(seeds):
        try:
            p = plan_path(chk, sp, st, "RRTConnect", ms.planner.time_limit_s, True, seed)
            times.append(p.planning_time_s)
            paths.append(p.waypoints)
        except PlanningFailedError:
            fails += 1
    t0 = time.perf_counter()
    plan_mission(ms)
    whole = time.perf_counter() - t0
    return {
        "mission": name,
        "seeds": seeds,
        "success_rate": (seeds - fails) / seeds,
        "planning_time_median_s": float(np.median(times)),
        "planning_time_max_s": float(np.max(times)),
        "plan_mission_s": whole,
        "_paths": paths,
        "_checker": chk,
        "_space": sp,
    }


def rate(fn, n: int, repeat: int = 5, clock=time.perf_counter) -> float:
    """n / best time of ``fn`` (wall clock, or CPU time of all the process's threads with
    ``clock=time.process_time``: on a machine shared with other work the CPU-time rate is what
    the kernel achieves per core, the wall-clock rate what it achieved here)."""
    best = np.inf
    for _ in range(repeat):
        t0 = clock()
        fn()
        best = min(best, clock() - t0)
    return n / best


def validator(res: dict, rng: np.random.Generator) -> dict:
    chk, sp = res["_checker"], res["_space"]
    edges = []
    for W in res["_paths"]:
        for a, b in itertools.pairwise(W):
            k = chk.steps(a, b)
            edges.append(a + np.linspace(0, 1, k + 1)[:, None] * (b - a))
    E = np.concatenate(edges)
    E = np.tile(E, (max(1, 1_000_000 // len(E)), 1))
    U = rng.uniform(sp.lo, sp.hi, (1_000_000, 9))
    out = {}
    for label, S in (("path_edges", E), ("uniform", U)):
        kern = rate(lambda S=S: chk.codes(S), len(S))
        serial = rate(lambda S=S: vk.states_codes(S, *chk.consts), len(S), 3, time.process_time)
        sub = S[rng.choice(len(S), 300, replace=False)]
        t0 = time.perf_counter()
        ref = reference_codes(chk, sub)
        base = len(sub) / (time.perf_counter() - t0)
        assert np.array_equal(ref, chk.codes(sub)), "kernel and numpy route disagree"
        out[label] = {
            "states": len(S),
            "valid_fraction": float(np.mean(chk.codes(S) == 0)),
            "kernel_states_per_s": kern,
            "serial_states_per_cpu_s": serial,
            "per_state_numpy_states_per_s": base,
            "ratio": kern / base,
        }
    # edges one call each, as OMPL's motion validator calls it
    pairs = [(a, b) for W in res["_paths"] for a, b in itertools.pairwise(W)]
    n_states = sum(chk.steps(a, b) + 1 for a, b in pairs)
    out["edge_calls_states_per_s"] = rate(lambda: [chk.edge(a, b) for a, b in pairs], n_states)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    report = {"threads": numba.get_num_threads(), "load_average": list(os.getloadavg())}
    for name in ("transport-arena", "reorient"):
        res = planning(name, args.seeds)
        if name == "transport-arena":
            report["validator"] = validator(res, rng)
        report[name] = {k: v for k, v in res.items() if not k.startswith("_")}
    if args.json:
        print(json.dumps(report))
        return
    for name in ("transport-arena", "reorient"):
        r = report[name]
        print(
            f"{name}: RRTConnect over {r['seeds']} seeds: success {r['success_rate']:.0%}, "
            f"median {r['planning_time_median_s'] * 1e3:.0f} ms, max "
            f"{r['planning_time_max_s'] * 1e3:.0f} ms; whole plan_mission {r['plan_mission_s']:.2f} s"
        )
    print(f"load average {report['load_average']}")
    v = report["validator"]
    for label in ("path_edges", "uniform"):
        r = v[label]
        print(
            f"validator on {label} ({r['valid_fraction']:.0%} valid): "
            f"{r['kernel_states_per_s'] / 1e6:.1f} M states/s on {numba.get_num_threads()} threads "
            f"({r['serial_states_per_cpu_s'] / 1e6:.1f} M per CPU-second, one thread) vs per-state numpy "
            f"{r['per_state_numpy_states_per_s']:.0f} states/s: {r['ratio']:.0f}x"
        )
    print(f"edges one call each: {v['edge_calls_states_per_s'] / 1e6:.1f} M states/s")


if __name__ == "__main__":
    main()
