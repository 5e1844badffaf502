"""Fault catalog (docs/faults.md §8) items 19-24, 36-38 and 40: FMI statuses, non-finite outputs, warnings, Ctrl-C,
full disks, two instances of one FMU, coarse steps. Each run is a real co-simulation of fixture FMUs built from
tests/faults/slaves/ (the Faulty slave injects a fault at t_fault; the Counter slave is its well-behaved peer)."""

from __future__ import annotations

import csv
import errno
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from eecosim.engine.errors import (EXIT_CODES, ConfigError, FmuFatalError, FmuStepError, FmuWarningError,
                                   NonFiniteValue, OutputError, ParameterRejected, ValueOutOfBounds, outcome_of)
from eecosim.paper.collision import run_collision
from eecosim.engine.system import Component, Connection, System
from eecosim.engine.formats.toml import dump_toml

ROOT = Path(__file__).resolve().parents[2]


def pair(faulty: Path, counter: Path, *, mode: int, t_fault: float = 0.37, step: float = 0.01,
         stop: float = 1.0, **options) -> System:
    """counter.y -> faulty.u and faulty.y -> counter.u, Jacobi, fixed step."""
    return System(name=f"mode{mode}", components=[
        Component("f1", str(faulty), {"mode": mode, "t_fault": t_fault}),
        Component("c1", str(counter), {"gain": 2.0})],
        connections=[Connection("c1", "y", "f1", "u"), Connection("f1", "y", "c1", "u")],
        step=step, stop_time=stop, **options)


def rows(out: Path) -> list[list[float]]:
    with open(out / "timeseries.csv") as f:
        r = list(csv.reader(f))
    return [[float(x) for x in row] for row in r[1:]]


def meta(out: Path) -> dict:
    return json.loads((out / "meta.json").read_text())


@pytest.fixture
def fx(fault_fmu, tmp_path):
    """Fresh copies of the fixtures per test: a Fatal blocks the FMU *file* for the rest of the process."""
    f, c = tmp_path / "Faulty.fmu", tmp_path / "Counter.fmu"
    shutil.copy(fault_fmu("faulty"), f)
    shutil.copy(fault_fmu("counter"), c)
    return f, c


def test_19_exception_in_do_step_is_fatal_with_context_and_rows_kept(fx, tmp_path):
    faulty, counter = fx
    out = tmp_path / "run"
    with pytest.raises(FmuFatalError) as ei:
        run_collision(pair(faulty, counter, mode=1), out_dir=out)
    e = ei.value
    assert (e.instance, e.function, e.status) == ("f1", "fmi2DoStep", "Fatal")
    assert e.fmu == str(faulty) and len(e.sha256) == 64
    assert e.time == pytest.approx(0.37) and e.step == pytest.approx(0.01)
    assert any("RuntimeError('injected failure in do_step at t = 0.37')" in line for line in e.log_tail), e.log_tail
    # rows up to the previous communication point are on disk; the failed step's are not
    times = [r[0] for r in rows(out)]
    assert times[-1] == pytest.approx(0.37) and len(times) == 38
    m = meta(out)
    assert m["status"] == "fatal" and m["error"]["function"] == "fmi2DoStep" and m["error"]["instance"] == "f1"
    # nothing more is called on any instance of that FMU in this process, not even a new one
    from eecosim.engine.slaves import FmuSlave
    again = FmuSlave(faulty, "f2")
    try:
        with pytest.raises(FmuFatalError, match="returned Fatal earlier"):
            again.initialize(0.0, 1.0, {})
    finally:
        again.free()


def test_20_do_step_false_ends_the_run_as_terminated_by_fmu_with_a_final_sample(fx, tmp_path):
    faulty, counter = fx
    out = tmp_path / "run"
    res = run_collision(pair(faulty, counter, mode=2), out_dir=out)
    assert res.status == "terminated_by_fmu" != "complete"
    m = meta(out)
    assert m["status"] == "terminated_by_fmu" and m["terminated_by"]["component"] == "f1"
    # pythonfmu: lastSuccessfulTime = the start of the refused step; the final sample is there
    assert m["terminated_by"]["time"] == pytest.approx(0.37)
    assert rows(out)[-1][0] == pytest.approx(0.37) and res.frame["time"].iloc[-1] == pytest.approx(0.37)
    assert m["warnings"]["count"] == 0  # it stopped later than its first step: no "forgot return True" hint
    # the command line says so with its own exit code
    sysfile = tmp_path / "sys.toml"
    sysfile.write_text(dump_toml(pair(faulty, counter, mode=2)))
    from eecosim.cli import main
    assert main(["run", str(sysfile), "--out", str(tmp_path / "cli")]) == EXIT_CODES["terminated_by_fmu"] == 3


def test_20_do_step_returning_none_is_terminated_with_a_hint(fault_fmu, tmp_path):
    fmu = fault_fmu("forgot_return")
    sysm = System("none", [Component("g", str(fmu))], [], step=0.01, stop_time=0.1)
    res = run_collision(sysm, out_dir=tmp_path)
    assert res.status == "terminated_by_fmu"
    w = meta(tmp_path)["warnings"]
    assert w["count"] == 1 and "did you forget `return True`?" in w["first"]["message"]


@pytest.mark.parametrize("kind, status", [("native", "Error"), ("pythonfmu", "Error (reported as Discard)")])
def test_21_an_fmu_that_refuses_a_bad_parameter_gives_a_config_error_and_others_terminate(kind, status, tmp_path,
                                                                                          monkeypatch):
    """Our Robot FMU refuses a negative mass: the native one returns fmi2Error, the pythonfmu one logs at status
    Error and can only return Discard."""
    from eecosim.paper.systems import scenario_system
    from eecosim.engine.slaves import FmuSlave

    if kind == "native":
        from eecosim.fmus.builtin import native_available

        if native_available() is not None:
            pytest.skip(native_available())
    monkeypatch.setenv("EECOSIM_FMUS", kind)
    sysm = scenario_system("fig5")
    sysm.component("robot").parameters["m_r"] = -1.0
    calls = []

    class Spy(FmuSlave):
        def initialize(self, *args):
            calls.append((self.name, "initialize"))
            super().initialize(*args)

        def terminate(self):
            calls.append((self.name, "terminate"))
            super().terminate()

        def free(self):
            calls.append((self.name, "free"))
            super().free()

    slaves = {c.name: Spy(sysm.fmu_path(c), c.name) for c in sysm.components}
    out = tmp_path / "run"
    with pytest.raises(ParameterRejected) as ei:   # a refused parameter is bad input (issue 16), not a model error
        run_collision(sysm, out_dir=out, slaves=slaves)
    e = ei.value
    assert isinstance(e, ConfigError) and EXIT_CODES[outcome_of(e)] == 2
    assert e.instance == "robot" and "m_r" in str(e) and "-1" in str(e)
    assert e.status == status and e.time == 0.0
    # the refusing instance is only freed (fmi2Error rule); the others are terminated normally if they were
    # initialized, and freed. The native Robot refuses at fmi2ExitInitializationMode, before the end-effector is
    # initialized; pythonfmu reports the Error it logged there only at the first step, when both are
    assert ("ee", "free") in calls and ("robot", "free") in calls
    assert (("ee", "terminate") in calls) == (("ee", "initialize") in calls) == (kind == "pythonfmu")
    assert slaves["robot"]._errored is True and slaves["ee"]._errored is False  # robot: fmi2Terminate skipped
    assert not slaves["robot"]._instantiated and not slaves["ee"]._instantiated
    m = meta(out)
    assert m["status"] == "config_error" and "m_r" in m["error"]["message"]
    if kind == "pythonfmu":
        assert rows(out)[0][0] == 0.0  # the initial row is kept
    else:
        assert not (out / "timeseries.csv").exists()   # refused before the first row


def test_21_logged_error_then_discard_names_the_variable(fx, tmp_path):
    faulty, counter = fx
    with pytest.raises(FmuStepError, match="expected mass m > 0 kg but was -1 \\(variable 'm'\\)") as ei:
        run_collision(pair(faulty, counter, mode=7), out_dir=tmp_path)
    assert ei.value.time == pytest.approx(0.37) and ei.value.instance == "f1"


def test_22_warning_every_step_is_counted_and_strict_fails(fx, tmp_path):
    faulty, counter = fx
    res = run_collision(pair(faulty, counter, mode=3, t_fault=10.0), out_dir=tmp_path / "a")
    assert res.status == "complete_with_warnings"
    w = meta(tmp_path / "a")["warnings"]
    assert w["count"] == 100  # one per step
    assert w["first"]["message"] == "fixture warning at t = 0" and w["first"]["source"] == "f1"
    assert w["last"]["message"] == "fixture warning at t = 0.99"
    assert len(rows(tmp_path / "a")) == 101
    with pytest.raises(FmuWarningError, match="fixture warning at t = 0") as ei:
        run_collision(pair(faulty, counter, mode=3, t_fault=10.0), out_dir=tmp_path / "b", strict=True)
    assert ei.value.instance == "f1" and ei.value.function == "fmi2DoStep"
    assert meta(tmp_path / "b")["status"] == "model_error"
    # the same from the system file
    with pytest.raises(FmuWarningError):
        run_collision(pair(faulty, counter, mode=3, t_fault=10.0, strict=True))


@pytest.mark.parametrize("mode,value", [(4, "nan"), (5, "inf")])
def test_23_24_non_finite_output_is_stopped_before_it_reaches_an_input(fx, tmp_path, mode, value):
    faulty, counter = fx
    out = tmp_path / "run"
    with pytest.raises(NonFiniteValue) as ei:
        run_collision(pair(faulty, counter, mode=mode), out_dir=out)
    e = ei.value
    assert (e.component, e.variable) == ("f1", "y") and repr(e.value) == value
    assert e.time == pytest.approx(0.38)  # detected at the very communication point it appeared: latency 0 steps
    data = rows(out)
    assert data[-1][0] == pytest.approx(0.37) and all(math.isfinite(x) for r in data for x in r)
    assert meta(out)["status"] == "non_finite"


def _with_max(fmu: Path, dest: Path, var: str, vmax: float) -> Path:
    """A copy of ``fmu`` whose modelDescription declares max = vmax for ``var``."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                i = text.index(f'name="{var}"')
                j = text.index("<Real", i)
                text = text[:j] + f'<Real max="{vmax}"' + text[j + 5:]
                data = text.encode()
            zout.writestr(info, data)
    return dest


def test_24_output_above_its_declared_max_warns_or_fails(fx, tmp_path):
    faulty, counter = fx
    bounded = _with_max(faulty, tmp_path / "Bounded.fmu", "y", 5.0)
    res = run_collision(pair(bounded, counter, mode=6), out_dir=tmp_path / "warn")
    assert res.status == "complete_with_warnings"
    w = meta(tmp_path / "warn")["warnings"]
    assert w["count"] == 63  # y = 10 at every point from t = 0.38 to 1.0
    assert "f1.y = 10.0 at t = 0.38 s is outside its declared range [-inf, 5.0]" in w["first"]["message"]
    with pytest.raises(ValueOutOfBounds, match=r"f1.y = 10.0 at t = 0.38 s is outside its declared range"):
        run_collision(pair(bounded, counter, mode=6, bounds="error"), out_dir=tmp_path / "err")
    assert rows(tmp_path / "err")[-1][0] == pytest.approx(0.37)


def long_run(counter: Path, tmp_path: Path, step: float, **popen) -> tuple[subprocess.Popen, Path]:
    """`eecosim run` of the counter FMU for 10,000 s of simulated time, in a child process; (process, out dir)."""
    sysfile = tmp_path / "long.toml"
    sysfile.write_text(dump_toml(System("long", [Component("c1", str(counter))], [], step=step, stop_time=1e4)))
    out = tmp_path / "run"
    return subprocess.Popen([sys.executable, "-m", "eecosim.cli", "run", str(sysfile), "--out", str(out)],
                            cwd=ROOT, **popen), out


def test_36_sigint_finishes_the_step_flushes_and_exits_130(fault_fmu, tmp_path):
    proc, out = long_run(fault_fmu("counter"), tmp_path, 1e-4, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not ((out / "timeseries.csv").exists()
                                           and (out / "timeseries.csv").stat().st_size > 50_000):
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    m = meta(out)
    assert m["status"] == "interrupted" and m["error"]["type"] == "Interrupted"
    data = rows(out)
    assert len(data) == m["rows"] > 2000  # every recorded row reached the file
    assert data[-1][0] == pytest.approx(m["last_time"]) and data[-1][1] == pytest.approx(data[-1][0])


def test_37_results_folder_not_writable_fails_before_loading(fx, tmp_path):
    faulty, counter = fx
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match="not writable"):
        run_collision(pair(faulty, counter, mode=0), out_dir=blocker / "run")


def test_37_disk_full_mid_run_fails_clearly_and_keeps_earlier_rows(fx, tmp_path, monkeypatch):
    import eecosim.engine.observers as obs

    faulty, counter = fx
    real_writer = csv.writer

    class FullDisk:
        def __init__(self, f):
            self.w, self.n = real_writer(f), 0

        def writerow(self, row):
            self.n += 1
            if self.n > 32:  # the header with the first row (written at once) and a chunk of 30 rows fit
                raise OSError(errno.ENOSPC, "No space left on device")
            self.w.writerow(row)

    monkeypatch.setattr(obs.csv, "writer", FullDisk)
    monkeypatch.setattr(obs.Recorder.__init__, "__defaults__", (None, None, 30, 1e9))
    out = tmp_path / "run"
    with pytest.raises(OutputError, match="No space left on device.*the first 31 rows were written"):
        run_collision(pair(faulty, counter, mode=0), out_dir=out)
    assert len(rows(out)) == 31 and meta(out)["status"] == "failed"


def test_38_two_instances_of_one_fmu_keep_their_own_state(fault_fmu):
    counter = fault_fmu("counter")
    sysm = System("two", [Component("a", str(counter), {"gain": 1.0}), Component("b", str(counter), {"gain": 3.0})],
                  [Connection("a", "y", "b", "u")], step=0.1, stop_time=1.0)
    df = run_collision(sysm).to_pandas()
    assert df["a.y"].iloc[-1] == pytest.approx(1.0) and df["b.y"].iloc[-1] == pytest.approx(3.0)
    assert df["b.yd"].iloc[-1] == pytest.approx(0.9)  # b got a's y of the previous point (Jacobi)
    assert df["a.n"].iloc[-1] == df["b.n"].iloc[-1] == 10


def test_38_two_robots_of_one_fmu_with_different_speeds():
    from eecosim.paper.systems import scenario_system

    base = scenario_system("fig5")
    robot = base.component("robot")
    sysm = System("two robots", [Component("r1", base.fmu_path(robot), dict(robot.parameters)),
                                 Component("r2", base.fmu_path(robot), {**robot.parameters, "V_c": 0.1})],
                  [], step=1e-3, stop_time=0.5, record_variables=["r1.x_r", "r2.x_r"])
    df = run_collision(sysm).to_pandas()
    single = run_collision(System("one", [Component("r1", base.fmu_path(robot), dict(robot.parameters))], [],
                               step=1e-3, stop_time=0.5, record_variables=["r1.x_r"])).to_pandas()
    assert list(df["r1.x_r"]) == list(single["r1.x_r"])  # bit for bit: no state shared through module globals
    assert df["r2.x_r"].iloc[-1] > 1.5 * df["r1.x_r"].iloc[-1] > 0


@pytest.mark.parametrize("step", [5e-3, 1e-2])
def test_40_coarse_steps_run_and_report_flips_and_penetration(step):
    """Steps at and above the contact time scale (2.6-3.7 ms): no exception; flips and penetration reported."""
    from eecosim.paper.systems import scenario_system
    from eecosim.engine.run import apply_overrides

    for algorithm in ("jacobi", "gauss-seidel"):
        res = run_collision(apply_overrides(scenario_system("fig5"), step=step, algorithm=algorithm))
        m = res.metrics()
        assert res.status in ("complete", "complete_with_warnings")
        assert m["n_onsets"] >= 1 and m["delta_max"] > 0 and m["mode"] in (1, 2, 3)
        assert 0 < m["peak_contact_force"] < 1e4


def test_32_a_run_killed_hard_keeps_the_rows_of_its_last_second(fault_fmu, tmp_path):
    """SIGKILL (a sweep's timeout, the OOM killer): the recorder flushes at least every second of wall time."""
    systmp = tmp_path / "systmp"    # the killed run cannot remove its FMU's extraction folder: keep it here
    systmp.mkdir()
    proc, out = long_run(fault_fmu("counter"), tmp_path, 1e-3, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "TMPDIR": str(systmp)})
    csv_file = out / "timeseries.csv"

    def lines_on_disk() -> int:
        try:
            return csv_file.read_bytes().count(b"\n")
        except OSError:
            return 0

    deadline = time.monotonic() + 120     # an overall deadline, not a judge: the condition is what is waited for
    while time.monotonic() < deadline and lines_on_disk() <= 11 and proc.poll() is None:
        time.sleep(0.05)                  # until a flush has put more than 10 rows on disk
    seen = lines_on_disk() - 1
    proc.kill()
    proc.wait(timeout=30)
    data = rows(out)  # fewer than the 2000 rows of a count-based flush would be enough here
    assert len(data) >= seen > 10 and data[-1][1] == pytest.approx(data[-1][0])   # nothing flushed was lost
    assert meta(out)["status"] == "running"  # it never got to say otherwise; the rows are still readable
    from eecosim.engine.results import read_meta

    m = read_meta(out)   # every reader of the folder: its writer is gone (nobody holds the lock), so it crashed
    assert m["status"] == "crashed" and m["rows"] == len(data) and meta(out)["status"] == "crashed"


def test_freeing_a_slave_twice_is_harmless(fault_fmu):
    """A run frees its slaves; a caller's own free afterwards must not unload the library twice (segfault)."""
    code = ("from eecosim.engine.slaves import FmuSlave\n"
            f"s = FmuSlave({str(fault_fmu('counter'))!r}, 'c')\n"
            "s.initialize(0.0, 1.0, {})\ns.do_step(0.0, 0.1)\ns.terminate()\ns.free()\ns.free()\nprint('ok', flush=True)\n"
            "import os\nos._exit(0)\n")  # the exit itself as eecosim.cli.entry does it
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-2000:]
