"""The Python blocks a system file can name: ``kind = "python", block = "driver"`` etc.

Importing this module registers them with ``orchestrator.system.register_block``.
"""

from __future__ import annotations

from orchestrator.control import Driver, DriverParameters, ShiftController, ShiftControllerParameters
from orchestrator.cycles import CycleSource, load_cycle
from orchestrator.schedules import load_schedule
from orchestrator.system import register_block


def cycle_block(name: str, cycle: str = "ECE-15", lookahead_s: float = 1.0) -> CycleSource:
    """``cycle``: a built-in cycle name or a CSV path."""
    return CycleSource(load_cycle(cycle), lookahead_s, name=name)


def driver_block(name: str, sample_time: float | None = None, **gains: float) -> Driver:
    """``gains``: any field of ``DriverParameters``."""
    return Driver(DriverParameters(**gains), name=name, sample_time=sample_time)


def shift_block(name: str, schedule: str = "default", sample_time: float | None = None,
                **parameters: float) -> ShiftController:
    """``schedule``: a schedule name or TOML path; ``parameters``: ShiftControllerParameters fields."""
    return ShiftController(load_schedule(schedule), ShiftControllerParameters(**parameters), name=name,
                           sample_time=sample_time)


register_block("cycle", cycle_block)
register_block("driver", driver_block)
register_block("shift", shift_block)
