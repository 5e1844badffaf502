"""Fixtures of the native FMU tests: the native FMUs and the pythonfmu FMUs, built once per session
into a temporary folder; the pythonfmu runs of the scenarios cached per session."""

from __future__ import annotations

import functools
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
def native_build(run_shared_dir):
    """(out_dir, manifest) of the native FMUs (Linux, and Windows when mingw-w64 is installed), built once per test
    run (the build locks its folder and reuses what is fresh)."""
    _check_imports()
    from eecosim.fmus.native.build import BuildError, build_native_fmus, c_compiler

    try:
        c_compiler()
    except BuildError as exc:
        pytest.skip(str(exc))
    out = run_shared_dir("native_fmus")
    return out, build_native_fmus(out)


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


@pytest.fixture(scope="session")
def pyruns(pyfmus):
    """scenario -> (columns, rows) of the Gauss-Seidel run of the pythonfmu FMUs (cached)."""
    from tests.native import cosim

    @functools.lru_cache(maxsize=None)
    def run(name: str):
        ee = "RigidEndEffector" if name.partition("+")[0] == "fig4" else "BistableEndEffector"
        return cosim.run(pyfmus[ee], pyfmus["Robot"], name)

    return run


@pytest.fixture(scope="session")
def pyruns_ifm(pyfmus):
    """(scenario, step) -> (columns, rows) of the interface-model run (RobotIfm, BistableEndEffectorIfm; fig4:
    RigidEndEffectorIfm) of the pythonfmu FMUs (cached)."""
    from tests.native import cosim

    @functools.lru_cache(maxsize=None)
    def run(name: str, step: float):
        ee = "RigidEndEffectorIfm" if name == "fig4" else "BistableEndEffectorIfm"
        return cosim.run(pyfmus[ee], pyfmus["RobotIfm"], name, interface=True, step=step)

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
