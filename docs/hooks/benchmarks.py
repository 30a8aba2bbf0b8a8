"""mkdocs hook: the benchmarks page shows what the bench scripts measured, read from
``bench/results/NAME.json`` (written by ``python bench/record.py NAME -- COMMAND``) wherever the
page says ``<!-- bench: NAME -->``; no measured number is typed into the page by hand."""

from __future__ import annotations

import json
import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[2] / "bench" / "results"
MARK = re.compile(r"<!-- bench: ([\w-]+) -->")


def _leaves(obj: object, prefix: str = "") -> list[tuple[str, object]]:
    if isinstance(obj, dict):
        out = []
        for k, v in obj.items():
            out += _leaves(v, f"{prefix}.{k}" if prefix else str(k))
        return out
    if isinstance(obj, list) and obj and all(isinstance(v, dict) for v in obj):
        out = []
        for i, v in enumerate(obj):
            out += _leaves(v, f"{prefix}[{i}]")
        return out
    return [(prefix, obj)]


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v[:12]) + (", ..." if len(v) > 12 else "") + "]"
    return str(v)


def render(name: str) -> str:
    path = RESULTS / f"{name}.json"
    if not path.is_file():
        return f"*Not measured yet: `python bench/record.py {name} -- python bench/{name}.py`.*"
    rec = json.loads(path.read_text())
    m = rec["machine"]
    head = (
        f"Measured {rec['date']} by `{rec['command']}` ({rec['wall_s']} s), {m['cpus']} cores, "
        f"load average {m['load_average_before'][0]} before and {m['load_average_after'][0]} after "
        f"(Python {m['python']}, {m['platform']}):"
    )
    rows = ["| quantity | value |", "|---|---|"]
    rows += [f"| `{k}` | {_fmt(v)} |" for k, v in _leaves(rec["result"])]
    return head + "\n\n" + "\n".join(rows)


def on_page_markdown(markdown, page, config, files):
    return MARK.sub(lambda m: render(m.group(1)), markdown)
