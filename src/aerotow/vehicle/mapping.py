"""From a world-frame force to attitude and thrust: the paper's (12)-(13) and a closed form.

For the current yaw gamma, the thrust direction of R(alpha, beta, gamma) = Rz Ry Rx is

    R e3 = (c_g s_b c_a + s_g s_a,  s_g s_b c_a - c_g s_a,  c_b c_a),

so with F' = Rz(-gamma) F (the force in the yaw-aligned frame) the branch-free solution is

    f_z = |F|,   alpha = atan2(-F'_y, sqrt(F'_x^2 + F_z^2)),   beta = atan2(F'_x, F_z).

The paper's (13) gives the same magnitudes through arccos, with signs chosen piecewise over yaw
intervals bounded by gamma_1, gamma_2. Measured against the closed form (tests): on random forces
with F_z > 0 and F_x, F_y != 0 both give the same thrust vector. Where (13) is singular or weak:
the interval formulas divide by F_y (the paper gives separate rules for F_y = 0, implemented
here); at F_x = 0 with F_y > 0 the beta rule's test atan(sqrt(1 + Fx^2/Fy^2) - Fx/Fy) > pi/4 is the
tie atan(1) = pi/4, the "otherwise" interval is taken and the pitch sign is wrong at every yaw
but 0 and +-pi: 718 of 721 yaws on a 0.5 degree grid of [-pi, pi] (pinned by
tests/test_fidelity.py), a thrust error of 2 |F_y| |sin gamma| (0.73 N for F = (0, 0.4, 5) N at
gamma = -2 rad); F_x = 0 with F_y < 0, and F_y = 0, come out right. Near hover arccos of a number
close to 1 loses precision (about 1e-9 N at 1e-6 rad tilt). The paper's alpha condition
``-atan(Fx/Fy) > pi/2`` can never hold (atan lies in (-pi/2, pi/2)). ``force_to_attitude_paper``
implements (13) literally; the simulator uses the closed form. Everything is vectorised over a leading batch axis.
"""

from __future__ import annotations

import numpy as np

from aerotow.model.pose import rotation_from_euler


def force_to_attitude(F: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch and thrust that point a quadrotor's thrust along a world force, closed form.

    The branch-free inverse of the paper's thrust direction R(alpha, beta, gamma) e3 at the
    current yaw (module docstring): with F' = Rz(-gamma) F, f_z = |F|,
    alpha = atan2(-F'_y, sqrt(F'_x^2 + F_z^2)), beta = atan2(F'_x, F_z). The simulator uses
    this; ``force_to_attitude_paper`` is the paper's (13) for comparison.

    Args:
        F: (..., 3) desired thrust force, world frame, N.
        yaw: (...) current yaw gamma, rad.

    Returns:
        alpha: (...) roll, rad.
        beta: (...) pitch, rad.
        fz: (...) thrust magnitude |F|, N.
    """
    F = np.asarray(F, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    fx = F[..., 0] * c + F[..., 1] * s
    fy = -F[..., 0] * s + F[..., 1] * c
    fz = F[..., 2]
    alpha = np.arctan2(-fy, np.sqrt(fx * fx + fz * fz))
    beta = np.arctan2(fx, fz)
    return alpha, beta, np.linalg.norm(F, axis=-1)


def thrust_vector(
    alpha: np.ndarray, beta: np.ndarray, yaw: np.ndarray, fz: np.ndarray
) -> np.ndarray:
    """The force the rotors apply in the world: R(alpha, beta, gamma) e3 f_z.

    The forward map of ``force_to_attitude`` (the tests use it to check both inverses).

    Args:
        alpha: (...) roll, rad.
        beta: (...) pitch, rad.
        yaw: (...) yaw gamma, rad.
        fz: (...) thrust along the body z axis, N.

    Returns:
        F: (..., 3) thrust force, world frame, N.
    """
    R = rotation_from_euler(alpha, beta, yaw)
    return R[..., :, 2] * np.asarray(fz)[..., None]


def _in(g, lo, hi):
    return (g >= lo) & (g <= hi)


def force_to_attitude_paper(
    F: np.ndarray, yaw: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's (13) with its piecewise sign rules, literally (see the module docstring).

    Kept to measure the paper's formula against the closed form: it agrees for F_z > 0 and
    F_x, F_y != 0, and gets the pitch sign wrong for F_x = 0, F_y > 0 at almost every yaw (the
    module docstring has the numbers).

    Args:
        F: (..., 3) desired thrust force, world frame, N, with F_z > 0.
        yaw: (...) current yaw gamma, rad, in [-pi, pi].

    Returns:
        alpha: (...) roll, rad; NaN where F_x or F_y is exactly 0 and no rule of the paper
            applies.
        beta: (...) pitch, rad (NaN likewise).
        fz: (...) thrust magnitude |F|, N.
    """
    F = np.asarray(F, dtype=float)
    g = np.asarray(yaw, dtype=float)
    Fx, Fy, Fz = F[..., 0], F[..., 1], F[..., 2]
    fz = np.sqrt(Fx**2 + Fy**2 + Fz**2)
    an = Fx**2 + 2 * Fx * Fy * np.sin(2 * g) + Fy**2 + 2 * Fz**2 + (Fx**2 - Fy**2) * np.cos(2 * g)
    a_mag = np.arccos(np.clip(np.sqrt(np.maximum(an, 0)) / (np.sqrt(2) * fz), -1, 1))
    b_mag = np.arccos(np.clip(Fz / np.sqrt(Fz**2 + (Fx * np.cos(g) + Fy * np.sin(g)) ** 2), -1, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = Fx / Fy
        # alpha: [g1, g2] = -atan(Fx/Fy) + [-pi/2, pi/2] (the paper's other case never occurs)
        ca = -np.arctan(ratio)
        shift = np.where(ca > np.pi / 2, -np.pi, 0.0)
        g1, g2 = ca - np.pi / 2 + shift, ca + np.pi / 2 + shift
        mid = _in(g, g1, g2)
        sign_a = np.where(Fy > 0, np.where(mid, -1.0, 1.0), np.where(mid, 1.0, -1.0))
        # beta: [g1, g2] = 2 atan(sqrt(1 + Fx^2/Fy^2) - Fx/Fy) + ([-3pi/2, -pi/2] or [-pi/2, pi/2])
        cb0 = np.arctan(np.sqrt(1 + ratio**2) - ratio)
        cb = 2 * cb0
        lo = np.where(cb0 > np.pi / 4, cb - 3 * np.pi / 2, cb - np.pi / 2)
        hi = np.where(cb0 > np.pi / 4, cb - np.pi / 2, cb + np.pi / 2)
        midb = _in(g, lo, hi)
        sign_b = np.where(Fx > 0, np.where(midb, 1.0, -1.0), np.where(midb, -1.0, 1.0))
    # F_y = 0: the paper's rules over [-pi, 0] and [0, pi] for alpha, [-pi,-pi/2], [-pi/2,pi/2], [pi/2,pi] for beta
    y0 = Fy == 0
    sign_a = np.where(
        y0, np.where(Fx > 0, np.where(g <= 0, -1.0, 1.0), np.where(g <= 0, 1.0, -1.0)), sign_a
    )
    midb0 = _in(g, -np.pi / 2, np.pi / 2)
    sign_b = np.where(
        y0, np.where(Fx > 0, np.where(midb0, 1.0, -1.0), np.where(midb0, -1.0, 1.0)), sign_b
    )
    alpha = sign_a * a_mag
    beta = sign_b * b_mag
    trivial = (Fx == 0) & (Fy == 0)
    alpha = np.where(trivial, 0.0, alpha)
    beta = np.where(trivial, 0.0, beta)
    return alpha, beta, fz


def inputs_from_attitude(alpha, beta, nu3, fz, params) -> np.ndarray:
    """The paper's inputs nu from an attitude and thrust: its (10) inverted and saturated.

    nu = (alpha / alpha_max, beta / beta_max, nu3, f_z / f_max), with nu1..nu3 clipped to
    [-1, 1] and nu4 to [0, 1]: what the vehicle's command link carries.

    Args:
        alpha (np.ndarray): (...) roll, rad.
        beta (np.ndarray): (...) pitch, rad.
        nu3 (np.ndarray): (...) yaw input, dimensionless (yaw-rate command scaled by
            ``gamma_inc``).
        fz (np.ndarray): (...) thrust, N.
        params (QuadrotorParams): the vehicle (``alpha_max``, ``beta_max`` rad; ``f_max`` N).

    Returns:
        nu: (..., 4) the inputs, dimensionless.
    """
    nu = np.stack(
        np.broadcast_arrays(
            np.asarray(alpha) / params.alpha_max,
            np.asarray(beta) / params.beta_max,
            np.asarray(nu3, dtype=float),
            np.asarray(fz) / params.f_max,
        ),
        axis=-1,
    )
    nu[..., :3] = np.clip(nu[..., :3], -1.0, 1.0)
    nu[..., 3] = np.clip(nu[..., 3], 0.0, 1.0)
    return nu
