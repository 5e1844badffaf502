"""The sweep's local worker pool: one point at a time per worker process (short points: the next one waiting in
its pipe), each failure confined to its point.

Design (docs/faults.md §7): the parent schedules and is the only writer of the index; workers are separate
processes (never forked from the parent: a pythonfmu FMU has started an interpreter thread there; never threads:
one GIL and a deadlock history) that live for many points, so a point costs no Python start-up. Where the platform
has it (Linux, macOS) they are forked by multiprocessing's ``forkserver``: a clean process of its own, started once
per parent process, that has imported the engine (:data:`PRELOAD`) and never loads an FMU, so a worker starts in
milliseconds instead of a fresh interpreter's second of imports (a sweep's first pool, a pool per generation of a
design search, a worker replacing one that crashed). A worker takes the parent's environment variables as they are
when it starts (the forkserver's are those of its own start); elsewhere workers are ``spawn``-ed. The parent keeps,
per worker, the point it is evaluating and the time that point's clock started (see prefetch below), and watches the
worker's pipe and process sentinel:

* a result arrives: stored; a worker whose point ended ``fatal`` or ``oom`` exits after reporting (docs/faults.md §1:
  nothing more may be called on an FMU that returned Fatal, in that process) and a new one takes its place;
* the worker dies (a signal, or an exit without a result; a result it sent before it exited is read even when the
  parent sees the death first): the point is recorded ``crash(SIGSEGV)``,
  ``crash(SIGABRT)``, ``crash(exit N)``, or ``oom`` when it died of the memory limit; the other points are not
  touched (no ``BrokenProcessPool`` cascade) and a replacement worker is started;
* the point runs longer than ``timeout_s`` [s] wall clock: the worker is killed (SIGKILL) and the point recorded
  ``timeout`` with the last simulated time it reported (``last_t``; None for tasks that do not report).

Prefetch: for short points the round trip through the parent (the record received, the next point sent) is a
noticeable part of a point (0.35-0.65 ms of a 5 ms fig5 co-simulation point, more when the parent waits for a core
the workers use), so the parent sends a worker its next point while it still evaluates the current one (depth 2:
the current point and one in its pipe), and the worker starts it the moment it has sent its record. The policy: a
point is sent ahead to a busy worker only when (a) that worker's last completed point took less than
:data:`PREFETCH_BELOW_S` wall clock (a worker's first point is never followed by one sent ahead; a long point gains
nothing from the saved round trip, and a point sent ahead waits for the whole current point), (b) the queue holds at
least as many points as the pool has workers (at the tail the last points go to whichever worker is free first,
not to one already busy), and (c) the message (task and point, pickled) is at most :data:`PREFETCH_MAX_BYTES` (a
busy worker does not read its pipe: a send that does not fit its buffer would block the parent). An idle worker is
always handed its point first, the busy ones are sent ahead after. What it changes:

* the per-point timeout: a point sent ahead starts when its worker sends the previous record; its clock starts when
  the parent receives that record, at most the parent's latency in reading it late (the point may run that much
  longer than ``timeout_s``);
* progress: the parent resets a worker's heartbeat to NaN only when it hands a point to an idle worker; a worker
  resets it itself as it starts each point, so the current point's progress is never cleared by a point sent ahead;
* failures: the point a dead, killed (timeout) or retiring (``fatal``, ``oom``) worker was evaluating is recorded
  as before; the point sent ahead, never started, goes back to the front of the queue without counting an attempt.
  Ctrl-C kills every worker: the points in flight, those sent ahead too, are redone on resume.

``stats["prefetched"]`` counts the points sent ahead, ``stats["prefetch_returned"]`` those put back unstarted.

Progress (the heartbeat): a task reports the simulated time it reached with :func:`report_progress` or by
passing :func:`progress_observers` to :func:`eecosim.engine.run.run_system` (``cosim_task`` does); it is one store into
memory shared with the parent, so it costs nothing per step and survives a worker that hangs or is killed.

Memory: with ``memory_limit_mb`` every worker sets ``RLIMIT_AS`` (address space, soft limit) on itself. A
``MemoryError`` inside the point, an FMU Fatal whose log mentions it (:func:`eecosim.engine.errors.outcome_of`), or a
failure of a point whose peak address space rose to within :data:`eecosim.engine.processes.OOM_MARGIN` of the limit (pythonfmu reports
a MemoryError raised in the FMU only as "unknown error") is ``oom``.

Infrastructure failures (``crash(...)``, ``timeout``, ``oom``) are retried ``retries`` times (default 1) on a
fresh worker; deterministic ones (model errors, Fatal, bad input) never. Every record carries ``attempts``.

Orphans: a worker waits for work by reading its pipe and exits on EOF (the parent died), and on Linux it also
asks the kernel for SIGKILL when the process that started it dies (``prctl(PR_SET_PDEATHSIG)``), which reaches a
worker stuck in native code: the parent itself, or the forkserver, which ends when the parent does
(:func:`_leave_forkserver`). Each point runs with ``tempfile.tempdir`` set to its worker's scratch folder
``work_dir/.worker-<pid>`` (FMU extraction folders land there; made once per worker, not once per point: creating
and removing a folder per point cost 2.5-4 ms of a 10-15 ms point on a busy disk); what a successful point left
there is removed, what a failed one left is moved to ``work_dir/<point id>`` (``record["work_dir"]``), by the
worker, or by the parent when the worker died; the parent removes a gone worker's scratch folder.
"""

from __future__ import annotations

import collections
import math
import os
import select
import shutil
import signal
import socket
import time
from datetime import datetime, timezone
from pathlib import Path

from eecosim.engine.observers import Observer
from eecosim.engine.processes import death, die_with_parent, near_limit, set_limits, vm_peak_bytes
from eecosim.engine.time import seconds
from eecosim.studies.errors import SweepError
from eecosim.studies.task import Task, evaluate, point_id

#: exit code of a worker that ran out of memory while reporting its result
EXIT_OOM = 86
#: categories after which the worker process exits (its FMUs, or its heap, cannot be trusted any more)
RETIRE = ("fatal", "oom")
#: whether the parent waits on its workers' pipes and sentinels with poll(2) objects it keeps (POSIX); elsewhere it
#: uses multiprocessing's ``wait`` and ``Connection.poll``, which build a selector on every call
POLL = hasattr(select, "poll") and os.name == "posix"
#: how long a new worker may take to start (import the task) before it is killed [s]
START_TIMEOUT_S = 120.0
#: consecutive worker start failures after which the sweep gives up
MAX_START_FAILURES = 3
#: a worker is sent its next point while it still evaluates the current one (prefetch) only when its last point
#: took less than this [s] wall clock: a short point gains the parent's round trip, a long one nothing
PREFETCH_BELOW_S = 0.05
#: largest prefetch message [bytes] (task and point, pickled): a busy worker does not read its pipe, so a message
#: must fit in the pipe's buffer (8 KiB for a Unix socket pair on macOS) beside another one, or the parent's send
#: would block until the worker's current point ends (no timeouts enforced meanwhile); larger jobs are not prefetched
PREFETCH_MAX_BYTES = 2048

_PROGRESS = None  # in a worker: the shared double the parent reads (simulated time reached, NaN: none)
#: what the forkserver imports before it forks workers (the engine and its numerical packages; never an FMU), and
#: the task's module too when it is one of eecosim's (a user's own task module is imported by each worker, so an
#: edited one is seen by the next sweep). The runner too: every worker imports the parent's main module again
#: (multiprocessing passes the forkserver no main path, so '__main__' in a preload does nothing), and a sweep script
#: imports the runner at its top -- with pandas, 0.35 s per worker when not preloaded
PRELOAD = ("eecosim.studies.pool", "eecosim.engine.run", "eecosim.studies.runner")


#: longest path of a Unix socket (sun_path: 108 bytes on Linux, 104 on macOS), with room for multiprocessing's
#: ``pymp-XXXXXXXX/listener-XXXXXXXX`` under the temporary folder, where the forkserver's socket goes
_SOCKET_PATH_MAX = 100
_SOCKET_NAME_LEN = len("/pymp-xxxxxxxx/listener-xxxxxxxx")


def start_method() -> str:
    """How the pool starts its workers: ``forkserver`` where multiprocessing has it and its socket fits in the
    temporary folder (a deep ``TMPDIR`` makes the socket path too long for the platform), else ``spawn``."""
    import multiprocessing
    import tempfile

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    if len(os.fsencode(tempfile.gettempdir())) + _SOCKET_NAME_LEN > _SOCKET_PATH_MAX:
        return "spawn"
    return "forkserver"


# --------------------------------------------------------------------------------------------------- in a worker
def report_progress(t: float) -> None:
    """Tell the sweep parent that the current point reached simulated time ``t`` [s] (no-op elsewhere)."""
    if _PROGRESS is not None:
        _PROGRESS.value = t


def in_worker() -> bool:
    """True inside a worker of the local sweep pool."""
    return _PROGRESS is not None


class ProgressReporter(Observer):
    """Writes each communication point's time [s] into the shared double the sweep parent reads (the compiled
    loop writes it after each of its steps itself: :attr:`shared_time`)."""

    every_point = False

    @property
    def shared_time(self):
        """The shared double itself (a ctypes c_double): the compiled loop writes each step's time into it."""
        return _PROGRESS

    def simulation_initialized(self, ex, tick):
        _PROGRESS.value = seconds(tick)

    def step_complete(self, ex, tick):
        _PROGRESS.value = seconds(tick)


def progress_observers() -> list:
    """Observers for :func:`eecosim.engine.run.run_system` that report each communication point to the sweep parent
    ([] outside a sweep worker)."""
    return [] if _PROGRESS is None else [ProgressReporter()]


def _parent_alive(parent_pid: int) -> bool:
    if os.getppid() == parent_pid:
        return True
    try:   # forked by the forkserver, whose parent is ours
        os.kill(parent_pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        pass
    return os.getppid() != 1


def _leave_forkserver() -> None:
    """In a worker the forkserver forked: close the write end of the forkserver's 'alive' pipe that CPython hands
    each of its children (it keeps the server running while any child lives). Without it a worker stuck in native
    code would keep the forkserver alive after the parent's death, and the forkserver's death is what signals it
    (PR_SET_PDEATHSIG); with it the forkserver ends with the parent, and so does every worker."""
    from multiprocessing import forkserver

    server = forkserver._forkserver
    fd = getattr(server, "_forkserver_alive_fd", None)
    if fd is not None:
        try:
            os.close(fd)
        except OSError:
            pass
        server._forkserver_alive_fd = server._forkserver_address = None   # a pool inside a task starts its own


def _worker_main(conn, progress, parent_pid: int, memory_limit_mb: float | None, warm: str | None,
                 work_root: str | None, environ: dict | None = None) -> None:
    """A worker: evaluate one point per message until told to stop or the parent goes away."""
    global _PROGRESS
    die_with_parent()
    if not _parent_alive(parent_pid):  # the parent died before the death signal was armed
        os._exit(0)
    if environ is not None:   # forked by the forkserver: the parent's environment as it is now
        import tempfile

        _leave_forkserver()
        os.environ.clear()
        os.environ.update(environ)
        tempfile.tempdir = None
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle; it stops the workers
    _PROGRESS = progress
    limit = int(memory_limit_mb * 2 ** 20) if memory_limit_mb else None
    set_limits(memory_limit_mb)
    import tempfile

    if warm:
        try:
            Task(warm).function()  # import the task now, not in the first point's time
        except Exception:
            pass  # the point reports it
    try:
        conn.send(("ready", os.getpid()))
    except (OSError, EOFError):
        os._exit(0)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent is gone
            os._exit(0)
        if msg[0] != "job":
            os._exit(0)
        _, task, point, index = msg
        progress.value = math.nan
        work = None
        if work_root:
            work = scratch_dir(work_root, os.getpid())   # absolute: FMU resource URIs need it
            try:
                work.mkdir(parents=True, exist_ok=True)   # the first point's, or after a failed point's files moved
                tempfile.tempdir = str(work)
            except OSError:
                work, tempfile.tempdir = None, None
        peak0 = vm_peak_bytes() if limit else None
        try:
            rec = evaluate(task, point, index)
            if rec["status"] != "ok":
                v = progress.value
                rec["last_t"] = None if math.isnan(v) else v
            if limit and rec["status"] != "ok" and rec.get("category") != "oom":
                peak = near_limit(peak0, limit)
                if peak is not None:
                    rec["category"] = "oom"
                    rec["error"] = (f"{rec['error']} [peak address space {peak / 2**20:.0f} MB of the "
                                    f"{limit / 2**20:.0f} MB memory limit]")
            if work is not None:
                tempfile.tempdir = None
                kept = keep_scratch(work, work_root, rec["id"], rec["status"] == "ok")
                if kept is not None:
                    rec["work_dir"] = kept
            conn.send(("record", rec))
        except MemoryError:
            os._exit(EXIT_OOM)
        except (OSError, EOFError):
            os._exit(0)
        if rec.get("category") in RETIRE:
            os._exit(0)  # no teardown: after Fatal nothing more is called on that FMU, not even at exit


def scratch_dir(work_root: str, pid: int) -> Path:
    """The scratch folder of the worker ``pid`` under ``work_root`` (its points' ``tempfile.tempdir``)."""
    return Path(work_root).resolve() / f".worker-{pid}"


def keep_scratch(work: Path, work_root: str, point: str, ok: bool) -> str | None:
    """After a point: what it left in the scratch folder ``work`` removed (``ok``) or moved to
    ``work_root/<point>`` (returned); None when it left nothing or it was removed."""
    try:
        left = list(work.iterdir())
    except OSError:
        return None
    if not left:
        return None
    if ok:
        for p in left:
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                try:
                    p.unlink()
                except OSError:
                    pass
        return None
    dest = Path(work_root).resolve() / point
    shutil.rmtree(dest, ignore_errors=True)   # left by an earlier, interrupted attempt
    try:
        os.replace(work, dest)
    except OSError:
        return str(work)
    return str(dest)


# --------------------------------------------------------------------------------------------------- the parent
def _now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class _Worker:
    def __init__(self, ctx, parent_pid, memory_limit_mb, warm, work_root):
        self.progress = ctx.RawValue("d", math.nan)
        self.conn, child = ctx.Pipe(duplex=True)
        self.proc = ctx.Process(target=_worker_main, name="eecosim-sweep-worker",
                                args=(child, self.progress, parent_pid, memory_limit_mb, warm, work_root,
                                      dict(os.environ) if ctx.get_start_method() == "forkserver" else None),
                                daemon=False)  # a task may start processes of its own
        self.t_spawn = time.monotonic()
        self.proc.start()
        child.close()
        self.ready = False
        self.t_ready = None
        self.job = None       # the point it evaluates (or was sent last when idle)
        self.t_job = None     # when that point's clock started (the per-point timeout)
        self.next = None      # the point sent ahead, waiting in its pipe (prefetch); only while job is not None
        self.last_wall = None  # how long its last completed point took, by the parent's clock [s]
        self.pid = self.proc.pid
        self._pipe_poll = self._end_poll = None
        if POLL:
            self._pipe_poll = select.poll()
            self._pipe_poll.register(self.conn.fileno(), select.POLLIN)
            self._end_poll = select.poll()   # the sentinel: readable once the process has ended
            self._end_poll.register(self.proc.sentinel, select.POLLIN)

    def last_t(self) -> float | None:
        v = self.progress.value
        return None if math.isnan(v) else v

    def readable(self) -> bool:
        """Whether a message (or the end of the pipe) waits to be read: one poll(2) on the pipe where the platform has
        it (``Connection.poll`` builds and closes a selector on every call), ``Connection.poll`` elsewhere."""
        if self._pipe_poll is None:
            return self.conn.poll()
        return bool(self._pipe_poll.poll(0))

    def alive(self) -> bool:
        """Whether the process still runs: its sentinel asked with one poll(2) where the platform has it
        (``Process.is_alive`` asks it through a new selector under forkserver), ``is_alive`` once it has ended."""
        if self._end_poll is not None and not self._end_poll.poll(0):
            return True
        return self.proc.is_alive()

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(10)

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass


class WorkerPool:
    """Runs jobs ``(task, point, index)`` on ``workers`` worker processes; see the module docstring.

    ``timeout_s``: wall-clock limit per point [s] (None: none). ``memory_limit_mb``: RLIMIT_AS of each worker
    [MB] (None: none). ``retries``: how often a point that ended in crash/timeout/oom is tried again.
    ``work_dir``: folder for the points' temporary files (None: the system's). ``warm``: a task spec the
    workers import before they report ready. ``prefetch_below_s`` [s]: a worker whose last point took less is
    sent its next point ahead (see the module docstring; 0: never). After :meth:`run`, ``stats`` holds counts
    and times (``prefetched``: points sent ahead; ``prefetch_returned``: of those, points put back in the queue
    unstarted because their worker died, retired or was killed).
    """

    def __init__(self, workers: int, *, timeout_s: float | None = None, memory_limit_mb: float | None = None,
                 retries: int = 1, work_dir: str | Path | None = None, warm: str | None = None,
                 prefetch_below_s: float = PREFETCH_BELOW_S):
        import multiprocessing

        self.n = max(1, int(workers))
        self.timeout_s, self.memory_limit_mb, self.retries = timeout_s, memory_limit_mb, max(0, int(retries))
        self.prefetch_below_s = prefetch_below_s
        self.work_dir = None if work_dir is None else str(work_dir)
        self.warm = warm
        self.ctx = multiprocessing.get_context(start_method())
        if self.ctx.get_start_method() == "forkserver":   # no effect once this process's forkserver runs
            try:
                mod = Task(warm).spec.partition(":")[0] if warm else ""
            except Exception:   # noqa: BLE001 - a bad task is reported by its points
                mod = ""
            self.ctx.set_forkserver_preload(list(PRELOAD) + ([mod] if mod.startswith("eecosim.") else []))
        self.stats = {"started": 0, "replaced": 0, "killed_timeout": 0, "died": 0, "retired": 0,
                      "start_s": [], "retried": 0, "prefetched": 0, "prefetch_returned": 0}

    # ---------------------------------------------------------------- helpers
    def _spawn(self) -> _Worker:
        import multiprocessing

        self.stats["started"] += 1
        try:
            return _Worker(self.ctx, os.getpid(), self.memory_limit_mb, self.warm, self.work_dir)
        except OSError as exc:   # the forkserver could not start (its socket): spawned workers instead
            if self.ctx.get_start_method() != "forkserver":
                raise
            self.stats["forkserver_error"] = f"{type(exc).__name__}: {exc}"
            self.ctx = multiprocessing.get_context("spawn")
            return _Worker(self.ctx, os.getpid(), self.memory_limit_mb, self.warm, self.work_dir)

    def _dead_record(self, w: _Worker, category: str, error: str) -> dict:
        task, point, index = w.job
        rec = {"id": point_id(task, point), "index": index, "point": point, "status": "failed",
               "category": category, "metrics": None, "error": error, "traceback": None,
               "wall_s": time.monotonic() - w.t_job, "pid": w.pid, "host": socket.gethostname(),
               "finished": _now_iso(), "last_t": w.last_t()}
        if self.work_dir:   # what the dead worker's point left in its scratch folder, moved to work_dir/<id>
            kept = keep_scratch(scratch_dir(self.work_dir, w.pid), self.work_dir, rec["id"], False)
            if kept is not None:
                rec["work_dir"] = kept
        return rec

    def _drop_scratch(self, w: _Worker) -> None:
        """A gone worker's scratch folder removed (what a failed point left was moved out of it before)."""
        if self.work_dir and w.pid is not None:
            shutil.rmtree(scratch_dir(self.work_dir, w.pid), ignore_errors=True)

    def _death_record(self, w: _Worker) -> dict:
        code = w.proc.exitcode
        at = "" if w.last_t() is None else f" at simulated time t = {w.last_t():.9g} s"
        if code == EXIT_OOM:
            return self._dead_record(w, "oom", f"worker process {w.pid} ran out of memory (limit "
                                     f"{self.memory_limit_mb} MB){at}")
        category, how = death(code)
        if code is not None and code < 0:
            return self._dead_record(w, category, f"worker process {w.pid} {how}{at} while evaluating this point")
        return self._dead_record(w, category, f"worker process {w.pid} {how}{at} without a result for this point")

    # ---------------------------------------------------------------- the loop
    def run(self, jobs, on_record) -> None:
        """Evaluate every job; call ``on_record(rec)`` in this process as each point is settled."""
        from multiprocessing.connection import wait
        from multiprocessing.reduction import ForkingPickler

        queue = collections.deque(jobs)
        attempts: dict[int, int] = collections.Counter()
        history: dict[int, list] = collections.defaultdict(list)
        workers: list[_Worker] = []
        start_failures = 0
        polled: list = [None, None]   # (the fds it watches, the poll object) of wait_any

        def wait_any(timeout):
            """Until a worker sends something or ends, or ``timeout`` [s] (None: no limit)."""
            if not POLL:
                wait([w.conn for w in workers] + [w.proc.sentinel for w in workers], timeout)
                return
            fds = tuple(fd for w in workers for fd in (w.conn.fileno(), w.proc.sentinel))
            if fds != polled[0]:
                poller = select.poll()
                for fd in fds:
                    poller.register(fd, select.POLLIN)
                polled[:] = [fds, poller]
            polled[1].poll(None if timeout is None else math.ceil(timeout * 1000))

        def settle(job, rec):
            index = job[2]
            attempts[index] += 1
            cat = rec.get("category") or ""
            infra = cat.startswith("crash") or cat in ("timeout", "oom")
            if rec["status"] != "ok" and infra and attempts[index] <= self.retries:
                history[index].append(f"{cat}: {rec.get('error')}")
                self.stats["retried"] += 1
                queue.appendleft(job)
                return
            rec["attempts"] = attempts[index]
            if history[index]:
                rec["earlier_attempts"] = history[index]
            on_record(rec)

        def hand_out(w):
            """Send an idle worker its point; its clock starts now."""
            job = queue.popleft()
            w.progress.value = math.nan
            try:
                w.conn.send(("job", *job))
            except (OSError, EOFError):
                queue.appendleft(job)  # never reached the worker; its death is handled below
                return
            w.job, w.t_job = job, time.monotonic()

        def prefetch(w):
            """Send a busy worker its next point ahead when the policy allows (module docstring). Its progress is
            left alone: it is the current point's until the worker starts the next one and resets it."""
            if not (w.ready and w.job is not None and w.next is None and w.last_wall is not None
                    and w.last_wall < self.prefetch_below_s and len(queue) >= self.n):
                return
            job = queue.popleft()
            buf = ForkingPickler.dumps(("job", *job))   # what Connection.send sends
            if len(buf) > PREFETCH_MAX_BYTES:
                queue.appendleft(job)
                return
            try:
                w.conn.send_bytes(buf)
            except (OSError, EOFError):
                queue.appendleft(job)  # never reached the worker; its death is handled below
                return
            w.next = job
            self.stats["prefetched"] += 1

        def give_back(w):
            """The point sent ahead to a worker that will never start it (dead, retired, killed) back to the
            front of the queue; no attempt counted."""
            if w.next is not None:
                queue.appendleft(w.next)
                w.next = None
                self.stats["prefetch_returned"] += 1

        def receive(w, alive=True):
            """Take what a worker sent (ready, records); True when it is gone (its pipe closed or torn, or it
            retires). ``alive=False``: its process has ended, and what it sent before is read after its death was
            seen (a record sent just before it exited is its point's result, not a crash); nothing is sent to it."""
            nonlocal start_failures
            gone = False
            while True:  # messages first: a retiring worker sends its result, then exits
                try:
                    if not w.readable():
                        break
                    msg = w.conn.recv()
                except (EOFError, OSError, ValueError):
                    gone = True
                    break
                except Exception:  # a message torn by the worker's death
                    gone = True
                    break
                if msg[0] == "ready":
                    w.ready, w.t_ready = True, time.monotonic()
                    self.stats["start_s"].append(w.t_ready - w.t_spawn)
                    start_failures = 0
                elif msg[0] == "record":
                    t_rec = time.monotonic()
                    job, w.job = w.job, None
                    rec = msg[1]
                    if w.t_job is not None:
                        w.last_wall = t_rec - w.t_job
                    if rec.get("category") in RETIRE:
                        give_back(w)   # it exits after reporting, its pipe unread
                    else:   # its next point first: the worker computes while this one is stored
                        if w.next is not None:   # started as the record was sent; the clock from here
                            w.job, w.t_job, w.next = w.next, t_rec, None
                        elif queue and alive:
                            hand_out(w)
                        if alive:
                            prefetch(w)
                    if job is not None:
                        settle(job, rec)
                    if rec.get("category") in RETIRE:
                        self.stats["retired"] += 1
                        gone = True
            return gone

        try:
            while queue or any(w.job is not None for w in workers):
                # keep as many workers as there is work for
                busy = sum(1 for w in workers if w.job is not None)
                while len(workers) < min(self.n, busy + len(queue)):
                    if self.stats["started"] >= self.n:
                        self.stats["replaced"] += 1
                    workers.append(self._spawn())
                # hand out points: to the idle workers first, then ahead to the busy ones
                for w in workers:
                    if w.ready and w.job is None and queue:
                        hand_out(w)
                for w in workers:
                    prefetch(w)
                # wait for a message, a death or the next deadline
                now = time.monotonic()
                deadlines = [w.t_job + self.timeout_s for w in workers if w.job is not None and self.timeout_s]
                deadlines += [w.t_spawn + START_TIMEOUT_S for w in workers if not w.ready]
                timeout = max(0.0, min(deadlines) - now) if deadlines else None
                wait_any(timeout)
                for w in list(workers):
                    gone = receive(w)
                    now = time.monotonic()
                    if w.job is not None and self.timeout_s and now - w.t_job > self.timeout_s \
                            and w.alive():
                        w.kill()
                        self.stats["killed_timeout"] += 1
                        at = "no progress reported" if w.last_t() is None else \
                            f"last simulated time reached t = {w.last_t():.9g} s"
                        rec = self._dead_record(w, "timeout", f"timeout: no result after {self.timeout_s:g} s of "
                                                f"wall time; worker {w.pid} killed ({at})")
                        give_back(w)
                        job, w.job = w.job, None
                        settle(job, rec)
                        gone = True
                    elif not w.ready and now - w.t_spawn > START_TIMEOUT_S:
                        w.kill()
                        gone = True
                    if gone or not w.alive():
                        if w.proc.is_alive():  # retiring, or its pipe closed as it exits: let it finish dying
                            w.proc.join(5)
                        w.kill()
                        receive(w, alive=False)   # a record it sent between our poll and its death
                        give_back(w)   # before the point it died in (retried at the very front)
                        if w.job is not None:
                            self.stats["died"] += 1
                            job = w.job
                            rec = self._death_record(w)
                            w.job = None
                            settle(job, rec)
                        elif not w.ready:
                            start_failures += 1
                            if start_failures >= MAX_START_FAILURES:
                                raise SweepError(f"sweep worker processes fail to start ({start_failures} in a "
                                                 f"row; the last exited with status {w.proc.exitcode})")
                        w.close()
                        self._drop_scratch(w)
                        workers.remove(w)
        except BaseException:
            for w in workers:  # Ctrl-C or a failing writer: the points in flight are redone on resume
                w.kill()
                w.close()
                self._drop_scratch(w)
            workers.clear()
            raise
        finally:
            for w in workers:
                try:
                    w.conn.send(("stop",))
                except (OSError, EOFError):
                    pass
            for w in workers:
                w.proc.join(5)
                w.kill()
                w.close()
                self._drop_scratch(w)
