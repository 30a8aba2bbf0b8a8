"""Control layer: point-model position control with feedforward, for each robot of a team."""

from aerotow.control.position import ControllerState, PIDGains, position_control

__all__ = ["ControllerState", "PIDGains", "position_control"]
