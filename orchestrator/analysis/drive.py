"""Closed-loop runs with a schedule object of either kind and, optionally, another driver.

``run.run_cycle`` takes a schedule by name or file; the design and the wide-open-throttle test
need a designed schedule object or a driver of their own. The car is still wired by
``run.build_car``.
"""

from __future__ import annotations

from dataclasses import dataclass

from orchestrator.analysis.metrics import Metrics
from orchestrator.component import Component
from orchestrator.cycles import DriveCycle
from orchestrator.master import Master
from orchestrator.results import Result
from orchestrator.run import RunConfig, build_car, metrics_of
from orchestrator.schedules import ShiftSchedule
from orchestrator.schedules.three_parameter import ThreeParameterSchedule
from orchestrator.vehicles import VehicleSpec

@dataclass
class Drive:
    """A closed-loop run: signals and the shift controller's events."""

    result: Result
    shift_events: list
    vehicle: VehicleSpec

    @property
    def metrics(self) -> Metrics:
        """Tracking, fuel and shift metrics against the cycle driven."""
        return metrics_of(self.result, self.vehicle)


def drive(vehicle: VehicleSpec, cycle: DriveCycle, schedule: ShiftSchedule | ThreeParameterSchedule,
          config: RunConfig | None = None, driver: Component | None = None,
          duration_s: float | None = None) -> Drive:
    """Drive ``cycle`` (for ``duration_s``, default its duration) with ``schedule`` in closed loop."""
    config = config or RunConfig(vehicle=vehicle.name, cycle=cycle.name)
    system, shift = build_car(config, vehicle, cycle, schedule, driver=driver)
    master = Master(system, step_size=config.step_size, algorithm=config.algorithm, progress=False)
    duration = cycle.duration_s if duration_s is None else duration_s
    stop = round(duration / config.step_size) * config.step_size
    result = master.run(stop, metadata={"run": config.to_dict(), "schedule": schedule.name})
    return Drive(result, list(shift.events), vehicle)
