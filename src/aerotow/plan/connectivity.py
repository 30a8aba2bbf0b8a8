"""The paper's claim that Q_M is simply connected (Sect. VI), checked on grids.

For each payload orientation (roll, pitch) of a grid, Q_M is sampled on a grid of the free
normalized coordinates (x_hat1, y_hat1, y_hat2) in [-1.5, 1.5]^3 with the compiled validity
kernel (tension bounds, separation, stability of the all-taut rest; no room or obstacles), and
``scipy.ndimage.label`` counts its connected components (26-neighbourhood: cells that share a
corner are joined) and the cavities of its complement (components of the invalid cells that do
not reach the grid's boundary: holes a loop could not be shrunk around would show up there only
if they enclose a volume), and the loops that cannot be shrunk (tunnels, the first Betti number
b1 = b0 + b2 - chi from the Euler characteristic chi of the voxel set). Simply connected means
one component and no tunnel (cavities do not matter for it).

Caveat of the resolution: a bridge thinner than a cell can vanish (two components where there is
one) and two parts closer than a cell can merge. Near the region's sharp edges the grid leaves
fragments of one to a few cells. So every component other than the largest is tested for a
continuous connection: straight edges from its cells to the nearest cells of the largest
component, checked by the kernel at the planner's resolution (0.01 normalized units), then, if
none is valid, an OMPL path (RRTConnect, 0.5 s) with the pose held; a fragment so joined is part
of the same component. ``components`` counts what remains;
``grid_components`` the raw labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from aerotow.model.team import Team
from aerotow.plan.mission import Scene
from aerotow.plan.validator import Checker


@dataclass(frozen=True)
class Connectivity:
    """rolls, pitches: (a,), (b,) rad; components, cavities: (a, b) counts; valid_fraction:
    (a, b) of the grid; grid: points per axis; unstable_fraction: (a, b) share of the cells that
    meet the tension and separation bounds but fail the stability test."""

    rolls: np.ndarray
    pitches: np.ndarray
    components: np.ndarray
    cavities: np.ndarray
    valid_fraction: np.ndarray
    unstable_fraction: np.ndarray
    grid: int
    grid_components: np.ndarray
    tunnels: np.ndarray  # (a, b) b1 = b0 + b2 - chi of the voxel set: loops that cannot shrink

    def disconnected(self) -> list[tuple[float, float, int]]:
        """(roll, pitch, components) where Q_M has more than one component (or none)."""
        i, j = np.nonzero(self.components != 1)
        return [
            (float(self.rolls[a]), float(self.pitches[b]), int(self.components[a, b]))
            for a, b in zip(i, j, strict=True)
        ]


def euler_characteristic(mask: np.ndarray) -> int:
    """Euler characteristic V - E + F - C of the union of the closed cubes of a voxel mask (the
    26-neighbourhood topology of the foreground)."""
    m = np.pad(mask.astype(bool), 1)

    def any_of(offsets):
        out = np.zeros(tuple(s - 1 for s in m.shape), bool)
        for o in offsets:
            out |= m[
                o[0] : m.shape[0] - 1 + o[0],
                o[1] : m.shape[1] - 1 + o[1],
                o[2] : m.shape[2] - 1 + o[2],
            ]
        return out

    # lattice vertices between voxels: in the complex if any of the 8 voxels around is
    import itertools

    V = int(any_of(list(itertools.product((0, 1), repeat=3))).sum())
    E = F = 0
    for ax in range(3):
        others = [a for a in range(3) if a != ax]
        # an edge along ax touches the 4 voxels around it in the other two axes
        offs = []
        for d in itertools.product((0, 1), repeat=2):
            o = [0, 0, 0]
            o[others[0]], o[others[1]] = d
            offs.append(o)
        sub = any_of(offs)
        E += int(sub.sum())  # edges of the extended lattice along ax (one per vertex position)
        # a face normal to ax touches the 2 voxels on either side along ax
        offs = [[0, 0, 0], [0, 0, 0]]
        offs[1][ax] = 1
        F += int(any_of(offs).sum())
    C = int(mask.sum())
    return V - E + F - C


def q_m_mask(checker: Checker, roll: float, pitch: float, axis: np.ndarray, height: float = 1.5):
    """(valid mask (g, g, g), codes (g, g, g)) of Q_M at the orientation (yaw 0)."""
    X = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    pose = np.array([0.0, 0.0, height, roll, pitch, 0.0])
    S = np.concatenate([np.broadcast_to(pose, (len(X), 6)), X], axis=1)
    codes = checker.codes(S).reshape((len(axis),) * 3)
    return codes == 0, codes


def connectivity(
    team: Team,
    lambda_max: float,
    d_min: float,
    rolls: np.ndarray,
    pitches: np.ndarray,
    grid: int = 61,
    coord_range: float = 1.5,
) -> Connectivity:
    """Components of Q_M for every (roll, pitch) of the grids (see the module docstring)."""
    from aerotow.plan import _validity_kernel as vk

    scene = Scene(np.array([[-1e6] * 3, [1e6] * 3]), np.zeros((0, 2, 3)))
    checker = Checker.build(team, scene, 0.0, lambda_max, d_min, 0.0)
    axis = np.linspace(-coord_range, coord_range, grid)
    shape = (len(rolls), len(pitches))
    comps, cav, raw = np.zeros(shape, int), np.zeros(shape, int), np.zeros(shape, int)
    tun = np.zeros(shape, int)
    frac, unst = np.zeros(shape), np.zeros(shape)
    full = np.ones((3, 3, 3), bool)
    for a, r in enumerate(rolls):
        for b, p in enumerate(pitches):
            ok, codes = q_m_mask(checker, float(r), float(p), axis)
            lab, k = ndimage.label(ok, structure=full)
            raw[a, b] = k
            pose = np.array([0.0, 0.0, 1.5, r, p, 0.0])
            comps[a, b] = _merge_by_edges(checker, lab, k, axis, pose)
            lab, k = ndimage.label(~ok)  # 6-neighbourhood for the complement (dual of 26)
            edge = np.unique(
                np.concatenate(
                    [lab[[0, -1]].ravel(), lab[:, [0, -1]].ravel(), lab[:, :, [0, -1]].ravel()]
                )
            )
            cav[a, b] = k - int(np.sum(edge > 0))
            tun[a, b] = raw[a, b] + cav[a, b] - euler_characteristic(ok)
            frac[a, b] = ok.mean()
            unst[a, b] = np.mean(codes == vk.UNSTABLE)
    return Connectivity(
        np.asarray(rolls), np.asarray(pitches), comps, cav, frac, unst, grid, raw, tun
    )


def _merge_by_edges(
    checker: Checker, lab: np.ndarray, k: int, axis: np.ndarray, pose: np.ndarray
) -> int:
    """Components left after joining every smaller component that has a valid straight edge
    to the largest one (tries up to 8 of its cells x their 16 nearest cells of the largest)."""
    if k <= 1:
        return k
    sizes = np.bincount(lab.ravel())[1:]
    main = int(np.argmax(sizes)) + 1
    main_pts = axis[np.argwhere(lab == main)]
    left = 1
    for c in range(1, k + 1):
        if c == main:
            continue
        pts = axis[np.argwhere(lab == c)][:8]
        joined = False
        for x in pts:
            near = main_pts[np.argsort(np.linalg.norm(main_pts - x, axis=1))[:16]]
            for y in near:
                code, _ = checker.edge(np.concatenate([pose, x]), np.concatenate([pose, y]))
                if code == 0:
                    joined = True
                    break
            if joined:
                break
        if not joined:
            # a curved connection: OMPL between the fragment and the largest component, with
            # the pose held (bounds 1e-9 wide)
            from aerotow.plan.planner import PlanningFailedError, plan_path
            from aerotow.plan.space import Space

            x = pts[0]
            y = main_pts[np.argmin(np.linalg.norm(main_pts - x, axis=1))]
            lo = np.concatenate([pose - 1e-9, [axis[0]] * 3])
            hi = np.concatenate([pose + 1e-9, [axis[-1]] * 3])
            try:
                states = [np.concatenate([pose, x]), np.concatenate([pose, y])]
                plan_path(checker, Space(lo, hi), states, time_limit=0.5, step=0.05)
                joined = True
            except PlanningFailedError:
                pass
        left += 0 if joined else 1
    return left
