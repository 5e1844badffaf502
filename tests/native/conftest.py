"""Fixtures of the native FMU tests: the native FMUs and the pythonfmu FMUs, built once per session
into a temporary folder; the pythonfmu runs of the scenarios cached per session."""

from __future__ import annotations

import functools
import os
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _check_imports() -> None:
    import eecosim.fmus

    if Path(eecosim.fmus.__file__).resolve().parent != ROOT / "fmus":
        raise RuntimeError(f"eecosim.fmus is imported from {eecosim.fmus.__file__}, not from {ROOT}: install this "
                           f"checkout (python -m pip install -e {ROOT})")


@pytest.fixture(scope="session")
def native_build():
    """(out_dir, manifest) of the native FMUs (Linux, and Windows when mingw-w64 is installed) in the checkout's
    fmus/build/native/, where a user's ``builtin:`` FMUs come from (the tests that run what a user gets use them
    too): built once, by the first process that needs them (the build locks its folder and rebuilds only what is
    stale)."""
    _check_imports()
    from eecosim.fmus.native.build import DEFAULT_OUT, BuildError, build_native_fmus, c_compiler

    try:
        c_compiler()
    except BuildError as exc:
        pytest.skip(str(exc))
    return DEFAULT_OUT, build_native_fmus(DEFAULT_OUT)


@pytest.fixture(scope="session")
def native(native_build):
    """identifier (e.g. 'BistableEndEffector_native_fmi3') -> .fmu path."""
    out, manifest = native_build
    return {ident: out / e["file"] for ident, e in manifest["fmus"].items()}


@pytest.fixture(scope="session")
def pyfmus(run_shared_dir):
    """name -> pythonfmu .fmu path (built once per test run)."""
    _check_imports()
    from eecosim.fmus.build import ensure_fmus

    return ensure_fmus(run_shared_dir("pythonfmu_fmus"))


def _shared_run(folder: Path, key: str, compute):
    """(columns, rows) of ``compute()``, computed once per test run: the first process to need it (xdist workers
    share ``folder``) computes it under a lock and stores it (.npy: the float64 bits as computed), the others load
    it."""
    import hashlib
    import json

    import numpy as np

    try:
        import fcntl
    except ImportError:  # Windows: no lock (a worker may compute what another one computes too)
        fcntl = None

    stem = folder / hashlib.sha256(key.encode()).hexdigest()[:24]
    with open(f"{stem}.lock", "w") as lock:
        if fcntl:
            fcntl.flock(lock, fcntl.LOCK_EX)
        if not Path(f"{stem}.json").exists():
            cols, rows = compute()
            np.save(f"{stem}.part.npy", rows)
            os.replace(f"{stem}.part.npy", f"{stem}.npy")
            Path(f"{stem}.part.json").write_text(json.dumps({"key": key, "columns": cols}))
            os.replace(f"{stem}.part.json", f"{stem}.json")   # last: an entry counts once its columns are there
        meta = json.loads(Path(f"{stem}.json").read_text())
        assert meta["key"] == key, (meta["key"], key)
        return meta["columns"], np.load(f"{stem}.npy")


@pytest.fixture(scope="session")
def pyruns(pyfmus, run_shared_dir):
    """scenario -> (columns, rows) of the Gauss-Seidel run of the pythonfmu FMUs (cached; run once per test run,
    shared by the xdist workers)."""
    from tests.native import cosim

    folder = run_shared_dir("pyruns")

    @functools.lru_cache(maxsize=None)
    def run(name: str):
        ee = "RigidEndEffector" if name.partition("+")[0] == "fig4" else "BistableEndEffector"
        return _shared_run(folder, f"gauss-seidel {name}", lambda: cosim.run(pyfmus[ee], pyfmus["Robot"], name))

    return run


@pytest.fixture(scope="session")
def pyruns_ifm(pyfmus, run_shared_dir):
    """(scenario, step) -> (columns, rows) of the interface-model run (RobotIfm, BistableEndEffectorIfm; fig4:
    RigidEndEffectorIfm) of the pythonfmu FMUs (cached; run once per test run, shared by the xdist workers)."""
    from tests.native import cosim

    folder = run_shared_dir("pyruns")

    @functools.lru_cache(maxsize=None)
    def run(name: str, step: float):
        ee = "RigidEndEffectorIfm" if name == "fig4" else "BistableEndEffectorIfm"
        return _shared_run(folder, f"interface {name} {step!r}",
                           lambda: cosim.run(pyfmus[ee], pyfmus["RobotIfm"], name, interface=True, step=step))

    return run


@pytest.fixture(scope="session")
def unzipped(native, tmp_path_factory):
    """identifier -> extracted folder (shared by the instances of a test session)."""
    from fmpy import extract

    base = tmp_path_factory.mktemp("native_unzipped")
    cache = {}

    def get(ident: str) -> str:
        if ident not in cache:
            cache[ident] = extract(str(native[ident]), str(base / ident))
        return cache[ident]

    yield get
    shutil.rmtree(base, ignore_errors=True)
