"""Co-simulation steppers: the three subsystems advanced over one communication step (no FMI imports).

Each stepper owns its continuous state, its discrete state (captured hysteresis coefficients, latched sensor,
brake times) and its integration; ``advance(t, h, ...)`` integrates from ``t`` to ``t + h`` [s] with the inputs of
the step and returns nothing (read the attributes / :meth:`outputs`). The physics are the laws of :mod:`models`;
the FMU classes in this package only move values in and out.

Within a step the end-effectors move the flange as x_r + v_r tau + a_r tau^2 / 2, tau = t - t_n (not as a jump;
a_r defaults to 0) and the robot holds its input force F_robot constant (connect the end-effector's
``F_robot_avg`` to pass each step's exact impulse).

This is the FMUs' hot loop, so it is written for CPython's speed, not for generality:

* The bi-stable end-effector fuses RK4 with its right-hand side (:func:`bistable_rhs`, the laws of
  :func:`eecosim.models.end_effector.bistable_forces` inlined, the same floating-point operations in the same order, so
  the same numbers; ``tests/fmus/test_stepping.py`` checks that bit for bit), keeps its state in local floats
  (no lists, tuples of results or NamedTuples per substep), reuses the right-hand side at a substep's end for the
  step extremes and as the next substep's first stage (first same as last), and takes the substep from the local
  stiffness (:func:`_hertz_bound`, the forward end-stop's omega).
* Switches (contact onset, end-stop engagement, sensor trip) are located inside the substep by
  :func:`eecosim.models.integrate.locate` (Illinois regula falsi, 4-8 trials instead of ~27 bisections).
* The rigid end-effector's force is a function of the prescribed flange motion only: a step that cannot reach the
  obstacle is a single substep with no evaluation at all; in contact the impulse is Simpson's rule (what RK4 is on
  a right-hand side that does not depend on the state), two force evaluations per substep.
* The robot plant (eq 11) is linear with a piecewise-quadratic command and a force held over the step: it is
  propagated exactly, one 2x2 transition matrix per piece between the motion law's breakpoints (cached per piece
  length), instead of RK4 substeps; the two-mass robot (k_g > 0) likewise with a 4x4 one (:func:`expm`).
"""

from __future__ import annotations

import math

from eecosim.models.controller import READINGS, MotionLaw, controller_times
from eecosim.models.contact import body_region_force, hertz_force, hysteresis_coefficient
from eecosim.models.end_effector import bistable_forces, preload_slider_position
from eecosim.models.integrate import locate
from eecosim.models.params import Params
from eecosim.models.robot import (flange_acceleration, motor_acceleration, robot_acceleration,
                                   transmission_force, two_mass_frequency)


BISTABLE_H_MAX = 1e-3   # s, default h_max of the FMUs (parameter h_max)
RIGID_H_MAX = 1e-5      # s, the rigid end-effector's substep in contact
ROBOT_H_MAX = 1e-4      # s, accepted by the robot, not needed (exact propagation)
H_FREE_MAX = 1e-4  # s, substep bound of the rigid end-effector away from the obstacle
RIGID_H_REST = 1e-3  # s, ... and resting on it
H_MIN = 1e-7       # s, smallest substep the stiffness-based bound may ask for
K_STOP = 0.3       # omega_fe h on the forward end-stop (bi-stable end-effector)
H_CONTACT = 1e-4   # s, largest substep in a Hertz contact
W_REST = 0.2       # omega h in a Hertz contact at rest (0.05 in an impact)
H_NEAR = 1e-4      # s, substep of a free slider near a switching surface (a shorter graze is not seen)
T_TOL = 1e-12      # s, events are located to this


def _check_h_max(h_max: float) -> None:
    if not (h_max > 0 and math.isfinite(h_max)):
        raise ValueError(f"h_max must be a finite time > 0 s, got {h_max!r}")


def _hertz_bound(delta: float, k: float, chi: float, m: float, h_cap: float = 1e-4,
                 delta_dot: float = math.inf, h_rest: float = 1e-4, rel: float = 0.02) -> float:
    """Substep bound [s] for a Hertz contact with hysteresis damping at penetration ``delta`` [m] on mass ``m``
    [kg]: omega h <= 0.05 with omega = sqrt(1.5 k delta^0.5 / m), and damping rate chi delta^1.5 / m times h <= 0.5;
    at most ``h_cap`` while the penetration moves (more than ``rel`` of itself in ``h_cap`` at the rate
    ``delta_dot`` [m/s]: an impact, whose force peak must be sampled), at most ``h_rest`` otherwise (a body
    resting on the contact). Right after the onset (delta <= 1e-7 m) at most 1e-5 s, so the first substeps do not
    jump deep into it."""
    if delta <= 0.0:
        return 1e-5
    sq = math.sqrt(delta)
    omega = math.sqrt(1.5 * k * sq / m)
    rate = chi * delta * sq / m
    resting = delta > 1e-7 and abs(delta_dot) * h_rest < rel * delta
    wh = W_REST if resting else 0.05
    h = wh / omega if omega > 0.0 else 1e-5
    if rate * h > 0.5:
        h = 0.5 / rate
    if delta <= 1e-7:
        return min(h, 1e-5)
    return min(h, h_rest if resting and h_rest > h_cap else h_cap)


def _linear_bound(delta: float, k: float, c: float, m: float, h_cap: float, delta_dot: float, h_rest: float,
                  rel: float = 0.02) -> float:
    """Substep bound [s] for a linear spring-damper contact (a body region, :func:`eecosim.models.contact.body_region_force`)
    of stiffness ``k`` [N/m] and damping ``c`` [N.s/m] on mass ``m`` [kg]: omega h <= 0.05 with omega = sqrt(k / m)
    and damping rate c / m times h <= 0.5, at most ``h_cap`` while the penetration ``delta`` [m] moves (more than
    ``rel`` of itself in ``h_rest`` at the rate ``delta_dot`` [m/s]: an impact), else omega h <= W_REST and at most
    ``h_rest`` (resting on it)."""
    omega = math.sqrt(k / m)
    resting = delta > 1e-7 and abs(delta_dot) * h_rest < rel * delta
    h = (W_REST if resting else 0.05) / omega
    rate = c / m
    if rate * h > 0.5:
        h = 0.5 / rate
    return min(h, h_rest if resting and h_rest > h_cap else h_cap)


def _arrival(d: float, w: float, a: float) -> float:
    """Lower bound [s] of the time to close a gap ``d`` > 0 [m] at closing speed ``w`` [m/s] with a closing
    acceleration of at most ``a`` >= 0 [m/s^2] (0 for a closed gap)."""
    if d <= 0.0:
        return 0.0
    if w < 0.0:
        w = 0.0
    if a > 0.0:
        return 2.0 * d / (w + math.sqrt(w * w + 2.0 * a * d))
    return d / w if w > 0.0 else math.inf


def bistable_rhs(p: Params):
    """``bind(t0, x_r0, v_r, a_r, chi_c, chi_be) -> rhs``, with ``rhs(t, x_t, v_t, x_s, v_s) -> (a_t, F_robot,
    F_contact)`` [m/s^2, N, N]: :func:`eecosim.models.end_effector.bistable_forces` for the flange at x_r0 + v_r tau +
    a_r tau^2 / 2, tau = t - t0, and the obstacle surface at x_s moving at v_s (used by a body region only; the
    wall is at x_o), written out on local floats (no NamedTuple, no attribute look-ups). Same operations in the
    same order as the laws of :mod:`eecosim.models.contact` and :mod:`eecosim.models.end_effector`, so the results are
    identical."""
    sqrt, tanh = math.sqrt, math.tanh
    wall = p.obstacle == 0
    k_o, c_o = p.k_o, p.c_o
    C1, H, L0, m_t = p.C1, p.H, p.L0, p.m_t
    HH = p.H * p.H
    NKb = p.N * p.k_b
    mC2 = -p.C2
    x_o, k_c, k_be, k_fe, c_fe = p.x_o, p.k_c, p.k_be, p.k_fe, p.c_fe
    mu, v0 = p.mu, p.v0

    def bind(t0: float, xr0: float, vr: float, ar: float, chi_c: float, chi_be: float):
        half_ar = 0.5 * ar

        def rhs(t: float, X: float, V: float, S: float, W: float):
            tau = t - t0
            vf = vr + ar * tau
            x = X - (xr0 + tau * (vr + half_ar * tau)) + C1
            L = sqrt(HH + x * x)
            spring = NKb * (L0 - L) / L
            F_b = spring * x
            if wall:
                d = X - x_o
                if d > 0.0:
                    F_c = d * sqrt(d) * (k_c + chi_c * V)
                    if F_c <= 0.0:
                        F_c = 0.0
                else:
                    F_c = 0.0
            else:
                d = X - S
                if d > 0.0:
                    F_c = k_o * d + c_o * (V - W)
                    if F_c <= 0.0:
                        F_c = 0.0
                else:
                    F_c = 0.0
            if x > C1:
                F_e = -k_fe * (x - C1) - c_fe * (V - vf)
                if F_e >= 0.0:
                    F_e = 0.0
            elif x < mC2:
                d = mC2 - x
                F_e = d * sqrt(d) * (k_be + chi_be * -(V - vf))
                if F_e <= 0.0:
                    F_e = 0.0
            else:
                F_e = 0.0
            if mu:
                F_f = mu * abs(spring * H) * tanh((vf - V) / v0)
                return (F_b - F_c + F_e + F_f) / m_t, F_b + F_e + F_f, F_c
            return (F_b - F_c + F_e + 0.0) / m_t, F_b + F_e + 0.0, F_c

        return rhs

    return bind


def _bistable_rk4(rhs, body: bool, m_o: float, t: float, hs: float, t_end: float, X: float, V: float, J: float,
                  S: float, W: float, a1: float, F1: float, Fc1: float) -> tuple:
    """One RK4 step of length ``hs`` [s] from ``t`` to ``t_end`` (= t + hs as the caller has it) of the tool
    (``X``, ``V``), the impulse ``J`` and, with ``body``, a transient body region's mass ``m_o`` (x_s = ``S``,
    v_s = ``W``: x_s' = v_s, v_s' = F_contact / m_o), first stage (a1, F1, Fc1) given:
    (x_t, v_t, impulse, x_s, v_s) at t_end. The substeps of :meth:`BistableStepper.advance` and the trials of its
    event location (the C port's ``bistable_rk4``)."""
    hh = 0.5 * hs
    tm = t + hh
    X2, V2 = X + hh * V, V + hh * a1
    if body:
        b1 = Fc1 / m_o
        S2, W2 = S + hh * W, W + hh * b1
        a2, F2, Fc = rhs(tm, X2, V2, S2, W2)
        b2 = Fc / m_o
        X3, V3 = X + hh * V2, V + hh * a2
        S3, W3 = S + hh * W2, W + hh * b2
        a3, F3, Fc = rhs(tm, X3, V3, S3, W3)
        b3 = Fc / m_o
        X4, V4 = X + hs * V3, V + hs * a3
        S4, W4 = S + hs * W3, W + hs * b3
        a4, F4, Fc = rhs(t_end, X4, V4, S4, W4)
        b4 = Fc / m_o
        h6 = hs / 6.0
        Sn = S + h6 * (W + 2.0 * (W2 + W3) + W4)
        Wn = W + h6 * (b1 + 2.0 * (b2 + b3) + b4)
    else:
        a2, F2, _ = rhs(tm, X2, V2, S, W)
        X3, V3 = X + hh * V2, V + hh * a2
        a3, F3, _ = rhs(tm, X3, V3, S, W)
        X4, V4 = X + hs * V3, V + hs * a3
        a4, F4, _ = rhs(t_end, X4, V4, S, W)
        h6 = hs / 6.0
        Sn, Wn = S, W
    return (X + h6 * (V + 2.0 * (V2 + V3) + V4), V + h6 * (a1 + 2.0 * (a2 + a3) + a4),
            J + h6 * (F1 + 2.0 * (F2 + F3) + F4), Sn, Wn)


class BistableStepper:
    """Bi-stable end-effector (eqs 1-4, 8-10, 12-14) driven by the flange motion.

    State: tool position ``x_t`` [m], velocity ``v_t`` [m/s]; the impulse of the flange force over the step is
    integrated alongside (``F_robot_avg`` [N] = impulse / step). Initial state (``start(t0, x_r, v_r)``): at rest
    relative to the flange on the preloaded forward end-stop, x = :func:`preload_slider_position`.

    Obstacle (``p.obstacle``): the fixed wall (Hertz, eq 3), or a body region (linear, a clamped one at x_o, a
    transient one whose effective mass m_o is two more states, its surface ``x_s`` [m] and velocity ``v_s``
    [m/s], integrated with the tool by the same RK4: m_o a_s = F_contact). For the wall and a clamped body region
    x_s = x_o and v_s = 0 stay constant.

    Switches (side +1: g > 0): ``contact`` g = x_t - x_s, ``forward_stop`` g = x - C1, ``back_stop`` g = -C2 - x,
    ``sensor`` g = (C1 - s_sensor) - x (latched: watched until it first fires). Substeps (:meth:`_bound`, asked
    at every substep, so re-planned after every event), at most ``h_max``, at least :data:`H_MIN`:

    * on the forward end-stop :data:`K_STOP` / omega_fe, omega_fe = sqrt(k_fe / m_t);
    * in a Hertz contact (obstacle, back end-stop) omega h <= 0.05 and damping rate h <= 0.5, at most
      :data:`H_CONTACT`, in an impact; once the penetration changes by less than 2 % per ``h_max`` (a body
      resting on the contact) omega h <= :data:`W_REST` and up to ``h_max`` (:func:`_hertz_bound`); in a body
      region the same with its constant omega = sqrt(k_o / m), m = m_t clamped, the reduced mass
      m_t m_o / (m_t + m_o) transient (:func:`_linear_bound`);
    * a free slider: omega h <= 0.05 on the springs' largest stiffness and half the time it needs to reach the
      nearest switching surface at its current speed and acceleration, but never less than :data:`H_NEAR`
      there (a graze shorter than that is not seen);
    * with slide friction (mu > 0, a stiff damper near stiction) never more than on the forward end-stop.

    Measured against the substep of 1e-4 s everywhere (0.15 / omega_fe on the stop) this takes 2.6x fewer
    substeps on the paper's scenarios and map corners and moves no metric by more than 0.002 % of the reference
    (``results/benchmarks.md``).
    """

    SWITCHES = ("contact", "forward_stop", "back_stop", "sensor")

    def __init__(self, p: Params, h_max: float):
        _check_h_max(h_max)
        self.p = p
        self.h_max = h_max
        self._xr0 = self._vr = self._ar = self._t0 = 0.0
        self.x_t = self.v_t = 0.0
        self.x_s, self.v_s = p.x_o, 0.0     # obstacle surface (moves only for a transient body region)
        self.body = p.obstacle == 1
        # mass that oscillates on a body region's spring: the tool, or the tool against the free body mass
        self.m_contact = p.m_t if p.obstacle != 1 else p.m_t * p.m_o / (p.m_t + p.m_o)
        self.chi_c = self.chi_be = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        # extremes over the last step and event bookkeeping for the metrics (see step_extremes)
        self.ext = [0.0] * 6          # F_contact_max, F_robot_max, F_robot_min, v_t_min, a_t_min, a_t_max
        self.n_onsets = 0
        self._pushing = False
        self.t_contact = self.t_backstop = -1.0
        self.sides = [-1, -1, -1, -1]
        self.active = [True, True, True, True]
        self.n_substeps = self.n_rhs = self.n_events = 0
        self.h_stop = max(H_MIN, min(h_max, K_STOP / math.sqrt(p.k_fe / p.m_t)))   # on the forward end-stop
        self.h_cap = min(h_max, H_CONTACT)                                  # in a Hertz contact, at most
        self.h_rest = h_max                                                 # resting in one, at most
        self.h_near = min(h_max, H_NEAR)                                    # free slider near a switch
        # free slider: the springs' largest stiffness |dF_b/dx| = N k_b (L0 - H) / H (at x = 0)
        self.h_spring = 0.05 / math.sqrt(p.N * p.k_b * (p.L0 - p.H) / p.H / p.m_t)
        # slide friction (eq 13) is a stiff damper near stiction (rate mu |F_n| / (v0 m_t)): with it every phase
        # keeps the forward end-stop's bound
        self.h_friction = self.h_stop if p.mu else math.inf
        self._bind = bistable_rhs(p)

    # ------------------------------------------------------------------ kinematics and switches
    def _flange(self, t: float) -> float:
        """Flange position [m] inside the step: x_r + v_r tau + a_r tau^2 / 2, tau = t - t_n."""
        tau = t - self._t0
        return self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)

    def _flange_v(self, t: float) -> float:
        return self._vr + self._ar * (t - self._t0)

    def _g(self, t: float, X: float, S: float) -> list:
        """The switch values at (t, x_t = X, x_s = S)."""
        p = self.p
        tau = t - self._t0
        d = X - (self._xr0 + tau * (self._vr + 0.5 * self._ar * tau))
        return [X - S, d, -p.C2 - (d + p.C1), (p.C1 - p.s_sensor) - (d + p.C1)]

    def _crossed(self, g: list) -> bool:
        sides, active = self.sides, self.active
        for j in range(4):
            if active[j] and (g[j] > 0.0) != (sides[j] > 0):
                return True
        return False

    def _fire(self, t: float, X: float, V: float, g: list) -> None:
        """Handle every active switch crossed at (t, X, V) (switch values ``g``): flip its side, capture the
        hysteresis coefficient at a contact onset (eq 4), latch the sensor, note first onsets."""
        sides, active, p = self.sides, self.active, self.p
        for j in range(4):
            if not (active[j] and (g[j] > 0.0) != (sides[j] > 0)):
                continue
            rising = sides[j] < 0
            sides[j] = -sides[j]
            self.n_events += 1
            if j == 3:
                active[3] = False
            if not rising:
                continue
            if j == 0:
                if p.obstacle == 0:     # a body region has no hysteresis coefficient
                    self.chi_c = hysteresis_coefficient(p.k_c, p.e_c, V)
                if self.t_contact < 0.0:
                    self.t_contact = t
            elif j == 2:
                self.chi_be = hysteresis_coefficient(p.k_be, p.e_be, -(V - self._flange_v(t)))
                if self.t_backstop < 0.0:
                    self.t_backstop = t
            elif j == 3:
                self.sensor = True
                self.t_sensor = t
        for j in range(4):   # a discrete update may move a switching surface: re-read the sides
            if active[j]:
                sides[j] = 1 if g[j] > 0.0 else -1

    def _bound(self, t: float, X: float, V: float, a_t: float, S: float, W: float) -> float:
        """Substep bound [s] at (t, x_t = X, v_t = V, a_t, obstacle surface x_s = S, v_s = W): in a Hertz contact
        (obstacle, back end-stop) from its local stiffness and damping (RK4 resolves omega h <= 0.05 and rate h <=
        0.5; force peaks then sampled to ~3e-4), in a body region from its omega (:func:`_linear_bound`), on the
        forward end-stop K_STOP / omega_fe; a free slider from the springs' stiffness and, while it is far from
        every switching surface, half the time it needs to reach the nearest one (never less than ``h_near``
        there); with friction never more than on the forward end-stop; ``h_max`` at most, H_MIN at least."""
        p = self.p
        sides = self.sides
        h = self.h_max
        free = True
        if sides[1] > 0:
            h = self.h_stop
            free = False
        if sides[0] > 0:
            if p.obstacle == 0:
                b = _hertz_bound(X - p.x_o, p.k_c, self.chi_c, p.m_t, self.h_cap, V, self.h_rest)
            else:
                b = _linear_bound(X - S, p.k_o, p.c_o, self.m_contact, self.h_cap, V - W, self.h_rest)
            if b < h:
                h = b
            free = False
        if sides[2] > 0 or free:
            tau = t - self._t0
            x = X - (self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)) + p.C1
            if sides[2] > 0:
                b = _hertz_bound(-p.C2 - x, p.k_be, self.chi_be, p.m_t, self.h_cap,
                                 -(V - (self._vr + self._ar * tau)), self.h_rest)
                if b < h:
                    h = b
            else:
                # free slider: the obstacle ahead of the tool, the end-stops and the sensor plane around x
                xd = V - (self._vr + self._ar * tau)
                acc = abs(a_t) + abs(self._ar)
                T = _arrival(S - X, V - W, abs(a_t))
                T = min(T, _arrival(p.C1 - x, xd, acc), _arrival(x + p.C2, -xd, acc))
                if self.active[3]:
                    T = min(T, _arrival(x - (p.C1 - p.s_sensor), -xd, acc))
                b = 0.5 * T
                if b < self.h_near:
                    b = self.h_near
                if self.h_spring < b:
                    b = self.h_spring
                if b < h:
                    h = b
        if self.h_friction < h:
            h = self.h_friction
        return h if h > H_MIN else H_MIN

    # ------------------------------------------------------------------ stepping
    def start(self, t0: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        """Initial state at ``t0`` [s] for the flange at ``x_r`` [m] moving at ``v_r`` [m/s] (``a_r`` [m/s^2])."""
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t0
        self.x_t = x_r + preload_slider_position(self.p) - self.p.C1
        self.v_t = v_r
        self.x_s, self.v_s = self.p.x_o, 0.0
        g = self._g(t0, self.x_t, self.x_s)
        for j in range(4):
            self.sides[j] = 1 if g[j] > 0.0 else -1
        f = self.outputs(t0)
        self.ext = [f.F_contact, f.F_robot, f.F_robot, self.v_t, f.a_t, f.a_t]
        self._pushing = f.F_contact > 0.0

    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        """Integrate over [t, t + h] [s] with the flange at x_r + v_r tau + a_r tau^2 / 2."""
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t
        t0 = t
        bind = self._bind
        rhs = bind(t0, x_r, v_r, a_r, self.chi_c, self.chi_be)
        X, V, J = self.x_t, self.v_t, 0.0
        S, W = self.x_s, self.v_s
        a1, F1, Fc1 = rhs(t, X, V, S, W)
        e0, e1, e2, e3, e4, e5 = Fc1, F1, F1, V, a1, a1     # extremes over the step, from its start
        pushing = Fc1 > 0.0
        n_onsets = self.n_onsets
        n_sub = n_rhs = 0
        g = self._g(t, X, S)
        if self._crossed(g):        # an input jump between steps moved the state across a switch
            self._fire(t, X, V, g)
            rhs = bind(t0, x_r, v_r, a_r, self.chi_c, self.chi_be)
            a1, F1, Fc1 = rhs(t, X, V, S, W)
            n_rhs += 1
        # local copies for the switch tests (the hot path)
        p = self.p
        body, m_o = self.body, p.m_o
        C1 = p.C1
        mC2 = -p.C2
        cs = p.C1 - p.s_sensor
        half_ar = 0.5 * a_r
        sides, active = self.sides, self.active
        t_tol = T_TOL
        b = t + h
        h_stop = self.h_stop
        while t < b:
            if sides[1] > 0 and sides[0] < 0 and sides[2] < 0:
                hb = h_stop         # on the forward end-stop only: the common case, and its bound is a constant
            else:
                hb = self._bound(t, X, V, a1, S, W)
            rest = b - t
            n = math.ceil(rest / hb - 1e-9)
            t_end = b if n <= 1 else t + rest / n
            hs = t_end - t
            if hs <= 0.0:
                t = t_end
                continue
            # one fused RK4 step (first stage = the right-hand side at the substep start, kept from the last one)
            Xn, Vn, Jn, Sn, Wn = _bistable_rk4(rhs, body, m_o, t, hs, t_end, X, V, J, S, W, a1, F1, Fc1)
            n_sub += 1
            n_rhs += 4
            # the switches at the substep end
            tau = t_end - t0
            d = Xn - (x_r + tau * (v_r + half_ar * tau))
            if ((((Xn - Sn) > 0.0) != (sides[0] > 0)) or
                    (active[1] and (d > 0.0) != (sides[1] > 0)) or
                    (active[2] and (mC2 - (d + C1) > 0.0) != (sides[2] > 0)) or
                    (active[3] and (cs - (d + C1) > 0.0) != (sides[3] > 0))):
                t_ev, X, V, J, S, W = self._locate(rhs, t, X, V, J, S, W, a1, F1, Fc1, t_end,
                                                   (Xn, Vn, Jn, Sn, Wn), t_tol)
                n_rhs += self._trials * 3
                self._fire(t_ev, X, V, self._g(t_ev, X, S))
                rhs = bind(t0, x_r, v_r, a_r, self.chi_c, self.chi_be)
                t = t_ev
            else:
                t, X, V, J, S, W = t_end, Xn, Vn, Jn, Sn, Wn
            a1, F1, Fc1 = rhs(t, X, V, S, W)
            n_rhs += 1
            # step extremes and contact onsets at the substep end (or the event)
            if Fc1 > e0:
                e0 = Fc1
            if F1 > e1:
                e1 = F1
            elif F1 < e2:
                e2 = F1
            if V < e3:
                e3 = V
            if a1 < e4:
                e4 = a1
            elif a1 > e5:
                e5 = a1
            if Fc1 > 0.0:
                if not pushing:
                    n_onsets += 1
                pushing = True
            else:
                pushing = False
        self.x_t, self.v_t = X, V
        self.x_s, self.v_s = S, W
        self.F_robot_avg = J / h
        self.ext = [e0, e1, e2, e3, e4, e5]
        self.n_onsets, self._pushing = n_onsets, pushing
        self.n_substeps += n_sub
        self.n_rhs += n_rhs

    def _locate(self, rhs, t, X, V, J, S, W, a1, F1, Fc1, t_end, y_end, t_tol):
        """The earliest switch crossing in (t, t_end] (``y_end`` = (x_t, v_t, impulse, x_s, v_s) at t_end):
        (t_event, x_t, v_t, impulse, x_s, v_s) just past it."""
        hs = t_end - t
        self._trials = 0
        body, m_o = self.body, self.p.m_o

        def trial(tau):
            self._trials += 1
            y = _bistable_rk4(rhs, body, m_o, t, tau, t + tau, X, V, J, S, W, a1, F1, Fc1)
            return y, self._g(t + tau, y[0], y[3])

        sides = [s if a else 0 for s, a in zip(self.sides, self.active)]
        tau, y = locate(trial, sides, self._g(t, X, S), self._g(t_end, y_end[0], y_end[3]), y_end, hs, t_tol)
        return (t_end if tau == hs else t + tau), y[0], y[1], y[2], y[3], y[4]

    def outputs(self, t: float):
        """:class:`eecosim.models.end_effector.BistableForces` at ``t`` [s] (flange extrapolated with the step's v_r)."""
        return bistable_forces(self.p, self._flange(t), self._flange_v(t), self.x_t, self.v_t, self.chi_c,
                               self.chi_be, self.x_s, self.v_s)

    def state(self) -> list:
        s = [self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, self.sensor,
             self.t_sensor, self.F_robot_avg, self.n_onsets, self._pushing, self.t_contact,
             self.t_backstop, self._ar] + list(self.ext) + [self.n_substeps, self.n_rhs, self.n_events]
        for side, act in zip(self.sides, self.active):
            s += [side, 1 if act else 0]
        return s + [self.x_s, self.v_s]

    def set_state(self, s) -> None:
        (self._xr0, self._vr, self._t0, self.x_t, self.v_t, self.chi_c, self.chi_be, sensor,
         self.t_sensor, self.F_robot_avg, n_onsets, pushing, self.t_contact, self.t_backstop, self._ar) = s[:15]
        self.sensor, self._pushing, self.n_onsets = bool(sensor), bool(pushing), int(n_onsets)
        self.ext = list(s[15:21])
        self.n_substeps, self.n_rhs, self.n_events = int(s[21]), int(s[22]), int(s[23])
        for j in range(4):
            self.sides[j] = int(s[24 + 2 * j])
            self.active[j] = bool(s[25 + 2 * j])
        self.x_s, self.v_s = s[32], s[33]


class RigidStepper:
    """Rigid end-effector (tool bolted to the flange, x_t = x_r) against the obstacle (eqs 3-4), force sensor.

    The contact force F_contact [N] is also the force on the flange (``F_robot``). The sensor trips, and latches,
    when F_contact first exceeds ``F_threshold``; the trip time is located inside the step. The force follows from
    the prescribed flange motion, so only its impulse is integrated (Simpson's rule on substeps of ``h_max`` in
    contact, of :data:`RIGID_H_REST` while the tool rests on the obstacle -- its penetration changing by less than
    2 % per that time --, :data:`H_FREE_MAX` elsewhere); a step over which the flange cannot reach the obstacle is
    one substep with zero force.

    A body region (``p.obstacle`` 1, 2) pushes with :func:`eecosim.models.contact.body_region_force` on the penetration
    x_r - x_s. Clamped, x_s = x_o and the force is again a function of the flange motion alone (Simpson). A
    transient one's mass is the state (``x_s``, ``v_s``: m_o a_s = F_contact, free flight out of contact),
    integrated with the impulse by RK4 in contact at most 0.05 / omega_o, omega_o = sqrt(k_o / m_o).
    """

    def __init__(self, p: Params, h_max: float):
        _check_h_max(h_max)
        self.p = p
        self.h_max = h_max
        self._xr0 = self._vr = self._ar = self._t0 = 0.0
        self.chi_c = 0.0
        self.sensor = False
        self.t_sensor = -1.0
        self.F_robot_avg = 0.0
        self.F_contact_max = 0.0
        self.n_onsets = 0
        self._pushing = False
        self.t_contact = -1.0
        self.sides = [-1, -1]           # contact: g = x_r - x_s; sensor: g = F_contact - F_threshold
        self.active = [True, True]
        self.n_substeps = self.n_rhs = self.n_events = 0
        self.x_s, self.v_s = p.x_o, 0.0  # obstacle surface (moves only for a transient body region)
        self.body = p.obstacle == 1
        self.h_body = 0.05 / math.sqrt(p.k_o / p.m_o) if self.body else math.inf

    def _flange(self, t: float) -> float:
        tau = t - self._t0
        return self._xr0 + tau * (self._vr + 0.5 * self._ar * tau)

    def force(self, t: float) -> float:
        """Contact force [N] at ``t`` [s] (the obstacle surface where it is now)."""
        return self.force_at(t, self.x_s, self.v_s)

    def force_at(self, t: float, S: float, W: float) -> float:
        """Contact force [N] at ``t`` [s] with the obstacle surface at ``S`` [m] moving at ``W`` [m/s] (the wall
        is at x_o)."""
        tau = t - self._t0
        p = self.p
        if p.obstacle == 0:
            return hertz_force(self._xr0 + tau * (self._vr + 0.5 * self._ar * tau) - p.x_o,
                               self._vr + self._ar * tau, p.k_c, self.chi_c)
        return body_region_force(self._xr0 + tau * (self._vr + 0.5 * self._ar * tau) - S,
                                 (self._vr + self._ar * tau) - W, p.k_o, p.c_o)

    def _g(self, t: float, F: float, S: float) -> list:
        return [self._flange(t) - S, F - self.p.F_threshold]

    def _crossed(self, g) -> bool:
        return any(a and (x > 0.0) != (s > 0) for x, s, a in zip(g, self.sides, self.active))

    def _fire(self, t: float, g: list, S: float, W: float) -> None:
        for j in range(2):
            if not (self.active[j] and (g[j] > 0.0) != (self.sides[j] > 0)):
                continue
            rising = self.sides[j] < 0
            self.sides[j] = -self.sides[j]
            self.n_events += 1
            if j == 1:
                self.active[1] = False
            if rising and j == 0:
                if self.p.obstacle == 0:     # a body region has no hysteresis coefficient
                    self.chi_c = hysteresis_coefficient(self.p.k_c, self.p.e_c,
                                                        self._vr + self._ar * (t - self._t0))
                if self.t_contact < 0.0:
                    self.t_contact = t
            elif rising and j == 1:
                self.sensor = True
                self.t_sensor = t
        g = self._g(t, self.force_at(t, S, W), S)   # the captured chi changes the force: re-read the sides
        for j in range(2):
            if self.active[j]:
                self.sides[j] = 1 if g[j] > 0.0 else -1

    def _reachable(self, t: float, b: float, S: float, W: float) -> bool:
        """Whether the flange may reach the obstacle surface (within 1 pm) somewhere in [t, b]; the surface is at
        ``S`` [m] at ``t`` and moves at ``W`` [m/s] (a free body region, out of contact)."""
        t1, t2 = t - self._t0, b - self._t0
        ar = self._ar
        if W == 0.0:
            top = max(self._flange(t), self._flange(b))
            if ar < 0.0:
                tv = -self._vr / ar
                if t1 < tv < t2:
                    top = max(top, self._flange(self._t0 + tv))
            return top > S - 1e-12
        # the gap flange - surface, a quadratic in time with velocity v_r - W at the step start
        top = max(self._flange(t) - S, self._flange(b) - (S + W * (b - t)))
        if ar < 0.0:
            tv = (W - self._vr) / ar
            if t1 < tv < t2:
                top = max(top, self._flange(self._t0 + tv) - (S + W * (self._t0 + tv - t)))
        return top > -1e-12

    def start(self, t0: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t0
        self.x_s, self.v_s = self.p.x_o, 0.0
        F = self.force(t0)
        g = self._g(t0, F, self.x_s)
        for j in range(2):
            self.sides[j] = 1 if g[j] > 0.0 else -1
        self.F_contact_max = F
        self._pushing = F > 0.0

    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0) -> None:
        self._xr0, self._vr, self._ar, self._t0 = x_r, v_r, a_r, t
        force = self.force_at
        S, W = self.x_s, self.v_s
        F0 = force(t, S, W)
        Fmax, pushing, n_onsets = F0, F0 > 0.0, self.n_onsets
        g = self._g(t, F0, S)
        if self._crossed(g):
            self._fire(t, g, S, W)
            F0 = force(t, S, W)
        J = 0.0
        b = t + h
        sides, active = self.sides, self.active
        F_thr = self.p.F_threshold
        body, h_body = self.body, self.h_body
        h_in, h_out = self.h_max, max(self.h_max, H_FREE_MAX)
        h_rest = max(self.h_max, RIGID_H_REST)
        n_sub = n_rhs = 0
        while t < b:
            if sides[0] < 0 and not self._reachable(t, b, S, W):
                # the flange stays short of the obstacle: zero force to the end of the step
                S = S + W * (b - t)
                t, F0 = b, 0.0
                n_sub += 1
                pushing = False
                break
            if sides[0] > 0:
                # in contact: h_max; resting on it (the penetration changes by < 2 % per RIGID_H_REST) up to that
                tau = t - self._t0
                d = self._xr0 + tau * (self._vr + 0.5 * self._ar * tau) - S
                hb = h_rest if abs((self._vr + self._ar * tau) - W) * h_rest < 0.02 * d else h_in
                if h_body < hb:
                    hb = h_body
            else:
                hb = h_out
            rest = b - t
            n = math.ceil(rest / hb - 1e-9)
            t_end = b if n <= 1 else t + rest / n
            hs = t_end - t
            if hs <= 0.0:
                t = t_end
                continue
            if body:
                Sn, Wn, Jn = self._rk4(t, hs, S, W, J, F0)
                F1 = force(t_end, Sn, Wn)
                n_rhs += 4
            else:
                Fm = force(t + 0.5 * hs, S, W)
                F1 = force(t_end, S, W)
                Jn = J + hs / 6.0 * (F0 + 2.0 * (Fm + Fm) + F1)
                Sn, Wn = S, W
                n_rhs += 2
            n_sub += 1
            gc = self._flange(t_end) - Sn
            if (((gc > 0.0) != (sides[0] > 0)) or (active[1] and (F1 - F_thr > 0.0) != (sides[1] > 0))):
                t0_, J0, Fa, S0, W0 = t, J, F0, S, W

                def trial(tau):
                    if body:
                        s1, w1, j1 = self._rk4(t0_, tau, S0, W0, J0, Fa)
                        f1 = force(t0_ + tau, s1, w1)
                        return (j1, f1, s1, w1), self._g(t0_ + tau, f1, s1)
                    fm = force(t0_ + 0.5 * tau, S0, W0)
                    f1 = force(t0_ + tau, S0, W0)
                    return (J0 + tau / 6.0 * (Fa + 2.0 * (fm + fm) + f1), f1, S0, W0), self._g(t0_ + tau, f1, S0)

                s = [sd if a else 0 for sd, a in zip(sides, active)]
                tau, y = locate(trial, s, self._g(t, F0, S), [gc, F1 - F_thr], (Jn, F1, Sn, Wn), hs, T_TOL)
                t = t_end if tau == hs else t + tau
                J, S, W = y[0], y[2], y[3]
                self._fire(t, self._g(t, y[1], S), S, W)
                F0 = force(t, S, W)
            else:
                t, J, F0, S, W = t_end, Jn, F1, Sn, Wn
            if F0 > Fmax:
                Fmax = F0
            if F0 > 0.0:
                if not pushing:
                    n_onsets += 1
                pushing = True
            else:
                pushing = False
        self.x_s, self.v_s = S, W
        self.F_robot_avg = J / h
        self.F_contact_max, self._pushing, self.n_onsets = Fmax, pushing, n_onsets
        self.n_substeps += n_sub
        self.n_rhs += n_rhs

    def _rk4(self, t: float, hs: float, S: float, W: float, J: float, F0: float) -> tuple:
        """One RK4 step of length ``hs`` [s] from ``t`` of the transient body region (x_s' = v_s, v_s' = F / m_o)
        and the impulse (J' = F), F = :meth:`force_at` and ``F0`` the force at the start: (x_s, v_s, impulse)."""
        force, m_o = self.force_at, self.p.m_o
        hh = 0.5 * hs
        tm = t + hh
        b1 = F0 / m_o
        S2, W2 = S + hh * W, W + hh * b1
        F2 = force(tm, S2, W2)
        b2 = F2 / m_o
        S3, W3 = S + hh * W2, W + hh * b2
        F3 = force(tm, S3, W3)
        b3 = F3 / m_o
        S4, W4 = S + hs * W3, W + hs * b3
        F4 = force(t + hs, S4, W4)
        b4 = F4 / m_o
        h6 = hs / 6.0
        return (S + h6 * (W + 2.0 * (W2 + W3) + W4), W + h6 * (b1 + 2.0 * (b2 + b3) + b4),
                J + h6 * (F0 + 2.0 * (F2 + F3) + F4))

    def state(self) -> list:
        s = [self._xr0, self._vr, self._t0, self.chi_c, self.sensor, self.t_sensor,
             self.F_robot_avg, self.F_contact_max, self.n_onsets, self._pushing,
             self.t_contact, self._ar, self.n_substeps, self.n_rhs, self.n_events]
        for side, act in zip(self.sides, self.active):
            s += [side, 1 if act else 0]
        return s + [self.x_s, self.v_s]

    def set_state(self, s) -> None:
        (self._xr0, self._vr, self._t0, self.chi_c, sensor, self.t_sensor, self.F_robot_avg,
         self.F_contact_max, n_onsets, pushing, self.t_contact, self._ar) = s[:12]
        self.sensor, self.n_onsets, self._pushing = bool(sensor), int(n_onsets), bool(pushing)
        self.n_substeps, self.n_rhs, self.n_events = int(s[12]), int(s[13]), int(s[14])
        for j in range(2):
            self.sides[j] = int(s[15 + 2 * j])
            self.active[j] = bool(s[16 + 2 * j])
        self.x_s, self.v_s = s[19], s[20]


EXPM_ORDER = 14       # Taylor terms of expm on a matrix scaled to a 1-norm <= 1/2: truncation < 2.3e-17


def matmul(A: list, B: list) -> list:
    """The matrix product A B of square matrices (lists of rows), each sum accumulated from k = 0 up."""
    n = len(A)
    out = []
    for i in range(n):
        Ai = A[i]
        row = []
        for j in range(n):
            acc = Ai[0] * B[0][j]
            for k in range(1, n):
                acc += Ai[k] * B[k][j]
            row.append(acc)
        out.append(row)
    return out


def expm(A: list, h: float) -> list:
    """exp(A h) of a square matrix ``A`` (list of rows, [1/s]) over ``h`` [s]: scaling and squaring, X = A h
    halved until its 1-norm is <= 1/2 (exact: powers of two), the Taylor series of exp(X) to :data:`EXPM_ORDER`
    terms, squared back. Plain loops in a fixed order, so the C port (``expm`` in eecosim_stepping.c) gives the same
    bits; accurate to a few hundred ulps of the largest entry (the squarings)."""
    n = len(A)
    X = [[a * h for a in row] for row in A]
    norm = 0.0
    for j in range(n):
        col = 0.0
        for i in range(n):
            col += abs(X[i][j])
        if col > norm:
            norm = col
    squarings = 0
    scale = 1.0
    while norm > 0.5:
        norm *= 0.5
        scale *= 0.5
        squarings += 1
    X = [[x * scale for x in row] for row in X]
    E = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    T = [row[:] for row in E]
    for k in range(1, EXPM_ORDER + 1):
        T = matmul(T, X)
        for i in range(n):
            Ti, Ei = T[i], E[i]
            for j in range(n):
                Ti[j] = Ti[j] / k
                Ei[j] = Ei[j] + Ti[j]
    for _ in range(squarings):
        E = matmul(E, E)
    return E


class RobotStepper:
    """Reduced robot plant (eq 11) following the controller's trapezoidal motion law, with collision reading.

    ``m`` [kg] = m_r (+ m_t with the rigid end-effector). State: flange position ``x_r`` [m], velocity ``v_r``
    [m/s]; starts at rest at 0. The input force is held over the step. When the sensor input is first true the
    controller computes (t_detect, t_react) with :func:`eecosim.models.controller.controller_times` from the trip time
    (the ``t_sensor`` input, or the step start if it is < 0) and brakes from t_react, a breakpoint of the
    integration. If that instant already passed when the robot learns of the trip (a communication step longer
    than the dead time or the scan gap), it reacts at the step start and records a note.

    Integration is exact: between breakpoints the commanded acceleration is constant and the force held, so the
    tracking error e = x_r - x_c obeys e'' + (c/m) e' + (k/m) e = -(F/m + acc_c), a damped oscillator about the
    constant e* = -(F + m acc_c)/k, propagated by its transition matrix (any damping: under-, critically or
    over-damped). ``h_max`` is accepted for the interface and not needed.

    With ``k_g`` > 0 the two-mass (flexible-joint) robot of :mod:`eecosim.models.robot` (T1-T3): the drive acts on
    a motor side of mass ``m_m`` [kg] (state ``x_m``, ``v_m``), the flange side ``m - m_m`` hangs on the
    transmission (``k_g`` [N/m], ``c_g`` [N.s/m]). Exact as well: the errors u = (e_r - e_r*, e_r', e_m - e_m*,
    e_m') about the constants e_m* = -(F + m acc_c) / k_r, e_r* = e_m* - (F + m_f acc_c) / k_g obey u' = A u,
    propagated by exp(A span) (:func:`expm`, cached per piece length like the 2x2 one), the velocities in units of
    the transmission's frequency omega_g (T4) so that A is balanced.
    """

    def __init__(self, m: float, k_r: float, c_r: float, law: MotionLaw, DT: float, reading: str,
                 T_scan: float, phase: float, h_max: float, m_m: float = 0.0, k_g: float = 0.0, c_g: float = 0.0):
        if reading not in READINGS:
            raise ValueError(f"unknown controller reading {reading!r}; expected one of {READINGS}")
        _check_h_max(h_max)
        self.m, self.k_r, self.c_r = m, k_r, c_r
        self.law = law
        self.DT, self.reading, self.T_scan, self.phase = DT, reading, T_scan, phase
        self.h_max = h_max
        self.x_r = self.v_r = 0.0
        self.F = 0.0
        self.t_detect = self.t_react = -1.0
        self.notes: list[str] = []
        self.n_substeps = self.n_rhs = self.n_events = 0
        self._alpha = c_r / (2.0 * m)          # 1/s
        self._w2 = k_r / m                     # 1/s^2
        self._phi_cache: dict[float, tuple] = {}
        self.two = k_g > 0.0
        self.m_m, self.k_g, self.c_g = m_m, k_g, c_g
        self.m_f = m - m_m if self.two else m  # flange side [kg]
        self.x_m = self.v_m = 0.0              # motor side (the two-mass robot; stays 0 otherwise)
        if self.two:
            if not (0.0 < m_m < m and math.isfinite(m_m)):
                raise ValueError(f"two-mass robot: the motor side m_m must be in (0, {m!r}) kg, got {m_m!r}")
            if not (c_g >= 0.0 and math.isfinite(k_g) and math.isfinite(c_g)):
                raise ValueError(f"two-mass robot: k_g and c_g must be finite and c_g >= 0, got {k_g!r}, {c_g!r}")
            mf = self.m_f
            # velocities in units of W = omega_g (T4): a balanced matrix, whose expm is accurate to ~1e-15
            # (unbalanced, its 1-norm ~ k_g h / m_f takes 10 more squarings and loses 3 digits)
            W = two_mass_frequency(m_m, mf, k_g)
            self._W = W
            self._A = [[0.0, W, 0.0, 0.0],
                       [-k_g / mf / W, -c_g / mf, k_g / mf / W, c_g / mf],
                       [0.0, 0.0, 0.0, W],
                       [k_g / m_m / W, c_g / m_m, -(k_r + k_g) / m_m / W, -(c_r + c_g) / m_m]]

    def _phi(self, h: float) -> tuple:
        """Transition matrix (p11, p12, p21, p22) of u'' + 2 alpha u' + w2 u = 0 over ``h`` [s]."""
        phi = self._phi_cache.get(h)
        if phi is None:
            a, w2 = self._alpha, self._w2
            disc = a * a - w2
            if disc < 0.0:
                wd = math.sqrt(-disc)
                C, S = math.cos(wd * h), math.sin(wd * h) / wd
            elif disc > 0.0:
                wd = math.sqrt(disc)
                C, S = math.cosh(wd * h), math.sinh(wd * h) / wd
            else:
                C, S = 1.0, h
            E = math.exp(-a * h)
            phi = (E * (C + a * S), E * S, -w2 * E * S, E * (C - a * S))
            if len(self._phi_cache) < 256:
                self._phi_cache[h] = phi
        return phi

    def _phi4(self, h: float) -> list:
        """exp(A h) of the two-mass robot's error dynamics over ``h`` [s] (cached)."""
        phi = self._phi_cache.get(h)
        if phi is None:
            phi = expm(self._A, h)
            if len(self._phi_cache) < 256:
                self._phi_cache[h] = phi
        return phi

    def _react(self, t: float, h: float, sensor: bool, t_sensor: float) -> None:
        """The controller's reaction to the sensor (at most once): t_detect, t_react, braking."""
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

    def _cuts(self, t: float, t1: float) -> list:
        """The ends of the pieces of [t, t1] [s]: the motion law's breakpoints inside, sorted, then t1."""
        cuts = sorted(b for b in self.law.switch_times() if t < b < t1)
        cuts.append(t1)
        return cuts

    def advance(self, t: float, h: float, F_robot: float, sensor: bool, t_sensor: float) -> None:
        self._react(t, h, sensor, t_sensor)
        self.F = F_robot
        law = self.law
        cuts = self._cuts(t, t + h)
        if self.two:
            self._propagate_two_mass(t, cuts, F_robot)
            return
        x, v = self.x_r, self.v_r
        a = t
        c0 = law.command(a)
        for b in cuts:
            span = b - a
            if span <= 0.0:
                continue
            c1 = law.command(b)
            acc = law.command(a + 0.5 * span).acc
            e_star = -(F_robot + self.m * acc) / self.k_r
            u, ud = x - c0.x_c - e_star, v - c0.v_c
            p11, p12, p21, p22 = self._phi(span)
            x = c1.x_c + e_star + (p11 * u + p12 * ud)
            v = c1.v_c + (p21 * u + p22 * ud)
            self.n_substeps += 1
            a, c0 = b, c1
        self.x_r, self.v_r = x, v

    def _propagate_two_mass(self, t: float, cuts: list, F_robot: float) -> None:
        """The two-mass robot from ``t`` through the pieces ending at ``cuts`` [s] (see the class docstring)."""
        law, W = self.law, self._W
        x, v, xm, vm = self.x_r, self.v_r, self.x_m, self.v_m
        a = t
        c0 = law.command(a)
        for b in cuts:
            span = b - a
            if span <= 0.0:
                continue
            c1 = law.command(b)
            acc = law.command(a + 0.5 * span).acc
            em_star = -(F_robot + self.m * acc) / self.k_r
            er_star = em_star - (F_robot + self.m_f * acc) / self.k_g
            u0, u1, u2, u3 = x - c0.x_c - er_star, (v - c0.v_c) / W, xm - c0.x_c - em_star, (vm - c0.v_c) / W
            P = self._phi4(span)
            x = c1.x_c + er_star + (P[0][0] * u0 + P[0][1] * u1 + P[0][2] * u2 + P[0][3] * u3)
            v = c1.v_c + W * (P[1][0] * u0 + P[1][1] * u1 + P[1][2] * u2 + P[1][3] * u3)
            xm = c1.x_c + em_star + (P[2][0] * u0 + P[2][1] * u1 + P[2][2] * u2 + P[2][3] * u3)
            vm = c1.v_c + W * (P[3][0] * u0 + P[3][1] * u1 + P[3][2] * u2 + P[3][3] * u3)
            self.n_substeps += 1
            a, c0 = b, c1
        self.x_r, self.v_r, self.x_m, self.v_m = x, v, xm, vm

    def acceleration(self, t: float, c=None) -> float:
        """Flange acceleration [m/s^2] at ``t`` [s] with the force of the last step (``c``: the command at ``t``,
        when the caller has it)."""
        if c is None:
            c = self.law.command(t)
        if self.two:
            F_g = transmission_force(self.x_m, self.v_m, self.x_r, self.v_r, self.k_g, self.c_g)
            return flange_acceleration(F_g, self.F, self.m_f)
        return robot_acceleration(c.x_c, c.v_c, self.x_r, self.v_r, self.F, self.m, self.k_r, self.c_r)

    def motor_acceleration(self, t: float, c=None) -> float:
        """Motor-side acceleration [m/s^2] of the two-mass robot at ``t`` [s] (T2)."""
        if c is None:
            c = self.law.command(t)
        F_g = transmission_force(self.x_m, self.v_m, self.x_r, self.v_r, self.k_g, self.c_g)
        return motor_acceleration(c.x_c, c.v_c, self.x_m, self.v_m, F_g, self.m_m, self.k_r, self.c_r)

    def state(self) -> list:
        s = [self.x_r, self.v_r, self.F, self.t_detect, self.t_react] + list(self.law.state()) + \
            [self.n_substeps, self.n_rhs, self.n_events]
        return s + [self.x_m, self.v_m] if self.two else s

    def set_state(self, s) -> None:
        self.x_r, self.v_r, self.F, self.t_detect, self.t_react = s[:5]
        self.law.set_state(tuple(s[5:9]))
        self.n_substeps, self.n_rhs, self.n_events = int(s[9]), int(s[10]), int(s[11])
        if self.two:
            self.x_m, self.v_m = s[12], s[13]
