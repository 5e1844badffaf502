"""Parameter sweeps: evaluate a task at many points in parallel, store each result as it finishes, resume.

A sweep is a list of *points* -- dicts of parameter overrides, e.g. ``{"V_c": 0.2, "m_t": 0.5}`` (paper symbols,
SI units: m/s, kg, ...) or ``{"ee.m_t": 0.5}`` (component.variable of a system file) -- and a :class:`Task`
that maps one point to a dict of JSON-able results (normally the collision metrics of :mod:`harness.paper.metrics`).

Built-in tasks (module-level functions, so they pickle to worker processes and Dask workers):

* :func:`reference_task` -- ``scenario(name, **point)`` solved by the monolithic reference solver, then metrics.
* :func:`cosim_task` -- the scenario's co-simulation system (paper symbols) or a system file with
  ``comp.var`` overrides, co-simulated with the FMUs, then metrics.

Any ``module:function`` taking ``(point, **options)`` and returning a dict can be a task too
(``Task("mypkg.study:evaluate", {"h": 1e-3})``); an optional attribute ``prepare`` on that function, a callable
taking ``**options``, is run once in the parent before any point is dispatched (``cosim_task`` builds the FMUs
there, so workers never build concurrently).

Backends: a local pool of ``workers`` spawned processes (default ``os.cpu_count()``; :mod:`harness.studies.pool`), or a
Dask distributed cluster when ``scheduler`` is given (address ``tcp://host:port`` or a ``distributed.Client``).
The parent process is the only writer of the results, so every backend produces the same files; the metrics do
not depend on the backend (the tasks are deterministic).

Isolation (local pool, FAULTS.md §7): a point that raises, hangs, segfaults or eats memory fails alone; the rest
of the sweep completes. ``timeout_s`` [s] kills a point's worker after that much wall time (category
``timeout``, with the last simulated time the task reported), a worker killed by a signal gives
``crash(SIGSEGV)``, ``crash(SIGABRT)``, ..., ``memory_limit_mb`` [MB] caps each worker's address space
(``oom``); such infrastructure failures are retried ``retries`` times (default 1) on a new worker. A worker
whose point ended ``fatal`` (an FMU returned Fatal) is retired. On Dask a worker that dies becomes a failed
record (``crash(worker lost)``) of that point only; timeouts and memory limits there are Dask's settings.

Failure categories (``record["category"]``; None for "ok"): ``model_error``, ``fatal``, ``terminated_by_fmu``,
``non_finite``, ``timeout``, ``crash(SIGNAL)``, ``oom``, ``config_error``, ``load_error``, ``output_error``
(from :func:`harness.engine.errors.outcome_of`; any other exception of a task is a ``model_error``).

Preflight, once per sweep, before any point runs: the output folder is created and written to (a trial write;
an unwritable folder is a :class:`SweepError` naming it), the point table is checked (every bad value listed at
once: NaN, inf, non-numbers), and a task's optional ``preflight(points, **options)`` attribute is called --
``cosim_task`` checks every FMU of the system there (archive, modelDescription.xml, binary for this platform),
so a broken FMU fails the sweep before it starts. Points can come from a CSV table (:func:`points_from_csv`).

Storage in ``out_dir``:

* ``sweep.json`` -- written (atomically) at the start of every run: task, options, grid, scenario/system, the
  point list, package versions, start time, isolation settings.
* ``points.jsonl`` -- one JSON object per finished point, appended, flushed and fsynced as soon as the point
  finishes: ``id`` (stable hash of task + options + point), ``index`` (position in the point list of the run that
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

import collections
import csv
import functools
import hashlib
import importlib
import importlib.util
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

from harness.engine.errors import ConfigError, OutputError, outcome_of

POINTS_FILE = "points.jsonl"
SWEEP_FILE = "sweep.json"
WORK_DIR = "work"
DEFAULT_RETRIES = 1
TRACEBACK_LINES = 12
BUILTIN_TASKS = {"reference": "harness.studies.sweep:reference_task", "cosim": "harness.studies.sweep:cosim_task"}


class SweepError(ConfigError):
    """A bad grid, task or output folder; the message names the grid item, task or file at fault."""


class SweepStorageError(OutputError, OSError):
    """A sweep result could not be stored (disk full, I/O error); names the file. Earlier records are intact.
    ``errno`` is the failing call's, ``path`` the file."""

    def __init__(self, err: int | None, message: str, path: str = ""):
        super().__init__(message)
        self.errno, self.path = err, path

    def __str__(self) -> str:
        return self.args[0]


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
        return {"task": self.spec, "options": self.options, "code": code_version(self.spec)}


_ROOT = Path(__file__).resolve().parents[2]


def _files_digest(files) -> str:
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(str(Path(f).name).encode() + b"\0" + Path(f).read_bytes() + b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=None)
def code_version(spec: str) -> str:
    """16 hex digits naming the code a task's results depend on, part of every point id (FAULTS.md §7.1): a
    changed FMU, model or master gives new ids, so a resumed sweep never mixes results of two code versions.
    The reference task: the models; tasks of this package: the FMUs' sources (models included, see
    fmus.build.source_hash) and the harness; other tasks: their module's file."""
    mod = spec.partition(":")[0]
    models = list((_ROOT / "models").glob("*.py"))
    if spec == BUILTIN_TASKS["reference"]:
        return _files_digest(models)[:16]
    if mod.startswith("harness."):
        from fmus.build import source_hash

        return hashlib.sha256((source_hash() + _files_digest(models + sorted((_ROOT / "harness").rglob("*.py"))))
                              .encode()).hexdigest()[:16]
    try:
        origin = importlib.util.find_spec(mod).origin
        return _files_digest([origin])[:16] if origin and Path(origin).is_file() else ""
    except (ImportError, AttributeError, ValueError):
        return ""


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

    from harness.paper.metrics import compute_metrics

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

    from harness.engine.run import apply_overrides, run_system
    from harness.paper.scenarios import RECOMMENDED_STEP, find_system, scenario_system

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
    from harness.studies.pool import progress_observers

    return completed(run_system(sysm, observers=progress_observers())).metrics()


def completed(result):
    """``result`` of :func:`harness.engine.run.run_system` if the run went to its stop time; raises
    :class:`harness.engine.errors.TerminatedByFmu` if an FMU ended it early (FAULTS §8 #20: not a success), so the
    sweep records the point as failed with category ``terminated_by_fmu``."""
    if getattr(result, "status", "complete") == "terminated_by_fmu":
        from harness.engine.errors import TerminatedByFmu

        tb = result.meta.get("terminated_by") or {}
        raise TerminatedByFmu(f"{tb.get('message') or 'an FMU ended the run'} (results up to t = "
                              f"{result.meta.get('last_time')} s)", component=tb.get("component") or "",
                              fmu=tb.get("fmu") or "", time=tb.get("time"))
    return result


def _prepare_cosim(**options) -> None:
    """Build the FMUs once, in the parent, before points are dispatched."""
    from fmus.build import ensure_fmus

    ensure_fmus()


def _preflight_cosim(points, system: str = "fig5", step: float | None = None, algorithm: str | None = None) -> None:
    """Check every FMU of the system once (archive, modelDescription.xml, binary for this platform)."""
    from models.scenarios import SCENARIO_NAMES

    from harness.paper.scenarios import find_system, scenario_system

    if system in SCENARIO_NAMES and not Path(system).exists():
        sysm = scenario_system(system)
    else:
        sysm = find_system(system)
    problems = []
    for c in sysm.components:
        path = sysm.fmu_path(c)
        try:
            check_fmu(path)
        except Exception as exc:
            problems.append(f"component {c.name}: {type(exc).__name__}: {exc}")
    if problems:
        raise SweepError(f"sweep preflight of system {system}: {len(problems)} FMU(s) cannot be used; no point "
                         "was run", problems)


cosim_task.prepare = _prepare_cosim
cosim_task.preflight = _preflight_cosim


def check_fmu(path: str | Path) -> None:
    """Preflight check of one FMU (file or extracted folder) without loading its binary: the archive is safe,
    modelDescription.xml reads, and the binary for this platform is where ``modelIdentifier`` says. Raises the
    loader's errors (:class:`harness.engine.errors.FmuLoadError` and subclasses) naming the file."""
    from harness.engine.errors import UnsupportedFmu
    from harness.engine.loader import check_archive, read_description

    path = Path(path)
    names = None
    if not path.is_dir():
        names = {i.filename for i in check_archive(path)}
    md = read_description(path)
    kind = md.coSimulation or md.modelExchange
    if kind is None:
        raise UnsupportedFmu(f"{path}: neither co-simulation nor Model Exchange")
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    fmi3 = str(md.fmiVersion).startswith("3")
    plat = platform_tuple if fmi3 else platform
    want = f"binaries/{plat}/{kind.modelIdentifier}{sharedLibraryExtension}"
    have = (path / want).is_file() if names is None else want in names
    if not have:
        found = sorted({n.split("/")[1] for n in (names or []) if n.startswith("binaries/") and n.count("/") >= 2})
        raise UnsupportedFmu(f"{path}: no {want} (platforms in the FMU: {', '.join(found) or 'none'})")


def failure_category(exc: BaseException) -> str:
    """The failure category of a point whose task raised ``exc`` (see the module docstring)."""
    cat = outcome_of(exc)
    if cat == "failed" and isinstance(exc, OutputError):
        return "output_error"  # the task could not write its own results (disk full, unwritable folder)
    if cat == "failed":
        try:
            from models.params import ParameterError
        except ImportError:  # pragma: no cover
            ParameterError = ()
        return "config_error" if isinstance(exc, ParameterError) else "model_error"
    return cat


def evaluate(task: Task, point: dict, index: int = -1) -> dict:
    """Run ``task`` at ``point`` and return the record stored for it (never raises for an error of the task)."""
    t0 = time.perf_counter()
    rec = {"id": point_id(task, point), "index": index, "point": point, "status": "ok", "category": None,
           "metrics": None, "error": None, "traceback": None}
    try:
        out = task.function()(dict(point), **task.options)
        if not isinstance(out, dict):
            raise TypeError(f"task {task.spec} returned {type(out).__name__}, expected a dict")
        rec["metrics"] = _jsonable(out)
        json.dumps(rec["metrics"], allow_nan=False)
    except Exception as exc:
        rec["status"] = "failed"
        rec["category"] = failure_category(exc)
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
    """Appends records to points.jsonl, one line each, written and fsynced before the next point is stored.

    A write that fails (ENOSPC, EIO, ...) is cut back off the file, so no torn line is left behind, and raises
    :class:`SweepStorageError` naming the file; the records before it stay as they were.
    """

    def __init__(self, path: Path):
        self.path = path
        try:
            self.fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise SweepStorageError(exc.errno, f"cannot open {path} to store sweep results: {exc.strerror}",
                                    str(path)) from None
        self.count = 0

    @staticmethod
    def _write(fd: int, data: bytes) -> int:
        return os.write(fd, data)

    def append(self, rec: dict) -> None:
        data = (json.dumps(rec, allow_nan=False) + "\n").encode()
        start = os.lseek(self.fd, 0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                n = self._write(self.fd, view)
                view = view[n:]
            os.fsync(self.fd)
        except OSError as exc:
            try:
                os.ftruncate(self.fd, start)  # no torn record: shrinking needs no free space
            except OSError:
                pass  # read_records cuts a torn last line off on resume
            why = exc.strerror or str(exc)
            raise SweepStorageError(exc.errno, f"cannot append the record of point {rec.get('id')} to "
                                    f"{self.path}: [Errno {exc.errno}] {why}; the sweep stopped, the {self.count} "
                                    f"record(s) stored by this run before it are intact; free space (or fix "
                                    f"the folder) and run the sweep again to resume", str(self.path)) from None
        self.count += 1

    def close(self) -> None:
        os.close(self.fd)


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
def _failed_record(task: Task, point: dict, index: int, error: str, category: str = "crash") -> dict:
    """The record of a point that could not be evaluated at all (its worker died)."""
    return {"id": point_id(task, point), "index": index, "point": point, "status": "failed",
            "category": category, "metrics": None, "error": error, "traceback": None, "wall_s": None,
            "pid": None, "host": None, "finished": datetime.now(timezone.utc).isoformat(timespec="milliseconds")}


def _local_backend(jobs, workers: int, on_record, *, timeout_s=None, memory_limit_mb=None,
                   retries: int = DEFAULT_RETRIES, work_dir=None) -> dict:
    """Run ``jobs`` [(task, point, index)] on :class:`harness.studies.pool.WorkerPool` (spawned workers, one point at a
    time each); call ``on_record(rec)`` in the parent as each point is settled. Returns the pool's stats."""
    from harness.studies.pool import WorkerPool

    warm = jobs[0][0].spec if jobs else None
    pool = WorkerPool(min(workers, len(jobs)) or 1, timeout_s=timeout_s, memory_limit_mb=memory_limit_mb,
                      retries=retries, work_dir=work_dir, warm=warm)
    pool.run(jobs, on_record)
    return pool.stats


def _dask_backend(jobs, scheduler, on_record, retries: int = DEFAULT_RETRIES):
    """Run ``jobs`` on a Dask distributed cluster (address or Client); call on_record(rec) as each finishes.

    A point whose worker died (Dask's KilledWorker, after Dask's own ``allowed-failures``) is resubmitted up to
    ``retries`` times, one such retry at a time: Dask blames every task that was on a dying worker, so a
    neighbour of the culprit is retried while nothing else suspect runs, and only the culprit's point ends as a
    failed record (``crash(worker lost)``)."""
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
        attempts: dict = collections.Counter()
        history: dict = collections.defaultdict(list)
        suspects: collections.deque = collections.deque()
        retrying = None  # key of the one retry in flight
        pending = distributed.as_completed(submitted)
        for fut in pending:
            job = futs.pop(fut.key)
            index = job[2]
            attempts[index] += 1
            try:
                rec = fut.result()
                if rec.get("category") in ("fatal", "oom"):
                    _restart_worker_of(client, fut)
            except Exception as exc:  # the worker died or the task could not be deserialized
                lost = type(exc).__name__ == "KilledWorker"
                if lost and attempts[index] <= retries:
                    history[index].append(f"crash(worker lost): Dask: {type(exc).__name__}: {exc}")
                    suspects.append(job)
                    rec = None
                else:
                    rec = _failed_record(*job, f"Dask: {type(exc).__name__}: {exc}",
                                         category="crash(worker lost)" if lost else "crash(dask)")
            if fut.key == retrying:
                retrying = None
            fut.release()
            if retrying is None and suspects:
                task, point, i = suspects.popleft()
                new = client.submit(evaluate, task, point, i, pure=False,
                                    key=f"eecosim-sweep-{point_id(task, point)}-{i}-retry{attempts[i]}")
                futs[new.key] = (task, point, i)
                retrying = new.key
                pending.add(new)
            if rec is not None:
                rec["attempts"] = attempts[index]
                if history[index]:
                    rec["earlier_attempts"] = history[index]
                on_record(rec)
    finally:
        if own:
            client.close()


def _restart_worker_of(client, fut) -> None:
    """Restart the Dask worker process that ran ``fut`` (FAULTS.md §1: after Fatal nothing more may be called on
    that FMU in that process, and a worker near its memory limit is not trusted either). A task it had started in
    the meantime is lost with it and comes back as a 'worker lost' point, which is retried once."""
    try:
        where = client.who_has([fut]).get(fut.key) or ()
        if where:
            client.restart_workers(list(where), timeout=60)
    except Exception as exc:  # the sweep goes on; the record says what happened
        print(f"eecosim sweep: could not restart the Dask worker after a Fatal: {type(exc).__name__}: {exc}",
              file=sys.stderr)


def check_points(points: Sequence[dict]) -> list[dict]:
    """The points as plain dicts (numpy scalars made Python numbers), after checking every value: parameter
    names are non-empty strings, values finite numbers (or strings, for tasks that take a choice). Raises one
    :class:`SweepError` listing every bad value with its point (row) and parameter (column)."""
    import numbers

    out, problems = [], []
    for i, p in enumerate(points):
        if not isinstance(p, dict):
            problems.append(f"point {i}: {p!r} is not a dict of parameter values")
            continue
        q = {}
        for k, v in p.items():
            if not isinstance(k, str) or not k.strip():
                problems.append(f"point {i}: parameter name {k!r} is not a non-empty string")
                continue
            if isinstance(v, bool) or not isinstance(v, (numbers.Real, str)):
                problems.append(f"point {i}, parameter {k}: {v!r} is not a number")
                continue
            if isinstance(v, numbers.Integral):
                v = int(v)
            elif isinstance(v, numbers.Real):
                v = float(v)
                if not math.isfinite(v):
                    problems.append(f"point {i}, parameter {k}: {v!r} is not finite")
                    continue
            q[k] = v
        out.append(q)
    if problems:
        raise SweepError(f"{len(problems)} bad value(s) in the sweep's points; no point was run", problems)
    return out


def points_from_csv(path: str | Path) -> list[dict[str, float]]:
    """A sweep's points from a CSV table: a header of parameter names, one row per point, finite numbers in SI
    units. Blank lines and lines starting with ``#`` are skipped. Every bad cell (empty, not a number, NaN,
    inf), short or long row, and bad header name is listed in one :class:`SweepError` (row and column)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepError(f"cannot read the points table {path}: {exc}") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise SweepError(f"points table {path} is empty (expected a header of parameter names and rows)")
    rows = list(csv.reader([line for _, line in lines], skipinitialspace=True))
    header = [h.strip() for h in rows[0]]
    problems = []
    for c, h in enumerate(header, 1):
        if not h:
            problems.append(f"header (line {lines[0][0]}), column {c}: no parameter name")
        elif header.index(h) != c - 1:
            problems.append(f"header (line {lines[0][0]}), column {c}: parameter {h!r} given twice")
    points = []
    for r, (cells, (line_no, _)) in enumerate(zip(rows[1:], lines[1:]), 1):
        where = f"row {r} (line {line_no})"
        if len(cells) != len(header):
            problems.append(f"{where}: {len(cells)} cell(s), the header has {len(header)}")
        point = {}
        for c, (name, cell) in enumerate(zip(header, cells), 1):
            col = f"column {c} ({name})" if name else f"column {c}"
            cell = cell.strip()
            if not cell:
                problems.append(f"{where}, {col}: empty cell")
                continue
            try:
                v = float(cell)
            except ValueError:
                problems.append(f"{where}, {col}: {cell!r} is not a number")
                continue
            if not math.isfinite(v):
                problems.append(f"{where}, {col}: {cell!r} is not finite")
                continue
            point[name] = v
        points.append(point)
    if not points and not problems:
        raise SweepError(f"points table {path} has a header but no rows")
    if problems:
        raise SweepError(f"points table {path}: {len(problems)} problem(s); no point was run", problems)
    return points


def run_sweep(points: Sequence[dict], task, out_dir: str | Path, workers: int | None = None,
              scheduler=None, progress: bool = True, retry_failed: bool = False,
              meta: dict | None = None, scenario_name: str | None = None, *, timeout_s: float | None = None,
              memory_limit_mb: float | None = None, retries: int = DEFAULT_RETRIES) -> list[dict]:
    """Evaluate ``task`` at every point and return one record per point, in the order of ``points``.

    ``points``: dicts of parameter overrides (SI units), or a CSV file (:func:`points_from_csv`). ``task``: a
    :class:`Task`, a built-in name ("reference", "cosim"), a ``module:function`` or a module-level function (see
    the module docstring). ``out_dir``: where ``sweep.json`` and ``points.jsonl`` are kept; points already stored
    there as "ok" are not rerun (nor "failed" ones unless ``retry_failed``). ``workers``: local processes
    (default ``os.cpu_count()``), ignored when ``scheduler`` (Dask address or Client) is given. ``progress``:
    progress bar on stderr when it is a terminal. ``meta``: extra entries for ``sweep.json`` (e.g. the grid). A
    failing point does not stop the sweep: its record has status "failed", a ``category`` and the error.
    ``scenario_name``: shorthand for the task's scenario option (``scenario`` of "reference" and of custom
    tasks, ``system`` of "cosim"), e.g. ``run_sweep(points, "reference", out, scenario_name="fig12")``.
    ``timeout_s`` [s]: wall-clock limit per point; ``memory_limit_mb`` [MB]: address-space limit per worker;
    ``retries``: extra attempts for a point that ended in crash/timeout/oom (local pool only, see
    :mod:`harness.studies.pool`).
    """
    task = Task.of(task)
    if scenario_name is not None:
        opt = "system" if task.spec == BUILTIN_TASKS["cosim"] else "scenario"
        if task.options.get(opt, scenario_name) != scenario_name:
            raise SweepError(f"scenario_name {scenario_name!r} contradicts the task's {opt}={task.options[opt]!r}")
        task = Task(task.spec, {**task.options, opt: scenario_name})
        meta = {"scenario": scenario_name, **(meta or {})}
    if isinstance(points, (str, Path)):
        meta = {"points_file": str(points), **(meta or {})}
        points = points_from_csv(points)
    points = check_points(points)
    ids = [point_id(task, p) for p in points]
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
    func = task.function()  # fail early, in the parent, if the task cannot be imported

    out = Path(out_dir)
    _preflight_folder(out)
    lock = _lock(out)
    try:
        return _run_locked(points, ids, task, func, out, workers, scheduler, progress, retry_failed, meta,
                           {"timeout_s": timeout_s, "memory_limit_mb": memory_limit_mb, "retries": retries})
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
    return f


def _run_locked(points, ids, task, func, out, workers, scheduler, progress, retry_failed, meta, isolation):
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
    from harness.engine.results import package_versions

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

    bar = ProgressBar(len(points), done=len(results), enabled=progress)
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


def load_results(out_dir: str | Path):
    """The stored points of ``out_dir`` as a pandas DataFrame, one row per point (its latest record).

    Columns: the parameters (names as in the points), the metrics (units in :data:`harness.paper.metrics.UNITS`),
    then ``status``, ``category`` (failure category, None for "ok"), ``error``, ``wall_s`` [s], ``pid``, ``host``, ``id``. Rows follow the point list of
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
        row.update(status=r["status"], category=r.get("category"), error=r.get("error"), wall_s=r.get("wall_s"),
                   pid=r.get("pid"), host=r.get("host"), id=r["id"])
        rows.append(row)
    return pd.DataFrame(rows, columns=params + mkeys + ["status", "category", "error", "wall_s", "pid", "host",
                                                        "id"])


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
                    + [r["status"] if r["status"] == "ok" else
                       f"failed ({r.get('category') or '?'}): {(r.get('error') or '')[:60]}"])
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
def plan_sweep(system: str, grid_items: Sequence[str] | None, reference: bool = False, step: float | None = None,
               out: str | Path | None = None, points_file: str | Path | None = None) \
        -> tuple[Task, list[dict], dict, Path]:
    """Task, points, sweep.json metadata and output folder of ``eecosim sweep SYSTEM --grid ...`` (or
    ``--points FILE.csv``).

    ``system``: a scenario name (grid parameters are paper symbols, SI units) or a system file (grid
    parameters are ``comp.var``). ``grid_items``: the ``--grid`` items; ``points_file``: a CSV table of points
    instead (:func:`points_from_csv`; every bad cell is reported at once). ``reference``: use the monolithic
    solver (scenario names only) instead of co-simulation. ``step`` [s]: communication step of the
    co-simulation. ``out``: output folder (default ``sweeps/SYSTEM-TASK-HASH``, the hash of task and grid or
    points). Parameter names are checked here, values per point.
    """
    import dataclasses

    from models.params import Params
    from models.scenarios import SCENARIO_NAMES

    if grid_items and points_file is not None:
        raise SweepError("give the points as --grid items or as a --points table, not both")
    if points_file is not None:
        points = points_from_csv(points_file)
        names = list(dict.fromkeys(k for p in points for k in p))
        grid = None
        what = f"points table {points_file}: column"
    else:
        grid = parse_grid(grid_items or [])
        names = list(grid)
        what = "grid parameter"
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
        from harness.paper.scenarios import find_system

        sysm = find_system(system)
        comps = {c.name for c in sysm.components}
        for name in names:
            comp, dot, var = name.partition(".")
            if not dot or not var:
                raise SweepError(f"{what} {name!r}: a system file's parameters are component.variable "
                                 f"(components: {', '.join(sorted(comps))})")
            if comp not in comps:
                raise SweepError(f"{what} {name!r}: no component {comp!r} in {system} "
                                 f"(components: {', '.join(sorted(comps))})")
    else:
        known = {f.name for f in dataclasses.fields(Params)}
        for name in names:
            if name not in known:
                raise SweepError(f"{what} {name!r} is not a parameter of scenario {system} "
                                 f"(paper symbols: {', '.join(sorted(known))})")
    if grid is not None:
        points = grid_points(grid)
        source = ["--grid", *grid_items]
    else:
        source = ["--points", str(points_file)]
    meta = {"system": system, "scenario": None if is_file else system, "grid": grid,
            "command": "eecosim sweep " + " ".join([system, *source] + (["--reference"] if reference else []))}
    if points_file is not None:
        meta["points_file"] = str(points_file)
    if out is None:
        key = {"grid": grid} if grid is not None else {"points": points}
        h = hashlib.sha256(json.dumps({**task.key(), **key}, sort_keys=True).encode()).hexdigest()[:8]
        kind = "reference" if reference else "cosim"
        out = Path("sweeps") / f"{Path(system).stem if is_file else system}-{kind}-{h}"
    return task, points, meta, Path(out)
