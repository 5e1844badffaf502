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
    from eecosim.fmus.robot_arm import RobotArm

    M, K, D, Ju, s = padded(n, *arm(11 + n, n))
    py = RobotArm(instance_name="arm")
    py.n, py.m_t, py.reading = n, m_t, reading
    for name, v in zip(("M", "K", "D", "J_u", "s"), (M, K, D, Ju, s)):
        count = N * N if name == "M" else N
        names = [f"M_{i}_{j}" for i in range(N) for j in range(N)] if name == "M" else \
            [f"{name}_{i}" for i in range(count)]
        for k, x in zip(names, v):
            setattr(py, k, x)
    py.setup_experiment(0.0, None, None)
    py.enter_initialization_mode()
    py.exit_initialization_mode()
    assert py._error is None, py._error
    p = pc.Params()
    buf, size = pc.msg_buffer()
    assert lib.eecosim_scenario(b"fig5", C.byref(p), None, None, None, buf, size) == 0
    f = pc.RobotArmFmu()
    d = pc.doubles
    assert lib.RobotArmFmu_initialize(C.byref(f), C.byref(p), n, d(M), d(K), d(D), d(Ju), d(s), m_t, reading,
                                      py.T_scan, py.scan_phase, py.h_max, 0.0, buf, size) == 0, buf.value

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
