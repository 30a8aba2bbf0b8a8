"""Crossover of two alternatives along one varied value (the spec's ``compare`` block).

For each value of ``series`` (or once without it), the metric's median over the other varied
values (seeds) is taken for ``path = values[0]`` and ``path = values[1]`` at every ``x``; their
difference d(x) changes sign at the crossover, found by linear interpolation between the two
neighbouring x values where it does (the first change of sign; none when d keeps its sign).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from aerotow.campaign.spec import Compare
from aerotow.campaign.table import _cell, metric_column
from aerotow.campaign.task import RunStatus


def crossover(df: pd.DataFrame, cmp: Compare) -> dict:
    """{metric, path, values, x, series, curves: [{series, x, a, b, difference, crossover}]}:
    a and b the medians for values[0] and values[1] at each x (ascending); crossover the x where
    a - b changes sign (None if it does not)."""
    metric = metric_column(cmp.metric)
    ok = df[df["status"] == RunStatus.OK.value]
    va, vb = (_cell(v) for v in cmp.values)
    curves = []
    groups = [(None, ok)] if cmp.series is None else list(ok.groupby(cmp.series, sort=True))
    for sval, part in groups:
        med = part.groupby([cmp.x, cmp.path])[metric].median().unstack(cmp.path)
        if va not in med or vb not in med:
            continue
        med = med.sort_index()
        x = np.asarray(med.index, dtype=float)
        a, b = med[va].to_numpy(float), med[vb].to_numpy(float)
        d = a - b
        cross = None
        for j in range(len(d) - 1):
            if np.isfinite(d[j]) and np.isfinite(d[j + 1]) and d[j] * d[j + 1] < 0:
                cross = float(x[j] + (x[j + 1] - x[j]) * d[j] / (d[j] - d[j + 1]))
                break
            if d[j] == 0:
                cross = float(x[j])
                break
        curves.append(
            {
                "series": None
                if sval is None
                else (sval.item() if hasattr(sval, "item") else sval),
                "x": x.tolist(),
                "a": a.tolist(),
                "b": b.tolist(),
                "difference": d.tolist(),
                "crossover": cross,
            }
        )
    return {
        "metric": metric,
        "path": cmp.path,
        "values": list(cmp.values),
        "x": cmp.x,
        "series": cmp.series,
        "curves": curves,
    }
