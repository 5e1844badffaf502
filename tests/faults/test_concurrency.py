"""Two eecosim processes at once (issue 17 item 5): writing the same output folder, building the FMUs.

``eecosim run --out X`` (and ``reference --out X``) hold an flock on ``X/.lock`` for the whole command
(eecosim.engine.results.results_lock; sweeps lock the same file): a second process is refused at once with a
message naming the folder and the holder's pid, and writes nothing there; the lock goes with its holder, even
when that is SIGKILLed. ``eecosim build-fmus`` twice at once: the builds take turns (fmus/build.py and
fmus/native/build.py lock their folders), and every FMU matches its manifest afterwards.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from eecosim.engine.errors import OutputError
from eecosim.engine.formats.toml import dump_toml
from eecosim.engine.system import Component, System

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}


def eecosim(*args, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "eecosim.cli", *map(str, args)], cwd=ROOT,
                            env=popen.pop("env", ENV), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            **popen)


def system_file(counter: Path, tmp_path: Path, name: str, stop: float, step: float = 1e-3) -> Path:
    f = tmp_path / f"{name}.toml"
    f.write_text(dump_toml(System(name, [Component("c1", str(counter))], [], step=step, stop_time=stop)))
    return f


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        if proc.poll() is not None:
            raise AssertionError(f"the process ended ({proc.returncode}) before {path} appeared: "
                                 f"{proc.stderr.read()}")
        if time.monotonic() > deadline:
            raise AssertionError(f"{path} did not appear in {timeout} s")
        time.sleep(0.05)


def csv_rows(out: Path) -> int:
    with open(out / "timeseries.csv") as f:
        return sum(1 for _ in f) - 1


def listing(out: Path) -> dict:
    return {p.name: p.stat().st_mtime_ns for p in out.iterdir()}


def test_second_run_into_a_busy_folder_is_refused_and_writes_nothing(fault_fmu, tmp_path):
    counter = fault_fmu("counter")
    long = system_file(counter, tmp_path, "long", 1e4)
    out = tmp_path / "out"
    a = eecosim("run", long, "--out", out)
    try:
        wait_for(out / "meta.json", a)
        wait_for(out / "timeseries.csv", a)       # A has made its files and is appending rows
        before = {k: v for k, v in listing(out).items() if k != "timeseries.csv"}  # A keeps appending rows
        b = eecosim("run", long, "--out", out)
        _, err = b.communicate(timeout=120)
        assert b.returncode == 1, err
        assert f"another process (pid {a.pid}) is writing to the results folder {out}" in err
        assert "refused, nothing written" in err
        after = {k: v for k, v in listing(out).items() if k != "timeseries.csv"}
        assert after == before                              # B created, replaced or removed nothing
        assert json.loads((out / "meta.json").read_text())["status"] == "running"
    finally:
        a.send_signal(signal.SIGINT)
        a.communicate(timeout=120)
    assert a.returncode == 130
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "interrupted" and meta["rows"] == csv_rows(out)   # A's results are whole


def test_the_lock_goes_with_a_sigkilled_holder(fault_fmu, tmp_path):
    counter = fault_fmu("counter")
    out = tmp_path / "out"
    systmp = tmp_path / "systmp"    # the killed run cannot remove its FMU's extraction folder: keep it here
    systmp.mkdir()
    a = eecosim("run", system_file(counter, tmp_path, "long", 1e4), "--out", out, env={**ENV, "TMPDIR": str(systmp)})
    wait_for(out / "meta.json", a)
    a.kill()
    a.communicate(timeout=60)
    b = eecosim("run", system_file(counter, tmp_path, "short", 0.5), "--out", out)
    _, err = b.communicate(timeout=120)
    assert b.returncode == 0, err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["system"] == "short" and meta["status"] == "complete" and meta["rows"] == csv_rows(out) == 501


def test_two_runs_started_together_never_mix_their_files(tmp_path):
    """``eecosim run fig5 --out X`` twice at once: one is refused (or, if the first was done already, both
    complete one after the other); the folder holds one whole run."""
    out = tmp_path / "fig5"
    procs = [eecosim("run", "fig5", "--out", out, "--json") for _ in range(2)]
    results = [(p, *p.communicate(timeout=300)) for p in procs]
    codes = sorted(p.returncode for p, _, _ in results)
    assert codes in ([0, 0], [0, 1]), [(p.returncode, e) for p, _, e in results]
    for p, _, err in results:
        if p.returncode == 1:
            assert f"is writing to the results folder {out}" in err and "refused" in err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "complete" and meta["rows"] == csv_rows(out)
    metrics = json.loads((out / "metrics.json").read_text())
    winner = next(json.loads(o) for p, o, _ in results if p.returncode == 0)
    from tests.approx import approx_record

    assert metrics == approx_record(winner)
    assert not [n for n in os.listdir(out) if n.endswith(".tmp") or n.startswith(".eecosim-write-test")]


def test_a_run_is_refused_while_a_sweep_holds_the_folder(tmp_path):
    """Runs and sweeps lock the same file: neither writes into a folder the other is writing."""
    from eecosim.engine.results import results_lock
    from eecosim.studies.errors import SweepError
    from eecosim.studies.runner import _lock

    out = tmp_path / "shared"
    out.mkdir()
    held = _lock(out)
    try:
        with pytest.raises(OutputError, match=rf"another process \(pid {os.getpid()}\) is writing to the results "
                                              rf"folder {out}"):
            with results_lock(out):
                pass
    finally:
        held.close()
    with results_lock(out):
        with results_lock(out):             # re-entrant in one process (eecosim run, then run_system)
            with pytest.raises(SweepError, match=f"another sweep is running in {out}"):
                _lock(out)


def _sha256(p: Path) -> str:
    return hashlib.sha256(p.read_bytes()).hexdigest()


def test_two_forced_builds_at_once_take_turns(tmp_path):
    """``eecosim build-fmus --out-dir X --force`` twice at once into one folder: both succeed, and afterwards every
    FMU -- each pythonfmu one and, where a C compiler is found, each native one for both FMI versions -- is there, a
    whole archive matching its manifest."""
    from eecosim.fmus import builtin
    from eecosim.fmus.native.build import BuildError, c_compiler
    from tests.fmus.test_builtin_kinds import MODELS

    out = tmp_path / "build"
    procs = [eecosim("build-fmus", "--out-dir", out, "--force") for _ in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    for p, (o, e) in zip(procs, results):
        assert p.returncode == 0, e
    assert {p.name for p in out.glob("*.fmu")} == {f"{m}.fmu" for m in MODELS + builtin.PYTHONFMU_ONLY}
    try:
        c_compiler()
        native = {f"{m}_native_fmi{v}.fmu" for m in MODELS for v in (2, 3)}
    except BuildError:
        native = set()
    assert {p.name for p in (out / "native").glob("*.fmu")} == native
    folders = [out] + ([out / "native"] if native else [])
    for folder in folders:
        manifest = json.loads((folder / "manifest.json").read_text())
        assert manifest["fmus"]
        for entry in manifest["fmus"].values():
            fmu = folder / entry["file"]
            assert _sha256(fmu) == entry["sha256"], fmu
            with zipfile.ZipFile(fmu) as zf:
                assert zf.testzip() is None
        assert not [n for n in os.listdir(folder) if n.endswith(".part")]
