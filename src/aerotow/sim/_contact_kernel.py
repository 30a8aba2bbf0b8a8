"""Whether any contact pair could touch before the next motion-capture sample, compiled (numba):
one call per sample decides whether MuJoCo's contact work can be skipped until then."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def pair_contact_possible(geom_xpos, g1, g2, rbound, plane, qvel, horizon, arm, margin):
    """True if some pair (g1[k], g2[k]) could be in contact within ``horizon`` s.

    No point of the model moves faster than max |qvel| (1 + sqrt(3) arm) (translational dofs are
    world velocities; a geom centre ``arm`` m from its body's origin adds at most |omega| arm, with
    |omega| <= sqrt(3) max |qvel|), so two geoms close by at most twice that. A pair can touch only
    if the gap between its bounding spheres (for a plane g1, the height of g2's sphere above
    z = 0) is below ``margin`` plus ``horizon`` times that closing speed.
    geom_xpos: (ngeom, 3) m; g1, g2: (k,) geom ids; rbound: (ngeom,) m; plane: (k,) whether g1 is
    the ground plane; qvel: (nv,)."""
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
            a = g1[k]
            dx = geom_xpos[a, 0] - geom_xpos[b, 0]
            dy = geom_xpos[a, 1] - geom_xpos[b, 1]
            dz = geom_xpos[a, 2] - geom_xpos[b, 2]
            gap = math.sqrt(dx * dx + dy * dy + dz * dz) - rbound[a] - rbound[b]
            reach = margin + 2.0 * horizon * speed
        if gap < reach:
            return True
    return False
