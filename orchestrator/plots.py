"""Plots of a run's result: the drive-cycle panels of the paper's Fig. 6-10, one PNG each.

Signals are SI in the result; each panel converts to the units engineers read (km/h, rpm,
%, g/s) and labels its axes with them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from orchestrator.atomic import atomic_write
from orchestrator.results import Result
from orchestrator.units import KMH_PER_MS, RPM_PER_RAD_S


@dataclass(frozen=True)
class _Curve:
    signal: str
    label: str
    scale: float = 1.0
    right: bool = False  # on a second y axis
    step: bool = False


@dataclass(frozen=True)
class _Panel:
    file: str
    title: str
    left: str
    curves: tuple[_Curve, ...]
    right: str = ""


_PANELS = (
    _Panel("speed.png", "Vehicle speed", "speed (km/h)", (
        _Curve("cycle.speed", "reference", KMH_PER_MS),
        _Curve("vehicle.speed", "vehicle", KMH_PER_MS),
    )),
    _Panel("gear.png", "Gear", "gear", (_Curve("shift.gear", "gear", step=True),)),
    _Panel("engine_speed.png", "Engine speed", "engine speed (rpm)", (
        _Curve("engine.speed", "engine", RPM_PER_RAD_S),
    )),
    _Panel("pedal_brake.png", "Pedal and brake", "pedal (%)", (
        _Curve("driver.pedal", "pedal", 100.0),
        _Curve("driver.brakeForce", "brake force", 1e-3, right=True),
    ), right="brake force (kN)"),
    _Panel("fuel.png", "Fuel", "fuel mass flow (g/s)", (
        _Curve("engine.fuelMassFlow", "mass flow", 1e3),
        _Curve("engine.fuelMass", "fuel used", 1e3, right=True),
    ), right="fuel used (g)"),
)


def plot_drive_cycle(result: Result, out_dir: str | Path) -> list[Path]:
    """Write one PNG per drive-cycle panel whose signals are in ``result``; return their paths."""
    out_dir = Path(out_dir)
    return [_plot_panel(result.signals, panel, out_dir / panel.file) for panel in _PANELS if _has_any(result, panel)]


def _has_any(result: Result, panel: _Panel) -> bool:
    return any(curve.signal in result.signals for curve in panel.curves)


def _plot_panel(signals: pd.DataFrame, panel: _Panel, path: Path) -> Path:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 3.5), layout="constrained")
    left = figure.add_subplot()
    right = left.twinx() if any(c.right and c.signal in signals for c in panel.curves) else None
    time = signals["time"].to_numpy()
    lines = []
    for number, curve in enumerate(c for c in panel.curves if c.signal in signals):
        axes = right if curve.right else left
        values = signals[curve.signal].to_numpy() * curve.scale
        draw = axes.step if curve.step else axes.plot
        kwargs = {"where": "post"} if curve.step else {}
        lines += draw(time, values, color=f"C{number}", label=curve.label, **kwargs)
    left.set(title=panel.title, xlabel="time (s)", ylabel=panel.left)
    left.grid(True, alpha=0.3)
    if right is not None:
        right.set_ylabel(panel.right)
    if len(lines) > 1:
        left.legend(handles=lines, loc="best")
    with atomic_write(path) as tmp:
        figure.savefig(tmp, format="png", dpi=120)
    return path
