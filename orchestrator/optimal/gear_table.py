"""The ``shift`` block that plays a gear time table: the shift controller's ports, no logic."""

from __future__ import annotations

import numpy as np

from orchestrator.component import Port, PythonBlock
from orchestrator.control import ShiftController
from orchestrator.control.shift_controller import ShiftEvent


class GearTable(PythonBlock):
    """Gear ``gears[k]`` from ``time_s[k]`` (s) on, held; the shift controller's inputs, unused.

    Like the controller, the gear is a state: ``step(t, h)`` sets the gear of ``t + h``.
    """

    inputs = ShiftController.inputs
    feedthrough: dict[str, tuple[str, ...]] = {}

    def __init__(self, time_s: np.ndarray, gears: np.ndarray, name: str = "shift"):
        self.time_s = np.asarray(time_s, float)
        self.gears = np.asarray(gears, int)
        if self.time_s.shape != self.gears.shape or len(self.time_s) < 1 or np.any(np.diff(self.time_s) <= 0):
            raise ValueError(f"{name}: a gear table needs as many gears as strictly increasing times")
        self.outputs = (Port("gear", "1", "engaged gear, 1..n", kind="Integer", start=float(self.gears[0])),)
        super().__init__(name)
        self.initialize(float(self.time_s[0]))

    def gear_at(self, time: float) -> int:
        k = int(np.searchsorted(self.time_s, time + 1e-9, side="right")) - 1
        return int(self.gears[max(k, 0)])

    def initialize(self, start_time: float) -> None:
        self.events: list[ShiftEvent] = []
        self.y[0] = self.gear_at(start_time)

    def step(self, time: float, step_size: float) -> None:
        gear = self.gear_at(time + step_size)
        if gear != self.y[0]:
            self.events.append(ShiftEvent(time + step_size, int(self.y[0]), gear, "table"))
        self.y[0] = gear
