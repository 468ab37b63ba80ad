"""SSP 1.0 (System Structure and Parameterization): systems of FMUs in and out.

``read_ssp`` imports an ``.ssp`` archive or a bare ``.ssd`` as an ``SspSystem`` whose
``build`` gives our ``System`` of ``FmuSlave`` components, with Python blocks wired to its
open connectors; ``write_ssp`` exports a system of FMUs, ``export_plant`` the car's plant.
"""

from orchestrator.ssp.read import SspError, SspSystem, read_ssp
from orchestrator.ssp.write import export_plant, open_plant, write_ssp

__all__ = ["SspError", "SspSystem", "export_plant", "open_plant", "read_ssp", "write_ssp"]
