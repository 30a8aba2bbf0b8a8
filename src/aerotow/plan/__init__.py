"""Plan layer: configuration choice in the valid set Q_M."""

from aerotow.plan.choice import Choice, choose_configuration, design_frequencies

__all__ = ["Choice", "choose_configuration", "design_frequencies"]
