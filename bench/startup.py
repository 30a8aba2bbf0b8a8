"""Benchmark: what a user waits for, end to end, against ``python -c "import numpy, mujoco"``.

1. ``aerotow --help``.
2. ``aerotow simulate hover --out DIR --duration 10`` (log, summary, scenario.yaml and the
   figure), and the same with ``--no-plot``; the bar: with its figure within 5x of
   ``python -c "import numpy, mujoco"`` (``simulate_hover_10s_over_import``: the best try over
   the best; also the median over the median, and the median of each round's try over the
   import tried just before it, ``*_paired``).
3. The user's run: ``aerotow simulate hover --out DIR --duration 60 --json``, figure included
   (and the same with ``--no-plot``), its real-time factor (over the stepping, the log written as
   it goes, the figure's process importing beside it) against ``mj_step`` alone on the same model
   from the hover state (ground contact off, as in the air; ``bench/_physics.py``: the fastest of
   five 1 s bursts), measured before the first run and after every run, so that each run sits
   between two ceilings; the bar: at least 60% (``user_run_share_of_mj_step``, the best run over
   the best ceiling). A shared virtual machine's cores are uneven (the same ``mj_step`` loop
   reads 110-180x real time from burst to burst), so also, as ``bench/envs.py`` does: the median
   run over the median ceiling (``*_median``), and the median of each run over the faster of the
   two ceilings around it (``*_paired``: a run and its ceilings share the machine's state of the
   moment; the ceiling is never the slower one). Also the whole command's 60 s over its wall
   time, and the run in CPU time (``user_run_no_plot_cpu_share_of_mj_step``: the 60 s command's
   CPU time, measured as a 300 s command's less that of a 30 s run, ``kernels.COMPILED_FROM_S``,
   the shortest that loads the same kernels, against the ceiling in CPU time), which a
   loaded machine distorts far less than wall time. A run of 60 s steps with numba's compiled
   kernels, one of 10 s with their pure-Python twins (``aerotow.sim.kernels``: the same numbers,
   without loading numba).

Each command is a fresh process (warm caches: one untimed start first, which also writes Python's
bytecode cache, as a user's Python does: ``PYTHONDONTWRITEBYTECODE`` is removed from the commands'
environment where the machine sets it); times are the best of ``--repeat`` tries, as wall time
and as CPU time (user + system, of the command and the processes it waited for), the tries of the
commands compared interleaved. ``simulate`` draws run.png in a second process started before the
run (``aerotow.report.figure_process``), so with the figure its CPU time exceeds its wall time on
two cores; on one core wall time would be about the CPU time. The load average before and after
is printed: compare ratios, not times.

    python bench/startup.py [--repeat 5] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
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


def _tries(cmds: dict[str, list[str]], repeat: int) -> dict[str, list[tuple[float, float]]]:
    """Wall time and CPU time (user + system, s) of ``repeat`` fresh runs of each command, their
    tries interleaved (a burst of load then slows all of them, not one)."""
    for cmd in cmds.values():
        subprocess.run(cmd, check=True, capture_output=True, env=ENV)  # warm caches
    out: dict[str, list[tuple[float, float]]] = {k: [] for k in cmds}
    for _ in range(repeat):
        for k, cmd in cmds.items():
            c0, t0 = _children_cpu(), time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True, env=ENV)
            out[k].append((time.perf_counter() - t0, _children_cpu() - c0))
    return out


def _median(x) -> float:
    return float(statistics.median(x))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="tries of each short command")
    ap.add_argument("--rounds", type=int, default=5, help="user's 60 s runs of each kind")
    args = ap.parse_args()
    load = [os.getloadavg()[0]]
    from _physics import physics_ceiling

    from aerotow.sim import load_scenario
    from aerotow.sim.kernels import COMPILED_FROM_S

    tmp = Path(tempfile.mkdtemp())
    try:

        def hover(out: str) -> list[str]:
            return [*AEROTOW, "simulate", "hover", "--out", str(tmp / out), "--duration", "10"]

        tries = _tries(
            {
                "pass": [sys.executable, "-c", "pass"],
                "import": [sys.executable, "-c", "import numpy, mujoco"],
                "help": [*AEROTOW, "--help"],
                "sim": hover("h"),
                "sim_noplot": [*hover("n"), "--no-plot"],
            },
            args.repeat,
        )
        b = {k: (min(w for w, _ in v), min(c for _, c in v)) for k, v in tries.items()}
        load.append(os.getloadavg()[0])
        sc = load_scenario("hover")
        physics = [physics_ceiling(sc)]
        rtf: dict[str, list[float]] = {"plot": [], "noplot": []}
        paired: dict[str, list[float]] = {"plot": [], "noplot": []}
        end_to_end = []
        for k in range(args.rounds):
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
                # this run against the faster of the ceilings just before and just after it
                paired[kind].append(rtf[kind][-1] / max(physics[-2], physics[-1]))
        load.append(os.getloadavg()[0])
        # the same in CPU time, which load inflates far less: the 60 s run's process less a 30 s
        # run's (the same start-up, kernels and log), without the figure (its process draws on
        # the other core), against the ceiling on this thread's CPU clock
        cpu_long, cpu_short = float("inf"), float("inf")
        # (the shortest run that also steps with numba's kernels, so that their loading cancels;
        # the long one 300 s: 60 s against 30 s left 0.24 CPU-s of stepping under the start-up's
        # noise of about 0.1 s, and once read a negative difference)
        short, long = COMPILED_FROM_S, 300.0
        for k in range(min(args.rounds, 3)):
            for dur in (long, short):
                c0 = _children_cpu()
                subprocess.run(
                    [*AEROTOW, "simulate", "hover", "--out", str(tmp / f"c{dur}{k}")]
                    + ["--duration", str(dur), "--no-plot", "--json"],
                    check=True,
                    capture_output=True,
                    env=ENV,
                )
                c = _children_cpu() - c0
                if dur == long:
                    cpu_long = min(cpu_long, c)
                else:
                    cpu_short = min(cpu_short, c)
        cpu_rtf = (long - short) / (cpu_long - cpu_short)
        cpu_ceiling = max(physics_ceiling(sc, clock=time.thread_time) for _ in range(3))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    load.append(os.getloadavg()[0])
    ceiling = max(physics)
    user_rtf, user_noplot = max(rtf["plot"]), max(rtf["noplot"])
    imp = b["import"][0]
    sim_over = [w / i for (w, _), (i, _) in zip(tries["sim"], tries["import"], strict=True)]
    noplot_over = [
        w / i for (w, _), (i, _) in zip(tries["sim_noplot"], tries["import"], strict=True)
    ]

    def med(key: str) -> float:
        return _median(w for w, _ in tries[key])

    result = {
        "load_average_1min": [round(x, 2) for x in load],
        "cpus": os.cpu_count(),
        "python_pass_s": b["pass"][0],
        "import_numpy_mujoco_s": imp,
        "help_s": b["help"][0],
        "simulate_hover_10s_s": b["sim"][0],
        "simulate_hover_10s_no_plot_s": b["sim_noplot"][0],
        "simulate_hover_10s_over_import": b["sim"][0] / imp,
        "simulate_hover_10s_over_import_median": med("sim") / med("import"),
        "simulate_hover_10s_over_import_paired": _median(sim_over),
        "simulate_hover_10s_over_import_each": sim_over,
        "simulate_hover_10s_no_plot_over_import": b["sim_noplot"][0] / imp,
        "simulate_hover_10s_no_plot_over_import_paired": _median(noplot_over),
        "python_pass_cpu_s": b["pass"][1],
        "import_numpy_mujoco_cpu_s": b["import"][1],
        "help_cpu_s": b["help"][1],
        "simulate_hover_10s_cpu_s": b["sim"][1],
        "simulate_hover_10s_no_plot_cpu_s": b["sim_noplot"][1],
        "user_run_real_time_factor": user_rtf,
        "user_run_real_time_factor_each": rtf["plot"],
        "user_run_no_plot_real_time_factor": user_noplot,
        "user_run_end_to_end_real_time_factor": max(end_to_end),
        "mj_step_real_time_factor": ceiling,
        "mj_step_real_time_factor_each": physics,
        "user_run_share_of_mj_step": user_rtf / ceiling,
        "user_run_share_of_mj_step_median": _median(rtf["plot"]) / _median(physics),
        "user_run_share_of_mj_step_paired": _median(paired["plot"]),
        "user_run_share_of_mj_step_paired_each": paired["plot"],
        "user_run_no_plot_share_of_mj_step": user_noplot / ceiling,
        "user_run_no_plot_share_of_mj_step_median": _median(rtf["noplot"]) / _median(physics),
        "user_run_no_plot_share_of_mj_step_paired": _median(paired["noplot"]),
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
        f"  simulate --duration 10 over the import  : best {result['simulate_hover_10s_over_import']:.2f}x, "
        f"median {result['simulate_hover_10s_over_import_median']:.2f}x, paired (each try over the "
        f"import just before it) median {result['simulate_hover_10s_over_import_paired']:.2f}x"
    )
    print(
        f"  user's 60 s hover, log and figure      : {user_rtf:6.1f}x real time, "
        f"{100 * user_rtf / ceiling:.0f}% of mj_step alone ({ceiling:.1f}x, the best of "
        f"{5 * len(physics)} 1 s bursts); median {100 * result['user_run_share_of_mj_step_median']:.0f}%, "
        f"paired median {100 * result['user_run_share_of_mj_step_paired']:.0f}% "
        f"({' '.join(f'{100 * x:.0f}' for x in paired['plot'])}); --no-plot {user_noplot:.1f}x "
        f"({100 * user_noplot / ceiling:.0f}%, paired "
        f"{100 * result['user_run_no_plot_share_of_mj_step_paired']:.0f}%); whole command "
        f"{max(end_to_end):.1f}x"
    )
    print(
        f"  the same in CPU time, --no-plot        : {cpu_rtf:6.1f}x, "
        f"{100 * cpu_rtf / cpu_ceiling:.0f}% of mj_step alone ({cpu_ceiling:.1f}x)"
    )
    print(f"  load average (1 min) before, between, after: {result['load_average_1min']}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
