"""Mapping another tool's FMU onto our roles: renaming, unit conversion, and every refusal.

Hand values: 1 rpm = 2 pi / 60 rad/s; 1 % = 0.01; 1 lbf ft = 0.45359237 kg x 9.80665 m/s2 x
0.3048 m = 1.3558179483314004 N m; 1 g = 1e-3 kg; 1 kW = 1e3 W. The mapped FMU is compared
with the same FMU driven directly through FmuSlave, in its own units.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import numpy as np
import pytest

import orchestrator.blocks  # noqa: F401  (registers cycle, driver, shift)
from orchestrator.fmi import FmuSlave
from orchestrator.fmi.mapping import MappedFmu, MappingError, MappingWarning, mapped_fmu
from orchestrator.system import System, SystemDescriptionError
from orchestrator.units import UNITS, UnitError, conversion

ROOT = Path(__file__).resolve().parents[1]
SIMPLE = ROOT / "fmus" / "swap" / "SimpleEngine.fmu"
SIMPLE3 = ROOT / "fmus" / "fmi3" / "swap" / "SimpleEngine.fmu"
ENGINE = ROOT / "fmus" / "Engine.fmu"
RPM = 2 * math.pi / 60
LBF_FT = 0.45359237 * 9.80665 * 0.3048
ROLES = {"speed": "engineSpeed", "pedal": "throttlePosition", "loadTorque": "T_load", "brakeTorque": "torque",
         "brakePower": "P_brake", "fuelMassFlow": "fuelRate", "fuelMass": "fuelConsumed"}


def outputs(component, inputs, steps: int = 0) -> dict[str, float]:
    """Outputs by name after ``initialize``, setting ``inputs`` (in port order) and ``steps`` steps of 10 ms."""
    component.initialize(0.0)
    try:
        component.set_inputs(np.asarray(inputs, float))
        for k in range(steps):
            component.step(k * 0.01, 0.01)
        return dict(zip(component.output_names(), component.get_outputs().copy()))
    finally:
        component.terminate()


def edited(tmp_path: Path, source: Path, edit) -> Path:
    """A copy of ``source`` whose modelDescription.xml text is ``edit(text)``."""
    target = tmp_path / source.name
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for info in old.infolist():
            data = old.read(info)
            if info.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            new.writestr(info.filename, data)
    return target


def torque_in_lbf_ft(text: str) -> str:
    """SimpleEngine with torque and T_load declared in lbf.ft (its own definition, factor by hand)."""
    text = text.replace("  <UnitDefinitions>\n", '  <UnitDefinitions>\n    <Unit name="lbf.ft"><BaseUnit kg="1" m="2" '
                        's="-2" factor="1.3558179483314004"/></Unit>\n')
    for name in ("torque", "T_load"):
        start = text.index(f'name="{name}"')
        text = text[:start] + text[start:].replace('unit="N.m"', 'unit="lbf.ft"', 1)
    return text


# -- the unit table ---------------------------------------------------------------------

@pytest.mark.parametrize("source, target, scale", [("rpm", "rad/s", RPM), ("rad/s", "rpm", 1 / RPM), ("%", "1", 0.01),
                                                   ("lbf.ft", "N.m", LBF_FT), ("g/s", "kg/s", 1e-3),
                                                   ("kW", "W", 1e3), ("km/h", "m/s", 1 / 3.6)])
def test_unit_table_conversions_match_hand_values(source, target, scale):
    factor, offset = conversion(UNITS[source], UNITS[target])
    assert factor == pytest.approx(scale, rel=1e-15) and offset == 0


def test_different_quantities_do_not_convert():
    with pytest.raises(UnitError, match=r"'rpm' and 'N.m' are different quantities .*\{rad: 1, s: -1\}"):
        conversion(UNITS["rpm"], UNITS["N.m"], "'rpm'", "'N.m'")


# -- conversions through the adapter ----------------------------------------------------

def test_roles_see_si_units_converted_from_rpm_percent_kw_and_grams():
    mapped = MappedFmu(FmuSlave("engine", SIMPLE), ROLES)
    units = {port.name: port.unit for port in (*mapped.inputs, *mapped.outputs)}
    assert units == {"pedal": "1", "loadTorque": "N.m", "speed": "rad/s", "brakeTorque": "N.m", "brakePower": "W",
                     "fuelMassFlow": "kg/s", "fuelMass": "kg"}
    assert mapped.feedthrough["brakeTorque"] == ("pedal",)
    ours = outputs(mapped, [0.5, 20.0], steps=50)
    theirs = outputs(FmuSlave("engine", SIMPLE), [50.0, 20.0], steps=50)  # 0.5 = 50 %
    assert ours["speed"] == pytest.approx(theirs["engineSpeed"] * RPM, rel=1e-14)
    assert ours["brakeTorque"] == pytest.approx(theirs["torque"], rel=1e-14)
    assert ours["brakePower"] == pytest.approx(theirs["P_brake"] * 1e3, rel=1e-14)
    assert ours["fuelMassFlow"] == pytest.approx(theirs["fuelRate"] * 1e-3, rel=1e-14)
    assert ours["fuelMass"] == pytest.approx(theirs["fuelConsumed"] * 1e-3, rel=1e-14)
    assert outputs(MappedFmu(FmuSlave("engine", SIMPLE), ROLES), [0, 0])["speed"] == pytest.approx(800 * RPM)


def test_fmi3_unit_definitions_convert_alike():
    two, three = MappedFmu(FmuSlave("engine", SIMPLE), ROLES), MappedFmu(FmuSlave("engine", SIMPLE3), ROLES)
    assert (two.inputs, two.outputs) == (three.inputs, three.outputs)
    assert outputs(three, [0.3, 5.0], 20) == pytest.approx(outputs(two, [0.3, 5.0], 20), rel=1e-14)


def test_lbf_ft_defined_by_the_fmu_converts_both_ways(tmp_path):
    foreign = edited(tmp_path, SIMPLE, torque_in_lbf_ft)
    mapped = MappedFmu(FmuSlave("engine", foreign), ROLES)
    assert {p.name: p.unit for p in mapped.outputs}["brakeTorque"] == "N.m"
    ours = outputs(mapped, [0.8, 10 * LBF_FT], steps=30)  # load 10 lbf ft, given in N m
    theirs = outputs(FmuSlave("engine", foreign), [80.0, 10.0], steps=30)
    assert ours["brakeTorque"] == pytest.approx(theirs["torque"] * LBF_FT, rel=1e-14)
    assert ours["speed"] == pytest.approx(theirs["engineSpeed"] * RPM, rel=1e-14)  # same load reached the FMU


def test_units_can_name_a_display_unit_of_the_fmu():
    mapped = MappedFmu(FmuSlave("engine", ENGINE), {}, units={"speed": "rpm"})  # rad/s, display unit rpm
    assert outputs(mapped, [0, 0])["speed"] == pytest.approx(outputs(FmuSlave("engine", ENGINE), [0, 0])["speed"] / RPM)


def test_role_units_come_from_the_fmu_it_replaces_and_parameters_by_role_convert():
    mapped = mapped_fmu("engine", SIMPLE, {}, {**ROLES, "initialSpeed": "n0"}, replaces=ENGINE,
                        role_parameters={"initialSpeed": 100.0})  # rad/s
    assert mapped.path == SIMPLE and {p.name: p.unit for p in mapped.outputs}["fuelMassFlow"] == "kg/s"
    assert outputs(mapped, [0, 0])["speed"] == pytest.approx(100.0)
    assert outputs(FmuSlave("engine", SIMPLE, {"n0": 100 / RPM}), [0, 0])["engineSpeed"] == pytest.approx(100 / RPM)


# -- refusals ---------------------------------------------------------------------------

def test_incompatible_units_are_refused_naming_component_variable_and_both_units():
    with pytest.raises(MappingError, match=r"component 'engine' \(SimpleEngine.fmu\): variable 'engineSpeed' "
                                           r"\(role 'speed'\) is in 'rpm', the system expects 'N.m'"):
        MappedFmu(FmuSlave("engine", SIMPLE), ROLES, units={"speed": "N.m"})


def test_a_unit_nobody_defines_is_refused():
    with pytest.raises(MappingError, match=r"'furlongs/fortnight' is defined neither by the FMU nor in"):
        MappedFmu(FmuSlave("engine", SIMPLE), ROLES, units={"speed": "furlongs/fortnight"})


def test_missing_variable_lists_close_matches():
    with pytest.raises(MappingError, match=r"role 'pedal' maps onto 'throttle_position', which the FMU does not "
                                           r"have \(did you mean 'throttlePosition'"):
        MappedFmu(FmuSlave("engine", SIMPLE), {"pedal": "throttle_position"})


@pytest.mark.parametrize("ports, message", [
    ({"pedal": "torque"}, ("role 'pedal' is an input of Engine.fmu, but 'torque' is a continuous output of the FMU; "
                           "map it onto an input")),
    ({"pedal": "J"}, "role 'pedal' is an input of Engine.fmu, but 'J' is a fixed parameter of the FMU"),
    ({"speed": "T_load"}, "role 'speed' is an output of Engine.fmu, but 'T_load' is a continuous input"),
    ({"inertia": "engineSpeed"}, "role 'inertia' is a parameter of Engine.fmu, but 'engineSpeed' is a continuous output"),
    ({"sped": "engineSpeed"}, ("role 'sped' is no input, output or parameter of Engine.fmu, the FMU it replaces "
                               "(did you mean 'speed'")),
])
def test_wrong_causality_against_the_replaced_fmu_is_refused(ports, message):
    with pytest.raises(MappingError, match=message.replace("(", r"\(").replace(")", r"\)")):
        MappedFmu(FmuSlave("engine", SIMPLE), ports, replaces=FmuSlave("engine", ENGINE))


def test_ports_onto_a_parameter_or_twice_onto_one_variable_are_refused():
    with pytest.raises(MappingError, match="'J', a fixed parameter; ports map onto inputs and outputs"):
        MappedFmu(FmuSlave("engine", SIMPLE), {"speed": "J"})
    with pytest.raises(MappingError, match="roles 'speed' and 'rpm' both map onto 'engineSpeed'"):
        MappedFmu(FmuSlave("engine", SIMPLE), {"speed": "engineSpeed", "rpm": "engineSpeed"})
    with pytest.raises(MappingError, match="role 'torque' .* has the name of another port"):
        MappedFmu(FmuSlave("engine", SIMPLE), {"torque": "P_brake"})
    with pytest.raises(MappingError, match="units names 'sped', which is no port"):
        MappedFmu(FmuSlave("engine", SIMPLE), ROLES, units={"sped": "rpm"})


def test_parameters_the_plant_sets_but_the_fmu_lacks_are_named_in_one_warning():
    with pytest.warns(MappingWarning) as caught:
        mapped = mapped_fmu("engine", SIMPLE, {}, {**ROLES, "inertia": "J"}, replaces=ENGINE,
                            role_parameters={"inertia": 0.3, "idleSpeed": 80.0, "impellerInertia": 0.05})
    assert len(caught) == 1
    assert str(caught[0].message).startswith("component 'engine' (SimpleEngine.fmu): the plant sets parameters "
                                             "the FMU has no counterpart for: idleSpeed, impellerInertia;")
    assert mapped._slave.parameters == {"J": 0.3}
    with pytest.warns(MappingWarning, match=r"Engine.fmu takes parameters .*: impellerInertia, idleSpeed, .*"
                                            r"torqueMapPedal, torqueMapSpeed, torqueMap, "):
        mapped_fmu("engine", SIMPLE, {}, {**ROLES, "inertia": "J", "initialSpeed": "n0"}, replaces=ENGINE)


def test_system_file_mapping_errors_name_the_file_and_component(tmp_path):
    text = (f'[components.engine]\nkind = "fmu"\npath = "{SIMPLE}"\nports = {{ pedal = "throttle" }}\n')
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(SystemDescriptionError, match=r"bad.toml: component 'engine' could not be built: .*role 'pedal' "
                                                     r"maps onto 'throttle', which the FMU does not have"):
        System.from_toml(tmp_path / "bad.toml", fmu_factory=FmuSlave)
    (tmp_path / "bad.toml").write_text(text.replace('ports = { pedal = "throttle" }', 'units = "rpm"'))
    with pytest.raises(SystemDescriptionError, match=r"units must be a table"):
        System.from_toml(tmp_path / "bad.toml", fmu_factory=FmuSlave)
    (tmp_path / "bad.toml").write_text(text.replace("ports", "port"))
    with pytest.raises(SystemDescriptionError, match=r"unknown key in \[components.engine\] 'port' \(did you mean 'ports'"):
        System.from_toml(tmp_path / "bad.toml", fmu_factory=FmuSlave)
