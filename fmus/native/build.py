"""Build the native FMUs: the models as FMI 2.0 and FMI 3.0 co-simulation FMUs in C99 (libm only).

Fourteen FMUs, ``<Name>_native_fmi2.fmu`` and ``<Name>_native_fmi3.fmu`` for Name in BistableEndEffector,
RigidEndEffector, Robot, the interface-model FMUs RobotIfm, BistableEndEffectorIfm, RigidEndEffectorIfm
and the robot arm RobotArm (fmus/interface_fmus.py, fmus/robot_arm.py;
the same glue compiled with ``EE_INTERFACE_MODEL``); the model identifier (and the binary's name) is the file's stem.

The variable contract is not written twice: :func:`describe` instantiates the pythonfmu class of the model
(``fmus/<module>.py``) and walks its variables (name, value reference, type, causality, variability, initial,
unit, description, start value) and its model attributes (description, author, DefaultExperiment). From that one
description this module writes

* ``variables.h``: the C struct of the variables and the variable table of the FMI layer (value reference,
  type, causality, variability, offset, start), compiled into the binary;
* ``modelDescription.xml`` for FMI 2.0 and for FMI 3.0 (units, log categories, DefaultExperiment, variables,
  ModelStructure), with the FMI 2.0 ``<SourceFiles>`` and the FMI 3.0 ``sources/buildDescription.xml``.

Each FMU carries its C sources under ``sources/`` (one flat folder, FMI headers included) and binaries for
Linux x86-64 (``cc``/``$CC``) and, when ``x86_64-w64-mingw32-gcc`` is installed, Windows x86-64; a missing
cross compiler is reported and skipped, a missing C compiler is a :class:`BuildError`.

Output folder (default ``fmus/build/native/``, git-ignored) with ``manifest.json`` like fmus/build.py's: per FMU
the file, its sha256, the source hash, the FMI version, the platforms and the variables. A build is skipped when
the manifest's source hash (over the C sources, the Python files the description comes from, this script and
the compilers' versions) matches and every file is present with its sha256; one builder at a time (file lock).

API: :func:`build_native_fmus`, :func:`ensure_native_fmus`, :func:`describe`; CLI ``python -m eecosim.fmus.native.build``.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, tostring
from xml.dom import minidom

HERE = Path(__file__).resolve().parent
SRC = HERE / "src"
# "fmus/x.py", "models/x.py" of DESCRIPTION_SOURCES -> the package folders (the repository's or a wheel's)
PACKAGE_DIRS = {"fmus": HERE.parent, "models": Path(importlib.util.find_spec("eecosim.models").origin).parent}
DEFAULT_OUT = HERE.parent / "build" / "native"
MANIFEST = "manifest.json"

# model -> (module of fmus/ with the pythonfmu class, class name, glue C file in src/models)
MODELS = {
    "BistableEndEffector": ("eecosim.fmus.bistable_end_effector", "BistableEndEffector", "bistable_end_effector.c"),
    "RigidEndEffector": ("eecosim.fmus.rigid_end_effector", "RigidEndEffector", "rigid_end_effector.c"),
    "Robot": ("eecosim.fmus.robot", "Robot", "robot.c"),
    # the interface-model FMUs (fmus/interface_fmus.py): the same glue with EE_INTERFACE_MODEL
    "RobotIfm": ("eecosim.fmus.interface_fmus", "RobotIfm", "robot.c"),
    "BistableEndEffectorIfm": ("eecosim.fmus.interface_fmus", "BistableEndEffectorIfm", "bistable_end_effector.c"),
    # the robot arm's n joints at the contact pose (fmus/robot_arm.py, models/arm_joints.py)
    "RobotArm": ("eecosim.fmus.robot_arm", "RobotArm", "robot_arm.c"),
    "RigidEndEffectorIfm": ("eecosim.fmus.interface_fmus", "RigidEndEffectorIfm", "rigid_end_effector.c"),
}
# models whose glue is compiled with EE_INTERFACE_MODEL 1 (variables.h): the interface model's variables
INTERFACE_MODELS = {"RobotIfm", "BistableEndEffectorIfm", "RigidEndEffectorIfm"}
# FMI 3.0: the end-effectors return early from fmi3DoStep at a contact onset and at the sensor trip (the
# interface-model ones too: the flange and its forced response integrated to the event, which the robot is then
# stepped to), the robot at its motion law's breakpoints (end of acceleration, t_react, standstill); RobotIfm does
# not (its forced response is the end-effector's over exactly its step, and the end-effector already follows the
# command's breakpoints inside the step); RobotArm as Robot on a step without the forced response (ifm_valid = 0),
# never on one with it (as RobotIfm)
EARLY_RETURN = {"BistableEndEffector", "RigidEndEffector", "Robot", "BistableEndEffectorIfm", "RigidEndEffectorIfm",
                "RobotArm"}
FMI_VERSIONS = (2, 3)

CORE = ("fmi/model.h", "fmi/core.h", "fmi/core.c")
API = {2: ("fmi/fmi2.c",), 3: ("fmi/fmi3.c", "fmi/fmi3_unsupported.h")}
PHYSICS = ("physics/eecosim_physics.h", "physics/eecosim_physics.c", "physics/eecosim_stepping.h",
           "physics/eecosim_stepping.c", "physics/eecosim_interface.h", "physics/eecosim_interface.c",
           "physics/eecosim_arm.h", "physics/eecosim_arm.c")
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
# the Python files the contract is read from (a change there changes the description)
DESCRIPTION_SOURCES = ("fmus/_base.py", "fmus/bistable_end_effector.py", "fmus/rigid_end_effector.py",
                       "fmus/robot.py", "fmus/stepping.py", "fmus/interface_fmus.py", "fmus/interface_model.py",
                       "models/params.py", "models/scenarios.py", "models/controller.py", "fmus/robot_arm.py",
                       "fmus/arm_stepping.py", "models/arm_joints.py")

CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-fno-fast-math", "-Wall", "-Wextra", "-fvisibility=hidden")
TARGETS = {   # target -> (FMI 2.0 platform folder, FMI 3.0 platform tuple, compiler, extension, extra flags)
    "linux64": ("linux64", "x86_64-linux", None, ".so", ("-fPIC",)),
    "win64": ("win64", "x86_64-windows", "x86_64-w64-mingw32-gcc", ".dll",
              ("-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1")),
}

LOG_CATEGORIES = (("logStatusWarning", "Log messages with status Warning."),
                  ("logStatusDiscard", "Log messages with status Discard."),
                  ("logStatusError", "Log messages with status Error."),
                  ("logStatusFatal", "Log messages with status Fatal."),
                  ("logAll", "Log all messages (informational ones only with debug logging on)."))


class BuildError(RuntimeError):
    """A native FMU could not be built; the message says which and why."""


# ------------------------------------------------------------------------------------------ the description
def describe(name: str) -> dict:
    """The variable contract of model ``name``, read from its pythonfmu class (an instance's ``vars``)."""
    import importlib

    from pythonfmu.variables import Boolean, Integer, Real

    module, cls_name, _ = MODELS[name]
    cls = getattr(importlib.import_module(module), cls_name)
    slave = cls(instance_name="describe")
    variables = []
    for vr, v in slave.vars.items():
        kind = {Real: "Float64", Integer: "Int32", Boolean: "Boolean"}[type(v)]
        value = getattr(slave, v.local_name)
        start = float(value) if kind == "Float64" else (int(value) if kind == "Int32" else bool(value))
        variables.append({
            "name": v.name, "valueReference": int(vr), "type": kind,
            "causality": v.causality.name, "variability": v.variability.name,
            "initial": v.initial.name if v.initial is not None else None,
            "description": v.description, "unit": slave._units.get(v.name), "start": start,
        })
    de = cls.default_experiment
    return {
        "name": name, "description": cls.description, "author": cls.author,
        "default_experiment": {"startTime": de.start_time, "stopTime": de.stop_time, "stepSize": de.step_size},
        "variables": variables,
    }


# ------------------------------------------------------------------------------------------ generated files
_C_TYPE = {"Float64": "double", "Int32": "int32_t", "Boolean": "int"}
_EE_TYPE = {"Float64": "EE_FLOAT64", "Int32": "EE_INT32", "Boolean": "EE_BOOLEAN"}
_EE_CAUS = {"parameter": "EE_PARAMETER", "input": "EE_INPUT", "output": "EE_OUTPUT", "local": "EE_LOCAL"}
_EE_VAR = {"fixed": "EE_FIXED", "tunable": "EE_TUNABLE", "discrete": "EE_DISCRETE", "continuous": "EE_CONTINUOUS"}


def _c_double(x: float) -> str:
    r = repr(float(x))
    return r if any(c in r for c in ".en") else r + ".0"


def variables_header(desc: dict, token: str, early_return: bool) -> str:
    """``variables.h`` of a model: its variables as a C struct and the FMI layer's table."""
    lines = [f"/* variables.h -- {desc['name']}: generated by fmus/native/build.py from the pythonfmu class; do not "
             f"edit. */",
             "#ifndef EECOSIM_VARIABLES_H", "#define EECOSIM_VARIABLES_H", "", "#include <stddef.h>",
             "#include <stdint.h>", '#include "model.h"', "",
             f'#define EE_MODEL_NAME "{desc["name"]}"', f'#define EE_TOKEN "{token}"',
             f"#define EE_MIGHT_RETURN_EARLY {1 if early_return else 0}",
             f"#define EE_INTERFACE_MODEL {1 if desc['name'] in INTERFACE_MODELS else 0}", "", "typedef struct {"]
    for v in desc["variables"]:
        unit = f" [{v['unit']}]" if v["unit"] else ""
        lines.append(f"    {_C_TYPE[v['type']]} {v['name']};  /* vr {v['valueReference']}, {v['causality']}{unit} */")
    lines += ["} ee_vars;", "", "enum {"]
    lines += [f"    EE_VR_{v['name']} = {v['valueReference']}," for v in desc["variables"]]
    lines += ["};", "", "/* the model glue defines EE_MODEL_STRUCT (which starts with ee_vars v) before using this */",
              "#define EE_VARIABLE_TABLE \\"]
    rows = []
    for v in desc["variables"]:
        start = v["start"]
        start_c = _c_double(start) if v["type"] == "Float64" else (str(int(start)) + ".0")
        rows.append(f'    {{{v["valueReference"]}u, "{v["name"]}", {_EE_TYPE[v["type"]]}, {_EE_CAUS[v["causality"]]}, '
                    f'{_EE_VAR[v["variability"]]}, offsetof(EE_MODEL_STRUCT, v.{v["name"]}), {start_c}}}')
    lines.append(", \\\n".join(rows))
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _pretty(root: Element) -> str:
    return minidom.parseString(tostring(root, encoding="unicode")).toprettyxml(indent="  ", encoding="UTF-8").decode()


def _start_text(v: dict) -> str:
    if v["type"] == "Boolean":
        return "true" if v["start"] else "false"
    if v["type"] == "Int32":
        return str(int(v["start"]))
    return repr(float(v["start"]))


def model_description(desc: dict, fmi: int, identifier: str, token: str, sources: list[str],
                      early_return: bool) -> str:
    """modelDescription.xml (FMI 2.0 or 3.0) of the model."""
    units = sorted({v["unit"] for v in desc["variables"] if v["unit"]})
    attrs = {"fmiVersion": "2.0" if fmi == 2 else "3.0", "modelName": desc["name"],
             "guid" if fmi == 2 else "instantiationToken": token, "description": desc["description"],
             "author": desc["author"], "generationTool": "eecosim fmus/native/build.py",
             "variableNamingConvention": "structured"}
    if fmi == 2:
        attrs["numberOfEventIndicators"] = "0"
    root = Element("fmiModelDescription", attrs)
    state = "FMUstate" if fmi == 2 else "FMUState"   # the attribute's spelling differs between the versions
    cs = {"modelIdentifier": identifier, "canHandleVariableCommunicationStepSize": "true",
          f"canGetAndSet{state}": "true", f"canSerialize{state}": "true", "needsExecutionTool": "false",
          "canBeInstantiatedOnlyOncePerProcess": "false"}
    if fmi == 2:
        cs.update({"canNotUseMemoryManagementFunctions": "true", "canInterpolateInputs": "false",
                   "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
                   "providesDirectionalDerivative": "false"})
        el = SubElement(root, "CoSimulation", cs)
        sf = SubElement(el, "SourceFiles")
        for s in sources:
            if s.endswith(".c"):
                SubElement(sf, "File", name=s)
    else:
        cs.update({"providesIntermediateUpdate": "false", "mightReturnEarlyFromDoStep":
                   "true" if early_return else "false", "canReturnEarlyAfterIntermediateUpdate": "false",
                   "hasEventMode": "true", "providesEvaluateDiscreteStates": "false",
                   "canHandleVariableCommunicationStepSize": "true"})
        SubElement(root, "CoSimulation", cs)
    # SI base-unit exponents, as fmus/_base.py writes them (units with fractional exponents get no BaseUnit);
    # imported here: fmus/_base.py imports pythonfmu, which resolving a builtin name does not need
    from eecosim.fmus._base import _BASE_UNITS

    ud = SubElement(root, "UnitDefinitions")
    for u in units:
        ue = SubElement(ud, "Unit", name=u)
        base = _BASE_UNITS.get(u)
        if base:
            SubElement(ue, "BaseUnit", {k: str(x) for k, x in base.items()})
    lc = SubElement(root, "LogCategories")
    for n, d in LOG_CATEGORIES:
        SubElement(lc, "Category", name=n, description=d)
    de = desc["default_experiment"]
    SubElement(root, "DefaultExperiment", {k: repr(float(x)) for k, x in de.items() if x is not None})
    mv = SubElement(root, "ModelVariables")
    outputs = []
    for i, v in enumerate(desc["variables"], start=1):
        a = {"name": v["name"], "valueReference": str(v["valueReference"])}
        if v["description"]:
            a["description"] = v["description"]
        a["causality"] = v["causality"]
        a["variability"] = v["variability"]
        if v["initial"]:
            a["initial"] = v["initial"]
        if v["causality"] == "output":
            outputs.append((i, v["valueReference"]))
        if fmi == 2:
            sv = SubElement(mv, "ScalarVariable", a)
            t = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean"}[v["type"]]
            ta = {"start": _start_text(v)}
            if v["unit"]:
                ta["unit"] = v["unit"]
            SubElement(sv, t, ta)
        else:
            if v["unit"]:
                a["unit"] = v["unit"]
            a["start"] = _start_text(v)
            SubElement(mv, v["type"], a)
    if fmi == 3:   # FMI 3.0 wants exactly one independent variable (not in the pythonfmu contract; get only)
        SubElement(mv, "Float64", name="time", valueReference=str(time_value_reference(desc)),
                   causality="independent", variability="continuous", unit="s",
                   description="simulation time (the independent variable)")
    ms = SubElement(root, "ModelStructure")
    if fmi == 2:
        out = SubElement(ms, "Outputs")
        for i, _ in outputs:
            SubElement(out, "Unknown", index=str(i))
    else:
        for _, vr in outputs:
            SubElement(ms, "Output", valueReference=str(vr))
    return _pretty(root)


def time_value_reference(desc: dict) -> int:
    """Value reference of the FMI 3.0 independent variable ``time``: the first one after the contract's."""
    return max(v["valueReference"] for v in desc["variables"]) + 1


def build_description(identifier: str, sources: list[str]) -> str:
    """sources/buildDescription.xml (FMI 3.0)."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    bc = SubElement(root, "BuildConfiguration", modelIdentifier=identifier)
    fs = SubElement(bc, "SourceFileSet", language="C99", compilerOptions="-ffp-contract=off -fno-fast-math")
    for s in sources:
        if s.endswith(".c"):
            SubElement(fs, "SourceFile", name=s)
    SubElement(bc, "Library", name="m")
    return _pretty(root)


# ------------------------------------------------------------------------------------------ compiling
def fmi_headers() -> Path:
    import fmpy

    d = Path(fmpy.__file__).parent / "c-code"
    if not (d / "fmi2Functions.h").is_file() or not (d / "fmi3Functions.h").is_file():
        raise BuildError(f"the FMI headers are not in {d} (fmpy {fmpy.__version__})")
    return d


#: (CC, PATH) -> (the compiler found, its path): c_compiler is asked per sweep point (a point's id names the FMU
#: kind), and shutil.which stats every PATH entry; a hit is kept while its file is still executable
_FOUND: dict = {}


def c_compiler() -> str:
    """The C compiler for Linux: $CC, else cc, gcc or clang on PATH; BuildError if there is none."""
    key = (os.environ.get("CC"), os.environ.get("PATH"))
    hit = _FOUND.get(key)
    if hit is not None and os.access(hit[1], os.X_OK):
        return hit[0]
    for cand in ([os.environ["CC"]] if os.environ.get("CC") else []) + ["cc", "gcc", "clang"]:
        found = shutil.which(cand.split()[0])
        if found:
            _FOUND[key] = (cand, found)
            return cand
    raise BuildError("no C compiler found ($CC, cc, gcc, clang): install one (Debian: apt-get install gcc) to "
                     "build the native FMUs; the pythonfmu FMUs (fmus/build.py) need none")


def _compiler_for(target: str) -> str | None:
    cc = TARGETS[target][2]
    if cc is None:
        return c_compiler()
    return cc if shutil.which(cc) else None


@functools.lru_cache(maxsize=None)   # a compiler does not change under a running process
def _compiler_version(cc: str) -> str:
    try:
        p = subprocess.run(cc.split() + ["--version"], capture_output=True, text=True, timeout=30)
        return (p.stdout.splitlines() or [""])[0]
    except (OSError, subprocess.SubprocessError):
        return "?"


class ObjectCache:
    """Object files of the sources every FMU of one build shares (the FMI layer, the physics), compiled once per
    target and translation unit (the preprocessed source, :func:`_object_key`: the physics and the FMI layer's core
    once for both FMI versions) instead of once per FMU; only the model glue (which includes the FMU's variables.h)
    is compiled per FMU. Thread-safe; lives as long as its folder (one build_native_fmus call)."""

    def __init__(self, folder: Path):
        import threading

        self.folder = folder
        self._lock = threading.Lock()
        self._entries: dict = {}
        self._content: dict = {}   # (cc, target, fmi, c_file) -> _object_key ('' when the preprocessor failed)

    def get(self, cc: str, target: str, fmi: int, src_dir: Path, c_file: str) -> tuple[Path, str]:
        """(object, compiler warnings) of ``src_dir/c_file``, compiled on first use."""
        import threading

        where = (cc, target, fmi, c_file)
        with self._lock:
            content = self._content.get(where)
        if content is None:   # the FMUs of one FMI version have the same shared sources: preprocessed once
            content = _object_key(cc, _flags(target), src_dir, c_file) or ""
            with self._lock:
                self._content[where] = content
        key = (cc, target, content) if content else where
        with self._lock:
            entry = self._entries.get(key)
            if entry is None:
                entry = self._entries[key] = {"event": threading.Event(), "result": None, "error": None}
                mine = True
            else:
                mine = False
        if mine:
            try:
                obj = self.folder / f"{target}_{(content or f'fmi{fmi}')[:16]}_{Path(c_file).stem}.o"
                entry["result"] = (obj, compile_object(cc, target, src_dir, c_file, obj, key=content or None))
            except BaseException as exc:  # noqa: BLE001 - handed to every waiter
                entry["error"] = exc
            finally:
                entry["event"].set()
        entry["event"].wait()
        if entry["error"] is not None:
            raise entry["error"]
        return entry["result"]


def _run_compiler(cmd: list[str], what: str) -> str:
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode:
        raise BuildError(f"{what} failed:\n{' '.join(cmd)}\n{p.stderr}")
    return p.stderr.strip()


def object_store() -> Path | None:
    """The folder of compiled objects kept across builds and processes (``objects`` under eecosim's cache folder,
    :mod:`eecosim.engine.cachedir`); None when the caches are off (``EECOSIM_CACHE_DIR=off``)."""
    from eecosim.engine.cachedir import cache_dir

    return cache_dir("objects")


def _object_key(cc: str, flags: list[str], src_dir: Path, c_file: str) -> str | None:
    """The content key of one compilation, as ccache's preprocessor mode: SHA-256 of the compiler's identity
    (``--version`` and ``-dumpmachine``), the flags, and the preprocessed translation unit without line markers
    (``-E -P``: every header it includes, system headers too, and no path of the temporary build folder). None if
    the preprocessor fails (the compilation then runs and reports the error)."""
    p = subprocess.run(cc.split() + flags + ["-E", "-P", f"-I{src_dir}", str(src_dir / c_file)],
                       capture_output=True)
    if p.returncode:
        return None
    h = hashlib.sha256()
    for part in (_compiler_version(cc), _compiler_machine(cc), "\0".join(flags)):
        h.update(part.encode() + b"\0")
    h.update(p.stdout)
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def _compiler_machine(cc: str) -> str:
    try:
        return subprocess.run(cc.split() + ["-dumpmachine"], capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "?"


def _flags(target: str) -> list[str]:
    return list(CFLAGS) + list(TARGETS[target][4])


def compile_object(cc: str, target: str, src_dir: Path, c_file: str, out: Path, key: str | None = None) -> str:
    """Compile ``src_dir/c_file`` into the object ``out``; returns the compiler's warnings ('' when none).

    The object comes from :func:`object_store` when the same compiler compiled the same preprocessed source with
    the same flags before (a build after a change recompiles only what the change reaches); it is stored there
    after a compilation (written to a temporary name and renamed, so processes building at once never see half
    an object). ``key``: its :func:`_object_key` when the caller has it already."""
    flags = _flags(target)
    cmd = cc.split() + flags + ["-c", f"-I{src_dir}", "-o", str(out), str(src_dir / c_file)]
    store = object_store()
    if store is None:
        key = None
    elif key is None:
        key = _object_key(cc, flags, src_dir, c_file)
    if key is not None:
        obj, log = store / f"{key}.o", store / f"{key}.warnings"
        try:
            warnings = log.read_text()
            shutil.copyfile(obj, out)
            return warnings
        except OSError:
            pass
    warnings = _run_compiler(cmd, f"compiling {c_file} for {target}")
    if key is not None:
        try:
            store.mkdir(parents=True, exist_ok=True)
            tmp = f".{key}.{uuid.uuid4().hex}"
            shutil.copyfile(out, store / f"{tmp}.o")
            os.replace(store / f"{tmp}.o", obj)
            (store / f"{tmp}.w").write_text(warnings)
            os.replace(store / f"{tmp}.w", log)   # last: an entry counts once its warnings are there
        except OSError:
            pass   # a read-only or full cache folder: the build goes on without it
    return warnings


def link_binary(cc: str, target: str, objects: list[Path], out: Path) -> str:
    cmd = cc.split() + list(TARGETS[target][4]) + ["-shared", "-o", str(out)] + [str(o) for o in objects] + ["-lm"]
    return _run_compiler(cmd, f"linking {out.name} for {target}")


def compile_binary(cc: str, target: str, src_dir: Path, c_files: list[str], out: Path) -> str:
    """Compile the shared library ``out`` from ``c_files`` in one go; returns the compiler's warnings."""
    extra = TARGETS[target][4]
    cmd = cc.split() + list(CFLAGS) + list(extra) + ["-shared", f"-I{src_dir}", "-o", str(out)] + \
        [str(src_dir / f) for f in c_files] + ["-lm"]
    return _run_compiler(cmd, f"compiling {out.name} for {target}")


# ------------------------------------------------------------------------------------------ one FMU
def _glue_path(glue: str | Path) -> Path:
    g = Path(glue)
    return g if g.is_absolute() else SRC / "models" / g


def source_files(fmi: int, glue: str | Path, physics: bool = True) -> list[tuple[str, Path]]:
    """(name in sources/, path) of the C sources of one FMU (flat), FMI headers included."""
    files = [(Path(f).name, SRC / f) for f in CORE + API[fmi]]
    if physics:
        files += [(Path(f).name, SRC / f) for f in PHYSICS]
    g = _glue_path(glue)
    files.append((g.name, g))
    hd = fmi_headers()
    files += [(h, hd / h) for h in FMI_HEADERS[fmi]]
    return files


def build_fmu(desc: dict, glue: str | Path, fmi: int, out_dir: Path, identifier: str, source_hash: str,
              targets=("linux64", "win64"), early_return: bool = False, physics: bool = True,
              notes: list | None = None, objects: ObjectCache | None = None) -> tuple[Path, list[str]]:
    """Build one FMU ``out_dir/<identifier>.fmu``; returns (path, platforms built). With ``objects`` the shared
    sources come precompiled from that cache (same sources for every FMU of the build)."""
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"eecosim:{identifier}:{source_hash}")) + "}"
    files = source_files(fmi, glue, physics)
    missing = [str(p) for _, p in files if not p.is_file()]
    if missing:
        raise BuildError(f"{identifier}: missing sources {missing}")
    with tempfile.TemporaryDirectory(prefix=f"eecosim_native_{identifier}_") as tmp:
        tmp = Path(tmp)
        src = tmp / "sources"
        src.mkdir()
        for name, path in files:
            shutil.copyfile(path, src / name)
        (src / "variables.h").write_text(variables_header(desc, token, early_return))
        names = sorted(n for n, _ in files) + ["variables.h"]
        c_files = [n for n in names if n.endswith(".c")]
        if fmi == 3:
            (src / "buildDescription.xml").write_text(build_description(identifier, c_files))
        built = []
        bins = {}
        for target in targets:
            if target not in TARGETS:
                raise BuildError(f"unknown target {target!r}; known targets: {', '.join(TARGETS)}")
            cc = _compiler_for(target)
            if cc is None:
                msg = (f"{identifier}: {TARGETS[target][2]} not found, no {target} binary (Debian: apt-get install "
                       f"gcc-mingw-w64-x86-64)")
                if notes is not None and msg not in notes:
                    notes.append(msg)
                continue
            plat = TARGETS[target][0 if fmi == 2 else 1]
            binary = tmp / "binaries" / plat / (identifier + TARGETS[target][3])
            binary.parent.mkdir(parents=True)
            if objects is None:
                warnings = [compile_binary(cc, target, src, c_files, binary)]
            else:
                glue_name = _glue_path(glue).name
                objs, warnings = [], []
                for f in c_files:
                    if f == glue_name:   # includes this FMU's variables.h
                        obj = tmp / f"{target}_{Path(f).stem}.o"
                        warnings.append(compile_object(cc, target, src, f, obj))
                    else:
                        obj, w = objects.get(cc, target, fmi, src, f)
                        warnings.append(w)
                    objs.append(obj)
                warnings.append(link_binary(cc, target, objs, binary))
            warnings = "\n".join(w for w in warnings if w)
            if warnings and notes is not None:
                notes.append(f"{identifier} ({target}): compiler warnings:\n{warnings}")
            bins[f"binaries/{plat}/{binary.name}"] = binary
            built.append(target)
        md = model_description(desc, fmi, identifier, token, c_files, early_return)
        fmu = out_dir / f"{identifier}.fmu"
        part = out_dir / f".{identifier}.fmu.part"
        with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md)
            for arc, path in bins.items():
                z.write(path, arc)
            for n in sorted(os.listdir(src)):
                z.write(src / n, f"sources/{n}")
        os.replace(part, fmu)
    return fmu, built


# ------------------------------------------------------------------------------------------ all of them
def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def source_hash(targets=("linux64", "win64")) -> str:
    """sha256 over the C sources, the description's Python files, this script and the compilers' versions."""
    h = hashlib.sha256()
    for d in ("fmi", "models", "physics"):
        for p in sorted((SRC / d).glob("*")):
            if p.suffix in (".c", ".h"):
                h.update(f"{d}/{p.name}".encode() + b"\0" + p.read_bytes() + b"\0")
    for rel in DESCRIPTION_SOURCES:
        h.update(rel.encode() + b"\0" + (PACKAGE_DIRS[rel.partition("/")[0]] / rel.partition("/")[2]).read_bytes() + b"\0")
    h.update(Path(__file__).read_bytes())
    for t in targets:
        cc = _compiler_for(t)
        h.update(f"{t}: {_compiler_version(cc) if cc else 'absent'}\n".encode())
    return h.hexdigest()


def source_files_checked() -> list[Path]:
    """The files :func:`source_hash` reads (for a cheap up-to-date check by modification time)."""
    files = [p for d in ("fmi", "models", "physics") for p in sorted((SRC / d).glob("*")) if p.suffix in (".c", ".h")]
    files += [PACKAGE_DIRS[rel.partition("/")[0]] / rel.partition("/")[2] for rel in DESCRIPTION_SOURCES]
    return files + [Path(__file__)]


def identifier(name: str, fmi: int) -> str:
    return f"{name}_native_fmi{fmi}"


def _read_manifest(out: Path) -> dict | None:
    try:
        return json.loads((out / MANIFEST).read_text())
    except (OSError, ValueError):
        return None


def _up_to_date(out: Path, manifest: dict | None, src: str) -> bool:
    if not manifest or manifest.get("source_hash") != src:
        return False
    for name in MODELS:
        for fmi in FMI_VERSIONS:
            e = manifest.get("fmus", {}).get(identifier(name, fmi))
            if not e or not (out / e["file"]).is_file() or _sha256(out / e["file"]) != e["sha256"]:
                return False
    return True


def build_native_fmus(out_dir: str | Path | None = None, force: bool = False,
                      targets=("linux64", "win64")) -> dict:
    """Build the fourteen native FMUs into ``out_dir`` (default fmus/build/native/) unless up to date; returns the
    manifest (``fmus``: identifier -> file, sha256, source_hash, fmi, model, platforms, variables; ``notes``:
    targets skipped and why)."""
    targets = tuple(targets)
    c_compiler()   # a clear error first when there is no C compiler at all
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    out.mkdir(parents=True, exist_ok=True)
    src = source_hash(targets)
    manifest = _read_manifest(out)
    if not force and _up_to_date(out, manifest, src):
        return manifest
    try:
        import fcntl
    except ImportError:  # Windows: no lock (one builder assumed)
        fcntl = None
    with open(out / ".build.lock", "w") as lock:
        if fcntl:
            fcntl.flock(lock, fcntl.LOCK_EX)
        manifest = _read_manifest(out)
        if not force and _up_to_date(out, manifest, src):
            return manifest
        from concurrent.futures import ThreadPoolExecutor

        entries, notes = {}, []
        jobs = []
        for name in MODELS:
            desc = describe(name)
            for fmi in FMI_VERSIONS:
                early = fmi == 3 and name in EARLY_RETURN and early_return_available()
                jobs.append((name, desc, fmi, identifier(name, fmi), early))
        # the compilers run in parallel (each FMU in its own temporary folder, the shared objects compiled once)
        with tempfile.TemporaryDirectory(prefix="eecosim_native_objects_") as objdir, \
                ThreadPoolExecutor(max_workers=max(1, min(len(jobs), os.cpu_count() or 1))) as pool:
            cache = ObjectCache(Path(objdir))
            futures = [pool.submit(build_fmu, desc, MODELS[name][2], fmi, out, ident, src, targets, early,
                                   notes=notes, objects=cache) for name, desc, fmi, ident, early in jobs]
            built_all = [f.result() for f in futures]
        for (name, desc, fmi, ident, early), (fmu, built) in zip(jobs, built_all):
            entries[ident] = {"file": fmu.name, "sha256": _sha256(fmu), "source_hash": src, "fmi": fmi,
                              "model": name, "platforms": built, "mightReturnEarlyFromDoStep": early,
                              "variables": [{k: v[k] for k in ("name", "valueReference", "type", "causality",
                                                               "variability", "unit", "start")}
                                            for v in desc["variables"]]}
        manifest = {"source_hash": src, "targets": list(targets), "cflags": list(CFLAGS),
                    "notes": sorted(set(notes)),
                    "fmus": entries}
        part = out / f".{MANIFEST}.part"
        part.write_text(json.dumps(manifest, indent=2) + "\n")
        os.replace(part, out / MANIFEST)
        return manifest


def early_return_available() -> bool:
    """Whether the stepping API offers the 'advance until event' calls the FMI 3.0 early return needs
    (fmus/native/API_REQUESTS.md, request 1)."""
    h, i = SRC / "physics" / "eecosim_stepping.h", SRC / "physics" / "eecosim_interface.h"
    return (h.is_file() and "BistableFmu_do_step_until" in h.read_text() and "RigidFmu_do_step_until" in h.read_text()
            and i.is_file() and "BistableIfmFmu_do_step_until" in i.read_text())


def ensure_native_fmus(out_dir: str | Path | None = None, targets=("linux64", "win64")) -> dict[str, Path]:
    """Paths of the fourteen .fmu files by identifier (e.g. ``BistableEndEffector_native_fmi3``), built if stale."""
    out = Path(out_dir) if out_dir is not None else DEFAULT_OUT
    manifest = build_native_fmus(out, targets=targets)
    return {ident: out / e["file"] for ident, e in manifest["fmus"].items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m eecosim.fmus.native.build", description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", default=None, help=f"output folder (default {DEFAULT_OUT})")
    ap.add_argument("--force", action="store_true", help="rebuild even if the sources did not change")
    ap.add_argument("--targets", default="linux64,win64", help="comma-separated: linux64, win64")
    args = ap.parse_args(argv)
    out = Path(args.out_dir) if args.out_dir else DEFAULT_OUT
    try:
        manifest = build_native_fmus(out, force=args.force, targets=args.targets.split(","))
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for ident, e in manifest["fmus"].items():
        print(f"{out / e['file']}  sha256 {e['sha256'][:16]}  {len(e['variables'])} variables  "
              f"platforms {', '.join(e['platforms']) or 'none'}")
    for n in manifest.get("notes", []):
        print(f"note: {n}")
    print(f"manifest: {out / MANIFEST}  source hash {manifest['source_hash'][:16]}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
