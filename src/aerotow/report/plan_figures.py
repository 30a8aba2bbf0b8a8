"""Figures of a plan: the path in the room with the obstacles (top and side views), and the
tensions and clearance along time."""

from __future__ import annotations

import contextlib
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
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
        step = max(1, len(tp.t) // 12)
        for k in range(0, len(tp.t), step):
            tri = np.vstack([tp.attachments[k], tp.attachments[k][:1]])
            ax.plot(tri[:, i], tri[:, j], color="0.15", lw=0.7)
            for r in range(plan.team.n):
                ax.plot(
                    [tp.attachments[k, r, i], tp.robots[k, r, i]],
                    [tp.attachments[k, r, j], tp.robots[k, r, j]],
                    color="0.55",
                    lw=0.4,
                )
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
    fig.tight_layout()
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


class PlanFigureProcess:
    """plan.png drawn by a forked process that imports matplotlib while the caller plans (the
    import takes about as long as the planning): ``draw`` sends it the plan and waits for the
    file; ``close`` ends it (nothing drawn). Where no process can be forked the figure is drawn
    in the caller's process. Ctrl-C is the caller's: the child ignores it and dies with it."""

    def __init__(self) -> None:
        import multiprocessing as mp

        try:
            ctx = mp.get_context("fork")
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(target=_figure_child, args=(child,), daemon=True)
            self._proc.start()
            child.close()
        except (OSError, ValueError):
            self._proc = None

    def draw(self, plan: Plan, path: Path) -> Path:
        from aerotow.errors import AerotowError

        if self._proc is None or not self._proc.is_alive():
            return plan_figure(plan, path)
        self._conn.send((plan, str(path)))
        try:
            msg = self._conn.recv()
        except EOFError:
            msg = ("error", f"the figure process died (exit code {self._proc.exitcode})")
        self._proc.join(5)
        if msg[0] != "ok":
            raise AerotowError(f"plan.png: {msg[1]}")
        return Path(path)

    def close(self) -> None:
        if self._proc is None:
            return
        if self._proc.is_alive():
            with contextlib.suppress(OSError, ValueError):
                self._conn.send(None)
            self._proc.join(2)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        self._conn.close()
        self._proc = None


def _figure_child(conn) -> None:
    import os
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot  # the import is the point: done while the caller plans

        msg = conn.recv()
        if msg is not None:
            plan, path = msg
            try:
                plan_figure(plan, Path(path))
                conn.send(("ok",))
            except BaseException as err:  # report anything to the caller
                conn.send(("error", f"{type(err).__name__}: {err}"))
    except (EOFError, OSError):
        pass
    finally:
        os._exit(0)  # skip the inherited interpreter's teardown
