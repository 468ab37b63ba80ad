"""The MathWorks ``sldemo_autotrans`` shift tables as a project shift schedule.

The example gives its shift speeds (mph) over throttle (%) per current gear, with different
throttle breakpoints for the upshift and the downshift table. A ``ShiftSchedule`` has one set
of pedal breakpoints, so both tables are resampled onto the union of the two sets: exact,
because the lines are piecewise linear between their own breakpoints. The sentinels
("never": upshift from 4th at 1 000 000 mph, downshift from 1st at 0 mph) have no line.

``python -m orchestrator.schedules.autotrans`` writes ``data/autotrans_schedule.toml``.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.schedules import ShiftSchedule, write_schedule
from orchestrator.units import MS_PER_MPH

#: the example's tables ship with the vehicle data
DATA_DIR = Path(str(resources.files("orchestrator.vehicles") / "data"))


def schedule_from_tables(upshift_csv: Path = DATA_DIR / "upshift_schedule.csv",
                         downshift_csv: Path = DATA_DIR / "downshift_schedule.csv") -> ShiftSchedule:
    """The example's schedule: lines of gear pairs n, n+1 over the union of both throttle grids."""
    up = _lines(upshift_csv, "upshift_speed_mph")
    down = _lines(downshift_csv, "downshift_speed_mph")
    throttle = np.union1d(up.index, down.index)
    gears = list(up.columns)

    def resampled(table: pd.DataFrame, gear: int) -> np.ndarray:
        return np.interp(throttle, table.index, table[gear]) * MS_PER_MPH

    upshift = [resampled(up, gear) for gear in gears[:-1]]  # from gear n to n + 1
    downshift = [resampled(down, gear) for gear in gears[1:]]  # from gear n + 1 to n
    return ShiftSchedule(
        "autotrans", throttle / 100.0, np.array(upshift), np.array(downshift),
        "MathWorks sldemo_autotrans shift schedule (orchestrator/vehicles/data/upshift_schedule.csv, "
        "downshift_schedule.csv), both tables resampled onto the union of their throttle breakpoints.",
    )


def _lines(path: Path, column: str) -> pd.DataFrame:
    """Speed (mph) over throttle (%, rows) per current gear (columns)."""
    return pd.read_csv(path).pivot(index="throttle_pct", columns="current_gear", values=column).sort_index()


if __name__ == "__main__":
    print(write_schedule(schedule_from_tables(), DATA_DIR / "autotrans_schedule.toml"))
