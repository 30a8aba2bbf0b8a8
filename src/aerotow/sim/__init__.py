"""Simulation layer: MuJoCo model built from ``model``, stepping, sensing, command link, faults, logs."""
