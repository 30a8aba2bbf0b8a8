"""aerotow: cooperative aerial manipulation and transport with cable-suspended payloads.

Layers (data flows down): ``model`` (payload, cables, robots, pose), ``statics`` (wrenches,
tensions, inverse and direct problems, workspace maps), ``vehicle``, ``control``, ``sim`` (the
MuJoCo simulator), ``plan``, ``report`` (figures), ``cli``. Names are imported on first use, so
``import aerotow`` loads nothing numerical.
"""

from aerotow._lazy import lazy_exports

_EXPORTS = {"AerotowError": "aerotow.errors", "InfeasibleError": "aerotow.errors"}
_EXPORTS |= {name: "aerotow.model" for name in ("Payload", "Pose", "Robot", "Team", "paper_team")}
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
__all__ = sorted(_EXPORTS)
__version__ = "0.1.0"
