"""System description files for other co-simulation tools: the FMU pair, its
connections and the paper's parameters as an SSP 1.0 package (``CBV.ssp``) and
as an Open Simulation Platform configuration (``OspSystemStructure.xml``).

Both are written beside the FMUs, with the road profile the vehicle reads
(``road.csv``). Connector lists are read from the FMUs' own model descriptions,
so the files always match the FMUs they sit beside; instances, connections and
parameter values are the coupled system the master runs (:mod:`cbv_cosim.system`),
so another tool runs the same system.

The road file: the vehicle FMU opens ``road_file`` at initialization as a plain
path, relative paths against the host process's current folder. No host resolves
a String parameter against the system file: fmpy's ``simulate_ssp`` unpacks the
``.ssp`` and each FMU into fresh temporary folders without changing the current
folder, libcosim extracts FMUs into its own cache, and both pass the value to the
FMU verbatim. A path relative to the package would therefore point nowhere. Both
files give the absolute path of ``road.csv`` beside them, which works wherever a
tool unpacks the package; ``CBV.ssp`` also carries the same profile as
``resources/road.csv``, so that a copy moved elsewhere can be pointed at it
(or the files rewritten with :func:`write_system_files`).

Several vehicles (MODEL.md section 12): the instances ``v1`` .. ``vN`` of
``VehicleTire`` and ``bridge`` of ``Bridge_K<N>``, vehicle ``j`` on contact point
``j``. Each vehicle has its own configured copy in the package
(``resources/VehicleTire_v<j>.fmu``), and each lane its road file: ``road.csv``
for the first, ``road2.csv``, ``road3.csv`` ... for the others in the order their
first vehicle comes, read by every vehicle of the lane. One vehicle gives the
files as before: instance ``vehicle``, ``resources/VehicleTire.fmu``, ``road.csv``.
"""

from __future__ import annotations

import hashlib
import io
import os
import re
import shutil
import uuid
import zipfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from xml.etree import ElementTree as ET
from xml.sax.saxutils import escape

from fmpy import read_model_description

from cbv_cosim.errors import InputError
from cbv_cosim.roughness import vehicle_roads
from cbv_cosim.scenario import Scenario
from cbv_cosim.system import VEHICLE_MODEL, System, coupled_system
from cbv_cosim.vehicle_tire.road import read_road_csv, write_road_csv

SSP_FILE = "CBV.ssp"
OSP_FILE = "OspSystemStructure.xml"
ROAD_FILE = "road.csv"
SYSTEM_NAME = "CBV"

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
OSPA_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
for _prefix, _uri in (("ssd", SSD_NS), ("ssc", SSC_NS), ("ssv", SSV_NS), ("osp", OSPA_NS)):
    ET.register_namespace(_prefix, _uri)

# FMI 2.0 causalities that are SSP connector kinds (locals and independents are not).
_KINDS = frozenset({"parameter", "calculatedParameter", "input", "output"})
_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _q(ns: str, tag: str) -> str:
    return f"{{{ns}}}{tag}"


def _text(value: object) -> str:
    """A value as XML text: floats exactly (``repr`` round-trips), the rest as is."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def ssp_source(system: System, instance) -> str:
    """Where ``instance``'s configured FMU sits in the package: ``resources/<model>.fmu``,
    or ``resources/VehicleTire_<name>.fmu`` for each of several vehicles (one copy per
    vehicle: their parameters differ)."""
    vehicles = sum(1 for i in system if i.model == VEHICLE_MODEL)
    if instance.model == VEHICLE_MODEL and vehicles > 1:
        return f"resources/{instance.model}_{instance.name}.fmu"
    return f"resources/{instance.model}.fmu"


def road_name(lane: int) -> str:
    """The road file of lane ``lane`` (1, 2, ...): ``road.csv``, ``road2.csv``, ..."""
    return ROAD_FILE if lane == 1 else f"road{lane}.csv"


def _descriptions(fmu_dir: Path, system: System) -> dict[str, object]:
    """The model description of each instance's FMU, by instance name."""
    out = {}
    for instance in system:
        path = fmu_dir / f"{instance.model}.fmu"
        if not path.is_file():
            raise InputError(f"{path} not found: build the FMUs first (cbv build)")
        out[instance.name] = read_model_description(str(path))
    return out


def _variables(description, names) -> dict[str, object]:
    variables = {v.name: v for v in description.modelVariables}
    missing = [name for name in names if name not in variables]
    if missing:
        raise InputError(
            f"{description.modelName}.fmu has no variable {', '.join(missing)}: "
            "the FMU and the master disagree on CONTRACT.md"
        )
    return variables


# -- SSP 1.0 ---------------------------------------------------------------------------
def _ssv(name: str, values: dict[str, object], variables: dict[str, object]) -> bytes:
    """A parameter set (``.ssv``) with bare variable names, for a component binding."""
    root = ET.Element(_q(SSV_NS, "ParameterSet"), version="1.0", name=name)
    parameters = ET.SubElement(root, _q(SSV_NS, "Parameters"))
    for key, value in values.items():
        parameter = ET.SubElement(parameters, _q(SSV_NS, "Parameter"), name=key)
        ET.SubElement(parameter, _q(SSV_NS, variables[key].type), value=_text(value))
    return _xml_bytes(root)


def _ssd(system_data: System, descriptions: dict, stop_time: float, dt: float) -> bytes:
    root = ET.Element(_q(SSD_NS, "SystemStructureDescription"), version="1.0", name=SYSTEM_NAME,
                      generationTool="cbv-cosim")
    vehicles = [i.name for i in system_data if i.model == VEHICLE_MODEL]
    if len(vehicles) == 1:
        what = "Quarter car on a tire footprint (VehicleTire) crossing a modal bridge (Bridge)"
    else:
        bridge = next(i.model for i in system_data if i.model != VEHICLE_MODEL)
        what = (f"{len(vehicles)} quarter cars on tire footprints (VehicleTire: "
                f"{', '.join(vehicles)}) crossing a modal bridge with as many contact points "
                f"({bridge}), vehicle j on contact[j]")
    system = ET.SubElement(root, _q(SSD_NS, "System"), name=SYSTEM_NAME, description=(
        f"{what}; contact kinematics and load exchanged every communication step"))
    elements = ET.SubElement(system, _q(SSD_NS, "Elements"))
    units: dict[str, object] = {}
    for instance in system_data:
        description = descriptions[instance.name]
        component = ET.SubElement(
            elements, _q(SSD_NS, "Component"), name=instance.name,
            type="application/x-fmu-sharedlibrary", source=ssp_source(system_data, instance))
        connectors = ET.SubElement(component, _q(SSD_NS, "Connectors"))
        for v in description.modelVariables:
            if v.causality not in _KINDS:
                continue
            connector = ET.SubElement(connectors, _q(SSD_NS, "Connector"), name=v.name,
                                      kind=v.causality)
            attributes = {"unit": v.unit} if v.type == "Real" and v.unit else {}
            ET.SubElement(connector, _q(SSC_NS, v.type), attributes)
        for unit in description.unitDefinitions:
            units.setdefault(unit.name, unit)
        bindings = ET.SubElement(component, _q(SSD_NS, "ParameterBindings"))
        ET.SubElement(bindings, _q(SSD_NS, "ParameterBinding"),
                      source=f"resources/{instance.name}.ssv")
    connections = ET.SubElement(system, _q(SSD_NS, "Connections"))
    for c in system_data.connections:
        ET.SubElement(connections, _q(SSD_NS, "Connection"), startElement=c.source,
                      startConnector=c.output, endElement=c.target, endConnector=c.input)
    if units:
        unit_list = ET.SubElement(root, _q(SSD_NS, "Units"))
        for name, unit in sorted(units.items()):
            element = ET.SubElement(unit_list, _q(SSC_NS, "Unit"), name=name)
            base = unit.baseUnit
            exponents = {k: str(getattr(base, k)) for k in _BASE_UNITS if getattr(base, k)}
            if base.factor != 1.0:
                exponents["factor"] = repr(float(base.factor))
            if base.offset != 0.0:
                exponents["offset"] = repr(float(base.offset))
            ET.SubElement(element, _q(SSC_NS, "BaseUnit"), exponents)
    experiment = ET.SubElement(root, _q(SSD_NS, "DefaultExperiment"), startTime="0.0",
                               stopTime=repr(float(stop_time)))
    # SSP 1.0 has no step size; libcosim's SSP loader reads it from its annotation.
    annotations = ET.SubElement(experiment, _q(SSD_NS, "Annotations"))
    annotation = ET.SubElement(annotations, _q(SSC_NS, "Annotation"),
                               type="com.opensimulationplatform")
    algorithm = ET.SubElement(annotation, _q(OSPA_NS, "Algorithm"))
    ET.SubElement(algorithm, _q(OSPA_NS, "FixedStepAlgorithm"), baseStepSize=repr(float(dt)))
    return _xml_bytes(root)


def configured_fmu(fmu: Path, values: dict[str, object]) -> bytes:
    """``fmu`` with ``values`` as its parameters' start values: the same FMU (binary,
    code, variables) whose model description starts it as this system does.

    SSP 1.0 binds a component's parameters with its ``ParameterBindings``, but a
    tool may leave them unapplied (ecos applies only a parameter set named on its
    command line, fmpy's ``simulate_ssp`` none at all). An FMU starts from the start
    values of its own model description, which our FMUs read at instantiation, so
    these copies run the system as described in any tool; the bindings say the
    same again for the tools that apply them. The copy gets a GUID of its own, as a
    different model description should, and holds its description once more as
    ``resources/modelDescription.xml`` for hosts that unpack only the resources."""
    with zipfile.ZipFile(fmu) as src:
        text = src.read("modelDescription.xml").decode("utf-8")
        for name, value in values.items():
            text = _with_start(text, name, _text(value))
        digest = hashlib.sha256(text.encode()).hexdigest()
        text, n = re.subn(r'(<fmiModelDescription\b[^>]*?\sguid=")[^"]*(")',
                          lambda m: m.group(1) + str(uuid.UUID(digest[:32])) + m.group(2),
                          text, count=1)
        if n != 1:
            raise InputError(f"{fmu.name}: its model description has no guid")
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = text.encode("utf-8")
                dst.writestr(item, data)
            # For hosts that unpack resources/ and binaries/ only (the slave's
            # _use_described_starts reads either copy).
            dst.writestr("resources/modelDescription.xml", text.encode("utf-8"))
    return buffer.getvalue()


def _with_start(text: str, name: str, value: str) -> str:
    """The model description ``text`` with the start value of variable ``name`` set."""
    pattern = re.compile(
        r'(<ScalarVariable\s[^>]*?\bname="' + re.escape(escape(name, {'"': "&quot;"}))
        + r'"[^>]*>\s*<(?:Real|Integer|Boolean|String)\b[^>]*?\bstart=")[^"]*(")')
    text, n = pattern.subn(lambda m: m.group(1) + escape(value, {'"': "&quot;"}) + m.group(2),
                           text, count=1)
    if n != 1:
        raise InputError(f"no start value of {name} in the model description")
    return text


def write_ssp(path: Path, fmu_dir: Path, system: System, descriptions: dict,
              road: Path | Sequence[Path] | None, stop_time: float, dt: float) -> Path:
    """Write the SSP package: SystemStructure.ssd, the FMUs configured for the system
    (:func:`configured_fmu`), the .ssv files, the road files (``road``: one, or those
    of the lanes in order) as ``resources/<name>``."""
    members = {"SystemStructure.ssd": _ssd(system, descriptions, stop_time, dt)}
    for instance in system:
        variables = _variables(descriptions[instance.name], instance.parameters)
        # One set name for all: ecos merges equally named sets into one it can apply.
        members[f"resources/{instance.name}.ssv"] = _ssv(SYSTEM_NAME, instance.parameters,
                                                         variables)
    fmus = {ssp_source(system, i): configured_fmu(fmu_dir / f"{i.model}.fmu", i.parameters)
            for i in system}
    roads = [] if road is None else [road] if isinstance(road, str | Path) else list(road)
    with _atomic(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        for name, data in fmus.items():
            # FMUs are zip files already: stored, not compressed twice.
            zf.writestr(name, data, compress_type=zipfile.ZIP_STORED)
        for file in roads:
            zf.write(file, f"resources/{Path(file).name}")
    return path


# -- Open Simulation Platform (libcosim) ------------------------------------------------
def _osp(system: System, descriptions: dict, stop_time: float, dt: float) -> bytes:
    """OspSystemStructure.xml in libcosim's format (schema: libcosim's
    ``data/xsd/OspSystemStructure.xsd``), elements in that schema's order."""
    root = ET.Element("OspSystemStructure", xmlns=OSP_NS, version="0.1")
    ET.SubElement(root, "StartTime").text = "0.0"
    ET.SubElement(root, "EndTime").text = repr(float(stop_time))
    ET.SubElement(root, "BaseStepSize").text = repr(float(dt))
    ET.SubElement(root, "Algorithm").text = "fixedStep"
    simulators = ET.SubElement(root, "Simulators")
    for instance in system:
        # A relative source is resolved against this file's folder.
        simulator = ET.SubElement(simulators, "Simulator", name=instance.name,
                                  source=f"{instance.model}.fmu")
        initial = ET.SubElement(simulator, "InitialValues")
        variables = _variables(descriptions[instance.name], instance.parameters)
        for key, value in instance.parameters.items():
            item = ET.SubElement(initial, "InitialValue", variable=key)
            ET.SubElement(item, variables[key].type, value=_text(value))
    connections = ET.SubElement(root, "Connections")
    for c in system.connections:
        connection = ET.SubElement(connections, "VariableConnection")
        ET.SubElement(connection, "Variable", simulator=c.source, name=c.output,
                      causality="output")
        ET.SubElement(connection, "Variable", simulator=c.target, name=c.input,
                      causality="input")
    return _xml_bytes(root)


def write_osp(path: Path, system: System, descriptions: dict, stop_time: float,
              dt: float) -> Path:
    """Write the OSP configuration; its FMU sources are the files beside it."""
    with _atomic(path) as tmp:
        tmp.write_bytes(_osp(system, descriptions, stop_time, dt))
    return path


# -- the front door -----------------------------------------------------------------------
def write_system_files(
    fmu_dir: Path, road_file: Path | Sequence[Path] | None = None,
    scenario: Scenario | None = None,
) -> dict[str, Path]:
    """Write ``CBV.ssp``, ``OspSystemStructure.xml`` and the road files beside the FMUs.

    ``scenario`` (default: the paper's PT1 case, :class:`Scenario`) gives the
    vehicles, the parameters, the stop time and the step size; the FMUs its system
    needs (``VehicleTire.fmu`` and ``Bridge.fmu``, or ``Bridge_K<N>.fmu`` for N
    vehicles) must be in ``fmu_dir``. ``road_file`` is an ``x,z`` CSV every vehicle
    reads, or one per vehicle, instead of the scenario's roads (one profile per lane,
    :func:`~cbv_cosim.roughness.vehicle_roads`; none for a flat lane). Returns
    ``{"ssp": .., "osp": .., "road": .., "road2": .., ...}``, a road file per lane
    that is not flat.
    """
    fmu_dir = Path(fmu_dir).resolve()
    s = Scenario() if scenario is None else scenario
    lanes = _write_roads(fmu_dir, s, road_file)
    system = coupled_system(s, ["" if file is None else str(file) for file in lanes])
    descriptions = _descriptions(fmu_dir, system)
    stop_time, dt = s.stop_time, s.simulation.dt
    roads = list(dict.fromkeys(file for file in lanes if file is not None))
    written = {
        "ssp": write_ssp(fmu_dir / SSP_FILE, fmu_dir, system, descriptions, roads, stop_time,
                         dt),
        "osp": write_osp(fmu_dir / OSP_FILE, system, descriptions, stop_time, dt),
    }
    written.update({file.stem: file for file in roads})
    return written


def _write_roads(fmu_dir: Path, s: Scenario, road_file) -> list[Path | None]:
    """Each vehicle's road file beside the FMUs (None: a flat road), one per lane; the
    files of lanes gone since an earlier export are removed."""
    fleet = s.fleet
    if road_file is None:
        # The scenario's lanes: vehicle_roads gives the same object to a lane's vehicles.
        sources = [None if s.road_of(spec).type == "flat" else profile
                   for spec, profile in zip(fleet, vehicle_roads(s), strict=True)]
        keys = [None if x is None else id(x) for x in sources]
    else:
        given = [road_file] * len(fleet) if isinstance(road_file, str | Path) \
            else list(road_file)
        if len(given) != len(fleet):
            raise InputError(f"{len(given)} road files for {len(fleet)} vehicles")
        sources = [Path(file).resolve() for file in given]
        keys = sources
    lanes: dict[object, Path] = {}
    for key, source in zip(keys, sources, strict=True):
        if key is None or key in lanes:
            continue
        target = lanes[key] = fmu_dir / road_name(len(lanes) + 1)
        if isinstance(source, Path):
            read_road_csv(source)  # refuse a malformed profile here, not in another tool
            if source != target:
                shutil.copyfile(source, target)
        else:
            with _atomic(target) as tmp:
                write_road_csv(tmp, source.x, source.z)
    # road.csv of a road now flat, road<k>.csv of lanes no longer there (not an input).
    lane = len(lanes) + 1
    while lane == 1 or (fmu_dir / road_name(lane)).exists():
        if fmu_dir / road_name(lane) not in sources:
            (fmu_dir / road_name(lane)).unlink(missing_ok=True)
        lane += 1
    return [None if key is None else lanes[key] for key in keys]


@contextmanager
def _atomic(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path``, renamed onto it when the block succeeds: a
    reader never sees half a file, a failed write leaves the old one."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def _xml_bytes(root: ET.Element) -> bytes:
    ET.indent(root)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


__all__ = [
    "OSP_FILE", "ROAD_FILE", "SSP_FILE", "configured_fmu", "road_name", "ssp_source",
    "write_osp", "write_ssp", "write_system_files",
]
