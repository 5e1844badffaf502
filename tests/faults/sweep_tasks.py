"""Sweep tasks for the isolation tests (tests/faults/test_sweep_*.py): module-level, so workers import them by name.

:func:`fmu_task` co-simulates one fixture FMU (a one-component system through ``eecosim.engine.run.run_system``, with
the sweep's progress observer) chosen by the point's ``fmu`` entry; the point's other entries are that FMU's
parameters. :func:`sleep_task` and :func:`memory_task` need no FMU.
"""

from __future__ import annotations

import time


def fmu_task(point: dict, fmus: dict, step: float = 0.01, stop: float = 1.0, isolate: bool = False) -> dict:
    """``y`` of the fixture ``fmus[point["fmu"]]`` at the stop time, and the last recorded time; ``isolate``: the
    FMU runs in a host process of its own (eecosim.engine.slaves.isolated)."""
    from eecosim.studies.pool import progress_observers
    from eecosim.engine.run import run_system
    from eecosim.engine.system import Component, Isolation, System

    params = {k: v for k, v in point.items() if k != "fmu"}
    system = System(name=f"sweep-{point['fmu']}", components=[Component("m", fmus[point["fmu"]], params,
                                                                        isolation=Isolation() if isolate else None)],
                    connections=[], step=step, stop_time=stop, record_variables=["m.y"])
    from eecosim.studies.task import completed

    res = completed(run_system(system, observers=progress_observers()))
    frame = res.to_pandas()
    return {"y": float(frame["m.y"].iloc[-1]), "t_end": float(frame["time"].iloc[-1])}


def _preflight_fmu_task(points, fmus: dict, **options) -> None:
    """Check every fixture FMU a point names before any point runs."""
    from eecosim.engine.loader import check_fmu

    for name in sorted({p["fmu"] for p in points}):
        check_fmu(fmus[name])


fmu_task.preflight = _preflight_fmu_task


def sleep_task(point: dict, delay: float = 0.2, flag_dir: str | None = None) -> dict:
    """Sleeps ``point.get("delay", delay)`` [s], reporting progress; y = 2 x. With ``flag_dir``, first writes
    the file ``flag_dir/<x>`` (proof that the point ran)."""
    from eecosim.studies.pool import report_progress

    delay = point.get("delay", delay)
    if flag_dir:
        with open(f"{flag_dir}/{point['x']}", "w") as f:
            f.write("ran\n")
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < delay:
        report_progress(time.perf_counter() - t0)
        time.sleep(min(0.01, delay))
    return {"y": 2.0 * point["x"]}


def memory_task(point: dict) -> dict:
    """Allocates ``point["mb"]`` MB in Python (a MemoryError under a smaller memory limit); y = mb."""
    block = bytearray(int(point["mb"] * 1024 * 1024))
    return {"y": float(len(block) // (1024 * 1024))}


def exit_task(point: dict) -> dict:
    """Ends its process: ``os._exit(code)`` for ``point["code"]`` > 0, the signal ``-code`` for code < 0;
    y = x otherwise (code 0)."""
    import os
    import signal

    code = int(point.get("code", 0))
    if code > 0:
        os._exit(code)
    if code < 0:
        try:
            signal.signal(-code, signal.SIG_DFL)
        except (OSError, ValueError):  # SIGKILL has no handler; only the main thread sets handlers
            pass
        os.kill(os.getpid(), -code)
        time.sleep(5)
    return {"y": float(point.get("x", 1.0))}


def pid_task(point: dict, flag_dir: str, delay: float = 0.4) -> dict:
    """Announces itself (the file ``flag_dir/<x>.<n>``, n = 1, 2, ... the attempt, holding this worker's pid),
    then sleeps ``delay`` [s] reporting progress; y = a deterministic function of x (so a rerun equals the first
    run bit for bit). The worker-kill tests SIGKILL the pid they read; while the file ``flag_dir/HOLD`` exists
    (their killer runs) the task then waits for its release ``flag_dir/<x>.<n>.go``, so that it is killed
    mid-point however slow the killer is to act (120 s at most)."""
    import math
    import os

    from eecosim.studies.pool import report_progress

    n = 1
    while True:
        try:
            fd = os.open(f"{flag_dir}/{point['x']}.{n}", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
            break
        except FileExistsError:
            n += 1
    os.write(fd, f"{os.getpid()}\n".encode())
    os.close(fd)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < delay:
        report_progress(time.perf_counter() - t0)
        time.sleep(0.01)
    release, deadline = f"{flag_dir}/{point['x']}.{n}.go", time.monotonic() + 120
    while os.path.exists(f"{flag_dir}/HOLD") and not os.path.exists(release) and time.monotonic() < deadline:
        time.sleep(0.01)
    x = float(point["x"])
    return {"y": math.sin(x) * math.exp(-x / 7.0), "x2": x * x}


def tempfile_task(point: dict) -> dict:
    """Leaves a file named by ``point["name"]`` in the temporary folder (the sweep worker's scratch folder), then
    fails when ``point["fail"]`` (a ValueError: a model error, not retried), dies when ``point["die"]``
    (``os._exit(3)``: a crash), else y = x."""
    import os
    import tempfile

    with open(os.path.join(tempfile.gettempdir(), point["name"]), "w") as f:
        f.write("left by the point\n")
    if point.get("die"):
        os._exit(3)
    if point.get("fail"):
        raise ValueError("this point fails")
    return {"y": float(point.get("x", 1.0))}


def fault_task(point: dict, flag_dir: str) -> dict:
    """Notes each run (the file ``flag_dir/<x>.<n>``, n = 1, 2, ... the attempt); y = 2 x at once, unless
    ``point["fault"]``: then it reports progress (t = 0.25 s) before it notes the run, waits for the file
    ``flag_dir/go`` (the prefetch tests write it when the parent has sent the point after this one ahead) and ends
    by "abort" (SIGABRT), "hang" (sleeps 60 s: a timeout kills it) or "fatal" (an FMU Fatal: the worker retires)."""
    import os

    from eecosim.studies.pool import report_progress

    fault = point.get("fault")
    if fault:
        report_progress(0.25)
    n = 1
    while True:
        try:
            os.close(os.open(f"{flag_dir}/{point['x']}.{n}", os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
            break
        except FileExistsError:
            n += 1
    if not fault:
        return {"y": 2.0 * point["x"]}
    deadline = time.monotonic() + 120
    while not os.path.exists(f"{flag_dir}/go") and time.monotonic() < deadline:
        time.sleep(0.005)
    if fault == "abort":
        os.abort()
    if fault == "hang":
        time.sleep(60)
    from eecosim.engine.errors import FmuFatalError

    raise FmuFatalError("fixture Fatal")
