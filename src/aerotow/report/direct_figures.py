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
    """3-D picture of every all-taut equilibrium in the style of the paper's Fig. 4(b).

    Each rest is the payload's outline with its cables to the robots, numbered as in
    ``table_rows``; stable rests are drawn bold in orange, cables in compression (invalid rests)
    dotted. Rests on fewer cables are not drawn.

    Args:
        robots: (n, 3) robot positions held still, world frame, m.
        rests: the rests (``aerotow.statics.rests``).
        path: the PNG file to write (temporary file, then rename).
        title: the figure's title ("": a default naming Fig. 4(b)).

    Returns:
        path: the PNG written.

    Raises:
        AerotowError: the file cannot be written.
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
    """Rows of a table in the style of the paper's Table I, one per all-taut equilibrium.

    Args:
        rests: the rests (``aerotow.statics.rests``); those on fewer cables are skipped.

    Returns:
        rows: dicts with ``index`` (1, 2, ... in the order of ``rests``),
            ``hessian_eigenvalues`` (the eigenvalues of the paper's (9) Hessian in
            (phi1, theta1, phi2), J/rad^2, or None where that chart is singular),
            ``signature`` ([n_pos, n_neg] of the reduced Hessian), ``stable``, ``valid`` and
            ``natural_frequencies_hz`` (Hz, ascending).
    """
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
    """The paper's Table I as Markdown: one row per all-taut equilibrium.

    Columns: index, the three eigenvalues of the paper's Hessian (J/rad^2; "chart singular"
    where (phi1, theta1, phi2) is not a chart), the signature (+, -), valid, stable.

    Args:
        rests: the rests (``aerotow.statics.rests``).

    Returns:
        table: Markdown text ending in a newline.
    """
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
