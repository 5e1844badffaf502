"""Stepper of the RobotArm FMU: the n joints of :mod:`eecosim.models.arm_joints` under the controller of
:class:`eecosim.fmus.stepping.RobotStepper` (the same motion law, collision reading, dead time and braking).

The arm is propagated exactly, like the one-mass robot: between the motion law's breakpoints (and over a step the
force F_robot is held) the joints' tracking error is a linear oscillator about a constant ((R4)-(R6) of
:mod:`eecosim.models.arm_joints`), one 2n x 2n transition matrix exp(A span) per piece, cached per piece length.
The flange outputs are the TCP's motion along u, x_r = J_u dq, v_r = J_u dq' (R2). The C port is
``ArmStepper`` of ``fmus/native/src/physics/eecosim_arm.c``, bit for bit.

Being linear, the arm exports its exact interface model (the n-state contract of
:mod:`eecosim.fmus.interface_model`, 2n states, (R7)-(R9)): :meth:`ArmStepper.interface` (the command, ifm_m = 0)
and :meth:`ArmStepper.interface_n`, and ends a step with the end-effector's forced response
(:meth:`ArmStepper.advance_response_n`): its own exact propagation with F = 0 plus T^-1 dz on the joints.
"""

from __future__ import annotations

from eecosim.fmus.interface_model import interface_command
from eecosim.fmus.stepping import RobotStepper, expm
from eecosim.models.arm_joints import (ARM_N_MAX, arm_acceleration, arm_along, arm_check, arm_cholesky, arm_dot,
                                       arm_effective_mass, arm_equilibrium, arm_frequency_scale, arm_from_flange,
                                       arm_interface_model, arm_inverse, arm_pivot, arm_propagate, arm_state_matrix,
                                       arm_to_flange, arm_tool_inertia)
from eecosim.models.controller import MotionLaw


class ArmStepper(RobotStepper):
    """The n-joint arm (``n`` <= ARM_N_MAX joints) linearised at the contact pose. ``M`` [kg m^2] flat with row
    length ARM_N_MAX, ``K``, ``D``, ``Ju``, ``s`` of length ARM_N_MAX (entries beyond n ignored), ``m_t`` [kg] a
    tool carried at the TCP; the controller's ``law``, ``DT``, ``reading``, ``T_scan``, ``phase`` and ``h_max`` as
    for :class:`RobotStepper`. Bad parameters raise ValueError with :func:`arm_check`'s message. State: the joints'
    deviation ``dq`` [rad] and speed ``dqd`` [rad/s] from the contact pose, at rest at 0; ``x_r``, ``v_r`` the TCP
    along u."""

    def __init__(self, n: float, M: list, K: list, D: list, Ju: list, s: list, m_t: float, law: MotionLaw,
                 DT: float, reading: str, T_scan: float, phase: float, h_max: float):
        msg = arm_check(n, M, K, D, Ju, s, m_t)
        if msg is not None:
            raise ValueError(msg)
        n = int(n)
        N = ARM_N_MAX
        self.n = n
        self.K, self.D, self.Ju, self.s = ([float(x) for x in v[:n]] for v in (K, D, Ju, s))
        self.M = arm_tool_inertia(n, [M[i * N + j] for i in range(n) for j in range(n)], self.Ju, m_t)
        L, _ = arm_cholesky(n, self.M)
        self.Minv = arm_inverse(n, L)
        self.m_u = arm_effective_mass(n, self.Minv, self.Ju)
        self.k_u = arm_along(n, self.K, self.Ju)
        self.c_u = arm_along(n, self.D, self.Ju)
        super().__init__(self.m_u, self.k_u, self.c_u, law, DT, reading, T_scan, phase, h_max)
        self.Ms = [arm_dot(n, self.M[i * n:(i + 1) * n], self.s) for i in range(n)]
        self.W = arm_frequency_scale(n, self.Minv, self.K)
        self.A = arm_state_matrix(n, self.Minv, self.K, self.D, self.W)
        self.dq, self.dqd = [0.0] * n, [0.0] * n
        self._P_cache: dict[float, list] = {}
        # the interface model (R7)-(R9): the pivot joint and the 2n-state A, B, b (flat), fixed by the parameters
        self.pivot = arm_pivot(n, self.Ju)
        self.ifm_A, self.ifm_B, self.ifm_b = arm_interface_model(n, self.Minv, self.K, self.D, self.Ju, self.s,
                                                                 self.pivot)

    def _P(self, h: float) -> list:
        """exp(A h) (flat, 2n x 2n), cached per piece length."""
        P = self._P_cache.get(h)
        if P is None:
            m = 2 * self.n
            E = expm([self.A[i * m:(i + 1) * m] for i in range(m)], h)
            P = [x for row in E for x in row]
            if len(self._P_cache) < 256:
                self._P_cache[h] = P
        return P

    def advance(self, t: float, h: float, F_robot: float, sensor: bool, t_sensor: float) -> None:
        self._react(t, h, sensor, t_sensor)
        self.F = F_robot
        law, n = self.law, self.n
        dq, dqd = self.dq, self.dqd
        a = t
        c0 = law.command(a)
        for b in self._cuts(t, t + h):
            span = b - a
            if span <= 0.0:
                continue
            c1 = law.command(b)
            acc = law.command(a + 0.5 * span).acc
            e_star = arm_equilibrium(n, self.K, self.Ju, self.Ms, F_robot, acc)
            dq, dqd = arm_propagate(n, self._P(span), self.s, e_star, self.W, c0.x_c, c0.v_c, c1.x_c, c1.v_c, dq,
                                    dqd)
            self.n_substeps += 1
            a, c0 = b, c1
        self.dq, self.dqd = dq, dqd
        self.x_r, self.v_r = arm_dot(n, self.Ju, dq), arm_dot(n, self.Ju, dqd)

    def acceleration(self, t: float, c=None) -> float:
        """TCP acceleration along u [m/s^2] at ``t`` [s] with the force of the last step (R2)."""
        if c is None:
            c = self.law.command(t)
        return arm_acceleration(self.n, self.Minv, self.K, self.D, self.Ju, self.s, self.dq, self.dqd, c.x_c,
                                c.v_c, self.F)

    def interface(self, t: float) -> tuple:
        """(m, k, c, x_c, v_c, a_c, t_next, a_next) at ``t`` [s] (the ifm_* outputs): no one-mass model (m = k = c =
        0: the n-state one, :meth:`interface_n`) and the motion law's command."""
        return (0.0, 0.0, 0.0) + interface_command(self.law, t)

    def interface_n(self) -> tuple:
        """(n, A, B, b, z) of the n-state contract: the arm's exact model of 2n states (R9), A, B as lists of rows, z
        = (p_0, p_0', ..., p_{n-1}, p_{n-1}') with p = T dq, p' = T dq' (R7)."""
        n, m = self.n, 2 * self.n
        p, pd = arm_to_flange(n, self.Ju, self.pivot, self.dq), arm_to_flange(n, self.Ju, self.pivot, self.dqd)
        z = [0.0] * m
        for k in range(n):
            z[2 * k], z[2 * k + 1] = p[k], pd[k]
        A = [self.ifm_A[i * m:(i + 1) * m] for i in range(m)]
        B = [self.ifm_B[2 * i:2 * i + 2] for i in range(m)]
        return m, A, B, list(self.ifm_b), z

    def advance_response_n(self, t: float, h: float, dz, F_avg: float, sensor: bool, t_sensor: float) -> None:
        """Over [t, t + h]: the arm with F = 0 (exact, :meth:`advance`) plus the end-effector's forced response
        ``dz`` (2n values, (R7)'s coordinates) on the joints, dq += T^-1 (dz_0, dz_2, ...), dq' += T^-1 (dz_1, dz_3,
        ...); ``F_avg`` [N] is kept as the step's force for :meth:`acceleration`."""
        n = self.n
        self.advance(t, h, 0.0, sensor, t_sensor)
        ddq = arm_from_flange(n, self.Ju, self.pivot, [dz[2 * k] for k in range(n)])
        ddqd = arm_from_flange(n, self.Ju, self.pivot, [dz[2 * k + 1] for k in range(n)])
        self.dq = [self.dq[i] + ddq[i] for i in range(n)]
        self.dqd = [self.dqd[i] + ddqd[i] for i in range(n)]
        self.x_r, self.v_r = arm_dot(n, self.Ju, self.dq), arm_dot(n, self.Ju, self.dqd)
        self.F = F_avg

    def state(self) -> list:
        return super().state() + list(self.dq) + list(self.dqd)

    def set_state(self, s) -> None:
        n = self.n
        super().set_state(s[:12])
        self.dq, self.dqd = list(s[12:12 + n]), list(s[12 + n:12 + 2 * n])
