"""Monolithic reference solver: robot, controller, end-effector and obstacle in one accurate adaptive integrator.

The whole system of the paper (eqs 1-14) is integrated with scipy's DOP853 at tight tolerances. Integration stops
and restarts at every switch: obstacle contact on/off, forward end-stop on/off, back end-stop on/off, sensor trip,
end of the acceleration phase, reaction (braking start) and standstill. Contact onsets capture the approach
velocity that fixes the hysteresis coefficient (eq 4). This is the truth that co-simulation is measured against.

Obstacle models (parameter ``obstacle``): the paper's fixed wall (0, Hertz contact at x_o), a clamped body region
(2, a linear spring-damper at x_o) or a transient one (1): then the body region's effective mass m_o adds two
states, its surface position x_s and velocity v_s (m_o a_s = F_contact, ISO/TS 15066 Annex A). The outputs
``x_obstacle``, ``v_obstacle`` are that surface (x_o and 0 for the wall and a clamped body region).

The robot: Table 3's one mass (eq 11), or with a transmission stiffness ``k_g`` > 0 the two-mass (flexible-joint)
robot of :mod:`eecosim.models.robot` (T1-T3): its motor side adds two states, ``x_m`` and ``v_m`` (after all
others), and two columns of the same names to the result.

Each switch watches only the crossing away from the side it is on, so an event located a round-off before the
switching surface cannot fire twice.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.integrate import solve_ivp

from .controller import MotionLaw, controller_times
from .contact import body_region_acceleration
from .end_effector import (back_stop_chi, bistable_forces, obstacle_chi, preload_slider_position,
                           rigid_contact_force, rigid_robot_mass)
from .params import OBSTACLE_TRANSIENT, OBSTACLE_WALL, Params
from .robot import flange_acceleration, motor_acceleration, robot_acceleration, transmission_force
from .scenarios import CONFIGURATIONS, Scenario

COLUMNS = ("t", "x_c", "v_c", "acc_c", "x_r", "v_r", "a_r", "x_t", "v_t", "a_t", "x", "delta",
           "F_b", "F_e", "F_f", "F_contact", "F_robot", "sensor", "braking", "t_sensor", "t_detect", "t_react",
           "x_obstacle", "v_obstacle")


class SolverError(RuntimeError):
    """The reference integration failed; the message names the time and the last switch."""


@dataclass
class ReferenceResult:
    """Time series of a reference run (SI units, column names as in :data:`COLUMNS`) and its switch log."""

    configuration: str
    params: Params
    columns: dict[str, np.ndarray]
    events: list[tuple[float, str]]
    stats: dict = field(default_factory=dict)

    def to_pandas(self):
        import pandas as pd
        return pd.DataFrame(self.columns)

    def event_times(self, name: str) -> list[float]:
        return [t for t, n in self.events if n == name]


class _Switch:
    """A switching surface g(t, y) = 0 with the side (+1 / -1) the system is on."""

    __slots__ = ("name", "g", "side", "on_rise", "on_fall", "once")

    def __init__(self, name: str, g: Callable, side: int, on_rise=None, on_fall=None, once=False):
        self.name, self.g, self.side = name, g, side
        self.on_rise, self.on_fall, self.once = on_rise, on_fall, once

    def event(self):
        def f(t, y):
            return self.g(t, y)
        f.terminal = True
        f.direction = -self.side
        return f


class _Discrete:
    """What the reference models share of their discrete state: the log of switches, the sensor trip (detection,
    reaction after the dead time, braking) and the motion law's time events. Needs ``events``, ``law``, ``p``,
    ``reading``, ``T_scan``, ``phase``."""

    def _contact_off(self, t, y):
        self.events.append((t, "contact_off"))

    def _back_off(self, t, y):
        self.events.append((t, "back_stop_off"))

    def _trip(self, t, y):
        self.t_sensor = t
        self.t_detect, self.t_react = controller_times(t, self.p.DT, self.reading, self.T_scan, self.phase)
        self.law.brake(self.t_react)
        self.events.append((t, "sensor"))

    def next_time_event(self, t: float) -> float:
        later = [s for s in self.law.switch_times() if s > t * (1 + 1e-15) + 1e-15]
        return min(later) if later else math.inf


class _Model(_Discrete):
    """Continuous dynamics, switches and discrete state of one configuration."""

    def __init__(self, configuration: str, p: Params, reading: str, T_scan: float | None, phase: float,
                 initial: dict | None = None, drive: bool = True):
        if configuration not in CONFIGURATIONS:
            raise ValueError(f"unknown configuration {configuration!r}; expected one of {CONFIGURATIONS}")
        self.cfg, self.p = configuration, p
        # the robot's drive (eq 11's k_r and c_r terms); without it the flange is a free mass
        self.k_r, self.c_r = (p.k_r, p.c_r) if drive else (0.0, 0.0)
        self.body = p.obstacle == OBSTACLE_TRANSIENT   # x_s, v_s are two states after the robot's and the tool's
        self.two = p.k_g > 0                           # two-mass robot: x_m, v_m the last two states
        self.reading, self.T_scan, self.phase = reading, T_scan, phase
        self.law = MotionLaw(p.a_c, p.V_c, p.d_c)
        self.chi_c = 0.0
        self.chi_be = 0.0
        self.t_sensor = self.t_detect = self.t_react = -1.0
        self.events: list[tuple[float, str]] = []
        if configuration == "bistable":
            x0 = preload_slider_position(p)
            self.y0 = np.array([0.0, 0.0, x0 - p.C1, 0.0] + ([p.x_o, 0.0] if self.body else []) +
                               ([0.0, 0.0] if self.two else []))
            self.m_f = p.m_r - p.m_m       # flange side of the two-mass robot
            self.rhs = self._rhs_bistable
            C1, C2, s = p.C1, p.C2, p.s_sensor
            contact = (lambda t, y: y[2] - y[4]) if self.body else (lambda t, y: y[2] - p.x_o)
            self.switches = [
                _Switch("contact", contact, -1, self._contact_on, self._contact_off),
                _Switch("forward_stop", lambda t, y: y[2] - y[0], +1),  # x - C1 = x_t - x_r
                _Switch("back_stop", lambda t, y: -C2 - (y[2] - y[0] + C1), -1, self._back_on, self._back_off),
                _Switch("sensor", lambda t, y: (C1 - s) - (y[2] - y[0] + C1), -1, self._trip, once=True),
            ]
        else:
            self.m = rigid_robot_mass(p)
            self.y0 = np.array([0.0, 0.0] + ([p.x_o, 0.0] if self.body else []) + ([0.0, 0.0] if self.two else []))
            self.m_f = self.m - p.m_m      # flange side (with the tool) of the two-mass robot
            self.rhs = self._rhs_rigid
            if self.body:
                contact = lambda t, y: y[0] - y[2]  # noqa: E731
                force = lambda t, y: rigid_contact_force(p, y[0], y[1], self.chi_c, y[2], y[3])  # noqa: E731
            else:
                contact = lambda t, y: y[0] - p.x_o  # noqa: E731
                force = lambda t, y: rigid_contact_force(p, y[0], y[1], self.chi_c)  # noqa: E731
            self.switches = [
                _Switch("contact", contact, -1, self._contact_on, self._contact_off),
                _Switch("sensor", lambda t, y: force(t, y) - p.F_threshold, -1, self._trip, once=True),
            ]
        self.i_s = 4 if configuration == "bistable" else 2     # index of x_s (a transient body region)
        self.i_m = len(self.y0) - 2                             # index of x_m (the two-mass robot)
        # v_r first: it also sets the motor side, which v_m then overrides
        for name, v in sorted((initial or {}).items(), key=lambda kv: kv[0] != "v_r"):
            if name not in ("v_r", "v_s", "v_m") or not math.isfinite(v):
                raise ValueError(f"initial: expected a finite 'v_r', 'v_m' or 'v_s' [m/s], got {name!r} = {v!r}")
            if name == "v_s" and not self.body:
                raise ValueError("initial: 'v_s' needs a transient body region (obstacle = 1)")
            if name == "v_m" and not self.two:
                raise ValueError("initial: 'v_m' needs the two-mass robot (k_g > 0)")
            if name == "v_r":
                self.y0[1] = v
                if configuration == "bistable":
                    self.y0[3] = v           # the tool moves with the flange
                if self.two:
                    self.y0[self.i_m + 1] = v    # and the motor side
            elif name == "v_m":
                self.y0[self.i_m + 1] = v
            else:
                self.y0[self.i_s + 1] = v

    # -- dynamics (y arrives as an ndarray: unpacked to Python floats, whose arithmetic is the same IEEE double
    # arithmetic as numpy's scalars but several times faster)
    def _rhs_bistable(self, t, y):
        if self.two:
            return self._rhs_two_mass(t, y)
        if self.body:
            x_r, v_r, x_t, v_t, x_s, v_s = y.tolist()
        else:
            x_r, v_r, x_t, v_t = y.tolist()
            x_s, v_s = self.p.x_o, 0.0
        c = self.law.command(t)
        f = bistable_forces(self.p, x_r, v_r, x_t, v_t, self.chi_c, self.chi_be, x_s, v_s)
        a_r = robot_acceleration(c.x_c, c.v_c, x_r, v_r, f.F_robot, self.p.m_r, self.k_r, self.c_r)
        if self.body:
            return [v_r, a_r, v_t, f.a_t, v_s, body_region_acceleration(f.F_contact, self.p.m_o)]
        return [v_r, a_r, v_t, f.a_t]

    def _rhs_rigid(self, t, y):
        if self.two:
            return self._rhs_two_mass(t, y)
        c = self.law.command(t)
        if self.body:
            x_r, v_r, x_s, v_s = y.tolist()
            F_c = rigid_contact_force(self.p, x_r, v_r, self.chi_c, x_s, v_s)
            return [v_r, robot_acceleration(c.x_c, c.v_c, x_r, v_r, F_c, self.m, self.k_r, self.c_r), v_s,
                    body_region_acceleration(F_c, self.p.m_o)]
        x_r, v_r = y.tolist()
        F_c = rigid_contact_force(self.p, x_r, v_r, self.chi_c)
        return [v_r, robot_acceleration(c.x_c, c.v_c, x_r, v_r, F_c, self.m, self.k_r, self.c_r)]

    def _rhs_two_mass(self, t, y):
        """Either configuration with the two-mass robot (T1-T3): the flange is the flange side, the drive acts on
        the motor side (x_m, v_m: the last two states)."""
        p = self.p
        Y = y.tolist()
        x_r, v_r = Y[0], Y[1]
        x_m, v_m = Y[-2], Y[-1]
        x_s, v_s = (Y[self.i_s], Y[self.i_s + 1]) if self.body else (p.x_o, 0.0)
        c = self.law.command(t)
        if self.cfg == "bistable":
            x_t, v_t = Y[2], Y[3]
            f = bistable_forces(p, x_r, v_r, x_t, v_t, self.chi_c, self.chi_be, x_s, v_s)
            F_robot, F_c, tool = f.F_robot, f.F_contact, [v_t, f.a_t]
        else:
            F_c = rigid_contact_force(p, x_r, v_r, self.chi_c, x_s, v_s)
            F_robot, tool = F_c, []
        F_g = transmission_force(x_m, v_m, x_r, v_r, p.k_g, p.c_g)
        out = [v_r, flange_acceleration(F_g, F_robot, self.m_f)] + tool
        if self.body:
            out += [v_s, body_region_acceleration(F_c, p.m_o)]
        return out + [v_m, motor_acceleration(c.x_c, c.v_c, x_m, v_m, F_g, p.m_m, self.k_r, self.c_r)]

    # -- switch handlers (t, y at the switch)
    def _tool_v(self, y):
        return y[3] if self.cfg == "bistable" else y[1]

    def _contact_on(self, t, y):
        if self.p.obstacle == OBSTACLE_WALL:   # a body region has no hysteresis coefficient
            self.chi_c = obstacle_chi(self.p, self._tool_v(y))
        self.events.append((t, "contact_on"))

    def _back_on(self, t, y):
        self.chi_be = back_stop_chi(self.p, -(y[3] - y[1]))
        self.events.append((t, "back_stop_on"))

    # -- outputs
    def outputs(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The columns of :data:`COLUMNS` at the sample times ``t`` [s] with states ``Y`` (one column per sample).

        The commanded motion and the forces are evaluated on whole arrays by :func:`_commands`,
        :func:`_bistable_arrays` and :func:`_hertz_array`, which repeat the scalar laws operation for operation
        (``tests/models/test_reference_outputs.py`` checks every sample against them, bit for bit)."""
        p = self.p
        n = len(t)
        x_c, v_c, acc_c = _commands(self.law, np.asarray(t, dtype=float))
        out = {"t": np.array(t, dtype=float), "x_c": x_c.copy(), "v_c": v_c.copy(), "acc_c": acc_c.copy()}
        if self.body:
            x_s, v_s = np.array(Y[self.i_s], dtype=float), np.array(Y[self.i_s + 1], dtype=float)
        else:
            x_s, v_s = np.full(n, p.x_o), np.zeros(n)
        if self.cfg == "bistable":
            x_r, v_r, x_t, v_t = (np.array(Y[i], dtype=float) for i in range(4))
            f = _bistable_arrays(p, x_r, v_r, x_t, v_t, self.chi_c, self.chi_be, x_s, v_s)
            a_r = self._flange_acc(x_c, v_c, x_r, v_r, f["F_robot"], Y, p.m_r)
            out.update(x_r=x_r, v_r=v_r, a_r=a_r, x_t=x_t, v_t=v_t, a_t=f["a_t"], x=f["x"], delta=x_t - x_s,
                       F_b=f["F_b"], F_e=f["F_e"], F_f=f["F_f"], F_contact=f["F_contact"], F_robot=f["F_robot"])
        else:
            x_r, v_r = (np.array(Y[i], dtype=float) for i in range(2))
            F_c = _obstacle_array(p, x_r, v_r, self.chi_c, x_s, v_s)
            a_r = self._flange_acc(x_c, v_c, x_r, v_r, F_c, Y, self.m)
            zero = np.zeros(n)
            out.update(x_r=x_r, v_r=v_r, a_r=a_r, x_t=x_r.copy(), v_t=v_r.copy(), a_t=a_r.copy(),
                       x=np.full(n, math.nan), delta=x_r - x_s, F_b=zero, F_e=zero.copy(), F_f=zero.copy(),
                       F_contact=F_c, F_robot=F_c.copy())
        out["x_obstacle"], out["v_obstacle"] = x_s, v_s
        out["sensor"] = ((self.t_sensor >= 0) & (t >= self.t_sensor)).astype(float)
        out["braking"] = ((self.t_react >= 0) & (t >= self.t_react)).astype(float)
        for k in ("t_sensor", "t_detect", "t_react"):
            v = getattr(self, k)
            out[k] = np.where((v >= 0) & (t >= v), v, -1.0)
        cols = {k: out[k] for k in COLUMNS}
        if self.two:
            cols["x_m"], cols["v_m"] = np.array(Y[self.i_m], dtype=float), np.array(Y[self.i_m + 1], dtype=float)
        return cols

    def _flange_acc(self, x_c, v_c, x_r, v_r, F_robot, Y, m):
        """Flange acceleration on arrays: eq 11 (mass ``m``), or T3 of the two-mass robot."""
        if not self.two:
            return robot_acceleration(x_c, v_c, x_r, v_r, F_robot, m, self.k_r, self.c_r)
        F_g = transmission_force(np.array(Y[self.i_m], dtype=float), np.array(Y[self.i_m + 1], dtype=float), x_r,
                                 v_r, self.p.k_g, self.p.c_g)
        return flange_acceleration(F_g, F_robot, self.m_f)


def _commands(law: MotionLaw, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:meth:`eecosim.models.controller.MotionLaw.command` on an array of times: (x_c, v_c, acc_c)."""
    a_c, V_c, d_c, t1 = law.a_c, law.V_c, law.d_c, law.t_cruise
    t_brake, xb, vb, t_stop = law.state()
    x_cruise = 0.5 * a_c * t1 ** 2
    accel, cruise = (t > 0.0) & (t < t1), t >= t1
    x = np.where(accel, 0.5 * a_c * t * t, np.where(cruise, x_cruise + V_c * (t - t1), 0.0))
    v = np.where(accel, a_c * t, np.where(cruise, V_c, 0.0))
    acc = np.where(accel, a_c, 0.0)
    if t_brake != math.inf:
        tau = t - t_brake
        ts = t_stop - t_brake
        after = t > t_brake
        braking = after & (tau < ts)
        stopped = after & ~(tau < ts)
        x = np.where(braking, xb + vb * tau - 0.5 * d_c * tau * tau, np.where(stopped, xb + 0.5 * vb * ts, x))
        v = np.where(braking, vb - d_c * tau, np.where(stopped, 0.0, v))
        acc = np.where(braking, -d_c, np.where(stopped, 0.0, acc))
    return x, v, acc


def _hertz_array(delta: np.ndarray, rate: np.ndarray, k: float, chi: float) -> np.ndarray:
    """:func:`eecosim.models.contact.hertz_force` on arrays: d^1.5 (k + chi rate) where d > 0 and it pushes, else 0."""
    d = np.where(delta > 0.0, delta, 0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        f = d * np.sqrt(d) * (k + chi * rate)
    return np.where((delta > 0.0) & (f > 0.0), f, 0.0)


def _body_array(delta: np.ndarray, rate: np.ndarray, k_o: float, c_o: float) -> np.ndarray:
    """:func:`eecosim.models.contact.body_region_force` on arrays: k_o d + c_o rate where d > 0 and it pushes, else 0."""
    f = k_o * delta + c_o * rate
    return np.where((delta > 0.0) & (f > 0.0), f, 0.0)


def _obstacle_array(p: Params, x_t, v_t, chi_c: float, x_s, v_s) -> np.ndarray:
    """:func:`eecosim.models.end_effector.obstacle_force` on arrays."""
    if p.obstacle == OBSTACLE_WALL:
        return _hertz_array(x_t - p.x_o, v_t, p.k_c, chi_c)
    return _body_array(x_t - x_s, v_t - v_s, p.k_o, p.c_o)


def _bistable_arrays(p: Params, x_r, v_r, x_t, v_t, chi_c: float, chi_be: float, x_s=None,
                     v_s=None) -> dict[str, np.ndarray]:
    """:func:`eecosim.models.end_effector.bistable_forces` on arrays (same operations, same order, same results)."""
    x = x_t - x_r + p.C1
    x_dot = v_t - v_r
    L = np.sqrt(p.H * p.H + x * x)
    spring = p.N * p.k_b * (p.L0 - L) / L
    F_b = spring * x
    F_c = _obstacle_array(p, x_t, v_t, chi_c, x_s, v_s)
    fwd = -p.k_fe * (x - p.C1) - p.c_fe * x_dot
    back = _hertz_array(-p.C2 - x, -x_dot, p.k_be, chi_be)
    F_e = np.where(x > p.C1, np.where(fwd < 0.0, fwd, 0.0), np.where(x < -p.C2, back, 0.0))
    if p.mu:
        F_n = spring * p.H   # math.tanh per sample: numpy's tanh may differ from it in the last bit
        F_f = p.mu * np.abs(F_n) * np.array([math.tanh(u) for u in ((v_r - v_t) / p.v0).tolist()], dtype=float)
    else:
        F_f = 0.0
    a_t = (F_b - F_c + F_e + F_f) / p.m_t
    F_robot = F_b + F_e + F_f
    n = len(x)
    return {"x": x, "F_b": F_b, "F_contact": F_c, "F_e": F_e, "F_f": np.broadcast_to(F_f, (n,)).copy(),
            "a_t": a_t, "F_robot": F_robot}


def simulate(configuration: str, params: Params, stop_time: float, *, reading: str = "worst_case",
             T_scan: float | None = None, scan_phase: float = 0.0, rtol: float = 1e-10, atol: float = 1e-13,
             sample_interval: float = 1e-4, fine_interval: float = 1e-5, max_step: float = 1e-3,
             include_steps: bool = True, initial: dict | None = None, drive: bool = True) -> ReferenceResult:
    """Integrate the whole system from rest to ``stop_time`` [s].

    ``configuration``: 'bistable' or 'rigid'. ``reading``: controller reading ('worst_case' or 'sampled' with
    ``T_scan`` [s], default DT, and ``scan_phase`` [s]). Samples: every ``sample_interval`` [s], every switch and,
    with ``include_steps``, every accepted solver step (dense where the dynamics are fast, so peaks are resolved).
    While the tool touches the obstacle or the slider its back end-stop, samples come every ``fine_interval``
    [s] instead, so that force peaks are resolved to well below 0.1%. ``max_step`` [s] bounds the solver step.

    ``initial`` sets initial velocities [m/s] other than rest: ``"v_r"`` the flange (and, bi-stable, the tool on
    its forward end-stop with it), ``"v_s"`` a transient body region (``obstacle`` = 1). ``drive=False`` removes
    the robot's drive (k_r and c_r of eq 11 taken as 0: the flange is a free mass m_r, + m_t rigid) -- with
    ``initial={"v_r": v}`` the free two-mass collision of ISO/TS 15066 Annex A. With the two-mass robot
    (``k_g`` > 0) ``"v_r"`` also sets its motor side and ``"v_m"`` sets the motor side alone.
    """
    params.validate()
    if not (stop_time > 0 and math.isfinite(stop_time)):
        raise ValueError(f"stop_time must be a finite time > 0 s, got {stop_time!r}")
    m = _Model(configuration, params, reading, T_scan, scan_phase, initial, drive)
    cols, stats = integrate(m, 0.0, stop_time, rtol=rtol, atol=atol, sample_interval=sample_interval,
                            fine_interval=fine_interval, max_step=max_step, include_steps=include_steps)
    return ReferenceResult(configuration, params, cols, m.events, stats)


def integrate(m, t_start: float, stop_time: float, *, rtol: float, atol: float, sample_interval: float,
              fine_interval: float, max_step: float, include_steps: bool) -> tuple[dict[str, np.ndarray], dict]:
    """Integrate the model ``m`` from ``t_start`` (its state ``m.y0``) to ``stop_time`` [s], stopping and
    restarting at every switch and time event; the columns of ``m.outputs`` and the solver's counts.

    ``m`` offers ``y0``, ``rhs(t, y)``, ``switches`` (:class:`_Switch`), ``events``, ``law``,
    ``next_time_event(t)`` and ``outputs(t, Y)`` (:class:`_Model`, or the nonlinear arm of
    :mod:`eecosim.models.arm_reference`); a handler that sets ``m.stopped`` ends the run at its switch.
    Samples as :func:`simulate` describes."""
    wall0 = time.perf_counter()
    t, y = t_start, m.y0.copy()
    for sw in m.switches:
        g = sw.g(t, y)
        sw.side = 1 if g > 0 else -1
    chunks: list[dict[str, np.ndarray]] = []
    n_segments = n_steps = 0
    last_event_t, repeats = -1.0, 0
    first = True
    while t < stop_time and not getattr(m, "stopped", False):
        t_next = min(m.next_time_event(t), stop_time)
        active = [sw for sw in m.switches]
        sol = solve_ivp(m.rhs, (t, t_next), y, method="DOP853", rtol=rtol, atol=atol, max_step=max_step,
                        events=[sw.event() for sw in active], dense_output=True)
        n_segments += 1
        n_steps += len(sol.t) - 1
        if sol.status == -1:
            raise SolverError(f"reference integration failed at t = {sol.t[-1]:.9g} s: {sol.message} "
                              f"(last switch: {m.events[-1] if m.events else 'none'})")
        t_end = float(sol.t[-1])
        # samples of this segment: grid points inside (t, t_end], solver steps, and the segment end
        ts = np.arange(math.floor(t / sample_interval) + 1, math.floor(t_end / sample_interval) + 1) * sample_interval
        if any(sw.side > 0 for sw in active if sw.name in ("contact", "back_stop")):
            ts = np.concatenate([ts, np.arange(t, t_end, fine_interval)])
        if include_steps:
            ts = np.concatenate([ts, sol.t[1:]])
        ts = np.unique(np.concatenate([[t], ts, [t_end]] if first else [ts, [t_end]]))
        ts = ts[(ts >= (t if first else np.nextafter(t, np.inf))) & (ts <= t_end)]
        first = False
        Y = sol.sol(ts)
        Y[:, -1] = sol.y[:, -1]
        chunks.append(m.outputs(ts, Y))
        y = sol.y[:, -1].copy()
        if sol.status == 1:
            fired = [i for i, te in enumerate(sol.t_events) if len(te)]
            i = min(fired, key=lambda j: sol.t_events[j][0])
            sw = active[i]
            y = np.array(sol.y_events[i][0], dtype=float)
            t_end = float(sol.t_events[i][0])
            rising = sw.side < 0
            sw.side = -sw.side
            handler = sw.on_rise if rising else sw.on_fall
            if handler is None:
                m.events.append((t_end, f"{sw.name}_{'on' if rising else 'off'}"))
            else:
                handler(t_end, y)
            if sw.once:
                m.switches.remove(sw)
            if t_end <= last_event_t + 1e-12:
                repeats += 1
                if repeats > 1000:
                    raise SolverError(f"switch {sw.name!r} chatters at t = {t_end:.9g} s: no progress")
            else:
                repeats = 0
            last_event_t = t_end
        t = t_end
    cols = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    stats = {"segments": n_segments, "steps": n_steps, "samples": len(cols["t"]),
             "wall_time_s": time.perf_counter() - wall0, "rtol": rtol, "atol": atol, "method": "DOP853",
             "t_stop_motion": m.law.t_stop if m.law.t_stop != math.inf else None}
    return cols, stats


def run_scenario(sc: Scenario, **kwargs) -> ReferenceResult:
    """Run a named scenario (see :mod:`eecosim.models.scenarios`) with the reference solver."""
    return simulate(sc.configuration, sc.params, sc.stop_time, reading=kwargs.pop("reading", sc.controller),
                    **kwargs)
