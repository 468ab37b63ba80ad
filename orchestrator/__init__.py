"""Automatic-transmission shift schedule design and FMU-based driveline co-simulation."""

__version__ = "0.1.0"
