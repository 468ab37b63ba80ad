"""Explicit model -> FMI 2.0 or 3.0 Co-Simulation FMU (C sources, model description, binary).

Both versions wrap the same generated model code and the same model core
(``runtime/model_core.c``) in a thin binding (``runtime/fmi2.c``, ``runtime/fmi3.c``). This
module is the one that chooses between the versions: ``fmi2.py`` and ``fmi3.py`` write the
model descriptions (each on the shared parts in ``description.py``, neither importing the
other) and name their binding, headers and binary folder.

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
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import casadi as ca

import orchestrator
from orchestrator.atomic import atomic_write
from orchestrator.export import fmi2, fmi3
from orchestrator.export.description import CORE_C_FILES
from orchestrator.export.modelica import ExplicitModel, Variable

RUNTIME = Path(__file__).parent / "runtime"
DEFAULT_INTERNAL_STEP = 1e-3  # s, RK4 sub-step
CORE_SOURCES = ("model_core.c", "model_core.h")


@dataclass(frozen=True)
class FmiTarget:
    """What differs between the FMI versions of an FMU: binding, headers, binary folder, description."""

    version: str
    binding: str
    headers: tuple[str, ...]
    platform: str
    #: (model, variables, identifier, checksum, qualified name, token) -> modelDescription.xml text
    describe: Callable[..., str]

    @classmethod
    def of(cls, version: str, module: ModuleType) -> FmiTarget:
        return cls(version, module.BINDING, module.HEADERS, module.PLATFORM, module.model_description)

    @property
    def c_files(self) -> tuple[str, ...]:
        return (self.binding, *CORE_C_FILES)


TARGETS = {"2.0": FmiTarget.of("2.0", fmi2), "3.0": FmiTarget.of("3.0", fmi3)}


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
        description = target.describe(model, variables, identifier, checksum, qualified_name, "@GUID@")
        guid = "{" + str(uuid.UUID(hashlib.sha256(description.encode() + c_code).hexdigest()[:32])) + "}"
        (sources / "model.h").write_text(_model_header(model, variables, identifier, guid))
        (sources / "buildDescription.xml").write_text(_build_description(identifier, target))
        (root / "modelDescription.xml").write_text(description.replace("@GUID@", guid))
        binary = root / "binaries" / target.platform / f"{identifier}.so"
        binary.parent.mkdir(parents=True)
        _compile(sources, binary, target)
        with atomic_write(out_path) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as archive:
            for path in sorted(p for p in root.rglob("*") if p.is_file()):
                info = zipfile.ZipInfo(str(path.relative_to(root)), date_time=(1980, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                archive.writestr(info, path.read_bytes())
    return out_path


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
        result = subprocess.run(command, check=False, capture_output=True, text=True)
    except FileNotFoundError:
        raise FmuBuildError("gcc not found: install a C compiler to export FMUs") from None
    if result.returncode != 0:
        raise FmuBuildError(f"compiling {binary.name} failed:\n{result.stderr}")
