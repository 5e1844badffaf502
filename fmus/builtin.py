"""eecosim's ``builtin:NAME`` FMUs, both kinds, and ``eecosim build-fmus``.

The harness resolves ``builtin:NAME`` in system files through :func:`builtin_fmus` (registered as the
``eecosim`` resolver of :mod:`eecosim.engine.builtins`). Names:

* ``Robot``, ``BistableEndEffector``, ``RigidEndEffector`` and the interface-model FMUs ``RobotIfm``,
  ``BistableEndEffectorIfm``, ``RigidEndEffectorIfm`` (:mod:`eecosim.fmus.interface_fmus`; the bi-stable scenario
  system files name them): the FMU a
  study runs. The native FMI 2.0 FMU (``fmus/native/``) where the native FMUs can be built, i.e. where there is a
  C compiler; else the pythonfmu FMU (``fmus/build.py``). Both compute the same numbers bit for bit (tests/native), so only the speed differs.
  ``EECOSIM_FMUS=pythonfmu`` (or ``native``) in the environment chooses the kind.
* ``<Name>_pythonfmu``: the pythonfmu FMU (the design card's FMU), always.
* ``<Name>_native_fmi2``, ``<Name>_native_fmi3``: the native FMI 2.0 / FMI 3.0 co-simulation FMUs.

:func:`build_all_kinds` builds the pythonfmu FMUs into ``fmus/build/`` and the native ones into
``fmus/build/native/``, each with its own manifest and build lock. Without a C compiler it says so and leaves the
native FMUs out (``builtin:Robot`` then is the pythonfmu FMU).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import shutil
import sys
from pathlib import Path

from eecosim.engine.cachedir import cache_dir

from eecosim.fmus import build as pythonfmu_build
from eecosim.fmus.native import build as native_build

MODELS = tuple(native_build.MODELS)
KIND_VARIABLE = "EECOSIM_FMUS"
KINDS = ("native", "pythonfmu")
# FMUs of the pythonfmu kind only (builtin:<Name> is the pythonfmu one): none since the interface-model FMUs have
# their native mirror
PYTHONFMU_ONLY = tuple(n for n in pythonfmu_build.FMUS if n not in MODELS)


def native_available() -> str | None:
    """None where the native FMUs can be built here, else why not."""
    try:
        native_build.c_compiler()
    except native_build.BuildError as exc:
        return str(exc)
    return None


def preferred_kind() -> str:
    """The kind ``builtin:Robot`` names: ``$EECOSIM_FMUS``, else native where a C compiler is found."""
    kind = os.environ.get(KIND_VARIABLE, "").strip().lower()
    if kind and kind not in KINDS:
        raise ValueError(f"{KIND_VARIABLE}={kind!r}: expected one of {', '.join(KINDS)}")
    return kind or ("native" if native_available() is None else "pythonfmu")


_LAST: tuple | None = None   # (fingerprint, names -> paths) of the last builtin_fmus() of this process
#: the sources the build checks and their folders, listed once (a file added to or removed from a folder changes
#: the folder's modification time, which the fingerprint holds: then they are listed again)
_SOURCES: tuple | None = None


def _stat(path) -> tuple:
    try:
        st = os.stat(path)
    except OSError:
        return (str(path), None)
    return (str(path), st.st_mtime_ns, st.st_size)


def _sources() -> tuple[list[str], list[str]]:
    global _SOURCES
    if _SOURCES is None:
        files = [str(p) for _, p in pythonfmu_build._sources()] + [str(p) for p in native_build.source_files_checked()]
        _SOURCES = (sorted({os.path.dirname(f) for f in files}), files)
    return _SOURCES


def _fingerprint(paths: dict[str, Path]) -> tuple:
    """What the build checks (its sources and their folders, the built files, the manifests, the kind asked for),
    by modification time and size: unchanged, the last answer stands without re-hashing the sources and the FMU
    files."""
    dirs, files = _sources()
    files = files + [str(p) for p in paths.values()]
    files += [str(pythonfmu_build.DEFAULT_OUT / pythonfmu_build.MANIFEST),
              str(native_build.DEFAULT_OUT / native_build.MANIFEST)]
    return (os.environ.get(KIND_VARIABLE, ""), os.environ.get("CC", ""), tuple(_stat(d) for d in dirs),
            tuple(_stat(f) for f in files))


def _compilers() -> list:
    """The compilers the native build would use, as files (resolved path, size, mtime): an upgrade in place is a
    new file."""
    out = []
    for target in native_build.TARGETS:
        try:
            cc = native_build._compiler_for(target)
        except native_build.BuildError:
            cc = None
        exe = shutil.which(cc.split()[0]) if cc else None
        out.append((target, cc) + (_stat(Path(os.path.realpath(exe))) if exe else (None,)))
    return out


def _stamp_fingerprint(paths: dict[str, Path]) -> list:
    """:func:`_fingerprint` and what a process may change: the compilers, the interpreter, pythonfmu's files."""
    spec = importlib.util.find_spec("pythonfmu")
    pfmu = _stat(Path(spec.origin)) if spec is not None and spec.origin else None
    return json.loads(json.dumps([_fingerprint(paths), _compilers(), sys.executable, sys.version, pfmu]))


def _stamp_path() -> Path | None:
    folder = cache_dir("builtin")
    if folder is None:
        return None
    key = hashlib.sha256(f"{pythonfmu_build.DEFAULT_OUT}\0{sys.executable}".encode()).hexdigest()[:16]
    return folder / f"{key}.json"


def _stamped() -> dict[str, Path] | None:
    """The answer another process saved (:func:`_stamp`), if nothing it was checked against changed since."""
    path = _stamp_path()
    try:
        saved = json.loads(path.read_text()) if path is not None else None
        out = {name: Path(p) for name, p in saved["fmus"].items()}
        fp = saved["fingerprint"]
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return out if fp == _stamp_fingerprint(out) else None


def _stamp(out: dict[str, Path]) -> None:
    """Save the answer for the next process: written whole and renamed into place (a reader sees the old file or
    the new one), in the cache folder ``builtin`` (eecosim.engine.cachedir); an unwritable cache saves nothing."""
    path = _stamp_path()
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"fmus": {k: str(v) for k, v in out.items()},
                                   "fingerprint": _stamp_fingerprint(out)}))
        os.replace(tmp, path)
    except OSError:
        pass


def builtin_fmus() -> dict[str, Path]:
    """Every builtin FMU by name (see the module docstring), building what is missing or stale. Once per process
    while nothing the build checks changed (:func:`_fingerprint`), and once for all processes: the answer is
    saved in the cache folder with what it was checked against (:func:`_stamp_fingerprint`: the files' modification
    times and sizes, the compilers, the interpreter), and a process that finds it unchanged uses it without
    hashing the sources and the FMU files again."""
    global _LAST, _SOURCES
    if _LAST is not None:
        fp = _fingerprint(_LAST[1])
        if fp == _LAST[0]:
            return dict(_LAST[1])
        if fp[2] != _LAST[0][2]:
            _SOURCES = None     # a source folder changed: its files are listed again
    out = _stamped()
    if out is None:
        out = _builtin_fmus()
        _stamp(out)
    _LAST = (_fingerprint(out), dict(out))
    return dict(out)


def _builtin_fmus() -> dict[str, Path]:
    kind = preferred_kind()
    py = pythonfmu_build.ensure_fmus()
    out: dict[str, Path] = {f"{name}_pythonfmu": path for name, path in py.items()}
    native = native_build.ensure_native_fmus() if kind == "native" or native_available() is None else {}
    out.update(native)
    for name in MODELS:
        out[name] = native[native_build.identifier(name, 2)] if kind == "native" else py[name]
    for name in PYTHONFMU_ONLY:
        out[name] = py[name]
    return out


def build_all_kinds(out_dir: str | Path | None = None, force: bool = False) -> tuple[dict, dict | None, str | None]:
    """(pythonfmu manifest, native manifest or None, why the native FMUs were not built or None)."""
    out = Path(out_dir) if out_dir is not None else pythonfmu_build.DEFAULT_OUT
    py = pythonfmu_build.build_all(out, force=force)
    why = native_available()
    if why is not None:
        return py, None, why
    return py, native_build.build_native_fmus(out / "native", force=force), None


def main(argv: list[str] | None = None) -> int:
    """``eecosim build-fmus [--out-dir DIR] [--force]``: both kinds, one line per FMU."""
    ap = argparse.ArgumentParser(prog="eecosim build-fmus", description="build the pythonfmu FMUs and, where a C "
                                 "compiler is found, the native FMI 2.0/3.0 FMUs (see fmus/README.md)")
    ap.add_argument("--out-dir", default=None, help=f"output folder (default {pythonfmu_build.DEFAULT_OUT}; the "
                                                    "native FMUs go into its native/ subfolder)")
    ap.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    args = ap.parse_args(argv)
    out = Path(args.out_dir) if args.out_dir else pythonfmu_build.DEFAULT_OUT
    try:
        py, native, why = build_all_kinds(out, force=args.force)
    except (pythonfmu_build.BuildError, native_build.BuildError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for e in py["fmus"].values():
        print(f"{out / e['file']}  sha256 {e['sha256'][:16]}  {len(e['variables'])} variables  (pythonfmu)")
    if native is None:
        print(f"note: native FMUs not built: {why}")
    else:
        for e in native["fmus"].values():
            print(f"{out / 'native' / e['file']}  sha256 {e['sha256'][:16]}  {len(e['variables'])} variables  "
                  f"(native FMI {e['fmi']}.0; {', '.join(e['platforms']) or 'no platform'})")
        for n in native.get("notes", []):
            print(f"note: {n}")
    print(f"manifests: {out / pythonfmu_build.MANIFEST}"
          + ("" if native is None else f", {out / 'native' / native_build.MANIFEST}"))
    try:
        kind = preferred_kind()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"builtin:{', builtin:'.join(MODELS)}: the {kind} FMUs")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
