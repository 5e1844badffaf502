"""Our master with the native FMI 3.0 FMUs and early return (eecosim.engine.algorithm): fig5 at a coarse step.

The end-effector returns early at each contact onset and at the sensor trip; the robot is stepped to that time;
the robot returns early at its braking start and standstill (the sweep redone up to there, the end-effector
restored and stepped to it); the time column holds the located times exactly, the run ends on its grid at the stop time; with early return
off the run is the grid run (bit-identical to the FMI 2.0 native FMUs); the physics against the reference."""

from __future__ import annotations

import numpy as np
import pytest

STEP = 0.01      # s: 10 ms, ten times the recommended step
RECORD = ["ee.time", "robot.time", "ee.t_contact", "ee.t_sensor", "ee.n_onsets", "robot.t_react", "robot.F_robot"]


def _system(native, fmi: int, step: float, early_return: bool, algorithm: str = "gauss-seidel", name="fig5"):
    from eecosim.paper.systems import scenario_system

    s = scenario_system(name, step=step)
    for c in s.components:
        c.fmu = str(native[f"{'BistableEndEffector' if c.name == 'ee' else 'Robot'}_native_fmi{fmi}"])
    s.early_return = early_return
    if algorithm == "jacobi":
        s.algorithm, s.order = "jacobi", None
    return s


def _record(s, extra):
    """Every output of the system's FMUs and the variables ``extra`` (e.g. an FMI 3.0 FMU's ``time``)."""
    from eecosim.engine.slaves import make_slave

    outs = []
    for c in s.components:
        sl = make_slave(s.fmu_path(c), c.name)
        try:
            outs += [f"{c.name}.{o}" for o in sl.outputs()]
        finally:
            sl.free()
    return outs + [v for v in extra if v not in outs]


def _run(native, fmi, step, early_return, algorithm="gauss-seidel", extra=()):
    from eecosim.paper.collision import run_collision

    s = _system(native, fmi, step, early_return, algorithm)
    return run_collision(s, record=_record(s, extra) if fmi == 3 and extra else None)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_fig5_early_return_lands_on_the_contact_onset_and_the_sensor_trip(native, algorithm):
    res = _run(native, 3, STEP, True, algorithm, extra=RECORD)
    df = res.frame
    t = df["time"].to_numpy()
    t_contact, t_sensor = df["ee.t_contact"].iloc[-1], df["ee.t_sensor"].iloc[-1]
    assert t_contact > 0 and t_sensor > t_contact
    # the recorded time column holds the located event times exactly, as the FMU reports them
    assert t_contact in set(t) and t_sensor in set(t)
    info = res.meta["early_return"]
    # both native FMI 3.0 FMUs return early; the robot (second in the Gauss-Seidel order) is asked because every
    # slave can get/set its state: a sweep it ends early is redone up to there (one restart per early return)
    assert info["enabled"] and sorted(info["components"]) == ["ee", "robot"] and info["finished_in_place"] == 0
    points = [p["time"] for p in info["points"] if p["component"] == "ee"]
    robot_points = [p["time"] for p in info["points"] if p["component"] == "robot"]
    assert points[0] == t_contact and t_sensor in points
    assert len(points) == int(df["ee.n_onsets"].iloc[-1]) + 1   # every onset, and the trip
    # the robot at its breakpoints inside a step: braking start and standstill (V_c / a_c = 0.05 s is on the grid)
    t_react, t_stop = df["robot.t_react"].iloc[-1], df["robot.t_standstill"].iloc[-1]
    assert robot_points == [t_react, t_stop] and info["restarts"] == 2
    assert info["count"] == len(points) + len(robot_points)
    for te in points:
        row = df[df["time"] == te].iloc[0]
        assert row["ee.time"] == te                       # the end-effector stopped exactly there ...
        assert row["robot.time"] == pytest.approx(te, abs=1e-15)   # ... and the robot was stepped to it
    for te in robot_points:
        row = df[df["time"] == te].iloc[0]
        assert row["robot.time"] == te and row["ee.time"] == pytest.approx(te, abs=1e-15)
    points = sorted(points + robot_points)
    # off the early points the run is on its grid and ends at the stop time
    grid = np.round(np.arange(0, 1.45 + STEP / 2, STEP), 9)
    off_grid = ~np.isin(np.round(t, 9), grid)
    assert sorted(t[off_grid]) == sorted(points)
    assert np.isin(grid, np.round(t, 9)).all() and t[-1] == 1.45
    assert np.all(np.diff(t) > 0)
    if algorithm == "gauss-seidel":
        # the robot steps each (shortened) step with the end-effector's average over that same step: the impulse
        # F_robot_avg x step length it gets is the end-effector's, at every row (early points included)
        assert np.array_equal(df["robot.F_robot"].to_numpy()[1:], df["ee.F_robot_avg"].to_numpy()[1:])
        k = int(np.flatnonzero(t == points[0])[0])
        assert df["ee.F_robot_avg"].iloc[k] != df["ee.F_robot_avg"].iloc[k + 1]
    # the robot learns of the trip at the trip: worst-case reading, t_react = t_sensor + DT exactly
    assert df["robot.t_react"].iloc[-1] == pytest.approx(t_sensor + 0.016, abs=1e-12)


def test_fig5_early_return_off_is_the_grid_run(native):
    on = _run(native, 3, STEP, True).frame
    off = _run(native, 3, STEP, False)
    assert off.meta["early_return"]["count"] == 0 and off.meta["early_return"]["components"] == []
    fmi2 = _run(native, 2, STEP, True)      # FMI 2.0 has no early return: the option changes nothing
    assert fmi2.meta["early_return"]["components"] == []
    cols = [c for c in fmi2.frame.columns if c in off.frame.columns]
    assert len(off.frame) == len(fmi2.frame) == round(1.45 / STEP) + 1
    assert np.array_equal(off.frame[cols].to_numpy(), fmi2.frame[cols].to_numpy())    # bit-identical
    # before the first early return both runs are the same
    t_e = on["ee.t_contact"].iloc[-1]
    a = on[on["time"] < t_e][cols].to_numpy()
    assert np.array_equal(a, off.frame[cols].to_numpy()[:len(a)])


@pytest.mark.parametrize("step", [0.005, 0.01])
def test_fig5_early_return_peaks_against_the_reference(native, step, reference):
    *_, ref = reference("fig5")
    m_on = _run(native, 3, step, True).metrics()
    m_off = _run(native, 3, step, False).metrics()

    def err(m, k):
        return abs(m[k] - ref[k]) / abs(ref[k])

    # the peak contact force within the 0.5 % the integration tests hold at 1 ms, and no worse than on the grid
    assert err(m_on, "peak_contact_force") < 0.005
    assert err(m_on, "peak_contact_force") <= err(m_off, "peak_contact_force")
    assert m_on["mode"] == ref["mode"] == 1 and m_on["n_onsets"] == ref["n_onsets"]
    # the runs are the same up to the first onset; the coarse step's start-up coupling moves it by ~40 us
    assert m_on["t_contact"] == m_off["t_contact"] == pytest.approx(ref["t_contact"], abs=1e-4)
    assert m_on["t_react"] == pytest.approx(ref["t_react"], rel=1e-3)


def test_fig4_early_return_once_per_event(native):
    """fig4 (rigid end-effector) through our master with the native FMI 3.0 FMUs at 1 ms: early returns at the
    contact onset and the sensor trip only (API_REQUESTS.md finding 3: no second onset 1.3e-12 s after the first),
    n_onsets 1 as in the grid run, the peak contact force within 0.5 % of the grid run's."""
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import scenario_system

    runs = {}
    for early_return in (False, True):
        s = scenario_system("fig4", step=0.001)
        for c in s.components:
            c.fmu = str(native[f"{'RigidEndEffector' if c.name == 'ee' else 'Robot'}_native_fmi3"])
        s.early_return = early_return
        runs[early_return] = run_collision(s)
    on, grid = runs[True].frame, runs[False].frame
    info = runs[True].meta["early_return"]
    points = [p["time"] for p in info["points"] if p["component"] == "ee"]
    assert points == [on["ee.t_contact"].iloc[-1], on["ee.t_sensor"].iloc[-1]]
    # ... and the robot's at its braking start and standstill
    robot_points = [p["time"] for p in info["points"] if p["component"] == "robot"]
    assert robot_points == [on["robot.t_react"].iloc[-1], on["robot.t_standstill"].iloc[-1]]
    assert info["count"] == 4 and len(on) == len(grid) + 4
    assert on["ee.n_onsets"].iloc[-1] == grid["ee.n_onsets"].iloc[-1] == 1
    peak, peak_grid = on["ee.F_contact_max"].max(), grid["ee.F_contact_max"].max()
    assert abs(peak - peak_grid) <= 0.005 * peak_grid


def test_isolated_fmi3_fmus_give_the_in_process_run_bit_for_bit(native):
    """Issue 27: the native FMI 3.0 FMUs in host processes of their own (isolate), with early return and the
    robot's sweep redone from saved FMU states: every recorded value and the early-return points as in process."""
    from eecosim.engine.system import Isolation
    from eecosim.paper.collision import run_collision

    here = _run(native, 3, STEP, True)
    s = _system(native, 3, STEP, True)
    for c in s.components:
        c.isolation = Isolation(step_timeout=60.0)
    iso = run_collision(s)
    assert iso.meta["isolated"] == {"ee": {"step_timeout": 60.0, "memory_limit_mb": None, "cpu_time_limit_s": None},
                                    "robot": {"step_timeout": 60.0, "memory_limit_mb": None, "cpu_time_limit_s": None}}
    assert iso.meta["early_return"]["count"] == here.meta["early_return"]["count"] > 0
    assert iso.meta["rollbacks"] == here.meta["rollbacks"]
    a, b = here.to_pandas(), iso.to_pandas()
    assert list(a.columns) == list(b.columns) and np.array_equal(a.to_numpy(), b.to_numpy())


@pytest.mark.parametrize("name,ee", [("fig5", "BistableEndEffectorIfm"), ("fig4", "RigidEndEffectorIfm")])
def test_interface_fmus_return_early_and_the_master_uses_it(native, name, ee, reference):
    """Issue 23 item 5: the FMI 3.0 interface-model end-effectors return early at each contact onset and at the
    sensor trip (the flange and its forced response integrated to the event); our master, with coupling =
    "interface" at 12 ms, steps RobotIfm to that time with that response. The located times are rows of the
    time column, the robot is there too, one early return per event (fig4's rigid tool: no second onset where
    the next step's flange input starts a hair short of the obstacle), the peaks within 1 % of the reference; off,
    the run is the FMI 2.0 interface run bit for bit."""
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import scenario_system

    def run(fmi, early_return):
        s = scenario_system(name, step=0.012, coupling="interface")
        for c in s.components:
            c.fmu = str(native[f"{ee if c.name == 'ee' else 'RobotIfm'}_native_fmi{fmi}"])
        s.early_return = early_return
        return run_collision(s, record=_record(s, ["ee.time", "robot.time"]) if fmi == 3 and early_return else None)

    on = run(3, True)
    assert on.meta["interface"][0]["used"] and not [f for f in on.meta["fallbacks"] if f["warning"]]
    info, df = on.meta["early_return"], on.frame
    assert info["enabled"] and info["components"] == ["ee"]
    t_contact, t_sensor = df["ee.t_contact"].iloc[-1], df["ee.t_sensor"].iloc[-1]
    points = [p["time"] for p in info["points"]]
    *_, ref = reference(name)
    assert len(points) == ref["n_onsets"] + 1 == int(df["ee.n_onsets"].iloc[-1]) + 1   # every onset, and the trip
    assert points[0] == t_contact and points[-1] == t_sensor
    t = df["time"].to_numpy()
    for te in points:
        row = df[df["time"] == te].iloc[0]
        assert row["ee.time"] == te and row["robot.time"] == pytest.approx(te, abs=1e-15)
        assert row["ee.ifm_valid"] == 1.0
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(on.meta["stop_time"], abs=1e-12)
    m = on.metrics()
    for k in ("peak_contact_force", "peak_robot_force"):
        assert m[k] == pytest.approx(ref[k], rel=0.01), k
    assert m["mode"] == ref["mode"]
    off, fmi2 = run(3, False), run(2, True)
    assert off.meta["early_return"]["count"] == 0 and fmi2.meta["early_return"]["components"] == []
    cols = [c for c in fmi2.frame.columns if c in off.frame.columns]
    assert np.array_equal(off.frame[cols].to_numpy(), fmi2.frame[cols].to_numpy())


@pytest.mark.parametrize("coupling", ["averaged", "interface"])
def test_the_robot_arm_returns_early_in_the_master(native, coupling):
    """The n-joint RobotArm (the Panda's 7 joints, tests/panda_arm.py) in fig5 through our master with the native
    FMI 3.0 FMUs at 12 ms. Averaged coupling: it returns early at its breakpoints as the Robot does (the end of
    acceleration 0.05 s, the braking start t_react, the standstill), the end-effector at the contact onsets and
    the sensor trip. Interface coupling: the end-effector returns early and the arm, stepped to there with the
    forced response, does not; the peaks those of the FMI 2.0 grid run (0.01 %)."""
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import scenario_system
    from tests import panda_arm

    runs = {}
    for fmi in (2, 3):
        s = scenario_system("fig5", step=0.012, coupling=coupling, **panda_arm.REDUCED)
        ee = "BistableEndEffectorIfm" if coupling == "interface" else "BistableEndEffector"
        for c in s.components:
            if c.name == "robot":
                c.parameters = {**{k: v for k, v in c.parameters.items() if k not in ("m_r", "k_r", "c_r")},
                                **panda_arm.parameters()}
            c.fmu = str(native[f"{ee if c.name == 'ee' else 'RobotArm'}_native_fmi{fmi}"])
        s.early_return = True
        runs[fmi] = run_collision(s)
    on = runs[3].frame
    info = runs[3].meta["early_return"]
    robot_points = [p["time"] for p in info["points"] if p["component"] == "robot"]
    t_react, t_stop = on["robot.t_react"].iloc[-1], on["robot.t_standstill"].iloc[-1]
    assert t_react > 0.0 and t_stop > t_react
    assert robot_points == ([0.05, t_react, t_stop] if coupling == "averaged" else [])
    ee_points = [p["time"] for p in info["points"] if p["component"] == "ee"]
    assert ee_points[0] == on["ee.t_contact"].iloc[-1] and ee_points[-1] == on["ee.t_sensor"].iloc[-1]
    if coupling == "interface":
        assert runs[3].meta["interface"][0]["used"]
        m3, m2 = runs[3].metrics(), runs[2].metrics()
        for k in ("peak_contact_force", "peak_robot_force"):
            assert m3[k] == pytest.approx(m2[k], rel=1e-4), k
