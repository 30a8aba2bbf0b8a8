"""Natural frequencies measured in a run against the stability analysis (robots held still).

The payload's logged pose is projected on each mode shape of ``aerotow.statics.stability`` at the
rest it swings about (mass-weighted: eta_k = d^T M v_k, d = (dr, rotation vector)); the frequency
of mode k is the peak of the Hann-windowed, zero-padded spectrum of eta_k. With small offsets the
modes decouple and each peak is that mode's frequency; large offsets excite harmonics and shift
the peaks (the analysis is linear).
"""

from __future__ import annotations

import numpy as np

from aerotow.model.pose import (
    normalized_quaternion,
    quaternion_from_rotation,
    quaternion_inverse,
    quaternion_multiply,
    rotvec_from_quaternion,
)
from aerotow.model.team import Team
from aerotow.statics.direct import equilibria
from aerotow.statics.stability import analyze


def measured_frequencies(
    t: np.ndarray,
    position: np.ndarray,
    quat_wxyz: np.ndarray,
    rest_position: np.ndarray,
    rest_rotation: np.ndarray,
    modes: np.ndarray,
    mass: float,
    inertia: np.ndarray,
) -> np.ndarray:
    """(d,) Hz: the spectral peak of each mode's coordinate.

    t: (k,) s, evenly spaced; position: (k, 3) m; quat_wxyz: (k, 4) body to world; rest_position
    (3,) m and rest_rotation (3, 3) of the rest; modes: (d, 6) shapes (dr, dtheta); mass kg;
    inertia: (3, 3) body frame, kg m^2."""
    q = np.asarray(quat_wxyz, dtype=float)
    rest = quaternion_inverse(quaternion_from_rotation(rest_rotation))
    rot = rotvec_from_quaternion(quaternion_multiply(normalized_quaternion(q), rest))
    disp = np.concatenate([position - rest_position, rot], axis=1)
    M = np.zeros((6, 6))
    M[:3, :3] = mass * np.eye(3)
    M[3:, 3:] = rest_rotation @ inertia @ rest_rotation.T
    dt = float(t[1] - t[0])
    nfft = 64 * len(t)
    freq = np.fft.rfftfreq(nfft, dt)
    out = []
    for v in modes:
        eta = disp @ M @ v
        eta = (eta - eta.mean()) * np.hanning(len(eta))
        spec = np.abs(np.fft.rfft(eta, nfft))
        out.append(freq[np.argmax(spec[1:]) + 1])
    return np.array(out)


def free_oscillation_report(
    team: Team, robots: np.ndarray, t: np.ndarray, pos: np.ndarray, quat_wxyz: np.ndarray
) -> dict | None:
    """Predicted and measured natural frequencies for a run with the robots held at ``robots``
    (n, 3) m; t (k,) s, pos (k, 3) m, quat_wxyz (k, 4): the payload's logged pose. The rest is the
    valid, stable, all-taut one nearest the payload's mean position. None when there is no such
    rest or less than two seconds of samples."""
    if len(t) < 2 or t[-1] - t[0] < 2.0:
        return None
    rests = []
    for e in equilibria(team, robots, include_slack=False):
        if e.valid:
            st = analyze(team, robots, e)
            if st.stable and len(st.frequencies_hz) == len(st.modes):
                rests.append((np.linalg.norm(e.position - pos.mean(axis=0)), e, st))
    if not rests:
        return None
    _, e, st = min(rests, key=lambda r: r[0])
    p = team.payload
    meas = measured_frequencies(
        t, pos, quat_wxyz, e.position, e.rotation, st.modes, p.mass, p.inertia
    )
    resolution = 1.0 / (t[-1] - t[0])
    return {
        "predicted": st.frequencies_hz.tolist(),
        "measured": meas.tolist(),
        "relative_difference": (meas / st.frequencies_hz - 1.0).tolist(),
        "spectral_resolution_hz": resolution,
    }
