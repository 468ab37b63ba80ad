"""Cost of designing the shift schedules of the paper's 5-speed car (paper section III).

Timed, each the median of ``--repeats`` runs after one warm-up:

* baseline: one evaluation of all acceleration curves, eq. (13), 5 gears x 11 pedals x 50 speeds
  (``acceleration_curves``), the unit of work both designs are made of;
* ``design_dynamic``: best acceleration, 4 pairs x 11 pedals, scan + brentq per point;
* ``design_economy``: best fuel economy, plain (fixed point on the quartic of eq. 26);
* ``design_economy_3p``: three-parameter, 4 pairs x 5 accelerations x 11 pedals.

The vehicle is loaded and its ``LockedDriveline`` built once, outside the timings. Run from the
project root::

    python benchmarks/design.py [--json] [--repeats 15]
"""

from __future__ import annotations

import argparse
import json
import platform

from timing import median_ms  # benchmarks/timing.py, beside this script
from orchestrator.schedules.acceleration import acceleration_curves, design_dynamic
from orchestrator.schedules.economy import design_economy, design_economy_3p
from orchestrator.schedules.locked_driveline import LockedDriveline
from orchestrator.vehicles import load_vehicle


def main() -> None:
    options = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    options.add_argument("--repeats", type=int, default=15)
    options.add_argument("--json", action="store_true")
    args = options.parse_args()
    car = LockedDriveline.from_spec(load_vehicle("paper"))
    figures = {
        "baseline_acceleration_curves_ms": median_ms(lambda: acceleration_curves(car), args.repeats),
        "design_dynamic_ms": median_ms(lambda: design_dynamic(car), args.repeats),
        "design_economy_ms": median_ms(lambda: design_economy(car), args.repeats),
        "design_economy_3p_ms": median_ms(lambda: design_economy_3p(car), args.repeats),
        "python": platform.python_version(),
        "repeats": args.repeats,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    base = figures["baseline_acceleration_curves_ms"]
    print(f"paper car, 5 gears, 11 pedal positions; median of {args.repeats} runs (ms)")
    for key, label in (("baseline_acceleration_curves_ms", "all acceleration curves (baseline)"),
                       ("design_dynamic_ms", "design_dynamic"), ("design_economy_ms", "design_economy"),
                       ("design_economy_3p_ms", "design_economy_3p")):
        print(f"  {label:36s} {figures[key]:8.2f} ms  {figures[key] / base:6.1f} x baseline")


if __name__ == "__main__":
    main()
