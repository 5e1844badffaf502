"""A sweep worker's points use one scratch folder per worker as their temporary folder (not a folder made and
removed per point): what a successful point leaves there is removed, what a failed or crashed one leaves is kept in
``work/<point id>`` and named by its record, and no scratch folder outlives the sweep."""

from __future__ import annotations

from pathlib import Path

from eecosim.studies.runner import run_sweep
from eecosim.studies.store import read_records
from eecosim.studies.task import Task, point_id

TASK = "tests.faults.sweep_tasks:tempfile_task"


def test_what_points_leave_in_the_scratch_folder(tmp_path):
    points = [{"name": f"ok{i}", "x": float(i)} for i in range(6)]
    points += [{"name": "failed", "fail": 1.0}, {"name": "crashed", "die": 1.0}]
    out = tmp_path / "sweep"
    recs = run_sweep(points, TASK, out, workers=2, progress=False, retries=0)
    by_name = {r["point"]["name"]: r for r in recs}
    assert [by_name[f"ok{i}"]["metrics"]["y"] for i in range(6)] == [float(i) for i in range(6)]
    assert all("work_dir" not in by_name[f"ok{i}"] for i in range(6))
    task = Task(TASK)
    for name, category in (("failed", None), ("crashed", "crash")):
        rec = by_name[name]
        assert rec["status"] == "failed" and (category is None or rec["category"].startswith(category)), rec
        kept = Path(rec["work_dir"])
        assert kept == (out / "work" / point_id(task, rec["point"])).resolve()
        assert [p.name for p in kept.iterdir()] == [name]     # that point's file only
    work = out / "work"
    assert sorted(p.name for p in work.iterdir()) == sorted(
        point_id(task, by_name[n]["point"]) for n in ("failed", "crashed"))   # no .worker-* folder left
    assert len(read_records(out)) == len(points)


def test_a_sweep_whose_points_all_succeed_leaves_no_work_folder(tmp_path):
    out = tmp_path / "sweep"
    run_sweep([{"name": f"ok{i}"} for i in range(5)], TASK, out, workers=2, progress=False)
    assert not (out / "work").exists()
