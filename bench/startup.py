"""Benchmark: what a user waits for, end to end, against ``python -c "import numpy, mujoco"``.

1. ``aerotow --help``.
2. ``aerotow simulate hover --out DIR --duration 10`` (log, summary, scenario.yaml and the
   figure), and the same with ``--no-plot``; the bar: with its figure within 5x of
   ``python -c "import numpy, mujoco"`` (``simulate_hover_10s_over_import``).
3. The user's run: ``aerotow simulate hover --out DIR --duration 60 --json``, figure included
   (and the same with ``--no-plot``), its real-time factor (over the stepping, the log written as
   it goes, the figure's process importing beside it) against ``mj_step`` alone on the same model
   from the hover state (ground contact off, as in the air; ``bench/_physics.py``: the fastest of
   five 1 s bursts), measured before and after every run; the bar: at least 60%
   (``user_run_share_of_mj_step``). Also the whole command's 60 s over its wall time, and the
   run in CPU time (``user_run_no_plot_cpu_share_of_mj_step``: the 60 s command's CPU time less
   that of a run of one log period, against the ceiling in CPU time), which a loaded machine
   distorts far less than wall time.

Each command is a fresh process (warm caches: one untimed start first, which also writes Python's
bytecode cache, as a user's Python does: ``PYTHONDONTWRITEBYTECODE`` is removed from the commands'
environment where the machine sets it); times are the best of ``--repeat`` tries, as wall time
and as CPU time (user + system, of the command and the processes it waited for), the tries of the
commands compared interleaved. ``simulate`` draws run.png in a second process started before the
run (``aerotow.report.figure_process``), so with the figure its CPU time exceeds its wall time on
two cores; on one core wall time would be about the CPU time.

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


def _best(cmds: dict[str, list[str]], repeat: int) -> dict[str, tuple[float, float]]:
    """Best wall time and best CPU time (user + system, s) of fresh runs of each command, their
    tries interleaved (a burst of load then slows all of them, not one)."""
    for cmd in cmds.values():
        subprocess.run(cmd, check=True, capture_output=True, env=ENV)  # warm caches
    best = {k: (float("inf"), float("inf")) for k in cmds}
    for _ in range(repeat):
        for k, cmd in cmds.items():
            c0, t0 = _children_cpu(), time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=ENV)
            wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
            best[k] = (min(best[k][0], wall), min(best[k][1], cpu))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from _physics import physics_ceiling

    from aerotow.sim import load_scenario

    tmp = Path(tempfile.mkdtemp())
    try:

        def hover(out: str) -> list[str]:
            return [*AEROTOW, "simulate", "hover", "--out", str(tmp / out), "--duration", "10"]

        b = _best(
            {
                "pass": [sys.executable, "-c", "pass"],
                "import": [sys.executable, "-c", "import numpy, mujoco"],
                "help": [*AEROTOW, "--help"],
                "sim": hover("h"),
                "sim_noplot": [*hover("n"), "--no-plot"],
            },
            args.repeat,
        )
        sc = load_scenario("hover")
        physics = [physics_ceiling(sc)]
        rtf: dict[str, list[float]] = {"plot": [], "noplot": []}
        end_to_end = []
        for k in range(3):
            for kind in ("plot", "noplot"):
                out = tmp / f"u{kind}{k}"
                user = [*AEROTOW, "simulate", "hover", "--out", str(out), "--duration", "60"]
                t0 = time.perf_counter()
                done = subprocess.run(
                    [*user, "--json"] + (["--no-plot"] if kind == "noplot" else []),
                    check=True,
                    capture_output=True,
                    env=ENV,
                )
                wall = time.perf_counter() - t0
                rtf[kind].append(json.loads(done.stdout)["real_time_factor"])
                if kind == "plot":
                    end_to_end.append(60.0 / wall)
                    if not (out / "run.png").is_file():
                        raise SystemExit(f"{out}: no run.png written")
                physics.append(physics_ceiling(sc))
        # the same in CPU time, which load inflates far less: the 60 s run's process less a run
        # of one log period's (the same start-up, kernels and log), without the figure (its
        # process draws on the other core), against the ceiling on this thread's CPU clock
        cpu_long, cpu_short = float("inf"), float("inf")
        short = 1.0 / sc.rates.log_hz
        for k in range(3):
            for dur in (60.0, short):
                c0 = _children_cpu()
                subprocess.run(
                    [*AEROTOW, "simulate", "hover", "--out", str(tmp / f"c{dur}{k}")]
                    + ["--duration", str(dur), "--no-plot", "--json"],
                    check=True,
                    capture_output=True,
                    env=ENV,
                )
                c = _children_cpu() - c0
                if dur == 60.0:
                    cpu_long = min(cpu_long, c)
                else:
                    cpu_short = min(cpu_short, c)
        cpu_rtf = (60.0 - short) / (cpu_long - cpu_short)
        cpu_ceiling = max(physics_ceiling(sc, clock=time.thread_time) for _ in range(3))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    ceiling = max(physics)
    user_rtf, user_noplot = max(rtf["plot"]), max(rtf["noplot"])
    imp = b["import"][0]
    result = {
        "python_pass_s": b["pass"][0],
        "import_numpy_mujoco_s": imp,
        "help_s": b["help"][0],
        "simulate_hover_10s_s": b["sim"][0],
        "simulate_hover_10s_no_plot_s": b["sim_noplot"][0],
        "simulate_hover_10s_over_import": b["sim"][0] / imp,
        "simulate_hover_10s_no_plot_over_import": b["sim_noplot"][0] / imp,
        "python_pass_cpu_s": b["pass"][1],
        "import_numpy_mujoco_cpu_s": b["import"][1],
        "help_cpu_s": b["help"][1],
        "simulate_hover_10s_cpu_s": b["sim"][1],
        "simulate_hover_10s_no_plot_cpu_s": b["sim_noplot"][1],
        "user_run_real_time_factor": user_rtf,
        "user_run_no_plot_real_time_factor": user_noplot,
        "user_run_end_to_end_real_time_factor": max(end_to_end),
        "mj_step_real_time_factor": ceiling,
        "mj_step_real_time_factor_each": physics,
        "user_run_share_of_mj_step": user_rtf / ceiling,
        "user_run_no_plot_share_of_mj_step": user_noplot / ceiling,
        "user_run_no_plot_cpu_real_time_factor": cpu_rtf,
        "mj_step_cpu_real_time_factor": cpu_ceiling,
        "user_run_no_plot_cpu_share_of_mj_step": cpu_rtf / cpu_ceiling,
    }
    print(f"end to end, fresh processes (best of {args.repeat})")
    for label, key in (
        ("python -c pass                        ", "pass"),
        ("python -c 'import numpy, mujoco'      ", "import"),
        ("aerotow --help                        ", "help"),
        ("simulate hover --duration 10 (+figure)", "sim"),
        ("simulate hover --duration 10 --no-plot", "sim_noplot"),
    ):
        wall, cpu = b[key]
        print(f"  {label} : {wall:6.2f} s wall, {cpu:6.2f} s CPU ({wall / imp:4.1f}x the import)")
    print(
        f"  user's 60 s hover, log and figure      : {user_rtf:6.1f}x real time, "
        f"{100 * user_rtf / ceiling:.0f}% of mj_step alone ({ceiling:.1f}x, the best of "
        f"{5 * len(physics)} 1 s bursts); --no-plot {user_noplot:.1f}x "
        f"({100 * user_noplot / ceiling:.0f}%); whole command {max(end_to_end):.1f}x"
    )
    print(
        f"  the same in CPU time, --no-plot        : {cpu_rtf:6.1f}x, "
        f"{100 * cpu_rtf / cpu_ceiling:.0f}% of mj_step alone ({cpu_ceiling:.1f}x)"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
