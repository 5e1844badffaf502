"""Sweep preflight and storage faults: #37 (results folder unwritable -> refused before any point runs; ENOSPC
while appending a record -> a clear error naming the file, earlier records intact, resumable) and broken FMUs
caught once, before the sweep starts (docs/faults.md §7.6)."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import zipfile
from contextlib import contextmanager
from pathlib import Path

import pytest

import eecosim.studies.store as store
from eecosim.paper.tasks import plan_sweep
from eecosim.engine.errors import OutputError
from eecosim.studies.store import POINTS_FILE, read_records
from eecosim.studies.errors import SweepError, SweepStorageError
from eecosim.studies.task import Task
from eecosim.studies.runner import run_sweep

ROOT = Path(__file__).resolve().parents[2]
SLEEP = "tests.faults.sweep_tasks:sleep_task"


@contextmanager
def unwritable(folder: Path):
    """``folder`` made unwritable: chmod for a normal user, the immutable attribute for root."""
    folder.mkdir(parents=True, exist_ok=True)
    os.chmod(folder, 0o555)
    immutable = False
    try:
        probe = folder / ".probe"
        try:
            probe.write_text("")
            probe.unlink()
            writable = True
        except OSError:
            writable = False
        if writable:  # root ignores the mode bits
            r = subprocess.run(["chattr", "+i", str(folder)], capture_output=True)
            if r.returncode != 0:
                pytest.skip(f"cannot make {folder} unwritable here (root, and chattr +i failed)")
            immutable = True
        yield folder
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(folder)], check=True)
        os.chmod(folder, 0o755)


def test_unwritable_results_folder_is_refused_before_any_point_runs(tmp_path):
    flags = tmp_path / "flags"
    flags.mkdir()
    task = Task(SLEEP, {"delay": 0.0, "flag_dir": str(flags)})
    with unwritable(tmp_path / "out") as out:
        with pytest.raises(SweepError) as e:
            run_sweep([{"x": 1.0}, {"x": 2.0}], task, out, workers=1, progress=False)
        assert f"the sweep results folder {out} is not writable" in str(e.value)
        assert "no point was run" in str(e.value)
        with pytest.raises(SweepError, match=f"cannot create the sweep results folder {out / 'sub'}"):
            run_sweep([{"x": 1.0}], task, out / "sub", workers=1, progress=False)
        assert sorted(os.listdir(out)) == []
    assert list(flags.iterdir()) == []  # the task never ran


def test_cli_unwritable_folder_is_one_line_with_status_2(tmp_path):
    with unwritable(tmp_path / "out") as out:
        r = subprocess.run([sys.executable, "-m", "eecosim.cli", "sweep", "fig5", "--grid", "m_t=0.5",
                            "--reference", "--out", str(out)], cwd=ROOT, capture_output=True, text=True,
                           timeout=120)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert f"the sweep results folder {out} is not writable" in r.stderr and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_enospc_while_appending_names_the_file_and_keeps_earlier_records(tmp_path, monkeypatch):
    task = Task(SLEEP, {"delay": 0.0})
    pts = [{"x": float(i)} for i in range(6)]
    calls = []
    real = store._Store._write

    def full_disk(fd, data):
        calls.append(len(data))
        if len(calls) == 3:  # the third record: half of it lands, then the disk is full
            os.write(fd, bytes(data[:len(data) // 2]))
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(store._Store, "_write", staticmethod(full_disk))
    with pytest.raises(SweepStorageError) as e:
        run_sweep(pts, task, tmp_path, workers=1, progress=False)
    msg = str(e.value)
    assert e.value.errno == errno.ENOSPC and isinstance(e.value, OSError) and isinstance(e.value, OutputError)
    assert f"to {tmp_path / POINTS_FILE}: [Errno 28] No space left on device" in msg
    assert "the 2 record(s) stored by this run before it are intact" in msg
    lines = (tmp_path / POINTS_FILE).read_bytes().split(b"\n")
    assert lines[-1] == b"" and len(lines) == 3  # two whole records, the torn third one cut back off
    stored = [json.loads(x) for x in lines[:-1]]
    assert [r["metrics"]["y"] for r in stored] == [0.0, 2.0]
    import multiprocessing

    assert multiprocessing.active_children() == []  # the workers were stopped

    monkeypatch.setattr(store._Store, "_write", staticmethod(real))  # space freed: the sweep resumes
    recs = run_sweep(pts, task, tmp_path, workers=1, progress=False)
    assert [r["metrics"]["y"] for r in recs] == [2.0 * i for i in range(6)]
    assert read_records(tmp_path)[:2] == stored


def test_records_are_synced_together_and_a_failed_sync_cuts_them_off(tmp_path, monkeypatch):
    """Records arriving within SYNC_EVERY_S of the last fsync share the next one (here: the one at the end); an
    fsync that fails (EIO) cuts points.jsonl back to what was synced, says how many records that removed, and
    the sweep resumes from there."""
    task = Task(SLEEP, {"delay": 0.0})
    pts = [{"x": float(i)} for i in range(6)]
    syncs = []

    def failing(fd):
        syncs.append(fd)
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(store, "SYNC_EVERY_S", 1e9)
    monkeypatch.setattr(store._Store, "_fsync", staticmethod(failing))
    with pytest.raises(SweepStorageError) as e:
        run_sweep(pts, task, tmp_path, workers=1, progress=False)
    assert len(syncs) == 1 and e.value.errno == errno.EIO
    assert f"cannot sync 6 record(s) to {tmp_path / POINTS_FILE}: [Errno 5]" in str(e.value)
    assert "the 0 record(s) stored by this run before it are intact" in str(e.value)
    assert (tmp_path / POINTS_FILE).read_bytes() == b""
    monkeypatch.setattr(store._Store, "_fsync", staticmethod(lambda fd: syncs.append(fd)))
    recs = run_sweep(pts, task, tmp_path, workers=1, progress=False)
    assert [r["metrics"]["y"] for r in recs] == [2.0 * i for i in range(6)] and len(syncs) == 2
    monkeypatch.setattr(store, "SYNC_EVERY_S", 0.0)   # every record its own fsync
    recs = run_sweep([{"x": 10.0 + i} for i in range(3)], task, tmp_path / "b", workers=1, progress=False)
    assert len(syncs) == 5 and len(read_records(tmp_path / "b")) == 3


# ---------------------------------------------------------------- broken FMUs, caught at preflight
@pytest.fixture(scope="module")
def counter(fault_fmu):
    return str(fault_fmu("counter"))


def _without_binaries(src: str, dst: Path) -> Path:
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if not info.filename.startswith("binaries/"):
                zout.writestr(info, zin.read(info))
    return dst


def test_broken_fmu_fails_the_sweep_before_any_point_runs(tmp_path, counter):
    not_zip = tmp_path / "robot.fmu"
    not_zip.write_text("this is not an FMU\n")
    no_binary = _without_binaries(counter, tmp_path / "nobin.fmu")
    for name, path, frag in (("not_zip", not_zip, "not a valid FMU archive"),
                             ("no_binary", no_binary, "no binaries/linux64/Counter.so")):
        task = Task("tests.faults.sweep_tasks:fmu_task", {"fmus": {"ok": counter, name: str(path)}})
        out = tmp_path / f"out-{name}"
        with pytest.raises(Exception) as e:
            run_sweep([{"fmu": "ok", "gain": 1.0}, {"fmu": name, "gain": 2.0}], task, out, workers=1,
                      progress=False)
        assert str(path) in str(e.value) and frag in str(e.value), str(e.value)
        assert not (out / POINTS_FILE).exists()  # nothing ran, not even the good point


def test_cosim_preflight_names_the_component_of_a_broken_fmu(tmp_path, counter):
    bad = tmp_path / "Broken.fmu"
    bad.write_bytes(b"PK\x03\x04 truncated")
    system = tmp_path / "two.toml"
    system.write_text(f"""
[system]
name = "two"
step = 0.01
stop_time = 0.1

[components.a]
fmu = "{counter}"

[components.b]
fmu = "Broken.fmu"
""")
    task, pts, meta, _ = plan_sweep(str(system), ["a.gain=1,2"])
    with pytest.raises(SweepError) as e:
        run_sweep(pts, task, tmp_path / "out", workers=1, progress=False, meta=meta)
    msg = str(e.value)
    assert "sweep preflight of system" in msg and "no point was run" in msg
    assert "component b: FmuLoadError" in msg and str(bad) in msg
    assert not (tmp_path / "out" / POINTS_FILE).exists()
