"""The documentation site: it builds strictly (no warning), works from the file system with no
network (no external script, style sheet, font or image), its API reference holds every public
name of every package, and every code block of its pages runs as written (the README's rules,
tests/test_readme.py, applied to each page)."""

from __future__ import annotations

import importlib
import json
import os
import re
import shlex
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from tests.test_readme import NOT_RUN, _run_line

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "hooks" not in p.parts)
REQUIRE = os.environ.get("AEROTOW_REQUIRE_DOCS") == "1" or os.environ.get("CI") == "true"

if not REQUIRE:
    pytest.importorskip("mkdocs", reason='mkdocs is not installed (pip install -e ".[test]")')
sys.path.insert(0, str(DOCS / "hooks"))
import reference  # noqa: E402  (the hook that generates the reference pages)

sys.path.pop(0)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built once with ``mkdocs build --strict`` into a scratch folder."""
    try:
        importlib.import_module("mkdocs")
    except ImportError:
        if REQUIRE:
            raise
        pytest.skip('mkdocs is not installed (pip install -e ".[docs]")')
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-3000:]
    return out


def test_site_builds_strictly(site):
    assert (site / "index.html").is_file()
    assert (site / "reference" / "sim.html").is_file()


EXTERNAL_ASSET = re.compile(
    r"""<(?:script|img|iframe|source)[^>]*\ssrc=["']?(?:https?:)?//"""
    r"""|<link[^>]*\shref=["']?(?:https?:)?//|url\(["']?(?:https?:)?//|@import\s+["'](?:https?:)?//""",
    re.IGNORECASE,
)


def test_site_needs_no_network(site):
    """Nothing the browser loads comes from another host: pages, style sheets and scripts refer
    only to files of the site (links a reader may follow are allowed)."""
    offenders = []
    for path in site.rglob("*"):
        if path.suffix in {".html", ".css", ".js"}:
            text = path.read_text(errors="replace")
            for m in EXTERNAL_ASSET.finditer(text):
                offenders.append(f"{path.relative_to(site)}: {text[m.start() : m.end() + 60]!r}")
    assert not offenders, offenders[:10]


def test_reference_has_every_public_name(site):
    packages = [p for p, _ in reference.available()]
    missing = []
    for package in packages:
        html = (site / reference.page_uri(package).replace(".md", ".html")).read_text()
        for name, module in reference.public_names(package):
            owner = reference.home(module, packages)
            page = (site / reference.page_uri(owner).replace(".md", ".html")).read_text()
            if f'id="{module}.{name}"' not in page or f"{package}.{name}" not in html:
                missing.append(f"{package}.{name}")
    assert not missing, missing


def test_reference_page_fails_on_a_name_it_lacks():
    """The check above can fail: a page lists exactly the names of ``__all__``."""
    text = reference.page("aerotow.sim", [p for p, _ in reference.available()])
    assert "::: aerotow.sim.runner.run" in text
    assert "aerotow.sim.not_a_name" not in text


#: Lines of the pages that are not run, beside the README's (NOT_RUN), each with its reason.
DOCS_NOT_RUN = NOT_RUN + (
    (r"^mkdocs ", "the site's own build: test_site_builds_strictly runs it"),
    (r"^python3? bench/", "a benchmark: minutes of measurement, run by hand (see benchmarks.md)"),
    (r"^python3? examples/train_", "training a policy: minutes to hours, needs the train extra"),
    (r"^(cd|npm|git|bash|viewer/)", "not an aerotow command: shown for the reader's shell"),
)

FENCE = re.compile(r"^```(\w*)(?:\s+title=\"([^\"]+)\")?\s*$")


def fenced(page: Path) -> list[tuple[int, str, str | None, str]]:
    """(line, language, title, text) of every fenced block of ``page``, in page order; the text
    between blocks comes as language ``""`` with title ``"text"``."""
    out, current, prose, start = [], None, [], 1
    for k, line in enumerate(page.read_text().splitlines(), 1):
        m = FENCE.match(line)
        if m and current is None:
            out.append((start, "", "text", "\n".join(prose)))
            current, start, lang, title = [], k, m.group(1), m.group(2)
        elif line.strip() == "```" and current is not None:
            out.append((start, lang, title, "\n".join(current)))
            current, prose, start = None, [], k + 1
        elif current is not None:
            current.append(line)
        else:
            prose.append(line)
    out.append((start, "", "text", "\n".join(prose)))
    return out


def key_tables(text: str) -> list[set[str]]:
    """The keys of every table in ``text`` whose first header cell is ``key``: the backticked
    names of each row's first cell."""
    tables, rows = [], None
    for line in text.splitlines() + [""]:
        cells = (
            [c.strip() for c in line.strip().strip("|").split("|")]
            if line.startswith("|")
            else None
        )
        if cells and cells[0] == "key":
            rows = set()
        elif cells is not None and rows is not None:
            if not set(cells[0]) <= {"-", ":"}:
                rows |= set(re.findall(r"`([^`]+)`", cells[0]))
        elif rows is not None:
            tables.append(rows)
            rows = None
    return tables


def key_paths(obj: object, prefix: str = "") -> set[str]:
    """Documented-style paths of a JSON value: ``a``, ``a.b`` (an object's field), ``a[].b`` (a
    field of a list's object elements)."""
    out = set()
    if isinstance(obj, dict):
        for k, v in obj.items():
            path = f"{prefix}.{k}" if prefix else k
            out.add(path)
            out |= key_paths(v, path)
    elif isinstance(obj, list):
        for item in obj:
            if isinstance(item, dict):
                out |= key_paths(item, prefix + "[]")
    return out


def _check_keys(where: str, documented: set[str], outputs: list[object]) -> None:
    """Every documented key exists; every top-level key, and every key under a documented
    object, is documented (objects whose fields the table does not name are left whole)."""
    actual = set().union(*(key_paths(o) for o in outputs))
    missing = documented - actual
    parents = {d.rsplit(".", 1)[0] for d in documented if "." in d}
    undocumented = {
        a
        for a in actual
        if ("." not in a or a.rsplit(".", 1)[0] in parents) and a not in documented
    }
    assert not missing and not undocumented, (
        f"{where}: documented but absent {sorted(missing)}; present but undocumented {sorted(undocumented)}"
    )


def _runnable(page: Path) -> bool:
    return any(lang in {"python", "bash"} for _, lang, _, _ in fenced(page))


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _page_id(page: Path) -> str:
    return str(page.relative_to(DOCS))


@pytest.mark.parametrize("page", [p for p in PAGES if _runnable(p)], ids=_page_id)
def test_page_runs_as_written(scratch, page):
    """A page's blocks in page order, as a reader follows it: a ``yaml title="FILE"`` block is
    written to FILE, a ``python`` block runs (one namespace per page), every ``aerotow`` line of a
    ``bash`` block runs through the entry point with the README's substitutions
    (tests/test_readme.py) and exits 0; ``--json`` lines print one JSON object."""
    namespace = {"__name__": "docs"}
    where = _page_id(page)
    outputs: list[object] = []  # the JSON printed by the last bash block
    for start, lang, title, text in fenced(page):
        if lang == "" and outputs:
            for documented in key_tables(text):
                _check_keys(f"{where}:{start}", documented, outputs)
        elif lang == "yaml" and title:
            Path(title).parent.mkdir(parents=True, exist_ok=True)
            Path(title).write_text(text + "\n")
        elif lang == "python":
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)
                exec(compile(text, f"{where}:{start}", "exec"), namespace)
        elif lang == "bash":
            outputs = []
            for k, raw in enumerate(text.splitlines()):
                words = shlex.split(raw, comments=True)
                if not words:
                    continue
                line = " ".join(shlex.quote(w) for w in words)
                for part in line.split(" '&&' "):
                    if any(re.search(pat, part) for pat, _ in DOCS_NOT_RUN):
                        continue
                    code, out, err = _run_line(part)
                    assert code == 0, (
                        f"{where}:{start + k + 1}: `{part}` exited {code}: {err[-500:]}"
                    )
                    if "--json" in shlex.split(part):
                        outputs.append(json.loads(out))


def test_key_tables_are_checked():
    """The key check can fail: a missing and an undocumented key are both caught."""
    out = {"a": 1, "b": {"c": 2}, "d": [{"e": 3}]}
    _check_keys("ok", {"a", "b", "d", "d[].e"}, [out])
    with pytest.raises(AssertionError, match="absent"):
        _check_keys("x", {"a", "b", "d", "z"}, [out])
    with pytest.raises(AssertionError, match="undocumented"):
        _check_keys("x", {"a", "d"}, [out])
    with pytest.raises(AssertionError, match="undocumented"):
        _check_keys("x", {"a", "b", "d", "d[].f"}, [out])
    text = "| key | meaning |\n|---|---|\n| `a` | x |\n| `b` / `c` | y |\n\nprose"
    assert key_tables(text) == [{"a", "b", "c"}]
