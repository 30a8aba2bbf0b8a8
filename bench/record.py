"""Run a benchmark as a user would and record what it measured, for the docs.

    python bench/record.py NAME -- python bench/sim.py [ARGS...]

runs the command, takes the last JSON object it prints on stdout (every bench script ends with
one), and writes ``bench/results/NAME.json``: the command, the date, the machine (cores, the load
average before and after, Python, platform) and the result. The benchmarks page of the docs is
rendered from these files (``docs/hooks/benchmarks.py``), so no measured number is typed by hand.
The file is written through a temporary name and a rename: an interrupted run leaves the previous
result in place.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def last_json(text: str) -> object:
    """The last JSON object of ``text``: the one starting at the latest line that begins with
    ``{`` and parses (a summary line may follow it)."""
    lines = text.splitlines()
    decoder = json.JSONDecoder()
    for k in range(len(lines) - 1, -1, -1):
        if lines[k].startswith("{"):
            try:
                return decoder.raw_decode("\n".join(lines[k:]))[0]
            except json.JSONDecodeError:
                continue
    raise SystemExit("record: the command printed no JSON object on stdout")


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] != "--":
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    name, command = argv[0], argv[2:]
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    proc = subprocess.run(command, stdout=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    load_after = os.getloadavg()
    sys.stdout.write(proc.stdout)
    if proc.returncode != 0:
        print(
            f"record: {' '.join(command)} exited {proc.returncode}; nothing recorded",
            file=sys.stderr,
        )
        return proc.returncode
    record = {
        "benchmark": name,
        "command": " ".join(command).replace(sys.executable, "python"),
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_s": round(wall, 1),
        "machine": {
            "cpus": os.cpu_count(),
            "load_average_before": [round(x, 2) for x in load_before],
            "load_average_after": [round(x, 2) for x in load_after],
            "python": platform.python_version(),
            "platform": platform.platform(terse=True),
        },
        "result": last_json(proc.stdout),
    }
    RESULTS.mkdir(exist_ok=True)
    tmp = RESULTS / f".{name}.json.tmp"
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(RESULTS / f"{name}.json")
    print(f"record: wrote {RESULTS / (name + '.json')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
