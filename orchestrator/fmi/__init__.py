"""FMU slaves over fmpy, and the checks an FMU passes before its binary is loaded."""

from orchestrator.fmi.archive import FmuArchiveError, check_archive
from orchestrator.fmi.description import FmuDescriptionError, check_description
from orchestrator.fmi.slave import FmuError, FmuSlave

__all__ = ["FmuArchiveError", "FmuDescriptionError", "FmuError", "FmuSlave", "check_archive", "check_description"]
