"""Drive cycles: the built-in regulatory speed traces, a CSV loader and the ``cycle`` block."""

from orchestrator.cycles.cycle import CYCLE_NAMES, CycleError, DriveCycle, list_cycles, load_cycle, read_cycle_csv
from orchestrator.cycles.source import CycleSource

__all__ = ["CYCLE_NAMES", "CycleError", "CycleSource", "DriveCycle", "list_cycles", "load_cycle", "read_cycle_csv"]
