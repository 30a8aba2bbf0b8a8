"""Quadrotor parameters of the paper's model (Sect. IV-A), from a documented YAML."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Annotated

import numpy as np
from pydantic import Field, ValidationError

from aerotow.errors import AerotowError, fail, require_finite
from aerotow.io import Strict, parse_yaml, pydantic_message, read_text, validate_mapping

Positive = Annotated[float, Field(gt=0, le=1e6)]
Positive3 = Annotated[list[Positive], Field(min_length=3, max_length=3)]
NonNegative3 = Annotated[
    list[Annotated[float, Field(ge=0, le=1e6)]], Field(min_length=3, max_length=3)
]
Tilt = Annotated[float, Field(gt=0, lt=float(np.pi / 2))]


class VehicleSpec(Strict):
    """The vehicle file's schema (the same one checks a scenario's ``vehicle:`` overrides): every
    number finite, masses, inertias, gains and radius positive, tilts below pi/2, vectors of 3."""

    mass: Positive
    inertia: Positive3
    f_max: Positive
    alpha_max: Tilt
    beta_max: Tilt
    gamma_inc: Positive
    kp_att: Positive3
    kv_att: Positive3
    radius: Positive
    payload_capacity: Positive = 0.2
    motor_tau: float = Field(0.0, ge=0, le=10)
    drag_linear: NonNegative3 = [0.0, 0.0, 0.0]
    drag_quadratic: NonNegative3 = [0.0, 0.0, 0.0]
    drag_rotational: NonNegative3 = [0.0, 0.0, 0.0]
    attitude_bandwidth: float = Field(0.0, ge=0, le=1e4)
    attitude_damping: float = Field(0.8, gt=0, le=100)


def _default_data() -> dict:
    text = resources.files("aerotow.data").joinpath("hummingbird.yaml").read_text()
    return parse_yaml(text, "hummingbird.yaml")


def check_overrides(overrides: dict, source: str = "vehicle") -> dict:
    """Validate vehicle overrides against the schema; returns them unchanged, or raises
    ``AerotowError``/``ValueError`` naming ``source.field``."""
    if not isinstance(overrides, dict):
        raise AerotowError(f"{source}: must be a mapping of vehicle parameters")
    known = set(VehicleSpec.model_fields)
    bad = sorted(str(k) for k in overrides if k not in known)
    if bad:
        raise AerotowError(
            f"{source}.{bad[0]}: unknown parameter; known: {', '.join(sorted(known))}"
        )
    try:
        # overrides replace fields of the default vehicle, so the result must pass the whole schema
        VehicleSpec.model_validate({**_default_data(), **overrides})
    except ValidationError as err:
        raise AerotowError(
            pydantic_message(err, source).replace(f"{source}: ", f"{source}.", 1)
        ) from None
    return overrides


_MAY_BE_ZERO = {
    "drag_linear": "must be three non-negative numbers (N s/m)",
    "drag_quadratic": "must be three non-negative numbers (N s^2/m^2)",
    "drag_rotational": "must be three non-negative numbers (N m s/rad)",
    "attitude_bandwidth": "must be a non-negative number (rad/s; 0: use kp_att, kv_att)",
}


@dataclass(frozen=True)
class QuadrotorParams:
    """Parameters of the paper's quadrotor model (Sect. IV-A): mass, inertia, input scales, gains.

    The paper identifies the gains, f_max and the tilt limits but does not publish them; the
    built-in vehicle (``load_quadrotor()``, ``aerotow/data/hummingbird.yaml``) holds plausible
    values for a 0.5 kg Hummingbird-like vehicle, every one overridable.

    Attributes:
        mass: vehicle mass with battery, kg.
        inertia: (3,) principal moments of inertia, body axes, kg m^2.
        f_max: thrust at nu4 = 1, N.
        alpha_max: roll at nu1 = 1, rad, in (0, pi/2).
        beta_max: pitch at nu2 = 1, rad, in (0, pi/2).
        gamma_inc: rad per unit nu3 (the yaw-rate command scale).
        kp_att: (3,) attitude stiffness gains, N m/rad (z: N m per rad of gamma_inc nu3).
        kv_att: (3,) attitude damping gains, N m s/rad.
        radius: bounding sphere of the vehicle, m.
        payload_capacity: kg (documentation only).
        motor_tau: first-order lag of the thrust behind nu4, s (0: none; a rotor-level stand-in:
            the four motors' common spin-up time constant).
        drag_linear: (3,) rotor drag, N s/m, world axes (linear in airspeed: blade flapping and
            induced drag).
        drag_quadratic: (3,) airframe drag 0.5 rho C_d A, N s^2/m^2.
        drag_rotational: (3,) N m s/rad about the roll, pitch and yaw hinges (added to the
            attitude loop's own damping).
        attitude_bandwidth: rad/s; if > 0 the roll/pitch gains follow from it and
            attitude_damping (kp = I w^2, kv = 2 zeta w I per axis), replacing kp_att[:2] and
            kv_att[:2].
        attitude_damping: damping ratio zeta used with ``attitude_bandwidth``.

    Raises:
        AerotowError: a value is not finite, a mass, inertia, gain, scale or radius is not
            positive, a drag, ``motor_tau`` or ``attitude_bandwidth`` is negative (or a drag not
            3 numbers), or a tilt limit is not below pi/2 (``vehicle.FIELD``).
    """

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
    drag_linear: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag_quadratic: tuple[float, float, float] = (0.0, 0.0, 0.0)
    drag_rotational: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attitude_bandwidth: float = 0.0
    attitude_damping: float = 0.8

    def __post_init__(self) -> None:
        for f in fields(self):
            v = require_finite(f"vehicle.{f.name}", getattr(self, f.name))
            if f.name == "motor_tau":
                if v < 0:
                    fail("vehicle.motor_tau", v, "must be non-negative (s; 0: no motor lag)")
            elif f.name in _MAY_BE_ZERO:
                if np.shape(v) != np.shape(getattr(QuadrotorParams, f.name)) or np.any(v < 0):
                    fail(f"vehicle.{f.name}", v, _MAY_BE_ZERO[f.name])
            elif np.any(v <= 0):
                fail(f"vehicle.{f.name}", v, "must be positive")
        if self.attitude_bandwidth > 0:
            w, z, inertia = self.attitude_bandwidth, self.attitude_damping, self.inertia
            kp = tuple(inertia[k] * w * w for k in range(2)) + (self.kp_att[2],)
            kv = tuple(2 * z * w * inertia[k] for k in range(2)) + (self.kv_att[2],)
            object.__setattr__(self, "kp_att", kp)
            object.__setattr__(self, "kv_att", kv)
        if not self.alpha_max < np.pi / 2 or not self.beta_max < np.pi / 2:
            fail(
                "vehicle.alpha_max",
                [self.alpha_max, self.beta_max],
                "maximum tilt must be below pi/2",
            )

    @property
    def tilt_delay_s(self) -> float:
        """How late roll and pitch follow their commands at low frequency, s.

        The attitude loop is I theta'' = kp (theta_c - theta) - (kv + d) theta' per axis (d: the
        rotational drag), which follows a ramp theta_c = r t as theta = r (t - (kv + d) / kp); the
        robot's horizontal acceleration, g tan(theta), is as late. The larger of roll and pitch
        (0.08 s for the built-in vehicle). A planned trajectory is flown this far ahead
        (``trajectory_lead_s: attitude`` in a scenario) so the robots are where the plan is.
        """
        return max((self.kv_att[k] + self.drag_rotational[k]) / self.kp_att[k] for k in range(2))

    def with_overrides(self, **kw) -> QuadrotorParams:
        """A copy with some parameters replaced, each checked against the vehicle schema.

        Args:
            **kw (Any): parameter name to new value (lists become tuples).

        Returns:
            params: the new parameters.

        Raises:
            AerotowError: an unknown parameter, or a value the schema or the constructor refuses.
        """
        known = {f.name for f in fields(self)}
        bad = sorted(set(kw) - known)
        if bad:
            raise AerotowError(
                f"vehicle: unknown parameter {bad[0]!r}; known: {', '.join(sorted(known))}"
            )
        check_overrides(kw)
        conv = {k: tuple(v) if isinstance(v, list) else v for k, v in kw.items()}
        return replace(self, **conv)


def load_quadrotor(path: str | Path | None = None, **overrides) -> QuadrotorParams:
    """Parameters from a YAML file (default: the built-in Hummingbird-like vehicle), then overrides.

    Args:
        path: a vehicle YAML file with every key of ``QuadrotorParams`` but the defaulted ones
            (None: ``aerotow/data/hummingbird.yaml``).
        **overrides (Any): parameter name to value, applied after the file
            (``QuadrotorParams.with_overrides``).

    Returns:
        params: the validated parameters.

    Raises:
        AerotowError: the file cannot be read or parsed, a key is unknown or missing, or a value
            is out of range; one line naming the source and the field.
    """
    if path is None:
        text = resources.files("aerotow.data").joinpath("hummingbird.yaml").read_text()
        source = "hummingbird.yaml"
    else:
        text = read_text(path, "vehicle file")
        source = str(path)
    data = parse_yaml(text, source)
    spec = validate_mapping(VehicleSpec, data, source, "of vehicle parameters")
    base = {k: tuple(v) if isinstance(v, list) else v for k, v in spec.model_dump().items()}
    params = QuadrotorParams(**base)
    return params.with_overrides(**overrides) if overrides else params
