"""Metrics of a run from its time series: how the payload recovers after an event (peak error,
time constant of the decay, settling) and how well each hold is kept."""

from __future__ import annotations

import numpy as np


def recovery(t: np.ndarray, err: np.ndarray, t_event: float, window: float = 8.0) -> dict:
    """How the payload comes back after an event ending at ``t_event`` (s).

    err: payload position error from the commanded pose (m) at times t. Reports the peak error in
    the 3 s after the event, the time constant of the decay of its envelope (a least-squares fit of
    log(envelope - baseline), the envelope being the running maximum over the next second, fitted
    from the peak until it falls below 10% of the excursion), and when the error last left 5 cm
    and 1 cm (or twice the pre-event error, if larger). A time that did not happen within the run
    is None, never the time left: ``returned_within_5cm`` / ``returned_within_1cm`` say whether
    the error was back inside the band at the end (a time constant that cannot be fitted, too
    few samples or no decay, is None too).
    """
    base_sel = (t >= t_event - 2.0) & (t < t_event)
    baseline = float(np.median(err[base_sel])) if base_sel.any() else 0.0
    after = t >= t_event
    if not after.any():
        return {"t": t_event}
    ta, ea = t[after], err[after]
    early = ta <= t_event + 3.0
    k = int(np.argmax(np.where(early, ea, -np.inf)))
    peak, t_peak = float(ea[k]), float(ta[k])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    span = max(1, round(1.0 / dt))
    tail = ea[k:]
    env = np.array([tail[j : j + span].max() for j in range(len(tail))]) - baseline
    tt = ta[k:] - t_peak
    fit = (tt <= window) & (env > 0.1 * (peak - baseline)) & (env > 0)
    tau = None
    if fit.sum() > 10:
        slope = np.polyfit(tt[fit], np.log(env[fit]), 1)[0]
        tau = float(-1.0 / slope) if slope < 0 else None
    # when the error last left the band; censored (None, with the flag False) when it is still
    # outside at the end of the run: the time left in the run is not a settling time
    settle, back_5cm = _settled(ta, ea, 0.05, t_event)
    settle_1cm, back_1cm = _settled(ta, ea, max(0.01, 2 * baseline), t_event)
    return {
        "t": t_event,
        "baseline_error_m": baseline,
        "peak_error_m": peak,
        "peak_time_s": t_peak - t_event,
        "time_constant_s": tau,
        "within_5cm_after_s": settle,
        "within_1cm_after_s": settle_1cm,
        "returned_within_5cm": back_5cm,
        "returned_within_1cm": back_1cm,
    }


def _settled(ta: np.ndarray, ea: np.ndarray, band: float, t_event: float):
    """(time after ``t_event`` at which the error last left ``band`` (0.0: never left it), whether
    it was back inside by the end); the time is None when it was not."""
    out = np.flatnonzero(ea > band)
    if out.size == 0:
        return 0.0, True
    if out[-1] == len(ea) - 1:
        return None, False
    return float(ta[out[-1]] - t_event), True


def recoveries(events: list[tuple[str, float]], series: np.ndarray) -> list[dict]:
    """``recovery`` after every event (name, time it ends, s) that ends before the series does.
    series: (k, 2) time (s) and payload position error (m)."""
    if len(series) == 0:
        return []
    t, err = series[:, 0], series[:, 1]
    return [{"event": name, **recovery(t, err, te)} for name, te in events if te < t[-1]]


def hold_metrics(acc: np.ndarray, poses: dict[int, np.ndarray]) -> list[dict]:
    """Mean errors over the second half of each hold the run reached.

    acc: (holds, 5) per hold: samples, sums of payload position error (m), orientation error (rad),
    worst robot error (m), and the largest tension (N). poses: hold index -> its commanded pose
    [x, y, z, roll, pitch, yaw] (m, rad)."""
    out = []
    for h, (k, pe, ae, re, tmax) in enumerate(acc):
        if k == 0:
            continue
        out.append(
            {
                "hold": h,
                "pose": poses[h],
                "payload_position_error_m": pe / k,
                "payload_orientation_error_rad": ae / k,
                "robot_error_m": re / k,
                "max_tension_n": tmax,
            }
        )
    return out
