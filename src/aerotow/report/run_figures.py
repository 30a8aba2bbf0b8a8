"""Figures of a simulated run in the style of the paper's Figs. 6 and 8."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from aerotow.io import atomic_write
from aerotow.model.pose import (
    euler_from_quaternion,
    normalized_quaternion,
    quaternion_inverse,
    quaternion_multiply,
    rotation_angle,
    rotvec_from_quaternion,
)
from aerotow.sim import columns as logcols
from aerotow.sim.log import column

if TYPE_CHECKING:
    from aerotow.report.timeline import Phase
    from aerotow.sim.scenario import Scenario


#: Face colours of the phases drawn behind every panel of run.png.
PHASE_COLORS = {
    "take-off": "#e8d9b0",
    "move": "#cfe0f2",
    "hold": "#d4eedd",
    "set-down": "#ead0c0",
    "landing": "#e0d0e8",
}
EVENT_COLORS = {"fault": "#d62728", "push": "#9467bd"}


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


def _spectrum_panel(ax, time: np.ndarray, pos: np.ndarray, quat: np.ndarray, summary: dict) -> None:
    """The swing's spectrum (robots held) with the frequencies the stability analysis predicts."""
    freq, spectra = swing_spectrum(time, pos, quat)
    for k, (name, spec) in enumerate(spectra.items()):
        ax.semilogy(freq, np.maximum(spec, 1e-9), lw=0.9, label=name, ls="-" if k < 3 else ":")
    nf = summary.get("natural_frequencies_hz") or {}
    for j, f in enumerate(nf.get("predicted", [])):
        ax.axvline(f, color="black", ls="--", lw=0.8, label="predicted" if j == 0 else None)
    for j, f in enumerate(nf.get("measured", [])):
        ax.axvline(f, color="#d62728", ls=":", lw=1.0, label="measured peak" if j == 0 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("swing amplitude spectrum")
    ax.set_title("robots held: spectrum of the swing", fontsize=9)
    ax.legend(fontsize=7, ncol=3)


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


def blank_run_figure() -> Figure:
    """The empty canvas of ``run_figure``: its six panels, drawn once without data.

    What a process that waits for a run to finish builds while it waits
    (``aerotow.report.figure_process``): the panels and their first ticks cost about as much as
    drawing the data, and ``run_figure(..., figure=blank_run_figure())`` then only adds the data
    (the same pixels as a figure built from nothing).

    Returns:
        figure: a ``Figure`` of 3 x 2 panels sharing their time axis, for one ``run_figure``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(11, 9), dpi=100)
    fig.subplots(3, 2, sharex=True)
    FigureCanvasAgg(fig).draw()  # creates the ticks and their labels, reused by the data's
    return fig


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
    ang, ang_ref = euler_from_quaternion(quat), euler_from_quaternion(quat_ref)
    if figure is None:
        fig = Figure(figsize=(11, 9), dpi=100)
        axes = fig.subplots(3, 2, sharex=True)
    else:
        fig, axes = figure, np.array(figure.axes).reshape(3, 2)
    for k, name in enumerate("xyz"):
        (line,) = axes[0, 0].plot(time, pos[:, k], lw=1.2, label=name)
        axes[0, 0].plot(time, ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 0].set_ylabel("payload position (m)")
    axes[0, 0].legend(fontsize=8, ncol=3)
    for k, name in enumerate(("roll", "pitch", "yaw")):
        (line,) = axes[0, 1].plot(time, ang[:, k], lw=1.2, label=name)
        axes[0, 1].plot(time, ang_ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 1].set_ylabel("payload angles (rad)")
    axes[0, 1].legend(fontsize=8, ncol=3)
    axes[1, 0].plot(time, np.linalg.norm(pos - ref, axis=1), color="black", lw=1.0)
    axes[1, 0].set_ylabel("payload position error (m)")
    rot_err = rotation_angle(
        quaternion_multiply(
            normalized_quaternion(quat), quaternion_inverse(normalized_quaternion(quat_ref))
        )
    )
    axes[1, 1].plot(time, rot_err, color="black", lw=1.0)
    axes[1, 1].set_ylabel("payload orientation error (rad)")
    held = (sc is not None and sc.robots_fixed) or all(
        np.ptp(column(table, c)) < 1e-9 for i in range(n) for c in logcols.robot_position(i)
    )
    tension = cols(*(logcols.tension(i) for i in range(n)))
    for i in range(n):
        if not held:
            q = cols(*logcols.robot_position(i))
            qr = cols(*logcols.robot_reference(i))
            axes[2, 0].plot(time, np.linalg.norm(q - qr, axis=1), lw=1.0, label=f"robot {i}")
        axes[2, 1].plot(time, tension[:, i], lw=1.0, label=f"cable {i}")
    if held:
        axes[2, 0].remove()
        axes[1, 0].tick_params(labelbottom=True)
        axes[1, 0].set_xlabel("t (s)")
        spec_ax = fig.add_subplot(3, 2, 5)
        _spectrum_panel(spec_ax, time, pos, quat, summary)
    else:
        axes[2, 0].set_ylabel("robot control error (m)")
        axes[2, 0].legend(fontsize=8)
        axes[2, 0].set_xlabel("t (s)")
    ph = phases if phases is not None else phases_of(sc) if sc is not None else []
    # the tension axis: the range held in the holds (snaps would squash it), snaps marked on top
    in_hold = np.zeros(len(time), bool)
    for p in ph:
        if p.kind == "hold":
            in_hold |= (time >= p.t0) & (time < p.t1)
    # (at least ten samples of holds: never a zero-length phase's one sample; else the run's)
    ref = tension[in_hold] if in_hold.sum() >= 10 else tension
    top = 1.35 * float(np.max(ref)) if ref.size else 1.0
    axes[2, 1].set_ylim(0.0, max(top, 1e-3))
    snaps = summary.get("snaps", [])
    if snaps:
        ts = np.array([s["t"] for s in snaps])
        axes[2, 1].plot(ts, np.full(len(ts), 0.97 * top), "v", color="#ff7f0e", ms=5, label="snap")
        peak = float(tension.max())
        if peak > top:
            axes[2, 1].text(
                0.01,
                0.9,
                f"snap peaks up to {peak:.2f} N (clipped)",
                fontsize=7,
                transform=axes[2, 1].transAxes,
            )
    axes[2, 1].set_ylabel("tension (N)")
    axes[2, 1].legend(fontsize=8, ncol=2)
    axes[2, 1].set_xlabel("t (s)")
    time_axes = [ax for ax in axes.ravel() if ax.figure is fig and ax.get_subplotspec() is not None]
    if held:
        time_axes = [ax for ax in time_axes if ax is not axes[2, 0]]
    for ax in time_axes:
        ax.grid(alpha=0.3)
        for p in ph:
            ax.axvspan(
                p.t0, p.t1, color=PHASE_COLORS.get(p.kind, "#eeeeee"), alpha=0.5, lw=0, zorder=0
            )
        for e in events(sc, None):
            ax.axvline(e.t, color=EVENT_COLORS.get(e.kind, "grey"), lw=1.0, ls="--", zorder=1)
    # phase names along the top panel (each kind once where it first appears, holds numbered)
    ax0 = axes[0, 0]
    for p in ph:
        if p.t1 - p.t0 > 0.03 * (time[-1] - time[0]):
            label = p.label.replace("move to pose ", "move ")
            ax0.text(
                (p.t0 + p.t1) / 2,
                1.01,
                label,
                transform=ax0.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=6,
                rotation=90 if p.t1 - p.t0 < 6 else 0,
            )
    for e in events(sc, None):
        axes[0, 1].text(
            e.t,
            1.01,
            e.kind,
            transform=axes[0, 1].get_xaxis_transform(),
            color=EVENT_COLORS[e.kind],
            ha="center",
            va="bottom",
            fontsize=7,
        )
    fig.suptitle(_title(title, sc, summary), fontsize=11)
    # fixed margins: tight_layout measures every label and costs as much as drawing the figure
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.89, wspace=0.2, hspace=0.16)
    return fig
