"""Build the three FMUs with pythonfmu, self-contained, with a manifest; rebuild only when the sources change.

Each .fmu carries, under ``resources/``, the pythonfmu package (pythonfmu does that) and a private copy of the
modules it imports: this package's FMU layer and the standard-library-only part of :mod:`models`, bundled as the
package ``eecosim_<Name>_<source hash>`` (imports rewritten to point into it). The name, unique per FMU and
source version, keeps FMUs apart when several are loaded into one Python interpreter (pythonfmu shares the
interpreter and its ``sys.modules``, and a package's submodules are looked up where it was first imported) and
keeps the FMU from picking up a ``models`` package of the host. So a .fmu runs on
any machine with Python and pythonfmu's runtime; nothing of this repository is needed.

Output folder (default ``fmus/build/``, git-ignored): ``<Name>.fmu`` and ``manifest.json`` with, per FMU, the
file, its sha256, the source hash and the variables (name, value reference, type, causality, variability,
unit, start). API: :func:`build_all`, :func:`ensure_fmus`; CLI: :func:`main` (``eecosim build-fmus``).
"""

from __future__ import annotations

import argparse
import ast
import functools
import hashlib
import importlib.util
import json
import os
import platform
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree

HERE = Path(__file__).resolve().parent
MODELS = Path(importlib.util.find_spec("eecosim.models").origin).parent   # models/ in the repository, eecosim/models in a wheel
DEFAULT_OUT = HERE / "build"
MANIFEST = "manifest.json"
BUILD_INFO = "eecosim_build.json"   # inside the bundle (resources/<bundle>/): how the FMU was built, for load hints

# FMU model identifier -> module of fmus/ that defines the class
FMUS = {
    "BistableEndEffector": "bistable_end_effector",
    "RigidEndEffector": "rigid_end_effector",
    "Robot": "robot",
    # the interface-model FMUs (fmus/interface_fmus.py; native mirror: fmus/native/, EE_INTERFACE_MODEL)
    "RobotIfm": "interface_fmus",
    "BistableEndEffectorIfm": "interface_fmus",
    # a robot arm's n joints at the contact pose (native mirror: fmus/native/, robot_arm.c)
    "RobotArm": "robot_arm",
    "RigidEndEffectorIfm": "interface_fmus",
}
# sources bundled into every FMU (models/reference.py needs scipy and is not bundled)
FMU_SOURCES = ("_base.py", "stepping.py", "bistable_end_effector.py", "rigid_end_effector.py", "robot.py",
               "interface_model.py", "interface_fmus.py", "arm_stepping.py", "robot_arm.py")
MODEL_SOURCES = ("params.py", "mechanism.py", "contact.py", "end_effector.py", "robot.py", "controller.py",
                 "integrate.py", "scenarios.py", "arm_joints.py")
BUILD_OPTIONS = {"canGetAndSetFMUstate": True, "canSerializeFMUstate": True}


class BuildError(RuntimeError):
    """An FMU could not be built; the message says which and why."""


def _sources() -> list[tuple[str, Path]]:
    files = [(f"fmus/{n}", HERE / n) for n in FMU_SOURCES] + [(f"models/{n}", MODELS / n)
                                                              for n in MODEL_SOURCES]
    files.append(("fmus/build.py", HERE / "build.py"))
    return files


def source_hash() -> str:
    """sha256 over the bundled sources, this build script and the pythonfmu version."""
    import pythonfmu
    h = hashlib.sha256(f"pythonfmu {pythonfmu.__version__}\n".encode())
    for rel, path in _sources():
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


_IMPORT = re.compile(r"^(\s*)(from|import)\s+eecosim\.(models|fmus)(?=[.\s])", re.M)


def _write_bundle(staging: Path, bundle: str) -> None:
    """Copy the sources into ``staging/<bundle>/{fmus,models}`` with imports of models/fmus rewritten."""
    for sub, names, src_dir in (("fmus", FMU_SOURCES, HERE), ("models", MODEL_SOURCES, MODELS)):
        d = staging / bundle / sub
        d.mkdir(parents=True)
        (d / "__init__.py").write_text(f'"""eecosim {sub} modules bundled into an FMU."""\n')
        for name in names:
            source = (src_dir / name).read_text()
            _check_imports(_rewrite(source, _ANY_BUNDLE), f"{sub}/{name}", bundle)
            (d / name).write_text(_rewrite(source, bundle))
    (staging / bundle / "__init__.py").write_text(f'"""eecosim FMU bundle {bundle}."""\n')


_ANY_BUNDLE = "_bundle_"   # the bundle's name while the imports are checked: one parse per source, not per FMU


def _rewrite(text: str, bundle: str) -> str:
    return _IMPORT.sub(lambda m: f"{m.group(1)}{m.group(2)} {bundle}.{m.group(3)}", text)


def _check_imports(text: str, where: str, bundle: str) -> None:
    """``text`` (rewritten for the bundle ``_ANY_BUNDLE``) imports only what an FMU can carry."""
    allowed = {"math", "operator", "functools", "dataclasses", "typing", "abc", "xml", "__future__", "pythonfmu",
               _ANY_BUNDLE}
    for n in _imported(text):
        if n.split(".")[0] not in allowed:
            allowed = sorted((allowed - {_ANY_BUNDLE}) | {bundle})
            raise BuildError(f"{where}: import of {n!r} cannot be bundled (allowed: {allowed})")


@functools.lru_cache(maxsize=256)
def _imported(text: str) -> tuple[str, ...]:
    """The absolute module names ``text`` imports (parsed once per distinct source in a process)."""
    out: list[str] = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not node.level:
            out.append(node.module or "")
    return tuple(out)


# The FMU's entry script. pythonfmu 0.7's native loader (PySlaveInstance.cpp, findClass) re-executes this file in
# the module's globals at every instantiation and then Py_DECREFs the module's dict, a borrowed reference: after a
# few instances the dict is freed and instantiation fails ("module has no attribute ..."). Each execution of this
# file therefore stores one more reference to its globals, which balances that decrement.
_ENTRY = '''"""FMU entry point of {name} (generated by fmus/build.py)."""
globals().setdefault("_pythonfmu_refs", []).append(globals())
from {bundle}.fmus.{module} import {name}  # noqa: E402,F401
'''


def _variables(fmu: Path) -> list[dict]:
    with zipfile.ZipFile(fmu) as z:
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.find("ModelVariables"):
        typ = next(iter(sv))
        out.append({"name": sv.get("name"), "valueReference": int(sv.get("valueReference")), "type": typ.tag,
                    "causality": sv.get("causality"), "variability": sv.get("variability") or "continuous",
                    "unit": typ.get("unit"), "start": typ.get("start")})
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _read_manifest(out: Path) -> dict | None:
    try:
        return json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError):
        return None


def _up_to_date(out: Path, manifest: dict | None, src: str) -> bool:
    if not manifest or manifest.get("source_hash") != src:
        return False
    for name in FMUS:
        entry = manifest.get("fmus", {}).get(name)
        if not entry or not (out / entry["file"]).is_file() or _sha256(out / entry["file"]) != entry["sha256"]:
            return False
    return True


def build_all(out_dir: str | Path | None = None, force: bool = False) -> dict:
    """Build the FMUs into ``out_dir`` (default fmus/build/) unless up to date; returns the manifest dict."""
    from pythonfmu import __version__ as pythonfmu_version
    from pythonfmu.builder import FmuBuilder

    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    out.mkdir(parents=True, exist_ok=True)
    src = source_hash()
    manifest = _read_manifest(out)
    if not force and _up_to_date(out, manifest, src):
        return manifest
    # one builder at a time (sweep workers and test processes share fmus/build/); the others wait and then find
    # the FMUs up to date. Each .fmu and the manifest are written beside their place and renamed into it, so a
    # reader never sees a half-written archive.
    import fcntl

    with open(out / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        manifest = _read_manifest(out)
        if not force and _up_to_date(out, manifest, src):
            return manifest
        return _build_locked(out, src, FmuBuilder, pythonfmu_version)


def _build_locked(out: Path, src: str, FmuBuilder, pythonfmu_version: str) -> dict:
    entries = {}
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        with tempfile.TemporaryDirectory(prefix="eecosim_fmu_build_") as tmp:
            for name, module in FMUS.items():
                # one bundle package per FMU: a package's __path__ is fixed at its first import, so a bundle
                # shared by two FMUs would look for its remaining submodules in the first FMU's folder
                bundle = f"eecosim_{name}_{src[:12]}"
                staging = Path(tmp) / name
                _write_bundle(staging, bundle)
                (staging / bundle / BUILD_INFO).write_text(json.dumps({
                    "fmu": name, "source_hash": src, "python": platform.python_version(),
                    "python_abi": sys.abiflags or "", "pythonfmu": pythonfmu_version}, indent=2) + "\n")
                script = staging / f"{name}_{src[:12]}.py"
                script.write_text(_ENTRY.format(name=name, bundle=bundle, module=module))
                try:
                    built = Path(FmuBuilder.build_FMU(script, dest=Path(tmp) / f"{name}.fmu",
                                                      project_files=[staging / bundle], **BUILD_OPTIONS))
                except Exception as exc:
                    raise BuildError(f"building {name} failed: {type(exc).__name__}: {exc}") from exc
                finally:
                    script.unlink()
                fmu = out / f"{name}.fmu"
                part = out / f".{name}.fmu.part"
                shutil.copyfile(built, part)
                os.replace(part, fmu)
                entries[name] = {"file": fmu.name, "sha256": _sha256(fmu), "source_hash": src,
                                 "variables": _variables(fmu)}
    finally:
        sys.path[:] = saved_path
        for m in set(sys.modules) - saved_modules:
            if src[:12] in m:
                del sys.modules[m]
    manifest = {"source_hash": src, "pythonfmu": pythonfmu_version,
                "options": BUILD_OPTIONS, "fmus": entries}
    part = out / f".{MANIFEST}.part"
    part.write_text(json.dumps(manifest, indent=2) + "\n")
    os.replace(part, out / MANIFEST)
    return manifest


def ensure_fmus(out_dir: str | Path | None = None) -> dict[str, Path]:
    """Paths of the three .fmu files, building them first if missing or stale."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    manifest = build_all(out)
    return {name: out / e["file"] for name, e in manifest["fmus"].items()}


_SCRIPT_HEAD = 'globals().setdefault("_pythonfmu_refs", []).append(globals())  # see _ENTRY\n'


def build_script(script: str | Path, out_dir: str | Path, **options) -> Path:
    """Build the pythonfmu slave script ``script`` (one file, one Fmi2Slave class named like the file's stem or
    the first class) into ``out_dir/<class>.fmu``; rebuilt only when the script or pythonfmu changed.

    Used for the test fixtures (tests/faults/slaves/). ``options``: pythonfmu build options
    (e.g. ``canGetAndSetFMUstate=True``). The script gets the module-globals reference line of :data:`_ENTRY`.
    """
    import pythonfmu
    from pythonfmu.builder import FmuBuilder

    script, out = Path(script), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    text = script.read_text()
    key = hashlib.sha256(f"{pythonfmu.__version__}\n{sorted(options.items())}\n".encode() + text.encode()
                         + Path(__file__).read_bytes()).hexdigest()[:16]
    classes = [n.name for n in ast.parse(text).body if isinstance(n, ast.ClassDef)]
    if not classes:
        raise BuildError(f"{script}: no slave class defined")
    name = classes[-1]
    fmu, stamp = out / f"{name}.fmu", out / f"{name}.fmu.key"
    if fmu.is_file() and stamp.is_file() and stamp.read_text() == key:
        return fmu
    saved_path, saved_modules = list(sys.path), set(sys.modules)
    try:
        with tempfile.TemporaryDirectory(prefix="eecosim_fixture_build_") as tmp:
            staged = Path(tmp) / f"{script.stem}.py"
            staged.write_text(_SCRIPT_HEAD + text)
            try:
                FmuBuilder.build_FMU(staged, dest=fmu, **options)
            except Exception as exc:
                raise BuildError(f"building {script} failed: {type(exc).__name__}: {exc}") from exc
    finally:
        sys.path[:] = saved_path
        for m in set(sys.modules) - saved_modules:
            if m == script.stem:
                del sys.modules[m]
    stamp.write_text(key)
    return fmu


def main(argv: list[str] | None = None) -> int:
    """CLI: build the FMUs (``--out-dir``, ``--force``) and print one line per FMU."""
    ap = argparse.ArgumentParser(prog="eecosim build-fmus", description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", default=None, help=f"output folder (default {DEFAULT_OUT})")
    ap.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    args = ap.parse_args(argv)
    out = Path(args.out_dir) if args.out_dir else DEFAULT_OUT
    before = _read_manifest(out)
    try:
        manifest = build_all(out, force=args.force)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    rebuilt = args.force or before != manifest
    for name, e in manifest["fmus"].items():
        print(f"{out / e['file']}  sha256 {e['sha256'][:16]}  {len(e['variables'])} variables"
              f"{'' if rebuilt else '  (up to date)'}")
    print(f"manifest: {out / MANIFEST}  source hash {manifest['source_hash'][:16]}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
