"""Fault catalog #32 (hang), #33 (crash), #34 (memory hog) and Fatal in a sweep: the bad point fails alone, with
its category, and every other point completes with the right values (docs/faults.md §7, §8)."""

from __future__ import annotations

import os
import time

import pytest

from eecosim.studies.errors import SweepError
from eecosim.studies.task import Task
from eecosim.studies.store import read_records
from eecosim.studies.runner import run_sweep

from tests.dask_cluster import local_cluster

TASKS = "tests.faults.sweep_tasks"
MEMORY_MB = 1500  # a worker with fmpy, pandas and one pythonfmu FMU loaded peaks near 400 MB of address space


@pytest.fixture(scope="module")
def fmus(fault_fmu):
    return {name: str(fault_fmu(script)) for name, script in
            (("counter", "counter"), ("hang", "sweep_hang"), ("crash", "sweep_crash"), ("hog", "sweep_hog"))}


def fmu_task(fmus, **options):
    return Task(f"{TASKS}:fmu_task", {"fmus": fmus, **options})


def ok_points(*gains):
    return [{"fmu": "counter", "gain": g} for g in gains]


def check_ok(recs, gains):
    """The counter points: ok, y = gain * stop, attempted once."""
    for r, g in zip(recs, gains):
        assert r["status"] == "ok" and r["category"] is None, r["error"]
        assert r["metrics"] == {"y": pytest.approx(g * 1.0), "t_end": 1.0}
        assert r["attempts"] == 1


def test_hang_is_killed_at_the_timeout_with_the_last_time_reached(fmus, tmp_path):
    """#32: an FMU looping forever in do_step at t = 0.3 s; timeout 1.5 s (on an idle machine, five times the
    slowest good point, a worker's first at 0.3 s; in proportion to the load, measured in two processes like the
    sweep's two workers, on a busy one); the sweep completes."""
    from tests.timing import load_factor

    pts = ok_points(1.0, 2.0) + [{"fmu": "hang", "hang_at": 0.3}] + ok_points(3.0, 4.0)
    load = load_factor(0.2, processes=2)
    timeout = 1.5 * load
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=2, progress=False, timeout_s=timeout, retries=0)
    load = max(load, load_factor())
    bad = recs[2]
    assert bad["status"] == "failed" and bad["category"] == "timeout"
    assert bad["last_t"] == pytest.approx(0.3)  # the last communication point before the hang
    assert f"timeout: no result after {timeout:g} s" in bad["error"] and "t = 0.3 s" in bad["error"]
    # detected within 1.5 s of the deadline on an idle machine (the supervisor's polling), longer in proportion
    # to the load on a busy one (the supervisor waits for a core too)
    assert timeout <= bad["wall_s"] < timeout + 1.5 * load, (bad["wall_s"], timeout, load)
    check_ok(recs[:2] + recs[3:], [1.0, 2.0, 3.0, 4.0])
    assert bad["pid"] not in {r["pid"] for r in recs[3:]}  # the killed worker was replaced
    stored = read_records(tmp_path)
    assert len(stored) == 5 and {r["id"] for r in stored} == {r["id"] for r in recs}


@pytest.mark.parametrize("how,signame", [(0, "SIGABRT"), (1, "SIGSEGV")])
def test_crash_is_recorded_with_its_signal_and_neighbours_are_unaffected(fmus, tmp_path, how, signame):
    """#33: os.abort() / ctypes.string_at(0) inside do_step at t = 0.2 s; no BrokenProcessPool cascade."""
    pts = ok_points(1.0, 2.0, 3.0) + [{"fmu": "crash", "crash_at": 0.2, "how": how}] + ok_points(4.0, 5.0, 6.0)
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=2, progress=False, retries=0)
    bad = recs[3]
    assert bad["status"] == "failed" and bad["category"] == f"crash({signame})"
    assert bad["last_t"] == pytest.approx(0.2) and f"died by {signame}" in bad["error"]
    check_ok(recs[:3] + recs[4:], [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])


def test_infrastructure_failures_are_retried_once_model_errors_never(fmus, tmp_path):
    """A crash is retried on a fresh worker (default retries=1); a Fatal from the FMU is not."""
    pts = [{"fmu": "crash", "crash_at": 0.1, "how": 1}, {"fmu": "crash", "crash_at": 0.1, "how": 2}] \
        + ok_points(1.0)
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=2, progress=False)
    crash, fatal = recs[0], recs[1]
    assert crash["category"] == "crash(SIGSEGV)" and crash["attempts"] == 2
    assert len(crash["earlier_attempts"]) == 1 and crash["earlier_attempts"][0].startswith("crash(SIGSEGV)")
    assert fatal["category"] == "fatal" and fatal["attempts"] == 1 and "earlier_attempts" not in fatal
    assert "RuntimeError" in fatal["error"] and "fixture failure" in fatal["error"]
    check_ok(recs[2:], [1.0])


def test_fatal_retires_its_worker(fmus, tmp_path):
    """docs/faults.md §1: nothing more is called on an FMU that returned Fatal in that process; the worker exits and the
    next point runs in a new one."""
    pts = [{"fmu": "crash", "crash_at": 0.5, "how": 2}] + ok_points(1.0, 2.0)
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=1, progress=False)
    assert recs[0]["category"] == "fatal" and recs[0]["last_t"] == pytest.approx(0.5)
    assert "fmi2DoStep returned Fatal" in recs[0]["error"]
    check_ok(recs[1:], [1.0, 2.0])
    assert recs[1]["pid"] != recs[0]["pid"] and recs[2]["pid"] == recs[1]["pid"]


def test_an_fmu_ending_the_run_is_terminated_by_fmu_not_ok(fmus, tmp_path):
    """#20 in a sweep: do_step returning False at t = 0.4 s; the point is failed/terminated_by_fmu, not retried,
    its worker kept (no Fatal)."""
    pts = [{"fmu": "crash", "crash_at": 0.4, "how": 3}] + ok_points(1.0)
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=1, progress=False)
    bad = recs[0]
    assert bad["status"] == "failed" and bad["category"] == "terminated_by_fmu" and bad["attempts"] == 1
    assert bad["error"].startswith("TerminatedByFmu") and "0.4" in bad["error"]
    check_ok(recs[1:], [1.0])
    assert recs[1]["pid"] == bad["pid"]


def test_memory_hog_in_an_fmu_is_oom_and_the_parent_survives(fmus, tmp_path):
    """#34: unbounded allocation in do_step under RLIMIT_AS -> oom (pythonfmu reports the MemoryError as Fatal
    'unknown error'; the worker's peak address space at the limit makes it oom); the worker is retired."""
    pts = ok_points(1.0) + [{"fmu": "hog", "hog_at": 0.1}] + ok_points(2.0, 3.0)
    recs = run_sweep(pts, fmu_task(fmus), tmp_path, workers=2, progress=False, memory_limit_mb=MEMORY_MB,
                     retries=0)
    bad = recs[1]
    assert bad["status"] == "failed" and bad["category"] == "oom", bad["error"]
    assert f"of the {MEMORY_MB} MB memory limit" in bad["error"]
    check_ok([recs[0]] + recs[2:], [1.0, 2.0, 3.0])


def test_memory_error_in_the_task_is_oom_and_other_points_fit(tmp_path):
    pts = [{"mb": 8.0}, {"mb": 50_000.0}, {"mb": 16.0}]
    recs = run_sweep(pts, f"{TASKS}:memory_task", tmp_path, workers=1, progress=False, memory_limit_mb=MEMORY_MB,
                     retries=0)
    assert [r["category"] for r in recs] == [None, "oom", None]
    assert recs[1]["error"].startswith("MemoryError")
    assert [r["metrics"]["y"] for r in (recs[0], recs[2])] == [8.0, 16.0]
    assert recs[2]["pid"] != recs[1]["pid"]  # retired after oom


def test_a_worker_that_exits_or_is_killed_fails_only_its_point(tmp_path):
    pts = [{"x": 1.0}, {"x": 2.0, "code": 3}, {"x": 3.0, "code": -9}, {"x": 4.0}]
    recs = run_sweep(pts, f"{TASKS}:exit_task", tmp_path, workers=2, progress=False, retries=0)
    assert [r["category"] for r in recs] == [None, "crash(exit 3)", "crash(SIGKILL)", None]
    assert [r["metrics"]["y"] for r in (recs[0], recs[3])] == [1.0, 4.0]


def test_isolation_options_are_checked(tmp_path):
    for kw, frag in (({"timeout_s": 0}, "timeout_s must be a finite number > 0"),
                     ({"memory_limit_mb": float("nan")}, "memory_limit_mb must be a finite number > 0"),
                     ({"retries": -1}, "retries must be a whole number >= 0"),
                     ({"timeout_s": 5, "scheduler": "tcp://127.0.0.1:9"}, "enforced by the local worker pool")):
        with pytest.raises(SweepError, match=frag):
            run_sweep([{"x": 1.0}], f"{TASKS}:sleep_task", tmp_path / "never", progress=False, **kw)
    assert not (tmp_path / "never").exists()


def test_dask_worker_death_is_a_failed_record_of_that_point_only(tmp_path):
    """Dask blames every task on a dying worker; with its own retries off (allowed-failures 0) the sweep's one
    retry, run alone, clears the neighbours and only the culprit fails."""
    import dask
    # distributed's defaults join dask's config when it is first imported: before dask.config.set, which on exit
    # restores the config it found
    import distributed  # noqa: F401

    pts = [{"x": 1.0}, {"x": 2.0}, {"x": 3.0, "code": -11}, {"x": 4.0}, {"x": 5.0}]
    # the worker restarted after the crash takes the temporary folder from the config, not from local_directory
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "temporary-directory": str(tmp_path / "dask-scratch")}):
        with local_cluster(tmp_path) as cluster:
            recs = run_sweep(pts, f"{TASKS}:exit_task", tmp_path, scheduler=cluster.scheduler_address,
                             progress=False)
    bad = recs[2]
    assert bad["status"] == "failed" and bad["category"] == "crash(worker lost)", bad
    assert "KilledWorker" in bad["error"] and bad["attempts"] == 2  # resubmitted once, alone
    assert [r["status"] for r in recs[:2] + recs[3:]] == ["ok"] * 4
    assert [r["metrics"]["y"] for r in recs[:2] + recs[3:]] == [1.0, 2.0, 4.0, 5.0]
    assert os.getpid() not in {r["pid"] for r in recs if r["pid"]}


def test_failure_categories_of_task_exceptions():
    from eecosim.engine import errors as E
    import eecosim.paper.tasks  # noqa: F401  (registers the paper's ParameterError as a bad point)
    from eecosim.studies.task import failure_category
    from eecosim.models.params import ParameterError

    cases = [(E.NonFiniteValue("nan"), "non_finite"), (E.FmuStepError("x"), "model_error"),
             (E.FmuFatalError("x"), "fatal"), (E.FmuFatalError("x", log_tail=["MemoryError()"]), "oom"),
             (E.ConfigError("x"), "config_error"), (SweepError("x"), "config_error"),
             (ParameterError("m_t must be > 0"), "config_error"), (E.FmuLoadError("x"), "load_error"),
             (E.TerminatedByFmu("x"), "terminated_by_fmu"), (MemoryError(), "oom"),
             (E.OutputError("disk full"), "output_error"),
             (RuntimeError("x"), "model_error"), (ValueError("x"), "model_error")]
    assert [failure_category(e) for e, _ in cases] == [c for _, c in cases]


def test_fatal_restarts_its_dask_worker(fmus, tmp_path):
    """On Dask too: the worker process that saw a Fatal is restarted; the next point runs in a new process."""
    pts = [{"fmu": "crash", "crash_at": 0.5, "how": 2}] + ok_points(1.0, 2.0)
    with local_cluster(tmp_path, n_workers=1) as cluster:
        recs = run_sweep(pts, fmu_task(fmus), tmp_path, scheduler=cluster.scheduler_address, progress=False)
    assert recs[0]["category"] == "fatal"
    check_ok(recs[1:], [1.0, 2.0])
    assert recs[0]["pid"] not in {recs[1]["pid"], recs[2]["pid"]}


# ---------------------------------------------------------------- a failure with a point sent ahead (prefetch)
def prefetch_run(tmp_path, fault, **options):
    """One worker, points x = 0..5, x = 2 failing by ``fault`` (sweep_tasks.fault_task). The worker's first point
    (x = 0) is never followed by one sent ahead; as its record arrives the worker is handed x = 1 and sent x = 2
    ahead, and the parent, storing x = 0, waits until x = 2 has started and reported its progress; then it
    receives x = 1's record and sends x = 3 ahead (which must not clear x = 2's progress), stores x = 1, and only
    then (the file ``go``) x = 2 fails: x = 3 waits in the pipe of the worker that fails. The threshold is far
    above any point's time, so that what is sent ahead does not depend on the load. Returns the records by x, the
    pool's stats and the attempts each x was run (its flag files)."""
    from eecosim.studies.pool import WorkerPool

    flags = tmp_path / "flags"
    flags.mkdir()
    task = Task(f"{TASKS}:fault_task", {"flag_dir": str(flags)})
    pts = [{"x": float(i), **({"fault": fault} if i == 2 else {})} for i in range(6)]
    recs = {}

    def on_record(rec):
        assert rec["point"]["x"] not in recs, "a point recorded twice"
        recs[rec["point"]["x"]] = rec
        if rec["point"]["x"] == 0.0:
            deadline = time.monotonic() + 120
            while not (flags / "2.0.1").exists() and time.monotonic() < deadline:
                time.sleep(0.005)
        if rec["point"]["x"] == 1.0:
            (flags / "go").touch()

    pool = WorkerPool(1, work_dir=tmp_path / "work", prefetch_below_s=1e6, **options)
    pool.run([(task, p, i) for i, p in enumerate(pts)], on_record)
    runs = {}
    for f in flags.iterdir():
        if f.name != "go":
            x, _, n = f.name.rpartition(".")
            runs.setdefault(float(x), []).append(int(n))
    return recs, pool.stats, {x: sorted(n) for x, n in runs.items()}


def check_point_sent_ahead_redone_once(recs, stats, runs, failed_runs):
    """x = 3 (sent ahead to the failing worker) put back unstarted and run once, later, on another worker; the
    other points ok once. Sent ahead: x = 2, x = 3, and x = 5 on the worker after."""
    bad = recs[2.0]
    assert bad["status"] == "failed" and bad["last_t"] == 0.25   # the failed point's progress, not cleared
    assert sorted(recs) == [float(i) for i in range(6)]
    assert stats["prefetched"] == 3 and stats["prefetch_returned"] == 1
    assert runs == {0.0: [1], 1.0: [1], 2.0: list(range(1, failed_runs + 1)), 3.0: [1], 4.0: [1], 5.0: [1]}
    for x in (0.0, 1.0, 3.0, 4.0, 5.0):
        r = recs[x]
        assert r["status"] == "ok" and r["metrics"] == {"y": 2 * x} and r["attempts"] == 1, r
        assert "earlier_attempts" not in r
    assert recs[3.0]["pid"] != bad["pid"] and recs[1.0]["pid"] == recs[0.0]["pid"]


def test_a_crash_with_a_point_sent_ahead_puts_that_point_back_unstarted(tmp_path):
    recs, stats, runs = prefetch_run(tmp_path, "abort")
    bad = recs[2.0]
    assert bad["category"] == "crash(SIGABRT)" and bad["attempts"] == 2 and "died by SIGABRT" in bad["error"]
    assert len(bad["earlier_attempts"]) == 1 and bad["earlier_attempts"][0].startswith("crash(SIGABRT)")
    assert stats["died"] == 2 and stats["retried"] == 1
    check_point_sent_ahead_redone_once(recs, stats, runs, failed_runs=2)


def test_a_timeout_with_a_point_sent_ahead_puts_that_point_back_unstarted(tmp_path):
    """The point that times out was itself sent ahead: its clock started as the previous record arrived. The
    timeout, 1 s on an idle machine (the good points take milliseconds), follows the load."""
    from tests.timing import load_factor

    timeout = 1.0 * load_factor(0.2, processes=2)
    recs, stats, runs = prefetch_run(tmp_path, "hang", timeout_s=timeout, retries=0)
    bad = recs[2.0]
    assert bad["category"] == "timeout" and bad["attempts"] == 1
    assert f"no result after {timeout:g} s" in bad["error"] and "t = 0.25 s" in bad["error"]
    assert stats["killed_timeout"] == 1 and stats["died"] == 0
    check_point_sent_ahead_redone_once(recs, stats, runs, failed_runs=1)


def test_a_retiring_worker_with_a_point_sent_ahead_puts_that_point_back_unstarted(tmp_path):
    recs, stats, runs = prefetch_run(tmp_path, "fatal")
    bad = recs[2.0]
    assert bad["category"] == "fatal" and bad["attempts"] == 1 and "fixture Fatal" in bad["error"]
    assert stats["retired"] == 1 and stats["died"] == 0
    check_point_sent_ahead_redone_once(recs, stats, runs, failed_runs=1)


def test_long_points_are_never_sent_ahead(tmp_path):
    """Points of 80 ms (a sleep: never shorter under load) are above the 50 ms threshold: each worker is handed its
    next point only when it is idle."""
    from eecosim.studies.pool import PREFETCH_BELOW_S, WorkerPool

    assert PREFETCH_BELOW_S < 0.08
    task = Task(f"{TASKS}:sleep_task", {"delay": 0.08})
    recs = []
    pool = WorkerPool(2, work_dir=tmp_path / "work")
    pool.run([(task, {"x": float(i)}, i) for i in range(8)], recs.append)
    assert sorted(r["metrics"]["y"] for r in recs) == [2.0 * i for i in range(8)]
    assert all(r["status"] == "ok" and r["attempts"] == 1 for r in recs)
    assert pool.stats["prefetched"] == 0


# ---------------------------------------------------------------- a record the parent reads after the death
def test_a_record_sent_as_the_worker_exits_is_its_result_not_a_crash(tmp_path, monkeypatch):
    """The parent sees the retired worker dead before it has read the record it sent: the point is its record
    (fatal, one attempt), not ``crash(exit 0)`` retried on a fresh worker."""
    from eecosim.studies import pool as pool_module

    class LateReader(pool_module._Worker):
        """The parent's race, forced: its first look at the pipe while the worker evaluates the faulty point finds
        it empty, and in that instant the worker sends its record and exits (a retiring worker does, after an FMU
        Fatal): the look returns only once the worker is dead."""
        missed = False

        def readable(self):
            if not self.missed and self.job is not None and self.job[1].get("fault"):
                self.proc.join(120)
                self.missed = True
                return False
            return super().readable()

    monkeypatch.setattr(pool_module, "_Worker", LateReader)
    flags = tmp_path / "flags"
    flags.mkdir()
    (flags / "go").touch()
    task = Task(f"{TASKS}:fault_task", {"flag_dir": str(flags)})
    recs = []
    pool = pool_module.WorkerPool(1, work_dir=tmp_path / "work", prefetch_below_s=0)
    pool.run([(task, {"x": 0.0, "fault": "fatal"}, 0), (task, {"x": 1.0}, 1)], recs.append)
    bad, good = sorted(recs, key=lambda r: r["index"])
    assert bad["category"] == "fatal" and "fixture Fatal" in bad["error"], bad
    assert bad["attempts"] == 1 and "earlier_attempts" not in bad
    assert good["status"] == "ok" and good["metrics"] == {"y": 2.0} and good["pid"] != bad["pid"]
    assert pool.stats["retired"] == 1 and pool.stats["died"] == 0 and pool.stats["retried"] == 0
    assert sorted(f.name for f in flags.iterdir()) == ["0.0.1", "1.0.1", "go"]
