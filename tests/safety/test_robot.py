"""``eecosim robot`` and the ``--robot`` options of ``eecosim envelope`` / ``eecosim design``: a URDF arm's
reduction reaches the studies as Table 3's m_r, k_r, c_r (the robots extra: pinocchio, example-robot-data)."""

import json

import pytest

from eecosim.cli import main
from eecosim.models import arm
from eecosim.models.body_regions import annex_speed
from eecosim.safety import envelope as env
from eecosim.safety.robot import ARM_NAMES

UR5 = ["ur5", "--pose", "0,-1.57,1.57,-1.57,-1.57,0", "--direction", "1,0,0"]


def test_the_arm_names_of_the_command_line_are_the_presets():
    assert ARM_NAMES == tuple(arm.ARMS)


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("pinocchio")
    return arm.reduce(arm.load_arm("ur5"), [0, -1.57, 1.57, -1.57, -1.57, 0], [1, 0, 0])


def test_robot_prints_the_reduction_and_writes_its_system(ur5, tmp_path, capsys):
    from eecosim.engine.formats.toml import load_toml

    out = tmp_path / "ur5.toml"
    assert main(["robot", *UR5, "--stiffness", "2e3", "--damping", "20", "--write-system", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["m_r"] == pytest.approx(ur5.m_u_free, rel=1e-12) and d["inertia"] == "free"
    J_u = ur5.J_u
    assert d["k_r"] == pytest.approx(2e3 / float(J_u @ J_u), rel=1e-12)       # equal joint springs: k / |J_u|^2
    assert d["c_r"] == pytest.approx(20 / float(J_u @ J_u), rel=1e-12)
    robot = next(c for c in load_toml(out).components if c.name == "robot")
    assert {k: robot.parameters[k] for k in ("m_r", "k_r", "c_r")} == pytest.approx(
        {k: d[k] for k in ("m_r", "k_r", "c_r")}, rel=1e-12)
    assert robot.parameters["DT"] == 0.016                                     # the paper's controller otherwise


def test_robot_writes_the_n_joint_system(ur5, tmp_path):
    """--n-joint: builtin:RobotArm with the arm's joints; the FMU's stepper sees m_u, k_u, c_u of the reduction."""
    from eecosim.engine.formats.toml import load_toml
    from eecosim.fmus.arm_stepping import ArmStepper
    from eecosim.models.controller import MotionLaw

    out = tmp_path / "ur5.toml"
    assert main(["robot", *UR5, "--stiffness", "2e3", "--damping", "20", "--write-system", str(out),
                 "--n-joint"]) == 0
    system = load_toml(out)
    robot = next(c for c in system.components if c.name == "robot")
    par = robot.parameters
    assert robot.fmu == "builtin:RobotArm" and par["n"] == 6 and "m_r" not in par and par["DT"] == 0.016
    # RobotArm exports its exact interface model (12 joint states): the force coupling is the interface model's
    assert next(c for c in system.components if c.name == "ee").fmu == "builtin:BistableEndEffectorIfm"
    assert [c.coupling for c in system.connections if c.dst_var == "F_robot"] == ["interface"]
    M = [par[f"M_{i}_{j}"] for i in range(7) for j in range(7)]
    a = ArmStepper(par["n"], M, *([par[f"{s}_{i}"] for i in range(7)] for s in ("K", "D", "J_u", "s")), 0.0,
                   MotionLaw(1.0, 0.05, 2.0), 0.016, "worst_case", 0.016, 0.0, 1e-4)
    assert a.m_u == pytest.approx(ur5.m_u_free, rel=1e-12)
    assert a.k_u == pytest.approx(2e3 / float(ur5.J_u @ ur5.J_u), rel=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["robot", *UR5, "--write-system", "x.toml", "--n-joint"], "the n-joint robot needs joint impedance gains"),
    (["robot", *UR5, "--stiffness", "2e3", "--damping", "20", "--n-joint"], "--n-joint goes with --write-system"),
    (["robot", "ur5", "--pose", "0,0,0,0,0,0", "--direction", "1,0,0", "--tcp", "tool"],
     "no frame 'tool' in ur5_robot.urdf; closest: tool0"),
    (["robot", "ur5", "--direction", "1,0,0"], "needs --pose"),
    (["robot", "ur5", "--pose", "0,0,0,0,0,9", "--direction", "1,0,0"], "wrist_3_joint = 9 is outside its limits"),
    (["robot", "ur5", "--pose", "0,0,0,0,0,0", "--direction", "0,0,0"], "zero vector"),
    (["envelope", "--robot", *UR5, "--set", "m_r=3"], "--set m_r: given by --robot"),
    (["design", "--robot", *UR5, "--set", "k_r=1e4"], "--set k_r: given by --robot"),
    (["design", "--robot", "ur5", "--pose", "0,0,0,0,0,0"], "needs --pose q1,...,qn and --direction"),
])
def test_bad_robot_input_is_refused(argv, message, capsys, tmp_path):
    pytest.importorskip("pinocchio")
    assert main([*argv]) == 2
    assert message in capsys.readouterr().err


def test_envelope_studies_the_reduced_robot(ur5, monkeypatch, tmp_path):
    """The envelope's points carry the arm's m_r, k_r, c_r, and the rigid tool's Annex A.3 speed against the hand
    is that of m_R = m_u + m_t."""
    seen = []

    def stop(points, *a, **kw):
        seen.extend(points)
        raise KeyboardInterrupt

    monkeypatch.setattr(env, "run_envelope", stop)
    assert main(["envelope", "--robot", *UR5, "--end-effector", "rigid", "--obstacle", "hand",
                 "--out", str(tmp_path / "e")]) == 130
    (point,) = seen
    assert point["m_r"] == pytest.approx(ur5.m_u_free, rel=1e-5) and point["k_r"] == 2.3e5   # Table 3's servo
    monkeypatch.setattr(env, "collision", lambda params, *a, **kw: {"peak_contact_force": 1.0, "t_contact": 1.0})
    row = env.envelope_task(point, n_scan=2)
    assert row["v_annex"] == pytest.approx(annex_speed(280.0, 75e3, 0.6, point["m_r"] + 0.75), rel=1e-12)


def test_robot_writes_the_two_mass_system_of_elastic_drives(ur5, tmp_path, capsys):
    """--gear-stiffness (with the rotors' --armature): the system's robot is the two-mass robot, its m_m, k_g,
    c_g the reduction's (models/arm.py (A7)); with --n-joint it is refused (RobotArm's drives are rigid)."""
    from eecosim.engine.formats.toml import load_toml

    out = tmp_path / "ur5.toml"
    assert main(["robot", *UR5, "--stiffness", "2e4", "--damping", "20", "--armature", "0.4", "--gear-stiffness",
                 "3e4", "--gear-damping", "25", "--write-system", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    robot = next(c for c in load_toml(out).components if c.name == "robot")
    for k in ("m_r", "m_m", "k_g", "c_g"):
        assert robot.parameters[k] == pytest.approx(d[k], rel=1e-12)
    assert d["m_r"] - d["m_m"] == pytest.approx(ur5.m_u_free, rel=1e-12)
    assert main(["robot", *UR5, "--stiffness", "2e4", "--damping", "20", "--armature", "0.4", "--gear-stiffness",
                 "3e4", "--write-system", str(out), "--n-joint"]) == 2
    assert "drives are rigid" in capsys.readouterr().err


def test_the_collision_system_carries_the_two_mass_robot():
    """A study's --set k_g (or an arm's elastic drives) reaches the co-simulation's robot, not only the
    reference solver's parameters; k_g = 0 (one mass) writes no transmission."""
    from eecosim.paper.systems import scenario_system

    def robot(**kw):
        return next(c for c in scenario_system("fig4", **kw).components if c.name == "robot").parameters

    assert {k: robot(k_g=3.3e6, m_m=4.2, c_g=263.0)[k] for k in ("m_m", "k_g", "c_g")} == {
        "m_m": 4.2, "k_g": 3.3e6, "c_g": 263.0}
    assert "k_g" not in robot()
