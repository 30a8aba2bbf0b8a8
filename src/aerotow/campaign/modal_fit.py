"""Per-mode decay rates of the payload's swing, fitted to a run's log after a push.

The payload's logged pose minus its commanded pose gives the displacement d(t) = (dr, dtheta)
(m, rotation vector in rad, world axes) at times t. It is projected on the mode shapes v_k of
``aerotow.statics.stability`` at the configuration (the rest with the robots held at their
targets, mass-normalised: v_k^T M v_k = 1), eta_k(t) = d(t)^T M v_k (sqrt(kg) m). Each eta_k over
the window after the push is fitted, by nonlinear least squares, with a damped sinusoid

    eta(t) = A exp(-sigma (t - t0)) cos(omega (t - t0) + phi) + c

started from the spectral peaks of eta_k and the held-robot frequency (omega) and the slope of
its log envelope (sigma).
sigma (1/s) is the mode's decay rate, omega / 2 pi its frequency in closed loop (the robots move,
so it differs from the held-robot prediction, which is reported beside it). The dominant mode is
the one with the most energy at the start of the window, omega^2 A^2 / 2 (J).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import curve_fit
from scipy.spatial.transform import Rotation

from aerotow.statics.settle import settle
from aerotow.statics.stability import analyze, mass_matrix


def damped(t: np.ndarray, A: float, sigma: float, omega: float, phi: float, c: float):
    """A exp(-sigma t) cos(omega t + phi) + c; t: (k,) s."""
    return A * np.exp(-sigma * t) * np.cos(omega * t + phi) + c


def _peaks(freq: np.ndarray, spec: np.ndarray, count: int) -> list[float]:
    """The ``count`` highest local maxima of a spectrum (Hz), highest first, DC excluded."""
    inner = np.flatnonzero((spec[1:-1] > spec[:-2]) & (spec[1:-1] >= spec[2:])) + 1
    best = inner[np.argsort(spec[inner])[::-1][:count]]
    return [float(freq[j]) for j in best]


def fit_damped_sinusoid(t: np.ndarray, y: np.ndarray, hint_hz: float | None = None) -> dict:
    """Fit ``damped`` to samples y at times t ((k,), evenly spaced, t[0] the window's start).

    Starts: the three highest peaks of the zero-padded spectrum (no taper: a fast decay lives at
    the window's start) and ``hint_hz`` if given, each with the decay rate from the slope of the
    log envelope and two phases; the least-squares best wins. Returns decay_rate_1_s (sigma),
    frequency_hz (omega / 2 pi), amplitude (|A|, y's unit) and r2 (the fraction of y's variance
    about its mean that the fit explains)."""
    t = np.asarray(t, dtype=float) - t[0]
    y = np.asarray(y, dtype=float)
    dt = float(t[1] - t[0])
    yc = y - y.mean()
    nfft = 16 * len(t)
    freq = np.fft.rfftfreq(nfft, dt)
    starts = _peaks(freq, np.abs(np.fft.rfft(yc, nfft)), 3) + ([hint_hz] if hint_hz else [])
    f_low = 1.0 / (t[-1] + dt)
    total = float(np.sum(yc**2)) or 1e-300
    best = None
    for f0 in starts:
        omega0 = 2 * np.pi * max(f0, f_low)
        # envelope: the running maximum of |y - mean| over one period; its log's slope -> sigma
        span = max(1, min(len(yc) // 2, round(2 * np.pi / omega0 / dt)))
        env = np.array([np.abs(yc[j : j + span]).max() for j in range(0, len(yc) - span + 1)])
        keep = env > 0.05 * env.max()
        sigma0 = 0.5
        if keep.sum() > 3:
            slope = np.polyfit(t[: len(env)][keep], np.log(env[keep]), 1)[0]
            sigma0 = float(np.clip(-slope, 1e-3, 50.0))
        A0 = float(np.abs(yc[:span]).max()) or 1e-12
        for phi0 in (0.0, np.pi / 2):
            try:
                p, _ = curve_fit(
                    damped,
                    t,
                    y,
                    p0=[A0, sigma0, omega0, phi0, float(y[-len(y) // 4 :].mean())],
                    bounds=(
                        [0, -5.0, 0.5 * omega0, -4 * np.pi, -np.inf],
                        [np.inf, 100.0, 2 * omega0, 4 * np.pi, np.inf],
                    ),
                    maxfev=4000,
                )
            except RuntimeError:
                continue
            res = float(np.sum((y - damped(t, *p)) ** 2))
            if best is None or res < best[1]:
                best = (p, res)
    if best is None:
        return {"decay_rate_1_s": None, "frequency_hz": None, "amplitude": None, "r2": None}
    p, res = best
    return {
        "decay_rate_1_s": float(p[1]),
        "frequency_hz": float(p[2] / (2 * np.pi)),
        "amplitude": float(abs(p[0])),
        "r2": float(1.0 - res / total),
    }


def displacement(position, quat_wxyz, ref_position, ref_quat_wxyz) -> np.ndarray:
    """(k, 6) (dr m, dtheta rad): pose minus reference, dtheta the rotation vector of R R_ref^T.
    All inputs (k, 3) or (k, 4), quaternions w x y z body to world."""
    q = np.asarray(quat_wxyz, dtype=float)[:, [1, 2, 3, 0]]
    qr = np.asarray(ref_quat_wxyz, dtype=float)[:, [1, 2, 3, 0]]
    rot = Rotation.from_quat(q) * Rotation.from_quat(qr).inv()
    return np.concatenate(
        [np.asarray(position) - np.asarray(ref_position), rot.as_rotvec()], axis=1
    )


def modal_decay(
    t: np.ndarray, disp: np.ndarray, modes: np.ndarray, M: np.ndarray, predicted_hz: np.ndarray
) -> dict:
    """Fit every mode. t: (k,) s; disp: (k, 6) displacement; modes: (d, 6) mass-normalised shapes;
    M: (6, 6) mass matrix; predicted_hz: (d,) held-robot frequencies. Returns flat numbers:
    mode{k}_decay_rate_1_s, mode{k}_frequency_hz, mode{k}_predicted_hz, mode{k}_amplitude,
    mode{k}_r2, dominant_mode, decay_rate_dominant_1_s, decay_rate_slowest_1_s."""
    eta = disp @ M @ modes.T  # (k, d)
    out: dict = {}
    energy, rates = [], []
    for k in range(modes.shape[0]):
        f = fit_damped_sinusoid(t, eta[:, k], float(predicted_hz[k]))
        for key, v in f.items():
            out[f"mode{k}_{key}"] = v
        out[f"mode{k}_predicted_hz"] = float(predicted_hz[k])
        ok = f["decay_rate_1_s"] is not None
        energy.append(0.5 * (2 * np.pi * f["frequency_hz"] * f["amplitude"]) ** 2 if ok else -1.0)
        rates.append(f["decay_rate_1_s"] if ok else np.inf)
    k_dom = int(np.argmax(energy))
    out["dominant_mode"] = k_dom
    out["decay_rate_dominant_1_s"] = out[f"mode{k_dom}_decay_rate_1_s"]
    finite = [r for r in rates if np.isfinite(r)]
    out["decay_rate_slowest_1_s"] = float(min(finite)) if finite else None
    return out


def run_modal_decay(scenario, log, window_s: float = 12.0) -> dict | None:
    """Modal decay rates after the scenario's last push, from a run's log (pandas DataFrame of
    ``log.parquet``). None when the scenario has no push or the log ends within 2 s of it."""
    from aerotow.sim.runner import setup

    if not scenario.disturbances:
        return None
    t_event = max(d.time + d.duration for d in scenario.disturbances)
    t = log["t"].to_numpy()
    sel = (t >= t_event) & (t <= t_event + window_s)
    if sel.sum() < 2 or t[sel][-1] - t_event < 2.0:
        return None
    s = setup(scenario)
    eq = settle(s.team, s.targets, s.pose)
    st = analyze(s.team, s.targets, eq)
    lg = log[sel]
    pay = [f"payload_{k}" for k in ("x", "y", "z")]
    quat = [f"payload_{k}" for k in ("qw", "qx", "qy", "qz")]
    disp = displacement(
        lg[pay].to_numpy(),
        lg[quat].to_numpy(),
        lg[[f"payload_ref_{k}" for k in ("x", "y", "z")]].to_numpy(),
        lg[[f"payload_ref_{k}" for k in ("qw", "qx", "qy", "qz")]].to_numpy(),
    )
    out = modal_decay(t[sel], disp, st.modes, mass_matrix(s.team, eq), st.frequencies_hz)
    out["window_s"] = [float(t_event), float(t[sel][-1])]
    return out
