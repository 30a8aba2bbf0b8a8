"""The 3D replay: one self-contained HTML file (three.js viewer + the run's data, no network).

The viewer is bundled once with esbuild (``viewer/build.sh``) into ``assets/replay.min.js``; this
module only reads a run or plan folder, resamples the motion on a uniform time grid, quantises each
channel to 16 bits over its own range (positions to about 0.05 mm over a few metres) and inlines it.
The log stays the source of truth; the replay is a view of it.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from aerotow.errors import AerotowError, fail
from aerotow.io import atomic_write
from aerotow.model import Team, load_team, paper_team
from aerotow.model.payload import hull_indices
from aerotow.sim import columns as logcols

#: Bytes of base64 data the replay may hold; longer logs are decimated to stay under it, so a
#: replay stays below 2 MB with the 0.58 MB viewer (a 70 s, 100 Hz, 3-robot log needs 0.8 MB).
DATA_BUDGET = 1_200_000

COLORS = {"payload": 0x1F5FBF, "robot": 0xF08020}


@dataclass(frozen=True)
class ViewerGeometry:
    """What the viewer draws of the team: attachments (n, 3) relative to the centre of mass in the
    body frame, m; the plate's outline (k, 3), same frame, ordered around it; radius (n,), m."""

    attachments: np.ndarray
    outline: np.ndarray
    radius: np.ndarray

    @classmethod
    def of(cls, team: Team) -> ViewerGeometry:
        att = team.payload.attachments - team.payload.com
        # the plate the physics simulates: the convex hull of the attachments, in its order
        return cls(att, att[hull_indices(team.payload.attachments)], team.radii)


def viewer_script() -> str:
    """The bundled viewer (three.js r187 + OrbitControls + viewer.js), about 0.58 MB."""
    return resources.files("aerotow.report").joinpath("assets/replay.min.js").read_text()


def _uniform(t: np.ndarray, columns: dict[str, np.ndarray], dt: float) -> tuple[float, dict]:
    """Resample columns (k,) on t0 + j dt by linear interpolation (identity when t is uniform)."""
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt + 1e-9)) + 1)
    if len(grid) == len(t) and np.allclose(grid, t, atol=1e-9):
        return float(t[0]), columns
    return float(t[0]), {k: np.interp(grid, t, v) for k, v in columns.items()}


def _quantise(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frames, channels) float -> uint16 codes, lo (channels,), scale (channels,)."""
    lo = values.min(axis=0)
    hi = values.max(axis=0)
    scale = np.where(hi > lo, (hi - lo) / 65535.0, 1.0)
    codes = np.rint((values - lo) / scale).clip(0, 65535).astype("<u2")
    return codes, lo, scale


def replay_data(
    t: np.ndarray,
    columns: dict[str, np.ndarray],
    geometry: ViewerGeometry,
    *,
    kind: str,
    title: str,
    phases: list[dict] | None = None,
    events: list[dict] | None = None,
    room: dict | None = None,
    obstacles: list[dict] | None = None,
    tension_scale: float | None = None,
    budget: int = DATA_BUDGET,
) -> dict:
    """The viewer's data block.

    t: (k,) s, increasing; columns: name -> (k,) values in the log's names (payload_x..z,
    payload_qw..qz, robot{i}_x..z, optionally robot{i}_qw..qz, tension{i} (N), taut{i},
    payload_ref_*, position_error (m), orientation_error (rad)). The motion is put on a uniform grid
    at the input's finest step (at most 200 Hz), then decimated by a whole factor until the data fits ``budget`` bytes.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise AerotowError("replay: t must hold at least two increasing times")
    names = list(columns)
    # the finest step of the input (a time-scaled plan is sampled unevenly), at most 200 Hz; the
    # budget below decimates what does not fit
    steps = np.diff(t)
    dt = max(float(steps.min()), 0.005)
    if np.allclose(steps, np.median(steps), rtol=1e-6, atol=1e-9):
        dt = float(np.median(steps))
    step = 1
    while True:
        frames = int(np.floor((t[-1] - t[0]) / (dt * step) + 1e-9)) + 1
        if frames * len(names) * 2 * 4 / 3 <= budget or frames <= 2:
            break
        step += 1
    if step > 1:
        # resample straight onto the decimated grid: the fine grid of a long log would not fit
        # in memory (its points are a subset of the fine grid's, so the frames are the same)
        t0 = float(t[0])
        grid = t[0] + dt * step * np.arange(frames)
        cols = {k: np.interp(grid, t, np.asarray(v, dtype=float)) for k, v in columns.items()}
    else:
        t0, cols = _uniform(t, columns, dt)
    values = np.stack([np.asarray(cols[k], dtype=float) for k in names], axis=1)
    if not np.all(np.isfinite(values)):
        bad = names[int(np.argwhere(~np.isfinite(values))[0, 1])]
        raise AerotowError(f"replay: column {bad} holds NaN or infinite values")
    codes, lo, scale = _quantise(values)
    n = geometry.attachments.shape[0]
    tensions = np.stack([cols[logcols.tension(i)] for i in range(n)])
    if tension_scale is None:
        tension_scale = float(np.percentile(tensions, 99.5)) if tensions.size else 1.0
    return {
        "version": 1,
        "kind": kind,
        "title": title,
        "n": n,
        "t0": t0,
        "dt": dt * step,
        "frames": int(values.shape[0]),
        "channels": names,
        "lo": lo.tolist(),
        "scale": scale.tolist(),
        "values": base64.b64encode(codes.tobytes()).decode("ascii"),
        "attachments": geometry.attachments.tolist(),
        "outline": geometry.outline.tolist(),
        "radius": geometry.radius.tolist(),
        "has_ref": "payload_ref_x" in cols,
        "tension_scale": max(float(tension_scale), 1e-6),
        "phases": phases or [],
        "events": events or [],
        "room": room,
        "obstacles": obstacles or [],
        "colors": COLORS,
    }


def decode(data: dict) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Inverse of the packing in :func:`replay_data`: times (frames,) s and name -> (frames,)."""
    codes = np.frombuffer(base64.b64decode(data["values"]), dtype="<u2")
    v = codes.reshape(data["frames"], len(data["channels"])) * np.asarray(
        data["scale"]
    ) + np.asarray(data["lo"])
    t = data["t0"] + data["dt"] * np.arange(data["frames"])
    return t, {k: v[:, j] for j, k in enumerate(data["channels"])}


def _errors(frame: pd.DataFrame) -> dict[str, np.ndarray]:
    p = frame[logcols.PAYLOAD_POSITION].to_numpy()
    r = frame[logcols.PAYLOAD_REF_POSITION].to_numpy()
    # scipy's order: x, y, z, w
    q = frame[logcols.PAYLOAD_QUATERNION[1:] + logcols.PAYLOAD_QUATERNION[:1]].to_numpy()
    qr = frame[logcols.PAYLOAD_REF_QUATERNION[1:] + logcols.PAYLOAD_REF_QUATERNION[:1]].to_numpy()
    ang = (Rotation.from_quat(q) * Rotation.from_quat(qr).inv()).magnitude()
    return {"position_error": np.linalg.norm(p - r, axis=1), "orientation_error": ang}


#: Teams built for replays, by what names them (a report of a folder of runs of one team builds
#: it once: about 50 ms each, mostly the payload's drag model).
_TEAMS: dict[tuple, Team] = {}


def _load_team(spec, base: Path, n: int, where: str) -> Team:
    """The team of a run or plan: None (the paper's), a team file (found beside ``base`` too), or
    what a resolved scenario holds (an inline team mapping or a ``Team``)."""
    if spec is None:
        key: tuple = ("paper",)
    elif not isinstance(spec, str):
        try:
            key = ("inline", json.dumps(spec, sort_keys=True, default=str))
        except (TypeError, ValueError):
            key = ("object", id(spec))
    else:
        path = Path(spec)
        if not path.is_file() and (base / path).is_file():
            path = base / path
        try:
            st = path.stat()
            key = ("file", str(path.resolve()), st.st_mtime_ns, st.st_size)
        except OSError:
            key = ("missing", str(path))
    team = _TEAMS.get(key)
    if team is None:
        if spec is None:
            team = paper_team()
        elif not isinstance(spec, str):
            from aerotow.sim.scenario import Scenario, scenario_team

            team = scenario_team(Scenario(team=spec))
        else:
            team = load_team(str(path))
        if len(_TEAMS) >= 64:
            _TEAMS.clear()
        if key[0] != "object":
            _TEAMS[key] = team
    if team.n != n:
        raise AerotowError(f"{where}: team has {team.n} robots but the log has {n}")
    return team


def _require(frame: pd.DataFrame, names: list[str], where: Path) -> None:
    missing = [c for c in names if c not in frame.columns]
    if missing:
        raise AerotowError(f"{where}: column {missing[0]} is missing ({len(missing)} missing)")


def read_json(path: Path) -> dict:
    """A JSON object from a file, or one error line naming the file."""
    from aerotow.sim.folders import read_json_object

    return read_json_object(path)


def run_data(run_dir: str | Path, budget: int = DATA_BUDGET, run=None) -> dict:
    """The replay data of a run folder (log.parquet, summary.json, scenario.yaml if present), read
    and checked by ``aerotow.sim.folders.read_run`` (run: that reading, if done already)."""
    from aerotow.report.timeline import events, phases
    from aerotow.sim.folders import read_run

    run_dir = Path(run_dir)
    if run is None or run.log.num_rows < 2:
        run = read_run(run_dir, min_rows=2)
    frame = run.frame()
    n = logcols.robot_count(frame.columns)
    need = ["t", *logcols.PAYLOAD_POSITION, *logcols.PAYLOAD_QUATERNION]
    for i in range(n):
        need += logcols.robot_position(i) + logcols.robot_quaternion(i)
        need += [logcols.tension(i), logcols.taut(i)]
    _require(frame, need, run_dir / "log.parquet")
    summary = run.summary_dict()
    sc = run.scenario
    team = _load_team(None if sc is None else sc.team, run_dir, n, str(run_dir))
    cols = {c: np.array(frame[c], dtype=float) for c in need[1:]}  # writable copies
    ref = logcols.PAYLOAD_REF_POSITION + logcols.PAYLOAD_REF_QUATERNION
    has_ref = all(c in frame.columns for c in ref)
    if has_ref:
        for c in ref:
            cols[c] = np.array(frame[c], dtype=float)
        cols.update(_errors(frame))
    ph = [] if sc is None else [p.__dict__ for p in phases(sc)]
    ev = [{k: v for k, v in e.__dict__.items() if v is not None} for e in events(sc, summary)]
    name = sc.name if sc is not None else str(summary.get("scenario", run_dir.name))
    # a flight of a plan draws the room and the obstacles it flew among
    room = None
    if sc is not None and sc.room is not None:
        room = {"min": list(sc.room.min), "max": list(sc.room.max)}
    obstacles = [] if sc is None else [
        {"center": list(o.center), "size": list(o.size)} for o in sc.obstacles
    ]  # fmt: skip
    return replay_data(
        frame["t"].to_numpy(dtype=float),
        cols,
        ViewerGeometry.of(team),
        kind="run",
        tension_scale=team.weight,
        title=f"{name} ({run_dir.name})",
        phases=ph,
        events=ev,
        budget=budget,
        room=room,
        obstacles=obstacles,
    )


def plan_data(plan_dir: str | Path, budget: int = DATA_BUDGET) -> dict:
    """The replay data of a plan folder (plan.parquet, plan.json: room, obstacles, radius, team),
    read and checked by ``aerotow.sim.folders.read_plan``."""
    from aerotow.sim.folders import read_plan

    plan_dir = Path(plan_dir)
    plan = read_plan(plan_dir, min_rows=2)
    frame = plan.log.to_pandas()
    meta = plan.meta
    n = logcols.robot_count(frame.columns)
    need = ["t", *logcols.PAYLOAD_POSITION, *logcols.PAYLOAD_QUATERNION]
    for i in range(n):
        need += logcols.robot_position(i) + [logcols.tension(i)]
    _require(frame, need, plan_dir / "plan.parquet")
    team = _load_team(None if meta is None else meta.team, plan_dir, n, str(plan_dir / "plan.json"))
    geo = ViewerGeometry.of(team)
    radius = (
        None if meta is None else (meta.radius if meta.radius is not None else meta.robot_radius)
    )
    if radius is not None:
        r = np.asarray(radius, dtype=float)
        if r.shape not in ((), (n,)) or np.any(r < 0):
            fail("plan.json: radius", radius, f"must be one non-negative number or {n} (m)")
        geo = ViewerGeometry(geo.attachments, geo.outline, np.broadcast_to(r, (n,)))
    cols = {c: np.array(frame[c], dtype=float) for c in need[1:]}  # writable copies
    for i in range(n):
        cols[logcols.taut(i)] = (cols[logcols.tension(i)] > 1e-9).astype(float)
    room = None
    if meta is not None and meta.room is not None:
        room = {"min": list(meta.room.min), "max": list(meta.room.max)}
    obstacles = (
        []
        if meta is None
        else [{"center": list(o.center), "size": list(o.size)} for o in meta.obstacles]
    )
    return replay_data(
        frame["t"].to_numpy(dtype=float),
        cols,
        geo,
        kind="plan",
        tension_scale=team.weight,
        title=f"plan ({plan_dir.name})",
        room=room,
        obstacles=obstacles,
        budget=budget,
    )


def folder_kind(folder: str | Path) -> str:
    """'run' (log.parquet), 'plan' (plan.parquet) or 'campaign' (results.parquet)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise AerotowError(f"DIR = {folder}: not a folder")
    for name, kind in (
        ("log.parquet", "run"),
        ("log.partial.arrows", "run"),
        ("plan.parquet", "plan"),
        ("results.parquet", "campaign"),
    ):
        if (folder / name).is_file():
            return kind
    if (folder / "plan.json").is_file():
        raise AerotowError(
            f"DIR = {folder}: holds plan.json but no plan.parquet: not a complete plan folder"
        )
    raise AerotowError(
        f"DIR = {folder}: holds no log.parquet (run), plan.parquet (plan) or results.parquet (campaign)"
    )


def replay_data_of(folder: str | Path, budget: int = DATA_BUDGET) -> dict:
    """The replay data of a run or plan folder."""
    kind = folder_kind(folder)
    if kind == "campaign":
        raise AerotowError(f"DIR = {folder}: a campaign has no single motion to replay")
    return run_data(folder, budget) if kind == "run" else plan_data(folder, budget)


_STYLE = """
html, body { margin: 0; height: 100%; font: 13px system-ui, sans-serif; color: #222; }
#replay { position: relative; width: 100%; height: 100%; display: flex; flex-direction: column; }
#replay .viewport { position: relative; flex: 1; min-height: 0; overflow: hidden; }
#replay canvas { display: block; }
#replay .overlay { position: absolute; left: 8px; top: 8px; background: rgba(255,255,255,.85);
  padding: 4px 6px; border-radius: 4px; line-height: 1.3; pointer-events: none; font-size: 11px; }
#replay .title { position: absolute; right: 8px; top: 8px; background: rgba(255,255,255,.85);
  padding: 4px 6px; border-radius: 4px; font-size: 11px; pointer-events: none;
  text-align: right; line-height: 1.3; }
#replay .controls { display: flex; gap: 6px; align-items: center; padding: 4px 8px; background: #e8ecf0; }
#replay .track { position: relative; flex: 1; }
#replay .slider { width: 100%; margin: 0; }
#replay .marks { position: relative; height: 10px; }
#replay .marks div { position: absolute; top: 0; height: 10px; }
#replay .phase { opacity: .35; }
#replay .phase.hold { background: #3a8; } #replay .phase.move { background: #8ad; }
#replay .phase.take-off, #replay .phase.set-down, #replay .phase.landing { background: #cb8; }
#replay .mark { width: 3px; cursor: pointer; }
#replay .mark.fault, #replay .mark.push { z-index: 2; }  /* above the snaps they cause */
#replay .mark.fault { background: #d22; } #replay .mark.push { background: #a3c; }
#replay .mark.snap { background: #f90; width: 2px; }
#replay .cbar { display: inline-block; width: 60px; height: 8px; vertical-align: middle;
  background: linear-gradient(to right, hsl(238,90%,45%), hsl(119,90%,45%), hsl(0,90%,45%)); }
"""

_BODY = """<div id="replay">
<div class="viewport"><div class="overlay"></div><div class="title"></div></div>
<div class="controls"><button class="play">play</button>
<div class="track"><input class="slider" type="range"><div class="marks"></div></div>
<select class="speed" title="speed"></select><select class="camera" title="camera"></select></div>
</div>"""


def _json_for_script(data: dict) -> str:
    # inside <script> nothing may close the element: escape "</" (and "<!--")
    return json.dumps(data, separators=(",", ":")).replace("</", "<\\/").replace("<!--", "<\\!--")


def replay_html(data: dict, autoplay: bool = True) -> str:
    """One self-contained page: the viewer, the data, no external resource. autoplay: whether it
    starts playing (``?paused=1`` or ``?paused=0`` in the URL override it); reports embed it paused."""
    data = {**data, "autoplay": autoplay}
    script = viewer_script()
    if "</script" in script.lower():  # the bundle must not end its own element
        raise AerotowError("assets/replay.min.js contains '</script': rebuild it")
    title = html.escape(data["title"])
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>aerotow replay: {title}</title><style>{_STYLE}</style></head><body>"
        + _BODY
        + f"<script id='aerotow-data' type='application/json'>{_json_for_script(data)}</script>"
        + f"<script>{script}</script></body></html>\n"
    )


def write_replay(folder: str | Path, out: str | Path | None = None) -> Path:
    """Write FOLDER/replay.html (or ``out``) for a run or plan folder; returns the path."""
    folder = Path(folder)
    page = replay_html(replay_data_of(folder))
    target = Path(out) if out is not None else folder / "replay.html"
    return atomic_write(target, lambda f: f.write(page.encode("utf-8")))
