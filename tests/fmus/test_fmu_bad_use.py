"""Bad use is refused with a logged fmi2Error message naming the variable ("expected X but was Y").

pythonfmu 0.7 maps a False return of do_step to fmi2Discard and every Python exception to fmi2Fatal; a Python
slave cannot return fmi2Error (see fmus/_base.py). So the message is logged with status fmi2Error, the call has no
effect and doStep reports fmi2Discard, which fmpy raises as FMICallException."""

from __future__ import annotations

import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard

FMI2_ERROR = 3


def refused_step(s, t, h):
    with pytest.raises(FMICallException) as info:
        s.fmu.doStep(t, h)
    assert info.value.status == fmi2Discard
    assert info.value.function == "fmi2DoStep"


def test_discontinuous_communication_point(slave):
    s = slave("BistableEndEffector")
    s.fmu.doStep(0.0, 1e-4)
    refused_step(s, 3e-4, 1e-4)
    assert any("Expected currentCommunicationPoint = 0.0001 but was 0.0003" in m for m in s.errors()), s.messages
    refused_step(s, 1e-4, 1e-4)                    # latched: the instance does not continue
    assert len(s.errors()) >= 2


@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan])
def test_step_size_must_be_positive(slave, h):
    s = slave("Robot")
    refused_step(s, 0.0, h)
    assert any(f"Expected communicationStepSize > 0 but was {h!r}" in m for m in s.errors()), s.messages


def test_step_past_stop_time(slave):
    s = slave("Robot", stop_time=1e-3)
    refused_step(s, 0.0, 2e-3)
    assert any("stopTime = 0.001" in m for m in s.errors())


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_names_the_variable(slave, value):
    s = slave("RigidEndEffector")
    s.fmu.setReal([s.vr["v_r"]], [value])          # setReal itself cannot report an error in pythonfmu 0.7 ...
    assert s.get("v_r") == [0.0]                   # ... the value is refused ...
    refused_step(s, 0.0, 1e-4)                     # ... and the next step reports it
    assert any(f"Variable v_r (value reference {s.vr['v_r']}): expected a finite value but was {value!r}" in m
               for m in s.errors()), s.messages


def test_parameter_set_after_initialisation_is_refused(slave):
    s = slave("BistableEndEffector")
    s.fmu.doStep(0.0, 1e-4)
    s.fmu.setReal([s.vr["k_c"]], [1e7])
    assert s.get("k_c") == [1e8]
    refused_step(s, 1e-4, 1e-4)
    assert any("Variable k_c" in m and "expected Instantiated or Initialization Mode but was Step Mode" in m
               for m in s.errors()), s.messages


def test_output_cannot_be_set(slave):
    s = slave("Robot")
    s.fmu.setReal([s.vr["x_r"]], [1.0])
    refused_step(s, 0.0, 1e-4)
    assert any("Variable x_r" in m and "is an output and cannot be set" in m for m in s.errors())


def test_invalid_parameter_value_is_refused_at_initialisation(slave):
    s = slave("BistableEndEffector", start_values={"e_c": 1.5})
    refused_step(s, 0.0, 1e-4)
    assert any("e_c" in m and "1.5" in m for m in s.errors()), s.messages


def test_invalid_controller_reading(slave):
    s = slave("Robot", start_values={"reading": 7})
    refused_step(s, 0.0, 1e-4)
    assert any("Variable reading: expected 0 (worst case) or 1 (sampled) but was 7" in m for m in s.errors())


def test_good_use_logs_no_error(slave):
    s = slave("Robot", stop_time=1e-2)
    for k in range(10):
        s.fmu.doStep(k * 1e-3, 1e-3)
    assert s.errors() == []


@pytest.mark.parametrize("name", ["BistableEndEffector", "RigidEndEffector"])
@pytest.mark.parametrize("values,message", [
    ({"obstacle": 3}, "parameter obstacle must be 0 (fixed wall, Hertz contact), 1 (body region, transient) or 2 "
                      "(body region, clamped), got 3.0"),
    ({"obstacle": 1, "k_o": -1.0}, "parameter k_o must be > 0 [N/m], got -1.0"),
    ({"obstacle": 2, "c_o": -5.0}, "parameter c_o must be >= 0 [N.s/m], got -5.0")])
def test_invalid_obstacle_parameters_are_refused_at_initialisation(slave, name, values, message):
    s = slave(name, start_values=values)
    refused_step(s, 0.0, 1e-4)
    assert any(message in m for m in s.errors()), s.messages


def test_nan_body_mass_is_refused(slave):
    s = slave("BistableEndEffector", start_values={"obstacle": 1, "m_o": math.nan})
    assert s.get("m_o") == [40.0]                  # the NaN is not taken ...
    refused_step(s, 0.0, 1e-4)                     # ... and the step reports it
    assert any("Variable m_o" in m and "expected a finite value but was nan" in m for m in s.errors()), s.messages


def test_a_list_taken_in_initialization_mode_is_checked_again_in_step_mode(slave):
    """The slave remembers each list of value references it was asked for (fmus/_base.py, fast get/set): a list
    with a parameter that Initialization Mode took is refused in Step Mode, and as before the values ahead of the
    refused one are taken (the input x_r) and those from it on are not."""
    s = slave("BistableEndEffector", in_initialization=lambda s: s.fmu.setReal([s.vr["x_r"], s.vr["k_c"]],
                                                                              [0.0, 2e8]))
    vrs = [s.vr["x_r"], s.vr["k_c"]]
    assert s.get("k_c") == [2e8]
    s.fmu.doStep(0.0, 1e-4)
    s.fmu.setReal(vrs, [1e-3, 3e8])
    assert s.get("x_r", "k_c") == [1e-3, 2e8]
    refused_step(s, 1e-4, 1e-4)
    assert any("Variable k_c" in m and "expected Instantiated or Initialization Mode but was Step Mode" in m
               for m in s.errors()), s.messages


def test_a_list_that_got_values_is_refused_when_one_of_them_is_not_finite(slave):
    """The same list of inputs set twice: finite values taken, then a NaN in the second place refused by name
    with the first value taken as before."""
    s = slave("RigidEndEffector")
    vrs = [s.vr["x_r"], s.vr["v_r"]]
    s.fmu.setReal(vrs, [1e-3, 0.5])
    assert s.get("x_r", "v_r") == [1e-3, 0.5]
    s.fmu.setReal(vrs, [2e-3, math.nan])
    assert s.get("x_r", "v_r") == [2e-3, 0.5]
    refused_step(s, 0.0, 1e-4)
    assert any(f"Variable v_r (value reference {s.vr['v_r']}): expected a finite value but was nan" in m
               for m in s.errors()), s.messages


def test_reals_asked_with_an_integer_among_them_are_an_error_naming_it(slave):
    """getReal of a list that a fast read took before, with an Integer variable added: an error naming the value
    reference, NaN for every value asked."""
    s = slave("BistableEndEffector")
    assert s.fmu.getReal([s.vr["x_t"], s.vr["F_robot"]]) == s.fmu.getReal([s.vr["x_t"], s.vr["F_robot"]])
    assert s.errors() == []
    values = s.fmu.getReal([s.vr["x_t"], s.vr["obstacle"]])
    assert all(math.isnan(v) for v in values)
    assert any(f"valueReference={s.vr['obstacle']} is not of type Real" in m for m in s.errors()), s.messages
