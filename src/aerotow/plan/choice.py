"""Choosing a configuration in Q_M: maximise the smallest natural frequency of the payload.

For a payload pose, every valid point of the normalized-coordinate space (tension bound,
separations, optionally the room) is a configuration holding the payload there. The design pose
is an equilibrium of its own robots with the closed-form tensions, so its stability and natural
frequencies follow from ``aerotow.statics.stability.analyze`` without solving the direct problem.
We maximise the smallest natural frequency of the generalised eigenproblem (mass and inertia
included). The paper uses the smallest eigenvalue of the Hessian (9) in its (phi1, theta1, phi2)
chart instead; that number depends on the chart and ignores the inertia, so we report it beside
ours but do not optimise it.

Search: the valid points of a coarse grid (compiled workspace kernel), scored; then Nelder-Mead
from the best few, with invalid points rejected; the winner is checked to be the only stable rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from aerotow.errors import AerotowError
from aerotow.model.pose import Pose
from aerotow.model.team import Team
from aerotow.statics.direct import Equilibrium
from aerotow.statics.normalized import solve_normalized
from aerotow.statics.stability import analyze, uniqueness
from aerotow.statics.workspace import Limits, classify_grid, classify_points


@dataclass(frozen=True)
class Choice:
    """The configuration ``choose_configuration`` picked, with its stability.

    Attributes:
        normalized: (3,) the normalized coordinates (x_hat1, y_hat1, y_hat2), dimensionless
            (three robots; None for other teams, see ``free``).
        robots: (n, 3) robot positions, world frame, m.
        tensions: (n,) cable tensions at the design pose, N.
        frequencies_hz: (k,) the payload's natural frequencies, Hz, ascending (empty where six
            or more independent taut cables hold it rigidly).
        paper_min_eigenvalue: smallest eigenvalue of the paper's Hessian (9), J/rad^2 (None
            where the chart is singular).
        unique: the design pose is the only stable rest for these robots.
        evaluated: how many configurations were scored (grid points and Nelder-Mead
            evaluations).
        free: (3n - 6,) the free force coordinates, units of m g (teams other than three
            robots; None for three).
    """

    normalized: np.ndarray
    robots: np.ndarray
    tensions: np.ndarray
    frequencies_hz: np.ndarray
    paper_min_eigenvalue: float | None
    unique: bool
    evaluated: int
    free: np.ndarray | None = None  # the free force coordinates (units of m g; any n)

    def to_dict(self) -> dict:
        """The ``aerotow choose --json`` object (frequencies in Hz and rad/s; arrays as lists)."""
        return {
            "normalized": None if self.normalized is None else np.asarray(self.normalized).tolist(),
            "free": None if self.free is None else np.asarray(self.free).tolist(),
            "robots": np.asarray(self.robots).tolist(),
            "tensions": np.asarray(self.tensions).tolist(),
            "natural_frequencies_hz": np.asarray(self.frequencies_hz).tolist(),
            "natural_frequencies_rad_s": (2 * np.pi * np.asarray(self.frequencies_hz)).tolist(),
            "paper_hessian_min_eigenvalue": self.paper_min_eigenvalue,
            "unique_stable_rest": self.unique,
            "evaluated": self.evaluated,
        }


def design_frequencies(
    team: Team, pose: Pose, free: np.ndarray
) -> tuple[np.ndarray, float | None, bool]:
    """Natural frequencies and stability of the design pose held by a three-robot configuration.

    The design pose is an equilibrium of its own robots with the closed-form tensions, so no
    direct problem is solved: ``aerotow.statics.stability.analyze`` at that equilibrium.

    Args:
        team: the payload, cables and robots (three robots).
        pose: the payload's design pose.
        free: (3,) normalized coordinates (x_hat1, y_hat1, y_hat2) of the robots, dimensionless.

    Returns:
        The natural frequencies ((k,) Hz, ascending), the smallest eigenvalue of the paper's
        Hessian (9) (J/rad^2; None where the chart is singular), and whether the pose is stable.

    Raises:
        AerotowError: as ``aerotow.statics.solve_normalized``: a team that is not three
            robots, coordinates or a pose that are not finite, a flipped pose, or no positive
            tensions at that orientation.
    """
    sol = solve_normalized(team, pose.position, pose.rotation, *free)
    eq = Equilibrium(
        pose.position,
        pose.rotation,
        sol.attachments,
        sol.tensions,
        np.ones(team.n, bool),
        True,
        0.0,
        0.0,
        0.0,
    )
    st = analyze(team, sol.robots, eq)
    pe = None if st.paper_eigenvalues is None else float(st.paper_eigenvalues.min())
    return st.frequencies_hz, pe, st.stable


def choose_configuration(
    team: Team,
    pose: Pose,
    limits: Limits,
    grid: int = 21,
    lo: float = -1.5,
    hi: float = 1.5,
    refine: int = 3,
) -> Choice:
    """The valid configuration whose smallest natural frequency is largest, at ``pose``.

    Three robots: the valid points of a ``grid``^3 grid of normalized coordinates in [lo, hi]
    (compiled workspace kernel) are scored, then Nelder-Mead refines the best ``refine`` of them
    with invalid points rejected; the winner is checked to be the only stable rest. Other teams:
    ``choose_any_n`` (candidates in the free force coordinates; ``grid``, ``lo``, ``hi`` and
    ``refine`` are not used).

    Args:
        team: the payload, cables and robots.
        pose: the payload's pose.
        limits: the validity limits (tension bounds, separation, optional room).
        grid: grid points per normalized coordinate.
        lo: lower end of the grid, dimensionless.
        hi: upper end of the grid, dimensionless.
        refine: how many of the best grid points Nelder-Mead starts from.

    Returns:
        The chosen configuration with its tensions, frequencies and uniqueness.

    Raises:
        AerotowError: no valid configuration at this pose under these limits (for other teams
            the message names the binding constraint).
    """
    if team.n != 3:
        return choose_any_n(team, pose, limits)
    axis = np.linspace(lo, hi, grid)
    mask = classify_grid(team, pose, (axis, axis, axis), limits)
    pts = np.argwhere(mask)
    if len(pts) == 0:
        raise AerotowError("choose: no valid configuration at this pose under these limits")
    cand = np.stack([axis[pts[:, 0]], axis[pts[:, 1]], axis[pts[:, 2]]], axis=1)
    scores = np.array([_score(team, pose, c) for c in cand])
    evaluated = len(cand)

    def objective(x: np.ndarray) -> float:
        nonlocal evaluated
        evaluated += 1
        if not classify_points(team, pose, x[None], limits)[0]:
            return 1e3
        return -_score(team, pose, x)

    best_x, best_f = cand[int(np.argmax(scores))], -float(scores.max())
    for k in np.argsort(-scores)[:refine]:
        res = minimize(
            objective,
            cand[k],
            method="Nelder-Mead",
            options={"xatol": 1e-4, "fatol": 1e-6, "initial_simplex": None, "maxiter": 400},
        )
        if res.fun < best_f:
            best_x, best_f = res.x, float(res.fun)
    freqs, pe, _ = design_frequencies(team, pose, best_x)
    sol = solve_normalized(team, pose.position, pose.rotation, *best_x)
    uniq = uniqueness(team, sol.robots, pose, include_slack=False).unique
    return Choice(np.asarray(best_x), sol.robots, sol.tensions, freqs, pe, uniq, evaluated)


def _score(team: Team, pose: Pose, free: np.ndarray) -> float:
    freqs, _, stable = design_frequencies(team, pose, free)
    return float(freqs.min()) if stable and len(freqs) else -1.0


def choose_any_n(team: Team, pose: Pose, limits: Limits, refine: int = 3) -> Choice:
    """Any n: candidates in the free force coordinates (``aerotow.plan.space``: splayed
    formations, random points), kept where valid for the tension bounds, the separation, the
    robots' side of the plane, thrust, the room (if given) and stability (the compiled
    kernel of ``aerotow.plan.forces``), scored by the smallest natural frequency (batched), the
    best few refined by Nelder-Mead. Six or more independent taut cables hold the payload
    rigidly (no natural frequency): then the configuration deepest inside the valid set, nearest
    a splayed formation, is taken."""
    from aerotow.plan import codes as vc
    from aerotow.plan.forces import ForceChecker, frequencies, geometry, vehicle_f_max
    from aerotow.plan.mission import Scene
    from aerotow.plan.space import _candidates, _states, pick_configuration, splayed

    box = limits.box
    room = np.array([[-1e6] * 3, [1e6] * 3]) if box is None else np.array([box.lo, box.hi])
    chk = ForceChecker.build(
        team,
        Scene(room, np.zeros((0, 2, 3))),
        limits.lambda_min,
        limits.lambda_max,
        limits.d_min,
        0.0,
        vehicle_f_max(),
    )
    p6 = np.concatenate([pose.position, pose.euler()])
    ref = splayed(chk, np.array([0.6]), np.array([0.0]))[0]
    if team.n >= 6:
        z = pick_configuration(chk, p6, ref, "pose")
        evaluated = 0
    else:
        Z = _candidates(chk, ref, np.random.default_rng(0))
        ok = chk.codes(_states(p6, Z)) == vc.OK
        if not ok.any():
            from aerotow.plan.space import binding

            S = _states(p6, Z)
            raise AerotowError(f"choose: {binding(chk, S, chk.codes(S))}")
        Z = Z[ok]
        f = frequencies(team, geometry(chk, _states(p6, Z)))
        f = np.nan_to_num(f, nan=-1.0)
        evaluated = len(Z)

        def objective(x: np.ndarray) -> float:
            nonlocal evaluated
            evaluated += 1
            s = _states(p6, x[None])
            if chk.codes(s)[0] != vc.OK:
                return 1e3
            v = frequencies(team, geometry(chk, s))[0]
            return -v if np.isfinite(v) else 1e3

        z, best = Z[int(np.argmax(f))], -float(f.max())
        for k in np.argsort(-f)[:refine]:
            res = minimize(objective, Z[k], method="Nelder-Mead",
                           options={"xatol": 1e-5, "fatol": 1e-7, "maxiter": 400})  # fmt: skip
            if res.fun < best:
                z, best = res.x, float(res.fun)
    g = geometry(chk, _states(p6, np.asarray(z)[None]))
    eq = Equilibrium(
        pose.position, pose.rotation, g.attachments[0], g.tensions[0], np.ones(team.n, bool),
        True, 0.0, 0.0, 0.0,
    )  # fmt: skip
    st = analyze(team, g.robots[0], eq)
    pe = None if st.paper_eigenvalues is None else float(st.paper_eigenvalues.min())
    uniq = uniqueness(team, g.robots[0], pose, include_slack=False).unique
    return Choice(None, g.robots[0], g.tensions[0], st.frequencies_hz, pe, uniq, evaluated, z)
