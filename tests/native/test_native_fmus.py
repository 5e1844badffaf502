"""The native FMUs (fmus/native): valid, the pythonfmu FMUs' contract, checked calls, exact FMU state, instances in
threads, FMI 3.0 early return, and whole co-simulation runs bit-identical to the pythonfmu FMUs."""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import threading
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import read_model_description
from tests.validation import validate_fmu

from tests.native import cosim

MODELS = ("BistableEndEffector", "RigidEndEffector", "Robot")
IDENTS = [f"{m}_native_fmi{v}" for m in MODELS for v in (2, 3)]
# the interface-model FMUs (fmus/interface_fmus.py, issue 18)
IFM_MODELS = ("BistableEndEffectorIfm", "RobotIfm", "RigidEndEffectorIfm")
IFM_IDENTS = [f"{m}_native_fmi{v}" for m in IFM_MODELS for v in (2, 3)]
IFM_SCENARIOS = ("fig5", "fig6", "fig12", "prototype", "fig4")
ARM_IDENTS = ["RobotArm_native_fmi2", "RobotArm_native_fmi3"]   # the n-joint robot arm (fmus/robot_arm.py)
SCENARIOS = ("fig4", "fig5", "fig6", "fig12", "prototype")
# body-region obstacles (ISO/TS 15066 Annex A) on the fig5 / fig4 systems: transient (1) and clamped (2), chest
# (the defaults k_o = 25e3 N/m, m_o = 40 kg) and hand
BODY_REGIONS = ("fig5+obstacle=1", "fig5+obstacle=2,k_o=75000.0,m_o=0.6,c_o=20.0", "fig4+obstacle=1,c_o=10.0",
                "fig4+obstacle=2,k_o=75000.0,m_o=0.6")
HERE = Path(__file__).resolve().parent


def _ee(name: str) -> str:
    return "RigidEndEffector" if name.partition("+")[0] == "fig4" else "BistableEndEffector"


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def _assert_identical(cols_a, rows_a, cols_b, rows_b, what: str) -> None:
    assert cols_a == cols_b, what
    assert rows_a.shape == rows_b.shape, what
    diff = _bits(rows_a) != _bits(rows_b)
    if diff.any():
        i, j = np.argwhere(diff)[0]
        raise AssertionError(f"{what}: {diff.sum()} values differ; first at t = {rows_a[i, 0]!r}, {cols_a[j]}: "
                             f"{rows_a[i, j]!r} != {rows_b[i, j]!r}")


# ---------------------------------------------------------------------------------------------------- build
def test_native_fmus_validate(native):
    assert sorted(native) == sorted(IDENTS + IFM_IDENTS + ARM_IDENTS)
    for ident, path in native.items():
        assert path.name == f"{ident}.fmu"
        assert validate_fmu(str(path)) == [], ident


def test_manifest_and_rebuild_only_on_change(native_build):
    from eecosim.fmus.native.build import _sha256, build_native_fmus

    out, manifest = native_build
    assert not [n for n in manifest["notes"] if "warning" in n], manifest["notes"]   # the sources compile clean
    for ident, e in manifest["fmus"].items():
        assert _sha256(out / e["file"]) == e["sha256"]
        assert e["source_hash"] == manifest["source_hash"]
        assert "linux64" in e["platforms"]
    first = build_native_fmus(out)   # a no-op unless a source changed since the fixture built them
    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("*.fmu")}
    again = build_native_fmus(out)
    assert again == first
    assert {p: p.stat().st_mtime_ns for p in out.glob("*.fmu")} == mtimes


def test_no_c_compiler_is_a_clear_error(monkeypatch, tmp_path):
    from eecosim.fmus.native.build import BuildError, build_native_fmus

    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(BuildError, match="no C compiler found"):
        build_native_fmus(tmp_path / "out")


def test_the_compiler_found_is_kept_only_while_it_is_there(monkeypatch, tmp_path):
    """c_compiler is asked once per sweep point; it remembers what it found under the same $CC and $PATH, and
    forgets it when the file is gone (or another $PATH is set)."""
    from eecosim.fmus.native.build import BuildError, c_compiler

    cc = tmp_path / "cc"
    cc.write_text("#!/bin/sh\n")
    cc.chmod(0o755)
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert c_compiler() == "cc" and c_compiler() == "cc"
    cc.unlink()
    with pytest.raises(BuildError, match="no C compiler found"):
        c_compiler()
    cc.write_text("#!/bin/sh\n")
    cc.chmod(0o755)
    assert c_compiler() == "cc"
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    with pytest.raises(BuildError, match="no C compiler found"):
        c_compiler()


def test_binaries_and_sources_inside(native, tmp_path):
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    for ident, path in native.items():
        fmi = 3 if ident.endswith("fmi3") else 2
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            lin = f"binaries/{'linux64' if fmi == 2 else 'x86_64-linux'}/{ident}.so"
            win = f"binaries/{'win64' if fmi == 2 else 'x86_64-windows'}/{ident}.dll"
            assert lin in names and z.read(lin)[:4] == b"\x7fELF"
            if mingw:
                assert win in names and z.read(win)[:2] == b"MZ"
                assert f"fmi{fmi}DoStep".encode() in z.read(win)
            c_files = sorted(n[len("sources/"):] for n in names if n.startswith("sources/") and n.endswith(".c"))
            root = ElementTree.fromstring(z.read("modelDescription.xml"))
            if fmi == 2:
                listed = sorted(f.get("name") for f in root.find("CoSimulation/SourceFiles"))
            else:
                bd = ElementTree.fromstring(z.read("sources/buildDescription.xml"))
                listed = sorted(f.get("name") for f in bd.iter("SourceFile"))
            assert listed == c_files, ident
    # the sources alone build the FMU (any platform with a C99 compiler): compile one FMU of each version (the
    # two test_fmpy_builds_the_sources_and_they_run_fig5_bit_identical does not build with CMake)
    # (each C file compiled with -Werror, then linked; a file with the same text and local headers in both FMUs,
    # the physics and the FMI layer's core, compiled once)
    from eecosim.fmus.native.build import c_compiler

    cc = c_compiler().split() + ["-std=c99", "-fPIC", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]
    objects = {}
    for ident in ("Robot_native_fmi2", "BistableEndEffector_native_fmi3"):
        d = tmp_path / ident
        with zipfile.ZipFile(native[ident]) as z:
            z.extractall(d)
        src = d / "sources"
        objs = []
        for c_file in sorted(src.glob("*.c")):
            key = (c_file.name, _translation_unit(c_file))
            if key not in objects:
                objects[key] = d / f"{c_file.stem}.o"
                p = subprocess.run(cc + ["-c", f"-I{src}", "-o", str(objects[key]), str(c_file)], capture_output=True,
                                   text=True)
                assert p.returncode == 0, f"{ident} {c_file.name}: {p.stderr}"
            objs.append(str(objects[key]))
        p = subprocess.run(cc + ["-shared", "-o", str(d / "rebuilt.so")] + objs + ["-lm"], capture_output=True,
                           text=True)
        assert p.returncode == 0, p.stderr


def test_no_writable_global_data(native, unzipped):
    """No global mutable state: the binaries have no writable data of their own (only the toolchain's), so
    instances share nothing."""
    objdump = shutil.which("objdump")
    if not objdump:
        pytest.skip("objdump not installed")
    toolchain = {"completed.0", "__dso_handle", "__TMC_END__", "completed.1"}
    for ident in native:
        plat = "linux64" if ident.endswith("fmi2") else "x86_64-linux"
        so = Path(unzipped(ident)) / "binaries" / plat / f"{ident}.so"
        table = subprocess.run([objdump, "-t", str(so)], capture_output=True, text=True, check=True).stdout
        writable = [line.split()[-1] for line in table.splitlines()
                    if " O " in line and any(f" {sec}\t" in line or f" {sec} " in line for sec in (".data", ".bss"))]
        assert set(writable) <= toolchain, f"{ident}: writable globals {sorted(set(writable) - toolchain)}"


def _expected_status(state: str, call: str, fmi: int) -> int | None:
    """What the standard's state machine says for the calls of call_matrix.py (None: not asserted)."""
    ok = {
        "get real valid": state != "instantiated",
        "set real parameter": state in ("instantiated", "initialization"),
        "set real input": state in ("instantiated", "initialization", "step"),
        "doStep": state == "step", "terminate": state == "step", "reset": True,
        "enterInitializationMode": state == "instantiated", "exitInitializationMode": state == "initialization",
        "FMU state get/set/free": True, "FMU state serialize": True, "setDebugLogging": True,
        "setupExperiment": state == "instantiated",
        "getRealStatus": state in ("step", "terminated", "error"),
        "getBooleanStatus": state in ("step", "terminated", "error"),
    }
    never = ("bad vr", "NaN", "output", "wrong type", "bad category", "getString", "getFloat32", "setFloat32",
             "getInt8", "getUInt64", "EventMode", "StepMode", "ConfigurationMode", "updateDiscreteStates",
             "cancelStep", "InputDerivatives")
    if any(n in call for n in never):
        return 3
    if call in ok:
        return 0 if ok[call] else 3
    return None


@pytest.mark.parametrize("ident", IDENTS + IFM_IDENTS + ARM_IDENTS)
def test_every_call_in_every_state_returns_a_status(native, unzipped, ident):
    """All common FMI calls (and the unsupported ones) in each life-cycle state, each on a fresh instance, in a
    subprocess: it never crashes, every call returns an FMI status, and the statuses follow the state machine."""
    import json
    import sys

    p = subprocess.run([sys.executable, str(HERE / "call_matrix.py"), str(native[ident]), unzipped(ident)],
                       capture_output=True, text=True, timeout=300,
                       env={**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parents[1]),
                                                                          os.environ.get("PYTHONPATH", "")])})
    assert p.returncode == 0, p.stderr[-3000:]
    result = json.loads(p.stdout.strip().splitlines()[-1])
    fmi = 3 if ident.endswith("fmi3") else 2
    assert len(result) >= 100
    checked = 0
    for key, status in result.items():
        state, call = key.split(" ", 1)
        assert status in (0, 1, 2, 3), f"{key}: {status}"
        if call in ("setBoolean", "getBoolean", "get integer"):
            continue   # depends on the model's Boolean / Integer variables
        exp = _expected_status(state, call, fmi)
        if exp is not None:
            assert status == exp, f"{ident}: {key} returned {status}, expected {exp}"
            checked += 1
    assert checked >= 90


@pytest.mark.parametrize("fmi, model", ((2, "BistableEndEffector"), (3, "Robot")))
def test_fmpy_builds_the_sources_and_they_run_fig5_bit_identical(native, pyruns, tmp_path, fmi, model):
    """A third-party build from the FMU's sources alone (fmpy's build_platform_binary: CMake from <SourceFiles> /
    buildDescription.xml) gives a binary whose fig5 run, beside the native binary of the other FMU, is the
    pythonfmu run bit for bit. One CMake build per FMI version: the end-effector's through FMI 2.0's
    <SourceFiles>, the robot's through FMI 3.0's buildDescription.xml (test_binaries_and_sources_inside compiles
    the other two from their sources alone)."""
    if not shutil.which("cmake"):
        pytest.skip("cmake not installed")
    from fmpy.build import build_platform_binary

    ident = f"{model}_native_fmi{fmi}"
    d = tmp_path / ident
    with zipfile.ZipFile(native[ident]) as z:
        z.extractall(d)
    shutil.rmtree(d / "binaries")
    build_platform_binary(str(d), build_dir=None)
    assert list((d / "binaries").rglob(f"{ident}.so"))
    unzip = {"unzip_ee" if model == "BistableEndEffector" else "unzip_robot": str(d)}
    cols, rows = cosim.run(native[f"BistableEndEffector_native_fmi{fmi}"], native[f"Robot_native_fmi{fmi}"], "fig5",
                           **unzip)
    _assert_identical(*pyruns("fig5"), cols, rows, f"fmpy-built FMI {fmi}.0 {model} binary on fig5")


def test_build_description_is_schema_valid(native):
    """sources/buildDescription.xml against the FMI 3.0 schema that ships with fmpy."""
    lxml = pytest.importorskip("lxml.etree")
    import fmpy

    xsd = Path(fmpy.__file__).parent / "schema" / "fmi3" / "fmi3BuildDescription.xsd"
    schema = lxml.XMLSchema(lxml.parse(str(xsd)))
    for ident, path in native.items():
        if ident.endswith("fmi3"):
            with zipfile.ZipFile(path) as z:
                doc = lxml.fromstring(z.read("sources/buildDescription.xml"))
            assert schema.validate(doc), f"{ident}: {schema.error_log}"


# ---------------------------------------------------------------------------------------------------- contract
@pytest.mark.parametrize("model", MODELS + IFM_MODELS)
@pytest.mark.parametrize("fmi", (2, 3))
def test_contract_equals_pythonfmu(native, pyfmus, model, fmi):
    from eecosim.fmus.native.build import describe

    nat = read_model_description(str(native[f"{model}_native_fmi{fmi}"]))
    py = read_model_description(str(pyfmus[model]))
    assert nat.modelName == py.modelName == model
    assert nat.description == py.description
    for k in ("startTime", "stopTime", "stepSize"):
        assert float(getattr(nat.defaultExperiment, k)) == float(getattr(py.defaultExperiment, k))
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "Float64": "Float64", "Int32": "Int32"}
    nvars = [v for v in nat.modelVariables if not (fmi == 3 and v.causality == "independent")]
    assert [v.name for v in nvars] == [v.name for v in py.modelVariables]
    desc = {v["name"]: v for v in describe(model)["variables"]}
    for a, b in zip(nvars, py.modelVariables):
        assert (a.valueReference, types[a.type], a.causality, a.variability, a.initial, a.unit, a.description) == \
            (b.valueReference, types[b.type], b.causality, b.variability, b.initial, b.unit, b.description), a.name
        if types[a.type] == "Float64":
            # the native XML holds the Python value exactly (repr); pythonfmu writes %.16g
            assert float(a.start) == desc[a.name]["start"]
            assert math.isclose(float(a.start), float(b.start), rel_tol=1e-15, abs_tol=0.0)
        else:
            assert str(a.start).lower() == str(b.start).lower(), a.name
    if fmi == 3:
        (time,) = [v for v in nat.modelVariables if v.causality == "independent"]
        assert time.name == "time" and time.valueReference == max(v.valueReference for v in py.modelVariables) + 1
    assert nat.coSimulation.canGetAndSetFMUstate and nat.coSimulation.canSerializeFMUstate
    assert nat.coSimulation.canHandleVariableCommunicationStepSize


# ---------------------------------------------------------------------------------------------------- bad use
def _fresh(native, unzipped, ident, messages, init=True, params=None):
    f = cosim.Fmu(native[ident], "bad", unzip=unzipped(ident), messages=messages)
    if init:
        f.init(params or {}, stop=1.45)
    return f


def _error(messages) -> str:
    errs = [m for st, m in messages if st == 3]
    assert errs, f"no error logged: {messages}"
    return errs[-1]


def _refused(call) -> int:
    with pytest.raises(Exception) as ei:
        call()
    return getattr(ei.value, "status", None)


@pytest.mark.parametrize("fmi", (2, 3))
def test_bad_use_is_an_error_naming_it(native, unzipped, fmi):
    ident = f"BistableEndEffector_native_fmi{fmi}"
    vr = {v.name: v.valueReference for v in read_model_description(str(native[ident])).modelVariables}
    fn = f"fmi{fmi}"
    cases = []

    def case(what, init, action, *expect):
        msgs = []
        f = _fresh(native, unzipped, ident, msgs, init=init)
        try:
            assert _refused(lambda: action(f)) == 3, what
            text = _error(msgs)
            for e in expect:
                assert e in text, f"{what}: {e!r} not in {text!r}"
            cases.append(what)
        finally:
            f.s.freeInstance()

    real_set = "setReal" if fmi == 2 else "setFloat64"
    real_get = "getReal" if fmi == 2 else "getFloat64"
    int_get = "getInteger" if fmi == 2 else "getInt32"
    case("step before initialization", False, lambda f: f.step(0.0, 1e-3), f"{fn}DoStep", "expected Step Mode",
         "but was Instantiated")
    case("get in Instantiated", False, lambda f: getattr(f.s, real_get)([vr["x_t"]]), "Instantiated")
    case("bad value reference", True, lambda f: getattr(f.s, real_get)([vr["x_t"], 9999]),
         "value reference 9999")
    case("type mismatch", True, lambda f: getattr(f.s, int_get)([vr["x_t"]]), "x_t", "is a Float64" if fmi == 3
         else "is a Real")
    case("NaN parameter", False, lambda f: getattr(f.s, real_set)([vr["k_b"]], [math.nan]), "k_b",
         "expected a finite value but was nan")
    case("infinite input", True, lambda f: getattr(f.s, real_set)([vr["x_r"]], [math.inf]), "x_r",
         "expected a finite value but was inf")
    case("setting an output", True, lambda f: getattr(f.s, real_set)([vr["F_robot"]], [1.0]), "F_robot",
         "is an output and cannot be set")
    case("parameter after initialization", True, lambda f: getattr(f.s, real_set)([vr["k_b"]], [100.0]), "k_b",
         "fixed parameter", "after initialisation")

    def out_of_order(f):
        f.step(0.0, 1e-3)
        f.step(2e-3, 1e-3)
    case("communication point", True, out_of_order, "expected currentCommunicationPoint = 0.001 but was 0.002")
    case("step size 0", True, lambda f: f.step(0.0, 0.0), "expected communicationStepSize > 0 but was 0.0")
    case("step size NaN", True, lambda f: f.step(0.0, math.nan), "communicationStepSize > 0 but was nan")
    case("past stopTime", True, lambda f: f.step(0.0, 2.0), "stopTime = 1.45")
    if fmi == 3:
        t_vr = max(vr.values())
        case("setting time", True, lambda f: f.s.setFloat64([t_vr], [1.0]), "time", "independent variable")

    def invalid_parameters(values):
        """enter Initialization Mode, set ``values``, leave it"""
        def run(f):
            if fmi == 2:
                f.s.setupExperiment(startTime=0.0)
                f.s.enterInitializationMode()
            else:
                f.s.enterInitializationMode(startTime=0.0)
            f.set(values)
            f.s.exitInitializationMode()
        return run
    case("invalid parameter value", False, invalid_parameters({"e_c": 2.0}), f"{fn}ExitInitializationMode: "
         "parameter e_c (coefficient of restitution) must be in (0, 1], got 2.0")
    case("obstacle model 3", False, invalid_parameters({"obstacle": 3}), f"{fn}ExitInitializationMode: parameter "
         "obstacle must be 0 (fixed wall, Hertz contact), 1 (body region, transient) or 2 (body region, clamped), "
         "got 3.0")
    case("negative body stiffness", False, invalid_parameters({"obstacle": 1, "k_o": -1.0}),
         f"{fn}ExitInitializationMode: parameter k_o must be > 0 [N/m], got -1.0")
    case("NaN body mass", False, lambda f: getattr(f.s, real_set)([vr["m_o"]], [math.nan]), "m_o",
         "expected a finite value but was nan")

    def after_error(f):
        try:
            f.step(0.0, -1.0)
        except Exception:
            pass
        f.step(0.0, 1e-3)
    case("step after an error", True, after_error, "but was Error (after: ", "expected communicationStepSize > 0 "
         "but was -1.0")

    def terminate_after_error(f):
        try:
            f.step(0.0, -1.0)
        except Exception:
            pass
        f.s.terminate()
    case("terminate after an error", True, terminate_after_error, f"{fn}Terminate", "but was Error")
    assert len(cases) == 18 + (fmi == 3)


@pytest.mark.parametrize("fmi", (2, 3))
def test_error_state_left_by_restoring_a_state_and_null_pointers(native, unzipped, fmi):
    ident = f"RigidEndEffector_native_fmi{fmi}"
    msgs = []
    f = _fresh(native, unzipped, ident, msgs)
    try:
        s = f.s
        f.step(0.0, 1e-3)
        state = s.getFMUState()
        _refused(lambda: f.step(0.0, 1e-3))            # out of order: Error state
        _refused(lambda: f.step(1e-3, 1e-3))           # refused in the Error state
        s.setFMUState(state)
        f.step(1e-3, 1e-3)                              # continues
        s.freeFMUState(state)
        # NULL pointers: Error, no crash
        d, c = s.dll, s.component
        if fmi == 2:
            d.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            assert d.fmi2DoStep(None, 0.0, 1e-3, 0) == 3
            d.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
            assert d.fmi2GetReal(c, None, 1, None) == 3
            assert "NULL" in _error(msgs)
        else:
            d.fmi3DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool] + \
                [ctypes.c_void_p] * 4
            assert d.fmi3DoStep(None, 2e-3, 1e-3, False, None, None, None, None) == 3
            assert d.fmi3DoStep(c, 2e-3, 1e-3, False, None, None, None, None) == 3
            assert "must not be NULL" in _error(msgs)
    finally:
        f.s.freeInstance()


@pytest.mark.parametrize("fmi", (2, 3))
def test_wrong_guid_is_refused(native, unzipped, fmi):
    ident = f"Robot_native_fmi{fmi}"
    md = read_model_description(str(native[ident]))
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    cls = FMU2Slave if fmi == 2 else FMU3Slave
    s = cls(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped(ident),
            modelIdentifier=md.coSimulation.modelIdentifier, instanceName="wrong")
    msgs = []
    with pytest.raises(Exception):
        if fmi == 2:
            s.instantiate(callbacks=cosim._callbacks2(msgs))
        else:
            s.instantiate(logMessage=lambda env, st, cat, m: msgs.append((st, m.decode())))
    assert "expected" in _error(msgs) and md.guid in _error(msgs)


# ---------------------------------------------------------------------------------------------------- FMU state
def _contact_index(pyruns, name="fig5") -> int:
    cols, rows = pyruns(name)
    k = np.argmax(rows[:, cols.index("ee.t_contact")] >= 0.0)
    assert k > 10
    return int(k)


def _assert_state_continuation(native, unzipped, ee_id, robot_id, ref_cols, ref, k0, n, **kw):
    """Run fig5 to step k0, save the state (and serialize it), run n steps; restore and run again, deserialize into
    other instances and run: the same bits three times, and those of the reference run ``ref``."""
    kw.update(unzip_ee=unzipped(ee_id), unzip_robot=unzipped(robot_id))
    sysa = cosim.System(native[ee_id], native[robot_id], "fig5", **kw)
    sysb = cosim.System(native[ee_id], native[robot_id], "fig5", suffix="b", **kw)
    try:
        for k in range(k0):
            sysa.step(sysa.t(k), sysa.h)
        state = sysa.get_state()
        ser = (sysa.ee.s.serializeFMUState(state[0]), sysa.robot.s.serializeFMUState(state[1]))

        def cont(s):
            rows = []
            for k in range(k0, k0 + n):
                s.step(s.t(k), s.h)
                rows.append(s.row(s.t(k + 1)))
            return np.array(rows)

        first = cont(sysa)
        assert first[:, sysa.columns.index("ee.t_contact")].max() >= 0.0      # the onset is inside
        sysa.set_state(state)
        again = cont(sysa)
        # deserialized into other instances
        sysb.set_state((sysb.ee.s.deserializeFMUState(ser[0]), sysb.robot.s.deserializeFMUState(ser[1])))
        other = cont(sysb)
        _assert_identical(sysa.columns, first, sysa.columns, again, "get/set state")
        _assert_identical(sysa.columns, first, sysb.columns, other, "serialize/deserialize state")
        _assert_identical(sysa.columns, first, ref_cols, ref[k0 + 1:k0 + n + 1], "continuation vs pythonfmu run")
        for s, st in zip((sysa.ee.s, sysa.robot.s), state):
            s.freeFMUState(st)
    finally:
        sysa.free()
        sysb.free()


@pytest.mark.parametrize("fmi", (2, 3))
def test_fmu_state_bit_identical_across_contact_onset(native, unzipped, pyruns, fmi):
    kc = _contact_index(pyruns)
    cols, ref = pyruns("fig5")
    _assert_state_continuation(native, unzipped, f"BistableEndEffector_native_fmi{fmi}", f"Robot_native_fmi{fmi}",
                               cols, ref, kc - 5, 20)


@pytest.mark.parametrize("fmi", (2, 3))
def test_reset_gives_a_fresh_run(native, unzipped, pyruns, fmi):
    """fmi?Reset mid-run (and in the error state) back to Instantiated: initialised again, the run is the
    pythonfmu one bit for bit; FMI 3.0 time reads the communication point."""
    ee, rb = f"BistableEndEffector_native_fmi{fmi}", f"Robot_native_fmi{fmi}"
    s = cosim.System(native[ee], native[rb], "fig5", unzip_ee=unzipped(ee), unzip_robot=unzipped(rb))
    try:
        for k in range(300):
            s.step(s.t(k), s.h)
        if fmi == 3:
            t_vr = max(v.valueReference for v in s.ee.md.modelVariables)
            assert s.ee.s.getFloat64([t_vr]) == [s.t(300)]
        with pytest.raises(Exception):
            s.ee.step(0.0, s.h)                 # out of order: the error state
        for f in (s.ee, s.robot):
            f.s.reset()
        sc = cosim.scenario("fig5")
        s.ee.init(sc["components"]["ee"]["parameters"], stop=s.stop)
        s.robot.init(sc["components"]["robot"]["parameters"], stop=s.stop)
        rows = [s.row(0.0)]
        for k in range(s.n_steps):
            s.step(s.t(k), s.h)
            rows.append(s.row(s.t(k + 1)))
    finally:
        s.free()
    _assert_identical(*pyruns("fig5"), s.columns, np.array(rows), "after reset")


# ---------------------------------------------------------------------------------------------------- instances
def test_many_instances_in_threads(native, unzipped, pyruns):
    ref = {name: pyruns(name) for name in ("fig5", "fig12", "fig4")}
    jobs = [(name, fmi) for name in ref for fmi in (2, 3)] * 2     # 12 co-simulations, 24 instances at once
    results, errors = {}, []
    barrier = threading.Barrier(len(jobs))

    def work(i, name, fmi):
        try:
            ee, rb = f"{_ee(name)}_native_fmi{fmi}", f"Robot_native_fmi{fmi}"
            s = cosim.System(native[ee], native[rb], name, unzip_ee=unzipped(ee), unzip_robot=unzipped(rb),
                             suffix=f"_{i}")
            barrier.wait()
            try:
                rows = [s.row(0.0)]
                for k in range(s.n_steps):
                    s.step(s.t(k), s.h)
                    rows.append(s.row(s.t(k + 1)))
                results[i] = (s.columns, np.array(rows))
            finally:
                s.free()
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(f"{name} fmi{fmi}: {exc!r}")
            barrier.abort()

    for ident in {f"{_ee(n)}_native_fmi{v}" for n, v in jobs} | {f"Robot_native_fmi{v}" for v in (2, 3)}:
        unzipped(ident)
    threads = [threading.Thread(target=work, args=(i, *job)) for i, job in enumerate(jobs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for i, (name, fmi) in enumerate(jobs):
        _assert_identical(*ref[name], *results[i], f"{name} fmi{fmi} thread {i}")


def test_instances_side_by_side_interleaved(native, unzipped, pyruns):
    """Two systems of different parameters in one process, stepped alternately, each equal to its own run."""
    ee, rb = "BistableEndEffector_native_fmi2", "Robot_native_fmi2"
    a = cosim.System(native[ee], native[rb], "fig5", unzip_ee=unzipped(ee), unzip_robot=unzipped(rb), suffix="a")
    b = cosim.System(native[ee], native[rb], "fig6", unzip_ee=unzipped(ee), unzip_robot=unzipped(rb), suffix="b")
    try:
        ra, rb_ = [a.row(0.0)], [b.row(0.0)]
        for k in range(a.n_steps):
            a.step(a.t(k), a.h)
            ra.append(a.row(a.t(k + 1)))
            b.step(b.t(k), b.h)
            rb_.append(b.row(b.t(k + 1)))
    finally:
        a.free()
        b.free()
    ca, ya = pyruns("fig5")
    cb, yb = pyruns("fig6")
    _assert_identical(ca, ya, a.columns, np.array(ra), "fig5 beside fig6")
    _assert_identical(cb, yb[:len(rb_)], b.columns, np.array(rb_), "fig6 beside fig5")


# ---------------------------------------------------------------------------------------------------- whole runs
@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("name", SCENARIOS + BODY_REGIONS)
def test_whole_run_bit_identical_to_pythonfmu(native, unzipped, pyruns, name, fmi):
    ee, rb = f"{_ee(name)}_native_fmi{fmi}", f"Robot_native_fmi{fmi}"
    cols, rows = cosim.run(native[ee], native[rb], name, unzip_ee=unzipped(ee), unzip_robot=unzipped(rb))
    pcols, prow = pyruns(name)
    # the run reaches the events the comparison is about
    assert prow[-1, pcols.index("ee.t_contact")] > 0 and prow[-1, pcols.index("ee.t_sensor")] > 0
    assert prow[-1, pcols.index("robot.braking")] == 1.0
    _assert_identical(pcols, prow, cols, rows, f"{name} FMI {fmi}.0 native vs pythonfmu")
    x_s = prow[:, pcols.index("ee.x_obstacle")]
    if "obstacle=1" in name:     # the transient body region was pushed forward
        assert x_s[-1] > x_s[0] and prow[:, pcols.index("ee.v_obstacle")].max() > 0
    else:
        assert (x_s == x_s[0]).all()


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("step", (0.001, 0.012))
@pytest.mark.parametrize("name", IFM_SCENARIOS)
def test_interface_whole_run_bit_identical_to_pythonfmu(native, unzipped, pyruns_ifm, name, step, fmi):
    """The interface-model coupling (RobotIfm, BistableEndEffectorIfm, fig4 RigidEndEffectorIfm; ifm_* wired by
    name, end-effector first) over the whole scenario at 1 ms and 12 ms: every output of the native FMUs identical
    to the pythonfmu ones."""
    ee = f"{'RigidEndEffectorIfm' if name == 'fig4' else 'BistableEndEffectorIfm'}_native_fmi{fmi}"
    rb = f"RobotIfm_native_fmi{fmi}"
    cols, rows = cosim.run(native[ee], native[rb], name, unzip_ee=unzipped(ee), unzip_robot=unzipped(rb),
                           interface=True, step=step)
    pcols, prow = pyruns_ifm(name, step)
    assert prow[-1, pcols.index("ee.t_contact")] > 0 and prow[-1, pcols.index("ee.t_sensor")] > 0
    assert prow[-1, pcols.index("robot.braking")] == 1.0
    assert (prow[1:, pcols.index("ee.ifm_valid")] == 1.0).all()       # the model was used at every step
    assert "ee.ifm_dx" in pcols and "robot.ifm_t_next" in pcols
    _assert_identical(pcols, prow, cols, rows, f"{name} at {step} s, FMI {fmi}.0 native vs pythonfmu")


@pytest.mark.parametrize("fmi", (2, 3))
def test_interface_fmu_state_bit_identical_across_contact_onset(native, unzipped, pyruns_ifm, fmi):
    """get/set and serialize/deserialize of both interface-model FMUs across the contact onset at 12 ms: the
    continuation is the same bits, and those of the pythonfmu run."""
    h = 0.012
    cols, ref = pyruns_ifm("fig5", h)
    kc = int(np.argmax(ref[:, cols.index("ee.t_contact")] >= 0.0))
    _assert_state_continuation(native, unzipped, f"BistableEndEffectorIfm_native_fmi{fmi}",
                               f"RobotIfm_native_fmi{fmi}", cols, ref, kc - 3, 10, interface=True, step=h)


@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("case", range(6))
def test_interface_inputs_out_of_range_are_refused_as_the_pythonfmu_fmus(native, unzipped, fmi, case):
    """Issue 22: an ifm_* input the interface model cannot take (a subnormal breakpoint, a negative, subnormal or
    absurdly light plant, negative damping, an ifm_valid neither 0 nor 1) is an error of the step with the pythonfmu
    FMU's message (tests/fmus/test_interface_fmus.py BAD_INPUTS), the instance in the error state."""
    from tests.fmus.test_interface_fmus import BAD_INPUTS

    model, inputs, message = BAD_INPUTS[case]
    ident = f"{model}_native_fmi{fmi}"
    messages = []
    f = cosim.Fmu(native[ident], "ifm", unzip=unzipped(ident), messages=messages)
    try:
        f.init({})
        f.set(inputs)
        assert _refused(lambda: f.step(0.0, 2e-3)) == 3               # fmi2Error / fmi3Error
        assert _error(messages) == f"fmi{fmi}DoStep: step from t = 0 s: {message}"
    finally:
        f.free_after_error()


@pytest.mark.parametrize("fmi", (2, 3))
def test_system_file_swaps_by_fmu_path_and_our_master_agrees(native, pyfmus, pyruns, tmp_path, fmi):
    """fig5's system file (averaged coupling) with only the FMU paths changed runs on our master (eecosim.engine.run.run_system) with
    the native FMUs: every recorded column bit-identical to the same file with the pythonfmu FMUs, and to this
    module's fmpy loop (and so to the C host)."""
    from eecosim.paper.collision import run_collision
    from eecosim.engine.formats import load_system

    from eecosim.engine.formats.toml import dump_toml
    from eecosim.paper.systems import scenario_system

    # fig5's system with the builtin FMUs and the averaged coupling (harness/systems/fig5.toml names the
    # pythonfmu-only interface-model FMUs since issue 18)
    text = dump_toml(scenario_system("fig5"))
    if fmi == 3:   # the grid run: our master takes FMI 3.0 early returns by default (rows at the event times too)
        text = text.replace("[system]\n", "[system]\nearly_return = false\n", 1)
        assert "early_return = false" in text
    frames = {}
    for kind, ee, rb in (("native", native[f"BistableEndEffector_native_fmi{fmi}"], native[f"Robot_native_fmi{fmi}"]),
                         ("pythonfmu", pyfmus["BistableEndEffector"], pyfmus["Robot"])):
        f = tmp_path / f"fig5_{kind}.toml"
        f.write_text(text.replace('"builtin:BistableEndEffector"', f'"{ee.as_posix()}"')
                     .replace('"builtin:Robot"', f'"{rb.as_posix()}"'))
        frames[kind] = run_collision(load_system(f)).to_pandas()
    cols, rows = pyruns("fig5")
    assert sorted(frames["native"].columns) == sorted(cols)
    for kind, df in frames.items():
        _assert_identical(cols, rows, cols, df[cols].to_numpy(dtype=float), f"harness master, {kind} FMUs")


# ---------------------------------------------------------------------------------------------------- early return
@pytest.mark.parametrize("name", ("fig5", "fig4") + BODY_REGIONS[0:3:2])   # + transient chest, both end-effectors
def test_fmi3_early_return_at_contact_onset_and_sensor_trip(native_build, native, unzipped, pyruns, name):
    out, manifest = native_build
    ee = f"{_ee(name)}_native_fmi3"
    assert manifest["fmus"][ee]["mightReturnEarlyFromDoStep"] is True
    md = read_model_description(str(native[ee]))
    assert md.coSimulation.mightReturnEarlyFromDoStep
    rb = "Robot_native_fmi3"
    s = cosim.System(native[ee], native[rb], name, early_return=True, unzip_ee=unzipped(ee),
                     unzip_robot=unzipped(rb))
    early = []
    try:
        t, k = 0.0, 0
        while k < s.n_steps:
            target = s.t(k + 1)
            reached = s.step(t, target - t)
            if s.ee.early:
                assert t < reached < target
                early.append((reached, *s.ee.get(["t_contact", "t_sensor", "n_onsets"])))
                t = reached
            else:
                t, k = target, k + 1
    finally:
        s.free()
    assert early, "no early return"
    t_e, t_contact, t_sensor, n = early[0]
    assert t_e == t_contact and n == 1.0               # exact: lastSuccessfulTime is the located onset
    assert any(te == ts for te, _, ts, _ in early)     # ... and the sensor trip
    cols, ref = pyruns(name)
    # the events are where the grid run locates them, to the event tolerance (the coupling differs after them)
    assert abs(t_contact - ref[-1, cols.index("ee.t_contact")]) < 1e-9


@pytest.mark.parametrize("name, n_early", (("fig4", 2), ("fig5", 4)))
def test_fmi3_early_return_once_per_event(native, unzipped, pyruns, name, n_early):
    """Each event returns early exactly once (API_REQUESTS.md finding 3): fig4 at the contact onset and the sensor
    trip, fig5 at its three onsets and the trip; n_onsets as in the grid run, peak contact force within 0.5 % of
    the grid run at 1 ms. (fig4: the robot's x_r at the onset lies ~4e-14 m short of the obstacle; the rigid
    end-effector holds the located contact instead of counting a second onset 1.3e-12 s later.)"""
    ee, rb = f"{_ee(name)}_native_fmi3", "Robot_native_fmi3"
    cols, rows, early = cosim.run_early(native[ee], native[rb], name, unzip_ee=unzipped(ee),
                                        unzip_robot=unzipped(rb))
    assert len(early) == n_early, early
    last = dict(zip(cols, rows[-1]))
    assert early[0] == last["ee.t_contact"] and early[-1] == last["ee.t_sensor"]
    ref_cols, ref = pyruns(name)
    grid = dict(zip(ref_cols, ref[-1]))
    assert last["ee.n_onsets"] == grid["ee.n_onsets"] == n_early - 1
    peak = rows[:, cols.index("ee.F_contact_max")].max()
    peak_grid = ref[:, ref_cols.index("ee.F_contact_max")].max()
    assert abs(peak - peak_grid) <= 0.005 * peak_grid
    assert abs(last["ee.t_contact"] - grid["ee.t_contact"]) < 1e-9
    assert len(rows) == 1 + round(cosim.scenario(name)["system"]["stop_time"] / 1e-3) + n_early


def test_fmi3_early_return_with_event_mode(native, unzipped):
    """earlyReturnAllowed and eventModeUsed together: each early return asks for Event Mode (eventHandlingNeeded),
    the importer enters it, has nothing to update and goes on in Step Mode; full steps never ask."""
    ee, rb = "BistableEndEffector_native_fmi3", "Robot_native_fmi3"
    sc = cosim.scenario("fig5")
    e = cosim.Fmu(native[ee], "ee", unzip=unzipped(ee), early_return=True, event_mode=True)
    r = cosim.Fmu(native[rb], "robot", unzip=unzipped(rb))
    events = []
    try:
        stop = sc["system"]["stop_time"]
        e.init(sc["components"]["ee"]["parameters"], stop=stop)
        r.init(sc["components"]["robot"]["parameters"], stop=stop)
        ticks = round(sc["system"]["step"] * cosim.TICKS)
        t, k = 0.0, 0
        while k < round(stop * cosim.TICKS) // ticks:
            target = ((k + 1) * ticks) / cosim.TICKS
            x_r, v_r, a_r = r.get(["x_r", "v_r", "a_r"])
            e.set({"x_r": x_r, "v_r": v_r, "a_r": a_r})
            reached = e.step(t, target - t)
            assert e.event == e.early
            if e.event:
                events.append(reached)
                e.s.enterEventMode()
                assert e.s.updateDiscreteStates()[:2] == (False, False)
                e.s.enterStepMode()
            F, sensor, t_sensor = e.get(["F_robot_avg", "sensor", "t_sensor"])
            r.set({"F_robot": F, "sensor": bool(sensor), "t_sensor": t_sensor})
            r.step(t, reached - t)
            t, k = (reached, k) if e.early else (target, k + 1)
        t_contact, t_sensor = e.get(["t_contact", "t_sensor"])
    finally:
        e.free()
        r.free()
    assert events and events[0] == t_contact and t_sensor in events


def test_fmi3_event_mode_when_the_importer_uses_it(native, unzipped, pyruns):
    """eventModeUsed: Initialization -> Event Mode -> (fmi3EnterStepMode) Step Mode, and Step -> Event Mode ->
    Step at every communication point, with inputs set in Event Mode: the fig5 run is the pythonfmu one bit for bit;
    a step in Event Mode and fixed parameters there are refused."""
    ee, rb = "BistableEndEffector_native_fmi3", "Robot_native_fmi3"
    sc = cosim.scenario("fig5")
    msgs = []
    e = cosim.Fmu(native[ee], "ee", unzip=unzipped(ee), event_mode=True, messages=msgs)
    r = cosim.Fmu(native[rb], "robot", unzip=unzipped(rb), event_mode=True)
    try:
        stop = sc["system"]["stop_time"]
        e.init(sc["components"]["ee"]["parameters"], stop=stop)
        r.init(sc["components"]["robot"]["parameters"], stop=stop)
        ticks = round(sc["system"]["step"] * cosim.TICKS)
        h = ticks / cosim.TICKS
        rows = [[0.0] + e.get(e.outputs) + r.get(r.outputs)]
        for k in range(round(stop * cosim.TICKS) // ticks):
            t = (k * ticks) / cosim.TICKS
            for f in (e, r):
                f.s.enterEventMode()
            x_r, v_r, a_r = r.get(["x_r", "v_r", "a_r"])
            e.set({"x_r": x_r, "v_r": v_r, "a_r": a_r})           # inputs set in Event Mode
            for f in (e, r):
                assert f.s.updateDiscreteStates()[:2] == (False, False)
                f.s.enterStepMode()
            e.step(t, h)
            F, sensor, t_sensor = e.get(["F_robot_avg", "sensor", "t_sensor"])
            r.set({"F_robot": F, "sensor": bool(sensor), "t_sensor": t_sensor})
            r.step(t, h)
            rows.append([((k + 1) * ticks) / cosim.TICKS] + e.get(e.outputs) + r.get(r.outputs))
        cols = ["time"] + [f"ee.{n}" for n in e.outputs] + [f"robot.{n}" for n in r.outputs]
        _assert_identical(*pyruns("fig5"), cols, np.array(rows), "FMI 3.0 with Event Mode")
        e.s.enterEventMode()
        with pytest.raises(Exception):
            e.step(stop, 1e-3)
        assert "fmi3DoStep: expected Step Mode but was Event Mode" in _error(msgs)
    finally:
        e.free_after_error()
        r.free()
    f = cosim.Fmu(native[ee], "ee", unzip=unzipped(ee), event_mode=True, messages=msgs)
    try:
        f.init({}, stop=1.0)
        f.s.enterEventMode()
        with pytest.raises(Exception):
            f.set({"k_b": 100.0})
        assert "fixed parameter" in _error(msgs) and "but was Event Mode" in _error(msgs)
    finally:
        f.free_after_error()


# ---------------------------------------------------------------------------------------------------- C host
@pytest.mark.parametrize("early_return", (False, True))
def test_c_host_runs_fmi3_fig5_like_the_fmpy_loop(native, unzipped, pyruns, tmp_path, early_return):
    """The C host with the FMI 3.0 FMUs: fig5 bit-identical to the pythonfmu run; with earlyReturnAllowed it
    returns early where the fmpy loop does (rows at the same t_e), every value bit-identical."""
    from eecosim.fmus.native.build import c_compiler, fmi_headers

    host = tmp_path / "cosim_host"
    p = subprocess.run(c_compiler().split() + ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers()}",
                                               "-o", str(host), str(HERE / "host" / "cosim_host.c"), "-ldl", "-lm"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ee, rb = "BistableEndEffector_native_fmi3", "Robot_native_fmi3"
    text, cols = cosim.host_config(native[ee], native[rb],
                                   Path(unzipped(ee)) / "binaries" / "x86_64-linux" / f"{ee}.so",
                                   Path(unzipped(rb)) / "binaries" / "x86_64-linux" / f"{rb}.so", "fig5",
                                   early_return=early_return)
    cfg = tmp_path / "fig5.cfg"
    cfg.write_text(text)
    p = subprocess.run([str(host), str(cfg)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    rows = cosim.parse_host_csv(p.stdout)
    if early_return:
        ref_cols, ref, early = cosim.run_early(native[ee], native[rb], "fig5", unzip_ee=unzipped(ee),
                                               unzip_robot=unzipped(rb))
        assert len(early) >= 2 and len(ref) == 1451 + len(early)
        assert set(early) <= set(rows[:, 0].tolist())
    else:
        ref_cols, ref = pyruns("fig5")
    _assert_identical(ref_cols, ref, cols, rows, f"C host, FMI 3.0, early return {early_return}")


def test_c_host_runs_fig5_like_the_fmpy_loop(native, unzipped, tmp_path):
    from eecosim.fmus.native.build import c_compiler, fmi_headers

    host = tmp_path / "cosim_host"
    p = subprocess.run(c_compiler().split() + ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers()}",
                                               "-o", str(host), str(HERE / "host" / "cosim_host.c"), "-ldl", "-lm"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ee, rb = "BistableEndEffector_native_fmi2", "Robot_native_fmi2"
    text, cols = cosim.host_config(native[ee], native[rb], Path(unzipped(ee)) / "binaries" / "linux64" / f"{ee}.so",
                                   Path(unzipped(rb)) / "binaries" / "linux64" / f"{rb}.so", "fig5")
    cfg = tmp_path / "fig5.cfg"
    cfg.write_text(text)
    p = subprocess.run([str(host), str(cfg)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    rows = cosim.parse_host_csv(p.stdout)
    ref_cols, ref = cosim.run(native[ee], native[rb], "fig5", unzip_ee=unzipped(ee), unzip_robot=unzipped(rb))
    assert ref_cols == cols
    _assert_identical(ref_cols, ref, cols, rows, "C host vs fmpy loop on fig5")


# ---------------------------------------------------------------------------------------------------- the layer alone
TEST_MODEL = {
    "name": "TestOscillator", "description": "damped oscillator of the FMI layer's tests", "author": "eecosim tests",
    "default_experiment": {"startTime": 0.0, "stopTime": 1.0, "stepSize": 1e-3},
    "variables": [dict(name=n, valueReference=i, type=t, causality=c, variability=v, initial=ini, description=n,
                       unit=u, start=st) for i, (n, t, c, v, ini, u, st) in enumerate([
                           ("m", "Float64", "parameter", "fixed", None, "kg", 1.0),
                           ("k", "Float64", "parameter", "fixed", None, "N/m", 100.0),
                           ("c", "Float64", "parameter", "fixed", None, "N.s/m", 0.5),
                           ("x0", "Float64", "parameter", "fixed", None, "m", 0.1),
                           ("n_sub", "Int32", "parameter", "fixed", None, None, 10),
                           ("F", "Float64", "input", "continuous", None, "N", 0.0),
                           ("on", "Boolean", "input", "discrete", None, None, True),
                           ("x", "Float64", "output", "continuous", "exact", "m", 0.1),
                           ("v", "Float64", "output", "continuous", "exact", "m/s", 0.0),
                           ("crossed", "Boolean", "output", "discrete", "exact", None, False),
                           ("n_cross", "Int32", "output", "discrete", "exact", None, 0),
                           ("t_cross", "Float64", "output", "discrete", "exact", "s", -1.0)])],
}


@pytest.fixture(scope="module")
def osc_fmus(tmp_path_factory):
    from eecosim.fmus.native.build import BuildError, build_fmu, c_compiler

    try:
        c_compiler()
    except BuildError as exc:
        pytest.skip(str(exc))
    out = tmp_path_factory.mktemp("testmodel")
    return {fmi: build_fmu(TEST_MODEL, "_testmodel.c", fmi, out, f"TestOscillator_fmi{fmi}", "0" * 64,
                           targets=("linux64",), early_return=fmi == 3, physics=False)[0] for fmi in (2, 3)}


def test_layer_is_model_agnostic_with_a_fourth_model(osc_fmus):
    """The FMI layer with a model of its own tests (Int32 parameter, Boolean input and output, an event): valid
    FMUs, the same results through FMI 2.0 and 3.0, FMI 3.0 early return at the event with lastSuccessfulTime =
    the located event time, and invalid parameters refused by the model's own check."""
    from fmpy import simulate_fmu

    for fmu in osc_fmus.values():
        assert validate_fmu(str(fmu)) == []
    r2, r3 = (simulate_fmu(str(osc_fmus[v]), stop_time=0.5, output_interval=1e-3) for v in (2, 3))
    assert r2.dtype.names == r3.dtype.names and (r2 == r3).all()
    assert r2["n_cross"][-1] == 1 and 0 < r2["t_cross"][-1] < 0.5
    f = cosim.Fmu(osc_fmus[3], "osc", early_return=True)
    try:
        f.init({}, stop=1.0)
        t, k, early = 0.0, 0, []
        while k < 500:
            target = (k + 1) / 1000
            reached = f.step(t, target - t)
            if f.early:
                assert t < reached < target
                early.append((reached, f.get(["t_cross"])[0]))
                t = reached
            else:
                t, k = target, k + 1
    finally:
        f.free()
    assert len(early) == 1 and early[0][0] == early[0][1]          # lastSuccessfulTime is the event, exactly
    assert abs(early[0][0] - r2["t_cross"][-1]) < 1e-12
    msgs = []
    g = cosim.Fmu(osc_fmus[2], "osc", messages=msgs)
    try:
        with pytest.raises(Exception):
            g.init({"n_sub": 0})
        assert _error(msgs) == ("fmi2ExitInitializationMode: Variable n_sub: expected a number of substeps >= 1 "
                                "but was 0")
    finally:
        g.free_after_error()


def test_missing_cross_compiler_is_skipped_with_a_note(tmp_path, monkeypatch):
    from eecosim.fmus.native import build as nb

    monkeypatch.setitem(nb.TARGETS, "win64", nb.TARGETS["win64"][:2] + ("no-such-mingw-gcc",) + nb.TARGETS["win64"][3:])
    notes = []
    fmu, built = nb.build_fmu(TEST_MODEL, "_testmodel.c", 2, tmp_path, "TestOscillator_fmi2", "0" * 64,
                              targets=("linux64", "win64"), physics=False, notes=notes)
    assert built == ["linux64"]
    assert notes and "no-such-mingw-gcc not found" in notes[0] and "gcc-mingw-w64-x86-64" in notes[0]
    with zipfile.ZipFile(fmu) as z:
        assert not [n for n in z.namelist() if n.startswith("binaries/win64")]


@pytest.mark.parametrize("fmi", (2, 3))
def test_robot_late_sensor_is_a_warning_and_start_time_checked(native, unzipped, pyfmus, fmi):
    """A sensor trip the robot learns of after its reaction instant: Warning status with the pythonfmu FMU's note,
    outputs as the pythonfmu FMU's; startTime != 0 refused at initialisation."""
    ident = f"Robot_native_fmi{fmi}"
    outs = {}
    for kind, path, unzip in (("native", native[ident], unzipped(ident)), ("pythonfmu", pyfmus["Robot"], None)):
        msgs = []
        f = cosim.Fmu(path, "robot", unzip=unzip, messages=msgs, logging_on=True)
        try:
            f.init({}, stop=1.0)
            f.step(0.0, 0.05)
            f.set({"sensor": True, "t_sensor": 0.01})
            f.step(0.05, 0.05)
            outs[kind] = (f.get(f.outputs), [m for st, m in msgs if st == 1])
        finally:
            f.free()
    (nat, nat_warn), (py, py_warn) = outs["native"], outs["pythonfmu"]
    assert _bits(np.array(nat)).tolist() == _bits(np.array(py)).tolist()
    assert len(nat_warn) == 1 and nat_warn[0] == f"fmi{fmi}DoStep: {py_warn[0]}"
    assert "had passed when the sensor reached the robot" in nat_warn[0]
    msgs = []
    f = cosim.Fmu(native[ident], "robot", unzip=unzipped(ident), messages=msgs)
    try:
        with pytest.raises(Exception):
            f.init({}, start=0.5, stop=1.0)
        assert "startTime: expected 0 (the motion law starts at t = 0) but was 0.5" in _error(msgs)
    finally:
        f.free_after_error()


# ---------------------------------------------------------------------------------------------------- sanitizers
def _translation_unit(c_file: Path) -> str:
    """SHA-256 of a C file and of the local headers it includes (#include "...", transitively, from its folder):
    equal for two files that compile to the same object with the same flags."""
    import hashlib
    import re

    h, seen, todo = hashlib.sha256(), set(), [c_file.name]
    while todo:
        name = todo.pop(0)
        f = c_file.parent / name
        if name in seen or not f.is_file():
            continue
        seen.add(name)
        text = f.read_bytes()
        h.update(name.encode() + b"\0" + text + b"\0")
        todo += [m.decode() for m in re.findall(rb'^\s*#\s*include\s*"([^"]+)"', text, re.M)]
    return h.hexdigest()


def test_sanitized_build_abuse_and_fig5(native, tmp_path):
    """The FMUs' sources built with AddressSanitizer and UndefinedBehaviorSanitizer: a C driver's misuse of each of
    the ten FMUs (the interface-model ones included; tests/native/host/abuse.c, abuse3.c: NULL pointers, wrong
    states, garbage and truncated FMU states, absurd steps, Event Mode; the interface inputs out of their range)
    gets the statuses the standard asks for with no memory error, undefined behaviour or leak; many FMI 2.0 instances in threads (host/threads.c: 8 threads x 2 instances, FMU state saved
    and restored) agree bit for bit with no report; and the C host runs fig5 on the sanitized binaries
    bit-identical to the fmpy loop."""
    from eecosim.fmus.native.build import c_compiler, fmi_headers

    cc = c_compiler().split()
    san = ["-fsanitize=address,undefined", "-fno-sanitize-recover=undefined", "-g", "-O1"]
    probe = subprocess.run(cc + san + ["-x", "c", "-", "-o", str(tmp_path / "probe")], input="int main(void){return 0;}",
                           capture_output=True, text=True)
    if probe.returncode:
        pytest.skip(f"the C compiler cannot build with sanitizers: {probe.stderr[-300:]}")
    env = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
    jobs, exe, so, mds = [], {}, {}, {}
    for prog in ("abuse", "abuse3", "cosim_host", "threads"):
        exe[prog] = tmp_path / prog
        jobs.append(cc + san + ["-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers()}", "-o", str(exe[prog]),
                                str(HERE / "host" / f"{prog}.c"), "-ldl", "-lm", "-lpthread"])
    from concurrent.futures import ThreadPoolExecutor

    # each translation unit compiled once: FMUs whose sources/ hold the same C file with the same local headers
    # (the FMI layer, the physics: the same for every FMU of an FMI version, most of them for both) share its
    # object; a model's glue includes its own variables.h
    objects, links = {}, []
    for model, fmi in [(m, v) for m in MODELS + IFM_MODELS for v in (2, 3)]:
        ident = f"{model}_native_fmi{fmi}"
        d = tmp_path / ident
        with zipfile.ZipFile(native[ident]) as z:
            z.extractall(d)
        so[ident] = d / f"{ident}.so"
        mds[ident] = read_model_description(str(native[ident]))
        objs = []
        for c_file in sorted((d / "sources").glob("*.c")):
            key = (c_file.name, _translation_unit(c_file))
            if key not in objects:
                objects[key] = tmp_path / f"{ident}_{c_file.stem}.o"
                jobs.append(cc + san + ["-std=c99", "-fPIC", "-ffp-contract=off", "-c", f"-I{d / 'sources'}", "-o",
                                        str(objects[key]), str(c_file)])
            objs.append(str(objects[key]))
        links.append(cc + san + ["-shared", "-o", str(so[ident])] + objs + ["-lm"])

    def run(cmd):
        return subprocess.run(cmd, capture_output=True, text=True)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        for batch in (jobs, links):
            for p in pool.map(run, batch):
                assert p.returncode == 0, p.stderr
    # inputs the interface-model FMUs check (issue 22), each on a fresh instance stepped once: refused with
    # fmi2Error, or taken (a breakpoint a tiny normal time ahead: the substep count beyond a double)
    checked = {"BistableEndEffectorIfm": [
        ("error", {"ifm_m": 8.4, "ifm_k": 2.3e5, "ifm_t_next": 2.2e-313}), ("error", {"ifm_m": -8.4}),
        ("error", {"ifm_m": 5e-324}), ("error", {"ifm_m": 1e-300, "ifm_k": 2.3e5}),
        ("error", {"ifm_m": 8.4, "ifm_c": -71.0}),
        ("ok", {"ifm_m": 8.4, "ifm_k": 2.3e5, "ifm_c": 71.0, "ifm_t_next": 1.1173140054799742e-302})],
        "RobotIfm": [("error", {"ifm_valid": 0.5}), ("ok", {"ifm_valid": 1.0, "ifm_dx": 1e-6})]}
    for ident, md in mds.items():
        reals = [v for v in md.modelVariables if v.type in ("Real", "Float64")]
        vr = {c: next(v.valueReference for v in reals if v.causality == c) for c in ("parameter", "input", "output")}
        by_name = {v.name: v.valueReference for v in reals}
        cases = [f"{want}:" + ",".join(f"{by_name[k]}={x!r}" for k, x in values.items())
                 for want, values in checked.get(ident.split("_native_")[0], [])] if ident.endswith("fmi2") else []
        p = subprocess.run([str(exe["abuse" if ident.endswith("fmi2") else "abuse3"]), str(so[ident]), md.guid,
                            str(vr["parameter"]), str(vr["input"]), str(vr["output"])] + cases,
                           capture_output=True, text=True, env=env, timeout=120)
        assert p.returncode == 0 and not p.stderr.strip(), f"{ident}: {p.stdout}\n{p.stderr[-4000:]}"
        if ident.endswith("fmi2"):   # 8 threads x 2 instances, state saved and restored, every output the same
            p = subprocess.run([str(exe["threads"]), str(so[ident]), md.guid, str(vr["input"]), str(vr["output"]), "8"],
                               capture_output=True, text=True, env=env, timeout=300)
            assert p.returncode == 0 and not p.stderr.strip(), f"{ident} in threads: {p.stdout}\n{p.stderr[-4000:]}"
            assert "8 threads x 2 instances: output" in p.stdout
    ee, rb = "BistableEndEffector_native_fmi2", "Robot_native_fmi2"
    text, cols = cosim.host_config(native[ee], native[rb], so[ee], so[rb], "fig5")
    cfg = tmp_path / "fig5.cfg"
    cfg.write_text(text)
    p = subprocess.run([str(exe["cosim_host"]), str(cfg)], capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0 and not p.stderr.strip(), p.stderr[-4000:]
    ref_cols, ref = cosim.run(native[ee], native[rb], "fig5")
    _assert_identical(ref_cols, ref, cols, cosim.parse_host_csv(p.stdout), "sanitized binaries in the C host")


def test_concurrent_builds_share_the_lock(tmp_path):
    """Two processes building into one folder at once: one builds, the other waits and finds the FMUs up to date;
    both get the same manifest and valid FMUs (sweep workers share fmus/build/native/)."""
    import json
    import sys

    script = ("import json, sys; from eecosim.fmus.native.build import build_native_fmus; "
              "print(json.dumps(build_native_fmus(sys.argv[1], targets=('linux64',))))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parents[1]), os.environ.get("PYTHONPATH", "")])}
    procs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path)], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-2000:] for o in outs]
    manifests = [json.loads(o[0].strip().splitlines()[-1]) for o in outs]
    assert manifests[0] == manifests[1]
    from eecosim.fmus.native.build import _sha256

    # every FMU whole (the bytes the builder recorded, a sound archive); one of each FMI version validated (the
    # same build code as the session's FMUs, which test_native_fmus_validate validates, only Linux binaries)
    for ident, e in manifests[0]["fmus"].items():
        fmu = tmp_path / e["file"]
        assert _sha256(fmu) == e["sha256"], ident
        with zipfile.ZipFile(fmu) as z:
            assert z.testzip() is None, ident
    for ident in ("BistableEndEffectorIfm_native_fmi2", "Robot_native_fmi3"):
        assert validate_fmu(str(tmp_path / manifests[0]["fmus"][ident]["file"])) == [], ident
    assert not list(tmp_path.glob(".*.part"))


def test_binaries_export_the_whole_api(native, unzipped):
    """Every function the standard's header declares for co-simulation (FMI 2.0: common + co-simulation; FMI 3.0:
    all of fmi3Functions.h, the unsupported ones returning fmi3Error) is exported, and nothing else."""
    import re

    from eecosim.fmus.native.build import fmi_headers

    model_exchange = {"fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
                      "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives",
                      "fmi2GetEventIndicators", "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates"}
    h2, h3 = ((fmi_headers() / f"fmi{v}Functions.h").read_text() for v in (2, 3))
    declared = {2: set(re.findall(r"FMI2_Export \w+TYPE\s+(fmi2\w+);", h2)) - model_exchange,
                3: set(re.findall(r"FMI3_Export \w+TYPE\s+(fmi3\w+);", h3))}
    assert len(declared[2]) == 34 and len(declared[3]) == 75
    for ident in native:
        fmi = 3 if ident.endswith("fmi3") else 2
        so = Path(unzipped(ident)) / "binaries" / ("linux64" if fmi == 2 else "x86_64-linux") / f"{ident}.so"
        lib = ctypes.CDLL(str(so))
        missing = sorted(f for f in declared[fmi] if not hasattr(lib, f))
        assert not missing, f"{ident}: not exported: {missing}"
        if shutil.which("nm"):
            out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True).stdout
            exported = {line.split()[-1] for line in out.splitlines() if " T " in line}
            assert exported == declared[fmi], f"{ident}: extra {sorted(exported - declared[fmi])}"


@pytest.mark.parametrize("ident", ["BistableEndEffector_native_fmi2", "BistableEndEffector_native_fmi3",
                                   "RigidEndEffector_native_fmi3", "Robot_native_fmi2"])
def test_random_call_sequences_never_crash(native, unzipped, ident):
    """20 000 random calls (tests/native/fuzz_calls.py: mostly the call that moves an instance on, one in five any
    call; NaN / inf / negative arguments, unknown value references, FMU states passed between up to six instances,
    mangled serialized states), in a subprocess: it exits normally, every call returns an FMI status, and the
    sequences get deep into stepping."""
    import json
    import sys

    p = subprocess.run([sys.executable, str(HERE / "fuzz_calls.py"), str(native[ident]), unzipped(ident), "20261215",
                        "20000"], capture_output=True, text=True, timeout=600,
                       env={**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parents[1]),
                                                                          os.environ.get("PYTHONPATH", "")])})
    assert p.returncode == 0, p.stderr[-3000:]
    counts = json.loads(p.stdout.strip().splitlines()[-1])
    assert not [k for k in counts if k.startswith("python")], counts
    assert counts.get("status 0", 0) + counts.get("status 1", 0) + counts.get("status 3", 0) == 20000, counts
    assert counts.get("step: status 0", 0) >= 300 and counts.get("step: status 3", 0) >= 300, counts


def _early_return_drive(native, unzipped, ident, params, allowed: bool, at_early: list) -> tuple[list, list]:
    """The FMI 3.0 robot ``ident`` stepped over 0.5 s in 3 ms steps (0.05 s lies inside a step), the sensor
    tripped at 0.3005 s: (each early return's time and ``at_early`` values, (time, x_r, v_r) of every step)."""
    r = cosim.Fmu(native[ident], "robot", unzip=unzipped(ident), early_return=allowed)
    r.init(params, stop=1.45)
    t, early, tripped, rows = 0.0, [], False, []
    try:
        while t < 0.5:
            if not tripped and t >= 0.3:
                r.set({"sensor": True, "t_sensor": 0.3005})
                tripped = True
            reached = r.step(t, min(0.003, 0.5 - t))
            if r.early:
                early.append((reached, *r.get(at_early)))
            rows.append((reached, *r.get(["x_r", "v_r"])))
            t = reached
    finally:
        r.free()
    return early, rows


def test_fmi3_robot_returns_early_at_its_breakpoints(native_build, native, unzipped):
    """The FMI 3.0 robot declares mightReturnEarlyFromDoStep and, with earlyReturnAllowed, ends a step at the
    motion law's breakpoints inside it: the end of acceleration V_c / a_c, the reaction instant t_react and the
    standstill, with lastSuccessfulTime exactly there; without earlyReturnAllowed it steps over them."""
    out, manifest = native_build
    assert manifest["fmus"]["Robot_native_fmi3"]["mightReturnEarlyFromDoStep"] is True
    assert manifest["fmus"]["Robot_native_fmi2"]["mightReturnEarlyFromDoStep"] is False
    assert read_model_description(str(native["Robot_native_fmi3"])).coSimulation.mightReturnEarlyFromDoStep
    params = cosim.scenario("fig5")["components"]["robot"]["parameters"]
    runs = {allowed: _early_return_drive(native, unzipped, "Robot_native_fmi3", params, allowed,
                                         ["t_react", "t_standstill", "braking"]) for allowed in (True, False)}
    early, rows = runs[True]
    t_cruise = params["V_c"] / params["a_c"]
    t_react = 0.3005 + params["DT"]                                   # worst-case reading
    t_stop = t_react + params["V_c"] / params["d_c"]
    assert [e[0] for e in early] == [t_cruise, t_react, t_stop]
    assert early[1][1] == t_react and early[1][3] == 1.0 and early[2][2] == t_stop
    assert runs[False][0] == []
    # the state at a grid point before the first breakpoint is the same; after it the steps differ (other pieces)
    assert rows[0] == runs[False][1][0]


def test_fmi3_robot_arm_returns_early_at_its_breakpoints(native_build, native, unzipped):
    """The FMI 3.0 RobotArm (the Panda's 7 joints, tests/panda_arm.py) returns early as the Robot does: with
    earlyReturnAllowed a step without the forced response ends at the motion law's breakpoints inside it (the end
    of acceleration V_c / a_c, t_react, standstill), lastSuccessfulTime exactly there, the outputs there; without
    earlyReturnAllowed it steps over them; a step with the forced response (ifm_valid = 1) is never cut."""
    from tests import panda_arm

    out, manifest = native_build
    assert manifest["fmus"]["RobotArm_native_fmi3"]["mightReturnEarlyFromDoStep"] is True
    assert manifest["fmus"]["RobotArm_native_fmi2"]["mightReturnEarlyFromDoStep"] is False
    params = {**panda_arm.parameters(), "a_c": 1.0, "d_c": 2.0, "V_c": 0.05, "DT": 0.016}
    runs = {allowed: _early_return_drive(native, unzipped, "RobotArm_native_fmi3", params, allowed,
                                         ["t_react", "t_standstill", "braking", "x_c"]) for allowed in (True, False)}
    r = cosim.Fmu(native["RobotArm_native_fmi3"], "robot", unzip=unzipped("RobotArm_native_fmi3"), early_return=True)
    r.init(params, stop=1.45)
    try:                   # the forced response (here 0) over a step across the end of acceleration: not cut
        assert r.step(0.0, 0.048) == 0.048 and not r.early
        r.set({"ifm_valid": 1.0})
        assert r.step(0.048, 0.003) == 0.048 + 0.003 and not r.early
    finally:
        r.free()
    early, rows = runs[True]
    t_react = 0.3005 + 0.016                                          # worst-case reading
    t_stop = t_react + 0.05 / 2.0
    assert [e[0] for e in early] == [0.05, t_react, t_stop]
    assert early[0][4] == pytest.approx(0.5 * 1.0 * 0.05 ** 2, rel=1e-12)   # x_c at the end of acceleration
    assert early[1][1] == t_react and early[1][3] == 1.0 and early[2][2] == t_stop
    assert runs[False][0] == []
    assert rows[0] == runs[False][1][0]
