"""The exporter's Modelica front end: type aliases, package constants, module structure.

pymoca 0.12 loses the array dimensions and the input/output prefix of components declared
with a type alias; ``load_explicit_model`` expands the aliases before flattening
(docs/export.md, "What pymoca 0.12 accepts"). These tests use a small package of their own.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

pytest.importorskip("pymoca")

from orchestrator.export.modelica import load_explicit_model

EXPORT_DIR = Path(__file__).resolve().parents[1] / "orchestrator" / "export"

PACKAGE = {
    "package.mo": 'within;\npackage P "probe"\nend P;\n',
    "Types.mo": '''within P;
package Types "types"
  type AngularVelocity = Real(final quantity = "AngularVelocity", final unit = "rad/s");
  type Torque = Real(final quantity = "Torque", final unit = "N.m");
  type Inertia = Real(final quantity = "MomentOfInertia", final unit = "kg.m2");
  type Length = Real(final quantity = "Length", final unit = "m");
  type Radius = Length;
end Types;
''',
    "Units.mo": '''within P;
package Units "factors"
  constant Real rpm(final unit = "rad/s") = 0.10471975511965977 "One rpm in rad/s";
end Units;
''',
    "Shaft.mo": '''within P;
model Shaft "a shaft"
  constant Real radPerSecondPerRpm = Units.rpm "for equations";
  parameter Types.Inertia J(min = 1e-6) = 0.5 "Inertia";
  parameter Types.AngularVelocity grid[3](each min = 0) = {1, 2, 3} "A grid";
  parameter Types.Radius r = 0.3 "Radius";
  parameter Types.AngularVelocity idle = 800*Units.rpm "Idle speed";
  parameter Real gain(unit = "s/rad") = 0.01/Units.rpm "Gain per rad/s";
  input Types.Torque load(start = 0) "Load torque";
  output Types.AngularVelocity w(start = 1, fixed = true) "Speed";
  output Types.Length x "Speed times radius";
equation
  J*der(w) = -load + grid[3]*radPerSecondPerRpm*gain*idle;
  x = w*r;
end Shaft;
''',
}


@pytest.fixture(scope="module")
def shaft(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pkg") / "P"
    folder.mkdir()
    for name, text in PACKAGE.items():
        (folder / name).write_text(text)
    return load_explicit_model(str(folder), "Shaft")


def test_type_aliases_keep_array_dimensions_units_bounds_and_descriptions(shaft):
    parameters = {v.name: v for v in shaft.parameters}
    assert [f"grid[{i}]" in parameters for i in (1, 2, 3)] == [True] * 3
    assert {parameters[f"grid[{i}]"].unit for i in (1, 2, 3)} == {"rad/s"}
    assert [parameters[f"grid[{i}]"].min for i in (1, 2, 3)] == [0.0] * 3
    assert (parameters["J"].unit, parameters["J"].min, parameters["J"].description) == ("kg.m2", 1e-6, "Inertia")
    assert parameters["r"].unit == "m"  # alias of an alias


def test_type_aliases_keep_input_and_output_causality(shaft):
    assert [(v.name, v.unit, v.description) for v in shaft.inputs] == [("load", "N.m", "Load torque")]
    assert [(v.name, v.unit) for v in shaft.outputs] == [("w", "rad/s"), ("x", "m")]


def test_package_constants_fold_bit_identically_to_python(shaft):
    parameters = {v.name: v for v in shaft.parameters}
    assert parameters["idle"].start == 800 * (math.pi / 30)
    assert parameters["gain"].start == 0.01 / (math.pi / 30)


def test_fmi_version_modules_do_not_import_each_other():
    def imported(module: str) -> set[str]:
        tree = ast.parse((EXPORT_DIR / f"{module}.py").read_text())
        names = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                names.add(node.module)
                names.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
        return names

    for module, other in (("fmi2", "fmi3"), ("fmi3", "fmi2"), ("description", "fmi2"), ("description", "fmi3"),
                          ("description", "fmu"), ("fmi2", "fmu"), ("fmi3", "fmu")):
        assert f"orchestrator.export.{other}" not in imported(module), f"{module}.py imports {other}.py"
