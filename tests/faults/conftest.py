"""Fixture FMUs for the fault catalog (../shared/FAULTS.md §8), built from tests/faults/slaves/*.py by
fmus.build.build_script into one folder per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

SLAVES = Path(__file__).parent / "slaves"


@pytest.fixture(scope="session")
def fault_fmu(tmp_path_factory):
    """``fault_fmu("counter", **build_options)`` -> Path of the FMU built from slaves/counter.py."""
    from fmus.build import build_script

    out = tmp_path_factory.mktemp("fault_fmus")

    def build(name: str, **options) -> Path:
        sub = out / (name + "".join(f"_{k}" for k in sorted(options)))
        return build_script(SLAVES / f"{name}.py", sub, **options)

    return build
