"""A sweep that loses workers (issue 17 item 2): SIGKILL a worker mid-point several times in one sweep, on the
local pool and on a Dask LocalCluster. The promise: no point lost, none recorded twice, and the sweep (resumed
where a point used up its retries) equals an undisturbed one point by point.

The task (tests/faults/sweep_tasks.py:pid_task) writes ``<flag_dir>/<x>.<attempt>`` with its worker's pid as it
starts; a killer thread in the test SIGKILLs the pids of chosen (point, attempt) pairs while the point runs.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

from eecosim.studies.runner import run_sweep
from eecosim.studies.store import read_records
from eecosim.studies.task import Task

from tests.dask_cluster import local_cluster

TASKS = "tests.faults.sweep_tasks"
POINTS = [{"x": float(i)} for i in range(1, 11)]


class Killer(threading.Thread):
    """SIGKILLs the worker of every (x, attempt) in ``targets`` once its flag file appears, mid-point: while the
    killer runs (the file HOLD in ``flag_dir``) each task waits after its work for its release (pid_task), which
    the killer gives every other (x, attempt). No sleep decides whether the kill comes in time."""

    def __init__(self, flag_dir: Path, targets: set[tuple[float, int]]):
        super().__init__(daemon=True)
        self.flag_dir, self.targets, self.killed, self.stop = flag_dir, set(targets), [], threading.Event()
        (flag_dir / "HOLD").write_text("")

    def run(self):
        done = set()
        try:
            while not self.stop.is_set():
                for f in self.flag_dir.iterdir():
                    if f.name in done or f.name == "HOLD" or f.name.endswith(".go"):
                        continue
                    x, _, n = f.name.rpartition(".")
                    try:
                        pid = int(f.read_text().strip())
                    except (OSError, ValueError):
                        continue                    # not written yet
                    done.add(f.name)
                    if (float(x), int(n)) not in self.targets:
                        (self.flag_dir / f"{f.name}.go").write_text("")
                        continue
                    try:
                        os.kill(pid, signal.SIGKILL)    # the task has announced itself and waits: mid-point
                        self.killed.append((float(x), int(n), pid))
                    except ProcessLookupError:
                        pass
                    self.targets.discard((float(x), int(n)))
                time.sleep(0.01)
        finally:
            (self.flag_dir / "HOLD").unlink(missing_ok=True)


def task(flag_dir: Path, delay: float = 0.02) -> Task:
    """The points: a worker is killed while its task waits for its release (Killer), so a point need not last
    long to be killed mid-point; ``delay`` [s] keeps points in flight where a test needs that."""
    return Task(f"{TASKS}:pid_task", {"flag_dir": str(flag_dir), "delay": delay})


def undisturbed(tmp_path: Path) -> list[dict]:
    flags = tmp_path / "flags_ref"
    flags.mkdir()
    return run_sweep(POINTS, task(flags), tmp_path / "ref", workers=2, progress=False)


def same_points(recs: list[dict], ref: list[dict], out: Path) -> None:
    """Every point once, ok, equal to the undisturbed sweep's, in memory and on disk (point ids include the
    task options, here the flag folder, so the points are matched by their parameters)."""
    stored = read_records(out)
    ids = [r["id"] for r in stored]
    assert len(ids) == len(set(ids)), "a point recorded twice"
    assert set(ids) == {r["id"] for r in recs} and len(ids) == len(POINTS), "a point lost"
    ok = {r["point"]["x"]: r for r in stored if r["status"] == "ok"}
    assert sorted(ok) == [p["x"] for p in POINTS], "a point not ok"
    assert [r["point"] for r in recs] == [r["point"] for r in ref] == POINTS
    assert [r["metrics"] for r in recs] == [r["metrics"] for r in ref]          # bit for bit, through JSON
    assert [ok[r["point"]["x"]]["metrics"] for r in ref] == [r["metrics"] for r in ref]


def test_pool_survives_several_sigkilled_workers(tmp_path):
    """Three points lose their worker once each (retried on a fresh one: ok, attempts 2); one loses it twice
    (its one retry used up: crash(SIGKILL)), and resuming with retry_failed fills it in."""
    ref = undisturbed(tmp_path)
    flags = tmp_path / "flags"
    flags.mkdir()
    killer = Killer(flags, {(2.0, 1), (5.0, 1), (8.0, 1), (9.0, 1), (9.0, 2)})
    killer.start()
    try:
        recs = run_sweep(POINTS, task(flags), tmp_path / "out", workers=2, progress=False)
    finally:
        killer.stop.set()
        killer.join()
    assert len(killer.killed) == 5, killer.killed
    by_x = {r["point"]["x"]: r for r in recs}
    for x in (2.0, 5.0, 8.0):
        assert by_x[x]["status"] == "ok" and by_x[x]["attempts"] == 2
        assert "crash(SIGKILL)" in by_x[x]["earlier_attempts"][0]
    assert by_x[9.0]["status"] == "failed" and by_x[9.0]["category"] == "crash(SIGKILL)"
    assert all(r["status"] == "ok" and r["attempts"] == 1 for x, r in by_x.items() if x not in (2.0, 5.0, 8.0, 9.0))
    resumed = run_sweep(POINTS, task(flags), tmp_path / "out", workers=2, progress=False, retry_failed=True)
    assert sorted(p.name for p in flags.iterdir() if p.name.startswith("9.0.")) == ["9.0.1", "9.0.2", "9.0.3"]
    assert not [p for p in flags.iterdir() if p.name.endswith(".2") and not p.name.startswith(("2.0", "5.0", "8.0", "9.0"))]
    same_points(resumed, ref, tmp_path / "out")


def test_dask_survives_several_sigkilled_workers(tmp_path):
    """A LocalCluster of two worker processes (restarted by their nannies): three workers SIGKILLed mid-point;
    Dask reschedules (or the sweep retries) the points; whatever failed is filled in by resuming."""
    ref = undisturbed(tmp_path)
    flags = tmp_path / "flags"
    flags.mkdir()
    killer = Killer(flags, {(3.0, 1), (6.0, 1), (9.0, 1)})
    with local_cluster(tmp_path) as cluster:
        killer.start()
        try:
            recs = run_sweep(POINTS, task(flags), tmp_path / "out", scheduler=cluster.scheduler_address,
                             progress=False)
        finally:
            killer.stop.set()
            killer.join()
        assert len(killer.killed) == 3, killer.killed
        failed = [r for r in recs if r["status"] != "ok"]
        assert all(r["category"] == "crash(worker lost)" for r in failed), failed
        resumed = run_sweep(POINTS, task(flags), tmp_path / "out", scheduler=cluster.scheduler_address,
                            progress=False, retry_failed=True)
    for x in (3.0, 6.0, 9.0):                      # each killed point ran again
        assert (flags / f"{x}.2").exists()
    same_points(resumed, ref, tmp_path / "out")


def test_dask_scheduler_stopped_mid_sweep_then_a_new_one_resumes(tmp_path):
    """The scheduler goes away after three points: the sweep stops with a SweepError saying how many points were
    not finished (none of them recorded as failed); a plain rerun on a new scheduler evaluates just those."""
    from eecosim.studies.errors import SweepError
    from eecosim.studies.store import POINTS_FILE

    ref = undisturbed(tmp_path)
    flags = tmp_path / "flags"
    flags.mkdir()
    out = tmp_path / "out"
    cluster = local_cluster(tmp_path)

    def stop_after_three():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            try:
                if len((out / POINTS_FILE).read_text().splitlines()) >= 3:
                    break
            except OSError:
                pass
            time.sleep(0.02)
        cluster.close()

    stopper = threading.Thread(target=stop_after_three, daemon=True)
    stopper.start()
    try:
        with pytest.raises(SweepError, match=r"lost the connection to the Dask scheduler .*: \d+ point\(s\) not "
                                             r"finished and not recorded"):
            # points of 0.4 s: the scheduler closes (after three records) while seven are still to come
            run_sweep(POINTS, task(flags, delay=0.4), out, scheduler=cluster.scheduler_address, progress=False)
    finally:
        stopper.join()
        cluster.close()
    first = read_records(out)
    assert 3 <= len(first) < len(POINTS) and all(r["status"] == "ok" for r in first)
    with local_cluster(tmp_path) as second:
        resumed = run_sweep(POINTS, task(flags, delay=0.4), out, scheduler=second.scheduler_address, progress=False)
    done_first = {r["point"]["x"] for r in first}
    assert not [p for p in flags.iterdir() if float(p.name.rsplit(".", 1)[0]) in done_first
                and p.name.endswith(".2")]           # the stored points were not run again
    same_points(resumed, ref, out)
