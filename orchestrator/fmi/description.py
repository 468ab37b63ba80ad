"""Checks of an FMU's modelDescription.xml before fmpy reads it or any binary is loaded.

The XML is parsed with the standard library's expat parser, which never fetches anything
over the network; a DOCTYPE (the only way to declare entities, and so to build entity
bombs or external references) is refused before any entity is expanded. Then the
attributes every FMI 2.0/3.0 tool relies on are checked, and that the archive holds the
co-simulation binary for this platform.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from fmpy import platform, platform_tuple, sharedLibraryExtension

#: FMI 2.0 variable types; a value reference is unique within each (Integer and Enumeration share one)
_FMI2_TYPES = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
               "String": "String"}
_INTERFACES = ("CoSimulation", "ModelExchange", "ScheduledExecution")


class FmuDescriptionError(ValueError):
    """The model description is unsafe to parse or lacks what an FMU must declare."""


class _RefuseDoctype(ET.TreeBuilder):
    def doctype(self, name: str, pubid: str | None, system: str | None) -> None:
        raise FmuDescriptionError("a DOCTYPE declaration (entities or an external DTD)")


def parse_xml(data: bytes, source: str) -> ET.Element:
    """Parse ``data`` without any DOCTYPE, entity expansion or network access; ``source`` names it in errors."""
    parser = ET.XMLParser(target=_RefuseDoctype())
    try:
        parser.feed(data)
        return parser.close()
    except FmuDescriptionError as refusal:
        raise FmuDescriptionError(f"{source} has {refusal}; refused without parsing it further") from None
    except ET.ParseError as error:
        raise FmuDescriptionError(f"{source} is not well-formed XML: {error}") from None


def binary_name(fmi_version: str, model_identifier: str) -> str:
    """The archive member holding the shared library for this platform."""
    folder = platform_tuple if fmi_version.startswith("3.") else platform
    return f"binaries/{folder}/{model_identifier}{sharedLibraryExtension}"


def check_description(path: Path, binary: bool = True) -> ET.Element:
    """Refuse an FMU whose model description is unsafe or incomplete, else return its XML root.

    ``binary``: the co-simulation binary for this platform must be in the archive too. Call
    after ``check_archive``. Every refusal names the file and what is wrong.
    """
    with zipfile.ZipFile(path) as archive:
        root = parse_xml(archive.read("modelDescription.xml"), f"{path}: modelDescription.xml")
        members = set(archive.namelist())
    problem = _problem(root)
    if problem:
        raise FmuDescriptionError(f"{path}: modelDescription.xml {problem}")
    cs = root.find("CoSimulation")
    if binary and cs is not None:
        needed = binary_name(root.get("fmiVersion"), cs.get("modelIdentifier"))
        if needed not in members:
            raise FmuDescriptionError(f"{path}: no binary for {needed.split('/')[1]} in the FMU ({needed} is "
                                      f"missing); rebuild it from its sources with 'fmpy compile {path}'")
    return root


def _problem(root: ET.Element) -> str | None:
    """What is wrong with the description, or None."""
    if root.tag != "fmiModelDescription":
        return f"has the root element <{root.tag}>, not <fmiModelDescription>"
    version = root.get("fmiVersion")
    if not version:
        return "has no fmiVersion attribute"
    token = "instantiationToken" if version.startswith("3.") else "guid"
    for attribute in ("modelName", token):
        if not root.get(attribute):
            return f"has no {attribute} attribute (FMI {version} requires it)"
    interfaces = [root.find(name) for name in _INTERFACES]
    if all(element is None for element in interfaces):
        return "declares no interface (<CoSimulation>, <ModelExchange> or <ScheduledExecution>)"
    for element in interfaces:
        if element is not None and not element.get("modelIdentifier"):
            return f"has a <{element.tag}> without a modelIdentifier attribute"
    variables = root.find("ModelVariables")
    return _variable_problem([] if variables is None else list(variables), version.startswith("3."))


#: the rule an FMI 2.0 alias set must keep, cited in refusals
ALIAS_RULE = ("FMI 2.0.4 section 2.2.7: variables of one base type that share a value reference are aliases, and at "
              "most one variable of an alias set may be set with fmi2Set{Type} (an input or a parameter; "
              "fmi-standard issue 436)")


def _variable_problem(variables: list[ET.Element], fmi3: bool) -> str | None:
    names: set[str] = set()
    owners: dict[tuple[str, str], ET.Element] = {}
    for number, variable in enumerate(variables, start=1):
        name, reference = variable.get("name"), variable.get("valueReference")
        if not name:
            return f"has a variable without a name (number {number} in <ModelVariables>)"
        if reference is None:
            return f"has no valueReference for variable {name!r}"
        if name in names:
            return f"declares the variable {name!r} twice"
        names.add(name)
        key = ("", reference) if fmi3 else (_fmi2_type(variable), reference)
        other = owners.setdefault(key, variable)
        if other is variable:
            continue
        both = f"gives the value reference {reference} to both {other.get('name')!r} and {name!r}"
        if fmi3:
            return f"{both}; FMI 3.0 value references must be unique (aliases are <Alias> elements)"
        if _type(variable) != _type(other):
            return (f"{both}, aliases of different types ({_type(other)} and {_type(variable)}); "
                    f"aliases must have one type: {ALIAS_RULE}")
        if _settable(variable) and _settable(other):
            return (f"{both}, two settable variables ({other.get('causality')} and {variable.get('causality')}) in "
                    f"one alias set; {ALIAS_RULE}")
        if _settable(variable):
            owners[key] = variable  # the one settable member stands for its set
    return None


def _fmi2_type(variable: ET.Element) -> str:
    return next((_FMI2_TYPES[child.tag] for child in variable if child.tag in _FMI2_TYPES), "")


def _type(variable: ET.Element) -> str:
    """The FMI 2.0 type element of a variable, with its declared type (``Enumeration DrivingMode``)."""
    element = next((child for child in variable if child.tag in _FMI2_TYPES), None)
    if element is None:
        return ""
    return " ".join(filter(None, (element.tag, element.get("declaredType") if element.tag == "Enumeration" else None)))


def _settable(variable: ET.Element) -> bool:
    return variable.get("causality") in ("input", "parameter")
