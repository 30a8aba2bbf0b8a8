"""Benchmark: what the physical-fidelity features cost in simulator speed.

``lift-from-ground`` (take-off, pick-up, hold; 20 s) and ``power-loss-above`` (a robot falls onto
the payload; 12 s), each run with contact pairs between robots and payload, drag and elastic
cables (the defaults) against the same scenario with robot-robot/robot-payload contact and drag
off, interleaved in the same process (the machine's state drifts: compare ratios).
The contact gate (``physics.skip_far_contacts``) skips MuJoCo's collision work while no pair can
touch before the next motion-capture sample, so the extra pairs cost little in the air.

    python bench/fidelity.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json

from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario


def _variant(name: str, full: bool):
    sc = load_scenario(name)
    if full:
        return sc
    physics = sc.physics.model_copy(update={"contact": False, "drag": False})
    return sc.model_copy(update={"physics": physics})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    out = {}
    for name in ("lift-from-ground", "power-loss-above"):
        rtf = {True: [], False: []}
        for _ in range(args.repeat):
            for full in (False, True):
                rtf[full].append(
                    run(_variant(name, full), None, progress=False).summary.real_time_factor
                )
        base, full = max(rtf[False]), max(rtf[True])
        out[name] = {
            "real_time_factor_without": base,
            "real_time_factor_with": full,
            "ratio": full / base,
        }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
