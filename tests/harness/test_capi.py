"""`eecosim run` without fmpy (issue 25): our FMI 2.0 ctypes table is fmpy's, the platform names are fmpy's, a
checked model description kept across processes is rebuilt with every value fmpy read, and a run of native FMI
2.0 FMUs imports neither fmpy, NumPy nor pandas once its descriptions are cached."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace

import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from eecosim.engine.loader import binary, cache, description, records  # noqa: E402
from eecosim.engine.slaves import capi  # noqa: E402
from eecosim.paper.systems import find_system  # noqa: E402


def _native_fig5():
    s = find_system("fig5")
    return replace(s, components=[replace(c, fmu=f"{c.fmu}_native_fmi2") for c in s.components])


def _paths():
    s = _native_fig5()
    return [s.fmu_path(c) for c in s.components]


def test_platform_names_are_fmpys():
    assert (binary.PLATFORM, binary.PLATFORM_TUPLE, binary.SHARED_LIBRARY_EXTENSION) == \
        (fmpy.platform, fmpy.platform_tuple, fmpy.sharedLibraryExtension)


def _same_ctype(a, b) -> bool:
    """The same C type: equal, or pointers to structures of the same fields (the callbacks struct is ours)."""
    import ctypes

    if a == b:
        return True
    if issubclass(a, ctypes._Pointer) and issubclass(b, ctypes._Pointer):
        return _same_ctype(a._type_, b._type_)
    if issubclass(a, ctypes.Structure) and issubclass(b, ctypes.Structure):
        return len(a._fields_) == len(b._fields_) and all(
            n == m and _same_ctype(x, y) for (n, x), (m, y) in zip(a._fields_, b._fields_))
    if issubclass(a, ctypes._CFuncPtr) and issubclass(b, ctypes._CFuncPtr):
        return (_same_ctype(a._restype_, b._restype_) if a._restype_ and b._restype_ else a._restype_ == b._restype_) \
            and len(a._argtypes_) == len(b._argtypes_) and all(map(_same_ctype, a._argtypes_, b._argtypes_))
    return False


def test_function_table_is_fmpys(tmp_path):
    """Every function fmpy's FMU2Slave loads, with the argument and result types fmpy sets, from the same
    binary; the same order (a binary lacking one fails on the same name)."""
    from eecosim.engine.loader import archive

    path = _paths()[0]
    md = description.read_description(path)
    d = archive.extract_fmu(path, str(tmp_path))
    ours = capi.Fmi2CoSimulation(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    theirs = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        assert list(ours._functions) == sorted(theirs._functions) == sorted(ours._functions)
        for name, fn in theirs._functions.items():
            got = ours._functions[name]
            assert got.restype == fn.restype, name
            assert len(got.argtypes) == len(fn.argtypes), name
            for a, b in zip(got.argtypes, fn.argtypes):
                assert _same_ctype(a, b), (name, a, b)
    finally:
        ours.freeLibrary()
        theirs.freeLibrary()


def test_a_failed_call_says_what_fmpys_says():
    for st in (2, 3, 4, 7):
        assert str(capi.FmiCallFailed("fmi2DoStep", st)) == str(FMICallException("fmi2DoStep", st))
        assert capi.FmiCallFailed("fmi2DoStep", st).status == st


def _same(a, b, seen, where):
    """a (fmpy's object graph) and b (the rebuilt one) hold the same values (floats bit for bit)."""
    if id(a) in seen:
        assert seen[id(a)] is b, where
        return
    import attrs

    if attrs.has(type(a)):
        seen[id(a)] = b
        assert type(b).__name__ in (type(a).__name__, "Description"), where
        for f in attrs.fields(type(a)):
            _same(getattr(a, f.name), getattr(b, f.name), seen, f"{where}.{f.name}")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, seen, f"{where}[{i}]")
    elif isinstance(a, float):
        assert type(b) is float and (math.isnan(a) and math.isnan(b) or
                                     a.hex() == b.hex()), where
    else:
        assert type(a) is type(b) and a == b, where


@pytest.mark.parametrize("which", [0, 1])
def test_a_cached_description_holds_every_value_fmpy_read(which, tmp_path, monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cache, "_DESCRIPTIONS", {})
    path = _paths()[which]
    md = description.read_description(path)
    first = cache.description(path)                       # checked here, written to the cache
    assert list((tmp_path / "cache" / "descriptions").glob("*.json"))
    monkeypatch.setattr(cache, "_DESCRIPTIONS", {})
    again = cache.description(path)                       # read back from the cache
    for got in (first, again):
        _same(md, got, {}, "md")
        assert got.guid == md.guid and got.fmiMajorVersion == md.fmiMajorVersion
        assert got.modelIdentifier == md.modelIdentifier and got.source == str(path)
    v = next(v for v in again.modelVariables if v.declaredType is not None) if any(
        v.declaredType is not None for v in again.modelVariables) else None
    if v is not None:   # shared objects stay shared
        assert v.declaredType in again.typeDefinitions


def test_records_refuse_other_data():
    with pytest.raises(ValueError):
        records.from_plain({"format": records.FORMAT + 1, "objects": [], "root": 0})
    with pytest.raises(records.NotPlain):
        import attrs

        @attrs.define
        class X:
            v: object = None

        records.to_plain(X(v=object()))


def test_run_imports_neither_fmpy_numpy_nor_pandas_once_its_descriptions_are_cached():
    code = ("import contextlib, io, json, sys\n"
            "from eecosim.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
            "    rc = main(['run', 'fig5', '--json'])\n"
            "print(json.dumps({'rc': rc, 'metrics': json.loads(out.getvalue().splitlines()[-1]),\n"
            "                  'loaded': [m for m in ('fmpy', 'numpy', 'pandas', 'lxml', 'attrs') if m in sys.modules]}))\n")
    got = []
    for _ in range(2):      # the first may check the descriptions (fmpy), the second reads them from the cache
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
        assert p.returncode == 0, p.stderr[-2000:]
        got.append(json.loads(p.stdout.splitlines()[-1]))
    assert got[1]["rc"] == 0 and got[1]["loaded"] == []
    assert got[0]["metrics"] == got[1]["metrics"]
    from eecosim.paper.collision import run_collision

    here = run_collision(find_system("fig5")).metrics()     # NumPy loaded here: its formulation of the metrics
    assert json.loads(json.dumps(here)) == got[1]["metrics"]
    assert got[1]["metrics"]["n_onsets"] == 3 and got[1]["metrics"]["mode"] == 1


def test_a_corrupt_or_missing_cache_entry_is_checked_again(tmp_path, monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(cache, "_DESCRIPTIONS", {})
    path = _paths()[0]
    good = cache.description(path)
    [entry] = (tmp_path / "cache" / "descriptions").glob("*.json")
    text = entry.read_text()
    entry.write_text(text[: len(text) // 2])              # cut off: not JSON
    monkeypatch.setattr(cache, "_DESCRIPTIONS", {})
    again = cache.description(path)
    assert entry.read_text() == text                      # checked again and written whole
    _same(description.read_description(path), again, {}, "md")
    assert [v.name for v in again.modelVariables] == [v.name for v in good.modelVariables]


def test_with_the_cache_off_the_description_is_the_same_objects(monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", "off")
    monkeypatch.setattr(cache, "_DESCRIPTIONS", {})
    path = _paths()[1]
    md = cache.description(path)
    assert isinstance(md, records.Description)
    _same(description.read_description(path), md, {}, "md")


def test_the_wrappers_step_an_fmu_as_fmpys_do(tmp_path):
    """fmpy's FMU2Slave and ours, each on its own extraction of the robot FMU, default callbacks: the same outputs
    bit for bit after the same calls; an FMI call above Warning raises our FmiCallFailed with fmpy's message."""
    from eecosim.engine.loader import archive

    path = _paths()[0]
    md = description.read_description(path)
    reals = [v.valueReference for v in md.modelVariables if v.type == "Real" and v.causality == "output"]
    got = []
    for cls, where in ((capi.Fmi2CoSimulation, "ours"), (FMU2Slave, "fmpy")):
        (tmp_path / where).mkdir()
        d = archive.extract_fmu(path, str(tmp_path / where))
        f = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName=where)
        f.instantiate()
        f.setupExperiment(startTime=0.0, stopTime=0.05)
        f.enterInitializationMode()
        f.exitInitializationMode()
        values = [f.getReal(reals)]
        for k in range(20):
            f.doStep(k * 1e-3, 1e-3)
            values.append(f.getReal(reals))
        f.terminate()
        f.freeInstance()
        got.append([[x.hex() for x in row] for row in values])
    assert reals and got[0] == got[1]
    (tmp_path / "bad").mkdir()
    d = archive.extract_fmu(path, str(tmp_path / "bad"))
    f = capi.Fmi2CoSimulation(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier)
    try:
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        with pytest.raises(capi.FmiCallFailed) as exc:
            f.doStep(0.5, 1e-3)             # not the current communication point
        assert str(exc.value) == str(FMICallException("fmi2DoStep", exc.value.status)) and exc.value.status >= 2
        f.fmi2FreeInstance(f.component)
    finally:
        f.freeLibrary()
