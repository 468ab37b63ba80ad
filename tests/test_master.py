"""The master on tiny Python blocks, checked against hand calculations."""

import math

import numpy as np
import pytest

from orchestrator.component import Port, PythonBlock
from orchestrator.master import Master, SimulationError, StopCondition
from orchestrator.results import read_result
from orchestrator.system import System, SystemDescriptionError


class Clock(PythonBlock):
    """y = t."""

    outputs = (Port("y"),)

    def initialize(self, start_time):
        self.y[0] = start_time

    def step(self, time, step_size):
        self.y[0] = time + step_size


class Constant(PythonBlock):
    outputs = (Port("y"),)

    def __init__(self, name, value):
        super().__init__(name)
        self.y[0] = value

    def step(self, time, step_size):
        pass


class Gain(PythonBlock):
    """y = k u, without delay."""

    inputs = (Port("u", start=0.5),)
    outputs = (Port("y"),)
    feedthrough = {"y": ("u",)}

    def __init__(self, name, k):
        self.k = k
        super().__init__(name)

    def update_outputs(self):
        self.y[0] = self.k * self.u[0]

    def step(self, time, step_size):
        pass


class Integrator(PythonBlock):
    """x' = u by forward Euler; x does not depend on u without delay."""

    inputs = (Port("u"),)
    outputs = (Port("x"),)

    def __init__(self, name, x0):
        self.x0 = x0
        super().__init__(name)

    def initialize(self, start_time):
        self.y[0] = self.x0

    def step(self, time, step_size):
        self.y[0] += step_size * self.u[0]


class Counter(PythonBlock):
    """Counts its steps and remembers when and how far it was stepped."""

    outputs = (Port("count"),)

    def __init__(self, name, sample_time=None):
        super().__init__(name)
        self.sample_time = sample_time
        self.calls = []

    def step(self, time, step_size):
        self.calls.append((time, step_size))
        self.y[0] += 1


class Failing(PythonBlock):
    """Passes u through; fails in the step starting at ``fail_at``; remembers terminate."""

    inputs = (Port("u"),)
    outputs = (Port("y"),)

    def __init__(self, name, fail_at=math.inf, fail_terminate=False):
        super().__init__(name)
        self.fail_at, self.fail_terminate = fail_at, fail_terminate
        self.terminated = 0

    def step(self, time, step_size):
        if time >= self.fail_at - 1e-12:
            raise RuntimeError("boom")
        self.y[0] = self.u[0]

    def terminate(self):
        self.terminated += 1
        if self.fail_terminate:
            raise OSError("cannot unload")


class Mixed(PythonBlock):
    """y1 = a without delay; y2 is a state set to 5 at the start."""

    inputs = (Port("a"),)
    outputs = (Port("y1"), Port("y2"))
    feedthrough = {"y1": ("a",)}

    def initialize(self, start_time):
        self.y[1] = 5.0

    def update_outputs(self):
        self.y[0] = self.u[0]

    def step(self, time, step_size):
        pass


def reversed_chain():
    """clock -> g1 (x2) -> g2 (x3), declared backwards."""
    return System(
        [Gain("g2", 3.0), Gain("g1", 2.0), Clock("clock")],
        ["g1.y -> g2.u", "clock.y -> g1.u"],
    )


def test_reversed_chain_runs_in_dataflow_order():
    master = Master(reversed_chain(), step_size=0.1)
    assert [c.name for c in master.order] == ["clock", "g1", "g2"]
    result = master.run(stop_time=1.5, start_time=1.0)
    frame = result.signals
    np.testing.assert_allclose(frame["time"], [1.0, 1.1, 1.2, 1.3, 1.4, 1.5], rtol=0, atol=1e-12)
    # Gauss-Seidel: each gain sees this step's value of its predecessor, no delay.
    np.testing.assert_allclose(frame["g1.y"], [2.0, 2.2, 2.4, 2.6, 2.8, 3.0], atol=1e-12)
    np.testing.assert_allclose(frame["g2.y"], [6.0, 6.6, 7.2, 7.8, 8.4, 9.0], atol=1e-12)
    assert list(frame.columns) == ["time", "g2.y", "g1.y", "clock.y"]


def test_jacobi_delays_each_stage_by_one_step():
    result = Master(reversed_chain(), step_size=0.1, algorithm="jacobi").run(stop_time=1.5, start_time=1.0)
    frame = result.signals
    np.testing.assert_allclose(frame["clock.y"], [1.0, 1.1, 1.2, 1.3, 1.4, 1.5], atol=1e-12)
    # g1(t_k) = 2 clock(t_(k-1)), g2(t_k) = 3 g1(t_(k-1)); at t_0 both are consistent.
    np.testing.assert_allclose(frame["g1.y"], [2.0, 2.0, 2.2, 2.4, 2.6, 2.8], atol=1e-12)
    np.testing.assert_allclose(frame["g2.y"], [6.0, 6.0, 6.0, 6.6, 7.2, 7.8], atol=1e-12)


def test_multirate_component_steps_every_k_macro_steps():
    slow, fast = Counter("slow", sample_time=0.03), Counter("fast")
    result = Master(System([slow, fast]), step_size=0.01).run(stop_time=0.1)
    assert len(fast.calls) == 10
    np.testing.assert_allclose([t for t, _ in fast.calls], np.arange(10) * 0.01, atol=1e-12)
    np.testing.assert_allclose([h for _, h in fast.calls], 0.01, atol=1e-12)
    # hits at macro steps 0, 3, 6, 9; the last is cut short so it ends at stop_time
    np.testing.assert_allclose(slow.calls, [(0.0, 0.03), (0.03, 0.03), (0.06, 0.03), (0.09, 0.01)], atol=1e-12)
    np.testing.assert_array_equal(result.signals["slow.count"], [0, 1, 1, 1, 2, 2, 2, 3, 3, 3, 4])


def test_sample_time_must_be_a_multiple_of_the_step():
    with pytest.raises(SystemDescriptionError, match=r"'slow'.*0\.025.*multiple.*0\.01"):
        Master(System([Counter("slow", sample_time=0.025)]), step_size=0.01)


def integrator_loop(h):
    """x' = -x, x(0) = 1, through an integrator and a gain of -1."""
    system = System([Gain("minus", -1.0), Integrator("int", 1.0)], ["int.x -> minus.u", "minus.y -> int.u"])
    return Master(system, step_size=h).run(stop_time=1.0)


def test_integrator_loop_is_forward_euler_with_first_order_error():
    errors = []
    for h in (0.01, 0.005):
        x = integrator_loop(h).signals["int.x"].to_numpy()
        k = np.arange(len(x))
        np.testing.assert_allclose(x, (1.0 - h) ** k, rtol=1e-12)  # forward Euler by hand
        errors.append(abs(x[-1] - math.exp(-1.0)))
    assert 1.9 < errors[0] / errors[1] < 2.1


def test_algebraic_loop_is_refused():
    system = System([Gain("a", 1.0), Gain("b", 1.0)], ["a.y -> b.u", "b.y -> a.u"])
    with pytest.raises(SystemDescriptionError, match=r"algebraic loop: a\.y -> b\.u -> b\.y -> a\.u -> a\.y"):
        Master(system)


@pytest.mark.parametrize("declared", [["mixed", "gain"], ["gain", "mixed"]])
def test_component_cycle_without_algebraic_loop_keeps_declaration_order(declared):
    blocks = {"mixed": Mixed("mixed"), "gain": Gain("gain", 2.0)}
    system = System([blocks[n] for n in declared], ["mixed.y2 -> gain.u", "gain.y -> mixed.a"])
    master = Master(system, step_size=0.1)
    assert [c.name for c in master.order] == declared
    first = master.run(stop_time=0.1).signals.iloc[0]
    # consistent start, by hand: y2 = 5, gain.y = 2 * 5 = 10, y1 = gain.y = 10
    assert (first["mixed.y2"], first["gain.y"], first["mixed.y1"]) == (5.0, 10.0, 10.0)


def test_initial_values_propagate_and_fixed_inputs_hold():
    system = System([Gain("g", 2.0), Gain("h", 3.0)], ["g.y -> h.u"], inputs={"g.u": 4.0})
    frame = Master(system, step_size=0.5).run(stop_time=1.0).signals
    np.testing.assert_array_equal(frame["g.y"], [8.0, 8.0, 8.0])
    np.testing.assert_array_equal(frame["h.y"], [24.0, 24.0, 24.0])


def test_fixed_input_without_value_holds_its_start_value():
    system = System([Gain("g", 2.0)])
    system.fix("g.u")
    assert Master(system).run(stop_time=0.02).signals["g.y"].tolist() == [1.0, 1.0, 1.0]  # 2 * start 0.5


def test_record_selection_and_decimation():
    master = Master(reversed_chain(), step_size=0.1, record=["g2.y", "g2.u"], record_every=2)
    result = master.run(stop_time=0.5)
    frame = result.signals
    assert list(frame.columns) == ["time", "g2.y", "g2.u"]
    np.testing.assert_allclose(frame["time"], [0.0, 0.2, 0.4, 0.5], atol=1e-12)  # the last step always
    np.testing.assert_allclose(frame["g2.u"], [0.0, 0.4, 0.8, 1.0], atol=1e-12)  # an input records its driver
    np.testing.assert_allclose(frame["g2.y"], [0.0, 1.2, 2.4, 3.0], atol=1e-12)
    assert result.units == {"time": "s", "g2.y": "1", "g2.u": "1"}


def test_unknown_recorded_signal_is_named_with_a_suggestion():
    with pytest.raises(SystemDescriptionError, match=r"no port 'yy'.*did you mean 'y'"):
        Master(reversed_chain(), record=["g1.yy"])


def test_failing_block_gives_partial_result_and_everything_is_terminated():
    bad, other = Failing("bad", fail_at=0.05), Failing("other")
    system = System([Clock("clock"), bad, other], ["clock.y -> bad.u", "bad.y -> other.u"])
    with pytest.raises(SimulationError, match=r"'bad' failed in the step from t = 0\.05 s: boom") as caught:
        Master(system, step_size=0.01).run(stop_time=0.1)
    error = caught.value
    assert (error.component, error.time) == ("bad", pytest.approx(0.05))
    assert isinstance(error.__cause__, RuntimeError)
    partial = error.partial_result
    assert not partial.complete
    np.testing.assert_allclose(partial.signals["time"], [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], atol=1e-12)
    # Gauss-Seidel: the clock steps first, so "bad" copies this step's clock value
    np.testing.assert_allclose(partial.signals["bad.y"], [0.0, 0.01, 0.02, 0.03, 0.04, 0.05], atol=1e-12)
    assert bad.terminated == other.terminated == 1


def test_failing_initialisation_is_reported_at_start_time():
    class BadStart(Failing):
        def initialize(self, start_time):
            raise ValueError("no licence")

    block = BadStart("bad")
    system = System([block], inputs={"bad.u": 0.0})
    with pytest.raises(SimulationError, match=r"'bad' failed to initialise at t = 2 s: no licence") as caught:
        Master(system).run(stop_time=3.0, start_time=2.0)
    assert len(caught.value.partial_result.signals) == 0
    assert block.terminated == 1


def test_terminate_failure_after_a_good_run_is_reported_with_the_full_result():
    block = Failing("sticky", fail_terminate=True)
    with pytest.raises(SimulationError, match="'sticky' failed to terminate: cannot unload") as caught:
        Master(System([block], inputs={"sticky.u": 1.0}), step_size=0.5).run(stop_time=1.0)
    assert caught.value.partial_result.complete
    assert len(caught.value.partial_result.signals) == 3


def test_stop_time_must_be_a_multiple_of_the_step():
    with pytest.raises(ValueError, match="multiple"):
        Master(reversed_chain(), step_size=0.1).run(stop_time=0.25)


def test_result_metadata_and_files(tmp_path):
    result = Master(reversed_chain(), step_size=0.1).run(stop_time=0.2, metadata={"fmu_sha256": {"x": "00"}})
    assert result.complete
    config = result.metadata["config"]
    assert (config["step_size"], config["algorithm"], config["order"]) == (0.1, "gauss-seidel", ["clock", "g1", "g2"])
    assert config["system"]["connections"] == ["g1.y -> g2.u", "clock.y -> g1.u"]
    assert {"numpy", "scipy", "pandas", "fmpy", "orchestrator"} <= set(result.metadata["versions"])
    assert result.metadata["fmu_sha256"] == {"x": "00"}
    back = read_result(result.write_parquet(tmp_path / "run.parquet"))
    assert back.metadata == result.metadata


def test_progress_bar_only_when_asked_and_slow(monkeypatch, capsys):
    Master(reversed_chain(), step_size=0.01, progress=False).run(stop_time=1.0)
    assert capsys.readouterr().err == ""
    ticks = iter(np.arange(0.0, 1e6, 0.5))  # every clock reading is half a second later
    monkeypatch.setattr("orchestrator.master.clock.monotonic", lambda: next(ticks))
    Master(reversed_chain(), step_size=0.01, progress=True).run(stop_time=1.0)
    err = capsys.readouterr().err
    assert "100.0%" in err and err.endswith("\n")


def test_a_non_finite_signal_stops_the_run_naming_component_variable_and_time():
    # clock -> boom: boom.y becomes inf once its input reaches 0.3 s, i.e. in the step from 0.2 s
    class Blowup(Gain):
        def update_outputs(self):
            self.y[0] = np.inf if self.u[0] >= 0.3 - 1e-9 else self.u[0]

    system = System([Clock("clock"), Blowup("boom", 1.0)], ["clock.y -> boom.u"])
    with pytest.raises(SimulationError, match=r"component 'boom' failed in the step from t = 0\.2 s: "
                                              r"boom\.y = inf is not finite") as failure:
        Master(system, step_size=0.1).run(stop_time=1.0)
    partial = failure.value.partial_result
    assert list(partial.signals["time"]) == pytest.approx([0.0, 0.1, 0.2]) and not partial.complete


def test_a_stop_condition_ends_the_run_at_the_first_step_where_it_holds():
    # y = t rises through 0.35 within the step ending at 0.4 s (h = 0.1): that row is the last
    master = Master(System([Clock("clock")]), step_size=0.1, record_every=3,
                    stop_when=[StopCondition("clock.y", 0.35)])
    result = master.run(10.0)
    assert result.signals["time"].tolist() == pytest.approx([0.0, 0.3, 0.4])
    assert result.complete and result.metadata["config"]["stop_when"] == ["clock.y >= 0.35"]


def test_a_falling_stop_condition_and_one_that_never_holds():
    # x = 1 - t falls to 0.4 or below first after the step ending at 0.75 s; x >= 2 never holds
    falling = Master(System([Constant("c", -1.0), Integrator("x", 1.0)], ["c.y -> x.u"]), step_size=0.25,
                     stop_when=[StopCondition("x.x", 2.0), StopCondition("x.x", 0.4, "falling")])
    assert falling.run(5.0).signals["time"].iloc[-1] == pytest.approx(0.75)
    never = Master(System([Clock("clock")]), step_size=0.5, stop_when=[StopCondition("clock.y", -1.0, "falling")])
    assert never.run(2.0).signals["time"].iloc[-1] == pytest.approx(2.0)


def test_a_stop_condition_names_an_unknown_signal_and_a_wrong_direction():
    with pytest.raises(SystemDescriptionError, match="stop condition clock.z >= 1: .*no port 'z'"):
        Master(System([Clock("clock")]), stop_when=[StopCondition("clock.z", 1.0)])
    with pytest.raises(ValueError, match="rising, falling"):
        StopCondition("clock.y", 1.0, "up")
