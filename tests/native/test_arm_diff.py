"""The native robot arm (fmus/native/src/physics/eecosim_arm.c) against its Python twins (models/arm_joints.py,
fmus/arm_stepping.py, fmus/robot_arm.py), bit for bit: every function on random arms, the parameter checks'
messages word for word, and a whole run of the RobotArm FMU class (driven in-process) against the C FMU core with
a force pulse, the sensor trip, braking and a late reaction: every output and the whole hidden state at every step.
"""

from __future__ import annotations

import ctypes as C
import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from eecosim.fmus import stepping as S
from eecosim.fmus.native import physics_ctypes as pc
from eecosim.models import arm_joints as aj
from tests.native import test_physics_diff as PD
from tests.native.test_physics_diff import bits
from tests.volume import examples

N = aj.ARM_N_MAX
EXAMPLES = settings(max_examples=examples(60), deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def lib():
    """The physics library (tests/native/test_physics_diff.py's, skipped without a C compiler)."""
    from eecosim.fmus.native.compile import CompilerNotFound
    try:
        return pc.load()
    except CompilerNotFound as exc:   # pragma: no cover - CI has cc
        pytest.skip(str(exc))


def assert_bits(c, py, what):
    c, py = list(c), list(py)
    assert len(c) == len(py), what
    if PD.packed_equal(c, py):
        return
    for i, (a, b) in enumerate(zip(c, py)):
        assert bits(a) == bits(b), f"{what}[{i}]: C {a!r} != Python {b!r}"


def arm(seed: int, n: int):
    """A random arm of n joints: M = B B^T + diag (positive definite, inertias 0.01 .. 3 kg m^2), gains of a
    joint impedance controller, J_u, and s = J_u^T / |J_u|^2 (J_u s = 1 to rounding)."""
    rnd = random.Random(seed)
    B = [[rnd.uniform(-0.8, 0.8) for _ in range(n)] for _ in range(n)]
    M = [sum(B[i][k] * B[j][k] for k in range(n)) + (rnd.uniform(0.01, 0.5) if i == j else 0.0)
         for i in range(n) for j in range(n)]
    M = [M[min(i, j) * n + max(i, j)] for i in range(n) for j in range(n)]     # exactly symmetric
    K = [rnd.uniform(20.0, 1000.0) for _ in range(n)]
    D = [rnd.uniform(0.0, 60.0) for _ in range(n)]
    Ju = [rnd.uniform(-0.9, 0.9) for _ in range(n)]
    g = sum(x * x for x in Ju)
    s = [x / g for x in Ju]
    return M, K, D, Ju, s


def padded(n, M, K, D, Ju, s):
    """The FMU's arrays (row length ARM_N_MAX, zeros beyond n)."""
    Mp = [M[i * n + j] if i < n and j < n else 0.0 for i in range(N) for j in range(N)]
    return (Mp,) + tuple(list(v) + [0.0] * (N - n) for v in (K, D, Ju, s))


seeds = st.integers(0, 2 ** 31)
joints = st.integers(1, N)


@EXAMPLES
@given(seeds, joints, st.floats(0.0, 3.0), st.floats(-200.0, 200.0), st.floats(-2.0, 2.0),
       st.floats(1e-5, 0.03))
def test_arm_functions(lib, seed, n, m_t, F, acc, h):
    M, K, D, Ju, s = arm(seed, n)
    d = pc.doubles
    Mt = aj.arm_tool_inertia(n, M, Ju, m_t)
    out = d([0.0] * (n * n))
    lib.arm_tool_inertia(n, d(M), d(Ju), m_t, out)
    assert_bits(out, Mt, "arm_tool_inertia")
    L, k = aj.arm_cholesky(n, Mt)
    cL = d([0.0] * (n * n))
    assert lib.arm_cholesky(n, d(Mt), cL) == k == -1
    assert_bits(cL, L, "arm_cholesky")
    Minv = aj.arm_inverse(n, L)
    cinv = d([0.0] * (n * n))
    lib.arm_inverse(n, d(L), cinv)
    assert_bits(cinv, Minv, "arm_inverse")
    for name in ("arm_effective_mass", "arm_frequency_scale"):
        args = (Minv, Ju) if name == "arm_effective_mass" else (Minv, K)
        assert_bits([getattr(lib, name)(n, *map(d, args))], [getattr(aj, name)(n, *args)], name)
    assert_bits([lib.arm_along(n, d(K), d(Ju)), lib.arm_along(n, d(D), d(Ju)), lib.arm_dot(n, d(Ju), d(s))],
                [aj.arm_along(n, K, Ju), aj.arm_along(n, D, Ju), aj.arm_dot(n, Ju, s)], "arm_along, arm_dot")
    W = aj.arm_frequency_scale(n, Minv, K)
    A = aj.arm_state_matrix(n, Minv, K, D, W)
    cA = d([0.0] * (4 * n * n))
    lib.arm_state_matrix(n, d(Minv), d(K), d(D), W, cA)
    assert_bits(cA, A, "arm_state_matrix")
    Ms = [aj.arm_dot(n, Mt[i * n:(i + 1) * n], s) for i in range(n)]
    e = aj.arm_equilibrium(n, K, Ju, Ms, F, acc)
    ce = d([0.0] * n)
    lib.arm_equilibrium(n, d(K), d(Ju), d(Ms), F, acc, ce)
    assert_bits(ce, e, "arm_equilibrium")
    m = 2 * n
    P = [x for row in S.expm([A[i * m:(i + 1) * m] for i in range(m)], h) for x in row]
    cP = d([0.0] * (m * m))
    lib.expm(m, d(A), h, cP)
    assert_bits(cP, P, f"expm of the {m} x {m} arm matrix")
    rnd = random.Random(seed + 1)
    dq, dqd = [rnd.uniform(-1e-2, 1e-2) for _ in range(n)], [rnd.uniform(-0.1, 0.1) for _ in range(n)]
    q1, qd1 = aj.arm_propagate(n, P, s, e, W, 0.01, 0.05, 0.0105, 0.05, dq, dqd)
    cq, cqd = d(dq), d(dqd)
    lib.arm_propagate(n, d(P), d(s), d(e), W, 0.01, 0.05, 0.0105, 0.05, cq, cqd)
    assert_bits(list(cq) + list(cqd), q1 + qd1, "arm_propagate")
    a = aj.arm_acceleration(n, Minv, K, D, Ju, s, dq, dqd, 0.01, 0.05, F)
    assert_bits([lib.arm_acceleration(n, d(Minv), d(K), d(D), d(Ju), d(s), d(dq), d(dqd), 0.01, 0.05, F)], [a],
                "arm_acceleration")


def _bad_arms():
    M, K, D, Ju, s = padded(3, *arm(7, 3))
    cases = {"n": (8, M, K, D, Ju, s, 0.0), "n0": (0, M, K, D, Ju, s, 0.0)}
    Ma = list(M)
    Ma[0 * N + 1] += 1e-9
    cases["asymmetric"] = (3, Ma, K, D, Ju, s, 0.0)
    cases["K"] = (3, M, [K[0], 0.0] + K[2:], D, Ju, s, 0.0)
    cases["D"] = (3, M, K, [D[0], D[1], -1.0] + D[3:], Ju, s, 0.0)
    cases["m_t"] = (3, M, K, D, Ju, s, -0.5)
    cases["J_u"] = (3, M, K, D, [0.0] * N, s, 0.0)
    Mz = list(M)
    Mz[2 * N + 2] = -5.0
    cases["indefinite"] = (3, Mz, K, D, Ju, s, 0.0)
    cases["s"] = (3, M, K, D, Ju, [2.0 * x for x in s], 0.0)
    tiny = [0.0, 5e-324, 0.0] + [0.0] * (N - 3)            # a subnormal J_u (the divisor of T^-1, R7)
    cases["J_u subnormal"] = (3, M, K, D, tiny, [0.0, 1.0, 0.0] + [0.0] * (N - 3), 0.0)
    small = [1e-170, -2e-170, 0.0] + [0.0] * (N - 3)        # normal, but J_u M^-1 J_u^T underflows
    cases["J_u M^-1 J_u^T subnormal"] = (3, M, K, D, small, [0.0] * N, 0.0)
    return cases


@pytest.mark.parametrize("case", list(_bad_arms()))
def test_arm_check_gives_the_python_message(lib, case):
    n, M, K, D, Ju, s, m_t = _bad_arms()[case]
    msg = aj.arm_check(n, M, K, D, Ju, s, m_t)
    assert msg is not None
    buf, size = pc.msg_buffer()
    d = pc.doubles
    assert lib.arm_check(n, d(M), d(K), d(D), d(Ju), d(s), m_t, buf, size) == 1
    assert buf.value.decode() == msg


def test_arm_check_passes_a_good_arm(lib):
    M, K, D, Ju, s = padded(3, *arm(7, 3))
    buf, size = pc.msg_buffer()
    d = pc.doubles
    assert aj.arm_check(3, M, K, D, Ju, s, 0.75) is None
    assert lib.arm_check(3, d(M), d(K), d(D), d(Ju), d(s), 0.75, buf, size) == 0 and buf.value == b""


def _c_state(a: pc.ArmStepper) -> list:
    r, law = a.r, a.r.law
    return [r.x_r, r.v_r, r.F, r.t_detect, r.t_react, law.t_brake, law.xb, law.vb, law.t_stop, r.n_substeps,
            r.n_rhs, r.n_events] + list(a.dq)[:a.n] + list(a.dqd)[:a.n]


@pytest.mark.parametrize("n,reading,h,m_t,late", [(7, 0, 1e-3, 0.0, False), (6, 1, 0.012, 0.75, True),
                                                  (2, 0, 0.02, 0.0, True)])
def test_robot_arm_run_bit_identical(lib, n, reading, h, m_t, late):
    """The RobotArm FMU class and the C core over a run with a force pulse, the sensor trip (tripped at 0.3 s and
    seen at the next step: late for the sampled reading's scan at 0.304 s and for the 0.02 s step), braking and
    standstill: every output and the hidden state identical at every step."""
    py, f = _arm_fmus(lib, n, m_t, reading)
    buf, size = pc.msg_buffer()

    def check(t):
        for name in pc.ARM_OUTPUTS:
            assert bits(getattr(f, name)) == bits(getattr(py, name)), \
                f"t = {t!r}: {name}: C {getattr(f, name)!r} != Python {getattr(py, name)!r}"
        assert_bits(_c_state(f.model), py._model.state(), f"t = {t!r}: hidden state")

    check(0.0)
    t, k = 0.0, 0
    warned = False
    while t < 1.0:
        F = 40.0 * math.sin(60.0 * (t - 0.3)) ** 2 if 0.3 <= t < 0.35 else (3.0 if t >= 0.35 else 0.0)
        sensor = t >= 0.31
        t_sensor = 0.3 if sensor else -1.0
        py.F_robot, py.sensor, py.t_sensor = F, sensor, t_sensor
        assert py.do_step(t, h)
        assert lib.RobotArmFmu_do_step(C.byref(f), t, h, F, int(sensor), t_sensor, buf, size) == 0, buf.value
        warned = warned or bool(f.warning)
        k += 1
        t = k * h
        check(t)
    assert f.braking and f.t_standstill > 0.0 and warned == late
    assert f.model.n == n and f.m_u > 0.0


# ------------------------------------------------------------------------------ the interface model (R7)-(R9)
@EXAMPLES
@given(seeds, joints, st.floats(0.0, 3.0), st.floats(-200.0, 200.0))
def test_arm_interface_functions(lib, seed, n, m_t, F):
    """arm_pivot, arm_to_flange, arm_from_flange, arm_flange_rate and arm_interface_model bit for bit; and what
    they mean: T^-1 T = I (to rounding), and the model's z' at a state is the arm's own (R1): the velocity rows
    give the TCP's acceleration arm_acceleration, b_1 = -1 / m_u."""
    M, K, D, Ju, s = arm(seed, n)
    d = pc.doubles
    Mt = aj.arm_tool_inertia(n, M, Ju, m_t)
    Minv = aj.arm_inverse(n, aj.arm_cholesky(n, Mt)[0])
    r = aj.arm_pivot(n, Ju)
    assert lib.arm_pivot(n, d(Ju)) == r and all(abs(Ju[r]) >= abs(x) for x in Ju)
    rnd = random.Random(seed + 2)
    dq, dqd = [rnd.uniform(-1e-2, 1e-2) for _ in range(n)], [rnd.uniform(-0.1, 0.1) for _ in range(n)]
    p = aj.arm_to_flange(n, Ju, r, dq)
    cp = d([0.0] * n)
    lib.arm_to_flange(n, d(Ju), r, d(dq), cp)
    assert_bits(cp, p, "arm_to_flange")
    back = aj.arm_from_flange(n, Ju, r, p)
    cb = d([0.0] * n)
    lib.arm_from_flange(n, d(Ju), r, d(p), cb)
    assert_bits(cb, back, "arm_from_flange")
    assert back == pytest.approx(dq, rel=1e-12, abs=1e-15)
    g = aj.arm_flange_rate(n, Minv, Ju, r, dqd)
    cg = d([0.0] * n)
    lib.arm_flange_rate(n, d(Minv), d(Ju), r, d(dqd), cg)
    assert_bits(cg, g, "arm_flange_rate")
    A, B, b = aj.arm_interface_model(n, Minv, K, D, Ju, s, r)
    m = 2 * n
    cA, cB, cbv = d([0.0] * (m * m)), d([0.0] * (2 * m)), d([0.0] * m)
    lib.arm_interface_model(n, d(Minv), d(K), d(D), d(Ju), d(s), r, cA, cB, cbv)
    assert_bits(list(cA) + list(cB) + list(cbv), A + B + b, "arm_interface_model")
    assert b[1] == pytest.approx(-1.0 / aj.arm_effective_mass(n, Minv, Ju), rel=1e-12)
    pd = aj.arm_to_flange(n, Ju, r, dqd)
    z = [x for k in range(n) for x in (p[k], pd[k])]
    x_c, v_c = 0.01, 0.05
    zdot = [sum(A[i * m + j] * z[j] for j in range(m)) + B[2 * i] * x_c + B[2 * i + 1] * v_c + b[i] * F
            for i in range(m)]
    a_r = aj.arm_acceleration(n, Minv, K, D, Ju, s, dq, dqd, x_c, v_c, F)
    scale = sum(abs(A[m + j] * z[j]) for j in range(m)) + abs(B[2] * x_c) + abs(B[3] * v_c) + abs(b[1] * F)
    assert abs(zdot[1] - a_r) <= 1e-12 * scale
    assert zdot[0::2] == pytest.approx(pd, rel=1e-12, abs=1e-15)


def _arm_fmus(lib, n, m_t, reading, which="random", law=None):
    """The RobotArm FMU class (initialized) and the C core of the same arm: ``which`` "random" (n joints), "panda"
    (tests/panda_arm.py, n = 7) or "table3" (n = 1: Table 3's robot, eq 11); ``law``: a_c, d_c, V_c, DT (else
    the FMU's defaults, fig5's)."""
    from eecosim.fmus.robot_arm import RobotArm

    if which == "panda":
        from tests import panda_arm as P
        M, K, D, Ju, s = padded(n, list(P.M), P.K, P.D, P.J_U, P.S)
    elif which == "table3":
        from eecosim.models.scenarios import scenario
        q = scenario("fig5").params
        M, K, D, Ju, s = padded(1, [q.m_r], [q.k_r], [q.c_r], [1.0], [1.0])
    else:
        M, K, D, Ju, s = padded(n, *arm(11 + n, n))
    py = RobotArm(instance_name="arm")
    py.n, py.m_t, py.reading = n, m_t, reading
    for k, x in (law or {}).items():
        setattr(py, k, float(x))
    for k, x in zip([f"M_{i}_{j}" for i in range(N) for j in range(N)], M):
        setattr(py, k, x)
    for name, v in zip(("K", "D", "J_u", "s"), (K, D, Ju, s)):
        for i, x in enumerate(v):
            setattr(py, f"{name}_{i}", x)
    py.setup_experiment(0.0, None, None)
    py.enter_initialization_mode()
    py.exit_initialization_mode()
    assert py._error is None, py._error
    p = pc.Params()
    buf, size = pc.msg_buffer()
    assert lib.eecosim_scenario(b"fig5", C.byref(p), None, None, None, buf, size) == 0
    for k, x in (law or {}).items():
        setattr(p, k, float(x))
    f = pc.RobotArmFmu()
    d = pc.doubles
    assert lib.RobotArmFmu_initialize(C.byref(f), C.byref(p), n, d(M), d(K), d(D), d(Ju), d(s), m_t, reading,
                                      py.T_scan, py.scan_phase, py.h_max, 0.0, buf, size) == 0, buf.value
    return py, f


_IFM_OUT, _IFM_LIN = PD.IFM_IN, PD.IFM_N_IN     # the robot's ifm_* outputs: the command, the n-state model


@pytest.mark.parametrize("n,reading,h,m_t", [(7, 0, 0.012, 0.0), (3, 1, 1e-3, 0.75), (1, 0, 0.004, 0.0)])
def test_robot_arm_interface_run_bit_identical(lib, n, reading, h, m_t):
    """The RobotArm FMU class and the C core with the interface model: every ifm_* output (the command and the
    n-state model of 2n states) and the hidden state identical at every step, the steps alternating between the
    forced response (ifm_valid = 1, random ifm_dz) and the held force (ifm_valid = 0), through the sensor trip,
    braking and standstill."""
    py, f = _arm_fmus(lib, n, m_t, reading)
    buf, size = pc.msg_buffer()
    d = pc.doubles
    rnd = random.Random(n)

    def check(t):
        for name in pc.ARM_OUTPUTS:
            assert bits(getattr(f, name)) == bits(getattr(py, name)), (t, name)
        assert_bits(f.ifm_model, [getattr(py, x) for x in _IFM_OUT], f"t = {t!r}: ifm_* (command)")
        assert_bits(f.ifm_lin, [getattr(py, x) for x in _IFM_LIN], f"t = {t!r}: ifm_n, A, B, b, z")
        assert_bits(_c_state(f.model), py._model.state(), f"t = {t!r}: hidden state")

    check(0.0)
    assert f.ifm_lin[0] == 2 * n and f.ifm_model[0] == 0.0
    t, k, responses = 0.0, 0, 0
    while t < 1.0:
        F = 40.0 * math.sin(60.0 * (t - 0.3)) ** 2 if 0.3 <= t < 0.35 else (3.0 if t >= 0.35 else 0.0)
        sensor = t >= 0.31
        t_sensor = 0.3 if sensor else -1.0
        valid = 1.0 if k % 3 else 0.0
        dz = [rnd.uniform(-1e-4, 1e-4) for _ in range(2 * n)] + [0.0] * (2 * N - 2 * n)
        py.F_robot, py.sensor, py.t_sensor, py.ifm_valid = F, sensor, t_sensor, valid
        for i, x in enumerate(dz):
            setattr(py, f"ifm_dz_{i}", x)
        assert py.do_step(t, h)
        tr = C.c_double()
        assert lib.RobotArmFmu_do_step_until(C.byref(f), t, h, F, int(sensor), t_sensor, valid, d(dz), 0,
                                             C.byref(tr), buf, size) == 0, buf.value
        assert tr.value == t + h
        responses += valid == 1.0
        k += 1
        t = k * h
        check(t)
    assert f.braking and f.t_standstill > 0.0 and responses > 0


def test_robot_arm_refuses_a_bad_ifm_valid(lib):
    py, f = _arm_fmus(lib, 3, 0.0, 0)
    buf, size = pc.msg_buffer()
    py.ifm_valid = 0.5
    assert not py.do_step(0.0, 1e-3)
    dz = pc.doubles([0.0] * (2 * N))
    assert lib.RobotArmFmu_do_step_until(C.byref(f), 0.0, 1e-3, 0.0, 0, -1.0, 0.5, dz, 0, None, buf, size) == 1
    assert buf.value.decode() == ("Variable ifm_valid at t = 0.0 s: expected 1 (the end-effector's forced response "
                                  "ifm_dz_* over the step) or 0 (none) but was 0.5")
    assert py._error is not None and buf.value.decode() in py._error


def test_robot_arm_do_step_until_stops_at_the_breakpoints(lib):
    """RobotArmFmu_do_step_until (FMI 3.0's early return, C only): with stop_at_events = 0 RobotArmFmu_do_step
    byte for byte; with it a step without the forced response ends at the motion law's first breakpoint inside
    (end of acceleration V_c / a_c = 0.05 s, t_react, standstill), as the Robot's, and the stopped step continued
    to the step end is the whole step bit for bit (the exact propagation has a piece boundary there anyway); a
    step with the forced response never returns early."""
    buf, size = pc.msg_buffer()
    _, whole = _arm_fmus(lib, 4, 0.0, 0)
    _, split = _arm_fmus(lib, 4, 0.0, 0)
    _, zero = _arm_fmus(lib, 4, 0.0, 0)
    dz = pc.doubles([0.0] * (2 * N))
    tr = C.c_double()
    t, h, stops = 0.0, 0.003, []
    for k in range(150):          # 0 .. 0.45 s; the sensor trips at 0.3005 s (t_react 0.3165, standstill 0.3415)
        t = k * h
        trip = t >= 0.3
        F, t_s = 1.5 * math.sin(30 * t), (0.3005 if trip else -1.0)
        assert lib.RobotArmFmu_do_step(C.byref(whole), t, h, F, trip, t_s, buf, size) == 0
        assert lib.RobotArmFmu_do_step_until(C.byref(zero), t, h, F, trip, t_s, 0.0, dz, 0, C.byref(tr), buf,
                                             size) == 0
        assert tr.value == t + h and bytes(zero) == bytes(whole)
        tt = t
        while True:
            assert lib.RobotArmFmu_do_step_until(C.byref(split), tt, t + h - tt, F, trip, t_s, 0.0, dz, 1,
                                                 C.byref(tr), buf, size) == 0
            if tr.value == t + h:
                break
            assert tt < tr.value < t + h
            stops.append(tr.value)
            tt = tr.value
        for name in pc.ARM_OUTPUTS:
            assert bits(getattr(split, name)) == bits(getattr(whole, name)), (t, name)
        assert_bits(_c_state(split.model), _c_state(whole.model)[:9] + _c_state(split.model)[9:12] +
                    _c_state(whole.model)[12:], f"t = {t!r}: hidden state (the substep counts differ)")
    assert stops == [0.05, 0.3005 + 0.016, 0.3005 + 0.016 + 0.05 / 2.0]
    assert stops[1] == whole.t_react and stops[2] == whole.t_standstill
    # with the forced response (ifm_valid = 1) a step over a breakpoint is not cut
    _, g = _arm_fmus(lib, 4, 0.0, 0)
    assert lib.RobotArmFmu_do_step_until(C.byref(g), 0.048, 0.004, 0.0, 0, -1.0, 1.0, dz, 1, C.byref(tr), buf,
                                         size) == 0
    assert tr.value == 0.048 + 0.004


class _ArmIfmPair:
    """One co-simulation with the interface coupling (Gauss-Seidel, end-effector first, the ifm_* variables wired
    by name) of the RobotArm of ``n`` random joints (R0 tool m_t with the rigid end-effector) twice: the pythonfmu
    classes RobotArm / BistableEndEffectorIfm (RigidEndEffectorIfm) in-process and the C FMU cores RobotArmFmu /
    BistableIfmFmu (RigidIfmFmu)."""

    def __init__(self, lib, name, n, which, **overrides):
        from eecosim.fmus._base import OBSTACLE_PARAMETERS
        from eecosim.fmus.bistable_end_effector import PARAMETERS as BP
        from eecosim.fmus.interface_fmus import BistableEndEffectorIfm, RigidEndEffectorIfm
        from eecosim.fmus.rigid_end_effector import PARAMETERS as RP
        from eecosim.models.scenarios import scenario
        from tests.native.test_physics_diff import _Pair

        self.lib = lib
        self.sc = sc = scenario(name, **overrides)
        p = sc.params
        self.rigid = sc.configuration == "rigid"
        EP = (RP if self.rigid else BP) + OBSTACLE_PARAMETERS
        self.py_ee = (RigidEndEffectorIfm if self.rigid else BistableEndEffectorIfm)(instance_name="ee")
        self.py_robot, self.c_robot = _arm_fmus(lib, n, float(p.m_t) if self.rigid else 0.0, 0, which,
                                                {k: getattr(p, k) for k in ("a_c", "d_c", "V_c", "DT")})
        self.c_ee_p = _Pair._c_params(self, "fig4" if self.rigid else "fig5", {k: getattr(p, k) for k in EP})
        for k in EP:
            setattr(self.py_ee, k, int(p.obstacle) if k == "obstacle" else float(getattr(p, k)))
        self.py_ee.setup_experiment(0.0, None, None)
        self.py_ee.enter_initialization_mode()
        for k in ("x_r", "v_r", "a_r") + PD.IFM_IN + PD.IFM_N_IN:
            setattr(self.py_ee, k, getattr(self.py_robot, k))
        self.py_ee.exit_initialization_mode()
        assert self.py_ee._error is None
        self.c_ee = pc.RigidIfmFmu() if self.rigid else pc.BistableIfmFmu()
        self.buf, self.size = buf, size = pc.msg_buffer()
        cr = self.c_robot
        init = lib.RigidIfmFmu_initialize if self.rigid else lib.BistableIfmFmu_initialize
        assert init(C.byref(self.c_ee), C.byref(self.c_ee_p), self.py_ee.h_max, 0.0, cr.x_r, cr.v_r, cr.a_r, buf,
                    size) == 0, buf.value
        self.check(0.0)

    def step(self, t, h):
        lib, buf, size = self.lib, self.buf, self.size
        py_ee, py_r, c_ee, c_r = self.py_ee, self.py_robot, self.c_ee, self.c_robot
        for k in ("x_r", "v_r", "a_r") + PD.IFM_IN + PD.IFM_N_IN:
            setattr(py_ee, k, getattr(py_r, k))
        assert py_ee.do_step(t, h), py_ee._error
        do = lib.RigidIfmFmu_do_step_n if self.rigid else lib.BistableIfmFmu_do_step_n
        assert do(C.byref(c_ee), t, h, c_r.x_r, c_r.v_r, c_r.a_r, c_r.ifm_model, c_r.ifm_lin, buf, size) == 0, \
            buf.value
        py_r.F_robot, py_r.sensor, py_r.t_sensor = py_ee.F_robot_avg, py_ee.sensor, py_ee.t_sensor
        for k in PD.IFM_OUT + PD.IFM_N_OUT:
            setattr(py_r, k, getattr(py_ee, k))
        assert py_r.do_step(t, h), py_r._error
        e = c_ee.core
        assert lib.RobotArmFmu_do_step_until(C.byref(c_r), t, h, e.F_robot_avg, e.sensor, e.t_sensor, c_ee.ifm_valid,
                                             c_ee.ifm_dz, 0, None, buf, size) == 0, buf.value
        self.check(t + h)

    def check(self, t):
        e, r = self.c_ee, self.c_robot
        for obj, names, py in ((e.core, pc.RIGID_OUTPUTS if self.rigid else pc.BISTABLE_OUTPUTS, self.py_ee),
                               (e, PD.IFM_OUT, self.py_ee), (r, pc.ARM_OUTPUTS, self.py_robot)):
            PD.assert_named_same(obj, py, names, f"t = {t!r}: ")
        for cvals, names, py in ((r.ifm_model, PD.IFM_IN, self.py_robot), (r.ifm_lin, PD.IFM_N_IN, self.py_robot),
                                 (e.ifm_dz, PD.IFM_N_OUT, self.py_ee)):
            PD._assert_list_same(list(cvals), [getattr(py, k) for k in names], f"t = {t!r}: ifm variables")
        if self.rigid:
            q = e.ifm.m
            c_state = PD._c_state_rigid(e.core.model) + list(q.dz) + [q.dx, q.dv, q.valid]
        else:
            c_state = PD._c_state_ifm(e.core.model, e.ifm)
        PD._assert_list_same(c_state, self.py_ee._model.state(), f"t = {t!r}: ee hidden state")
        assert_bits(_c_state(r.model), self.py_robot._model.state(), f"t = {t!r}: robot hidden state")


@pytest.mark.parametrize("name,which,h,region", [("fig5", "panda", 12e-3, None), ("fig6", "panda", 1e-3, None),
                                                 ("fig4", "panda", 12e-3, None), ("fig5", "panda", 3e-3, "chest1"),
                                                 ("fig4", "panda", 3e-3, "hand1"), ("fig12", "table3", 12e-3, None)])
def test_robot_arm_interface_cosimulation_bit_identical(lib, name, which, h, region):
    """The interface coupling with the n-joint RobotArm (its 2n-state model: the Panda's 14 states, the contract's
    maximum; Table 3's robot as one joint): every output of both FMUs, the ifm_* variables and the complete hidden
    state identical at every step, through the contact (the wall, a transient body region), the sensor trip and
    braking. The obstacle stands where the command is 0.1 s into the cruise, not the scenarios' 0.8 s: 0.1 s of
    cruise covers the free flight, and 700 more steps of it at 1 ms would triple the cost of the Python side."""
    from eecosim.models.scenarios import commanded_position, scenario
    from tests.native.test_physics_diff import BODY_REGIONS

    from tests.panda_arm import REDUCED

    n = 1 if which == "table3" else 7
    over = {**(BODY_REGIONS[region] if region else {}), **(REDUCED if which == "panda" else {})}
    p = scenario(name, **over).params
    t_hit = p.V_c / p.a_c + 0.1
    pair = _ArmIfmPair(lib, name, n, which, **over, x_o=commanded_position(p, t_hit))
    assert pair.c_robot.ifm_lin[0] == 2 * n and pair.c_robot.ifm_model[0] == 0.0
    for k in range(int(round((t_hit + 0.25) / h))):
        pair.step(k * h, h)
    e = pair.c_ee
    assert e.ifm_valid == 1.0 and e.core.n_onsets >= 1 and (e.ifm.m.n if pair.rigid else e.ifm.n) == 2 * n
    assert (e.core.sensor and pair.c_robot.braking) == (region != "hand1")   # the free hand is pushed away first
