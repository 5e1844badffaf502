"""The compiled fixed-step loop (eecosim.engine.kernel) and the Python loop give the same bits: every scenario,
every coupling (interface, averaged, sampled), Gauss-Seidel and Jacobi, on the native FMI 2.0 FMUs; what the
kernel does not cover runs in Python with the reason in meta.json."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from eecosim.engine.native import build as kernel_build
from eecosim.models.scenarios import scenario
from eecosim.paper.collision import run_collision
from eecosim.paper.systems import find_system

SCENARIOS = ("fig4", "fig5", "fig6", "fig12", "prototype")


def _system(name: str, coupling: str, algorithm: str, kind: str = "native_fmi2"):
    s = find_system(name)
    comps = []
    for c in s.components:
        fmu = c.fmu
        if coupling != "interface":          # the plain FMUs: no interface-model variables
            fmu = fmu.replace("Ifm", "")
        comps.append(replace(c, fmu=f"{fmu}_{kind}"))
    conns = [replace(c, coupling=coupling) if c.coupling == "interface" else c for c in s.connections]
    return replace(s, components=comps, connections=conns, algorithm=algorithm)


def _both(monkeypatch, system, **options):
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    k = run_collision(system, **options)
    monkeypatch.setenv("EECOSIM_KERNEL", "off")
    p = run_collision(system, **options)
    return k, p


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("coupling", ["interface", "averaged", "sampled"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_kernel_and_python_loop_give_the_same_bits(monkeypatch, name, coupling, algorithm):
    k, p = _both(monkeypatch, _system(name, coupling, algorithm))
    assert k.meta["loop"] == {"kind": "kernel", "fallbacks": []}
    assert p.meta["loop"] == {"kind": "python", "fallbacks": ["EECOSIM_KERNEL=off"]}
    assert list(k.frame.columns) == list(p.frame.columns) and len(k.frame) == len(p.frame) > 1000
    assert k.frame.equals(p.frame)                     # every recorded value, bit for bit
    assert k.metrics() == p.metrics()
    for key in ("status", "steps", "rows", "last_time", "warnings", "interface"):
        assert k.meta[key] == p.meta[key], key


def test_record_interval_and_study_recording(monkeypatch):
    system = replace(_system("fig5", "interface", "gauss-seidel"), record_interval=0.005)
    k, p = _both(monkeypatch, system, signals=("F_contact", "x", "sensor", "n_onsets"))
    assert k.meta["loop"]["kind"] == "kernel" and len(k.frame) == 291
    assert k.frame.equals(p.frame)


@pytest.mark.parametrize("change, reason", [
    (dict(kind="native_fmi3"), "FMI 3.0 FMU"),
    (dict(extrapolation=1), "extrapolation of connection"),
])
def test_what_the_kernel_does_not_cover_runs_in_python_with_the_reason(monkeypatch, change, reason):
    kind = change.pop("kind", "native_fmi2")
    system = replace(_system("fig5", "averaged", "gauss-seidel", kind), stop_time=0.1, **change)
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    r = run_collision(system)
    assert r.meta["loop"]["kind"] == "python"
    assert any(reason in w for w in r.meta["loop"]["fallbacks"]), r.meta["loop"]


def test_the_kernel_is_built_as_the_native_fmus():
    from eecosim.fmus.native.build import CFLAGS

    assert kernel_build.CFLAGS == CFLAGS and "-ffp-contract=off" in CFLAGS and "-ffast-math" not in CFLAGS


def test_scenario_events_are_played_between_the_kernels_chunks(monkeypatch):
    """The design's hold check: the robot told to brake by events (its sensor connection removed), at a time off
    the step grid; the compiled loop stops before the step the events fire at and goes on after them."""
    from eecosim.engine.system import Event

    base = _system("fig5", "interface", "gauss-seidel")
    base = replace(base, connections=[c for c in base.connections if c.dst_var not in ("sensor", "t_sensor")])
    system = replace(base, events=[Event(0.0904, {"robot.sensor": True}), Event(0.0904, {"robot.t_sensor": 0.0904})])
    k, p = _both(monkeypatch, system)
    assert k.meta["loop"] == {"kind": "kernel", "fallbacks": []} and p.meta["loop"]["kind"] == "python"
    assert k.frame.equals(p.frame) and k.metrics() == p.metrics()
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    free = run_collision(base)                  # no brake: the robot's path departs DT after t_sensor (the paper's
    DT = scenario("fig5").params.DT             # reaction time), at the first communication point after that
    moved = (free.frame["robot.x_r"] != k.frame["robot.x_r"]).to_numpy().nonzero()[0]
    assert k.frame["time"][moved[0]] == pytest.approx(math.ceil((0.0904 + DT) / 1e-3) * 1e-3, abs=1e-9)
