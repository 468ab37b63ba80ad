"""What the FMI 2.0 and FMI 3.0 model descriptions of an explicit model share.

Both versions describe the same variables with the same value references, units, display
units, causality, variability, initial, start, min and max, the same structural
dependencies, log categories, default experiment and source annotation; only the XML around
them differs (``fmi2.py``, ``fmi3.py``). Neither version module imports the other: both build
on this one, and ``fmu.py`` chooses between them.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import casadi as ca

import orchestrator
from orchestrator.export.modelica import ExplicitModel, Variable
from orchestrator.units import G_PER_KG, KMH_PER_MS, RPM_PER_RAD_S, UNITS

#: display units offered to tools: unit -> (display unit, factor) with display = factor * value
DISPLAY_UNITS = {"rad/s": ("rpm", RPM_PER_RAD_S), "m/s": ("km/h", KMH_PER_MS),
                 "kg/s": ("g/s", G_PER_KG), "W": ("kW", 1e-3), "rad": ("deg", 180 / math.pi)}
#: C files of every FMU besides its FMI binding (runtime/model_core.c and the generated model code)
CORE_C_FILES = ("model_core.c", "model_functions.c")

#: log categories and default experiment, the same in FMI 2 and 3
COMMON_ELEMENTS = """  <LogCategories>
    <Category name="logStatusError" description="Errors: bad inputs, parameters or non-finite results"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stepSize="0.01"/>"""


def variable_attributes(v: Variable, derivative_of: int | None) -> tuple[str, list[str]]:
    """Causality, variability and initial of ``v``; and its unit, start, min, max and derivative.

    ``derivative_of`` is the number (FMI 2 index, FMI 3 value reference) of the state
    ``v`` is the derivative of.
    """
    if v.causality == "parameter":
        attributes = 'causality="parameter" variability="fixed" initial="exact"'
    elif v.causality == "input":
        variability = "continuous" if v.type == "Real" else "discrete"
        attributes = f'causality="input" variability="{variability}"'
    else:
        attributes = f'causality="{v.causality}" variability="continuous" initial="calculated"'
    details = []
    if v.type == "Real" and v.unit:
        details.append(f"unit={quoteattr(v.unit)}")
        if v.unit in DISPLAY_UNITS:
            details.append(f'displayUnit="{DISPLAY_UNITS[v.unit][0]}"')
    if v.causality in ("parameter", "input"):
        start = v.start or 0.0
        text = ("true" if start else "false") if v.type == "Boolean" else (
            str(int(start)) if v.type == "Integer" else repr(float(start)))
        details.append(f'start="{text}"')
    if v.type != "Boolean":
        for bound in ("min", "max"):
            value = getattr(v, bound)
            if value is not None:
                details.append(f'{bound}="{int(value) if v.type == "Integer" else repr(float(value))}"')
    if derivative_of is not None:
        details.append(f'derivative="{derivative_of}"')
    return attributes, details


def model_structure(model: ExplicitModel) -> tuple[list[tuple[str, list[str]]], list[tuple[str, list[str]]]]:
    """Each output and each state derivative with the variables (inputs, states) it depends on.

    A state is held by the output of its name or, if it is no output, by a local variable.
    """
    outputs = [(v.name, [*model.output_dependencies[v.name], *model.output_state_dependencies[v.name]])
               for v in model.outputs]
    derivatives = [(f"der({s.name})", [*inputs, *states])
                   for s, (inputs, states) in zip(model.states, model.derivative_dependencies)]
    return outputs, derivatives


def derivative_targets(model: ExplicitModel) -> dict[str, str]:
    """Derivative variable name -> name of the variable holding its state."""
    return {f"der({s.name})": s.name for s in model.states}


def unit_definitions(variables: list[Variable]) -> str:
    """The ``<Unit>`` elements of the Real variables' units, with base units and display units."""
    units = sorted({v.unit for v in variables if v.type == "Real" and v.unit})
    lines = []
    for unit in units:
        base_xml = _base_unit(unit)
        display = ""
        if unit in DISPLAY_UNITS:
            name, factor = DISPLAY_UNITS[unit]
            display = f'<DisplayUnit name="{name}" factor="{factor!r}"/>'
        lines.append(f"    <Unit name={quoteattr(unit)}>{base_xml}{display}</Unit>")
    return "\n".join(lines)


def _base_unit(name: str) -> str:
    """``<BaseUnit>`` of a unit in ``UNITS``: its exponents, and factor and offset where not 1 and 0."""
    unit = UNITS.get(name)
    if unit is None or (not unit.exponents and unit.is_si()):
        return ""
    attributes = [f'{k}="{e}"' for k, e in unit.exponents.items()]
    attributes += [f'{k}="{v!r}"' for k, v, default in (("factor", unit.factor, 1.0), ("offset", unit.offset, 0.0))
                   if v != default]
    return "<BaseUnit " + " ".join(attributes) + "/>"


def generation_tool() -> str:
    return f"driveline {orchestrator.__version__} (pymoca {_version('pymoca')}, CasADi {ca.__version__})"


def source_annotation(checksum: str) -> str:
    """The tool annotation that records which Modelica sources the FMU was exported from."""
    return f'<Source package="modelica/Driveline" sha256="{checksum}"/>'


def _version(package: str) -> str:
    from importlib.metadata import version
    return version(package)
