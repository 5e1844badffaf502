"""Fixtures of the FMI type tests: the C fixture FMUs compiled once per session into a pytest temporary folder."""

from __future__ import annotations

import shutil

import pytest

from tests.fmitypes.build import build_all


@pytest.fixture(scope="session")
def fixture_fmus(tmp_path_factory):
    """{name: path} of the built fixture FMUs (AllTypes3, Events3, Strings2, Scheduled3)."""
    if shutil.which("gcc") is None:
        pytest.fail("the FMI type tests need a C compiler (gcc) to build their FMUs")
    return build_all(tmp_path_factory.mktemp("fmitypes"))
