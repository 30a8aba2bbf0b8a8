"""The evaluation of a timed trajectory (``aerotow.plan.evaluation._evaluate``), compiled
(numba): the dynamic wrench, the cable forces of the wrench and the free coordinates, the robots
one cable length along them, their speeds, accelerations and thrust by finite differences.

The dynamic timing's local repair evaluates a whole trajectory (about 10^4 samples) up to 30
times per plan; in numpy each evaluation made about 40 array passes (einsum, norms, gradients:
0.5 CPU-s of the 1.1 of ``aerotow plan transport-arena``'s repair). The arithmetic here is the
numpy route's, term for term and in its order, so the plans are the numpy route's to the last
bit (a rounding difference would move the repair's bounds, and with them the plan):

- ``np.einsum`` over a contiguous inner axis adds its products in two lanes (SSE2 vectors of
  two doubles, no fused multiply-add): lane 0 takes the even terms, lane 1 the odd ones, eight
  terms at a time nested as p0 + (p2 + (p4 + (p6 + lane))), the rest two at a time, and the
  output is 0 + (lane 0 + lane 1) (``_ein``); over a strided inner axis (R^T a) it adds them in
  order from 0 (``_ein_seq``);
- ``np.linalg.norm`` over the last axis of three is sqrt((x0^2 + x1^2) + x2^2);
- ``np.gradient`` with a uniform step: (f[k+1] - f[k-1]) / (2 dt) inside, one-sided at the ends;
- ``np.cross``: a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0.

The trigonometric functions stay in numpy (its own implementations may round differently from
the C library's): the caller passes the rotations and the body rates.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# exports compiled ahead of time (aerotow._aot): name -> numba signature
AOT = {
    "dynamic_wrench": "f8[:,::1](f8[:,:,::1], f8[:,::1], f8[:,::1], f8, f8, f8, f8[:,::1])",
    "robots_and_rates": "Tuple((f8[:,:,::1], f8[:,:,::1], f8[:,::1], f8[:,:,::1], f8[:,:,::1], "
    "f8[:,:,::1], f8[:,::1]))(f8[:,::1], f8[:,:,::1], f8[:,::1], f8, f8[:,::1], f8[:,::1], "
    "f8[:,::1], f8[::1], f8, f8[::1], f8)",
    "largest_ratio": "f8[::1](f8[:,:,::1], f8[:,:,::1], f8[:,::1], f8, f8, f8)",
}


@njit(cache=True, inline="always")
def _ein(a, b, n):
    """sum_j a[j] b[j] over j < n in ``np.einsum``'s order for a contiguous inner axis."""
    l0 = 0.0
    l1 = 0.0
    i = 0
    while n - i >= 8:
        l0 = a[i] * b[i] + (
            a[i + 2] * b[i + 2] + (a[i + 4] * b[i + 4] + (a[i + 6] * b[i + 6] + l0))
        )
        l1 = a[i + 1] * b[i + 1] + (
            a[i + 3] * b[i + 3] + (a[i + 5] * b[i + 5] + (a[i + 7] * b[i + 7] + l1))
        )
        i += 8
    while i < n:
        l0 = a[i] * b[i] + l0
        # past the end, the vector's tail is loaded with zeros
        l1 = a[i + 1] * b[i + 1] + l1 if i + 1 < n else 0.0 + l1
        i += 2
    return 0.0 + (l0 + l1)


@njit(cache=True, inline="always")
def _norm3(x, y, z):
    return math.sqrt((x * x + y * y) + z * z)


@njit(cache=True)
def dynamic_wrench(R, acc, om, dt, mass, gravity, inertia):
    """(K, 6) body wrench (R^T m (a + g e3), I omega_dot + omega x I omega) of
    ``aerotow.statics.nullspace.dynamic_wrench``, omega_dot = np.gradient(om, dt).

    R: (K, 3, 3); acc: (K, 3) world m/s^2; om: (K, 3) body rad/s; inertia: (3, 3)."""
    K = R.shape[0]
    w = np.empty((K, 6))
    ag = np.empty(3)
    Iw = np.empty(3)
    Id = np.empty(3)
    dom = np.empty(3)
    for k in range(K):
        ag[0] = acc[k, 0] + 0.0
        ag[1] = acc[k, 1] + 0.0
        ag[2] = acc[k, 2] + gravity
        for i in range(3):
            s = 0.0
            for j in range(3):
                s = s + R[k, j, i] * ag[j]
            w[k, i] = mass * s
        for i in range(3):
            if K < 2:
                dom[i] = 0.0
            elif k == 0:
                dom[i] = (om[1, i] - om[0, i]) / dt
            elif k == K - 1:
                dom[i] = (om[K - 1, i] - om[K - 2, i]) / dt
            else:
                dom[i] = (om[k + 1, i] - om[k - 1, i]) / (2.0 * dt)
        for i in range(3):
            Iw[i] = _ein(inertia[i], om[k], 3)
            Id[i] = _ein(inertia[i], dom, 3)
        w[k, 3] = Id[0] + (om[k, 1] * Iw[2] - om[k, 2] * Iw[1])
        w[k, 4] = Id[1] + (om[k, 2] * Iw[0] - om[k, 0] * Iw[2])
        w[k, 5] = Id[2] + (om[k, 0] * Iw[1] - om[k, 1] * Iw[0])
    return w


@njit(cache=True)
def robots_and_rates(S, R, w, dt, pinv, null, arms, lengths, weight, mr, gravity):
    """The configuration of ``aerotow.statics.nullspace.configuration`` and the robots' finite
    differences of ``_evaluate``.

    S: (K, 3n) states; R: (K, 3, 3) their rotations; w: (K, 6) body wrenches; pinv: (3n, 6);
    null: (3n, 3n - 6); arms: (n, 3); lengths: (n,); weight: m g, N; mr: (n,) robot masses, kg.
    Returns robots, attachments (K, n, 3) m; tensions (K, n) N; forces (K, n, 3) world N;
    velocities (K, n, 3) m/s and accelerations (K, n, 3) m/s^2 (zero at both ends); thrust
    (K, n) N."""
    K = S.shape[0]
    n = arms.shape[0]
    nz = null.shape[1]
    robots = np.empty((K, n, 3))
    att = np.empty((K, n, 3))
    tens = np.empty((K, n))
    fw = np.empty((K, n, 3))
    fb = np.empty(3 * n)
    zk = np.empty(nz)
    for k in range(K):
        for j in range(nz):
            zk[j] = S[k, 6 + j]
        for i in range(3 * n):
            fb[i] = _ein(pinv[i], w[k], 6) + weight * _ein(null[i], zk, nz)
        for c in range(n):
            for i in range(3):
                fw[k, c, i] = _ein(R[k, i], fb[3 * c : 3 * c + 3], 3)
                att[k, c, i] = S[k, i] + _ein(R[k, i], arms[c], 3)
            t = _norm3(fw[k, c, 0], fw[k, c, 1], fw[k, c, 2])
            tens[k, c] = t
            for i in range(3):
                robots[k, c, i] = att[k, c, i] + lengths[c] * fw[k, c, i] / t
    v = _gradient(robots, dt)
    a = _gradient(v, dt)
    for c in range(n):
        for i in range(3):
            v[0, c, i] = 0.0
            v[K - 1, c, i] = 0.0
            a[0, c, i] = 0.0
            a[K - 1, c, i] = 0.0
    thrust = np.empty((K, n))
    for k in range(K):
        for c in range(n):
            x = mr[c] * (a[k, c, 0] + 0.0) + fw[k, c, 0]
            y = mr[c] * (a[k, c, 1] + 0.0) + fw[k, c, 1]
            z = mr[c] * (a[k, c, 2] + gravity) + fw[k, c, 2]
            thrust[k, c] = _norm3(x, y, z)
    return robots, att, tens, fw, v, a, thrust


@njit(cache=True)
def _gradient(f, dt):
    K = f.shape[0]
    out = np.empty_like(f)
    for k in range(K):
        for c in range(f.shape[1]):
            for i in range(f.shape[2]):
                if K < 2:
                    out[k, c, i] = 0.0
                elif k == 0:
                    out[k, c, i] = (f[1, c, i] - f[0, c, i]) / dt
                elif k == K - 1:
                    out[k, c, i] = (f[K - 1, c, i] - f[K - 2, c, i]) / dt
                else:
                    out[k, c, i] = (f[k + 1, c, i] - f[k - 1, c, i]) / (2.0 * dt)
    return out


@njit(cache=True)
def largest_ratio(vel, acc, thrust, v_max, a_max, f_max):
    """(K,) each sample's largest ratio of a robot's speed (norm), acceleration or thrust to
    its limit, as ``aerotow.plan.timing._ratios`` computes it."""
    K, n = thrust.shape
    r = np.empty(K)
    for k in range(K):
        sv = -np.inf
        sa = -np.inf
        st = -np.inf
        for c in range(n):
            sv = _max(sv, _norm3(vel[k, c, 0], vel[k, c, 1], vel[k, c, 2]))
            sa = _max(sa, _norm3(acc[k, c, 0], acc[k, c, 1], acc[k, c, 2]))
            st = _max(st, thrust[k, c])
        x = sv / v_max
        x = _max(x, sa / a_max)
        r[k] = _max(x, st / f_max)
    return r


@njit(cache=True, inline="always")
def _max(a, b):
    """numpy's maximum: a nan in either gives nan."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    return a if a >= b else b
