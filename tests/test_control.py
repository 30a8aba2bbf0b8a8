"""The compiled control laws against plain numpy statements of the same formulas."""

from __future__ import annotations

import numpy as np
import pytest

from aerotow.control import ControllerState, PIDGains, Reference, position_control, repulsion
from aerotow.sim._estimate_kernel import mocap_update
from aerotow.vehicle.mapping import force_to_attitude, inputs_from_attitude
from aerotow.vehicle.params import load_quadrotor


def _pid_reference(
    params, gains, integral, pos, vel, yaw, target, ff, dt, g, extra, v_ref, a_ref, integrate
):
    err = target - pos
    old = np.clip(integral, -gains.i_limit, gains.i_limit)

    def command(integral):
        fb = (
            np.asarray(gains.kp) * err
            + np.asarray(gains.kd) * (v_ref - vel)
            + np.asarray(gains.ki) * integral
        )
        norm = np.linalg.norm(fb, axis=1, keepdims=True)
        acc = np.where(norm > gains.max_acc, fb * gains.max_acc / norm, fb) + a_ref + extra
        F = params.mass * (acc + [0.0, 0.0, g]) + ff
        F[:, 2] = np.maximum(F[:, 2], 1e-3)
        alpha, beta, fz = force_to_attitude(F, yaw)
        nu = inputs_from_attitude(alpha, beta, np.clip(gains.yaw * yaw, -1, 1), fz, params)
        thrust = np.linalg.norm(F, axis=1)
        sat = (
            (norm[:, 0] > gains.max_acc)
            | (np.abs(alpha) > params.alpha_max)
            | (np.abs(beta) > params.beta_max)
            | (thrust > params.f_max)
        )
        return nu, F, fb, sat

    if not integrate:
        nu, F, _, _ = command(old)
        return nu, old, F
    rate = np.clip(err, -gains.i_rate, gains.i_rate)
    new = np.clip(integral + rate * dt, -gains.i_limit, gains.i_limit)
    _, _, fb, sat = command(new)
    # clamping: while saturated, an axis whose error pushes further into saturation keeps its
    # integral
    keep = sat[:, None] & (new != old) & (err * fb > 0)
    new = np.where(keep, old, new)
    nu, F, _, _ = command(new)
    return nu, new, F


@pytest.mark.parametrize("integrate", [True, False])
def test_position_control_matches_the_numpy_formulas(integrate):
    rng = np.random.default_rng(3)
    params = load_quadrotor()
    gains = PIDGains()
    m = 500
    pos = rng.normal(size=(m, 3))
    # errors from tiny to large (acceleration bound active: the integrators clamp)
    target = pos + rng.normal(size=(m, 3)) * rng.choice([0.01, 0.2, 3.0], size=(m, 1))
    vel, v_ref, a_ref, extra = (rng.normal(size=(m, 3)) for _ in range(4))
    ff = rng.normal(size=(m, 3)) * 2.0
    ff[::7, 2] = -20.0  # asks for downward thrust: clamped to F_z = 1e-3
    yaw = rng.uniform(-np.pi, np.pi, m)
    integral = rng.normal(size=(m, 3)) * 5.0  # some beyond the limit
    args = (pos, vel, yaw, target, ff, 0.05, 9.81, extra, v_ref, a_ref, integrate)
    nu, st, F = position_control(
        params, gains, ControllerState(integral), pos, vel, yaw, Reference(target, v_ref, a_ref, ff),
        dt=0.05, gravity=9.81, extra_acceleration=extra, integrate=integrate,
    )  # fmt: skip
    nu_ref, int_ref, F_ref = _pid_reference(params, gains, integral, *args)
    np.testing.assert_allclose(F, F_ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(st.integral, int_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(nu, nu_ref, rtol=1e-12, atol=1e-12)
    assert (F[::7, 2] == 1e-3).all() and (np.abs(nu[:, :3]) <= 1).all()


def test_position_control_broadcasts_a_single_target_and_omitted_references():
    params = load_quadrotor()
    pos = np.zeros((4, 3))
    nu, st, F = position_control(
        params, PIDGains(), ControllerState(), pos, 0.0, 0.0, Reference([0.0, 0.0, 1.0], None, None, 0.0),
        dt=0.05, gravity=9.81,
    )  # fmt: skip
    assert nu.shape == (4, 4) and st.integral.shape == (4, 3)
    np.testing.assert_allclose(F, F[:1].repeat(4, axis=0))


def _repulsion_reference(q, radii, influence, gain, v, damping, max_accel):
    diff = q[:, None, :] - q[None, :, :]
    d = np.linalg.norm(diff, axis=-1)
    np.fill_diagonal(d, np.inf)
    unit = diff / d[..., None]
    clear = d - radii[:, None] - radii[None, :]
    active = clear < influence
    c = np.maximum(clear, 1e-3)
    mag = np.where(active, gain * (1.0 / c - 1.0 / influence) / c**2, 0.0)
    if v is not None:
        closing = -np.einsum("ijk,ijk->ij", v[:, None, :] - v[None, :, :], unit)
        depth = np.clip(1.0 - clear / influence, 0.0, 1.0)
        mag = mag + np.where(active, damping * depth * np.maximum(closing, 0.0), 0.0)
    acc = np.sum(mag[..., None] * unit, axis=1)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    return np.where(norm > max_accel, acc * max_accel / np.maximum(norm, 1e-300), acc)


@pytest.mark.parametrize("with_velocity", [True, False])
def test_repulsion_matches_the_numpy_field(with_velocity):
    rng = np.random.default_rng(5)
    pushed = 0
    for n in (2, 3, 6, 10):
        q = rng.uniform(-1.5, 1.5, size=(n, 3))
        radii = rng.uniform(0.1, 0.3, n)
        v = rng.normal(size=(n, 3)) if with_velocity else None
        got = repulsion(q, radii, 1.2, 0.3, v, 3.0, 30.0)
        want = _repulsion_reference(q, radii, 1.2, 0.3, v, 3.0, 30.0)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
        pushed += int(np.count_nonzero(np.abs(got).sum(axis=1)))
    assert pushed > 5  # the draws put pairs inside the field


@pytest.mark.parametrize("with_velocity", [True, False])
def test_repulsion_of_many_teams_is_each_team_alone(with_velocity):
    """The batched field (one compiled call for E teams, as the lock-step loop uses it) equals one
    call per team bit for bit; robots of different teams do not push each other."""
    from aerotow.control.avoidance import repulsion_teams

    rng = np.random.default_rng(6)
    q = rng.uniform(-0.7, 0.7, size=(40, 3, 3))
    v = rng.normal(size=(40, 3, 3)) if with_velocity else None
    radii = np.array([0.3, 0.25, 0.3])
    got = repulsion_teams(q, radii, 0.4, 0.3, v)
    want = np.stack(
        [repulsion(q[e], radii, 0.4, 0.3, None if v is None else v[e]) for e in range(40)]
    )
    assert np.array_equal(got, want) and np.count_nonzero(got) > 100


def test_repulsion_of_coincident_robots_is_zero_not_nan():
    acc = repulsion(np.zeros((2, 3)), np.array([0.3, 0.3]))
    assert np.all(acc == 0.0)


def test_mocap_update_is_the_filtered_finite_difference():
    rng = np.random.default_rng(1)
    truth = rng.normal(size=(3, 6))
    noise = rng.normal(size=(3, 4)) * 1e-3
    est_pos, est_vel, est_yaw = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), np.zeros(3)
    p0, v0 = est_pos.copy(), est_vel.copy()
    mocap_update(truth, noise, est_pos, est_vel, est_yaw, 0.9, 10.0)
    meas = truth[:, :3] + noise[:, :3]
    np.testing.assert_allclose(est_pos, meas)
    np.testing.assert_allclose(est_vel, 0.9 * v0 + 10.0 * (meas - p0))
    np.testing.assert_allclose(est_yaw, truth[:, 3] + noise[:, 3])
    # three noise columns: positions only, the yaw array is not touched
    mocap_update(truth, noise[:, :3], est_pos, est_vel, np.zeros(0), 0.9, 10.0)
