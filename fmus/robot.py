"""FMU class Robot: reduced robot plant (eq 11) plus controller (trapezoidal motion law, collision reading, braking).

The plant is Table 3's one mass, or with the parameter ``k_g`` > 0 the two-mass (flexible-joint) robot of
:mod:`eecosim.models.robot` (motor side ``m_m``, transmission ``k_g``, ``c_g``; ``x_r``, ``v_r`` stay the flange's).
Inputs: ``F_robot`` [N] (force of the end-effector on the flange, positive pushing the robot back; the plant
subtracts it), ``sensor`` and ``t_sensor`` [s]. Outputs: flange ``x_r`` [m], ``v_r`` [m/s], command ``x_c`` [m],
``v_c`` [m/s], ``braking``, ``t_detect`` and ``t_react`` [s] (-1 before). Controller readings (parameter
``reading``): 0 = worst case (reaction exactly DT after the sensor trip), 1 = sampled scan (the sensor is read at
scan_phase + k T_scan; braking starts at the first scan instant at or after the trip). Stepping:
:class:`eecosim.fmus.stepping.RobotStepper`.
"""

from __future__ import annotations

import math

from pythonfmu import DefaultExperiment
from pythonfmu.enums import Fmi2Status
from pythonfmu.variables import Boolean, Integer

from eecosim.fmus._base import GuardedSlave
from eecosim.fmus.stepping import ROBOT_H_MAX, RobotStepper
from eecosim.models.controller import READINGS, MotionLaw
from eecosim.models.params import ParameterError
from eecosim.models.scenarios import scenario

PLANT = ("m_r", "k_r", "c_r", "a_c", "d_c", "V_c", "DT")
TRANSMISSION = ("m_m", "k_g", "c_g")      # the two-mass robot (k_g > 0); registered last: value references stay
PARAMETERS = PLANT + TRANSMISSION
_DEFAULT = scenario("fig5")


class Robot(GuardedSlave):
    """Reduced robot with a scan-cycle controller (FMI 2.0 co-simulation)."""

    author = "eecosim"
    description = ("Reduced robot (base-excited mass-spring-damper along the approach direction) following a "
                   "trapezoidal motion law; a collision sensor makes the controller brake to standstill after the "
                   "dead time DT (worst case) or at the next scan instant (sampled). Input F_robot pushes the "
                   "robot back when positive.")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=round(_DEFAULT.stop_time, 9), step_size=1e-4)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        p = _DEFAULT.params
        self.paper_parameters(PLANT, p)
        self._controller_and_io(p)
        self.paper_parameters(TRANSMISSION, p)
        self._model = self._make(p)
        self._write(0.0)

    def _controller_and_io(self, p) -> None:
        """The variables after the plant's parameters: m_t, the controller's reading, T_scan, scan_phase, h_max,
        the inputs F_robot, sensor, t_sensor and the outputs x_r ... a_r (the RobotArm FMU declares them too)."""
        self.parameter("m_t", 0.0, "kg", "tool mass carried rigidly by the flange (m_t with the rigid "
                                         "end-effector, 0 with the bi-stable one, whose tool is in its own FMU)")
        self.parameter("reading", 0, None, "controller reading of the sensor: 0 = worst case (react DT after the "
                                           "trip), 1 = sampled scan (react at the first scan instant >= trip)",
                       kind=Integer)
        self.parameter("T_scan", float(p.DT), "s", "scan period of the sampled reading")
        self.parameter("scan_phase", 0.0, "s", "first scan instant of the sampled reading (scans at "
                                               "scan_phase + k T_scan)")
        self.parameter("h_max", ROBOT_H_MAX, "s", "upper bound of the internal integration substep; accepted "
                                                  "for compatibility and not needed: the plant is linear and is "
                                                  "propagated exactly between the motion law's breakpoints")
        self.input("F_robot", 0.0, "N", "force of the end-effector on the flange, positive pushing the robot back")
        self.input("sensor", False, None, "collision sensor signal", kind=Boolean)
        self.input("t_sensor", -1.0, "s", "time at which the sensor tripped (-1 if unknown: the robot then takes "
                                          "the communication point at which it first sees the sensor)",
                   discrete=True)
        self.output("x_r", 0.0, "m", "robot flange position")
        self.output("v_r", 0.0, "m/s", "robot flange velocity")
        self.output("x_c", 0.0, "m", "commanded position (motion law)")
        self.output("v_c", 0.0, "m/s", "commanded velocity (motion law)")
        self.output("braking", False, None, "the controller is braking (or has stopped)", kind=Boolean)
        self.output("t_detect", -1.0, "s", "time at which the controller saw the sensor (-1 before)", discrete=True)
        self.output("t_react", -1.0, "s", "time at which the controller began braking (-1 before)", discrete=True)
        self.output("t_standstill", -1.0, "s", "time at which the commanded motion came to rest after braking "
                                               "(-1 before)", discrete=True)
        self.output("a_r", 0.0, "m/s^2", "robot flange acceleration (with the force of the last step)")

    def _make(self, p, cls=RobotStepper) -> RobotStepper:
        """The stepper of parameters ``p``: the one-mass robot, or with p.k_g > 0 the two-mass one (its flange
        side m_r - m_m + m_t)."""
        law = MotionLaw(p.a_c, p.V_c, p.d_c)
        return cls(p.m_r + self.m_t, p.k_r, p.c_r, law, p.DT, READINGS[self.reading], self.T_scan, self.scan_phase,
                   self.h_max, p.m_m, p.k_g, p.c_g)

    def _initialize(self, start_time: float) -> None:
        try:
            p = _DEFAULT.params.replace(**{name: getattr(self, name) for name in PARAMETERS})
        except ParameterError as exc:
            self._fail(str(exc))
        if not self.m_t >= 0:
            self._fail(f"Variable m_t: expected a tool mass >= 0 kg but was {self.m_t!r}")
        self._check_controller(start_time)
        self._model = self._make(p)
        self._write(start_time)

    def _check_controller(self, start_time: float) -> None:
        """The controller's parameters and the start time (refused with the message naming the variable)."""
        if self.reading not in (0, 1):
            self._fail(f"Variable reading: expected 0 (worst case) or 1 (sampled) but was {self.reading!r}")
        if not (self.T_scan > 0 and math.isfinite(self.T_scan)):
            self._fail(f"Variable T_scan: expected a scan period > 0 s but was {self.T_scan!r}")
        if not self.h_max > 0:
            self._fail(f"Variable h_max: expected a substep bound > 0 s but was {self.h_max!r}")
        if start_time != 0.0:
            self._fail(f"startTime: expected 0 (the motion law starts at t = 0) but was {start_time!r}")

    def _step(self, t: float, h: float) -> None:
        m = self._model
        m.advance(t, h, self.F_robot, bool(self.sensor), self.t_sensor)
        for note in m.notes:
            self.log(note, Fmi2Status.warning)
        m.notes.clear()
        self._write(t + h)

    def _write(self, t: float) -> None:
        m = self._model
        c = m.law.command(t)
        self.x_r, self.v_r, self.x_c, self.v_c = m.x_r, m.v_r, c.x_c, c.v_c
        self.a_r = m.acceleration(t, c)
        self.braking = 0.0 <= m.t_react <= t
        self.t_detect = m.t_detect if 0.0 <= m.t_detect <= t else -1.0
        self.t_react = m.t_react if 0.0 <= m.t_react <= t else -1.0
        t_stop = m.law.t_stop
        self.t_standstill = t_stop if t_stop <= t else -1.0

    def _hidden_state(self) -> list:
        return self._model.state()

    def _restore_hidden_state(self, s: list) -> None:
        self._model.set_state(s)

