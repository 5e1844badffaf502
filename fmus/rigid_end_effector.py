"""FMU class RigidEndEffector: the tool bolted to the flange with a force sensor (section 3, case 1), against the
paper's fixed obstacle or a body region (parameters ``obstacle``, ``k_o``, ``c_o``, ``m_o``; outputs
``x_obstacle``, ``v_obstacle``).

Inputs: flange position ``x_r`` [m] and velocity ``v_r`` [m/s]. Outputs: contact force ``F_contact`` [N], equal
to the force on the flange ``F_robot`` (positive pushing the robot back), its step average ``F_robot_avg``,
penetration ``delta`` [m], force sensor ``sensor`` (F_contact > F_threshold, latched) and ``t_sensor`` [s]. The tool
mass belongs to the robot plant (Robot parameter ``m_t``). Stepping: :class:`eecosim.fmus.stepping.RigidStepper`.
"""

from __future__ import annotations

from pythonfmu import DefaultExperiment
from pythonfmu.variables import Boolean, Integer

from eecosim.fmus._base import OBSTACLE_PARAMETERS, GuardedSlave
from eecosim.fmus.stepping import RIGID_H_MAX, RigidStepper
from eecosim.models.params import ParameterError
from eecosim.models.scenarios import scenario

PARAMETERS = ("k_c", "e_c", "x_o", "F_threshold")
_DEFAULT = scenario("fig4")


class RigidEndEffector(GuardedSlave):
    """Rigid end-effector with a force sensor (FMI 2.0 co-simulation)."""

    author = "eecosim"
    description = ("Rigid end-effector (tool bolted to the flange) against a fixed obstacle (Hertz contact with "
                   "hysteresis damping) or a body region (ISO/TS 15066, transient or clamped), with a force sensor "
                   "with a threshold. Inputs x_r, v_r; output F_robot = F_contact pushes the robot back.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=round(_DEFAULT.stop_time, 9), step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p = _DEFAULT.params
        self.paper_parameters(PARAMETERS, p)
        self.parameter("h_max", RIGID_H_MAX, "s", "bound of the internal integration substep while the tool hits "
                                                  "the obstacle (resting on it 1e-3 s, elsewhere 1e-4 s; a step "
                                                  "the flange cannot reach the obstacle in is one substep)")
        self.obstacle_parameters(p)
        self.flange_inputs(" (= tool position)")
        self.output("F_robot", 0.0, "N", "force of the end-effector on the flange, positive pushing the robot back "
                                         "(= F_contact)")
        self.output("F_robot_avg", 0.0, "N", "F_robot averaged over the last communication step (impulse / step)")
        self.output("F_contact", 0.0, "N", "contact force between tool and obstacle (>= 0)")
        self.output("delta", 0.0, "m", "penetration of the tool into the obstacle x_r - x_obstacle (> 0 in contact)")
        self.output("sensor", False, None, "force sensor: F_contact exceeded F_threshold (latched)", kind=Boolean)
        self.output("t_sensor", -1.0, "s", "simulation time at which the sensor tripped (-1 before)", discrete=True)
        self.output("F_contact_max", 0.0, "N", "largest contact force over the last communication step "
                                               "(substep resolution)")
        self.output("F_robot_max", 0.0, "N", "largest F_robot over the last communication step (= F_contact_max)")
        self.output("n_onsets", 0, None, "number of contact onsets so far (rising edges of F_contact)", kind=Integer)
        self.output("t_contact", -1.0, "s", "time of the first contact onset, located inside the step (-1 before)",
                    discrete=True)
        self.obstacle_outputs()
        self._build(p)
        self._model.start(0.0, self.x_r, self.v_r, self.a_r)
        self._write(0.0)

    def _initialize(self, start_time: float) -> None:
        try:
            p = _DEFAULT.params.replace(**{name: getattr(self, name) for name in PARAMETERS + OBSTACLE_PARAMETERS})
        except ParameterError as exc:
            self._fail(str(exc))
        if not self.h_max > 0:
            self._fail(f"Variable h_max: expected a substep bound > 0 s but was {self.h_max!r}")
        self._build(p)
        self._model.start(start_time, self.x_r, self.v_r, self.a_r)
        self._write(start_time)
        self.F_robot_avg = self.F_robot

    def _build(self, p) -> None:
        self._model = RigidStepper(p, self.h_max)

    def _step(self, t: float, h: float) -> None:
        self._model.advance(t, h, self.x_r, self.v_r, self.a_r)
        self._write(t + h)
        self.F_robot_avg = self._model.F_robot_avg

    def _write(self, t: float) -> None:
        m = self._model
        F = m.force(t)
        self.F_robot = self.F_contact = F
        self.delta = m._flange(t) - m.x_s
        self.x_obstacle, self.v_obstacle = m.x_s, m.v_s
        self.sensor, self.t_sensor = m.sensor, m.t_sensor
        self.F_contact_max = self.F_robot_max = m.F_contact_max
        self.n_onsets, self.t_contact = m.n_onsets, m.t_contact

    def _hidden_state(self) -> list:
        return self._model.state()

    def _restore_hidden_state(self, s: list) -> None:
        self._model.set_state(s)
