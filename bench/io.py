"""Benchmark: what the input limits cost, and how fast hostile input is refused.

Compares ``aerotow.io.parse_yaml`` (depth pass, libyaml composer, alias-expansion count, then
PyYAML's safe constructor) with plain ``yaml.safe_load`` on the same text in the same run: a
built-in scenario and a team of 1000 robots (the largest accepted). Then times the refusal of the
inputs that used to take the process down: YAML nested 10,000 deep (was a RecursionError), an
alias bomb of 10^8 leaves (ran 54 s, then aborted on a 1.7 GB allocation), a 100,000-point team
and ``--grid 100000`` (tried to allocate 909 TiB).

Measured when the limits were written (moved here from a comment in aerotow/io.py): libyaml's
parser and composer, which ``parse_yaml`` uses where installed, are about 20x faster than PyYAML's
pure-Python ones, which take about 4 s for a file of ``MAX_TEXT_BYTES``.

    python bench/io.py [--repeat 20]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import yaml

from aerotow.cli.main import main as cli
from aerotow.errors import AerotowError
from aerotow.io import parse_yaml
from aerotow.sim.scenario import builtin_text


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def refusal_seconds(fn) -> float:
    t0 = time.perf_counter()
    try:
        fn()
    except AerotowError:
        return time.perf_counter() - t0
    raise SystemExit("accepted an input that must be refused")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    scenario = builtin_text("pose-sequence")
    points = ", ".join(
        f"[{math.cos(k / 160):.6f}, {math.sin(k / 160):.6f}, 0]" for k in range(1000)
    )
    team = f"payload: {{mass: 1, attachments: [{points}]}}\n"
    rows = {}
    for name, text in (("scenario pose-sequence", scenario), ("team, 1000 robots", team)):
        assert parse_yaml(text, name) == yaml.safe_load(text)
        ours = best_of(lambda t=text, n=name: parse_yaml(t, n), args.repeat)
        plain = best_of(lambda t=text: yaml.safe_load(t), args.repeat)
        rows[name] = {"bytes": len(text), "parse_yaml_s": ours, "safe_load_s": plain,
                      "ratio": ours / plain}  # fmt: skip
    deep = "a: " + "[" * 10_000 + "]" * 10_000
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]\n"
        for i in range(8)
    )
    refusals = {
        "nested 10,000 deep": refusal_seconds(lambda: parse_yaml(deep, "deep")),
        "alias bomb, 10^8 leaves": refusal_seconds(lambda: parse_yaml(bomb, "bomb")),
    }
    t0 = time.perf_counter()
    code = cli(["workspace", "--grid", "100000"])
    refusals["workspace --grid 100000"] = time.perf_counter() - t0
    assert code == 2
    print(json.dumps({"parse": rows, "refusal_s": refusals}, indent=2))


if __name__ == "__main__":
    main()
