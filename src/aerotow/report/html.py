"""HTML reports: one self-contained page for a run, a plan, a campaign or a folder of them (the demo).

Figures are inlined as base64 PNG, replays as an ``<iframe srcdoc>`` holding the whole replay page,
so report.html opens from file:// with no network, attached to an e-mail.
"""

from __future__ import annotations

import base64
import html
import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import yaml

from aerotow.errors import AerotowError
from aerotow.io import atomic_write
from aerotow.report.replay import folder_kind, read_json, replay_data_of, replay_html

_STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; color: #222; max-width: 1200px; margin: 0 auto;
  padding: 16px 24px; }
h1 { font-size: 22px; } h2 { font-size: 18px; margin-top: 28px; border-bottom: 1px solid #ccd; }
h3 { font-size: 15px; }
pre { background: #f4f6f8; padding: 8px 10px; overflow: auto; max-height: 520px; font-size: 12px; }
table { border-collapse: collapse; font-size: 12px; margin: 6px 0; }
th, td { border: 1px solid #ccd; padding: 3px 7px; text-align: right; }
th { background: #e8ecf0; } td.k, th.k { text-align: left; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th.asc::after { content: " \\25B2"; } table.sortable th.desc::after { content: " \\25BC"; }
img { max-width: 100%; border: 1px solid #dde; }
iframe.replay { width: 100%; height: 560px; border: 1px solid #ccd; }
nav a { margin-right: 12px; }
"""

# clicking a header sorts the table by that column (numbers numerically, text alphabetically)
_SORT_JS = """
document.querySelectorAll("table.sortable").forEach((table) => {
  table.querySelectorAll("th").forEach((th, col) => th.addEventListener("click", () => {
    const body = table.tBodies[0];
    const asc = !th.classList.contains("asc");
    table.querySelectorAll("th").forEach((h) => h.classList.remove("asc", "desc"));
    th.classList.add(asc ? "asc" : "desc");
    const key = (row) => {
      const v = row.cells[col].dataset.v ?? row.cells[col].textContent;
      const x = parseFloat(v);
      return Number.isNaN(x) ? v : x;
    };
    const rows = Array.from(body.rows).sort((a, b) => {
      const x = key(a), y = key(b);
      const c = typeof x === "number" && typeof y === "number" ? x - y : String(x).localeCompare(String(y));
      return asc ? c : -c;
    });
    rows.forEach((r) => body.appendChild(r));
  }));
});
"""


def _esc(x: object) -> str:
    return html.escape(str(x))


def _fmt(v: object) -> str:
    if isinstance(v, bool) or v is None:
        return str(v).lower() if isinstance(v, bool) else "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.6g}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _image(path: Path, alt: str | None = None) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f"<figure><img alt='{_esc(alt or path.name)}' src='data:image/png;base64,{data}'>"
        f"<figcaption>{_esc(path.name)}</figcaption></figure>"
    )


def _kv_table(d: dict) -> str:
    rows = "".join(
        f"<tr><td class='k'>{_esc(k)}</td><td>{_esc(_fmt(v))}</td></tr>"
        for k, v in d.items()
        if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict))
    )
    return f"<table>{rows}</table>"


def _records_table(records: list[dict], sortable: bool = False) -> str:
    if not records:
        return "<p>(none)</p>"
    keys: list[str] = []
    for r in records:
        keys += [k for k in r if k not in keys]
    head = "".join(f"<th>{_esc(k)}</th>" for k in keys)
    body = ""
    for r in records:
        cells = ""
        for k in keys:
            v = r.get(k)
            num = isinstance(v, int | float) and not isinstance(v, bool)
            data_v = f" data-v='{v!r}'" if num and math.isfinite(float(v)) else ""
            cells += f"<td{data_v}>{_esc(_fmt(v))}</td>"
        body += f"<tr>{cells}</tr>"
    cls = " class='sortable'" if sortable else ""
    return f"<table{cls}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _replay_frame(folder: Path) -> str:
    page = replay_html(replay_data_of(folder), autoplay=False)
    return (
        "<iframe class='replay' title='3D replay' "
        f'srcdoc="{html.escape(page, quote=True)}"></iframe>'
        "<p>Drag to orbit, scroll to zoom; the slider, play/pause, speed and camera are below the "
        "view; marks on the timeline: faults (red), pushes (purple), snaps (orange).</p>"
    )


_json = read_json


def run_section(folder: Path, level: int = 2) -> str:
    """Scenario, summary, figures and the replay of a run folder."""
    from aerotow.report.timeline import scenario_of_run

    h = f"h{level}"
    summary = _json(folder / "summary.json") if (folder / "summary.json").is_file() else {}
    parts = []
    sc = None
    if (folder / "scenario.yaml").is_file():
        scenario_text = (folder / "scenario.yaml").read_text()
        source = "scenario.yaml (the resolved scenario of the run)"
    else:
        sc = scenario_of_run(folder, summary)
        if sc is not None:
            scenario_text = yaml.safe_dump(
                sc.model_dump(), sort_keys=False, default_flow_style=None
            )
            source = f"built-in scenario {sc.name!r} (no scenario.yaml in the folder)"
        else:
            scenario_text = _fmt(summary.get("scenario", "unknown"))
            source = "summary.json"
    if sc is None:
        sc = scenario_of_run(folder, summary)
    if sc is not None:
        mode = "payload-aware" if sc.control.payload_aware.enabled else "configuration-only (paper)"
        parts.append(
            f"<p>scenario <b>{_esc(sc.name)}</b>, control {mode}, seed {sc.seed}, "
            f"{_esc(' '.join(sc.description.split()))}</p>"
        )
    parts.append(f"<{h}>Summary</{h}>" + _kv_table(summary))
    for key in ("holds", "recoveries", "snaps"):
        if summary.get(key):
            parts.append(f"<h{level + 1}>{key}</h{level + 1}>" + _records_table(summary[key]))
    if isinstance(summary.get("natural_frequencies_hz"), dict):
        parts.append(
            f"<h{level + 1}>natural frequencies (Hz)</h{level + 1}>"
            + _kv_table(summary["natural_frequencies_hz"])
        )
    for png in sorted(folder.glob("*.png")):
        parts.append(f"<{h}>Figure</{h}>" + _image(png))
    if (folder / "log.parquet").is_file():
        parts.append(f"<{h}>Replay</{h}>" + _replay_frame(folder))
    parts.append(f"<{h}>Scenario</{h}><p>{_esc(source)}</p><pre>{_esc(scenario_text)}</pre>")
    return "".join(parts)


def plan_section(folder: Path, level: int = 2) -> str:
    """The plan's figures, its plan.json and its replay."""
    h = f"h{level}"
    parts = []
    for png in sorted(folder.glob("*.png")):
        parts.append(f"<{h}>Figure</{h}>" + _image(png))
    parts.append(f"<{h}>Replay</{h}>" + _replay_frame(folder))
    if (folder / "plan.json").is_file():
        meta = _json(folder / "plan.json")
        parts.append(
            f"<{h}>plan.json</{h}>"
            + _kv_table(meta)
            + f"<pre>{_esc(json.dumps(meta, indent=1))}</pre>"
        )
    return "".join(parts)


def campaign_section(folder: Path, level: int = 2) -> str:
    """The campaign's results table (sortable by any column), campaign.json and its plots."""
    h = f"h{level}"
    try:
        table = pq.read_table(folder / "results.parquet").to_pandas()
    except Exception as err:  # pyarrow raises several types for unreadable files
        raise AerotowError(
            f"{folder / 'results.parquet'}: not a readable Parquet file ({err})"
        ) from None
    records = json.loads(table.to_json(orient="records"))
    parts = [
        f"<{h}>Results</{h}><p>{len(records)} runs; click a column's header to sort by it.</p>",
        _records_table(records, sortable=True),
    ]
    plots = sorted((folder / "plots").glob("*.png")) + sorted(folder.glob("*.png"))
    if plots:
        parts.append(f"<{h}>Plots</{h}>" + "".join(_image(p) for p in plots))
    if (folder / "campaign.json").is_file():
        meta = _json(folder / "campaign.json")
        parts.append(f"<{h}>campaign.json</{h}><pre>{_esc(json.dumps(meta, indent=1))}</pre>")
    return "".join(parts)


_SECTIONS = {"run": run_section, "plan": plan_section, "campaign": campaign_section}


def _page(title: str, body: str) -> str:
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>{_esc(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{_esc(title)}</h1>{body}<script>{_SORT_JS}</script></body></html>\n"
    )


def _compact(obj: object, indent: int = 0) -> str:
    """JSON with dicts one key a line and lists of numbers on one line, floats to 6 digits."""
    pad = "  " * indent
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        items = [f"{pad}  {json.dumps(str(k))}: {_compact(v, indent + 1)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    if isinstance(obj, list | tuple):
        if all(not isinstance(v, dict | list | tuple) for v in obj) or all(
            isinstance(v, list | tuple) and all(not isinstance(x, dict | list) for x in v)
            for v in obj
        ):
            return "[" + ", ".join(_compact(v, indent + 1) for v in obj) + "]"
        return "[\n" + ",\n".join(f"{pad}  {_compact(v, indent + 1)}" for v in obj) + f"\n{pad}]"
    if isinstance(obj, float):
        return json.dumps(float(f"{obj:.6g}")) if math.isfinite(obj) else json.dumps(str(obj))
    return json.dumps(obj, default=str)


def _markdown_table(text: str) -> str:
    """A Markdown pipe table as an HTML table (other text as preformatted)."""
    lines = [ln.strip() for ln in text.strip().splitlines()]
    if len(lines) < 2 or not all(ln.startswith("|") for ln in lines):
        return f"<pre>{_esc(text)}</pre>"
    rows = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    head = "".join(f"<th>{_esc(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{_esc(c)}</td>" for c in r) + "</tr>" for r in rows[2:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def collection_section(folder: Path) -> str:
    """A folder of results (the demo's): its figures and tables (*.md), a section for every
    sub-folder that is a run, plan or campaign, then its summary.json."""
    parts = []
    subs = []
    for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
        try:
            subs.append((sub, folder_kind(sub)))
        except AerotowError:
            continue
    pngs = sorted(folder.glob("*.png"))
    links = [(p.stem, p.stem) for p in pngs] + [(s.name, f"{s.name} ({k})") for s, k in subs]
    if links:
        parts.append(
            "<nav>" + "".join(f"<a href='#{_esc(a)}'>{_esc(t)}</a>" for a, t in links) + "</nav>"
        )
    for png in pngs:
        parts.append(f"<h2 id='{_esc(png.stem)}'>{_esc(png.stem)}</h2>" + _image(png))
    for md in sorted(folder.glob("*.md")):
        parts.append(f"<h2>{_esc(md.name)}</h2>" + _markdown_table(md.read_text()))
    for sub, kind in subs:
        parts.append(
            f"<h2 id='{_esc(sub.name)}'>{_esc(sub.name)} ({kind})</h2>" + _SECTIONS[kind](sub, 3)
        )
    if (folder / "summary.json").is_file():
        summary = _json(folder / "summary.json")
        parts.append(
            "<h2>summary.json</h2><details open><summary>every number the run wrote</summary>"
            f"<pre>{_esc(_compact(summary))}</pre></details>"
        )
    others = sorted(
        p.name
        for p in folder.iterdir()
        if p.is_file() and p.suffix not in (".png", ".md", ".html") and p.name != "summary.json"
    )
    if others:
        parts.append(
            "<h2>Other files</h2><ul>" + "".join(f"<li>{_esc(o)}</li>" for o in others) + "</ul>"
        )
    return "".join(parts)


def report_html(folder: str | Path, title: str | None = None) -> str:
    """The report page of a run, plan or campaign folder, or of a folder holding them."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AerotowError(f"DIR = {folder}: not a folder")
    try:
        kind = folder_kind(folder)
    except AerotowError:
        kind = "collection"
    if kind == "collection":
        body = collection_section(folder)
        if not body:
            raise AerotowError(
                f"DIR = {folder}: holds no run (log.parquet), plan (plan.parquet), campaign "
                "(results.parquet), figure or summary"
            )
        return _page(title or f"aerotow report: {folder.resolve().name}", body)
    return _page(title or f"aerotow {kind}: {folder.resolve().name}", _SECTIONS[kind](folder))


def write_report(
    folder: str | Path, out: str | Path | None = None, title: str | None = None
) -> Path:
    """Write FOLDER/report.html (or ``out``); returns the path."""
    folder = Path(folder)
    page = report_html(folder, title)
    target = Path(out) if out is not None else folder / "report.html"
    return atomic_write(target, lambda f: f.write(page.encode("utf-8")))
