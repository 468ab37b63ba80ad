"""Figures of the design: acceleration curves (paper Fig. 2) and designed schedules (Fig. 3, 4).

Speeds in km/h, pedal in %, acceleration in m/s2 on the axes; PNG through matplotlib's Agg
canvas (``Figure`` without pyplot), written beside the target and renamed.
"""

from __future__ import annotations

from pathlib import Path

from orchestrator.atomic import atomic_write
from orchestrator.schedules.acceleration import AccelerationCurves
from orchestrator.schedules.schedule import ShiftSchedule
from orchestrator.units import KMH_PER_MS


def plot_acceleration_curves(curves: AccelerationCurves, path: str | Path,
                             pedals: tuple[float, ...] = (1.0, 0.5)) -> Path:
    """a_n(v) per gear at ``pedals`` (1): the first solid, the others dashed, dotted."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 4.5), layout="constrained")
    axes = figure.add_subplot()
    styles = ("-", "--", ":", "-.")
    for number, pedal in enumerate(pedals):
        p = int(abs(curves.pedal - pedal).argmin())
        for g, speed in enumerate(curves.speed):
            axes.plot(speed * KMH_PER_MS, curves.acceleration[g, p], styles[number % len(styles)],
                      color=f"C{g}", label=f"gear {g + 1}, {curves.pedal[p] * 100:g} % pedal")
    axes.axhline(0.0, color="0.5", linewidth=0.8)
    axes.set(title="Acceleration curves, converter locked (eq. 13-15)", xlabel="vehicle speed (km/h)",
             ylabel="acceleration (m/s2)")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=7, ncols=2)
    return _save(figure, path)


def plot_schedule(schedule: ShiftSchedule, path: str | Path, title: str = "") -> Path:
    """Shift map: pedal (%) over vehicle speed (km/h), upshift solid, downshift dashed.

    A schedule over acceleration gets one panel per acceleration breakpoint.
    """
    from matplotlib.figure import Figure

    slices = [schedule.at(float(a)) for a in schedule.acceleration]
    figure = Figure(figsize=(8 if len(slices) == 1 else 3.2 * len(slices), 4.5), layout="constrained")
    panels = figure.subplots(1, len(slices), sharey=True, squeeze=False)[0]
    for axes, lines, label in zip(panels, slices, _labels(schedule)):
        for i in range(lines.gears - 1):
            axes.plot(lines.upshift[i, 0] * KMH_PER_MS, lines.pedal * 100, "-", color=f"C{i}",
                      label=f"{i + 1}->{i + 2}")
            axes.plot(lines.downshift[i, 0] * KMH_PER_MS, lines.pedal * 100, "--", color=f"C{i}",
                      label=f"{i + 2}->{i + 1}")
        axes.set(title=label, xlabel="vehicle speed (km/h)")
        axes.grid(True, alpha=0.3)
    panels[0].set_ylabel("pedal (%)")
    panels[-1].legend(fontsize=7, ncols=2)
    figure.suptitle(title or f"Shift schedule {schedule.name}: upshift solid, downshift dashed")
    return _save(figure, path)


def _labels(schedule: ShiftSchedule) -> list[str]:
    if not schedule.depends_on_acceleration:
        return [""]
    return [f"acceleration {a:g} m/s2" for a in schedule.acceleration]


def _save(figure, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as tmp:
        figure.savefig(tmp, format="png", dpi=120)
    return path
