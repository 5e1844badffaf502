"""models/arm.py: the effective mass and the controller of a real arm along an approach direction.

The formulas first on arms whose answer mechanics gives (numpy only); then, with the ``robots`` extra (pinocchio
and example-robot-data), the Panda and UR5 of example-robot-data against pinocchio's own Delassus matrix (the
inverse operational-space inertia, computed by its constrained-dynamics algorithm) and the issue's numbers.
"""

import math

import numpy as np
import pytest

from eecosim.models import arm
from eecosim.models.arm import ArmError

PANDA_Q = [0, -0.3, 0, -2.2, 0, 2.0, 0.8]
UR5_Q = [0, -1.57, 1.57, -1.57, -1.57, 0]


def test_a_slide_hit_at_an_angle_feels_twice_its_mass():
    """One prismatic joint of mass m along x, hit along (1, 1, 0)/sqrt 2: the impulse's x part sqrt(1/2) p moves the
    mass, whose speed along u is then p / (2 m): m_u = 2 m. Along x, m."""
    M, J = np.array([[3.0]]), np.array([[1.0], [0.0], [0.0]])
    assert arm.effective_mass(M, J, [1, 0, 0]) == pytest.approx(3.0, rel=1e-12)
    assert arm.effective_mass(M, J, [1, 1, 0]) == pytest.approx(6.0, rel=1e-12)


def test_joint_springs_in_series_and_a_free_joint():
    """Two slides in series along x (J = [1 1]) with springs k1, k2: k_u = k1 k2 / (k1 + k2); a joint with no
    damping on the path leaves it free (c_u = 0); a Cartesian impedance is seen as u^T K u."""
    J = np.array([[1.0, 1.0], [0.0, 0.0], [0.0, 0.0]])
    assert arm.along(np.array([2e3, 6e3]), J, [1, 0, 0]) == pytest.approx(1.5e3, rel=1e-12)
    assert arm.along(np.array([50.0, 0.0]), J, [1, 0, 0]) == 0.0
    assert arm._cartesian([100.0, 400.0, 0.0], arm.unit_vector([1, 1, 0]), "k", "N/m", 0.0) == pytest.approx(250.0)


def test_a_free_rod_hit_at_its_end_feels_a_quarter_of_its_mass():
    """(A2) a uniform rod of mass m and length L (I = m L^2 / 12 about its centre), hit at an end across its axis:
    1/m_u = 1/m + (L/2)^2 / I = 4/m; along its axis m_u = m."""
    m, L = 2.0, 0.6
    I_c = np.diag([m * L ** 2 / 12, m * L ** 2 / 12, 1e-6])
    c, p = np.zeros(3), np.array([0.0, 0.0, L / 2])
    assert arm.locked_effective_mass(m, c, I_c, p, [1, 0, 0]) == pytest.approx(m / 4, rel=1e-12)
    assert arm.locked_effective_mass(m, c, I_c, p, [0, 0, 1]) == pytest.approx(m, rel=1e-12)


def test_reflected_inertia_and_bad_directions():
    assert arm.reflected_inertia([100.0], [3e-5]).tolist() == pytest.approx([0.3])
    for bad in ([0, 0, 0], [1, 0], [1, math.nan, 0]):
        with pytest.raises(ArmError, match="direction"):
            arm.unit_vector(bad)


# -- real arms (the robots extra) -----------------------------------------------------------------------------------

def _delassus_mass(a, q, tcp, u, armature=None):
    """1 / (u^T G u) with G pinocchio's Delassus matrix of a 3D contact at the frame (the arm's other joints locked
    by removing them from the model), rotated to world axes."""
    pin = pytest.importorskip("pinocchio")
    model = a.model
    lock = [j for j in range(1, model.njoints) if model.names[j] not in a.joints]
    red = pin.buildReducedModel(model, lock, q) if lock else model.copy()
    if armature is not None:
        red.armature = np.full(red.nv, armature)
    qr = np.concatenate([q[model.joints[model.getJointId(n)].idx_q:][:model.joints[model.getJointId(n)].nq]
                         for n in a.joints])
    fr = red.frames[red.getFrameId(tcp)]
    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, red, fr.parentJoint, fr.placement,
                                  pin.ReferenceFrame.LOCAL)
    data = red.createData()
    G = pin.computeDelassusMatrix(red, data, qr, [cm], [cm.createData()], 0.0)
    pin.framesForwardKinematics(red, data, qr)
    R = data.oMf[red.getFrameId(tcp)].rotation
    u = arm.unit_vector(u)
    return 1.0 / float(u @ (R @ G @ R.T) @ u)


@pytest.fixture(scope="module")
def panda():
    pytest.importorskip("pinocchio")
    return arm.load_arm("panda")


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("pinocchio")
    return arm.load_arm("ur5")


@pytest.mark.parametrize("which,pose,tcp,u,expected", [
    ("panda", PANDA_Q, "panda_hand", [1, 0, 0], 3.8), ("panda", PANDA_Q, "panda_hand", [0, 0, -1], 3.8),
    ("ur5", UR5_Q, "tool0", [1, 0, 0], 7.7), ("ur5", UR5_Q, "tool0", [0, 0, -1], 3.4)])
def test_effective_mass_is_pinocchios_operational_space_inertia(which, pose, tcp, u, expected, request):
    a = request.getfixturevalue(which)
    r = arm.reduce(a, pose, u, tcp)
    q = arm.configuration(a, pose)
    assert r.m_u_free == pytest.approx(_delassus_mass(a, q, tcp, u), rel=1e-9)
    assert r.m_u_free == pytest.approx(expected, abs=0.06)    # the numbers, given to 0.1 kg
    assert r.params()["m_r"] == r.m_u_free and r.inertia == "free"


def test_armature_adds_to_the_joint_inertia_as_in_pinocchio(panda):
    r = arm.reduce(panda, PANDA_Q, [1, 0, 0], armature=0.1)
    q = arm.configuration(panda, PANDA_Q)
    assert r.m_u_free == pytest.approx(_delassus_mass(panda, q, "panda_hand", [1, 0, 0], armature=0.1), rel=1e-9)
    assert r.m_u_free > arm.reduce(panda, PANDA_Q, [1, 0, 0]).m_u_free


def test_locked_joints_are_the_composite_rigid_body_of_the_moving_links(ur5):
    """(A2) from the links' own inertias, placed by forward kinematics and summed, against the composite inertia
    pinocchio's CRBA gives (data.oYcrb)."""
    pin = pytest.importorskip("pinocchio")
    model = ur5.model
    q = arm.configuration(ur5, UR5_Q)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    Y = pin.Inertia.Zero()
    for j in range(1, model.njoints):
        Y += data.oMi[j].act(model.inertias[j])
    p = data.oMf[model.getFrameId("tool0")].translation
    for u in ([1, 0, 0], [0, 0, -1]):
        r = arm.reduce(ur5, UR5_Q, u, inertia="locked")
        assert r.m_r == r.m_u_locked
        assert r.m_u_locked == pytest.approx(arm.locked_effective_mass(Y.mass, Y.lever, Y.inertia, p, u), rel=1e-9)
        assert r.m_u_locked <= Y.mass and r.m_moving == pytest.approx(Y.mass)


def test_joint_gains_seen_at_the_tcp(panda):
    """The libfranka example's joint impedance: the TCP displacement under a force f u is J_u K^-1 J_u^T f."""
    K, D, _ = arm.ARMS["panda"].gains
    r = arm.reduce(panda, PANDA_Q, [1, 0, 0], stiffness=K, damping=D)
    assert r.k_u == pytest.approx(1.0 / float(r.J_u @ np.diag(1 / np.array(K)) @ r.J_u), rel=1e-12)
    assert r.k_u > 0 and r.c_u > 0
    assert arm.reduce(panda, PANDA_Q, [1, 0, 0], preset_gains=True).k_u == r.k_u
    table3 = arm.reduce(panda, PANDA_Q, [1, 0, 0])
    assert (table3.k_u, table3.c_u) == (2.3e5, 71.0) and "Table 3" in table3.gains_source


def test_bad_input_is_refused_naming_it(panda, ur5, tmp_path):
    with pytest.raises(ArmError, match="no frame 'panda_hnd'.*closest: panda_hand"):
        arm.reduce(panda, PANDA_Q, [1, 0, 0], "panda_hnd")
    with pytest.raises(ArmError, match="6 value.*7 joints"):
        arm.reduce(panda, PANDA_Q[:6], [1, 0, 0])
    with pytest.raises(ArmError, match=r"panda_joint4 = 0.5 is outside its limits \[-3.0718, -0.0698\]"):
        arm.reduce(panda, [0, -0.3, 0, 0.5, 0, 2.0, 0.8], [1, 0, 0])
    with pytest.raises(ArmError, match="--stiffness has 3 values"):
        arm.reduce(panda, PANDA_Q, [1, 0, 0], stiffness=[1, 2, 3])
    # the UR5 stretched straight up: the tool cannot move along the arm (z)
    with pytest.raises(ArmError, match="singular along u"):
        arm.reduce(ur5, [0, -math.pi / 2, 0, -math.pi / 2, 0, 0], [0, 0, 1])
    with pytest.raises(ArmError, match="neither an arm of example-robot-data.*closest: panda"):
        arm.load_arm("pandas")
    urdf = tmp_path / "massless.urdf"
    urdf.write_text("""<robot name="r"><link name="base"/><link name="l1"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
      <limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>""")
    with pytest.raises(ArmError, match="joint j1 moves no mass.*massless.urdf"):
        arm.reduce(arm.load_arm(str(urdf)), [0.0], [1, 0, 0], "l1")


def test_elastic_drives_reduce_to_the_two_mass_robot(ur5):
    """(A7) UR5 with rotors (0.4 kg m^2 per joint) behind elastic gears: the flange side is the links alone (the
    free-joint m_u without armature), links and rotors together (the rigid limit) the m_u with armature (A3),
    and the drive and the transmission in series hold the TCP as the joint springs K and K_g in series do."""
    q, u = UR5_Q, [1, 0, 0]
    r = arm.reduce(ur5, q, u, stiffness=2e4, damping=20.0, armature=0.4, gear_stiffness=3e4, gear_damping=25.0)
    P = r.params()
    assert P["m_r"] - P["m_m"] == pytest.approx(arm.reduce(ur5, q, u).m_u_free, rel=1e-12)
    assert P["m_r"] == pytest.approx(arm.reduce(ur5, q, u, armature=0.4).m_u_free, rel=1e-12)
    assert 1 / P["k_r"] + 1 / P["k_g"] == pytest.approx(float(np.sum(r.J_u ** 2)) * (1 / 2e4 + 1 / 3e4), rel=1e-12)
    assert P["c_g"] == pytest.approx(25.0 / float(np.sum(r.J_u ** 2)), rel=1e-12)
    assert r.as_dict()["m_f"] == pytest.approx(P["m_r"] - P["m_m"], rel=1e-15)
    with pytest.raises(ArmError, match="rotors' inertia"):
        arm.reduce(ur5, q, u, gear_stiffness=3e4)
    with pytest.raises(ArmError, match="needs --gear-stiffness"):
        arm.reduce(ur5, q, u, armature=0.4, gear_damping=25.0)
    with pytest.raises(ArmError, match="no gear stiffness"):
        arm.reduce(ur5, q, u, armature=0.4, gear_stiffness=[3e4, 0, 0, 3e4, 3e4, 3e4])
    with pytest.raises(ArmError, match="locked does not apply"):
        arm.reduce(ur5, q, u, inertia="locked", armature=0.4, gear_stiffness=3e4)
