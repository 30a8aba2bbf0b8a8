"""Item 9: the topology counts of Q_M, the Euler characteristic on known shapes, and the Q_M mask
against the project's workspace map (an independent kernel for the tension and separation
bounds; the rest is the stability test)."""

from __future__ import annotations

import numpy as np

from aerotow.model import Pose, paper_team
from aerotow.plan import _validity_kernel as vk
from aerotow.plan.connectivity import connectivity, euler_characteristic, q_m_mask
from aerotow.plan.mission import Scene
from aerotow.plan.validator import Checker
from aerotow.statics.workspace import Limits, classify_grid


def test_euler_characteristic_of_known_shapes():
    a = np.zeros((7, 7, 7), bool)
    a[1:6, 1:6, 1:6] = True
    assert euler_characteristic(a) == 1  # a ball
    b = a.copy()
    b[3, 3, 3] = False
    assert euler_characteristic(b) == 2  # a cavity: b0 + b2
    c = a.copy()
    c[3, 3, :] = False
    assert euler_characteristic(c) == 0  # a tunnel: b0 - b1
    d = c.copy()
    d[:, 3, 3] = False  # two crossing drilled holes: a handlebody of genus 3 (b1 = 3)
    assert euler_characteristic(d) == 1 - 3


def test_mask_agrees_with_workspace_map():
    team = paper_team()
    scene = Scene(np.array([[-1e6] * 3, [1e6] * 3]), np.zeros((0, 2, 3)))
    chk = Checker.build(team, scene, 0.0, 0.5 * team.weight, 1.0, 0.0)
    axis = np.linspace(-1.5, 1.5, 41)
    for roll, pitch in ((0.0, 0.0), (0.3, -0.2), (-0.45, 0.4)):
        ok, codes = q_m_mask(chk, roll, pitch, axis)
        pose = Pose.from_euler([0.0, 0.0, 1.5], roll, pitch, 0.0)
        wmap = classify_grid(team, pose, (axis, axis, axis), Limits.fig9(team))
        # same tension and separation sets; the kernel also demands a stable rest
        assert np.array_equal(ok | (codes == vk.UNSTABLE), wmap)
        assert ok.sum() > 1000


def test_connected_at_sampled_orientations():
    team = paper_team()
    ang = np.array([-0.5, 0.25])
    res = connectivity(team, 0.5 * team.weight, 1.0, ang, ang, grid=41)
    assert (res.components == 1).all() and res.disconnected() == []
    assert (res.tunnels == 0).all()
    assert (res.valid_fraction > 0.01).all()
