"""Model layer: payload, cables, robots, team and pose (SI units, radians)."""

from aerotow.model.payload import Payload, paper_payload, regular_polygon_payload
from aerotow.model.pose import Pose, check_no_flip, rotation_from_euler
from aerotow.model.team import GRAVITY, Robot, Team, paper_team
from aerotow.model.team_file import load_team, team_from_dict

__all__ = [
    "GRAVITY",
    "Payload",
    "Pose",
    "Robot",
    "Team",
    "check_no_flip",
    "load_team",
    "paper_payload",
    "paper_team",
    "regular_polygon_payload",
    "rotation_from_euler",
    "team_from_dict",
]
