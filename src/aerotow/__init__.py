"""aerotow: cooperative aerial manipulation and transport with cable-suspended payloads.

Layers (data flows down): ``model`` (payload, cables, robots, pose), ``statics`` (wrenches,
tensions, inverse problem, workspace maps), ``report`` (figures), ``cli``.
"""

from aerotow.errors import AerotowError, InfeasibleError
from aerotow.model import Payload, Pose, Robot, Team, paper_team

__all__ = ["AerotowError", "InfeasibleError", "Payload", "Pose", "Robot", "Team", "paper_team"]
__version__ = "0.1.0"
