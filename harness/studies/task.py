"""Tasks of a study: what is evaluated at each point, the point's id, and its record.

A :class:`Task` names a module-level function ``module:function`` taking ``(point, **options)`` and returning a
dict of JSON-able results, plus the options passed with every point. It pickles by name to worker processes and
Dask workers. Short names are aliases: registered with :func:`register_task` or through the ``eecosim.tasks``
entry point group of installed packages (the paper's "reference" and "cosim" are).

A task function may carry these attributes: ``prepare(**options)`` (run once in the parent before any point),
``preflight(points, **options)`` (checks before any point), ``code_version()`` (a string naming the code its
results depend on; default: a digest of the function's module file) and ``scenario_option`` (the option that
``run_sweep(..., scenario_name=...)`` sets; default "scenario").

The point id (:func:`point_id`) hashes task, options, code version and point, so a resumed sweep never reuses a
point computed by other code (docs/faults.md §7.1).
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import json
import math
import os
import socket
import threading
import time
import traceback
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Callable

from eecosim.engine.errors import OutputError, TerminatedByFmu, outcome_of
from eecosim.studies.errors import SweepError

TASK_ENTRY_POINTS = "eecosim.tasks"
DEFAULT_RETRIES = 1    # extra attempts of a point whose worker crashed, timed out or ran out of memory

_lock = threading.Lock()
_aliases: dict[str, str] = {}          # short name -> module:function
_renamed: dict[str, str] = {}          # old module -> new module (stored specs of earlier versions resolve)
# the top-level packages of versions before the one namespace -> their modules under eecosim (stored sweeps)
_LEGACY_PACKAGES = {"harness": "eecosim", "models": "eecosim.models", "fmus": "eecosim.fmus"}
_config_errors: list[type] = []        # exception types of tasks that mean a bad point, not a failed model
_entry_points_read = False


def register_task(name: str, spec: str) -> None:
    """Let ``name`` stand for the task ``module:function``."""
    if ":" not in spec:
        raise SweepError(f"task alias {name!r}: {spec!r} is not module:function")
    with _lock:
        _aliases[name] = spec


def rename_module(old: str, new: str) -> None:
    """Task specs of module ``old`` (stored in sweep folders of an earlier version) mean module ``new``."""
    with _lock:
        _renamed[old] = new


def register_config_error(cls: type) -> None:
    """A task raising ``cls`` failed for a bad point (category ``config_error``), not a model error."""
    with _lock:
        if cls not in _config_errors:
            _config_errors.append(cls)


def task_aliases() -> dict[str, str]:
    global _entry_points_read
    with _lock:
        if not _entry_points_read:
            _entry_points_read = True
            for ep in metadata.entry_points(group=TASK_ENTRY_POINTS):
                _aliases.setdefault(ep.name, ep.value)
        return dict(_aliases)


def canonical_spec(spec: str) -> str:
    """``spec`` with an alias expanded and a renamed module replaced."""
    spec = task_aliases().get(spec, spec)
    mod, colon, name = spec.partition(":")
    top, dot, rest = mod.partition(".")
    if top in _LEGACY_PACKAGES:
        mod = _LEGACY_PACKAGES[top] + dot + rest
    with _lock:
        mod = _renamed.get(mod, mod)
    return f"{mod}{colon}{name}"


def _import(spec: str):
    mod, _, name = spec.partition(":")
    obj = importlib.import_module(mod)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


TRACEBACK_LINES = 12


@dataclass(frozen=True)
class Task:
    """A task: ``spec`` is ``module:function`` (or a registered alias) and ``options`` the
    keyword arguments passed with every point. Picklable; its identity (:meth:`key`) goes into every point id."""

    spec: str
    options: dict = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "spec", canonical_spec(self.spec))
        object.__setattr__(self, "options", dict(self.options))
        if ":" not in self.spec:
            raise SweepError(f"task {self.spec!r}: expected module:function or one of "
                             f"{', '.join(sorted(task_aliases())) or '(no aliases registered)'}")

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
        try:
            obj = _import(self.spec)
        except (ImportError, AttributeError) as exc:
            raise SweepError(f"task {self.spec!r} cannot be imported: {type(exc).__name__}: {exc}") from None
        if not callable(obj):
            raise SweepError(f"task {self.spec!r} is not callable")
        return obj

    def key(self) -> dict:
        return {"task": self.spec, "options": self.options, "code": code_version(self.spec)}


def files_digest(files) -> str:
    """SHA-256 (hex) of the names and contents of ``files`` (sorted)."""
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(str(Path(f).name).encode() + b"\0" + Path(f).read_bytes() + b"\0")
    return h.hexdigest()


def code_version(spec: str) -> str:
    """16 hex digits naming the code a task's results depend on, part of every point id (docs/faults.md §7.1): the
    task function's ``code_version()`` where it has one, else a digest of its module's file ("" where the
    module cannot be found).

    A task's own hook is asked every time: what it names may depend on the environment (the paper's
    co-simulation task names the FMU kind ``$EECOSIM_FMUS`` selects), and a parent that kept an answer from
    before a change would compute other ids than its workers. Hooks cache what is costly themselves; the module
    digest is cached here (``code_version.cache_clear()`` forgets it)."""
    try:
        fn = _import(spec)
    except (ImportError, AttributeError, ValueError):
        fn = None
    own = getattr(fn, "code_version", None)
    if callable(own):
        return str(own())[:16]
    return _module_digest(spec.partition(":")[0])


@functools.lru_cache(maxsize=None)
def _module_digest(module: str) -> str:
    try:
        origin = importlib.util.find_spec(module).origin
        return files_digest([origin])[:16] if origin and Path(origin).is_file() else ""
    except (ImportError, AttributeError, ValueError):
        return ""


code_version.cache_clear = _module_digest.cache_clear


def point_id(task: Task, point: dict) -> str:
    """Stable id of a point under a task: 16 hex digits of SHA-256 of the canonical JSON of task, options, point."""
    return point_ids(task, [point])[0]


def point_ids(task: Task, points) -> list[str]:
    """:func:`point_id` of each of ``points``, the task's key (its code version) asked once for all of them."""
    key = task.key()
    return [hashlib.sha256(json.dumps({**key, "point": p}, sort_keys=True, separators=(",", ":")).encode())
            .hexdigest()[:16] for p in points]


def completed(result):
    """``result`` of :func:`eecosim.engine.run.run_system` if the run went to its stop time; raises
    :class:`eecosim.engine.errors.TerminatedByFmu` if an FMU ended it early (docs/faults.md §8 #20: not a success), so the
    sweep records the point as failed with category ``terminated_by_fmu``."""
    if getattr(result, "status", "complete") == "terminated_by_fmu":
        tb = result.meta.get("terminated_by") or {}
        raise TerminatedByFmu(f"{tb.get('message') or 'an FMU ended the run'} (results up to t = "
                              f"{result.meta.get('last_time')} s)", component=tb.get("component") or "",
                              fmu=tb.get("fmu") or "", time=tb.get("time"))
    return result


def failure_category(exc: BaseException) -> str:
    """The failure category of a point whose task raised ``exc`` (see the module docstring)."""
    cat = outcome_of(exc)
    if cat == "crash" and getattr(exc, "category", None):
        return exc.category   # an isolated FMU's host process died: crash(SIGSEGV), crash(exit 3)
    if cat == "failed" and isinstance(exc, OutputError):
        return "output_error"  # the task could not write its own results (disk full, unwritable folder)
    if cat == "failed":
        return "config_error" if isinstance(exc, tuple(_config_errors)) else "model_error"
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


def failed_record(task: Task, point: dict, index: int, error: str, category: str = "crash") -> dict:
    """The record of a point that could not be evaluated at all (its worker died)."""
    return {"id": point_id(task, point), "index": index, "point": point, "status": "failed",
            "category": category, "metrics": None, "error": error, "traceback": None, "wall_s": None,
            "pid": None, "host": None, "finished": datetime.now(timezone.utc).isoformat(timespec="milliseconds")}
