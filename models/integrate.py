"""Fixed-substep RK4 integrator with event location inside the step (the FMUs' physics integrator).

The state ``y`` is a plain list of floats, time ``t`` in seconds. The right-hand side ``rhs(t, y) -> list`` gives
dy/dt. The interval asked for is cut at the given breakpoints (time events: kinks of the motion law) and each piece
into equal substeps no longer than ``h_max`` [s].

Switches are scalar functions ``g(t, y)`` whose sign change marks a state event (contact onset, end-stop
engagement, sensor trip). Each switch remembers the side it is on (+1: g > 0, -1: g <= 0). After every substep all
active switches are evaluated; if any changed side, the earliest crossing is located on the substep by
:func:`locate` (Illinois regula falsi on the switch values, each trial point one RK4 step from the substep start,
with bisection as the fallback) until the bracket is shorter than ``t_tol`` [s]. The integrator stops at the right
end of the bracket (on the new side, so the event cannot fire twice), flips the side, calls
``on_event(switch, t, y, rising)`` (which may return a modified state and change the discrete state the right-hand
side reads, e.g. capture a hysteresis coefficient) and restarts from there. A switch with ``once=True`` is
deactivated after its first firing (a latched sensor).

An optional ``monitor(t, y)`` sees the state at the end of every substep and at every event: the FMUs use it
for the extremes of a communication step (peak forces), which a master sampling only at communication points
would miss.

A crossing and re-crossing within one substep (a graze shorter than ``h_max``) is not seen; bound ``h_max`` below
the shortest contact of interest.

Pure Python with ``math`` only. This generic class allocates a few short lists per substep; the FMUs' hot loops
(``fmus/stepping.py``) fuse RK4 with their own right-hand sides and share only :func:`locate` with it.
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Sequence

Vector = list


def locate(trial: Callable[[float], tuple], sides: Sequence[int], g_lo: Sequence[float], g_hi: Sequence[float],
           y_hi, width: float, tol: float) -> tuple[float, object]:
    """Earliest switch crossing on a substep of length ``width`` [s]: ``(tau, y)`` with ``tau`` the right end of
    the final bracket (``== width`` exactly when no trial point crossed) and ``y`` the state there.

    ``sides[j]`` is switch j's side (+1: g > 0, -1: g <= 0; 0: inactive, never crossed); ``g_lo`` / ``g_hi`` its
    values at the substep start (where no switch is crossed) and end (where at least one is); ``trial(tau) ->
    (y, g)`` one integration step of length ``tau`` from the start and the switch values there. The bracket
    [lo, hi] keeps "nothing crossed at lo, something crossed at hi", as plain bisection does, so the event found is
    the earliest to ``tol``; the next trial point is the regula falsi point of the crossed switch whose crossing
    is estimated earliest (Illinois: the value kept twice in a row is halved), held ``tol``/2 inside the bracket,
    with a bisection step whenever two iterations did not halve it. Smooth switch functions are located in 4-8
    trials instead of the ~27 bisections from 1e-4 s to 1e-12 s.
    """
    n = len(sides)

    def crossed(g):
        return [j for j in range(n) if sides[j] and ((g[j] > 0.0) != (sides[j] > 0))]

    def q(g, j):            # >= 0 on the crossed side, <= 0 on the start side
        return g[j] if sides[j] < 0 else -g[j]

    def earliest(js, glo, ghi):
        best, best_r = js[0], 2.0
        for j in js:
            a, b = q(glo, j), q(ghi, j)
            r = a / (a - b) if a - b != 0.0 else 1.0
            if r < best_r:
                best, best_r = j, r
        return best

    lo, hi = 0.0, width
    focus = earliest(crossed(g_hi), g_lo, g_hi)
    wlo, whi = q(g_lo, focus), q(g_hi, focus)
    last = 0                 # -1: lo moved last, +1: hi moved last (Illinois), 0: fresh focus
    widths = [width, width]
    bisect = False
    while hi - lo > tol:
        den = whi - wlo
        if bisect or not den > 0.0:
            tau = 0.5 * (lo + hi)
        else:
            tau = hi - whi * ((hi - lo) / den)
            half = 0.5 * tol
            if tau < lo + half:
                tau = lo + half
            elif tau > hi - half:
                tau = hi - half
        if not lo < tau < hi:
            break
        y, g = trial(tau)
        js = crossed(g)
        if not js:
            lo, g_lo = tau, g
            wlo = q(g, focus)
            if last < 0:
                whi *= 0.5
            last = -1
        else:
            hi, y_hi, g_hi = tau, y, g
            j = earliest(js, g_lo, g_hi)
            if j != focus:
                focus, last = j, 0
                wlo, whi = q(g_lo, j), q(g_hi, j)
            else:
                whi = q(g, j)
                if last > 0:
                    wlo *= 0.5
                last = 1
        w = hi - lo
        bisect = w > 0.5 * widths[-2]
        widths.append(w)
    return hi, y_hi


class Switch:
    """A switching function ``g(t, y)`` [any unit], its current side (+1 / -1) and whether it is still watched."""

    __slots__ = ("name", "g", "side", "active", "once")

    def __init__(self, name: str, g: Callable[[float, Sequence[float]], float], once: bool = False):
        self.name = name
        self.g = g
        self.side = -1
        self.active = True
        self.once = once

    def crossed(self, t: float, y: Sequence[float]) -> bool:
        """True if ``g(t, y)`` lies on the other side than :attr:`side`."""
        return (self.g(t, y) > 0.0) != (self.side > 0)

    def __repr__(self) -> str:
        return f"Switch({self.name!r}, side={self.side:+d}, active={self.active})"


class EventIntegrator:
    """RK4 with substep <= ``h_max`` [s] and switches located to ``t_tol`` [s].

    ``on_event(switch, t, y, rising) -> y`` handles a crossing (``rising``: g went from <= 0 to > 0). Counters
    :attr:`n_substeps`, :attr:`n_rhs` and :attr:`n_events` are kept for diagnostics.
    """

    def __init__(self, rhs: Callable[[float, Sequence[float]], Vector], switches: Iterable[Switch] = (),
                 on_event: Callable | None = None, h_max: float = 1e-5, t_tol: float = 1e-12,
                 monitor: Callable[[float, Sequence[float]], None] | None = None,
                 bound: Callable[[float, Sequence[float]], float] | None = None):
        if not (h_max > 0 and math.isfinite(h_max)):
            raise ValueError(f"h_max must be a finite time > 0 s, got {h_max!r}")
        if not t_tol > 0:
            raise ValueError(f"t_tol must be > 0 s, got {t_tol!r}")
        self.rhs = rhs
        self.switches = list(switches)
        self.on_event = on_event
        self.monitor = monitor   # called with (t, y) at the end of every substep and at every event
        self.bound = bound       # optional (t, y) -> substep bound [s], asked at every substep start (replaces h_max)
        self.h_max = h_max
        self.t_tol = t_tol
        self.n_substeps = 0
        self.n_rhs = 0
        self.n_events = 0

    # -- state of the switches (for FMU get/set state)
    def state(self) -> list:
        """Sides, active flags and counters as a flat list of numbers (restorable with :meth:`set_state`)."""
        s = [self.n_substeps, self.n_rhs, self.n_events]
        for sw in self.switches:
            s.append(sw.side)
            s.append(1 if sw.active else 0)
        return s

    def set_state(self, s: Sequence) -> None:
        self.n_substeps, self.n_rhs, self.n_events = int(s[0]), int(s[1]), int(s[2])
        for i, sw in enumerate(self.switches):
            sw.side = int(s[3 + 2 * i])
            sw.active = bool(s[4 + 2 * i])

    def init_sides(self, t: float, y: Sequence[float]) -> None:
        """Set every switch's side from ``g(t, y)`` (no event fires)."""
        for sw in self.switches:
            sw.side = 1 if sw.g(t, y) > 0.0 else -1

    # -- one RK4 step
    def rk4(self, t: float, y: Sequence[float], h: float) -> Vector:
        """One classical Runge-Kutta step of size ``h`` [s] from (t, y)."""
        f = self.rhs
        hh = 0.5 * h
        k1 = f(t, y)
        k2 = f(t + hh, [a + hh * b for a, b in zip(y, k1)])
        k3 = f(t + hh, [a + hh * b for a, b in zip(y, k2)])
        k4 = f(t + h, [a + h * b for a, b in zip(y, k3)])
        self.n_rhs += 4
        h6 = h / 6.0
        return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]

    # -- events
    def _any_crossed(self, t: float, y: Sequence[float]) -> bool:
        for sw in self.switches:
            if sw.active and sw.crossed(t, y):
                return True
        return False

    def _fire(self, t: float, y: Vector) -> Vector:
        """Handle every active switch crossed at (t, y); returns the (possibly updated) state."""
        fired = [sw for sw in self.switches if sw.active and sw.crossed(t, y)]
        for sw in fired:
            rising = sw.side < 0
            sw.side = -sw.side
            if sw.once:
                sw.active = False
            self.n_events += 1
            if self.on_event is not None:
                new = self.on_event(sw, t, y, rising)
                if new is not None:
                    y = list(new)
        if fired:
            # the discrete update may move a switching surface: re-read the sides (no second firing)
            for sw in self.switches:
                if sw.active:
                    sw.side = 1 if sw.g(t, y) > 0.0 else -1
        return y

    def check(self, t: float, y: Sequence[float]) -> Vector:
        """Fire the switches already crossed at (t, y), e.g. after a jump of an input between steps."""
        y = list(y)
        if self._any_crossed(t, y):
            y = self._fire(t, y)
        return y

    def _substep(self, t: float, y: Vector, t_end: float) -> tuple[float, Vector]:
        """Integrate from t to t_end (one substep), stopping at every located event; returns (t_end, y) -- or,
        with a ``bound``, (t_event, y) at the first event, so the caller re-plans the substeps."""
        while True:
            h = t_end - t
            if h <= 0.0:
                return t_end, y
            y_new = self.rk4(t, y, h)
            self.n_substeps += 1
            if not self._any_crossed(t_end, y_new):
                if self.monitor is not None:
                    self.monitor(t_end, y_new)
                return t_end, y_new
            sws = self.switches
            sides = [sw.side if sw.active else 0 for sw in sws]
            y0 = y

            def trial(tau, t=t, y0=y0):
                yt = self.rk4(t, y0, tau)
                return yt, [sw.g(t + tau, yt) for sw in sws]

            hi, y_hi = locate(trial, sides, [sw.g(t, y) for sw in sws], [sw.g(t_end, y_new) for sw in sws],
                              y_new, h, self.t_tol)
            t_ev = t_end if hi == h else t + hi
            y = self._fire(t_ev, y_hi)
            t = t_ev
            if self.monitor is not None:
                self.monitor(t, y)
            if self.bound is not None:
                return t, y   # re-plan the rest with the bound of the new state (e.g. fine in contact)

    def advance(self, t0: float, y: Sequence[float], t1: float, breakpoints: Iterable[float] = ()) -> Vector:
        """Integrate from ``t0`` to ``t1`` [s]; returns y(t1). Substeps end exactly on breakpoints in (t0, t1).

        Without ``bound`` each piece between breakpoints is cut into equal substeps <= ``h_max``. With it, the
        bound is asked at every substep start (so a contact that begins inside a substep refines the next ones)
        and the rest of the piece is cut into equal substeps no longer than that bound.
        """
        y = self.check(t0, y)
        cuts = sorted(b for b in breakpoints if t0 < b < t1)
        a = t0
        for b in cuts + [t1]:
            span = b - a
            if span <= 0.0:
                continue
            if self.bound is None:
                n = max(1, math.ceil(span / self.h_max - 1e-9))
                H = span / n
                t = a
                for k in range(n):
                    t_end = b if k == n - 1 else a + (k + 1) * H
                    t, y = self._substep(t, y, t_end)
            else:
                t = a
                while t < b:
                    h = self.bound(t, y)
                    rest = b - t
                    n = max(1, math.ceil(rest / h - 1e-9))
                    t_end = b if n == 1 else t + rest / n
                    t, y = self._substep(t, y, t_end)
            a = b
        return y
