"""Whether a plan's rest is the only stable one: the direct problem at a few samples of the
timed plan (plan.json's ``unique_stable_fraction``).

Kept apart from ``aerotow.plan.run`` and light to import (numpy; the statics inside the
functions), so ``aerotow plan`` forks the helper process that checks it at its very start, before
it imports the planner: the helper imports the direct problem (and scipy's optimisation and
rotations) on the other core while the command imports, searches and times.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from aerotow.model.team import Team
    from aerotow.plan.timing import TimedPlan

UNIQUE_SAMPLES = 5


def unique_samples_of(
    timed: TimedPlan, k: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The k evenly spaced samples (fewer for a short plan) whose rest ``uniqueness_summary``
    checks: times (m,) s, payload positions (m, 3) m, rotations (m, 3, 3), robots (m, n, 3) m."""
    idx = np.unique(np.linspace(0, len(timed.t) - 1, k).round().astype(int))
    return timed.t[idx], timed.states[idx, :3], timed.rotation[idx], timed.robots[idx]


def uniqueness_summary(
    team: Team, t: np.ndarray, positions: np.ndarray, rotations: np.ndarray, robots: np.ndarray
) -> dict:
    """Share of the samples (``unique_samples_of``) where the planned rest is the only stable
    rest (the direct problem, ``aerotow.statics.stability.uniqueness``): plan.json's
    ``unique_stable_fraction``, ``unique_checked_samples``, ``unique_checked_times_s``."""
    from aerotow.model.pose import Pose
    from aerotow.statics.stability import uniqueness

    flags = [
        uniqueness(team, q, Pose(x, R), include_slack=False).unique
        for x, R, q in zip(positions, rotations, robots, strict=True)
    ]
    return {
        "unique_stable_fraction": float(np.mean(flags)),
        "unique_checked_samples": len(t),
        "unique_checked_times_s": np.asarray(t).tolist(),
    }


def preload_uniqueness() -> None:
    """Import the direct problem and warm it (``warm_uniqueness``), for a helper process that
    runs ``uniqueness_summary`` once the plan is timed. Where its kernel is not built yet, the
    planning process builds it (``aerotow.plan.forces.load_kernels``) and this one loads it when
    it checks, instead of building it a second time beside it."""
    import aerotow.statics.direct
    import aerotow.statics.stability  # noqa: F401
    from aerotow._aot import built

    if built("aerotow.statics._direct_kernel"):
        warm_uniqueness()


def warm_uniqueness() -> None:
    """Load the direct problem's kernels (compiled ahead of time) and run its code once, by one
    check of the paper's team hanging on vertical cables, so a helper that runs it while the
    caller plans starts ``uniqueness_summary`` with only the checks left to do. The kernels take
    arrays, so the ones loaded serve every team."""
    from aerotow.model import paper_team

    team = paper_team()
    att = team.payload.attachments - team.payload.com + np.array([0.0, 0.0, 1.0])
    robots = att + team.cable_lengths[:, None] * np.array([0.0, 0.0, 1.0])
    uniqueness_summary(
        team, np.zeros(1), np.array([[0.0, 0.0, 1.0]]), np.eye(3)[None], robots[None]
    )
