"""Interface-model coupling: the robot exports the flange's linear response, the end-effector
integrates the flange with it inside the step and hands back the flange's response to its own force.

Why: between two communication points the plain end-effector moves the flange as x_r + v_r tau + a_r tau^2 / 2
(:mod:`eecosim.fmus.stepping`), as if the robot did not respond to the force it gets. Over a step that is a sizeable
part of the robot's period (2 pi / 165 rad/s = 38 ms; 12 ms is omega h = 2) the slider then meets a flange that
is not where the robot would have put it. The robot plant is linear (eq 11),

    m x_r'' = c_r (v_c - v_r) + k_r (x_c - x_r) - F_robot,

with a piecewise-quadratic command (the trapezoidal motion law: constant commanded acceleration between
breakpoints), so the robot can describe it completely over a step with a few numbers: the **interface model**

    ifm_m, ifm_k, ifm_c   plant mass [kg], stiffness [N/m], damping [N.s/m] seen at the flange
    ifm_x_c, ifm_v_c      command at the communication point [m, m/s]
    ifm_a_c               commanded acceleration from the communication point on [m/s^2]
    ifm_t_next            the next breakpoint of the command [s] (-1: none known)
    ifm_a_next            commanded acceleration after it [m/s^2]

The end-effector (:class:`InterfaceBistableStepper`) integrates the flange state (x_r, v_r from the step start)
with that model together with its own tool state, RK4 on the same substeps and with the same event location as
:class:`eecosim.fmus.stepping.BistableStepper`, so inside the step the flange responds to the force as the robot will.
Alongside it integrates the flange's **forced response**: the same plant from rest with no command, driven by
-F_robot only. The robot is linear, so its end state is its own propagation with F = 0 plus that response:

    ifm_dx, ifm_dv        forced response at the step end [m, m/s] (end-effector outputs, robot inputs)
    ifm_valid             1 when the end-effector integrated the flange with the model over the last step

The robot (:class:`InterfaceRobotStepper`) propagates its plant exactly with F = 0 and adds (ifm_dx, ifm_dv):
its end state is the end-effector's flange end state (up to the RK4 error of a linear ODE on substeps of at most
``h_max``), whatever the shape of the force over the step, and it keeps its own command and controller. With
ifm_valid = 0 (the end-effector had no model: inputs not connected, ifm_m = 0) both fall back to the plain
coupling: the end-effector moves the flange with v_r, a_r and the robot holds its input force (F_robot_avg).

The exchange needs Gauss-Seidel with the end-effector first (the robot takes the response of the step just
taken); the master's ``coupling = "interface"`` (:mod:`eecosim.engine.interface`) wires the ``ifm_*`` variables
by name. A command with more than one breakpoint inside one step (not possible with Tables 1-3 at steps below
the braking time) is followed up to the first; the robot's own propagation stays exact, only the end-effector's
flange then deviates inside the step.
"""

from __future__ import annotations

import functools
import math

from eecosim.fmus.stepping import (H_MIN, RIGID_H_REST, T_TOL, BistableStepper, RigidStepper, RobotStepper,
                                   _arrival, _hertz_bound, _linear_bound)
from eecosim.models.contact import body_region_acceleration, body_region_force, hertz_force
from eecosim.models.integrate import locate
from eecosim.models.params import ParameterError

# robot -> end-effector
ROBOT_OUTPUTS = (("ifm_m", "kg", "plant mass seen at the flange (interface model)"),
                 ("ifm_k", "N/m", "plant stiffness seen at the flange (interface model)"),
                 ("ifm_c", "N.s/m", "plant damping seen at the flange (interface model)"),
                 ("ifm_x_c", "m", "commanded position at the communication point (interface model)"),
                 ("ifm_v_c", "m/s", "commanded velocity at the communication point (interface model)"),
                 ("ifm_a_c", "m/s^2", "commanded acceleration from the communication point on (interface model)"),
                 ("ifm_t_next", "s", "next breakpoint of the commanded acceleration (-1: none; interface model)"),
                 ("ifm_a_next", "m/s^2", "commanded acceleration after ifm_t_next (interface model)"))
# end-effector -> robot
EE_OUTPUTS = (("ifm_dx", "m", "flange displacement at the step end caused by F_robot over the step (forced "
                              "response of the interface model from rest)"),
              ("ifm_dv", "m/s", "flange velocity at the step end caused by F_robot over the step (forced response "
                                "of the interface model from rest)"),
              ("ifm_valid", "1", "1 when the flange was integrated with the interface model over the last step, "
                                 "0 (fallback: flange moved with v_r, a_r) otherwise"))
W_FLANGE = 0.2   # omega_r h on the flange's own dynamics inside a substep
W_STOP_IMPACT = 0.05   # omega_fe h while the slider strikes its forward end-stop (the penetration moving)
REST_REL = 0.02        # ... resting on it: the penetration changes by less than this part of itself per h_stop
# substep floor [s] of a free slider near a switching surface (the parent's H_NEAR is 1e-4 s): the RK4 trial that
# locates an onset takes its last stage on the crossed side, so a law that jumps at its onset (the forward
# end-stop's damper, c_fe times the approach speed: 10 N when the tool rebounds from a transient body region onto
# it) puts about jump x substep / 6 into the velocity; at 5e-6 s that is 0.003 % of fig5's hand peak, not 0.3 %
H_NEAR_EVENT = 5e-6
DBL_MIN = 2.0 ** -1022   # the smallest normal double (C's DBL_MIN): a value that divides is refused below it


class InterfaceInputError(ValueError):
    """An ifm_* input the interface model cannot be integrated with (the message names it and the time)."""


def check_t_next(t: float, tn: float) -> None:
    """The command's next breakpoint ``tn`` = ifm_t_next is -1 (none) or a time >= 0 s that is not subnormal."""
    if not (tn == -1.0 or tn == 0.0 or tn >= DBL_MIN):
        raise InterfaceInputError(f"Variable ifm_t_next at t = {t!r} s: expected the command's next breakpoint, a "
                                  f"time >= 0 s that is not subnormal, or -1 (none) but was {tn!r}")


def check_model(t: float, model) -> None:
    """Refuse the robot's interface model ``model`` = (ifm_m, ifm_k, ifm_c, ifm_x_c, ifm_v_c, ifm_a_c,
    ifm_t_next, ifm_a_next) at ``t`` [s] with ifm_m != 0 (0: no model) unless every value is finite and in its
    range: a plant mass > 0 kg that is not subnormal (the model divides by it), stiffness and damping >= 0, a
    natural frequency sqrt(ifm_k / ifm_m) whose flange substep W_FLANGE / omega is not below H_MIN (so a step
    takes a bounded number of substeps), and the next breakpoint a time >= 0 s that is not subnormal or -1
    (none). Raises :class:`InterfaceInputError` naming the first bad variable and the time."""
    for (name, u, _), v in zip(ROBOT_OUTPUTS, model):
        if not math.isfinite(v):
            raise InterfaceInputError(f"Variable {name} at t = {t!r} s: expected a finite value but was {v!r}")
    m, k, c, _, _, _, tn, _ = model
    if not m >= DBL_MIN:
        raise InterfaceInputError(f"Variable ifm_m at t = {t!r} s: expected a plant mass > 0 kg that is not "
                                  f"subnormal (0: no interface model) but was {m!r}")
    if not k >= 0.0:
        raise InterfaceInputError(f"Variable ifm_k at t = {t!r} s: expected a plant stiffness >= 0 N/m but was "
                                  f"{k!r}")
    if not c >= 0.0:
        raise InterfaceInputError(f"Variable ifm_c at t = {t!r} s: expected a plant damping >= 0 N.s/m but was "
                                  f"{c!r}")
    w_r = math.sqrt(k / m)
    if w_r > 0.0 and W_FLANGE / w_r < H_MIN:
        raise InterfaceInputError(f"Variables ifm_k, ifm_m at t = {t!r} s: expected a natural frequency omega = "
                                  f"sqrt(ifm_k / ifm_m) whose flange substep {W_FLANGE!r} / omega is at least "
                                  f"{H_MIN!r} s (omega <= 2e6 rad/s) but was sqrt({k!r} / {m!r}) = {w_r!r} rad/s")
    check_t_next(t, tn)


def check_n_state_model(t: float, model, w: float) -> None:
    """The n-state model's checks (ifm_m = 0, ifm_n >= 2) beyond the finite values: the command's next breakpoint
    as :func:`check_model` takes it, and a fastest mode ``w`` [rad/s] whose substep W_FLANGE / w is not below
    H_MIN. Raises :class:`InterfaceInputError`."""
    tn = model[6]
    check_t_next(t, tn)
    if w > 0.0 and W_FLANGE / w < H_MIN:
        raise InterfaceInputError(f"Variables ifm_A_* at t = {t!r} s: expected a fastest mode omega whose flange "
                                  f"substep {W_FLANGE!r} / omega is at least {H_MIN!r} s but was omega = {w!r} rad/s")



# The n-state contract (the two-mass robot, the n-joint RobotArm, or any linear plant at the flange): with
# ifm_n = n >= 2 (and ifm_m = 0) the robot exports the linear model
#
#     z' = A z + B (x_c(t), v_c(t)) + b F_robot,   z_0 = the flange position x_r, z_1 its velocity v_r,
#
# A n x n [SI], B n x 2, b n [1/kg for a velocity row], z at the communication point, with the command of the
# one-mass contract (ifm_x_c ... ifm_a_next); the end-effector integrates z with its tool and returns the forced
# response dz (the same model from z = 0 with no command, driven by F_robot) at the step end, which the robot adds to
# its whole state after its own exact propagation with F = 0. Up to IFM_N_MAX states: the 2n joint states of a
# 7-joint arm (:mod:`eecosim.models.arm_joints` (R7)-(R9)); the loops over the states run to the model's n. The
# variables are named with 0-based indices, their units declared for states in pairs (z_{2k} a position [m],
# z_{2k+1} its velocity [m/s]), as a chain of masses (and the arm's coordinates (R7)) have them.
IFM_N_MAX = 14


def _zu(i: int) -> str:
    """Unit of state z_i: the states come in pairs, z_{2k} a position [m], z_{2k+1} its velocity [m/s]."""
    return "m" if i % 2 == 0 else "m/s"


def _per(num: str, den: str) -> str:
    """Unit of a matrix entry mapping ``den`` to the rate of a quantity in ``num`` (per second)."""
    rate = {"m": "m/s", "m/s": "m/s^2"}[num]
    return {("m/s", "m"): "1/s", ("m/s", "m/s"): "1", ("m/s^2", "m"): "1/s^2", ("m/s^2", "m/s"): "1/s",
            ("m/s", "N"): "s/kg", ("m/s^2", "N"): "1/kg"}[(rate, den)]


def n_state_outputs(N: int) -> tuple:
    """The robot's n-state variables (name, unit, description) for models of up to ``N`` states: ifm_n, A (N x N),
    B (N x 2), b (N), z (N), in that order."""
    return ((("ifm_n", "1", "number of states of the n-state interface model (0: none; 2 to "
              f"{N}: z_0 = flange position, z_1 = flange velocity)"),) +
            tuple((f"ifm_A_{i}_{j}", _per(_zu(i), _zu(j)), f"state matrix A[{i}][{j}] of the n-state "
                   "interface model") for i in range(N) for j in range(N)) +
            tuple((f"ifm_B_{i}_{j}", _per(_zu(i), ("m", "m/s")[j]), f"command input matrix B[{i}][{j}] of the "
                   f"n-state interface model (column 0: x_c, 1: v_c)") for i in range(N) for j in range(2)) +
            tuple((f"ifm_b_{i}", _per(_zu(i), "N"), f"force input b[{i}] of the n-state interface model (per "
                   "N of F_robot)") for i in range(N)) +
            tuple((f"ifm_z_{i}", _zu(i), f"state z[{i}] of the n-state interface model at the communication "
                   "point") for i in range(N)))


def n_state_response(N: int) -> tuple:
    """The end-effector's forced response dz_0 .. dz_{N-1} (name, unit, description)."""
    return tuple((f"ifm_dz_{i}", _zu(i), f"forced response dz[{i}] of the n-state interface model at the step end "
                  "(from z = 0, no command, driven by F_robot)") for i in range(N))


# what the end-effectors take (and RobotArm exports): models of up to IFM_N_MAX states
N_STATE_OUTPUTS = n_state_outputs(IFM_N_MAX)
N_STATE_RESPONSE = n_state_response(IFM_N_MAX)
# what RobotIfm declares: up to 6 states (its two-mass model has 4), its variables as before the contract grew, so
# the master moves no more of them per step with the one-mass robot (it wires the names both FMUs declare; the
# end-effector's inputs beyond them stay 0, unused with ifm_n <= 6)
ROBOT_IFM_N = 6


def pack_n_state(n: int, A, B, b, z, N: int = IFM_N_MAX) -> list:
    """The values of :func:`n_state_outputs` (``N``) for a model of ``n`` <= N states (lists of rows; unused
    entries 0)."""
    out = [float(n)]
    out += [float(A[i][j]) if i < n and j < n else 0.0 for i in range(N) for j in range(N)]
    out += [float(B[i][j]) if i < n else 0.0 for i in range(N) for j in range(2)]
    out += [float(b[i]) if i < n else 0.0 for i in range(N)]
    out += [float(z[i]) if i < n else 0.0 for i in range(N)]
    return out


def unpack_n_state(values) -> tuple:
    """(n, A, B, b, z) from the values of :data:`N_STATE_OUTPUTS`, cut to n states; n = 0 when ``ifm_n`` is 0.
    Raises ParameterError naming ``ifm_n`` when it is not 0 or a whole number in 2 .. IFM_N_MAX."""
    N = IFM_N_MAX
    v = values[0]
    if v == 0.0:
        return 0, None, None, None, None
    if not (math.isfinite(v) and v == int(v) and 2 <= v <= N):
        raise ParameterError(f"Variable ifm_n: expected 0 (no n-state model) or a whole number of states from 2 to "
                             f"{N} but was {v!r}")
    n = int(v)
    o = 1
    A = [[values[o + i * N + j] for j in range(n)] for i in range(n)]
    o += N * N
    B = [[values[o + 2 * i], values[o + 2 * i + 1]] for i in range(n)]
    o += 2 * N
    b = [values[o + i] for i in range(n)]
    o += N
    z = [values[o + i] for i in range(n)]
    return n, A, B, b, z


def fastest_rate(A) -> float:
    """An upper bound [1/s] of the spectral radius of ``A`` (its fastest mode): ||A^8||_inf^(1/8) (any induced norm
    of a power bounds it; the 8th power brings a unit-mixed matrix within a factor ~2 of it). Remembered per matrix:
    a robot exports the same A at every step (three 2n x 2n products a step otherwise)."""
    return _fastest_rate(tuple(map(tuple, A)))


@functools.lru_cache(maxsize=64)
def _fastest_rate(A: tuple) -> float:
    from eecosim.fmus.stepping import matmul

    P = A
    for _ in range(3):
        P = matmul(P, P)
    norm = 0.0
    for row in P:
        r = 0.0
        for a in row:
            r += abs(a)
        if r > norm:
            norm = r
    return math.sqrt(math.sqrt(math.sqrt(norm)))


def _substep_end(t: float, b: float, hb: float) -> float:
    """End of the next substep from ``t`` towards the step end ``b`` when substeps may be ``hb`` long: what is
    left of the step split into equal substeps; ``t + hb`` where their count is beyond a float (``hb`` below
    (b - t) / 1.8e308: a breakpoint a subnormal distance ahead)."""
    left = b - t
    n = left / hb - 1e-9
    if n == math.inf:
        return t + hb
    count = math.ceil(n)
    return t + left / count if count > 1 else b


def _cut_substep_end(t: float, b: float, hb: float, t_cut: float) -> float:
    """:func:`_substep_end`, the substep ending on the command's breakpoint ``t_cut`` where it lies inside (one
    within 1e-12 s is passed: a substep of a subnormal length would never end the step)."""
    if t < t_cut < t + hb and t_cut - t > 1e-12:
        hb = t_cut - t
    return _substep_end(t, b, hb)


def _widen(ext: list, Fc: float, F: float, V: float, a: float) -> None:
    """Widen the step extremes ``ext`` (F_contact max, F_robot max and min, v_t min, a_t min and max)."""
    ext[0], ext[1], ext[2] = max(ext[0], Fc), max(ext[1], F), min(ext[2], F)
    ext[3], ext[4], ext[5] = min(ext[3], V), min(ext[4], a), max(ext[5], a)


class InterfaceBistableStepper(BistableStepper):
    """:class:`eecosim.fmus.stepping.BistableStepper` whose flange, inside a step, follows the robot's interface model
    (see the module docstring) instead of the polynomial x_r + v_r tau + a_r tau^2 / 2. ``advance`` without a
    model (``model`` None, or ifm_m = 0) is the parent's."""

    InputError = InterfaceInputError     # what advance raises for an interface model the checks refuse

    def __init__(self, p, h_max: float):
        super().__init__(p, h_max)
        self.h_near_model = min(h_max, H_NEAR_EVENT)   # the parent's h_near while the model is integrated
        self.h_impact = max(H_MIN, min(h_max, W_STOP_IMPACT / math.sqrt(p.k_fe / p.m_t)))
        self.dx = self.dv = 0.0
        self.valid = 0.0
        self.dz = [0.0] * IFM_N_MAX      # forced response of the n-state model at the step end

    # ------------------------------------------------------------------ the model's right-hand side
    def _command(self, t: float):
        """(x_c, v_c) at ``t`` inside the step from the exported command."""
        t0, xc, vc, ac, tn, an = self._cmd
        if tn > t0 and t > tn:
            d = tn - t0
            xc, vc = xc + d * (vc + 0.5 * ac * d), vc + ac * d
            t0, ac = tn, an
        tau = t - t0
        return xc + tau * (vc + 0.5 * ac * tau), vc + ac * tau

    def _deriv(self, t, X, V, xf, vf, xF, vF, S, W):
        """(a_t, a_f, a_F, F_robot, F_contact) at ``t``: the tool's acceleration (the parent's right-hand side,
        :func:`eecosim.fmus.stepping.bistable_rhs`, with the flange at (xf, vf) and the obstacle surface at S moving
        at W), the flange's from the model and the forced response's."""
        a_t, F, Fc = self._bind(t, xf, vf, 0.0, self.chi_c, self.chi_be)(t, X, V, S, W)
        m, k, c = self._mkc
        xc, vc = self._command(t)
        return a_t, (c * (vc - vf) + k * (xc - xf) - F) / m, (-c * vF - k * xF - F) / m, F, Fc

    def _rk4(self, t, y, d1, hs):
        """One RK4 step of y = (x_t, v_t, x_f, v_f, x_F, v_F, J) from ``t`` over ``hs`` with the derivative
        ``d1`` = _deriv(t, ...) at its start."""
        X, V, xf, vf, xF, vF, J = y
        a1, af1, aF1, F1, _ = d1
        deriv = self._deriv
        S, W = self.x_s, self.v_s
        hh = 0.5 * hs
        tm = t + hh
        X2, V2, xf2, vf2, xF2, vF2 = X + hh * V, V + hh * a1, xf + hh * vf, vf + hh * af1, xF + hh * vF, vF + hh * aF1
        a2, af2, aF2, F2, _ = deriv(tm, X2, V2, xf2, vf2, xF2, vF2, S, W)
        X3, V3, xf3, vf3, xF3, vF3 = X + hh * V2, V + hh * a2, xf + hh * vf2, vf + hh * af2, xF + hh * vF2, \
            vF + hh * aF2
        a3, af3, aF3, F3, _ = deriv(tm, X3, V3, xf3, vf3, xF3, vF3, S, W)
        X4, V4, xf4, vf4, xF4, vF4 = X + hs * V3, V + hs * a3, xf + hs * vf3, vf + hs * af3, xF + hs * vF3, \
            vF + hs * aF3
        a4, af4, aF4, F4, _ = deriv(t + hs, X4, V4, xf4, vf4, xF4, vF4, S, W)
        h6 = hs / 6.0
        return (X + h6 * (V + 2.0 * (V2 + V3) + V4), V + h6 * (a1 + 2.0 * (a2 + a3) + a4),
                xf + h6 * (vf + 2.0 * (vf2 + vf3) + vf4), vf + h6 * (af1 + 2.0 * (af2 + af3) + af4),
                xF + h6 * (vF + 2.0 * (vF2 + vF3) + vF4), vF + h6 * (aF1 + 2.0 * (aF2 + aF3) + aF4),
                J + h6 * (F1 + 2.0 * (F2 + F3) + F4))

    def _deriv_b(self, t, y):
        """The one-mass model's derivative against a transient body region, y = (x_t, v_t, x_f, v_f, x_F, v_F, x_s,
        v_s, J): (a_t, a_f, a_F, F, F_contact, dy), the body's mass m_o a_s = F_contact
        (:func:`eecosim.models.contact.body_region_acceleration`) and dy the whole derivative."""
        X, V, xf, vf, xF, vF, S, W = y[:8]
        a_t, a_f, a_F, F, Fc = self._deriv(t, X, V, xf, vf, xF, vF, S, W)
        return a_t, a_f, a_F, F, Fc, [V, a_t, vf, a_f, vF, a_F, W, body_region_acceleration(Fc, self.p.m_o), F]

    def _rk4_b(self, t, y, d1, hs):
        """One RK4 step of the one-mass y against a transient body region (see :meth:`_deriv_b`) from ``t`` over
        ``hs``, d1 = _deriv_b(t, y)."""
        return self._rk4_list(self._deriv_b, t, y, d1, hs)

    def _deriv_n(self, t, y):
        """The n-state model's derivative of y = (x_t, v_t, z_0..z_{n-1}, dz_0..dz_{n-1}, J), against a transient
        body region y = (..., dz_{n-1}, x_s, v_s, J): (a_t, a_f, None, F, F_contact, dy) with a_f = dz_1/dt (the
        flange's acceleration) and dy the whole derivative."""
        n, A, B, bF = self._lin
        X, V = y[0], y[1]
        if self.body:
            S, W = y[2 + 2 * n], y[3 + 2 * n]
        else:
            S, W = self.x_s, self.v_s
        a_t, F, Fc = self._bind(t, y[2], y[3], 0.0, self.chi_c, self.chi_be)(t, X, V, S, W)
        xc, vc = self._command(t)
        dy = [V, a_t]
        for i in range(n):
            Ai = A[i]
            acc = Ai[0] * y[2]
            for j in range(1, n):
                acc += Ai[j] * y[2 + j]
            dy.append(acc + B[i][0] * xc + B[i][1] * vc + bF[i] * F)
        for i in range(n):
            Ai = A[i]
            acc = Ai[0] * y[2 + n]
            for j in range(1, n):
                acc += Ai[j] * y[2 + n + j]
            dy.append(acc + bF[i] * F)
        if self.body:
            dy.append(W)
            dy.append(body_region_acceleration(Fc, self.p.m_o))
        dy.append(F)
        return a_t, dy[3], None, F, Fc, dy

    def _rk4_n(self, t, y, d1, hs):
        """One RK4 step of the n-state y (see :meth:`_deriv_n`) from ``t`` over ``hs``, d1 = _deriv_n(t, y)."""
        return self._rk4_list(self._deriv_n, t, y, d1, hs)

    @staticmethod
    def _rk4_list(deriv, t, y, d1, hs):
        """One RK4 step of the list ``y`` from ``t`` over ``hs`` with ``deriv(t, y)[5]`` its derivative, d1 =
        deriv(t, y)."""
        hh = 0.5 * hs
        tm = t + hh
        k1 = d1[5]
        y2 = [a + hh * b for a, b in zip(y, k1)]
        k2 = deriv(tm, y2)[5]
        y3 = [a + hh * b for a, b in zip(y, k2)]
        k3 = deriv(tm, y3)[5]
        y4 = [a + hs * b for a, b in zip(y, k3)]
        k4 = deriv(t + hs, y4)[5]
        h6 = hs / 6.0
        return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]

    def _g_y(self, y) -> list:
        p = self.p
        d = y[0] - y[2]
        return [y[0] - (y[-3] if self.body else self.x_s), d, -p.C2 - (d + p.C1), (p.C1 - p.s_sensor) - (d + p.C1)]

    def _striking(self, y) -> bool:
        """Whether the slider, on its forward end-stop, strikes it: the stop's penetration x - C1 = x_t - x_f
        changes by at least :data:`REST_REL` of itself over ``h_stop`` (a rebound from the obstacle onto the stop,
        whose force peak the step extremes sample at the substep ends: at omega_fe h = 0.05, not K_STOP)."""
        d = y[0] - y[2]
        return abs(y[1] - y[3]) * self.h_stop >= REST_REL * d

    def _anchor(self, t: float, xf: float, vf: float, af: float) -> None:
        """Point the parent's flange polynomial at the model's flange state at ``t`` (for the substep bound, the
        back end-stop's approach velocity at an onset and the outputs at the step end)."""
        self._xr0, self._vr, self._ar, self._t0 = xf, vf, af, t

    # ------------------------------------------------------------------ stepping
    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0, model=None,
                linear=None) -> None:
        """Integrate over [t, t + h] [s]; ``model`` = (m, k, c, x_c, v_c, a_c, t_next, a_next) of the robot at
        ``t`` (the ifm_* inputs), or None for the parent's polynomial flange. ``linear`` = (n, A, B, b, z) of the
        n-state contract (:func:`unpack_n_state`; n >= 2) takes the flange from z instead of m, k, c (the command
        still from ``model``, whose m may then be 0); x_r, v_r are then z_0, z_1."""
        if linear is not None and linear[0] >= 2:
            self._advance_n(t, h, model, linear)
            return
        if model is None or model[0] == 0.0:
            self.dz = [0.0] * IFM_N_MAX
            self.valid, self.dx, self.dv = 0.0, 0.0, 0.0
            super().advance(t, h, x_r, v_r, a_r)
            return
        check_model(t, model)
        self.dz = [0.0] * IFM_N_MAX
        m, k, c, xc, vc, ac, tn, an = model
        self._mkc = (m, k, c)
        self._cmd = (t, xc, vc, ac, tn if t < tn < t + h else -1.0, an)
        w_r = math.sqrt(k / m)
        h_flange = W_FLANGE / w_r if w_r > 0.0 else math.inf
        if self.body:     # the body region's surface x_s, v_s: two more states
            y = [self.x_t, self.v_t, x_r, v_r, 0.0, 0.0, self.x_s, self.v_s, 0.0]
            self._integrate(t, h, y, self._deriv_b(t, y), h_flange, self._deriv_b, self._rk4_b)
        else:
            y = (self.x_t, self.v_t, x_r, v_r, 0.0, 0.0, 0.0)
            deriv = self._deriv
            S, W = self.x_s, self.v_s
            d1 = deriv(t, *y[:6], S, W)
            self._integrate(t, h, y, d1, h_flange, lambda t_, y_: deriv(t_, *y_[:6], S, W), self._rk4)
        self.dx, self.dv = self._y[4], self._y[5]

    def _advance_n(self, t: float, h: float, model, linear) -> None:
        """advance with the n-state model ``linear`` = (n, A, B, b, z) and the command of ``model``."""
        n, A, B, bF, z = linear
        xc, vc, ac, tn, an = model[3:8]
        w = fastest_rate(A)
        check_n_state_model(t, model, w)
        self._lin = (n, A, B, bF)
        self._cmd = (t, xc, vc, ac, tn if t < tn < t + h else -1.0, an)
        h_flange = W_FLANGE / w if w > 0.0 else math.inf
        y = [self.x_t, self.v_t] + list(z) + [0.0] * n + ([self.x_s, self.v_s] if self.body else []) + [0.0]
        d1 = self._deriv_n(t, y)
        self._integrate(t, h, y, d1, h_flange, self._deriv_n, self._rk4_n)
        self.dz = self._y[2 + n:2 + 2 * n] + [0.0] * (IFM_N_MAX - n)
        self.dx, self.dv = self.dz[0], self.dz[1]

    def _integrate(self, t, h, y, d1, h_flange, deriv, rk4) -> None:
        """The step's loop, shared by the one-mass and the n-state model: y = (x_t, v_t, x_f, v_f, ..., J), against
        a transient body region y = (x_t, v_t, x_f, v_f, ..., x_s, v_s, J), with d1 = deriv(t, y) = (a_t, a_f, _, F,
        F_contact, ...), RK4 by ``rk4(t, y, d1, hs)``; the parent's substep floor near a switch is
        ``h_near_model`` meanwhile."""
        h_near, self.h_near = self.h_near, self.h_near_model
        try:
            self._integrate_loop(t, h, y, d1, h_flange, deriv, rk4)
        finally:
            self.h_near = h_near

    def _integrate_loop(self, t, h, y, d1, h_flange, deriv, rk4) -> None:
        body = self.body
        self._anchor(t, y[2], y[3], d1[1])
        g = self._g_y(y)
        if self._crossed(g):
            self._fire(t, y[0], y[1], g)
            d1 = deriv(t, y)
        a1, F1, Fc1 = d1[0], d1[3], d1[4]
        ext = [Fc1, F1, F1, y[1], a1, a1]     # extremes over the step (see BistableStepper.ext), from its start
        pushing, n_onsets = Fc1 > 0.0, self.n_onsets
        b = t + h
        t_cut = self._cmd[4]
        n_sub = n_rhs = 0
        while t < b:
            if body:
                hb = self._bound(t, y[0], y[1], a1, y[-3], y[-2])
            else:
                hb = self._bound(t, y[0], y[1], a1, self.x_s, self.v_s)
            if h_flange < hb:
                hb = h_flange
            if self.sides[1] > 0 and self.h_impact < hb and self._striking(y):
                hb = self.h_impact
            t_end = _cut_substep_end(t, b, hb, t_cut)
            hs = t_end - t
            if hs <= 0.0:
                t = t_end
                continue
            yn = rk4(t, y, d1, hs)
            n_sub += 1
            n_rhs += 4
            gn = self._g_y(yn)
            if self._crossed(gn):
                t0_, y0_, d0_ = t, y, d1

                def trial(tau):
                    yy = rk4(t0_, y0_, d0_, tau)
                    return yy, self._g_y(yy)

                sides = [s if a else 0 for s, a in zip(self.sides, self.active)]
                tau, yn = locate(trial, sides, self._g_y(y), gn, yn, hs, 1e-12)
                t = t_end if tau == hs else t + tau
                y = yn
                self._anchor(t, y[2], y[3], deriv(t, y)[1])
                self._fire(t, y[0], y[1], self._g_y(y))
            else:
                t, y = t_end, yn
            d1 = deriv(t, y)
            self._anchor(t, y[2], y[3], d1[1])
            n_rhs += 1
            a1, F1, Fc1 = d1[0], d1[3], d1[4]
            _widen(ext, Fc1, F1, y[1], a1)
            if Fc1 > 0.0 and not pushing:
                n_onsets += 1
            pushing = Fc1 > 0.0
        self.x_t, self.v_t = y[0], y[1]
        if body:
            self.x_s, self.v_s = y[-3], y[-2]
        self._y, self.valid = y, 1.0
        self.F_robot_avg = y[-1] / h
        self.ext = ext
        self.n_onsets, self._pushing = n_onsets, pushing
        self.n_substeps += n_sub
        self.n_rhs += n_rhs

    def state(self) -> list:
        return super().state() + list(self.dz) + [self.dx, self.dv, self.valid]

    def set_state(self, s) -> None:
        super().set_state(s[:-3 - IFM_N_MAX])
        self.dz = list(s[-3 - IFM_N_MAX:-3])
        self.dx, self.dv, self.valid = s[-3:]


class InterfaceRigidStepper(RigidStepper):
    """:class:`eecosim.fmus.stepping.RigidStepper` whose flange, inside a step, follows the robot's interface model.

    The tool is bolted to the flange (its mass is the robot's: RobotIfm's ``m_t``), so the contact force acts on the
    model's flange directly: the end-effector integrates the flange (x_f, v_f from the step start), its forced
    response (x_F, v_F) and the impulse J (and a transient body region's surface x_s, v_s) with RK4,

        m x_f'' = c (v_c - v_f) + k (x_c - x_f) - F_contact(x_f, v_f),   m x_F'' = -c v_F - k x_F - F_contact,

    F_contact the wall's Hertz law (eqs 3-4, chi captured at the onset from v_f) or the body region's linear one
    (m_o a_s = F_contact). The n-state contract likewise with z and dz. Switches: the contact (g = x_f - x_s) and
    the force sensor (g = F_contact - F_threshold, latched), located by :func:`eecosim.models.integrate.locate`.
    Substeps: in contact the Hertz (or body region) bound on the flange's mass (omega h <= 0.05, at most ``h_max``,
    in an impact; W_REST and at most RIGID_H_REST resting on it); free, half the time the flange needs to reach
    the obstacle (at least H_NEAR_EVENT); the robot's own dynamics at most W_FLANGE / omega; substeps end on the
    command's breakpoint. ``advance`` without a model is the parent's (valid = 0)."""

    InputError = InterfaceInputError
    _command = InterfaceBistableStepper._command

    def __init__(self, p, h_max: float):
        super().__init__(p, h_max)
        self.h_near = min(h_max, H_NEAR_EVENT)
        self.dx = self.dv = 0.0
        self.valid = 0.0
        self.dz = [0.0] * IFM_N_MAX

    def _contact(self, xf: float, vf: float, S: float, W: float) -> float:
        """Contact force [N] with the flange at ``xf`` [m] moving at ``vf`` [m/s], the obstacle surface at S, W
        (the parent's :meth:`force_at` on a state instead of the polynomial)."""
        p = self.p
        if p.obstacle == 0:
            return hertz_force(xf - p.x_o, vf, p.k_c, self.chi_c)
        return body_region_force(xf - S, vf - W, p.k_o, p.c_o)

    def _deriv(self, t: float, y) -> tuple:
        """(F_contact, dy) at ``t`` of y = (x_f, v_f, x_F, v_F, [x_s, v_s,] J) (one mass) or (z, dz, [x_s, v_s,]
        J) (the n-state model)."""
        if self.body:
            S, W = y[-3], y[-2]
        else:
            S, W = self.x_s, self.v_s
        xf, vf = y[0], y[1]
        F = self._contact(xf, vf, S, W)
        xc, vc = self._command(t)
        if self._lin is None:
            m, k, c = self._mkc
            xF, vF = y[2], y[3]
            dy = [vf, (c * (vc - vf) + k * (xc - xf) - F) / m, vF, (-c * vF - k * xF - F) / m]
        else:
            n, A, B, bF = self._lin
            dy = []
            for i in range(n):
                Ai = A[i]
                acc = Ai[0] * y[0]
                for j in range(1, n):
                    acc += Ai[j] * y[j]
                dy.append(acc + B[i][0] * xc + B[i][1] * vc + bF[i] * F)
            for i in range(n):
                Ai = A[i]
                acc = Ai[0] * y[n]
                for j in range(1, n):
                    acc += Ai[j] * y[n + j]
                dy.append(acc + bF[i] * F)
        if self.body:
            dy.append(W)
            dy.append(body_region_acceleration(F, self.p.m_o))
        dy.append(F)
        return F, dy

    def _rk4(self, t: float, y, d1, hs: float) -> list:
        """One RK4 step of y from ``t`` over ``hs``, d1 = _deriv(t, y)."""
        deriv = self._deriv
        hh = 0.5 * hs
        tm = t + hh
        k1 = d1[1]
        k2 = deriv(tm, [a + hh * b for a, b in zip(y, k1)])[1]
        k3 = deriv(tm, [a + hh * b for a, b in zip(y, k2)])[1]
        k4 = deriv(t + hs, [a + hs * b for a, b in zip(y, k3)])[1]
        h6 = hs / 6.0
        return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]

    def _g_y(self, y, F: float) -> list:
        return [y[0] - (y[-3] if self.body else self.x_s), F - self.p.F_threshold]

    def _anchor(self, t: float, y, d) -> None:
        """Point the parent's flange polynomial at the model's flange state at ``t`` (its _fire's approach velocity
        and force, the outputs at the step end)."""
        self._xr0, self._vr, self._ar, self._t0 = y[0], y[1], d[1][1], t

    def _bound_y(self, y, d, m_f: float, h_flange: float) -> float:
        """Substep bound [s] at y (derivative ``d``) with the flange's mass ``m_f`` [kg] (see the class
        docstring)."""
        p = self.p
        xf, vf = y[0], y[1]
        if self.body:
            S, W = y[-3], y[-2]
        else:
            S, W = self.x_s, self.v_s
        h_rest = max(self.h_max, RIGID_H_REST)
        if self.sides[0] > 0:
            if p.obstacle == 0:
                hb = _hertz_bound(xf - p.x_o, p.k_c, self.chi_c, m_f, self.h_max, vf, h_rest)
            else:
                m_c = m_f * p.m_o / (m_f + p.m_o) if self.body else m_f
                hb = _linear_bound(xf - S, p.k_o, p.c_o, m_c, self.h_max, vf - W, h_rest)
        else:
            hb = 0.5 * _arrival(S - xf, vf - W, abs(d[1][1]))
            if hb < self.h_near:
                hb = self.h_near
        if h_flange < hb:
            hb = h_flange
        return hb if hb > H_MIN else H_MIN

    def advance(self, t: float, h: float, x_r: float, v_r: float, a_r: float = 0.0, model=None,
                linear=None) -> None:
        """Integrate over [t, t + h] [s] with the robot's interface model ``model`` (the ifm_* inputs; None or
        ifm_m = 0: the parent's polynomial flange, valid = 0) or the n-state ``linear`` = (n, A, B, b, z) (n >= 2,
        the command from ``model``)."""
        if linear is not None and linear[0] >= 2:
            n, A, B, bF, z = linear
            w = fastest_rate(A)
            check_n_state_model(t, model, w)
            self._lin, self._mkc = (n, A, B, bF), None
            h_flange = W_FLANGE / w if w > 0.0 else math.inf
            y = list(z) + [0.0] * n
            m_f = 1.0 / abs(bF[1]) if bF[1] != 0.0 else math.inf
        elif model is None or model[0] == 0.0:
            self.dz = [0.0] * IFM_N_MAX
            self.valid, self.dx, self.dv = 0.0, 0.0, 0.0
            super().advance(t, h, x_r, v_r, a_r)
            return
        else:
            check_model(t, model)
            n = 0
            m, k, c = model[0], model[1], model[2]
            self._lin, self._mkc = None, (m, k, c)
            w_r = math.sqrt(k / m)
            h_flange = W_FLANGE / w_r if w_r > 0.0 else math.inf
            y = [x_r, v_r, 0.0, 0.0]
            m_f = m
        xc, vc, ac, tn, an = model[3:8]
        self._cmd = (t, xc, vc, ac, tn if t < tn < t + h else -1.0, an)
        if self.body:
            y += [self.x_s, self.v_s]
        y.append(0.0)
        self._integrate(t, h, y, m_f, h_flange)
        y = self._y
        if n:
            self.dz = y[n:2 * n] + [0.0] * (IFM_N_MAX - n)
        else:
            self.dz = [y[2], y[3]] + [0.0] * (IFM_N_MAX - 2)
        self.dx, self.dv = self.dz[0], self.dz[1]

    def _integrate(self, t: float, h: float, y: list, m_f: float, h_flange: float) -> None:
        """The step's loop over y (see :meth:`_deriv`)."""
        body = self.body
        d1 = self._deriv(t, y)
        self._anchor(t, y, d1)
        g = self._g_y(y, d1[0])
        if self._crossed(g):
            self._fire(t, g, y[-3] if body else self.x_s, y[-2] if body else self.v_s)
            d1 = self._deriv(t, y)
        F0 = d1[0]
        Fmax, pushing, n_onsets = F0, F0 > 0.0, self.n_onsets
        b = t + h
        t_cut = self._cmd[4]
        n_sub = n_rhs = 0
        while t < b:
            hb = self._bound_y(y, d1, m_f, h_flange)
            t_end = _cut_substep_end(t, b, hb, t_cut)
            hs = t_end - t
            if hs <= 0.0:
                t = t_end
                continue
            yn = self._rk4(t, y, d1, hs)
            dn = self._deriv(t_end, yn)
            n_sub += 1
            n_rhs += 4
            gn = self._g_y(yn, dn[0])
            if self._crossed(gn):
                t0_, y0_, d0_ = t, y, d1

                def trial(tau):
                    yy = self._rk4(t0_, y0_, d0_, tau)
                    return yy, self._g_y(yy, self._deriv(t0_ + tau, yy)[0])

                sides = [s if a else 0 for s, a in zip(self.sides, self.active)]
                tau, yn = locate(trial, sides, self._g_y(y, d1[0]), gn, yn, hs, T_TOL)
                t = t_end if tau == hs else t + tau
                y = yn
                d1 = self._deriv(t, y)
                self._anchor(t, y, d1)
                self._fire(t, self._g_y(y, d1[0]), y[-3] if body else self.x_s, y[-2] if body else self.v_s)
                d1 = self._deriv(t, y)
                n_rhs += 2
            else:
                t, y, d1 = t_end, yn, dn
            self._anchor(t, y, d1)
            F0 = d1[0]
            if F0 > Fmax:
                Fmax = F0
            if F0 > 0.0:
                if not pushing:
                    n_onsets += 1
                pushing = True
            else:
                pushing = False
        if body:
            self.x_s, self.v_s = y[-3], y[-2]
        self._y, self.valid = y, 1.0
        self.F_robot_avg = y[-1] / h
        self.F_contact_max, self._pushing, self.n_onsets = Fmax, pushing, n_onsets
        self.n_substeps += n_sub
        self.n_rhs += n_rhs

    def state(self) -> list:
        return super().state() + list(self.dz) + [self.dx, self.dv, self.valid]

    def set_state(self, s) -> None:
        super().set_state(s[:-3 - IFM_N_MAX])
        self.dz = list(s[-3 - IFM_N_MAX:-3])
        self.dx, self.dv, self.valid = s[-3:]


def interface_command(law, t: float) -> tuple:
    """(x_c, v_c, a_c, t_next, a_next) of the motion law ``law`` at ``t`` [s]: the command part of the interface
    model (ifm_x_c ... ifm_a_next), the acceleration up to the next breakpoint t_next (-1: none) and after it."""
    cmd = law.command(t)
    later = sorted(b for b in law.switch_times() if b > t)
    t_next = later[0] if later else -1.0
    if later:
        a_c = law.command(0.5 * (t + t_next)).acc
        after = later[1] if len(later) > 1 else t_next + 1.0
        a_next = law.command(0.5 * (t_next + after)).acc
    else:
        a_c = law.command(t + 1.0).acc
        a_next = a_c
    return cmd.x_c, cmd.v_c, a_c, t_next, a_next


class InterfaceRobotStepper(RobotStepper):
    """:class:`eecosim.fmus.stepping.RobotStepper` that exports its interface model (:meth:`interface`) and ends a step
    with the end-effector's forced response (:meth:`advance_response`)."""

    def interface(self, t: float) -> tuple:
        """(m, k, c, x_c, v_c, a_c, t_next, a_next) at ``t`` [s] (the ifm_* outputs)."""
        cmd = interface_command(self.law, t)
        if self.two:      # no one-mass model: the n-state one (interface_n)
            return (0.0, 0.0, 0.0) + cmd
        return (self.m, self.k_r, self.c_r) + cmd

    def interface_n(self) -> tuple:
        """(n, A, B, b, z) of the n-state contract: the two-mass robot's exact model, z = (x_r, v_r, x_m, v_m)
        (T1-T3 written as z' = A z + B (x_c, v_c) + b F_robot); n = 0 for the one-mass robot (its model is
        :meth:`interface`'s m, k, c)."""
        if not self.two:
            return 0, None, None, None, None
        mf, mm, kg, cg, kr, cr = self.m_f, self.m_m, self.k_g, self.c_g, self.k_r, self.c_r
        A = [[0.0, 1.0, 0.0, 0.0],
             [-kg / mf, -cg / mf, kg / mf, cg / mf],
             [0.0, 0.0, 0.0, 1.0],
             [kg / mm, cg / mm, -(kr + kg) / mm, -(cr + cg) / mm]]
        B = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [kr / mm, cr / mm]]
        b = [0.0, -1.0 / mf, 0.0, 0.0]
        return 4, A, B, b, [self.x_r, self.v_r, self.x_m, self.v_m]

    def advance_response(self, t: float, h: float, dx: float, dv: float, F_avg: float, sensor: bool,
                         t_sensor: float) -> None:
        """Over [t, t + h]: the plant with F = 0 (exact, :meth:`advance`), plus the forced response (dx, dv) the
        end-effector integrated; ``F_avg`` [N] is kept as the step's force for :meth:`acceleration`."""
        self.advance(t, h, 0.0, sensor, t_sensor)
        self.x_r += dx
        self.v_r += dv
        self.F = F_avg

    def advance_response_n(self, t: float, h: float, dz, F_avg: float, sensor: bool, t_sensor: float) -> None:
        """:meth:`advance_response` of the n-state contract: the forced response ``dz`` = (dx_r, dv_r, dx_m,
        dv_m) added to the whole state (the two-mass robot)."""
        self.advance(t, h, 0.0, sensor, t_sensor)
        self.x_r += dz[0]
        self.v_r += dz[1]
        self.x_m += dz[2]
        self.v_m += dz[3]
        self.F = F_avg

