"""mkdocs hook: the picture of the package on the design page, drawn at build time from the
import graph that tests/test_layers.py checks (its rank table is the one list of the layers), so
the picture is the code as it is: each package a box on its rank's band with its modules and
lines, each arrow the imports from one package into another (all point down or sideways)."""

from __future__ import annotations

import importlib.util
import io
import sys
from collections import Counter
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]


def _layers_test():
    spec = importlib.util.spec_from_file_location("_test_layers", ROOT / "tests" / "test_layers.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


#: the base modules, drawn as one box
BASE = {"", "errors", "io", "_lazy", "limits", "data"}


def _package(module: str) -> str:
    parts = module.split(".")
    head = parts[1] if len(parts) > 1 else ""
    return "" if head in BASE else head


def figure_png() -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

    layers = _layers_test()
    graph = layers.import_graph(ROOT / "src")
    src = ROOT / "src" / "aerotow"
    modules, lines = Counter(), Counter()
    for path in src.rglob("*.py"):
        rel = path.relative_to(src).parts
        pkg = rel[0] if len(rel) > 1 else ""
        modules[pkg] += 1
        lines[pkg] += len(path.read_text().splitlines())
    edges = Counter()
    for mod, targets in graph.items():
        for target, _, _ in targets:
            a, b = _package(mod), _package(target)
            if a != b:
                edges[(a, b)] += 1
    ranks = {}
    for pkg, rank in layers.RANKS.items():
        if pkg == "" or modules[pkg] or (src / pkg).is_dir():
            ranks.setdefault(rank, []).append(pkg)
    bottom = [p for p in ranks.get(0, []) if p in ("", "limits") or modules[p]]
    ranks[0] = [""]  # the base modules (errors, io, limits, _lazy) drawn as one box
    base_modules = sum(modules[p] for p in bottom)
    base_lines = sum(lines[p] for p in bottom)
    pos = {}
    fig, ax = plt.subplots(figsize=(10, 7.5))
    for rank, pkgs in sorted(ranks.items()):
        ax.axhspan(rank - 0.42, rank + 0.42, color="0.95" if rank % 2 else "0.9", zorder=0)
        for k, pkg in enumerate(sorted(pkgs)):
            x = (k + 1) / (len(pkgs) + 1)
            pos[pkg] = (x, rank)
            label = "errors, io, limits" if pkg == "" else pkg
            n_mod = base_modules if pkg == "" else modules[pkg]
            n_lines = base_lines if pkg == "" else lines[pkg]
            ax.add_patch(
                FancyBboxPatch(
                    (x - 0.085, rank - 0.27),
                    0.17,
                    0.54,
                    boxstyle="round,pad=0.01",
                    fc="white",
                    ec="#3f51b5",
                    lw=1.5,
                    zorder=3,
                )
            )
            ax.text(
                x,
                rank + 0.07,
                label,
                ha="center",
                va="center",
                fontsize=11,
                weight="bold",
                zorder=4,
            )
            ax.text(
                x,
                rank - 0.14,
                f"{n_mod} modules, {n_lines:,} lines",
                ha="center",
                va="center",
                fontsize=7.5,
                color="0.3",
                zorder=4,
            )
    for pkg in bottom:
        pos[pkg] = pos[""]
    for (a, b), n in edges.items():
        if a not in pos or b not in pos or pos[a] == pos[b]:
            continue
        (xa, ya), (xb, yb) = pos[a], pos[b]
        ax.add_patch(
            FancyArrowPatch(
                (xa, ya - 0.27),
                (xb, yb + 0.27),
                arrowstyle="-|>",
                mutation_scale=9,
                lw=0.4 + 0.15 * min(n, 20) ** 0.5 * 2,
                color="#7986cb",
                alpha=0.7,
                connectionstyle="arc3,rad=0.08",
                zorder=2,
            )
        )
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.6, max(ranks) + 0.6)
    ax.set_yticks(sorted(ranks))
    ax.set_yticklabels([f"rank {r}" for r in sorted(ranks)])
    ax.set_xticks([])
    for side in ("top", "right", "bottom"):
        ax.spines[side].set_visible(False)
    ax.set_title(
        "aerotow's layers: each arrow is the imports of one package from another (data flows down)"
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def on_files(files, config):
    if (ROOT / "tests" / "test_layers.py").is_file():
        files.append(File.generated(config, "layers.png", content=figure_png()))
    return files
