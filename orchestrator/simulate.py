"""Run one co-simulation FMU, or an SSP system of FMUs, on its own, with inputs from a CSV.

Like ``fmpy simulate``: the inputs are sampled at the start of each macro step and held
over it (Real columns interpolated linearly, Integer and Boolean ones held from the last
row at or before that time; outside the table its first and last rows hold); inputs
without a column keep their start values. The result has every output: an FMU's by its
variable names, an SSP's as ``component.output``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.component import Port, PythonBlock
from orchestrator.experiment import Experiment, run_experiment
from orchestrator.fmi import FmuSlave
from orchestrator.names import did_you_mean
from orchestrator.results import Result
from orchestrator.ssp import SspSystem, read_ssp
from orchestrator.system import Signal, System

TIME_COLUMNS = ("time", "time_s")
INPUTS = "inputs"  # the name of the block that plays the CSV
DEFAULT_STOP = 1.0  # s, FMPy's default too
DEFAULT_STEPS = 500  # macro steps when neither the FMU nor the user gives a step size


class InputTable(PythonBlock):
    """Outputs the table's values at the start of each step: Real linear, Integer/Boolean held."""

    inputs = ()
    feedthrough: dict[str, tuple[str, ...]] = {}

    def __init__(self, time: np.ndarray, columns: dict[str, np.ndarray], ports: dict[str, Port],
                 name: str = INPUTS):
        self.outputs = tuple(Port(c, ports[c].unit, ports[c].description, ports[c].kind, float(v[0]))
                             for c, v in columns.items())
        super().__init__(name)
        self.time = time
        self.columns = list(columns.values())
        self.linear = [ports[c].kind == "Real" for c in columns]

    def initialize(self, start_time: float) -> None:
        self._sample(start_time)

    def step(self, time: float, step_size: float) -> None:
        self._sample(time)

    def _sample(self, t: float) -> None:
        held = max(int(np.searchsorted(self.time, t, side="right")) - 1, 0)
        for i, (values, linear) in enumerate(zip(self.columns, self.linear)):
            self.y[i] = np.interp(t, self.time, values) if linear else values[held]


def read_inputs(path: str | Path, ports: dict[str, Port]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The time column and one column per input of a CSV; ``ports`` are the inputs that may appear."""
    path = Path(path)
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: cannot read the input CSV: {error}") from None
    if table.empty or table.columns[0].strip() not in TIME_COLUMNS:
        raise ValueError(f"{path}: the first column must be 'time' or 'time_s' (s), not "
                         f"{table.columns[0] if len(table.columns) else 'missing'!r}")
    table.columns = [c.strip() for c in table.columns]
    for name in table.columns[1:]:
        if name not in ports:
            raise ValueError(f"{path}: column {name!r} is no input" + did_you_mean(name, ports, "the inputs"))
    for name in table.columns:
        values = pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ValueError(f"{path}: line {bad[0] + 2}, column {name!r}: {table[name].iloc[bad[0]]!r} is not "
                             "a finite number")
        table[name] = values
    time = table[table.columns[0]].to_numpy()
    if np.any(np.diff(time) <= 0):
        line = int(np.flatnonzero(np.diff(time) <= 0)[0]) + 3
        raise ValueError(f"{path}: line {line}: time must increase strictly")
    return time, {name: table[name].to_numpy() for name in table.columns[1:]}


def simulate(path: str | Path, inputs: str | Path | None = None, stop_time: float | None = None,
             step_size: float | None = None) -> Result:
    """Simulate an FMU (``.fmu``) or an SSP system (``.ssp``/``.ssd``) from its default experiment on.

    ``stop_time`` defaults to the default experiment's, then the last input time, then 1 s;
    ``step_size`` to the FMU's default step (for an SSP the smallest of its FMUs'), then 1/500 of
    the run. Raises ``SimulationError`` with the partial result if a component fails.
    """
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        with read_ssp(path) as ssp:
            return _run(path, *_ssp_system(ssp, inputs), inputs, stop_time, step_size)
    return _run(path, *_fmu_system(path, inputs), inputs, stop_time, step_size)


def _run(path: Path, system: System, start: float, stop: float | None, step: float | None,
         inputs: str | Path | None, stop_time: float | None, step_size: float | None) -> Result:
    table = system.components.get(INPUTS)
    stop = stop_time if stop_time is not None else stop or (table.time[-1] if table else DEFAULT_STOP)
    step = step_size if step_size is not None else step or (stop - start) / DEFAULT_STEPS
    driven = system.drivers()
    for name, component in system.components.items():
        for port in component.input_names():
            if Signal(name, port) not in driven and Signal(name, port) not in system.fixed:
                system.fix(f"{name}.{port}")  # held at its start value
    record = [f"{n}.{p}" for n, c in system.components.items() if n != INPUTS for p in c.output_names()]
    experiment = Experiment(stop_time=stop, start_time=start, step_size=step, record=record)
    return run_experiment(system, experiment, {"simulated": str(path), "inputs": None if inputs is None else str(inputs)})


def _fmu_system(path: Path, inputs: str | Path | None):
    fmu = FmuSlave(path.stem, path)
    fmu.prefixed = False  # its outputs go by their variable names
    system = System([fmu])
    if inputs is not None:
        time, columns = read_inputs(inputs, {p.name: p for p in fmu.inputs})
        system.add(InputTable(time, columns, {p.name: p for p in fmu.inputs}))
        for column in columns:
            system.connect(f"{INPUTS}.{column}", f"{fmu.name}.{column}")
    experiment = fmu.description.defaultExperiment
    start, stop, step = ((experiment.startTime, experiment.stopTime, experiment.stepSize) if experiment
                         else (None, None, None))
    return system, float(start or 0.0), _number(stop), _number(step)


def _ssp_system(ssp: SspSystem, inputs: str | Path | None):
    blocks, connections = [], []
    if inputs is not None:
        probe = ssp.build()  # the FMU ports behind the open connectors, for their kinds and units
        ports = {c: probe.port(targets[0]) for c, targets in ssp.inputs.items()}
        time, columns = read_inputs(inputs, ports)
        blocks = [InputTable(time, columns, ports)]
        connections = [f"{INPUTS}.{column} -> {ssp.name}.{column}" for column in columns]
    system = ssp.build(blocks, connections)
    steps = [_number(c.description.defaultExperiment.stepSize) for c in system.components.values()
             if isinstance(c, FmuSlave) and c.description.defaultExperiment]
    return system, ssp.start_time, ssp.stop_time, min((s for s in steps if s), default=None)


def _number(text) -> float | None:
    return None if text in (None, "") else float(text)
