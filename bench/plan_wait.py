"""Benchmark: the user's wait for ``aerotow plan transport-arena --out DIR`` (issue 21's bar: within
6x of ``python -c "import numpy, mujoco"``), end to end, its files and figure included.

Fresh processes with warm caches (one untimed run of each first: Python's bytecode and the
kernels compiled ahead of time, ``aerotow._aot``, written; ``PYTHONDONTWRITEBYTECODE`` is
removed from the commands' environment where the machine sets it, as a user's Python writes
bytecode), the command and the baseline interleaved,
best of ``--repeat`` each, as wall time and as CPU time (user + system of the command and the
processes it waited for: the OMPL child and the two helpers that draw plan.png and check the
uniqueness of the planned rest beside it, so on two cores its CPU time exceeds its wall time;
the flight's length is computed in the command's own process from the plan's values). Then
one run in a fresh process with a wall and CPU clock around each stage of the command's own
process (imports, the kernels, OMPL with the timing's routines loaded while it searches, timing,
clearance, writing, the flight's length, the wait for each helper).

    python bench/plan_wait.py [--repeat 5] [--mission transport-arena]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
BASELINE = [sys.executable, "-c", "import numpy, mujoco"]

# the command in a fresh process with clocks around its stages (functions wrapped by name)
STAGES = r"""
import json, sys, time
T0, C0 = time.perf_counter(), time.process_time()
rows = []
def mark(name, w, c):
    rows.append({"stage": name, "wall_s": time.perf_counter() - w, "cpu_s": time.process_time() - c})
import aerotow.cli.main as M
import aerotow.plan.run as R
import aerotow._children as C
mark("imports (cli, plan)", T0, C0)
def wrap(mod, name, label):
    f = getattr(mod, name)
    def g(*a, **k):
        w, c = time.perf_counter(), time.process_time()
        try:
            return f(*a, **k)
        finally:
            mark(label, w, c)
    setattr(mod, name, g)
for name, label in [("load_kernels", "kernels loaded (ahead of time)"), ("initial_states", "start, goal"),
                    ("plan_path", "OMPL search (child)"), ("time_path", "smoothing and timing"),
                    ("min_clearance", "clearance of the samples"), ("write_table", "plan.parquet"),
                    ("flight_duration", "flight's length (schedule)"),
                    ("write_documents", "plan.json, scenario.yaml")]:
    wrap(R, name, label)
result = C.Helper.result
def waited(self):
    w, c = time.perf_counter(), time.process_time()
    try:
        return result(self)
    finally:
        mark("wait for " + self._fn.__name__ + " (helper)", w, c)
C.Helper.result = waited
code = M.main(["plan", sys.argv[1], "--out", sys.argv[2]])
mark("total", T0, C0)
print(json.dumps({"rc": code, "stages": rows}))
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(cmd: list[str]) -> tuple[float, float]:
    c0, t0 = _children_cpu(), time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=ENV)
    return time.perf_counter() - t0, _children_cpu() - c0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--mission", default="transport-arena")
    args = ap.parse_args()
    load0 = list(os.getloadavg())
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "aerotow.cli.main", "plan", args.mission, "--out"]
        _run(BASELINE)  # warm caches
        _run([*command, str(Path(tmp) / "warm")])
        base_w, base_c, cmd_w, cmd_c = [], [], [], []
        for k in range(args.repeat):
            w, c = _run(BASELINE)
            base_w.append(w)
            base_c.append(c)
            w, c = _run([*command, str(Path(tmp) / str(k))])
            cmd_w.append(w)
            cmd_c.append(c)
            print(f"try {k}: baseline {base_w[-1]:.2f} s, plan {cmd_w[-1]:.2f} s", file=sys.stderr)
        out = subprocess.run(
            [sys.executable, "-c", STAGES, args.mission, str(Path(tmp) / "stages")],
            check=True,
            capture_output=True,
            text=True,
            env=ENV,
        )
        stages = json.loads(out.stdout.strip().splitlines()[-1])["stages"]
    report = {
        "mission": args.mission,
        "repeat": args.repeat,
        "import_numpy_mujoco_s": min(base_w),
        "plan_command_s": min(cmd_w),
        "ratio": min(cmd_w) / min(base_w),
        "bar_ratio": 6.0,
        "import_numpy_mujoco_cpu_s": min(base_c),
        "plan_command_cpu_s": min(cmd_c),
        "cpu_ratio": min(cmd_c) / min(base_c),
        "plan_command_median_s": sorted(cmd_w)[len(cmd_w) // 2],
        "import_median_s": sorted(base_w)[len(base_w) // 2],
        "stages": [
            {k: (round(v, 3) if isinstance(v, float) else v) for k, v in r.items()} for r in stages
        ],
        "load_average": load0,
        "load_average_end": list(os.getloadavg()),
    }
    for r in stages:
        print(
            f"  {r['stage']:34s} wall {r['wall_s']:6.3f} s  cpu {r['cpu_s']:6.3f} s",
            file=sys.stderr,
        )
    print(
        f"aerotow plan {args.mission}: {report['plan_command_s']:.2f} s (CPU "
        f"{report['plan_command_cpu_s']:.2f} s) vs import numpy, mujoco "
        f"{report['import_numpy_mujoco_s']:.2f} s (CPU {report['import_numpy_mujoco_cpu_s']:.2f} s): "
        f"{report['ratio']:.1f}x wall, {report['cpu_ratio']:.1f}x CPU (bar 6x); load "
        f"{load0[0]:.1f} -> {report['load_average_end'][0]:.1f}",
        file=sys.stderr,
    )
    print(json.dumps(report))


if __name__ == "__main__":
    main()
