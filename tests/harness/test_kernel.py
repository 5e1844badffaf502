"""The compiled fixed-step loop (eecosim.engine.kernel) and the Python loop give the same bits: every scenario,
every coupling (interface, averaged, sampled), Gauss-Seidel and Jacobi, on the native FMI 2.0 and FMI 3.0 FMUs
(FMI 3.0: with early return at the contact events and event mode, the steps the kernel hands to the Python loop);
what the kernel does not cover runs in Python with the reason in meta.json's fallbacks (run time only: not a
warning, not refused by strict)."""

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


def _loop_fallbacks(meta) -> list[str]:
    """The reasons meta.json's fallbacks give for running the Python loop rather than the kernel."""
    out = [f for f in meta["fallbacks"] if f["where"] == "loop"]
    assert all(not f["warning"] and f["used"] == "the Python loop" and "same bits" in f["cost"] for f in out), out
    return [f["reason"] for f in out]


def _both(monkeypatch, system, **options):
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    k = run_collision(system, **options)
    monkeypatch.setenv("EECOSIM_KERNEL", "off")
    p = run_collision(system, **options)
    return k, p


@pytest.mark.parametrize("kind", ["native_fmi2", "native_fmi3"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("coupling", ["interface", "averaged", "sampled"])
@pytest.mark.parametrize("name", SCENARIOS)
def test_kernel_and_python_loop_give_the_same_bits(monkeypatch, name, coupling, algorithm, kind):
    k, p = _both(monkeypatch, _system(name, coupling, algorithm, kind))
    assert k.meta["loop"]["kind"] == "kernel" and _loop_fallbacks(k.meta) == []
    assert p.meta["loop"]["kind"] == "python" and _loop_fallbacks(p.meta) == ["EECOSIM_KERNEL=off"]
    assert list(k.frame.columns) == list(p.frame.columns) and len(k.frame) == len(p.frame) > 1000
    assert k.frame.equals(p.frame)                     # every recorded value, bit for bit
    assert k.metrics() == p.metrics()
    for key in ("status", "steps", "rows", "last_time", "warnings", "interface", "early_return", "event_mode"):
        assert k.meta[key] == p.meta[key], key
    if kind == "native_fmi3":
        # the FMUs ended steps early at their events (contact onset, sensor trip) and asked for event mode there:
        # each such step was undone by the kernel and run by the Python loop's early-return pass
        early = k.meta["early_return"]
        assert early["count"] >= 2 and sum(k.meta["event_mode"].values()) >= 2
        assert k.meta["loop"]["handed_back"] >= early["count"] - early["restarts"] > 0
    else:
        assert k.meta["loop"]["handed_back"] == 0


def test_record_interval_and_study_recording(monkeypatch):
    system = replace(_system("fig5", "interface", "gauss-seidel"), record_interval=0.005)
    k, p = _both(monkeypatch, system, signals=("F_contact", "x", "sensor", "n_onsets"))
    assert k.meta["loop"]["kind"] == "kernel" and len(k.frame) == 291
    assert k.frame.equals(p.frame)


def _no_state(monkeypatch):
    """FMI 3.0 FMUs that say they cannot get and set their state (canGetAndSetFMUState false)."""
    from eecosim.engine.slaves.fmu import FmuSlave

    init = FmuSlave.__init__
    monkeypatch.setenv("EECOSIM_REUSE", "off")     # new slaves only: an instance reset by an earlier run says it can

    def patched(self, *a, **kw):
        init(self, *a, **kw)
        self.can_save_state = False
    monkeypatch.setattr(FmuSlave, "__init__", patched)


def _no_kernel_library(monkeypatch):
    monkeypatch.setattr(kernel_build, "library", lambda: (None, "the compiled kernel is not available: no C compiler "
                                                                "found ($CC, cc, gcc, clang)"))


def _every_point_observer():
    from eecosim.engine.observers import Observer

    class Counter(Observer):        # told at every communication point (every_point is the default)
        n = 0

        def step_complete(self, ex, tick):
            Counter.n += 1
    return Counter()


@pytest.mark.parametrize("case, reason", [
    ("off", "EECOSIM_KERNEL=off"),
    ("extrapolation", "extrapolation of connection"),
    ("fmi3 without state", "cannot get and set its FMU state"),
    ("observer", "observer Counter is told about every communication point"),
    ("no library", "the compiled kernel is not available: no C compiler"),
    ("strict", "strict mode"),
])
def test_what_the_kernel_does_not_cover_runs_in_python_with_the_reason_in_meta_json(monkeypatch, tmp_path, case,
                                                                                     reason):
    """Each reason the Python loop runs is one fallback in meta.json (where = "loop", through the engine's
    Fallback): recorded with its reason, not a warning (the run is 'complete'), not refused under strict."""
    import json

    # FMI 3.0: the interface coupling, whose robot does not return early (without states the averaged coupling's
    # robot, second in the order, could not be asked to: a fallback of its own, a warning)
    fmi3 = case == "fmi3 without state"
    system = replace(_system("fig5", "interface" if fmi3 else "averaged", "gauss-seidel",
                             "native_fmi3" if fmi3 else "native_fmi2"), stop_time=0.1,
                     extrapolation=1 if case == "extrapolation" else 0, strict=case == "strict")
    options = {"observers": [_every_point_observer()]} if case == "observer" else {}
    monkeypatch.setenv("EECOSIM_KERNEL", "off" if case == "off" else "on")
    if case == "fmi3 without state":
        _no_state(monkeypatch)
    if case == "no library":
        _no_kernel_library(monkeypatch)
    r = run_collision(system, out_dir=tmp_path / "run", **options)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["loop"]["kind"] == "python" and r.meta["loop"]["kind"] == "python"
    reasons = _loop_fallbacks(meta)
    assert len(reasons) == 1 and reason in reasons[0], reasons
    (f,) = [f for f in meta["fallbacks"] if f["where"] == "loop"]
    assert f["message"].startswith("loop: the compiled fixed-step loop (eecosim.engine.kernel) is not used, the "
                                   "Python loop instead: ")
    assert meta["status"] == "complete" and meta["warnings"]["count"] == 0, meta["warnings"]
    # the same bits as the kernel's run of the same system (where the kernel covers it)
    if case in ("off", "observer", "no library", "fmi3 without state"):
        monkeypatch.undo()
        monkeypatch.setenv("EECOSIM_KERNEL", "on")
        k = run_collision(system)
        assert k.meta["loop"]["kind"] == "kernel" and k.frame.equals(r.frame)


def test_a_kernel_run_records_no_loop_fallback_and_fmi3_runs_in_the_kernel(monkeypatch):
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    for kind in ("native_fmi2", "native_fmi3"):
        r = run_collision(replace(_system("fig5", "interface", "gauss-seidel", kind), stop_time=0.1))
        assert r.meta["loop"]["kind"] == "kernel" and r.meta["fallbacks"] == [] and r.status == "complete"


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
    assert k.meta["loop"]["kind"] == "kernel" and _loop_fallbacks(k.meta) == [] and p.meta["loop"]["kind"] == "python"
    assert k.frame.equals(p.frame) and k.metrics() == p.metrics()
    monkeypatch.setenv("EECOSIM_KERNEL", "on")
    free = run_collision(base)                  # no brake: the robot's path departs DT after t_sensor (the paper's
    DT = scenario("fig5").params.DT             # reaction time), at the first communication point after that
    moved = (free.frame["robot.x_r"] != k.frame["robot.x_r"]).to_numpy().nonzero()[0]
    assert k.frame["time"][moved[0]] == pytest.approx(math.ceil((0.0904 + DT) / 1e-3) * 1e-3, abs=1e-9)
