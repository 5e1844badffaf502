"""Co-simulation steppers: the three subsystems advanced over one communication step (no FMI imports).

Each stepper owns its continuous state, its discrete state (captured hysteresis coefficients, latched sensor,
brake times) and an :class:`models.integrate.EventIntegrator`; ``advance(t, h, ...)`` integrates from ``t`` to
``t + h`` [s] with the inputs of the step and returns nothing (read the attributes / :meth:`outputs`). The
physics are the functions of :mod:`models`; the FMU classes in this package only move values in and out.

Within a step the end-effectors move the flange as x_r + v_r (t - t_n) (not as a jump) and the robot holds its
input force F_robot constant (connect the end-effector's ``F_robot_avg`` to pass each step's exact impulse).
"""

from __future__ import annotations

import math

from models.controller import READINGS, MotionLaw, controller_times
from models.contact import hertz_force
from models.end_effector import back_stop_chi, bistable_forces, obstacle_chi, preload_slider_position
from models.integrate import EventIntegrator, Switch
from models.params import Params
from models.robot import robot_acceleration


class BistableStepper:
    """Bi-stable end-effector (eqs 1-4, 8-10, 12-14) driven by the flange motion.

    State: tool position ``x_t`` [m], velocity ``v_t`` [m/s]; the impulse of the flange force over the step is
    integrated alongside (``F_robot_avg`` [N] = impulse / step). Initial state (``start(t0, x_r, v_r)``): at rest
    relative to the flange on the preloaded forward end-stop, x = :func:`preload_slider_position`.
    """

    def __init__(self, p: Params, h_max: float):
        self.p = p
        self._xr0 = self._vr = self._t0 = 0.0
        self.x_t = self.v_t = 0.0
        self.chi_c = self.chi_be = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        C1, C2, s = p.C1, p.C2, p.s_sensor
        x_o = p.x_o
        xr = self._flange
        self.integrator = EventIntegrator(self._rhs, [
            Switch("contact", lambda t, y: y[0] - x_o),
            Switch("forward_stop", lambda t, y: y[0] - xr(t)),                   # x - C1
            Switch("back_stop", lambda t, y: -C2 - (y[0] - xr(t) + C1)),         # -C2 - x
            Switch("sensor", lambda t, y: (C1 - s) - (y[0] - xr(t) + C1), once=True),
        ], self._on_event, h_max=h_max)

    def _flange(self, t: float) -> float:
        return self._xr0 + self._vr * (t - self._t0)

    def _rhs(self, t, y):
        f = bistable_forces(self.p, self._xr0 + self._vr * (t - self._t0), self._vr, y[0], y[1],
                            self.chi_c, self.chi_be)
        return [y[1], f.a_t, f.F_robot]

    def _on_event(self, sw, t, y, rising):
        if not rising:
            return None
        if sw.name == "contact":
            self.chi_c = obstacle_chi(self.p, y[1])
        elif sw.name == "back_stop":
            self.chi_be = back_stop_chi(self.p, -(y[1] - self._vr))
        elif sw.name == "sensor":
            self.sensor = True
            self.t_sensor = t
        return None

    def start(self, t0: float, x_r: float, v_r: float) -> None:
        """Initial state at ``t0`` [s] for the flange at ``x_r`` [m] moving at ``v_r`` [m/s]."""
        self._xr0, self._vr, self._t0 = x_r, v_r, t0
        self.x_t = x_r + preload_slider_position(self.p) - self.p.C1
        self.v_t = v_r
        self.integrator.init_sides(t0, [self.x_t, self.v_t, 0.0])

    def advance(self, t: float, h: float, x_r: float, v_r: float) -> None:
        self._xr0, self._vr, self._t0 = x_r, v_r, t
        y = self.integrator.advance(t, [self.x_t, self.v_t, 0.0], t + h)
        self.x_t, self.v_t = y[0], y[1]
        self.F_robot_avg = y[2] / h

    def outputs(self, t: float):
        """:class:`models.end_effector.BistableForces` at ``t`` [s] (flange extrapolated with the step's v_r)."""
        return bistable_forces(self.p, self._flange(t), self._vr, self.x_t, self.v_t, self.chi_c, self.chi_be)

    def state(self) -> list:
        return [self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, self.sensor,
                self.t_sensor, self.F_robot_avg] + self.integrator.state()

    def set_state(self, s) -> None:
        (self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, sensor,
         self.t_sensor, self.F_robot_avg) = s[:10]
        self.sensor = bool(sensor)
        self.integrator.set_state(s[10:])


class RigidStepper:
    """Rigid end-effector (tool bolted to the flange, x_t = x_r) against the obstacle (eqs 3-4), force sensor.

    The contact force F_contact [N] is also the force on the flange (``F_robot``). The sensor trips, and latches,
    when F_contact first exceeds ``F_threshold``; the trip time is located inside the step.
    """

    def __init__(self, p: Params, h_max: float):
        self.p = p
        self._xr0 = self._vr = self._t0 = 0.0
        self.chi_c = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        x_o, F_thr = p.x_o, p.F_threshold
        self.integrator = EventIntegrator(self._rhs, [
            Switch("contact", lambda t, y: self._flange(t) - x_o),
            Switch("sensor", lambda t, y: self.force(t) - F_thr, once=True),
        ], self._on_event, h_max=h_max)

    def _flange(self, t: float) -> float:
        return self._xr0 + self._vr * (t - self._t0)

    def force(self, t: float) -> float:
        """Contact force [N] at ``t`` [s]."""
        return hertz_force(self._xr0 + self._vr * (t - self._t0) - self.p.x_o, self._vr, self.p.k_c, self.chi_c)

    def _rhs(self, t, y):
        return [self.force(t)]

    def _on_event(self, sw, t, y, rising):
        if rising and sw.name == "contact":
            self.chi_c = obstacle_chi(self.p, self._vr)
        elif rising and sw.name == "sensor":
            self.sensor = True
            self.t_sensor = t
        return None

    def start(self, t0: float, x_r: float, v_r: float) -> None:
        self._xr0, self._vr, self._t0 = x_r, v_r, t0
        self.integrator.init_sides(t0, [0.0])

    def advance(self, t: float, h: float, x_r: float, v_r: float) -> None:
        self._xr0, self._vr, self._t0 = x_r, v_r, t
        y = self.integrator.advance(t, [0.0], t + h)
        self.F_robot_avg = y[0] / h

    def state(self) -> list:
        return [self._xr0, self._vr, self._t0, self.chi_c, self.sensor, self.t_sensor,
                self.F_robot_avg] + self.integrator.state()

    def set_state(self, s) -> None:
        self._xr0, self._vr, self._t0, self.chi_c, sensor, self.t_sensor, self.F_robot_avg = s[:7]
        self.sensor = bool(sensor)
        self.integrator.set_state(s[7:])


class RobotStepper:
    """Reduced robot plant (eq 11) following the controller's trapezoidal motion law, with collision reading.

    ``m`` [kg] = m_r (+ m_t with the rigid end-effector). State: flange position ``x_r`` [m], velocity ``v_r``
    [m/s]; starts at rest at 0. The input force is held over the step. When the sensor input is first true the
    controller computes (t_detect, t_react) with :func:`models.controller.controller_times` from the trip time
    (the ``t_sensor`` input, or the step start if it is < 0) and brakes from t_react, a breakpoint of the
    integration. If that instant already passed when the robot learns of the trip (a communication step longer
    than the dead time or the scan gap), it reacts at the step start and records a note.
    """

    def __init__(self, m: float, k_r: float, c_r: float, law: MotionLaw, DT: float, reading: str,
                 T_scan: float, phase: float, h_max: float):
        if reading not in READINGS:
            raise ValueError(f"unknown controller reading {reading!r}; expected one of {READINGS}")
        self.m, self.k_r, self.c_r = m, k_r, c_r
        self.law = law
        self.DT, self.reading, self.T_scan, self.phase = DT, reading, T_scan, phase
        self.x_r = self.v_r = 0.0
        self.F = 0.0
        self.t_detect = self.t_react = -1.0
        self.notes: list[str] = []
        self.integrator = EventIntegrator(self._rhs, [], None, h_max=h_max)

    def _rhs(self, t, y):
        c = self.law.command(t)
        return [y[1], robot_acceleration(c.x_c, c.v_c, y[0], y[1], self.F, self.m, self.k_r, self.c_r)]

    def advance(self, t: float, h: float, F_robot: float, sensor: bool, t_sensor: float) -> None:
        if sensor and self.t_detect < 0.0:
            t_trip = t_sensor if 0.0 <= t_sensor <= t else t
            t_detect, t_react = controller_times(t_trip, self.DT, self.reading, self.T_scan, self.phase)
            if t_react < t:
                self.notes.append(f"the controller reaction instant {t_react!r} s had passed when the sensor "
                                  f"reached the robot at {t!r} s; braking from {t!r} s (shorten the step)")
                t_react = t
                t_detect = min(t_detect, t) if self.reading == "worst_case" else t
            self.t_detect, self.t_react = t_detect, t_react
            self.law.brake(t_react)
        self.F = F_robot
        y = self.integrator.advance(t, [self.x_r, self.v_r], t + h, self.law.switch_times())
        self.x_r, self.v_r = y

    def state(self) -> list:
        return [self.x_r, self.v_r, self.F, self.t_detect, self.t_react] + list(self.law.state()) + \
            self.integrator.state()

    def set_state(self, s) -> None:
        self.x_r, self.v_r, self.F, self.t_detect, self.t_react = s[:5]
        self.law.set_state(tuple(s[5:9]))
        self.integrator.set_state(s[9:])
