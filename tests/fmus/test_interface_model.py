"""fmus/interface_model.py: the end-effector integrating the flange with the robot's interface model, and the
robot ending its step with the end-effector's forced response (steppers, no FMI)."""

from __future__ import annotations

import pytest

from eecosim.fmus.interface_model import InterfaceBistableStepper, InterfaceRobotStepper
from eecosim.fmus.stepping import BISTABLE_H_MAX, BistableStepper, RobotStepper
from eecosim.models.controller import READINGS, MotionLaw
from eecosim.models.scenarios import scenario


def _robot(cls, p):
    return cls(p.m_r, p.k_r, p.c_r, MotionLaw(p.a_c, p.V_c, p.d_c), p.DT, READINGS[0], p.DT, 0.0, 1e-4)


def test_without_a_model_the_steppers_are_their_parents_bit_for_bit():
    p = scenario("fig6").params
    ee, ee0 = InterfaceBistableStepper(p, BISTABLE_H_MAX), BistableStepper(p, BISTABLE_H_MAX)
    r, r0 = _robot(InterfaceRobotStepper, p), _robot(RobotStepper, p)
    for e in (ee, ee0):
        e.start(0.0, 0.0, 0.0, 0.0)
    h = 4e-3
    for i in range(int(1.2 / h)):           # through the impact (1.05 s), the back end-stop and braking
        t = i * h
        ee.advance(t, h, r.x_r, r.v_r, r.acceleration(t), None)
        ee0.advance(t, h, r0.x_r, r0.v_r, r0.acceleration(t))
        r.advance(t, h, ee.F_robot_avg, ee.sensor, ee.t_sensor)
        r0.advance(t, h, ee0.F_robot_avg, ee0.sensor, ee0.t_sensor)
    assert ee0.t_backstop > 0 and r0.t_react > 0
    assert ee.state()[:len(ee0.state())] == ee0.state() and ee.valid == 0.0
    assert r.state() == r0.state()


def test_the_robot_ends_the_step_where_the_end_effector_put_the_flange():
    """Linear plant: its own propagation with F = 0 plus the forced response = the flange the end-effector
    integrated with the model (to RK4's error), over 12 ms steps through fig6's impact, back-stop and braking."""
    p = scenario("fig6").params
    ee, r = InterfaceBistableStepper(p, BISTABLE_H_MAX), _robot(InterfaceRobotStepper, p)
    ee.start(0.0, 0.0, 0.0, 0.0)
    h, worst, t = 0.012, 0.0, 0.0
    for i in range(int(1.2 / h)):
        t = i * h
        ee.advance(t, h, r.x_r, r.v_r, r.acceleration(t), r.interface(t))
        r.advance_response(t, h, ee.dx, ee.dv, ee.F_robot_avg, ee.sensor, ee.t_sensor)
        assert ee.valid == 1.0 and ee._t0 == pytest.approx(t + h, abs=1e-15)
        worst = max(worst, abs(r.x_r - ee._xr0), 1e-2 * abs(r.v_r - ee._vr))
    assert ee.t_backstop > 0 and r.t_react > 0     # the step held the impact, the back end-stop and braking
    assert worst < 1e-8        # m (and 1e-6 m/s), the flange having moved 0.3 m at up to 0.25 m/s


def _two_mass(p):
    return InterfaceRobotStepper(p.m_r, p.k_r, p.c_r, MotionLaw(p.a_c, p.V_c, p.d_c), p.DT, READINGS[0], p.DT, 0.0,
                                 1e-4, p.m_m, p.k_g, p.c_g)


def test_n_state_contract_two_mass_robot_ends_where_the_end_effector_put_it():
    """The two-mass robot's exact n-state model (interface_n): the robot's F = 0 propagation plus the forced
    response dz is the state the end-effector integrated (flange and motor side), 12 ms steps through fig6's
    impact, back end-stop and braking."""
    from eecosim.models.params import TWO_MASS
    p = scenario("fig6", **TWO_MASS).params
    ee, r = InterfaceBistableStepper(p, BISTABLE_H_MAX), _two_mass(p)
    assert r.interface(0.0)[0] == 0.0 and r.interface_n()[0] == 4     # no one-mass model: the n-state one
    ee.start(0.0, 0.0, 0.0, 0.0)
    h, worst = 0.012, 0.0
    for i in range(int(1.2 / h)):
        t = i * h
        ee.advance(t, h, r.x_r, r.v_r, r.acceleration(t), r.interface(t), r.interface_n())
        z_end = ee._y[2:6]
        r.advance_response_n(t, h, ee.dz, ee.F_robot_avg, ee.sensor, ee.t_sensor)
        assert ee.valid == 1.0
        worst = max(worst, abs(r.x_r - z_end[0]), abs(r.x_m - z_end[2]), 1e-2 * abs(r.v_r - z_end[1]))
    assert ee.t_backstop > 0 and r.t_react > 0
    assert worst < 1e-8


def test_n_state_contract_with_one_mass_is_the_one_mass_contract():
    """The one-mass robot written as a 2-state model (A = [[0, 1], [-k/m, -c/m]], B = [[0, 0], [k/m, c/m]],
    b = [0, -1/m]) gives the one-mass contract's run (fig12 at 12 ms) to RK4's error: the n-state path bounds its
    substeps by an upper estimate of the fastest mode (fastest_rate), so its substeps are shorter."""
    p = scenario("fig12").params
    runs = []
    for n_state in (False, True):
        ee, r = InterfaceBistableStepper(p, BISTABLE_H_MAX), _robot(InterfaceRobotStepper, p)
        ee.start(0.0, 0.0, 0.0, 0.0)
        h, peak = 0.012, 0.0
        m, k, c = r.m, r.k_r, r.c_r
        for i in range(int(1.3 / h)):
            t = i * h
            lin = (2, [[0.0, 1.0], [-k / m, -c / m]], [[0.0, 0.0], [k / m, c / m]], [0.0, -1.0 / m],
                   [r.x_r, r.v_r]) if n_state else None
            ee.advance(t, h, r.x_r, r.v_r, r.acceleration(t), r.interface(t), lin)
            r.advance_response(t, h, ee.dx, ee.dv, ee.F_robot_avg, ee.sensor, ee.t_sensor)
            peak = max(peak, ee.ext[0])
        runs.append((peak, r.x_r, ee.t_sensor))
    assert runs[1][0] == pytest.approx(runs[0][0], rel=1e-9)
    assert runs[1][1] == pytest.approx(runs[0][1], abs=1e-8) and runs[1][2] == pytest.approx(runs[0][2], abs=1e-9)


@pytest.mark.parametrize("rigid", [False, True])
def test_n_state_contract_n_joint_arm_ends_where_the_end_effector_put_it(rigid):
    """The n-joint arm's exact model of 2n states (models/arm_joints.py (R7)-(R9); the Panda's 7 joints: 14
    states, the contract's maximum): the arm's F = 0 propagation plus the forced response T^-1 dz is the state
    the end-effector integrated, every joint coordinate, 12 ms steps through the contact, the sensor trip and
    braking (the rigid tool's Hertz contact as the tool m_t of (R0))."""
    from eecosim.fmus.arm_stepping import ArmStepper
    from eecosim.fmus.interface_model import InterfaceRigidStepper
    from tests import panda_arm as P

    p = scenario("fig4" if rigid else "fig5", **P.REDUCED).params
    r = ArmStepper(7, list(P.M), P.K, P.D, P.J_U, P.S, p.m_t if rigid else 0.0, MotionLaw(p.a_c, p.V_c, p.d_c),
                   p.DT, READINGS[0], p.DT, 0.0, 1e-4)
    ee = InterfaceRigidStepper(p, 1e-4) if rigid else InterfaceBistableStepper(p, BISTABLE_H_MAX)
    assert r.interface(0.0)[0] == 0.0 and r.interface_n()[0] == 14
    ee.start(0.0, 0.0, 0.0, 0.0)
    h, worst = 0.012, 0.0
    for i in range(int(1.2 / h)):
        t = i * h
        ee.advance(t, h, r.x_r, r.v_r, r.acceleration(t), r.interface(t), r.interface_n())
        z_end = ee._y[:14] if rigid else ee._y[2:16]
        r.advance_response_n(t, h, ee.dz, ee.F_robot_avg, ee.sensor, ee.t_sensor)
        assert ee.valid == 1.0
        z = r.interface_n()[4]
        worst = max([worst] + [abs(a - b) * (1e-2 if k % 2 else 1.0) for k, (a, b) in enumerate(zip(z, z_end))])
    assert r.t_react > 0 and ee.n_onsets >= 1
    assert worst < 1e-8        # m (and 1e-6 m/s): what the two-mass robot's test asks
