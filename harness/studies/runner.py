"""Parameter sweeps: evaluate a task at many points in parallel, store each result as it finishes, resume.

A sweep is a list of *points* -- dicts of parameter overrides, e.g. ``{"V_c": 0.2, "m_t": 0.5}`` (paper symbols,
SI units: m/s, kg, ...) or ``{"ee.m_t": 0.5}`` (component.variable of a system file) -- and a :class:`Task`
that maps one point to a dict of JSON-able results (normally the collision metrics of :mod:`eecosim.paper.metrics`).

A task is any ``module:function`` taking ``(point, **options)`` and returning a dict
(``Task("mypkg.study:evaluate", {"h": 1e-3})``, :mod:`eecosim.studies.task`); short names ("reference", "cosim":
the paper's tasks of :mod:`eecosim.paper.tasks`) are registered aliases. An optional attribute ``prepare`` on that
function, a callable taking ``**options``, is run once in the parent before any point is dispatched (``cosim_task``
builds the FMUs there, so workers never build concurrently).

Backends: a local pool of ``workers`` worker processes (default ``os.cpu_count()``; :mod:`eecosim.studies.pool`), or a
Dask distributed cluster when ``scheduler`` is given (address ``tcp://host:port`` or a ``distributed.Client``).
The parent process is the only writer of the results, so every backend produces the same files; the metrics do
not depend on the backend (the tasks are deterministic).

Isolation (local pool, docs/faults.md §7): a point that raises, hangs, segfaults or eats memory fails alone; the rest
of the sweep completes. ``timeout_s`` [s] kills a point's worker after that much wall time (category
``timeout``, with the last simulated time the task reported), a worker killed by a signal gives
``crash(SIGSEGV)``, ``crash(SIGABRT)``, ..., ``memory_limit_mb`` [MB] caps each worker's address space
(``oom``); such infrastructure failures are retried ``retries`` times (default 1) on a new worker. A worker
whose point ended ``fatal`` (an FMU returned Fatal) is retired. On Dask a worker that dies becomes a failed
record (``crash(worker lost)``) of that point only; timeouts and memory limits there are Dask's settings. A Dask
scheduler that goes away stops the sweep with a SweepError; the points it left unfinished get no record, so
running the sweep again (on a new scheduler) evaluates just those.

Failure categories (``record["category"]``; None for "ok"): ``model_error``, ``fatal``, ``terminated_by_fmu``,
``non_finite``, ``timeout``, ``crash(SIGNAL)``, ``oom``, ``config_error``, ``load_error``, ``output_error``
(from :func:`eecosim.engine.errors.outcome_of`; any other exception of a task is a ``model_error``).

Preflight, once per sweep, before any point runs: the output folder is created and written to (a trial write;
an unwritable folder is a :class:`SweepError` naming it), the point table is checked (every bad value listed at
once: NaN, inf, non-numbers), and a task's optional ``preflight(points, **options)`` attribute is called --
the paper's ``cosim_task`` checks every FMU of the system there (archive, modelDescription.xml, binary for this platform),
so a broken FMU fails the sweep before it starts. Points can come from a CSV table (:func:`points_from_csv`).

Storage in ``out_dir``:

* ``sweep.json`` -- written (atomically) at the start of every run: task, options, grid, scenario/system, the
  point list, package versions, start time, isolation settings.
* ``points.jsonl`` -- one JSON object per finished point, written as soon as the point finishes (fsynced with
  it, or with a later one where the last fsync was under :data:`eecosim.studies.store.SYNC_EVERY_S` ago, and at the
  end): ``id`` (stable hash of task + options + point), ``index`` (position in the point list of the run that
  produced it), ``point``, ``status`` ("ok" or "failed"), ``category`` (None or a failure category),
  ``metrics`` (or None), ``error`` and ``traceback`` (tail) for a failed point, ``wall_s`` [s] of the
  evaluation, ``pid`` and ``host`` of the worker, ``finished`` (UTC ISO time), ``attempts``; ``last_t`` [s]
  for timeouts and crashes, ``work_dir`` where a failed point left temporary files (``out_dir/work/<id>/``).
  A write that fails (e.g. ENOSPC) is cut back off the file and stops the sweep with a
  :class:`SweepStorageError` naming the file; the records before it are intact and the sweep resumes.

Resuming: a run in a folder that already holds ``points.jsonl`` skips the points stored there with status "ok"
(and, unless ``retry_failed``, those stored as "failed"). A half-written last line -- the parent was killed while
writing it -- is cut off before anything is appended; duplicate ids (none are written, but a file edited by hand
could have them) are compacted, the "ok" record winning. Points that were running when the parent was killed
have no record and are evaluated again; the orphaned workers exit by themselves (pipe EOF, PR_SET_PDEATHSIG).
Two sweeps cannot run in the same folder at once: the second is refused (an flock on ``out_dir/.lock``, which
the system releases when the holder dies, even by SIGKILL).
"""


from __future__ import annotations

import json
import math
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Sequence

from eecosim.engine.results import package_versions
from eecosim.studies.dask import _dask_backend
from eecosim.studies.errors import SweepError, SweepStorageError
from eecosim.studies.grid import check_points, points_from_csv
from eecosim.studies.pool import WorkerPool
from eecosim.studies.progress import ProgressBar
from eecosim.studies.store import (POINTS_FILE, SWEEP_FILE, _latest, _rewrite_records, _Store, _write_json_atomic,
                                   read_records)
from eecosim.studies.task import DEFAULT_RETRIES, Task, _jsonable, point_ids

WORK_DIR = "work"


def _local_backend(jobs, workers: int, on_record, *, timeout_s=None, memory_limit_mb=None,
                   retries: int = DEFAULT_RETRIES, work_dir=None) -> dict:
    """Run ``jobs`` [(task, point, index)] on :class:`eecosim.studies.pool.WorkerPool` (worker processes, one point at a
    time each); call ``on_record(rec)`` in the parent as each point is settled. Returns the pool's stats."""
    warm = jobs[0][0].spec if jobs else None
    pool = WorkerPool(min(workers, len(jobs)) or 1, timeout_s=timeout_s, memory_limit_mb=memory_limit_mb,
                      retries=retries, work_dir=work_dir, warm=warm)
    pool.run(jobs, on_record)
    return pool.stats


def run_sweep(points: Sequence[dict], task, out_dir: str | Path, workers: int | None = None,
              scheduler=None, progress: bool = True, retry_failed: bool = False,
              meta: dict | None = None, scenario_name: str | None = None, *, timeout_s: float | None = None,
              memory_limit_mb: float | None = None, retries: int = DEFAULT_RETRIES,
              label: str | None = None) -> list[dict]:
    """Evaluate ``task`` at every point and return one record per point, in the order of ``points``.

    ``points``: dicts of parameter overrides (SI units), or a CSV file (:func:`points_from_csv`). ``task``: a
    :class:`Task`, a built-in name ("reference", "cosim"), a ``module:function`` or a module-level function (see
    the module docstring). ``out_dir``: where ``sweep.json`` and ``points.jsonl`` are kept; points already stored
    there as "ok" are not rerun (nor "failed" ones unless ``retry_failed``). ``workers``: local processes
    (default ``os.cpu_count()``), ignored when ``scheduler`` (Dask address or Client) is given. ``progress``:
    progress on stderr (a bar on a terminal, else a line every few seconds, :class:`ProgressBar`) headed by
    ``label``, what the points are (default: the task's function and its scenario or system option). ``meta``: extra entries for ``sweep.json`` (e.g. the grid). A
    failing point does not stop the sweep: its record has status "failed", a ``category`` and the error.
    ``scenario_name``: shorthand for the task's scenario option (the task function's ``scenario_option``,
    default ``scenario``; the paper's "cosim" names ``system``), e.g. ``run_sweep(points, "reference", out, scenario_name="fig12")``.
    ``timeout_s`` [s]: wall-clock limit per point; ``memory_limit_mb`` [MB]: address-space limit per worker;
    ``retries``: extra attempts for a point that ended in crash/timeout/oom (local pool only, see
    :mod:`eecosim.studies.pool`).
    """
    task = Task.of(task)
    func = task.function()  # fail early, in the parent, if the task cannot be imported
    if scenario_name is not None:
        opt = getattr(func, "scenario_option", "scenario")
        if task.options.get(opt, scenario_name) != scenario_name:
            raise SweepError(f"scenario_name {scenario_name!r} contradicts the task's {opt}={task.options[opt]!r}")
        task = Task(task.spec, {**task.options, opt: scenario_name})
        meta = {"scenario": scenario_name, **(meta or {})}
    if isinstance(points, (str, Path)):
        meta = {"points_file": str(points), **(meta or {})}
        points = points_from_csv(points)
    points = check_points(points)
    ids = point_ids(task, points)
    if len(set(ids)) != len(ids):
        dup = next(p for p, i in zip(points, ids) if ids.count(i) > 1)
        raise SweepError(f"point {dup!r} appears more than once in the sweep")
    if workers is not None and workers < 1:
        raise SweepError(f"workers must be >= 1, got {workers}")
    for name, v in (("timeout_s", timeout_s), ("memory_limit_mb", memory_limit_mb)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                              or v <= 0):
            raise SweepError(f"{name} must be a finite number > 0 (or None), got {v!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise SweepError(f"retries must be a whole number >= 0, got {retries!r}")
    if scheduler is not None and (timeout_s is not None or memory_limit_mb is not None):
        raise SweepError("timeout_s and memory_limit_mb are enforced by the local worker pool; on Dask set the "
                         "workers' own limits (dask-worker --memory-limit, distributed.scheduler.allowed-failures)")

    out = Path(out_dir)
    _preflight_folder(out)
    lock = _lock(out)
    try:
        return _run_locked(points, ids, task, func, out, workers=workers, scheduler=scheduler, progress=progress,
                           label=label or default_label(task),
                           retry_failed=retry_failed, meta=meta,
                           isolation={"timeout_s": timeout_s, "memory_limit_mb": memory_limit_mb, "retries": retries})
    finally:
        lock.close()


def _preflight_folder(out: Path) -> None:
    """Create ``out`` and prove it takes a write (a trial file, fsynced, removed); SweepError naming it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"cannot create the sweep results folder {out}: {exc.strerror or exc}") from None
    probe = out / f".write-test-{os.getpid()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            os.write(fd, b"eecosim sweep trial write\n" * 160)  # 4 kB
            os.fsync(fd)
        finally:
            os.close(fd)
        os.unlink(probe)
        for name in (POINTS_FILE, SWEEP_FILE):
            if (out / name).exists():
                os.close(os.open(out / name, os.O_WRONLY | os.O_APPEND))
    except OSError as exc:
        try:
            probe.unlink()
        except OSError:
            pass
        what = exc.filename if exc.filename and Path(exc.filename).name in (POINTS_FILE, SWEEP_FILE) else out
        raise SweepError(f"the sweep results folder {out} is not writable ({what}: [Errno {exc.errno}] "
                         f"{exc.strerror or exc}); no point was run") from None


def _lock(out: Path):
    """An exclusive lock on ``out/.lock`` (released when the process ends, even by SIGKILL)."""
    try:
        f = open(out / ".lock", "a")
    except OSError as exc:
        raise SweepError(f"cannot create the lock file {out / '.lock'}: {exc.strerror or exc}") from None
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return f
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SweepError(f"another sweep is running in {out} (it holds {out / '.lock'})") from None
    try:                      # the holder's pid, which a refused `eecosim run --out` names (engine.results)
        f.seek(0)
        f.truncate()
        f.write(f"{os.getpid()}\n")
        f.flush()
    except OSError:
        pass
    return f


def default_label(task: Task) -> str:
    """What a sweep's points are, for its progress line: the task function's name and its scenario/system."""
    name = task.spec.rpartition(":")[2]
    what = next((str(task.options[k]) for k in ("scenario", "system") if task.options.get(k) is not None), "")
    return f"{name} {Path(what).name}".strip()


def _run_locked(points, ids, task, func, out, *, workers, scheduler, progress, retry_failed, meta, isolation,
                label=""):
    """The body of :func:`run_sweep`, run while holding the folder's lock."""
    sweep_path = out / SWEEP_FILE
    if sweep_path.exists():
        try:
            old = json.loads(sweep_path.read_text())
        except ValueError:
            old = {}
        if old.get("task") and (old.get("task"), old.get("options")) != (task.spec, _jsonable(task.options)):
            raise SweepError(f"{out} holds a sweep of task {old.get('task')} {old.get('options')}, not "
                             f"{task.spec} {task.options}; use another --out folder")
    try:
        _write_json_atomic(sweep_path, {
            **task.key(), **(meta or {}), "n_points": len(points), "points": points,
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "backend": "dask" if scheduler is not None else "processes",
            "scheduler": scheduler if isinstance(scheduler, str) else
            (None if scheduler is None else str(getattr(scheduler, "scheduler", ""))),
            "workers": None if scheduler is not None else (workers or os.cpu_count()),
            **({} if scheduler is not None else isolation), "versions": package_versions()})
    except OSError as exc:
        raise SweepStorageError(exc.errno, f"cannot write {sweep_path}: [Errno {exc.errno}] "
                                f"{exc.strerror or exc}; no point was run", str(sweep_path)) from None

    # resume: repair a torn last line, keep one record per id, drop failed ones that are retried
    records = read_records(out, repair=True)
    latest = _latest(records)
    wanted = set(ids)
    keep = {i: r for i, r in latest.items() if r["status"] == "ok" or not (retry_failed and i in wanted)}
    if len(keep) != len(records):
        _rewrite_records(out / POINTS_FILE, [r for r in records if keep.get(r["id"]) is r])
    results: dict[str, dict] = {i: keep[i] for i in ids if i in keep}
    jobs = [(task, p, n) for n, (p, i) in enumerate(zip(points, ids)) if i not in results]

    bar = ProgressBar(len(points), done=len(results), enabled=progress, label=label)
    bar.failed = sum(1 for r in results.values() if r["status"] != "ok")
    if jobs:
        prep = getattr(func, "prepare", None)
        if callable(prep):
            prep(**task.options)
        check = getattr(func, "preflight", None)
        if callable(check):
            check([p for _, p, _ in jobs], **task.options)
        store = _Store(out / POINTS_FILE)
        bar.draw()

        def on_record(rec):
            if rec["id"] not in wanted:   # the worker computed another id for the point: not the same task code
                raise SweepError(f"a worker returned point {rec['point']} under id {rec['id']}, which the parent "
                                 f"did not ask for: the task's code version differs between the parent and the "
                                 f"worker (an environment variable that selects code, changed after the parent "
                                 f"computed it?)")
            store.append(rec)
            results[rec["id"]] = rec
            bar.update(rec["status"] == "ok")

        try:
            if scheduler is not None:
                _dask_backend(jobs, scheduler, on_record, retries=isolation["retries"])
            else:
                _local_backend(jobs, workers or os.cpu_count() or 1, on_record, work_dir=out / WORK_DIR,
                               **isolation)
        finally:
            store.close()
            bar.close()
            try:
                (out / WORK_DIR).rmdir()  # only when no failed point left files there
            except OSError:
                pass
    return [results[i] for i in ids]
