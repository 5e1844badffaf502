"""FMU instances reused across the runs of a process (issue 25): after a run that ended with fmiNTerminate the
instance is reset (fmi2Reset / fmi3Reset) and the next run of the same file under the same name uses it instead of
a new instance; the runs give the same bits as with fresh instances (``EECOSIM_REUSE=off``), whatever the earlier
run set, and an instance that failed or was instantiated with other FMI 3.0 flags is not reused as it is."""

from __future__ import annotations

from dataclasses import replace

import pytest

from eecosim.engine.errors import CosimError
from eecosim.engine.run import run_system
from eecosim.paper.systems import find_system


def _fig5(kind: str, stop: float = 0.2, **changes):
    s = find_system("fig5")
    s = replace(s, stop_time=stop, components=[replace(c, fmu=f"{c.fmu}_{kind}") for c in s.components])
    return replace(s, **changes)


@pytest.fixture
def cache_root(tmp_path, monkeypatch):
    monkeypatch.setenv("EECOSIM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("EECOSIM_REUSE", raising=False)
    return tmp_path / "cache"


def _fresh(monkeypatch, system, **options):
    monkeypatch.setenv("EECOSIM_REUSE", "off")
    try:
        return run_system(system, **options)
    finally:
        monkeypatch.delenv("EECOSIM_REUSE")


@pytest.mark.parametrize("kind", ["native_fmi2", "native_fmi3"])
def test_a_reset_instance_gives_the_bits_of_a_fresh_one(cache_root, monkeypatch, kind):
    system = _fig5(kind)
    first = run_system(system)
    second = run_system(system)
    third = run_system(system)
    assert not any(f["reused"] == "reset" for f in first.meta["fmus"].values())
    assert all(f["reused"] == "reset" for f in second.meta["fmus"].values())
    assert all(f["reused"] == "reset" for f in third.meta["fmus"].values())
    fresh = _fresh(monkeypatch, system)
    assert not any(f["reused"] == "reset" for f in fresh.meta["fmus"].values())
    for r in (second, third):
        assert r.frame.equals(fresh.frame) and r.frame.equals(first.frame)
        assert r.meta["warnings"] == fresh.meta["warnings"] and r.meta["status"] == fresh.meta["status"]


def test_what_an_earlier_run_set_does_not_carry_over(cache_root, monkeypatch):
    """A design's runs differ in their parameters: the run after one with other parameters (and an input set
    by events) is the run of fresh instances."""
    from eecosim.engine.system import Event

    base = _fig5("native_fmi2")
    robot, ee = base.components
    other = replace(base, components=[replace(robot, parameters={**robot.parameters, "V_c": 0.3}),
                                      replace(ee, parameters={**ee.parameters, "m_t": 1.0})],
                    connections=[c for c in base.connections if c.dst_var not in ("sensor", "t_sensor")],
                    events=[Event(0.05, {"robot.sensor": True}), Event(0.05, {"robot.t_sensor": 0.05})])
    moved = run_system(other)
    again = run_system(base)
    assert all(f["reused"] == "reset" for f in again.meta["fmus"].values())
    fresh = _fresh(monkeypatch, base)
    assert not moved.frame.equals(fresh.frame)
    assert again.frame.equals(fresh.frame)


def test_an_instance_that_failed_is_not_reused(cache_root, monkeypatch):
    base = _fig5("native_fmi2", stop=0.05)
    robot, ee = base.components
    bad = replace(base, components=[robot, replace(ee, parameters={**ee.parameters, "k_s": -1.0})])
    with pytest.raises(CosimError):
        run_system(bad)          # the end-effector refuses its parameter: an Error, only FreeInstance after it
    after = run_system(base)
    assert after.meta["fmus"]["ee"]["reused"] != "reset"
    assert after.frame.equals(_fresh(monkeypatch, base).frame)


def test_an_fmi3_instance_made_with_other_flags_is_instantiated_again(cache_root, monkeypatch):
    """earlyReturnAllowed is fixed at fmi3InstantiateCoSimulation: a run without early return after one with it
    frees the reset instance and makes a new one in the same binary."""
    with_early = _fig5("native_fmi3", early_return=True)
    without = replace(with_early, early_return=False)
    assert run_system(with_early).meta["early_return"]["components"] == ["ee"]
    r = run_system(without)
    assert r.meta["early_return"]["components"] == []
    assert r.meta["fmus"]["ee"]["reused"] is True           # the binary, not the instance
    assert r.meta["fmus"]["robot"]["reused"] == "reset"     # the robot (no early return) was made the same way
    assert r.frame.equals(_fresh(monkeypatch, without).frame)
    again = run_system(without)
    assert all(f["reused"] == "reset" for f in again.meta["fmus"].values())
    assert again.frame.equals(r.frame)
