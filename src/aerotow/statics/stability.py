"""Stability of an equilibrium and the payload's natural frequencies (Sect. III-C).

Coordinates: a small displacement of the payload is x = (dr, dtheta), the centre-of-mass shift (m)
and a rotation vector (rad, world axes, R' = exp([dtheta]x) R). The taut cables are rigid rods,
g_i(x) = (|p_i - q_i|^2 - l_i^2)/2 = 0, and V = m g z_C. At an equilibrium with tensions lambda_i,
the Lagrangian L = V + sum_i mu_i g_i with mu_i = lambda_i / l_i is stationary in all six
directions, and its Hessian is exact in closed form:

    d2 g_i = J_i^T J_i + [[0, 0], [0, (e b^T + b e^T)/2 - (e . b) 1]],   J_i = [1, -[b]x],

with e = p_i - q_i and b = p_i - r (V is linear in x, so it adds nothing). Restricted to the
tangent space Z of the taut constraints this is the reduced Hessian; its numbers of positive,
negative and zero eigenvalues (the signature) do not depend on coordinates. Stable means valid
tensions and a positive-definite reduced Hessian.

Natural frequencies: with the kinetic energy (m |dr/dt|^2 + w^T I_world w)/2, the generalised
eigenproblem Z^T H Z v = omega^2 Z^T M Z v on the tangent space.

The paper's coordinates (phi1, theta1, phi2), eq. (8)-(9): phi_i is the polar angle of p_i - q_i
from +z (so z(p_i) = z_i + l_i cos phi_i, as in (7)) and theta_i its azimuth. Their Hessian at an
equilibrium is T^T H T with T = dx/d(phi1, theta1, phi2) from the implicit function theorem; it is
exact there because the Lagrangian's gradient vanishes. The chart is singular when cable 1 is
vertical (theta1 undefined), e.g. the paper's Fig. 9(c); then only the coordinate-free numbers are
reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from aerotow.model.pose import Pose, skew
from aerotow.model.team import Team
from aerotow.statics.direct import Equilibrium
from aerotow.statics.hessian import lagrangian_hessian, tangent_basis


@dataclass(frozen=True)
class Stability:
    """signature: (n_pos, n_neg, n_zero) of the reduced Hessian. omega_squared: (d,) 1/s^2, the
    generalised eigenvalues (negative: divergence rate squared). frequencies_rad_s, frequencies_hz:
    natural frequencies of the oscillating modes (omega^2 > 0), ascending. modes: (d, 6) mode
    shapes (dr, dtheta). paper_hessian: (3, 3) J/rad^2 in (phi1, theta1, phi2) or None where that
    chart is singular; paper_eigenvalues: its eigenvalues. stable: valid and positive definite
    (with six independent taut rods the payload cannot move at all: stable when valid), or, for a
    payload hanging from one cable, positive definite but for the rotation about that cable,
    which neither gravity nor the cable resists: ``neutral`` then says so ("rotation about cable
    i"; None otherwise). A slack cable's robot does not touch the payload there."""

    signature: tuple[int, int, int]
    omega_squared: np.ndarray
    frequencies_rad_s: np.ndarray
    frequencies_hz: np.ndarray
    modes: np.ndarray
    paper_hessian: np.ndarray | None
    paper_eigenvalues: np.ndarray | None
    stable: bool
    neutral: str | None = None


def mass_matrix(team: Team, eq: Equilibrium) -> np.ndarray:
    """(6, 6) kinetic-energy metric in (dr, dtheta): diag(m 1, R I R^T)."""
    M = np.zeros((6, 6))
    M[:3, :3] = team.payload.mass * np.eye(3)
    M[3:, 3:] = eq.rotation @ team.payload.inertia @ eq.rotation.T
    return M


def paper_chart(team: Team, robots: np.ndarray, eq: Equilibrium) -> np.ndarray | None:
    """T = dx/d(phi1, theta1, phi2) (6, 3) at an all-taut three-cable equilibrium, or None."""
    if team.n != 3 or not eq.taut.all():
        return None
    q = robots
    L = team.cable_lengths
    r = eq.position
    d1 = eq.attachments[0] - q[0]
    phi1 = np.arccos(np.clip(d1[2] / L[0], -1, 1))
    th1 = np.arctan2(d1[1], d1[0])
    if abs(np.sin(phi1)) < 1e-6:
        return None  # cable 1 vertical: theta1 is undefined
    d2 = eq.attachments[1] - q[1]
    phi2 = np.arccos(np.clip(d2[2] / L[1], -1, 1))
    Gx = np.zeros((6, 6))
    b1 = eq.attachments[0] - r
    b2 = eq.attachments[1] - r
    Gx[:3] = np.hstack([np.eye(3), -skew(b1)])
    Gx[3] = np.hstack([np.eye(3), -skew(b2)])[2]
    for row, i in ((4, 1), (5, 2)):
        e = eq.attachments[i] - q[i]
        b = eq.attachments[i] - r
        Gx[row] = np.concatenate([e, np.cross(b, e)])
    Gp = np.zeros((6, 3))
    Gp[:3, 0] = -L[0] * np.array(
        [np.cos(phi1) * np.cos(th1), np.cos(phi1) * np.sin(th1), -np.sin(phi1)]
    )
    Gp[:3, 1] = -L[0] * np.array([-np.sin(phi1) * np.sin(th1), np.sin(phi1) * np.cos(th1), 0.0])
    Gp[3, 2] = L[1] * np.sin(phi2)
    if np.linalg.cond(Gx) > 1e10:
        return None  # (phi1, theta1, phi2) is not a chart here
    return -np.linalg.solve(Gx, Gp)


def analyze(team: Team, robots: np.ndarray, eq: Equilibrium, zero_tol: float = 1e-8) -> Stability:
    """Signature, natural frequencies and the paper's Hessian for one equilibrium."""
    q = np.asarray(robots, dtype=float)
    H, A = lagrangian_hessian(team, q, eq)
    Z = tangent_basis(A)
    if Z.shape[1] == 0:
        # six independent rigid rods hold the payload immobile: nothing can move, nothing oscillates
        empty = np.zeros(0)
        return Stability(
            (0, 0, 0), empty, empty, empty, np.zeros((0, 6)), None, None, bool(eq.valid)
        )
    M = mass_matrix(team, eq)
    Hr = Z.T @ H @ Z
    Mr = Z.T @ M @ Z
    Ls = max(float(np.linalg.norm(team.payload.attachments - team.payload.com, axis=1).max()), 1e-3)
    scale = team.weight * Ls
    ev = np.linalg.eigvalsh(0.5 * (Hr + Hr.T))
    tol = zero_tol * scale
    sig = (int(np.sum(ev > tol)), int(np.sum(ev < -tol)), int(np.sum(np.abs(ev) <= tol)))
    w2, V = scipy.linalg.eigh(0.5 * (Hr + Hr.T), 0.5 * (Mr + Mr.T))
    modes = (Z @ V).T
    pos = w2 > tol / max(np.linalg.eigvalsh(Mr).max(), 1e-300)
    freq = np.sqrt(w2[pos])
    T = paper_chart(team, q, eq)
    if T is not None:
        Hp = T.T @ H @ T
        Hp = 0.5 * (Hp + Hp.T)
        pe = np.linalg.eigvalsh(Hp)
    else:
        Hp, pe = None, None
    stable = bool(eq.valid and sig[1] == 0 and sig[2] == 0 and eq.taut.any())
    neutral = None
    if eq.valid and sig[1] == 0 and sig[2] == 1 and int(eq.taut.sum()) == 1:
        # hanging from one cable: the one zero eigenvalue must be the rotation about that cable
        (i,) = np.flatnonzero(eq.taut)
        u = q[i] - eq.attachments[i]
        u /= np.linalg.norm(u)
        b = eq.attachments[i] - eq.position
        spin = np.concatenate([-np.cross(u, b), u])  # a turn about the cable's line
        ev_v = np.linalg.eigh(0.5 * (Hr + Hr.T))[1]
        null = Z @ ev_v[:, int(np.argmin(np.abs(ev)))]
        if abs(null @ spin) > (1 - 1e-6) * np.linalg.norm(null) * np.linalg.norm(spin):
            stable, neutral = True, f"rotation about cable {i}"
    return Stability(sig, w2, freq, freq / (2 * np.pi), modes, Hp, pe, stable, neutral)


@dataclass(frozen=True)
class Rest:
    """An equilibrium with its stability analysis."""

    equilibrium: Equilibrium
    stability: Stability
    plane_normal: np.ndarray  # body-frame normal of the attachment plane, robots' side

    @property
    def flipped(self) -> bool:
        """True when the attachment plane's robot side faces down (the paper excludes such poses).
        A plane on edge (its normal horizontal to 1e-9, as in a rest hanging from one or two
        cables) is not flipped, whichever way rounding tips it: mirrored rests read alike."""
        return bool(self.equilibrium.rotation[2] @ self.plane_normal < -1e-9)


def rests(
    team: Team,
    robots: np.ndarray,
    samples: int | None = None,
    seed: int = 0,
    include_slack: bool = True,
) -> list[Rest]:
    """Every equilibrium for robots held at ``robots`` ((n, 3) m), each with its stability."""
    from aerotow.statics.direct import DEFAULT_SAMPLES, check_robots, equilibria

    q = check_robots(team, robots)
    eqs = equilibria(team, q, samples or DEFAULT_SAMPLES, seed, include_slack)
    return [Rest(e, analyze(team, q, e), team.payload.normal) for e in eqs]


@dataclass(frozen=True)
class Uniqueness:
    """found: the design pose is among the equilibria; design_stable; unique: it is the only stable
    rest; others: the other stable rests."""

    found: bool
    design_stable: bool
    unique: bool
    others: list[Rest]


def uniqueness(team: Team, robots: np.ndarray, design: Pose, tol: float = 1e-6, **kw) -> Uniqueness:
    """Is ``design`` the only stable rest of the payload for these robot positions (Sect. VI)?"""
    all_rests = rests(team, robots, **kw)
    stable = [r for r in all_rests if r.stability.stable]

    def is_design(r: Rest) -> bool:
        e = r.equilibrium
        return bool(
            np.abs(e.position - design.position).max() < tol
            and np.abs(e.rotation - design.rotation).max() < tol
        )

    mine = [r for r in all_rests if is_design(r)]
    others = [r for r in stable if not is_design(r)]
    design_stable = bool(mine and mine[0].stability.stable)
    return Uniqueness(bool(mine), design_stable, design_stable and not others, others)
