"""The safe-speed envelope: the search (scan, bisection of every boundary), its inputs, and a real collision."""

import json

import pytest

from eecosim.cli import main
from eecosim.safety import envelope as env


def _fake_collision(calls):
    """Peak force 1000 V, except a safe island (100 N) for 0.4 <= V < 0.8 m/s: safe set [.., 0.3] + [0.4, 0.8]."""
    def collision(params, end_effector="bistable", engine="cosim", step=1e-3):
        v = params["V_c"]
        calls.append(v)
        f = 100.0 if 0.4 <= v < 0.8 else 1000.0 * v
        return {"peak_contact_force": f, "peak_robot_force": f / 10, "mode": 2 if f == 100.0 else 1,
                "t_contact": 1.0, "a_t_min_g": -1.0, "a_t_max_g": 2.0}
    return collision


def test_search_refines_every_boundary_and_reports_the_first(monkeypatch):
    calls = []
    monkeypatch.setattr(env, "collision", _fake_collision(calls))
    r = env.envelope_task({"end_effector": "bistable", "obstacle": "wall", "limit_N": 300.0}, rel_tol=0.005)
    assert r["v_max"] == pytest.approx(0.3, rel=0.005) and r["v_max"] <= 0.3
    (a0, b0), (a1, b1) = r["safe_intervals"]
    assert a0 == 0.01 and b0 == r["v_max"]
    assert a1 == pytest.approx(0.4, rel=0.005) and a1 >= 0.4
    assert b1 == pytest.approx(0.8, rel=0.005) and b1 < 0.8
    assert not r["capped"] and r["mode"] == 1 and r["peak_contact_force"] <= 300.0
    assert "not an interval" in r["note"]
    assert r["runs"] == len(set(calls)) and r["runs"] < 14 + 3 * 9   # scan + three bisections, nothing rerun


def test_unsafe_at_the_lowest_speed_and_safe_everywhere(monkeypatch):
    monkeypatch.setattr(env, "collision", _fake_collision([]))
    low = env.envelope_task({"end_effector": "bistable", "obstacle": "wall", "limit_N": 5.0})
    assert low["v_max"] == 0.0 and low["mode"] is None and "unsafe already at the lowest speed" in low["note"]
    high = env.envelope_task({"end_effector": "bistable", "obstacle": "wall", "limit_N": 5000.0})
    assert high["v_max"] == 2.0 and high["capped"]


def test_transient_contact_with_the_skull_is_not_permitted(monkeypatch):
    monkeypatch.setattr(env, "collision", lambda *a, **k: pytest.fail("no simulation for a forbidden contact"))
    r = env.envelope_task({"end_effector": "rigid", "obstacle": "skull", "limit_N": 0.0})
    assert r["v_max"] == 0.0 and r["runs"] == 0 and "not permitted" in r["note"]


def test_limits_pressure_and_annex():
    assert env.obstacle("chest").limit_N == 280.0
    assert env.obstacle("chest:clamped").limit_N == 140.0
    # 2 cm^2 of chest: 2 x 120 N/cm^2 x 2 cm^2 = 480 N transient (> 280: the force applies); 1 cm^2: 240 N
    assert env.obstacle("chest", area_cm2=2.0).limit_N == 280.0
    assert env.obstacle("chest", area_cm2=1.0).limit_N == 240.0
    p = env.check_sets({}, "rigid")
    a = env.annex(env.obstacle("chest"), p)
    assert a["v_annex"] == pytest.approx(0.65, abs=0.005)   # the worked example of iso-ts-15066.md


@pytest.mark.parametrize("spec, kw, message", [
    ("nose", {}, "unknown body region 'nose'"),
    ("wall", {}, "needs? .*--limit|give one with --limit"),
    ("chest", {"area_cm2": -1.0}, "area must be a finite number > 0"),
    ("chest", {"limit_N": float("nan")}, "limit must be a finite number > 0"),
])
def test_bad_obstacles(spec, kw, message):
    with pytest.raises(env.EnvelopeError, match=message):
        env.obstacle(spec, **kw)


def test_bad_sets_and_ranges():
    with pytest.raises(env.EnvelopeError, match="V_c.*set by the envelope itself"):
        env.check_sets({"V_c": 0.1}, "bistable")
    with pytest.raises(env.EnvelopeError, match="k_b must be > 0"):
        env.check_sets({"k_b": -1.0}, "bistable")
    with pytest.raises(env.EnvelopeError, match="0 < V_lo < V_hi"):
        env.check_range(0.5, 0.1, 10, 0.01)


@pytest.mark.parametrize("argv, message", [
    (["envelope", "--obstacle", "nose"], "unknown body region 'nose'"),
    (["envelope", "--obstacle", "wall"], "--limit"),
    (["envelope", "--set", "k_b=-3"], "k_b must be > 0"),
    (["envelope", "--range", "0.1"], "--range expects LO:HI"),
])
def test_cli_refuses_bad_input_before_any_simulation(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "e")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "e").exists()


def test_real_envelope_against_the_wall(tmp_path, capsys):
    """The bi-stable end-effector against the paper's wall with a 300 N limit: the boundary found by bisection
    separates a collision within the limit from one above it, and lies where the slider reaches its back end-stop
    before the robot stands still (mode 3, Fig. 6's mode at 0.25 m/s)."""
    code = main(["envelope", "--obstacle", "wall", "--limit", "300", "--range", "0.1:0.4", "--scan", "4",
                 "--tol", "0.01", "--out", str(tmp_path / "e"), "--workers", "1", "--no-progress", "--json"])
    assert code == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert 0.2 < row["v_max"] < 0.4 and row["mode"] == 3
    (lo, hi), = row["safe_intervals"]
    assert lo == 0.1 and hi == row["v_max"]
    above = min(s for s in row["samples"] if s[0] > row["v_max"])
    assert above[0] <= row["v_max"] * 1.01 and above[1] > 300.0 >= row["peak_contact_force"]
    for f in ("envelope.json", "envelope.md", "envelope_bars.png", "envelope_peaks.png", "points.jsonl"):
        assert (tmp_path / "e" / f).is_file()


def test_body_regions_rigid_tool_against_annex_and_the_mechanism_clamped(monkeypatch):
    """Against the hand the rigid tool's impact (pi sqrt(mu/k) = 8.6 ms) is shorter than a quarter period of
    the robot on its drive (9.5 ms): nearly the free collision of Annex A.3, so the simulated safe speed is the
    formula's 1.36 m/s within 2 %. Clamped, the drive keeps pressing for DT after detection: the rigid tool's
    safe speed falls far below the formula's, and the bi-stable mechanism's 30 mm stroke absorbs that travel
    (several times the rigid tool's safe speed). The native FMUs keep it quick."""
    monkeypatch.setenv("EECOSIM_FMUS", "native")
    rigid = env.envelope_task({"end_effector": "rigid", "obstacle": "hand", "limit_N": 280.0},
                              v_lo=0.8, v_hi=2.0, n_scan=3, rel_tol=0.005)
    assert rigid["v_max"] == pytest.approx(rigid["v_annex"], rel=0.02)
    assert rigid["v_annex"] == pytest.approx(1.363, abs=0.001)
    clamped = {ee: env.envelope_task({"end_effector": ee, "obstacle": "hand:clamped", "limit_N": 140.0},
                                     v_lo=0.02, v_hi=0.6, n_scan=4, rel_tol=0.02) for ee in ("rigid", "bistable")}
    assert clamped["rigid"]["v_max"] < 0.5 * clamped["rigid"]["v_annex"]
    assert clamped["bistable"]["v_max"] > 3 * clamped["rigid"]["v_max"]


def test_explicit_body_region_and_damping(monkeypatch):
    """``k_o=...,m_o=...[:clamped]`` is a body region of explicit stiffness and mass (with --limit); ``--set c_o``
    damps it: the collisions get exactly those parameters, and the annex speed is the formula's for them."""
    seen = []

    def collision(params, end_effector="bistable", engine="cosim", step=1e-3):
        seen.append(dict(params))
        return {"peak_contact_force": 1000.0 * params["V_c"], "peak_robot_force": 1.0, "mode": 1, "t_contact": 1.0}

    monkeypatch.setattr(env, "collision", collision)
    ob = env.obstacle("k_o=30000,m_o=5:clamped", limit_N=150.0)
    assert (ob.spec, ob.contact, ob.limit_N) == ("k_o=30000,m_o=5:clamped", "clamped", 150.0)
    r = env.envelope_task({"end_effector": "rigid", "obstacle": ob.spec, "limit_N": 150.0, "c_o": 40.0},
                          n_scan=4)
    assert {(s["obstacle"], s["k_o"], s["m_o"], s["c_o"]) for s in seen} == {(2.0, 30000.0, 5.0, 40.0)}
    assert r["v_max"] == pytest.approx(0.15, rel=0.005)
    assert r["v_annex"] == pytest.approx(150.0 / (9.15 * 30000.0) ** 0.5)


@pytest.mark.parametrize("spec, kw, message", [
    ("k_o=-5,m_o=2", {"limit_N": 100.0}, "k_o must be a finite number > 0 \\[N/m\\], got -5.0"),
    ("k_o=5e4,m_o=nan", {"limit_N": 100.0}, "m_o must be a finite number > 0 \\[kg\\], got nan"),
    ("k_o=5e4", {"limit_N": 100.0}, "give m_o"),
    ("k_o=5e4,m_o=2", {}, "not a region of Annex A: give its force limit with --limit"),
    ("k_o=5e4,m_o=2:pinned", {"limit_N": 100.0}, "contact must be transient or clamped"),
])
def test_bad_explicit_body_regions(spec, kw, message):
    with pytest.raises(env.EnvelopeError, match=message):
        env.obstacle(spec, **kw)


def test_a_crashed_point_is_a_row_with_its_category_and_simulated_time():
    """Issue 27: an envelope point whose worker died (or whose isolated FMU crashed) is a row saying how and when,
    not a hole; the other points are rows of their own."""
    from eecosim.safety.report import rows_of

    ok = {"status": "ok", "metrics": {"end_effector": "rigid", "obstacle": "hand", "v_max": 0.2}}
    bad = {"status": "failed", "point": {"end_effector": "bistable", "obstacle": "chest", "limit_N": 280.0},
           "category": "crash(SIGSEGV)", "last_t": 0.501,
           "error": "worker process 12 died by SIGSEGV at simulated time t = 0.501 s while evaluating this point"}
    rows = rows_of([ok, bad])
    assert rows[0] == ok["metrics"]
    assert rows[1]["v_max"] is None and rows[1]["category"] == "crash(SIGSEGV)"
    assert rows[1]["error"].startswith("crash(SIGSEGV): worker process 12 died by SIGSEGV")
    assert rows[1]["error"].endswith("(at t = 0.501 s)")


def test_a_one_joint_arm_is_table_3s_robot(monkeypatch):
    """``arm`` = {"joints": ...} puts the RobotArm FMU in the robot's place: one joint of inertia m_r held by
    k_r, c_r with J_u = s = 1 is eq 11, so the collision's metrics are the one-mass robot's (to the last digits
    the two FMUs' exact propagations share)."""
    monkeypatch.setenv("EECOSIM_FMUS", "native")
    p = env.check_sets({}, "rigid")
    joints = {"n": 1, "M": [[p.m_r]], "K": [p.k_r], "D": [p.c_r], "J_u": [1.0], "s": [1.0]}
    params = {**env.obstacle("hand").parameters, "V_c": 0.3}
    one = env.collision(params, "rigid")
    arm = env.collision(params, "rigid", arm={"joints": joints})
    assert arm["peak_contact_force"] == pytest.approx(one["peak_contact_force"], rel=1e-9)
    assert arm["t_detect"] == pytest.approx(one["t_detect"], abs=1e-9)
