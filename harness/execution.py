"""The execution: owns time and the slaves, calls manipulators, the algorithm and observers, tears down.

Each base step: every manipulator's ``step_commencing``, then ``algorithm.do_step``, then every observer's
``step_complete`` for each communication point reached. Teardown (observers' ``simulation_finished``,
terminate and free of every slave) runs in ``finally``, also on failure and Ctrl-C.
"""

from __future__ import annotations

import time
from typing import Sequence

from .algorithm import FixedStepAlgorithm
from .errors import CosimError
from .slave import Slave
from .system import TICKS_PER_SECOND, System


class Execution:
    """Runs ``system`` over the given ``slaves`` (name -> Slave, already constructed, not yet initialised)."""

    def __init__(self, system: System, slaves: dict[str, Slave], *, observers: Sequence = (),
                 manipulators: Sequence = (), parameters: dict[str, dict] | None = None):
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
            adaptive_min_step=ad.min_step if ad else 1e-6)
        self._accessors: dict[tuple[str, tuple[str, ...]], object] = {}
        self.tick = system.start_ticks()
        self.wall_time = None
        self.steps_done = 0

    # ---------------------------------------------------------------- observable / manipulable
    @property
    def time(self) -> float:
        return self.tick / TICKS_PER_SECOND

    def get(self, comp: str, names: list[str]) -> list[float]:
        """Current values of ``comp``'s variables ``names`` (read from the slave)."""
        key = (comp, tuple(names))
        acc = self._accessors.get(key)
        if acc is None:
            acc = self._accessors[key] = self.slaves[comp].accessor(list(names))
        return self.slaves[comp].get(acc)

    def set(self, comp: str, var: str, value: float) -> None:
        s = self.slaves[comp]
        s.set(s.accessor([var]), [float(value)])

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
    def run(self) -> None:
        """Initialise, step to the stop time, tear down. Exceptions propagate after teardown."""
        sysm = self.system
        t0, t_end, h = sysm.start_ticks(), sysm.stop_ticks(), sysm.base_ticks()
        wall0 = time.perf_counter()
        initialized: list[Slave] = []
        error: BaseException | None = None
        try:
            for name, slave in self.slaves.items():
                slave.initialize(t0 / TICKS_PER_SECOND, t_end / TICKS_PER_SECOND, self.parameters.get(name, {}))
                initialized.append(slave)
            self.algorithm.setup()
            self.algorithm.initialize(t0)
            self.algorithm.on_point = self._point_reached
            self.tick = t0
            for o in self.observers:
                o.simulation_initialized(self, t0)
            n_steps = (t_end - t0) // h
            for n in range(n_steps):
                t = t0 + n * h
                for m in self.manipulators:
                    m.step_commencing(self, t)
                self.algorithm.do_step(t, h)   # observers are told at each accepted point (_point_reached)
                self.steps_done += 1
        except BaseException as exc:
            error = exc
            raise
        finally:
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
