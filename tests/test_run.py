"""The paper's car driving cycles in co-simulation: tracking, no hunting, every cycle to the end."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator.cycles import load_cycle
from orchestrator.metrics import hunting_events
from orchestrator.run import RunConfig, run_cycle

CYCLES = ["ECE-15", "EUDC", "NEDC", "WLTC-3b", "UDDS", "FTP-75", "HWFET", "US06"]


@pytest.fixture(scope="module")
def ece15():
    return run_cycle(RunConfig(cycle="ECE-15"))


def test_the_papers_car_follows_ece15(ece15):
    signals = ece15.result.signals
    t, v, v_ref = (signals[name].to_numpy() for name in ("time", "vehicle.speed", "cycle.speed"))
    # independent of the metrics module: trapezoid distances and time-weighted RMS by hand
    distance, reference = np.trapezoid(v, t), np.trapezoid(v_ref, t)
    assert reference == pytest.approx(1014.6, abs=0.1)  # R83 table, data README
    assert abs(distance / reference - 1) * 100 <= 0.5
    rms_kmh = np.sqrt(np.trapezoid(((v - v_ref) * 3.6) ** 2, t) / (t[-1] - t[0]))
    assert rms_kmh <= 0.5
    assert ece15.metrics.rms_speed_error_kmh == pytest.approx(rms_kmh, rel=1e-9)


def test_no_gear_hunting_and_no_negative_speed_on_ece15(ece15):
    signals = ece15.result.signals
    gear = signals["shift.gear"].to_numpy()
    t = signals["time"].to_numpy()
    changes = np.flatnonzero(np.diff(gear))
    for a, b in zip(changes, changes[1:]):  # no shift reversed within 2 s
        reversed_ = np.sign(gear[a + 1] - gear[a]) != np.sign(gear[b + 1] - gear[b])
        assert not (reversed_ and t[b + 1] - t[a + 1] < 2.0), f"hunting at t = {t[a + 1]:.2f} s"
    assert hunting_events(t, gear) == 0
    assert signals["vehicle.speed"].min() >= -1e-9
    assert set(np.unique(gear)) <= {1, 2, 3, 4, 5}


def test_energy_and_fuel_are_consistent(ece15):
    signals = ece15.result.signals
    t = signals["time"].to_numpy()
    # the fuel state is the integral of the fuel flow (engine FMU), to the integration error
    burnt = np.trapezoid(signals["engine.fuelMassFlow"].to_numpy(), t)
    assert signals["engine.fuelMass"].iloc[-1] == pytest.approx(burnt, rel=1e-3)
    # fuel economy eq. (27): distance over fuel volume, diesel 0.832 kg/l
    litres = signals["engine.fuelMass"].iloc[-1] / 0.832
    km = np.trapezoid(signals["vehicle.speed"].to_numpy(), t) / 1000
    assert ece15.metrics.fuel_economy_km_per_l == pytest.approx(km / litres, rel=1e-9)


def test_a_run_is_a_value(ece15):
    again = run_cycle(RunConfig(cycle="ECE-15"))
    assert again.result.signals.equals(ece15.result.signals)
    metadata = ece15.result.metadata
    assert metadata["run"]["cycle"] == "ECE-15" and metadata["complete"]
    assert set(metadata["fmus"]) == {"engine", "converter", "vehicle"}
    engine = metadata["fmus"]["engine"]
    assert engine["fmi_version"] == "2.0" and engine["guid"].startswith("{")
    assert len(engine["sha256"]) == 64 and engine["generation_tool"].startswith("driveline")
    # the gear feeds the vehicle's turbine speed through, so the shift controller comes before
    # the driver-engine-vehicle-converter cycle, which runs in declaration order
    assert metadata["config"]["order"] == ["cycle", "shift", "driver", "engine", "vehicle", "converter"]
    assert ece15.result.units["vehicle.speed"] == "m/s" and ece15.result.units["engine.speed"] == "rad/s"


def test_jacobi_gives_nearly_the_same_drive(ece15):
    jacobi = run_cycle(RunConfig(cycle="ECE-15", algorithm="jacobi"))
    difference = jacobi.result.signals["vehicle.speed"] - ece15.result.signals["vehicle.speed"]
    assert 0 < np.abs(difference).max() * 3.6 < 1.0  # km/h: different coupling, same car
    assert jacobi.metrics.rms_speed_error_kmh <= 0.5


@pytest.mark.parametrize("name", CYCLES)
def test_every_cycle_runs_to_the_end(name):
    output = run_cycle(RunConfig(cycle=name))
    cycle = load_cycle(name)
    signals = output.result.signals
    assert signals["time"].iloc[-1] == pytest.approx(cycle.duration_s)
    assert output.result.complete
    assert signals["vehicle.speed"].min() >= -1e-9
    assert np.isfinite(signals.to_numpy()).all()
