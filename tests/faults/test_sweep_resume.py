"""Fault catalog #35: ``kill -9`` of the sweep parent alone, mid-sweep, then a restart: finished points skipped,
the interrupted ones redone, no duplicate, no corrupt record, and the orphaned workers gone (one of them stuck in
a long point, so only PR_SET_PDEATHSIG can end it)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from eecosim.studies.store import POINTS_FILE, read_records
from eecosim.studies.task import Task, point_id

ROOT = Path(__file__).resolve().parents[2]
TASK = "tests.faults.sweep_tasks:sleep_task"
POINTS = [{"x": 0.0, "delay": 600.0}] + [{"x": float(i)} for i in range(1, 12)]
DRIVER = """
import json, sys
from eecosim.studies.runner import run_sweep
if __name__ == "__main__":
    recs = run_sweep(json.loads(sys.argv[2]), "{task}", sys.argv[1], workers=2, progress=False,
                     timeout_s=float(sys.argv[3]), retries=0)
    print(json.dumps([r["status"] for r in recs]))
""".format(task=TASK)


def children(pid: int) -> set[int]:
    out = set()
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            out |= {int(c) for c in Path(f"/proc/{pid}/task/{tid}/children").read_text().split()}
        except OSError:
            pass
    return out


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")  # a zombie has exited; nobody may be reaping orphans here


def driver(out, timeout_s):
    return [sys.executable, "-c", DRIVER, str(out), json.dumps(POINTS), str(timeout_s)]


def test_parent_killed_mid_sweep_resumes_without_duplicates_and_orphans_exit(tmp_path):
    from tests.timing import load_factor

    out = tmp_path / "sweep"
    # what a process killed -9 cannot remove (multiprocessing's folder) goes here, a folder short enough for the
    # forkserver's socket (a deep TMPDIR makes the pool spawn its workers instead: start_method)
    kill_tmp = tempfile.mkdtemp(prefix="k-")
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "TMPDIR": kill_tmp}
    proc = subprocess.Popen(driver(out, 1000.0), cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    path = out / POINTS_FILE
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if path.exists() and len(path.read_bytes().splitlines()) >= 3:
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read()}"
        workers = children(proc.pid) - {proc.pid}
        workers = {w for w in workers if "eecosim" in Path(f"/proc/{w}/cmdline").read_text() or
                   "multiprocessing" in Path(f"/proc/{w}/cmdline").read_text()}
        assert len(workers) >= 2, workers  # two pool workers (plus, perhaps, the resource tracker)
        os.kill(proc.pid, signal.SIGKILL)  # the parent only, not its process group
        proc.wait(timeout=30)
        t_kill = time.monotonic()
        while time.monotonic() - t_kill < 60 and any(alive(w) for w in workers):
            time.sleep(0.05)
        assert not any(alive(w) for w in workers), "orphaned workers still running after the parent's kill -9"
        orphan_exit_s = time.monotonic() - t_kill
        load = load_factor()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        proc.stderr.close()
        shutil.rmtree(kill_tmp, ignore_errors=True)
    # within 5 s on an idle machine (the workers' check of their parent), longer in proportion to the load
    assert orphan_exit_s < 5 * load, (orphan_exit_s, load)
    before = read_records(out)
    assert 3 <= len(before) < len(POINTS) - 1, "the kill came too late to test resuming"
    assert all(r["status"] == "ok" for r in before)
    done_before = {r["id"] for r in before}

    r = subprocess.run(driver(out, 2.0), cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = path.read_bytes().splitlines()
    after = [json.loads(x) for x in lines]  # 0 corrupt records: every line parses
    ids = [rec["id"] for rec in after]
    task = Task(TASK)
    assert len(ids) == len(set(ids)) == len(POINTS)  # 0 duplicates
    assert set(ids) == {point_id(task, p) for p in POINTS}  # 0 lost
    assert after[:len(before)] == before  # finished points skipped, kept as they were
    redone = after[len(before):]
    assert all(rec["id"] not in done_before for rec in redone)
    by_x = {rec["point"]["x"]: rec for rec in after}
    assert by_x[0.0]["category"] == "timeout"  # the stuck point, redone under a 2 s timeout on restart
    assert all(by_x[p["x"]]["metrics"] == {"y": 2 * p["x"]} for p in POINTS[1:])
