"""Benchmark: the orchestrator against a minimal hand-written fmpy loop making the same calls.

Both drive the paper's car over the same cycle with the same Python blocks and the same
FMU calls per macro step (set inputs, doStep, get outputs, for each FMU, in the same
order). The baseline calls the FMUs' C functions through fmpy with pre-allocated ctypes
buffers and no master around them, and keeps the same signals per step in a numpy array, so
the ratio shows what the orchestrator adds.
"""

from __future__ import annotations

import ctypes
import time as clock

import numpy as np
from fmpy.fmi2 import FMU2Slave

from orchestrator import progress
from orchestrator.config import RunConfig
from orchestrator.control import Driver, DriverParameters, ShiftController, ShiftControllerParameters
from orchestrator.cycles import CycleSource, load_cycle
from orchestrator.experiment import Experiment, run_experiment
from orchestrator.fmi.archive import extract
from orchestrator.fmi.slave import FmuSlave
from orchestrator.run import build_car, fmu_paths
from orchestrator.schedules import load_schedule
from orchestrator.schedules.design import schedule_for
from orchestrator.vehicles import load_vehicle, plant_parameters


def time_orchestrator(config: RunConfig, stop: float) -> float:
    """Seconds of wall time of the master's run (set-up, loop, teardown) over ``stop`` seconds."""
    vehicle, cycle = load_vehicle(config.vehicle), load_cycle(config.cycle)
    system, _ = build_car(config, vehicle, cycle, schedule_for(vehicle, config.schedule))
    experiment = Experiment(stop_time=stop, step_size=config.step_size, algorithm=config.algorithm, progress=False)
    return run_experiment(system, experiment).metadata["wall_time_s"]


class _RawFmu:
    """The bare fmpy calls of one FMU: instantiate, initialise, raw C functions and buffers."""

    def __init__(self, name: str, path, parameters: dict[str, float]):
        probe = FmuSlave(name, path, parameters)  # only to read names, types and references
        self.folder = extract(probe.path)
        description = probe.description
        self.fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(self.folder),
                             modelIdentifier=description.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        for key, value in parameters.items():
            variable = probe.variables[key]
            {"Real": lambda: self.fmu.setReal([variable.valueReference], [value]),
             "Integer": lambda: self.fmu.setInteger([variable.valueReference], [int(value)]),
             "Boolean": lambda: self.fmu.setBoolean([variable.valueReference], [bool(value)])}[variable.type]()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.c = self.fmu.component
        dll = self.fmu.dll
        self.do_step = dll.fmi2DoStep
        self.set_real, self.set_integer, self.get_real = dll.fmi2SetReal, dll.fmi2SetInteger, dll.fmi2GetReal
        real_in = [v for v in probe.variables.values() if v.causality == "input" and v.type == "Real"]
        int_in = [v for v in probe.variables.values() if v.causality == "input" and v.type == "Integer"]
        outs = [v for v in probe.variables.values() if v.causality == "output"]
        self.real_in_vr = (ctypes.c_uint * max(len(real_in), 1))(*[v.valueReference for v in real_in])
        self.int_in_vr = (ctypes.c_uint * max(len(int_in), 1))(*[v.valueReference for v in int_in])
        self.out_vr = (ctypes.c_uint * len(outs))(*[v.valueReference for v in outs])
        self.real_in = (ctypes.c_double * max(len(real_in), 1))()
        self.int_in = (ctypes.c_int * max(len(int_in), 1))()
        self.out = (ctypes.c_double * len(outs))()
        self.n_real_in, self.n_int_in, self.n_out = len(real_in), len(int_in), len(outs)
        self.names = [v.name for v in outs]

    def close(self):
        import shutil
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.folder, ignore_errors=True)


def time_baseline(config: RunConfig, stop: float) -> float:
    """Seconds of wall time of the hand-written loop over ``stop`` seconds of the cycle."""
    vehicle, cycle, schedule = load_vehicle(config.vehicle), load_cycle(config.cycle), load_schedule(config.schedule)
    parameters = plant_parameters(vehicle)
    paths = fmu_paths(config)
    started = clock.perf_counter()  # like Master.run: set-up, loop and teardown
    engine, gearbox, converter = (_RawFmu(n, paths[n], parameters[n]) for n in ("engine", "vehicle", "converter"))
    source = CycleSource(cycle)
    driver = Driver(DriverParameters(**config.driver))
    shift = ShiftController(schedule, ShiftControllerParameters(**config.shift))
    for block in (source, driver, shift):
        block.initialize(0.0)
    h = config.step_size
    n_steps = round(stop / h)
    # outputs after initialisation
    for fmu in (engine, gearbox, converter):
        fmu.get_real(fmu.c, fmu.out_vr, fmu.n_out, fmu.out)
    e_out, v_out, c_out = engine.out, gearbox.out, converter.out
    driver_in = np.zeros(4)
    # all outputs of every block per step, written through numpy views of the ctypes buffers
    views = [source.get_outputs(), driver.get_outputs(), shift.get_outputs(),
             *(np.frombuffer(fmu.out, count=fmu.n_out) for fmu in (engine, gearbox, converter))]
    edges = np.cumsum([0] + [len(view) for view in views])
    columns = [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]
    record = np.empty((n_steps, edges[-1]))
    for n in range(n_steps):
        t = n * h
        source.step(t, h)
        reference = source.get_outputs()
        driver_in[:3] = reference
        driver_in[3] = v_out[0]
        driver.set_inputs(driver_in)
        driver.step(t, h)
        pedal, brake = driver.get_outputs()
        shift.set_inputs(np.array([v_out[0], pedal]))
        shift.step(t, h)
        gear = shift.get_outputs()[0]
        engine.real_in[0], engine.real_in[1] = pedal, c_out[0]
        engine.set_real(engine.c, engine.real_in_vr, 2, engine.real_in)
        engine.do_step(engine.c, t, h, 1)
        engine.get_real(engine.c, engine.out_vr, engine.n_out, e_out)
        gearbox.int_in[0] = int(gear)
        gearbox.set_integer(gearbox.c, gearbox.int_in_vr, 1, gearbox.int_in)
        gearbox.real_in[0], gearbox.real_in[1], gearbox.real_in[2] = c_out[1], brake, 0.0
        gearbox.set_real(gearbox.c, gearbox.real_in_vr, 3, gearbox.real_in)
        gearbox.do_step(gearbox.c, t, h, 1)
        gearbox.get_real(gearbox.c, gearbox.out_vr, gearbox.n_out, v_out)
        converter.real_in[0], converter.real_in[1] = e_out[0], v_out[3]
        converter.set_real(converter.c, converter.real_in_vr, 2, converter.real_in)
        converter.do_step(converter.c, t, h, 1)
        converter.get_real(converter.c, converter.out_vr, converter.n_out, c_out)
        row = record[n]
        for view, columns_of in zip(views, columns):
            row[columns_of] = view
    for fmu in (engine, gearbox, converter):
        fmu.close()
    return clock.perf_counter() - started


def benchmark(config: RunConfig | None = None, repeats: int = 3) -> dict[str, float]:
    """Best-of-``repeats`` microseconds per macro step for both loops, and their ratio."""
    config = config or RunConfig()
    cycle = load_cycle(config.cycle)
    stop = round(cycle.duration_s / config.step_size) * config.step_size
    n_steps = round(stop / config.step_size)
    progress.stage(f"the orchestrator, {repeats} runs of {cycle.name}")
    orchestrator = min(time_orchestrator(config, stop) for _ in range(repeats))
    progress.stage(f"the hand-written loop, {repeats} runs")
    baseline = min(time_baseline(config, stop) for _ in range(repeats))
    return {
        "cycle": cycle.name,
        "macro_steps": n_steps,
        "orchestrator_us_per_step": orchestrator / n_steps * 1e6,
        "baseline_us_per_step": baseline / n_steps * 1e6,
        "ratio": orchestrator / baseline,
    }
