"""What acts on the team from outside the controller: pushes on the payload, wind on the robots
(constant plus an Ornstein-Uhlenbeck gust, seeded), and actuator faults (thrust scaled on one
robot for an interval). Plain values, built once from the scenario."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotow.sim.index import drag_kernel_args
from aerotow.sim.sensors import Normals


@dataclass(frozen=True)
class Push:
    """A force (N, world) on the payload from ``time`` for ``duration`` s."""

    time: float
    duration: float
    force: tuple[float, float, float]


@dataclass(frozen=True)
class Fault:
    """Robot ``robot``'s thrust scaled by ``thrust_scale`` from ``start`` to ``end`` s."""

    robot: int
    start: float
    end: float
    thrust_scale: float


@dataclass(frozen=True)
class Wind:
    """force: (3,) constant force on every robot, N. gust_std: standard deviation of the gust, N;
    gust_tau: its correlation time, s."""

    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std: float = 0.0
    gust_tau: float = 1.0

    @property
    def blows(self) -> bool:
        return any(self.force) or self.gust_std > 0


@dataclass(frozen=True)
class Disturbances:
    pushes: tuple[Push, ...] = ()
    faults: tuple[Fault, ...] = ()
    wind: Wind = Wind()

    @classmethod
    def from_scenario(cls, sc) -> Disturbances:
        return cls(
            tuple(Push(d.time, d.duration, tuple(d.force)) for d in sc.disturbances),
            tuple(Fault(f.robot, f.start, f.end, f.thrust_scale) for f in sc.faults),
            Wind(tuple(sc.wind.force), sc.wind.gust_std, sc.wind.gust_tau),
        )

    def edges(self) -> list[float]:
        """Times (s) where a fault or a push starts or ends."""
        return [x for f in self.faults for x in (f.start, f.end)] + [
            x for p in self.pushes for x in (p.time, p.time + p.duration)
        ]

    def external(self, flying: bool) -> bool:
        """Whether any force acts from outside (pushes; wind, on flying robots)."""
        return bool(self.pushes) or (flying and self.wind.blows)

    def events(self) -> list[tuple[str, float]]:
        """(name, time it ends) of every fault and push: the events a run recovers from."""
        events = [(f"robot {f.robot} thrust x{f.thrust_scale:g}", f.end) for f in self.faults]
        events += [
            (f"push {list(p.force)} N on the payload", p.time + p.duration) for p in self.pushes
        ]
        return events

    def faulted(self, nu: np.ndarray, t: float) -> np.ndarray:
        """The inputs nu (n, 4) with the thrust of every robot in a fault at time t scaled."""
        out = nu.copy()
        for f in self.faults:
            if f.start <= t < f.end and f.robot < len(out):
                out[f.robot, 3] *= f.thrust_scale
        return out


class ExternalForces:
    """Applies pushes and wind through ``xfrc_applied``; holds the gust's state (n, 3), N."""

    def __init__(
        self,
        dist: Disturbances,
        n: int,
        stream: np.random.SeedSequence,
        period: float,
        index=None,
        compiled: bool = True,
    ):
        """index: the model's ``ModelIndex``; with quadratic drag in it, the drag at the current
        velocities is added at every call (held, like the other forces, until the next), by
        ``_drag_kernel.add_quadratic_drag`` (``compiled``, numba) or its twin (the same numbers)."""
        self.dist, self.period, self.ix = dist, period, index
        self.noise = Normals(np.random.default_rng(stream), (n, 3))
        self.gust = np.zeros((n, 3))
        # read once: this is called at the motion-capture rate inside a ~100x real-time loop
        self._pushes, self._blows = dist.pushes, dist.wind.blows
        self._drag = None
        if index is not None and index.has_quadratic_drag:
            # the arguments of ``index.apply_quadratic_drag``'s kernel call, bound once
            self._drag = drag_kernel_args(index)
            if compiled:
                from aerotow.sim._drag_kernel import add_quadratic_drag
            else:
                from aerotow.sim._twins import add_quadratic_drag
            self._add_drag = add_quadratic_drag

    def apply(self, d, payload_body: int, robot_body: np.ndarray | None, t: float, advance: bool):
        """Set the forces at time t (held until the next call); the gust advances by one period
        when ``advance``. robot_body: the robots' bodies, or None when they are held."""
        xfrc = d.xfrc_applied
        xfrc.fill(0.0)
        for p in self._pushes:
            if p.time <= t < p.time + p.duration:
                xfrc[payload_body, :3] += p.force
        if robot_body is not None and self._blows:
            w = self.dist.wind
            if advance:
                a = np.exp(-self.period / w.gust_tau)
                self.gust = a * self.gust + w.gust_std * np.sqrt(1 - a * a) * self.noise.next()
            xfrc[robot_body, :3] += np.asarray(w.force) + self.gust
        if self._drag is not None:
            # ``mjcf.apply_quadratic_drag``, its arguments bound at construction
            self._add_drag(xfrc, d.qpos, d.qvel, *self._drag)
