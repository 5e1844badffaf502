"""get-state -> step -> set-state -> step reproduces the outputs bit for bit (across a contact onset)."""

from __future__ import annotations

import math

import pytest

OUTPUTS = {
    "BistableEndEffector": ["F_robot", "F_robot_avg", "F_contact", "x_t", "v_t", "a_t", "x", "delta", "sensor",
                            "t_sensor"],
    "RigidEndEffector": ["F_robot", "F_robot_avg", "F_contact", "delta", "sensor", "t_sensor"],
    "Robot": ["x_r", "v_r", "x_c", "v_c", "braking", "t_detect", "t_react"],
}
H = 1e-4
V = 0.05
X_O = 0.0025


def drive(s, name, k):
    """Inputs of step k (t = k H): flange at constant V for the end-effectors; a sensor trip at 0.0495 s for the
    robot."""
    t = k * H
    if name == "Robot":
        tripped = t >= 0.0496
        s.fmu.setReal([s.vr["F_robot"], s.vr["t_sensor"]], [3.0 if tripped else 0.0, 0.0495 if tripped else -1.0])
        s.fmu.setBoolean([s.vr["sensor"]], [tripped])
    else:
        s.fmu.setReal([s.vr["x_r"], s.vr["v_r"]], [V * t, V])


def run(s, name, k0, n):
    rows = []
    for k in range(k0, k0 + n):
        drive(s, name, k)
        s.fmu.doStep(k * H, H)
        rows.append(tuple(s.get(*OUTPUTS[name])))
    return rows


def start_values(name):
    return {} if name == "Robot" else {"x_o": X_O}


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_rollback_reproduces_outputs_bit_for_bit(slave, name):
    s = slave(name, start_values=start_values(name))
    k0 = 490                                       # t = 0.049 s: just before the contact onset / the trip
    run(s, name, 0, k0)
    state = s.fmu.getFMUstate()
    first = run(s, name, k0, 30)
    s.fmu.setFMUstate(state)
    second = run(s, name, k0, 30)
    assert first == second                         # tuples of floats: exact equality
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.freeFMUstate(state)
    restored = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(restored)
    third = run(s, name, k0, 30)
    s.fmu.freeFMUstate(restored)
    assert third == first
    # the window really crosses the switch
    if name == "BistableEndEffector":
        assert first[0][OUTPUTS[name].index("delta")] < 0 < first[-1][OUTPUTS[name].index("delta")]
    elif name == "RigidEndEffector":
        assert first[0][OUTPUTS[name].index("sensor")] is False and first[-1][OUTPUTS[name].index("sensor")]
    else:
        i = OUTPUTS[name].index("braking")
        assert not first[0][i]
        # worst-case reaction DT = 16 ms after the trip: beyond the window; t_detect is already set
        assert first[-1][OUTPUTS[name].index("t_detect")] == 0.0495


def test_rollback_restores_hidden_state_not_only_variables(slave):
    """After a contact the captured hysteresis coefficient and latched sensor must come back with the state:
    rolling back to before the onset and stepping must give the same result as never having gone on."""
    a = slave("BistableEndEffector", start_values={"x_o": X_O})
    b = slave("BistableEndEffector", start_values={"x_o": X_O})
    name = "BistableEndEffector"
    run(a, name, 0, 490)
    run(b, name, 0, 490)
    state = a.fmu.getFMUstate()
    run(a, name, 490, 300)                         # through the contact and well beyond
    a.fmu.setFMUstate(state)
    assert run(a, name, 490, 60) == run(b, name, 490, 60)
    a.fmu.freeFMUstate(state)
    assert math.isfinite(a.get("F_contact")[0])


@pytest.mark.parametrize("name", ["BistableEndEffector", "RigidEndEffector"])
def test_rollback_restores_a_transient_body_region(slave, name):
    """The body region's mass (x_obstacle, v_obstacle) is FMU state: get -> step through the contact -> set ->
    step gives the same outputs, and serialization keeps it."""
    s = slave(name, start_values={"x_o": X_O, "obstacle": 1, "k_o": 75e3, "m_o": 0.6})
    outputs = OUTPUTS[name] + ["x_obstacle", "v_obstacle"]

    def go(k0, n):
        rows = []
        for k in range(k0, k0 + n):
            drive(s, name, k)
            s.fmu.doStep(k * H, H)
            rows.append(tuple(s.get(*outputs)))
        return rows

    go(0, 490)
    state = s.fmu.getFMUstate()
    first = go(490, 200)
    blob = s.fmu.serializeFMUstate(state)
    s.fmu.setFMUstate(state)
    assert go(490, 200) == first
    s.fmu.freeFMUstate(state)
    restored = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(restored)
    assert go(490, 200) == first
    s.fmu.freeFMUstate(restored)
    i, j = outputs.index("x_obstacle"), outputs.index("v_obstacle")
    assert first[0][i] == X_O and first[0][j] == 0.0
    assert first[-1][i] > X_O and first[-1][j] > 0.0          # the hand was hit and moves
