"""From the comparison of two adjacent gears to shift points, and from shift points to lines.

Both design methods compare gear n with gear n+1 over their common speed range, from the
lowest speed of gear n+1 (engine at idle) to the top speed of gear n (engine at its top speed),
through a *difference* that is positive where gear n is the better one (more acceleration, or
less fuel per hour). The upshift n -> n+1 is the lowest speed in that range from which gear n+1
is at least as good:

* ``HIGHER_GEAR_LOWEST``: gear n+1 is already at least as good at its lowest speed;
* ``CROSSING``: the first speed where the difference changes sign (paper eq. 16 or 23);
* ``LOWER_GEAR_TOP``: gear n stays better up to its top speed (paper III.A: "maximum speed of
  lower gear").

The raw points are then made non-decreasing across gear pairs (an upshift 2->3 below the 1->2
one would skip 2nd gear: it is raised to the 1->2 speed) and given buffer-zone downshift lines,
eq. (17)-(18), by one of two rules:

* ``per-pedal``: v_down(p) = (1 - A) v_up(p) at every pedal p, the paper's rule literally;
* ``robust`` (default): v_down = (1 - A) min_p v_up(p), the buffer zone taken against the pair's
  lowest upshift speed, so that it holds whatever the pedal does between an upshift and the next
  downshift. Eq. (17) guarantees the gap only at an unchanged pedal; in closed loop the driver's
  pedal swings after every shift, and with upshift lines that rise with the pedal by more than
  1 / (1 - A) the per-pedal rule hunts (docs/design.md, "Downshift lines").
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from orchestrator.config import DOWNSHIFT_RULES, DesignOptions
from orchestrator.schedules.rule import buffer_zone_downshift
from orchestrator.schedules.schedule import ShiftSchedule

HIGHER_GEAR_LOWEST = "higher gear's lowest speed"
CROSSING = "crossing"
LOWER_GEAR_TOP = "lower gear's top speed"


@dataclass(frozen=True, eq=False)
class ShiftDesign:
    """A designed schedule with how each upshift point came about.

    ``raw_upshift`` (m/s) and ``cases`` have the shape of ``schedule.upshift``: the points before
    they were made monotone across pairs, and which rule above gave each point.
    """

    schedule: ShiftSchedule
    raw_upshift: np.ndarray
    cases: np.ndarray

    @property
    def raised(self) -> np.ndarray:
        """Where making the lines monotone across pairs raised a point (bool)."""
        return self.schedule.upshift > self.raw_upshift * (1 + 1e-12)


def first_crossing(difference: Callable[[np.ndarray], np.ndarray], low: float, high: float,
                   samples: int = 100) -> tuple[float, str]:
    """Upshift speed (m/s) in [``low``, ``high``] by the rule above; crossings by scan + brentq."""
    speeds = np.linspace(low, high, samples)
    values = difference(speeds)
    better = np.flatnonzero(values <= 0)
    if not better.size:
        return high, LOWER_GEAR_TOP
    k = int(better[0])
    if k == 0:
        return low, HIGHER_GEAR_LOWEST
    root = brentq(lambda v: float(difference(np.array([v]))[0]), speeds[k - 1], speeds[k], xtol=1e-9)
    return root, CROSSING


def choose_root(difference: Callable[[np.ndarray], np.ndarray], low: float, high: float,
                roots: Iterable[complex]) -> tuple[float, str]:
    """Upshift speed (m/s) by the rule above, the crossings given as polynomial roots.

    A root counts when it is real (imaginary part below 1e-9 of its size) and inside
    (``low``, ``high``); the smallest such root is the crossing.
    """
    if difference(np.array([low]))[0] <= 0:
        return low, HIGHER_GEAR_LOWEST
    real = sorted(r.real for r in np.asarray(list(roots), complex)
                  if abs(r.imag) <= 1e-9 * max(1.0, abs(r)) and low < r.real < high)
    if real:
        return real[0], CROSSING
    return high, LOWER_GEAR_TOP


def shift_lines(raw_upshift: np.ndarray, buffer_zone: float,
                downshift: str = DesignOptions.downshift) -> tuple[np.ndarray, np.ndarray]:
    """Upshift and downshift lines (m/s) from raw upshift points (axis 0: gear pairs).

    The upshift lines are raised to be non-decreasing across pairs; the downshift lines follow
    the ``downshift`` rule above with buffer zone A = ``buffer_zone`` (1).
    """
    if downshift not in DOWNSHIFT_RULES:
        raise ValueError(f"downshift rule must be one of {', '.join(DOWNSHIFT_RULES)}, got {downshift!r}")
    upshift = np.maximum.accumulate(np.asarray(raw_upshift, float), axis=0)
    if downshift == "per-pedal":
        return upshift, buffer_zone_downshift(upshift, buffer_zone)
    lowest = upshift.min(axis=tuple(range(1, upshift.ndim)), keepdims=True)
    return upshift, np.broadcast_to(buffer_zone_downshift(lowest, buffer_zone), upshift.shape).copy()


def downshift_text(buffer_zone: float, downshift: str) -> str:
    """How the downshift lines were made, for a schedule's description."""
    if downshift == "per-pedal":
        return f"downshift (1 - A) * upshift at each pedal, A = {buffer_zone:g} (eq. 17-18)"
    return (f"downshift (1 - A) * the pair's lowest upshift speed, A = {buffer_zone:g} (eq. 17-18 held "
            "at every pedal, docs/design.md)")


def plain_design(driveline, pedal: np.ndarray, points: list[list[tuple]], buffer_zone: float, downshift: str,
                 name: str, method: str) -> ShiftDesign:
    """The schedule from upshift points ``(speed, case, ...)`` per gear pair and pedal, checked.

    ``method`` is the description; its ``{downshift}`` is replaced by the downshift rule.
    """
    raw = np.array([[point[0] for point in row] for row in points])[:, np.newaxis]  # one acceleration
    cases = np.array([[point[1] for point in row] for row in points])[:, np.newaxis]
    upshift, downshift_lines = shift_lines(raw, buffer_zone, downshift)
    description = method.format(downshift=downshift_text(buffer_zone, downshift))
    schedule = ShiftSchedule(name, pedal, upshift, downshift_lines, description)
    schedule.check_speed_ranges(driveline.max_speed_per_gear())
    return ShiftDesign(schedule, raw, cases)
