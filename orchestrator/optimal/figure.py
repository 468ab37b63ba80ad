"""The figure of ``driveline optimal``: the cycle's speed, and the optimal gears against the schedules'."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.atomic import atomic_write
from orchestrator.optimal.model import Trace
from orchestrator.units import KMH_PER_MS


def plot_gears(trace: Trace, gears: dict[str, np.ndarray], path: str | Path) -> Path:
    """Speed (km/h) over time, and each named gear sequence (one gear per interval) as steps."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(9, 5), layout="constrained")
    speed, gear_axes = figure.subplots(2, 1, sharex=True, height_ratios=(1, 2))
    speed.plot(trace.time_s, trace.speed * KMH_PER_MS, color="k")
    speed.set(ylabel="speed (km/h)", title="Fuel-optimal gears (DP) against the schedules' closed-loop gears")
    for number, (name, sequence) in enumerate(gears.items()):
        offset = 0.12 * (number - (len(gears) - 1) / 2)  # side by side where they agree
        gear_axes.step(trace.time_s, np.append(sequence, sequence[-1]) + offset, where="post",
                       color=f"C{number}", label=name, linewidth=2.0 if name == "optimal" else 1.0)
    gear_axes.set(xlabel="time (s)", ylabel="gear")
    gear_axes.legend(loc="best")
    for axes in (speed, gear_axes):
        axes.grid(True, alpha=0.3)
    path = Path(path)
    with atomic_write(path) as tmp:
        figure.savefig(tmp, format="png", dpi=120)
    return path
