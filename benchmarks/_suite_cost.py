"""pytest plugin of benchmarks/suite_cost.py: the CPU seconds each test costs (this process and the children it
waited for, getrusage), which, unlike wall time, do not depend on what else the machine is doing; and each test's
wall time, whose excess over its CPU time is waiting (sleeps, timeouts, other processes' start-up)."""

import json
import os
import resource
import time

import pytest

_costs: dict[str, float] = {}
_walls: dict[str, float] = {}


def _cpu() -> float:
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    t0, w0 = _cpu(), time.monotonic()
    yield
    _costs[item.nodeid] = _cpu() - t0
    _walls[item.nodeid] = time.monotonic() - w0


def pytest_sessionfinish(session):
    out = os.environ.get("EECOSIM_SUITE_COST")
    if out:
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        with open(f"{out}.{worker}.json", "w") as f:
            json.dump({"cpu": _costs, "wall": _walls}, f)
