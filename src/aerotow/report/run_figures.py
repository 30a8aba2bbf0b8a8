"""Figures of a simulated run in the style of the paper's Figs. 6 and 8.

``run_panels`` reads a run (log, summary, scenario) into the series the panels plot;
``run_panels.draw_run_panels`` draws them (numpy and matplotlib only, so that the figure's own
process need not import what reading a run needs); ``run_figure`` and ``plot_run`` do both.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aerotow.io import atomic_write
from aerotow.model.pose import (
    euler_from_quaternion,
    normalized_quaternion,
    quaternion_inverse,
    quaternion_multiply,
    rotation_angle,
    rotvec_from_quaternion,
)
from aerotow.report.run_panels import (
    EVENT_COLORS,
    PHASE_COLORS,
    SPECTRUM_NAMES,
    Mark,
    RunPanels,
    Span,
    blank_run_figure,
    draw_run_panels,
)
from aerotow.sim import columns as logcols
from aerotow.sim.log import column

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from aerotow.report.timeline import Phase
    from aerotow.sim.scenario import Scenario

__all__ = [
    "EVENT_COLORS",
    "PHASE_COLORS",
    "blank_run_figure",
    "plot_run",
    "run_figure",
    "run_panels",
    "swing_spectrum",
]


def swing_spectrum(
    time: np.ndarray, pos: np.ndarray, quat_wxyz: np.ndarray, f_max: float = 3.0
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Amplitude spectra of the payload's swing: position and rotation, Hann-windowed.

    Compared in run.png with the natural frequencies the stability analysis predicts, when the
    robots are held still. Each series is taken about its mean; the rotation is the rotation
    vector relative to the mid-run attitude; zero-padded to 8x the length for a fine grid.

    Args:
        time: (k,) sample times, evenly spaced, s.
        pos: (k, 3) payload position, world frame, m.
        quat_wxyz: (k, 4) payload orientation quaternions (w, x, y, z).
        f_max: highest frequency returned, Hz.

    Returns:
        freq: (f,) frequencies in (0, f_max], Hz.
        spectra: name -> (f,) amplitudes: "x (m)", "y (m)", "z (m)", "rot x (rad)",
            "rot y (rad)", "rot z (rad)".
    """
    dt = float(np.median(np.diff(time)))
    q = normalized_quaternion(quat_wxyz)
    rv = rotvec_from_quaternion(quaternion_multiply(q, quaternion_inverse(q[len(q) // 2])))
    nfft = 8 * len(time)
    freq = np.fft.rfftfreq(nfft, dt)
    keep = (freq > 0) & (freq <= f_max)
    window = np.hanning(len(time))
    spectra = {}
    for series, name in [(pos[:, j], f"{a} (m)") for j, a in enumerate("xyz")] + [
        (rv[:, j], f"rot {a} (rad)") for j, a in enumerate("xyz")
    ]:
        spec = np.abs(np.fft.rfft((series - series.mean()) * window, nfft)) * 2 / window.sum()
        spectra[name] = spec[keep]
    return freq[keep], spectra


def _title(title: str, sc: Scenario | None, summary: dict) -> str:
    if sc is None:
        return title or "simulated run (dashed: commanded)"
    mode = "payload-aware" if sc.control.payload_aware.enabled else "configuration-only (paper)"
    seed = summary.get("seed", sc.seed)
    return f"{title or sc.name + ' (dashed: commanded)'}\n{mode} control, seed {seed}"


def plot_run(
    log_path: str | Path,
    path: str | Path,
    title: str = "",
    scenario: Scenario | None = None,
    summary: dict | None = None,
    phases: list[Phase] | None = None,
    *,
    figure: Figure | None = None,
) -> Path:
    """Write ``run_figure`` of a run's log to ``path`` (PNG, temporary file then rename).

    Args:
        log_path: the run's ``log.parquet``.
        path: the PNG file to write.
        title: the figure's title ("": the scenario's name).
        scenario: the run's scenario (None: the run folder's scenario.yaml, else the built-in
            scenario its summary names).
        summary: the run's summary mapping (None: the folder's summary.json, if any).
        phases: the run's phases to shade (None: from the scenario).
        figure: an unused ``blank_run_figure()`` to draw on (None: a new one).

    Returns:
        path: the PNG written.

    Raises:
        AerotowError: the PNG cannot be written.
        OSError: the log is missing or unreadable (pyarrow's error, passed on as it is).
    """
    fig = run_figure(log_path, title, scenario, summary, phases, figure=figure)
    # zlib level 1, not PIL's 6: a third of the encoding time for a file 5% larger, the same pixels
    return atomic_write(
        Path(path), lambda f: fig.savefig(f, format="png", pil_kwargs={"compress_level": 1})
    )


def run_figure(
    log_path: str | Path,
    title: str = "",
    scenario: Scenario | None = None,
    summary: dict | None = None,
    phases: list[Phase] | None = None,
    *,
    figure: Figure | None = None,
) -> Figure:
    """Payload pose against its command, payload errors, robot control errors and tensions.

    The paper's Figs. 6 and 8 in one figure of six panels. Phases (take-off, moves, holds,
    set-down, landing) shade every panel and faults and pushes are vertical lines, from
    ``scenario``; the tension axis spans the hold tensions, with the snaps marked (their peaks
    named when clipped). With the robots held the robot-error panel, flat there, shows the
    spectrum of the swing (``swing_spectrum``) against the predicted natural frequencies
    instead.

    Args:
        log_path: the run's ``log.parquet``.
        title: the figure's title ("": the scenario's name).
        scenario: the run's scenario (None: the run folder's scenario.yaml, else the built-in
            scenario its summary names).
        summary: the run's summary mapping (None: the folder's summary.json, if any).
        phases: the run's phases (``aerotow.report.timeline.phases``; None: from the scenario).
        figure: an unused ``blank_run_figure()`` to draw on (None: a new figure).

    Returns:
        figure: the matplotlib ``Figure`` (no pyplot state).

    Raises:
        OSError: the log is missing or unreadable (pyarrow's error, passed on as it is).
    """
    return draw_run_panels(run_panels(log_path, title, scenario, summary, phases), figure)


def run_panels(
    log_path: str | Path,
    title: str = "",
    scenario: Scenario | None = None,
    summary: dict | None = None,
    phases: list[Phase] | None = None,
) -> RunPanels:
    """What ``run_figure`` plots, read from a run: the series of each panel, phases, events and
    the title (arguments as ``run_figure``'s).

    Returns:
        panels: the ``RunPanels`` (``run_panels.draw_run_panels`` draws them).

    Raises:
        OSError: the log is missing or unreadable (pyarrow's error, passed on as it is).
    """
    from aerotow.report.timeline import events, scenario_of_run
    from aerotow.report.timeline import phases as phases_of
    from aerotow.sim.folders import read_parquet_log, read_summary

    log_path = Path(log_path)
    if summary is None:
        f = log_path.parent / "summary.json"
        summary = read_summary(f).to_dict() if f.is_file() else {}
    sc = scenario if scenario is not None else scenario_of_run(log_path.parent, summary)
    table = read_parquet_log(log_path)

    def cols(*names: str) -> np.ndarray:
        return np.stack([column(table, c) for c in names], axis=-1)

    n = logcols.robot_count(table.column_names)
    time = column(table, "t")
    pos = cols(*logcols.PAYLOAD_POSITION)
    ref = cols(*logcols.PAYLOAD_REF_POSITION)
    quat = cols(*logcols.PAYLOAD_QUATERNION)
    quat_ref = cols(*logcols.PAYLOAD_REF_QUATERNION)
    rot_err = rotation_angle(
        quaternion_multiply(
            normalized_quaternion(quat), quaternion_inverse(normalized_quaternion(quat_ref))
        )
    )
    held = (sc is not None and sc.robots_fixed) or all(
        np.ptp(column(table, c)) < 1e-9 for i in range(n) for c in logcols.robot_position(i)
    )
    robot_err = freq = spectra = None
    if held:
        freq, spec = swing_spectrum(time, pos, quat)
        spectra = np.stack([spec[name] for name in SPECTRUM_NAMES])
    else:
        robot_err = np.stack(
            [
                np.linalg.norm(
                    cols(*logcols.robot_position(i)) - cols(*logcols.robot_reference(i)), axis=1
                )
                for i in range(n)
            ],
            axis=1,
        ).reshape(len(time), n)
    nf = summary.get("natural_frequencies_hz") or {}
    ph = phases if phases is not None else phases_of(sc) if sc is not None else []
    return RunPanels(
        title=_title(title, sc, summary),
        time=time,
        pos=pos,
        ref=ref,
        ang=euler_from_quaternion(quat),
        ang_ref=euler_from_quaternion(quat_ref),
        pos_err=np.linalg.norm(pos - ref, axis=1),
        rot_err=rot_err,
        tension=cols(*(logcols.tension(i) for i in range(n))),
        robot_err=robot_err,
        freq=freq,
        spectra=spectra,
        predicted=[float(f) for f in nf.get("predicted", [])],
        measured=[float(f) for f in nf.get("measured", [])],
        phases=[Span(p.t0, p.t1, p.kind, p.label) for p in ph],
        events=[Mark(e.t, e.kind) for e in events(sc, None)],
        snaps=[float(x["t"]) for x in summary.get("snaps", [])],
    )
