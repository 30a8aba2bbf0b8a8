"""run.png's panels drawn from prepared series: numpy and matplotlib only.

``run_figures.run_figure`` reads a run (its log, summary and scenario) into ``RunPanels`` (the
series each panel plots, the phases, events and title) and draws them here. The figure's own
process (``figure_process``) receives ``RunPanels`` from the run's process as one message
(``to_message`` / ``from_message``: float64 bytes, exact) and so imports neither pyarrow,
pydantic nor the scenario schemas (a quarter of a second of its start-up, which a short run
waits for); the same drawing code gives the same pixels either way (tests).
"""

from __future__ import annotations

import base64
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Face colours of the phases drawn behind every panel of run.png.
PHASE_COLORS = {
    "take-off": "#e8d9b0",
    "move": "#cfe0f2",
    "hold": "#d4eedd",
    "set-down": "#ead0c0",
    "landing": "#e0d0e8",
}
EVENT_COLORS = {"fault": "#d62728", "push": "#9467bd"}


class Span(NamedTuple):
    """A phase to shade: t0, t1 (s), its kind (``PHASE_COLORS``) and label."""

    t0: float
    t1: float
    kind: str
    label: str


class Mark(NamedTuple):
    """A fault or a push: its time (s) and kind (``EVENT_COLORS``)."""

    t: float
    kind: str


@dataclass
class RunPanels:
    """What run.png plots, prepared from a run (``run_figures.run_panels``).

    Attributes:
        title: the suptitle.
        time: (k,) s.
        pos, ref: (k, 3) payload position and its command, m.
        ang, ang_ref: (k, 3) payload roll, pitch, yaw and their command, rad.
        pos_err: (k,) payload position error, m; rot_err: (k,) orientation error, rad.
        tension: (k, n) cable tensions, N.
        robot_err: (k, n) robot control errors, m (None: robots held, the spectrum instead).
        freq: (f,) Hz and spectra: (6, f) amplitudes of the swing (robots held; else None).
        predicted, measured: natural frequencies to mark on the spectrum, Hz.
        phases: the spans to shade; events: the faults and pushes; snaps: snap times, s.
    """

    title: str
    time: np.ndarray
    pos: np.ndarray
    ref: np.ndarray
    ang: np.ndarray
    ang_ref: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    tension: np.ndarray
    robot_err: np.ndarray | None
    freq: np.ndarray | None
    spectra: np.ndarray | None
    predicted: list[float]
    measured: list[float]
    phases: list[Span]
    events: list[Mark]
    snaps: list[float]

    def to_message(self) -> dict:
        """A JSON-able dict (arrays as their float64 bytes, base64): ``from_message`` gives the
        same values bit for bit."""
        out: dict = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray):
                a = np.ascontiguousarray(v, dtype="<f8")
                v = {"shape": list(a.shape), "f8": base64.b64encode(a.tobytes()).decode()}
            elif f.name in ("phases", "events"):
                v = [list(x) for x in v]
            out[f.name] = v
        return out

    @classmethod
    def from_message(cls, msg: dict) -> RunPanels:
        """The ``RunPanels`` of ``to_message``'s dict."""
        kw: dict = {}
        for f in fields(cls):
            v = msg[f.name]
            if isinstance(v, dict):
                raw = base64.b64decode(v["f8"])
                v = np.frombuffer(raw, dtype="<f8").reshape(v["shape"]).astype(float)
            elif f.name == "phases":
                v = [Span(*x) for x in v]
            elif f.name == "events":
                v = [Mark(*x) for x in v]
            kw[f.name] = v
        return cls(**kw)


#: the spectrum's series, in the order of ``RunPanels.spectra``'s rows
SPECTRUM_NAMES = ("x (m)", "y (m)", "z (m)", "rot x (rad)", "rot y (rad)", "rot z (rad)")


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
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 9), dpi=100)
    fig.subplots(3, 2, sharex=True)
    FigureCanvasAgg(fig).draw()  # creates the ticks and their labels, reused by the data's
    return fig


def _spectrum_panel(ax, p: RunPanels) -> None:
    """The swing's spectrum (robots held) with the frequencies the stability analysis predicts."""
    for k, name in enumerate(SPECTRUM_NAMES):
        ax.semilogy(
            p.freq, np.maximum(p.spectra[k], 1e-9), lw=0.9, label=name, ls="-" if k < 3 else ":"
        )
    for j, f in enumerate(p.predicted):
        ax.axvline(f, color="black", ls="--", lw=0.8, label="predicted" if j == 0 else None)
    for j, f in enumerate(p.measured):
        ax.axvline(f, color="#d62728", ls=":", lw=1.0, label="measured peak" if j == 0 else None)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("swing amplitude spectrum")
    ax.set_title("robots held: spectrum of the swing", fontsize=9)
    ax.legend(fontsize=7, ncol=3)


def draw_run_panels(p: RunPanels, figure: Figure | None = None) -> Figure:
    """The six panels of ``run_figures.run_figure`` from prepared series.

    Args:
        p: the series, phases, events and title.
        figure: an unused ``blank_run_figure()`` to draw on (None: a new figure).

    Returns:
        figure: the matplotlib ``Figure`` (no pyplot state).
    """
    if figure is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(11, 9), dpi=100)
        axes = fig.subplots(3, 2, sharex=True)
    else:
        fig, axes = figure, np.array(figure.axes).reshape(3, 2)
    time, held, n = p.time, p.robot_err is None, p.tension.shape[1]
    for k, name in enumerate("xyz"):
        (line,) = axes[0, 0].plot(time, p.pos[:, k], lw=1.2, label=name)
        axes[0, 0].plot(time, p.ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 0].set_ylabel("payload position (m)")
    axes[0, 0].legend(fontsize=8, ncol=3)
    for k, name in enumerate(("roll", "pitch", "yaw")):
        (line,) = axes[0, 1].plot(time, p.ang[:, k], lw=1.2, label=name)
        axes[0, 1].plot(time, p.ang_ref[:, k], "--", lw=1.0, color=line.get_color())
    axes[0, 1].set_ylabel("payload angles (rad)")
    axes[0, 1].legend(fontsize=8, ncol=3)
    axes[1, 0].plot(time, p.pos_err, color="black", lw=1.0)
    axes[1, 0].set_ylabel("payload position error (m)")
    axes[1, 1].plot(time, p.rot_err, color="black", lw=1.0)
    axes[1, 1].set_ylabel("payload orientation error (rad)")
    tension = p.tension
    for i in range(n):
        if not held:
            axes[2, 0].plot(time, p.robot_err[:, i], lw=1.0, label=f"robot {i}")
        axes[2, 1].plot(time, tension[:, i], lw=1.0, label=f"cable {i}")
    if held:
        axes[2, 0].remove()
        axes[1, 0].tick_params(labelbottom=True)
        axes[1, 0].set_xlabel("t (s)")
        spec_ax = fig.add_subplot(3, 2, 5)
        _spectrum_panel(spec_ax, p)
    else:
        axes[2, 0].set_ylabel("robot control error (m)")
        axes[2, 0].legend(fontsize=8)
        axes[2, 0].set_xlabel("t (s)")
    ph = p.phases
    # the tension axis: the range held in the holds (snaps would squash it), snaps marked on top
    in_hold = np.zeros(len(time), bool)
    for s in ph:
        if s.kind == "hold":
            in_hold |= (time >= s.t0) & (time < s.t1)
    # (at least ten samples of holds: never a zero-length phase's one sample; else the run's)
    ref = tension[in_hold] if in_hold.sum() >= 10 else tension
    top = 1.35 * float(np.max(ref)) if ref.size else 1.0
    axes[2, 1].set_ylim(0.0, max(top, 1e-3))
    if p.snaps:
        ts = np.array(p.snaps)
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
        for s in ph:
            ax.axvspan(
                s.t0, s.t1, color=PHASE_COLORS.get(s.kind, "#eeeeee"), alpha=0.5, lw=0, zorder=0
            )
        for e in p.events:
            ax.axvline(e.t, color=EVENT_COLORS.get(e.kind, "grey"), lw=1.0, ls="--", zorder=1)
    # phase names along the top panel (each kind once where it first appears, holds numbered)
    ax0 = axes[0, 0]
    for s in ph:
        if s.t1 - s.t0 > 0.03 * (time[-1] - time[0]):
            label = s.label.replace("move to pose ", "move ")
            ax0.text(
                (s.t0 + s.t1) / 2,
                1.01,
                label,
                transform=ax0.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=6,
                rotation=90 if s.t1 - s.t0 < 6 else 0,
            )
    for e in p.events:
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
    fig.suptitle(p.title, fontsize=11)
    # fixed margins: tight_layout measures every label and costs as much as drawing the figure
    fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.89, wspace=0.2, hspace=0.16)
    return fig
