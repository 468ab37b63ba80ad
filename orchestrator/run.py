"""Assembles the car: vehicle spec + cycle + schedule -> system -> master -> result.

The only place that wires the car's parts together. A run is fully described by a
``RunConfig`` (serialisable); the same config gives the same numbers.

Two ways to drive: closed loop, a driver following a drive cycle (``cycle``), or open loop,
throttle and brake traces played in (``inputs``, a manoeuvre file as in Simulink's
``sldemo_autotrans``). Two plants: the FMUs in co-simulation, or with ``reference`` the
monolithic reference ODE built from the same Modelica sources (orchestrator.analysis.reference).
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
from orchestrator.cycles.manoeuvre import Manoeuvre, ManoeuvreSource, load_manoeuvre
from orchestrator.export import FMU_DIR
from orchestrator.fmi import FmuSlave
from orchestrator.master import Master
from orchestrator.results import Result
from orchestrator.schedules import ShiftSchedule
from orchestrator.schedules.three_parameter import ThreeParameterSchedule, load_any_schedule
from orchestrator.system import System
from orchestrator.vehicles import VehicleSpec, VehicleSpecError, load_vehicle, plant_parameters

PLANT_FMUS = {"engine": "Engine.fmu", "converter": "TorqueConverter.fmu", "vehicle": "Vehicle.fmu"}

#: stepping order of the plant FMUs inside the engine-converter-vehicle cycle: both
#: shafts advance first, then the converter's torques are evaluated at the new speeds
PLANT_ORDER = ("engine", "vehicle", "converter")

PLANT_CONNECTIONS = (
    "converter.impellerTorque -> engine.loadTorque",
    "engine.speed -> converter.impellerSpeed",
    "vehicle.inputSpeed -> converter.turbineSpeed",
    "converter.turbineTorque -> vehicle.inputTorque",
)

CLOSED_LOOP_CONNECTIONS = (
    "cycle.speed -> driver.referenceSpeed",
    "cycle.acceleration -> driver.referenceAcceleration",
    "cycle.speedAhead -> driver.referenceSpeedAhead",
    "vehicle.speed -> driver.vehicleSpeed",
    "vehicle.speed -> shift.vehicleSpeed",
    "driver.pedal -> shift.pedal",
    "driver.pedal -> engine.pedal",
    "shift.gear -> vehicle.gear",
    "driver.brakeForce -> vehicle.brakeForce",
)

OPEN_LOOP_CONNECTIONS = (
    "inputs.pedal -> engine.pedal",
    "inputs.pedal -> shift.pedal",
    "inputs.brakeForce -> vehicle.brakeForce",
    "vehicle.speed -> shift.vehicleSpeed",
    "shift.gear -> vehicle.gear",
)

#: a three-parameter schedule (pedal x acceleration) makes the shift controller read the acceleration
ACCELERATION_CONNECTION = "vehicle.acceleration -> shift.vehicleAcceleration"

CONNECTIONS = CLOSED_LOOP_CONNECTIONS + PLANT_CONNECTIONS
FIXED_INPUTS = {"vehicle.roadSlope": 0.0}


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
    #: manoeuvre file (time_s,throttle_pct,brake) or shipped name: open loop, no cycle or driver
    inputs: str | None = None
    #: the monolithic reference plant (solve_ivp) instead of the FMUs
    reference: bool = False

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass
class RunOutput:
    result: Result
    metrics: Metrics | None  # None for an open-loop run: there is no reference speed
    shift_events: list


def fmu_paths(config: RunConfig) -> dict[str, Path]:
    return {name: Path(config.fmus.get(name, Path(config.fmu_dir) / file)) for name, file in PLANT_FMUS.items()}


Schedule = ShiftSchedule | ThreeParameterSchedule


def build_car(config: RunConfig, vehicle: VehicleSpec, cycle: DriveCycle, schedule: Schedule,
              driver: Driver | None = None) -> tuple[System, ShiftController]:
    """The system of the car driving ``cycle``: Python driver and shift controller, plant FMUs."""
    shift = shift_controller(config, vehicle, schedule)
    controllers = [CycleSource(cycle), driver or Driver(DriverParameters(**config.driver)), shift]
    return _assemble(config, vehicle, controllers, _with_acceleration(CLOSED_LOOP_CONNECTIONS, schedule)), shift


def build_open_loop_car(config: RunConfig, vehicle: VehicleSpec, manoeuvre: Manoeuvre,
                        schedule: Schedule) -> tuple[System, ShiftController]:
    """The system of the car playing ``manoeuvre``: throttle and brake in, shift controller, plant."""
    shift = shift_controller(config, vehicle, schedule)
    inputs = ManoeuvreSource(manoeuvre, float(vehicle.get("body.wheel_radius_m")))
    return _assemble(config, vehicle, [inputs, shift], _with_acceleration(OPEN_LOOP_CONNECTIONS, schedule)), shift


def _with_acceleration(connections: tuple[str, ...], schedule: Schedule) -> tuple[str, ...]:
    return (*connections, ACCELERATION_CONNECTION) if isinstance(schedule, ThreeParameterSchedule) else connections


def shift_controller(config: RunConfig, vehicle: VehicleSpec, schedule: Schedule) -> ShiftController:
    """The shift controller with the vehicle's ``[shift_controller]`` settings, then ``config.shift``.

    ``sample_time_s`` there is the chart's period (``None``: every macro step); the other keys
    are ``ShiftControllerParameters`` fields.
    """
    settings = {key: value for key, value in vehicle.data.get("shift_controller", {}).items() if key != "schedule"}
    sample_time = settings.pop("sample_time_s", None)
    try:
        parameters = ShiftControllerParameters(**{**settings, **config.shift})
    except TypeError as error:
        raise VehicleSpecError(f"{vehicle.path}: [shift_controller]: {error}") from None
    return ShiftController(schedule, parameters, sample_time=sample_time)


def schedule_of(config: RunConfig, vehicle: VehicleSpec) -> Schedule:
    """``config.schedule`` (plain or three-parameter); ``default`` means the vehicle's own
    (``[shift_controller] schedule``) if it names one."""
    own = vehicle.data.get("shift_controller", {}).get("schedule")
    if config.schedule == "default" and own:
        return load_any_schedule(vehicle.path.parent / own)
    return load_any_schedule(config.schedule)


def _assemble(config: RunConfig, vehicle: VehicleSpec, controllers: list, connections: tuple[str, ...]) -> System:
    """Controllers plus the plant (FMUs, or the reference ODE), wired."""
    parameters = plant_parameters(vehicle)
    system = System()
    for component in controllers:
        system.add(component)
    if config.reference:
        from orchestrator.analysis.reference import ReferencePlant

        plant = ReferencePlant.from_modelica({name: Path(PLANT_FMUS[name]).stem for name in PLANT_ORDER},
                                             PLANT_CONNECTIONS, parameters)
        system.add(plant, parameters)
        wired = [plant.outer_connection(c) for c in connections]
        fixed = {plant.outer_signal(name): value for name, value in FIXED_INPUTS.items()}
    else:
        paths = fmu_paths(config)
        for name in PLANT_ORDER:
            system.add(FmuSlave(name, paths[name], parameters[name]), parameters[name])
        wired, fixed = [*connections, *PLANT_CONNECTIONS], FIXED_INPUTS
    for connection in wired:
        system.connect(connection)
    for name, value in fixed.items():
        system.fix(name, value)
    return system


def run_cycle(config: RunConfig) -> RunOutput:
    """Drive the configured cycle (or, with ``config.inputs``, play the manoeuvre open loop).

    Returns the result, its metrics (closed loop only) and the shift events. An open-loop run
    is logged as Simulink logs ``sldemo_autotrans``: see ``orchestrator.analysis.autotrans_log``.
    """
    vehicle = load_vehicle(config.vehicle)
    schedule = schedule_of(config, vehicle)
    if config.inputs is not None:
        return _run_open_loop(config, vehicle, schedule)
    cycle = load_cycle(config.cycle)
    system, shift = build_car(config, vehicle, cycle, schedule)
    stop = round(cycle.duration_s / config.step_size) * config.step_size
    result = _simulate(config, system, stop)
    return RunOutput(result, metrics_of(result, vehicle), list(shift.events))


def _run_open_loop(config: RunConfig, vehicle: VehicleSpec, schedule: Schedule) -> RunOutput:
    from orchestrator.analysis.autotrans_log import chart_period, log_view

    manoeuvre = load_manoeuvre(config.inputs)
    system, shift = build_open_loop_car(config, vehicle, manoeuvre, schedule)
    period = chart_period(shift, config.step_size)
    # one macro step past the end, so that the last chart instant is logged after the chart ran
    stop = (round(manoeuvre.duration_s / period) * period + config.step_size)
    result = _simulate(config, system, stop)
    return RunOutput(log_view(result, period, config.step_size), None, list(shift.events))


def _simulate(config: RunConfig, system: System, stop: float) -> Result:
    """Run the master to ``stop`` (s); the result carries the config, the FMUs' identities and wall time."""
    master = Master(system, step_size=config.step_size, algorithm=config.algorithm)
    plant = system.components.get("plant")
    fmus = {} if config.reference else {name: _identity(system.components[name]) for name in PLANT_FMUS}
    started = clock.perf_counter()
    result = master.run(stop, metadata={"run": config.to_dict(), "fmus": fmus})
    result.metadata["wall_time_s"] = clock.perf_counter() - started
    return plant.unprefixed(result) if plant is not None else result


def metrics_of(result: Result, vehicle: VehicleSpec) -> Metrics:
    s = result.signals
    return compute_metrics(
        s["time"].to_numpy(), s["vehicle.speed"].to_numpy(), s["cycle.speed"].to_numpy(),
        s["shift.gear"].to_numpy(), fuel_kg=float(s["engine.fuelMass"].iloc[-1]),
        fuel_density_kg_per_l=vehicle.fuel_density_kg_per_l,
    )


def _identity(fmu: FmuSlave) -> dict[str, str]:
    """What says which FMU ran: file, checksum, FMI version, GUID, generating tool."""
    description = fmu.description
    return {
        "path": str(fmu.path),
        "sha256": hashlib.sha256(fmu.path.read_bytes()).hexdigest(),
        "fmi_version": description.fmiVersion,
        "guid": description.guid,
        "generation_tool": description.generationTool or "",
    }
