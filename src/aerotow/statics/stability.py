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
from aerotow.statics.equilibrium import Equilibrium
from aerotow.statics.hessian import lagrangian_hessian, tangent_basis


@dataclass(frozen=True)
class Stability:
    """Stability of one equilibrium and the payload's natural frequencies (from ``analyze``).

    d is the number of free directions of the payload with its taut cables as rigid rods
    (6 minus the number of independent taut cables). The signature does not depend on
    coordinates; the paper's (phi1, theta1, phi2) Hessian is given for comparison with the
    paper's eq. (8)-(9). A slack cable's robot does not touch the payload there.

    Attributes:
        signature: (n_pos, n_neg, n_zero) eigenvalue counts of the reduced Hessian (d in all).
        omega_squared: (d,) generalised eigenvalues omega^2, 1/s^2, ascending (negative: a
            divergence rate squared).
        frequencies_rad_s: natural frequencies omega of the oscillating modes (omega^2 > 0),
            ascending, rad/s.
        frequencies_hz: the same in Hz (omega / 2 pi).
        modes: (d, 6) mode shapes (dr m, dtheta rad, world axes), one row per omega_squared.
        paper_hessian: (3, 3) Hessian of the potential in the paper's (phi1, theta1, phi2),
            J/rad^2, or None where that chart is singular (cable 1 vertical) or the equilibrium is
            not an all-taut three-cable one.
        paper_eigenvalues: (3,) its eigenvalues, J/rad^2, ascending, or None.
        stable: valid tensions and a positive-definite reduced Hessian (with six independent taut
            rods the payload cannot move at all: stable when valid), or, for a payload hanging
            from one cable, positive definite but for the rotation about that cable, which neither
            gravity nor the cable resists.
        neutral: for such a single-cable rest, "rotation about cable i"; None otherwise.
    """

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
    """Signature, natural frequencies and the paper's Hessian for one equilibrium.

    The exact Hessian of the Lagrangian (module docstring) restricted to the tangent space of the
    taut cables, and the generalised eigenproblem with the payload's kinetic-energy metric
    diag(m 1, R I R^T).

    Args:
        team: the team.
        robots: (n, 3) robot positions held still, world frame, m.
        eq: the equilibrium (from ``equilibria``, ``settle`` or ``solve_taut_set``).
        zero_tol: an eigenvalue within zero_tol * m g L (L the largest attachment distance from
            C, m) counts as zero; relative, dimensionless.

    Returns:
        stability: signature, frequencies (rad/s and Hz), modes and stability.
    """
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
    """An equilibrium with its stability analysis (from ``rests``).

    Attributes:
        equilibrium: the rest.
        stability: its stability and natural frequencies.
        plane_normal: (3,) unit normal of the attachment plane in the body frame, on the robots'
            side (``Payload.normal``).
    """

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
    """Every equilibrium for robots held still, each with its stability.

    ``equilibria`` then ``analyze`` on each; the paper's Table I lists such rests.

    Args:
        team: the team.
        robots: (n, 3) robot positions held still, world frame, m.
        samples: seeded orientations per taut set (>= 8; None: ``DEFAULT_SAMPLES``, 128).
        seed: seed of the orientation sample; the same seed gives the same result.
        include_slack: also search rests on fewer cables than all.

    Returns:
        rests: in the order of ``equilibria``.

    Raises:
        AerotowError: as ``equilibria`` (bad robot positions, sample count or size).
    """
    from aerotow.statics.direct import DEFAULT_SAMPLES, check_robots, equilibria

    q = check_robots(team, robots)
    eqs = equilibria(team, q, samples or DEFAULT_SAMPLES, seed, include_slack)
    return [Rest(e, analyze(team, q, e), team.payload.normal) for e in eqs]


@dataclass(frozen=True)
class Uniqueness:
    """Whether a design pose is the only stable rest (from ``uniqueness``).

    Attributes:
        found: the design pose is among the equilibria.
        design_stable: it is found and stable.
        unique: it is stable and no other rest is.
        others: the other stable rests.
    """

    found: bool
    design_stable: bool
    unique: bool
    others: list[Rest]


def uniqueness(team: Team, robots: np.ndarray, design: Pose, tol: float = 1e-6, **kw) -> Uniqueness:
    """Is ``design`` the only stable rest of the payload for these robot positions (Sect. VI)?

    A configuration the planner picks should hold the payload at one pose only: if another
    stable rest exists, a disturbance can move the payload there and the robots, held still,
    would not bring it back.

    Args:
        team: the team.
        robots: (n, 3) robot positions, world frame, m.
        design: the intended payload pose.
        tol: a rest is the design when its position (m) and rotation matrix entries agree with
            the design's to within tol.
        **kw (Any): passed to ``rests`` (``samples``, ``seed``, ``include_slack``).

    Returns:
        result: found, design_stable, unique and the other stable rests.

    Raises:
        AerotowError: as ``rests``.
    """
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
