"""Digests of simulator logs: the bit-identical bar of refactorings.

Runs every built-in scenario (seed 0, its full duration), a few extra scenarios that exercise
what the built-ins do not (wind with gusts, latency, the payload-aware loop, motor lag, model
mismatch, a four-robot team that takes off and lands) and the lock-step batch, then hashes every
log column (float64 bytes) and the summary's numbers (wall-clock ones left out).

    python bench/digests.py OUT.json              # record
    python bench/digests.py OUT.json --against REF.json   # compare: exits 1 on any difference
    python bench/digests.py OUT.json --keep DIR           # also keep the run folders in DIR
    python bench/digests.py OUT.json --near DIR [--tol 1e-9]   # largest difference from kept logs

Where a change must reorder floating-point operations (bits differ), ``--near`` names every log
column whose largest absolute difference from the kept logs exceeds ``--tol`` and exits 1 then.

``bench/digests_a888afa.json`` holds the digests recorded at commit a888afa (before the simulator
was split into parts) on the development machine; every commit of that refactoring matched it.
The physics changed after it (issue 14: contact pairs, drag, elastic cables, the frame payload, the
new pick-up), so ``bench/digests_f80975e.json`` is the reference for refactorings from f80975e on.
At 686a06a the payload's convex hull began at its lowest index instead of where Qhull began: the
rounding changed (every log within 1.6e-12 of f80975e's but power-loss-above's, 1.5e-4 N there,
measured with ``--near``), and ``bench/digests_686a06a.json`` was the reference from then on.
From 51ea1e4 (issue 18) the logs changed on purpose: runs that start in the air start at the
elastic rest (cables pre-stretched by T l / EA, hold attitudes, integrators at the hold) instead
of on slack cables, and the integrators take the error clamped to ``control.i_rate`` instead of
stopping beyond 0.25 m; ``bench/digests_51ea1e4.json`` is the reference from then on (the
ground-start runs without a fault, lift-from-ground, pose-sequence and square-hover, are
bit-identical to 686a06a's: their errors stay below i_rate).
Another machine or MuJoCo build may round differently: record a reference there first.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parent.parent

EXTRA = {
    "gusty-aware": {
        "name": "gusty-aware",
        "duration": 6.0,
        "wind": {"force": [0.1, -0.05, 0.0], "gust_std": 0.2, "gust_tau": 0.5},
        "rates": {"latency_s": 0.02},
        "control": {"payload_aware": {"enabled": True, "kd": 0.2}},
        "vehicle": {"motor_tau": 0.04},
        "mismatch": {"payload_mass_factor": 1.1},
        "disturbances": [{"time": 2.0, "duration": 0.1, "force": [0.0, 2.0, 0.0]}],
        "faults": [{"robot": 0, "start": 3.0, "end": 3.2, "thrust_scale": 0.5}],
    },
}
WALL = {"wall_time_s", "real_time_factor"}


def _digest_summary(sm) -> dict:
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if k not in WALL}
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v

    return clean(sm)


def _digest_log(path: Path) -> dict:
    t = pq.read_table(path)
    return {
        c: hashlib.sha256(np.ascontiguousarray(t[c].to_numpy()).tobytes()).hexdigest()[:16]
        for c in t.column_names
    } | {"_rows": t.num_rows}


def _logs(path: Path) -> dict:
    try:
        from aerotow.sim import load_run
    except ImportError:
        return _digest_log(path / "log.parquet")
    table, _ = load_run(path)
    return {
        c: hashlib.sha256(np.ascontiguousarray(table[c].to_numpy()).tobytes()).hexdigest()[:16]
        for c in table.columns
    } | {"_rows": len(table)}


def record(keep: Path | None = None) -> dict:
    from aerotow.sim.batch import run_batch
    from aerotow.sim.runner import run
    from aerotow.sim.scenario import builtin_names, load_scenario, scenario_from_dict

    scenarios = {name: load_scenario(name) for name in builtin_names()}
    scenarios["square-hover"] = load_scenario(str(ROOT / "examples" / "square-hover.yaml"))
    scenarios |= {k: scenario_from_dict(v) for k, v in EXTRA.items()}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, sc in scenarios.items():
            d = (keep or Path(tmp)) / name
            res = run(sc, d, progress=False)
            summary = json.loads((d / "summary.json").read_text())
            out[name] = {"log": _logs(d), "summary": _digest_summary(summary)}
            print(name, file=sys.stderr)
            del res
    b = run_batch(load_scenario("hover"), 4, 1.0, seed=0)
    out["batch"] = hashlib.sha256(np.asarray(b.payload_positions).tobytes()).hexdigest()[:16]
    if keep is not None:
        np.save(keep / "batch_payload_positions.npy", np.asarray(b.payload_positions))
    return out


def _leaves(v, key: str = "") -> dict[str, object]:
    """Every leaf of a parsed summary, by its dotted path."""
    if isinstance(v, dict):
        return {
            p: x for k, y in v.items() for p, x in _leaves(y, f"{key}.{k}" if key else k).items()
        }
    if isinstance(v, list):
        return {p: x for i, y in enumerate(v) for p, x in _leaves(y, f"{key}.{i}").items()}
    return {key: v}


def _close(a: object, b: object, tol: float) -> bool:
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool):
        return abs(a - b) <= tol
    return a == b


def near(got_dir: Path, ref_dir: Path, tol: float) -> list[str]:
    """Columns (and the batch) whose largest absolute difference between the logs kept in
    ``got_dir`` and ``ref_dir`` exceeds ``tol``; prints the largest difference of each run."""
    from aerotow.sim import load_run

    bad = []
    for ref in sorted(p for p in ref_dir.iterdir() if p.is_dir()):
        a, _ = load_run(ref)
        b, _ = load_run(got_dir / ref.name)
        if len(a) != len(b) or list(a.columns) != list(b.columns):
            bad.append(f"{ref.name}: shape")
            continue
        worst = 0.0
        for c in a.columns:
            d = float(np.max(np.abs(a[c].to_numpy(float) - b[c].to_numpy(float)), initial=0.0))
            worst = max(worst, d)
            if not d <= tol:
                bad.append(f"{ref.name}: {c} ({d:.2g})")
        sa = _leaves(json.loads((ref / "summary.json").read_text()))
        sb = _leaves(json.loads((got_dir / ref.name / "summary.json").read_text()))
        for k in sorted(set(sa) | set(sb)):
            if k.split(".")[0] not in WALL and not _close(sa.get(k), sb.get(k), tol):
                bad.append(f"{ref.name}: summary {k} ({sa.get(k)} vs {sb.get(k)})")
        print(f"{ref.name}: largest difference {worst:.3g}", file=sys.stderr)
    d = np.max(
        np.abs(
            np.load(got_dir / "batch_payload_positions.npy")
            - np.load(ref_dir / "batch_payload_positions.npy")
        )
    )
    print(f"batch: largest difference {d:.3g}", file=sys.stderr)
    if not d <= tol:
        bad.append(f"batch ({d:.2g})")
    return bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--against", type=Path)
    ap.add_argument("--keep", type=Path, help="keep the run folders here")
    ap.add_argument("--near", type=Path, help="compare against run folders kept here")
    ap.add_argument("--tol", type=float, default=1e-9)
    args = ap.parse_args()
    keep = args.keep
    if args.near is not None and keep is None:
        keep = Path(tempfile.mkdtemp())
    if keep is not None:
        keep.mkdir(parents=True, exist_ok=True)
    got = record(keep)
    args.out.write_text(json.dumps(got, indent=1))
    if args.near:
        bad = near(keep, args.near, args.tol)
        print(f"within {args.tol:g}" if not bad else "DIFFERENT: " + ", ".join(bad))
        sys.exit(1 if bad else 0)
    if args.against:
        ref = json.loads(args.against.read_text())
        bad = []
        for name, r in ref.items():
            g = got.get(name)
            if name == "batch":
                if g != r:
                    bad.append("batch")
                continue
            if g is None:
                bad.append(f"{name}: missing")
                continue
            for k, v in r["summary"].items():
                if g["summary"].get(k) != v:
                    bad.append(f"{name}: summary {k}")
            for c, h in r["log"].items():
                if g["log"].get(c) != h:
                    bad.append(f"{name}: {c}")
        print("identical" if not bad else "DIFFERENT: " + ", ".join(bad))
        sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
