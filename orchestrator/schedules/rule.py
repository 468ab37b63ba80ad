"""A plain shift schedule from engine-speed targets, and the paper's buffer-zone downshift rule.

Not an optimal design (those are the paper's methods, section III.A/B): a transparent starting
point. Upshift n -> n+1 when the engine speed in gear n, without converter slip, reaches a target
that rises linearly with the pedal; downshift n+1 -> n at (1 - A) times that speed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from orchestrator.config import DesignOptions
from orchestrator.schedules.schedule import ShiftSchedule
from orchestrator.units import RAD_S_PER_RPM


def buffer_zone_downshift(upshift: np.ndarray, buffer_zone: float) -> np.ndarray:
    """Downshift line from an upshift line, paper eq. (17)-(18): v_down = (1 - A) * v_up.

    ``buffer_zone`` A is the relative gap (1); the paper takes 0.4..0.45.
    """
    if not 0 < buffer_zone < 1:
        raise ValueError(f"buffer zone A must lie strictly between 0 and 1, got {buffer_zone!r}")
    return (1.0 - buffer_zone) * np.asarray(upshift, dtype=float)


def vehicle_speed(engine_speed: float | np.ndarray, gear_ratio: float, final_drive: float,
                  wheel_radius: float) -> float | np.ndarray:
    """Vehicle speed (m/s) at ``engine_speed`` (rad/s) in a gear, no slip: w*R_w/(R_gear*R_fd)."""
    return engine_speed * wheel_radius / (gear_ratio * final_drive)


def engine_speed_rule(
    gear_ratios: Sequence[float],
    final_drive: float,
    wheel_radius: float,
    pedal: Sequence[float] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0),
    engine_speed_low: float = 1300 * RAD_S_PER_RPM,
    engine_speed_high: float = 2000 * RAD_S_PER_RPM,
    buffer_zone: float = DesignOptions.buffer_zone,
    name: str = "engine_speed_rule",
    description: str = "",
) -> ShiftSchedule:
    """Schedule whose upshift engine speed rises linearly from ``engine_speed_low`` (rad/s) at
    0 pedal to ``engine_speed_high`` (rad/s) at full pedal, with downshift lines from
    ``buffer_zone_downshift``. ``pedal``: breakpoints (1, 0..1); ``wheel_radius`` in m.
    """
    pedal = np.asarray(pedal, dtype=float)
    target = engine_speed_low + (engine_speed_high - engine_speed_low) * pedal
    upshift = np.array([vehicle_speed(target, ratio, final_drive, wheel_radius) for ratio in gear_ratios[:-1]])
    downshift = buffer_zone_downshift(upshift, buffer_zone)
    return ShiftSchedule(name, pedal, upshift, downshift, description)
