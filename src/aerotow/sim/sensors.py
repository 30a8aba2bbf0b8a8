"""Motion capture: noisy samples of the robots (and the payload) at the capture rate, the velocity
estimate (a first-order filter of finite differences), and the seeded noise streams.

The estimate is updated in place by the compiled ``mocap_update`` (one call per sample; or its
pure-Python twin, ``aerotow.sim.kernels``); the arrays it holds are what the controller reads.
"""

from __future__ import annotations

import numpy as np


class Normals:
    """Zero-mean normals of a fixed shape and standard deviation (``scale``, broadcast to it) from
    one generator, drawn a chunk at a time (one call per chunk instead of one per sample; the
    sequence depends only on the seed)."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...], scale=1.0, chunk=1000):
        self.rng, self.shape, self.chunk = rng, shape, chunk
        self.scale = np.broadcast_to(np.asarray(scale, dtype=float), shape)
        self.buf, self.i = np.empty((0, *shape)), 0

    def next(self) -> np.ndarray:
        if self.i == len(self.buf):
            self.buf = self.rng.standard_normal((self.chunk, *self.shape)) * self.scale
            self.i = 0
        self.i += 1
        return self.buf[self.i - 1]


def noise_streams(seed: int) -> list[np.random.SeedSequence]:
    """The run's independent random streams: robot motion capture, payload motion capture, gusts."""
    return np.random.SeedSequence(seed).spawn(3)


def velocity_filter(period: float, tau: float = 0.08) -> tuple[float, float]:
    """(a, c) of the motion-capture velocity estimate v <- a v + c (x_k - x_{k-1}), a first-order
    filter (time constant tau, s) of finite differences at the sample period (s): with 1 mm noise
    at 100 Hz raw differences are 0.1 m/s."""
    a = float(np.exp(-period / tau))
    return a, (1.0 - a) / period


class MotionCapture:
    """The estimate of n robots (and optionally the payload) from noisy samples.

    pos, vel: (n, 3) estimated positions (m, the latest measurement) and velocities (m/s); yaw: (n,)
    rad. payload_pos, payload_vel: (1, 3), updated by ``sample_payload``. sigma_p: position noise,
    m; sigma_a: yaw noise, rad; period: sample period, s; tau: velocity filter time constant, s;
    compiled: update with ``_estimate_kernel.mocap_update`` (numba), else with its twin
    (``_twins.mocap_update``, the same numbers).
    """

    def __init__(
        self,
        initial: np.ndarray,
        payload_initial: np.ndarray,
        sigma_p: float,
        sigma_a: float,
        period: float,
        tau: float,
        robot_stream: np.random.SeedSequence,
        payload_stream: np.random.SeedSequence,
        compiled: bool = True,
    ):
        if compiled:
            from aerotow.sim._estimate_kernel import mocap_update
        else:
            from aerotow.sim._twins import mocap_update
        self._update = mocap_update
        n = len(initial)
        self.robot_noise = Normals(
            np.random.default_rng(robot_stream), (n, 4), [sigma_p] * 3 + [sigma_a]
        )
        self.payload_noise = Normals(np.random.default_rng(payload_stream), (1, 3), sigma_p)
        self.pos = np.array(initial, dtype=float)
        self.vel = np.zeros((n, 3))
        self.yaw = np.zeros(n)
        self.payload_pos = np.array(payload_initial, dtype=float).reshape(1, 3)
        self.payload_vel = np.zeros((1, 3))
        self._no_yaw = np.zeros(0)
        self.a, self.c = velocity_filter(period, tau)

    def sample(self, truth: np.ndarray) -> None:
        """A sample of the robots: truth (n, 4+) x y z yaw (flying robots' joints), or (n, 3)
        positions (robots held: no yaw measured)."""
        noise = self.robot_noise.next()
        if truth.shape[1] < 4:
            noise = noise[:, :3]
        self._update(truth, noise, self.pos, self.vel, self.yaw, self.a, self.c)

    def sample_payload(self, truth: np.ndarray) -> None:
        """A sample of the payload's position: truth (1, 3), m."""
        self._update(
            truth, self.payload_noise.next(), self.payload_pos, self.payload_vel, self._no_yaw,
            self.a, self.c,
        )  # fmt: skip


class NormalStreams:
    """E independent seeded streams of zero-mean normals of one shape, as E ``sensors.Normals``
    (each stream drawn a chunk at a time from its own generator and scaled: the same numbers per
    stream, whatever the chunk), read for many streams at once with one indexed copy.

    shape: the shape of one draw; chunk: draws per refill."""

    def __init__(self, n_streams: int, shape: tuple[int, ...], chunk: int = 100):
        self.shape, self.chunk = tuple(shape), int(chunk)
        self.buf = np.zeros((n_streams, self.chunk, *self.shape))
        self.scale = np.ones((n_streams, *self.shape))
        self.i = np.full(n_streams, self.chunk)
        self.rng: list[np.random.Generator | None] = [None] * n_streams

    def reset(self, e: int, rng: np.random.Generator, scale=1.0) -> None:
        """Stream e starts again from ``rng`` with standard deviation ``scale`` (broadcast)."""
        self.rng[e] = rng
        self.scale[e] = np.broadcast_to(np.asarray(scale, dtype=float), self.shape)
        self.i[e] = self.chunk

    def next(self, rows: np.ndarray) -> np.ndarray:
        """The next draw of each stream of ``rows`` (int array): (len(rows), *shape)."""
        i = self.i[rows]
        empty = rows[i == self.chunk]
        if len(empty):
            for e in empty.tolist():
                draw = self.rng[e].standard_normal((self.chunk, *self.shape))
                self.buf[e] = draw * self.scale[e]
                self.i[e] = 0
            i = self.i[rows]
        self.i[rows] = i + 1
        return self.buf[rows, i]
