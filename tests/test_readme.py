"""Every snippet of the README runs as written: each ```python block is executed, and each command
line of the ```bash blocks is run through the ``aerotow`` entry point, in a scratch folder that
holds the repository's ``examples/``.

Blocks are extracted from whatever the README holds, so new sections are covered as they are
added. Substitutions, only where a line would take long (each says so below, and the command and
every other argument stay as written):

* ``--duration T`` becomes ``--duration 0.5`` (and a ``simulate`` line without it gets
  ``--duration 0.5``): seconds of simulated flight, not what the line shows;
* ``--seeds N`` becomes ``--seeds 2`` (the parallel path is the same for two seeds);
* ``--grid N`` above 201 becomes 201.

Lines not run, each for its reason: ``pip install`` (CI installs the package before any test),
``python3 -m pytest`` (this suite itself) and ``aerotow demo`` (about a minute of simulation; the
same command runs in ``tests/test_cli.py::test_demo_writes_everything`` with ``--grid 41``).
"""

from __future__ import annotations

import io
import json
import os
import re
import shlex
import warnings
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from aerotow.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

#: (pattern, reason) of lines that are not run.
NOT_RUN = (
    (r"^pip install", "installation: CI installs the package before the tests"),
    (r"^python3? -m pytest", "the test suite itself"),
    (r"^aerotow demo\b", "runs in tests/test_cli.py::test_demo_writes_everything (--grid 41)"),
    (r"^mkdocs ", "the documentation site's build: tests/test_docs.py builds it strictly"),
    (
        r"^aerotow campaign fig10-sensitivity\b",
        "72 runs, minutes on two workers; tests/test_campaign.py checks and expands the built-in spec",
    ),
    (
        r"^dask (scheduler|worker)\b|--scheduler tcp://HOST",
        "a cluster on other machines; tests/test_campaign_dask.py starts `dask scheduler` and "
        "`dask worker` on 127.0.0.1 and runs a campaign by address",
    ),
)
SHORT_DURATION = "0.5"


def blocks(lang: str, page: Path = README) -> list[tuple[int, str]]:
    """(line number, text) of every fenced block of ``lang`` in ``page`` (the README)."""
    out, current, start = [], None, 0
    for k, line in enumerate(page.read_text().splitlines(), 1):
        fence = re.match(r"^```(\w*)\s*$", line)
        if fence and current is None:
            current, start, kind = [], k, fence.group(1)
            continue
        if fence and current is not None:
            if kind == lang:
                out.append((start, "\n".join(current)))
            current = None
            continue
        if current is not None:
            current.append(line)
    return out


def command_lines(page: Path = README) -> list[tuple[str, str]]:
    """(id, command) for every shell command of the ```bash blocks of ``page`` (comments dropped,
    ``&&`` chains split)."""
    out = []
    for start, text in blocks("bash", page):
        for k, line in enumerate(text.splitlines()):
            words = shlex.split(line, comments=True)
            if not words:
                continue
            for j, part in enumerate(" ".join(shlex.quote(w) for w in words).split(" '&&' ")):
                out.append((f"{page.name}:{start + k + 1}.{j}", part))
    return out


def _shorten(words: list[str]) -> list[str]:
    """The substitutions documented in the module docstring."""
    words = list(words)
    for k, w in enumerate(words[:-1]):
        if w == "--duration":
            words[k + 1] = SHORT_DURATION
        elif w == "--seeds":
            words[k + 1] = str(min(int(words[k + 1]), 2))
        elif w == "--grid" and int(words[k + 1]) > 201:
            words[k + 1] = "201"
    if words[:2] == ["aerotow", "simulate"] and "--duration" not in words:
        words += ["--duration", SHORT_DURATION]
    return words


@pytest.fixture
def scratch(tmp_path, monkeypatch):
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _run_line(line: str) -> tuple[int, str, str]:
    words = shlex.split(line)
    target = None
    if ">" in words:  # `aerotow ... > FILE`: stdout into a file
        k = words.index(">")
        words, target = words[:k], words[k + 1]
    assert words[0] == "aerotow", f"not an aerotow command: {line}"
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, redirect_stdout(out), redirect_stderr(err):
        warnings.simplefilter("always")
        code = main(_shorten(words)[1:])
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)], line
    if target is not None:
        Path(target).write_text(out.getvalue())
    return code, out.getvalue(), err.getvalue()


def test_readme_has_snippets():
    """The landing page keeps its quick start (the two commands, exactly) and a few runnable
    lines; the manual lives in docs/ (tests/test_docs.py runs its pages)."""
    lines = [line for _, line in command_lines()]
    quick = README.read_text().split("## Quick start", 1)[1]
    assert 'pip install -e ".[test]" && aerotow demo ' in quick
    assert 'pip install -e ".[test]" && python3 -m pytest ' in quick
    assert len(blocks("python")) >= 1 and len(lines) >= 5
    assert len(README.read_text().splitlines()) <= 250


def test_readme_command_lines(scratch):
    """Every command line, in README order (later lines use files earlier ones write, such as
    ``my.yaml``); ``--json`` lines print exactly one JSON object."""
    ran, skipped = [], []
    for where, line in command_lines():
        reason = next((why for pat, why in NOT_RUN if re.search(pat, line)), None)
        if reason:
            skipped.append((where, reason))
            continue
        code, out, err = _run_line(line)
        assert code == 0, f"{where}: `{line}` exited {code}: {err[-500:]}"
        if "--json" in shlex.split(line):
            json.loads(out)  # one object, nothing else on stdout
        ran.append(where)
    assert len(ran) >= 3, (ran, skipped)
    assert "..." not in " ".join(line for _, line in command_lines())  # no placeholders


@pytest.mark.parametrize("start", [s for s, _ in blocks("python")])
def test_readme_python_block(scratch, start):
    text = dict(blocks("python"))[start]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        exec(compile(text, f"README.md:{start}", "exec"), {"__name__": "readme"})
    if "save(" in text:
        assert any(p.is_file() for p in scratch.iterdir()), os.listdir(scratch)
