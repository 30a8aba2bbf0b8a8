"""aerotow: cooperative aerial manipulation and transport with cable-suspended payloads.

Layers (data flows down): ``model`` (payload, cables, robots, pose), ``statics`` (wrenches,
tensions, inverse and direct problems, workspace maps), ``vehicle``, ``control``, ``sim`` (the
MuJoCo simulator), ``plan``, ``report`` (figures), ``cli``. Names are imported on first use, so
``import aerotow`` loads nothing numerical.
"""

from typing import TYPE_CHECKING

from aerotow._lazy import lazy_exports

if TYPE_CHECKING:  # the lazy map's names, for type checkers and editors (a test keeps
    # them the same; F401: they are exported, through __all__, not used here)
    from aerotow.errors import AerotowError, InfeasibleError  # noqa: F401
    from aerotow.model import Payload, Pose, Robot, Team, paper_team  # noqa: F401

_EXPORTS = {"AerotowError": "aerotow.errors", "InfeasibleError": "aerotow.errors"}
_EXPORTS |= {name: "aerotow.model" for name in ("Payload", "Pose", "Robot", "Team", "paper_team")}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"
