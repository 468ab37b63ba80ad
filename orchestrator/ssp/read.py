"""Import an SSP 1.0 system: an ``.ssp`` archive or a bare ``.ssd`` whose components are FMUs.

What is read: the top-level system's connectors, its FMU components, the connections
(oriented by causality, since SSP's start/end say nothing about the direction of flow) and
the parameter bindings (``.ssv`` files or inline parameter sets, with ``prefix``), system
level over component level. Values bound to FMU inputs become fixed inputs where nothing
drives them. What is refused, by name: nested systems, signal dictionaries, connection
transformations, parameter mappings, non-FMU components and references outside the SSP.
"""

from __future__ import annotations

import shutil
import warnings
import weakref
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

from orchestrator.component import Component
from orchestrator.fmi import FmuSlave, check_archive, check_description
from orchestrator.fmi.archive import extract
from orchestrator.fmi.description import parse_xml
from orchestrator.names import did_you_mean
from orchestrator.ssp.schema import FMU_TYPE, NAMESPACES, PARAMETER_SET_TYPE, SSD, SSD_FILE
from orchestrator.system import Connection, FmuFactory, Signal, System, SystemDescriptionError


class SspError(ValueError):
    """An SSP or SSD that cannot be imported; the message names the file and the element."""


@dataclass
class SspComponent:
    """An FMU component: its archive and the parameter values bound to it."""

    name: str
    fmu: Path
    parameters: dict[str, float] = field(default_factory=dict)


@dataclass
class SspSystem:
    """The top-level system of an SSD, ready to be built into a ``System``.

    ``inputs`` maps each open input connector of the system to the component inputs it
    drives, ``outputs`` each open output connector to the component output driving it;
    ``values`` holds bound values of component inputs (used where nothing drives them).
    """

    name: str
    path: Path
    components: list[SspComponent]
    connections: list[Connection]
    inputs: dict[str, list[Signal]]
    outputs: dict[str, Signal]
    values: dict[Signal, float]
    start_time: float = 0.0
    stop_time: float | None = None
    #: removes the folder an ``.ssp`` was extracted to; the FMUs must stay there while the built system runs
    close: Callable[[], None] = field(default=lambda: None, repr=False)

    def __enter__(self) -> SspSystem:
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def build(self, blocks: Iterable[Component] = (), connections: Iterable[str] = (),
              fmu_factory: FmuFactory = FmuSlave) -> System:
        """The system of ``blocks`` (declared first) and the FMU components, wired.

        ``connections`` may name the open connectors as ``<system name>.<connector>``:
        ``"driver.pedal -> plant.pedal"``, ``"plant.speed -> driver.vehicleSpeed"``.
        """
        system = System()
        for block in blocks:
            system.add(block)
        if self.name in system.components:
            raise SystemDescriptionError(f"a block is named {self.name!r} like the SSP system of {self.path}")
        for component in self.components:
            system.add(fmu_factory(component.name, component.fmu, component.parameters), component.parameters)
        for connection in [*self.connections, *(c for text in connections for c in self.resolve(text))]:
            system.connect(str(connection.source), str(connection.target))
        driven = system.drivers()
        for signal, value in self.values.items():
            if signal not in driven:
                system.fix(str(signal), value)
        return system

    def resolve(self, text: str) -> list[Connection]:
        """A connection written with this system's open connectors, as connections between components."""
        connection = Connection.parse(text)
        if connection.target.component == self.name:
            return [Connection(connection.source, target)
                    for target in self._connector(self.inputs, connection.target.port, "input")]
        if connection.source.component == self.name:
            return [Connection(self._connector(self.outputs, connection.source.port, "output"), connection.target)]
        return [connection]

    def _connector(self, connectors: dict, name: str, kind: str):
        if name not in connectors:
            raise SystemDescriptionError(f"SSP system {self.name!r} ({self.path}) has no open {kind} connector "
                                         f"{name!r}" + did_you_mean(name, connectors, f"its {kind} connectors"))
        return connectors[name]


def read_ssp(path: str | Path) -> SspSystem:
    """Read an ``.ssp`` (checked like an FMU, then extracted) or a bare ``.ssd``.

    The extracted folder goes when the result is closed (``with read_ssp(path) as ssp:``) or
    garbage-collected: keep it while a system built from it runs.
    """
    path = Path(path)
    if path.suffix.lower() == ".ssd":
        if not path.is_file():
            raise SspError(f"{path}: SSD file not found")
        return _Reader(path, None).system()
    check_archive(path, SSD_FILE)
    folder = extract(path, SSD_FILE)
    try:
        system = _Reader(folder / SSD_FILE, folder, shown=path).system()
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    system.close = weakref.finalize(system, shutil.rmtree, folder, ignore_errors=True)
    return system


class _Reader:
    """One pass over an SSD; ``inside``: the extracted SSP that every reference must stay in."""

    def __init__(self, ssd: Path, inside: Path | None, shown: Path | None = None):
        self.ssd, self.inside, self.shown = ssd, inside, shown or ssd
        self.causality: dict[str, dict[str, str]] = {}  # component -> variable -> causality

    def fail(self, problem: str) -> SspError:
        return SspError(f"{self.shown}: {problem}")

    def system(self) -> SspSystem:
        root = parse_xml(self.ssd.read_bytes(), f"{self.shown}: {SSD_FILE}")
        if root.tag != f"{{{SSD}}}SystemStructureDescription":
            raise self.fail(f"the root element is <{root.tag}>, not <ssd:SystemStructureDescription> of SSP 1.0")
        if not (root.get("version") or "").startswith("1."):
            raise self.fail(f"SSP version {root.get('version')!r} is not supported; this reads SSP 1.0")
        element = root.find("ssd:System", NAMESPACES)
        if element is None:
            raise self.fail("no <ssd:System> in the system structure description")
        name = element.get("name") or ""
        connectors = {c.get("name"): c.get("kind") for c in element.findall("ssd:Connectors/ssd:Connector", NAMESPACES)}
        elements = self.elements(element)
        components = {name: self.component(name, e) for name, e in elements.items()}
        connections, inputs, outputs = self.connections(element, connectors)
        values: dict[Signal, float] = {}
        for component, component_element in elements.items():
            for variable, value in self.bindings(component_element):
                self.assign(components, Signal(component, variable), value, values)
        for bound, value in self.bindings(element):  # after the components': system level takes precedence
            if bound in inputs:
                values.update(dict.fromkeys(inputs[bound], value))
            else:
                head, _, variable = bound.partition(".")
                self.assign(components, Signal(head, variable), value, values)
        experiment = root.find("ssd:DefaultExperiment", NAMESPACES)
        start = float(experiment.get("startTime", 0.0)) if experiment is not None else 0.0
        stop = experiment.get("stopTime") if experiment is not None else None
        return SspSystem(name, self.shown, list(components.values()), connections, inputs, outputs, values, start,
                         None if stop is None else float(stop))

    def elements(self, system: ET.Element) -> dict[str, ET.Element]:
        found: dict[str, ET.Element] = {}
        for element in system.findall("ssd:Elements/*", NAMESPACES):
            kind, name = element.tag.rpartition("}")[2], element.get("name")
            if kind != "Component":
                raise self.fail(f"element {name!r} is a {kind}; only FMU components are supported "
                                "(flatten nested systems, resolve signal dictionaries)")
            if name in found:
                raise self.fail(f"two components are named {name!r}")
            found[name] = element
        return found

    def component(self, name: str, element: ET.Element) -> SspComponent:
        if element.get("type", FMU_TYPE) != FMU_TYPE:
            raise self.fail(f"component {name!r} is of type {element.get('type')!r}; only FMUs ({FMU_TYPE}) "
                            "are supported")
        fmu = self.local(element.get("source") or "", f"component {name!r}")
        check_archive(fmu)
        variables = check_description(fmu, binary=False).find("ModelVariables")
        self.causality[name] = {v.get("name"): v.get("causality", "local") for v in variables or ()}
        return SspComponent(name, fmu)

    def connections(self, system: ET.Element, connectors: dict[str, str]):
        internal: list[Connection] = []
        inputs: dict[str, list[Signal]] = {}
        outputs: dict[str, Signal] = {}
        for element in system.findall("ssd:Connections/ssd:Connection", NAMESPACES):
            ends = [(element.get(f"{end}Element"), element.get(f"{end}Connector")) for end in ("start", "end")]
            shown = " -> ".join(f"{e}.{c}" if e else c for e, c in ends)
            extra = [child.tag.rpartition("}")[2] for child in element
                     if child.tag.rpartition("}")[2] not in ("ConnectionGeometry", "Annotations")]
            if extra:
                raise self.fail(f"connection {shown} has a {extra[0]}; transformations on connections are not "
                                "supported")
            kinds = [self.kind(e, c, connectors, shown) for e, c in ends]
            (se, sc), (ee, ec) = ends if kinds[0] in ("output", "system input") else ends[::-1]
            if se and ee:
                internal.append(Connection(Signal(se, sc), Signal(ee, ec)))
            elif ee:
                inputs.setdefault(sc, []).append(Signal(ee, ec))
            elif se:
                outputs[ec] = Signal(se, sc)
            else:
                raise self.fail(f"connection {shown} joins two system connectors; this is not supported")
        return internal, inputs, outputs

    def kind(self, element: str | None, connector: str, connectors: dict[str, str], shown: str) -> str:
        """``input``/``output`` of a component variable, ``system input``/``system output`` of a connector."""
        if element is None:
            if connectors.get(connector) not in ("input", "output"):
                raise self.fail(f"connection {shown}: the system has no input or output connector {connector!r}")
            return f"system {connectors[connector]}"
        if element not in self.causality:
            raise self.fail(f"connection {shown}: no component {element!r}" + did_you_mean(element, self.causality,
                                                                                    "components"))
        causality = self.causality[element].get(connector)
        if causality not in ("input", "output"):
            what = f"is a {causality}" if causality else "does not exist"
            raise self.fail(f"connection {shown}: {element}.{connector} {what}; connections join inputs and "
                            "outputs" + (did_you_mean(connector, self.causality[element], "its variables")
                                         if not causality else ""))
        return causality

    def bindings(self, element: ET.Element) -> Iterator[tuple[str, float]]:
        """(name with the binding's prefix, value) of every parameter bound to ``element``."""
        where = f"the parameter bindings of {element.get('name')!r}"
        for binding in element.findall("ssd:ParameterBindings/ssd:ParameterBinding", NAMESPACES):
            if binding.get("type", PARAMETER_SET_TYPE) != PARAMETER_SET_TYPE:
                raise self.fail(f"{where}: type {binding.get('type')!r} is not supported; use .ssv parameter sets")
            if binding.find("ssd:ParameterMapping", NAMESPACES) is not None:
                raise self.fail(f"{where}: parameter mappings (.ssm) are not supported")
            if binding.get("sourceBase", "SSD") != "SSD":
                raise self.fail(f"{where}: sourceBase={binding.get('sourceBase')!r} is not supported")
            source = binding.get("source")
            if source:
                values = parse_xml(self.local(source, where).read_bytes(), f"{self.shown}: {source}")
            else:
                values = binding.find("ssd:ParameterValues/ssv:ParameterSet", NAMESPACES)
                if values is None:
                    raise self.fail(f"{where}: a binding with neither a source nor inline parameter values")
            prefix = binding.get("prefix", "")
            for parameter in values.findall("ssv:Parameters/ssv:Parameter", NAMESPACES):
                yield prefix + parameter.get("name", ""), self.value(parameter, source or where)

    def value(self, parameter: ET.Element, source: str) -> float:
        name = parameter.get("name")
        for typed in parameter:
            kind = typed.tag.rpartition("}")[2]
            text = typed.get("value", "")
            try:
                if kind == "Real":
                    return float(text)
                if kind == "Integer":
                    return float(int(text))
                if kind == "Boolean" and text in ("true", "false", "1", "0"):
                    return float(text in ("true", "1"))
            except ValueError:
                pass
            raise self.fail(f"{source}: parameter {name!r} has the {kind} value {text!r}; only Real, Integer and "
                            "Boolean values are supported")
        raise self.fail(f"{source}: parameter {name!r} has no value")

    def assign(self, components: dict[str, SspComponent], signal: Signal, value: float,
               values: dict[Signal, float]) -> None:
        """A parameter value, or the start value of an input, of a component variable."""
        causality = self.causality.get(signal.component, {}).get(signal.port)
        if causality is None:
            warnings.warn(f"{self.shown}: the bound value of {str(signal)!r} matches no FMU variable and is "
                          "ignored, as SSP 1.0 says", stacklevel=5)
        elif causality == "input":
            values[signal] = value
        else:
            components[signal.component].parameters[signal.port] = value

    def local(self, uri: str, what: str) -> Path:
        """A relative reference of the SSD as a path, refused if it leaves the SSP."""
        parsed = urlparse(uri)
        if not uri or parsed.scheme or parsed.netloc:
            raise self.fail(f"{what}: source {uri!r} is not a relative reference to a file")
        path = (self.ssd.parent / unquote(parsed.path)).resolve()
        if self.inside is not None and not path.is_relative_to(self.inside.resolve()):
            raise self.fail(f"{what}: source {uri!r} points outside the SSP")
        if not path.is_file():
            raise self.fail(f"{what}: source {uri!r} is not in the SSP" if self.inside else
                            f"{what}: source {uri!r} not found (looked for {path})")
        return path
