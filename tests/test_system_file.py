"""A system file describing the car runs the same drive as the car built in code."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import orchestrator.blocks  # noqa: F401  (registers cycle, driver, shift)
from orchestrator.fmi import FmuSlave
from orchestrator.master import Master
from orchestrator.run import RunConfig, run_cycle
from orchestrator.system import System

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "paper_car.toml"


def test_the_example_system_file_drives_like_run_cycle():
    system = System.from_toml(EXAMPLE, fmu_factory=FmuSlave)
    from_file = Master(system).run(195.0).signals
    in_code = run_cycle(RunConfig(cycle="ECE-15")).result.signals
    for name in ("vehicle.speed", "engine.fuelMass", "shift.gear", "driver.pedal"):
        np.testing.assert_array_equal(from_file[name].to_numpy(), in_code[name].to_numpy())
