"""An open-loop result as Simulink logs ``sldemo_autotrans``: at the chart instants, with US-unit columns.

Simulink logs the example at the shift chart's sample instants t_k (every 40 ms), with the
values after the chart has run at t_k. In the master's record the row at t holds the plant's
signals at t, but the outputs the discrete Python blocks (the chart ``shift``, the manoeuvre
source ``inputs``) computed at t appear one macro step later, in the row at t + h (Gauss-Seidel:
the plant already uses them over [t, t + h]). So the view takes the plant's signals from the
row at t_k and the blocks' outputs from the row at t_k + h.

The plant's algebraic outputs at t_k (torques) are those at the state of t_k with the inputs
held over the step before, so at a shift instant the torques are logged one chart step late
(Simulink evaluates them with the new gear at once); compare with a time tolerance of 0.04 s.
"""

from __future__ import annotations

import numpy as np

from orchestrator.component import Component
from orchestrator.results import Result
from orchestrator.units import MS_PER_MPH, NM_PER_LBF_FT, RPM_PER_RAD_S

BLOCKS = ("inputs", "shift")  #: the discrete Python blocks of the open-loop car

#: column -> (signal, factor from SI, unit)
US_COLUMNS = {
    "engine_speed_rpm": ("engine.speed", RPM_PER_RAD_S, "rpm"),
    "vehicle_speed_mph": ("vehicle.speed", 1.0 / MS_PER_MPH, "mph"),
    "gear": ("shift.gear", 1.0, "1"),
    "throttle_pct": ("inputs.pedal", 100.0, "%"),
    "impeller_torque_lbf_ft": ("converter.impellerTorque", 1.0 / NM_PER_LBF_FT, "lbf.ft"),
    "output_torque_lbf_ft": ("vehicle.outputTorque", 1.0 / NM_PER_LBF_FT, "lbf.ft"),
    "transmission_speed_rpm": ("vehicle.outputSpeed", RPM_PER_RAD_S, "rpm"),
}


def chart_period(shift: Component, step_size: float) -> float:
    """The shift chart's sample time (s), or the macro step if it steps with every one."""
    return shift.sample_time if shift.sample_time is not None else step_size


def log_view(result: Result, period: float, step_size: float, blocks: tuple[str, ...] = BLOCKS) -> Result:
    """Rows at the instants k * ``period`` that have a row one ``step_size`` later; US columns added."""
    every = round(period / step_size)
    rows = np.arange(0, len(result.signals) - 1, every)
    frame = result.signals.iloc[rows].reset_index(drop=True)
    after = result.signals.iloc[rows + 1].reset_index(drop=True)
    for column in frame.columns:
        if column.partition(".")[0] in blocks:
            frame[column] = after[column]
    units = dict(result.units)
    for column, (signal, factor, unit) in US_COLUMNS.items():
        if signal in frame:
            frame[column] = frame[signal] * factor
            units[column] = unit
    metadata = {**result.metadata, "log": {"period_s": period, "as": "Simulink sldemo_autotrans logging"}}
    return Result(frame, units, metadata)
