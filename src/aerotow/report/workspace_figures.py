"""Figures of workspace maps in the style of the paper's Fig. 3 and Fig. 9(a)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from aerotow.io import atomic_write
from aerotow.statics.workspace import WorkspaceMap

#: Most boundary points drawn per panel; more would only slow the PNG down.
MAX_POINTS = 25_000


def boundary_points(wmap: WorkspaceMap, seed: int = 0, max_points: int = MAX_POINTS) -> np.ndarray:
    """Normalized coordinates of the valid region's skin: valid cells with an invalid 6-neighbour.

    Drawing the skin instead of every valid cell shows the region's shape in 3-D; cells on the
    grid's faces count as boundary.

    Args:
        wmap: the workspace map.
        seed: seed of the subsample, so a figure is reproducible.
        max_points: most points returned (a seeded subsample beyond that).

    Returns:
        points: (k, 3) rows (x_hat1, y_hat1, y_hat2), dimensionless; (0, 3) when nothing is
            valid.
    """
    m = wmap.mask
    pad = np.pad(m, 1, constant_values=False)
    interior = m.copy()
    for axis in range(3):
        for shift in (-1, 1):
            interior &= np.roll(pad, shift, axis=axis)[1:-1, 1:-1, 1:-1]
    idx = np.argwhere(m & ~interior)
    if len(idx) > max_points:
        idx = idx[np.random.default_rng(seed).choice(len(idx), max_points, replace=False)]
    return (
        np.stack([wmap.axes[d][idx[:, d]] for d in range(3)], axis=1)
        if len(idx)
        else np.zeros((0, 3))
    )


def _pose_text(wmap: WorkspaceMap) -> str:
    r = wmap.pose.position
    roll, pitch, yaw = wmap.pose.euler()
    return (
        f"pose: C = ({r[0]:.3g}, {r[1]:.3g}, {r[2]:.3g}) m, roll {roll:.3g}, pitch {pitch:.3g}, "
        f"yaw {yaw:.3g} rad"
    )


def _inner_ticks(lo: float, hi: float) -> np.ndarray:
    """Round ticks strictly inside (lo, hi): a tick at an end sits on a corner of the 3-D box, where
    the labels of two axes collide."""
    ticks = MaxNLocator(nbins=4).tick_values(lo, hi)
    span = hi - lo
    return ticks[(ticks > lo + 0.08 * span) & (ticks < hi - 0.08 * span)]


def plot_workspace(
    maps: Sequence[WorkspaceMap],
    path: str | Path,
    titles: Sequence[str] | None = None,
    highlights: np.ndarray | Mapping[str, Sequence[float]] | None = None,
    suptitle: str | None = None,
) -> Path:
    """Write ``workspace_figure`` to ``path`` (PNG, temporary file then rename).

    Args:
        maps: the maps, one panel each.
        path: the PNG file to write.
        titles: one title per map (None: none).
        highlights: configurations to mark, as in ``workspace_figure``.
        suptitle: a title over all panels.

    Returns:
        path: the PNG written.

    Raises:
        AerotowError: the file cannot be written.
    """
    fig = workspace_figure(maps, titles, highlights, suptitle)
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))


def workspace_figure(
    maps: Sequence[WorkspaceMap],
    titles: Sequence[str] | None = None,
    highlights: np.ndarray | Mapping[str, Sequence[float]] | None = None,
    suptitle: str | None = None,
) -> Figure:
    """One 3-D panel per map: the valid region's boundary in (x_hat1, y_hat1, y_hat2).

    The paper's Fig. 3 and Fig. 9(a). Each panel states the payload pose of its map and the valid
    fraction; a colour bar gives y_hat2, the colour of the boundary points
    (``boundary_points``).

    Args:
        maps: the maps, one panel each.
        titles: one title per map (None: none).
        highlights: configurations drawn as numbered black dots (Fig. 9(a)), with a key of
            labels and coordinates below the panel: (k, 3) normalized coordinates, or a
            mapping label -> (3,) coordinates.
        suptitle: a title over all panels.

    Returns:
        figure: the matplotlib ``Figure`` (no pyplot state; save it or embed it).
    """
    n = len(maps)
    if highlights is not None and not isinstance(highlights, Mapping):
        h = np.atleast_2d(np.asarray(highlights, dtype=float))
        highlights = {f"({v[0]:+.2f}, {v[1]:+.2f}, {v[2]:+.2f})": v for v in h}
    fig = Figure(figsize=(5.6 * n, 5.4), dpi=110)
    for p, wmap in enumerate(maps):
        ax = fig.add_subplot(1, n, p + 1, projection="3d")
        ax.computed_zorder = False  # draw the configuration dots over the cloud, in call order
        pts = boundary_points(wmap)
        lo, hi = wmap.axes[0][0], wmap.axes[0][-1]
        if len(pts):
            sc = ax.scatter(
                pts[:, 0],
                pts[:, 1],
                pts[:, 2],
                c=pts[:, 2],
                cmap="viridis",
                s=3,
                alpha=0.6,
                linewidths=0,
                rasterized=True,
                vmin=wmap.axes[2][0],
                vmax=wmap.axes[2][-1],
            )
            cbar = fig.colorbar(sc, ax=ax, shrink=0.55, pad=0.12)
            cbar.set_label(r"$\hat{y}_2$ (colour of the boundary)", fontsize=8)
            cbar.ax.tick_params(labelsize=7)
        if highlights:
            # numbers on the dots (close dots would make long labels collide), the key below
            key = []
            for j, (label, v) in enumerate(highlights.items(), start=1):
                v = np.asarray(v, dtype=float)
                ax.scatter(
                    [v[0]], [v[1]], [v[2]], c="black", s=40, depthshade=False, edgecolors="white"
                )
                ax.text(
                    v[0],
                    v[1],
                    v[2] + 0.06 * (hi - lo),
                    str(j),
                    fontsize=8,
                    weight="bold",
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
                )
                coords = f"({v[0]:+.2f}, {v[1]:+.2f}, {v[2]:+.2f})"
                key.append(f"{j}: {label}" + ("" if label == coords else f" {coords}"))
            ax.text2D(0.0, -0.02, "\n".join(key), transform=ax.transAxes, fontsize=7, va="top")
        for k, (setter, axis) in enumerate(
            ((ax.set_xlim, ax.xaxis), (ax.set_ylim, ax.yaxis), (ax.set_zlim, ax.zaxis))
        ):
            a_lo, a_hi = wmap.axes[k][0], wmap.axes[k][-1]
            setter(a_lo, a_hi)
            axis.set_ticks(_inner_ticks(a_lo, a_hi))
        ax.tick_params(labelsize=7, pad=1)
        ax.set_xlabel(r"$\hat{x}_1$")
        ax.set_ylabel(r"$\hat{y}_1$")
        ax.set_zlabel(r"$\hat{y}_2$")
        title = titles[p] if titles else ""
        ax.set_title(
            f"{title}\n{_pose_text(wmap)}\nvalid {100 * wmap.valid_fraction:.2f}% of "
            f"{wmap.points:,} points",
            fontsize=8,
        )
        ax.view_init(elev=22, azim=-58)
    if suptitle:
        fig.suptitle(suptitle, fontsize=11)
    fig.tight_layout()
    return fig
