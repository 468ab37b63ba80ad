"""The shift schedule: upshift and downshift speed lines over pedal position, per gear pair.

For each pair of adjacent gears n, n+1 there is an upshift line (n -> n+1 when the vehicle speed
rises above it) and a downshift line (n+1 -> n when it falls below). Each line is the vehicle
speed (m/s) as a piecewise-linear function of the pedal position (0..1) over common pedal
breakpoints, held constant outside them (paper section III).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from orchestrator.units import MS_PER_KMH


class ScheduleError(ValueError):
    """A shift schedule that cannot be used; the message names the file/schedule and gear pair."""


@dataclass(frozen=True, eq=False)
class ShiftSchedule:
    """Shift lines of an ``n``-gear transmission.

    ``pedal``: breakpoints (1, 0..1, strictly increasing). ``upshift[i]`` and ``downshift[i]``
    (m/s, one value per breakpoint) are the lines between gears ``i + 1`` and ``i + 2``:
    ``upshift[i]`` is the speed for ``i+1 -> i+2``, ``downshift[i]`` for ``i+2 -> i+1``.
    Checked on construction (see ``check_schedule``).
    """

    name: str
    pedal: np.ndarray
    upshift: np.ndarray
    downshift: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        pedal = _frozen(self.pedal, ndim=1)
        upshift = _frozen(self.upshift, ndim=2)
        downshift = _frozen(self.downshift, ndim=2)
        check_schedule(pedal, upshift, downshift, where=f"shift schedule {self.name!r}")
        object.__setattr__(self, "pedal", pedal)
        object.__setattr__(self, "upshift", upshift)
        object.__setattr__(self, "downshift", downshift)
        # per current gear, so a look-up is one index and one np.interp
        object.__setattr__(self, "_up_rows", (*upshift, None))
        object.__setattr__(self, "_down_rows", (None, *downshift))

    @property
    def gears(self) -> int:
        """Number of forward gears."""
        return self.upshift.shape[0] + 1

    def upshift_speed(self, gear: int, pedal: float) -> float:
        """Vehicle speed (m/s) above which ``gear`` shifts up at ``pedal``; +inf from top gear."""
        row = self._up_rows[self._index(gear)]
        return math.inf if row is None else float(np.interp(pedal, self.pedal, row))

    def downshift_speed(self, gear: int, pedal: float) -> float:
        """Vehicle speed (m/s) below which ``gear`` shifts down at ``pedal``; -inf from 1st."""
        row = self._down_rows[self._index(gear)]
        return -math.inf if row is None else float(np.interp(pedal, self.pedal, row))

    def check_speed_ranges(self, max_speed_per_gear: Sequence[float], where: str | None = None) -> None:
        """Check that every line of pair n, n+1 lies below the top speed of gear n (m/s).

        ``max_speed_per_gear[n - 1]`` is the vehicle speed at the engine's maximum speed in
        gear n; a line above it could never be reached (upshift) or would overspeed the engine
        after the shift (downshift).
        """
        check_speed_ranges(self.upshift, self.downshift, self.pedal, max_speed_per_gear,
                           where or f"shift schedule {self.name!r}")

    def _index(self, gear: int) -> int:
        if not 1 <= gear <= self.gears:
            raise ValueError(f"shift schedule {self.name!r}: gear {gear} is outside 1..{self.gears}")
        return int(gear) - 1

    def __repr__(self) -> str:
        return f"ShiftSchedule({self.name!r}, {self.gears} gears, {len(self.pedal)} pedal breakpoints)"


def check_schedule(pedal: np.ndarray, upshift: np.ndarray, downshift: np.ndarray, where: str) -> None:
    """Raise ``ScheduleError`` on the first rule the lines break; ``where`` names the source."""
    if pedal.ndim != 1 or len(pedal) < 1:
        raise ScheduleError(f"{where}: pedal breakpoints must be a non-empty list")
    if not np.all(np.isfinite(pedal)):
        raise ScheduleError(f"{where}: pedal breakpoints must be finite numbers")
    if np.any(np.diff(pedal) <= 0):
        raise ScheduleError(f"{where}: pedal breakpoints must be strictly increasing, got {_pct(pedal)} %")
    if pedal[0] < 0 or pedal[-1] > 1:
        raise ScheduleError(f"{where}: pedal breakpoints must lie within 0..100 %, got {_pct(pedal)} %")
    if upshift.ndim != 2 or upshift.shape[0] < 1:
        raise ScheduleError(f"{where}: a schedule needs at least one gear pair (2 gears)")
    if upshift.shape != downshift.shape:
        raise ScheduleError(f"{where}: upshift and downshift lines must have the same shape")
    for i in range(upshift.shape[0]):
        pair = f"{where}: shift {i + 1}-{i + 2}"
        for kind, line in (("upshift", upshift[i]), ("downshift", downshift[i])):
            if len(line) != len(pedal):
                raise ScheduleError(
                    f"{pair}: {kind} line has {len(line)} values but there are {len(pedal)} pedal breakpoints"
                )
            if not np.all(np.isfinite(line)):
                raise ScheduleError(f"{pair}: {kind} speeds must be finite numbers")
            if np.any(line < 0):
                raise ScheduleError(f"{pair}: {kind} speeds must not be negative, got {_kmh(line)} km/h")
        bad = np.flatnonzero(downshift[i] >= upshift[i])
        if bad.size:
            j = int(bad[0])
            raise ScheduleError(
                f"{pair}: downshift must be strictly below upshift at every pedal position; at "
                f"{pedal[j] * 100:g} % pedal downshift {downshift[i][j] / MS_PER_KMH:g} km/h >= "
                f"upshift {upshift[i][j] / MS_PER_KMH:g} km/h"
            )
        if i > 0:
            bad = np.flatnonzero(upshift[i] < upshift[i - 1])
            if bad.size:
                j = int(bad[0])
                raise ScheduleError(
                    f"{pair}: upshift line must not lie below the one of shift {i}-{i + 1}; at "
                    f"{pedal[j] * 100:g} % pedal {upshift[i][j] / MS_PER_KMH:g} km/h < "
                    f"{upshift[i - 1][j] / MS_PER_KMH:g} km/h"
                )


def check_speed_ranges(
    upshift: np.ndarray,
    downshift: np.ndarray,
    pedal: np.ndarray,
    max_speed_per_gear: Sequence[float],
    where: str,
) -> None:
    """Raise ``ScheduleError`` if a line of pair n, n+1 exceeds the top speed of gear n (m/s)."""
    top = np.asarray(max_speed_per_gear, dtype=float)
    if top.shape != (upshift.shape[0] + 1,):
        raise ScheduleError(
            f"{where}: need one maximum vehicle speed per gear ({upshift.shape[0] + 1}), got {top.size}"
        )
    tolerance = 1e-9
    for i in range(upshift.shape[0]):
        for kind, line in (("upshift", upshift[i]), ("downshift", downshift[i])):
            bad = np.flatnonzero(line > top[i] * (1 + tolerance))
            if bad.size:
                j = int(bad[0])
                raise ScheduleError(
                    f"{where}: shift {i + 1}-{i + 2}: {kind} speed {line[j] / MS_PER_KMH:g} km/h at "
                    f"{pedal[j] * 100:g} % pedal is above the top speed of gear {i + 1}, "
                    f"{top[i] / MS_PER_KMH:g} km/h"
                )


def _frozen(values, ndim: int) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.ndim != ndim:
        raise ScheduleError(f"expected a {ndim}-D array of numbers, got shape {array.shape}")
    array.flags.writeable = False
    return array


def _pct(pedal: np.ndarray) -> str:
    return "[" + ", ".join(f"{p * 100:g}" for p in pedal) + "]"


def _kmh(line: np.ndarray) -> str:
    return "[" + ", ".join(f"{v / MS_PER_KMH:g}" for v in line) + "]"
