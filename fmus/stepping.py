"""Co-simulation steppers: the three subsystems advanced over one communication step (no FMI imports).

Each stepper owns its continuous state, its discrete state (captured hysteresis coefficients, latched sensor,
brake times) and an :class:`models.integrate.EventIntegrator`; ``advance(t, h, ...)`` integrates from ``t`` to
``t + h`` [s] with the inputs of the step and returns nothing (read the attributes / :meth:`outputs`). The
physics are the functions of :mod:`models`; the FMU classes in this package only move values in and out.

Within a step the end-effectors move the flange as x_r + v_r tau + a_r tau^2 / 2, tau = t - t_n (not as a jump;
a_r defaults to 0) and the robot holds its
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


H_FREE_MAX = 1e-4  # s, substep bound of the rigid end-effector away from the obstacle
H_MIN = 1e-7       # s, smallest substep the stiffness-based bound may ask for


def _hertz_bound(delta: float, k: float, chi: float, m: float) -> float:
    """Substep bound [s] for a Hertz contact with hysteresis damping at penetration ``delta`` [m] on mass ``m``
    [kg]: omega h <= 0.05 with omega = sqrt(1.5 k delta^0.5 / m), and damping rate chi delta^1.5 / m times h <= 0.5.
    Right after the onset (delta ~ 0) the bound is 1e-5 s, so the first substeps do not jump deep into it."""
    if delta <= 0.0:
        return 1e-5
    sq = math.sqrt(delta)
    omega = math.sqrt(1.5 * k * sq / m)
    rate = chi * delta * sq / m
    h = 0.05 / omega if omega > 0.0 else 1e-5
    if rate * h > 0.5:
        h = 0.5 / rate
    return min(h, 1e-4) if delta > 1e-7 else min(h, 1e-5)


class BistableStepper:
    """Bi-stable end-effector (eqs 1-4, 8-10, 12-14) driven by the flange motion.

    State: tool position ``x_t`` [m], velocity ``v_t`` [m/s]; the impulse of the flange force over the step is
    integrated alongside (``F_robot_avg`` [N] = impulse / step). Initial state (``start(t0, x_r, v_r)``): at rest
    relative to the flange on the preloaded forward end-stop, x = :func:`preload_slider_position`.
    """

    def __init__(self, p: Params, h_max: float):
        self.p = p
        self._xr0 = self._vr = self._ar = self._t0 = 0.0
        self.x_t = self.v_t = 0.0
        self.chi_c = self.chi_be = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        # extremes over the last step and event bookkeeping for the metrics (see step_extremes)
        self.ext = [0.0] * 6          # F_contact_max, F_robot_max, F_robot_min, v_t_min, a_t_min, a_t_max
        self.n_onsets = 0
        self._pushing = False
        self.t_contact = self.t_backstop = -1.0
        C1, C2, s = p.C1, p.C2, p.s_sensor
        x_o = p.x_o
        xr = self._flange
        self.integrator = EventIntegrator(self._rhs, [
            Switch("contact", lambda t, y: y[0] - x_o),
            Switch("forward_stop", lambda t, y: y[0] - xr(t)),                   # x - C1
            Switch("back_stop", lambda t, y: -C2 - (y[0] - xr(t) + C1)),         # -C2 - x
            Switch("sensor", lambda t, y: (C1 - s) - (y[0] - xr(t) + C1), once=True),
        ], self._on_event, h_max=h_max, monitor=self._monitor, bound=self._bound)
        # away from the obstacle and the back end-stop the stiffest motion is the slider on its forward end-stop
        self.h_free = min(h_max, 0.15 / math.sqrt(p.k_fe / p.m_t))
        self._sw_contact, self._sw_back = self.integrator.switches[0], self.integrator.switches[2]

    def _bound(self, t, y) -> float:
        """Substep bound [s] from the local stiffness and damping of the contacts (RK4 resolves omega h <= 0.05
        and rate h <= 0.5; force peaks then sampled to ~3e-4), the forward end-stop's omega elsewhere, h_max at
        most, H_MIN at least."""
        h = self.h_free
        p = self.p
        if self._sw_contact.side > 0:
            h = min(h, _hertz_bound(y[0] - p.x_o, p.k_c, self.chi_c, p.m_t))
        if self._sw_back.side > 0:
            tau = t - self._t0
            x = y[0] - (self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)) + p.C1
            h = min(h, _hertz_bound(-p.C2 - x, p.k_be, self.chi_be, p.m_t))
        return h if h > H_MIN else H_MIN

    def _reset_extremes(self, t: float) -> None:
        f = self.outputs(t)
        self.ext = [f.F_contact, f.F_robot, f.F_robot, self.v_t, f.a_t, f.a_t]
        self._pushing = f.F_contact > 0.0

    def _monitor(self, t, y):
        tau = t - self._t0
        f = bistable_forces(self.p, self._xr0 + tau * (self._vr + 0.5 * self._ar * tau), self._vr + self._ar * tau,
                            y[0], y[1], self.chi_c, self.chi_be)
        e = self.ext
        if f.F_contact > e[0]:
            e[0] = f.F_contact
        if f.F_robot > e[1]:
            e[1] = f.F_robot
        if f.F_robot < e[2]:
            e[2] = f.F_robot
        if y[1] < e[3]:
            e[3] = y[1]
        if f.a_t < e[4]:
            e[4] = f.a_t
        if f.a_t > e[5]:
            e[5] = f.a_t
        pushing = f.F_contact > 0.0
        if pushing and not self._pushing:
            self.n_onsets += 1
        self._pushing = pushing

    def _flange(self, t: float) -> float:
        """Flange position [m] inside the step: x_r + v_r tau + a_r tau^2 / 2, tau = t - t_n."""
        tau = t - self._t0
        return self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)

    def _flange_v(self, t: float) -> float:
        return self._vr + self._ar * (t - self._t0)

    def _rhs(self, t, y):
        tau = t - self._t0
        f = bistable_forces(self.p, self._xr0 + tau * (self._vr + 0.5 * self._ar * tau), self._vr + self._ar * tau,
                            y[0], y[1], self.chi_c, self.chi_be)
        return [y[1], f.a_t, f.F_robot]

    def _on_event(self, sw, t, y, rising):
        if not rising:
            return None
        if sw.name == "contact":
            self.chi_c = obstacle_chi(self.p, y[1])
            if self.t_contact < 0.0:
                self.t_contact = t
        elif sw.name == "back_stop":
            self.chi_be = back_stop_chi(self.p, -(y[1] - self._flange_v(t)))
            if self.t_backstop < 0.0:
                self.t_backstop = t
        elif sw.name == "sensor":
            self.sensor = True
            self.t_sensor = t
        return None

    def start(self, t0: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        """Initial state at ``t0`` [s] for the flange at ``x_r`` [m] moving at ``v_r`` [m/s] (``a_r`` [m/s^2])."""
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t0
        self.x_t = x_r + preload_slider_position(self.p) - self.p.C1
        self.v_t = v_r
        self.integrator.init_sides(t0, [self.x_t, self.v_t, 0.0])
        self._reset_extremes(t0)

    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        """Integrate over [t, t + h] [s] with the flange at x_r + v_r tau + a_r tau^2 / 2."""
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t
        self._reset_extremes(t)
        y = self.integrator.advance(t, [self.x_t, self.v_t, 0.0], t + h)
        self.x_t, self.v_t = y[0], y[1]
        self.F_robot_avg = y[2] / h

    def outputs(self, t: float):
        """:class:`models.end_effector.BistableForces` at ``t`` [s] (flange extrapolated with the step's v_r)."""
        return bistable_forces(self.p, self._flange(t), self._flange_v(t), self.x_t, self.v_t, self.chi_c,
                               self.chi_be)

    def state(self) -> list:
        return [self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, self.sensor,
                self.t_sensor, self.F_robot_avg, self.n_onsets, self._pushing, self.t_contact,
                self.t_backstop, self._ar] + list(self.ext) + self.integrator.state()

    def set_state(self, s) -> None:
        (self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, sensor,
         self.t_sensor, self.F_robot_avg, n_onsets, pushing, self.t_contact, self.t_backstop, self._ar) = s[:15]
        self.sensor, self._pushing, self.n_onsets = bool(sensor), bool(pushing), int(n_onsets)
        self.ext = list(s[15:21])
        self.integrator.set_state(s[21:])


class RigidStepper:
    """Rigid end-effector (tool bolted to the flange, x_t = x_r) against the obstacle (eqs 3-4), force sensor.

    The contact force F_contact [N] is also the force on the flange (``F_robot``). The sensor trips, and latches,
    when F_contact first exceeds ``F_threshold``; the trip time is located inside the step.
    """

    def __init__(self, p: Params, h_max: float):
        self.p = p
        self._xr0 = self._vr = self._ar = self._t0 = 0.0
        self.chi_c = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        self.F_contact_max = 0.0
        self.n_onsets = 0
        self._pushing = False
        self.t_contact = -1.0
        x_o, F_thr = p.x_o, p.F_threshold
        self.integrator = EventIntegrator(self._rhs, [
            Switch("contact", lambda t, y: self._flange(t) - x_o),
            Switch("sensor", lambda t, y: self.force(t) - F_thr, once=True),
        ], self._on_event, h_max=h_max, monitor=self._monitor, bound=self._bound)
        self._sw_contact = self.integrator.switches[0]

    def _bound(self, t, y) -> float:
        """Substep bound [s]: h_max in contact, H_FREE_MAX otherwise (the flange's motion is prescribed)."""
        return self.integrator.h_max if self._sw_contact.side > 0 else max(self.integrator.h_max, H_FREE_MAX)

    def _monitor(self, t, y):
        F = self.force(t)
        if F > self.F_contact_max:
            self.F_contact_max = F
        if F > 0.0 and not self._pushing:
            self.n_onsets += 1
        self._pushing = F > 0.0

    def _flange(self, t: float) -> float:
        tau = t - self._t0
        return self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)

    def force(self, t: float) -> float:
        """Contact force [N] at ``t`` [s]."""
        tau = t - self._t0
        return hertz_force(self._xr0 + tau * (self._vr + 0.5 * self._ar * tau) - self.p.x_o,
                           self._vr + self._ar * tau, self.p.k_c, self.chi_c)

    def _rhs(self, t, y):
        return [self.force(t)]

    def _on_event(self, sw, t, y, rising):
        if rising and sw.name == "contact":
            self.chi_c = obstacle_chi(self.p, self._vr + self._ar * (t - self._t0))
            if self.t_contact < 0.0:
                self.t_contact = t
        elif rising and sw.name == "sensor":
            self.sensor = True
            self.t_sensor = t
        return None

    def start(self, t0: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t0
        self.integrator.init_sides(t0, [0.0])
        self.F_contact_max = self.force(t0)
        self._pushing = self.F_contact_max > 0.0

    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t
        self.F_contact_max = self.force(t)
        self._pushing = self.F_contact_max > 0.0
        y = self.integrator.advance(t, [0.0], t + h)
        self.F_robot_avg = y[0] / h

    def state(self) -> list:
        return [self._xr0, self._vr, self._t0, self.chi_c, self.sensor, self.t_sensor,
                self.F_robot_avg, self.F_contact_max, self.n_onsets, self._pushing,
                self.t_contact, self._ar] + self.integrator.state()

    def set_state(self, s) -> None:
        (self._xr0, self._vr, self._t0, self.chi_c, sensor, self.t_sensor, self.F_robot_avg,
         self.F_contact_max, n_onsets, pushing, self.t_contact, self._ar) = s[:12]
        self.sensor, self.n_onsets, self._pushing = bool(sensor), int(n_onsets), bool(pushing)
        self.integrator.set_state(s[12:])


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
            # the trip time may lie inside this step (Gauss-Seidel with the end-effector first) or before it
            t_trip = t_sensor if 0.0 <= t_sensor <= t + h else t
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

    def acceleration(self, t: float) -> float:
        """Flange acceleration [m/s^2] at ``t`` [s] with the force of the last step."""
        c = self.law.command(t)
        return robot_acceleration(c.x_c, c.v_c, self.x_r, self.v_r, self.F, self.m, self.k_r, self.c_r)

    def state(self) -> list:
        return [self.x_r, self.v_r, self.F, self.t_detect, self.t_react] + list(self.law.state()) + \
            self.integrator.state()

    def set_state(self, s) -> None:
        self.x_r, self.v_r, self.F, self.t_detect, self.t_react = s[:5]
        self.law.set_state(tuple(s[5:9]))
        self.integrator.set_state(s[9:])
