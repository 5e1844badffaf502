"""Manipulators: change the simulation at given times (scenario events). Called before each step.

Protocol: ``step_commencing(ex, tick)``; they change inputs or parameters through ``ex.set(comp, var, value)``.
A manipulator that knows when it acts also has ``next_tick()``: the earliest tick of a step it will act before
(None: never again), where a call of ``step_commencing`` before any earlier step does nothing; the compiled loop
(eecosim.engine.kernel) then runs the steps in between and calls ``step_commencing`` at its chunks' starts only.
"""

from __future__ import annotations

from eecosim.engine.errors import ConfigError
from eecosim.engine.preflight import set_problem
from eecosim.engine.system import suggest
from eecosim.engine.time import seconds, to_ticks


class Manipulator:
    def step_commencing(self, ex, tick: int) -> None:
        pass


class ScenarioPlayer(Manipulator):
    """Sets ``comp.var`` to ``value`` at the first communication point at or after each event's time [s].

    ``events``: iterable of (time_s, "comp.var", value); :meth:`of` builds one from a system's ``[[events]]``. Events at the same point are applied in the order of their times, and
    in the order given where the times are equal. Only unconnected inputs and tunable parameters can be set (a
    connected input would be overwritten by its connection at the next step); :mod:`eecosim.engine.preflight` checks
    that before the run, and the player checks every event again against the slaves at its first call, raising
    one ConfigError listing every event that cannot be played before anything is set.
    """

    def __init__(self, events):
        events = [(to_ticks(t, "scenario event time"), ref, v) for t, ref, v in events]
        self.events = sorted(events, key=lambda e: e[0])  # stable: equal times keep their order
        self.fired: list[tuple[float, str, float]] = []   # (time applied [s], "comp.var", value)
        self._checked = False

    @classmethod
    def of(cls, system) -> "ScenarioPlayer":
        """The player of ``system``'s scenario events (maybe none)."""
        return cls([(ev.time, ref, value) for ev in system.events for ref, value in ev.set.items()])

    def check(self, slaves: dict) -> list[str]:
        """Problems of the events against ``slaves`` (unknown component/variable, not settable during a run)."""
        out = []
        for tick, ref, value in self.events:
            comp, _, var = ref.partition(".")
            where = f"event at {seconds(tick):.9g} s: {ref} = {value!r}: "
            slave = slaves.get(comp)
            if slave is None:
                out.append(f"{where}no component named {comp!r}{suggest(comp, slaves)}")
                continue
            v = slave.variables.get(var)
            if v is None:
                out.append(f"{where}component {comp!r} ({slave.source}) has no variable {var!r}"
                           f"{suggest(var, slave.variables)}")
                continue
            why = set_problem(v, "event")
            if why:
                out.append(where + why)
        return out

    def next_tick(self) -> int | None:
        """The tick of the first event not yet played (it fires before the first step from that tick or later)."""
        return self.events[0][0] if self.events else None

    def step_commencing(self, ex, tick):
        if not self._checked:
            self._checked = True
            problems = self.check(getattr(ex, "slaves", {}))
            if problems:
                raise ConfigError("scenario events that cannot be played", problems)
        while self.events and self.events[0][0] <= tick:
            t, ref, value = self.events.pop(0)
            comp, _, var = ref.partition(".")
            ex.set(comp, var, value)
            self.fired.append((seconds(tick), ref, value))
