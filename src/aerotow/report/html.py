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
from aerotow.report.replay import (
    DATA_BUDGET,
    _json_for_script,
    folder_kind,
    read_json,
    replay_data_of,
    replay_html,
)

#: Replay data per run in a report of a folder of results: a folder of 100 runs stays near 20 MB.
FOLDER_DATA_BUDGET = DATA_BUDGET // 6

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
div.replay-slot { width: 100%; height: 560px; border: 1px solid #ccd; display: flex;
  align-items: center; justify-content: center; background: #f4f6f8; }
div.replay-slot iframe.replay { border: 0; }
div.scroll { max-width: 100%; overflow-x: auto; }
p.skipped { color: #a40; }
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
    return f"<div class='scroll'><table>{rows}</table></div>"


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
    # a table wider than the page (a campaign's, with dozens of columns) scrolls inside the page
    return (
        f"<div class='scroll'><table{cls}><thead><tr>{head}</tr></thead><tbody>{body}</tbody>"
        "</table></div>"
    )


_HELP = (
    "<p>Drag to orbit, scroll to zoom; the slider, play/pause, speed and camera are below the "
    "view; marks on the timeline: faults (red), pushes (purple), snaps (orange).</p>"
)


class LazyReplays:
    """The replays of a report on a folder of results: each run's data once, as JSON, and the
    viewer once for the page; a replay is built into its frame when asked for, and the one shown
    before is taken down, so the page holds one live WebGL context (browsers allow about 16) and
    its size grows by the data of a run, not by a whole replay page, per run."""

    def __init__(self) -> None:
        self.count = 0

    def slot(self, folder: Path, run=None) -> str:
        """run: the folder's ``RunFolder`` if read already (it is not read twice)."""
        from aerotow.report.replay import run_data

        data = (
            run_data(folder, FOLDER_DATA_BUDGET, run)
            if run is not None
            else replay_data_of(folder, FOLDER_DATA_BUDGET)
        )
        k = self.count
        self.count += 1
        label = _esc(data["title"])
        return (
            f"<div class='replay-slot' data-replay='{k}'><button class='load-replay'>show the 3D "
            f"replay of {label}</button></div>"
            f"<script type='application/json' id='replay-data-{k}'>"
            f"{_json_for_script({**data, 'autoplay': False})}</script>" + _HELP
        )

    def scripts(self) -> str:
        """The viewer page around the data (once) and the loader; empty without replays."""
        if not self.count:
            return ""
        page = replay_html({"title": "replay"}, autoplay=False)
        start = page.index("<script id='aerotow-data' type='application/json'>")
        start += len("<script id='aerotow-data' type='application/json'>")
        end = page.index("</script>", start)
        parts = [page[:start], page[end:]]
        template = _json_for_script({"parts": parts})
        return (
            f"<script type='application/json' id='replay-template'>{template}</script>"
            f"<script>{_LAZY_JS}</script>"
        )


# one replay live at a time: the first is shown; a button shows another and takes the live one down
_LAZY_JS = """
(() => {
  const tpl = JSON.parse(document.getElementById("replay-template").textContent);
  const slots = Array.from(document.querySelectorAll("div.replay-slot"));
  let live = null;
  const buttons = new Map();
  const show = (slot) => {
    if (live === slot) return;
    if (live) { live.replaceChildren(buttons.get(live)); }
    const data = document.getElementById("replay-data-" + slot.dataset.replay).textContent;
    const frame = document.createElement("iframe");
    frame.className = "replay";
    frame.title = "3D replay";
    frame.srcdoc = tpl.parts[0] + data + tpl.parts[1];
    slot.replaceChildren(frame);
    live = slot;
  };
  slots.forEach((slot) => {
    const b = slot.querySelector("button.load-replay");
    buttons.set(slot, b);
    b.addEventListener("click", () => show(slot));
  });
  if (slots.length) show(slots[0]);
  window.aerotowReport = { show: (k) => show(slots[k]), slots: slots.length };
})();
"""


def _replay_frame(folder: Path, lazy: LazyReplays | None = None, run=None) -> str:
    if lazy is not None:
        return lazy.slot(folder, run)
    if run is not None:
        from aerotow.report.replay import run_data

        page = replay_html(run_data(folder, run=run), autoplay=False)
    else:
        page = replay_html(replay_data_of(folder), autoplay=False)
    return (
        "<iframe class='replay' title='3D replay' "
        f'srcdoc="{html.escape(page, quote=True)}"></iframe>' + _HELP
    )


_json = read_json


def run_section(folder: Path, level: int = 2, lazy: LazyReplays | None = None) -> str:
    """Scenario, summary, figures and the replay of a run folder (read and checked by
    ``aerotow.sim.folders.read_run``)."""
    from aerotow.sim.folders import read_run

    h = f"h{level}"
    run = read_run(folder)
    summary = run.summary_dict()
    sc = run.scenario
    parts = []
    if (folder / "scenario.yaml").is_file():
        from aerotow.io import read_text

        scenario_text = read_text(folder / "scenario.yaml", "scenario file")
        source = "scenario.yaml (the resolved scenario of the run)"
    elif sc is not None:
        scenario_text = yaml.safe_dump(sc.model_dump(), sort_keys=False, default_flow_style=None)
        source = f"built-in scenario {sc.name!r} (no scenario.yaml in the folder)"
    else:
        scenario_text = _fmt(summary.get("scenario", "unknown"))
        source = "summary.json"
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
    if run.log.num_rows >= 2:
        parts.append(f"<{h}>Replay</{h}>" + _replay_frame(folder, lazy, run))
    else:
        parts.append(f"<{h}>Replay</{h}><p>(the log holds one row: nothing to replay)</p>")
    parts.append(f"<{h}>Scenario</{h}><p>{_esc(source)}</p><pre>{_esc(scenario_text)}</pre>")
    return "".join(parts)


def plan_section(folder: Path, level: int = 2, lazy: LazyReplays | None = None) -> str:
    """The plan's figures, its plan.json and its replay (read and checked by
    ``aerotow.sim.folders.read_plan``)."""
    from aerotow.sim.folders import read_plan

    h = f"h{level}"
    plan = read_plan(folder)
    parts = []
    for png in sorted(folder.glob("*.png")):
        parts.append(f"<{h}>Figure</{h}>" + _image(png))
    parts.append(f"<{h}>Replay</{h}>" + _replay_frame(folder, lazy))
    if plan.meta is not None:
        meta = plan.raw
        parts.append(
            f"<{h}>plan.json</{h}>"
            + _kv_table(meta)
            + f"<pre>{_esc(json.dumps(meta, indent=1))}</pre>"
        )
    return "".join(parts)


def campaign_section(folder: Path, level: int = 2, lazy: LazyReplays | None = None) -> str:
    """The campaign's results table (sortable by any column), campaign.json and its plots."""
    h = f"h{level}"
    try:
        table = pq.read_table(folder / "results.parquet").to_pandas()
    except Exception as err:  # pyarrow raises several types for unreadable files
        reason = " ".join(str(err).split())[:160]
        raise AerotowError(
            f"{folder / 'results.parquet'}: not a readable Parquet file ({reason})"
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


def _page(title: str, body: str, scripts: str = "") -> str:
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>{_esc(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{_esc(title)}</h1>{body}<script>{_SORT_JS}</script>{scripts}</body></html>\n"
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


def collection_section(
    folder: Path, lazy: LazyReplays | None = None, skipped: list[str] | None = None
) -> str:
    """A folder of results (the demo's): its figures and tables (*.md), a section for every
    sub-folder that is a run, plan or campaign, then its summary.json. A sub-folder that cannot be
    read (a damaged run) is named in the page and in ``skipped`` ("SUB: why"), and left out."""
    from aerotow.io import read_text

    parts = []
    subs = []
    bad: list[tuple[Path, str]] = []
    for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
        try:
            kind = folder_kind(sub)
        except AerotowError as err:
            if (sub / "plan.json").is_file() or (sub / "summary.json").is_file():
                bad.append((sub, str(err)))  # looks like a result, is not one: say so
            continue
        try:
            section = _SECTIONS[kind](sub, 3, lazy)
        except AerotowError as err:
            bad.append((sub, str(err)))
            continue
        subs.append((sub, kind, section))
    if skipped is not None:
        skipped.extend(f"{sub}: {why}" for sub, why in bad)
    pngs = sorted(folder.glob("*.png"))
    links = [(p.stem, p.stem) for p in pngs] + [(s.name, f"{s.name} ({k})") for s, k, _ in subs]
    if links:
        parts.append(
            "<nav>" + "".join(f"<a href='#{_esc(a)}'>{_esc(t)}</a>" for a, t in links) + "</nav>"
        )
    if bad:
        parts.append(
            "<h2>Skipped</h2>"
            + "".join(f"<p class='skipped'>{_esc(sub.name)}: {_esc(why)}</p>" for sub, why in bad)
        )
    for png in pngs:
        parts.append(f"<h2 id='{_esc(png.stem)}'>{_esc(png.stem)}</h2>" + _image(png))
    for md in sorted(folder.glob("*.md")):
        parts.append(f"<h2>{_esc(md.name)}</h2>" + _markdown_table(read_text(md, "table")))
    for sub, kind, section in subs:
        parts.append(f"<h2 id='{_esc(sub.name)}'>{_esc(sub.name)} ({kind})</h2>" + section)
    if (folder / "summary.json").is_file():
        summary = _json(folder / "summary.json")
        parts.append(
            "<h2>summary.json</h2><details open><summary>every number the run wrote</summary>"
            f"<pre>{_esc(_compact(summary))}</pre></details>"
        )
    others = sorted(
        p.name
        for p in folder.iterdir()
        if p.is_file()
        and p.suffix not in (".png", ".md", ".html")
        and p.name not in ("summary.json", ".aerotow.lock")
    )
    if others and (subs or pngs or bad):
        parts.append(
            "<h2>Other files</h2><ul>" + "".join(f"<li>{_esc(o)}</li>" for o in others) + "</ul>"
        )
    if (
        not subs
        and not pngs
        and not bad
        and not (folder / "summary.json").is_file()
        and not any(folder.glob("*.md"))
    ):
        return ""
    return "".join(parts)


def report_html(
    folder: str | Path, title: str | None = None, skipped: list[str] | None = None
) -> str:
    """The report page of a run, plan or campaign folder, or of a folder holding them. skipped:
    gets "SUB: why" for every sub-folder of a folder of results that could not be read."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AerotowError(f"DIR = {folder}: not a folder")
    try:
        kind = folder_kind(folder)
    except AerotowError:
        if (folder / "plan.json").is_file():
            raise
        kind = "collection"
    if kind == "collection":
        lazy = LazyReplays()
        body = collection_section(folder, lazy, skipped)
        if not body:
            raise AerotowError(
                f"DIR = {folder}: holds no run (log.parquet), plan (plan.parquet), campaign "
                "(results.parquet), figure or summary"
            )
        return _page(title or f"aerotow report: {folder.resolve().name}", body, lazy.scripts())
    return _page(title or f"aerotow {kind}: {folder.resolve().name}", _SECTIONS[kind](folder))


def write_report(
    folder: str | Path,
    out: str | Path | None = None,
    title: str | None = None,
    skipped: list[str] | None = None,
) -> Path:
    """Write FOLDER/report.html (or ``out``); returns the path. skipped: as ``report_html``."""
    folder = Path(folder)
    page = report_html(folder, title, skipped)
    target = Path(out) if out is not None else folder / "report.html"
    return atomic_write(target, lambda f: f.write(page.encode("utf-8")))
