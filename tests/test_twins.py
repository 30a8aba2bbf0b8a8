"""The pure-Python twins of the numba kernels give the kernels' numbers bit for bit.

Short runs step with the twins (``aerotow.sim.kernels``: loading numba would take longer than
they run), long runs with the kernels; the logs must not depend on which. Each twin is checked
against its kernel on random inputs (saturations, coincident robots, contacts near and far),
and whole runs (flying, from the ground with contacts, a fault, robots held) give the same log
either way."""

from __future__ import annotations

import textwrap

import mujoco
import numpy as np
import pytest

from aerotow.sim.log import read_log
from aerotow.sim.runner import run
from aerotow.sim.scenario import load_scenario
from tests.fresh_python import fresh_python


def same_bits(a, b) -> bool:
    """Equal shapes and the same float64 bits (signed zeros and NaNs included)."""
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def test_pid_twin_matches_the_kernel():
    """The position law, its integrators and force: saturated and not, integrating or frozen."""
    from aerotow.control import _kernels, _twins

    rng = np.random.default_rng(3)
    vehicle = np.array([0.5, 9.81, 0.35, 0.35, 10.0])
    gains = np.array([3.0, 3.0, 4.0, 3.0, 3.0, 3.5, 0.6, 0.6, 1.0, 1.5, 4.0, 4.0, 0.15])
    saturated = 0
    for trial in range(300):
        m = int(rng.integers(1, 6))
        scale = [0.01, 0.5, 5.0][trial % 3]  # small errors to far beyond every saturation

        def arr(*shape, s=scale):
            return s * rng.normal(size=shape)

        args = (
            arr(m, 3), arr(m, 3), rng.uniform(-3, 3, m), arr(m, 3), arr(m, 3), arr(m, 3),
            arr(m, 3), arr(m, 3, s=2.0), arr(m, 3, s=3.0), gains, bool(trial % 2),
            float(rng.uniform(0, 0.1)), vehicle,
        )  # fmt: skip
        want = _kernels.pid_to_inputs(*args)
        got = _twins.pid_to_inputs(*args)
        for w, g in zip(want, got, strict=True):
            assert same_bits(w, g), trial
        saturated += int(np.any(np.abs(want[0]) == 1.0))
    assert saturated > 50  # the saturated branches were taken


def _robots(rng, trial: int, half_width: float, coincident_every: int, v_scale: float):
    """(q (n, 3), radii (n,), v (n, 3)) of 2-6 random robots, robots 0 and 1 coincident
    every ``coincident_every`` trials (no direction to push along)."""
    n = int(rng.integers(2, 7))
    q = rng.uniform(-half_width, half_width, (n, 3))
    if trial % coincident_every == 0:
        q[1] = q[0]
    radii = rng.uniform(0.1, 0.3, n)
    return q, radii, rng.normal(scale=v_scale, size=(n, 3))


@pytest.mark.parametrize("use_v", [False, True])
def test_repulsion_twin_matches_the_kernel(use_v):
    """The avoidance field: robots inside the influence, coincident ones, the bound on the total."""
    from aerotow.control import _kernels, _twins

    rng = np.random.default_rng(4)
    pushed = 0
    for trial in range(300):
        q, radii, v = _robots(rng, trial, 0.8, 7, 1.0)
        args = (q, radii, 0.4, 0.3, v, use_v, 3.0, [30.0, np.inf, 2.0][trial % 3])
        want = _kernels.repulsion_field(*args)
        assert same_bits(want, _twins.repulsion_field(*args)), trial
        pushed += int(np.any(want != 0))
    assert pushed > 100


def test_braked_repulsion_kernel_matches_the_numpy_combination():
    """``repulsion`` with braking: one compiled call (barrier, brake, bound) against the twins'
    two fields combined and bounded in numpy, the same numbers."""
    from aerotow.control.avoidance import repulsion

    rng = np.random.default_rng(9)
    bounded = 0
    for trial in range(300):
        q, radii, v = _robots(rng, trial, 1.0, 9, [0.3, 3.0][trial % 2])
        max_accel = [30.0, 0.5][trial % 2]
        want = repulsion(q, radii, 0.4, 0.3, v, 3.0, max_accel, 1.2, compiled=False)
        got = repulsion(q, radii, 0.4, 0.3, v, 3.0, max_accel, 1.2, compiled=True)
        assert same_bits(want, got), trial
        bounded += int(np.any(np.isclose(np.linalg.norm(want, axis=1), max_accel)))
    assert bounded > 20


@pytest.mark.parametrize("cols", [3, 4])
def test_mocap_twin_matches_the_kernel(cols):
    from aerotow.sim import _estimate_kernel, _twins

    rng = np.random.default_rng(5)
    truth, noise = rng.normal(size=(4, 6)), rng.normal(size=(4, cols))
    outs = []
    for fn in (_estimate_kernel.mocap_update, _twins.mocap_update):
        pos, vel = np.ones((4, 3)), np.full((4, 3), 0.3)
        yaw = np.zeros(4) if cols == 4 else np.zeros(0)
        for _ in range(5):
            fn(truth, noise, pos, vel, yaw, 0.88, 11.7)
        outs.append((pos, vel, yaw))
    for w, g in zip(*outs, strict=True):
        assert same_bits(w, g)


def _moving_states(name: str, count: int, seed: int):
    """The model and data of scenario ``name`` in ``count`` random states about its start."""
    from aerotow.sim.setup import setup, start_state

    s = setup(load_scenario(name))
    m, d = s.model, mujoco.MjData(s.model)
    start_state(s, d)
    q0 = d.qpos.copy()
    rng = np.random.default_rng(seed)
    for k in range(count):
        d.qpos[:] = q0 + rng.normal(scale=[0.02, 0.3, 1.0][k % 3], size=m.nq)
        d.qvel[:] = rng.normal(scale=[0.1, 2.0][k % 2], size=m.nv)
        mujoco.mj_forward(m, d)
        yield s, m, d


def test_drag_twin_matches_the_kernel():
    """The payload's drag along its body axes and the robots' along the world's, added to the
    forces already there, in moving states."""
    from aerotow.sim import _drag_kernel, _twins
    from aerotow.sim.index import drag_kernel_args

    rng = np.random.default_rng(6)
    for s, _m, d in _moving_states("hover", 30, 7):
        start = rng.normal(size=d.xfrc_applied.shape)
        out = []
        for fn in (_drag_kernel.add_quadratic_drag, _twins.add_quadratic_drag):
            xfrc = start.copy()
            fn(xfrc, d.qpos, d.qvel, *drag_kernel_args(s.index))
            out.append(xfrc)
        assert not same_bits(out[0], start)
        assert same_bits(*out)


def test_contact_check_twin_matches_the_kernel():
    """The contact gate's answer, in states near and far from contact, with horizons and margins
    that put pairs on both sides of the bound."""
    from aerotow.sim._contact_kernel import pair_contact_possible
    from aerotow.sim._twins import PairContactCheck

    answers = set()
    for name in ("hover", "free-oscillation"):
        for _, m, d in _moving_states(name, 60, 8):
            g1, g2 = m.pair_geom1.copy(), m.pair_geom2.copy()
            plane = m.geom_type[g1] == int(mujoco.mjtGeom.mjGEOM_PLANE)
            arm = float(np.linalg.norm(m.geom_pos[g2], axis=1).max())
            for horizon, margin in ((0.01, 0.1), (0.0, 0.0), (0.05, 0.6), (0.2, 1.5)):
                want = pair_contact_possible(
                    d.geom_xpos, d.geom_xmat, m.geom_type, m.geom_size, g1, g2, m.geom_rbound,
                    plane, d.qvel, horizon, arm, margin,
                )  # fmt: skip
                check = PairContactCheck(
                    m.geom_type, m.geom_size, g1, g2, m.geom_rbound, plane, arm, margin
                )
                assert check(d.geom_xpos, d.geom_xmat, d.qvel, horizon) == want
                # without the ground pairs: the capsule and centre-to-centre bounds alone
                keep = ~plane
                want = pair_contact_possible(
                    d.geom_xpos, d.geom_xmat, m.geom_type, m.geom_size, g1[keep], g2[keep],
                    m.geom_rbound, plane[keep], d.qvel, horizon, arm, margin,
                )  # fmt: skip
                check = PairContactCheck(
                    m.geom_type, m.geom_size, g1[keep], g2[keep], m.geom_rbound, plane[keep],
                    arm, margin,
                )  # fmt: skip
                assert check(d.geom_xpos, d.geom_xmat, d.qvel, horizon) == want
                answers.add((name, bool(keep.any()), want))
    assert {a[2] for a in answers} == {True, False}


@pytest.mark.parametrize(
    ("name", "duration"),
    [("hover", 2.0), ("lift-from-ground", 3.0), ("thrust-failure", 6.0), ("free-oscillation", 2.0)],
)
def test_run_logs_are_the_same_with_twins_and_kernels(tmp_path, name, duration):
    """A whole run's log and summary do not depend on the kernels: flying, lifting off the ground
    (contacts: the gate switching), a thrust fault (saturations), robots held."""
    sc = load_scenario(name)
    a = run(sc, tmp_path / "twins", progress=False, duration=duration, compiled=False)
    b = run(sc, tmp_path / "kernels", progress=False, duration=duration, compiled=True)
    ta, tb = read_log(tmp_path / "twins")[0], read_log(tmp_path / "kernels")[0]
    assert ta.column_names == tb.column_names
    for c in ta.column_names:
        assert same_bits(ta.column(c).to_numpy(), tb.column(c).to_numpy()), c
    da, db = a.summary.to_dict(), b.summary.to_dict()
    for k in ("wall_time_s", "real_time_factor"):
        da.pop(k), db.pop(k)
    assert da == db


def test_short_runs_import_no_numba():
    """A short run from the command line loads neither numba nor scipy; ``compiled=True`` does."""
    code = textwrap.dedent(
        """
        import sys, tempfile
        from aerotow.cli.main import main
        out = tempfile.mkdtemp()
        assert main(["simulate", "hover", "--duration", "2", "--out", out + "/a", "--no-plot",
                     "--json"]) == 0
        short = sorted(m for m in ("numba", "scipy") if m in sys.modules)
        from aerotow.sim.kernels import COMPILED_FROM_S
        from aerotow.sim.runner import run
        run("hover", None, progress=False, duration=0.1, compiled=True)
        print(short, "numba" in sys.modules, COMPILED_FROM_S > 2)
        """
    )
    stdout = fresh_python(code)
    assert stdout.strip().splitlines()[-1] == "[] True True"
