"""The native C physics and steppers (fmus/native/src/physics) against their Python twins, bit for bit.

* every physics function of models/ and helper of fmus/stepping.py, on random inputs in physical ranges
  (hypothesis): the C result has the same bits as the Python one (NaN only where both are NaN);
* the parameter checks: the same ParameterError message, word for word;
* whole co-simulations of the paper's scenarios (fig4, fig5, fig6, fig12, prototype) with a Gauss-Seidel loop at
  1 ms (end-effector first, robot fed F_robot_avg, sensor and t_sensor; end-effector fed x_r, v_r, a_r, as
  harness/systems/*.toml): the pythonfmu FMU classes of fmus/ (driven in-process) against the C FMU cores, every
  output and the whole hidden state (substep and event counters included) identical at every step;
* the FMU state as a plain struct: memcpy out, step, memcpy back, step again gives the same bytes.
"""

from __future__ import annotations

import ctypes as C
import dataclasses
import math
import struct
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

import eecosim.fmus
import eecosim.models
from eecosim.fmus import stepping as S
from eecosim.fmus.native import physics_ctypes as pc
from eecosim.models import contact, controller, end_effector, mechanism, params as mparams, robot as mrobot
from eecosim.models.integrate import locate
from eecosim.models.scenarios import SCENARIO_NAMES, commanded_position, scenario
from tests.volume import examples

ROOT = Path(__file__).resolve().parents[2]
# hypothesis examples per property at EECOSIM_TEST_VOLUME=1 (tests/volume.py; benchmarks/properties.py runs more)
EXAMPLES = settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def lib():
    from eecosim.fmus.native.compile import CompilerNotFound
    try:
        return pc.load()
    except CompilerNotFound as exc:   # pragma: no cover - CI has cc
        pytest.skip(str(exc))


def bits(x) -> bytes:
    return struct.pack("<d", float(x))


def same(c, py) -> bool:
    """Bit-identical doubles (any NaN equals any NaN), or equal ints / bools."""
    if isinstance(py, (bool, int)) and not isinstance(py, float):
        return int(c) == int(py)
    if math.isnan(py):
        return math.isnan(c)
    return bits(c) == bits(py)


def assert_same(c, py, what=""):
    assert same(c, py), f"{what}: C {c!r} != Python {py!r}"


def test_imports_resolve_to_this_worktree():
    """The Python twins are this checkout's (the package is pip-installed editable from another worktree)."""
    for mod in (eecosim.models, eecosim.fmus):
        assert Path(mod.__file__).resolve().is_relative_to(ROOT), mod.__file__


# ---------------------------------------------------------------------------------------------- strategies
def fl(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


pos_len = fl(-0.05, 0.05)
vel = fl(-1.0, 1.0)
delta_s = st.one_of(fl(-1e-3, 1e-3), fl(-1e-9, 1e-9), st.just(0.0))
stiff = st.one_of(fl(1e4, 1e9), st.sampled_from([1e8, 1e6, 2.25e6, 0.6e5]))
chi_s = st.one_of(st.just(0.0), fl(0.0, 1e10))
rest_s = fl(0.05, 1.0)


# ---------------------------------------------------------------------------------------------- repr
@EXAMPLES
@given(st.one_of(st.floats(), fl(-1e3, 1e3), fl(-1e-3, 1e-3), st.sampled_from(
    [0.0, -0.0, 1e16, 1e17, 1e-4, 1e-5, 123456789012345678.0, 2.0, 0.05, 5e-324, 1.7976931348623157e308])))
def test_repr_is_pythons(lib, x):
    buf = C.create_string_buffer(64)
    assert lib.eecosim_repr(x, buf, 64).decode() == repr(x)


# ---------------------------------------------------------------------------------------------- params
def c_params(lib, p):
    return pc.params_from(p)


def test_param_tables(lib):
    for i, name in enumerate(mparams.PARAMETER_NAMES):
        assert lib.params_name(i).decode() == name
        assert lib.params_index(name.encode()) == i
        assert lib.params_unit(name.encode()).decode() == mparams.unit(name)
        assert lib.params_description(name.encode()).decode() == mparams.description(name)
    assert lib.params_name(len(mparams.PARAMETER_NAMES)) is None and lib.params_index(b"nope") == -1
    for preset, c_fn in ((mparams.simulation_params, lib.simulation_params),
                         (mparams.prototype_params, lib.prototype_params)):
        cp = pc.Params()
        buf, n = pc.msg_buffer()
        assert c_fn(C.byref(cp), buf, n) == 0
        py = preset()
        for name in mparams.PARAMETER_NAMES:
            assert_same(getattr(cp, name), float(getattr(py, name)), name)
        assert_same(lib.params_C(C.byref(cp)), py.C, "C")


bad_value = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 1.0, 2.0, 0.5, 1.5, 1e-9]),
                      st.floats(-10.0, 10.0), st.floats(allow_nan=False))


@EXAMPLES
@given(st.sampled_from(["simulation", "prototype"]), st.lists(st.tuples(st.sampled_from(mparams.PARAMETER_NAMES),
                                                                        bad_value), min_size=1, max_size=3))
# the checks the random overrides reach least often (tests/README.md: C lines only the old volume reached)
@example("simulation", [("L0", 0.01)])
@example("prototype", [("s_sensor", 1.0)])
@example("simulation", [("N", 1.5)])
def test_params_validate_gives_the_python_message(lib, preset, overrides):
    py = dataclasses.replace(mparams.PRESETS[preset](), **dict(overrides))
    try:
        py.validate()
        expected = None
    except mparams.ParameterError as exc:
        expected = str(exc)
    buf, n = pc.msg_buffer()
    rc = lib.params_validate(C.byref(pc.params_from(py)), buf, n)
    assert (rc == 0) == (expected is None)
    if expected is not None:
        assert buf.value.decode() == expected


@EXAMPLES
@given(st.sampled_from(mparams.PARAMETER_NAMES + ("foo", "n", "")), bad_value)
def test_params_replace(lib, name, value):
    py = mparams.simulation_params()
    cp = pc.params_from(py)
    before = bytes(cp)
    buf, n = pc.msg_buffer()
    rc = lib.params_replace(C.byref(cp), name.encode(), value, buf, n)
    try:
        new = py.replace(**{name: value})
    except mparams.ParameterError as exc:
        assert rc == 1 and buf.value.decode() == str(exc)
        assert bytes(cp) == before
        return
    assert rc == 0
    for f in mparams.PARAMETER_NAMES:
        assert_same(getattr(cp, f), getattr(new, f), f)


# ---------------------------------------------------------------------------------------------- contact, mechanism
@EXAMPLES
@given(stiff, fl(0.01, 1.0), st.one_of(vel, st.just(0.0), fl(-1e-12, 1e-12)))
def test_hysteresis_coefficient(lib, k, e, v_in):
    assert_same(lib.hysteresis_coefficient(k, e, v_in), contact.hysteresis_coefficient(k, e, v_in))


@EXAMPLES
@given(delta_s, fl(-2.0, 2.0), stiff, chi_s)
def test_hertz_force(lib, delta, delta_dot, k, chi):
    assert_same(lib.hertz_force(delta, delta_dot, k, chi), contact.hertz_force(delta, delta_dot, k, chi))


@EXAMPLES
@given(pos_len, vel, fl(0.005, 0.03), stiff, chi_s, fl(0.0, 500.0))
def test_end_stops(lib, x, x_dot, C12, k, chi, c_fe):
    assert_same(lib.back_stop_force(x, x_dot, C12, k, chi), contact.back_stop_force(x, x_dot, C12, k, chi))
    assert_same(lib.forward_stop_force(x, x_dot, C12, k, c_fe), contact.forward_stop_force(x, x_dot, C12, k, c_fe))
    assert_same(lib.obstacle_penetration(x, x_dot), contact.obstacle_penetration(x, x_dot))


@EXAMPLES
@given(vel, vel, fl(-100.0, 100.0), st.one_of(st.just(0.0), fl(0.0, 0.5)), fl(1e-4, 1e-2))
def test_friction_force(lib, v_r, v_t, F_n, mu, v0):
    assert_same(lib.friction_force(v_r, v_t, F_n, mu, v0), contact.friction_force(v_r, v_t, F_n, mu, v0))


@EXAMPLES
@given(delta_s, fl(-2.0, 2.0), fl(1e2, 1e7), st.one_of(st.just(0.0), fl(0.0, 1e3)), fl(-1e3, 1e3), fl(0.05, 200.0))
def test_body_region_force(lib, delta, delta_dot, k_o, c_o, F, m_o):
    assert_same(lib.body_region_force(delta, delta_dot, k_o, c_o),
                contact.body_region_force(delta, delta_dot, k_o, c_o))
    assert_same(lib.body_region_acceleration(F, m_o), contact.body_region_acceleration(F, m_o))


@EXAMPLES
@given(delta_s, fl(1e2, 1e7), st.one_of(st.just(0.0), fl(0.0, 1e4)), fl(0.01, 100.0), fl(1e-5, 1e-3),
       st.one_of(vel, fl(-1e-6, 1e-6)), fl(1e-5, 1e-2))
def test_linear_bound(lib, delta, k, c, m, h_cap, delta_dot, h_rest):
    assert_same(lib.linear_bound(delta, k, c, m, h_cap, delta_dot, h_rest, 0.02),
                S._linear_bound(delta, k, c, m, h_cap, delta_dot, h_rest))


@EXAMPLES
@given(pos_len, st.sampled_from([1.0, 2.0, 3.0]), fl(10.0, 1000.0), fl(0.03, 0.08), fl(0.01, 0.06))
def test_mechanism(lib, x, N, k_b, L0, H):
    assert_same(lib.spring_length(x, H), mechanism.spring_length(x, H))
    assert_same(lib.bistable_force(x, N, k_b, L0, H), mechanism.bistable_force(x, N, k_b, L0, H))
    assert_same(lib.normal_force(x, N, k_b, L0, H), mechanism.normal_force(x, N, k_b, L0, H))


# ---------------------------------------------------------------------------------------------- end_effector
scenario_params = st.sampled_from(SCENARIO_NAMES).map(lambda n: scenario(n).params)


@st.composite
def varied_params(draw):
    """A scenario's parameters with some physical ones varied (valid sets only)."""
    p = draw(scenario_params)
    over = {}
    if draw(st.booleans()):
        over.update(k_b=draw(fl(50.0, 1000.0)), k_fe=draw(fl(1e5, 1e7)), C1=draw(fl(0.005, 0.03)))
    if draw(st.booleans()):
        over.update(mu=draw(st.one_of(st.just(0.0), fl(0.0, 0.3))), c_fe=draw(fl(0.0, 500.0)))
    if draw(st.booleans()):
        over.update(H=draw(fl(0.02, 0.04)), L0=draw(fl(0.045, 0.07)), N=float(draw(st.integers(1, 3))))
    if draw(st.booleans()):   # a body region (ISO/TS 15066 Annex A)
        over.update(obstacle=draw(st.sampled_from([1, 2])), k_o=draw(fl(1e3, 1e6)),
                    c_o=draw(st.one_of(st.just(0.0), fl(0.0, 200.0))), m_o=draw(fl(0.1, 100.0)))
    try:
        return p.replace(**over)
    except mparams.ParameterError:
        assume(False)


@EXAMPLES
@given(varied_params(), fl(-0.1, 0.3), vel, fl(-0.03, 0.03), vel, chi_s, chi_s, st.booleans(), fl(-1e-3, 1e-3), vel)
def test_bistable_forces(lib, p, x_r, v_r, dx, v_t, chi_c, chi_be, near_obstacle, ds, v_s):
    x_t = x_r + dx
    if near_obstacle:
        p = p.replace(x_o=x_t - dx * 1e-2)
    x_s = x_t - ds                  # a body region's surface near the tool
    cp = pc.params_from(p)
    f_c = lib.bistable_forces(C.byref(cp), x_r, v_r, x_t, v_t, chi_c, chi_be, x_s, v_s)
    f_py = end_effector.bistable_forces(p, x_r, v_r, x_t, v_t, chi_c, chi_be, x_s, v_s)
    for name in end_effector.BistableForces._fields:
        assert_same(getattr(f_c, name), getattr(f_py, name), name)
    assert_same(lib.slider_coordinate(x_r, x_t, p.C1), end_effector.slider_coordinate(x_r, x_t, p.C1))
    assert_same(lib.obstacle_chi(C.byref(cp), v_t), end_effector.obstacle_chi(p, v_t))
    assert_same(lib.back_stop_chi(C.byref(cp), v_t), end_effector.back_stop_chi(p, v_t))
    assert_same(lib.rigid_contact_force(C.byref(cp), x_t, v_t, chi_c, x_s, v_s),
                end_effector.rigid_contact_force(p, x_t, v_t, chi_c, x_s, v_s))
    assert_same(lib.obstacle_force(C.byref(cp), x_t, v_t, chi_c, x_s, v_s),
                end_effector.obstacle_force(p, x_t, v_t, chi_c, x_s, v_s))
    assert_same(lib.rigid_robot_mass(C.byref(cp)), end_effector.rigid_robot_mass(p))


@settings(max_examples=examples(40), deadline=None)
@given(varied_params())
def test_preload_slider_position(lib, p):
    assert_same(lib.preload_slider_position(C.byref(pc.params_from(p))), end_effector.preload_slider_position(p))


@EXAMPLES
@given(fl(-1.0, 1.0), vel, fl(-1.0, 1.0), vel, fl(-500.0, 500.0), fl(1.0, 20.0), fl(1e4, 1e6), fl(0.0, 1e5))
def test_robot_acceleration(lib, x_c, v_c, x_r, v_r, F, m, k_r, c_r):
    assert_same(lib.robot_acceleration(x_c, v_c, x_r, v_r, F, m, k_r, c_r),
                mrobot.robot_acceleration(x_c, v_c, x_r, v_r, F, m, k_r, c_r))


@EXAMPLES
@given(fl(-0.1, 0.1), vel, fl(-0.1, 0.1), vel, fl(-0.1, 0.1), vel, fl(-500.0, 500.0), fl(0.5, 10.0), fl(0.5, 10.0),
       fl(1e4, 1e6), fl(0.0, 1e3), fl(1e5, 1e8), fl(0.0, 1e3))
def test_two_mass_laws(lib, x_c, v_c, x_m, v_m, x_r, v_r, F, m_m, m_f, k_r, c_r, k_g, c_g):
    F_g = mrobot.transmission_force(x_m, v_m, x_r, v_r, k_g, c_g)
    assert_same(lib.transmission_force(x_m, v_m, x_r, v_r, k_g, c_g), F_g)
    assert_same(lib.motor_acceleration(x_c, v_c, x_m, v_m, F_g, m_m, k_r, c_r),
                mrobot.motor_acceleration(x_c, v_c, x_m, v_m, F_g, m_m, k_r, c_r))
    assert_same(lib.flange_acceleration(F_g, F, m_f), mrobot.flange_acceleration(F_g, F, m_f))
    assert_same(lib.two_mass_frequency(m_m, m_f, k_g), mrobot.two_mass_frequency(m_m, m_f, k_g))


@EXAMPLES
@given(st.integers(1, 6).flatmap(lambda n: st.lists(fl(-1e4, 1e4), min_size=n * n, max_size=n * n)),
       st.one_of(fl(1e-6, 0.1), st.just(0.0)))
def test_expm(lib, flat, h):
    """fmus/stepping.expm (scaling and squaring, Taylor) of random matrices up to 6 x 6, bit for bit."""
    n = int(round(math.sqrt(len(flat))))
    A = [flat[i * n:(i + 1) * n] for i in range(n)]
    out = (C.c_double * (n * n))()
    lib.expm(n, (C.c_double * (n * n))(*flat), h, out)
    py = S.expm(A, h)
    for i in range(n):
        for j in range(n):
            assert_same(out[i * n + j], py[i][j], f"expm[{i}][{j}]")


# ---------------------------------------------------------------------------------------------- controller
@EXAMPLES
@given(fl(0.1, 5.0), fl(0.01, 0.5), fl(0.1, 5.0), st.one_of(st.none(), fl(0.0, 2.0)), st.lists(fl(-0.1, 3.0),
                                                                                              max_size=8))
def test_motion_law(lib, a_c, V_c, d_c, t_brake, ts):
    py = controller.MotionLaw(a_c, V_c, d_c)
    law = pc.MotionLaw()
    lib.MotionLaw_init(C.byref(law), a_c, V_c, d_c)
    if t_brake is not None:
        py.brake(t_brake)
        lib.MotionLaw_brake(C.byref(law), t_brake)
        py.brake(t_brake + 1.0)      # only the first call counts
        lib.MotionLaw_brake(C.byref(law), t_brake + 1.0)
    for t in ts + [0.0, py.t_cruise, py.t_stop if py.t_stop != math.inf else 1.0]:
        c, cp = lib.MotionLaw_command(C.byref(law), t), py.command(t)
        for name in ("x_c", "v_c", "acc"):
            assert_same(getattr(c, name), getattr(cp, name), f"{name}({t})")
        f, fp = lib.MotionLaw_free(C.byref(law), t), py._free(t)
        assert_same(f.x_c, fp.x_c) and same(f.v_c, fp.v_c)
    out = (C.c_double * 4)()
    n = lib.MotionLaw_switch_times(C.byref(law), out)
    assert [out[i] for i in range(n)] == py.switch_times()
    assert [law.t_brake, law.xb, law.vb, law.t_stop] == list(py.state())


@EXAMPLES
@given(fl(0.0, 2.0), fl(0.0, 0.1), st.sampled_from([0, 1]), st.one_of(st.none(), fl(1e-3, 0.1), st.just(0.0)),
       fl(0.0, 0.05))
@example(1.0, 5e-324, 1, None, 0.0)      # a subnormal scan period: the scan count is infinite (OverflowError)
def test_controller_times(lib, t_trip, DT, reading, T_scan, phase):
    assume(reading == 1 or T_scan != 0.0)
    td, tr = C.c_double(), C.c_double()
    buf, n = pc.msg_buffer()
    Ts = None if T_scan is None else C.byref(C.c_double(T_scan))
    rc = lib.controller_times(t_trip, DT, reading, Ts, phase, C.byref(td), C.byref(tr), buf, n)
    try:
        py = controller.controller_times(t_trip, DT, controller.READINGS[reading], T_scan, phase)
    except (ValueError, OverflowError) as exc:
        assert rc == 1 and buf.value.decode() == str(exc)
        return
    assert rc == 0
    assert_same(td.value, py[0]) and same(tr.value, py[1])
    assert_same(tr.value, py[1])


def test_controller_times_refuses_an_unknown_reading(lib):
    buf, n = pc.msg_buffer()
    td, tr = C.c_double(), C.c_double()
    assert lib.controller_times(0.1, 0.016, 7, None, 0.0, C.byref(td), C.byref(tr), buf, n) == 1
    assert b"unknown controller reading" in buf.value


# ---------------------------------------------------------------------------------------------- scenarios
@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_scenarios(lib, name):
    sc = scenario(name)
    cp, th, ts, conf = pc.Params(), C.c_double(), C.c_double(), C.c_char_p()
    buf, n = pc.msg_buffer()
    assert lib.eecosim_scenario(name.encode(), C.byref(cp), C.byref(th), C.byref(ts), C.byref(conf), buf, n) == 0
    for f in mparams.PARAMETER_NAMES:
        assert_same(getattr(cp, f), float(getattr(sc.params, f)), f)
    assert_same(th.value, sc.t_hit) and same(ts.value, sc.stop_time)
    assert_same(ts.value, sc.stop_time)
    assert conf.value.decode() == sc.configuration
    for t in (0.0, 0.01, sc.t_hit, 2.0):
        assert_same(lib.commanded_position(C.byref(cp), t), commanded_position(sc.params, t))
    assert lib.eecosim_scenario(b"fig99", C.byref(cp), None, None, None, buf, n) == 1
    assert b"unknown scenario 'fig99'" in buf.value


# ---------------------------------------------------------------------------------------------- stepping helpers
@EXAMPLES
@given(st.one_of(fl(-1e-4, 1e-3), fl(0.0, 2e-7)), stiff, chi_s, fl(0.01, 10.0), fl(1e-6, 1e-3), fl(-2.0, 2.0),
       fl(1e-5, 1e-2), st.sampled_from([0.02, 0.1]))
def test_hertz_bound(lib, delta, k, chi, m, h_cap, delta_dot, h_rest, rel):
    assert_same(lib.hertz_bound(delta, k, chi, m, h_cap, delta_dot, h_rest, rel),
                S._hertz_bound(delta, k, chi, m, h_cap, delta_dot, h_rest, rel))


@EXAMPLES
@given(st.one_of(fl(-0.01, 0.05), st.just(0.0)), fl(-1.0, 1.0), st.one_of(st.just(0.0), fl(0.0, 1e4)))
def test_arrival(lib, d, w, a):
    try:
        py = S._arrival(d, w, a)
    except ZeroDivisionError:   # 2 a d underflows to 0 (a, d ~ 1e-160): Python raises, C divides by 0
        assert lib.arrival(d, w, a) == math.inf
        return
    assert_same(lib.arrival(d, w, a), py)


def test_check_h_max(lib):
    buf, n = pc.msg_buffer()
    for h in (0.0, -1e-3, math.inf, math.nan):
        assert lib.check_h_max(h, buf, n) == 1
        with pytest.raises(ValueError) as exc:
            S._check_h_max(h)
        assert buf.value.decode() == str(exc.value)
    assert lib.check_h_max(1e-3, buf, n) == 0


@EXAMPLES
@given(varied_params(), fl(0.0, 1.5), fl(-0.1, 0.3), vel, fl(-50.0, 50.0), chi_s, chi_s, fl(0.0, 1e-3),
       st.sampled_from(["forward", "back", "free"]), vel, st.booleans(), fl(-1e-4, 1e-4), vel)
def test_bistable_rhs(lib, p, t0, xr0, vr, ar, chi_c, chi_be, dt, where, V, in_contact, pen, W):
    t = t0 + dt
    tau = t - t0
    x_r = xr0 + tau * (vr + 0.5 * ar * tau)
    x = {"forward": p.C1 + 1e-5 + abs(pen), "back": -p.C2 - abs(pen) * 5, "free": 0.5 * (p.C1 - p.C2)}[where]
    X = x_r + x - p.C1
    if in_contact:
        p = p.replace(x_o=X - pen)
    S_ = X - pen if p.obstacle == 1 else p.x_o     # a transient body region's surface near the tool
    if p.obstacle != 1:
        W = 0.0
    r = pc.BistableRhs()
    cp = pc.params_from(p)
    lib.bistable_rhs_init(C.byref(r), C.byref(cp))
    lib.bistable_rhs_bind(C.byref(r), t0, xr0, vr, ar, chi_c, chi_be)
    out = [C.c_double() for _ in range(3)]
    lib.bistable_rhs(C.byref(r), t, X, V, S_, W, *[C.byref(o) for o in out])
    py = S.bistable_rhs(p)(t0, xr0, vr, ar, chi_c, chi_be)(t, X, V, S_, W)
    for o, v, name in zip(out, py, ("a_t", "F_robot", "F_contact")):
        assert_same(o.value, v, name)


@EXAMPLES
@given(st.sampled_from([0, 1, 2]), fl(1e3, 1e6), st.one_of(st.just(0.0), fl(0.0, 200.0)), fl(0.1, 100.0),
       fl(0.0, 1.0), fl(-0.05, 0.05), vel, fl(-20.0, 20.0), fl(0.0, 2e-3), fl(1e-7, 1e-3), fl(-1e-3, 1e-3), vel,
       fl(-1.0, 1.0), fl(0.0, 200.0))
def test_rigid_force_at_and_rk4(lib, obstacle, k_o, c_o, m_o, t0, x_r, v_r, a_r, dt, hs, gap, W, J, F0):
    """RigidStepper.force_at (the surface at S moving at W) and _rk4 (the transient body mass with the impulse)."""
    p = scenario("fig4").params.replace(obstacle=obstacle, k_o=k_o, c_o=c_o, m_o=m_o, x_o=x_r - gap)
    py = S.RigidStepper(p, 1e-5)
    py.start(t0, x_r, v_r, a_r)
    cs = pc.RigidStepper()
    buf, n = pc.msg_buffer()
    assert lib.RigidStepper_init(C.byref(cs), C.byref(pc.params_from(p)), 1e-5, buf, n) == 0
    lib.RigidStepper_start(C.byref(cs), t0, x_r, v_r, a_r)
    t, S_ = t0 + dt, x_r - gap * 0.5
    assert_same(lib.RigidStepper_force_at(C.byref(cs), t, S_, W), py.force_at(t, S_, W), "force_at")
    out = (C.c_double * 3)()
    lib.RigidStepper_rk4(C.byref(cs), t, hs, S_, W, J, F0, out)
    for o, v, name in zip(out, py._rk4(t, hs, S_, W, J, F0), ("x_s", "v_s", "impulse")):
        assert_same(o, v, name)


@EXAMPLES
@given(st.integers(1, 4).flatmap(lambda n: st.tuples(
    st.lists(st.sampled_from([-1, 1, 0]), min_size=n, max_size=n),
    st.lists(st.tuples(fl(-1.0, 1.0), fl(-3.0, 3.0), fl(-3.0, 3.0)), min_size=n, max_size=n))),
    fl(1e-6, 1.0), st.sampled_from([1e-12, 1e-9, 1e-3]))
def test_locate(lib, spec, width, tol):
    """Illinois regula falsi on switch functions g_j(tau) = sum c_k (tau/width)^k, from a side where none is
    crossed to one where one is: the same trial points, the same bracket end, the same state."""
    sides, coefs = spec
    n = len(sides)

    def gfun(tau):
        s = tau / width
        return [c0 + s * (c1 + s * c2) for c0, c1, c2 in coefs]

    def trial(tau):
        return (tau, tau * tau), gfun(tau)

    g_lo, g_hi = gfun(0.0), gfun(width)

    def crossed(g):
        return any(sd and ((v > 0.0) != (sd > 0)) for sd, v in zip(sides, g))

    # put the start on the uncrossed side of every active switch
    sides = [0 if sd == 0 else (1 if g > 0.0 else -1) for sd, g in zip(sides, g_lo)]
    assume(crossed(g_hi))
    py_tau, py_y = locate(trial, sides, g_lo, g_hi, (width, width * width), width, tol)
    calls = []

    @pc.TRIAL
    def c_trial(ctx, tau, y, g):
        calls.append(tau)
        (y[0], y[1]), gv = trial(tau)
        for j in range(n):
            g[j] = gv[j]

    D = C.c_double
    tau_out, y_out = D(), (D * 2)()
    rc = lib.locate(c_trial, None, n, (C.c_int * n)(*sides), (D * n)(*g_lo), (D * n)(*g_hi), 2,
                    (D * 2)(width, width * width), width, tol, C.byref(tau_out), y_out)
    assert rc == 0
    assert_same(tau_out.value, py_tau)
    assert_same(y_out[0], py_y[0]) and same(y_out[1], py_y[1])
    assert_same(y_out[1], py_y[1])


# ---------------------------------------------------------------------------------------------- whole co-simulations
def _py_state_bistable(m):
    return m.state()


def _c_state_bistable(s):
    out = [s.xr0, s.vr, s.t0, s.x_t, s.v_t, s.chi_c, s.chi_be, s.sensor, s.t_sensor, s.F_robot_avg, s.n_onsets,
           s.pushing, s.t_contact, s.t_backstop, s.ar] + list(s.ext) + [s.n_substeps, s.n_rhs, s.n_events]
    for j in range(4):
        out += [s.sides[j], s.active[j]]
    return out + [s.x_s, s.v_s]


def _c_state_rigid(s):
    out = [s.xr0, s.vr, s.t0, s.chi_c, s.sensor, s.t_sensor, s.F_robot_avg, s.F_contact_max, s.n_onsets,
           s.pushing, s.t_contact, s.ar, s.n_substeps, s.n_rhs, s.n_events]
    for j in range(2):
        out += [s.sides[j], s.active[j]]
    return out + [s.x_s, s.v_s]


def _c_state_robot(s):
    return [s.x_r, s.v_r, s.F, s.t_detect, s.t_react, s.law.t_brake, s.law.xb, s.law.vb, s.law.t_stop,
            s.n_substeps, s.n_rhs, s.n_events] + ([s.x_m, s.v_m] if s.two else [])


def packed_equal(c: list, py: list) -> bool:
    """Whether the two lists are the same doubles bit for bit, by one comparison of their packed bytes (False too
    where a value is no number)."""
    try:
        return struct.pack(f"<{len(c)}d", *c) == struct.pack(f"<{len(py)}d", *py)
    except (struct.error, TypeError):
        return False


def all_same(c: list, py: list) -> bool:
    """True if every pair is :func:`same` by :func:`packed_equal` (the ints among them compared as ints too);
    False means "compare them one by one" (a difference, NaNs of other payloads)."""
    return packed_equal(c, py) and all(int(a) == int(b) for a, b in zip(c, py) if isinstance(b, int))


def assert_named_same(obj, py, names, what: str) -> None:
    """The attributes ``names`` of the C ``obj`` and the Python ``py``: :func:`same` each (one bulk comparison
    first), the first that is not named in the failure."""
    cv, pv = [getattr(obj, n) for n in names], [getattr(py, n) for n in names]
    if all_same(cv, pv):
        return
    for name, a, b in zip(names, cv, pv):
        assert same(a, b), f"{what}{name}: C {a!r} != Python {b!r}"


def _assert_list_same(c, py, what):
    assert len(c) == len(py), what
    if all_same(c, py):
        return
    for i, (a, b) in enumerate(zip(c, py)):
        assert same(a, b), f"{what}[{i}]: C {a!r} != Python {b!r}"


class _Pair:
    """One co-simulation run twice: the pythonfmu FMU classes in-process and the C FMU cores."""

    def __init__(self, lib, name, reading=0, scan_phase=0.0, h_max=None, **overrides):
        from eecosim.fmus._base import OBSTACLE_PARAMETERS
        from eecosim.fmus.bistable_end_effector import BistableEndEffector, PARAMETERS as BP
        from eecosim.fmus.rigid_end_effector import RigidEndEffector, PARAMETERS as RP
        from eecosim.fmus.robot import Robot, PARAMETERS as ROBOT_P

        BP, RP = BP + OBSTACLE_PARAMETERS, RP + OBSTACLE_PARAMETERS
        self.lib = lib
        self.sc = sc = scenario(name, **overrides)
        p = sc.params
        self.rigid = sc.configuration == "rigid"
        ee_cls, ee_params, base = ((RigidEndEffector, RP, "fig4") if self.rigid else
                                   (BistableEndEffector, BP, "fig5"))
        self.py_ee, self.py_robot = ee_cls(instance_name="ee"), Robot(instance_name="robot")
        # C params: the FMU's default scenario with its parameters overridden (what the FMU's _initialize does)
        self.c_ee_p, self.c_robot_p = self._c_params(base, {k: getattr(p, k) for k in ee_params}), \
            self._c_params("fig5", {k: getattr(p, k) for k in ROBOT_P})
        for k in ee_params:
            setattr(self.py_ee, k, int(p.obstacle) if k == "obstacle" else float(getattr(p, k)))
        if h_max is not None:
            self.py_ee.h_max = h_max
        for k in ROBOT_P:
            setattr(self.py_robot, k, float(getattr(p, k)))
        self.py_robot.m_t = float(p.m_t) if self.rigid else 0.0
        self.py_robot.reading, self.py_robot.scan_phase = reading, scan_phase
        for s in (self.py_ee, self.py_robot):
            s.setup_experiment(0.0, None, None)
            s.enter_initialization_mode()
        self.py_robot.exit_initialization_mode()
        for k in ("x_r", "v_r", "a_r"):
            setattr(self.py_ee, k, getattr(self.py_robot, k))
        self.py_ee.exit_initialization_mode()
        assert self.py_ee._error is None and self.py_robot._error is None

        self.c_ee = pc.RigidFmu() if self.rigid else pc.BistableFmu()
        self.c_robot = pc.RobotFmu()
        buf, n = pc.msg_buffer()
        self.buf, self.n = buf, n
        rc = lib.RobotFmu_initialize(C.byref(self.c_robot), C.byref(self.c_robot_p), self.py_robot.m_t, reading,
                                     self.py_robot.T_scan, scan_phase, self.py_robot.h_max, 0.0, buf, n)
        assert rc == 0, buf.value
        init = lib.RigidFmu_initialize if self.rigid else lib.BistableFmu_initialize
        r = self.c_robot
        rc = init(C.byref(self.c_ee), C.byref(self.c_ee_p), self.py_ee.h_max, 0.0, r.x_r, r.v_r, r.a_r, buf, n)
        assert rc == 0, buf.value
        self.ee_outputs = pc.RIGID_OUTPUTS if self.rigid else pc.BISTABLE_OUTPUTS
        self.check(0.0)

    def _c_params(self, base, over):
        cp = pc.Params()
        buf, n = pc.msg_buffer()
        assert self.lib.eecosim_scenario(base.encode(), C.byref(cp), None, None, None, buf, n) == 0
        for k, v in over.items():
            setattr(cp, k, float(v))
        return cp

    def step(self, t, h):
        lib, buf, n = self.lib, self.buf, self.n
        py_ee, py_r, c_ee, c_r = self.py_ee, self.py_robot, self.c_ee, self.c_robot
        for k in ("x_r", "v_r", "a_r"):
            setattr(py_ee, k, getattr(py_r, k))
        assert py_ee.do_step(t, h)
        do = lib.RigidFmu_do_step if self.rigid else lib.BistableFmu_do_step
        assert do(C.byref(c_ee), t, h, c_r.x_r, c_r.v_r, c_r.a_r, buf, n) == 0, buf.value
        py_r.F_robot, py_r.sensor, py_r.t_sensor = py_ee.F_robot_avg, py_ee.sensor, py_ee.t_sensor
        assert py_r.do_step(t, h)
        assert lib.RobotFmu_do_step(C.byref(c_r), t, h, c_ee.F_robot_avg, c_ee.sensor, c_ee.t_sensor, buf, n) == 0
        self.check(t + h)

    def check(self, t):
        assert_named_same(self.c_ee, self.py_ee, self.ee_outputs, f"t = {t!r}: ee.")
        assert_named_same(self.c_robot, self.py_robot, pc.ROBOT_OUTPUTS, f"t = {t!r}: robot.")
        c_state = _c_state_rigid(self.c_ee.model) if self.rigid else _c_state_bistable(self.c_ee.model)
        _assert_list_same(c_state, self.py_ee._model.state(), f"t = {t!r}: ee hidden state")
        _assert_list_same(_c_state_robot(self.c_robot.model), self.py_robot._model.state(),
                          f"t = {t!r}: robot hidden state")


H = 1e-3


BODY_REGIONS = {"chest1": dict(obstacle=1, k_o=25e3, m_o=40.0, c_o=0.0),
                "hand1": dict(obstacle=1, k_o=75e3, m_o=0.6, c_o=20.0),
                "chest2": dict(obstacle=2, k_o=25e3, m_o=40.0, c_o=50.0),
                "hand2": dict(obstacle=2, k_o=75e3, m_o=0.6, c_o=0.0)}


@pytest.mark.parametrize("name,region", [(n, None) for n in SCENARIO_NAMES] + [
    ("fig5", "chest1"), ("fig5", "hand1"), ("fig6", "chest2"), ("fig5", "hand2"), ("fig4", "chest1"),
    ("fig4", "hand1"), ("fig4", "chest2"), ("fig4", "hand2")])
def test_cosimulation_bit_identical(physics_lib_or_skip, name, region):
    """The whole scenario, every step: all FMU outputs and the complete hidden state identical (the paper's wall,
    and body regions: transient (1) and clamped (2), chest and hand, with and without damping)."""
    pair = _Pair(physics_lib_or_skip, name, **(BODY_REGIONS[region] if region else {}))
    n_steps = int(round(pair.sc.stop_time / H))
    for k in range(n_steps):
        pair.step(k * H, H)
    m = pair.c_ee.model
    # the run went through the interesting parts (the free hand is pushed away before any sensor trips)
    assert pair.c_ee.n_onsets >= 1
    assert (pair.c_ee.sensor and pair.c_robot.braking) == (region != "hand1")
    assert m.n_events >= 2
    if region and region.endswith("1"):
        assert pair.c_ee.x_obstacle > pair.sc.params.x_o and m.body == 1    # the body region was pushed
    elif region:
        assert pair.c_ee.x_obstacle == pair.sc.params.x_o
    if not pair.rigid:
        assert pair.c_ee.t_contact > 0.0 and (m.chi_c > 0.0) == (region is None)


@pytest.mark.parametrize("name,reading,step", [("fig5", 0, H), ("fig6", 1, 0.012), ("fig4", 0, H)])
def test_cosimulation_two_mass_bit_identical(physics_lib_or_skip, name, reading, step):
    """The two-mass robot (params TWO_MASS): Robot's RobotStepper with k_g > 0 and the C RobotFmu, every output
    and the whole hidden state (motor side included), through the contact and braking."""
    from eecosim.models.params import TWO_MASS
    pair = _Pair(physics_lib_or_skip, name, reading, **TWO_MASS)
    assert pair.c_robot.model.two == 1 and pair.py_robot._model.two
    for k in range(int(round((pair.sc.t_hit + 0.15) / step))):
        pair.step(k * step, step)
    assert pair.c_ee.sensor and pair.c_robot.braking and pair.c_ee.n_onsets >= 1
    assert pair.c_robot.model.x_m != pair.c_robot.x_r


@pytest.mark.parametrize("name,reading,phase,h_max,step", [
    ("fig5", 1, 0.0037, None, H), ("fig6", 0, 0.0, 1e-4, H), ("fig4", 1, 0.0, 1e-4, H),
    ("fig12", 0, 0.0, None, 1e-4), ("prototype", 1, 0.01, None, 5e-3), ("fig5", 0, 0.0, None, 0.02),
    ("fig4", 0, 0.0, None, 0.02)])
def test_cosimulation_variants(physics_lib_or_skip, name, reading, phase, h_max, step):
    """The sampled controller reading, other h_max and communication steps (0.02 s: longer than the dead time,
    the robot learns of the trip late), through the contact."""
    pair = _Pair(physics_lib_or_skip, name, reading, phase, h_max)
    t_end = pair.sc.t_hit + 0.15
    n0 = int((pair.sc.t_hit - 0.05) / H) if step < H else 0     # fine steps: from shortly before the contact
    for k in range(n0):
        pair.step(k * H, H)
    t0 = n0 * H
    for k in range(int(round((t_end - t0) / step))):
        pair.step(t0 + k * step, step)
    assert pair.c_ee.sensor and pair.c_robot.braking


@pytest.fixture(scope="module")
def physics_lib_or_skip(lib):
    return lib


# ---------------------------------------------------------------------------------------------- state save/restore
def _snapshot(obj) -> bytes:
    return C.string_at(C.addressof(obj), C.sizeof(obj))


def _restore(obj, snap: bytes) -> None:
    C.memmove(C.addressof(obj), snap, len(snap))


@pytest.mark.parametrize("name", ["fig5", "fig4", "prototype"])
def test_state_round_trip_is_exact(lib, name):
    """memcpy of the FMU structs is a complete state: save, step, restore, step again: the same bytes."""
    pair = _Pair(lib, name)
    k0 = int(round((pair.sc.t_hit - 0.01) / H))
    for k in range(k0):
        pair.step(k * H, H)
    c_ee, c_r = pair.c_ee, pair.c_robot
    buf, n = pair.buf, pair.n
    do = lib.RigidFmu_do_step if pair.rigid else lib.BistableFmu_do_step
    s_ee, s_r = _snapshot(c_ee), _snapshot(c_r)

    def run():
        trace = []
        for k in range(k0, k0 + 60):      # through the contact onset
            t = k * H
            assert do(C.byref(c_ee), t, H, c_r.x_r, c_r.v_r, c_r.a_r, buf, n) == 0
            assert lib.RobotFmu_do_step(C.byref(c_r), t, H, c_ee.F_robot_avg, c_ee.sensor, c_ee.t_sensor,
                                        buf, n) == 0
            trace.append(_snapshot(c_ee) + _snapshot(c_r))
        return trace

    first = run()
    assert c_ee.n_onsets >= 1
    _restore(c_ee, s_ee)
    _restore(c_r, s_r)
    assert _snapshot(c_ee) == s_ee
    second = run()
    assert first == second
    # and a copy into another struct runs the same as the original
    other = type(c_ee)()
    _restore(other, first[-1][:C.sizeof(c_ee)])
    assert _snapshot(other) == _snapshot(c_ee)


# ---------------------------------------------------------------------------------------------- checked arguments
def test_bad_arguments_are_refused_with_a_message(lib):
    buf, n = pc.msg_buffer()
    p = pc.params_from(scenario("fig5").params)
    s = pc.BistableStepper()
    assert lib.BistableStepper_init(C.byref(s), C.byref(p), math.inf, buf, n) == 1
    assert buf.value.decode() == "h_max must be a finite time > 0 s, got inf"
    assert lib.BistableStepper_init(C.byref(s), C.byref(p), 1e-3, buf, n) == 0
    lib.BistableStepper_start(C.byref(s), 0.0, 0.0, 0.0, 0.0)
    before = _snapshot(s)
    for t, h, x_r in ((0.0, 0.0, 0.0), (0.0, -1e-3, 0.0), (0.0, math.nan, 0.0), (math.inf, 1e-3, 0.0),
                      (0.0, 1e-3, math.nan)):
        assert lib.BistableStepper_advance(C.byref(s), t, h, x_r, 0.0, 0.0, buf, n) == 1
        assert buf.value.startswith(b"BistableStepper_advance: expected")
        assert _snapshot(s) == before
    f = pc.BistableFmu()
    assert lib.BistableFmu_initialize(C.byref(f), C.byref(p), 0.0, 0.0, 0.0, 0.0, 0.0, buf, n) == 1
    assert buf.value.decode() == "Variable h_max: expected a substep bound > 0 s but was 0.0"
    bad = pc.params_from(scenario("fig5").params)
    bad.e_c = 1.5
    assert lib.BistableFmu_initialize(C.byref(f), C.byref(bad), 1e-3, 0.0, 0.0, 0.0, 0.0, buf, n) == 1
    assert buf.value.decode() == "parameter e_c (coefficient of restitution) must be in (0, 1], got 1.5"
    r = pc.RobotFmu()
    assert lib.RobotFmu_initialize(C.byref(r), C.byref(p), -1.0, 0, 0.016, 0.0, 1e-4, 0.0, buf, n) == 1
    assert buf.value.decode() == "Variable m_t: expected a tool mass >= 0 kg but was -1.0"
    assert lib.RobotFmu_initialize(C.byref(r), C.byref(p), 0.0, 2, 0.016, 0.0, 1e-4, 0.0, buf, n) == 1
    assert buf.value.decode() == "Variable reading: expected 0 (worst case) or 1 (sampled) but was 2"
    assert lib.RobotFmu_initialize(C.byref(r), C.byref(p), 0.0, 0, 0.016, 0.0, 1e-4, 0.5, buf, n) == 1
    assert buf.value.decode() == "startTime: expected 0 (the motion law starts at t = 0) but was 0.5"


def test_robot_warns_when_the_reaction_instant_has_passed(lib):
    """A communication step longer than the dead time: the note of the Python RobotStepper, as a warning."""
    buf, n = pc.msg_buffer()
    p = pc.params_from(scenario("fig5").params)
    r = pc.RobotFmu()
    assert lib.RobotFmu_initialize(C.byref(r), C.byref(p), 0.0, 0, 0.016, 0.0, 1e-4, 0.0, buf, n) == 0
    law = controller.MotionLaw(1.0, 0.05, 2.0)
    py = S.RobotStepper(8.4, 2.3e5, 71.0, law, 0.016, "worst_case", 0.016, 0.0, 1e-4)
    for k in range(5):
        t, h = k * 0.05, 0.05
        trip = k == 3
        assert lib.RobotFmu_do_step(C.byref(r), t, h, 0.0, trip, 0.01 if trip else -1.0, buf, n) == 0
        py.advance(t, h, 0.0, trip, 0.01 if trip else -1.0)
        note = py.notes.pop() if py.notes else ""
        assert r.warning.decode() == note
        assert bool(note) == trip
        assert same(r.x_r, py.x_r) and same(r.v_r, py.v_r)
        assert same(r.model.t_react, py.t_react) and same(r.model.t_detect, py.t_detect)
    assert r.t_react == 3 * 0.05


# ---------------------------------------------------------------------------------------------- early return
@pytest.mark.parametrize("name", ["fig5", "fig4", "prototype", "fig6"])
def test_do_step_until(lib, name):
    """*_do_step_until: without stop_at_events bit-identical to *_do_step; with it every step that contains a
    contact onset or the sensor trip ends there (t_reached = the located time, outputs written there), and the
    run, re-aligned on the 1 ms grid, ends close to the run without early returns."""
    pair = _Pair(lib, name)
    rigid = pair.rigid
    until = lib.RigidFmu_do_step_until if rigid else lib.BistableFmu_do_step_until
    do = lib.RigidFmu_do_step if rigid else lib.BistableFmu_do_step
    buf, n = pair.buf, pair.n
    a_ee, a_r = pair.c_ee, pair.c_robot                  # run A: do_step
    b_ee, b_r = type(a_ee)(), type(a_r)()                # run B: do_step_until(..., 0)
    c_ee, c_r = type(a_ee)(), type(a_r)()                # run C: do_step_until(..., 1)
    for dst, src in ((b_ee, a_ee), (b_r, a_r), (c_ee, a_ee), (c_r, a_r)):
        _restore(dst, _snapshot(src))
    tr = C.c_double()
    stop = pair.sc.t_hit + 0.3
    k_end = int(round(stop / H))
    for k in range(k_end):
        t = k * H
        assert do(C.byref(a_ee), t, H, a_r.x_r, a_r.v_r, a_r.a_r, buf, n) == 0
        assert lib.RobotFmu_do_step(C.byref(a_r), t, H, a_ee.F_robot_avg, a_ee.sensor, a_ee.t_sensor, buf, n) == 0
        assert until(C.byref(b_ee), t, H, b_r.x_r, b_r.v_r, b_r.a_r, 0, C.byref(tr), buf, n) == 0
        assert tr.value == t + H
        assert lib.RobotFmu_do_step(C.byref(b_r), t, H, b_ee.F_robot_avg, b_ee.sensor, b_ee.t_sensor, buf, n) == 0
        assert _snapshot(a_ee) == _snapshot(b_ee) and _snapshot(a_r) == _snapshot(b_r)
    stops = []
    t, k = 0.0, 1
    while k <= k_end:
        h = k * H - t
        onsets, tripped = c_ee.model.n_events, c_ee.sensor
        assert until(C.byref(c_ee), t, h, c_r.x_r, c_r.v_r, c_r.a_r, 1, C.byref(tr), buf, n) == 0, buf.value
        assert t < tr.value <= t + h
        assert lib.RobotFmu_do_step(C.byref(c_r), t, tr.value - t, c_ee.F_robot_avg, c_ee.sensor, c_ee.t_sensor,
                                    buf, n) == 0
        if tr.value < t + h:
            stops.append(tr.value)
            assert c_ee.model.n_events > onsets
            if c_ee.sensor and not tripped:
                assert c_ee.t_sensor == tr.value
            else:
                assert rigid or abs(c_ee.delta) < 1e-9      # at the obstacle surface
        else:
            k += 1
        t = tr.value
    assert stops and stops[0] == c_ee.t_contact
    assert c_ee.sensor and abs(c_ee.t_sensor - a_ee.t_sensor) < 1e-6
    assert c_ee.t_contact == pytest.approx(a_ee.t_contact, abs=1e-9)
    for name_ in ("F_robot", "F_contact") + (() if rigid else ("x_t", "v_t")):
        assert getattr(c_ee, name_) == pytest.approx(getattr(a_ee, name_), rel=1e-3, abs=1e-3), name_
    assert c_r.x_r == pytest.approx(a_r.x_r, abs=1e-6)


def _rigid_at_onset(lib):
    """A RigidFmu (fig4) stopped by RigidFmu_do_step_until at its contact onset: (fmu, t_e, x_o)."""
    buf, n = pc.msg_buffer()
    p = pc.Params()
    assert lib.eecosim_scenario(b"fig4", C.byref(p), None, None, None, buf, n) == 0
    f = pc.RigidFmu()
    x_o = p.x_o
    assert lib.RigidFmu_initialize(C.byref(f), C.byref(p), 1e-5, 0.0, x_o - 1e-6, 0.05, 0.0, buf, n) == 0
    tr = C.c_double()
    assert lib.RigidFmu_do_step_until(C.byref(f), 0.0, 1e-3, x_o - 1e-6, 0.05, 0.0, 1, C.byref(tr), buf, n) == 0
    assert tr.value < 1e-3 and tr.value == f.t_contact and f.n_onsets == 1 and f.model.resume_contact == 1
    return f, tr.value, x_o


def test_rigid_early_return_holds_the_contact(lib):
    """Finding 3 (API_REQUESTS.md): after an early return at a contact onset, a flange input a hair short of the
    obstacle (the robot's exact x_r(t_e) vs the end-effector's extrapolation) is not a separation: no falling
    edge, no second onset, no second early return -- also when the next step is too short to reach the obstacle
    (the hold goes on into the step after)."""
    until, buf, n, tr = lib.RigidFmu_do_step_until, *pc.msg_buffer(), C.c_double()
    f, t_e, x_o = _rigid_at_onset(lib)
    events = f.model.n_events
    h1 = 1e-13                                      # ends 3.5e-14 m short of the obstacle
    assert until(C.byref(f), t_e, h1, x_o - 4e-14, 0.05, 0.0, 1, C.byref(tr), buf, n) == 0
    assert tr.value == t_e + h1 and f.model.resume_contact == 1 and f.model.sides[0] == 1
    assert f.n_onsets == 1 and f.F_contact == 0.0 and f.model.n_events == events
    t1 = t_e + h1
    assert until(C.byref(f), t1, 1e-4, x_o - 3.5e-14, 0.05, 0.0, 1, C.byref(tr), buf, n) == 0   # no trip yet
    assert tr.value == t1 + 1e-4 and f.model.resume_contact == 0 and f.model.sides[0] == 1
    assert f.n_onsets == 1 and f.F_contact > 0.0 and f.model.n_events == events and f.t_contact == t_e


def test_rigid_early_return_hold_ends_when_the_flange_turns_back(lib):
    """The hold lasts while the flange approaches: turning back short of the obstacle ends the contact (a falling
    edge), and the next approach is a new onset with its own early return."""
    until, buf, n, tr = lib.RigidFmu_do_step_until, *pc.msg_buffer(), C.c_double()
    f, t_e, x_o = _rigid_at_onset(lib)
    events = f.model.n_events
    assert until(C.byref(f), t_e, 1e-3, x_o - 1e-9, 1e-4, -100.0, 1, C.byref(tr), buf, n) == 0
    assert tr.value == t_e + 1e-3 and f.model.sides[0] == -1 and f.model.resume_contact == 0
    assert f.n_onsets == 1 and f.F_contact == 0.0 and f.model.n_events == events + 1
    t = tr.value
    assert until(C.byref(f), t, 1e-3, x_o - 1e-6, 0.05, 0.0, 1, C.byref(tr), buf, n) == 0
    assert t < tr.value < t + 1e-3 and f.n_onsets == 2 and f.model.resume_contact == 1


def test_rigid_no_hold_without_stop_at_events(lib):
    """With stop_at_events = 0 the hold never starts (and a pending one is dropped): do_step's behaviour."""
    until, buf, n, tr = lib.RigidFmu_do_step_until, *pc.msg_buffer(), C.c_double()
    f, t_e, x_o = _rigid_at_onset(lib)
    assert until(C.byref(f), t_e, 1e-13, x_o - 4e-14, 0.05, 0.0, 0, C.byref(tr), buf, n) == 0
    assert f.model.sides[0] == -1 and f.model.resume_contact == 0


def test_robot_do_step_until_stops_at_the_breakpoints(lib):
    """RobotFmu_do_step_until: with stop_at_events = 0 RobotFmu_do_step byte for byte; with it a step ends at the
    first motion-law breakpoint inside (end of acceleration V_c / a_c = 0.05 s, t_react, standstill), and the
    stopped step continued to the step end (same force) is the whole step, bit for bit (the exact propagation has
    a piece boundary there anyway)."""
    buf, n = pc.msg_buffer()
    p = pc.params_from(scenario("fig5").params)
    tr = C.c_double()

    def fresh():
        r = pc.RobotFmu()
        assert lib.RobotFmu_initialize(C.byref(r), C.byref(p), 0.0, 0, 0.016, 0.0, 1e-4, 0.0, buf, n) == 0
        return r

    whole, split, zero = fresh(), fresh(), fresh()
    t, h, stops = 0.0, 0.003, []
    for k in range(150):          # 0 .. 0.45 s; the sensor trips at 0.3005 s (t_react 0.3165, standstill 0.3415)
        t = k * h
        trip = t >= 0.3
        F, t_s = 1.5 * math.sin(30 * t), (0.3005 if trip else -1.0)
        assert lib.RobotFmu_do_step(C.byref(whole), t, h, F, trip, t_s, buf, n) == 0
        assert lib.RobotFmu_do_step_until(C.byref(zero), t, h, F, trip, t_s, 0, C.byref(tr), buf, n) == 0
        assert tr.value == t + h and _snapshot(zero) == _snapshot(whole)
        tt = t
        while True:
            assert lib.RobotFmu_do_step_until(C.byref(split), tt, t + h - tt, F, trip, t_s, 1, C.byref(tr), buf,
                                              n) == 0
            if tr.value == t + h:
                break
            assert tt < tr.value < t + h
            stops.append(tr.value)
            tt = tr.value
        for name in ("x_r", "v_r", "x_c", "v_c", "a_r", "braking", "t_react", "t_standstill"):
            assert same(getattr(split, name), getattr(whole, name)), (t, name)
    assert stops == [0.05, 0.3005 + 0.016, 0.3005 + 0.016 + 0.05 / 2.0]
    assert stops[1] == whole.t_react and stops[2] == whole.t_standstill


# ---------------------------------------------------------------------------------------------- random drives
def _c_bistable(lib, p, h_max):
    s = pc.BistableStepper()
    buf, n = pc.msg_buffer()
    assert lib.BistableStepper_init(C.byref(s), C.byref(pc.params_from(p)), h_max, buf, n) == 0, buf.value
    return s


def _assert_outputs_same(lib, c, py, t):
    """BistableStepper.outputs(t) of the C and the Python stepper, field by field."""
    f_c, f_py = lib.BistableStepper_outputs(C.byref(c), t), py.outputs(t)
    for name in end_effector.BistableForces._fields:
        assert_same(getattr(f_c, name), getattr(f_py, name), name)


_h_s = st.sampled_from([1e-3, 5e-4, 2e-3, 1e-4])
_wild = st.lists(st.tuples(_h_s, fl(-0.5, 0.5), fl(-200.0, 200.0), st.one_of(st.just(0.0), fl(-5e-3, 5e-3))),
                 min_size=5, max_size=25)
_cruise = st.lists(st.tuples(_h_s, fl(0.02, 0.5), fl(-5.0, 5.0), st.just(0.0)), min_size=5, max_size=25)
# steady approaches (contacts, rebounds, re-contacts) and wild drives (jumps: switches crossed at a step start,
# back end-stop, sensor), and an approach followed by a wild phase
flange_steps = st.one_of(_cruise, _wild, st.tuples(_cruise, _wild).map(lambda ab: ab[0] + ab[1][:10]))


@settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(varied_params(), st.sampled_from([1e-3, 1e-4, 3e-4]), fl(-2e-3, 3e-3), flange_steps)
def test_bistable_stepper_random_drive(lib, p, h_max, gap, steps):
    """Random flange motion (jumps between steps included: switches crossed at a step start), the obstacle a
    few mm ahead: the Python and the C stepper keep the same state, bit for bit, step after step."""
    p = p.replace(x_o=gap)
    py = S.BistableStepper(p, h_max)
    c = _c_bistable(lib, p, h_max)
    buf, n = pc.msg_buffer()
    v0 = steps[0][1]       # the tool at rest relative to the flange moving at the first step's velocity
    py.start(0.0, 0.0, v0, 0.0)
    lib.BistableStepper_start(C.byref(c), 0.0, 0.0, v0, 0.0)
    t, x_r = 0.0, 0.0
    for h, v_r, a_r, jump in steps:
        x_r += jump
        py.advance(t, h, x_r, v_r, a_r)
        assert lib.BistableStepper_advance(C.byref(c), t, h, x_r, v_r, a_r, buf, n) == 0
        t_end = t + h
        _assert_list_same(_c_state_bistable(c), py.state(), f"t = {t_end!r}")
        _assert_outputs_same(lib, c, py, t_end)
        x_r = py._flange(t_end)
        t = t_end
    event("bistable: " + ", ".join(k for k, v in (("contact", py.t_contact >= 0), ("back stop", py.t_backstop >= 0),
                                                 ("sensor", py.sensor), ("re-contact", py.n_onsets > 1)) if v))


@settings(max_examples=examples(50), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenario_params, st.sampled_from([1e-5, 1e-4, 1e-3]), fl(-1e-3, 1e-3), fl(1.0, 100.0), flange_steps)
def test_rigid_stepper_random_drive(lib, p, h_max, gap, F_thr, steps):
    p = p.replace(x_o=gap, F_threshold=F_thr)
    py = S.RigidStepper(p, h_max)
    c = pc.RigidStepper()
    buf, n = pc.msg_buffer()
    assert lib.RigidStepper_init(C.byref(c), C.byref(pc.params_from(p)), h_max, buf, n) == 0
    py.start(0.0, 0.0, 0.0, 0.0)
    lib.RigidStepper_start(C.byref(c), 0.0, 0.0, 0.0, 0.0)
    t, x_r = 0.0, 0.0
    for h, v_r, a_r, jump in steps:
        x_r += 0.2 * jump
        v_r *= 0.2
        py.advance(t, h, x_r, v_r, a_r)
        assert lib.RigidStepper_advance(C.byref(c), t, h, x_r, v_r, a_r, buf, n) == 0
        t_end = t + h
        _assert_list_same(_c_state_rigid(c), py.state(), f"t = {t_end!r}")
        assert_same(lib.RigidStepper_force(C.byref(c), t_end), py.force(t_end))
        x_r = py._flange(t_end)
        t = t_end
    event("rigid: " + ", ".join(k for k, v in (("contact", py.t_contact >= 0), ("sensor", py.sensor),
                                              ("re-contact", py.n_onsets > 1)) if v))


@settings(max_examples=examples(50), deadline=None)
@given(fl(1.0, 20.0), fl(1e4, 1e6), st.one_of(st.sampled_from([0.0, 71.0, 1e5]), fl(0.0, 2e5)), fl(0.1, 3.0),
       fl(0.01, 0.5), fl(0.1, 5.0), fl(0.0, 0.08), st.sampled_from([0, 1]), fl(1e-3, 0.05), fl(0.0, 0.02),
       st.lists(st.tuples(st.sampled_from([1e-3, 5e-4, 2e-3, 0.02]), fl(-50.0, 50.0), st.booleans(),
                          fl(-0.01, 0.2)), min_size=3, max_size=30))
# a trip at t = 0 reported at t = 0.1 s, long after the reaction instant: the late note (both readings)
@example(8.4, 2.3e5, 71.0, 1.0, 0.1, 2.0, 0.016, 0, 0.016, 0.0, [(0.02, 0.0, False, 0.0)] * 5 + [(0.02, 10.0, True, 0.0)] * 3)
@example(8.4, 2.3e5, 71.0, 1.0, 0.1, 2.0, 0.016, 1, 0.016, 0.0, [(0.02, 0.0, False, 0.0)] * 5 + [(0.02, 10.0, True, 0.0)] * 3)
def test_robot_stepper_random_drive(lib, m, k_r, c_r, a_c, V_c, d_c, DT, reading, T_scan, phase, steps):
    """Any damping (under-, critically, over-damped), both readings, braking inside a step, trips reported
    late (notes)."""
    law = controller.MotionLaw(a_c, V_c, d_c)
    py = S.RobotStepper(m, k_r, c_r, law, DT, controller.READINGS[reading], T_scan, phase, 1e-4)
    c, claw = pc.RobotStepper(), pc.MotionLaw()
    buf, n = pc.msg_buffer()
    lib.MotionLaw_init(C.byref(claw), a_c, V_c, d_c)
    assert lib.RobotStepper_init(C.byref(c), m, k_r, c_r, C.byref(claw), DT, reading, T_scan, phase, 1e-4,
                                 buf, n) == 0
    t = 0.0
    for h, F, sensor, t_sensor in steps:
        try:
            py.advance(t, h, F, sensor, t_sensor)
        except OverflowError:      # cosh / sinh overflow (math range error) of a very over-damped plant
            assert lib.RobotStepper_advance(C.byref(c), t, h, F, sensor, t_sensor, buf, n) == 0
            return
        assert lib.RobotStepper_advance(C.byref(c), t, h, F, sensor, t_sensor, buf, n) == 0
        _assert_list_same(_c_state_robot(c), py.state(), f"t = {t + h!r}")
        assert c.note.decode() == (py.notes.pop() if py.notes else "")
        assert_same(lib.RobotStepper_acceleration(C.byref(c), t + h, None), py.acceleration(t + h))
        t += h


def test_build_without_a_compiler_says_so(tmp_path, monkeypatch):
    from eecosim.fmus.native.compile import CompilerNotFound, build_physics_library
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CompilerNotFound, match="no C compiler found"):
        build_physics_library(tmp_path)
    assert not list(tmp_path.iterdir())


# ---------------------------------------------------------------------------------------------- interface model
# fmus/interface_model.py against eecosim_interface.c (issue 18's interface-model coupling)
from eecosim.fmus import interface_model as IM  # noqa: E402

IFM_IN = tuple(n for n, _, _ in IM.ROBOT_OUTPUTS)
IFM_OUT = tuple(n for n, _, _ in IM.EE_OUTPUTS)
IFM_N_IN = tuple(n for n, _, _ in IM.N_STATE_OUTPUTS)       # robot -> end-effector, the n-state contract
IFM_N_OUT = tuple(n for n, _, _ in IM.N_STATE_RESPONSE)     # end-effector -> robot
# RobotIfm declares the n-state variables of up to IM.ROBOT_IFM_N states (the master wires the names both declare)
IFM_N_IN_ROBOT = tuple(n for n, _, _ in IM.n_state_outputs(IM.ROBOT_IFM_N))
IFM_N_OUT_ROBOT = tuple(n for n, _, _ in IM.n_state_response(IM.ROBOT_IFM_N))


def _c_ifm_bistable(lib, p, h_max):
    s, q = pc.BistableStepper(), pc.InterfaceBistableStepper()
    buf, n = pc.msg_buffer()
    assert lib.InterfaceBistableStepper_init(C.byref(s), C.byref(q), C.byref(pc.params_from(p)), h_max, buf, n) \
        == 0, buf.value
    return s, q


def _c_state_ifm(s, q):
    return _c_state_bistable(s) + list(q.dz) + [q.dx, q.dv, q.valid]


def _dvec(values):
    return (C.c_double * len(values))(*values)


class _IfmPair(_Pair):
    """One co-simulation with the interface coupling (Gauss-Seidel, end-effector first, the ifm_* variables
    wired by name as harness/engine/interface.py does) twice: the pythonfmu classes RobotIfm /
    BistableEndEffectorIfm (RigidEndEffectorIfm for the rigid scenario) in-process and the C FMU cores
    BistableIfmFmu (RigidIfmFmu) / RobotIfmFmu."""

    def __init__(self, lib, name, **overrides):
        from eecosim.fmus._base import OBSTACLE_PARAMETERS
        from eecosim.fmus.bistable_end_effector import PARAMETERS as BP
        from eecosim.fmus.interface_fmus import BistableEndEffectorIfm, RigidEndEffectorIfm, RobotIfm
        from eecosim.fmus.rigid_end_effector import PARAMETERS as RP
        from eecosim.fmus.robot import PARAMETERS as ROBOT_P

        self.lib = lib
        self.sc = sc = scenario(name, **overrides)
        p = sc.params
        self.rigid = sc.configuration == "rigid"
        EP = (RP if self.rigid else BP) + OBSTACLE_PARAMETERS
        self.py_ee = (RigidEndEffectorIfm if self.rigid else BistableEndEffectorIfm)(instance_name="ee")
        self.py_robot = RobotIfm(instance_name="robot")
        self.c_ee_p = self._c_params("fig4" if self.rigid else "fig5", {k: getattr(p, k) for k in EP})
        self.c_robot_p = self._c_params("fig5", {k: getattr(p, k) for k in ROBOT_P})
        for k in EP:
            setattr(self.py_ee, k, int(p.obstacle) if k == "obstacle" else float(getattr(p, k)))
        for k in ROBOT_P:
            setattr(self.py_robot, k, float(getattr(p, k)))
        self.py_robot.m_t = float(p.m_t) if self.rigid else 0.0
        for s in (self.py_ee, self.py_robot):
            s.setup_experiment(0.0, None, None)
            s.enter_initialization_mode()
        self.py_robot.exit_initialization_mode()
        for k in ("x_r", "v_r", "a_r") + IFM_IN + IFM_N_IN_ROBOT:
            setattr(self.py_ee, k, getattr(self.py_robot, k))
        self.py_ee.exit_initialization_mode()
        assert self.py_ee._error is None and self.py_robot._error is None
        self.c_ee = pc.RigidIfmFmu() if self.rigid else pc.BistableIfmFmu()
        self.c_robot = pc.RobotIfmFmu()
        self.buf, self.n = buf, n = pc.msg_buffer()
        r = self.py_robot
        assert lib.RobotIfmFmu_initialize(C.byref(self.c_robot), C.byref(self.c_robot_p), r.m_t, 0, r.T_scan, 0.0,
                                          r.h_max, 0.0, buf, n) == 0, buf.value
        cr = self.c_robot.core
        init = lib.RigidIfmFmu_initialize if self.rigid else lib.BistableIfmFmu_initialize
        assert init(C.byref(self.c_ee), C.byref(self.c_ee_p), self.py_ee.h_max, 0.0, cr.x_r, cr.v_r, cr.a_r, buf,
                    n) == 0, buf.value
        self.check(0.0)

    def step(self, t, h):
        lib, buf, n = self.lib, self.buf, self.n
        py_ee, py_r, c_ee, c_r = self.py_ee, self.py_robot, self.c_ee, self.c_robot
        for k in ("x_r", "v_r", "a_r") + IFM_IN + IFM_N_IN_ROBOT:
            setattr(py_ee, k, getattr(py_r, k))
        assert py_ee.do_step(t, h)
        model = _dvec([getattr(c_r, k) for k in IFM_IN])
        do = lib.RigidIfmFmu_do_step_n if self.rigid else lib.BistableIfmFmu_do_step_n
        lin = _dvec(pc.widen_n_state(c_r.ifm_lin))      # the end-effector's layout (IFM_N_MAX), wired by name
        assert do(C.byref(c_ee), t, h, c_r.core.x_r, c_r.core.v_r, c_r.core.a_r, model, lin, buf, n) == 0, \
            buf.value
        py_r.F_robot, py_r.sensor, py_r.t_sensor = py_ee.F_robot_avg, py_ee.sensor, py_ee.t_sensor
        for k in IFM_OUT + IFM_N_OUT_ROBOT:
            setattr(py_r, k, getattr(py_ee, k))
        assert py_r.do_step(t, h)
        e = c_ee.core
        assert lib.RobotIfmFmu_do_step_n(C.byref(c_r), t, h, e.F_robot_avg, e.sensor, e.t_sensor, c_ee.ifm_dx,
                                         c_ee.ifm_dv, c_ee.ifm_valid, c_ee.ifm_dz, buf, n) == 0, buf.value
        self.check(t + h)

    def check(self, t):
        e, r = self.c_ee, self.c_robot
        for obj, names, py in ((e.core, pc.RIGID_OUTPUTS if self.rigid else pc.BISTABLE_OUTPUTS, self.py_ee),
                               (e, IFM_OUT, self.py_ee), (r.core, pc.ROBOT_OUTPUTS, self.py_robot),
                               (r, IFM_IN, self.py_robot)):
            assert_named_same(obj, py, names, f"t = {t!r}: ")
        for cvals, names, py in ((r.ifm_lin, IFM_N_IN_ROBOT, self.py_robot), (e.ifm_dz, IFM_N_OUT, self.py_ee)):
            _assert_list_same(list(cvals), [getattr(py, k) for k in names], f"t = {t!r}: n-state variables")
        if self.rigid:
            q = e.ifm.m
            c_state = _c_state_rigid(e.core.model) + list(q.dz) + [q.dx, q.dv, q.valid]
        else:
            c_state = _c_state_ifm(e.core.model, e.ifm)
        _assert_list_same(c_state, self.py_ee._model.state(), f"t = {t!r}: ee hidden state")
        _assert_list_same(_c_state_robot(r.core.model), self.py_robot._model.state(),
                          f"t = {t!r}: robot hidden state")


@pytest.mark.parametrize("h", [1e-3, 12e-3])
@pytest.mark.parametrize("name,region", [("fig5", None), ("fig6", None), ("fig12", None), ("prototype", None),
                                         ("fig5", "chest2"), ("fig6", "hand2"), ("fig5", "hand1"),
                                         ("fig6", "chest1"), ("fig4", None), ("fig4", "chest1"), ("fig4", "hand2")])
def test_interface_cosimulation_bit_identical(lib, name, region, h):
    """The interface coupling over the whole scenario at 1 ms and 12 ms: every output of both FMUs (the ifm_*
    included) and the complete hidden state identical at every step (the wall, clamped body regions and transient
    ones, whose surface x_s, v_s the end-effector integrates with the flange)."""
    pair = _IfmPair(lib, name, **(BODY_REGIONS[region] if region else {}))
    for k in range(int(round(pair.sc.stop_time / h))):
        pair.step(k * h, h)
    e = pair.c_ee
    assert e.ifm_valid == 1.0 and e.core.n_onsets >= 1
    assert (e.core.sensor and pair.c_robot.core.braking) == (region != "hand1")
    assert e.core.model.n_events >= 2 and (e.core.model.chi_c > 0.0) == (region is None)
    if region and region.endswith("1"):     # the body region was pushed
        assert e.core.x_obstacle > pair.sc.params.x_o and e.core.model.body == 1


@EXAMPLES
@given(st.one_of(fl(0.0, 1.0), st.just(0.0)), fl(0.0, 0.02),
       st.one_of(fl(1e-7, 0.05), st.sampled_from([1e-3, 1e-4, math.inf, 3e-3]), fl(5e-324, 1e-300)))
@example(0.0, 1e-3, 2.2e-313)   # issue 22: the substep count overflowed a double
def test_substep_end(lib, t, left, hb):
    """The substep's end, also where hb is a subnormal or tiny distance to a breakpoint and the substep count
    overflows a double (then t + hb: the Python raised OverflowError, the C looped for ever)."""
    b = t + left
    assert_same(lib.substep_end(t, b, hb), IM._substep_end(t, b, hb))


def test_substep_end_where_the_count_overflows(lib):
    for t, b, hb in ((0.0, 1e-3, 2.2e-313), (0.0, 1e-3, 5e-324), (0.0, 12e-3, 5.338726600726348e-298 * 2 ** -60)):
        assert IM._substep_end(t, b, hb) == t + hb
        assert_same(lib.substep_end(t, b, hb), t + hb)
    assert IM._substep_end(0.0, 1e-3, 3e-4) == 1e-3 / 4 and lib.substep_end(0.0, 1e-3, 3e-4) == 1e-3 / 4


def _check_model_py(t, model):
    try:
        IM.check_model(t, model)
    except IM.InterfaceInputError as exc:
        return str(exc)
    return None


def _check_model_c(lib, t, model):
    buf, n = pc.msg_buffer()
    rc = lib.check_model(t, _dvec(model), buf, n)
    assert rc in (0, 1)
    return buf.value.decode() if rc else None


# one ifm_* value out of its range (or not), the others as the robot exports them
_bad_ifm = st.one_of(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 5e-324, 2.2e-313, 1e-300,
                                      2.2250738585072014e-308, 2.225073858507201e-308, 1e-320, 1e12, 1e300]),
                     st.floats(), st.floats(-10.0, 10.0))


@EXAMPLES
@given(st.one_of(fl(0.0, 2.0), st.just(0.0)), st.tuples(fl(1.0, 20.0), fl(1e4, 1e6), fl(0.0, 1e3), fl(-0.1, 0.3),
                                                         vel, fl(-5.0, 5.0), st.one_of(st.just(-1.0), fl(0.0, 2.0)),
                                                         fl(-5.0, 5.0)),
       st.lists(st.tuples(st.integers(0, 7), _bad_ifm), max_size=2))
def test_check_model_gives_the_python_message(lib, t, model, bad):
    """check_model on robot models with up to two values replaced by anything (NaN, infinities, negative,
    subnormal, huge): refused by both with the same message naming the variable and the time, or accepted by
    both."""
    model = list(model)
    for i, v in bad:
        model[i] = v
    py = _check_model_py(t, model)
    assert _check_model_c(lib, t, model) == py
    event("refused: " + py.split(" at ")[0] if py else "accepted")


def test_check_model_refuses_each_value_out_of_its_range(lib):
    """Each refusal: the message names the variable, the time and the value, the same in C."""
    good = [8.4, 2.3e5, 71.0, 0.01, 0.05, 0.0, 0.05, -2.0]
    assert _check_model_py(0.25, good) is None and _check_model_c(lib, 0.25, good) is None
    for i, v, want in [
        (6, 2.2e-313, "Variable ifm_t_next at t = 0.25 s: expected the command's next breakpoint, a time >= 0 s that "
                      "is not subnormal, or -1 (none) but was 2.2e-313"),
        (6, -0.5, "Variable ifm_t_next at t = 0.25 s: expected the command's next breakpoint, a time >= 0 s that is "
                  "not subnormal, or -1 (none) but was -0.5"),
        (0, -8.4, "Variable ifm_m at t = 0.25 s: expected a plant mass > 0 kg that is not subnormal (0: no "
                  "interface model) but was -8.4"),
        (0, 5e-324, "Variable ifm_m at t = 0.25 s: expected a plant mass > 0 kg that is not subnormal (0: no "
                    "interface model) but was 5e-324"),
        (1, -2.3e5, "Variable ifm_k at t = 0.25 s: expected a plant stiffness >= 0 N/m but was -230000.0"),
        (2, -71.0, "Variable ifm_c at t = 0.25 s: expected a plant damping >= 0 N.s/m but was -71.0"),
        (1, 4.2e13, "Variables ifm_k, ifm_m at t = 0.25 s: expected a natural frequency omega = sqrt(ifm_k / "
                    "ifm_m) whose flange substep 0.2 / omega is at least 1e-07 s (omega <= 2e6 rad/s) but was "
                    "sqrt(42000000000000.0 / 8.4) = 2236067.9774997896 rad/s"),
        (4, math.inf, "Variable ifm_v_c at t = 0.25 s: expected a finite value but was inf"),
        (7, math.nan, "Variable ifm_a_next at t = 0.25 s: expected a finite value but was nan"),
    ]:
        model = good[:i] + [v] + good[i + 1:]
        assert _check_model_py(0.25, model) == want
        assert _check_model_c(lib, 0.25, model) == want
    # the bounds themselves are accepted: the smallest normal mass (no stiffness), the largest frequency, t_next = 0
    for i, v in ((0, 2.2250738585072014e-308), (1, 8.4 * (IM.W_FLANGE / 1e-7) ** 2 * (1 - 1e-15)), (6, 0.0)):
        model = good[:i] + [v] + good[i + 1:]
        if i == 0:
            model[1] = 0.0
        assert _check_model_py(0.25, model) is None and _check_model_c(lib, 0.25, model) is None, (i, v)


@EXAMPLES
@given(st.lists(fl(-1e3, 1e3), min_size=6, max_size=6), st.lists(st.one_of(fl(-1e3, 1e3), st.just(0.0),
                                                                          st.just(-0.0)), min_size=4, max_size=4))
def test_widen(lib, ext, new):
    c = _dvec(ext)
    lib.widen(c, *new)
    IM._widen(ext, *new)
    _assert_list_same(list(c), ext, "ext")


# the breakpoint (ifm_t_next - t) may be any distance ahead, a subnormal one included (refused by check_model)
_model_s = st.tuples(fl(1.0, 20.0), fl(1e4, 1e6), st.one_of(st.just(0.0), fl(0.0, 1e3)), fl(-0.1, 0.3), vel,
                     fl(-5.0, 5.0), st.one_of(st.just(-1.0), fl(0.0, 0.02), fl(0.0, 1e-300)), fl(-5.0, 5.0))


def _bind_model(py, c, q, t, h, model):
    """What advance sets up before its loop (_mkc, _cmd), on both."""
    m, k, cc, xc, vc, ac, tn, an = model
    py._mkc = (m, k, cc)
    py._cmd = (t, xc, vc, ac, tn if t < tn < t + h else -1.0, an)
    q.mkc[:] = [m, k, cc]
    q.cmd[:] = list(py._cmd)


@EXAMPLES
@given(varied_params(), fl(0.0, 1.0), fl(1e-4, 0.02), _model_s, fl(0.0, 0.03), fl(-0.05, 0.05), vel,
       st.lists(fl(-0.05, 0.05), min_size=4, max_size=4), chi_s, chi_s)
def test_interface_command_deriv_rk4_g(lib, p, t, h, model, dt, dx, V, fl4, chi_c, chi_be):
    """_command, _deriv, _rk4, _g_y and _anchor on random states (the command's breakpoint inside the step or
    not, the tool in contact or not)."""
    py = IM.InterfaceBistableStepper(p, 1e-3)
    c, q = _c_ifm_bistable(lib, p, 1e-3)
    model = model[:6] + (t + model[6] if model[6] >= 0.0 else -1.0, model[7])
    _bind_model(py, c, q, t, h, model)
    py.chi_c = c.chi_c = chi_c
    py.chi_be = c.chi_be = chi_be
    xf, vf, xF, vF = fl4[0], fl4[1] * 10.0, fl4[2] * 1e-3, fl4[3]
    X = xf + dx
    tt = t + dt
    xc, vc = C.c_double(), C.c_double()
    lib.InterfaceBistableStepper_command(C.byref(q), tt, C.byref(xc), C.byref(vc))
    _assert_list_same([xc.value, vc.value], list(py._command(tt)), "command")
    d = (C.c_double * 5)()
    S, W = X - dx * 0.5, fl4[3] * 0.5    # a transient body region's surface (the wall's x_o, 0: the stepper's)
    lib.InterfaceBistableStepper_deriv(C.byref(c), C.byref(q), tt, X, V, xf, vf, xF, vF, S, W, d)
    d_py = py._deriv(tt, X, V, xf, vf, xF, vF, S, W)
    _assert_list_same(list(d), list(d_py), "deriv")
    if py.body:
        y = [X, V, xf, vf, xF, vF, S, W, 0.25]
        db, dyb = (C.c_double * 5)(), (C.c_double * 9)()
        lib.InterfaceBistableStepper_deriv_b(C.byref(c), C.byref(q), tt, _dvec(y), db, dyb)
        db_py = py._deriv_b(tt, y)
        _assert_list_same(list(db) + list(dyb), list(db_py[:5]) + db_py[5], "deriv_b")
        out = (C.c_double * 9)()
        lib.InterfaceBistableStepper_rk4_b(C.byref(c), C.byref(q), tt, _dvec(y), dyb, h, out)
        _assert_list_same(list(out), py._rk4_b(tt, y, db_py, h), "rk4_b")
    else:
        y = (X, V, xf, vf, xF, vF, 0.25)
        lib.InterfaceBistableStepper_deriv(C.byref(c), C.byref(q), tt, X, V, xf, vf, xF, vF, c.x_s, c.v_s, d)
        d_py = py._deriv(tt, X, V, xf, vf, xF, vF, py.x_s, py.v_s)
        out = (C.c_double * 7)()
        lib.InterfaceBistableStepper_rk4(C.byref(c), C.byref(q), tt, _dvec(y), d, h, out)
        _assert_list_same(list(out), list(py._rk4(tt, y, d_py, h)), "rk4")
    g = (C.c_double * 4)()
    lib.InterfaceBistableStepper_g_y(C.byref(c), _dvec(y), len(y), g)
    _assert_list_same(list(g), py._g_y(y), "g_y")
    for sides1 in (1, -1):
        c.sides[1] = py.sides[1] = sides1
        assert lib.InterfaceBistableStepper_striking(C.byref(c), _dvec(y)) == py._striking(y)
    lib.InterfaceBistableStepper_anchor(C.byref(c), tt, xf, vf, d[1])
    py._anchor(tt, xf, vf, d_py[1])
    _assert_list_same([c.xr0, c.vr, c.ar, c.t0], [py._xr0, py._vr, py._ar, py._t0], "anchor")


_ifm_steps = st.lists(st.tuples(st.sampled_from([1e-3, 12e-3, 5e-3, 2e-4]), fl(-0.5, 0.5), fl(-200.0, 200.0),
                                st.one_of(st.just(0.0), fl(-5e-3, 5e-3)), st.booleans(), _model_s),
                      min_size=3, max_size=15)


# issue 22: hypothesis's ifm_t_next 2.2e-313 s ahead at t = 0 (a subnormal breakpoint: refused by both) and a tiny
# normal one (taken, the substep count beyond a double), then steps on
_IFM_MODEL = (8.4, 2.3e5, 71.0, 0.0, 0.1, 0.0, 0.05, 0.0)


@settings(max_examples=examples(50), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(varied_params(), st.sampled_from([1e-3, 1e-4]), fl(-2e-3, 3e-3), _ifm_steps)
@example(scenario("fig5").params, 1e-3, 1e-3,
         [(1e-3, 0.1, 0.0, 0.0, True, _IFM_MODEL[:6] + (2.2e-313, 0.0))] + [(1e-3, 0.1, 0.0, 0.0, True, _IFM_MODEL)] * 2)
@example(scenario("fig5").params, 1e-3, 1e-3,
         [(1e-3, 0.1, 0.0, 0.0, True, _IFM_MODEL[:6] + (1.1173140054799742e-302, 0.0))] +
         [(1e-3, 0.1, 0.0, 0.0, True, _IFM_MODEL)] * 2)
# a light stiff plant (its flange substep 0.2 / omega = 2e-4 s bounds the substeps) driven into the obstacle
@example(scenario("fig5").params, 1e-3, 1e-4, [(2e-3, 0.5, 0.0, 0.0, True, (1.0, 1e6, 71.0, 0.0, 0.5, 0.0, -1.0, 0.0))] * 6)
def test_interface_bistable_stepper_random_drive(lib, p, h_max, gap, steps):
    """advance with and without the interface model (random models, breakpoints inside a step, flange jumps:
    switches crossed at a step start), the obstacle a few mm ahead: the same state, bit for bit, every step; a
    model check_model refuses (a subnormal ifm_t_next) is refused by both with the same message, the state
    unchanged."""
    p = p.replace(x_o=gap)
    py = IM.InterfaceBistableStepper(p, h_max)
    c, q = _c_ifm_bistable(lib, p, h_max)
    buf, n = pc.msg_buffer()
    v0 = steps[0][1]
    py.start(0.0, 0.0, v0, 0.0)
    lib.BistableStepper_start(C.byref(c), 0.0, 0.0, v0, 0.0)
    t, x_r = 0.0, 0.0
    for h, v_r, a_r, jump, use, model in steps:
        x_r += jump
        model = model[:6] + (t + model[6] if model[6] >= 0.0 else -1.0, model[7])
        before = py.state()
        try:
            py.advance(t, h, x_r, v_r, a_r, model if use else None)
        except IM.InterfaceInputError as exc:
            assert use and 0.0 < model[6] < 2.2250738585072014e-308, exc
            assert lib.InterfaceBistableStepper_advance(C.byref(c), C.byref(q), t, h, x_r, v_r, a_r, _dvec(model),
                                                        buf, n) == 1
            assert buf.value.decode() == str(exc)
            assert py.state() == before
            _assert_list_same(_c_state_ifm(c, q), before, f"t = {t!r}: refused")
            event("interface: a model refused")
            return
        assert lib.InterfaceBistableStepper_advance(C.byref(c), C.byref(q), t, h, x_r, v_r, a_r,
                                                    _dvec(model) if use else None, buf, n) == 0, buf.value
        t_end = t + h
        _assert_list_same(_c_state_ifm(c, q), py.state(), f"t = {t_end!r}")
        _assert_outputs_same(lib, c, py, t_end)
        x_r = py._flange(t_end)
        t = t_end
    event("interface: " + ", ".join(k for k, v in (("contact", py.t_contact >= 0), ("back stop", py.t_backstop >= 0),
                                                   ("sensor", py.sensor)) if v))


@settings(max_examples=examples(50), deadline=None)
@given(fl(1.0, 20.0), fl(1e4, 1e6), st.one_of(st.sampled_from([0.0, 71.0]), fl(0.0, 2e5)), fl(0.1, 3.0),
       fl(0.01, 0.5), fl(0.1, 5.0), fl(0.0, 0.08), st.sampled_from([0, 1]),
       st.lists(st.tuples(st.sampled_from([1e-3, 12e-3, 0.02]), fl(-50.0, 50.0), st.booleans(), fl(-0.01, 0.2),
                          fl(-1e-4, 1e-4), fl(-1e-2, 1e-2), st.booleans()), min_size=3, max_size=30))
def test_interface_robot_stepper_random_drive(lib, m, k_r, c_r, a_c, V_c, d_c, DT, reading, steps):
    """interface(t) and advance_response against the Python, braking inside steps (the breakpoints the model
    exports), any damping."""
    law = controller.MotionLaw(a_c, V_c, d_c)
    py = IM.InterfaceRobotStepper(m, k_r, c_r, law, DT, controller.READINGS[reading], 0.016, 0.0, 1e-4)
    c, claw = pc.RobotStepper(), pc.MotionLaw()
    buf, n = pc.msg_buffer()
    lib.MotionLaw_init(C.byref(claw), a_c, V_c, d_c)
    assert lib.RobotStepper_init(C.byref(c), m, k_r, c_r, C.byref(claw), DT, reading, 0.016, 0.0, 1e-4,
                                 buf, n) == 0
    out = (C.c_double * 8)()
    t = 0.0
    for h, F, sensor, t_sensor, dx, dv, response in steps:
        try:
            if response:
                py.advance_response(t, h, dx, dv, F, sensor, t_sensor)
            else:
                py.advance(t, h, F, sensor, t_sensor)
        except OverflowError:      # cosh / sinh overflow of a very over-damped plant (see the robot drive)
            return
        if response:
            rc = lib.InterfaceRobotStepper_advance_response(C.byref(c), t, h, dx, dv, F, sensor, t_sensor, buf, n)
        else:
            rc = lib.RobotStepper_advance(C.byref(c), t, h, F, sensor, t_sensor, buf, n)
        assert rc == 0, buf.value
        t += h
        _assert_list_same(_c_state_robot(c), py.state(), f"t = {t!r}")
        for tt in (t, t + 0.5 * h):
            lib.InterfaceRobotStepper_interface(C.byref(c), tt, out)
            _assert_list_same(list(out), list(py.interface(tt)), f"interface({tt!r})")


@pytest.mark.parametrize("name,h", [("fig5", 12e-3), ("fig6", 12e-3), ("fig12", 1e-3), ("fig4", 12e-3)])
def test_interface_two_mass_cosimulation_bit_identical(lib, name, h):
    """The n-state contract: the two-mass RobotIfm exporting its exact model (ifm_n = 4, ifm_m = 0), the
    end-effector integrating it and handing back the forced response ifm_dz: every output, the n-state variables
    and the whole hidden state (motor side included) identical at every step."""
    from eecosim.models.params import TWO_MASS
    pair = _IfmPair(lib, name, **TWO_MASS)
    assert pair.c_robot.ifm_lin[0] == 4.0 and pair.c_robot.ifm_m == 0.0
    for k in range(int(round((pair.sc.t_hit + 0.2) / h))):
        pair.step(k * h, h)
    e = pair.c_ee
    n = e.ifm.m.n if pair.rigid else e.ifm.n
    assert e.ifm_valid == 1.0 and n == 4 and e.core.sensor and pair.c_robot.core.braking
    assert e.ifm_dz[2] != 0.0 and e.ifm_dz[4] == 0.0      # the motor side responds; states beyond n are 0


@EXAMPLES
@given(st.integers(2, 14).flatmap(lambda n: st.lists(fl(-1e6, 1e6), min_size=n * n, max_size=n * n)))
def test_fastest_rate(lib, flat):
    n = int(round(math.sqrt(len(flat))))
    assert_same(lib.fastest_rate(n, _dvec(flat)), IM.fastest_rate([flat[i * n:(i + 1) * n] for i in range(n)]))


@pytest.mark.parametrize("v", [1.0, 2.5, 15.0, -2.0, math.nan, math.inf])
def test_n_state_refuses_a_bad_ifm_n(lib, v):
    values = [v] + [0.0] * (pc.IFM_N_STATE_SIZE - 1)
    with pytest.raises(mparams.ParameterError) as exc:
        IM.unpack_n_state(values)
    buf, n = pc.msg_buffer()
    f, model = pc.BistableIfmFmu(), _dvec([0.0] * pc.IFM_MODEL_SIZE)
    p = pc.params_from(scenario("fig5").params)
    assert lib.BistableIfmFmu_initialize(C.byref(f), C.byref(p), 1e-3, 0.0, 0.0, 0.0, 0.0, buf, n) == 0
    assert lib.BistableIfmFmu_do_step_n(C.byref(f), 0.0, 1e-3, 0.0, 0.0, 0.0, model, _dvec(values), buf, n) == 1
    assert buf.value.decode() == str(exc.value)


def _ifm_advance_pair(lib, t_next):
    """fig5's end-effector one step of 1 ms from t = 0 with a robot model whose breakpoint is ``t_next``: (Python
    stepper, its exception or None, C stepper structs, C return code, C message)."""
    p = scenario("fig5").params
    py = IM.InterfaceBistableStepper(p, 1e-3)
    c, q = _c_ifm_bistable(lib, p, 1e-3)
    buf, n = pc.msg_buffer()
    py.start(0.0, 0.0, 0.05, 0.0)
    lib.BistableStepper_start(C.byref(c), 0.0, 0.0, 0.05, 0.0)
    model = (1.0, 10000.0, 0.0, 0.0, 0.0, 0.0, t_next, 0.0)
    err = None
    try:
        py.advance(0.0, 1e-3, 0.0, 0.05, 0.0, model)
    except IM.InterfaceInputError as exc:
        err = exc
    rc = lib.InterfaceBistableStepper_advance(C.byref(c), C.byref(q), 0.0, 1e-3, 0.0, 0.05, 0.0, _dvec(model), buf,
                                              n)
    return py, err, (c, q), rc, buf.value.decode()


@pytest.mark.parametrize("t_next", [5e-324, 2.2e-313])
def test_interface_refuses_a_subnormal_breakpoint(lib, t_next):
    """Issue 22: hypothesis's ifm_t_next = 5e-324 at t = 0 (the issue's 2.2e-313 too) made the Python's
    math.ceil(left / hb - 1e-9) an OverflowError and the C loop for ever: both refuse it, naming the variable."""
    py, err, (c, q), rc, msg = _ifm_advance_pair(lib, t_next)
    assert str(err) == (f"Variable ifm_t_next at t = 0.0 s: expected the command's next breakpoint, a time >= 0 s "
                        f"that is not subnormal, or -1 (none) but was {t_next!r}")
    assert rc == 1 and msg == str(err)
    assert py.n_substeps == c.n_substeps == 0 and py.valid == q.valid == 0.0
    _assert_list_same(_c_state_ifm(c, q), py.state(), "refused: unchanged")


@pytest.mark.parametrize("t_next", [1.1173140054799742e-302, 5.338726600726348e-298, 2.2250738585072014e-308])
def test_interface_takes_a_tiny_breakpoint_bit_for_bit(lib, t_next):
    """A breakpoint a normal but tiny time after t = 0: the substeps end on it (the count of the substep after it
    overflowed a double: OverflowError in the Python, the C looping), then the step goes on; the same bits."""
    py, err, (c, q), rc, msg = _ifm_advance_pair(lib, t_next)
    assert err is None and rc == 0, msg
    assert py.valid == 1.0 and 3 <= py.n_substeps <= 12
    _assert_list_same(_c_state_ifm(c, q), py.state(), "tiny breakpoint")


def test_interface_rigid_early_return_holds_the_contact(lib):
    """RigidIfmFmu_do_step_until (C only, FMI 3.0): a step with the robot's interface model stops at the contact
    onset (t_reached = t_contact, the forced response over the stopped step); the next step's flange input a hair
    short of the obstacle while it still approaches (the robot's exact propagation against the end-effector's
    RK4) is not a separation: no falling edge, no second onset or early return, chi kept. Without early return
    the same step is do_step_n's, bit for bit."""
    buf, n = pc.msg_buffer()
    p = pc.Params()
    assert lib.eecosim_scenario(b"fig4", C.byref(p), None, None, None, buf, n) == 0
    x_o, tr = p.x_o, C.c_double()

    def model(x):      # fig4's robot (m_r + m_t), commanded at the flange moving at 0.05 m/s
        return _dvec([9.15, 2.3e5, 71.0, x, 0.05, 0.0, -1.0, 0.0])

    f, g = pc.RigidIfmFmu(), pc.RigidIfmFmu()
    for fmu in (f, g):
        assert lib.RigidIfmFmu_initialize(C.byref(fmu), C.byref(p), 1e-5, 0.0, x_o - 1e-6, 0.05, 0.0, buf, n) == 0
    assert lib.RigidIfmFmu_do_step_until(C.byref(f), 0.0, 1e-3, x_o - 1e-6, 0.05, 0.0, model(x_o - 1e-6), None, 1,
                                         C.byref(tr), buf, n) == 0, buf.value
    t_e = tr.value
    assert 0.0 < t_e < 1e-3 and t_e == f.core.t_contact and f.core.n_onsets == 1 and f.ifm.resume_contact == 1
    assert f.ifm_valid == 1.0 and f.ifm_dx != 0.0 and f.core.F_robot_avg > 0.0
    chi, events = f.core.model.chi_c, f.core.model.n_events
    x1 = x_o - 1e-10
    assert lib.RigidIfmFmu_do_step_until(C.byref(f), t_e, 1e-4, x1, 0.05, 0.0, model(x1), None, 1, C.byref(tr), buf,
                                         n) == 0, buf.value
    assert tr.value == t_e + 1e-4 and f.core.n_onsets == 1 and f.core.model.n_events == events
    assert f.core.model.sides[0] == 1 and f.core.model.chi_c == chi and f.core.F_contact > 0.0
    assert f.ifm.resume_contact == 0
    # no early return: do_step_n bit for bit
    assert lib.RigidIfmFmu_do_step_until(C.byref(g), 0.0, 1e-3, x_o - 1e-6, 0.05, 0.0, model(x_o - 1e-6), None, 0,
                                         C.byref(tr), buf, n) == 0 and tr.value == 1e-3
    h = pc.RigidIfmFmu()
    assert lib.RigidIfmFmu_initialize(C.byref(h), C.byref(p), 1e-5, 0.0, x_o - 1e-6, 0.05, 0.0, buf, n) == 0
    assert lib.RigidIfmFmu_do_step_n(C.byref(h), 0.0, 1e-3, x_o - 1e-6, 0.05, 0.0, model(x_o - 1e-6), None, buf,
                                     n) == 0
    assert _snapshot(g) == _snapshot(h) and g.core.n_onsets == 1


def test_interface_state_round_trip_is_exact(lib):
    """memcpy of BistableIfmFmu / RobotIfmFmu is a complete state across a contact onset at 12 ms."""
    h = 12e-3
    pair = _IfmPair(lib, "fig5")
    k0 = int(pair.sc.t_hit / h) - 2
    for k in range(k0):
        pair.step(k * h, h)
    c_ee, c_r, buf, n = pair.c_ee, pair.c_robot, pair.buf, pair.n
    s_ee, s_r = _snapshot(c_ee), _snapshot(c_r)

    def run():
        trace = []
        for k in range(k0, k0 + 10):
            t = k * h
            model = _dvec([getattr(c_r, v) for v in IFM_IN])
            assert lib.BistableIfmFmu_do_step(C.byref(c_ee), t, h, c_r.core.x_r, c_r.core.v_r, c_r.core.a_r,
                                              model, buf, n) == 0
            e = c_ee.core
            assert lib.RobotIfmFmu_do_step(C.byref(c_r), t, h, e.F_robot_avg, e.sensor, e.t_sensor, c_ee.ifm_dx,
                                           c_ee.ifm_dv, c_ee.ifm_valid, buf, n) == 0
            trace.append(_snapshot(c_ee) + _snapshot(c_r))
        return trace

    first = run()
    assert c_ee.core.n_onsets >= 1 and c_ee.ifm_valid == 1.0
    _restore(c_ee, s_ee)
    _restore(c_r, s_r)
    assert run() == first
