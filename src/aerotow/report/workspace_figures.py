"""Figures of workspace maps in the style of the paper's Fig. 3 and Fig. 9(a)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from aerotow.io import atomic_write
from aerotow.statics.workspace import WorkspaceMap

#: Most boundary points drawn per panel; more would only slow the PNG down.
MAX_POINTS = 25_000


def boundary_points(wmap: WorkspaceMap, seed: int = 0, max_points: int = MAX_POINTS) -> np.ndarray:
    """(k, 3) normalized coordinates of valid cells with an invalid 6-neighbour (the region's skin).

    Subsampled to at most ``max_points`` with a seeded generator so a figure is reproducible.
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


def plot_workspace(
    maps: Sequence[WorkspaceMap],
    path: str | Path,
    titles: Sequence[str] | None = None,
    highlights: np.ndarray | None = None,
    suptitle: str | None = None,
) -> Path:
    """Draw one 3-D panel per map (valid region's boundary in (x_hat1, y_hat1, y_hat2)); write PNG.

    highlights: optional (k, 3) normalized coordinates drawn as black points (Fig. 9(a)).
    """
    n = len(maps)
    fig = Figure(figsize=(5.2 * n, 5.0), dpi=110)
    for p, wmap in enumerate(maps):
        ax = fig.add_subplot(1, n, p + 1, projection="3d")
        pts = boundary_points(wmap)
        if len(pts):
            ax.scatter(
                pts[:, 0],
                pts[:, 1],
                pts[:, 2],
                c=pts[:, 2],
                cmap="viridis",
                s=3,
                alpha=0.6,
                linewidths=0,
                rasterized=True,
            )
        if highlights is not None:
            h = np.atleast_2d(highlights)
            ax.scatter(h[:, 0], h[:, 1], h[:, 2], c="black", s=40, depthshade=False)
        lo, hi = wmap.axes[0][0], wmap.axes[0][-1]
        for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
            setter(lo, hi)
        ax.set_xlabel(r"$\hat{x}_1$")
        ax.set_ylabel(r"$\hat{y}_1$")
        ax.set_zlabel(r"$\hat{y}_2$")
        title = titles[p] if titles else ""
        ax.set_title(
            f"{title}\nvalid {100 * wmap.valid_fraction:.2f}% of {wmap.points:,} points", fontsize=9
        )
        ax.view_init(elev=22, azim=-58)
    if suptitle:
        fig.suptitle(suptitle, fontsize=11)
    fig.tight_layout()
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))
