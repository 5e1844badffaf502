"""Shared fixtures: reference runs of the paper's scenarios are computed once per test session.

The suite runs ``builtin:Robot`` & co. as the pythonfmu FMUs (the design card's FMUs, whose FMI behaviour many
tests pin down); tests/native/ and tests/fmus/test_builtin_kinds.py run the native ones by name or with
``EECOSIM_FMUS=native``. Subprocesses inherit the setting.
"""

import functools
import os

import pytest

os.environ.setdefault("EECOSIM_FMUS", "pythonfmu")


@functools.lru_cache(maxsize=None)
def _reference(name: str):
    from harness.paper.metrics import compute_metrics
    from models.reference import run_scenario
    from models.scenarios import scenario

    sc = scenario(name)
    res = run_scenario(sc)
    df = res.to_pandas()
    return sc, res, df, compute_metrics(df, C2=sc.params.C2)


@pytest.fixture(scope="session")
def reference():
    """reference(name) -> (scenario, ReferenceResult, DataFrame, metrics), cached per session."""
    return _reference
