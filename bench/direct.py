"""Benchmark: the direct problem on random valid robot configurations.

For each of ``--configs`` random inverse solutions of the paper's payload (tensions below 0.6 m g,
robots more than 0.7 m apart), find every all-taut equilibrium with the default start set, and
compare with a slow, very dense reference search (20x more sampled orientations, another seed).
Reports seconds per configuration, completeness (found / reference, all and valid-only) and the
Morse check (sum of (-1)^index over critical points, 0 on the closed configuration 3-manifold).
``--slack`` also times the full problem with every taut set.

    python bench/direct.py [--configs 100] [--factor 20]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from aerotow.model import paper_team
from aerotow.statics.direct import DEFAULT_SAMPLES, equilibria, solve_taut_set
from aerotow.statics.normalized import sample_designs
from aerotow.statics.stability import analyze


def configurations(team, k, seed):
    return [sol.robots for _, sol in sample_designs(team, k, seed)]


def features(eqs):
    return np.array([np.concatenate([e.position, e.rotation.ravel()]) for e in eqs]).reshape(-1, 12)


def matched(ref, found):
    a, b = features(ref), features(found)
    if len(a) == 0 or len(b) == 0:
        return 0
    return int((np.abs(a[:, None] - b[None]).max(-1).min(1) < 1e-6).sum())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", type=int, default=100)
    ap.add_argument("--factor", type=int, default=20)
    ap.add_argument(
        "--slack", action="store_true", help="also time the full problem (all taut sets)"
    )
    args = ap.parse_args()
    team = paper_team()
    cfgs = configurations(team, args.configs, seed=2024)
    solve_taut_set(team, cfgs[0], (0, 1, 2))  # compile / load the kernel
    t0 = time.perf_counter()
    fast = [solve_taut_set(team, q, (0, 1, 2)) for q in cfgs]
    t_fast = (time.perf_counter() - t0) / len(cfgs)
    t0 = time.perf_counter()
    ref = [
        solve_taut_set(team, q, (0, 1, 2), samples=args.factor * DEFAULT_SAMPLES, seed=7)
        for q in cfgs
    ]
    t_ref = (time.perf_counter() - t0) / len(cfgs)
    total = sum(len(r) for r in ref)
    got = sum(matched(r, f) for r, f in zip(ref, fast, strict=True))
    extra = sum(len(f) for f in fast) - got
    total_v = sum(sum(e.valid for e in r) for r in ref)
    got_v = sum(matched([e for e in r if e.valid], f) for r, f in zip(ref, fast, strict=True))
    morse_ok = 0
    for q, f in zip(cfgs, fast, strict=True):
        s = sum((-1) ** analyze(team, q, e).signature[1] for e in f)
        morse_ok += s == 0
    result = {
        "configs": len(cfgs),
        "ms_per_config_all_taut": 1e3 * t_fast,
        "ms_per_config_reference": 1e3 * t_ref,
        "reference_equilibria": total,
        "found": got,
        "found_not_in_reference": extra,
        "completeness": got / total,
        "completeness_valid": got_v / max(total_v, 1),
        "morse_sum_zero": morse_ok,
    }
    print(f"direct problem, all cables taut, {len(cfgs)} random valid configurations")
    print(f"  default ({DEFAULT_SAMPLES} orientations): {1e3 * t_fast:7.1f} ms per configuration")
    print(f"  reference ({args.factor}x denser)     : {1e3 * t_ref:7.1f} ms per configuration")
    print(
        f"  completeness: {got}/{total} equilibria ({100 * got / total:.2f}%), valid ones "
        f"{got_v}/{total_v}; {extra} found that the reference missed"
    )
    print(f"  Morse check (sum of (-1)^index = 0): {morse_ok}/{len(cfgs)} configurations")
    if args.slack:
        # completeness of the two-cable rests, on the first 30 configurations
        pairs_ref = pairs_got = 0
        for q in cfgs[:30]:
            for pair in ((0, 1), (0, 2), (1, 2)):
                r = solve_taut_set(team, q, pair, samples=args.factor * DEFAULT_SAMPLES, seed=7)
                f = solve_taut_set(team, q, pair)
                pairs_ref += len(r)
                pairs_got += matched(r, f)
        result["completeness_two_cables"] = pairs_got / max(pairs_ref, 1)
        print(f"  two taut cables (30 configurations x 3 pairs): {pairs_got}/{pairs_ref} found")
        t0 = time.perf_counter()
        for q in cfgs:
            equilibria(team, q)
        result["ms_per_config_with_slack"] = 1e3 * (time.perf_counter() - t0) / len(cfgs)
        print(
            f"  with every slack taut set too: {result['ms_per_config_with_slack']:.1f} ms per configuration"
        )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
