"""Robot controller: trapezoidal motion law, collision reading with dead time, braking (section 3).

The controller moves the commanded flange position x_c with a trapezoidal velocity profile: acceleration a_c from
rest at t = 0 up to V_c, then cruise. When it reacts to a collision it brakes at d_c to standstill and holds.

Two readings of the collision sensor:

* ``worst_case`` (the paper's): reaction = detection + DT, where detection is the sensor trip;
* ``sampled``: the sensor is read at scan instants t_k = phase + k T_scan; the controller sees it at the first scan
  instant at or after the trip and brakes there. With T_scan = DT this is never later than the worst case.
"""

from __future__ import annotations

import math
from typing import NamedTuple

READINGS = ("worst_case", "sampled")


class Command(NamedTuple):
    x_c: float   # commanded position [m]
    v_c: float   # commanded velocity [m/s]
    acc: float   # commanded acceleration [m/s^2]


class MotionLaw:
    """Trapezoidal velocity profile with optional braking from ``t_brake`` [s] on (a_c, V_c, d_c in SI units)."""

    __slots__ = ("a_c", "V_c", "d_c", "t_cruise", "t_brake", "_xb", "_vb", "t_stop")

    def __init__(self, a_c: float, V_c: float, d_c: float):
        self.a_c, self.V_c, self.d_c = a_c, V_c, d_c
        self.t_cruise = V_c / a_c
        self.t_brake = math.inf
        self.t_stop = math.inf
        self._xb = self._vb = 0.0

    def _free(self, t: float) -> Command:
        if t <= 0.0:
            return Command(0.0, 0.0, 0.0)
        if t < self.t_cruise:
            return Command(0.5 * self.a_c * t * t, self.a_c * t, self.a_c)
        return Command(0.5 * self.a_c * self.t_cruise ** 2 + self.V_c * (t - self.t_cruise), self.V_c, 0.0)

    def brake(self, t_brake: float) -> None:
        """Start braking at ``t_brake`` [s] (only the first call counts); sets :attr:`t_stop`."""
        if self.t_brake != math.inf:
            return
        self.t_brake = t_brake
        xb, vb, _ = self._free(t_brake)
        self._xb, self._vb = xb, vb
        self.t_stop = t_brake + vb / self.d_c

    def command(self, t: float) -> Command:
        """Commanded position, velocity and acceleration at time ``t`` [s]."""
        if t <= self.t_brake:
            return self._free(t)
        tau = t - self.t_brake
        ts = self.t_stop - self.t_brake
        if tau < ts:
            return Command(self._xb + self._vb * tau - 0.5 * self.d_c * tau * tau, self._vb - self.d_c * tau, -self.d_c)
        return Command(self._xb + 0.5 * self._vb * ts, 0.0, 0.0)

    def switch_times(self) -> list[float]:
        """Times [s] at which the commanded acceleration jumps (0, end of acceleration, braking, standstill)."""
        return [t for t in (0.0, self.t_cruise, self.t_brake, self.t_stop) if t != math.inf]

    def state(self) -> tuple:
        return (self.t_brake, self._xb, self._vb, self.t_stop)

    def set_state(self, s: tuple) -> None:
        self.t_brake, self._xb, self._vb, self.t_stop = s


def controller_times(t_trip: float, DT: float, reading: str = "worst_case",
                     T_scan: float | None = None, phase: float = 0.0) -> tuple[float, float]:
    """(t_detect, t_react) [s] of the controller for a sensor that trips at ``t_trip`` [s].

    worst_case: (t_trip, t_trip + DT). sampled: both at the first scan instant phase + k T_scan >= t_trip, with
    T_scan defaulting to DT (the paper takes the dead time equal to the scan cycle).
    """
    if reading == "worst_case":
        return t_trip, t_trip + DT
    if reading == "sampled":
        T = DT if T_scan is None else T_scan
        if not T > 0:
            raise ValueError(f"sampled reading needs a scan period T_scan > 0, got {T!r}")
        k = math.ceil((t_trip - phase) / T - 1e-12)
        t_scan = phase + k * T
        if t_scan < t_trip:  # guard round-off
            t_scan += T
        return t_scan, t_scan
    raise ValueError(f"unknown controller reading {reading!r}; expected one of {READINGS}")
