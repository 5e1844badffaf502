"""Stepper of the RobotArm FMU: the n joints of :mod:`eecosim.models.arm_joints` under the controller of
:class:`eecosim.fmus.stepping.RobotStepper` (the same motion law, collision reading, dead time and braking).

The arm is propagated exactly, like the one-mass robot: between the motion law's breakpoints (and over a step the
force F_robot is held) the joints' tracking error is a linear oscillator about a constant ((R4)-(R6) of
:mod:`eecosim.models.arm_joints`), one 2n x 2n transition matrix exp(A span) per piece, cached per piece length.
The flange outputs are the TCP's motion along u, x_r = J_u dq, v_r = J_u dq' (R2). The C port is
``ArmStepper`` of ``fmus/native/src/physics/eecosim_arm.c``, bit for bit.
"""

from __future__ import annotations

from eecosim.fmus.stepping import RobotStepper, expm
from eecosim.models.arm_joints import (ARM_N_MAX, arm_acceleration, arm_along, arm_check, arm_cholesky, arm_dot,
                                       arm_effective_mass, arm_equilibrium, arm_frequency_scale, arm_inverse,
                                       arm_propagate, arm_state_matrix, arm_tool_inertia)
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

    def state(self) -> list:
        return super().state() + list(self.dq) + list(self.dqd)

    def set_state(self, s) -> None:
        n = self.n
        super().set_state(s[:12])
        self.dq, self.dqd = list(s[12:12 + n]), list(s[12 + n:12 + 2 * n])
