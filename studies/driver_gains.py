"""Grid study behind the driver's default gains and the default schedule (docs/orchestrator.md).

Drives the paper's car over ECE-15 for each schedule rule x gain set and prints the
tracking and fuel figures, best RMS first. About 1 s per run.

    python studies/driver_gains.py [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import math
import tempfile
from pathlib import Path

from orchestrator.run import RunConfig, run_cycle
from orchestrator.schedules import engine_speed_rule, write_schedule
from orchestrator.vehicles import load_vehicle

RPM = math.pi / 30


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smaller grid")
    quick = parser.parse_args().quick
    spec = load_vehicle("paper")
    rules = [(1600, 4500), (1300, 2000)] if quick else [(1600, 4500), (1400, 3000), (1300, 2200), (1300, 2000)]
    gains = dict(kp=[0.2, 1.0, 2.2], ki=[0.05, 0.6], kd=[0.02, 0.3], kff_acceleration=[0.2, 1.0])
    if quick:
        gains = dict(kp=[0.2, 2.2], ki=[0.05, 0.6], kd=[0.3], kff_acceleration=[1.0])
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for low, high in rules:
            schedule = engine_speed_rule(spec.gear_ratios, float(spec.get("final_drive.ratio")),
                                         float(spec.get("body.wheel_radius_m")),
                                         engine_speed_low=low * RPM, engine_speed_high=high * RPM)
            path = write_schedule(schedule, Path(folder) / f"rule_{low}_{high}.toml")
            for values in itertools.product(*gains.values()):
                driver = dict(zip(gains, values))
                m = run_cycle(RunConfig(schedule=str(path), driver=driver)).metrics
                rows.append((m.rms_speed_error_kmh, m.distance_error_pct, m.fuel_economy_km_per_l,
                             m.shifts, m.hunting_events, f"{low}-{high} rpm", driver))
    print(f"{'RMS km/h':>9} {'dist %':>7} {'km/l':>6} {'shifts':>6} {'hunt':>4}  upshift rule   gains")
    for rms, dist, economy, shifts, hunting, rule, driver in sorted(rows, key=lambda row: row[0]):
        print(f"{rms:9.3f} {dist:7.2f} {economy:6.2f} {shifts:6d} {hunting:4d}  {rule:13}  {driver}")


if __name__ == "__main__":
    main()
