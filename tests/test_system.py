"""System description: building, checking, reading TOML."""

import numpy as np
import pytest

from orchestrator.component import Component, Port
from orchestrator.system import Connection, Signal, System, SystemDescriptionError, register_block


class Block(Component):
    """A component that is only its ports: ``inputs``/``outputs`` map name -> unit."""

    def __init__(self, name, inputs=None, outputs=None, feedthrough=None, **parameters):
        self.name = name
        self.inputs = tuple(Port(n, unit) for n, unit in (inputs or {}).items())
        self.outputs = tuple(Port(n, unit) for n, unit in (outputs or {}).items())
        self.feedthrough = feedthrough or {}
        self.parameters = parameters

    def set_inputs(self, values):
        pass

    def step(self, time, step_size):
        pass

    def get_outputs(self):
        return np.zeros(len(self.outputs))


def engine():
    return Block("engine", {"pedal": "1", "loadTorque": "N.m"}, {"speed": "rad/s", "brakeTorque": "N.m"})


def converter():
    return Block(
        "converter",
        {"impellerSpeed": "rad/s", "turbineSpeed": "rad/s"},
        {"impellerTorque": "N.m", "turbineTorque": "N.m"},
        {"impellerTorque": ("impellerSpeed", "turbineSpeed"), "turbineTorque": ("impellerSpeed", "turbineSpeed")},
    )


def vehicle():
    return Block(
        "vehicle",
        {"gear": "1", "inputTorque": "N.m"},
        {"inputSpeed": "rad/s", "acceleration": "m/s2"},
        {"inputSpeed": ("gear",), "acceleration": ("gear", "inputTorque")},
    )


def car(*extra_connections):
    """Engine, converter and vehicle wired like the paper's car; pedal and gear held."""
    return System(
        [engine(), converter(), vehicle()],
        [
            "engine.speed -> converter.impellerSpeed",
            "converter.impellerTorque -> engine.loadTorque",
            "vehicle.inputSpeed -> converter.turbineSpeed",
            "converter.turbineTorque -> vehicle.inputTorque",
            *extra_connections,
        ],
        inputs={"engine.pedal": 0.3, "vehicle.gear": 1},
    )


def problems(system):
    with pytest.raises(SystemDescriptionError) as caught:
        system.check()
    return caught.value.problems


def test_the_car_checks_although_converter_and_vehicle_form_a_component_cycle():
    system = car()
    system.check()
    assert system.algebraic_loops() == []
    assert system.drivers()[Signal("vehicle", "inputTorque")] == Signal("converter", "turbineTorque")


def test_connection_syntax():
    assert Connection.parse(" engine.speed->converter.impellerSpeed ") == Connection(
        Signal("engine", "speed"), Signal("converter", "impellerSpeed")
    )
    assert str(Connection.parse("a.b -> c.d")) == "a.b -> c.d"
    for bad in ("engine.speed converter.impellerSpeed", "engine -> converter.x", "a.b -> c.d -> e.f"):
        with pytest.raises(SystemDescriptionError):
            Connection.parse(bad)


def test_unknown_component_suggests_a_close_name():
    system = car("engin.speed -> vehicle.gear")
    system.fixed.pop(Signal("vehicle", "gear"))
    assert problems(system) == ["unknown component 'engin' in 'engin.speed' (did you mean 'engine'?)"]


def test_unknown_variable_suggests_a_close_name_or_lists_them():
    system = car()
    system.connections[0] = Connection.parse("engine.sped -> converter.impellerSpeed")
    # the misspelt connection still counts as driving its input: one problem, not two
    assert problems(system) == ["component 'engine' has no output 'sped' (did you mean 'speed'?)"]
    system.connections[0] = Connection.parse("engine.xyz -> converter.impellerSpeed")
    assert problems(system)[0] == "component 'engine' has no output 'xyz' (its outputs: speed, brakeTorque)"


def test_connection_direction_is_checked():
    system = car()
    system.connections[0] = Connection.parse("converter.impellerSpeed -> engine.speed")
    found = problems(system)
    assert "'converter.impellerSpeed' is an input, where an output is needed" in found
    assert "'engine.speed' is an output, where an input is needed" in found


def test_input_driven_twice():
    assert problems(car("engine.speed -> vehicle.inputTorque")) == [
        "input 'vehicle.inputTorque' is driven twice: by 'converter.turbineTorque' and by 'engine.speed'",
        "unit mismatch in 'engine.speed -> vehicle.inputTorque': output in 'rad/s', input in 'N.m'",
    ]
    system = car()
    system.fix("vehicle.inputTorque", 0.0)
    assert problems(system) == [
        "input 'vehicle.inputTorque' is driven twice: by 'converter.turbineTorque' and by a fixed value"
    ]


def test_unit_mismatch_names_both_units():
    system = car()
    system.connections[2] = Connection.parse("engine.brakeTorque -> converter.turbineSpeed")
    assert problems(system) == [
        "unit mismatch in 'engine.brakeTorque -> converter.turbineSpeed': output in 'N.m', input in 'rad/s'"
    ]


def test_unconnected_input_is_refused_unless_fixed():
    system = car()
    system.fixed.pop(Signal("engine", "pedal"))
    assert problems(system) == [
        "input 'engine.pedal' is not connected; connect it or hold it at a value with "
        'System.fix("engine.pedal", value) or [inputs] "engine.pedal" = value'
    ]
    system.fix("engine.pedal")
    system.check()
    assert system.fixed_value(Signal("engine", "pedal")) == 0.0  # the port's start value


def test_fixing_an_unknown_input_is_refused():
    system = car()
    system.fix("vehicle.roadSlop", 0.0)
    assert problems(system) == ["component 'vehicle' has no input 'roadSlop' (its inputs: gear, inputTorque)"]


def test_algebraic_loop_names_its_variables_in_order():
    system = car()
    system.components["engine"].feedthrough = {"speed": ("loadTorque",)}  # massless: speed follows load at once
    assert problems(system) == [
        "algebraic loop: engine.speed -> converter.impellerSpeed -> converter.impellerTorque -> "
        "engine.loadTorque -> engine.speed; put a component without feedthrough (a state or a delay) in it"
    ]


def test_bad_feedthrough_declaration_is_reported():
    block = Block("b", {"u": "1"}, {"y": "1"}, {"y": ("v",), "z": ()})
    assert problems(System([block], inputs={"b.u": 0})) == [
        "component 'b' declares 'y' depends on an unknown input 'v'",
        "component 'b' declares feedthrough for an unknown output 'z'",
    ]


def test_all_problems_are_reported_together():
    system = car("engine.speed -> vehicle.gear")
    system.fixed.pop(Signal("engine", "pedal"))
    with pytest.raises(SystemDescriptionError) as caught:
        system.check()
    message = str(caught.value)
    assert message.startswith("3 problems in the system description:\n  - ")
    assert "'vehicle.gear' is driven twice" in message
    assert "unit mismatch in 'engine.speed -> vehicle.gear'" in message
    assert "'engine.pedal' is not connected" in message


def test_component_names_are_unique_and_dotless():
    with pytest.raises(SystemDescriptionError, match="two components named 'engine'"):
        System([engine(), engine()])
    with pytest.raises(SystemDescriptionError, match="contain no '.'"):
        System([Block("a.b")])


def test_port_lookup():
    system = car()
    assert system.port("engine.speed").unit == "rad/s"
    with pytest.raises(SystemDescriptionError, match="did you mean 'converter'"):
        system.port("convertor.impellerSpeed")


# --- TOML -----------------------------------------------------------------------

register_block("test-block", Block)


def strict_block(name, *, inputs, outputs):
    return Block(name, inputs, outputs)


register_block("test-strict", strict_block)


def write(tmp_path, text):
    path = tmp_path / "car.toml"
    path.write_text(text)
    return path


CAR_TOML = """
connections = [
    "engine.speed -> converter.impellerSpeed",
    "converter.impellerTorque -> engine.loadTorque",
]

[components.engine]
kind = "fmu"
path = "fmus/Engine.fmu"

[components.engine.parameters]
inertia = 0.2

[components.converter]
kind = "python"
block = "test-block"
parameters = { inputs = { impellerSpeed = "rad/s" }, outputs = { impellerTorque = "N.m" } }

[inputs]
"engine.pedal" = 0.25
"""


def fake_fmu(calls):
    def factory(name, path, parameters):
        calls.append((name, path, parameters))
        return engine()

    return factory


def test_toml_builds_fmus_and_python_blocks(tmp_path):
    calls = []
    system = System.from_toml(write(tmp_path, CAR_TOML), fmu_factory=fake_fmu(calls))
    assert calls == [("engine", tmp_path / "fmus" / "Engine.fmu", {"inertia": 0.2})]
    assert list(system.components) == ["engine", "converter"]
    assert system.components["converter"].input_names() == ["impellerSpeed"]
    assert [str(c) for c in system.connections] == [
        "engine.speed -> converter.impellerSpeed",
        "converter.impellerTorque -> engine.loadTorque",
    ]
    assert system.fixed == {Signal("engine", "pedal"): 0.25}
    system.check()
    described = system.describe()
    assert described["components"]["engine"]["parameters"] == {"inertia": 0.2}
    assert described["inputs"] == {"engine.pedal": 0.25}


def test_toml_fmu_needs_a_factory(tmp_path):
    with pytest.raises(SystemDescriptionError, match=r"car\.toml: component 'engine' is an FMU, but no fmu_factory"):
        System.from_toml(write(tmp_path, CAR_TOML))


def test_toml_unknown_block_and_keys_are_named(tmp_path):
    text = CAR_TOML.replace('block = "test-block"', 'block = "test-blok"')
    with pytest.raises(SystemDescriptionError, match=r"unknown Python block 'test-blok' \(did you mean 'test-block'"):
        System.from_toml(write(tmp_path, text), fake_fmu([]))
    text = CAR_TOML.replace('path = "fmus/Engine.fmu"', 'paht = "fmus/Engine.fmu"')
    with pytest.raises(SystemDescriptionError, match=r"unknown key in \[components.engine\] 'paht' \(did you mean 'path'"):
        System.from_toml(write(tmp_path, text), fake_fmu([]))
    with pytest.raises(SystemDescriptionError, match="unknown top-level key 'conections'"):
        System.from_toml(write(tmp_path, 'conections = ["a.b -> c.d"]'), fake_fmu([]))
    with pytest.raises(SystemDescriptionError, match="connections must be a list"):
        System.from_toml(write(tmp_path, 'connections = "a.b -> c.d"'), fake_fmu([]))


def test_toml_errors_name_the_file(tmp_path):
    with pytest.raises(SystemDescriptionError, match=r"car\.toml: not valid TOML: Invalid value"):
        System.from_toml(write(tmp_path, "connections = [\n"))
    with pytest.raises(SystemDescriptionError, match=r"car\.toml: \[inputs\] 'engine.pedal' must be a number"):
        System.from_toml(write(tmp_path, CAR_TOML.replace("= 0.25", '= "low"')), fake_fmu([]))
    bad = CAR_TOML.replace('"test-block"', '"test-strict"').replace("{ inputs", "{ colour = 1, inputs")
    with pytest.raises(SystemDescriptionError, match="component 'converter' could not be built: .*'colour'"):
        System.from_toml(write(tmp_path, bad), fake_fmu([]))


def test_register_block_refuses_a_different_factory_under_a_taken_name():
    register_block("test-block", Block)  # the same again is fine
    with pytest.raises(ValueError, match="already registered"):
        register_block("test-block", lambda name: Block(name))
