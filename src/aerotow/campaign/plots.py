"""Campaign figures: each metric's median and range against each varied value, heat maps of
the median over every pair of grid axes, and the crossover figure of a ``compare`` block."""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from aerotow.campaign.spec import CampaignSpec
from aerotow.campaign.table import as_float, median_range, metric_column
from aerotow.campaign.task import RunStatus
from aerotow.io import atomic_write


def _save(fig: Figure, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write(path, lambda f: f.write(buf.getvalue()))
    return path


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s)


def _short(v) -> str:
    s = str(v)
    return s if len(s) <= 28 else "..." + s[-25:]


def axes(spec: CampaignSpec) -> list[str]:
    """The varied values that are axes: every grid path, the first path of the zip group (its
    others move with it), every random field."""
    out = list(spec.grid)
    if spec.zip:
        out.append(next(iter(spec.zip)))
    return out + list(spec.random.fields)


def plot_campaign(df: pd.DataFrame, spec: CampaignSpec, folder: Path) -> list[Path]:
    """Write the figures into ``folder``; returns their paths."""
    written: list[Path] = []
    ax_paths = axes(spec)
    metrics = [metric_column(m) for m in spec.metrics]
    ok = df[df["status"] == RunStatus.OK.value]
    for metric in metrics:
        if metric not in df or ok[metric].notna().sum() == 0:
            continue
        for path in ax_paths:
            written.append(_line(ok, path, metric, folder, path in spec.random.fields))
        heat_axes = [*spec.grid, *([next(iter(spec.zip))] if spec.zip else [])]
        for i, p1 in enumerate(heat_axes):
            for p2 in heat_axes[i + 1 :]:
                written.append(_heat(ok, p1, p2, metric, folder))
    return written


def _line(ok: pd.DataFrame, path: str, metric: str, folder: Path, scatter: bool) -> Path:
    fig = Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = fig.subplots()
    if scatter:
        ax.plot(ok[path].astype(float), ok[metric], "o", ms=4)
    else:
        st = median_range(ok, [path], metric)
        x = as_float(st.index)
        pos = x if x is not None else np.arange(len(st))
        ax.fill_between(pos, st["min"], st["max"], alpha=0.25, label="range")
        ax.plot(pos, st["median"], "o-", label="median")
        if x is None:
            ax.set_xticks(pos, [_short(v) for v in st.index], rotation=20, fontsize=7)
        ax.legend(fontsize=8)
    ax.set_xlabel(path)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    return _save(fig, folder / f"{_slug(metric)}__{_slug(path)}.png")


def _heat(ok: pd.DataFrame, p1: str, p2: str, metric: str, folder: Path) -> Path:
    med = ok.groupby([p1, p2])[metric].median().unstack(p2)
    fig = Figure(figsize=(5.8, 4.2), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(med.to_numpy(float), origin="lower", aspect="auto", cmap="viridis")
    ax.set_yticks(range(len(med.index)), [_short(v) for v in med.index], fontsize=7)
    ax.set_xticks(range(len(med.columns)), [_short(v) for v in med.columns], fontsize=7)
    for (i, j), v in np.ndenumerate(med.to_numpy(float)):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.3g}", ha="center", va="center", fontsize=7, color="w")
    ax.set_ylabel(p1)
    ax.set_xlabel(p2)
    fig.colorbar(im, ax=ax, label=f"median {metric}")
    return _save(fig, folder / f"{_slug(metric)}__{_slug(p1)}__{_slug(p2)}.png")


def plot_crossover(result: dict, path: Path, labels: tuple[str, str] | None = None) -> Path:
    """Left: the metric's median against x for both alternatives (solid: values[0], dashed:
    values[1]), one colour per series. Right: their difference, zero where they cross (x)."""
    surface = result["series"] is not None and len(result["curves"]) > 1
    fig = Figure(figsize=(15 if surface else 10, 4), layout="constrained")
    ax, bx, *cx = fig.subplots(1, 3 if surface else 2)
    la, lb = labels or tuple(_short(v) for v in result["values"])
    colors = [f"C{k}" for k in range(10)]
    for k, c in enumerate(result["curves"]):
        name = "" if c["series"] is None else f"{result['series']} = {c['series']:g}: "
        ax.plot(c["x"], c["a"], "o-", color=colors[k % 10], label=f"{name}{la}")
        ax.plot(c["x"], c["b"], "s--", color=colors[k % 10], label=f"{name}{lb}")
        if c["crossover"] is not None:
            ax.axvline(c["crossover"], color=colors[k % 10], lw=0.8, alpha=0.5)
    ax.set_xlabel(result["x"])
    ax.set_ylabel(f"median {result['metric']}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for k, c in enumerate(result["curves"]):
        name = "" if c["series"] is None else f"{result['series']} = {c['series']:g}"
        where = "no crossover" if c["crossover"] is None else f"crosses at {c['crossover']:.3g}"
        bx.plot(c["x"], c["difference"], "o-", color=colors[k % 10], label=f"{name} ({where})")
        if c["crossover"] is not None:
            bx.plot([c["crossover"]], [0.0], "kx", ms=8)
    bx.axhline(0.0, color="k", lw=0.8)
    bx.set_xlabel(result["x"])
    bx.set_ylabel("difference of the medians")
    bx.grid(alpha=0.3)
    bx.legend(fontsize=7)
    if surface:
        # the difference over (x, series): red where values[0] leads, blue where values[1] does
        xs = sorted({v for c in result["curves"] for v in c["x"]})
        grid = np.full((len(result["curves"]), len(xs)), np.nan)
        for i, c in enumerate(result["curves"]):
            for xv, dv in zip(c["x"], c["difference"], strict=True):
                grid[i, xs.index(xv)] = dv
        lim = float(np.nanmax(np.abs(grid))) or 1.0
        im = cx[0].imshow(grid, origin="lower", aspect="auto", cmap="RdBu_r", vmin=-lim, vmax=lim)
        for (i, j), v in np.ndenumerate(grid):
            if np.isfinite(v):
                cx[0].text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7)
        cx[0].set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        cx[0].set_yticks(
            range(len(result["curves"])), [f"{c['series']:g}" for c in result["curves"]]
        )
        cx[0].set_xlabel(result["x"])
        cx[0].set_ylabel(result["series"])
        fig.colorbar(im, ax=cx[0], label=f"{la} minus {lb}")
    fig.suptitle(f"{la} minus {lb}: where {result['metric']} crosses")
    return _save(fig, path)
