"""FMU classes RobotIfm, BistableEndEffectorIfm and RigidEndEffectorIfm: Robot, BistableEndEffector and
RigidEndEffector with the interface-model variables of :mod:`eecosim.fmus.interface_model`, the ``ifm_*`` inputs
and outputs.

They are separate FMUs (``builtin:RobotIfm``, ``builtin:BistableEndEffectorIfm``) so that Robot and
BistableEndEffector stay as they are. Their native mirror (``fmus/native/``: ``RobotIfm_native_fmi2/3``,
``BistableEndEffectorIfm_native_fmi2/3``) takes its contract from these classes and its numbers from the C port of
:mod:`eecosim.fmus.interface_model` (``fmus/native/src/physics/eecosim_interface.c``), bit for bit. Everything else (parameters, the other
variables, their numbers with the ``ifm_*`` inputs left unconnected) is the parent's.

RobotIfm: outputs ``ifm_m``, ``ifm_k``, ``ifm_c``, ``ifm_x_c``, ``ifm_v_c``, ``ifm_a_c``, ``ifm_t_next``,
``ifm_a_next`` (its interface model at every communication point); inputs ``ifm_dx``, ``ifm_dv``,
``ifm_valid``: with ``ifm_valid`` = 1 it ends a step with F = 0 plus the forced response (ifm_dx, ifm_dv), else
it holds ``F_robot`` as Robot does. BistableEndEffectorIfm: the reverse; with ``ifm_m`` = 0 (unconnected) it moves
the flange with v_r, a_r as BistableEndEffector does and outputs ``ifm_valid`` = 0.
"""

from __future__ import annotations

from eecosim.fmus.bistable_end_effector import BistableEndEffector
from eecosim.fmus.interface_model import (EE_OUTPUTS, N_STATE_OUTPUTS, N_STATE_RESPONSE, ROBOT_IFM_N,
                                          ROBOT_OUTPUTS, InterfaceBistableStepper, InterfaceRigidStepper,
                                          InterfaceRobotStepper, n_state_outputs, n_state_response, pack_n_state,
                                          unpack_n_state)
from eecosim.fmus.rigid_end_effector import RigidEndEffector
from eecosim.models.params import ParameterError
from eecosim.fmus.robot import Robot

_MODEL_INPUTS = tuple(n for n, _, _ in ROBOT_OUTPUTS)
_RESPONSE = tuple(n for n, _, _ in EE_OUTPUTS)
_N_MODEL = tuple(n for n, _, _ in N_STATE_OUTPUTS)
_N_RESPONSE = tuple(n for n, _, _ in N_STATE_RESPONSE)
# RobotIfm's n-state variables: models of up to ROBOT_IFM_N states
ROBOT_N_STATE_OUTPUTS = n_state_outputs(ROBOT_IFM_N)
ROBOT_N_STATE_RESPONSE = n_state_response(ROBOT_IFM_N)
_ROBOT_N_MODEL = tuple(n for n, _, _ in ROBOT_N_STATE_OUTPUTS)
_ROBOT_N_RESPONSE = tuple(n for n, _, _ in ROBOT_N_STATE_RESPONSE)
_STARTS = {"ifm_t_next": -1.0}


def register_robot_interface(fmu, n_outputs, n_response) -> None:
    """A robot FMU's interface-model variables: its model (outputs), the end-effector's answer (inputs), then the
    n-state model ``n_outputs`` and its forced response ``n_response``; registered after the robot's own variables,
    whose value references stay."""
    for name, u, what in ROBOT_OUTPUTS:
        fmu.output(name, _STARTS.get(name, 0.0), u, what)
    for name, u, what in EE_OUTPUTS:
        fmu.input(name, 0.0, u, what + "; from the end-effector")
    for name, u, what in n_outputs:
        fmu.output(name, 0.0, u, what)
    for name, u, what in n_response:
        fmu.input(name, 0.0, u, what + "; from the end-effector")


class RobotIfm(Robot):
    """Robot exporting its interface model (FMI 2.0 co-simulation)."""

    description = Robot.description + " Exports its interface model (ifm_* outputs) and ends a step with the " \
                                      "end-effector's forced response when ifm_valid = 1."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        register_robot_interface(self, ROBOT_N_STATE_OUTPUTS, ROBOT_N_STATE_RESPONSE)
        self._write(0.0)

    def _make(self, p, cls=InterfaceRobotStepper) -> InterfaceRobotStepper:
        return super()._make(p, cls)

    def _step(self, t: float, h: float) -> None:
        valid = getattr(self, "ifm_valid", 0.0)
        if not (valid == 0.0 or valid == 1.0):
            self._fail(f"Variable ifm_valid at t = {t!r} s: expected 1 (the end-effector's forced response "
                       f"ifm_dx, ifm_dv over the step) or 0 (none) but was {valid!r}")
        if valid > 0.5 and self._model.two:   # the end-effector used the n-state model
            self._model.advance_response_n(t, h, [getattr(self, n) for n in _ROBOT_N_RESPONSE], self.F_robot,
                                           bool(self.sensor), self.t_sensor)
            self._write(t + h)
        elif valid > 0.5:
            self._model.advance_response(t, h, self.ifm_dx, self.ifm_dv, self.F_robot, bool(self.sensor),
                                         self.t_sensor)
            self._write(t + h)
        else:
            super()._step(t, h)

    def _write(self, t: float) -> None:
        super()._write(t)
        for name, v in zip(_MODEL_INPUTS, self._model.interface(t)):
            setattr(self, name, v)
        if hasattr(self, _ROBOT_N_MODEL[0]):   # (the parent's constructor writes before these variables exist)
            for name, v in zip(_ROBOT_N_MODEL, pack_n_state(*self._model.interface_n(), N=ROBOT_IFM_N)):
                setattr(self, name, v)


class _EndEffectorIfm:
    """The interface-model variables and step of an end-effector FMU (mixed in before the FMU class)."""

    def _declare_ifm(self) -> None:
        for name, u, what in ROBOT_OUTPUTS:
            self.input(name, _STARTS.get(name, 0.0), u, what + "; from the robot (ifm_m = 0: not used)")
        for name, u, what in EE_OUTPUTS:
            self.output(name, 0.0, u, what)
        for name, u, what in N_STATE_OUTPUTS:
            self.input(name, 0.0, u, what + "; from the robot (ifm_n = 0: not used)")
        for name, u, what in N_STATE_RESPONSE:
            self.output(name, 0.0, u, what)

    def _step(self, t: float, h: float) -> None:
        model = tuple(getattr(self, n) for n in _MODEL_INPUTS)
        try:
            # (ifm_n = 0, the one-mass model or none: the n-state variables are not read)
            linear = unpack_n_state([getattr(self, n) for n in _N_MODEL] if self.ifm_n != 0.0 else [0.0])
        except ParameterError as exc:
            self._fail(f"step from t = {t!r} s: {exc}")
        try:
            if linear[0]:
                self._model.advance(t, h, self.x_r, self.v_r, self.a_r, model, linear)
            else:
                self._model.advance(t, h, self.x_r, self.v_r, self.a_r, model if model[0] != 0.0 else None)
        except self._model.InputError as exc:     # an ifm_* input refused: fmi2Error naming it
            self._fail(str(exc))
        self._write(t + h)
        self.F_robot_avg = self._model.F_robot_avg
        m = self._model
        self.ifm_dx, self.ifm_dv, self.ifm_valid = m.dx, m.dv, m.valid
        for name, v in zip(_N_RESPONSE, m.dz):
            setattr(self, name, v)


class BistableEndEffectorIfm(_EndEffectorIfm, BistableEndEffector):
    """Bi-stable end-effector integrating the flange with the robot's interface model (FMI 2.0 co-simulation)."""

    description = BistableEndEffector.description + " With the robot's interface model (ifm_* inputs) it " \
                                                    "integrates the flange inside the step and outputs the " \
                                                    "flange's forced response (ifm_dx, ifm_dv)."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._declare_ifm()

    def _build(self, p) -> None:
        self._model = InterfaceBistableStepper(p, self.h_max)


class RigidEndEffectorIfm(_EndEffectorIfm, RigidEndEffector):
    """Rigid end-effector integrating the flange with the robot's interface model (FMI 2.0 co-simulation)."""

    description = RigidEndEffector.description + " With the robot's interface model (ifm_* inputs) it " \
                                                 "integrates the flange against the obstacle inside the step and " \
                                                 "outputs the flange's forced response (ifm_dx, ifm_dv)."

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._declare_ifm()

    def _build(self, p) -> None:
        self._model = InterfaceRigidStepper(p, self.h_max)
