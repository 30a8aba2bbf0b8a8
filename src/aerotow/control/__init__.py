"""Control layer: point-model position control with feedforward, collision avoidance."""

from aerotow.control.avoidance import repulsion
from aerotow.control.position import ControllerState, PIDGains, Reference, position_control

__all__ = ["ControllerState", "PIDGains", "Reference", "position_control", "repulsion"]
