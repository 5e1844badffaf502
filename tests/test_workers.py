"""``-n auto`` (the README's test command) starts two xdist workers more than the usable cores (tests/conftest.py:
``pytest_xdist_auto_num_workers``); ``PYTEST_XDIST_AUTO_NUM_WORKERS`` still sets the count."""

import os

import pytest


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def test_auto_is_the_cores_and_two(pytestconfig, monkeypatch):
    pytest.importorskip("xdist")
    monkeypatch.delenv("PYTEST_XDIST_AUTO_NUM_WORKERS", raising=False)
    assert pytestconfig.hook.pytest_xdist_auto_num_workers(config=pytestconfig) == _cores() + 2


def test_the_environment_variable_still_sets_the_count(pytestconfig, monkeypatch):
    pytest.importorskip("xdist")
    monkeypatch.setenv("PYTEST_XDIST_AUTO_NUM_WORKERS", "3")
    assert pytestconfig.hook.pytest_xdist_auto_num_workers(config=pytestconfig) == 3
