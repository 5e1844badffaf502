"""Manipulators: change the simulation at given times (scenario events). Called before each step.

Protocol: ``step_commencing(ex, tick)``; they change inputs or parameters through ``ex.set(comp, var, value)``.
"""

from __future__ import annotations

from .system import TICKS_PER_SECOND, to_ticks


class Manipulator:
    def step_commencing(self, ex, tick: int) -> None:
        pass


class ScenarioPlayer(Manipulator):
    """Sets ``comp.var`` to ``value`` at the first communication point at or after each event's time [s].

    ``events``: iterable of (time_s, "comp.var", value). An event set on a connected input is overwritten by the
    connection at the next step; use it for unconnected inputs and tunable parameters.
    """

    def __init__(self, events):
        self.events = sorted((to_ticks(t, "scenario event time"), ref, v) for t, ref, v in events)
        self.fired: list[tuple[float, str, float]] = []

    def step_commencing(self, ex, tick):
        while self.events and self.events[0][0] <= tick:
            t, ref, value = self.events.pop(0)
            comp, _, var = ref.partition(".")
            ex.set(comp, var, value)
            self.fired.append((tick / TICKS_PER_SECOND, ref, value))
