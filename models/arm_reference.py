"""Monolithic reference with the full nonlinear arm: what the linearisation (the RobotArm FMU,
:mod:`eecosim.models.arm_joints`) and the one-mass reduction (:mod:`eecosim.models.arm`) cost.

The arm of a URDF (its arm joints; the others, e.g. a gripper's, locked at their neutral value) is integrated with
its full rigid-body dynamics (pinocchio) under a joint impedance controller that tracks the paper's motion law
along the approach direction u, carrying the end-effector of :mod:`eecosim.models.end_effector` (the bi-stable
mechanism or the rigid tool) at its TCP against the obstacle of :mod:`eecosim.models.contact` (the paper's wall
or a body region of ISO/TS 15066, transient or clamped), all in one adaptive integrator with the switches of
:mod:`eecosim.models.reference` (contact, end-stops, sensor, dead time, braking: the same laws, the same loop).

With q, q' the arm joints (n), M(q) their inertia (+ diag(armature), (A3)), C(q, q') q' the Coriolis and
centrifugal torques, p(q) the TCP frame's origin and J(q) its 6 x n frame Jacobian in world-aligned axes
(translational rows J_p), J_u = u^T J_p:

(N1)  the TCP along u:  x_r = x_o + u . (p(q) - p(q0)),  v_r = J_u q',  a_r = J_u q'' + u . (J_p' q')
      q0 the contact pose: the flange is at the obstacle's x_o when the arm is at q0.
(N2)  the controller: tau = K (q_d - q) + D (q_d' - q') + g(q), joint impedance with gravity compensation, so
      gravity cancels (it is left out of the dynamics, as in the 1-D models of models/); with ``coriolis`` it
      also compensates C(q, q') q' (libfranka's joint impedance example does).
(N3)  the approach along u mapped to the joints: the TCP command moves along the straight line through p(q0) at
      fixed orientation, q_d = P(x_c(t) - x_o) with P(xi) the joints that put the TCP xi along u from p(q0)
      (P(0) = q0) and P'(xi) = s(P(xi)), s(q) = J(q)^+ (u, 0) scaled to J_u s = 1
      (:func:`eecosim.models.arm.approach_motion`), so q_d' = s(q_d) v_c. P is solved once per run on nodes 1 mm
      apart, each predicted by a Runge-Kutta step of P' = s(P) and corrected onto the line by Newton
      (:class:`CommandPath`): integrated alone (the first version of this reference made q_d a state with
      q_d' = s(q_d) v_c), the velocity form is unstable across a singularity the line crosses with u in the range
      of J -- UR5 pose B along x passes the shoulder singularity 0.13 m before the contact, where it ran away
      within microseconds and shook the tool off its end-stop. Linearised at q0, q_d = q0 + s(q0) (x_c - x_o):
      the RobotArm's command (R1).
(N4)  the dynamics, the end-effector's force F_robot on the flange along u (positive pushing it back):
          M(q) q'' + C(q, q') q' = K (q_d - q) + D (q_d' - q') - J_u^T F_robot
      the rigid tool a point mass m_t moving with the TCP along u (as (R0) of the RobotArm; its inertia is the
      robot's and its output F_robot the contact force, as for :func:`eecosim.models.end_effector.rigid_contact_force`):
          (M + m_t J_u^T J_u) q'' = K (q_d - q) + D (q_d' - q') - C q' - J_u^T (F_contact + m_t u . (J_p' q'))
      The bi-stable tool is its own body along u (x_t, v_t; eq 12), F_robot = F_b + F_e + F_f.
(N5)  the start: in steady cruise T_LEAD before the nominal contact t_hit (the motion law is the scenario's, but a
      start from rest would need the whole approach, metres at the speeds studied, outside any arm's reach),
      q_d = P(x_c(t0) - x_o), in the settled cruise: q = q_d + e, q' = q_d' + e' with e(t) the forced solution of
      the tracking error equation M (q_d'' + e'') + C q' + ... = -K e - D e' along the path, no free oscillation
      (:meth:`_ArmModel.settled`: a fixed point over polynomials in the path coordinate, which converges when the
      path's rate is slow against the joints' dynamics -- the stiff UR5 gains). Where it does not converge (the
      soft Panda gains at speed) the start is quasi-static, e = -K^-1 (M q_d'' + C q_d' + ...) with q' = q_d'
      (``stats["start"]`` says which), whose free oscillation the Panda's overdamped joints damp. A start
      in settled cruise matters for a lightly damped arm: the UR5's slowest joint mode decays at 1.9 /s, so a
      transient outlives any lead within reach (and the linear models' start-up oscillation, from rest at t = 0,
      keeps e^(-1.9 x 0.8) = 22 % of its amplitude at the contact). Where the line behind the pose nears a
      singularity or leaves the joint limits (|s| over S_START x |s(q0)|, e.g. UR5 pose B along -z, nearly
      stretched 0.08 m above the contact pose) the start moves later, still in cruise (``stats["t_lead"]``).
(N6)  the arm's reach: the command stops being followed where the path q_d leaves the joint limits or nears a
      singularity (|s(q_d)| over :data:`S_GROW` x |s(q0)|): the run ends there (``stats["path_end"]``, the
      event ``path_end``); a transient contact is over by then at the speeds an envelope probes, and the
      metrics of what was simulated stand.
(N7)  ``linearised``: M, J_u, s frozen at q0 and no C q' (the RobotArm's R1 integrated by the same loop): the
      difference to the nonlinear run is what linearisation costs.
(N8)  elastic drives (``gear_stiffness`` K_g, ``gear_damping`` C_g; Spong's flexible joints, the model the
      two-mass reduction (A7) of :mod:`eecosim.models.arm` reduces): the links q under M(q) (no armature), the
      rotors theta under B = diag(armature), each joint's gear a spring and damper between them, the controller
      acting on the rotors:
          M(q) q'' + C q' = K_g (theta - q) + C_g (theta' - q') - J_u^T F_robot        (the tool as in N4)
          B theta''       = K (q_d - theta) + D (q_d' - theta') - K_g (theta - q) - C_g (theta' - q')
      (the rotors' gyroscopic coupling to the links left out, as in Spong's reduced model). At rest an impact
      first meets the links alone, 1 / (J_u M^-1 J_u^T) = m_f; statically the controller's springs and the gears
      hold the TCP in series, J_u (K^-1 + K_g^-1) J_u^T. State: the rotors' theta, theta' after q, q'.

:func:`simulate_arm` returns a :class:`eecosim.models.reference.ReferenceResult` with the columns of
:data:`eecosim.models.reference.COLUMNS` (x_r, v_r, a_r are the TCP along u) and ``q_0`` ... ``q_{n-1}``.
Needs numpy, scipy and pinocchio (``pip install eecosim[robots]``), imported when first needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

from .arm import Arm, ArmError, _pinocchio, configuration, frame_id, unit_vector
from .contact import body_region_acceleration
from .controller import MotionLaw
from .end_effector import (back_stop_chi, bistable_forces, obstacle_chi, preload_slider_position,
                           rigid_contact_force)
from .params import OBSTACLE_TRANSIENT, OBSTACLE_WALL, Params
from .reference import COLUMNS, ReferenceResult, _Discrete, _Switch, integrate
from .scenarios import CONFIGURATIONS

T_LEAD = 0.1      # s of steady cruise simulated before the nominal contact (N5)
PATH_STEP = 1e-3  # m between the nodes of the command path (N3)
STARTS = ("settled", "quasi_static")   # (N5)
SETTLE_SPAN, SETTLE_NODES, SETTLE_DEGREE, SETTLE_PASSES = 0.03, 12, 5, 16
SETTLE_FIT, SETTLE_STEP = 2e-4, 0.0025   # (N5): the polynomial's largest relative miss of the lag; m the start moves   # (N5): m either side, nodes, passes
S_GROW = 20.0     # (N6): the path ends where |s(q_d)| exceeds this many times |s(q0)|
S_START = 2.0     # (N5): the start (and its settling window) lies behind the pose where |s| < S_START |s0|


@dataclass(frozen=True)
class ArmSpec:
    """The arm at the contact: ``pose`` (the arm joints, URDF order), ``direction`` u (world axes), the TCP frame,
    the joint gains ``K`` [N m/rad], ``D`` [N m s/rad] (one per joint, K > 0, D >= 0), the ``armature`` [kg m^2]
    (one per joint, or None) and whether the controller compensates C(q, q') q' (N2)."""

    pose: tuple
    direction: tuple
    tcp: str | None
    K: tuple
    D: tuple
    armature: tuple | None = None
    coriolis: bool = False
    #: (N8) elastic drives: each joint's gear stiffness [N m/rad] (> 0) and damping [N m s/rad] (>= 0; None: 0);
    #: the armature is then the rotors' inertia B (> 0 on every joint), no longer added to the links' M
    gear_stiffness: tuple | None = None
    gear_damping: tuple | None = None


class ArmPlant:
    """The arm's rigid-body dynamics (pinocchio, the arm joints alone) at the TCP along u: (N1)-(N4), (N7)."""

    def __init__(self, arm: Arm, spec: ArmSpec, linearised: bool = False):
        pin = self.pin = _pinocchio()
        self.u = unit_vector(spec.direction)
        q_full = configuration(arm, spec.pose)           # checks the pose's length and limits
        model = arm.model
        for name in arm.joints:
            if model.joints[model.getJointId(name)].nq != 1:
                raise ArmError(f"robot {arm.name}: joint {name} is continuous; the nonlinear reference takes "
                               "revolute and prismatic joints (one coordinate each)")
        lock = [j for j in range(1, model.njoints) if model.names[j] not in arm.joints]
        self.model = pin.buildReducedModel(model, lock, q_full) if lock else model.copy()
        self.model.gravity.setZero()                    # (N2): gravity compensated
        self.fid = self.model.getFrameId(arm.model.frames[frame_id(arm, spec.tcp)].name)
        self.data, self.data_d = self.model.createData(), self.model.createData()
        n = self.n = self.model.nv
        self.q0 = np.array(spec.pose, dtype=float)
        self.K, self.D = (np.array(v, dtype=float) for v in (spec.K, spec.D))
        for what, v, ok in (("K", self.K, self.K > 0), ("D", self.D, self.D >= 0)):
            if v.shape != (n,) or not np.all(np.isfinite(v)) or not np.all(ok):
                raise ArmError(f"robot {arm.name}: joint gains {what} must be {n} finite numbers "
                               f"{'> 0' if what == 'K' else '>= 0'}, got {list(v)}")
        if [self.model.names[j] for j in range(1, self.model.njoints)] != list(arm.joints):
            raise ArmError(f"robot {arm.name}: the arm's joints {', '.join(arm.joints)} are not in the URDF's order")
        a = np.zeros(n) if spec.armature is None else np.array(spec.armature, dtype=float).reshape(-1)
        if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a < 0):
            raise ArmError(f"robot {arm.name}: the armature must be {n} finite numbers >= 0 [kg m^2], got {list(a)}")
        self.elastic = spec.gear_stiffness is not None
        if spec.gear_damping is not None and not self.elastic:
            raise ArmError(f"robot {arm.name}: a gear damping needs the gear stiffness (elastic drives, N8)")
        if self.elastic:
            kg = np.array(spec.gear_stiffness, dtype=float).reshape(-1)
            cg = np.zeros(n) if spec.gear_damping is None else np.array(spec.gear_damping, dtype=float).reshape(-1)
            for what, v, ok, sign in (("gear stiffness", kg, kg > 0, "> 0"), ("gear damping", cg, cg >= 0, ">= 0")):
                if v.shape != (n,) or not np.all(np.isfinite(v)) or not np.all(ok):
                    raise ArmError(f"robot {arm.name}: the {what} must be {n} finite numbers {sign}, got {list(v)}")
            if not np.all(a > 0):
                raise ArmError(f"robot {arm.name}: elastic drives need every rotor's inertia (armature > 0 on each "
                               f"of the {n} joints), got {list(a)}")
            self.Kg, self.Cg, self.B = kg, cg, a
        self._armature = np.zeros((n, n)) if self.elastic else np.diag(a)
        self.coriolis = spec.coriolis
        self.lo, self.hi = self.model.lowerPositionLimit.copy(), self.model.upperPositionLimit.copy()
        self._zero = np.zeros(n)
        self._cache, self._s_cache = {}, {}
        self.linearised = False
        self.M0, _, self.J0, self.p0, _ = self.kinematics(self.q0, self._zero)
        self.R0 = self.data.oMf[self.fid].rotation.copy()
        self.s0 = self.approach(self.q0)
        self.s0_norm = float(np.linalg.norm(self.s0))
        self.linearised = linearised

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> tuple:
        """(M(q) + diag(armature), the uncompensated C(q, q') q' [N m], J(q) (6 x n, world-aligned), p(q) [m],
        u . J_p'(q, q') q' [m/s^2]) in one pass of pinocchio (``computeAllTerms``; gravity is off), the last few
        states cached (the integrator's events ask again for the state its step ended on). (N7): M0, 0, J0,
        p0 + J0_p (q - q0), 0."""
        if self.linearised:
            return self.M0, self._zero, self.J0, self.p0 + self.J0[:3] @ (q - self.q0), 0.0
        key = (q.tobytes(), v.tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        pin, m, d = self.pin, self.model, self.data
        pin.computeAllTerms(m, d, q, v)
        pin.updateFramePlacement(m, d, self.fid)
        LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        M = np.array(d.M).reshape(self.n, self.n) + self._armature    # (computeAllTerms fills M symmetric)
        h = self._zero if self.coriolis else np.array(d.nle).reshape(self.n)
        J = np.array(pin.getFrameJacobian(m, d, self.fid, LWA)).reshape(6, self.n)
        b = float(self.u @ np.asarray(pin.getFrameClassicalAcceleration(m, d, self.fid, LWA).linear))
        out = (M, h, J, d.oMf[self.fid].translation.copy(), b)
        if len(self._cache) > 8:
            self._cache.clear()
        self._cache[key] = out
        return out

    def approach(self, q_d: np.ndarray) -> np.ndarray:
        """(N3) s(q_d) [rad/m]: J^T (J J^T)^-1 (u, 0) for a Jacobian of full row rank (the minimum-norm
        solution, :func:`eecosim.models.arm.approach_motion`'s pseudo-inverse), which with fewer than six
        joints is the least-squares one; scaled to J_u s = 1. (N7): s(q0)."""
        if self.linearised:
            return self.s0
        key = q_d.tobytes()
        hit = self._s_cache.get(key)
        if hit is not None:
            return hit
        J = np.asarray(self.pin.computeFrameJacobian(self.model, self.data_d, q_d, self.fid,
                                                     self.pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)).reshape(6, self.n)
        w = np.concatenate([self.u, np.zeros(3)])
        s = J.T @ np.linalg.solve(J @ J.T, w) if self.n >= 6 else np.linalg.lstsq(J, w, rcond=None)[0]
        s = s / float((self.u @ J[:3]) @ s)
        if len(self._s_cache) > 8:
            self._s_cache.clear()
        self._s_cache[key] = s
        return s

    def accelerations(self, q, v, q_d, qd_d, F: float, m_t: float, F_contact: float = 0.0):
        """(N4) q'' [rad/s^2] and a_r [m/s^2]: ``F`` the end-effector's force on the flange along u (the
        bi-stable one's F_robot), or with the rigid tool (``m_t`` > 0) ``F_contact``, the tool's inertia in M."""
        M, h, J, _, b = self.kinematics(q, v)
        Ju = self.u @ J[:3]
        tau = self.K * (q_d - q) + self.D * (qd_d - v) - h - Ju * (F + F_contact + m_t * b)
        qdd = np.linalg.solve(M + m_t * np.outer(Ju, Ju) if m_t else M, tau)
        return qdd, float(Ju @ qdd) + b

    def elastic_accelerations(self, q, v, th, dth, q_d, qd_d, F: float, m_t: float, F_contact: float = 0.0):
        """(N8) the links' q'', the rotors' theta'' [rad/s^2] and a_r [m/s^2] with elastic drives: the gears'
        torque tau_g = K_g (theta - q) + C_g (theta' - q') drives the links (N4 with tau_g for the controller's
        torque), the controller drives the rotors."""
        M, h, J, _, b = self.kinematics(q, v)
        Ju = self.u @ J[:3]
        tau_g = self.Kg * (th - q) + self.Cg * (dth - v)
        tau = tau_g - h - Ju * (F + F_contact + m_t * b)
        qdd = np.linalg.solve(M + m_t * np.outer(Ju, Ju) if m_t else M, tau)
        thdd = (self.K * (q_d - th) + self.D * (qd_d - dth) - tau_g) / self.B
        return qdd, thdd, float(Ju @ qdd) + b

    def flange(self, q: np.ndarray, v: np.ndarray, x_o: float) -> tuple[float, float]:
        """(N1) x_r [m], v_r [m/s]."""
        _, _, J, p, _ = self.kinematics(q, v)
        return x_o + float(self.u @ (p - self.p0)), float(self.u @ (J[:3] @ v))

    def path(self, q_start: np.ndarray, length: float) -> np.ndarray:
        """q_d a (signed) ``length`` [m] along the approach path (N3) from ``q_start``, by the velocity form
        q_d' = s(q_d) (an ODE in the arc length; kept for comparison: :class:`CommandPath` is the command)."""
        from scipy.integrate import solve_ivp

        sol = solve_ivp(lambda x, q: self.approach(q), (0.0, length), q_start, method="DOP853", rtol=1e-12,
                        atol=1e-12)
        return sol.y[:, -1]

    def pose_error(self, q: np.ndarray, xi: float) -> np.ndarray:
        """(N3) the 6 pose errors [m, rad] of q against the straight line's point xi [m] at fixed orientation:
        (p(q) - p(q0) - xi u, log3(R(q) R(q0)^T)), world axes."""
        pin, m, d = self.pin, self.model, self.data_d
        pin.framesForwardKinematics(m, d, q)
        f = d.oMf[self.fid]
        return np.concatenate([f.translation - self.p0 - xi * self.u, pin.log3(f.rotation @ self.R0.T)])

    def on_line(self, q: np.ndarray, xi: float) -> np.ndarray:
        """(N3) Newton's corrector: q moved onto the line's point xi (minimum-norm steps J^+ e; six or more
        joints). Quadratic convergence off a singularity; at one that the line crosses with u in the range of J,
        the steps stay bounded (the pose error has no component along the lost direction to first order)."""
        pin = self.pin
        for _ in range(20):
            e = self.pose_error(q, xi)
            if float(np.max(np.abs(e))) < 1e-14:
                break
            J = np.asarray(pin.computeFrameJacobian(self.model, self.data_d, q, self.fid,
                                                    pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)).reshape(6, self.n)
            q = q - np.linalg.lstsq(J, e, rcond=1e-12)[0]
        return q

    def command_path(self, xi_lo: float, xi_hi: float, step: float = PATH_STEP) -> CommandPath:
        """(N3) the command path q_d = P(xi) over [xi_lo, xi_hi] [m] (xi_lo <= 0 <= xi_hi); forward it ends
        (N6) a few nodes past where it leaves the joint limits or nears a singularity."""
        return CommandPath(self, xi_lo, xi_hi, step)

    def path_margin(self, q_d: np.ndarray, s: np.ndarray | None = None, s_grow: float | None = None) -> float:
        """(N6) > 0 while the command q_d is within the joint limits and away from a singularity along u:
        |s(q_d)| under ``s_grow`` (default :data:`S_GROW`) x |s(q0)| (``s`` = s(q_d) when known)."""
        limits = float(min(np.min(q_d - self.lo), np.min(self.hi - q_d)))
        if self.linearised:
            return limits
        s = self.approach(q_d) if s is None else s
        return min(limits, (S_GROW if s_grow is None else s_grow) - float(np.linalg.norm(s)) / self.s0_norm)


class CommandPath:
    """(N3) the command q_d = P(xi) of the straight line through p(q0) along u at fixed orientation, xi [m] the
    commanded distance along u from the contact pose (x_c - x_o), with P(0) = q0 and P'(xi) = s(P(xi)).

    Nodes every ``step`` [m] from 0 both ways: a classical Runge-Kutta step of the velocity form q' = s(q) (error
    O(step^5)) predicts the next node and, with six or more joints, Newton's corrector
    (:meth:`ArmPlant.on_line`) puts it on the line (position and orientation to 1e-14). The corrector is what
    makes the command the line's: integrated alone, q' = s(q) amplifies any error across the lost direction of a
    singularity that the line crosses with u in the range of J (the UR5's shoulder singularity, the wrist point
    passing the base axis, on pose B's approach along x: the velocity form's linearisation has an eigenvalue of
    +1.4e5 /s there at 1.7 m/s, and the command, integrated by the simulation, ran away within microseconds).
    Between the nodes a quintic interpolating spline (C4; P', P'' its derivatives). With fewer than six joints the
    line cannot be kept at fixed orientation and the nodes are the velocity form's (the least-squares s).
    ``linearised`` (N7): P = q0 + s0 xi."""

    def __init__(self, plant: ArmPlant, xi_lo: float, xi_hi: float, step: float = PATH_STEP):
        from scipy.interpolate import make_interp_spline

        self.plant = plant
        self.linear = plant.linearised
        self.xi_back = -math.inf      # (N5): behind the pose, the first xi where the path leaves the start's reach
        if self.linear:
            return
        nodes = {0.0: plant.q0.copy()}
        for sign, length in ((-1.0, -min(xi_lo, 0.0)), (1.0, max(xi_hi, 0.0))):
            q, xi, k_out = plant.q0.copy(), 0.0, None
            n_nodes = int(math.ceil(length / step)) + 3
            for k in range(1, n_nodes + 1):
                h = sign * step
                f = plant.approach
                k1 = f(q)
                k2 = f(q + 0.5 * h * k1)
                k3 = f(q + 0.5 * h * k2)
                k4 = f(q + h * k3)
                q = q + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
                xi = k * h
                if plant.n >= 6:
                    q = plant.on_line(q, xi)
                if not np.all(np.isfinite(q)):
                    break
                nodes[xi] = q
                if k_out is None and (plant.path_margin(q) <= 0.0 if sign > 0 else
                                      plant.path_margin(q, s_grow=S_START) <= 0.0):
                    k_out = k
                    if sign < 0:
                        self.xi_back = xi
                if k_out is not None and k >= k_out + 3:      # a few nodes past the end, for the spline
                    break
        xs = np.array(sorted(nodes))
        self.xi_lo, self.xi_hi = float(xs[0]), float(xs[-1])
        self.spline = make_interp_spline(xs, np.array([nodes[x] for x in xs]), k=5, axis=0)
        self.d1, self.d2 = self.spline.derivative(1), self.spline.derivative(2)
        self.nodes = xs

    def __call__(self, xi: float) -> tuple[np.ndarray, np.ndarray]:
        """(P(xi) [rad], P'(xi) [rad/m])."""
        if self.linear:
            return self.plant.q0 + self.plant.s0 * xi, self.plant.s0
        return self.spline(xi), self.d1(xi)

    def curvature(self, xi: float) -> np.ndarray:
        """P''(xi) [rad/m^2]."""
        return np.zeros(self.plant.n) if self.linear else self.d2(xi)

    def margin(self, xi: float) -> float:
        """(N6) > 0 while P(xi) is within the joint limits and away from a singularity along u."""
        if not self.linear and not (self.xi_lo <= xi <= self.xi_hi):
            return -1.0
        q, s = self(xi)
        return self.plant.path_margin(q, s)


class _ArmModel(_Discrete):
    """The continuous dynamics, switches and discrete state of one configuration with the nonlinear arm, for
    :func:`eecosim.models.reference.integrate`. State: [x_t, v_t (bi-stable)] [x_s, v_s (transient body)]
    q (n), q' (n); the command q_d = P(x_c(t) - x_o) is a function of time (N3)."""

    def __init__(self, plant: ArmPlant, configuration: str, p: Params, t_hit: float, reading: str,
                 T_scan: float | None, phase: float, t_lead: float, stop_time: float | None = None,
                 start: str = "settled"):
        if configuration not in CONFIGURATIONS:
            raise ValueError(f"unknown configuration {configuration!r}; expected one of {CONFIGURATIONS}")
        if start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {start!r}")
        self.plant, self.cfg, self.p = plant, configuration, p
        self.bistable = configuration == "bistable"
        self.body = p.obstacle == OBSTACLE_TRANSIENT
        self.reading, self.T_scan, self.phase = reading, T_scan, phase
        self.law = MotionLaw(p.a_c, p.V_c, p.d_c)
        self.chi_c = self.chi_be = 0.0
        self.t_sensor = self.t_detect = self.t_react = -1.0
        self.events: list[tuple[float, str]] = []
        self.stopped = False
        self.path_end = None
        n = plant.n
        k = 2 * self.bistable + 2 * self.body
        self.iq, self.iv = k, k + n
        self.elastic = plant.elastic
        self.ith, self.idth = k + 2 * n, k + 3 * n        # (N8) rotors: theta, theta'
        self.nq = k + 2 * n
        self.m_t = 0.0 if self.bistable else p.m_t
        # (N5): steady cruise at t0 = t_hit - t_lead
        self.t0 = t_hit - t_lead
        c = self.law.command(self.t0)
        if not (self.t0 > self.law.t_cruise and c.acc == 0.0):
            raise ValueError(f"the nonlinear reference starts in cruise: t_hit - t_lead = {self.t0:g} s must come "
                             f"after the acceleration phase ({self.law.t_cruise:g} s)")
        xi0 = c.x_c - p.x_o
        t_end = t_hit + 1.0 if stop_time is None else stop_time
        self.path = plant.command_path(xi0 - SETTLE_SPAN, self.law.command(t_end).x_c - p.x_o)
        reach = self.path.xi_back + SETTLE_SPAN
        if xi0 < reach:           # the line behind the pose leaves the arm's reach: start later, still in cruise
            if reach > -0.5 * SETTLE_SPAN:
                raise ArmError(f"the arm cannot approach its contact pose along u in cruise: {-self.path.xi_back:.4g} m "
                               "behind the pose its path nears a singularity or leaves the joint limits "
                               f"(|s| over {S_START:g} x its value at the pose)")
            self.t0 += (reach - xi0) / c.v_c
            c = self.law.command(self.t0)
            xi0 = c.x_c - p.x_o
        self.start = start
        q = None
        if start == "settled":
            q, qd, fit = self.settled(xi0, c.v_c)
            # a lag the polynomial does not follow (it changes fast near a singularity behind the pose): the
            # fixed point is no forced solution; start later, where it does, still in cruise
            while q is not None and fit > SETTLE_FIT and xi0 + SETTLE_STEP < -0.5 * SETTLE_SPAN:
                self.t0 += SETTLE_STEP / c.v_c
                c = self.law.command(self.t0)
                xi0 = c.x_c - p.x_o
                q, qd, fit = self.settled(xi0, c.v_c)
            if q is None:
                self.start = "quasi_static (settled: no convergence)"
            elif fit > SETTLE_FIT:
                self.start = f"settled (the lag's polynomial misses it by {fit:.1e})"
        if q is None:
            q, qd = self.quasi_static(xi0, c.v_c)
        tool = []
        if self.bistable:
            x_r, v_r = plant.flange(q, qd, p.x_o)
            tool = [x_r + preload_slider_position(p) - p.C1, v_r]
        self.y0 = np.concatenate([tool, [p.x_o, 0.0] if self.body else [], q, qd])
        if self.elastic:
            self.y0 = np.concatenate([self.y0, self._rotors0])
        C1, C2, ss = p.C1, p.C2, p.s_sensor
        path = _Switch("path_end", lambda t, y: self.path.margin(self.law.command(t).x_c - p.x_o), 1,
                       on_fall=self._path_end)
        if self.bistable:
            contact = (lambda t, y: y[0] - y[2]) if self.body else (lambda t, y: y[0] - p.x_o)
            self.switches = [
                _Switch("contact", contact, -1, self._contact_on, self._contact_off),
                _Switch("forward_stop", lambda t, y: y[0] - self._x_r(y), +1),
                _Switch("back_stop", lambda t, y: -C2 - (y[0] - self._x_r(y) + C1), -1, self._back_on,
                        self._back_off),
                _Switch("sensor", lambda t, y: (C1 - ss) - (y[0] - self._x_r(y) + C1), -1, self._trip, once=True),
                path]
        else:
            contact = (lambda t, y: self._x_r(y) - y[0]) if self.body else (lambda t, y: self._x_r(y) - p.x_o)
            self.switches = [
                _Switch("contact", contact, -1, self._contact_on, self._contact_off),
                _Switch("sensor", lambda t, y: self._contact_force(t, y) - p.F_threshold, -1, self._trip,
                        once=True),
                path]

    # -- (N5) the start in cruise at speed V along the path, xi0 the command's place on it
    def _lag(self, xi: float, V: float, e1: np.ndarray, e2: np.ndarray, e0: np.ndarray) -> np.ndarray:
        """e = -K^-1 (M (q_d'' + e'') + C q' + D e' + m_t J_u^T (J_u q'' + u . J_p' q')) at q = q_d + e0,
        q' = q_d' + e1, q'' = q_d'' + e2 (the tool riding on the flange, bi-stable on its forward end-stop)."""
        plant = self.plant
        n = plant.n
        q_d, s = self.path(xi)
        qdd_d = self.path.curvature(xi) * V ** 2
        q, v, a = q_d + e0[:n], s * V + e1[:n], qdd_d + e2[:n]
        M, h, J, _, b = plant.kinematics(q, v)
        Ju = plant.u @ J[:3]
        m_t = self.p.m_t
        tau = M @ a + h + m_t * Ju * (Ju @ a + b)       # the links' torque
        if not self.elastic:
            return -(tau + plant.D * e1) / plant.K
        # (N8) z = (e, g), g = theta - q the gears' deflection: K_g g + C_g g' = tau, and on the rotors
        # K (q_d - theta) + D (q_d' - theta') = B theta'' + tau
        n = plant.n
        g1, g2 = e1[n:], e2[n:]
        g_new = (tau - plant.Cg * g1) / plant.Kg
        total = -(plant.B * (a + g2) + tau + plant.D * (e1[:n] + g1)) / plant.K
        return np.concatenate([total - g_new, g_new])

    def quasi_static(self, xi0: float, V: float) -> tuple[np.ndarray, np.ndarray]:
        """The quasi-static start (``start="quasi_static"``, the first version of (N5)): q = q_d + e with
        e = -K^-1 (M q_d'' + C q_d'), q' = q_d' (the lag's own rate left out)."""
        z = np.zeros(self.plant.n * (2 if self.elastic else 1))
        q_d, s = self.path(xi0)
        e = self._lag(xi0, V, z, z, z)
        if self.elastic:
            e = self._lag(xi0, V, z, z, e)      # the gears' deflection at q = q_d + e
        return self._state(q_d, s * V, e, z)

    def settled(self, xi0: float, V: float) -> tuple[np.ndarray, np.ndarray]:
        """(N5) the settled cruise: e(t) the lag that follows the path with no free oscillation, the fixed point of
        e = -K^-1 (M (q_d'' + e'') + C(q, q') q' + D e' + ...) with e a polynomial of degree SETTLE_DEGREE in
        xi (least squares on nodes xi0 + k h, |k| <= SETTLE_NODES; d/dt = V d/dxi): on polynomials d/dt is
        nilpotent, so the passes converge to the forced (particular) solution of the tracking error equation
        for the path's command -- what a start from rest leaves once its free oscillation has decayed, whatever
        the gains' frequencies against the path's rate. Returns q(t0), q'(t0) and how far the lag on the nodes
        is from its polynomial (relative; over SETTLE_FIT the polynomial does not follow it and the start moves)."""
        P = np.polynomial.polynomial
        h = SETTLE_SPAN / SETTLE_NODES
        dx = h * np.arange(-SETTLE_NODES, SETTLE_NODES + 1)
        n = self.plant.n * (2 if self.elastic else 1)
        e = d1 = d2 = np.zeros((len(dx), n))
        last = None
        with np.errstate(over="ignore", invalid="ignore"):      # a diverging fixed point is refused below
            return self._settle(xi0, V, P, dx, e, d1, d2, last)

    def _settle(self, xi0, V, P, dx, e, d1, d2, last):
        for _ in range(SETTLE_PASSES):
            e = np.array([self._lag(xi0 + x, V, d1[k], d2[k], e[k]) for k, x in enumerate(dx)])
            if not np.all(np.abs(e) < 1.0):        # a lag of a radian: the passes diverge
                break
            c = P.polyfit(dx, e, SETTLE_DEGREE)                  # (degree + 1) x n
            c1 = P.polyder(c) * V
            d1, d2 = P.polyval(dx, c1).T, P.polyval(dx, P.polyder(c1) * V).T
            now = np.concatenate([c[0], c1[0] / V])
            if last is not None and np.max(np.abs(now - last)) <= 1e-9 * max(np.max(np.abs(now)), 1e-9):
                q_d, s = self.path(xi0)
                fit = float(np.max(np.abs(e - P.polyval(dx, c).T))) / max(float(np.max(np.abs(e))), 1e-300)
                return (*self._state(q_d, s * V, c[0], c1[0]), fit)
            last = now
        return None, None, math.inf    # no convergence: the path's rate is not slow against the joints' dynamics

    def _state(self, q_d, qd_d, e, e1):
        """q, q' = q_d + e, q_d' + e'; with elastic drives (e = (e, g)) the rotors' theta = q + g, theta' = q' + g'
        kept for y0."""
        n = self.plant.n
        q, qd = q_d + e[:n], qd_d + e1[:n]
        if self.elastic:
            self._rotors0 = np.concatenate([q + e[n:], qd + e1[n:]])
        return q, qd

    def _command(self, t: float):
        """q_d [rad], q_d' [rad/s] at t (N3)."""
        c = self.law.command(t)
        q_d, s = self.path(c.x_c - self.p.x_o)
        return q_d, s * c.v_c

    # -- kinematics and forces of a state
    def _x_r(self, y) -> float:
        return self.plant.flange(y[self.iq:self.iv], y[self.iv:self.nq], self.p.x_o)[0]

    def _surface(self, y) -> tuple[float, float]:
        return (y[2 * self.bistable], y[2 * self.bistable + 1]) if self.body else (self.p.x_o, 0.0)

    def _contact_force(self, t, y) -> float:
        x_r, v_r = self.plant.flange(y[self.iq:self.iv], y[self.iv:self.nq], self.p.x_o)
        return rigid_contact_force(self.p, x_r, v_r, self.chi_c, *self._surface(y))

    def _forces(self, y) -> dict:
        """x_r, v_r and the end-effector's forces at state ``y``."""
        q, v = y[self.iq:self.iv], y[self.iv:self.nq]
        x_r, v_r = self.plant.flange(q, v, self.p.x_o)
        x_s, v_s = self._surface(y)
        if self.bistable:
            f = bistable_forces(self.p, x_r, v_r, y[0], y[1], self.chi_c, self.chi_be, x_s, v_s)
            return {"x_r": x_r, "v_r": v_r, "F": f.F_robot, "F_c": f.F_contact, "f": f, "x_s": x_s, "v_s": v_s}
        F_c = rigid_contact_force(self.p, x_r, v_r, self.chi_c, x_s, v_s)
        return {"x_r": x_r, "v_r": v_r, "F": 0.0, "F_c": F_c, "f": None, "x_s": x_s, "v_s": v_s}

    def rhs(self, t, y):
        plant = self.plant
        q, v = y[self.iq:self.iv], y[self.iv:self.nq]
        q_d, qd_d = self._command(t)
        fr = self._forces(y)
        F_c = 0.0 if self.bistable else fr["F_c"]
        out = [y[1], fr["f"].a_t] if self.bistable else []
        if self.body:
            out += [fr["v_s"], body_region_acceleration(fr["F_c"], self.p.m_o)]
        if self.elastic:
            th, dth = y[self.ith:self.idth], y[self.idth:]
            qdd, thdd, _ = plant.elastic_accelerations(q, v, th, dth, q_d, qd_d, fr["F"], self.m_t, F_c)
            return np.concatenate([out, v, qdd, dth, thdd])
        qdd, _ = plant.accelerations(q, v, q_d, qd_d, fr["F"], self.m_t, F_c)
        return np.concatenate([out, v, qdd])

    # -- switch handlers (t, y at the switch)
    def _contact_on(self, t, y):
        if self.p.obstacle == OBSTACLE_WALL:
            v_t = y[1] if self.bistable else self._forces(y)["v_r"]
            self.chi_c = obstacle_chi(self.p, v_t)
        self.events.append((t, "contact_on"))

    def _back_on(self, t, y):
        self.chi_be = back_stop_chi(self.p, -(y[1] - self._forces(y)["v_r"]))
        self.events.append((t, "back_stop_on"))

    def _path_end(self, t, y):
        self.stopped = True
        self.path_end = t
        self.events.append((t, "path_end"))

    def outputs(self, t: np.ndarray, Y: np.ndarray) -> dict[str, np.ndarray]:
        """The columns of :data:`eecosim.models.reference.COLUMNS` (and q_i) at the samples ``t`` [s]."""
        n = self.plant.n
        rows = []
        for k, tk in enumerate(t):
            y = Y[:, k]
            c = self.law.command(float(tk))
            fr = self._forces(y)
            q, v = y[self.iq:self.iv], y[self.iv:self.nq]
            F_c = 0.0 if self.bistable else fr["F_c"]
            if self.elastic:
                a_r = self.plant.elastic_accelerations(q, v, y[self.ith:self.idth], y[self.idth:],
                                                       *self._command(float(tk)), fr["F"], self.m_t, F_c)[2]
            else:
                a_r = self.plant.accelerations(q, v, *self._command(float(tk)), fr["F"], self.m_t, F_c)[1]
            if self.bistable:
                f = fr["f"]
                row = [y[0], y[1], f.a_t, f.x, y[0] - fr["x_s"], f.F_b, f.F_e, f.F_f, f.F_contact, f.F_robot]
            else:
                # F_robot = F_contact, the tool's inertia is the robot's (as models/end_effector.py's rigid tool)
                row = [fr["x_r"], fr["v_r"], a_r, math.nan, fr["x_r"] - fr["x_s"], 0.0, 0.0, 0.0, fr["F_c"], fr["F_c"]]
            rows.append([float(tk), c.x_c, c.v_c, c.acc, fr["x_r"], fr["v_r"], a_r] + row
                        + [fr["x_s"], fr["v_s"]] + list(q))
        A = np.array(rows, dtype=float).reshape(len(t), -1)
        names = ["t", "x_c", "v_c", "acc_c", "x_r", "v_r", "a_r", "x_t", "v_t", "a_t", "x", "delta", "F_b", "F_e",
                 "F_f", "F_contact", "F_robot", "x_obstacle", "v_obstacle"] + [f"q_{i}" for i in range(n)]
        out = {name: A[:, i] for i, name in enumerate(names)}
        out["sensor"] = ((self.t_sensor >= 0) & (t >= self.t_sensor)).astype(float)
        out["braking"] = ((self.t_react >= 0) & (t >= self.t_react)).astype(float)
        for key in ("t_sensor", "t_detect", "t_react"):
            val = getattr(self, key)
            out[key] = np.where((val >= 0) & (t >= val), val, -1.0)
        return {k: out[k] for k in (*COLUMNS, *(f"q_{i}" for i in range(n)))}


def simulate_arm(arm: Arm, spec: ArmSpec, configuration: str, params: Params, t_hit: float, stop_time: float, *,
                 linearised: bool = False, reading: str = "worst_case", T_scan: float | None = None,
                 scan_phase: float = 0.0, t_lead: float = T_LEAD, start: str = "settled", rtol: float = 1e-9,
                 atol: float = 1e-12,
                 sample_interval: float = 1e-3, fine_interval: float = 2e-5, max_step: float = 1e-3,
                 include_steps: bool = True) -> ReferenceResult:
    """The collision of ``configuration`` ('bistable' or 'rigid') with the ``params`` of its scenario
    (:func:`eecosim.models.scenarios.scenario`: the motion law, the end-effector, the obstacle at x_o) carried by
    the nonlinear ``arm`` (:func:`eecosim.models.arm.load_arm`) at ``spec``, from ``t_hit - t_lead`` (N5) to
    ``stop_time`` [s] or the end of the arm's path (N6). ``linearised``: (N7). ``start``: "settled" (N5) or
    "quasi_static" (the lag without its rate, the first version; for comparison). The other options as for
    :func:`eecosim.models.reference.simulate`; ``stats`` adds ``path_end`` [s] (None when the run went on to
    ``stop_time``) and ``t_start``."""
    params.validate()
    if not (stop_time > t_hit and math.isfinite(stop_time)):
        raise ValueError(f"stop_time must be a finite time after t_hit = {t_hit!r} s, got {stop_time!r}")
    plant = ArmPlant(arm, spec, linearised)
    m = _ArmModel(plant, configuration, params, t_hit, reading, T_scan, scan_phase, t_lead, stop_time, start)
    cols, stats = integrate(m, m.t0, stop_time, rtol=rtol, atol=atol, sample_interval=sample_interval,
                            fine_interval=fine_interval, max_step=max_step, include_steps=include_steps)
    stats.update(path_end=m.path_end, t_start=m.t0, t_lead=t_hit - m.t0, start=m.start, linearised=linearised)
    return ReferenceResult(configuration, params, cols, m.events, stats)


def spec_of(reduction, coriolis: bool = False) -> ArmSpec:
    """The :class:`ArmSpec` of a :class:`eecosim.models.arm.Reduction` with joint gains (its pose, direction,
    TCP, K, D and armature)."""
    if reduction.K is None or reduction.D is None:
        raise ArmError(f"robot {reduction.robot}: the nonlinear reference needs joint impedance gains "
                       "(--stiffness and --damping per joint, or --preset-gains)")
    return ArmSpec(tuple(reduction.pose), tuple(reduction.direction), reduction.tcp, tuple(reduction.K),
                   tuple(reduction.D), tuple(reduction.armature) if reduction.armature else None, coriolis)


def uniform_gains(M0: np.ndarray, omega: float, zeta: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint gains that put every joint, alone (the others held), at the angular frequency ``omega`` [rad/s] with
    damping ratio ``zeta``: K_i = omega^2 M_ii, D_i = 2 zeta omega M_ii (M0 the joint inertia at the pose)."""
    d = np.diag(np.asarray(M0, dtype=float))
    return omega ** 2 * d, 2.0 * zeta * omega * d

