"""What happens when in a run: its phases (from the scenario's schedule) and its events (faults,
pushes from the scenario; snaps and recoveries from the summary), for the replay and run.png."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from aerotow.sim.scenario import Scenario

if TYPE_CHECKING:
    from aerotow.sim.schedule import Schedule


@dataclass(frozen=True)
class Phase:
    """One stretch of the schedule: kind in {take-off, move, hold, set-down, landing}; t0, t1 in s."""

    t0: float
    t1: float
    kind: str
    label: str


@dataclass(frozen=True)
class Event:
    """A mark on the timeline: kind in {fault, push, snap}; t (s), t_end (s) for spans, a label."""

    t: float
    kind: str
    label: str
    t_end: float | None = None


def scenario_of_run(run_dir: str | Path, summary: dict | None = None) -> Scenario | None:
    """The scenario of a run folder: its scenario.yaml (the resolved scenario) if present, else the
    built-in scenario named in summary['scenario'], in the control mode summary['control_mode']
    records (None when neither is available). Read by the one reader of run folders,
    ``aerotow.sim.folders``."""
    from aerotow.sim.folders import scenario_of_run as read_scenario_of_run

    return read_scenario_of_run(run_dir, summary)


_PHASES: dict[str, tuple[Phase, ...]] = {}


def phases(sc: Scenario, schedule: Schedule | None = None) -> list[Phase]:
    """The schedule's segments named: take-off before the first hold, moves and holds, then set-down
    (lowering the payload until the feedforward has faded out: the cables released) and landing
    (descent, motors off). schedule: the run's (``RunResult.schedule``); by default it is built
    again from ``sc`` (with the run's model: a few tens of ms)."""
    if schedule is None:
        # the same scenario (every field) has the same schedule: a report of a folder of its runs
        # builds it once
        key = sc.model_dump_json()
        cached = _PHASES.get(key)
        if cached is not None:
            return list(cached)
        from aerotow.sim.setup import setup

        out = phases(sc, setup(sc).schedule)
        if len(_PHASES) >= 64:
            _PHASES.clear()
        _PHASES[key] = tuple(out)
        return out
    segs = schedule.segments
    first_hold = next((k for k, s in enumerate(segs) if s.hold >= 0), len(segs))
    last_hold = max((k for k, s in enumerate(segs) if s.hold >= 0), default=-1)
    out = []
    for k, s in enumerate(segs):
        if s.hold >= 0:
            kind, label = "hold", f"hold {s.hold}"
        elif k < first_hold:
            kind, label = "take-off", "take-off"
        elif k > last_hold:
            # set-down while the cables still carry (some of) the payload's weight, landing after
            kind = "set-down" if (s.ff_from.any() or s.ff_to.any()) else "landing"
            label = kind
        else:
            kind, label = "move", f"move to pose {segs[k + 1].hold if k + 1 < len(segs) else ''}"
        # the last segment lasts to the end of the run (a hold of hold_s = 0 is the whole run)
        t1 = sc.duration if k == len(segs) - 1 else min(s.t1, sc.duration)
        if s.t0 < t1:
            out.append(Phase(float(s.t0), float(t1), kind, label))
    # merge neighbours of the same kind (take-off and set-down are two segments each)
    merged: list[Phase] = []
    for p in out:
        if merged and merged[-1].kind == p.kind and p.kind in ("take-off", "set-down", "landing"):
            merged[-1] = Phase(merged[-1].t0, p.t1, p.kind, p.label)
        else:
            merged.append(p)
    return merged


def events(sc: Scenario | None, summary: dict | None) -> list[Event]:
    """Faults and pushes of the scenario, snaps of the summary, sorted by time."""
    out: list[Event] = []
    if sc is not None:
        for f in sc.faults:
            out.append(
                Event(f.start, "fault", f"fault: robot {f.robot} thrust x{f.thrust_scale:g}", f.end)
            )
        for d in sc.disturbances:
            force = ", ".join(f"{v:g}" for v in d.force)
            out.append(
                Event(
                    d.time,
                    "push",
                    f"push ({force}) N for {d.duration:g} s on the payload",
                    d.time + d.duration,
                )
            )
    for s in (summary or {}).get("snaps", []):
        out.append(Event(float(s["t"]), "snap", f"snap: cable {', '.join(map(str, s['cables']))}"))
    return sorted(out, key=lambda e: e.t)
