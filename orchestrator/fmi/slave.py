"""An FMI 2.0 co-simulation FMU as a component, stepped through fmpy.

The model description is read once; names are resolved to value references once; the
hot path calls the FMU's C functions directly with pre-allocated ctypes buffers.
"""

from __future__ import annotations

import ctypes
import difflib
import shutil
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

from orchestrator.component import Component, Port
from orchestrator.fmi.archive import check_archive, extract

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


class FmuError(RuntimeError):
    """An FMU that cannot be used or that failed, with the FMU and what to do named."""


def _unit(variable) -> str:
    if variable.type != "Real":
        return "1"
    unit = variable.unit or (variable.declaredType.unit if variable.declaredType else None)
    return unit or "1"


def _port(variable) -> Port:
    start = variable.start
    if isinstance(start, str):
        start = {"true": 1.0, "false": 0.0}.get(start.lower(), start)
    return Port(variable.name, _unit(variable), variable.description or "", variable.type,
                float(start) if start is not None else 0.0)


class _Buffer:
    """Value references and values of one FMI type, laid out for one ctypes call.

    ``positions`` are the places of these variables among the component's ports; ``whole``
    says they are all of them, in order, so no gather or scatter is needed.
    """

    def __init__(self, variables, positions, kind, n_ports):
        ctype = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int}[kind]
        self.positions = np.asarray(positions, dtype=np.intp)
        self.whole = kind == "Real" and list(positions) == list(range(n_ports))
        self.count = len(variables)
        self.vrs = (ctypes.c_uint * max(self.count, 1))(*[v.valueReference for v in variables])
        self.values = np.zeros(max(self.count, 1), dtype=np.float64 if kind == "Real" else np.int32)
        self.pointer = self.values.ctypes.data_as(ctypes.POINTER(ctype))


class FmuSlave(Component):
    """A co-simulation FMU with named, unit-carrying inputs and outputs.

    ``parameters`` maps the FMU's own parameter names to values, set before
    initialisation. Feedthrough comes from the model description's output dependencies.
    """

    def __init__(self, name: str, path: str | Path, parameters: Mapping[str, float] | None = None,
                 sample_time: float | None = None):
        self.name = name
        self.path = Path(path)
        self.sample_time = sample_time
        check_archive(self.path)
        try:
            description = read_model_description(str(self.path), validate=False)
        except Exception as error:
            raise FmuError(f"{self.path}: cannot read modelDescription.xml: {error}") from None
        if description.coSimulation is None:
            raise FmuError(f"{self.path}: a model-exchange-only FMU; component {name!r} needs a "
                           "co-simulation FMU (export it with co-simulation enabled)")
        if description.fmiVersion != "2.0":
            raise FmuError(f"{self.path}: FMI {description.fmiVersion} is not supported yet; use an FMI 2.0 "
                           "co-simulation FMU")
        self.description = description
        self.variables = {v.name: v for v in description.modelVariables}
        inputs = [v for v in description.modelVariables if v.causality == "input"]
        outputs = [v for v in description.modelVariables if v.causality == "output"]
        self.inputs = tuple(_port(v) for v in inputs)
        self.outputs = tuple(_port(v) for v in outputs)
        input_names = tuple(v.name for v in inputs)
        self.feedthrough = {
            unknown.variable.name: (input_names if unknown.dependencies is None else
                                    tuple(d.name for d in unknown.dependencies if d.causality == "input"))
            for unknown in description.outputs
        }
        self.parameters = self._checked_parameters(parameters or {})
        self._in = self._buffers(inputs)
        self._out = self._buffers(outputs)
        self._y = np.zeros(len(outputs))
        self._fmu: FMU2Slave | None = None
        self._folder: Path | None = None
        self._messages: list[str] = []

    def _checked_parameters(self, parameters: Mapping[str, float]) -> dict[str, float]:
        for key in parameters:
            variable = self.variables.get(key)
            if variable is None:
                close = difflib.get_close_matches(key, list(self.variables), n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise FmuError(f"{self.path}: component {self.name!r} has no variable {key!r}{hint}")
            if variable.causality != "parameter" or variable.variability == "constant":
                raise FmuError(f"{self.path}: {key!r} of component {self.name!r} is a "
                               f"{variable.variability} {variable.causality}, not a settable parameter")
        return dict(parameters)

    @staticmethod
    def _buffers(variables) -> list[tuple[str, _Buffer]]:
        groups = []
        for kind in ("Real", "Integer", "Boolean"):
            picked = [(i, v) for i, v in enumerate(variables) if v.type == kind]
            if picked:
                groups.append((kind, _Buffer([v for _, v in picked], [i for i, _ in picked], kind,
                                             len(variables))))
        return groups

    # -- lifecycle ---------------------------------------------------------------------

    def initialize(self, start_time: float) -> None:
        self._folder = extract(self.path)
        description = self.description
        binary = self._folder / "binaries" / "linux64" / f"{description.coSimulation.modelIdentifier}.so"
        if not binary.exists():
            raise FmuError(f"{self.path}: no binary for linux64 in the FMU; rebuild it from its sources "
                           f"with 'fmpy compile {self.path}'")
        self._fmu = FMU2Slave(guid=description.guid, unzipDirectory=str(self._folder),
                              modelIdentifier=description.coSimulation.modelIdentifier, instanceName=self.name)
        self._callbacks = self._make_callbacks()
        self._checked("instantiate", lambda: self._fmu.instantiate(callbacks=self._callbacks))
        for key, value in self.parameters.items():
            self._set_by_name(key, value)
        self._checked("setupExperiment", lambda: self._fmu.setupExperiment(startTime=start_time))
        self._checked("enterInitializationMode", self._fmu.enterInitializationMode)
        self._checked("exitInitializationMode", self._fmu.exitInitializationMode)
        dll = self._fmu.dll
        self._component = self._fmu.component
        self._do_step = dll.fmi2DoStep
        self._setters = [(getattr(dll, f"fmi2Set{kind}"), buffer) for kind, buffer in self._in]
        self._getters = [(getattr(dll, f"fmi2Get{kind}"), buffer) for kind, buffer in self._out]

    def _make_callbacks(self) -> fmi2CallbackFunctions:
        from fmpy import calloc, free

        def logger(environment, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            self._messages.append(f"[{STATUS[status] if 0 <= status < len(STATUS) else status}] {text}")
            del self._messages[:-20]

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        return callbacks

    def _checked(self, what: str, call) -> None:
        try:
            call()
        except Exception as error:
            raise FmuError(f"component {self.name!r} ({self.path.name}): {what} failed: "
                           f"{self._last_message() or error}") from None

    def _last_message(self) -> str:
        return self._messages[-1] if self._messages else ""

    def _set_by_name(self, name: str, value: float) -> None:
        variable = self.variables[name]
        fmu = self._fmu
        setter = {"Real": lambda: fmu.setReal([variable.valueReference], [float(value)]),
                  "Integer": lambda: fmu.setInteger([variable.valueReference], [int(round(value))]),
                  "Boolean": lambda: fmu.setBoolean([variable.valueReference], [bool(value)])}[variable.type]
        self._checked(f"setting parameter {name} = {value}", setter)

    def terminate(self) -> None:
        fmu, self._fmu = self._fmu, None
        if fmu is not None:
            try:
                fmu.terminate()
            except Exception:
                pass  # already failed; freeing below still releases the instance
            fmu.freeInstance()
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
            self._folder = None

    # -- hot path ----------------------------------------------------------------------

    def set_inputs(self, values: np.ndarray) -> None:
        for function, buffer in self._setters:
            buffer.values[:buffer.count] = values if buffer.whole else values[buffer.positions]
            status = function(self._component, buffer.vrs, buffer.count, buffer.pointer)
            if status > 1:
                self._fail("setting inputs", status)

    def step(self, time: float, step_size: float) -> None:
        status = self._do_step(self._component, time, step_size, 1)
        if status > 1:
            self._fail(f"doStep at t = {time:g} s", status)

    def get_outputs(self) -> np.ndarray:
        y = self._y
        for function, buffer in self._getters:
            status = function(self._component, buffer.vrs, buffer.count, buffer.pointer)
            if status > 1:
                self._fail("getting outputs", status)
            if buffer.whole:
                return buffer.values
            y[buffer.positions] = buffer.values[:buffer.count]
        return y

    def _fail(self, what: str, status: int) -> None:
        raise FmuError(f"component {self.name!r} ({self.path.name}): {what} returned "
                       f"{STATUS[status] if status < len(STATUS) else status}: {self._last_message()}")
