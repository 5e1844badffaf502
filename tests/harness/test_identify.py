"""eecosim.engine.identify: the master identifies a receiver's interface model by rollback probing (mock
slaves: a mass-spring-damper robot following a ramp command, integrated finely; no FMUs)."""

from __future__ import annotations

import pytest

from eecosim.engine.algorithm import FixedStepAlgorithm
from eecosim.engine.identify import IDENTIFIED, PLANT_SAMPLES, fit_command, fit_plant, response_matrices
from eecosim.engine.slaves.base import MockSlave
from eecosim.engine.system import Connection, System, Component
from eecosim.engine.time import TICKS_PER_SECOND

M, K, C, V = 8.4, 2.3e5, 71.0, 0.05
H = 0.012


def _robot(can_save_state=True, vendor=False, early_at=None):
    """The robot in SI (force input F pushing back, outputs x_r, v_r), or ``vendor``: in mm and mm/s from a home at
    500 mm (x_mm, v_mm) with its force input in kN positive the other way (F_kN); ``early_at``: the step ends early
    there (FMI 3.0)."""
    def step(t, h, u, s):
        if early_at is not None and t < early_at < t + h:
            out = step(t, early_at - t, u, s)
            return ("early", early_at, out)
        n = 400
        dt = h / n
        x, v = s["x"], s["v"]
        F = -1e3 * u["F_kN"] if vendor else u["F"]

        def acc(tt, x, v):
            return (C * (V - v) + K * (V * tt - x) - F) / M
        for j in range(n):            # RK4
            tt = t + j * dt
            a1 = acc(tt, x, v)
            a2 = acc(tt + dt / 2, x + dt / 2 * v, v + dt / 2 * a1)
            a3 = acc(tt + dt / 2, x + dt / 2 * (v + dt / 2 * a1), v + dt / 2 * a2)
            a4 = acc(tt + dt, x + dt * (v + dt / 2 * a2), v + dt * a3)
            x, v = x + dt * (v + dt / 6 * (a1 + a2 + a3)), v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        s["x"], s["v"] = x, v
        return {"x_mm": 500.0 + 1e3 * x, "v_mm": 1e3 * v} if vendor else {"x_r": x, "v_r": v}

    if vendor:
        return MockSlave("robot", {"F_kN": 0.0}, {"x_mm": 500.0, "v_mm": 0.0}, step, {"x": 0.0, "v": 0.0},
                         can_save_state=can_save_state)
    return MockSlave("robot", {"F": 0.0}, {"x_r": 0.0, "v_r": 0.0}, step, {"x": 0.0, "v": 0.0},
                     can_save_state=can_save_state, might_return_early=early_at is not None)


def _ee():
    def step(t, h, u, s):
        s.setdefault("seen", []).append({n: u[n] for n in IDENTIFIED})
        return {"F": 3.0, "F_avg": 3.0}

    return MockSlave("ee", {"x_r": 0.0, "v_r": 0.0, **{n: 0.0 for n in IDENTIFIED}}, {"F": 0.0, "F_avg": 0.0}, step)


CONNS = [Connection("robot", "x_r", "ee", "x_r"), Connection("robot", "v_r", "ee", "v_r"),
         Connection("ee", "F", "robot", "F", coupling="interface", identify="robot.x_r, robot.v_r")]


VENDOR_CONNS = [Connection("robot", "x_mm", "ee", "x_r", gain=1e-3, offset=-0.5),
                Connection("robot", "v_mm", "ee", "v_r", gain=1e-3),
                Connection("ee", "F", "robot", "F_kN", coupling="interface", identify="robot.x_mm, robot.v_mm",
                           gain=1e-3, negate=True)]


def _run(robot, n=3, conns=CONNS):
    slaves = {"ee": _ee(), "robot": robot}
    h = round(H * TICKS_PER_SECOND)
    alg = FixedStepAlgorithm(slaves, conns, algorithm="gauss-seidel", order=["ee", "robot"], base_ticks=h)
    alg.tell_slaves()
    alg.setup()
    alg.initialize(0)
    for k in range(n):
        alg.do_step(k * h, h)
    return alg, slaves


def test_the_closed_forms_invert_the_model():
    taus = (H / 2, H)
    responses = [100.0 * response_matrices(M, K, C, tau)[1] for tau in taus]
    assert fit_plant(taus, responses) == pytest.approx((M, K, C), rel=1e-9)
    mats = [response_matrices(M, K, C, tau)[0] for tau in taus]
    z0 = [0.001, 0.02, 0.0012, 0.05, -2.0]            # x, v, x_c, v_c, a_c
    ends = [(E @ z0)[:2] for E in mats]
    assert fit_command(mats, z0[:2], ends) == pytest.approx(z0[2:], rel=1e-9)


def test_the_master_identifies_plant_and_command_and_leaves_the_robot_unchanged():
    alg, slaves = _run(_robot())
    rec = alg.interface[0]
    assert rec["used"] and rec["identified"]["position"] == "x_r" and rec["probe_steps"] == 2 * 3 + 2 + 3 * PLANT_SAMPLES
    # the plant's fit: one mass is exact (to the mock's RK4), the responses to +F and -F mirror each other
    assert rec["fit"]["states"] == 2 and rec["fit"]["residual"] < 1e-6 and rec["fit"]["linearity"] < 1e-9
    assert not rec["fit"]["poor"] and alg.late_fallbacks == []
    assert (rec["plant"]["m"], rec["plant"]["k"], rec["plant"]["c"]) == pytest.approx((M, K, C), rel=1e-6)
    last = slaves["ee"].state["seen"][-1]
    assert last["ifm_m"] == pytest.approx(M, rel=1e-6) and last["ifm_t_next"] == -1.0
    assert last["ifm_x_c"] == pytest.approx(V * 2 * H, rel=1e-6) and last["ifm_v_c"] == pytest.approx(V, rel=1e-6)
    assert abs(last["ifm_a_c"]) < 1e-6
    # the probes were rolled back: the robot ran the real steps only, with the averaged force
    free = _robot()
    st = {"x": 0.0, "v": 0.0}
    for k in range(3):
        free._step(k * H, H, {"F": 3.0}, st)   # Gauss-Seidel: the end-effector's averaged force of the same step
    assert slaves["robot"].state["x"] == pytest.approx(st["x"], rel=1e-12)


def _identified(alg, slaves):
    rec = alg.interface[0]
    seen = slaves["ee"].state["seen"][-1]
    return (rec["plant"]["m"], rec["plant"]["k"], rec["plant"]["c"],
            *(seen[n] for n in ("ifm_x_c", "ifm_v_c", "ifm_a_c")))


def test_through_gain_offset_and_negation_the_model_is_the_one_in_si():
    """The same robot in mm from a 500 mm home, mm/s and kN positive forward: the master maps the probe force into
    its input and its outputs back as the end-effector gets them, so the model is the SI one."""
    alg, slaves = _run(_robot(vendor=True), conns=VENDOR_CONNS)
    rec = alg.interface[0]
    assert rec["used"] and rec["maps"] == {"force": [-1e-3, 0.0], "position": [1e-3, -0.5], "velocity": [1e-3, 0.0]}
    si_alg, si_slaves = _run(_robot())
    assert _identified(alg, slaves) == pytest.approx(_identified(si_alg, si_slaves), rel=1e-9, abs=1e-8)   # a_c: 0 to round-off
    assert _identified(alg, slaves)[:3] == pytest.approx((M, K, C), rel=1e-6)
    # and the robot got the averaged force as it takes it: 3 N pushing back = -0.003 kN
    assert slaves["robot"].values["F_kN"] == pytest.approx(-3e-3, rel=1e-15)


def test_a_probe_step_that_ends_early_is_continued():
    """An FMI 3.0 robot that ends a step early (here inside the third step) is probed to the step end all the
    same: the model is the one of a robot that does not."""
    t_e = 2.5 * H
    alg, slaves = _run(_robot(early_at=t_e))
    plain_alg, plain_slaves = _run(_robot())
    assert alg.early_points and alg.early_points[0][1] == pytest.approx(t_e)
    assert alg.interface[0]["used"] and alg.interface[0]["probe_steps"] > plain_alg.interface[0]["probe_steps"]
    assert _identified(alg, slaves)[:3] == pytest.approx(_identified(plain_alg, plain_slaves)[:3], rel=1e-9)


def test_without_state_save_restore_it_falls_back_with_a_note():
    alg, slaves = _run(_robot(can_save_state=False), n=1)
    rec = alg.interface[0]
    assert not rec["used"] and "needs it to get/set its state" in rec["note"]
    assert slaves["ee"].state["seen"][-1]["ifm_m"] == 0.0


def test_the_option_is_checked():
    s = System(name="x", components=[Component("ee", "a.fmu"), Component("robot", "b.fmu")], step=1e-3,
               stop_time=1e-3, connections=[Connection("ee", "F", "robot", "F", coupling="averaged",
                                                       identify="robot.x_r, robot.v_r"),
                                            Connection("ee", "G", "robot", "G", coupling="interface",
                                                       identify="robot.x_r")])
    problems = " ".join(p for _, p in s.problems())
    assert problems.count("identify must read 'robot.position, robot.velocity'") == 2


# the two-mass robot of tests/vendor/scan_cases.py (TWO_MASS): a 1 kg flange on a 2e6 N/m, 140 N.s/m spring to a
# 7.4 kg link on the drive (Table 3's k_r, c_r)
M_F, M_M, K_G, C_G = 1.0, 7.4, 2e6, 140.0


def _two_mass_robot():
    def step(t, h, u, s):
        n = max(1, round(h / 2e-5))
        dt = h / n
        y = [s["xm"], s["vm"], s["x"], s["v"]]
        F = u["F"]

        def rhs(tt, y):
            fg = K_G * (y[0] - y[2]) + C_G * (y[1] - y[3])
            return [y[1], (C * (V - y[1]) + K * (V * tt - y[0]) - fg) / M_M, y[3], (fg - F) / M_F]
        for j in range(n):            # RK4
            tt = t + j * dt
            k1 = rhs(tt, y)
            k2 = rhs(tt + dt / 2, [a + dt / 2 * b for a, b in zip(y, k1)])
            k3 = rhs(tt + dt / 2, [a + dt / 2 * b for a, b in zip(y, k2)])
            k4 = rhs(tt + dt, [a + dt * b for a, b in zip(y, k3)])
            y = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]
        s["xm"], s["vm"], s["x"], s["v"] = y
        return {"x_r": y[2], "v_r": y[3]}

    return MockSlave("robot", {"F": 0.0}, {"x_r": 0.0, "v_r": 0.0}, step, {"xm": 0.0, "vm": 0.0, "x": 0.0, "v": 0.0},
                     can_save_state=True)


def test_a_fit_outside_its_tolerance_is_a_fallback_warned_and_refused_under_strict():
    """A two-mass robot and a source that takes only the one-mass model: one mass leaves half the probe response
    unexplained (the two-mass chain would fit it, but the source has no n-state inputs), so the run goes on with
    it as a fallback -- a warning naming the connection and the residual -- and strict refuses it."""
    from eecosim.engine.errors import FallbackRefused
    from eecosim.engine.identify import FIT_TOL

    alg, slaves = _run(_two_mass_robot(), n=1)
    fit = alg.interface[0]["fit"]
    assert fit["poor"] and fit["states"] == 2 and fit["residual"] > 100 * FIT_TOL
    assert fit["residual_two_masses"] < 1e-6       # what a source with the n-state inputs would have got
    (f,) = alg.late_fallbacks
    assert f.where == "connection ee.F -> robot.F" and "does not take an n-state model of 4 states" in f.reason
    assert alg.warnings and alg.warnings[0][1] == f.message()
    slaves = {"ee": _ee(), "robot": _two_mass_robot()}
    h = round(H * TICKS_PER_SECOND)
    alg = FixedStepAlgorithm(slaves, CONNS, algorithm="gauss-seidel", order=["ee", "robot"], base_ticks=h)
    alg.strict = True
    alg.tell_slaves()
    alg.setup()
    alg.initialize(0)
    with pytest.raises(FallbackRefused, match="one-mass model's residual"):
        alg.do_step(0, h)
    assert "seen" not in slaves["ee"].state      # refused before the source stepped


def test_the_fits_run_with_one_blas_thread_and_the_count_is_given_back(monkeypatch):
    """Several BLAS threads on 2 shared cores made the fits' small matrix exponentials 10-20x slower: every
    OpenBLAS loaded (numpy's and scipy's) is at one thread while the identifier works, at its own count after."""
    import eecosim.engine.identify as identify
    from eecosim.engine import blas

    import scipy.linalg  # noqa: F401  (both OpenBLAS copies loaded)
    libs = blas.libraries()
    if not libs:
        pytest.skip("no OpenBLAS in this process (numpy/scipy built on another BLAS)")
    keep = blas.thread_counts()
    seen = []
    fit = identify.fit_plant
    monkeypatch.setattr(identify, "fit_plant", lambda *a, **k: (seen.append(blas.thread_counts()), fit(*a, **k))[1])
    try:
        for _, set_threads in libs:
            set_threads(2)
        alg, _ = _run(_robot(), n=1)
        assert seen == [[1] * len(libs)] and blas.thread_counts() == [2] * len(libs)
    finally:
        for (_, set_threads), n in zip(libs, keep):
            set_threads(n)
    assert alg.identifiers[0].plant == pytest.approx((M, K, C), rel=1e-6)


def test_the_missed_response_is_carried_only_with_a_decaying_model():
    """D (the response the robot misses inside each step) is the model's own propagation: a chain of positive
    masses, springs and dampers decays, the same chain with a negative damper does not."""
    from eecosim.engine.identify import chain_model, missed_propagators, not_decaying
    import numpy as np

    A, _, b = chain_model([1.0, 7.4], [2e6, 2.3e5], [140.0, 71.0])
    assert not_decaying(A) is None
    Phi, G = missed_propagators(A, b, 0.003)
    assert max(abs(np.linalg.eigvals(Phi))) < 1.0
    # a held force over 3 ms: the flange pushed back, the exact response of the 2 masses from rest
    assert G[0] < 0.0 and np.allclose(Phi @ G + G, missed_propagators(A, b, 0.006)[1], rtol=1e-12, atol=0.0)
    A, _, _ = chain_model([1.0, 7.4], [2e6, 2.3e5], [-140.0, 71.0])
    assert "not asymptotically stable" in not_decaying(A)


def test_the_two_mass_fit_reaches_the_servo_when_the_one_mass_fit_leaves_it_at_nothing():
    """At a 6 ms step the one-mass fit of the two-mass vendor robot comes out with k = 1e-4 N/m (7.17 kg, 103
    N.s/m): the chain's servo started there stayed within e^20 of it, 4.8e4 N/m at most, and the fit ended at a
    residual of 1.2e-3, outside the tolerance (a warned fallback). Started also at the window's rate, it finds the
    robot: 1 kg on 2e6 N/m and 140 N.s/m to 7.4 kg on the servo's 2.3e5 N/m and 71 N.s/m."""
    from eecosim.engine.blas import one_thread
    from eecosim.engine.identify import F_PROBE, FIT_TOL, chain_forced, fit_chain

    truth = (1.0, 7.4, 2e6, 2.3e5, 140.0, 71.0)
    dt = 0.006 / PLANT_SAMPLES
    data = F_PROBE * chain_forced(truth, dt, PLANT_SAMPLES)
    with one_thread():
        params, e = fit_chain(dt, data, F_PROBE, (7.167376, 9.75e-05, 102.66))
    assert e < FIT_TOL * 1e-2 and params == pytest.approx(truth, rel=1e-6)
