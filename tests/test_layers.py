"""The layers of DESIGN.md hold in the code: no import climbs, no cycle within a rank.

Every ``import`` and ``from ... import`` in src/aerotow is read with ``ast`` (at module level,
inside functions and under ``if TYPE_CHECKING``), resolved to the module it names and checked
against the ranks, lowest first: errors/io < model < statics, vehicle < control < sim < plan,
campaign, envs < report < cli. An import goes to the same rank or lower. Among the modules of one
rank, the imports that run (TYPE_CHECKING ones left out: they never execute) form no cycle.
And a package that exports names lazily (``aerotow._lazy``, strings no type checker reads) names
the same ones under ``if TYPE_CHECKING``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parent.parent / "src"

# DESIGN.md's rank list; the top-level modules (errors, io, _lazy, the package itself) and the
# bundled data are the bottom rank.
RANKS: dict[str, int] = {
    "": 0,
    "errors": 0,
    "io": 0,
    "_lazy": 0,
    # argument checks at a package's boundary, child processes that end with their parent, a
    # campaign worker's first module, kernels compiled ahead of time: helpers of the bottom rank
    # (numpy, signals, numba, scipy's compiled routines, errors only)
    "_aot": 0,
    "_scipy": 0,
    "_boundary": 0,
    "_children": 0,
    "_quiet_child": 0,
    "data": 0,
    "limits": 0,
    "model": 1,
    "statics": 2,
    "vehicle": 2,
    "control": 3,
    "sim": 4,
    "plan": 5,
    "campaign": 5,
    "envs": 5,
    "report": 6,
    "cli": 7,
}


def _module_name(path: Path, src: Path) -> str:
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING"
    )


def imports_of(source: str, module: str, is_package: bool) -> list[tuple[str, int, bool]]:
    """(imported name, line, runs) of every import in ``source``, the code of ``module``.

    A relative import is resolved against ``module``; ``from a.b import c`` gives ``a.b.c`` (the
    caller keeps it if that is a module, else falls back to ``a.b``). ``runs`` is False under
    ``if TYPE_CHECKING``."""
    out: list[tuple[str, int, bool]] = []
    pkg = module.split(".") if is_package else module.split(".")[:-1]

    def visit(node: ast.AST, runs: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for sub in child.body:
                    visit_one(sub, False)
                for sub in child.orelse:
                    visit_one(sub, runs)
                continue
            visit_one(child, runs)

    def visit_one(node: ast.AST, runs: bool) -> None:
        if isinstance(node, ast.Import):
            out.extend((a.name, node.lineno, runs) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                target = ".".join([*base, *([node.module] if node.module else [])])
            else:
                target = node.module or ""
            out.extend((f"{target}.{a.name}", node.lineno, runs) for a in node.names)
        visit(node, runs)

    visit(ast.parse(source), True)
    return out


def rank_of(module: str) -> int | None:
    """The rank of an ``aerotow`` module, None outside the package."""
    parts = module.split(".")
    if parts[0] != "aerotow":
        return None
    head = parts[1] if len(parts) > 1 else ""
    if head not in RANKS:
        raise AssertionError(f"{module}: no rank in DESIGN.md's list (add it there and here)")
    return RANKS[head]


def import_graph(src: Path = SRC) -> dict[str, list[tuple[str, int, bool]]]:
    """Every aerotow module of ``src`` -> the aerotow modules it imports (name, line, runs)."""
    files = {_module_name(p, src): p for p in (src / "aerotow").rglob("*.py")}
    graph = {}
    for mod, path in files.items():
        edges = []
        for name, line, runs in imports_of(path.read_text(), mod, path.name == "__init__.py"):
            if not name.startswith("aerotow"):
                continue
            target = name if name in files else name.rsplit(".", 1)[0]
            if target in files:
                edges.append((target, line, runs))
        graph[mod] = edges
    return graph


#: The package's own face: the bottom rank (what runs there imports only ``_lazy``), yet it
#: exports a few model names lazily; its ``if TYPE_CHECKING`` imports of them (for type checkers,
#: never run) are what it already exports, not a climb.
FACE = "aerotow"


def climbs(graph: dict[str, list[tuple[str, int, bool]]]) -> list[str]:
    """Imports that go to a higher rank, as 'module:line -> target' (the face's type-only imports
    aside)."""
    return [
        f"{mod}:{line} -> {target}"
        for mod, edges in graph.items()
        for target, line, runs in edges
        if rank_of(target) > rank_of(mod) and (runs or mod != FACE)
    ]


def same_rank_cycles(graph: dict[str, list[tuple[str, int, bool]]]) -> list[list[str]]:
    """Strongly connected components (more than one module) of the imports that run between
    modules of the same rank."""
    adj = {
        m: sorted({t for t, _, runs in e if runs and t != m and rank_of(t) == rank_of(m)})
        for m, e in graph.items()
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def strong(v: str) -> None:  # Tarjan
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in adj[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(adj):
        if v not in index:
            strong(v)
    return found


def test_no_import_climbs_a_layer():
    graph = import_graph()
    assert len(graph) > 80  # the walk found the package
    assert not climbs(graph), "imports that climb a layer:\n" + "\n".join(climbs(graph))


def test_no_cycle_within_a_rank():
    cycles = same_rank_cycles(import_graph())
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_the_checks_can_fail(tmp_path):
    """A synthetic package with one climb (a function-level import, sim -> report), one type-only
    climb and one same-rank cycle (relative imports): each is found."""
    pkg = tmp_path / "aerotow"
    for sub in ("sim", "report", "model"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "sim" / "runner.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from aerotow.report import figs\n"
        "def f():\n    from aerotow.report.metrics import recovery\n    return recovery\n"
    )
    (pkg / "report" / "metrics.py").write_text("from aerotow.model import a\n")
    (pkg / "report" / "figs.py").write_text("")
    (pkg / "model" / "a.py").write_text("from . import b\n")
    (pkg / "model" / "b.py").write_text("from .a import x\n")
    graph = import_graph(tmp_path)
    assert sorted(climbs(graph)) == [
        "aerotow.sim.runner:3 -> aerotow.report.figs",
        "aerotow.sim.runner:5 -> aerotow.report.metrics",
    ]
    assert same_rank_cycles(graph) == [["aerotow.model.a", "aerotow.model.b"]]
    (pkg / "model" / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n"
    )
    assert same_rank_cycles(import_graph(tmp_path)) == []


def test_an_unknown_package_has_no_rank():
    with pytest.raises(AssertionError, match="no rank"):
        rank_of("aerotow.gui.window")


def _lazy_packages(src: Path = SRC) -> list[str]:
    """The packages whose __init__ exports names through ``aerotow._lazy.lazy_exports``."""
    return sorted(
        _module_name(p, src)
        for p in (src / "aerotow").rglob("__init__.py")
        if "lazy_exports(" in p.read_text()
    )


def type_checking_names(source: str) -> dict[str, str]:
    """name -> module of every ``from MODULE import NAME`` under a module-level
    ``if TYPE_CHECKING:`` of ``source``."""
    out: dict[str, str] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.If) and _is_type_checking(node):
            for sub in node.body:
                if isinstance(sub, ast.ImportFrom) and sub.module:
                    out |= {a.asname or a.name: sub.module for a in sub.names}
    return out


@pytest.mark.parametrize("package", _lazy_packages())
def test_type_checking_block_mirrors_the_lazy_map(package):
    """Each package exporting names lazily (strings that type checkers and editors cannot see)
    imports the same names from the same modules under ``if TYPE_CHECKING``, and each of them is
    there: the two lists cannot drift apart."""
    import importlib

    pkg = importlib.import_module(package)
    typed = type_checking_names(Path(pkg.__file__).read_text())
    assert typed == pkg._EXPORTS, (
        f"{package}: only in the lazy map {sorted(set(pkg._EXPORTS) - set(typed))}, only under "
        f"TYPE_CHECKING {sorted(set(typed) - set(pkg._EXPORTS))}, or from other modules"
    )
    assert sorted(pkg.__all__) == sorted(typed)
    for name, module in typed.items():
        assert hasattr(importlib.import_module(module), name), f"{module} has no {name}"


def test_the_mirror_check_can_fail():
    """A block that misses a name, or imports it from another module, differs from the map."""
    src = "if TYPE_CHECKING:\n    from aerotow.a import x\n    from aerotow.c import y as y\n"
    assert type_checking_names(src) == {"x": "aerotow.a", "y": "aerotow.c"}
    assert type_checking_names(src) != {"x": "aerotow.a", "y": "aerotow.b"}
    assert type_checking_names("from aerotow.a import x\n") == {}  # runs: not type-only
