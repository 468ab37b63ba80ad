"""The design methods (paper III, eq. 13-26) against a worked case with its own reference model.

A small four-speed car with a three-point torque map and a Willans-line fuel map
(fuel = c0 + c1 w + c2 T + k w T, which a bilinear table reproduces exactly) is designed by the
project's methods and, independently, by a reference written here from the paper's equations
with numpy and scipy only: it imports nothing from ``orchestrator`` (the project objects below
are only the inputs handed to the code under test).

The reference follows the paper and the choices docs/design.md documents: the comparison range
of a pair is the higher gear's lowest speed (idle) .. the lower gear's top speed; the upshift is
that lowest speed if the higher gear is already at least as good there, else the first crossing,
else the lower gear's top speed (paper III.A); BSFC is sampled at 40 speeds over the gear's range
and fitted by a quadratic (eq. 25); the buffer zone is A = 0.40 (eq. 17-18), "robust" against the
pair's lowest upshift speed, or "per-pedal".
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy.optimize import brentq

# --- the worked car, in plain numbers -------------------------------------------------------
RPM = np.pi / 30  # rad/s per rpm
IDLE, TOP = 1000 * RPM, 5000 * RPM  # rad/s, the design's engine speed range
TORQUE_SPEED = np.array([1000.0, 3000.0, 5000.0]) * RPM
TORQUE_PEDAL = np.array([0.0, 0.5, 1.0])
TORQUE = np.array([[-5.0, -10.0, -15.0], [60.0, 80.0, 20.0], [100.0, 140.0, 60.0]])  # N m
C0, C1, C2, K = 1e-4, 1e-6, 2e-6, 6.5e-8  # kg/s, per rad/s, per N m, kg/J: fuel = C0 + C1 w + C2 T + K w T
RATIOS, FD, ETA = np.array([3.0, 2.0, 1.4, 1.0]), 4.0, 0.9
M, RW, JW, J = 1000.0, 0.3, 2.0, 0.2  # kg, m, kg m2 (wheels), kg m2 (engine side)
R0, R1, R2 = 150.0, 8.0, 0.4  # road load N, N s/m, N s2/m2
A_BUFFER = 0.40
PEDALS = (0.5, 1.0)  # on torque-map rows: the reference reads a row with np.interp


# --- the reference: paper eq. (13)-(26), numpy/scipy only -----------------------------------
def ratio(n):
    return RATIOS[n - 1] * FD


def delta(n):  # eq. (14)
    return 1 + JW / (M * RW**2) + J * ratio(n) ** 2 * ETA / (M * RW**2)


def omega(n, v):  # eq. (15) inverted, rad/s
    return np.asarray(v) * ratio(n) / RW


def speed_range(n):
    return IDLE * RW / ratio(n), TOP * RW / ratio(n)


def torque(pedal, w):
    return np.interp(w, TORQUE_SPEED, TORQUE[list(TORQUE_PEDAL).index(pedal)])


def road(v):
    v = np.asarray(v)
    return R0 + R1 * v + R2 * v * v


def accel(n, pedal, v):  # eq. (13), F_b = 0
    return (torque(pedal, omega(n, v)) * ratio(n) * ETA / RW - road(v)) / (delta(n) * M)


def upshift_rule(difference, low, high):
    """Upshift speed and rule from ``difference`` (> 0 where gear n is better) on [low, high]."""
    if difference(low) <= 0:
        return low, "higher gear's lowest speed"
    v = np.linspace(low, high, 2001)
    d = difference(v)
    below = np.flatnonzero(d <= 0)
    if not below.size:
        return high, "lower gear's top speed"
    k = below[0]
    return brentq(lambda x: float(difference(x)), v[k - 1], v[k], xtol=1e-12), "crossing"


def dynamic_upshift(n, pedal):  # eq. (16)
    return upshift_rule(lambda v: accel(n, pedal, v) - accel(n + 1, pedal, v),
                        speed_range(n + 1)[0], speed_range(n)[1])


@functools.cache
def bsfc_fit(n, pedal):  # eq. (25) on 40 speeds over the gear's range
    v = np.linspace(*speed_range(n), 40)
    w, t = omega(n, v), torque(pedal, omega(n, v))
    assert np.all(t > 0)
    return np.polyfit(v, (C0 + C1 * w + C2 * t + K * w * t) / (t * w), 2)


def fuel_per_second(n, pedal, v, a):  # eq. (19) in SI (kg/s): g_e v (F_r + F_a + delta m a) / eta
    return np.polyval(bsfc_fit(n, pedal), v) * v * (road(v) + delta(n) * M * a) / ETA


def economy_upshift(n, pedal, a):  # eq. (23)-(24), solved directly (not through the quartic)
    return upshift_rule(lambda v: fuel_per_second(n + 1, pedal, v, a) - fuel_per_second(n, pedal, v, a),
                        speed_range(n + 1)[0], speed_range(n)[1])


def economy_fixed_point(n, pedal):
    """The plain economy schedule's point: a = a_n(v*, pedal) at the shift speed v* itself."""
    v = speed_range(n + 1)[0]
    for _ in range(100):
        new, rule = economy_upshift(n, pedal, accel(n, pedal, v))
        if abs(new - v) < 1e-10:
            break
        v = new
    return new, rule, accel(n, pedal, new)


def lines(raw, rule):
    """Upshift lines raised to be non-decreasing over pairs (axis 0), and the eq. (18) downshift."""
    up = np.maximum.accumulate(raw, axis=0)
    if rule == "per-pedal":
        return up, (1 - A_BUFFER) * up
    lowest = up.reshape(len(up), -1).min(axis=1)
    return up, np.broadcast_to(((1 - A_BUFFER) * lowest).reshape((-1,) + (1,) * (up.ndim - 1)), up.shape)


# --- the project, fed the same car --------------------------------------------------------------
@pytest.fixture(scope="module")
def car():
    from orchestrator.schedules.engine_maps import EngineMaps
    from orchestrator.schedules.locked_driveline import LockedDriveline

    fuel_speed, fuel_torque = np.array([IDLE, TOP]), np.array([0.0, 150.0])
    fuel = (C0 + C1 * fuel_speed[:, None] + C2 * fuel_torque[None, :]
            + K * fuel_speed[:, None] * fuel_torque[None, :])
    maps = EngineMaps(TORQUE_PEDAL, TORQUE_SPEED, TORQUE, False, fuel_speed, fuel_torque, fuel, True, IDLE, TOP)
    return LockedDriveline(maps, RATIOS, FD, ETA, M, RW, JW, J, R0, R1, R2)


def test_the_reference_car_by_hand():
    # delta_1 = 1 + 2/90 + 0.2 * 12^2 * 0.9 / 90 = 1.31111...; 2nd gear from 1000 rpm: v = 104.72 * 0.3 / 8
    assert delta(1) == pytest.approx(1 + 2 / 90 + 0.288, rel=1e-12)
    assert speed_range(2)[0] == pytest.approx(1000 * np.pi / 30 * 0.3 / 8, rel=1e-12)
    # 1st at 1000 rpm, full pedal: (100 * 12 * 0.9 / 0.3 - 150 - 8 v - 0.4 v^2) / (delta_1 * 1000)
    v = speed_range(1)[0]
    assert accel(1, 1.0, v) == pytest.approx((3600 - 150 - 8 * v - 0.4 * v * v) / (delta(1) * 1000), rel=1e-12)


def test_locked_driveline_matches_the_reference(car):
    v = np.linspace(2.0, 30.0, 15)
    for n in range(1, 5):
        assert car.rotating_mass_factor(n) == pytest.approx(delta(n), rel=1e-12)
        assert car.speed_range(n) == pytest.approx(speed_range(n), rel=1e-12)
        for pedal in PEDALS:
            inside = (v >= speed_range(n)[0]) & (v <= speed_range(n)[1])
            assert car.acceleration(n, pedal, v[inside]) == pytest.approx(accel(n, pedal, v[inside]), rel=1e-10)


@pytest.mark.parametrize("pair", [1, 2, 3])
@pytest.mark.parametrize("pedal", PEDALS)
def test_dynamic_crossing_matches_the_reference(car, pair, pedal):
    from orchestrator.schedules.acceleration import best_acceleration_upshift

    expected, rule = dynamic_upshift(pair, pedal)
    assert rule == "crossing"  # the worked car has a true crossing for every pair and pedal
    speed, case = best_acceleration_upshift(car, pair, pedal)
    assert (speed, case) == (pytest.approx(expected, abs=1e-6), rule)


@pytest.mark.parametrize("downshift", ["robust", "per-pedal"])
def test_dynamic_schedule_and_buffer_zone_match_the_reference(car, downshift):
    from orchestrator.schedules.acceleration import design_dynamic

    raw = np.array([[dynamic_upshift(n, p)[0] for p in PEDALS] for n in (1, 2, 3)])
    up, down = lines(raw, downshift)
    schedule = design_dynamic(car, pedal=PEDALS, buffer_zone=A_BUFFER, downshift=downshift).schedule
    assert schedule.upshift[:, 0] == pytest.approx(up, abs=1e-6)
    assert schedule.downshift[:, 0] == pytest.approx(down, abs=1e-6)
    # the description names the rule it used
    assert ("at each pedal" in schedule.description) == (downshift == "per-pedal")
    assert ("lowest upshift speed" in schedule.description) == (downshift == "robust")


@pytest.mark.parametrize("pair", [1, 2, 3])
def test_dynamic_at_zero_pedal_matches_the_reference(car, pair):
    from orchestrator.schedules.acceleration import best_acceleration_upshift

    # engine braking: more of it in the lower gear, so the higher gear is better from its idle speed
    expected, rule = dynamic_upshift(pair, 0.0)
    assert rule == "higher gear's lowest speed"
    assert best_acceleration_upshift(car, pair, 0.0) == (pytest.approx(expected, abs=1e-9), rule)


def test_bsfc_fit_matches_the_reference(car):
    from orchestrator.schedules.economy import fit_bsfc

    for n in range(1, 5):
        for pedal in PEDALS:
            assert fit_bsfc(car, n, pedal).coefficients == pytest.approx(bsfc_fit(n, pedal), rel=1e-9)


# acceleration moves the crossings: at zero acceleration the 3->4 upshift at full pedal is 22.37 m/s,
# at 1 m/s2 20.98 m/s (the lower gear's larger delta_n makes it pay more to accelerate)
@pytest.mark.parametrize("acceleration", [0.0, 0.5, 1.0])
@pytest.mark.parametrize("pair", [1, 2, 3])
@pytest.mark.parametrize("pedal", PEDALS)
def test_economy_root_with_the_acceleration_term_matches_the_reference(car, acceleration, pair, pedal):
    from orchestrator.schedules.economy import fit_bsfc, upshift_at_acceleration

    expected, rule = economy_upshift(pair, pedal, acceleration)
    speed, case = upshift_at_acceleration(car, pair, fit_bsfc(car, pair, pedal), fit_bsfc(car, pair + 1, pedal),
                                          acceleration)
    assert (speed, case) == (pytest.approx(expected, abs=1e-6), rule)


def test_the_acceleration_term_moves_the_economy_roots():
    # the case above is a real test of eq. (19)'s delta_n m a term: without it the roots would not move
    for pedal in PEDALS:
        still, moving = economy_upshift(3, pedal, 0.0), economy_upshift(3, pedal, 1.0)
        assert still[1] == moving[1] == "crossing"
        assert still[0] - moving[0] > 0.5  # m/s


@pytest.mark.parametrize("pair", [1, 2, 3])
@pytest.mark.parametrize("pedal", PEDALS)
def test_plain_economy_fixed_point_matches_the_reference(car, pair, pedal):
    from orchestrator.schedules.economy import economy_upshift as project_upshift

    expected, rule, acceleration = economy_fixed_point(pair, pedal)
    speed, case, used = project_upshift(car, pair, pedal)
    assert (speed, case) == (pytest.approx(expected, abs=1e-5), rule)
    assert used == pytest.approx(acceleration, abs=1e-5)


@pytest.mark.parametrize("downshift", ["robust", "per-pedal"])
def test_three_parameter_schedule_at_two_accelerations_matches_the_reference(car, downshift):
    from orchestrator.schedules.economy import design_economy_3p

    accelerations = (0.0, 1.0)
    raw = np.array([[[economy_upshift(n, p, a)[0] for p in PEDALS] for a in accelerations] for n in (1, 2, 3)])
    rules = np.array([[[economy_upshift(n, p, a)[1] for p in PEDALS] for a in accelerations] for n in (1, 2, 3)])
    up, down = lines(raw, downshift)
    design = design_economy_3p(car, pedal=PEDALS, acceleration=accelerations, buffer_zone=A_BUFFER,
                               downshift=downshift)
    assert list(design.schedule.acceleration) == list(accelerations)
    assert design.raw_upshift == pytest.approx(raw, abs=1e-6)
    assert (design.cases == rules).all()
    assert design.schedule.upshift == pytest.approx(up, abs=1e-6)
    assert design.schedule.downshift == pytest.approx(down, abs=1e-6)
    # the two acceleration slices differ (3->4 at full pedal by 1.4 m/s): the schedule has three parameters
    assert design.schedule.upshift[2, 0, 1] - design.schedule.upshift[2, 1, 1] > 1.0


@pytest.mark.parametrize("pair", [1, 2, 3])
def test_economy_without_positive_torque_upshifts_at_the_higher_gears_lowest_speed(car, pair):
    from orchestrator.schedules.economy import economy_upshift as project_upshift
    from orchestrator.schedules.economy import fit_bsfc, upshift_at_acceleration

    # at zero pedal the worked map gives -5..-15 N m: no BSFC to fit, the engine in overrun in both
    # gears burns less turning slower (docs/design.md): the higher gear's idle speed
    assert np.all(TORQUE[0] < 0)
    assert fit_bsfc(car, pair, 0.0) is None
    expected = speed_range(pair + 1)[0]
    assert upshift_at_acceleration(car, pair, None, None, 0.5) == (pytest.approx(expected, rel=1e-12),
                                                                  "higher gear's lowest speed")
    speed, case, _ = project_upshift(car, pair, 0.0)
    assert (speed, case) == (pytest.approx(expected, rel=1e-12), "higher gear's lowest speed")


def test_plain_economy_schedule_matches_the_reference(car):
    from orchestrator.schedules.economy import DEFAULT_ACCELERATION, design_economy

    raw = np.array([[economy_fixed_point(n, p)[0] for p in PEDALS] for n in (1, 2, 3)])
    up, down = lines(raw, "robust")
    schedule = design_economy(car, pedal=PEDALS, buffer_zone=A_BUFFER).schedule
    assert not schedule.depends_on_acceleration
    assert schedule.upshift[:, 0] == pytest.approx(up, abs=1e-5)
    assert schedule.downshift[:, 0] == pytest.approx(down, abs=1e-5)
    # docs/design.md: the three-parameter schedule's default acceleration grid
    assert DEFAULT_ACCELERATION == (0.0, 0.25, 0.5, 0.75, 1.0)
