"""Assembles the car: vehicle spec + cycle + schedule -> system -> master -> result.

The only place that wires the car's parts together. A run is fully described by a
``RunConfig`` (serialisable); the same config gives the same numbers.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time as clock
from dataclasses import dataclass, field
from pathlib import Path

from orchestrator.analysis.metrics import Metrics, compute_metrics
from orchestrator.control import Driver, DriverParameters, ShiftController, ShiftControllerParameters
from orchestrator.cycles import CycleSource, DriveCycle, load_cycle
from orchestrator.export import FMU_DIR
from orchestrator.fmi import FmuSlave
from orchestrator.master import Master
from orchestrator.results import Result
from orchestrator.schedules import ShiftSchedule, load_schedule
from orchestrator.system import System
from orchestrator.vehicles import VehicleSpec, load_vehicle, plant_parameters

PLANT_FMUS = {"engine": "Engine.fmu", "converter": "TorqueConverter.fmu", "vehicle": "Vehicle.fmu"}

CONNECTIONS = (
    "cycle.speed -> driver.referenceSpeed",
    "cycle.acceleration -> driver.referenceAcceleration",
    "cycle.speedAhead -> driver.referenceSpeedAhead",
    "vehicle.speed -> driver.vehicleSpeed",
    "vehicle.speed -> shift.vehicleSpeed",
    "driver.pedal -> shift.pedal",
    "driver.pedal -> engine.pedal",
    "converter.impellerTorque -> engine.loadTorque",
    "engine.speed -> converter.impellerSpeed",
    "vehicle.inputSpeed -> converter.turbineSpeed",
    "shift.gear -> vehicle.gear",
    "converter.turbineTorque -> vehicle.inputTorque",
    "driver.brakeForce -> vehicle.brakeForce",
)


@dataclass(frozen=True)
class RunConfig:
    """Everything a drive-cycle run depends on."""

    vehicle: str = "paper"
    cycle: str = "ECE-15"
    schedule: str = "default"
    step_size: float = 0.01  # s, macro step
    algorithm: str = "gauss-seidel"
    fmu_dir: str = str(FMU_DIR)
    #: component name -> FMU path replacing ours
    fmus: dict[str, str] = field(default_factory=dict)
    driver: dict[str, float] = field(default_factory=dict)  # DriverParameters overrides
    shift: dict[str, float] = field(default_factory=dict)  # ShiftControllerParameters overrides

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class RunOutput:
    result: Result
    metrics: Metrics
    shift_events: list


def fmu_paths(config: RunConfig) -> dict[str, Path]:
    return {name: Path(config.fmus.get(name, Path(config.fmu_dir) / file)) for name, file in PLANT_FMUS.items()}


def build_car(config: RunConfig, vehicle: VehicleSpec, cycle: DriveCycle, schedule: ShiftSchedule,
              driver: Driver | None = None) -> tuple[System, ShiftController]:
    """The system of the car driving ``cycle``: Python driver and shift controller, plant FMUs."""
    parameters = plant_parameters(vehicle)
    paths = fmu_paths(config)
    shift = ShiftController(schedule, ShiftControllerParameters(**config.shift))
    system = System()
    system.add(CycleSource(cycle))
    system.add(driver or Driver(DriverParameters(**config.driver)))
    system.add(shift)
    # declaration order = stepping order inside the engine-converter-vehicle cycle: both
    # shafts advance first, then the converter's torques are evaluated at the new speeds
    for name in ("engine", "vehicle", "converter"):
        system.add(FmuSlave(name, paths[name], parameters[name]), parameters[name])
    for connection in CONNECTIONS:
        system.connect(connection)
    system.fix("vehicle.roadSlope", 0.0)
    return system, shift


def run_cycle(config: RunConfig) -> RunOutput:
    """Drive the configured cycle; return the result, its metrics and the shift events."""
    vehicle = load_vehicle(config.vehicle)
    cycle = load_cycle(config.cycle)
    schedule = load_schedule(config.schedule)
    system, shift = build_car(config, vehicle, cycle, schedule)
    master = Master(system, step_size=config.step_size, algorithm=config.algorithm)
    started = clock.perf_counter()
    stop = round(cycle.duration_s / config.step_size) * config.step_size
    result = master.run(stop, metadata={
        "run": config.to_dict(),
        "fmu_sha256": {name: _sha256(path) for name, path in fmu_paths(config).items()},
    })
    wall_time = clock.perf_counter() - started
    result.metadata["wall_time_s"] = wall_time
    metrics = metrics_of(result, vehicle)
    return RunOutput(result, metrics, list(shift.events))


def metrics_of(result: Result, vehicle: VehicleSpec) -> Metrics:
    s = result.signals
    return compute_metrics(
        s["time"].to_numpy(), s["vehicle.speed"].to_numpy(), s["cycle.speed"].to_numpy(),
        s["shift.gear"].to_numpy(), fuel_kg=float(s["engine.fuelMass"].iloc[-1]),
        fuel_density_kg_per_l=vehicle.fuel_density_kg_per_l,
    )


def _sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()
