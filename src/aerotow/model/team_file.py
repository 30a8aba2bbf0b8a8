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
                                    # (or a list: one {mass, radius} per attachment point)
    gravity: 9.81                   # m/s^2
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from aerotow.errors import AerotowError
from aerotow.io import Strict, Vec3, load_named_yaml, validate_mapping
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


#: Most attachment points (robots) of one team.
MAX_ROBOTS = 1000
#: Largest |coordinate| of an attachment point or centre of mass, and longest cable, m: far
#: beyond any payload, and small enough that hulls, squares and inverses stay well conditioned.
MAX_SIZE = 1e3
#: Two attachment points closer than this fraction of the payload's extent, or than
#: MIN_SIZE, are the same point.
DUPLICATE_RTOL = 1e-9
#: Shortest cable and smallest distance between attachment points, m; lightest mass, kg;
#: weakest gravity, m/s^2 (below these, weights and tensions underflow the statics' squares).
MIN_SIZE = 1e-3
MIN_MASS = 1e-6
MIN_GRAVITY = 1e-3

Coordinate = Annotated[float, Field(ge=-MAX_SIZE, le=MAX_SIZE)]
Point = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Mass = Annotated[float, Field(ge=MIN_MASS, le=1e6)]
Length = Annotated[float, Field(ge=MIN_SIZE, le=MAX_SIZE)]


class PayloadSpec(Strict):
    mass: Mass
    attachments: list[Point] = Field(min_length=2, max_length=MAX_ROBOTS)
    com: Point | None = None
    inertia: list[Annotated[list[float], Field(min_length=3, max_length=3)]] | None = Field(
        default=None, min_length=3, max_length=3
    )
    inertia_model: Literal["plate", "frame"] = "plate"
    drag: DragSpec | None = None


class CableSpec(Strict):
    length: Length | list[Length] = 1.0
    axial_stiffness: float = Field(CABLE_AXIAL_STIFFNESS, gt=0, le=1e9)
    damping_ratio: float = Field(CABLE_DAMPING_RATIO, ge=0, le=100)


class RobotSpec(Strict):
    mass: Mass = 0.5
    radius: float = Field(0.3, ge=0, le=MAX_SIZE)


class TeamSpec(Strict):
    name: str = Field("team", max_length=200)
    payload: PayloadSpec
    cables: CableSpec = CableSpec()
    robots: RobotSpec | Annotated[list[RobotSpec], Field(min_length=1, max_length=MAX_ROBOTS)] = (
        RobotSpec()
    )
    gravity: float = Field(GRAVITY, ge=MIN_GRAVITY, le=1e3)


def _check_distinct(att: np.ndarray, source: str) -> None:
    """Refuse attachment points that coincide (two cables on one point)."""
    extent = float(np.ptp(att, axis=0).max())
    d = np.linalg.norm(att[:, None, :] - att[None, :, :], axis=-1)
    d[np.diag_indices(len(att))] = np.inf
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    if not d[i, j] > max(DUPLICATE_RTOL * extent, MIN_SIZE):
        i, j = min(i, j), max(i, j)
        raise AerotowError(
            f"{source}: payload.attachments {i} and {j} are {d[i, j]:.3g} m apart (the same "
            f"point; at least {MIN_SIZE:g} m): every cable needs its own attachment point"
        )


def team_from_dict(data: object, source: str = "team") -> Team:
    """Build a validated ``Team`` from parsed YAML/JSON data."""
    spec = validate_mapping(TeamSpec, data, source, "with a 'payload' key")
    p = spec.payload
    att = np.array(p.attachments, dtype=float)
    _check_distinct(att, source)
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
        specs = spec.robots if isinstance(spec.robots, list) else [spec.robots]
        if len(specs) not in (1, len(att)):
            raise AerotowError(
                f"{source}: robots: {len(specs)} entries for {len(att)} attachment points (give "
                "one {mass, radius} per point, or one mapping for all)"
            )
        return Team(
            payload,
            lengths,
            tuple(Robot(r.mass, r.radius) for r in specs),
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
    doc = load_named_yaml(path, None, "team")
    return team_from_dict(doc.data, doc.source)
