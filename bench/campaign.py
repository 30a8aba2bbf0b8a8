"""Benchmark: the campaign engine (Dask) against the same runs done one after another here.

1. Scheduler overhead, 1 worker: N runs of ``hover`` lasting about ``--run-s`` seconds of wall
   time each (the duration is calibrated here first), run in this process one after another
   (baseline) and as a campaign on a local cluster of one worker. Overhead = the campaign's
   compute phase (first task submitted to last result in, campaign.json ``compute_s``) / the time
   spent inside its tasks (``task_time_s``, measured in the worker at the same time, so a drifting
   machine load cancels) - 1; against the in-process baseline beside it. The fixed costs (cluster
   start with worker warm-up, cluster close, table and plots) are reported apart.
2. Scaling: 16 such runs on 1 worker and on 2 workers, each a fresh campaign, in the order 1, 2,
   2, 1 (so a drifting machine load cancels): the ratio of the summed whole wall times (cluster
   start, close, table and plots included; bar: <= 0.6) and of the compute phases.
3. Ceiling, in the same run: the same runs in two plain processes at once against one process
   (no Dask), i.e. how much parallel CPU this session gets. On a machine shared with other busy
   sessions (Linux autogroups share the CPU per session) it can be 1x: then no engine scales.
Both in the same run, on the same machine state.

    python bench/campaign.py [--run-s 2] [--runs 16] [--overhead-runs 4] [--ceiling-runs 8]
                             [--no-abba]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from aerotow.campaign import run as run_campaign
from aerotow.sim.runner import run as run_alone
from aerotow.sim.scenario import load_scenario


def calibrate(target_s: float) -> float:
    """Simulated seconds of hover that take about ``target_s`` of wall time here."""
    sc = load_scenario("hover")
    run_alone(sc, None, progress=False, duration=1.0)  # warm: kernels loaded
    t0 = time.perf_counter()
    run_alone(sc, None, progress=False, duration=20.0)
    per_s = (time.perf_counter() - t0) / 20.0
    return round(target_s / per_s, 1)


def plain_runs(duration: float, seeds: list[int]) -> float:
    """Wall time of ``seeds`` hover runs one after another in this process (kernels warm)."""
    sc = load_scenario("hover")
    run_alone(sc, None, progress=False, duration=1.0)
    t0 = time.perf_counter()
    for k in seeds:
        run_alone(sc, None, progress=False, duration=duration, seed=k)
    return time.perf_counter() - t0


def ceiling(duration: float, runs: int) -> float:
    """Wall time of ``runs`` runs split over two plain processes at once / in one process."""
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        pool.submit(plain_runs, 0.1, [0]).result()  # both processes started
        pool.submit(plain_runs, 0.1, [0]).result()
        t0 = time.perf_counter()
        halves = [pool.submit(plain_runs, duration, list(range(k, runs, 2))) for k in (0, 1)]
        for f in halves:
            f.result()
        two = time.perf_counter() - t0
    one = plain_runs(duration, list(range(runs)))
    return two / one


def spec(duration: float, runs: int) -> dict:
    return {"name": "bench", "scenario": "hover", "seeds": runs, "set": {"duration": duration}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run-s", type=float, default=2.0)
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--overhead-runs", type=int, default=4)
    ap.add_argument("--ceiling-runs", type=int, default=8)
    ap.add_argument(
        "--no-abba", dest="abba", action="store_false", help="one campaign per size, not two"
    )
    args = ap.parse_args()
    duration = calibrate(args.run_s)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sc = load_scenario("hover")
        t0 = time.perf_counter()
        for k in range(args.overhead_runs):
            run_alone(sc, tmp / f"alone{k}", progress=False, duration=duration, seed=k)
        base = time.perf_counter() - t0
        run_campaign(spec(duration, args.overhead_runs), tmp / "one", workers=1)
        one = json.loads((tmp / "one" / "campaign.json").read_text())
        work = one["compute_s"]
        overhead = work / one["task_time_s"] - 1.0
        # order 1, 2, 2, 1 workers (ABBA): a machine load that drifts linearly cancels
        walls, compute = {1: 0.0, 2: 0.0}, {1: 0.0, 2: 0.0}
        for k, w in enumerate((1, 2, 2, 1)[: 4 if args.abba else 2]):
            t0 = time.perf_counter()
            run_campaign(spec(duration, args.runs), tmp / f"scale{k}", workers=w)
            walls[w] += time.perf_counter() - t0
            compute[w] += json.loads((tmp / f"scale{k}" / "campaign.json").read_text())["compute_s"]
    parallel = ceiling(duration, args.ceiling_runs)
    result = {
        "run_duration_sim_s": duration,
        "ceiling_2_processes_to_1": parallel,
        "baseline_sequential_s": base,
        "campaign_1_worker_s": one["wall_time_s"],
        "cluster_start_s": one["cluster_start_s"],
        "cluster_close_s": one["cluster_close_s"],
        "compute_1_worker_s": work,
        "task_time_1_worker_s": one["task_time_s"],
        "scheduler_overhead": overhead,
        "overhead_per_run_s": (work - one["task_time_s"]) / args.overhead_runs,
        "compute_vs_in_process": work / base,
        "scaling_runs": args.runs,
        "wall_1_worker_s": walls[1],
        "wall_2_workers_s": walls[2],
        "ratio_2_to_1": walls[2] / walls[1],
        "compute_2_to_1": compute[2] / compute[1],
    }
    print(json.dumps(result, indent=2))
    print(
        f"overhead {100 * overhead:.1f}% of {args.overhead_runs} x {args.run_s:g} s runs "
        f"(bar < 5%; cluster start {one['cluster_start_s']:.1f} s apart); {args.runs} runs: "
        f"2 workers {walls[2]:.1f} s vs 1 worker {walls[1]:.1f} s = {walls[2] / walls[1]:.2f}x "
        f"(bar <= 0.6x; compute phases {compute[2] / compute[1]:.2f}x); ceiling: two plain "
        f"processes {parallel:.2f}x one"
    )


if __name__ == "__main__":
    main()
