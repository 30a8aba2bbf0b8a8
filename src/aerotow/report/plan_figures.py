"""Figures of a plan: the path in the room with the obstacles (top and side views), and the
tensions and clearance along time."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from aerotow.plan.connectivity import Connectivity
    from aerotow.plan.run import Plan


def _boxes(ax, plan, i: int, j: int) -> None:
    from matplotlib.patches import Rectangle

    for o in plan.mission.obstacles:
        c, s = np.asarray(o.center), np.asarray(o.size)
        ax.add_patch(Rectangle((c[i] - s[i] / 2, c[j] - s[j] / 2), s[i], s[j], color="0.6"))
    lo, hi = plan.mission.room.min, plan.mission.room.max
    ax.add_patch(Rectangle((lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], fill=False, ec="k"))


def plan_figure(plan: Plan, path: Path) -> Path:
    """plan.png: top and side views (payload, robots, the plate and cables at a dozen times, the
    obstacles and the room), tensions and clearance along time. Drawn for the user's wait: the
    cables as one line collection per view, the margins fixed (no tight_layout: it lays the
    ticks out once more, half the figure's time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    from aerotow.io import atomic_write

    tp = plan.timed
    clear = plan.clearance
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    for ax, (i, j, name) in zip(
        axes[0], ((0, 1, "top view (x, y)"), (0, 2, "side view (x, z)")), strict=False
    ):
        _boxes(ax, plan, i, j)
        ax.plot(tp.states[:, i], tp.states[:, j], "k-", lw=2, label="payload")
        for r in range(plan.team.n):
            ax.plot(
                tp.robots[:, r, i],
                tp.robots[:, r, j],
                lw=1.5,
                label=f"robot {r}",
                color=f"C{r + 1}",
            )
        ks = np.arange(0, len(tp.t), max(1, len(tp.t) // 12))
        att = tp.attachments[ks][:, :, [i, j]]  # (m, n, 2)
        plates = np.concatenate([att, att[:, :1]], axis=1)  # closed polygons
        cables = np.stack([att, tp.robots[ks][:, :, [i, j]]], axis=2).reshape(-1, 2, 2)
        ax.add_collection(LineCollection(list(plates), colors="0.15", linewidths=0.7))
        ax.add_collection(LineCollection(cables, colors="0.55", linewidths=0.4))
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
    axes[0, 0].legend(fontsize=7, loc="upper left")
    ax = axes[1, 0]
    for r in range(plan.team.n):
        ax.plot(tp.t, tp.tensions[:, r], label=f"tension {r}", color=f"C{r + 1}")
    ax.axhline(plan.checker.lambda_max, color="r", ls="--", label="lambda_max")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("N")
    ax.legend(fontsize=7)
    ax = axes[1, 1]
    ax.plot(tp.t, clear, label="clearance (m)")
    ax.axhline(plan.checker.clearance, color="r", ls="--", label="planned (with tracking margin)")
    ax.axhline(plan.mission.limits.clearance_m, color="r", ls=":", label="clearance_m")
    sep = np.linalg.norm(tp.robots[:, :, None] - tp.robots[:, None], axis=-1)
    sep = sep + np.eye(plan.team.n) * 1e9
    ax.plot(tp.t, sep.min(axis=(1, 2)), label="robot separation (m)")
    ax.axhline(plan.checker.d_min, color="k", ls=":", label="d_min")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=7)
    s = plan.summary.to_dict()
    fig.suptitle(
        f"{plan.mission.name}: {s['planner']} {s['planning_time_s'] * 1e3:.0f} ms, "
        f"{s['duration_s']:.1f} s, min clearance {s['min_clearance_m']:.3f} m"
    )
    fig.subplots_adjust(left=0.06, right=0.985, bottom=0.07, top=0.92, wspace=0.15, hspace=0.22)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    plt.close(fig)
    return path


def connectivity_figure(
    result: Connectivity, path: Path, mask: np.ndarray | None = None, axis: np.ndarray | None = None
) -> Path:
    """Counts over the (roll, pitch) grid: raw grid components, components after joining
    fragments by verified paths, tunnels; and optionally a slice of one Q_M mask."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aerotow.io import atomic_write

    panels = [
        (result.grid_components, "grid components (26-neighbourhood)"),
        (result.components, "components after joining fragments"),
        (result.tunnels, "tunnels (b1 of the voxel set)"),
    ]
    k = len(panels) + (mask is not None)
    fig, axes = plt.subplots(1, k, figsize=(4.2 * k, 3.8))
    ext = [result.pitches[0], result.pitches[-1], result.rolls[0], result.rolls[-1]]
    for ax, (data, title) in zip(axes, panels, strict=False):
        im = ax.imshow(data, origin="lower", extent=ext, cmap="viridis", vmin=0, vmax=4)
        for a, r in enumerate(result.rolls):
            for b, p in enumerate(result.pitches):
                ax.text(p, r, str(int(data[a, b])), ha="center", va="center", fontsize=6, color="w")
        ax.set_xlabel("pitch (rad)")
        ax.set_ylabel("roll (rad)")
        ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=axes[len(panels) - 1], shrink=0.8)
    if mask is not None:
        ax = axes[-1]
        mid = mask.shape[2] // 2
        j = int(np.argmax(mask.sum(axis=(0, 1))))
        ax.imshow(
            mask[:, :, j].T,
            origin="lower",
            extent=[axis[0], axis[-1], axis[0], axis[-1]],
            cmap="Greys",
        )
        ax.set_xlabel("x_hat1")
        ax.set_ylabel("y_hat1")
        ax.set_title(f"Q_M slice at y_hat2 = {axis[j]:.2f} (level payload)", fontsize=9)
        del mid
    fig.suptitle(
        f"Q_M of the paper's team, lambda <= m g/2, separation > 1 m, grid {result.grid}^3"
    )
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    plt.close(fig)
    return path


def preload() -> None:
    """Import what ``plan_figure`` needs (matplotlib with the Agg backend, pyplot, and the plan's
    classes, which the plan sent to it unpickles: 0.15 s otherwise spent after the plan is
    timed): a helper process started before the planning runs it while the caller plans
    (``aerotow plan``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot

    import aerotow.plan.run  # noqa: F401
