"""The FMUs' native layer on Linux: what lets a C or C++ host run a Python FMU.

pythonfmu's Linux binary leaves the Python C API unresolved, so only a process
that already holds libpython can load it. :func:`install` puts a small binary of
our own in front of it (``common/python_host.c``, compiled here with the
system's C compiler): it loads the libpython of the Python that builds the FMU
into the process's global scope when the host has none, starts that interpreter
as this Python (its virtual environment and numpy included), checks that numpy
and the FMU's code import, and forwards every FMI call to pythonfmu's runtime,
which moves beside it as ``binaries/linux64/<model>.pythonfmu.so``.

Without a C compiler, a shared libpython or on another platform the FMUs stay
plain pythonfmu FMUs; :func:`availability` says why in one line.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

SOURCE = "python_host.c"
PLATFORM = "linux64"
# pythonfmu's runtime function the layer calls after each fmi2Instantiate (why: the
# comment above finalize_runtime_state in python_host.c).
RUNTIME_FINALIZE = "finalizePythonInterpreter"


@dataclass(frozen=True)
class PythonRuntime:
    """The interpreter an FMU runs in when its host has none: the building one."""

    executable: str
    libpython: str
    include: str
    version: str

    @property
    def requirement(self) -> str:
        """The sentence an FMU's description carries about what it needs."""
        return (
            "Runs its model in Python: in a Python host (fmpy, libcosimpy) in the host's "
            "interpreter, which needs numpy; in any other host in the Python that built "
            f"it, {self.executable} (CPython {self.version}, {self.libpython}), which "
            "must be present with numpy importable."
        )


@dataclass(frozen=True)
class Availability:
    runtime: PythonRuntime | None
    compiler: str | None
    reason: str  # why the layer cannot be built; empty when it can

    @property
    def ok(self) -> bool:
        return not self.reason

    def fingerprint(self) -> str:
        """What of the machine goes into a built FMU (for the build hash)."""
        return repr((self.runtime, self.reason))


def _libpython() -> Path | None:
    """This interpreter's shared libpython (the versioned file a loader finds)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (Path(libdir) / name).is_file():
            return Path(libdir) / name
    return None


def availability() -> Availability:
    """Whether :func:`install` can work on this machine, and with what."""
    limits = "the FMUs run in Python hosts only; a C/C++ host must preload libpython"
    if not sys.platform.startswith("linux"):
        return Availability(None, None, "" if sys.platform == "win32" else
                            f"no native layer for {sys.platform}: {limits}")
    wanted = os.environ.get("CC", "").split()  # as every build tool: CC, else cc
    compiler = shutil.which(wanted[0]) if wanted else shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        name = wanted[0] if wanted else "cc"
        return Availability(None, None, f"no C compiler ({name}): {limits} (docs/interop.md)")
    library = _libpython()
    include = sysconfig.get_paths()["include"]
    if library is None:
        return Availability(None, compiler, f"{sys.executable} has no shared libpython: "
                            f"{limits} of a Python built with --enable-shared")
    if not (Path(include) / "Python.h").is_file():
        return Availability(None, compiler, f"no Python.h in {include} (install the Python "
                            f"development headers): {limits}")
    version = ".".join(map(str, sys.version_info[:3]))
    runtime = PythonRuntime(sys.executable, str(library), include, version)
    return Availability(runtime, compiler, "")


def _c_string(text: str) -> str:
    """``text`` as a C string literal, every byte escaped: any path is safe."""
    return '"' + "".join(f"\\{b:03o}" for b in text.encode()) + '"'


def symbol_offset(elf: bytes, name: str) -> int:
    """Offset from the load base of the function ``name`` in a 64-bit little-endian
    shared object, from its full symbol table (the function need not be exported)."""
    if elf[:6] != b"\x7fELF\x02\x01" or struct.unpack_from("<H", elf, 16)[0] != 3:
        raise RuntimeError("not a 64-bit little-endian ELF shared object")
    phoff, shoff = struct.unpack_from("<QQ", elf, 0x20)
    phentsize, phnum, shentsize, shnum = struct.unpack_from("<HHHH", elf, 0x36)
    loads = [struct.unpack_from("<IIQQ", elf, phoff + i * phentsize)
             for i in range(phnum)]
    if min(vaddr for kind, _, _, vaddr in loads if kind == 1) != 0:  # PT_LOAD
        raise RuntimeError("its first segment is not at address 0")
    sections = [struct.unpack_from("<IIQQQQIIQQ", elf, shoff + i * shentsize)
                for i in range(shnum)]
    wanted = name.encode()
    for _, kind, _, _, offset, size, link, _, _, entsize in sections:
        if kind != 2:  # SHT_SYMTAB
            continue
        strings = sections[link][4]
        for at in range(offset, offset + size, entsize):
            st_name, info, _, shndx, value, _ = struct.unpack_from("<IBBHQQ", elf, at)
            end = elf.index(b"\0", strings + st_name)
            if info & 0xF == 2 and shndx and elf[strings + st_name:end] == wanted:  # FUNC
                return value
    raise RuntimeError(f"no function {name} in its symbol table")


def _compile(source: Path, target: Path, model: str, entry_module: str,
             found: Availability, finalize_offset: int) -> None:
    assert found.runtime is not None and found.compiler is not None
    runtime = found.runtime
    with tempfile.TemporaryDirectory(prefix="cbv-native-") as work:
        config = {
            "CBV_MODEL": model, "CBV_LIBPYTHON": runtime.libpython,
            "CBV_PYTHON": runtime.executable, "CBV_ENTRY_MODULE": entry_module,
            "CBV_RUNTIME": f"{model}.pythonfmu.so",
        }
        (Path(work) / "python_host_config.h").write_text(
            "".join(f"#define {key} {_c_string(value)}\n" for key, value in config.items())
            + f"#define CBV_RUNTIME_FINALIZE {finalize_offset:#x}\n")
        command = [
            found.compiler, "-shared", "-fPIC", "-O2", "-fvisibility=hidden",
            "-Wl,-z,nodelete", "-Wl,--no-undefined", f"-I{work}", f"-I{runtime.include}",
            str(source), "-o", str(target), "-ldl", "-lpthread",
        ]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"compiling {source.name} failed: {done.stderr.strip()[-2000:]}")


def install(fmu: Path, model: str, entry_module: str, source: Path,
            found: Availability) -> None:
    """Rewrite ``fmu`` in place with the native layer in front of pythonfmu's binary,
    and the runtime requirement appended to its description."""
    binary = f"binaries/{PLATFORM}/{model}.so"
    moved = f"binaries/{PLATFORM}/{model}.pythonfmu.so"
    assert found.runtime is not None
    with tempfile.TemporaryDirectory(prefix="cbv-native-", dir=fmu.parent) as work:
        layer = Path(work) / f"{model}.so"
        rewritten = Path(work) / fmu.name
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(rewritten, "w",
                                                          zipfile.ZIP_DEFLATED) as dst:
            if binary not in src.namelist():
                raise RuntimeError(f"{fmu.name} has no {binary}")
            offset = symbol_offset(src.read(binary), RUNTIME_FINALIZE)
            _compile(source, layer, model, entry_module, found, offset)
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == binary:
                    dst.writestr(moved, data)
                    dst.write(layer, binary)
                    continue
                if item.filename == "modelDescription.xml":
                    data = _with_requirement(data, found.runtime.requirement)
                dst.writestr(item, data)
        rewritten.replace(fmu)


def without_layer(fmu: Path, target: Path) -> Path:
    """A copy of ``fmu`` with pythonfmu's binary back in its place (for measuring
    what the layer costs; also what a host gets where no layer could be built)."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
        moved = [n for n in src.namelist() if n.endswith(".pythonfmu.so")]
        for item in src.infolist():
            if item.filename in moved:
                continue
            data = src.read(item.filename)
            original = item.filename.replace(".so", ".pythonfmu.so")
            if original in moved:
                data = src.read(original)
            dst.writestr(item, data)
    return target


def _with_requirement(xml: bytes, sentence: str) -> bytes:
    """The model description with ``sentence`` appended to the FMU's description
    (a textual edit: the rest of the file stays byte for byte)."""
    text = xml.decode("utf-8")
    match = re.search(r'<fmiModelDescription\b[^>]*?\sdescription="([^"]*)"', text)
    if match is None:
        raise RuntimeError("modelDescription.xml has no description attribute")
    current = match.group(1)
    escaped = escape(sentence, {'"': "&quot;"})
    joined = f"{current.rstrip('. ')}. {escaped}" if current else escaped
    return (text[:match.start(1)] + joined + text[match.end(1):]).encode("utf-8")


__all__ = ["Availability", "PythonRuntime", "SOURCE", "availability", "install", "symbol_offset",
           "without_layer"]
