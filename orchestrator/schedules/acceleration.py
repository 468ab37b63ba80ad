"""Best-acceleration shift schedule, paper section III.A.

Acceleration curves a_n(v) per gear and pedal from eq. (13)-(15) on the locked driveline;
upshift n -> n+1 where a_n = a_{n+1} (eq. 16), found by brentq on a_n - a_{n+1} over the two
gears' common speed range (rules in ``shift_points``); downshift by the buffer zone, eq. (17)-(18).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.config import DesignOptions
from orchestrator.schedules.locked_driveline import LockedDriveline
from orchestrator.schedules.shift_points import ShiftDesign, first_crossing, plain_design

DEFAULT_PEDAL = tuple(np.round(np.linspace(0.0, 1.0, 11), 10))  #: every 10 %


@dataclass(frozen=True, eq=False)
class AccelerationCurves:
    """a_n(v): ``speed[g]`` (m/s, ``points`` from idle to top speed of gear g+1) and
    ``acceleration[g, p]`` (m/s2) at ``pedal[p]`` (1) along it."""

    pedal: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray


def acceleration_curves(driveline: LockedDriveline, pedal: Sequence[float] = DEFAULT_PEDAL,
                        points: int = 50) -> AccelerationCurves:
    """Eq. (13) along every gear's speed range at every pedal position."""
    pedal = np.asarray(pedal, float)
    speed = np.array([np.linspace(*driveline.speed_range(g), points) for g in range(1, driveline.gears + 1)])
    acceleration = np.array([[driveline.acceleration(g, p, speed[g - 1]) for p in pedal]
                             for g in range(1, driveline.gears + 1)])
    return AccelerationCurves(pedal, speed, acceleration)


def best_acceleration_upshift(driveline: LockedDriveline, gear: int, pedal: float) -> tuple[float, str]:
    """Upshift speed (m/s) ``gear`` -> ``gear + 1`` at ``pedal`` and the rule that gave it."""
    low, high = driveline.speed_range(gear + 1)[0], driveline.speed_range(gear)[1]

    def difference(v: np.ndarray) -> np.ndarray:
        return driveline.acceleration(gear, pedal, v) - driveline.acceleration(gear + 1, pedal, v)

    return first_crossing(difference, low, high)


def design_dynamic(driveline: LockedDriveline, pedal: Sequence[float] = DEFAULT_PEDAL,
                   buffer_zone: float = DesignOptions.buffer_zone, downshift: str = DesignOptions.downshift,
                   name: str = "dynamic") -> ShiftDesign:
    """The best-acceleration schedule at the ``pedal`` breakpoints (1), buffer zone A (1)."""
    pedal = np.asarray(pedal, float)
    points = [[best_acceleration_upshift(driveline, gear, p) for p in pedal] for gear in range(1, driveline.gears)]
    return plain_design(driveline, pedal, points, buffer_zone, downshift, name,
                        "Best acceleration, paper III.A: upshift n->n+1 where a_n = a_n+1 (eq. 16) on the locked "
                        "driveline (eq. 13-15); {downshift}. Designed by orchestrator.schedules.acceleration "
                        "(docs/design.md).")
