"""FMUs as other tools write them: enumerations, strings, every integer width, aliases, start times, fixed steps.

The FMUs are the hand-written C models of ``tests/fmus_by_hand``, compiled here with gcc. Every
expected number is computed independently of the master: the model's formula applied, in numpy,
to the inputs sampled the way ``simulate`` documents (held over each macro step).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from fmus_by_hand import build_fmu

from orchestrator.cli import main
from orchestrator.experiment import Experiment, run_experiment
from orchestrator.fmi import FmuDescriptionError, FmuError, FmuSlave
from orchestrator.fmi.mapping import MappingError, MappingWarning, mapped_fmu
from orchestrator.fmi.slave import FmuWarning
from orchestrator.simulate import simulate
from orchestrator.system import System, SystemDescriptionError

VEHICLE = Path(__file__).resolve().parents[1] / "fmus" / "Vehicle.fmu"
DRIVING_MODE = {"Off": 1, "Eco": 2, "Sport": 3}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("hand")
    return {name: build_fmu(folder, f"{name}.xml") for name in ("modes2", "modes3", "alias2", "counter2", "counter3")}


def sampled(time: np.ndarray, rows: np.ndarray, values: np.ndarray, held: bool) -> np.ndarray:
    """The input each output row sees: sampled at the start of the step that ends there (row 0: at t0)."""
    at = np.concatenate([time[:1], time[:-1]])
    if not held:
        return np.interp(at, rows, values)
    return values[np.clip(np.searchsorted(rows, at + 1e-12, side="right") - 1, 0, None)]


def quiet_simulate(*args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FmuWarning)  # the String output 'message'
        return simulate(*args, **kwargs)


@pytest.mark.parametrize("name", ["modes2", "modes3"])
def test_enumeration_and_boolean_inputs_by_name_or_number_reach_the_outputs(fmus, tmp_path, name):
    csv = tmp_path / "in.csv"
    csv.write_text("time,Input.mode,x,boost,note\n0,Off,1,false,hello\n0.45,3,2,true,hello\n0.7,Eco,3,0,hello\n")
    with pytest.warns(FmuWarning, match=r"String outputs, which are not recorded.*: message"):
        result = simulate(fmus[name], csv)
    signals, time = result.signals, result.signals["time"].to_numpy()
    np.testing.assert_allclose(time, np.linspace(0, 1, 11), atol=1e-12)  # DefaultExperiment stop 1, step 0.1
    rows = np.array([0, 0.45, 0.7])
    mode = sampled(time, rows, np.array([1.0, 3.0, 2.0]), held=True)
    x = sampled(time, rows, np.array([1.0, 2.0, 3.0]), held=False)
    boost = sampled(time, rows, np.array([0.0, 1.0, 0.0]), held=True)
    assert list(mode) == [1, 1, 1, 1, 1, 1, 3, 3, 2, 2, 2]
    np.testing.assert_array_equal(signals["modeOut"], mode)
    np.testing.assert_allclose(signals["y"], 10 * mode + x + 1000 * boost, rtol=1e-12)
    assert set(signals["labelLength"]) == {len("plain")} and set(signals["noteLength"]) == {len("hello")}
    assert result.metadata["enumerations"] == {"modeOut": DRIVING_MODE}


def test_every_fmi3_integer_width_and_float32_cross_as_their_values(fmus, tmp_path):
    extremes = {"a": -128, "b": 255, "c": -32768, "d": 65535, "e": -2**31, "f": 2**32 - 1, "g": -2**53, "h": 2**53,
                "r": 0.25}
    csv = tmp_path / "in.csv"
    csv.write_text("time," + ",".join(extremes) + "\n0," + ",".join(str(v) for v in extremes.values()) + "\n")
    result = quiet_simulate(fmus["modes3"], csv, stop_time=0.2)
    assert set(result.signals["total"]) == {float(sum(extremes.values()))}  # 2**53 - 2**53 cancel exactly
    # without the CSV the FMU's start values hold: -100 + 200 - 30000 + 60000 - 2e9 + 4e9 - 4e15 + 9e15 + 0.5
    start = quiet_simulate(fmus["modes3"], stop_time=0.2).signals["total"]
    assert set(start) == {5_000_002_000_030_100.0}  # 0.5 is below the float64 spacing (1) at 5e15


@pytest.mark.parametrize("name", ["modes2", "modes3"])
def test_string_and_enumeration_parameters_and_a_string_input_are_set_before_the_run(fmus, name):
    with pytest.warns(FmuWarning):
        modes = FmuSlave("modes", fmus[name], {"label": "sporty!", "level": "Sport", "note": "hi"})
    try:
        modes.initialize(0.0)
        modes.set_inputs(np.array([2.0, 0.5] + [0.0] * (len(modes.inputs) - 2)))
        outputs = dict(zip(modes.output_names(), modes.get_outputs()))
    finally:
        modes.terminate()
    assert outputs["y"] == 10 * 2 + 0.5 + 100 * (3 - 1)  # level Sport = 3
    assert (outputs["labelLength"], outputs["noteLength"]) == (len("sporty!"), len("hi"))
    assert [p.name for p in modes.inputs][:2] == ["Input.mode", "x"] and "note" not in modes.input_names()
    assert modes.inputs[0].kind == "Enumeration" and dict(modes.inputs[0].items) == DRIVING_MODE


@pytest.mark.parametrize(("parameters", "message"), [
    ({"label": 3}, r"parameter 'label' of component 'modes' is a String; give it as text in quotes, not 3"),
    ({"level": "Spor"}, r"'Spor' is no item of enumeration 'level' \(items: Off = 1, Eco = 2, Sport = 3\)"),
    ({"level": "x", "note": 1}, r"'x' is no item"),
    ({"message": "x"}, r"'message' of component 'modes' is a discrete output, not a settable parameter"),
])
def test_ill_typed_parameters_are_refused_by_name(fmus, parameters, message):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FmuWarning)
        with pytest.raises(FmuError, match=message):
            FmuSlave("modes", fmus["modes2"], parameters)


def test_a_system_file_takes_enumeration_items_for_inputs_and_parameters(fmus, tmp_path):
    path = tmp_path / "modes.toml"
    path.write_text(f'[components.ecu]\nkind = "fmu"\npath = "{fmus["modes2"]}"\n'
                    'parameters = { level = "Eco", label = "abc" }\n'
                    '[inputs]\n"ecu.Input.mode" = "Sport"\n"ecu.x" = 0.5\n"ecu.boost" = 1\n"ecu.note" = 4\n')
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FmuWarning)
        with pytest.raises(SystemDescriptionError, match=r"'ecu.note' is a String input, which no signal carries \(signals are "
                                                           r"numbers\); set a String input once in the component's "
                                                           r"parameters"):
            run_experiment(System.from_toml(path, fmu_factory=FmuSlave), Experiment(stop_time=0.3, step_size=0.1))
        path.write_text(path.read_text().replace('"ecu.note" = 4\n', "").replace('label = "abc"',
                                                                                 'label = "abc", note = "z"'))
        system = System.from_toml(path, fmu_factory=FmuSlave)
        result = run_experiment(system, Experiment(stop_time=0.3, step_size=0.1))
    assert set(result.signals["ecu.modeOut"]) == {3.0}
    assert set(result.signals["ecu.y"]) == {10 * 3 + 0.5 + 100 * (2 - 1) + 1000 * 1}
    assert set(result.signals["ecu.labelLength"]) == {3.0} and set(result.signals["ecu.noteLength"]) == {1.0}
    path.write_text(path.read_text().replace('"ecu.Input.mode" = "Sport"', '"ecu.Input.mode" = "Turbo"'))
    with pytest.raises(SystemDescriptionError, match=r"\[inputs\] 'ecu.Input.mode': 'Turbo' is no item"), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore", FmuWarning)
        System.from_toml(path, fmu_factory=FmuSlave)


def test_an_enumeration_maps_onto_an_integer_role_and_a_real_does_not(fmus):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", (FmuWarning, MappingWarning))
        mapped = mapped_fmu("vehicle", fmus["modes2"], None, {"gear": "Input.mode"}, replaces=VEHICLE)
        gear = mapped.inputs[0]
        assert (gear.name, gear.kind, gear.items) == ("gear", "Enumeration", tuple(DRIVING_MODE.items()))
        with pytest.raises(MappingError, match=r"role 'gear' is Integer in Vehicle.fmu, but 'x' is Real"):
            mapped_fmu("vehicle", fmus["modes2"], None, {"gear": "x"}, replaces=VEHICLE)


def test_an_input_aliased_with_locals_and_an_output_is_set_and_read_through_its_alias_set(fmus, tmp_path):
    csv = tmp_path / "u.csv"
    csv.write_text("time,u\n0,1\n1,3\n")
    result = simulate(fmus["alias2"], csv)
    time = result.signals["time"].to_numpy()
    u = sampled(time, np.array([0.0, 1.0]), np.array([1.0, 3.0]), held=False)
    np.testing.assert_allclose(result.signals["uOut"], u, rtol=1e-12)  # the output alias reads the input
    np.testing.assert_allclose(result.signals["y"], 2 * u, rtol=1e-12)  # y = R u, u read through resistor.n.v
    alias = FmuSlave("alias", fmus["alias2"], {"R": 4.0})
    try:
        alias.initialize(0.0)
        alias.set_inputs(np.array([3.0]))
        assert list(alias.get_outputs()) == [3.0, 12.0]
    finally:
        alias.terminate()
    with pytest.raises(FmuError, match=r"'resistor.R' of component 'a' is a fixed calculatedParameter, not a "
                                       r"settable parameter; it is an alias of the parameter 'R': set that"):
        FmuSlave("a", fmus["alias2"], {"resistor.R": 4.0})


ALIAS_DEFECTS = {
    "two inputs": (('name="resistor.n.v" valueReference="0" causality="local"',
                    'name="resistor.n.v" valueReference="0" causality="input"'),
                   "gives the value reference 0 to both 'u' and 'resistor.n.v', two settable variables (input and "
                   "input) in one alias set"),
    "input and parameter": (('name="R" valueReference="2"', 'name="R" valueReference="0"'),
                            "gives the value reference 0 to both 'u' and 'R', two settable variables (input and "
                            "parameter) in one alias set"),
    "different types": (('<ScalarVariable name="y" valueReference="1" causality="output"><Real/>',
                         '<ScalarVariable name="y" valueReference="1" causality="output"><Integer/></ScalarVariable>'
                         '<ScalarVariable name="yMode" valueReference="1" causality="output"><Enumeration '
                         'declaredType="M"/>'),
                        "both 'y' and 'yMode', aliases of different types (Integer and Enumeration M)"),
}


@pytest.mark.parametrize("defect", ALIAS_DEFECTS)
def test_only_what_the_standard_forbids_in_an_alias_set_is_refused_citing_the_rule(fmus, tmp_path, defect):
    (old, new), message = ALIAS_DEFECTS[defect]
    path = build_fmu(tmp_path, "alias2.xml", lambda xml: xml.replace(old, new, 1))
    with pytest.raises(FmuDescriptionError, match=re.escape(message)) as refusal:
        FmuSlave("alias", path)
    assert str(refusal.value).startswith(f"{path}: modelDescription.xml")
    assert "FMI 2.0.4 section 2.2.7" in str(refusal.value) and "fmi-standard issue 436" in str(refusal.value)


def test_the_default_experiment_start_time_and_fixed_step_are_the_defaults(fmus):
    result = simulate(fmus["counter2"])  # startTime 20, no stopTime: 1 s, as fmpy; stepSize 0.1
    signals = result.signals
    np.testing.assert_allclose(signals["time"], 20 + 0.1 * np.arange(11), atol=1e-9)
    np.testing.assert_allclose(signals["t"], signals["time"], atol=1e-9)
    np.testing.assert_allclose(signals["elapsed"], 0.1 * np.arange(11), atol=1e-9)
    np.testing.assert_array_equal(signals["steps"], np.arange(11))
    assert set(signals["tolerance"]) == {1e-5}  # the DefaultExperiment tolerance reached setupExperiment
    again = simulate(fmus["counter2"], start_time=5.0, stop_time=5.5).signals
    np.testing.assert_allclose(again["t"], 5 + 0.1 * np.arange(6), atol=1e-9)
    np.testing.assert_allclose(again["elapsed"], 0.1 * np.arange(6), atol=1e-9)


def test_a_stop_at_or_before_the_start_is_one_error_naming_both(fmus, capsys):
    assert main(["simulate", str(fmus["counter2"]), "--stop", "1"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "Traceback" not in error
    assert ("the stop time 1 s (given) is at or before the start time 20 s (the startTime of the DefaultExperiment "
            "of counter2.fmu); give a stop time after 20 s") in error
    assert main(["simulate", str(fmus["counter2"]), "--start", "3", "--stop", "3"]) == 2
    assert "the stop time 3 s (given) is at or before the start time 3 s (given)" in capsys.readouterr().err


def test_fixed_internal_step_is_the_default_step_and_a_step_off_it_is_refused(fmus, tmp_path, capsys):
    result = simulate(fmus["counter3"])  # FMI 3: fixedInternalStepSize 0.1, DefaultExperiment without a step
    np.testing.assert_array_equal(result.signals["steps"], np.arange(11))
    np.testing.assert_allclose(result.signals["elapsed"], 0.1 * np.arange(11), atol=1e-9)
    assert result.metadata["config"]["step_size"] == 0.1
    assert set(result.signals["tolerance"]) == {0.0}  # no DefaultExperiment tolerance: none defined
    assert main(["simulate", str(fmus["counter3"]), "--step", "0.15", "--out", str(tmp_path / "x.csv")]) == 2
    assert ("the step 0.15 s is no whole multiple of the fixedInternalStepSize 0.1 s of component 'counter3'; give a "
            "step of 0.1 s or a multiple of it") in capsys.readouterr().err
    assert not (tmp_path / "x.csv").exists()


def test_an_fmu_that_needs_its_execution_tool_is_refused_with_the_reason(tmp_path):
    path = build_fmu(tmp_path, "counter2.xml", lambda xml: xml.replace(
        'canHandleVariableCommunicationStepSize="false"', 'canHandleVariableCommunicationStepSize="false" '
        'needsExecutionTool="true"'))
    with pytest.raises(FmuError, match=r"needs an execution tool \(needsExecutionTool = true\): the FMU only "
                                       r"forwards its calls to Hopsan-like"):
        FmuSlave("counter", path)


def test_binary_ports_are_refused_naming_what_is_supported(tmp_path):
    path = build_fmu(tmp_path, "modes3.xml", lambda xml: xml.replace(
        "  </ModelVariables>", '    <Binary name="blob" valueReference="200" causality="input"/>\n  </ModelVariables>'))
    with pytest.raises(FmuError, match=r"input 'blob' of component 'modes' is of type Binary; ports can be Real, "
                                       r"Integer, Enumeration, Boolean and String"):
        FmuSlave("modes", path)


def test_info_shows_enumeration_items_string_handling_aliases_and_the_fixed_step(fmus, capsys):
    assert main(["info", str(fmus["modes3"])]) == 0
    text = capsys.readouterr().out
    assert re.search(r"Input\.mode +input +discrete +Enumeration DrivingMode +2", text)
    assert re.search(r"\n  h +input +discrete +UInt64 +9000000000000000", text)
    assert "enumeration DrivingMode: Off = 1, Eco = 2, Sport = 3" in text
    assert "String inputs are set once, before the run (as parameters); String outputs are not recorded" in text
    assert main(["info", "--all", str(fmus["alias2"])]) == 0
    text = capsys.readouterr().out
    assert re.search(r"resistor\.n\.v +local +continuous +Real +u", text)
    assert re.search(r"resistor\.R +calculatedParameter +fixed +Real +R", text)
    assert main(["info", str(fmus["counter3"])]) == 0
    assert "counter: fixedInternalStepSize 0.1" in capsys.readouterr().out
