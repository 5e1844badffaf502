"""The n-joint arm at the contact pose (models/arm_joints.py, fmus/arm_stepping.py): the numbers physics gives.

* one joint with Table 3's m_r, k_r, c_r is eq 11: the Robot's stepper to rounding;
* a short impact on a resting arm changes the TCP's speed by -impulse / m_u (free joints: the controller's
  finite forces give no impulse in the limit), with a tool m_t by -impulse / (m_u + m_t) (R0);
* a force held at standstill deflects the TCP by F / k_u (the joint springs in series along u, R3);
* the FMU's m_u, k_u, c_u of an arm written from its URDF are models/arm.py's reduction (pinocchio).
"""

from __future__ import annotations

import random

import pytest

from eecosim.fmus.arm_stepping import ArmStepper
from eecosim.fmus.stepping import RobotStepper
from eecosim.models.arm_joints import ARM_N_MAX
from eecosim.models.controller import MotionLaw

N = ARM_N_MAX


def random_arm(seed: int, n: int = 7):
    """M = B B^T + diag (row length ARM_N_MAX), joint gains, J_u, s = J_u^T / |J_u|^2."""
    rnd = random.Random(seed)
    B = [[rnd.uniform(-0.8, 0.8) for _ in range(n)] for _ in range(n)]
    M = [0.0] * (N * N)
    for i in range(n):
        for j in range(i, n):
            M[i * N + j] = M[j * N + i] = sum(B[i][k] * B[j][k] for k in range(n)) + (0.2 if i == j else 0.0)
    K = [rnd.uniform(50.0, 600.0) for _ in range(n)] + [0.0] * (N - n)
    D = [rnd.uniform(5.0, 50.0) for _ in range(n)] + [0.0] * (N - n)
    Ju = [rnd.uniform(-0.8, 0.8) for _ in range(n)] + [0.0] * (N - n)
    g = sum(x * x for x in Ju)
    return M, K, D, Ju, [x / g for x in Ju]


def stepper(arm, n=7, m_t=0.0, law=None):
    return ArmStepper(n, *arm, m_t, law or MotionLaw(1.0, 0.05, 2.0), 0.016, "worst_case", 0.016, 0.0, 1e-4)


def test_one_joint_is_eq_11():
    M, K, D, Ju, s = ([0.0] * (N * N),) + tuple([0.0] * N for _ in range(4))
    M[0], K[0], D[0], Ju[0], s[0] = 8.4, 2.3e5, 71.0, 1.0, 1.0
    a = stepper((M, K, D, Ju, s), n=1)
    r = RobotStepper(8.4, 2.3e5, 71.0, MotionLaw(1.0, 0.05, 2.0), 0.016, "worst_case", 0.016, 0.0, 1e-4)
    for k in range(400):
        F = 30.0 if 100 <= k < 130 else 0.0
        for m in (a, r):
            m.advance(k * 1e-3, 1e-3, F, k >= 110, -1.0)
        assert abs(a.x_r - r.x_r) <= 1e-14 and abs(a.v_r - r.v_r) <= 1e-12
    assert a.t_react == r.t_react and a.law.t_stop == r.law.t_stop < 0.4


@pytest.mark.parametrize("m_t", [0.0, 0.75])
def test_short_impact_feels_the_effective_mass(m_t):
    arm = random_arm(3)
    free = stepper(arm)
    a = stepper(arm, m_t=m_t)
    assert a.m_u == pytest.approx(free.m_u + m_t, rel=1e-12)      # (R0): Sherman-Morrison
    p = 0.01                                                      # N s, over 1 us
    a.advance(0.0, 1e-6, p / 1e-6, False, -1.0)
    # the command's and the controller's contributions over 1 us are ~1e-6 of it
    assert a.v_r == pytest.approx(-p / (free.m_u + m_t), rel=1e-4)


def test_held_force_deflects_by_the_stiffness_along_u():
    arm = random_arm(5)
    a = stepper(arm, law=MotionLaw(1.0, 0.05, 2.0))
    F = 20.0
    a.advance(0.0, 0.01, 0.0, True, 0.0)          # sensor at once: brake at DT, standstill at 0.016 + 0.008 s
    for k in range(1, 1000):                       # 40 s: every joint mode decayed below 1e-12 m
        a.advance(0.01 + (k - 1) * 0.04, 0.04, F, True, 0.0)
    x_c = a.law.command(40.0).x_c
    assert a.x_r == pytest.approx(x_c - F / a.k_u, abs=1e-12) and abs(a.v_r) < 1e-12


def test_the_fmu_of_a_urdf_arm_is_its_reduction():
    """Panda, the issue's pose, along x, with libfranka's gains and 0.1 kg m^2 of armature: the RobotArm's m_u,
    k_u, c_u are models/arm.py's (pinocchio) to 1e-12, m_u 3.8 kg without armature as the issue states."""
    pytest.importorskip("pinocchio")
    from eecosim.models import arm as marm
    from eecosim.safety.robot import arm_parameters

    panda = marm.load_arm("panda")
    q = (0, -0.3, 0, -2.2, 0, 2.0, 0.8)
    assert marm.reduce(panda, q, (1, 0, 0)).m_u_free == pytest.approx(3.8, abs=0.05)
    red = marm.reduce(panda, q, (1, 0, 0), preset_gains=True, armature=0.1)
    par = arm_parameters(red.joint_model())
    M = [par[f"M_{i}_{j}"] for i in range(N) for j in range(N)]
    vec = [[par[f"{s}_{i}"] for i in range(N)] for s in ("K", "D", "J_u", "s")]
    a = ArmStepper(par["n"], M, *vec, 0.0, MotionLaw(1.0, 0.05, 2.0), 0.016, "worst_case", 0.016, 0.0, 1e-4)
    assert a.m_u == pytest.approx(red.m_u_free, rel=1e-12)
    assert a.k_u == pytest.approx(red.k_u, rel=1e-12) and a.c_u == pytest.approx(red.c_u, rel=1e-12)
    assert sum(j * s for j, s in zip(vec[2], vec[3])) == pytest.approx(1.0, abs=1e-12)
