"""Driver PID against hand-computed responses of a point-mass car simulated here."""

import math

import numpy as np
import pytest

from orchestrator.control import Driver, DriverParameters

MASS = 1100.0  # kg, the paper's car
PEDAL_FORCE = 3000.0  # N at full pedal, a mid gear
DRAG = 30.0  # N per m/s, linear road load of the test plant


def simulate(params, reference, t_end, h=0.01, v0=0.0, with_brake=True):
    """Point mass m dv/dt = F*pedal - brakeForce - c*v under the driver; explicit Euler."""
    driver = Driver(params)
    driver.initialize(0.0)
    v, speeds, pedals, brakes = v0, [], [], []
    for k in range(int(round(t_end / h))):
        v_ref = reference(k * h)
        driver.set_inputs(np.array([v_ref, 0.0, v_ref, v]))
        pedal, brake = driver.get_outputs()
        pedals.append(pedal)
        brakes.append(brake)
        driver.step(k * h, h)
        v += h * (PEDAL_FORCE * pedal - (brake if with_brake else 0.0) - DRAG * v) / MASS
        speeds.append(v)
    return np.array(speeds), np.array(pedals), np.array(brakes), driver


def p_only(**extra):
    values = dict(kp=0.2, ki=0.0, kd=0.0, kff_acceleration=0.0, dead_band=0.0)
    values.update(extra)
    return DriverParameters(**values)


def test_ports_and_feedthrough_follow_signals_doc():
    driver = Driver()
    assert driver.name == "driver"
    assert driver.input_names() == ["referenceSpeed", "referenceAcceleration", "referenceSpeedAhead", "vehicleSpeed"]
    assert driver.output_names() == ["pedal", "brakeForce"]
    assert [p.unit for p in driver.outputs] == ["1", "N"]
    for output in ("pedal", "brakeForce"):
        assert "vehicleSpeed" in driver.feedthrough[output]
        assert "referenceSpeed" in driver.feedthrough[output]
    assert driver.sample_time is None
    assert Driver(sample_time=0.05).sample_time == 0.05


def test_p_controller_step_response_matches_hand_calculation():
    # m dv/dt = F*kp*(r - v) - c*v: first order, v_ss = F kp r / (F kp + c), tau = m / (F kp + c)
    r, h, kp = 2.0, 0.01, 0.2
    speeds, pedals, _, _ = simulate(p_only(kp=kp), lambda t: r, t_end=40.0, h=h)
    assert pedals.max() <= 0.4 + 1e-12  # never saturated
    gain = PEDAL_FORCE * kp + DRAG
    v_ss = PEDAL_FORCE * kp * r / gain
    k = np.arange(1, len(speeds) + 1)
    exact_discrete = v_ss * (1 - (1 - h * gain / MASS) ** k)
    np.testing.assert_allclose(speeds, exact_discrete, rtol=1e-10, atol=1e-12)
    continuous = v_ss * (1 - np.exp(-k * h * gain / MASS))
    np.testing.assert_allclose(speeds, continuous, atol=2e-3 * r)
    assert v_ss == pytest.approx(r * 600 / 630)


def test_integral_action_removes_the_steady_state_error():
    params = DriverParameters(kp=0.2, ki=0.05, kd=0.0, kff_acceleration=0.0, dead_band=0.0)
    speeds, pedals, _, driver = simulate(params, lambda t: 2.0, t_end=120.0)
    assert speeds[-1] == pytest.approx(2.0, abs=1e-4)
    # at rest the pedal balances the drag: F*pedal = c*v
    assert pedals[-1] == pytest.approx(DRAG * 2.0 / PEDAL_FORCE, abs=1e-4)
    assert driver.integral == pytest.approx(DRAG * 2.0 / PEDAL_FORCE, abs=1e-4)


def test_anti_windup_limits_overshoot_of_a_saturating_step():
    # 0 -> 20 m/s: pedal saturates for ~30 s; without anti-windup the integrator winds up
    base = dict(kp=0.2, ki=0.05, kd=0.0, kff_acceleration=0.0, dead_band=0.0)
    overshoot = {}
    for mode in ("none", "clamping", "back_calculation"):
        speeds, pedals, brakes, _ = simulate(DriverParameters(anti_windup=mode, **base), lambda t: 20.0, 90.0)
        assert pedals.max() == 1.0
        overshoot[mode] = speeds.max() - 20.0
    assert overshoot["none"] > 5.0
    assert overshoot["clamping"] < 1.0
    assert overshoot["back_calculation"] < 1.0
    assert overshoot["clamping"] < 0.1 * overshoot["none"]


def test_clamping_freezes_the_integrator_while_saturated():
    driver = Driver(DriverParameters(kp=0.2, ki=0.05, kd=0.0, kff_acceleration=0.0))
    driver.initialize(0.0)
    for k in range(100):
        driver.set_inputs(np.array([30.0, 0.0, 30.0, 1.0]))  # error 29 m/s: u = 5.8, saturated
        driver.step(k * 0.01, 0.01)
    assert driver.integral == 0.0
    assert driver.get_outputs()[0] == 1.0


def test_pedal_and_brake_never_act_together():
    driver = Driver()
    driver.initialize(0.0)
    rng = np.random.default_rng(1)
    for k in range(5000):
        v_ref, v = rng.uniform(0, 30, 2)
        a_ref = rng.uniform(-3, 3)
        driver.set_inputs(np.array([v_ref, a_ref, v_ref + a_ref, v]))
        pedal, brake = driver.get_outputs()
        assert 0.0 <= pedal <= 1.0 and 0.0 <= brake <= driver.parameters.max_brake_force
        assert pedal == 0.0 or brake == 0.0
        driver.step(k * 0.01, 0.01)


def test_dead_band_and_brake_scaling():
    params = p_only(kp=0.1, dead_band=0.05, max_brake_force=4000.0)
    driver = Driver(params)
    driver.initialize(0.0)
    cases = [
        (10.0, 10.3, 0.0, 0.0),  # u = -0.03: inside the dead band, coast
        (10.0, 9.7, 0.0, 0.0),  # u = +0.03: inside
        (10.0, 8.0, 0.2 - 0.05, 0.0),  # u = +0.2 -> pedal 0.15
        (10.0, 13.0, 0.0, (0.3 - 0.05) * 4000.0),  # u = -0.3 -> brake 1000 N
        (10.0, 40.0, 0.0, 4000.0),  # saturated brake
    ]
    for v_ref, v, pedal, brake in cases:
        driver.set_inputs(np.array([v_ref, 0.0, v_ref, v]))
        assert driver.get_outputs()[0] == pytest.approx(pedal)
        assert driver.get_outputs()[1] == pytest.approx(brake)


def test_feed_forward_of_reference_acceleration_and_lookahead():
    driver = Driver(DriverParameters(kp=0.0, ki=0.0, kd=0.0, kff_acceleration=0.25, kff_lookahead=0.1, dead_band=0.0))
    driver.initialize(0.0)
    driver.set_inputs(np.array([5.0, 1.2, 6.0, 5.0]))
    assert driver.get_outputs()[0] == pytest.approx(0.25 * 1.2 + 0.1 * 1.0)


def test_derivative_acts_on_measurement_with_first_order_filter():
    kd, tf, h, slope = 0.5, 0.2, 0.01, 0.1  # measured speed ramps up at 0.1 m/s2: D term brakes
    params = DriverParameters(kp=0.0, ki=0.0, kd=kd, derivative_filter_s=tf, kff_acceleration=0.0,
                              dead_band=0.0, max_brake_force=1000.0)
    driver = Driver(params)
    driver.initialize(0.0)
    a = tf / (tf + h)  # backward-Euler filter pole
    for k in range(200):
        driver.set_inputs(np.array([20.0, 0.0, 20.0, 5.0 + slope * k * h]))
        expected_derivative = slope * (1 - a**k)  # d_k = a d_(k-1) + (1 - a) slope, d_0 = 0
        assert driver.get_outputs()[1] == pytest.approx(kd * expected_derivative * 1000.0, abs=1e-9)
        driver.step(k * h, h)
    assert expected_derivative == pytest.approx(slope * (1 - math.exp(-200 * h / tf)), rel=0.05)


def test_no_derivative_kick_on_a_reference_step():
    params = DriverParameters(kp=0.2, ki=0.0, kd=0.5, kff_acceleration=0.0, dead_band=0.0)
    driver = Driver(params)
    driver.initialize(0.0)
    for k in range(50):
        driver.set_inputs(np.array([5.0, 0.0, 5.0, 5.0]))
        driver.step(k * 0.01, 0.01)
    driver.set_inputs(np.array([6.0, 0.0, 6.0, 5.0]))  # reference jumps by 1 m/s
    assert driver.get_outputs()[0] == pytest.approx(0.2 * 1.0)


def test_set_inputs_is_repeatable_within_a_step():
    driver = Driver()
    driver.initialize(0.0)
    for k in range(10):
        driver.set_inputs(np.array([5.0, 0.5, 5.5, 4.0]))
        driver.step(k * 0.1, 0.1)
    driver.set_inputs(np.array([5.0, 0.5, 5.5, 4.5]))
    first = driver.get_outputs().copy()
    driver.set_inputs(np.array([5.0, 0.5, 5.5, 4.5]))
    np.testing.assert_array_equal(driver.get_outputs(), first)


def test_standstill_holds_the_brake_against_creep():
    driver = Driver()
    driver.initialize(0.0)
    hold = driver.parameters.hold_brake_force
    assert hold == 1500.0
    # reference 0, car nearly stopped -> hold
    driver.set_inputs(np.array([0.0, 0.0, 0.0, 0.2]))
    assert tuple(driver.get_outputs()) == (0.0, hold)
    driver.step(0.0, 0.1)
    assert driver.holding and driver.integral == 0.0
    # the car creeps a little: still held (no release on the vehicle speed alone)
    driver.set_inputs(np.array([0.0, 0.0, 0.0, 0.8]))
    assert tuple(driver.get_outputs()) == (0.0, hold)
    driver.step(0.1, 0.1)
    # the cycle starts to accelerate: release, pedal from feed-forward
    driver.set_inputs(np.array([0.0, 1.0, 1.0, 0.0]))
    pedal, brake = driver.get_outputs()
    assert brake == 0.0 and pedal > 0.0
    driver.step(0.2, 0.1)
    assert not driver.holding


def test_no_hold_while_the_car_still_rolls():
    driver = Driver(DriverParameters(kp=0.2, kd=0.0))
    driver.initialize(0.0)
    driver.set_inputs(np.array([0.0, 0.0, 0.0, 3.0]))  # reference stopped, car at 3 m/s
    pedal, brake = driver.get_outputs()
    assert pedal == 0.0
    assert brake == pytest.approx((0.2 * 3.0 - 0.01) * 5000.0)  # PID: u = -kp*3 = -0.6


@pytest.mark.parametrize(
    "field, value",
    [("kp", -1.0), ("ki", math.nan), ("derivative_filter_s", 0.0), ("dead_band", 1.0), ("anti_windup", "maybe"),
     ("max_brake_force", math.inf)],
)
def test_bad_parameters(field, value):
    with pytest.raises(ValueError, match=field):
        DriverParameters(**{field: value})
