"""Whether any contact pair could touch before the next motion-capture sample, compiled (numba):
one call per sample decides whether MuJoCo's contact work can be skipped until then."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def _gap(geom_xpos, geom_xmat, geom_type, geom_size, rbound, a, b):
    """Lower bound on the distance between geoms a and b, m: their bounding spheres, or for a
    capsule (MuJoCo type 3) the distance from the other's centre to its segment less its radius
    and the other's bounding radius."""
    for c, o in ((a, b), (b, a)):
        if geom_type[c] == 3:
            # segment: centre +- half-length along the capsule's z axis (geom_xmat row-major)
            h = geom_size[c, 1]
            t = 0.0
            for k in range(3):
                t += (geom_xpos[o, k] - geom_xpos[c, k]) * geom_xmat[c, 3 * k + 2]
            t = min(max(t, -h), h)
            d2 = 0.0
            for k in range(3):
                e = geom_xpos[o, k] - geom_xpos[c, k] - t * geom_xmat[c, 3 * k + 2]
                d2 += e * e
            return math.sqrt(d2) - geom_size[c, 0] - rbound[o]
    d2 = 0.0
    for k in range(3):
        e = geom_xpos[a, k] - geom_xpos[b, k]
        d2 += e * e
    return math.sqrt(d2) - rbound[a] - rbound[b]


@njit(cache=True)
def pair_contact_possible(
    geom_xpos, geom_xmat, geom_type, geom_size, g1, g2, rbound, plane, qvel, horizon, arm, margin
):
    """True if some pair (g1[k], g2[k]) could be in contact within ``horizon`` s.

    No point of the model moves faster than max |qvel| (1 + sqrt(3) arm) (translational dofs are
    world velocities; a geom centre ``arm`` m from its body's origin adds at most |omega| arm, with
    |omega| <= sqrt(3) max |qvel|), so two geoms close by at most twice that. A pair can touch only
    if its gap (``_gap``; for a plane g1, the height of g2's bounding sphere above z = 0) is below
    ``margin`` plus ``horizon`` times that closing speed.
    geom_xpos: (ngeom, 3) m; geom_xmat: (ngeom, 9); geom_type: (ngeom,); geom_size: (ngeom, 3);
    g1, g2: (k,) geom ids; rbound: (ngeom,) m; plane: (k,) whether g1 is the ground plane;
    qvel: (nv,)."""
    v = 0.0
    for k in range(qvel.shape[0]):
        v = max(v, abs(qvel[k]))
    speed = v * (1.0 + math.sqrt(3.0) * arm)
    for k in range(g1.shape[0]):
        b = g2[k]
        if plane[k]:
            gap = geom_xpos[b, 2] - rbound[b]
            reach = margin + horizon * speed
        else:
            gap = _gap(geom_xpos, geom_xmat, geom_type, geom_size, rbound, g1[k], b)
            reach = margin + 2.0 * horizon * speed
        if gap < reach:
            return True
    return False
