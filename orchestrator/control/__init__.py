"""Python control blocks: the driver (PID) and the shift controller (state machine)."""

from orchestrator.control.driver import Driver, DriverParameters
from orchestrator.control.shift_controller import ShiftController, ShiftControllerParameters, ShiftEvent

__all__ = ["Driver", "DriverParameters", "ShiftController", "ShiftControllerParameters", "ShiftEvent"]
