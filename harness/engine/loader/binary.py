"""The FMU's binary for this platform: where it must be, why a ``dlopen`` failed (:func:`load_error`)."""

from __future__ import annotations

import collections
import json
import os
import platform as _host
import re
import struct
import sys
import sysconfig
import threading
from pathlib import Path

from eecosim.engine.errors import FmuLoadError, UnsupportedFmu
import eecosim.engine.loader.archive as archive
import eecosim.engine.loader.description as description
import eecosim.engine.loader.packages as packages

# the platform folder names of fmpy (fmpy/__init__.py): FMI 2.0 binaries/<platform>, FMI 3.0 binaries/<tuple>
# (fmpy refuses to import on a machine other than x86 and ARM; here such a 64-bit machine looks in the x86_64
# folders, and binary_mismatch names the architecture of a library that is not its own)
if sys.platform.startswith("win"):
    _OS, _SYSTEM, SHARED_LIBRARY_EXTENSION = "win", "windows", ".dll"
elif sys.platform.startswith("darwin"):
    _OS, _SYSTEM, SHARED_LIBRARY_EXTENSION = "darwin", "darwin", ".dylib"
else:
    _OS, _SYSTEM, SHARED_LIBRARY_EXTENSION = "linux", "linux", ".so"
_MACHINE = _host.machine().lower()
if _MACHINE in {"aarch64", "arm64"}:
    PLATFORM, _ARCH = _OS + "64", "aarch64"
elif sys.maxsize > 2 ** 32:
    PLATFORM, _ARCH = _OS + "64", "x86_64"
else:
    PLATFORM, _ARCH = _OS + "32", "x86"
PLATFORM_TUPLE = f"{_ARCH}-{_SYSTEM}"


def _platform(fmi3: bool) -> tuple[str, str]:
    return (PLATFORM_TUPLE if fmi3 else PLATFORM), SHARED_LIBRARY_EXTENSION


def _binary_problem(path, names: list[str], plat: str, model_identifier: str, ext: str, has_sources: bool):
    """None if ``binaries/<plat>/<id><ext>`` is among ``names``, else the exception to raise."""
    want = f"binaries/{plat}/{model_identifier}{ext}"
    if want in names:
        return None
    platforms = sorted({n.split("/")[1] for n in names
                        if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")})
    here = sorted(n for n in names if n.startswith(f"binaries/{plat}/") and not n.endswith("/"))
    if here:
        return FmuLoadError(f"{path}: expected {want} (modelIdentifier {model_identifier!r}) but "
                            f"binaries/{plat}/ holds {', '.join(repr(h) for h in here)}; the binary must be named "
                            f"after the modelIdentifier")
    src = (" It carries sources/ (a source-code FMU): compile a binary for this platform first (e.g. "
           "fmpy.util.compile_platform_binary)." if has_sources else "")
    found = ", ".join(platforms) if platforms else "none"
    return UnsupportedFmu(f"{path}: no binary for this platform: requires {want} (platform {plat}); "
                          f"platforms found in binaries/: {found}.{src}")


def check_binary(path: str | Path, unzipdir: str | Path, model_identifier: str, fmi3: bool = False) -> Path:
    """The shared library for this platform in the extracted FMU; UnsupportedFmu (no binary for this platform,
    listing the platforms found) or FmuLoadError (named differently from the modelIdentifier, or a Python
    package clashing with one already imported in this process) otherwise. Nothing is loaded."""
    plat, ext = _platform(fmi3)
    root = Path(unzipdir)
    lib = root / "binaries" / plat / (model_identifier + ext)
    if not lib.is_file():
        names = description._folder_names(root)
        problem = _binary_problem(path, names, plat, model_identifier, ext, (root / "sources").is_dir())
        raise problem or UnsupportedFmu(f"{path}: {lib} is not a file")
    if (root / "resources" / "slavemodule.txt").is_file():
        _prepare_for_pythonfmu()
        packages.claim_python_packages(path, packages.python_packages(root))
    _remember(root)
    return lib


def _prepare_for_pythonfmu() -> None:
    """Before a PythonFMU FMU is instantiated in this process: import the host's own ``pythonfmu`` if it has one
    (else the FMU's ``from pythonfmu import ...`` imports the copy embedded in its resources/, from a temporary
    folder that is removed when the FMU is freed: later imports of its submodules fail, and a FmuBuilder used
    afterwards in this process builds FMUs without binaries, silently), and drop from ``sys.path`` the
    ``resources`` folders of removed extractions (PythonFMU inserts one per instance and never removes it)."""
    if "pythonfmu" not in sys.modules:
        try:
            import pythonfmu  # noqa: F401
        except ImportError:
            pass
    stale = [p for p in sys.path if isinstance(p, str) and p.endswith(os.sep + "resources")
             and Path(p).parent.name.startswith(archive.TEMP_PREFIX) and not os.path.isdir(p)]
    for p in stale:
        while p in sys.path:
            sys.path.remove(p)
        sys.path_importer_cache.pop(p, None)


_ELF_MACHINES = {3: "i386", 8: "mips", 20: "ppc", 21: "ppc64", 22: "s390x", 40: "arm", 62: "x86_64",
                 183: "aarch64", 243: "riscv64", 258: "loongarch64"}

_HOST_MACHINE = {"x86_64": 62, "amd64": 62, "i386": 3, "i686": 3, "aarch64": 183, "arm64": 183, "armv7l": 40,
                 "ppc64le": 21, "ppc64": 21, "s390x": 22, "riscv64": 243}


def binary_mismatch(head: bytes) -> str:
    """Why the library whose first bytes are ``head`` cannot load on this host ('' if it looks loadable or the
    host is not an ELF platform)."""
    if not sys.platform.startswith("linux"):
        return ""
    if not head.startswith(b"\x7fELF"):
        kind = ("a Windows DLL" if head.startswith(b"MZ") else "a macOS library" if head[:4] in (
            b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe", b"\xca\xfe\xba\xbe") else "not a shared library")
        return f"the file is {kind} (it starts with {head[:8]!r}), not an ELF shared library"
    if len(head) < 20:
        return "the file is a truncated ELF header"
    bits = {1: 32, 2: 64}.get(head[4], 0)
    order = "<" if head[5] == 1 else ">"
    machine = struct.unpack_from(order + "H", head, 18)[0]
    host_bits = 64 if sys.maxsize > 2 ** 32 else 32
    host_machine = _HOST_MACHINE.get(_host.machine().lower())
    name = _ELF_MACHINES.get(machine, f"machine {machine}")
    if host_machine is not None and machine != host_machine:
        return f"the library is built for {name} ({bits}-bit), this host is {_host.machine()}"
    if bits and bits != host_bits:
        return f"the library is {bits}-bit, this Python is {host_bits}-bit"
    return ""


def _libpython() -> str:
    libdir, lib = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if libdir and lib:
        return str(Path(libdir) / lib)
    return f"libpython{sys.version_info.major}.{sys.version_info.minor}.so"


# What check_binary found out about an extracted FMU, for load_error: the library may be gone by the time the
# load has failed (FmuSlave removes its folder first), and fmpy leaves the process in the library's folder when
# dlopen fails (fmi1._FMU.__init__ calls os.chdir(library_dir) and changes back only on success).
_NOTES_MAX = 32

_NOTES: collections.OrderedDict[str, dict] = collections.OrderedDict()

_NOTES_LOCK = threading.Lock()


def _binary_notes(root: Path) -> dict:
    """Hints about the libraries of the extracted FMU at ``root`` (ELF mismatches, PythonFMU version)."""
    hints, own = [], set()
    for plat in sorted({_platform(False)[0], _platform(True)[0]}):
        d = root / "binaries" / plat
        for lib in sorted(d.glob("*" + _platform(False)[1])) if d.is_dir() else []:
            own.add(lib.name)
            try:
                with open(lib, "rb") as f:
                    why = binary_mismatch(f.read(64))
            except OSError:
                why = ""
            if why:
                hints.append(f"{lib.relative_to(root).as_posix()}: {why}")
    pyfmu = None
    if (root / "resources" / "slavemodule.txt").is_file():
        pyfmu = "?"
        try:
            mv = re.search(r"__version__\s*=\s*['\"]([^'\"]+)",
                           (root / "resources" / "pythonfmu" / "_version.py").read_text())
            pyfmu = mv.group(1) if mv else "?"
        except OSError:
            pass
    return {"hints": hints, "own": own, "pythonfmu": pyfmu}


def _remember(root: Path) -> None:
    try:
        cwd = os.getcwd()
    except OSError:
        cwd = None
    note = _binary_notes(root)
    note["cwd"] = cwd
    with _NOTES_LOCK:
        _NOTES[str(root)] = note
        while len(_NOTES) > _NOTES_MAX:
            _NOTES.popitem(last=False)


def _restore_cwd(root: Path | None, note: dict | None) -> None:
    """Back to the working directory of before the load if fmpy left the process inside the FMU's folder."""
    try:
        cwd = os.getcwd()
    except OSError:                  # the folder fmpy left us in was removed
        cwd = None
    inside = cwd is not None and root is not None and (cwd == str(root) or cwd.startswith(str(root) + os.sep))
    if cwd is None or inside:
        for target in ((note or {}).get("cwd"), str(Path.home()), "/"):
            if target:
                try:
                    os.chdir(target)
                    return
                except OSError:
                    continue


def load_error(path: str | Path, instance: str, exc: BaseException, unzipdir: str | Path | None = None) \
        -> FmuLoadError:
    """The FmuLoadError for a binary that failed to load (or instantiate): the loader's message plus a hint
    (wrong architecture, not a shared library, a missing dependency, what a PythonFMU FMU needs). Also puts the
    process back into its working directory if fmpy's failed load left it inside the FMU's folder."""
    root = Path(unzipdir) if unzipdir else None
    with _NOTES_LOCK:
        note = _NOTES.pop(str(root), None) if root is not None else None
    _restore_cwd(root, note)
    if root is not None and root.is_dir():
        note = {**_binary_notes(root), "cwd": (note or {}).get("cwd")}
    note = note or {"hints": [], "own": set(), "pythonfmu": None}
    hints = list(note["hints"])
    text = str(exc)
    m = re.search(r"(?:^|[\s/:])(lib[\w.+-]+\.so[\w.]*): cannot open shared object file", text)
    if m and "python" not in m.group(1) and m.group(1) not in note["own"] and not hints:
        hints.append(f"a library the binary needs ({m.group(1)}) is not found: install it or add its folder to "
                     f"LD_LIBRARY_PATH (`ldd` on the binary lists what is missing)")
    pyfmu = note["pythonfmu"]
    if pyfmu is not None or "libpython" in text:
        what = f"a PythonFMU {pyfmu} FMU" if pyfmu else "the binary needs libpython"
        built = _build_info(root)
        if built:
            what += f" built with Python {built.get('python')} (pythonfmu {built.get('pythonfmu')})"
        hints.append(f"{what}: its binary runs the Python code in resources/ in the host's interpreter and needs "
                     f"libpython3 (this process: Python {_host.python_version()}, {_libpython()}); in a host "
                     f"that is not Python, load it with LD_PRELOAD={_libpython()}")
    hint = ("; hint: " + "; ".join(hints)) if hints else ""
    return FmuLoadError(f"cannot load the binary of {path} (instance {instance!r}): {type(exc).__name__}: "
                        f"{exc}{hint}")


def _build_info(root: Path | None) -> dict | None:
    """fmus/build.py's build record (``resources/<bundle>/eecosim_build.json``) of an extracted FMU, if any."""
    if root is None:
        return None
    for f in sorted((root / "resources").glob("*/eecosim_build.json")):
        try:
            return json.loads(f.read_text())
        except (OSError, ValueError):
            return None
    return None
