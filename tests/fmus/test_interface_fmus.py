"""The interface-model FMUs (fmus/interface_fmus.py) through FMI: the end-effector with the robot's model over
a contact onset rolls back bit for bit, and the robot ends its step with the forced response it is given."""

from __future__ import annotations

import pytest

H = 2e-3
V = 0.05
X_O = 0.0025
MODEL = {"ifm_m": 8.4, "ifm_k": 2.3e5, "ifm_c": 71.0, "ifm_a_c": 0.0, "ifm_t_next": -1.0, "ifm_a_next": 0.0}
OUT = ("F_robot", "F_robot_avg", "F_contact", "x_t", "v_t", "x", "delta", "ifm_dx", "ifm_dv", "ifm_valid")


def _run(s, k0, n):
    rows = []
    for k in range(k0, k0 + n):
        t = k * H
        for name, v in {**MODEL, "ifm_x_c": V * t, "ifm_v_c": V, "x_r": V * t, "v_r": V}.items():
            s.set(name, v)
        s.fmu.doStep(t, H)
        rows.append(tuple(s.get(*OUT)))
    return rows


def test_the_end_effector_with_the_model_rolls_back_bit_for_bit_across_the_contact(slave):
    s = slave("BistableEndEffectorIfm", start_values={"x_o": X_O})
    k0 = 24                                        # t = 0.048 s: just before the contact onset (0.05 s)
    _run(s, 0, k0)
    state = s.fmu.getFMUstate()
    first = _run(s, k0, 10)
    s.fmu.setFMUstate(state)
    assert _run(s, k0, 10) == first
    s.fmu.freeFMUstate(state)
    i = OUT.index("delta")
    assert first[0][i] < 0 < max(r[i] for r in first)             # the window holds the contact onset
    assert all(r[OUT.index("ifm_valid")] == 1.0 for r in first)
    assert any(r[OUT.index("ifm_dx")] < 0.0 for r in first)   # the contact pushes the flange back


def test_the_robot_adds_the_forced_response_only_when_it_is_valid(slave):
    a, b = slave("RobotIfm"), slave("RobotIfm")
    for s, valid in ((a, 1.0), (b, 0.0)):
        s.set("ifm_dx", 1e-4)
        s.set("ifm_dv", 2e-3)
        s.set("ifm_valid", valid)
        s.fmu.doStep(0.0, H)
    plain = slave("Robot")
    plain.fmu.doStep(0.0, H)
    x_b, v_b = b.get("x_r", "v_r")
    assert (x_b, v_b) == tuple(plain.get("x_r", "v_r"))         # not valid: the Robot's step, bit for bit
    x_a, v_a = a.get("x_r", "v_r")
    assert x_a - x_b == pytest.approx(1e-4, abs=1e-15) and v_a - v_b == pytest.approx(2e-3, abs=1e-15)
    assert a.get("ifm_m", "ifm_k", "ifm_c") == [8.4, 2.3e5, 71.0]
    assert a.get("ifm_a_c", "ifm_t_next", "ifm_a_next") == [1.0, 0.05, 0.0]   # accelerating until V_c / a_c


@pytest.mark.parametrize("region", [{"obstacle": 2, "k_o": 25e3, "m_o": 40.0}, {"obstacle": 1, "k_o": 75e3, "m_o": 0.6}],
                         ids=["chest-clamped", "hand-transient"])
def test_body_regions_with_the_interface_coupling(region, reference):
    """A clamped body region (the surface stays at x_o) and a transient one (the hand's 0.6 kg pushed away, the
    tool rebounding onto its forward end-stop: the peak robot force) run through the interface-model FMUs at 12 ms
    within 1 % of the reference on both peaks."""
    import json
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "eecosim.cli", "run", "fig5", "--step", "0.012", "--stop", "1.452", "--json"]
    sets = [a for k, v in region.items() for a in ("--set", f"ee.{k}={v}")]
    out = subprocess.run(cmd + sets, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    *_, ref = reference("fig5", **region)
    for key in ("peak_contact_force", "peak_robot_force"):
        assert got[key] == pytest.approx(ref[key], rel=0.01), key
    assert got["mode"] == ref["mode"]


BAD_INPUTS = [  # (FMU, inputs, the refusal's message)
    ("BistableEndEffectorIfm", {**MODEL, "ifm_t_next": 2.2e-313},
     "Variable ifm_t_next at t = 0.0 s: expected the command's next breakpoint, a time >= 0 s that is not "
     "subnormal, or -1 (none) but was 2.2e-313"),
    ("BistableEndEffectorIfm", {**MODEL, "ifm_m": -8.4},
     "Variable ifm_m at t = 0.0 s: expected a plant mass > 0 kg that is not subnormal (0: no interface model) but "
     "was -8.4"),
    ("BistableEndEffectorIfm", {**MODEL, "ifm_m": 5e-324},
     "Variable ifm_m at t = 0.0 s: expected a plant mass > 0 kg that is not subnormal (0: no interface model) but "
     "was 5e-324"),
    ("BistableEndEffectorIfm", {**MODEL, "ifm_c": -71.0},
     "Variable ifm_c at t = 0.0 s: expected a plant damping >= 0 N.s/m but was -71.0"),
    ("BistableEndEffectorIfm", {**MODEL, "ifm_m": 1e-300},
     "Variables ifm_k, ifm_m at t = 0.0 s: expected a natural frequency omega = sqrt(ifm_k / ifm_m) whose flange "
     "substep 0.2 / omega is at least 1e-07 s (omega <= 2e6 rad/s) but was sqrt(230000.0 / 1e-300) = "
     "4.7958315233127195e+152 rad/s"),
    ("RobotIfm", {"ifm_valid": 0.5, "ifm_dx": 1e-4},
     "Variable ifm_valid at t = 0.0 s: expected 1 (the end-effector's forced response ifm_dx, ifm_dv over the "
     "step) or 0 (none) but was 0.5"),
]


@pytest.mark.parametrize("name,inputs,message", BAD_INPUTS)
def test_an_interface_input_out_of_its_range_is_refused_naming_it(slave, name, inputs, message):
    """Issue 22: the interface inputs come from another FMU and are checked like any input: fmi2Error logged with
    the variable, its value and the time, the step refused (fmi2Discard, pythonfmu's status for a refused step)
    and the outputs unchanged."""
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Discard

    s = slave(name)
    outs = ("ifm_dx", "ifm_dv", "ifm_valid") if name == "BistableEndEffectorIfm" else ("x_r", "v_r", "ifm_x_c")
    before = s.get(*outs)
    for k, v in inputs.items():
        s.set(k, v)
    with pytest.raises(FMICallException) as info:
        s.fmu.doStep(0.0, H)
    assert info.value.status == fmi2Discard
    assert s.errors() == [message]
    assert s.get(*outs) == before
