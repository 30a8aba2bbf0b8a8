"""Benchmark: Fig. 9(a) workspace map (tension bound + collisions) on a 201^3 grid.

Compares the compiled grid kernel with the plain numpy reference (one array expression per step,
chunked) in the same run and prints points per second for both and their ratio. The numpy run is
also the correctness check: both masks must be identical.

    python bench/workspace.py [--grid 201] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from aerotow.model import Pose, paper_team
from aerotow.statics import Limits, classify_grid, classify_points


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=201)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    team = paper_team()
    pose = Pose.from_euler([0.0, 0.0, 1.5], 0.0, 0.0, 0.0)
    limits = Limits.fig9(team)
    axis = np.linspace(-1.5, 1.5, args.grid)
    axes = (axis, axis, axis)
    n = args.grid**3
    classify_grid(team, pose, axes, limits)  # compile / load the cached kernel
    t_kernel, mask = best_of(lambda: classify_grid(team, pose, axes, limits), args.repeat)

    def plain():
        g = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1)
        return classify_points(team, pose, g, limits)

    t_numpy, ref = best_of(plain, max(1, args.repeat // 3))
    assert np.array_equal(mask, ref), "kernel and reference disagree"
    result = {
        "grid": args.grid,
        "points": n,
        "valid_fraction": float(mask.mean()),
        "kernel_points_per_s": n / t_kernel,
        "numpy_points_per_s": n / t_numpy,
        "ratio": t_numpy / t_kernel,
    }
    print(f"workspace map {args.grid}^3 = {n:,} points, valid {100 * mask.mean():.3f}%")
    print(f"  numpy reference : {n / t_numpy / 1e6:10.1f} M points/s ({t_numpy * 1e3:8.1f} ms)")
    print(f"  compiled kernel : {n / t_kernel / 1e6:10.1f} M points/s ({t_kernel * 1e3:8.1f} ms)")
    print(f"  ratio           : {t_numpy / t_kernel:10.1f} x")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
