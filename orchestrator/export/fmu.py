"""Explicit model -> FMI 2.0 or 3.0 Co-Simulation FMU (C sources, model description, binary).

Both versions wrap the same generated model code and the same model core
(``runtime/model_core.c``) in a thin binding (``runtime/fmi2.c``, ``runtime/fmi3.c``); this
module writes the FMI 2.0 model description, ``orchestrator.export.fmi3`` the FMI 3.0 one.

The FMU carries its C sources and a ``buildDescription.xml`` so that ``fmpy compile``
or any FMI tool can rebuild it for another platform. Everything written depends only on
the model, so the same sources give the same model description (no timestamps).
"""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca

import orchestrator
from orchestrator.export.modelica import ExplicitModel, Variable
from orchestrator.units import UNITS

RUNTIME = Path(__file__).parent / "runtime"
DEFAULT_INTERNAL_STEP = 1e-3  # s, RK4 sub-step

#: display units offered to tools: unit -> (display unit, factor) with display = factor * value
DISPLAY_UNITS = {"rad/s": ("rpm", 30 / 3.141592653589793), "m/s": ("km/h", 3.6),
                 "kg/s": ("g/s", 1000.0), "W": ("kW", 1e-3), "rad": ("deg", 180 / 3.141592653589793)}
CORE_SOURCES = ("model_core.c", "model_core.h")


@dataclass(frozen=True)
class FmiTarget:
    """What differs between the FMI versions of an FMU: binding, headers, binary folder."""

    version: str
    binding: str
    headers: tuple[str, ...]
    platform: str

    @property
    def c_files(self) -> tuple[str, ...]:
        return (self.binding, "model_core.c", "model_functions.c")


TARGETS = {
    "2.0": FmiTarget("2.0", "fmi2.c", ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"), "linux64"),
    "3.0": FmiTarget("3.0", "fmi3.c", ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
                     "x86_64-linux"),
}


class FmuBuildError(RuntimeError):
    """The FMU could not be built (compiler missing or failing)."""


def source_checksum(package_dir: Path) -> str:
    """SHA-256 over the Modelica package's files, in name order."""
    digest = hashlib.sha256()
    for path in sorted(Path(package_dir).glob("*.mo")) + sorted(Path(package_dir).glob("package.order")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def build_fmu(model: ExplicitModel, out_path: Path, checksum: str, qualified_name: str,
              fmi_version: str = "2.0") -> Path:
    """Write ``out_path`` (an FMI ``fmi_version`` .fmu) for ``model``; return the path."""
    target = TARGETS[fmi_version]
    identifier = model.name
    variables = _layout(model)
    describe = _model_description if fmi_version == "2.0" else _fmi3_description()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        _generate_functions(model, sources)
        headers = Path(__import__("fmpy").__file__).parent / "c-code"
        for name in (target.binding, *CORE_SOURCES):
            shutil.copy(RUNTIME / name, sources / name)
        for header in target.headers:
            shutil.copy(headers / header, sources / header)
        c_code = b"".join((sources / name).read_bytes() for name in (*target.c_files, "model_core.h"))
        description = describe(model, variables, identifier, checksum, qualified_name, "@GUID@")
        guid = "{" + str(uuid.UUID(hashlib.sha256(description.encode() + c_code).hexdigest()[:32])) + "}"
        (sources / "model.h").write_text(_model_header(model, variables, identifier, guid))
        (sources / "buildDescription.xml").write_text(_build_description(identifier, target))
        (root / "modelDescription.xml").write_text(description.replace("@GUID@", guid))
        binary = root / "binaries" / target.platform / f"{identifier}.so"
        binary.parent.mkdir(parents=True)
        _compile(sources, binary, target)
        out_path.parent.mkdir(parents=True, exist_ok=True)
        partial = out_path.with_suffix(".fmu.partial")
        with zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(p for p in root.rglob("*") if p.is_file()):
                info = zipfile.ZipInfo(str(path.relative_to(root)), date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, path.read_bytes())
        partial.replace(out_path)
    return out_path


def _fmi3_description():
    from orchestrator.export.fmi3 import model_description  # it builds on this module's helpers
    return model_description


def _layout(model: ExplicitModel) -> list[Variable]:
    """All variables in value-reference order (see runtime/model_core.h)."""
    step = Variable("internalStepSize", "parameter", "Real", "s",
                    "Largest RK4 sub-step of the internal integrator", DEFAULT_INTERNAL_STEP, 1e-9, None)
    output_names = {v.name for v in model.outputs}
    local_states = [v for v in model.states if v.name not in output_names]
    derivatives = [Variable(f"der({v.name})", "local", "Real", _derivative_unit(_unit_of(model, v.name)),
                            f"Time derivative of {v.name}") for v in model.states]
    return [*model.parameters, step, *model.inputs, *model.outputs, *local_states, *derivatives]


def _unit_of(model: ExplicitModel, name: str) -> str:
    for v in [*model.outputs, *model.states]:
        if v.name == name and v.unit:
            return v.unit
    return ""


def _derivative_unit(unit: str) -> str:
    return {"rad/s": "rad/s2", "m/s": "m/s2", "m": "m/s", "kg": "kg/s", "rpm": "rpm/s", "g": "g/s"}.get(unit, "")


def _generate_functions(model: ExplicitModel, sources: Path) -> None:
    generator = ca.CodeGenerator("model_functions.c", {"with_header": True})
    for function, name in ((model.derivatives, "model_derivatives"), (model.output_function, "model_outputs"),
                           (model.initial_states, "model_initial_states")):
        generator.add(_renamed(function, name))
    generator.generate(str(sources) + "/")


def _renamed(function: ca.Function, name: str) -> ca.Function:
    inputs = [ca.SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())]
    return ca.Function(name, inputs, function.call(inputs))


def _c_number(value: float | None, default: str) -> str:
    if value is None:
        return default
    return repr(float(value)) if abs(value) != float("inf") else ("INFINITY" if value > 0 else "-INFINITY")


def _model_header(model: ExplicitModel, variables: list[Variable], identifier: str, guid: str) -> str:
    index = {v.name: i for i, v in enumerate(variables)}
    n_p = len(model.parameters)
    types = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "Boolean": "TYPE_BOOLEAN"}
    rows = ",\n".join(
        f'    {{"{v.name}", {types[v.type]}, {_c_number(v.start, "0.0")}, '
        f'{_c_number(v.min, "-INFINITY")}, {_c_number(v.max, "INFINITY")}}}'
        for v in variables)
    state_vrs = [index[v.name] for v in model.states]
    groups = [(index[group[0]], len(group)) for group in model.breakpoints]
    return f"""/* Generated by driveline {orchestrator.__version__} for {identifier}; do not edit. */
#ifndef MODEL_H
#define MODEL_H
#include <math.h>

#define MODEL_IDENTIFIER_STRING "{identifier}"
#define INSTANTIATION_TOKEN "{guid}"
#define N_VARIABLES {len(variables)}
#define N_STATES {len(model.states)}
#define VR_INTERNAL_STEP_SIZE {n_p}
#define INPUT_OFFSET {n_p + 1}
#define OUTPUT_OFFSET {n_p + 1 + len(model.inputs)}
#define DERIVATIVE_OFFSET {len(variables) - len(model.states)}
#define N_BREAKPOINT_GROUPS {len(groups)}

typedef enum {{ TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN }} VariableType;
typedef struct {{ const char *name; VariableType type; double start, min, max; }} Variable;

static const Variable VARIABLES[N_VARIABLES] = {{
{rows}
}};
static const int STATE_VR[N_STATES + 1] = {{{", ".join(map(str, state_vrs + [0]))}}};
static const char *const STATE_NAMES[N_STATES + 1] = {{{", ".join([f'"{v.name}"' for v in model.states] + ['""'])}}};
static const int BREAKPOINT_GROUPS[N_BREAKPOINT_GROUPS + 1][2] = {{{", ".join(f"{{{a}, {b}}}" for a, b in groups + [(0, 0)])}}};
#endif
"""


def _build_description(identifier: str, target: FmiTarget) -> str:
    files = "\n".join(f'      <SourceFile name="{name}"/>' for name in target.c_files)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{identifier}">
    <SourceFileSet language="C99">
{files}
    </SourceFileSet>
    <Library name="m"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def _compile(sources: Path, binary: Path, target: FmiTarget) -> None:
    command = ["gcc", "-shared", "-fPIC", "-O2", "-std=c99", "-DFMI2_FUNCTION_PREFIX=", f"-I{sources}",
               *[str(sources / name) for name in target.c_files], "-o", str(binary), "-lm"]
    try:
        result = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError:
        raise FmuBuildError("gcc not found: install a C compiler to export FMUs") from None
    if result.returncode != 0:
        raise FmuBuildError(f"compiling {binary.name} failed:\n{result.stderr}")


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


def _scalar_variable(v: Variable, vr: int, derivative_of: int | None) -> str:
    attributes, details = variable_attributes(v, derivative_of)
    return (f'    <ScalarVariable name={quoteattr(v.name)} valueReference="{vr}" {attributes}'
            f' description={quoteattr(v.description)}>\n      <{v.type} {" ".join(details)}/>\n'
            f'    </ScalarVariable>')


def unit_definitions(variables: list[Variable]) -> str:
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


def _model_description(model: ExplicitModel, variables: list[Variable], identifier: str, checksum: str,
                       qualified_name: str, guid: str) -> str:
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    states = derivative_targets(model)
    body = "\n".join(_scalar_variable(v, vr, index[states[v.name]] if v.name in states else None)
                     for vr, v in enumerate(variables))
    output_unknowns, derivative_unknowns = model_structure(model)

    def unknowns(entries):
        return "".join(f'      <Unknown index="{index[name]}" dependencies="'
                       + " ".join(str(i) for i in sorted(index[n] for n in depends)) + '"/>\n'
                       for name, depends in entries)

    outputs = unknowns(output_unknowns).rstrip("\n")
    derivatives = unknowns(derivative_unknowns)
    derivatives = f"    <Derivatives>\n{derivatives}    </Derivatives>\n" if derivatives else ""
    initial = "\n".join(f'      <Unknown index="{index[v.name]}"/>'
                        for v in variables if v.causality in ("output", "local"))
    source_files = "\n".join(f'      <File name="{name}"/>' for name in TARGETS["2.0"].c_files)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{qualified_name}" guid="{guid}"
  description={quoteattr(model.description)}
  generationTool="{generation_tool()}"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
{source_files}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{unit_definitions(variables)}
  </UnitDefinitions>
{COMMON_ELEMENTS}
  <VendorAnnotations>
    <Tool name="driveline">
      {source_annotation(checksum)}
    </Tool>
  </VendorAnnotations>
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
{derivatives}    <InitialUnknowns>
{initial}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def generation_tool() -> str:
    return f"driveline {orchestrator.__version__} (pymoca {_version('pymoca')}, CasADi {ca.__version__})"


#: log categories and default experiment, the same in FMI 2 and 3
COMMON_ELEMENTS = """  <LogCategories>
    <Category name="logStatusError" description="Errors: bad inputs, parameters or non-finite results"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stepSize="0.01"/>"""


def source_annotation(checksum: str) -> str:
    """The tool annotation that records which Modelica sources the FMU was exported from."""
    return f'<Source package="modelica/Driveline" sha256="{checksum}"/>'


def _version(package: str) -> str:
    from importlib.metadata import version
    return version(package)
