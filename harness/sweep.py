"""Parameter sweeps: evaluate a task at many points in parallel, store each result as it finishes, resume.

A sweep is a list of *points* -- dicts of parameter overrides, e.g. ``{"V_c": 0.2, "m_t": 0.5}`` (paper symbols,
SI units: m/s, kg, ...) or ``{"ee.m_t": 0.5}`` (component.variable of a system file) -- and a :class:`Task`
that maps one point to a dict of JSON-able results (normally the collision metrics of :mod:`harness.metrics`).

Built-in tasks (module-level functions, so they pickle to worker processes and Dask workers):

* :func:`reference_task` -- ``scenario(name, **point)`` solved by the monolithic reference solver, then metrics.
* :func:`cosim_task` -- the scenario's co-simulation system (paper symbols) or a system file with
  ``comp.var`` overrides, co-simulated with the FMUs, then metrics.

Any ``module:function`` taking ``(point, **options)`` and returning a dict can be a task too
(``Task("mypkg.study:evaluate", {"h": 1e-3})``); an optional attribute ``prepare`` on that function, a callable
taking ``**options``, is run once in the parent before any point is dispatched (``cosim_task`` builds the FMUs
there, so workers never build concurrently).

Backends: a local :class:`concurrent.futures.ProcessPoolExecutor` (``workers`` processes, default
``os.cpu_count()``), or a Dask distributed cluster when ``scheduler`` is given (address ``tcp://host:port`` or a
``distributed.Client``). The parent process is the only writer of the results, so every backend produces the same
files; the metrics do not depend on the backend (the tasks are deterministic).

Storage in ``out_dir``:

* ``sweep.json`` -- written (atomically) at the start of every run: task, options, grid, scenario/system, the
  point list, package versions, start time.
* ``points.jsonl`` -- one JSON object per finished point, appended, flushed and fsynced as soon as the point
  finishes: ``id`` (stable hash of task + options + point), ``index`` (position in the point list of the run that
  produced it), ``point``, ``status`` ("ok" or "failed"), ``metrics`` (or None), ``error`` and ``traceback``
  (tail) for a failed point, ``wall_s`` [s] of the evaluation, ``pid`` and ``host`` of the worker, ``finished``
  (UTC ISO time).

Resuming: a run in a folder that already holds ``points.jsonl`` skips the points stored there with status "ok"
(and, unless ``retry_failed``, those stored as "failed"). A half-written last line -- the parent was killed while
writing it -- is cut off before anything is appended; duplicate ids (none are written, but a file edited by hand
could have them) are compacted, the "ok" record winning. If a local worker process dies (e.g. a crash in native
code), the pool is restarted and the unfinished points resubmitted, up to :data:`MAX_POOL_RESTARTS` times; after
that the remaining points are recorded as failed ("worker process died"), to be retried with ``retry_failed``.
Two sweeps cannot run in the same folder at once: the second is refused (an flock on ``out_dir/.lock``, which
the system releases when the holder dies, even by SIGKILL).
"""

from __future__ import annotations

import hashlib
import importlib
import itertools
import json
import math
import os
import socket
import sys
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable, Sequence

from .errors import ConfigError

POINTS_FILE = "points.jsonl"
SWEEP_FILE = "sweep.json"
MAX_POOL_RESTARTS = 3
TRACEBACK_LINES = 12
BUILTIN_TASKS = {"reference": "harness.sweep:reference_task", "cosim": "harness.sweep:cosim_task"}


class SweepError(ConfigError):
    """A bad grid, task or output folder; the message names the grid item, task or file at fault."""


# --------------------------------------------------------------------------------------------------- grid
def _number(text: str, item: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise SweepError(f"grid item {item!r}: {what} {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise SweepError(f"grid item {item!r}: {what} {text.strip()!r} is not finite")
    return v


def _tidy(v: float) -> float:
    """v rounded to 12 significant digits, so 0.05 + k * 0.025 is stored as 0.1, not 0.10000000000000002."""
    return float(f"{v:.12g}")


def parse_grid_item(item: str) -> tuple[str, list[float]]:
    """One ``NAME=SPEC`` item: ``start:stop:count`` (inclusive linspace), ``a,b,c`` (list) or ``a`` (one value).

    Values are in the parameter's SI unit. Raises :class:`SweepError` naming the item.
    """
    name, sep, spec = item.partition("=")
    name = name.strip()
    if not sep or not name or not spec.strip():
        raise SweepError(f"grid item {item!r}: expected NAME=START:STOP:COUNT or NAME=V1,V2,...")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SweepError(f"grid item {item!r}: a range is START:STOP:COUNT (three fields), got {len(parts)}")
        start = _number(parts[0], item, "start")
        stop = _number(parts[1], item, "stop")
        try:
            count = int(parts[2])
        except ValueError:
            raise SweepError(f"grid item {item!r}: count {parts[2].strip()!r} is not a whole number") from None
        if count < 1:
            raise SweepError(f"grid item {item!r}: count must be >= 1, got {count}")
        if count == 1 and start != stop:
            raise SweepError(f"grid item {item!r}: count 1 needs start == stop (use NAME=VALUE for one value)")
        if count == 1:
            values = [start]
        else:
            values = [_tidy(start + (stop - start) * k / (count - 1)) for k in range(count)]
            values[0], values[-1] = start, stop
    else:
        fields = spec.split(",")
        if any(not f.strip() for f in fields):
            raise SweepError(f"grid item {item!r}: empty value in the list")
        values = [_number(f, item, "value") for f in fields]
    if len(set(values)) != len(values):
        raise SweepError(f"grid item {item!r}: repeated value")
    return name, values


def parse_grid(items: Sequence[str]) -> dict[str, list[float]]:
    """``["V_c=0.05:0.3:11", "m_t=0.25,0.5"]`` -> ``{"V_c": [...11 values], "m_t": [0.25, 0.5]}`` (ordered)."""
    if not items:
        raise SweepError("empty grid: give at least one NAME=START:STOP:COUNT or NAME=V1,V2,... item")
    grid: dict[str, list[float]] = {}
    for item in items:
        name, values = parse_grid_item(item)
        if name in grid:
            raise SweepError(f"grid item {item!r}: parameter {name!r} given twice")
        grid[name] = values
    return grid


def grid_points(grid: dict[str, Sequence[float]]) -> list[dict[str, float]]:
    """Cartesian product of the grid as a list of points; the first parameter varies slowest."""
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


# --------------------------------------------------------------------------------------------------- tasks
@dataclass(frozen=True)
class Task:
    """A task: ``spec`` is ``module:function`` (or a built-in name, "reference" / "cosim") and ``options`` the
    keyword arguments passed with every point. Picklable; its identity (:meth:`key`) goes into every point id."""

    spec: str
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "spec", BUILTIN_TASKS.get(self.spec, self.spec))
        object.__setattr__(self, "options", dict(self.options))
        if ":" not in self.spec:
            raise SweepError(f"task {self.spec!r}: expected module:function or one of {', '.join(BUILTIN_TASKS)}")

    @classmethod
    def of(cls, task) -> "Task":
        """A Task from a Task, a ``module:function``/built-in name, or a module-level function."""
        if isinstance(task, Task):
            return task
        if isinstance(task, str):
            return cls(task)
        if callable(task):
            mod, qual = getattr(task, "__module__", None), getattr(task, "__qualname__", "")
            if not mod or "<" in qual or mod == "__main__":
                raise SweepError(f"task {task!r} must be a module-level function of an importable module "
                                 "(workers import it by name)")
            return cls(f"{mod}:{qual}")
        raise SweepError(f"task {task!r}: expected a Task, 'module:function' or a function")

    def function(self) -> Callable:
        """Import and return the task function; SweepError naming the spec if it cannot be found."""
        mod, _, name = self.spec.partition(":")
        try:
            obj = importlib.import_module(mod)
            for part in name.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as exc:
            raise SweepError(f"task {self.spec!r} cannot be imported: {type(exc).__name__}: {exc}") from None
        if not callable(obj):
            raise SweepError(f"task {self.spec!r} is not callable")
        return obj

    def key(self) -> dict:
        return {"task": self.spec, "options": self.options}


def point_id(task: Task, point: dict) -> str:
    """Stable id of a point under a task: 16 hex digits of SHA-256 of the canonical JSON of task, options, point."""
    text = json.dumps({**task.key(), "point": point}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def reference_task(point: dict, scenario: str = "fig5", reading: str = "worst_case",
                   sample_interval: float = 1e-3, fine_interval: float = 2e-5) -> dict:
    """Metrics of scenario ``scenario`` with the point's paper-symbol overrides (SI units), monolithic solver.

    Only metrics are kept, so the time series is sampled coarser than ``eecosim reference`` does
    (``sample_interval``, ``fine_interval`` [s] of :func:`models.reference.simulate`): the metrics move by < 1e-4
    (peaks are resolved by the solver's own steps and the fine sampling in contact) for a third less time.
    """
    from models.reference import run_scenario
    from models.scenarios import scenario as make_scenario

    from .metrics import compute_metrics

    sc = make_scenario(scenario, **point)
    res = run_scenario(sc, reading=reading, sample_interval=sample_interval, fine_interval=fine_interval)
    return compute_metrics(res.to_pandas(), C2=sc.params.C2)


def cosim_task(point: dict, system: str = "fig5", step: float | None = None,
               algorithm: str | None = None) -> dict:
    """Metrics of a co-simulation of ``system`` at the point.

    ``system`` is a scenario name -- the point then overrides paper symbols (x_o is re-placed from V_c as in
    :mod:`models.scenarios`) -- or a .toml/.ssp/.ssd file, the point then setting ``comp.var`` parameters.
    ``step`` [s] overrides the communication step (default: the system's), ``algorithm`` the master algorithm.
    """
    from models.scenarios import SCENARIO_NAMES

    from .run import apply_overrides, run_system
    from .scenarios import RECOMMENDED_STEP, find_system, scenario_system

    dotted = [k for k in point if "." in k]
    if system in SCENARIO_NAMES and not Path(system).exists() and not dotted:
        sysm = scenario_system(system, step=step or RECOMMENDED_STEP, **point)
        sysm = apply_overrides(sysm, algorithm=algorithm)
    else:
        plain = [k for k in point if "." not in k]
        if plain:
            raise SweepError(f"system {system!r}: parameter(s) {', '.join(plain)} must be given as "
                             "component.variable (paper symbols only work with a scenario name)")
        sysm = apply_overrides(find_system(system), step=step, algorithm=algorithm, sets=dict(point))
    return run_system(sysm).metrics()


def _prepare_cosim(**options) -> None:
    """Build the FMUs once, in the parent, before points are dispatched."""
    from fmus.build import ensure_fmus

    ensure_fmus()


cosim_task.prepare = _prepare_cosim


def evaluate(task: Task, point: dict, index: int = -1) -> dict:
    """Run ``task`` at ``point`` and return the record stored for it (never raises for an error of the task)."""
    t0 = time.perf_counter()
    rec = {"id": point_id(task, point), "index": index, "point": point, "status": "ok", "metrics": None,
           "error": None, "traceback": None}
    try:
        out = task.function()(dict(point), **task.options)
        if not isinstance(out, dict):
            raise TypeError(f"task {task.spec} returned {type(out).__name__}, expected a dict")
        rec["metrics"] = _jsonable(out)
        json.dumps(rec["metrics"], allow_nan=False)
    except Exception as exc:
        rec["status"] = "failed"
        rec["metrics"] = None
        rec["error"] = f"{type(exc).__name__}: {exc}"
        tb = traceback.format_exc().rstrip().splitlines()
        rec["traceback"] = "\n".join(tb[-TRACEBACK_LINES:])
    rec.update(wall_s=time.perf_counter() - t0, pid=os.getpid(), host=socket.gethostname(),
               finished=datetime.now(timezone.utc).isoformat(timespec="milliseconds"))
    return rec


def _jsonable(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "item") and callable(v.item):  # numpy scalar
        return _jsonable(v.item())
    return v


# --------------------------------------------------------------------------------------------------- storage
def read_records(out_dir: str | Path, repair: bool = False) -> list[dict]:
    """The records of ``out_dir/points.jsonl`` in file order ([] if absent).

    An unparsable *last* line (a write cut short by a kill) is ignored, and with ``repair=True`` cut off the
    file. An unparsable line elsewhere raises :class:`SweepError` naming the file and line.
    """
    path = Path(out_dir) / POINTS_FILE
    if not path.exists():
        return []
    data = path.read_bytes()
    complete, _, tail = data.rpartition(b"\n")  # anything after the last newline is a torn write
    good_end = len(complete) + 1 if complete or data.startswith(b"\n") else 0
    lines = complete.split(b"\n") if good_end else []
    records = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
            if not isinstance(rec, dict) or "id" not in rec or "status" not in rec or "point" not in rec:
                raise ValueError("not a point record")
        except ValueError:
            if n == len(lines) and not tail.strip():  # torn inside the last line before its newline
                good_end -= len(line) + 1
                break
            raise SweepError(f"{path}: line {n} is not a point record (a corrupted file?)") from None
        records.append(rec)
    if repair and good_end < len(data):
        with open(path, "r+b") as f:
            f.truncate(good_end)
            f.flush()
            os.fsync(f.fileno())
    return records


def _latest(records: Iterable[dict]) -> dict[str, dict]:
    """One record per id: an "ok" record wins over a failed one, else the last one in the file."""
    out: dict[str, dict] = {}
    for r in records:
        old = out.get(r["id"])
        if old is None or not (old["status"] == "ok" and r["status"] != "ok"):
            out[r["id"]] = r
    return out


def _write_json_atomic(path: Path, obj) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w") as f:
        f.write(json.dumps(_jsonable(obj), indent=2) + "\n")
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


def _rewrite_records(path: Path, records: list[dict]) -> None:
    tmp = path.with_suffix(".jsonl.tmp")
    with open(tmp, "w") as f:
        for r in records:
            f.write(json.dumps(r, allow_nan=False) + "\n")
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


class _Store:
    """Appends records to points.jsonl, one line each, flushed and fsynced."""

    def __init__(self, path: Path):
        self.f = open(path, "a", encoding="utf-8")

    def append(self, rec: dict) -> None:
        self.f.write(json.dumps(rec, allow_nan=False) + "\n")
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self) -> None:
        self.f.close()


# --------------------------------------------------------------------------------------------------- progress
def _hms(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class ProgressBar:
    """One-line text progress on a stream: done/total, failures, elapsed time and ETA [min:s]."""

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True, width: int = 28):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.total, self.done, self.failed, self.width = total, done, 0, width
        self.start_done, self.t0 = done, time.perf_counter()

    def update(self, ok: bool) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.draw()

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        run = self.done - self.start_done
        eta = "?" if run == 0 else _hms(el / run * (self.total - self.done))
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(frac * self.width)
        return (f"[{bar:<{self.width}}] {self.done}/{self.total} points, {self.failed} failed, "
                f"{_hms(el)} elapsed, ETA {eta}")

    def draw(self) -> None:
        if self.enabled:
            self.stream.write("\r" + self.line() + "\x1b[K")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------------------------------- engine
def _failed_record(task: Task, point: dict, index: int, error: str) -> dict:
    """The record of a point that could not be evaluated at all (its worker died)."""
    return {"id": point_id(task, point), "index": index, "point": point, "status": "failed", "metrics": None,
            "error": error, "traceback": None, "wall_s": None, "pid": None, "host": None,
            "finished": datetime.now(timezone.utc).isoformat(timespec="milliseconds")}


def _local_backend(jobs, workers: int, on_record) -> None:
    """Run ``jobs`` [(task, point, index)] on a pool of ``workers`` processes (spawned, so the parent's threads
    and state never leak into them); call ``on_record(rec)`` in the parent as each point finishes."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    pending = {job[2]: job for job in jobs}  # index -> (task, point, index)
    restarts = 0
    while pending:
        broken = False
        pool = ProcessPoolExecutor(max_workers=min(workers, len(pending)),
                                   mp_context=multiprocessing.get_context("spawn"))
        try:
            futs = {pool.submit(evaluate, *job): i for i, job in pending.items()}
            live = set(futs)
            while live:
                done, live = wait(live, return_when=FIRST_COMPLETED)
                for f in done:
                    try:
                        rec = f.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    pending.pop(futs[f])
                    on_record(rec)
        except BaseException:  # Ctrl-C or a failing writer: do not wait for the remaining points
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=True)
        if broken:
            restarts += 1
            if restarts > MAX_POOL_RESTARTS:
                for task, point, index in pending.values():
                    on_record(_failed_record(task, point, index, f"worker process died (BrokenProcessPool) "
                                             f"{restarts} times while this point was pending"))
                pending.clear()


def _dask_backend(jobs, scheduler, on_record):
    """Run ``jobs`` on a Dask distributed cluster (address or Client); call on_record(rec) as each finishes."""
    try:
        import distributed
    except ImportError:
        raise SweepError("a Dask scheduler was given but dask[distributed] is not installed "
                         "(pip install 'eecosim[dask]')") from None
    own = not isinstance(scheduler, distributed.Client)
    try:
        client = distributed.Client(scheduler) if own else scheduler  # timeout: distributed.comm.timeouts.connect
    except (OSError, TimeoutError) as exc:
        raise SweepError(f"cannot connect to the Dask scheduler {scheduler!r}: {type(exc).__name__}: {exc}") \
            from None
    try:
        futs, submitted = {}, []
        for task, point, index in jobs:
            fut = client.submit(evaluate, task, point, index, pure=False,
                                key=f"eecosim-sweep-{point_id(task, point)}-{index}")
            futs[fut.key] = (task, point, index)
            submitted.append(fut)
        for fut in distributed.as_completed(submitted):
            try:
                rec = fut.result()
            except Exception as exc:  # the worker died or the task could not be deserialized
                rec = _failed_record(*futs[fut.key], f"Dask: {type(exc).__name__}: {exc}")
            on_record(rec)
            fut.release()
    finally:
        if own:
            client.close()


def run_sweep(points: Sequence[dict], task, out_dir: str | Path, workers: int | None = None,
              scheduler=None, progress: bool = True, retry_failed: bool = False,
              meta: dict | None = None, scenario_name: str | None = None) -> list[dict]:
    """Evaluate ``task`` at every point and return one record per point, in the order of ``points``.

    ``points``: dicts of parameter overrides (SI units). ``task``: a :class:`Task`, a built-in name
    ("reference", "cosim"), a ``module:function`` or a module-level function (see the module docstring).
    ``out_dir``: where ``sweep.json`` and ``points.jsonl`` are kept; points already stored there as "ok" are not
    rerun (nor "failed" ones unless ``retry_failed``). ``workers``: local processes (default ``os.cpu_count()``),
    ignored when ``scheduler`` (Dask address or Client) is given. ``progress``: progress bar on stderr when it is
    a terminal. ``meta``: extra entries for ``sweep.json`` (e.g. the grid). A failing point does not stop the
    sweep: its record has status "failed" and the error. ``scenario_name``: shorthand for the task's scenario
    option (``scenario`` of "reference" and of custom tasks, ``system`` of "cosim"), e.g.
    ``run_sweep(points, "reference", out, scenario_name="fig12")``.
    """
    task = Task.of(task)
    if scenario_name is not None:
        opt = "system" if task.spec == BUILTIN_TASKS["cosim"] else "scenario"
        if task.options.get(opt, scenario_name) != scenario_name:
            raise SweepError(f"scenario_name {scenario_name!r} contradicts the task's {opt}={task.options[opt]!r}")
        task = Task(task.spec, {**task.options, opt: scenario_name})
        meta = {"scenario": scenario_name, **(meta or {})}
    points = [dict(p) for p in points]
    for i, p in enumerate(points):
        for k, v in p.items():
            if not isinstance(k, str):
                raise SweepError(f"point {i} {p!r}: parameter names must be strings")
            if isinstance(v, bool) or not isinstance(v, (int, float, str)):
                raise SweepError(f"point {i}: parameter {k} = {v!r} is not a number or string")
    ids = [point_id(task, p) for p in points]
    if len(set(ids)) != len(ids):
        dup = next(p for p, i in zip(points, ids) if ids.count(i) > 1)
        raise SweepError(f"point {dup!r} appears more than once in the sweep")
    if workers is not None and workers < 1:
        raise SweepError(f"workers must be >= 1, got {workers}")
    func = task.function()  # fail early, in the parent, if the task cannot be imported

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        return _run_locked(points, ids, task, func, out, workers, scheduler, progress, retry_failed, meta)
    finally:
        lock.close()


def _lock(out: Path):
    """An exclusive lock on ``out/.lock`` (released when the process ends, even by SIGKILL)."""
    f = open(out / ".lock", "a")
    try:
        import fcntl
    except ImportError:  # not POSIX: no lock
        return f
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SweepError(f"another sweep is running in {out} (it holds {out / '.lock'})") from None
    return f


def _run_locked(points, ids, task, func, out, workers, scheduler, progress, retry_failed, meta):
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
    from .results import package_versions

    _write_json_atomic(sweep_path, {**task.key(), **(meta or {}), "n_points": len(points), "points": points,
                                    "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                                    "backend": "dask" if scheduler is not None else "processes",
                                    "scheduler": scheduler if isinstance(scheduler, str) else
                                    (None if scheduler is None else str(getattr(scheduler, "scheduler", ""))),
                                    "workers": None if scheduler is not None else (workers or os.cpu_count()),
                                    "versions": package_versions()})

    # resume: repair a torn last line, keep one record per id, drop failed ones that are retried
    records = read_records(out, repair=True)
    latest = _latest(records)
    wanted = set(ids)
    keep = {i: r for i, r in latest.items() if r["status"] == "ok" or not (retry_failed and i in wanted)}
    if len(keep) != len(records):
        _rewrite_records(out / POINTS_FILE, [r for r in records if keep.get(r["id"]) is r])
    results: dict[str, dict] = {i: keep[i] for i in ids if i in keep}
    jobs = [(task, p, n) for n, (p, i) in enumerate(zip(points, ids)) if i not in results]

    bar = ProgressBar(len(points), done=len(results), enabled=progress)
    bar.failed = sum(1 for r in results.values() if r["status"] != "ok")
    if jobs:
        prep = getattr(func, "prepare", None)
        if callable(prep):
            prep(**task.options)
        store = _Store(out / POINTS_FILE)
        bar.draw()

        def on_record(rec):
            store.append(rec)
            results[rec["id"]] = rec
            bar.update(rec["status"] == "ok")

        try:
            if scheduler is not None:
                _dask_backend(jobs, scheduler, on_record)
            else:
                _local_backend(jobs, workers or os.cpu_count() or 1, on_record)
        finally:
            store.close()
            bar.close()
    return [results[i] for i in ids]


def load_results(out_dir: str | Path):
    """The stored points of ``out_dir`` as a pandas DataFrame, one row per point (its latest record).

    Columns: the parameters (names as in the points), the metrics (units in :data:`harness.metrics.UNITS`),
    then ``status``, ``error``, ``wall_s`` [s], ``pid``, ``host``, ``id``. Rows follow the point list of
    ``sweep.json`` where the point is in it, then file order.
    """
    import pandas as pd

    out = Path(out_dir)
    if not (out / POINTS_FILE).exists():
        raise SweepError(f"{out} holds no {POINTS_FILE}: not a sweep folder, or no point has finished yet")
    latest = _latest(read_records(out))
    order: dict[str, int] = {}
    try:
        sw = json.loads((out / SWEEP_FILE).read_text())
        task = Task(sw["task"], sw.get("options") or {})
        order = {point_id(task, p): n for n, p in enumerate(sw.get("points", []))}
    except (OSError, ValueError, KeyError, SweepError):
        pass
    recs = sorted(latest.values(), key=lambda r: order.get(r["id"], len(order)))
    params = list(dict.fromkeys(k for r in recs for k in r["point"]))
    mkeys = list(dict.fromkeys(k for r in recs for k in (r.get("metrics") or {})))
    rows = []
    for r in recs:
        row = {k: r["point"].get(k) for k in params}
        m = r.get("metrics") or {}
        row.update({k: m.get(k) for k in mkeys})
        row.update(status=r["status"], error=r.get("error"), wall_s=r.get("wall_s"), pid=r.get("pid"),
                   host=r.get("host"), id=r["id"])
        rows.append(row)
    return pd.DataFrame(rows, columns=params + mkeys + ["status", "error", "wall_s", "pid", "host", "id"])


def format_results(records: Sequence[dict], max_rows: int = 20,
                   columns: Sequence[str] = ("peak_contact_force", "peak_robot_force", "mode")) -> str:
    """A short text table of sweep records: parameters, a few metrics, status (first/last rows if many)."""
    if not records:
        return "(no points)"
    params = list(dict.fromkeys(k for r in records for k in r["point"]))
    head = params + list(columns) + ["status"]

    def cell(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)

    rows = []
    for r in records:
        m = r.get("metrics") or {}
        rows.append([cell(r["point"].get(k)) for k in params] + [cell(m.get(c)) for c in columns]
                    + [r["status"] if r["status"] == "ok" else f"failed: {(r.get('error') or '')[:60]}"])
    shown = rows if len(rows) <= max_rows else rows[:max_rows // 2] + [None] + rows[-(max_rows // 2):]
    w = [max([len(h)] + [len(row[i]) for row in rows]) for i, h in enumerate(head[:-1])]
    lines = ["  ".join(h.rjust(w[i]) for i, h in enumerate(head[:-1])) + "  status"]
    for row in shown:
        if row is None:
            lines.append(f"  ... {len(rows) - 2 * (max_rows // 2)} more points ...")
        else:
            lines.append("  ".join(c.rjust(w[i]) for i, c in enumerate(row[:-1])) + "  " + row[-1])
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------- CLI plan
def plan_sweep(system: str, grid_items: Sequence[str], reference: bool = False, step: float | None = None,
               out: str | Path | None = None) -> tuple[Task, list[dict], dict, Path]:
    """Task, points, sweep.json metadata and output folder of ``eecosim sweep SYSTEM --grid ...``.

    ``system``: a scenario name (grid parameters are paper symbols, SI units) or a system file (grid
    parameters are ``comp.var``). ``reference``: use the monolithic solver (scenario names only) instead of
    co-simulation. ``step`` [s]: communication step of the co-simulation. ``out``: output folder (default
    ``sweeps/SYSTEM-TASK-HASH``, the hash of task and grid). Grid names are checked here, values per point.
    """
    import dataclasses

    from models.params import Params
    from models.scenarios import SCENARIO_NAMES

    grid = parse_grid(grid_items)
    is_file = Path(system).suffix.lower() in (".toml", ".ssp", ".ssd") or Path(system).exists()
    if not is_file and system not in SCENARIO_NAMES:
        raise SweepError(f"{system!r} is neither a scenario ({', '.join(SCENARIO_NAMES)}) nor a system file")
    if reference:
        if is_file:
            raise SweepError(f"--reference needs a scenario name ({', '.join(SCENARIO_NAMES)}), not the system "
                             f"file {system!r}")
        if step is not None:
            raise SweepError("--step applies to co-simulation, not to --reference")
        task = Task("reference", {"scenario": system})
    else:
        task = Task("cosim", {"system": str(Path(system).resolve()) if is_file else system, "step": step})
    if is_file:
        from .scenarios import find_system

        sysm = find_system(system)
        comps = {c.name for c in sysm.components}
        for name in grid:
            comp, dot, var = name.partition(".")
            if not dot or not var:
                raise SweepError(f"grid parameter {name!r}: a system file's parameters are component.variable "
                                 f"(components: {', '.join(sorted(comps))})")
            if comp not in comps:
                raise SweepError(f"grid parameter {name!r}: no component {comp!r} in {system} "
                                 f"(components: {', '.join(sorted(comps))})")
    else:
        known = {f.name for f in dataclasses.fields(Params)}
        for name in grid:
            if name not in known:
                raise SweepError(f"grid parameter {name!r} is not a parameter of scenario {system} "
                                 f"(paper symbols: {', '.join(sorted(known))})")
    points = grid_points(grid)
    meta = {"system": system, "scenario": None if is_file else system, "grid": grid,
            "command": "eecosim sweep " + " ".join([system, "--grid", *grid_items]
                                                   + (["--reference"] if reference else []))}
    if out is None:
        h = hashlib.sha256(json.dumps({**task.key(), "grid": grid}, sort_keys=True).encode()).hexdigest()[:8]
        kind = "reference" if reference else "cosim"
        out = Path("sweeps") / f"{Path(system).stem if is_file else system}-{kind}-{h}"
    return task, points, meta, Path(out)
