"""Team descriptions from YAML, validated once at the edge.

Format (every key but ``payload.mass`` and ``payload.attachments`` is optional)::

    name: square
    payload:
      mass: 0.4                     # kg
      attachments: [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]   # body frame, m
      com: [0.5, 0.5, 0]            # default: centroid of the uniform plate
      inertia: [[..], [..], [..]]   # about com, kg m^2; default: from inertia_model
      inertia_model: plate          # plate (uniform slab) or frame (uniform rods along the edges)
      drag: {quadratic: [..]}       # any of linear, quadratic, rotational, rotational_quadratic;
                                    # default: from the shape (aerotow/model/drag.py)
    cables:
      length: 1.0                   # one value for all, or one per attachment point, m
      axial_stiffness: 200.0        # EA, N (spring EA / l while taut)
      damping_ratio: 0.1            # of the cable's axial vibration
    robots:
      mass: 0.5                     # kg
      radius: 0.3                   # bounding sphere, m
    gravity: 9.81                   # m/s^2
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, ValidationError

from aerotow.errors import AerotowError
from aerotow.io import Strict, Vec3, parse_yaml, pydantic_message
from aerotow.model.drag import Drag, payload_drag
from aerotow.model.payload import Payload
from aerotow.model.team import (
    CABLE_AXIAL_STIFFNESS,
    CABLE_DAMPING_RATIO,
    GRAVITY,
    Robot,
    Team,
)


class DragSpec(Strict):
    linear: Vec3 | None = None
    quadratic: Vec3 | None = None
    rotational: Vec3 | None = None
    rotational_quadratic: Vec3 | None = None


class PayloadSpec(Strict):
    mass: float
    attachments: list[Vec3] = Field(min_length=2)
    com: Vec3 | None = None
    inertia: list[Vec3] | None = Field(default=None, min_length=3, max_length=3)
    inertia_model: Literal["plate", "frame"] = "plate"
    drag: DragSpec | None = None


class CableSpec(Strict):
    length: float | list[float] = 1.0
    axial_stiffness: float = CABLE_AXIAL_STIFFNESS
    damping_ratio: float = CABLE_DAMPING_RATIO


class RobotSpec(Strict):
    mass: float = 0.5
    radius: float = 0.3


class TeamSpec(Strict):
    name: str = "team"
    payload: PayloadSpec
    cables: CableSpec = CableSpec()
    robots: RobotSpec = RobotSpec()
    gravity: float = GRAVITY


def team_from_dict(data: object, source: str = "team") -> Team:
    """Build a validated ``Team`` from parsed YAML/JSON data."""
    if not isinstance(data, dict):
        raise AerotowError(f"{source}: top level must be a mapping with a 'payload' key")
    try:
        spec = TeamSpec.model_validate(data)
    except ValidationError as err:
        raise AerotowError(pydantic_message(err, source)) from None
    p = spec.payload
    att = np.array(p.attachments, dtype=float)
    try:
        if p.inertia is None:
            if att.shape[0] < 3:
                raise AerotowError(
                    f"{source}: payload.inertia is required for fewer than 3 attachment points"
                )
            payload = Payload.from_outline(
                att, p.mass, p.inertia_model, None if p.com is None else np.array(p.com), spec.name
            )
        else:
            com = att.mean(axis=0) if p.com is None else np.array(p.com, dtype=float)
            payload = Payload(
                att, p.mass, com, np.array(p.inertia, dtype=float), spec.name, p.inertia_model
            )
        drag = payload_drag(payload)
        if p.drag is not None:
            given = {k: v for k, v in p.drag.model_dump().items() if v is not None}
            drag = Drag(**{**drag.__dict__, **given})
        lengths = np.asarray(spec.cables.length, dtype=float)
        robot = Robot(spec.robots.mass, spec.robots.radius)
        return Team(
            payload,
            lengths,
            (robot,),
            spec.gravity,
            spec.cables.axial_stiffness,
            spec.cables.damping_ratio,
            drag,
        )
    except AerotowError as err:
        if str(err).startswith(source):
            raise
        raise AerotowError(f"{source}: {err}") from None


def load_team(path: str | Path) -> Team:
    """Read a team YAML file; every problem is reported as one ``AerotowError`` line."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise AerotowError(f"{path}: cannot read file: {err.strerror}") from None
    data = parse_yaml(text, str(path))
    return team_from_dict(data, str(path))
