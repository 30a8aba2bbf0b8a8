"""Benchmark: planning in Q_M for any team (OMPL 2.0.1 + the compiled validator + timing).

1. Every built-in mission planned with RRTConnect over seeds 0..N-1: OMPL's solve and simplify
   time (``planning_time_s``, the < 1 s bar) and the success rate of the search.
2. Timed plans counted on the written plan (``plan_mission`` + ``write_plan``, then plan.json
   read back) for seeds 0..T-1 in both timing models (dynamic, quasi-static); with --full,
   T = 100 (the issue's 0-99 count: long).
3. Durations: planned (dynamic and quasi-static, seed 0) against the duration's lower bound.
4. The user's wait: ``aerotow plan transport-arena --out DIR`` end to end against
   ``python -c "import numpy, mujoco"`` in the same run (median of 3 each).
5. The batched validator in states per second against the per-state numpy route through the
   statics modules (``aerotow.plan.forces.reference_codes``) on a subsample; the codes agree.

    python bench/plan.py [--seeds 20] [--timed-seeds 5] [--full] [--json]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from aerotow.plan import _forces_kernel as fk
from aerotow.plan.forces import ForceChecker, load_kernels, reference_codes
from aerotow.plan.mission import builtin_names, load_mission
from aerotow.plan.planner import PlanningFailedError, plan_path
from aerotow.plan.run import mission_team, plan_mission, write_plan
from aerotow.plan.space import initial_states, space_bounds


def planning(name: str, seeds: int) -> dict:
    ms = load_mission(name)
    chk = ForceChecker.of(mission_team(ms), ms, ms.limits.tracking_margin_m)
    load_kernels(chk)
    st = initial_states(chk, ms)
    sp = space_bounds(chk, ms, np.array([s[:6] for s in st]))
    times, fails, paths = [], 0, []
    for seed in range(seeds):
        try:
            p = plan_path(chk, sp, st, "RRTConnect", ms.planner.time_limit_s, True, seed)
            times.append(p.planning_time_s)
            paths.append(p.waypoints)
        except PlanningFailedError:
            fails += 1
    return {
        "mission": name,
        "robots": chk.team.n,
        "seeds": seeds,
        "success_rate": (seeds - fails) / seeds,
        "planning_time_median_s": float(np.median(times)) if times else None,
        "planning_time_max_s": float(np.max(times)) if times else None,
        "_paths": paths,
        "_checker": chk,
        "_space": sp,
    }


def timed(name: str, seeds: int, model: str) -> dict:
    """Seeds whose written plan is solved, and the durations."""
    ms = load_mission(name)
    ms = ms.model_copy(update={"timing": ms.timing.model_copy(update={"model": model})})
    ok, failed, durations, bounds, walls = 0, [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(seeds):
            m = ms.model_copy(update={"planner": ms.planner.model_copy(update={"seed": seed})})
            t0 = time.perf_counter()
            try:
                p = plan_mission(m, unique_samples=0)
                write_plan(p, Path(tmp) / f"{seed}")
                s = json.loads((Path(tmp) / f"{seed}" / "plan.json").read_text())
                if s["solved"]:
                    ok += 1
                    durations.append(s["duration_s"])
                    bounds.append(s["duration_lower_bound_s"])
            except Exception as err:  # counted, with the reason
                failed.append((seed, f"{type(err).__name__}: {err}"[:160]))
            walls.append(time.perf_counter() - t0)
    return {
        "model": model,
        "seeds": seeds,
        "valid_plans": ok,
        "failed": failed,
        "duration_median_s": float(np.median(durations)) if durations else None,
        "duration_seed0_s": durations[0] if durations and 0 not in [f[0] for f in failed] else None,
        "lower_bound_s": bounds[0] if bounds else None,
        "plan_wall_median_s": float(np.median(walls)),
    }


def users_wait(reps: int = 3) -> dict:
    """Wall time of the command against the import baseline, same run."""

    # as a user's Python runs: bytecode written (the machine may set PYTHONDONTWRITEBYTECODE);
    # bench/plan_wait.py measures this wait in more detail (best of N, CPU time, stages)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}

    def run(cmd):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        return time.perf_counter() - t0

    base, cmd = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(reps):
            base.append(run([sys.executable, "-c", "import numpy, mujoco"]))
            cmd.append(run([sys.executable, "-m", "aerotow.cli.main", "plan", "transport-arena",
                            "--out", str(Path(tmp) / str(k))]))  # fmt: skip
    b, c = float(np.median(base)), float(np.median(cmd))
    return {"import_numpy_mujoco_s": b, "plan_command_s": c, "ratio": c / b}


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
    U = rng.uniform(sp.lo, sp.hi, (1_000_000, chk.dim))
    out = {}
    for label, S in (("path_edges", E), ("uniform", U)):
        kern = rate(lambda S=S: chk.codes(S), len(S))
        serial = rate(
            lambda S=S: fk.states_codes(S, fk_empty(), *chk.consts), len(S), 3, time.process_time
        )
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


def fk_empty() -> np.ndarray:
    return np.zeros((0, 6))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--timed-seeds", type=int, default=5)
    ap.add_argument("--full", action="store_true", help="timed plans for seeds 0-99")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    report = {"threads": numba.get_num_threads(), "load_average": list(os.getloadavg())}
    tseeds = 100 if args.full else args.timed_seeds
    for name in builtin_names():
        res = planning(name, args.seeds)
        if name == "transport-arena":
            report["validator"] = validator(res, rng)
        r = {k: v for k, v in res.items() if not k.startswith("_")}
        r["timed"] = {m: timed(name, tseeds, m) for m in ("dynamic", "quasi-static")}
        report[name] = r
        print(json.dumps({name: r}), file=sys.stderr, flush=True)  # progress
    report["users_wait"] = users_wait()
    report["load_average_end"] = list(os.getloadavg())
    if args.json:
        print(json.dumps(report))
        return
    for name in builtin_names():
        r = report[name]
        med = r["planning_time_median_s"]
        print(
            f"{name} ({r['robots']} robots): RRTConnect over {r['seeds']} seeds: success "
            f"{r['success_rate']:.0%}, median {med * 1e3 if med else float('nan'):.0f} ms"
        )
        for m, t in r["timed"].items():
            print(
                f"  {m}: valid timed plans {t['valid_plans']}/{t['seeds']}, median duration "
                f"{t['duration_median_s']} s (lower bound {t['lower_bound_s']} s), median wall "
                f"{t['plan_wall_median_s']:.1f} s; failed {t['failed'][:3]}"
            )
    w = report["users_wait"]
    print(
        f"user's wait: aerotow plan transport-arena {w['plan_command_s']:.2f} s vs import numpy, "
        f"mujoco {w['import_numpy_mujoco_s']:.2f} s: {w['ratio']:.1f}x"
    )
    print(f"load average {report['load_average']} -> {report['load_average_end']}")
    v = report["validator"]
    for label in ("path_edges", "uniform"):
        r = v[label]
        print(
            f"validator on {label} ({r['valid_fraction']:.0%} valid): "
            f"{r['kernel_states_per_s'] / 1e6:.1f} M states/s on {numba.get_num_threads()} threads "
            f"({r['serial_states_per_cpu_s'] / 1e6:.1f} M per CPU-second, one thread) vs per-state "
            f"numpy {r['per_state_numpy_states_per_s']:.0f} states/s: {r['ratio']:.0f}x"
        )
    print(f"edges one call each: {v['edge_calls_states_per_s'] / 1e6:.1f} M states/s")


if __name__ == "__main__":
    main()
