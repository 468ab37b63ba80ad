"""Explicit model -> FMI 2.0 Co-Simulation FMU (C sources, model description, binary).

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
from pathlib import Path
from xml.sax.saxutils import quoteattr

import casadi as ca

import orchestrator
from orchestrator.export.modelica import ExplicitModel, Variable

RUNTIME = Path(__file__).parent / "runtime"
DEFAULT_INTERNAL_STEP = 1e-3  # s, RK4 sub-step

#: SI base-unit exponents of the units used by the models (FMI 2.0 BaseUnit)
BASE_UNITS = {
    "1": {}, "rad": {"rad": 1}, "s": {"s": 1}, "m": {"m": 1}, "m2": {"m": 2}, "kg": {"kg": 1},
    "rad/s": {"rad": 1, "s": -1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "W": {"kg": 1, "m": 2, "s": -3}, "kg/s": {"kg": 1, "s": -1}, "kg.m2": {"kg": 1, "m": 2},
    "kg/m3": {"kg": 1, "m": -3}, "s/rad": {"s": 1, "rad": -1}, "N.s/m": {"kg": 1, "s": -1},
    "N.s2/m2": {"kg": 1, "m": -1},
}
#: display units offered to tools: unit -> (display unit, factor) with display = factor * value
DISPLAY_UNITS = {"rad/s": ("rpm", 30 / 3.141592653589793), "m/s": ("km/h", 3.6),
                 "kg/s": ("g/s", 1000.0), "W": ("kW", 1e-3), "rad": ("deg", 180 / 3.141592653589793)}
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


class FmuBuildError(RuntimeError):
    """The FMU could not be built (compiler missing or failing)."""


def source_checksum(package_dir: Path) -> str:
    """SHA-256 over the Modelica package's files, in name order."""
    digest = hashlib.sha256()
    for path in sorted(Path(package_dir).glob("*.mo")) + sorted(Path(package_dir).glob("package.order")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def build_fmu(model: ExplicitModel, out_path: Path, checksum: str, qualified_name: str) -> Path:
    """Write ``out_path`` (an .fmu) for ``model``; return the path."""
    identifier = model.name
    variables = _layout(model)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        sources = root / "sources"
        sources.mkdir()
        _generate_functions(model, sources)
        shutil.copy(RUNTIME / "fmi2.c", sources / "fmi2.c")
        headers = Path(__import__("fmpy").__file__).parent / "c-code"
        for header in FMI_HEADERS:
            shutil.copy(headers / header, sources / header)
        c_code = (sources / "model_functions.c").read_bytes() + (sources / "fmi2.c").read_bytes()
        description = _model_description(model, variables, identifier, checksum, qualified_name, "@GUID@")
        guid = "{" + str(uuid.UUID(hashlib.sha256(description.encode() + c_code).hexdigest()[:32])) + "}"
        (sources / "model.h").write_text(_model_header(model, variables, identifier, guid))
        (sources / "buildDescription.xml").write_text(_build_description(identifier))
        (root / "modelDescription.xml").write_text(description.replace("@GUID@", guid))
        binary = root / "binaries" / "linux64" / f"{identifier}.so"
        binary.parent.mkdir(parents=True)
        _compile(sources, binary)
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


def _layout(model: ExplicitModel) -> list[Variable]:
    """All variables in value-reference order (see runtime/fmi2.c)."""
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
    return {"rad/s": "rad/s2", "m/s": "m/s2", "m": "m/s", "kg": "kg/s"}.get(unit, "")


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
    state_vrs = [index[model.state_outputs.get(v.name, v.name)] for v in model.states]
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


def _build_description(identifier: str) -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiBuildDescription fmiVersion="3.0">
  <BuildConfiguration modelIdentifier="{identifier}">
    <SourceFileSet language="C99">
      <SourceFile name="fmi2.c"/>
      <SourceFile name="model_functions.c"/>
    </SourceFileSet>
    <Library name="m"/>
  </BuildConfiguration>
</fmiBuildDescription>
"""


def _compile(sources: Path, binary: Path) -> None:
    command = ["gcc", "-shared", "-fPIC", "-O2", "-std=c99", "-DFMI2_FUNCTION_PREFIX=",
               f"-I{sources}", str(sources / "fmi2.c"), str(sources / "model_functions.c"),
               "-o", str(binary), "-lm"]
    try:
        result = subprocess.run(command, capture_output=True, text=True)
    except FileNotFoundError:
        raise FmuBuildError("gcc not found: install a C compiler to export FMUs") from None
    if result.returncode != 0:
        raise FmuBuildError(f"compiling {binary.name} failed:\n{result.stderr}")


def _scalar_variable(v: Variable, vr: int) -> str:
    if v.causality == "parameter":
        attributes = 'causality="parameter" variability="fixed" initial="exact"'
    elif v.causality == "input":
        variability = "continuous" if v.type == "Real" else "discrete"
        attributes = f'causality="input" variability="{variability}"'
    else:
        attributes = f'causality="{v.causality}" variability="continuous" initial="calculated"'
    element = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}[v.type]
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
    if v.name.startswith("der("):
        details.append(f'derivative="@DER_{v.name[4:-1]}@"')
    return (f'    <ScalarVariable name={quoteattr(v.name)} valueReference="{vr}" {attributes}'
            f' description={quoteattr(v.description)}>\n      <{element} {" ".join(details)}/>\n'
            f'    </ScalarVariable>')


def _unit_definitions(variables: list[Variable]) -> str:
    units = sorted({v.unit for v in variables if v.type == "Real" and v.unit})
    lines = []
    for unit in units:
        base = BASE_UNITS.get(unit)
        base_xml = "" if not base else "<BaseUnit " + " ".join(f'{k}="{e}"' for k, e in base.items()) + "/>"
        display = ""
        if unit in DISPLAY_UNITS:
            name, factor = DISPLAY_UNITS[unit]
            display = f'<DisplayUnit name="{name}" factor="{factor!r}"/>'
        lines.append(f"    <Unit name={quoteattr(unit)}>{base_xml}{display}</Unit>")
    return "\n".join(lines)


def _model_description(model: ExplicitModel, variables: list[Variable], identifier: str, checksum: str,
                       qualified_name: str, guid: str) -> str:
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    body = "\n".join(_scalar_variable(v, vr) for vr, v in enumerate(variables))
    for state in model.states:
        body = body.replace(f"@DER_{state.name}@", str(index[model.state_outputs.get(state.name, state.name)]))

    def state_index(name):
        return index[model.state_outputs.get(name, name)]

    outputs = "\n".join(
        f'      <Unknown index="{index[v.name]}" dependencies="'
        + " ".join(str(i) for i in sorted([index[n] for n in model.output_dependencies[v.name]]
                                           + [state_index(n) for n in model.output_state_dependencies[v.name]]))
        + '"/>' for v in model.outputs)
    derivatives = "".join(
        f'      <Unknown index="{index[f"der({s.name})"]}" dependencies="'
        + " ".join(str(i) for i in sorted([index[n] for n in inputs] + [state_index(n) for n in states]))
        + '"/>\n' for s, (inputs, states) in zip(model.states, model.derivative_dependencies))
    derivatives = f"    <Derivatives>\n{derivatives}    </Derivatives>\n" if derivatives else ""
    initial = "\n".join(f'      <Unknown index="{index[v.name]}"/>'
                        for v in variables if v.causality in ("output", "local"))
    versions = f"pymoca {_version('pymoca')}, CasADi {ca.__version__}"
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{qualified_name}" guid="{guid}"
  description={quoteattr(model.description)}
  generationTool="driveline {orchestrator.__version__} ({versions})"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
      <File name="fmi2.c"/>
      <File name="model_functions.c"/>
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{_unit_definitions(variables)}
  </UnitDefinitions>
  <LogCategories>
    <Category name="logStatusError" description="Errors: bad inputs, parameters or non-finite results"/>
  </LogCategories>
  <DefaultExperiment startTime="0" stepSize="0.01"/>
  <VendorAnnotations>
    <Tool name="driveline">
      <Source package="modelica/Driveline" sha256="{checksum}"/>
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


def _version(package: str) -> str:
    from importlib.metadata import version
    return version(package)
