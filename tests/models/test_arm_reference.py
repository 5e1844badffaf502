"""models/arm_reference.py: the nonlinear arm (pinocchio) carrying the end-effector, against what mechanics gives.

Needs the robots extra (pinocchio, example-robot-data); skipped without it. Each test simulates at most a few tens
of milliseconds.
"""

import math

import numpy as np
import pytest

from eecosim.models import arm
from eecosim.models.arm import ArmError
from eecosim.models.body_regions import obstacle_parameters, region
from eecosim.models.scenarios import scenario

PANDA_Q = (0, -0.3, 0, -2.2, 0, 2.0, 0.8)


@pytest.fixture(scope="module")
def panda():
    pytest.importorskip("pinocchio")
    return arm.load_arm("panda")


@pytest.fixture(scope="module")
def red(panda):
    return arm.reduce(panda, PANDA_Q, (1, 0, 0), preset_gains=True)


def _ar():
    from eecosim.models import arm_reference
    return arm_reference


@pytest.mark.parametrize("m_t", [0.0, 0.75])
def test_a_force_at_rest_accelerates_the_tcp_as_the_effective_mass(panda, red, m_t):
    """(N4) at the contact pose, at rest and commanded to stay: 1 N along u accelerates the TCP by
    -1 / (m_u + m_t) (the free-joint m_u of models/arm.py; the rigid tool along u as (R0)), nonlinear and
    linearised alike."""
    ar = _ar()
    for lin in (False, True):
        plant = ar.ArmPlant(panda, ar.spec_of(red), linearised=lin)
        z = np.zeros(plant.n)
        _, a_r = plant.accelerations(plant.q0, z, plant.q0, z, 0.0 if m_t else 1.0, m_t, 1.0 if m_t else 0.0)
        assert a_r == pytest.approx(-1.0 / (red.m_u_free + m_t), rel=1e-10)
        assert plant.s0 == pytest.approx(red.s, rel=1e-9, abs=1e-12)


def test_the_held_arm_without_damping_keeps_its_energy(panda, red):
    """(N4) D = 0 and a command held still: kinetic plus spring energy 1/2 q'^T M q' + 1/2 e^T K e is conserved by
    M q'' + C q' = -K e (q'^T (M'/2 - C) q' = 0): the Coriolis and centrifugal torques are the arm's own."""
    from scipy.integrate import solve_ivp

    ar = _ar()
    y0 = np.concatenate([np.array(PANDA_Q) + 0.05, np.linspace(-1.0, 1.0, 7)])       # rad, rad/s: a large swing
    drift = {}
    for coriolis in (False, True):
        plant = ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, tuple(red.K), (0.0,) * 7, coriolis=coriolis))
        n, q_d, z = plant.n, plant.q0, np.zeros(plant.n)

        def rhs(t, y):
            return np.concatenate([y[n:], plant.accelerations(y[:n], y[n:], q_d, z, 0.0, 0.0)[0]])

        def energy(y):
            M = plant.kinematics(y[:n], y[n:])[0]
            e = y[:n] - q_d
            return 0.5 * y[n:] @ M @ y[n:] + 0.5 * e @ (plant.K * e)

        sol = solve_ivp(rhs, (0.0, 0.1), y0, method="DOP853", rtol=1e-11, atol=1e-12)
        E = [energy(y) for y in sol.y.T]
        drift[coriolis] = (max(E) - min(E)) / E[0]
    assert drift[False] < 1e-7
    # the controller compensating C q' (coriolis=True) leaves M q'' = -K e, which does not keep it: the test can tell
    assert drift[True] > 1e-3


def test_a_slow_impact_is_the_linearised_arms(panda, red):
    """The rigid tool against the hand (transient) at V_c = 0.05 m/s: the impact's peak force, nonlinear and
    linearised at the contact pose (the RobotArm's equations), agree to 0.1 %; both lie near Annex A.3's free
    collision of m_R = m_u + m_t with the 0.6 kg hand, v sqrt(mu k) (within 5 %: the drive and damping act
    during the 7 ms impact)."""
    ar = _ar()
    hand = region("hand")
    sc = scenario("fig4", V_c=0.05, **obstacle_parameters(hand, "transient"), **red.params())
    peaks = {}
    for lin in (False, True):
        r = ar.simulate_arm(panda, ar.spec_of(red), "rigid", sc.params, sc.t_hit, sc.t_hit + 0.012, t_lead=0.01,
                            linearised=lin)
        assert r.stats["path_end"] is None and r.event_times("contact_on")
        peaks[lin] = float(np.max(r.columns["F_contact"]))
        assert r.columns["t"][0] == pytest.approx(sc.t_hit - 0.01)
        # steady cruise at the start (N5): the TCP moves at V_c along u
        assert r.columns["v_r"][0] == pytest.approx(0.05, rel=1e-3)
    assert peaks[False] == pytest.approx(peaks[True], rel=1e-3)
    mu = 1.0 / (1.0 / hand.m_H + 1.0 / (red.m_u_free + sc.params.m_t))
    assert peaks[True] == pytest.approx(0.05 * math.sqrt(mu * hand.k), rel=0.05)


def test_the_run_ends_where_the_path_leaves_the_joint_limits(panda):
    """(N6) the Panda nearly stretched (joint 4 at -0.09 rad, its limit -0.0698 rad) hits the hand at 0.2 m/s and
    keeps moving along x while it brakes (DT V_c + V_c^2 / (2 d_c) = 13 mm): the command reaches joint 4's
    limit after the 5.4 mm that s_4 = 3.7 rad/m allows, 30 ms after the contact (27 ms at V_c throughout), and the
    run ends there."""
    ar = _ar()
    q = (0, -0.3, 0, -0.09, 0, 2.0, 0.8)
    red = arm.reduce(panda, q, (1, 0, 0), preset_gains=True)
    sc = scenario("fig4", V_c=0.2, **obstacle_parameters(region("hand"), "transient"), **red.params())
    r = ar.simulate_arm(panda, ar.spec_of(red), "rigid", sc.params, sc.t_hit, sc.t_hit + 0.05, t_lead=0.01)
    names = [e for _, e in r.events]
    assert names[-1] == "path_end" and "sensor" in names
    t_end = r.stats["path_end"]
    assert r.columns["t"][-1] == t_end
    limit = panda.model.upperPositionLimit[3]
    assert (limit - q[3]) / red.s[3] / 0.2 < t_end - sc.t_hit < 0.05     # later than at V_c throughout: it brakes


def test_bad_input_is_refused(panda, red):
    ar = _ar()
    with pytest.raises(ArmError, match="joint gains K must be 7"):
        ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, (600.0,) * 6, tuple(red.D)))
    with pytest.raises(ArmError, match="armature must be 7"):
        ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, tuple(red.K), tuple(red.D), (0.1,) * 6))
    with pytest.raises(ArmError, match="outside its limits"):
        ar.ArmPlant(panda, ar.ArmSpec((0, -0.3, 0, 0.5, 0, 2.0, 0.8), (1, 0, 0), None, tuple(red.K), tuple(red.D)))
    sc = scenario("fig4", V_c=0.05, **red.params())
    with pytest.raises(ValueError, match="starts in cruise"):
        ar.simulate_arm(panda, ar.spec_of(red), "rigid", sc.params, sc.t_hit, sc.t_hit + 0.01, t_lead=0.84)
    no_gains = arm.reduce(panda, PANDA_Q, (1, 0, 0))
    with pytest.raises(ArmError, match="needs joint impedance gains"):
        ar.spec_of(no_gains)


# -- UR5 pose B (benchmarks/robots.py): a path across the shoulder singularity, the settled start (N3, N5)

UR5_B = (0, -2.0, 1.0, -0.6, -1.57, 0)


@pytest.fixture(scope="module")
def ur5():
    pytest.importorskip("pinocchio")
    return arm.load_arm("ur5")


def _ur5_spec(ur5, direction):
    """The study's UR5 gains (each joint alone at Table 3's 165 rad/s, damping ratio 0.026, at pose A)."""
    from eecosim.models.params import simulation_params

    ar = _ar()
    p = simulation_params()
    w, z = math.sqrt(p.k_r / p.m_r), p.c_r / (2 * math.sqrt(p.k_r * p.m_r))
    K, D = ar.uniform_gains(arm.reduce(ur5, (0, -1.57, 1.57, -1.57, -1.57, 0), (1, 0, 0)).M, w, z)
    red = arm.reduce(ur5, UR5_B, direction, stiffness=K, damping=D)
    return red, ar.ArmSpec(UR5_B, direction, None, tuple(K), tuple(D))


def test_the_command_path_crosses_the_ur5_shoulder_singularity_on_the_line(ur5):
    """(N3) UR5 pose B along x: 0.11 to 0.15 m before the contact pose the straight line takes the wrist point
    past the base axis (the shoulder singularity: J's smallest singular value falls to under 1e-3 of its value at
    the pose, while u stays in J's range and |s| under 1.2 |s0|). The velocity form q' = s(q) is unstable across
    it; the command path's nodes, corrected onto the line, and its spline between them stay on the line to 1e-10
    (position [m] and orientation [rad]) with q_1 = q_6 = 0 (the motion stays in the arm's plane)."""
    ar = _ar()
    _, spec = _ur5_spec(ur5, (1, 0, 0))
    plant = ar.ArmPlant(ur5, spec)
    path = plant.command_path(-0.2, 0.0)
    LWA = plant.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    sig0 = np.linalg.svd(plant.J0, compute_uv=False)[-1]
    sig, worst = [], 0.0
    for xi in np.arange(-0.15, -0.11, 0.0005) + 0.00025:           # between the nodes
        q, s = path(xi)
        J = np.asarray(plant.pin.computeFrameJacobian(plant.model, plant.data_d, q, plant.fid, LWA))
        sig.append(np.linalg.svd(J, compute_uv=False)[-1])
        worst = max(worst, float(np.max(np.abs(plant.pose_error(q, xi)))), abs(q[0]), abs(q[5]))
        assert np.linalg.norm(s) < 1.2 * plant.s0_norm
    assert min(sig) < 1e-3 * sig0
    assert worst < 1e-10


def test_the_ur5_at_1_7_m_s_trips_at_the_contact_as_the_linearised_arm(ur5):
    """UR5 pose B along x, bi-stable end-effector against the hand at 1.7 m/s (the case the first command, the
    velocity form integrated with the run, tripped 57 ms early at 516 N): the sensor trips after the contact and the
    first impact's peak is the linearised arm's to 0.5 %."""
    ar = _ar()
    red, spec = _ur5_spec(ur5, (1, 0, 0))
    sc = scenario("fig5", V_c=1.7, **obstacle_parameters(region("hand"), "transient"), **red.params())
    peaks = {}
    for lin in (False, True):
        r = ar.simulate_arm(ur5, spec, "bistable", sc.params, sc.t_hit, sc.t_hit + 0.008, linearised=lin,
                            include_steps=False)
        t_on, t_trip = r.event_times("contact_on"), r.event_times("sensor")
        assert t_on and t_trip and t_trip[0] > t_on[0]
        peaks[lin] = float(np.max(r.columns["F_contact"]))
    assert peaks[False] == pytest.approx(peaks[True], rel=5e-3)


def test_a_settled_start_is_in_the_cruise_a_longer_lead_reaches(ur5):
    """(N5) UR5 pose B along x at 1.7 m/s, rigid tool, the lightly damped gains (its slowest joint mode decays
    at 1.9 /s: a start's transient outlives any lead the arm's reach allows): the runs started 60 and 30 ms before
    the contact agree on the TCP's velocity to 1e-6 m/s (the settled cruise is one trajectory, whatever its
    start), where the quasi-static start (the lag without its rate, q' = q_d') leaves a free oscillation that
    makes them differ by over 1e-4 m/s."""
    ar = _ar()
    red, spec = _ur5_spec(ur5, (1, 0, 0))
    sc = scenario("fig4", V_c=1.7, **obstacle_parameters(region("hand"), "transient"), **red.params())
    gap = {}
    for start in ("settled", "quasi_static"):
        v = []
        for lead in (0.06, 0.03):
            r = ar.simulate_arm(ur5, spec, "rigid", sc.params, sc.t_hit, sc.t_hit + 1e-3, t_lead=lead, start=start,
                                include_steps=False)
            assert r.stats["start"] == start
            t = np.round(r.columns["t"], 9)
            v.append({tk: vk for tk, vk in zip(t, r.columns["v_r"]) if tk < sc.t_hit})
        common = sorted(set(v[0]) & set(v[1]))
        assert len(common) >= 25
        gap[start] = max(abs(v[0][t] - v[1][t]) for t in common)
    assert gap["settled"] < 1e-6 < 1e-4 < gap["quasi_static"]


def test_the_start_moves_into_the_arms_reach(ur5):
    """(N5) UR5 pose B along -z: 77 mm above the contact pose the arm is nearly stretched (|s| over 2 |s0|, the
    elbow singularity at about 0.1 m), and nearer the lag changes faster than the settling polynomial follows, so
    at 1.66 m/s the run starts later than t_lead asks (about 10 ms before the contact), its settling window
    (30 mm) within reach, still in cruise, and settled; a pose whose line leaves reach right behind it is
    refused."""
    ar = _ar()
    red, spec = _ur5_spec(ur5, (0, 0, -1))
    sc = scenario("fig4", V_c=1.66, **obstacle_parameters(region("hand"), "transient"), **red.params())
    r = ar.simulate_arm(ur5, spec, "rigid", sc.params, sc.t_hit, sc.t_hit + 1e-3, include_steps=False)
    assert 0.005 < r.stats["t_lead"] < 0.03 and r.stats["start"].startswith("settled")
    xi0 = -1.66 * r.stats["t_lead"]        # the command's place at the start, in cruise
    plant = ar.ArmPlant(ur5, spec)
    q_d, s = plant.command_path(xi0 - ar.SETTLE_SPAN, 0.0)(xi0 - ar.SETTLE_SPAN)
    assert np.linalg.norm(s) < ar.S_START * plant.s0_norm          # the settling window within reach
    # and settled there: the TCP's velocity stays within 5e-4 m/s over the lead (the lag's rate, no oscillation)
    v = r.columns["v_r"][r.columns["t"] < sc.t_hit]
    assert np.ptp(v) < 5e-4
    stretched = (0, -1.2, 0.05, -0.4, -1.57, 0)
    red2 = arm.reduce(ur5, stretched, (0, 0, -1), stiffness=spec.K, damping=spec.D)
    sc2 = scenario("fig4", V_c=0.5, **obstacle_parameters(region("hand"), "transient"), **red2.params())
    with pytest.raises(ArmError, match="cannot approach its contact pose"):
        ar.simulate_arm(ur5, ar.ArmSpec(stretched, (0, 0, -1), None, spec.K, spec.D), "rigid", sc2.params,
                        sc2.t_hit, sc2.t_hit + 1e-3)


# -- (N8) elastic drives (Spong's flexible joints) against the two-mass reduction (A7)

#: illustrative drives (not Panda measurements): rotors N^2 I_m [kg m^2], gears [N m/rad], [N m s/rad]
ROTORS = (0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1)
GEARS = (1e4, 1e4, 1e4, 1e4, 5e3, 5e3, 5e3)
GEAR_DAMPING = (10.0, 10.0, 10.0, 10.0, 5.0, 5.0, 5.0)


def _elastic(panda, direction=(1, 0, 0)):
    ar = _ar()
    red = arm.reduce(panda, PANDA_Q, direction, preset_gains=True, armature=ROTORS, gear_stiffness=GEARS,
                     gear_damping=GEAR_DAMPING)
    spec = ar.ArmSpec(PANDA_Q, direction, None, tuple(red.K), tuple(red.D), ROTORS, gear_stiffness=GEARS,
                      gear_damping=GEAR_DAMPING)
    return red, ar.ArmPlant(panda, spec)


@pytest.mark.parametrize("m_t", [0.0, 0.75])
def test_elastic_drives_an_impact_first_meets_the_links_alone(panda, m_t):
    """(N8) at rest at the contact pose, gears relaxed: 1 N along u accelerates the TCP by -1 / (m_f + m_t),
    m_f the two-mass reduction's flange side (A7: the links without the rotors, 1 / (J_u M^-1 J_u^T)), and the
    rotors not at all -- where the rigid drives' arm meets the rotors too, 1 / (m_u + m_t) with M + B."""
    red, plant = _elastic(panda)
    z = np.zeros(plant.n)
    q0 = plant.q0
    qdd, thdd, a_r = plant.elastic_accelerations(q0, z, q0, z, q0, z, 0.0 if m_t else 1.0, m_t, 1.0 if m_t else 0.0)
    assert a_r == pytest.approx(-1.0 / (red.two_mass["m_f"] + m_t), rel=1e-10)
    assert np.max(np.abs(thdd)) == 0.0
    rigid = arm.reduce(panda, PANDA_Q, (1, 0, 0), preset_gains=True, armature=ROTORS)
    assert red.two_mass["m_f"] + red.two_mass["m_m"] == pytest.approx(rigid.m_u_free, rel=1e-10)
    assert red.two_mass["m_f"] < 0.5 * rigid.m_u_free       # the rotors are the larger part with these drives


def test_elastic_drives_hold_the_tcp_as_drive_and_gears_in_series(panda):
    """(N8) the static stiffness along u: under 0.01 N along u the arm settles where the controller's joint
    springs and the gears, in series (J_u (K^-1 + K_g^-1) J_u^T), hold it, 1 / (1/k_u + 1/k_g) of the two-mass
    reduction (A4, A7); found as the rest state of the nonlinear equations (links and rotors at rest, q'' =
    theta'' = 0), to 1e-4 (the pose moves by micrometres)."""
    from scipy.optimize import fsolve

    red, plant = _elastic(panda)
    n, q0, z = plant.n, plant.q0, np.zeros(plant.n)
    F = 0.01

    def rest(x):
        qdd, thdd, _ = plant.elastic_accelerations(x[:n], z, x[n:], z, q0, z, F, 0.0)
        return np.concatenate([qdd, thdd])

    x = fsolve(rest, np.concatenate([q0, q0]), xtol=1e-12)
    assert np.max(np.abs(rest(x))) < 1e-9
    dx = plant.u @ (plant.kinematics(x[:n], z)[3] - plant.p0)
    k_series = 1.0 / (1.0 / red.k_u + 1.0 / red.two_mass["k_g"])
    assert -F / dx == pytest.approx(k_series, rel=1e-4)
    assert k_series < 0.97 * red.k_u                # the gears soften it measurably (by 4.5 %)


def test_elastic_drives_are_refused_without_rotors_or_with_bad_gears(panda, red):
    ar = _ar()
    with pytest.raises(ArmError, match="every rotor's inertia"):
        ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, tuple(red.K), tuple(red.D), gear_stiffness=GEARS))
    with pytest.raises(ArmError, match="gear stiffness must be 7"):
        ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, tuple(red.K), tuple(red.D), ROTORS,
                                      gear_stiffness=GEARS[:6]))
    with pytest.raises(ArmError, match="needs the gear stiffness"):
        ar.ArmPlant(panda, ar.ArmSpec(PANDA_Q, (1, 0, 0), None, tuple(red.K), tuple(red.D), ROTORS,
                                      gear_damping=GEAR_DAMPING))
