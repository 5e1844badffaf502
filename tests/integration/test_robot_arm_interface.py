"""Issue 24: the n-joint RobotArm's exact interface model (its 2n joint states, models/arm_joints.py (R7)-(R9)) with
the interface coupling, on the Panda system ``eecosim robot panda ... --n-joint --write-system`` writes, as a user
gets it: at 1, 3 and 12 ms both peaks against the monolithic reference with the same linearised joints
(:func:`eecosim.models.arm_reference.simulate_arm` with ``linearised=True``: M, J_u, s frozen at the contact pose,
the RobotArm's R1 in the adaptive solver of models/reference.py, with the end-effector's physics).

What physics gives: the arm is linear, so the end-effector integrating its exact model inside the step reproduces
the coupled dynamics to the end-effector's own integration error, whatever the step -- the accuracy the one-mass
robot's interface coupling reaches (tests/integration/test_interface_coupling.py: within 0.1 %, measured 0.03 % at
12 ms). Measured here: bi-stable (fig5) +0.003 % peak contact force, -0.0002 % peak robot force at 12 and 3 ms,
-0.0002 % and -0.0006 % at 1 ms; rigid tool (fig4) +0.007 % at every step. The reference starts in steady cruise
0.1 s before the contact (arm_reference N5), the co-simulation from rest at t = 0: the rest of the start-up
transient is in these numbers too. The averaged coupling the n-joint system files had before: the rigid tool's
peak +9.2 % at 1 ms (+984 % at 12 ms)."""

from __future__ import annotations

import math

import pytest

PANDA = ["robot", "panda", "--pose", "0,-0.3,0,-2.2,0,2.0,0.8", "--direction", "1,0,0", "--preset-gains", "--n-joint"]
TOL = 3e-4      # 0.03 %: the one-mass robot's interface coupling at 12 ms


@pytest.fixture(scope="module")
def panda(tmp_path_factory):
    """end-effector -> (system file, reference metrics)."""
    pytest.importorskip("pinocchio")
    from eecosim.cli import main
    from eecosim.models import arm, arm_reference
    from eecosim.models.scenarios import scenario
    from eecosim.paper.metrics import compute_metrics

    out = {}
    robot = arm.load_arm("panda")
    red = arm.reduce(robot, (0, -0.3, 0, -2.2, 0, 2.0, 0.8), (1, 0, 0), preset_gains=True)
    for ee, name in (("bistable", "fig5"), ("rigid", "fig4")):
        path = tmp_path_factory.mktemp("panda") / f"panda_{ee}.toml"
        assert main([*PANDA, "--end-effector", ee, "--write-system", str(path)]) == 0
        sc = scenario(name, **red.params())
        res = arm_reference.simulate_arm(robot, arm_reference.spec_of(red), sc.configuration, sc.params, sc.t_hit,
                                         1.45, linearised=True)
        out[ee] = path, compute_metrics(res.to_pandas(), C2=sc.params.C2)
    return out


def _run(path, step, coupling=None):
    from eecosim.engine.formats import load_system
    from eecosim.engine.run import apply_overrides
    from eecosim.fmus.builtin import native_available
    from eecosim.paper.collision import run_collision

    system = load_system(path)
    if native_available() is None:    # the native FMUs (bit-identical to the pythonfmu ones, tests/native): seconds
        for c in system.components:   # less per run with the 14 states
            c.fmu += "_native_fmi2"
    if coupling:
        for c in system.connections:
            if c.dst_var == "F_robot":
                c.coupling = coupling
    return run_collision(apply_overrides(system, step=step, stop_time=round(math.ceil(1.45 / step - 1e-9) * step,
                                                                                  9)))


def _errors(m, ref):
    return (m["peak_contact_force"] / ref["peak_contact_force"] - 1,
            m["peak_robot_force"] / ref["peak_robot_force"] - 1)


@pytest.mark.parametrize("ee", ["bistable", "rigid"])
@pytest.mark.parametrize("step", [0.001, 0.003, 0.012])
def test_the_panda_with_the_interface_coupling_is_the_reference(panda, ee, step):
    path, ref = panda[ee]
    res = _run(path, step)
    rec = res.meta["interface"][0]
    # the whole n-state model wired: the command (8), the response (3), 14 states (253) and their response (14)
    assert rec["used"] and len(rec["variables"]) == 278, rec
    m = res.metrics()
    dc, dr = _errors(m, ref)
    assert abs(dc) < TOL and abs(dr) < TOL, (dc, dr)
    assert m["mode"] == ref["mode"] and m["n_onsets"] == ref["n_onsets"]
    assert m["t_react"] == pytest.approx(ref["t_react"], abs=1e-5)


def test_the_averaged_coupling_overshoots_the_rigid_contact(panda):
    """Why the n-joint system files carry the interface coupling: with the averaged one the rigid tool's Hertz
    contact peaks 9 % high at 1 ms already (the robot holds the step's average force while the contact stiffens)."""
    path, ref = panda["rigid"]
    dc, _ = _errors(_run(path, 0.001, "averaged").metrics(), ref)
    assert dc > 0.05, dc
