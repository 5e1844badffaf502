"""FMU class RobotArm: a robot arm's n joints linearised at the contact pose (:mod:`eecosim.models.arm_joints`)
with the Robot FMU's controller (trapezoidal motion law along the approach direction u, collision reading with
dead time, braking) and its contract (inputs F_robot, sensor, t_sensor; outputs x_r, v_r, a_r, x_c, v_c, braking,
t_detect, t_react, t_standstill), so it replaces Robot in any system file.

Parameters: ``n`` (Integer, 1 .. ARM_N_MAX joints), the joint-space inertia ``M_i_j`` (row i, column j, 0-based,
symmetric) [kg m^2], the joint controller's diagonal stiffness ``K_i`` [N.m/rad] and damping ``D_i``
[N.m.s/rad], the TCP's speed along u per joint speed ``J_u_i`` [m/rad], the joint motion per metre along u
``s_i`` [rad/m] (the motion law mapped to the joints, J_u s = 1), the tool ``m_t`` [kg] at the TCP, and the
motion law and controller of Robot (a_c, d_c, V_c, DT, reading, T_scan, scan_phase, h_max). Entries beyond n are
ignored. Units are those of revolute joints (a prismatic joint's are kg, N/m, N.s/m, 1). ``eecosim robot ...
--write-system FILE --n-joint`` writes them from a URDF. The defaults are Table 3's robot as a one-joint arm
(n = 1, M_0_0 = m_r, K_0 = k_r, D_0 = c_r, J_u_0 = s_0 = 1: eq 11). Outputs m_u, k_u, c_u: the arm seen along u
(R3), with the tool. Stepping: :class:`eecosim.fmus.arm_stepping.ArmStepper` (exact).

Being linear, it exports its exact interface model as RobotIfm does (:mod:`eecosim.fmus.interface_fmus`): the
``ifm_*`` outputs with ifm_m = 0 and the n-state model of its 2n joint states (ifm_n = 2n, (R7)-(R9) of
:mod:`eecosim.models.arm_joints`), and the inputs ``ifm_dx``, ``ifm_dv``, ``ifm_valid``, ``ifm_dz_*``: with
ifm_valid = 1 a step ends with the arm's propagation at F = 0 plus the forced response ifm_dz (``coupling =
"interface"`` with BistableEndEffectorIfm or RigidEndEffectorIfm), else it holds F_robot.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Integer

from eecosim.fmus._base import GuardedSlave
from eecosim.fmus.arm_stepping import ArmStepper
from eecosim.fmus.interface_fmus import _MODEL_INPUTS, _N_MODEL, _N_RESPONSE, register_robot_interface
from eecosim.fmus.interface_model import N_STATE_OUTPUTS, N_STATE_RESPONSE, pack_n_state
from eecosim.fmus.robot import Robot
from eecosim.models.arm_joints import ARM_N_MAX
from eecosim.models.controller import READINGS, MotionLaw
from eecosim.models.params import ParameterError
from eecosim.models.scenarios import scenario

LAW = ("a_c", "d_c", "V_c", "DT")
_DEFAULT = scenario("fig5")
N = ARM_N_MAX
M_NAMES = tuple(f"M_{i}_{j}" for i in range(N) for j in range(N))
VECTORS = {"K": ("N.m", "joint stiffness of the joint controller, joint {i}"),
           "D": ("N.m.s", "joint damping of the joint controller, joint {i}"),
           "J_u": ("m", "TCP speed along the approach direction u per speed of joint {i} (u^T J at the contact "
                        "pose)"),
           "s": ("1/m", "motion of joint {i} per metre of commanded TCP travel along u (the motion law mapped to "
                        "the joints; J_u s = 1)")}


def vector_names(sym: str) -> tuple[str, ...]:
    return tuple(f"{sym}_{i}" for i in range(N))


class RobotArm(Robot):
    """A robot arm's n joints at the contact pose with a scan-cycle controller (FMI 2.0 co-simulation)."""

    description = ("Robot arm: n joints linearised at the contact pose (joint-space inertia M, joint impedance K, "
                   "D, TCP Jacobian along the approach direction J_u) following the trapezoidal motion law along "
                   "u mapped to the joints; a collision sensor makes the controller brake to standstill after the "
                   "dead time DT (worst case) or at the next scan instant (sampled). Input F_robot pushes the TCP "
                   "back along u when positive.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=round(_DEFAULT.stop_time, 9), step_size=1e-4)

    def __init__(self, **kwargs):
        GuardedSlave.__init__(self, **kwargs)
        p = _DEFAULT.params
        self.paper_parameters(LAW, p)
        self._controller_and_io(p)
        self.parameter("n", 1, None, f"number of joints (1 to {N}); entries of M, K, D, J_u, s beyond it are "
                                     "ignored", kind=Integer)
        one = {"M_0_0": p.m_r, "K_0": p.k_r, "D_0": p.c_r, "J_u_0": 1.0, "s_0": 1.0}   # Table 3 as one joint
        for name in M_NAMES:
            i, j = name[2:].split("_")
            self.parameter(name, float(one.get(name, 0.0)), "kg.m2",
                           f"joint-space inertia at the contact pose, row {i}, column {j} (symmetric)")
        for sym, (u, what) in VECTORS.items():
            for i, name in enumerate(vector_names(sym)):
                self.parameter(name, float(one.get(name, 0.0)), u, what.format(i=i))
        self.output("m_u", float(p.m_r), "kg", "effective mass of the arm (and tool) along u, 1 / (J_u M^-1 J_u^T)",
                    discrete=True)
        self.output("k_u", float(p.k_r), "N/m", "joint stiffness seen along u, 1 / sum(J_u,i^2 / K_i)",
                    discrete=True)
        self.output("c_u", float(p.c_r), "N.s/m", "joint damping seen along u, 1 / sum(J_u,i^2 / D_i)",
                    discrete=True)
        register_robot_interface(self, N_STATE_OUTPUTS, N_STATE_RESPONSE)   # the interface model
        self._model = self._make(p)
        self._write(0.0)

    def _arrays(self) -> tuple:
        return ([getattr(self, n) for n in M_NAMES],) + tuple([getattr(self, n) for n in vector_names(sym)]
                                                             for sym in VECTORS)

    def _make(self, p, cls=ArmStepper) -> ArmStepper:
        M, K, D, Ju, s = self._arrays()
        return cls(self.n, M, K, D, Ju, s, self.m_t, MotionLaw(p.a_c, p.V_c, p.d_c), p.DT, READINGS[self.reading],
                   self.T_scan, self.scan_phase, self.h_max)

    def _initialize(self, start_time: float) -> None:
        try:
            p = _DEFAULT.params.replace(**{name: getattr(self, name) for name in LAW})
        except ParameterError as exc:
            self._fail(str(exc))
        self._check_controller(start_time)
        try:
            self._model = self._make(p)
        except ValueError as exc:      # arm_check's message, naming the variable
            self._fail(str(exc))
        self._write(start_time)

    def _step(self, t: float, h: float) -> None:
        valid = self.ifm_valid
        if not (valid == 0.0 or valid == 1.0):
            self._fail(f"Variable ifm_valid at t = {t!r} s: expected 1 (the end-effector's forced response "
                       f"ifm_dz_* over the step) or 0 (none) but was {valid!r}")
        if valid > 0.5:      # the end-effector integrated the arm's n-state model over the step
            m = self._model
            m.advance_response_n(t, h, [getattr(self, n) for n in _N_RESPONSE[:2 * m.n]], self.F_robot,
                                 bool(self.sensor), self.t_sensor)
            for note in m.notes:      # a late sensor, as Robot's step logs it
                self.log(note, Fmi2Status.warning)
            m.notes.clear()
            self._write(t + h)
        else:
            super()._step(t, h)

    def _write(self, t: float) -> None:
        super()._write(t)
        m = self._model
        self.m_u, self.k_u, self.c_u = m.m_u, m.k_u, m.c_u
        for name, v in zip(_MODEL_INPUTS, m.interface(t)):
            setattr(self, name, v)
        for name, v in zip(_N_MODEL, pack_n_state(*m.interface_n())):
            setattr(self, name, v)
