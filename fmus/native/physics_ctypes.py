"""ctypes view of the native physics library (``eecosim_physics.h``, ``eecosim_stepping.h``) for tests and
benchmarks: the structs mirrored field by field (their sizes are checked against the library's
``eecosim_sizeof``) and the functions' signatures declared.

    lib = load()                      # builds with eecosim.fmus.native.compile.build_physics_library if needed
    p = params_from(eecosim.models.scenarios.scenario("fig5").params)
"""

from __future__ import annotations

import ctypes as C
import dataclasses
from pathlib import Path

from eecosim.models.params import PARAMETER_NAMES

D, I, LL = C.c_double, C.c_int, C.c_longlong
NOTE_SIZE = 320
PHI_CACHE = 4


class Params(C.Structure):
    _fields_ = [(name, D) for name in PARAMETER_NAMES]


class BistableForces(C.Structure):
    _fields_ = [(n, D) for n in ("x", "x_dot", "F_b", "F_n", "F_contact", "F_e", "F_f", "F_robot", "a_t")]


class Command(C.Structure):
    _fields_ = [("x_c", D), ("v_c", D), ("acc", D)]


class MotionLaw(C.Structure):
    _fields_ = [(n, D) for n in ("a_c", "V_c", "d_c", "t_cruise", "t_brake", "xb", "vb", "t_stop", "x_cruise0")]


class BistableRhs(C.Structure):
    _fields_ = [(n, D) for n in ("C1", "H", "L0", "m_t", "HH", "NKb", "mC2", "x_o", "k_c", "k_be", "k_fe", "c_fe",
                                 "mu", "v0", "t0", "xr0", "vr", "ar", "half_ar", "chi_c", "chi_be", "obstacle", "k_o",
                                 "c_o")]


class BistableStepper(C.Structure):
    _fields_ = [("p", Params), ("h_max", D), ("xr0", D), ("vr", D), ("ar", D), ("t0", D), ("x_t", D), ("v_t", D),
                ("chi_c", D), ("chi_be", D), ("sensor", I), ("t_sensor", D), ("F_robot_avg", D), ("ext", D * 6),
                ("n_onsets", I), ("pushing", I), ("t_contact", D), ("t_backstop", D), ("sides", I * 4),
                ("active", I * 4), ("n_substeps", LL), ("n_rhs", LL), ("n_events", LL), ("h_stop", D),
                ("h_cap", D), ("h_rest", D), ("h_near", D), ("h_spring", D), ("h_friction", D),
                ("rhs", BistableRhs), ("x_s", D), ("v_s", D), ("m_contact", D), ("body", I)]


class RigidStepper(C.Structure):
    _fields_ = [("p", Params), ("h_max", D), ("xr0", D), ("vr", D), ("ar", D), ("t0", D), ("chi_c", D),
                ("sensor", I), ("t_sensor", D), ("F_robot_avg", D), ("F_contact_max", D), ("n_onsets", I),
                ("pushing", I), ("t_contact", D), ("sides", I * 2), ("active", I * 2), ("n_substeps", LL),
                ("n_rhs", LL), ("n_events", LL), ("resume_contact", I), ("x_s", D), ("v_s", D), ("h_body", D),
                ("body", I)]


class RobotStepper(C.Structure):
    _fields_ = [("m", D), ("k_r", D), ("c_r", D), ("law", MotionLaw), ("DT", D), ("reading", I), ("T_scan", D),
                ("phase", D), ("h_max", D), ("x_r", D), ("v_r", D), ("F", D), ("t_detect", D), ("t_react", D),
                ("n_substeps", LL), ("n_rhs", LL), ("n_events", LL), ("alpha", D), ("w2", D),
                ("phi_h", D * PHI_CACHE), ("phi", (D * 4) * PHI_CACHE), ("phi_n", I), ("phi_next", I),
                ("note", C.c_char * NOTE_SIZE), ("two", I), ("m_m", D), ("k_g", D), ("c_g", D), ("m_f", D),
                ("W", D), ("x_m", D), ("v_m", D), ("A", D * 16), ("phi4_h", D * PHI_CACHE),
                ("phi4", (D * 16) * PHI_CACHE), ("phi4_n", I), ("phi4_next", I)]


BISTABLE_OUTPUTS = ("F_robot", "F_robot_avg", "F_contact", "x_t", "v_t", "a_t", "x", "delta", "sensor", "t_sensor",
                    "F_contact_max", "F_robot_max", "F_robot_min", "v_t_min", "a_t_min", "a_t_max", "n_onsets",
                    "t_contact", "t_backstop", "x_obstacle", "v_obstacle")
RIGID_OUTPUTS = ("F_robot", "F_robot_avg", "F_contact", "delta", "sensor", "t_sensor", "F_contact_max",
                 "F_robot_max", "n_onsets", "t_contact", "x_obstacle", "v_obstacle")
ROBOT_OUTPUTS = ("x_r", "v_r", "x_c", "v_c", "braking", "t_detect", "t_react", "t_standstill", "a_r")
_INTS = {"sensor", "n_onsets", "braking"}


class BistableFmu(C.Structure):
    _fields_ = [("model", BistableStepper)] + [(n, I if n in _INTS else D) for n in BISTABLE_OUTPUTS]


class RigidFmu(C.Structure):
    _fields_ = [("model", RigidStepper)] + [(n, I if n in _INTS else D) for n in RIGID_OUTPUTS]


class RobotFmu(C.Structure):
    _fields_ = [("model", RobotStepper)] + [(n, I if n in _INTS else D) for n in ROBOT_OUTPUTS] + \
        [("warning", C.c_char * NOTE_SIZE)]


IFM_MODEL_SIZE = 8
IFM_N_MAX = 14
IFM_N_STATE_SIZE = 1 + IFM_N_MAX * IFM_N_MAX + 2 * IFM_N_MAX + 2 * IFM_N_MAX
ROBOT_IFM_N = 6          # RobotIfm's n-state variables (eecosim_interface.h)
IFM_ROBOT_N_STATE_SIZE = 1 + ROBOT_IFM_N * ROBOT_IFM_N + 4 * ROBOT_IFM_N


def widen_n_state(values, N_from: int = ROBOT_IFM_N, N_to: int = IFM_N_MAX) -> list:
    """The n-state values (ifm_n, A, B, b, z) of models of up to ``N_from`` states laid out for ``N_to`` >= N_from,
    the entries beyond N_from 0: what the master's wiring by name gives an end-effector of a robot declaring
    fewer states."""
    v, out = list(values), [0.0] * (1 + N_to * N_to + 4 * N_to)
    out[0] = v[0]
    for i in range(N_from):
        for j in range(N_from):
            out[1 + i * N_to + j] = v[1 + i * N_from + j]
    o, p = 1 + N_to * N_to, 1 + N_from * N_from
    for i in range(2 * N_from):
        out[o + i] = v[p + i]
    o, p = o + 2 * N_to, p + 2 * N_from
    for i in range(N_from):
        out[o + i], out[o + N_to + i] = v[p + i], v[p + N_from + i]
    return out


class InterfaceBistableStepper(C.Structure):
    """The fields InterfaceBistableStepper adds to BistableStepper (eecosim_interface.h)."""
    _fields_ = [("dx", D), ("dv", D), ("valid", D), ("mkc", D * 3), ("cmd", D * 6), ("n", I),
                ("A", D * (IFM_N_MAX * IFM_N_MAX)), ("B", D * (2 * IFM_N_MAX)), ("bF", D * IFM_N_MAX),
                ("dz", D * IFM_N_MAX), ("h_impact", D),
                ("h_near_model", D)]


class BistableIfmFmu(C.Structure):
    _fields_ = [("core", BistableFmu), ("ifm", InterfaceBistableStepper), ("ifm_dx", D), ("ifm_dv", D),
                ("ifm_valid", D), ("ifm_dz", D * IFM_N_MAX)]


class RobotIfmFmu(C.Structure):
    _fields_ = [("core", RobotFmu)] + [(n, D) for n in ("ifm_m", "ifm_k", "ifm_c", "ifm_x_c", "ifm_v_c", "ifm_a_c",
                                                         "ifm_t_next", "ifm_a_next")] + \
        [("ifm_lin", D * IFM_ROBOT_N_STATE_SIZE)]


ARM_N_MAX = 7
ARM_NS_MAX = 2 * ARM_N_MAX


class ArmStepper(C.Structure):
    """eecosim_arm.h: the n joints of models/arm_joints.py around RobotStepper's controller."""
    _fields_ = [("r", RobotStepper), ("n", I), ("K", D * ARM_N_MAX), ("D", D * ARM_N_MAX), ("Ju", D * ARM_N_MAX),
                ("s", D * ARM_N_MAX), ("M", D * (ARM_N_MAX * ARM_N_MAX)), ("Minv", D * (ARM_N_MAX * ARM_N_MAX)),
                ("Ms", D * ARM_N_MAX), ("m_u", D), ("k_u", D), ("c_u", D), ("W", D),
                ("A", D * (ARM_NS_MAX * ARM_NS_MAX)), ("dq", D * ARM_N_MAX), ("dqd", D * ARM_N_MAX),
                ("P_h", D * PHI_CACHE), ("P", (D * (ARM_NS_MAX * ARM_NS_MAX)) * PHI_CACHE), ("P_n", I),
                ("P_next", I), ("pivot", I), ("ifm_A", D * (ARM_NS_MAX * ARM_NS_MAX)), ("ifm_B", D * (2 * ARM_NS_MAX)),
                ("ifm_b", D * ARM_NS_MAX)]


ARM_OUTPUTS = ROBOT_OUTPUTS + ("m_u", "k_u", "c_u")


class RobotArmFmu(C.Structure):
    _fields_ = [("model", ArmStepper)] + [(n, I if n in _INTS else D) for n in ARM_OUTPUTS] + \
        [("warning", C.c_char * NOTE_SIZE), ("ifm_model", D * IFM_MODEL_SIZE), ("ifm_lin", D * IFM_N_STATE_SIZE)]


ARM_STRUCTS = (ArmStepper, RobotArmFmu)

class InterfaceRigidStepper(C.Structure):
    """The fields InterfaceRigidStepper adds to RigidStepper (eecosim_interface.h)."""
    _fields_ = [("m", InterfaceBistableStepper), ("h_near", D), ("resume_contact", I)]


class RigidIfmFmu(C.Structure):
    _fields_ = [("core", RigidFmu), ("ifm", InterfaceRigidStepper), ("ifm_dx", D), ("ifm_dv", D),
                ("ifm_valid", D), ("ifm_dz", D * IFM_N_MAX)]


STRUCTS = (Params, BistableForces, Command, MotionLaw, BistableRhs, BistableStepper, RigidStepper, RobotStepper,
           BistableFmu, RigidFmu, RobotFmu)
INTERFACE_STRUCTS = (InterfaceBistableStepper, BistableIfmFmu, RobotIfmFmu, InterfaceRigidStepper, RigidIfmFmu)

P = C.POINTER
MSG = (C.c_char_p, C.c_size_t)
TRIAL = C.CFUNCTYPE(None, C.c_void_p, D, P(D), P(D))

_SIGNATURES = {
    "eecosim_repr": (C.c_char_p, [D, C.c_char_p, C.c_size_t]),
    "params_name": (C.c_char_p, [I]),
    "params_index": (I, [C.c_char_p]),
    "params_unit": (C.c_char_p, [C.c_char_p]),
    "params_description": (C.c_char_p, [C.c_char_p]),
    "params_defaults": (None, [P(Params)]),
    "params_C": (D, [P(Params)]),
    "params_validate": (I, [P(Params), *MSG]),
    "params_replace": (I, [P(Params), C.c_char_p, D, *MSG]),
    "simulation_params": (I, [P(Params), *MSG]),
    "prototype_params": (I, [P(Params), *MSG]),
    "hysteresis_coefficient": (D, [D, D, D]),
    "hertz_force": (D, [D, D, D, D]),
    "obstacle_penetration": (D, [D, D]),
    "back_stop_force": (D, [D, D, D, D, D]),
    "forward_stop_force": (D, [D, D, D, D, D]),
    "friction_force": (D, [D, D, D, D, D]),
    "body_region_force": (D, [D, D, D, D]),
    "body_region_acceleration": (D, [D, D]),
    "obstacle_force": (D, [P(Params), D, D, D, D, D]),
    "spring_length": (D, [D, D]),
    "bistable_force": (D, [D, D, D, D, D]),
    "normal_force": (D, [D, D, D, D, D]),
    "slider_coordinate": (D, [D, D, D]),
    "bistable_forces": (BistableForces, [P(Params), D, D, D, D, D, D, D, D]),
    "preload_slider_position": (D, [P(Params)]),
    "obstacle_chi": (D, [P(Params), D]),
    "back_stop_chi": (D, [P(Params), D]),
    "rigid_contact_force": (D, [P(Params), D, D, D, D, D]),
    "rigid_robot_mass": (D, [P(Params)]),
    "robot_acceleration": (D, [D, D, D, D, D, D, D, D]),
    "transmission_force": (D, [D, D, D, D, D, D]),
    "motor_acceleration": (D, [D, D, D, D, D, D, D, D]),
    "flange_acceleration": (D, [D, D, D]),
    "two_mass_frequency": (D, [D, D, D]),
    "expm": (None, [I, P(D), D, P(D)]),
    "MotionLaw_init": (None, [P(MotionLaw), D, D, D]),
    "MotionLaw_free": (Command, [P(MotionLaw), D]),
    "MotionLaw_brake": (None, [P(MotionLaw), D]),
    "MotionLaw_command": (Command, [P(MotionLaw), D]),
    "MotionLaw_switch_times": (I, [P(MotionLaw), P(D)]),
    "controller_times": (I, [D, D, I, P(D), D, P(D), P(D), *MSG]),
    "commanded_position": (D, [P(Params), D]),
    "place_obstacle": (I, [P(Params), D, P(D), *MSG]),
    "eecosim_scenario": (I, [C.c_char_p, P(Params), P(D), P(D), P(C.c_char_p), *MSG]),
    "locate": (I, [TRIAL, C.c_void_p, I, P(I), P(D), P(D), I, P(D), D, D, P(D), P(D)]),
    "check_h_max": (I, [D, *MSG]),
    "hertz_bound": (D, [D, D, D, D, D, D, D, D]),
    "linear_bound": (D, [D, D, D, D, D, D, D, D]),
    "arrival": (D, [D, D, D]),
    "bistable_rhs_init": (None, [P(BistableRhs), P(Params)]),
    "bistable_rhs_bind": (None, [P(BistableRhs), D, D, D, D, D, D]),
    "bistable_rhs": (None, [P(BistableRhs), D, D, D, D, D, P(D), P(D), P(D)]),
    "BistableStepper_init": (I, [P(BistableStepper), P(Params), D, *MSG]),
    "BistableStepper_start": (None, [P(BistableStepper), D, D, D, D]),
    "BistableStepper_advance": (I, [P(BistableStepper), D, D, D, D, D, *MSG]),
    "BistableStepper_outputs": (BistableForces, [P(BistableStepper), D]),
    "BistableStepper_flange": (D, [P(BistableStepper), D]),
    "BistableStepper_flange_v": (D, [P(BistableStepper), D]),
    "BistableStepper_g": (None, [P(BistableStepper), D, D, D, P(D)]),
    "BistableStepper_bound": (D, [P(BistableStepper), D, D, D, D, D, D]),
    "RigidStepper_init": (I, [P(RigidStepper), P(Params), D, *MSG]),
    "RigidStepper_start": (None, [P(RigidStepper), D, D, D, D]),
    "RigidStepper_advance": (I, [P(RigidStepper), D, D, D, D, D, *MSG]),
    "RigidStepper_force": (D, [P(RigidStepper), D]),
    "RigidStepper_force_at": (D, [P(RigidStepper), D, D, D]),
    "RigidStepper_rk4": (None, [P(RigidStepper), D, D, D, D, D, D, P(D)]),
    "RigidStepper_flange": (D, [P(RigidStepper), D]),
    "RobotStepper_init": (I, [P(RobotStepper), D, D, D, P(MotionLaw), D, I, D, D, D, *MSG]),
    "RobotStepper_advance": (I, [P(RobotStepper), D, D, D, I, D, *MSG]),
    "RobotStepper_acceleration": (D, [P(RobotStepper), D, P(Command)]),
    "RobotStepper_phi": (None, [P(RobotStepper), D, P(D)]),
    "RobotStepper_set_transmission": (I, [P(RobotStepper), D, D, D, *MSG]),
    "RobotStepper_motor_acceleration": (D, [P(RobotStepper), D, P(Command)]),
    "BistableFmu_initialize": (I, [P(BistableFmu), P(Params), D, D, D, D, D, *MSG]),
    "BistableFmu_do_step": (I, [P(BistableFmu), D, D, D, D, D, *MSG]),
    "BistableFmu_write": (None, [P(BistableFmu), D]),
    "RigidFmu_initialize": (I, [P(RigidFmu), P(Params), D, D, D, D, D, *MSG]),
    "RigidFmu_do_step": (I, [P(RigidFmu), D, D, D, D, D, *MSG]),
    "RigidFmu_write": (None, [P(RigidFmu), D]),
    "RobotFmu_initialize": (I, [P(RobotFmu), P(Params), D, I, D, D, D, D, *MSG]),
    "RobotFmu_do_step": (I, [P(RobotFmu), D, D, D, I, D, *MSG]),
    "RobotFmu_write": (None, [P(RobotFmu), D]),
    "eecosim_sizeof": (C.c_size_t, [C.c_char_p]),
    "BistableStepper_crossed": (I, [P(BistableStepper), P(D)]),
    "BistableStepper_fire": (I, [P(BistableStepper), D, D, D, P(D)]),
    # eecosim_interface.h (fmus/interface_model.py)
    "check_model": (I, [D, P(D), *MSG]),
    "substep_end": (D, [D, D, D]),
    "widen": (None, [P(D), D, D, D, D]),
    "InterfaceBistableStepper_init": (I, [P(BistableStepper), P(InterfaceBistableStepper), P(Params), D, *MSG]),
    "InterfaceBistableStepper_command": (None, [P(InterfaceBistableStepper), D, P(D), P(D)]),
    "InterfaceBistableStepper_deriv": (None, [P(BistableStepper), P(InterfaceBistableStepper), D, D, D, D, D, D, D,
                                              D, D, P(D)]),
    "InterfaceBistableStepper_deriv_b": (None, [P(BistableStepper), P(InterfaceBistableStepper), D, P(D), P(D),
                                                P(D)]),
    "InterfaceBistableStepper_rk4_b": (None, [P(BistableStepper), P(InterfaceBistableStepper), D, P(D), P(D), D,
                                              P(D)]),
    "InterfaceBistableStepper_striking": (I, [P(BistableStepper), P(D)]),
    "InterfaceBistableStepper_rk4": (None, [P(BistableStepper), P(InterfaceBistableStepper), D, P(D), P(D), D,
                                            P(D)]),
    "InterfaceBistableStepper_g_y": (None, [P(BistableStepper), P(D), I, P(D)]),
    "InterfaceBistableStepper_anchor": (None, [P(BistableStepper), D, D, D, D]),
    "InterfaceBistableStepper_advance": (I, [P(BistableStepper), P(InterfaceBistableStepper), D, D, D, D, D, P(D),
                                             *MSG]),
    "InterfaceRobotStepper_interface": (None, [P(RobotStepper), D, P(D)]),
    "InterfaceRobotStepper_interface_n": (None, [P(RobotStepper), P(D)]),
    "InterfaceRobotStepper_advance_response_n": (I, [P(RobotStepper), D, D, P(D), D, I, D, *MSG]),
    "InterfaceBistableStepper_advance_n": (I, [P(BistableStepper), P(InterfaceBistableStepper), D, D, D, D, D,
                                               P(D), P(D), *MSG]),
    "BistableIfmFmu_do_step_n": (I, [P(BistableIfmFmu), D, D, D, D, D, P(D), P(D), *MSG]),
    "RobotIfmFmu_do_step_n": (I, [P(RobotIfmFmu), D, D, D, I, D, D, D, D, P(D), *MSG]),
    "fastest_rate": (D, [I, P(D)]),
    "InterfaceRobotStepper_advance_response": (I, [P(RobotStepper), D, D, D, D, D, I, D, *MSG]),
    "BistableIfmFmu_initialize": (I, [P(BistableIfmFmu), P(Params), D, D, D, D, D, *MSG]),
    "BistableIfmFmu_do_step": (I, [P(BistableIfmFmu), D, D, D, D, D, P(D), *MSG]),
    "RobotIfmFmu_initialize": (I, [P(RobotIfmFmu), P(Params), D, I, D, D, D, D, *MSG]),
    "RobotIfmFmu_do_step": (I, [P(RobotIfmFmu), D, D, D, I, D, D, D, D, *MSG]),
    "RobotIfmFmu_write": (None, [P(RobotIfmFmu), D]),
    "eecosim_interface_sizeof": (C.c_size_t, [C.c_char_p]),
    # eecosim_arm.h (models/arm_joints.py, fmus/arm_stepping.py, fmus/robot_arm.py)
    "arm_cholesky": (I, [I, P(D), P(D)]),
    "arm_solve": (None, [I, P(D), P(D), P(D)]),
    "arm_inverse": (None, [I, P(D), P(D)]),
    "arm_tool_inertia": (None, [I, P(D), P(D), D, P(D)]),
    "arm_effective_mass": (D, [I, P(D), P(D)]),
    "arm_along": (D, [I, P(D), P(D)]),
    "arm_frequency_scale": (D, [I, P(D), P(D)]),
    "arm_state_matrix": (None, [I, P(D), P(D), P(D), D, P(D)]),
    "arm_equilibrium": (None, [I, P(D), P(D), P(D), D, D, P(D)]),
    "arm_propagate": (None, [I, P(D), P(D), P(D), D, D, D, D, D, P(D), P(D)]),
    "arm_dot": (D, [I, P(D), P(D)]),
    "arm_acceleration": (D, [I, P(D), P(D), P(D), P(D), P(D), P(D), P(D), D, D, D]),
    "arm_check": (I, [I, P(D), P(D), P(D), P(D), P(D), D, *MSG]),
    "ArmStepper_init": (I, [P(ArmStepper), I, P(D), P(D), P(D), P(D), P(D), D, P(MotionLaw), D, I, D, D, D, *MSG]),
    "ArmStepper_advance": (I, [P(ArmStepper), D, D, D, I, D, *MSG]),
    "ArmStepper_acceleration": (D, [P(ArmStepper), D, P(Command)]),
    "RobotArmFmu_initialize": (I, [P(RobotArmFmu), P(Params), I, P(D), P(D), P(D), P(D), P(D), D, I, D, D, D, D,
                                   *MSG]),
    "RobotArmFmu_do_step": (I, [P(RobotArmFmu), D, D, D, I, D, *MSG]),
    "RobotArmFmu_do_step_until": (I, [P(RobotArmFmu), D, D, D, I, D, D, P(D), I, P(D), *MSG]),
    "ArmStepper_advance_until": (I, [P(ArmStepper), D, D, D, I, D, I, P(D), *MSG]),
    "ArmStepper_interface": (None, [P(ArmStepper), D, P(D)]),
    "ArmStepper_interface_n": (None, [P(ArmStepper), P(D)]),
    "ArmStepper_advance_response_n": (I, [P(ArmStepper), D, D, P(D), D, I, D, *MSG]),
    "arm_pivot": (I, [I, P(D)]),
    "arm_to_flange": (None, [I, P(D), I, P(D), P(D)]),
    "arm_from_flange": (None, [I, P(D), I, P(D), P(D)]),
    "arm_flange_rate": (None, [I, P(D), P(D), I, P(D), P(D)]),
    "arm_interface_model": (None, [I, P(D), P(D), P(D), P(D), P(D), I, P(D), P(D), P(D)]),
    "interface_command": (None, [P(MotionLaw), D, P(D)]),
    "RobotArmFmu_write": (None, [P(RobotArmFmu), D]),
    "eecosim_arm_sizeof": (C.c_size_t, [C.c_char_p]),
    "RigidStepper_crossed": (I, [P(RigidStepper), P(D)]),
    "RigidStepper_fire": (I, [P(RigidStepper), D, P(D), D, D]),
    "InterfaceRigidStepper_init": (I, [P(RigidStepper), P(InterfaceRigidStepper), P(Params), D, *MSG]),
    "InterfaceRigidStepper_contact": (D, [P(RigidStepper), D, D, D, D]),
    "InterfaceRigidStepper_deriv": (D, [P(RigidStepper), P(InterfaceRigidStepper), D, P(D), I, P(D)]),
    "InterfaceRigidStepper_rk4": (None, [P(RigidStepper), P(InterfaceRigidStepper), D, P(D), I, P(D), D, P(D)]),
    "InterfaceRigidStepper_g_y": (None, [P(RigidStepper), P(D), I, D, P(D)]),
    "InterfaceRigidStepper_bound_y": (D, [P(RigidStepper), P(InterfaceRigidStepper), P(D), I, P(D), D, D]),
    "InterfaceRigidStepper_advance_n": (I, [P(RigidStepper), P(InterfaceRigidStepper), D, D, D, D, D, P(D), P(D),
                                            *MSG]),
    "RigidIfmFmu_initialize": (I, [P(RigidIfmFmu), P(Params), D, D, D, D, D, *MSG]),
    "RigidIfmFmu_do_step_n": (I, [P(RigidIfmFmu), D, D, D, D, D, P(D), P(D), *MSG]),
    "RigidIfmFmu_do_step_until": (I, [P(RigidIfmFmu), D, D, D, D, D, P(D), P(D), I, P(D), *MSG]),
    "BistableIfmFmu_do_step_until": (I, [P(BistableIfmFmu), D, D, D, D, D, P(D), P(D), I, P(D), *MSG]),
}
OPTIONAL = {"BistableFmu_do_step_until": (I, [P(BistableFmu), D, D, D, D, D, I, P(D), *MSG]),
            "RigidFmu_do_step_until": (I, [P(RigidFmu), D, D, D, D, D, I, P(D), *MSG]),
            "RobotFmu_do_step_until": (I, [P(RobotFmu), D, D, D, I, D, I, P(D), *MSG])}


def load(path: Path | str | None = None) -> C.CDLL:
    """The library at ``path`` (default: built by :func:`eecosim.fmus.native.compile.build_physics_library`), with
    signatures declared and struct sizes checked."""
    if path is None:
        from eecosim.fmus.native.compile import build_physics_library
        path = build_physics_library()
    lib = C.CDLL(str(path))
    for name, (res, args) in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = res, args
    for name, (res, args) in OPTIONAL.items():
        if hasattr(lib, name):
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = res, args
    for s in STRUCTS:
        n = lib.eecosim_sizeof(s.__name__.encode())
        if n != C.sizeof(s):
            raise RuntimeError(f"struct {s.__name__}: the library has {n} bytes, the ctypes mirror "
                               f"{C.sizeof(s)}: update fmus/native/physics_ctypes.py")
    for s in INTERFACE_STRUCTS:
        n = lib.eecosim_interface_sizeof(s.__name__.encode())
        if n != C.sizeof(s):
            raise RuntimeError(f"struct {s.__name__}: the library has {n} bytes, the ctypes mirror "
                               f"{C.sizeof(s)}: update fmus/native/physics_ctypes.py")
    for s in ARM_STRUCTS:
        n = lib.eecosim_arm_sizeof(s.__name__.encode())
        if n != C.sizeof(s):
            raise RuntimeError(f"struct {s.__name__}: the library has {n} bytes, the ctypes mirror "
                               f"{C.sizeof(s)}: update fmus/native/physics_ctypes.py")
    return lib


def doubles(values) -> C.Array:
    """A C array of doubles with ``values``."""
    values = [float(x) for x in values]
    return (D * max(1, len(values)))(*values)


def params_from(p) -> Params:
    """A C ``Params`` from a :class:`eecosim.models.params.Params`."""
    return Params(**{f.name: float(getattr(p, f.name)) for f in dataclasses.fields(p)})


def msg_buffer(n: int = 512):
    return C.create_string_buffer(n), n
