"""Build ``VehicleTire.fmu``, ``Bridge.fmu`` and ``HalfCar.fmu`` (and, on request,
``Bridge_K<K>.fmu``, the bridge with K contact points) from the installed physics.

Each FMU bundles its physics folder and ``common/`` (the shared Newmark, errors
and FMI glue) under a top-level package of its own, ``cbv_vehicletire``,
``cbv_bridge`` or ``cbv_bridge_k<K>``, with an entry module of its own: FMUs loaded
into one Python process share ``sys.modules``, so nothing in one bundle may shadow
another. A bridge with K > 1 contacts bundles a ``bridge/build_config.py`` of its
own (the number of contacts and the model identifier) in place of the installed
one, which is ``Bridge.fmu``'s.
The physics modules import each other relatively (``from ..common.newmark
import Newmark``), which is what lets them live under any package name.

The model description needs no post-processing: the FMUs' base class
(``common/fmi_slave.py``) writes units, ``ModelStructure`` and every variable's
causality, variability and initial itself. pythonfmu's builder imports the
entry module and edits ``sys.path`` and ``sys.modules``, so it runs in a
subprocess. The FMUs are built in a temporary
folder beside the destination and moved into place, one atomic rename each, only
when all built. A hash of everything that goes into an FMU is stored inside it
(``resources/<package>/source.sha256``); :func:`fmus_are_stale` compares it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import pythonfmu

from cbv_cosim.errors import RunError
from cbv_cosim.fmu_build import native
from cbv_cosim.system import bridge_model

HASH_FILE = "source.sha256"


class BuildError(RunError):
    """pythonfmu could not build an FMU; the message carries its output."""


@dataclass(frozen=True)
class FmuSpec:
    model_identifier: str
    package: str  # top-level package inside the FMU
    physics: str  # the physics folder, as a subpackage of cbv_cosim and of `package`
    slave_class: str  # defined in <physics>/fmu.py
    config: str = ""  # <physics>/build_config.py in the bundle; empty: the installed one
    uses: tuple[str, ...] = ()  # further physics folders it imports (relatively), bundled too

    @property
    def entry_module(self) -> str:
        return f"{self.package}_slave"

    @property
    def file_name(self) -> str:
        return f"{self.model_identifier}.fmu"


# The FMUs every build writes (CONTRACT.md).
FMUS = (
    FmuSpec("VehicleTire", "cbv_vehicletire", "vehicle_tire", "VehicleTireSlave"),
    FmuSpec("Bridge", "cbv_bridge", "bridge", "BridgeSlave"),
    # The half car's tires, road and footprint are the VehicleTire FMU's own modules.
    FmuSpec("HalfCar", "cbv_halfcar", "half_car", "HalfCarSlave", uses=("vehicle_tire",)),
)
CONFIG_MODULE = "build_config.py"


def bridge_spec(contacts: int) -> FmuSpec:
    """The Bridge FMU with ``contacts`` contact points: ``Bridge`` for one, else
    ``Bridge_K<contacts>`` under a package of its own, ``cbv_bridge_k<contacts>``."""
    model = bridge_model(contacts)  # checks contacts >= 1
    if contacts == 1:
        return FMUS[1]
    config = (
        f'"""Written by cbv_cosim.fmu_build.builder: the {model} FMU, '
        f'{int(contacts)} contact points."""\n\n'
        f"N_CONTACTS = {int(contacts)}\n"
        f"MODEL_IDENTIFIER = {model!r}\n"
    )
    return FmuSpec(model, f"cbv_bridge_k{int(contacts)}", "bridge", "BridgeSlave", config)


def fmu_specs(contacts: Iterable[int] = ()) -> tuple[FmuSpec, ...]:
    """``FMUS`` and the bridges with the further numbers of contact points asked for."""
    extra = sorted({int(k) for k in contacts} - {1})
    return (*FMUS, *(bridge_spec(k) for k in extra))


def package_dir(name: str) -> Path:
    """Where an installed subpackage of cbv_cosim lives (a checkout or a wheel)."""
    spec = importlib.util.find_spec(f"cbv_cosim.{name}")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"cbv_cosim.{name} is not installed")
    return Path(next(iter(spec.submodule_search_locations)))


def _entry_script(spec: FmuSpec) -> str:
    return f'''"""Entry module of the {spec.model_identifier} FMU (see resources/slavemodule.txt).

The pythonfmu runtime imports this module, runs its text once more and takes the
class deepest below Fmi2Slave in that namespace: the one imported here.
"""

import sys as _sys

# After running this text, pythonfmu 0.7's runtime releases a reference to the
# module's namespace that it never took, once per instance: take one here each
# time, or the namespace is freed under the live module and the next instance
# finds no class (or crashes the host).
_sys.modules[__name__].__dict__.setdefault("_namespace_refs", []).append(globals())

from {spec.package}.{spec.physics}.fmu import {spec.slave_class}  # noqa: E402

__all__ = ["{spec.slave_class}"]
'''


def _readme(spec: FmuSpec) -> Path:
    return package_dir(spec.physics) / "README.md"


def _bundle(spec: FmuSpec) -> dict[str, bytes]:
    """Every file of the FMU's Python bundle, by its path under ``resources/``."""
    files = {
        f"{spec.entry_module}.py": _entry_script(spec).encode(),
        f"{spec.package}/__init__.py": (
            f'"""The {spec.model_identifier} FMU\'s physics and the shared FMI glue, '
            f'bundled under a name of their own."""\n'
        ).encode(),
    }
    for sub in (spec.physics, *spec.uses, "common"):
        for path in sorted(package_dir(sub).glob("*.py")):
            files[f"{spec.package}/{sub}/{path.name}"] = path.read_bytes()
    if spec.config:
        files[f"{spec.package}/{spec.physics}/{CONFIG_MODULE}"] = spec.config.encode()
    return files


def source_hash(spec: FmuSpec) -> str:
    """Hash of what determines the FMU: its bundle, this builder and pythonfmu."""
    h = hashlib.sha256()
    for name, data in sorted(_bundle(spec).items()):
        h.update(name.encode() + b"\0" + hashlib.sha256(data).digest())
    if _readme(spec).exists():  # shipped as the FMU's documentation
        h.update(hashlib.sha256(_readme(spec).read_bytes()).digest())
    h.update(Path(__file__).read_bytes())
    h.update(f"pythonfmu {pythonfmu.__version__}".encode())
    # The native layer: its source, and the machine facts compiled into it.
    h.update((package_dir("common") / native.SOURCE).read_bytes())
    h.update(Path(native.__file__).read_bytes())
    h.update(native.availability().fingerprint().encode())
    return h.hexdigest()


# Runs in the subprocess: pythonfmu's builder, nothing else.
_BUILDER = """
import json, sys
from pythonfmu import FmuBuilder
job = json.loads(sys.argv[1])
FmuBuilder.build_FMU(job["script"], dest=job["dest"], project_files=[job["package"]],
                     documentation_folder=job["documentation"], **job["options"])
"""

FMU_OPTIONS = {
    "canGetAndSetFMUstate": True,
    "canSerializeFMUstate": True,
    "needsExecutionTool": False,  # pythonfmu's default says true; the FMU is self-contained
    "canHandleVariableCommunicationStepSize": True,
    "canBeInstantiatedOnlyOncePerProcess": False,
}


def _stage(spec: FmuSpec, root: Path) -> dict[str, str]:
    """Write the bundle under ``root``; the job for the builder subprocess."""
    stage = root / spec.package
    for name, data in _bundle(spec).items():
        path = stage / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    (stage / spec.package / HASH_FILE).write_text(source_hash(spec) + "\n")
    documentation = stage.parent / f"{spec.package}_documentation"
    documentation.mkdir()
    if _readme(spec).exists():
        shutil.copy2(_readme(spec), documentation / "README.md")
    return {
        "script": str(stage / f"{spec.entry_module}.py"),
        "package": str(stage / spec.package),
        "documentation": str(documentation),
        "dest": str(root / "out"),
        "options": FMU_OPTIONS,
    }


def build_fmus(out_dir: Path, contacts: Iterable[int] = (),
               models: Iterable[str] | None = None) -> dict[str, Path]:
    """Build the FMUs into ``out_dir``; ``{model identifier: path}``.

    ``VehicleTire.fmu`` and ``Bridge.fmu``, and ``Bridge_K<K>.fmu`` for each K in
    ``contacts`` (1 adds nothing: that is ``Bridge.fmu``); ``models`` (model
    identifiers) restricts the build to those of them. The others in ``out_dir``
    stay as they are, their manifest entries too.

    On Linux each FMU gets the native layer (:mod:`.native`) that lets hosts
    without Python run it; where it cannot be built, :func:`native_limitation`
    says why and the FMUs are pythonfmu's alone."""
    out_dir = Path(out_dir).resolve()  # the build runs in its own folder
    specs = fmu_specs(contacts)
    if models is not None:
        wanted = set(models)
        unknown = wanted - {spec.model_identifier for spec in specs}
        if unknown:
            raise BuildError(f"no FMU {', '.join(sorted(unknown))} among "
                             f"{', '.join(spec.model_identifier for spec in specs)}")
        specs = tuple(spec for spec in specs if spec.model_identifier in wanted)
    layer = native.availability()
    out_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".build-", dir=out_dir))
    try:
        jobs = {}
        for spec in specs:
            root = work / spec.model_identifier
            root.mkdir()
            job = _stage(spec, root)
            process = subprocess.Popen(
                [sys.executable, "-c", _BUILDER, json.dumps(job)],
                cwd=root, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            )
            jobs[spec] = (process, Path(job["dest"]) / spec.file_name)
        built = {}
        for spec, (process, fmu) in jobs.items():
            output, _ = process.communicate()
            if process.returncode != 0 or not fmu.is_file():
                tail = "\n".join(output.strip().splitlines()[-15:])
                raise BuildError(f"building {spec.file_name} failed:\n{tail}")
            if layer.ok and layer.runtime is not None:
                try:
                    native.install(fmu, spec.model_identifier, spec.entry_module,
                                   package_dir("common") / native.SOURCE, layer)
                except (OSError, RuntimeError) as exc:
                    raise BuildError(f"{spec.file_name}: {exc}") from exc
            built[spec.model_identifier] = fmu
        written = {}
        for name, fmu in built.items():
            target = out_dir / f"{name}.fmu"
            os.replace(fmu, target)
            written[name] = target
        _write_manifest(out_dir, written)
        return written
    finally:
        shutil.rmtree(work, ignore_errors=True)


MANIFEST = ".fmus.sha256"  # beside the FMUs: the content hash of each, taken at build


def _file_hash(path: Path) -> str:
    with open(path, "rb") as fh:
        return hashlib.file_digest(fh, "sha256").hexdigest()


def _recorded(out_dir: Path) -> dict[str, str] | None:
    """The manifest's ``{file name: content hash}``; None when missing or unreadable."""
    try:
        recorded = json.loads((Path(out_dir) / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return recorded if isinstance(recorded, dict) else None


def _write_manifest(out_dir: Path, fmus: dict[str, Path]) -> None:
    """Record the FMUs just built, keeping the entries of the others still there."""
    manifest = Path(out_dir) / MANIFEST
    entries = {name: digest for name, digest in (_recorded(out_dir) or {}).items()
               if (Path(out_dir) / name).is_file()}
    entries.update({p.name: _file_hash(p) for p in fmus.values()})
    tmp = manifest.with_name(f"{manifest.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(entries, indent=1) + "\n")
    os.replace(tmp, manifest)


def damaged_fmus(out_dir: Path, contacts: Iterable[int] = ()) -> list[str]:
    """The FMUs in ``out_dir`` (those of :func:`fmu_specs` for ``contacts``) whose
    content is not what the build wrote (changed inside a valid zip, say), by file
    name; all of them when the build's record is missing."""
    names = [spec.file_name for spec in fmu_specs(contacts)]
    recorded = _recorded(out_dir)
    if recorded is None:
        return names
    damaged = []
    for name in names:
        try:
            if recorded.get(name) != _file_hash(Path(out_dir) / name):
                damaged.append(name)
        except OSError:
            damaged.append(name)
    return damaged


def native_limitation() -> str:
    """Empty where the FMUs run in any host; else one line on what they will not do."""
    return native.availability().reason


def stale_fmus(out_dir: Path, contacts: Iterable[int] = ()) -> list[str]:
    """The model identifiers of the FMUs (those of :func:`fmu_specs` for
    ``contacts``) missing from ``out_dir`` or built there from other sources."""
    stale = []
    for spec in fmu_specs(contacts):
        path = Path(out_dir) / spec.file_name
        try:
            with zipfile.ZipFile(path) as fmu:
                stored = fmu.read(f"resources/{spec.package}/{HASH_FILE}").decode().strip()
        except (OSError, KeyError, zipfile.BadZipFile):
            stale.append(spec.model_identifier)
            continue
        if stored != source_hash(spec):
            stale.append(spec.model_identifier)
    return stale


def fmus_are_stale(out_dir: Path, contacts: Iterable[int] = ()) -> bool:
    """True if an FMU in ``out_dir`` is missing or was built from other sources."""
    return bool(stale_fmus(out_dir, contacts))


__all__ = ["BuildError", "FMUS", "FmuSpec", "bridge_spec", "build_fmus", "damaged_fmus",
           "fmu_specs", "fmus_are_stale", "native_limitation", "package_dir", "source_hash",
           "stale_fmus"]
