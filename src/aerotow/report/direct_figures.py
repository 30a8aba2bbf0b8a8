"""Figures and tables of the direct problem in the style of the paper's Fig. 4(b) and Table I."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from scipy.spatial import ConvexHull

from aerotow.io import atomic_write
from aerotow.statics.stability import Rest


def _outline(points: np.ndarray) -> np.ndarray:
    """Closed outline (k+1, 3) of coplanar attachment points, in hull order."""
    if len(points) == 3:
        idx = [0, 1, 2]
    else:
        c = points.mean(axis=0)
        _, _, vt = np.linalg.svd(points - c)
        uv = (points - c) @ vt[:2].T
        idx = list(ConvexHull(uv).vertices)
    return points[idx + idx[:1]]


def plot_equilibria(
    robots: np.ndarray, rests: Sequence[Rest], path: str | Path, title: str = ""
) -> Path:
    """3-D picture of every all-taut equilibrium: payload outline, cables, robots; stable ones bold.

    robots: (n, 3) world, m. Writes a PNG atomically.
    """
    fig = Figure(figsize=(7.5, 6.5), dpi=110)
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    q = np.asarray(robots)
    ax.scatter(q[:, 0], q[:, 1], q[:, 2], c="black", s=60, depthshade=False, label="robots")
    colors = [
        "tab:blue",
        "tab:green",
        "tab:purple",
        "tab:brown",
        "tab:pink",
        "tab:gray",
        "tab:olive",
        "tab:cyan",
        "tab:red",
    ]
    shown = [r for r in rests if r.equilibrium.taut.all()]
    for k, rest in enumerate(shown):
        e = rest.equilibrium
        stable = rest.stability.stable
        col = "tab:orange" if stable else colors[k % len(colors)]
        lw = 3.0 if stable else 1.0
        ring = _outline(e.attachments)
        ax.plot(
            ring[:, 0],
            ring[:, 1],
            ring[:, 2],
            color=col,
            lw=lw,
            label=f"{k + 1}: {'stable' if stable else 'unstable'}{'' if e.valid else ', compression'}",
        )
        for i in range(len(q)):
            ax.plot(
                *np.stack([q[i], e.attachments[i]]).T,
                color=col,
                lw=0.6 * lw,
                ls="-" if e.valid else ":",
            )
        ax.text(*e.position, str(k + 1), color=col, fontsize=9)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    pts = np.concatenate([q] + [r.equilibrium.attachments for r in shown]) if shown else q
    mid, span = pts.mean(axis=0), max(np.ptp(pts, axis=0).max(), 1e-3) / 2
    for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid, strict=True):
        setter(m - span, m + span)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(title or "All-taut equilibria (Fig. 4(b) style)", fontsize=10)
    fig.tight_layout()
    return atomic_write(Path(path), lambda f: fig.savefig(f, format="png"))


def table_rows(rests: Sequence[Rest]) -> list[dict]:
    """Table I-style rows (all-taut equilibria): eigenvalues of (9), signature, frequencies."""
    rows = []
    for k, rest in enumerate(r for r in rests if r.equilibrium.taut.all()):
        st = rest.stability
        rows.append(
            {
                "index": k + 1,
                "hessian_eigenvalues": None
                if st.paper_eigenvalues is None
                else st.paper_eigenvalues.tolist(),
                "signature": list(st.signature[:2]),
                "stable": st.stable,
                "valid": rest.equilibrium.valid,
                "natural_frequencies_hz": st.frequencies_hz.tolist(),
            }
        )
    return rows


def table_markdown(rests: Sequence[Rest]) -> str:
    """Table I as Markdown: one row per all-taut equilibrium."""
    lines = [
        "| # | lambda_1 | lambda_2 | lambda_3 | signature (+, -) | valid | stable |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table_rows(rests):
        ev = row["hessian_eigenvalues"]
        cells = ["chart singular"] * 3 if ev is None else [f"{v:.4g}" for v in ev]
        lines.append(
            f"| {row['index']} | {' | '.join(cells)} | {tuple(row['signature'])} | "
            f"{'yes' if row['valid'] else 'no'} | {'yes' if row['stable'] else 'no'} |"
        )
    return "\n".join(lines) + "\n"
