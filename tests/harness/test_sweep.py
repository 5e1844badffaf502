"""The sweep engine: grids, storage and resume, failing points, process pool versus Dask, the CLI."""

import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from eecosim.paper.metrics import METRIC_KEYS
from eecosim.studies.store import POINTS_FILE, SWEEP_FILE, load_results, read_records
from eecosim.studies.progress import ProgressBar
from eecosim.studies.errors import SweepError
from eecosim.studies.task import Task, point_id
from eecosim.studies.grid import grid_points, parse_grid, parse_grid_item
from eecosim.paper.tasks import plan_sweep
from eecosim.studies.runner import run_sweep

from tests.dask_cluster import local_cluster


# ---------------------------------------------------------------- cheap module-level tasks (picklable by name)
def square_task(point, scale=1.0, fail_flag=None):
    """y = scale * x^2; refuses x < 0, and fails while the file ``fail_flag`` exists."""
    x = point["x"]
    if x < 0:
        raise ValueError(f"x must be >= 0, got {x}")
    if fail_flag and os.path.exists(fail_flag):
        raise RuntimeError("flag file present")
    return {"y": scale * x * x, "pid_parity": None}


def environment_task(point):
    """The worker's view of the parent: environment variables and the working folder."""
    return {"mark": os.environ.get("EECOSIM_TEST_MARK"), "cwd": os.getcwd(), "tmp": os.environ.get("TMPDIR")}


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "eecosim.cli", *args], capture_output=True, text=True,
                          timeout=300, **kw)


# ---------------------------------------------------------------- grid parsing
def test_range_is_an_inclusive_linspace_and_lists_keep_their_order():
    assert parse_grid_item("V_c=0.05:0.3:11") == ("V_c", [0.05, 0.075, 0.1, 0.125, 0.15, 0.175, 0.2, 0.225, 0.25,
                                                          0.275, 0.3])
    assert parse_grid_item("m_t=0.25,0.5,0.75,1") == ("m_t", [0.25, 0.5, 0.75, 1.0])
    assert parse_grid_item(" DT = 0.02 ") == ("DT", [0.02])
    assert parse_grid_item("k_c=1e7:1e8:2") == ("k_c", [1e7, 1e8])
    assert parse_grid_item("x=2:2:1") == ("x", [2.0])
    grid = parse_grid(["V_c=0.05:0.3:11", "m_t=0.25,0.5,0.75,1"])
    pts = grid_points(grid)
    assert len(pts) == 44 and list(grid) == ["V_c", "m_t"]
    assert pts[0] == {"V_c": 0.05, "m_t": 0.25} and pts[1] == {"V_c": 0.05, "m_t": 0.5}
    assert pts[-1] == {"V_c": 0.3, "m_t": 1.0}


@pytest.mark.parametrize("items,fragment", [
    (["V_c"], "grid item 'V_c': expected NAME=START:STOP:COUNT"),
    (["=1,2"], "grid item '=1,2': expected NAME="),
    (["V_c="], "grid item 'V_c=': expected NAME="),
    (["V_c=0.05:0.3"], "grid item 'V_c=0.05:0.3': a range is START:STOP:COUNT (three fields), got 2"),
    (["V_c=a:0.3:3"], "grid item 'V_c=a:0.3:3': start 'a' is not a number"),
    (["V_c=0.1:b:3"], "stop 'b' is not a number"),
    (["V_c=0.1:0.3:2.5"], "count '2.5' is not a whole number"),
    (["V_c=0.1:0.3:0"], "count must be >= 1"),
    (["V_c=0.1:0.3:1"], "count 1 needs start == stop"),
    (["m_t=0.5,,1"], "grid item 'm_t=0.5,,1': empty value"),
    (["m_t=0.5,heavy"], "grid item 'm_t=0.5,heavy': value 'heavy' is not a number"),
    (["m_t=nan"], "value 'nan' is not finite"),
    (["m_t=0.5,0.5"], "repeated value"),
    (["m_t=1", "V_c=1", "m_t=2"], "grid item 'm_t=2': parameter 'm_t' given twice"),
    ([], "empty grid"),
])
def test_bad_grid_items_are_named(items, fragment):
    with pytest.raises(SweepError) as e:
        parse_grid(items)
    assert fragment in str(e.value)


def test_plan_checks_parameter_names_against_the_system():
    task, pts, meta, out = plan_sweep("fig5", ["V_c=0.1,0.2", "m_t=0.5"], reference=True)
    assert task.spec == "eecosim.paper.tasks:reference_task" and task.options == {"scenario": "fig5"}
    assert pts == [{"V_c": 0.1, "m_t": 0.5}, {"V_c": 0.2, "m_t": 0.5}] and meta["grid"]["V_c"] == [0.1, 0.2]
    assert out.parts[0] == "sweeps" and out.name.startswith("fig5-reference-")
    with pytest.raises(SweepError, match="grid parameter 'mass' is not a parameter of scenario fig5"):
        plan_sweep("fig5", ["mass=1"], reference=True)
    with pytest.raises(SweepError, match="'nope' is neither a scenario"):
        plan_sweep("nope", ["m_t=1"])
    from eecosim.paper.systems import SYSTEMS_DIR

    f = str(SYSTEMS_DIR / "fig5.toml")
    with pytest.raises(SweepError, match="--reference needs a scenario name"):
        plan_sweep(f, ["ee.m_t=1"], reference=True)
    with pytest.raises(SweepError, match="grid parameter 'm_t': a system file's parameters are component.var"):
        plan_sweep(f, ["m_t=1"])
    with pytest.raises(SweepError, match="grid parameter 'tool.m_t': no component 'tool'"):
        plan_sweep(f, ["tool.m_t=1"])
    task, pts, _, _ = plan_sweep(f, ["ee.m_t=0.5,1"], step=1e-3)
    assert task.spec == "eecosim.paper.tasks:cosim_task" and task.options["step"] == 1e-3 and len(pts) == 2


def test_point_ids_are_stable_and_depend_on_task_and_point():
    t = Task("reference", {"scenario": "fig5"})
    assert point_id(t, {"V_c": 0.1, "m_t": 0.5}) == point_id(Task("eecosim.sweep:reference_task",
                                                                   {"scenario": "fig5"}), {"m_t": 0.5, "V_c": 0.1})
    # a spec stored before the one namespace (harness.*) is the same task
    assert point_id(t, {"V_c": 0.1}) == point_id(Task("eecosim.paper.tasks:reference_task", {"scenario": "fig5"}),
                                                  {"V_c": 0.1})
    assert point_id(t, {"V_c": 0.1}) != point_id(t, {"V_c": 0.2})
    assert point_id(t, {"V_c": 0.1}) != point_id(Task("reference", {"scenario": "fig6"}), {"V_c": 0.1})
    assert len(point_id(t, {})) == 16
    assert Task.of(square_task).spec == f"{__name__}:square_task"
    with pytest.raises(SweepError, match="module-level function"):
        Task.of(lambda p: {})
    with pytest.raises(SweepError, match="scenario_name 'fig6' contradicts the task's scenario='fig5'"):
        run_sweep([{}], t, "/nonexistent/never/written", scenario_name="fig6")
    with pytest.raises(SweepError, match="task 'eecosim.studies.runner:nothing' cannot be imported"):
        run_sweep([{"x": 1}], "eecosim.studies.runner:nothing", "/nonexistent/never/written")


# ---------------------------------------------------------------- backends
MAP = parse_grid(["V_c=0.05,0.2,0.3", "m_t=0.25,0.5,1"])


def test_3x3_map_identical_on_process_pool_and_dask(tmp_path):
    pts = grid_points(MAP)
    task = Task("cosim", {"system": "fig5"})   # the co-simulation: 20x cheaper than the reference
    pool = run_sweep(pts, task, tmp_path / "pool", workers=2, progress=False, meta={"grid": MAP})
    with local_cluster(tmp_path) as cluster:
        dask = run_sweep(pts, task, tmp_path / "dask", scheduler=cluster.scheduler_address, progress=False)
    for recs in (pool, dask):
        assert [r["point"] for r in recs] == pts
        assert all(r["status"] == "ok" for r in recs), [r["error"] for r in recs]
        assert {r["pid"] for r in recs} - {os.getpid()} == {r["pid"] for r in recs}  # not in the parent
    assert [r["metrics"] for r in pool] == [r["metrics"] for r in dask]  # bit for bit, through JSON
    assert [r["id"] for r in pool] == [r["id"] for r in dask]
    # the three working modes of Fig. 11 show up along V_c (m_t = 0.5)
    assert [r["metrics"]["mode"] for r in pool if r["point"]["m_t"] == 0.5] == [1, 2, 3]
    # stored: one line per point, the same on disk as returned; a DataFrame with parameters + metrics
    for name in ("pool", "dask"):
        lines = (tmp_path / name / POINTS_FILE).read_text().splitlines()
        assert len(lines) == 9
        assert sorted(json.loads(x)["id"] for x in lines) == sorted(r["id"] for r in pool)
    sweep = json.loads((tmp_path / "pool" / SWEEP_FILE).read_text())
    assert sweep["task"] == task.spec and sweep["grid"] == MAP and sweep["versions"]["numpy"]
    assert json.loads((tmp_path / "dask" / SWEEP_FILE).read_text())["backend"] == "dask"
    df = load_results(tmp_path / "dask")
    assert list(df.columns[:2]) == ["V_c", "m_t"] and set(METRIC_KEYS) <= set(df.columns)
    assert df[["V_c", "m_t"]].to_dict("records") == pts
    assert df["peak_contact_force"].tolist() == [r["metrics"]["peak_contact_force"] for r in pool]


def test_short_points_are_sent_ahead_and_give_the_records_of_one_worker(tmp_path):
    """The local pool sends a worker whose last point was short its next point while it still evaluates the
    current one (eecosim.studies.pool, prefetch): the records are those of one worker handed one point at a time.
    One worker always sending ahead (threshold far above any point's time) sends every point but its first two
    (the first point is never followed by one sent ahead; the second is handed to it idle)."""
    from eecosim.studies.pool import WorkerPool

    task = Task(f"{__name__}:square_task", {"scale": 3.0})
    jobs = [(task, {"x": float(x)}, x) for x in range(40)]

    def sweep(workers, **options):
        recs = {}

        def on_record(rec):
            assert rec["index"] not in recs, "a point recorded twice"
            recs[rec["index"]] = rec

        pool = WorkerPool(workers, work_dir=tmp_path / "work", **options)
        pool.run(jobs, on_record)
        assert sorted(recs) == list(range(40))
        assert pool.stats["prefetch_returned"] == 0 and pool.stats["started"] == workers
        drop = ("pid", "host", "finished", "wall_s")
        return [{k: v for k, v in recs[i].items() if k not in drop} for i in range(40)], pool.stats

    ref, stats = sweep(1, prefetch_below_s=0.0)
    assert stats["prefetched"] == 0
    assert all(r["status"] == "ok" and r["attempts"] == 1 for r in ref)
    assert [r["metrics"]["y"] for r in ref] == [3.0 * x * x for x in range(40)]
    one, stats = sweep(1, prefetch_below_s=1e6)
    assert one == ref and stats["prefetched"] == 38
    two, stats = sweep(2)   # the default threshold, 50 ms: points here take about 1 ms
    assert two == ref and stats["prefetched"] > 0


def test_cosim_task_on_a_system_file_agrees_with_the_reference(tmp_path, reference):
    from eecosim.paper.systems import SYSTEMS_DIR

    task, pts, meta, _ = plan_sweep(str(SYSTEMS_DIR / "fig5.toml"), ["ee.m_t=0.75"])
    (rec,) = run_sweep(pts, task, tmp_path, workers=1, progress=False, meta=meta)
    assert rec["status"] == "ok", rec["error"]
    ref = reference("fig5")[3]
    assert rec["metrics"]["mode"] == ref["mode"] == 1
    assert rec["metrics"]["peak_contact_force"] == pytest.approx(ref["peak_contact_force"], rel=0.05)


# ---------------------------------------------------------------- failures, storage, resume
def test_failing_point_is_recorded_and_the_others_complete(tmp_path):
    pts = [{"m_t": 0.5}, {"m_t": -1.0}, {"m_t": 1.0}]
    recs = run_sweep(pts, "reference", tmp_path, workers=2, progress=False, scenario_name="fig12")
    assert recs[0]["id"] == point_id(Task("reference", {"scenario": "fig12"}), pts[0])
    assert json.loads((tmp_path / SWEEP_FILE).read_text())["scenario"] == "fig12"
    assert [r["status"] for r in recs] == ["ok", "failed", "ok"]
    bad = recs[1]
    assert bad["point"] == {"m_t": -1.0} and bad["metrics"] is None
    assert bad["error"] == "ParameterError: parameter m_t must be > 0 [kg], got -1.0"
    assert "ParameterError" in bad["traceback"] and bad["traceback"].count("\n") < 12
    assert all(r["metrics"]["peak_contact_force"] > 0 for r in (recs[0], recs[2]))
    df = load_results(tmp_path)
    assert df["status"].tolist() == ["ok", "failed", "ok"] and math.isnan(df["peak_contact_force"][1])


def test_workers_see_the_parents_environment_and_folder_of_each_sweep(tmp_path, monkeypatch):
    """The forkserver that forks the workers starts once per process; every pool's workers still take the
    environment variables and the working folder the parent has when that pool starts."""
    from eecosim.studies.pool import start_method

    task = Task(f"{__name__}:environment_task")
    seen = []
    for mark in ("first", "second"):
        where = tmp_path / mark
        (where / "tmp").mkdir(parents=True)
        monkeypatch.setenv("EECOSIM_TEST_MARK", mark)
        monkeypatch.setenv("TMPDIR", str(where / "tmp"))
        monkeypatch.chdir(where)
        recs = run_sweep([{"x": 1.0}, {"x": 2.0}], task, where / "s", workers=2, progress=False)
        seen.append({tuple(sorted(r["metrics"].items())) for r in recs})
    for mark, got in zip(("first", "second"), seen):
        where = str(tmp_path / mark)
        assert got == {(("cwd", where), ("mark", mark), ("tmp", where + "/tmp"))}
    assert start_method() == ("forkserver" if sys.platform.startswith("linux") else start_method())


def test_a_temporary_folder_too_deep_for_the_forkservers_socket_makes_the_pool_spawn(tmp_path, monkeypatch):
    """The forkserver listens on a Unix socket in the temporary folder, whose path the platform limits to about
    100 bytes: under a deeper TMPDIR the pool spawns its workers (and the sweep runs) instead of failing."""
    from eecosim.studies.pool import start_method

    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    monkeypatch.setattr(tempfile, "tempdir", str(deep))
    assert start_method() == "spawn"
    monkeypatch.setattr(tempfile, "tempdir", "/tmp")
    assert start_method() == ("forkserver" if sys.platform.startswith("linux") else start_method())


def test_failed_points_are_retried_only_when_asked(tmp_path):
    flag = tmp_path / "flag"
    flag.write_text("")
    task = Task(f"{__name__}:square_task", {"scale": 2.0, "fail_flag": str(flag)})
    pts = [{"x": float(x)} for x in range(4)]
    first = run_sweep(pts[:2], task, tmp_path / "s", workers=2, progress=False)
    assert [r["status"] for r in first] == ["failed", "failed"] and "flag file present" in first[0]["error"]
    flag.unlink()
    again = run_sweep(pts, task, tmp_path / "s", workers=2, progress=False)  # grows the grid, keeps failures
    assert [r["status"] for r in again] == ["failed", "failed", "ok", "ok"]
    assert again[:2] == first
    retried = run_sweep(pts, task, tmp_path / "s", workers=2, progress=False, retry_failed=True)
    assert [r["metrics"]["y"] for r in retried] == [0.0, 2.0, 8.0, 18.0]
    assert retried[2:] == again[2:]  # finished points were not rerun
    recs = read_records(tmp_path / "s")
    assert len(recs) == 4 and {r["id"] for r in recs} == {point_id(task, p) for p in pts}
    with pytest.raises(SweepError, match="holds a sweep of task .*square_task"):
        run_sweep(pts, Task("reference"), tmp_path / "s", progress=False)


def test_torn_last_line_is_cut_off_and_a_corrupt_middle_line_is_an_error(tmp_path):
    task = Task(f"{__name__}:square_task")
    pts = [{"x": 1.0}, {"x": 2.0}, {"x": 3.0}]
    run_sweep(pts[:2], task, tmp_path, workers=1, progress=False)
    path = tmp_path / POINTS_FILE
    good = path.read_bytes()
    path.write_bytes(good + b'{"id": "abc", "point": {"x": 3.0}, "sta')  # killed while writing
    assert len(read_records(tmp_path)) == 2 and path.read_bytes().startswith(good + b'{"id"')  # not repaired
    recs = run_sweep(pts, task, tmp_path, workers=1, progress=False)
    assert [r["metrics"]["y"] for r in recs] == [1.0, 4.0, 9.0]
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and all(json.loads(x) for x in lines)
    path.write_bytes(good.replace(b'"status"', b'"sta', 1))
    with pytest.raises(SweepError, match=f"{POINTS_FILE}: line 1 is not a point record"):
        read_records(tmp_path)


def test_killed_sweep_resumes_without_duplicate_or_lost_points(tmp_path):
    out = tmp_path / "map"
    args = ("sweep", "fig5", "--grid", "V_c=0.05:0.3:3", "m_t=0.5,1", "--reference", "--workers", "2",
            "--out", str(out), "--no-progress")
    # what a process killed -9 cannot remove (multiprocessing's folder) goes here, a folder short enough for the
    # forkserver's socket (a deep TMPDIR makes the pool spawn its workers instead: start_method)
    kill_tmp = tempfile.mkdtemp(prefix="k-")
    proc = subprocess.Popen([sys.executable, "-m", "eecosim.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True,
                            env={**os.environ, "TMPDIR": kill_tmp})
    path = out / POINTS_FILE
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if path.exists() and len(path.read_bytes().splitlines()) >= 3:
                break
            time.sleep(0.05)
        assert proc.poll() is None, f"the sweep ended before it could be killed: {proc.stderr.read()}"
        os.killpg(proc.pid, signal.SIGKILL)  # the CLI and its pool workers, all at once
    finally:
        proc.wait(timeout=30)
        proc.stderr.close()
        shutil.rmtree(kill_tmp, ignore_errors=True)
    before = read_records(out)
    assert 3 <= len(before) < 6, "the kill came too late to test resuming"
    with open(path, "ab") as f:  # and as if the kill had hit the writer mid-line
        f.write(b'{"id": "0123456789abcdef", "index": 5, "poi')
    r = cli(*args)
    assert r.returncode == 0, r.stderr
    assert "6 points (reference solver), 6 ok, 0 failed" in r.stdout and f"results: {out}" in r.stdout
    after = read_records(out)
    task, pts, _, _ = plan_sweep("fig5", ["V_c=0.05:0.3:3", "m_t=0.5,1"], reference=True)
    ids = [rec["id"] for rec in after]
    assert len(ids) == len(set(ids)) == 6  # no duplicate
    assert set(ids) == {point_id(task, p) for p in pts}  # no lost point, nothing else
    assert after[:len(before)] == before  # finished points were kept as they were, not rerun
    assert all(rec["status"] == "ok" for rec in after)


def test_two_sweeps_cannot_share_a_folder(tmp_path):
    from eecosim.studies.runner import _lock

    held = _lock(tmp_path)
    try:
        with pytest.raises(SweepError, match=f"another sweep is running in {tmp_path}"):
            run_sweep([{"x": 1.0}], square_task, tmp_path, workers=1, progress=False)
    finally:
        held.close()
    assert run_sweep([{"x": 1.0}], square_task, tmp_path, workers=1, progress=False)[0]["metrics"]["y"] == 1.0


# ---------------------------------------------------------------- progress and CLI
class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_on_a_terminal_says_what_it_counts():
    s = _Tty()
    bar = ProgressBar(9, done=2, stream=s, label="fig7, fig11 (V_c x m_t): reference")
    bar.update(True)
    bar.update(False)
    bar.close()
    last = s.getvalue().split("\r")[-1]
    assert last.startswith("fig7, fig11 (V_c x m_t): reference: [")
    assert "4/9 points, 1 failed" in last and "elapsed, ETA" in last and s.getvalue().endswith("\n")
    s = _Tty()
    ProgressBar(9, stream=s, enabled=False).update(True)
    assert s.getvalue() == ""
    quiet = io.StringIO()
    bar = ProgressBar(9, stream=quiet, enabled=False)
    bar.draw()
    bar.update(True)
    bar.close()
    assert quiet.getvalue() == ""


class _Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_progress_without_a_terminal_is_a_line_every_few_seconds():
    s, clock = io.StringIO(), _Clock()
    bar = ProgressBar(10, stream=s, label="sweep fig5: co-simulation", interval=5.0, clock=clock)
    bar.draw()                      # the start: nothing yet (an error before the first point stays one line)
    for dt in (1.0, 1.0, 1.0, 1.0):  # four points within 5 s: no line
        clock.t += dt
        bar.update(True)
    clock.t += 1.5                  # 5.5 s: a line
    bar.update(False)
    for dt in (1.0, 1.0):           # within 5 s of it: none
        clock.t += dt
        bar.update(True)
    clock.t += 3.5                  # 6.5 s after it: a line
    bar.update(True)
    clock.t += 0.5
    bar.update(True)
    bar.close()                     # the end: the final count
    lines = s.getvalue().splitlines()
    assert "\r" not in s.getvalue() and "\x1b" not in s.getvalue()
    assert len(lines) == 3, lines
    assert all(ln.startswith("sweep fig5: co-simulation: [") for ln in lines)
    assert "5/10 points, 1 failed, 0:06 elapsed" in lines[0]
    assert "8/10 points, 1 failed, 0:11 elapsed" in lines[1]
    assert "9/10 points, 1 failed, 0:12 elapsed" in lines[2]
    for done in (3, 0):             # resumed with nothing to run, or stopped before any point: no line
        s2 = io.StringIO()
        bar = ProgressBar(3, done=done, stream=s2, clock=_Clock())
        bar.draw()
        bar.close()
        assert s2.getvalue() == ""


def test_sweep_progress_lines_name_the_sweep(tmp_path, capsys):
    run_sweep([{"x": 1.0}, {"x": 2.0}], square_task, tmp_path, workers=1)
    err = capsys.readouterr().err.splitlines()
    assert err and all(ln.startswith("square_task: [") for ln in err), err
    assert "2/2 points, 0 failed" in err[-1]
    run_sweep([{"x": 1.0}, {"x": 3.0}], square_task, tmp_path / "b", workers=1, label="squares (test)")
    assert capsys.readouterr().err.splitlines()[-1].startswith("squares (test): [")


def test_cli_sweep_prints_a_table_and_reports_failures(tmp_path):
    r = cli("sweep", "fig5", "--grid", "m_t=0.5,-1", "--reference", "--workers", "2", "--out", str(tmp_path))
    assert r.returncode == 1, r.stderr  # a failed point: exit status 1, everything else stored
    assert "m_t  peak_contact_force  peak_robot_force  mode  status" in r.stdout
    assert "failed point m_t=-1: ParameterError: parameter m_t must be > 0 [kg], got -1.0" in r.stdout
    # not a terminal: progress as plain lines, each saying what it counts
    assert r.stderr and all(ln.startswith("sweep fig5: reference: [") for ln in r.stderr.splitlines()), r.stderr
    assert len(read_records(tmp_path)) == 2


@pytest.mark.parametrize("args,fragment", [
    (("sweep", "fig5", "--grid", "V_c=0.05:0.3", "--reference"), "grid item 'V_c=0.05:0.3': a range is"),
    (("sweep", "fig5", "--grid", "speed=1", "--reference"), "grid parameter 'speed' is not a parameter"),
    (("sweep", "fig5", "--grid", "V_c=1", "--workers", "0"), "--workers must be >= 1, got 0"),
    (("sweep", "fig5", "--grid", "V_c=0.1", "--reference", "--scheduler", "tcp://127.0.0.1:9"),
     "cannot connect to the Dask scheduler 'tcp://127.0.0.1:9'"),
])
def test_cli_sweep_errors_are_one_line_with_status_2(args, fragment, tmp_path):
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}  # Dask's own setting, default 30 s
    r = cli(*args, "--out", str(tmp_path / "o"), env=env)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert fragment in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_point_ids_change_with_the_task_code(tmp_path, monkeypatch):
    """docs/faults.md §7.1: a changed task (FMU, model, master) gets new point ids, so a resumed sweep reruns it."""
    from eecosim.studies.task import Task, code_version, point_id

    mod = tmp_path / "mytask_v.py"
    mod.write_text("def f(point):\n    return {'y': 1.0}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    task, point = Task("mytask_v:f"), {"a": 1.0}
    code_version.cache_clear()
    before = point_id(task, point)
    assert point_id(task, point) == before
    mod.write_text("def f(point):\n    return {'y': 2.0}\n")
    code_version.cache_clear()
    assert point_id(task, point) != before
    # the built-in tasks depend on the models (reference) and on the FMUs' sources and the harness (cosim)
    assert len(code_version("eecosim.paper.tasks:reference_task")) == len(code_version("eecosim.paper.tasks:cosim_task")) == 16
    assert code_version("eecosim.paper.tasks:reference_task") != code_version("eecosim.paper.tasks:cosim_task")


def test_point_ids_of_a_sweep_are_its_points_ids_one_by_one():
    """The runner names a sweep's points with the task's key asked once (point_ids): the same ids as point_id."""
    from eecosim.studies.task import Task, point_id, point_ids

    task = Task("eecosim.paper.tasks:cosim_task", {"system": "fig5"})
    points = [{"V_c": 0.05, "m_t": m} for m in (0.25, 0.5)] + [{"V_c": 0.1}]
    ids = point_ids(task, points)
    assert ids == [point_id(task, p) for p in points] and len(set(ids)) == 3
    assert point_ids(task, []) == []


def test_cosim_sweep_into_a_relative_folder(tmp_path, monkeypatch):
    """`eecosim reproduce` sweeps into results/_sweeps/ (relative): the FMUs' extraction folders must still be
    absolute (fmpy makes a file URI of them; every co-simulation point had failed)."""
    from eecosim.studies.runner import run_sweep

    monkeypatch.chdir(tmp_path)
    recs = run_sweep([{"V_c": 0.05}], "cosim", "rel/sweep", workers=1, progress=False,
                     scenario_name="fig5")
    assert recs[0]["status"] == "ok", recs[0].get("error")
    assert recs[0]["metrics"]["mode"] == 1


def test_a_worker_record_under_another_id_stops_the_sweep(tmp_path, monkeypatch):
    """The parent keys results by the point ids it computed; a worker whose task code version differs must not
    lose the point silently (it was a KeyError after the whole sweep had run). And a hook whose answer depends on
    the environment is asked again after the environment changed (it was cached: parent and workers disagreed)."""
    from eecosim.studies.errors import SweepError
    from eecosim.studies.task import Task, code_version

    mod = tmp_path / "envtask_v.py"
    mod.write_text("import os\n\ndef f(point):\n    return {'y': 1.0}\n\n"
                   "f.code_version = lambda: os.environ.get('ENVTASK_VERSION', 'a')\n\n"
                   "def g(point):\n    return {'y': 2.0}\n\n"
                   "g.code_version = lambda: 'parent' if os.getpid() == int(os.environ['ENVTASK_PARENT']) "
                   "else 'worker'\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("ENVTASK_PARENT", str(os.getpid()))
    monkeypatch.setenv("ENVTASK_VERSION", "a")
    task = Task("envtask_v:f")
    assert code_version(task.spec) == "a"
    monkeypatch.setenv("ENVTASK_VERSION", "b")
    assert code_version(task.spec) == "b"
    (rec,) = run_sweep([{"a": 1.0}], task, tmp_path / "out", workers=1, progress=False)
    assert rec["status"] == "ok" and rec["metrics"] == {"y": 1.0}
    with pytest.raises(SweepError, match="code version differs between the parent and the worker"):
        run_sweep([{"a": 1.0}], Task("envtask_v:g"), tmp_path / "out2", workers=1, progress=False)
