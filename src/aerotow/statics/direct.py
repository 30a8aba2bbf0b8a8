"""The direct problem (Problem 2): every equilibrium of the payload for robots held still.

Cables are rigid rods while taut and exert nothing while slack. For each set S of taut cables
(all of them; for n = 3 also every pair and every single cable) the equilibria are the stationary
points of the potential V = m g z_C on the configuration set {|p_i - q_i| = l_i, i in S}, i.e. the
solutions of the square system of ``_direct_kernel`` (constraints plus force and moment balance
with unknown tensions). An equilibrium is *valid* for cables when every taut tension is >= 0 and
every slack cable is no longer than its length.

Each taut set of two or more cables is searched by ``aerotow.statics.taut_set`` (its docstring
gives the method, documented for completeness claims); a single taut cable gives a one-parameter
family (free rotation about the vertical through the cable, ``aerotow.statics.hanging``), reported
once with its valid yaw intervals. ``bench/direct.py`` measures completeness
against a 20x denser start set.

``aerotow.statics.settle`` is the paper's energy-minimisation form: from an initial pose, minimise
m g z_C subject to |p_i - q_i| <= l_i (SLSQP), then polish on the taut set with Newton.
"""

from __future__ import annotations

import itertools

import numpy as np

from aerotow.errors import check_memory, fail
from aerotow.model.team import Team
from aerotow.statics.equilibrium import Equilibrium, check_robots, make_equilibrium
from aerotow.statics.hanging import single_cable_families
from aerotow.statics.taut_set import DEFAULT_SAMPLES, solve_taut_set

#: Most Newton starts one request may ask for (taut sets x samples x 2 starts).
MAX_STARTS = 1 << 24
#: Bytes per sampled orientation at the densest Morse retry (8x the samples, two starts each,
#: position, rotation and up to six tensions in float64, plus the kernel's work arrays).
BYTES_PER_SAMPLE = 8 * 2 * (3 + 9 + 6) * 8 * 4


def taut_sets(n: int, include_slack: bool = True) -> int:
    """How many taut cable sets ``equilibria`` searches for n robots."""
    from math import comb

    smallest = 2 if include_slack else min(n, 3)
    count = 1 if n <= 6 else 0
    count += sum(comb(n, k) for k in range(smallest, min(n, 6) - (0 if n > 6 else 1) + 1))
    return count


def check_direct_size(
    n: int, samples: int, include_slack: bool = True, field: str = "samples"
) -> None:
    """Refuse, before any work, a sample count below 8 or a request whose starts exceed
    ``MAX_STARTS`` or whose start arrays would not fit in memory."""
    if isinstance(samples, bool) or int(samples) != samples or samples < 8:
        fail(field, samples, "must be an integer >= 8")
    sets = taut_sets(n, include_slack)
    starts = 2 * sets * int(samples)
    if starts > MAX_STARTS:
        fail(
            field,
            samples,
            f"{n} robots give {sets:,} taut cable sets, so {starts:.3g} Newton starts; the limit "
            f"is {MAX_STARTS:,} (fewer samples, fewer robots or --taut-only)",
        )
    check_memory(field, samples, int(samples) * BYTES_PER_SAMPLE, f"{int(samples):,} samples")


def _with_cables_at_length(team: Team, q: np.ndarray, e: Equilibrium) -> Equilibrium | None:
    """A rest on a subset of cables: None if another cable would be over-long; cables exactly at
    their length are marked taut (with zero tension in this distribution)."""
    d = np.linalg.norm(q - e.attachments, axis=1)
    L = team.cable_lengths
    slack = ~e.taut
    if np.any(d[slack] > L[slack] + 1e-9):
        return None
    at = slack & (d >= L - 1e-9)
    if not at.any():
        return e
    taut_idx = np.flatnonzero(e.taut | at)
    return make_equilibrium(
        team, q, e.position, e.rotation, e.tensions[taut_idx], taut_idx, e.family
    )


def _listed(out: list[Equilibrium], e: Equilibrium) -> bool:
    return any(
        np.abs(o.position - e.position).max() < 1e-7
        and np.abs(o.rotation - e.rotation).max() < 1e-7
        for o in out
    )


def equilibria(
    team: Team,
    robots: np.ndarray,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    include_slack: bool = True,
) -> list[Equilibrium]:
    """Every equilibrium of the payload for robots held still: the direct problem (Problem 2).

    Cables are rigid rods while taut and exert nothing while slack; each set of taut cables is
    searched by ``solve_taut_set`` (the module docstring gives the method), a rest on fewer
    cables is kept when the slack ones are not over-long, and a single taut cable gives one
    family per cable and side (``Equilibrium.family``). ``bench/direct.py`` measures
    completeness against a 20x denser start set.

    Args:
        team: the team.
        robots: (n, 3) robot positions held still, world frame, m.
        samples: seeded orientations per taut set (>= 8; more: slower, more certain).
        seed: seed of the orientation sample; the same seed gives the same result.
        include_slack: also search rests on fewer cables (pairs, single cables) than all.

    Returns:
        rests: all-taut rests first, then (``include_slack``) rests on fewer cables; within each
            taut set sorted by the height of the centre of mass, lowest first.

    Raises:
        AerotowError: ``robots`` is not (n, 3) finite, two robots are further apart than their
            cables reach or closer than their radii allow, ``samples`` is not an integer >= 8,
            or the request would need more Newton starts or memory than the limits allow.
    """
    q = check_robots(team, robots)
    n = team.n
    check_direct_size(n, samples, include_slack)
    sets = [tuple(range(n))] if n <= 6 else []
    # With n > 3, rests whose taut cables have dependent wrenches (parallel or concurrent cables)
    # make the full set's Newton system singular; they are found as rests of three-cable subsets
    # with the other cables exactly at length, so subsets down to three are searched even when
    # only all-taut rests are wanted.
    smallest = 2 if include_slack else min(n, 3)
    for k in range(min(n, 6) - (0 if n > 6 else 1), smallest - 1, -1):
        sets += list(itertools.combinations(range(n), k))
    out: list[Equilibrium] = []
    for s in sets:
        found = solve_taut_set(team, q, s, samples, seed)
        # A rod at zero tension makes this also a rest of a smaller taut set. Sets are searched
        # from large to small and repeats dropped below; only two-cable rests at zero tension are
        # skipped, as they are the ends of a single-cable family (reported once, as a family).
        if len(s) == 2 and include_slack:
            found = [e for e in found if np.all(np.abs(e.tensions[e.taut]) > 1e-7 * team.weight)]
        if len(s) > 3:
            found = [e for e in found if not e.indeterminate]
        if len(s) < n:
            found = [_with_cables_at_length(team, q, e) for e in found]
            found = [e for e in found if e is not None]
            if not include_slack:
                found = [e for e in found if e.taut.all()]
        found = [e for e in found if not _listed(out, e)]
        out += sorted(found, key=lambda e: e.position[2])
    if include_slack and n >= 1:
        out += single_cable_families(team, q)
    return out
