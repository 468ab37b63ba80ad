"""The FMI 2.0 Co-Simulation model description of an explicit model.

Variables are ``ScalarVariable`` elements numbered by index (value reference + 1) in
``ModelStructure``; the C sources are listed under ``CoSimulation/SourceFiles`` and the
source checksum is a ``<VendorAnnotations><Tool name="driveline">``. The parts both FMI
versions share come from ``description.py``.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

from orchestrator.export.description import (
    COMMON_ELEMENTS,
    CORE_C_FILES,
    derivative_targets,
    generation_tool,
    model_structure,
    source_annotation,
    unit_definitions,
    variable_attributes,
)
from orchestrator.export.modelica import ExplicitModel, Variable

#: what the FMU build needs for this version: FMI binding (runtime/), fmpy's headers, binary folder
BINDING = "fmi2.c"
HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
PLATFORM = "linux64"


def model_description(model: ExplicitModel, variables: list[Variable], identifier: str, checksum: str,
                      qualified_name: str, guid: str) -> str:
    """The modelDescription.xml text; ``guid`` is the GUID."""
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    states = derivative_targets(model)
    body = "\n".join(_scalar_variable(v, vr, index[states[v.name]] if v.name in states else None)
                     for vr, v in enumerate(variables))
    output_unknowns, derivative_unknowns = model_structure(model)

    def unknowns(entries):
        return "".join(f'      <Unknown index="{index[name]}" dependencies="'
                       + " ".join(str(i) for i in sorted(index[n] for n in depends)) + '"/>\n'
                       for name, depends in entries)

    outputs = unknowns(output_unknowns).rstrip("\n")
    derivatives = unknowns(derivative_unknowns)
    derivatives = f"    <Derivatives>\n{derivatives}    </Derivatives>\n" if derivatives else ""
    initial = "\n".join(f'      <Unknown index="{index[v.name]}"/>'
                        for v in variables if v.causality in ("output", "local"))
    source_files = "\n".join(f'      <File name="{name}"/>' for name in (BINDING, *CORE_C_FILES))
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{qualified_name}" guid="{guid}"
  description={quoteattr(model.description)}
  generationTool="{generation_tool()}"
  variableNamingConvention="structured" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUstate="true" canSerializeFMUstate="true" canNotUseMemoryManagementFunctions="true">
    <SourceFiles>
{source_files}
    </SourceFiles>
  </CoSimulation>
  <UnitDefinitions>
{unit_definitions(variables)}
  </UnitDefinitions>
{COMMON_ELEMENTS}
  <VendorAnnotations>
    <Tool name="driveline">
      {source_annotation(checksum)}
    </Tool>
  </VendorAnnotations>
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
{derivatives}    <InitialUnknowns>
{initial}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _scalar_variable(v: Variable, vr: int, derivative_of: int | None) -> str:
    attributes, details = variable_attributes(v, derivative_of)
    return (f'    <ScalarVariable name={quoteattr(v.name)} valueReference="{vr}" {attributes}'
            f' description={quoteattr(v.description)}>\n      <{v.type} {" ".join(details)}/>\n'
            f'    </ScalarVariable>')
