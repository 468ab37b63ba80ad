"""The FMI 3.0 Co-Simulation model description of an explicit model.

Same variables, value references, units and structure as the FMI 2.0 description
(``fmi2.py``; the parts both share come from ``description.py``), in FMI 3.0 terms:
Float64/Int32/Boolean elements, value references instead of indices in ``derivative`` and
``dependencies``, the independent variable ``time`` (value reference one past the model's
variables, see ``runtime/model_core.h``), and no event mode, early return or intermediate
update. The source checksum is an
``<Annotation type="driveline">`` (FMI 3.0's VendorAnnotations).
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

from orchestrator.export.description import (
    COMMON_ELEMENTS,
    derivative_targets,
    generation_tool,
    model_structure,
    source_annotation,
    unit_definitions,
    variable_attributes,
)
from orchestrator.export.modelica import ExplicitModel, Variable

ELEMENTS = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
#: what the FMU build needs for this version: FMI binding (runtime/), fmpy's headers, binary folder
BINDING = "fmi3.c"
HEADERS = ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")
PLATFORM = "x86_64-linux"


def model_description(model: ExplicitModel, variables: list[Variable], identifier: str, checksum: str,
                      qualified_name: str, token: str) -> str:
    """The modelDescription.xml text; ``token`` is the instantiation token."""
    vr = {v.name: i for i, v in enumerate(variables)}
    states = derivative_targets(model)
    time = (f'    <Float64 name="time" valueReference="{len(variables)}" causality="independent" '
            f'variability="continuous" description="Simulation time" unit="s"/>')
    body = "\n".join([time] + [_variable(v, vr[v.name], vr[states[v.name]] if v.name in states else None)
                               for v in variables])
    outputs, derivatives = model_structure(model)
    structure = "\n".join(
        [_unknown("Output", vr[name], depends, vr) for name, depends in outputs]
        + [_unknown("ContinuousStateDerivative", vr[name], depends, vr) for name, depends in derivatives]
        + [f'    <InitialUnknown valueReference="{vr[v.name]}"/>'
           for v in variables if v.causality in ("output", "local")])
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="{qualified_name}" instantiationToken="{token}"
  description={quoteattr(model.description)}
  generationTool="{generation_tool()}"
  variableNamingConvention="structured">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"
    canGetAndSetFMUState="true" canSerializeFMUState="true" providesIntermediateUpdate="false"
    hasEventMode="false"/>
  <UnitDefinitions>
{unit_definitions(variables)}
  </UnitDefinitions>
{COMMON_ELEMENTS}
  <ModelVariables>
{body}
  </ModelVariables>
  <ModelStructure>
{structure}
  </ModelStructure>
  <Annotations>
    <Annotation type="driveline">
      {source_annotation(checksum)}
    </Annotation>
  </Annotations>
</fmiModelDescription>
"""


def _variable(v: Variable, vr: int, derivative_of: int | None) -> str:
    attributes, details = variable_attributes(v, derivative_of)
    return (f'    <{ELEMENTS[v.type]} name={quoteattr(v.name)} valueReference="{vr}" {attributes}'
            f' description={quoteattr(v.description)} {" ".join(details)}'.rstrip() + "/>")


def _unknown(element: str, vr: int, depends: list[str], vrs: dict[str, int]) -> str:
    dependencies = " ".join(str(i) for i in sorted(vrs[n] for n in depends))
    return f'    <{element} valueReference="{vr}" dependencies="{dependencies}"/>'
