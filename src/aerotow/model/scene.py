"""The scene a team flies in, one schema for scenarios and missions: the room (walls and ceiling;
the floor is the ground) and axis-aligned box obstacles, m; and the paper's room, defined once.

``RoomSpec`` and ``ObstacleSpec`` are the YAML schema (a scenario's and a mission's ``room`` and
``obstacles``); ``statics.validity.RoomBounds`` is the room as arrays for validity checks.
"""

from __future__ import annotations

from pydantic import model_validator

from aerotow.io import Strict, Vec3

#: The paper's 6.7 m x 4.4 m x 2.75 m flight volume, centred in x and y, floor at z = 0 (m).
PAPER_ROOM_MIN = (-3.35, -2.2, 0.0)
PAPER_ROOM_MAX = (3.35, 2.2, 2.75)


class RoomSpec(Strict):
    """A room: its walls and ceiling are outside min..max (m); either corner left out is the
    paper's room's."""

    min: Vec3 = list(PAPER_ROOM_MIN)
    max: Vec3 = list(PAPER_ROOM_MAX)

    @model_validator(mode="after")
    def _ordered(self):
        if not all(a < b for a, b in zip(self.min, self.max, strict=True)):
            raise ValueError(f"min {self.min}, max {self.max}: min must be below max on every axis")
        return self


#: Smallest side of an obstacle, m: MuJoCo refuses a box of size 0, and one of 1e-20 m passes a
#: "positive" check and then fails in MuJoCo (``size 0 must be positive in geom``).
MIN_OBSTACLE_SIDE_M = 1e-3


class ObstacleSpec(Strict):
    """An axis-aligned box obstacle: center and size, m (every side at least 1 mm)."""

    center: Vec3
    size: Vec3

    @model_validator(mode="after")
    def _positive(self):
        if not all(v >= MIN_OBSTACLE_SIDE_M for v in self.size):
            raise ValueError(
                f"size {self.size}: every side must be at least {MIN_OBSTACLE_SIDE_M:g} m"
            )
        return self
