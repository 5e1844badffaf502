"""The execution: owns time and the slaves, calls manipulators, the algorithm and observers, tears down.

Each base step: every manipulator's ``step_commencing``, then ``algorithm.do_step``, then every observer's
``step_complete`` for each communication point reached. Teardown (observers' ``simulation_finished``,
terminate and free of every slave) runs in ``finally``, also on failure and Ctrl-C; a slave that returned Error
is only freed, one whose FMU returned Fatal is not called at all (FmuSlave enforces both).

Outcomes (``outcome``): "complete", "complete_with_warnings", "recovered" (Discards redone with smaller steps),
"terminated_by_fmu" (an FMU asked to stop: a final sample is taken at its last successful time, every slave is
terminated normally and :meth:`run` returns), or the category of the exception raised (eecosim.engine.errors.outcome_of).
Under ``strict`` a run whose master would not do what the system asks (``algorithm.fallbacks``,
eecosim.engine.fallbacks) is refused before any slave is initialised (FallbackRefused, config_error).
SIGINT (Ctrl-C) in the main thread lets the current step finish, then raises Interrupted after the teardown; a
second Ctrl-C interrupts at once.
"""

from __future__ import annotations

import signal
import threading
import time
from typing import Sequence

from eecosim.engine import kernel
from eecosim.engine.algorithm import FixedStepAlgorithm
from eecosim.engine.errors import ConfigError, CosimError, Interrupted, TerminatedByFmu
from eecosim.engine.fallbacks import refuse
from eecosim.engine.slaves import Slave
from eecosim.engine.time import TICKS_PER_SECOND, seconds
from eecosim.engine.system import System


class Execution:
    """Runs ``system`` over the given ``slaves`` (name -> Slave, already constructed, not yet initialised)."""

    def __init__(self, system: System, slaves: dict[str, Slave], *, observers: Sequence = (),
                 manipulators: Sequence = (), parameters: dict[str, dict] | None = None,
                 handle_sigint: bool = True):
        system.validate()
        self.system, self.slaves = system, dict(slaves)
        self.observers, self.manipulators = list(observers), list(manipulators)
        self.parameters = parameters if parameters is not None else {c.name: c.parameters for c in system.components}
        missing = [c.name for c in system.components if c.name not in self.slaves]
        if missing:
            raise CosimError(f"no slave given for component(s) {', '.join(missing)}")
        ad = system.adaptive
        self.algorithm = FixedStepAlgorithm(
            self.slaves, system.connections, algorithm=system.algorithm, order=system.order,
            extrapolation=system.extrapolation, coupling=system.coupling, base_ticks=system.base_ticks(),
            step_ticks={c.name: system.component_ticks(c.name) for c in system.components},
            adaptive_watch=ad.watch if ad else None, adaptive_tolerance=ad.tolerance if ad else 1e-6,
            adaptive_min_step=ad.min_step if ad else 1e-6, max_retries=system.max_retries, bounds=system.bounds,
            early_return=system.early_return)
        for s in self.slaves.values():
            s.strict = bool(system.strict)
        self.algorithm.strict = bool(system.strict)
        self.handle_sigint = handle_sigint
        self.extra_warnings: list[tuple[str, float | None, str]] = []   # (source, t, message), e.g. preflight
        self.outcome: str | None = None
        self.terminated: TerminatedByFmu | None = None
        self._interrupt = False
        self._accessors: dict[tuple[str, tuple[str, ...]], object] = {}
        self.tick = system.start_ticks()
        self.wall_time = None
        self.steps_done = 0
        # which loop ran the steps (why not the kernel: fallbacks, in algorithm.late_fallbacks) and how many steps
        # the kernel handed to the Python loop (not plain: an early return, an FMI 3.0 event, ...)
        self.loop: dict = {"kind": None, "handed_back": 0}

    # ---------------------------------------------------------------- observable / manipulable
    @property
    def time(self) -> float:
        return self.algorithm.seconds(self.tick)

    def time_of(self, tick: int) -> float:
        """The time [s] of communication point ``tick``: an FMU's early-return time exactly where it is one."""
        return self.algorithm.seconds(tick)

    def is_early_point(self, tick: int) -> bool:
        """Whether ``tick`` is an early-return point (off the grid; see eecosim.engine.algorithm)."""
        return self.algorithm.is_early_point(tick)

    def get(self, comp: str, names: list[str]) -> list[float]:
        """Current values of ``comp``'s variables ``names`` (read from the slave)."""
        key = (comp, tuple(names))
        acc = self._accessors.get(key)
        if acc is None:
            acc = self._accessors[key] = self.slaves[comp].accessor(list(names))
        return self.slaves[comp].get(acc)

    def set(self, comp: str, var: str, value: float) -> None:
        """Set an input or a tunable parameter of ``comp`` during the run (ConfigError for anything else)."""
        s = self.slaves[comp]
        v = s.variable(var)
        if not (v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable")):
            what = f"{v.variability} {v.causality}" if v.causality == "parameter" else v.causality
            raise ConfigError(f"component {comp!r} ({s.source}): variable {var!r} ({what}) can only be set in "
                              f"Instantiated/Initialization mode; during a run only inputs and tunable parameters "
                              f"can be set (t = {self.time:.9g} s)")
        # numbers as floats, except integers (64-bit ones stay exact); String and Binary values as they are
        s.set(s.accessor([var]), [value if v.kind in ("string", "binary") or (v.kind == "int" and isinstance(
            value, int)) else float(value)])

    def warnings(self) -> list[tuple[str, float | None, str]]:
        """(source, t [s], message) of the warnings kept (slaves' and the master's), by time."""
        out = [(n, t, m) for n, s in self.slaves.items() for t, m in getattr(s, "warnings", [])]
        out += [("master", t, m) for t, m in self.algorithm.warnings] + list(self.extra_warnings)
        return sorted(out, key=lambda w: (w[1] is None, w[1] or 0.0))

    def warning_count(self) -> int:
        return (sum(getattr(s, "n_warnings", 0) for s in self.slaves.values()) + self.algorithm.n_warnings
                + len(self.extra_warnings))

    def value(self, comp: str, var: str) -> float | None:
        """The value of ``comp.var`` as last moved by the master (None where the master does not move it)."""
        return self.algorithm.value(comp, var)

    def moved_values(self) -> dict[str, list[str]]:
        """Per component, the outputs the master reads every step."""
        return {n: list(self.algorithm.out_names[i]) for i, n in enumerate(self.algorithm.names)}

    def _point_reached(self, tick: int) -> None:
        self.tick = tick
        for o in self.observers:
            o.step_complete(self, tick)

    # ---------------------------------------------------------------- run
    def _on_sigint(self, signum, frame):
        if self._interrupt:  # the second Ctrl-C: at once
            raise KeyboardInterrupt
        self._interrupt = True

    def _final_sample(self, tick: int) -> None:
        self.tick = tick
        for o in self.observers:
            fs = getattr(o, "final_sample", None)
            if fs is not None:
                fs(self, tick)

    def run(self) -> None:
        """Initialise, step to the stop time, tear down. Exceptions propagate after teardown; an FMU's request
        to terminate ends the run normally with ``outcome`` 'terminated_by_fmu'."""
        sysm = self.system
        t0, t_end, h = sysm.start_ticks(), sysm.stop_ticks(), sysm.base_ticks()
        wall0 = time.perf_counter()
        initialized: list[Slave] = []
        error: BaseException | None = None
        old_handler = None
        if self.handle_sigint and threading.current_thread() is threading.main_thread():
            old_handler = signal.signal(signal.SIGINT, self._on_sigint)
        try:
            if sysm.strict:   # a coupling or option asked for that would not be used: refused before any FMU call
                refuse(self.algorithm.fallbacks, f"{sysm.source}: " if sysm.source else "")
            self.algorithm.tell_slaves()   # earlyReturnAllowed is fixed at instantiation
            for name, slave in self.slaves.items():
                slave.initialize(seconds(t0), seconds(t_end), self.parameters.get(name, {}))
                initialized.append(slave)
            self.algorithm.setup()
            self.algorithm.initialize(t0)
            self.algorithm.on_point = self._point_reached
            self.tick = t0
            for o in self.observers:
                o.simulation_initialized(self, t0)
            n_steps = (t_end - t0) // h
            fast, why = kernel.plan(self)   # the compiled loop where it covers the run
            self.loop["kind"] = "kernel" if fast is not None else "python"
            self.algorithm.late_fallbacks += why   # meta.json "fallbacks": run time only, not warnings
            for n in range(n_steps) if fast is None else ():
                t = t0 + n * h
                for m in self.manipulators:
                    m.step_commencing(self, t)
                self.algorithm.do_step(t, h)   # observers are told at each accepted point (_point_reached)
                self.steps_done += 1
                if self._interrupt:
                    raise Interrupted(f"interrupted (SIGINT) after the step to t = {seconds(t + h):.9g} "
                                      f"s; results up to there were kept")
            if fast is not None:
                try:
                    fast.run(t0, h, n_steps)
                finally:
                    self.loop["handed_back"] = fast.handed_back
            if self.algorithm.retries:
                self.outcome = "recovered"
            else:
                self.outcome = "complete_with_warnings" if self.warning_count() else "complete"
        except TerminatedByFmu as exc:
            self.terminated = exc
            self.outcome = "terminated_by_fmu"
            if exc.step_start is not None and round(exc.step_start * TICKS_PER_SECOND) == t0:
                self.algorithm.n_warnings += 1
                self.algorithm.warnings.append((exc.step_start, (
                    f"component {exc.component!r} ended the run in its first step; a pythonfmu do_step that returns "
                    f"None (did you forget `return True`?) does exactly this")))
            last = round(exc.time * TICKS_PER_SECOND) if exc.time is not None else self.tick
            try:
                self._final_sample(max(last, self.tick))
            except BaseException as exc2:
                error = exc2
                raise
        except BaseException as exc:
            error = exc
            raise
        finally:
            if old_handler is not None:
                signal.signal(signal.SIGINT, old_handler)
            self.wall_time = time.perf_counter() - wall0
            try:
                for o in self.observers:
                    try:
                        o.simulation_finished(self, error)
                    except Exception:
                        if error is None:
                            raise
            finally:
                for slave in self.slaves.values():
                    try:
                        if slave in initialized:
                            slave.terminate()  # a slave that returned Fatal ignores this (FmuSlave blocks it)
                    except Exception:
                        pass
                    finally:
                        try:
                            slave.free()
                        except Exception:
                            pass
