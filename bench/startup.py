"""Benchmark: what a user waits for, end to end, against ``python -c pass`` in the same run.

1. ``aerotow --help``.
2. ``aerotow simulate hover --out DIR --duration 10`` (log, summary, scenario.yaml and the
   figure), and the same with ``--no-plot``.
3. The user's run: ``aerotow simulate hover --out DIR --duration 60 --no-plot --json``, its
   real-time factor (over the stepping, the log written as it goes) against ``mj_step`` alone on
   the same model from the hover state (ground contact off, as in the air), measured in the same
   run before and after it.

Each command is a fresh process (warm caches: one untimed start first, which also writes Python's
bytecode cache, as a user's Python does: ``PYTHONDONTWRITEBYTECODE`` is removed from the commands'
environment where the machine sets it); times are the best of ``--repeat`` tries, as wall time
and as CPU time (user + system, of the command and the processes it waited for). ``simulate``
draws run.png in a second process started before the run (``aerotow.report.figure_process``), so
with the figure its CPU time exceeds its wall time on two cores; on one core wall time would be
about the CPU time.

    python bench/startup.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

AEROTOW = [sys.executable, "-m", "aerotow.cli.main"]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _best(cmd: list[str], repeat: int) -> tuple[float, float]:
    """Best wall time and best CPU time (user + system, s) of fresh runs of ``cmd``."""
    subprocess.run(cmd, check=True, capture_output=True, env=ENV)  # warm caches
    wall = cpu = float("inf")
    for _ in range(repeat):
        c0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=ENV)
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, _children_cpu() - c0)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from sim import _physics_ceiling

    from aerotow.sim import load_scenario

    tmp = Path(tempfile.mkdtemp())
    try:
        base = _best([sys.executable, "-c", "pass"], args.repeat)
        help_s = _best([*AEROTOW, "--help"], args.repeat)
        hover = [*AEROTOW, "simulate", "hover", "--out", str(tmp / "h"), "--duration", "10"]
        sim_s = _best(hover, args.repeat)
        sim_noplot_s = _best([*hover, "--no-plot"], args.repeat)
        sc = load_scenario("hover")
        user = [*AEROTOW, "simulate", "hover", "--out", str(tmp / "u"), "--duration", "60"]
        physics, rtf = [], []
        for _ in range(3):
            physics.append(_physics_ceiling(sc))
            out = subprocess.run(
                [*user, "--no-plot", "--json"], check=True, capture_output=True, env=ENV
            )
            rtf.append(json.loads(out.stdout)["real_time_factor"])
        physics.append(_physics_ceiling(sc))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result = {
        "python_pass_s": base[0],
        "help_s": help_s[0],
        "simulate_hover_10s_s": sim_s[0],
        "simulate_hover_10s_no_plot_s": sim_noplot_s[0],
        "python_pass_cpu_s": base[1],
        "help_cpu_s": help_s[1],
        "simulate_hover_10s_cpu_s": sim_s[1],
        "simulate_hover_10s_no_plot_cpu_s": sim_noplot_s[1],
        "user_run_real_time_factor": max(rtf),
        "mj_step_real_time_factor": max(physics),
        "user_run_share_of_mj_step": max(rtf) / max(physics),
    }
    print(f"end to end, fresh processes (best of {args.repeat})")
    for label, (wall, cpu) in (
        ("python -c pass                        ", base),
        ("aerotow --help                        ", help_s),
        ("simulate hover --duration 10 (+figure)", sim_s),
        ("simulate hover --duration 10 --no-plot", sim_noplot_s),
    ):
        print(f"  {label} : {wall:6.2f} s wall, {cpu:6.2f} s CPU")
    print(
        f"  user's 60 s hover, log written         : {max(rtf):6.1f}x real time, "
        f"{100 * max(rtf) / max(physics):.0f}% of mj_step alone ({max(physics):.1f}x)"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
