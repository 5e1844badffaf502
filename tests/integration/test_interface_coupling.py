"""Issue 18: the scenario files' interface-model coupling against the monolithic reference at a 12 ms macro
step (the robot controller's cycle), as a user gets it, and no loss at 1 ms.

Targets: peak contact force and peak robot force within 1 % and the right working mode at 12 ms (the coupling
recommended before was +1561 % on fig5's peak robot force there); within 0.12 % at 1 ms. What physics gives:
the robot is linear, so the end-effector integrating the flange with its interface model inside the step
reproduces the coupled dynamics to the end-effector's own integration error (``benchmarks/interface_coupling.py``:
within 0.04 % from 1 to 16 ms)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from eecosim.fmus import interface_model as IM
from eecosim.engine.run import apply_overrides
from eecosim.paper.collision import run_collision
from eecosim.paper.systems import find_system, scenario_system
from eecosim.models.scenarios import scenario


# what RobotIfm and the end-effector both declare (RobotIfm: the n-state model of up to 6 states)
CONTRACT = [*IM.ROBOT_OUTPUTS, *IM.EE_OUTPUTS, *IM.n_state_outputs(IM.ROBOT_IFM_N), *IM.n_state_response(IM.ROBOT_IFM_N)]


def _run(name: str, step: float):
    stop = round(math.ceil(round(scenario(name).stop_time, 6) / step - 1e-9) * step, 9)
    return run_collision(apply_overrides(find_system(name), step=step, stop_time=stop))


def _errors(m: dict, ref: dict) -> tuple[float, float]:
    return (abs(m["peak_contact_force"] / ref["peak_contact_force"] - 1),
            abs(m["peak_robot_force"] / ref["peak_robot_force"] - 1))


@pytest.mark.parametrize("name", ["fig5", "fig6", "fig12"])
def test_within_one_percent_at_a_12_ms_step(name, reference):
    *_, ref = reference(name)
    res = _run(name, 0.012)
    # every variable of the contract wired: the one-mass model and command (8), the response (3), the n-state
    # model (ifm_n, A 6x6, B 6x2, b, z: 61) and its response (dz: 6): RobotIfm's, though the end-effector takes up
    # to 14 states, so the master moves no more of them per step than before the contract grew
    assert res.meta["interface"][0]["used"] and len(res.meta["interface"][0]["variables"]) == len(CONTRACT) == 78
    m = res.metrics()
    dc, dr = _errors(m, ref)
    assert dc < 0.01 and dr < 0.01, (dc, dr)
    assert dc < 1e-3 and dr < 1e-3, (dc, dr)        # measured: within 0.03 %
    assert m["mode"] == ref["mode"]
    assert m["t_react"] == pytest.approx(ref["t_react"], abs=1e-5)


def test_no_loss_at_1_ms(reference):
    *_, ref = reference("fig6")          # the worst of the three at 1 ms before (-0.119 % peak robot force)
    dc, dr = _errors(_run("fig6", 0.001).metrics(), ref)
    assert dc < 0.0012 and dr < 0.0012, (dc, dr)


@pytest.mark.parametrize("step,tol", [(0.012, 0.01), (0.001, 0.0012)])
def test_the_rigid_end_effector_at_12_ms_and_1_ms(reference, step, tol):
    """Issue 23 item 5: fig4 (the rigid tool on the stiff Hertz contact) with the interface-model FMUs
    (builtin:RigidEndEffectorIfm, builtin:RobotIfm): within 1 % of the reference at 12 ms, where the averaged
    coupling's robot over-runs the contact for a whole step (its end-effector's force goes non-finite), and
    within 0.12 % at 1 ms (measured: -0.0004 % and -0.0001 % on both peaks)."""
    *_, ref = reference("fig4")
    res = run_collision(scenario_system("fig4", step=step, coupling="interface"))
    assert res.meta["interface"][0]["used"] and len(res.meta["interface"][0]["variables"]) == len(CONTRACT)
    m = res.metrics()
    dc, dr = _errors(m, ref)
    assert dc < tol and dr < tol, (dc, dr)
    assert m["n_onsets"] == ref["n_onsets"] == 1
    assert m["t_react"] == pytest.approx(ref["t_react"], abs=1e-5)


@pytest.mark.parametrize("name,region", [("fig5", "hand"), ("fig6", "chest")])
def test_a_transient_body_region_at_12_ms(name, region, reference):
    """Issue 23 item 5: the paper's end-effector against a transient body region of ISO/TS 15066 (the hand's
    0.6 kg on 75e3 N/m, the chest's 40 kg on 25e3 N/m, free to move) through the interface coupling at 12 ms:
    both peaks within 1 % of the reference, the working mode right (measured: within 0.01 % and 0.23 %)."""
    from eecosim.models.body_regions import obstacle_parameters, region as body_region

    over = obstacle_parameters(body_region(region), "transient")
    *_, ref = reference(name, **over)
    res = run_collision(scenario_system(name, step=0.012, coupling="interface", **over))
    assert res.meta["interface"][0]["used"]
    m = res.metrics()
    dc, dr = _errors(m, ref)
    assert dc < 0.01 and dr < 0.01, (dc, dr)
    assert m["mode"] == ref["mode"]


def test_eecosim_run_at_12_ms_as_a_user_gets_it(reference):
    *_, ref = reference("fig5")
    r = subprocess.run([sys.executable, "-m", "eecosim.cli", "run", "fig5", "--step", "0.012", "--stop", "1.452",
                        "--json"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    dc, dr = _errors(m, ref)
    assert dc < 0.01 and dr < 0.01 and m["mode"] == ref["mode"] == 1, (dc, dr)


def test_with_a_robot_that_declares_no_interface_model_it_falls_back_and_says_so(reference):
    """The plain Robot FMU in fig5's file: averaged coupling (fig5 at 5 ms: +47 % peak robot force, as before),
    and a note in meta.json."""
    system = apply_overrides(find_system("fig5"), step=0.005, stop_time=1.45)
    system.component("robot").fmu = scenario_system("fig5").component("robot").fmu
    res = run_collision(system)
    rec = res.meta["interface"][0]
    assert not rec["used"] and "robot (" in rec["note"] and "declares no ifm_* output" in rec["note"]
    assert rec["note"] in res.meta["notes"]
    *_, ref = reference("fig5")
    assert res.metrics()["peak_robot_force"] / ref["peak_robot_force"] - 1 == pytest.approx(0.469, abs=0.01)


@pytest.mark.parametrize("name", ["fig5", "fig6", "fig12"])
def test_a_robot_without_an_interface_model_gets_it_identified_within_one_percent_at_12_ms(name, reference):
    """The plain builtin Robot (exports no model, can get/set its state) with identify = "robot.x_r, robot.v_r":
    the master identifies its plant exactly and the command each step by rollback probing, and carries the
    response to the force inside each step that the robot, fed the step's average, misses (measured at 12 ms:
    fig5 -0.012 %, fig6 -0.027 %, fig12 -0.004 % at worst; +0.22 %, -0.15 %, +0.16 % without it)."""
    *_, ref = reference(name)
    system = apply_overrides(find_system(name), step=0.012,
                             stop_time=round(math.ceil(round(scenario(name).stop_time, 6) / 0.012 - 1e-9) * 0.012, 9))
    system.component("robot").fmu = scenario_system(name).component("robot").fmu
    for c in system.connections:
        if c.coupling == "interface":
            c.identify = "robot.x_r, robot.v_r"
    res = run_collision(system)
    rec = res.meta["interface"][0]
    assert rec["used"] and rec["identified"] and rec["variables"] == []
    assert (rec["plant"]["m"], rec["plant"]["k"], rec["plant"]["c"]) == pytest.approx((8.4, 2.3e5, 71.0), rel=1e-9)
    m = res.metrics()
    dc, dr = _errors(m, ref)
    assert dc < 0.01 and dr < 0.01 and m["mode"] == ref["mode"], (dc, dr)
    assert dc < 0.001 and dr < 0.001, (dc, dr)
    assert rec["fit"]["carried"]
