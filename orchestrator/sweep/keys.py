"""Run keys: a hash of everything that decides a run's numbers, so that a sweep knows the runs it has.

The key is the SHA-256 of canonical JSON (sorted keys, no spaces, floats as Python writes them,
exact) of: the vehicle's values, the cycle's samples, the schedule's lines, the FMUs' SHA-256
by role, the macro step, the algorithm, whether the WOT test runs, and the package version (the
code and its defaults). Names (of the vehicle variant, the cycle, the schedule) are not in it.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping

from orchestrator import __version__
from orchestrator.cycles import DriveCycle
from orchestrator.schedules import ShiftSchedule
from orchestrator.vehicles import VehicleSpec


def run_key(vehicle: VehicleSpec, cycle: DriveCycle, schedule: ShiftSchedule, fmu_sha256: Mapping[str, str],
            step_s: float, algorithm: str, wot: bool) -> str:
    """The run's key (64 hex digits)."""
    payload = {
        "vehicle": vehicle.data,
        "cycle": {"time_s": cycle.time_s.tolist(), "speed_m_s": cycle.speed_m_s.tolist()},
        "schedule": {name: getattr(schedule, name).tolist()
                     for name in ("pedal", "acceleration", "upshift", "downshift")},
        "fmus": dict(fmu_sha256),
        "step_s": step_s,
        "algorithm": algorithm,
        "wot": wot,
        "version": __version__,
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()
