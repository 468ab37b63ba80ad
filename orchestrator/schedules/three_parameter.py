"""The three-parameter shift schedule: shift speed over pedal x vehicle acceleration, and its file.

The paper's "3-parameter gear-shift schedule" (section III): the speed lines of every gear pair
depend on the pedal position and on the vehicle acceleration. Held at each acceleration of a
grid, it is an ordinary ``ShiftSchedule`` (a *slice*); between the grid accelerations the lines
are interpolated linearly, outside they are held. Every slice passes ``check_schedule``, and so
does every interpolated one (the rules are linear inequalities, kept by convex combinations).

File format (TOML, km/h, % and m/s2; documented in ``docs/schedules.md``)::

    name = "economy_3p"
    pedal_pct = [0, 50, 100]
    acceleration_m_s2 = [0.0, 0.5, 1.0]
    [[shift]]
    gears = [1, 2]
    upshift_kmh = [[...], [...], [...]]     # one row per acceleration, one value per pedal
    downshift_kmh = [[...], [...], [...]]
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orchestrator.schedules.files import _array, _numbers, _string, load_schedule, read_toml, write_lines
from orchestrator.schedules.schedule import (
    ScheduleError, ShiftSchedule, _frozen, check_schedule, check_speed_ranges,
)
from orchestrator.units import MS_PER_KMH

_TOP_KEYS = {"name", "description", "pedal_pct", "acceleration_m_s2", "shift"}
_SHIFT_KEYS = {"gears", "upshift_kmh", "downshift_kmh"}


@dataclass(frozen=True, eq=False)
class ThreeParameterSchedule:
    """Shift lines over ``pedal`` (1, P breakpoints) and ``acceleration`` (m/s2, A breakpoints).

    ``upshift[i, k, j]`` and ``downshift[i, k, j]`` (m/s) are the speeds of pair i+1, i+2 at
    ``acceleration[k]`` and ``pedal[j]``; shape (gears - 1, A, P).
    """

    name: str
    pedal: np.ndarray
    acceleration: np.ndarray
    upshift: np.ndarray
    downshift: np.ndarray
    description: str = ""

    def __post_init__(self) -> None:
        pedal = _frozen(self.pedal, ndim=1)
        acceleration = _frozen(self.acceleration, ndim=1)
        upshift, downshift = _frozen(self.upshift, ndim=3), _frozen(self.downshift, ndim=3)
        where = f"shift schedule {self.name!r}"
        if len(acceleration) < 1 or not np.all(np.isfinite(acceleration)) or np.any(np.diff(acceleration) <= 0):
            raise ScheduleError(f"{where}: acceleration breakpoints must be finite and strictly increasing")
        shape = (upshift.shape[0], len(acceleration), len(pedal))
        if upshift.shape != shape or downshift.shape != shape:
            raise ScheduleError(f"{where}: lines must have shape (gear pairs, accelerations, pedals) = "
                                f"{shape}, got {upshift.shape} and {downshift.shape}")
        for k, a in enumerate(acceleration):
            check_schedule(pedal, upshift[:, k], downshift[:, k], f"{where} at {a:g} m/s2")
        for name, value in (("pedal", pedal), ("acceleration", acceleration),
                            ("upshift", upshift), ("downshift", downshift)):
            object.__setattr__(self, name, value)

    @property
    def gears(self) -> int:
        """Number of forward gears."""
        return self.upshift.shape[0] + 1

    def upshift_speed(self, gear: int, pedal: float, acceleration: float) -> float:
        """Vehicle speed (m/s) above which ``gear`` shifts up; +inf from the top gear."""
        if gear == self.gears:
            return math.inf
        return self._look_up(self.upshift[self._pair(gear, 0)], pedal, acceleration)

    def downshift_speed(self, gear: int, pedal: float, acceleration: float) -> float:
        """Vehicle speed (m/s) below which ``gear`` shifts down; -inf from 1st gear."""
        if gear == 1:
            return -math.inf
        return self._look_up(self.downshift[self._pair(gear, 1)], pedal, acceleration)

    def at(self, acceleration: float) -> ShiftSchedule:
        """The plain schedule at one ``acceleration`` (m/s2), interpolated between slices."""
        k, weight = self._bracket(acceleration)
        def blend(lines: np.ndarray) -> np.ndarray:
            return (1 - weight) * lines[:, k] + weight * lines[:, min(k + 1, len(self.acceleration) - 1)]
        return ShiftSchedule(f"{self.name} at {acceleration:g} m/s2", self.pedal, blend(self.upshift),
                             blend(self.downshift), self.description)

    def check_speed_ranges(self, max_speed_per_gear: Sequence[float]) -> None:
        """Every slice within the gears' top speeds (m/s), as ``ShiftSchedule.check_speed_ranges``."""
        for k, a in enumerate(self.acceleration):
            check_speed_ranges(self.upshift[:, k], self.downshift[:, k], self.pedal, max_speed_per_gear,
                               f"shift schedule {self.name!r} at {a:g} m/s2")

    def _pair(self, gear: int, offset: int) -> int:
        if not 1 <= gear <= self.gears:
            raise ValueError(f"shift schedule {self.name!r}: gear {gear} is outside 1..{self.gears}")
        return gear - 1 - offset

    def _bracket(self, acceleration: float) -> tuple[int, float]:
        grid = self.acceleration
        if acceleration <= grid[0] or len(grid) == 1:
            return 0, 0.0
        if acceleration >= grid[-1]:
            return len(grid) - 1, 0.0
        k = int(np.searchsorted(grid, acceleration, side="right")) - 1
        return k, (acceleration - grid[k]) / (grid[k + 1] - grid[k])

    def _look_up(self, rows: np.ndarray, pedal: float, acceleration: float) -> float:
        k, weight = self._bracket(acceleration)
        speed = float(np.interp(pedal, self.pedal, rows[k]))
        if weight:
            speed += weight * (float(np.interp(pedal, self.pedal, rows[k + 1])) - speed)
        return speed

    def __repr__(self) -> str:
        return (f"ThreeParameterSchedule({self.name!r}, {self.gears} gears, {len(self.pedal)} pedal x "
                f"{len(self.acceleration)} acceleration breakpoints)")


def is_three_parameter_file(path: str | Path) -> bool:
    """Whether a schedule TOML file has ``acceleration_m_s2`` (a three-parameter schedule)."""
    try:
        with Path(path).open("rb") as stream:
            return "acceleration_m_s2" in tomllib.load(stream)
    except (OSError, tomllib.TOMLDecodeError):
        return False


def load_any_schedule(name_or_path: str | Path) -> ShiftSchedule | ThreeParameterSchedule:
    """A built-in name or a file of either kind (plain or three-parameter)."""
    if Path(name_or_path).is_file() and is_three_parameter_file(name_or_path):
        return read_three_parameter_schedule(name_or_path)
    return load_schedule(name_or_path)


def read_three_parameter_schedule(path: str | Path) -> ThreeParameterSchedule:
    """Read and check a three-parameter schedule file; errors name the file and gear pair."""
    path = Path(path)
    data = read_toml(path)
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ScheduleError(f"{path}: unknown key(s) {', '.join(unknown)}; expected {', '.join(sorted(_TOP_KEYS))}")
    for key in ("pedal_pct", "acceleration_m_s2", "shift"):
        if key not in data:
            raise ScheduleError(f"{path}: missing {key}")
    pedal = np.array(_numbers(data["pedal_pct"], f"{path}: pedal_pct")) / 100.0
    acceleration = np.array(_numbers(data["acceleration_m_s2"], f"{path}: acceleration_m_s2"))
    shifts = data["shift"]
    if not isinstance(shifts, list) or not shifts:
        raise ScheduleError(f"{path}: no [[shift]] tables; give one per gear pair, gears = [1, 2], [2, 3], ...")
    lines: dict[str, list] = {"upshift_kmh": [], "downshift_kmh": []}
    for index, table in enumerate(shifts):
        label = f"{path}: shift {index + 1}-{index + 2}"
        if not isinstance(table, dict) or table.get("gears") != [index + 1, index + 2]:
            raise ScheduleError(f"{label}: [[shift]] number {index + 1} must be a table with gears = "
                                f"[{index + 1}, {index + 2}] (pairs in order)")
        unknown = sorted(set(table) - _SHIFT_KEYS)
        if unknown:
            raise ScheduleError(f"{label}: unknown key(s) {', '.join(unknown)}")
        for key, rows in lines.items():
            value = table.get(key)
            if not isinstance(value, list) or len(value) != len(acceleration):
                raise ScheduleError(f"{label}: {key} must hold one row per acceleration breakpoint "
                                    f"({len(acceleration)})")
            rows.append([_row(row, len(pedal), f"{label}: {key} row {k + 1}") for k, row in enumerate(value)])
    return ThreeParameterSchedule(str(data.get("name", path.stem)), pedal, acceleration,
                                  np.array(lines["upshift_kmh"]) * MS_PER_KMH,
                                  np.array(lines["downshift_kmh"]) * MS_PER_KMH,
                                  str(data.get("description", "")))


def write_three_parameter_schedule(schedule: ThreeParameterSchedule, path: str | Path) -> Path:
    """Write ``schedule`` as TOML (km/h, %, m/s2), values rounded to 1e-9."""
    path = Path(path)
    lines = [
        f"name = {_string(schedule.name)}",
        f"description = {_string(schedule.description)}",
        f"pedal_pct = {_array(schedule.pedal * 100)}",
        f"acceleration_m_s2 = {_array(schedule.acceleration)}",
    ]
    for i in range(schedule.gears - 1):
        lines += ["", "[[shift]]", f"gears = [{i + 1}, {i + 2}]"]
        for key, values in (("upshift_kmh", schedule.upshift[i]), ("downshift_kmh", schedule.downshift[i])):
            rows = ",\n".join(f"    {_array(row / MS_PER_KMH)}" for row in values)
            lines.append(f"{key} = [\n{rows},\n]")
    return write_lines(path, lines)


def _row(value, length: int, label: str) -> list[float]:
    numbers = _numbers(value, label)
    if len(numbers) != length:
        raise ScheduleError(f"{label} has {len(numbers)} values but pedal_pct has {length}")
    return numbers

