"""Quadrotor parameters of the paper's model (Sect. IV-A), from a documented YAML."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path

import numpy as np

from aerotow.errors import AerotowError, fail, require_finite
from aerotow.io import parse_yaml


@dataclass(frozen=True)
class QuadrotorParams:
    """mass: kg. inertia: (3,) principal, kg m^2. f_max: N. alpha_max, beta_max: rad.
    gamma_inc: rad per unit nu3. kp_att, kv_att: (3,) attitude gains (N m/rad, N m s/rad).
    radius: m. motor_tau: first-order lag of the thrust behind nu4, s (0: none; a rotor-level
    stand-in: the four motors' common spin-up time constant)."""

    mass: float
    inertia: tuple[float, float, float]
    f_max: float
    alpha_max: float
    beta_max: float
    gamma_inc: float
    kp_att: tuple[float, float, float]
    kv_att: tuple[float, float, float]
    radius: float
    payload_capacity: float = 0.2
    motor_tau: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = require_finite(f"vehicle.{f.name}", getattr(self, f.name))
            if f.name == "motor_tau":
                if v < 0:
                    fail("vehicle.motor_tau", v, "must be non-negative (s; 0: no motor lag)")
            elif np.any(v <= 0):
                fail(f"vehicle.{f.name}", v, "must be positive")
        if not self.alpha_max < np.pi / 2 or not self.beta_max < np.pi / 2:
            fail(
                "vehicle.alpha_max",
                [self.alpha_max, self.beta_max],
                "maximum tilt must be below pi/2",
            )

    def with_overrides(self, **kw) -> QuadrotorParams:
        known = {f.name for f in fields(self)}
        bad = sorted(set(kw) - known)
        if bad:
            raise AerotowError(
                f"vehicle: unknown parameter {bad[0]!r}; known: {', '.join(sorted(known))}"
            )
        conv = {k: tuple(v) if isinstance(v, list) else v for k, v in kw.items()}
        return replace(self, **conv)


def load_quadrotor(path: str | Path | None = None, **overrides) -> QuadrotorParams:
    """Parameters from a YAML file (default: the built-in Hummingbird-like vehicle), then overrides."""
    if path is None:
        text = resources.files("aerotow.data").joinpath("hummingbird.yaml").read_text()
        source = "hummingbird.yaml"
    else:
        try:
            text = Path(path).read_text()
        except OSError as err:
            raise AerotowError(f"{path}: cannot read file: {err.strerror}") from None
        source = str(path)
    data = parse_yaml(text, source)
    if not isinstance(data, dict):
        raise AerotowError(f"{source}: must be a mapping of vehicle parameters")
    base = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    try:
        params = QuadrotorParams(**base)
    except TypeError as err:
        raise AerotowError(f"{source}: {err}") from None
    return params.with_overrides(**overrides) if overrides else params
