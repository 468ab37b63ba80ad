"""A readable summary of an FMU's interface (``driveline info``), read after the safety checks."""

from __future__ import annotations

from pathlib import Path

from fmpy import read_model_description
from fmpy import supported_platforms as platforms

from orchestrator.fmi.archive import check_archive
from orchestrator.fmi.description import check_description
from orchestrator.fmi.slave import items

CAPABILITIES = ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate",
                "canInterpolateInputs", "providesDirectionalDerivative", "providesAdjointDerivatives",
                "providesIntermediateUpdate", "hasEventMode", "needsCompletedIntegratorStep", "needsExecutionTool")
_COLUMNS = ("name", "causality", "variability", "type", "unit", "start", "alias of", "description")


def describe_fmu(path: str | Path, all_variables: bool = False) -> str:
    """FMI version, model, tool, capabilities and variables; parameters only counted unless ``all_variables``."""
    path = Path(path)
    check_archive(path)
    check_description(path, binary=False)
    md = read_model_description(str(path), validate=False)
    lines = [f"{path}", f"  FMI version      {md.fmiVersion}", f"  model name       {md.modelName}"]
    lines += [f"  {label:<16} {value}" for label, value in (
        ("description", md.description), ("generation tool", md.generationTool),
        ("GUID" if md.fmiVersion.startswith("2.") else "token", md.guid),  # fmpy keeps FMI 3's token in guid
        ("generation date", md.generationDateAndTime),
        ("platforms", ", ".join(platforms(str(path)))),
        ("states", f"{md.numberOfContinuousStates} continuous, {md.numberOfEventIndicators} event indicators"),
    ) if value]
    for kind, interface in (("co-simulation", md.coSimulation), ("model exchange", md.modelExchange)):
        if interface is not None:
            flags = [name for name in CAPABILITIES if getattr(interface, name, False) is True]
            fixed = getattr(interface, "fixedInternalStepSize", None)
            flags += [f"fixedInternalStepSize {fixed}"] if fixed is not None else []
            lines.append(f"  {kind:<16} {interface.modelIdentifier}: {', '.join(flags) or 'no optional capabilities'}")
    experiment = md.defaultExperiment
    if experiment is not None:
        given = [f"{key} {getattr(experiment, key)}" for key in ("startTime", "stopTime", "stepSize", "tolerance")
                 if getattr(experiment, key) is not None]
        lines.append(f"  {'experiment':<16} {', '.join(given) or 'empty'}")
    shown = [v for v in md.modelVariables if all_variables or v.causality in ("input", "output")]
    aliases = _aliases(md)
    rows = [[str(value) for value in (v.name, v.causality, v.variability, _type(v), _unit(v),
                                      "" if v.start is None else v.start, aliases.get(v.name, ""),
                                      v.description or "")] for v in shown]
    counts = {c: sum(v.causality == c for v in md.modelVariables) for c in ("parameter", "local", "independent")}
    lines.append(f"variables: {len(md.modelVariables)} ("
                 + ", ".join(f"{n} {c}" for c, n in counts.items() if n)
                 + ("" if all_variables else "; inputs and outputs listed, --all lists all") + ")")
    widths = [max(len(row[i]) for row in [list(_COLUMNS), *rows]) for i in range(len(_COLUMNS) - 1)]
    for row in [list(_COLUMNS), *rows]:
        lines.append("  " + "  ".join(cell.ljust(width) for cell, width in zip(row, widths)) + "  " + row[-1])
    enumerations = {v.declaredType.name: v.declaredType for v in shown if items(v)}
    lines += [f"enumeration {name}: " + ", ".join(f"{item.name} = {item.value}" for item in declared.items)
              for name, declared in enumerations.items()]
    if any(v.type == "String" and v.causality in ("input", "output") for v in md.modelVariables):
        lines.append("String inputs are set once, before the run (as parameters); String outputs are not recorded")
    return "\n".join(lines)


def _type(variable) -> str:
    declared = variable.declaredType.name if variable.type == "Enumeration" and variable.declaredType else ""
    return f"{variable.type} {declared}".strip()


def _aliases(md) -> dict[str, str]:
    """Variable name -> the first variable of its FMI 2.0 alias set (one type, one value reference)."""
    if not md.fmiVersion.startswith("2."):
        return {}
    first: dict[tuple[str, int], str] = {}
    aliases = {}
    for v in md.modelVariables:
        key = ("Integer" if v.type == "Enumeration" else v.type, v.valueReference)
        if key in first:
            aliases[v.name] = first[key]
        first.setdefault(key, v.name)
    return aliases


def _unit(variable) -> str:
    return variable.unit or (variable.declaredType.unit if variable.declaredType else None) or ""
