"""The direct problem on one set S of taut cables: every equilibrium with exactly the cables of S
acting as rigid rods (the stationary points of m g z_C on {|p_i - q_i| = l_i, i in S}).

Method (documented for completeness claims): a seeded set of orientations R is drawn uniformly on
SO(3); for each, the centre of mass r is placed on the constraint set in closed form (three
spheres: trilateration, two roots; two spheres: the lowest and highest points of their circle),
tensions start from least squares, and a damped Newton iteration with the exact Jacobian is run
from every start (compiled, parallel, ``_direct_kernel``). Converged points are merged when their
poses agree to 1e-7; deflated Newton from beside each solution finds twins near folds, and for
three rods the Morse count says when a rest is missing.
"""

from __future__ import annotations

import numpy as np

from aerotow._aot import Lazy
from aerotow.errors import fail
from aerotow.model.team import Team
from aerotow.statics.equilibrium import Equilibrium, check_robots, length_scale, make_equilibrium
from aerotow.statics.rotations import random_matrices, rotvec_matrices

# the kernels, compiled ahead of time where built (aerotow._aot: no numba in the process)
kernel = Lazy("aerotow.statics._direct_kernel")

SERIAL_BELOW = 4096  # starts: fewer run on one thread (a kernel compiled ahead of time)


def newton_batch(r0: np.ndarray, *args: object) -> tuple:
    """``_direct_kernel.newton_batch`` from the starts r0 (S, 3) ...: below SERIAL_BELOW
    starts on one thread (its serial twin, the same steps and bits, compiled ahead of time, so
    a process that checks a few rests never starts numba), above over numba's threads."""
    if len(r0) < SERIAL_BELOW:
        return kernel.newton_batch_serial(r0, *args)
    return kernel.newton_batch(r0, *args)


#: Newton tolerance on the scaled residual (dimensionless / metres).
TOL = 1e-13
#: Poses closer than this (m, and rad through a length scale) are the same equilibrium.
MERGE_TOL = 1e-7
#: Twin search beside each solution: step sizes along the weakest Jacobian directions (m / rad
#: per length scale), how many directions, and the Newton iterations allowed from there.
TWIN_ALPHAS = (-0.3, -0.1, -0.03, 0.03, 0.1, 0.3)
TWIN_DIRECTIONS = 2
TWIN_MAXIT = 20
#: Newton iterations allowed from a sampled start.
FIRST_MAXIT = 40
#: Default number of sampled orientations per taut set.
DEFAULT_SAMPLES = 128


def _rotations(samples: int, seed: int) -> np.ndarray:
    return random_matrices(samples, np.random.default_rng(seed))


def _seed_three(centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Both intersection points of three spheres per row. centers: (N, 3, 3); radii: (3,).
    Returns (M, 3) points (rows without a real intersection dropped)."""
    c1, c2, c3 = centers[:, 0], centers[:, 1], centers[:, 2]
    ex = c2 - c1
    d = np.linalg.norm(ex, axis=1)
    ex = ex / d[:, None]
    i = np.einsum("ij,ij->i", ex, c3 - c1)
    ey = c3 - c1 - i[:, None] * ex
    j = np.linalg.norm(ey, axis=1)
    ok = j > 1e-9
    ey = ey / np.where(ok, j, 1.0)[:, None]
    ez = np.cross(ex, ey)
    r1, r2, r3 = radii
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    y = (r1**2 - r3**2 + i**2 + j**2) / (2 * np.where(ok, j, 1.0)) - i / np.where(ok, j, 1.0) * x
    z2 = r1**2 - x**2 - y**2
    # Where the spheres miss each other the orientation is off the configuration set, but often
    # only just (the set is thin in orientation space near some rests): seed there at the point
    # of closest approach, once, and let Newton correct the orientation too.
    real = z2 >= 0
    z = np.sqrt(np.maximum(z2, 0))
    base = c1 + x[:, None] * ex + y[:, None] * ey
    pts = np.concatenate([base + z[:, None] * ez, base - z[:, None] * ez])
    return pts, np.concatenate([ok, ok & real])


def _seed_two(centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Lowest and highest points of the circle where two spheres meet. centers: (N, 2, 3)."""
    c1, c2 = centers[:, 0], centers[:, 1]
    n = c2 - c1
    d = np.linalg.norm(n, axis=1)
    n = n / d[:, None]
    r1, r2 = radii
    x = (r1**2 - r2**2 + d**2) / (2 * d)
    rho2 = r1**2 - x**2
    real = rho2 >= 0
    rho = np.sqrt(np.maximum(rho2, 0))
    cc = c1 + x[:, None] * n
    down = -np.array([0.0, 0.0, 1.0]) + n[:, 2:3] * n  # -e3 projected on the circle's plane
    dn = np.linalg.norm(down, axis=1)
    ok = dn > 1e-9
    down = down / np.where(ok, dn, 1.0)[:, None]
    pts = np.concatenate([cc + rho[:, None] * down, cc - rho[:, None] * down])
    return pts, np.concatenate([ok, ok & real])


def _starts(team: Team, q: np.ndarray, taut: np.ndarray, R: np.ndarray):
    a = team.payload.attachments - team.payload.com
    L = team.cable_lengths
    centers = q[taut][None, :, :] - np.einsum("nij,kj->nki", R, a[taut])
    if taut.size == 2:
        r, ok = _seed_two(centers, L[taut])
    else:
        r, ok = _seed_three(centers[:, :3], L[taut[:3]])
    R2 = np.concatenate([R, R])
    r, R2 = r[ok], R2[ok]
    # least-squares tensions of the taut cables at the seed pose
    p = r[:, None, :] + np.einsum("nij,kj->nki", R2, a[taut])
    u = (q[taut][None] - p) / L[taut][None, :, None]
    Wt = np.concatenate([u, np.cross(p - r[:, None, :], u)], axis=-1)  # (N, k, 6)
    g = np.zeros(6)
    g[2] = team.weight
    lam = np.einsum("nkj,j->nk", np.linalg.pinv(np.swapaxes(Wt, 1, 2)), g)
    return np.ascontiguousarray(r), np.ascontiguousarray(R2), np.ascontiguousarray(lam)


def _merge(r: np.ndarray, R: np.ndarray, lam: np.ndarray, Ls: float) -> list[int]:
    feats = np.concatenate([r, Ls * R.reshape(len(R), 9)], axis=1)
    remaining = np.arange(len(r))
    keep = []
    while remaining.size:
        k = remaining[0]
        dist = np.abs(feats[remaining] - feats[k]).max(axis=1)
        keep.append(int(k))
        remaining = remaining[dist > MERGE_TOL]
    return keep


def _features(r: np.ndarray, R: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.concatenate([r, R.reshape(len(R), 9)], axis=1))


def _twin_starts(team, q, idx, r, R, lam, Ls):
    """Starts beside each known solution along the Jacobian's two weakest directions.

    Near a fold two equilibria lie close together along the near-null vector of the Jacobian,
    where random starts rarely land between them; deflated Newton from here finds the twin.
    """
    if len(r) == 0:
        return None
    a = np.ascontiguousarray(team.payload.attachments - team.payload.com)
    vs = []
    for k in range(len(r)):
        J = kernel.jacobian(r[k], R[k], lam[k], a, q, team.cable_lengths, idx, team.weight, Ls)
        vt = np.linalg.svd(J)[2]
        vs.append(vt[len(vt) - TWIN_DIRECTIONS :])
    v = np.array(vs)  # (K, 2, m)
    v = v / np.maximum(np.linalg.norm(v[..., :6], axis=-1, keepdims=True), 1e-12)
    alpha = np.array(TWIN_ALPHAS)
    step = alpha[None, None, :, None] * v[:, :, None, :]  # (K, directions, alphas, m)
    nk = len(r)
    step = step.reshape(-1, v.shape[-1])
    rep = np.repeat(np.arange(nk), TWIN_DIRECTIONS * alpha.size)
    rs = r[rep] + Ls * step[:, :3]
    Rs = rotvec_matrices(step[:, 3:6]) @ R[rep]
    ls = lam[rep] + team.weight * step[:, 6:]
    return rs, Rs, ls


def solve_taut_set(
    team: Team,
    robots: np.ndarray,
    taut: tuple[int, ...],
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    rounds: int = 3,
    restart: bool = False,
    morse_retries: int = 3,
    known: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> list[Equilibrium]:
    """All equilibria with exactly the cables ``taut`` (2 or more of them) acting as rigid rods.

    Round 1: Newton from ``samples`` seeded orientations (two starts each). Later rounds (up to
    ``rounds``): deflated Newton from beside every solution found so far (and, with ``restart``,
    from the sampled starts again), until a round finds nothing new. For three rods the Morse
    count (sum of (-1)^index = 0 on the closed configuration manifold) is checked, and up to
    ``morse_retries`` fresh searches run while it fails. The other cables are ignored here (they
    may be over-long): ``equilibria`` filters and combines the taut sets.

    Args:
        team: the team.
        robots: (n, 3) robot positions held still, world frame, m.
        taut: indices of the taut cables (2 to 6 of them).
        samples: seeded orientations sampled uniformly on SO(3) for the first round.
        seed: seed of the orientation sample; the same seed gives the same result.
        rounds: most rounds of Newton (the first plus deflated ones).
        restart: also rerun the sampled starts in every later round.
        morse_retries: most fresh, twice as dense searches while the Morse count fails (3 rods).
        known: (r (k, 3) m, R (k, 3, 3), lambda (k, len(taut)) N) of solutions to deflate from
            the start; only new ones are returned.

    Returns:
        rests: the equilibria found, in the order found (``valid`` or not).

    Raises:
        AerotowError: ``robots`` is not (n, 3) finite, two robots are further apart than their
            cables reach or closer than their radii allow, or ``taut`` has fewer than 2 or more
            than 6 cables.
    """
    q = check_robots(team, robots)
    idx = np.array(sorted(taut), dtype=np.int64)
    if idx.size < 2:
        fail(
            "taut",
            list(taut),
            "needs at least two cables; one taut cable is a family (see equilibria)",
        )
    if idx.size > 6:
        fail("taut", list(taut), "at most 6 rigid cables can act at once on a rigid body")
    R = _rotations(samples, seed)
    r0, R0, lam0 = _starts(team, q, idx, R)
    if len(r0) == 0:
        return []
    a = np.ascontiguousarray(team.payload.attachments - team.payload.com)
    qc = np.ascontiguousarray(q)
    L = team.cable_lengths.copy()
    Ls = length_scale(team)
    if known is None:
        known_r, known_R = np.zeros((0, 3)), np.zeros((0, 3, 3))
    else:
        known_r, known_R = (
            np.asarray(known[0]).reshape(-1, 3),
            np.asarray(known[1]).reshape(-1, 3, 3),
        )
    found_r = np.zeros((0, 3))
    found_R = np.zeros((0, 3, 3))
    found_l = np.zeros((0, idx.size))
    starts = (r0, R0, lam0)
    for rnd in range(rounds):
        known = _features(np.concatenate([known_r, found_r]), np.concatenate([known_R, found_R]))
        # deflated rounds start next to a solution: Newton either gets there fast or not at all
        maxit = FIRST_MAXIT if rnd == 0 else TWIN_MAXIT
        r, Rs, lam, res, ok = newton_batch(
            *starts, a, qc, L, idx, team.weight, Ls, TOL, maxit, known
        )
        ok &= res < 1e-11
        new = 0
        for k in _merge(r[ok], Rs[ok], lam[ok], Ls):
            rk, Rk, lk = r[ok][k], Rs[ok][k], lam[ok][k]
            if (
                len(found_r)
                and np.abs(_features(found_r, found_R) - _features(rk[None], Rk[None]))
                .max(axis=1)
                .min()
                < MERGE_TOL * 10
            ):
                continue
            found_r = np.vstack([found_r, rk[None]])
            found_R = np.concatenate([found_R, Rk[None]])
            found_l = np.vstack([found_l, lk[None]])
            new += 1
        if rnd > 0 and new == 0:
            break
        twins = _twin_starts(team, qc, idx, found_r, found_R, found_l, Ls)
        if twins is None:
            break
        if restart:
            starts = tuple(
                np.ascontiguousarray(np.concatenate([x, y]))
                for x, y in zip(twins, (r0, R0, lam0), strict=True)
            )
        else:
            starts = tuple(np.ascontiguousarray(x) for x in twins)
    out = [
        make_equilibrium(team, q, found_r[k], found_R[k], found_l[k], idx)
        for k in range(len(found_r))
    ]
    if idx.size == 3 and morse_retries > 0 and not _morse_complete(team, q, out):
        # Three rods: the configuration set is a closed 3-manifold, Euler characteristic 0, so the
        # alternating count of rests by Morse index must vanish. It does not: a rest is missing.
        # Search again from fresh orientations, deflating everything found so far.
        more = solve_taut_set(
            team,
            q,
            taut,
            2 * samples,
            seed + 7919,
            rounds,
            morse_retries=0,
            known=(found_r, found_R, found_l),
        )
        return _morse_retry(team, q, taut, samples, seed, rounds, morse_retries, out + more)
    return out


def _morse_complete(team: Team, q: np.ndarray, eqs: list[Equilibrium]) -> bool:
    from aerotow.statics.hessian import morse_index

    if len(eqs) < 2:
        # a non-empty compact configuration set has at least a lowest and a highest rest; an empty
        # one (robots that cannot all reach the payload) costs the retries, nothing else
        return False
    idx = [morse_index(team, q, e) for e in eqs]
    if any(i is None for i in idx):
        return True  # a degenerate rest: the count says nothing
    return sum((-1) ** i for i in idx) == 0


def _morse_retry(team, q, taut, samples, seed, rounds, retries, eqs):
    """Repeat the fresh search, twice as dense each time, until the Morse count closes or
    ``retries`` are spent."""
    for attempt in range(1, retries):
        if _morse_complete(team, q, eqs):
            break
        r = np.array([e.position for e in eqs])
        R = np.array([e.rotation for e in eqs])
        lam = np.array([e.tensions[e.taut] for e in eqs])
        eqs = eqs + solve_taut_set(
            team,
            q,
            taut,
            samples * 2 ** (attempt + 1),
            seed + 7919 * (attempt + 1),
            rounds,
            morse_retries=0,
            known=(r, R, lam),
        )
    return eqs
