"""A real robot arm (URDF) seen from its tool: the effective mass, the controller's stiffness and damping along an
approach direction, and the one-mass robot of Table 3 (m_r, k_r, c_r) they reduce to.

The paper's robot (Table 3, eqs 5, 7, 11) is one mass m_r on a servo spring k_r with damping c_r, moving along the
tool axis. A real arm in pose q, hit at its TCP frame along the unit direction u (world axes), is n joints with the
joint-space inertia M(q) (n x n) and the TCP's translational Jacobian J(q) (3 x n, world-aligned axes,
pinocchio's ``LOCAL_WORLD_ALIGNED``). With J_u = u^T J (1 x n) the TCP's speed along u per joint speed:

(A1)  free joints (the operational-space inertia Lambda(q), Khatib): an impulse p u at the TCP changes the joint
      speeds by M^-1 J_u^T p and the TCP's speed along u by J_u M^-1 J_u^T p, so the mass the impact feels is
          m_u = 1 / (u^T J M^-1 J^T u) = 1 / (u^T Lambda^-1 u).
      That is ISO/TS 15066's m_R of the arm (Annex A.3), the tool's mass added separately.
(A2)  locked joints (composite rigid body): a stiff, high-gain arm answers a short impact as one rigid body made of
      all its moving links, of mass m, centre of mass c and rotational inertia I_c about c (world axes). An impulse
      F at the TCP point p (r = p - c) changes the body's speed by F / m and its spin by I_c^-1 (r x F), the point's
      speed by G F with G = I / m - [r]x I_c^-1 [r]x, so
          m_u = 1 / (u^T G u).
      Wang, Dehio and Kheddar (RA-L 7(2), 2022, "On inverse inertia matrix and contact-force model for robotic
      manipulators at normal impacts") found the composite-rigid-body inverse inertia matched 150 measured Panda
      impacts better than (A1). The body is taken free in space here (the base mount acts only through the joints'
      reaction, later than the impact): that is our reading of their model; the nonlinear simulation with the
      controller is what tells which of (A1) and (A2) a given arm and gain is closer to.
(A3)  reflected rotor inertia: M -> M + diag(a), a_i the joint's armature [kg m^2 or kg for a prismatic joint];
      a drive of gear ratio N_i and rotor inertia I_m,i reflects a_i = N_i^2 I_m,i. The URDFs of
      example-robot-data carry none (armature 0); no vendor numbers are offered here: give your drives'.
(A4)  the joint controller (joint impedance tau = K (q_d - q) - D q', gravity compensated, linearised at q): the
      TCP held by the joint springs yields along u with the compliance J_u K^-1 J_u^T, so
          k_u = 1 / (u^T J K^-1 J^T u),    c_u = 1 / (u^T J D^-1 J^T u)
      (the static stiffness exactly; the damping the same way, exact where the dampers alone act). A joint without
      damping along the path (D_i = 0, J_u,i != 0) gives c_u = 0. A Cartesian impedance (K_x, D_x, 3 x 3 world
      axes) is seen directly: k_u = u^T K_x u, c_u = u^T D_x u.
(A5)  the reduced robot of Table 3: m_r = m_u ((A1) or (A2)), k_r = k_u, c_r = c_u; with no gains given, Table 3's
      k_r and c_r are kept (and said so).
(A6)  the approach mapped to the joints (for the n-joint robot, :mod:`eecosim.models.arm_joints`): the controller
      tracks x_c(t) along u at fixed orientation, q_d = q0 + s x_c with s = J6^+ (u, 0) (:func:`approach_motion`).
(A7)  elastic drives, the two-mass robot of :mod:`eecosim.models.robot` (T1-T3; Spong's flexible joints: the links
      q under M(q), the rotors theta under B = diag(a) (A3), each joint's transmission a spring k_g,i with damping
      c_g,i between them, the controller acting on the rotors), seen along u through the same J_u:
          m_f = 1 / (J_u M^-1 J_u^T)           the flange side: the links alone, what an impulse short against the
                                               transmission's mode meets ((A1) without armature)
          m_r = 1 / (J_u (M + B)^-1 J_u^T)     links and rotors moving together, (A3): the slow motion's mass
          m_m = m_r - m_f                      the motor side (> 0 when a joint moving the TCP along u has a rotor)
          k_g = 1 / (sum_i J_u,i^2 / k_g,i),  c_g = 1 / (sum_i J_u,i^2 / c_g,i)   the transmissions in series (A4)
      with the drive k_r = k_u, c_r = c_u (A4): the impulse response at the flange (m_f), the rigid limit (m_r) and
      the static stiffness (k_u and k_g in series, J_u (K^-1 + K_g^-1) J_u^T) are the arm's exactly; one joint is
      the two-mass robot exactly, several have more modes than the one transmission mode kept.

:func:`effective_mass`, :func:`locked_effective_mass`, :func:`along` and :func:`reflected_inertia` are the formulas
on arrays (numpy only); :func:`load_arm`, :func:`configuration` and :func:`reduce` read a URDF with pinocchio
(``pip install eecosim[robots]``: ``pin``, ``example-robot-data``), imported when first needed. This module is not
bundled into the FMUs (fmus/build.py MODEL_SOURCES) and needs numpy, unlike the rest of models/.

Bad input is refused with an :class:`ArmError` naming what and where: an unknown frame (with the closest names), a
pose of the wrong length or outside the joint limits, a singular pose (m_u unbounded along u), a moving joint that
carries no mass, a joint-space inertia that is not positive definite, a direction that is not a vector.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from eecosim.models.params import ParameterError, simulation_params

#: a direction whose m_u exceeds the lightest direction's by this factor is refused as singular: the TCP can
#: (almost) not move along u, the mount takes the impact and m_u grows without bound as the pose nears the
#: singularity
SINGULAR_RATIO = 1e4
INERTIAS = ("free", "locked")
LIMIT_TOL = 1e-9   # rad or m of slack on the joint limits (a pose typed from a printed limit)


class ArmError(ParameterError):
    """Bad robot-arm input (URDF, frame, pose, direction, gains, inertias); the message names what and where."""


@dataclass(frozen=True)
class Preset:
    """An arm that example-robot-data ships: its URDF (path inside the package's ``robots/`` folder), the arm's
    joints (the others, e.g. a gripper's, stay at their neutral value) and the default TCP frame."""

    urdf: str
    joints: tuple[str, ...]
    tcp: str
    #: joint impedance gains of a published example (stiffness [N m/rad], damping [N m s/rad]) and where from
    gains: tuple[tuple[float, ...], tuple[float, ...], str] | None = None


_UR = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint",
       "wrist_3_joint")
ARMS = {
    "panda": Preset("panda_description/urdf/panda.urdf", tuple(f"panda_joint{i}" for i in range(1, 8)), "panda_hand",
                    ((600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0), (50.0, 50.0, 50.0, 50.0, 30.0, 25.0, 15.0),
                     "libfranka examples/joint_impedance_control.cpp (Franka Emika, k_gains and d_gains)")),
    "ur3": Preset("ur_description/urdf/ur3_robot.urdf", _UR, "tool0"),
    "ur5": Preset("ur_description/urdf/ur5_robot.urdf", _UR, "tool0"),
    "ur10": Preset("ur_description/urdf/ur10_robot.urdf", _UR, "tool0"),
    "xarm7": Preset("xarm_description/urdf/xarm7.urdf", tuple(f"joint{i}" for i in range(1, 8)), "link_eef"),
    "kinova": Preset("kinova_description/robots/kinova.urdf", tuple(f"j2s6s200_joint_{i}" for i in range(1, 7)),
                     "j2s6s200_end_effector"),
    "z1": Preset("z1_description/urdf/z1.urdf", tuple(f"joint{i}" for i in range(1, 7)), "link06"),
}


# -- the formulas (numpy only) ---------------------------------------------------------------------------------------

def unit_vector(u: Sequence[float], what: str = "direction") -> np.ndarray:
    """``u`` scaled to length 1 (three finite numbers, not all zero)."""
    try:
        v = np.asarray(u, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ArmError(f"{what} must be three numbers x,y,z, got {u!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ArmError(f"{what} must be three finite numbers x,y,z (world axes), got {list(np.atleast_1d(v))}")
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise ArmError(f"{what} must not be the zero vector")
    return v / n


def inverse_inertia(M: np.ndarray, J: np.ndarray) -> np.ndarray:
    """G = J M^-1 J^T (3 x 3, the inverse of the operational-space inertia Lambda), by a Cholesky solve."""
    L = np.linalg.cholesky(M)
    X = np.linalg.solve(L, J.T)          # L^-1 J^T, so G = X^T X
    return X.T @ X


def effective_mass(M: np.ndarray, J: np.ndarray, u: Sequence[float]) -> float:
    """(A1) m_u = 1 / (u^T J M^-1 J^T u) [kg] (free joints): M the joint-space inertia (n x n, positive definite),
    J the translational Jacobian (3 x n, the axes u is given in), u a direction."""
    u = unit_vector(u)
    return 1.0 / float(u @ inverse_inertia(M, J) @ u)


def skew(r: np.ndarray) -> np.ndarray:
    """[r]x, the matrix of the cross product r x ."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def locked_inverse_inertia(m: float, c: np.ndarray, I_c: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(A2) G = I/m - [r]x I_c^-1 [r]x, r = p - c: the point p's speed change per impulse on a free rigid body of
    mass m [kg], centre of mass c [m] and rotational inertia I_c [kg m^2] about c."""
    S = skew(np.asarray(p, float) - np.asarray(c, float))
    return np.eye(3) / m - S @ np.linalg.solve(I_c, S)


def locked_effective_mass(m: float, c: np.ndarray, I_c: np.ndarray, p: np.ndarray, u: Sequence[float]) -> float:
    """(A2) m_u = 1 / (u^T G u) [kg] of the composite rigid body (locked joints)."""
    u = unit_vector(u)
    return 1.0 / float(u @ locked_inverse_inertia(m, c, I_c, p) @ u)


def along(gains: np.ndarray, J: np.ndarray, u: Sequence[float]) -> float:
    """(A4) 1 / (u^T J G^-1 J^T u): joint gains G (n, a diagonal, >= 0) seen at the TCP along u -- the stiffness
    k_u of joint stiffnesses K, the damping c_u of joint dampings D. A zero gain on a joint that moves the TCP
    along u makes the path free: 0."""
    return _series(np.asarray(gains, float), unit_vector(u) @ J)


def two_mass(M: np.ndarray, J_u: np.ndarray, armature: Sequence[float], gear_stiffness: Sequence[float],
             gear_damping: Sequence[float]) -> dict[str, float]:
    """(A7) the two-mass reduction of elastic drives along u: m_f, m_m [kg] (the flange and motor sides),
    k_g [N/m], c_g [N s/m] (the transmission); ``M`` the links' joint-space inertia (no armature), ``J_u`` = u^T J
    (n), per joint the rotor inertia ``armature`` [kg m^2] and the transmission's stiffness [N m/rad] and
    damping [N m s/rad]. No rotor on the joints that move the TCP along u gives m_m = 0, a joint there without a
    transmission stiffness k_g = 0 (the caller refuses them)."""
    Ju = np.asarray(J_u, float)
    m_f = 1.0 / float(Ju @ np.linalg.solve(M, Ju))
    m_r = 1.0 / float(Ju @ np.linalg.solve(M + np.diag(np.asarray(armature, float)), Ju))
    return {"m_f": m_f, "m_m": m_r - m_f, "k_g": _series(np.asarray(gear_stiffness, float), Ju),
            "c_g": _series(np.asarray(gear_damping, float), Ju)}


def _series(gains: np.ndarray, Ju: np.ndarray) -> float:
    """1 / (sum_i J_u,i^2 / g_i) over the joints that move the TCP along u; 0 when one of them has g_i = 0."""
    moving = np.abs(Ju) > 1e-12 * max(1.0, float(np.abs(Ju).max()))
    if np.any(gains[moving] == 0.0):
        return 0.0
    return 1.0 / float(np.sum(Ju[moving] ** 2 / gains[moving]))


def reflected_inertia(gear_ratio: Sequence[float], rotor_inertia: Sequence[float]) -> np.ndarray:
    """(A3) a_i = N_i^2 I_m,i [kg m^2]: a rotor of inertia I_m behind a gear of ratio N, seen at the joint."""
    N = np.asarray(gear_ratio, float)
    return N ** 2 * np.asarray(rotor_inertia, float)


# -- the arm of a URDF (pinocchio) -----------------------------------------------------------------------------------

def _pinocchio():
    try:
        import pinocchio
    except ImportError:
        raise ArmError("robot arms need pinocchio: pip install 'eecosim[robots]' (packages pin and "
                       "example-robot-data)") from None
    return pinocchio


def robots_folder() -> Path:
    """The ``robots/`` folder of the installed example-robot-data (6.0.0 ships the URDFs as data files)."""
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        raise ArmError("the arms by name need example-robot-data: pip install 'eecosim[robots]' (or give a URDF "
                       "path)") from None
    for f in dist.files or ():
        parts = Path(str(f)).parts
        if "example-robot-data" in parts and "robots" in parts and str(f).endswith(".urdf"):
            i = parts.index("robots", parts.index("example-robot-data"))
            return Path(str(dist.locate_file(Path(*parts[:i + 1]))))
    raise ArmError(f"example-robot-data {dist.version} is installed but ships no robots/ folder of URDFs")


def urdf_path(name_or_path: str) -> tuple[Path, Preset | None]:
    """The URDF of an arm by name (:data:`ARMS`) or path, and its preset (None for a path)."""
    if name_or_path in ARMS:
        preset = ARMS[name_or_path]
        path = robots_folder() / preset.urdf
        if not path.is_file():
            raise ArmError(f"robot {name_or_path}: {path} not found in the installed example-robot-data")
        return path, preset
    path = Path(name_or_path)
    if not path.is_file():
        close = difflib.get_close_matches(name_or_path, ARMS, n=3)
        raise ArmError(f"robot {name_or_path!r} is neither an arm of example-robot-data ({', '.join(ARMS)})"
                       + (f" (closest: {', '.join(close)})" if close else "") + " nor a URDF file")
    return path, None


@dataclass
class Arm:
    """An arm read from a URDF: the pinocchio model, the arm's joints (in URDF order) and the default TCP."""

    name: str
    urdf: Path
    model: object
    joints: tuple[str, ...]
    tcp: str | None
    gains: tuple | None = None

    @property
    def n(self) -> int:
        return len(self.joints)


def load_arm(name_or_path: str) -> Arm:
    """The arm ``name_or_path``: a name of :data:`ARMS` or a URDF file (every 1-dof joint is then an arm joint)."""
    pin = _pinocchio()
    path, preset = urdf_path(name_or_path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        raise ArmError(f"URDF {path}: cannot be read by pinocchio ({str(exc).strip().splitlines()[0]})") from None
    names = [model.names[j] for j in range(1, model.njoints)]
    for j in range(1, model.njoints):
        if model.joints[j].nv != 1:
            raise ArmError(f"URDF {path}: joint {model.names[j]} has {model.joints[j].nv} degrees of freedom; "
                           "only revolute, continuous and prismatic joints are supported")
    joints = preset.joints if preset else tuple(names)
    missing = [j for j in joints if j not in names]
    if missing:
        raise ArmError(f"URDF {path}: joints {', '.join(missing)} of the {name_or_path} preset not found")
    return Arm(name_or_path if preset else path.stem, path, model, joints, preset.tcp if preset else None,
               preset.gains if preset else None)


def configuration(arm: Arm, pose: Sequence[float]) -> np.ndarray:
    """The pinocchio configuration of the arm's joint values ``pose`` [rad or m] (URDF order), the other joints at
    their neutral value; refused: a wrong count, non-finite values, a value outside its joint's limits."""
    pin = _pinocchio()
    model = arm.model
    pose = [float(x) for x in pose]
    if len(pose) != arm.n:
        raise ArmError(f"robot {arm.name}: --pose has {len(pose)} value(s), the arm has {arm.n} joints "
                       f"({', '.join(arm.joints)})")
    q = pin.neutral(model)
    for name, x in zip(arm.joints, pose):
        j = model.getJointId(name)
        jm = model.joints[j]
        if not math.isfinite(x):
            raise ArmError(f"robot {arm.name}: joint {name} value {x!r} is not a finite number")
        if jm.nq == 2:           # continuous joint: (cos, sin), no limits
            q[jm.idx_q], q[jm.idx_q + 1] = math.cos(x), math.sin(x)
            continue
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        if not (lo - LIMIT_TOL <= x <= hi + LIMIT_TOL):
            raise ArmError(f"robot {arm.name}: joint {name} = {x:g} is outside its limits [{lo:g}, {hi:g}] "
                           f"(URDF {arm.urdf.name})")
        q[jm.idx_q] = x
    return q


def frame_id(arm: Arm, tcp: str | None) -> int:
    """The pinocchio frame id of the TCP frame ``tcp`` (the preset's when None)."""
    model = arm.model
    tcp = tcp or arm.tcp
    names = [f.name for f in model.frames]
    if tcp is None:
        raise ArmError(f"robot {arm.name}: give the TCP frame with --tcp (frames: {', '.join(names[1:])})")
    if tcp not in names:
        close = difflib.get_close_matches(tcp, names, n=4, cutoff=0.4)
        raise ArmError(f"robot {arm.name}: no frame {tcp!r} in {arm.urdf.name}"
                       + (f"; closest: {', '.join(close)}" if close else f"; frames: {', '.join(names[1:])}"))
    return model.getFrameId(tcp)


def _per_joint(values, arm: Arm, what: str, unit: str) -> np.ndarray | None:
    """One value for every arm joint, or one per joint, each finite and >= 0; None stays None."""
    if values is None:
        return None
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.size == 1:
        v = np.full(arm.n, float(v[0]))
    if v.size != arm.n:
        raise ArmError(f"robot {arm.name}: {what} has {v.size} values, the arm has {arm.n} joints "
                       f"({', '.join(arm.joints)}): give one, or one per joint [{unit}]")
    for name, x in zip(arm.joints, v):
        if not (math.isfinite(x) and x >= 0):
            raise ArmError(f"robot {arm.name}: {what} of joint {name} must be a finite number >= 0 [{unit}], "
                           f"got {x!r}")
    return v


@dataclass
class Reduction:
    """The arm at the contact and its one-mass reduction (SI units); ``notes`` say where each number comes from."""

    robot: str
    urdf: str
    tcp: str
    pose: list[float]
    direction: list[float]
    inertia: str                 # "free" (A1) or "locked" (A2): which one m_r is
    m_u_free: float              # (A1) [kg]
    m_u_locked: float            # (A2) [kg]
    m_moving: float              # mass of the moving links [kg]
    k_u: float                   # [N/m]
    c_u: float                   # [N s/m]
    armature: list[float]        # [kg m^2] added to M's diagonal
    gains_source: str
    # linearisation at the contact pose, the arm joints only (for an n-joint model of the arm)
    M: np.ndarray = field(repr=False)
    J_u: np.ndarray = field(repr=False)
    notes: list[str] = field(default_factory=list)
    #: (A6) the joint motion per metre of TCP travel along u at fixed orientation [rad/m]
    s: np.ndarray | None = field(default=None, repr=False)
    #: the joint impedance gains (None: Table 3's k_r, c_r or a Cartesian impedance were used)
    K: np.ndarray | None = field(default=None, repr=False)
    D: np.ndarray | None = field(default=None, repr=False)
    #: (A7) with elastic drives: m_f, m_m [kg], k_g [N/m], c_g [N s/m] (None: rigid drives, one mass)
    two_mass: dict | None = None

    @property
    def m_r(self) -> float:
        return self.m_u_free if self.inertia == "free" else self.m_u_locked

    def params(self) -> dict[str, float]:
        """The reduced robot of Table 3: m_r, k_r, c_r; with elastic drives (A7) the two-mass robot's m_r =
        m_f + m_m, k_r, c_r, m_m, k_g, c_g."""
        if self.two_mass:
            t = self.two_mass
            return {"m_r": t["m_f"] + t["m_m"], "k_r": self.k_u, "c_r": self.c_u, "m_m": t["m_m"], "k_g": t["k_g"],
                    "c_g": t["c_g"]}
        return {"m_r": self.m_r, "k_r": self.k_u, "c_r": self.c_u}

    def joint_model(self) -> dict:
        """The n joints at the contact pose for the RobotArm FMU (:mod:`eecosim.models.arm_joints`): n, M (n x n,
        armature included), the joint gains K, D, J_u and s, as lists. Refused without joint gains (the n-joint
        robot needs every joint's stiffness and damping)."""
        if self.K is None or self.D is None:
            raise ArmError(f"robot {self.robot}: the n-joint robot needs joint impedance gains: give --stiffness and "
                           "--damping per joint (or --preset-gains for the panda); a Cartesian impedance or "
                           "Table 3's k_r, c_r define only the one-mass reduction")
        return {"n": len(self.J_u), "M": [[float(x) for x in row] for row in self.M],
                "K": [float(x) for x in self.K], "D": [float(x) for x in self.D],
                "J_u": [float(x) for x in self.J_u], "s": [float(x) for x in self.s]}

    def as_dict(self) -> dict:
        return {"robot": self.robot, "urdf": self.urdf, "tcp": self.tcp, "pose": self.pose,
                "direction": self.direction, "inertia": self.inertia, "m_u_free": self.m_u_free,
                "m_u_locked": self.m_u_locked, "m_moving": self.m_moving, "k_u": self.k_u, "c_u": self.c_u,
                "armature": self.armature, "gains": self.gains_source, **self.params(),
                "f_r_Hz": math.sqrt(self.k_u / self.params()["m_r"]) / (2 * math.pi), "notes": self.notes,
                **({"m_f": self.two_mass["m_f"]} if self.two_mass else {})}


def _check_masses(arm: Arm, q: np.ndarray, M: np.ndarray) -> None:
    """Every arm joint must move some mass, and M (arm joints) must be positive definite."""
    model = arm.model
    for name in arm.joints:
        j = model.getJointId(name)
        sub = model.subtrees[j]
        if sum(model.inertias[k].mass for k in sub) <= 0.0:
            links = [f.name for f in model.frames if f.parentJoint in sub and f.name != name]
            raise ArmError(f"robot {arm.name}: joint {name} moves no mass (links {', '.join(links) or 'none'} have "
                           f"zero or missing <inertial> in {arm.urdf.name})")
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        d = np.diag(M)
        bad = [n for n, x in zip(arm.joints, d) if not x > 1e-12 * max(1.0, float(d.max()))]
        raise ArmError(f"robot {arm.name}: the joint-space inertia M(q) is not positive definite"
                       + (f" (joints {', '.join(bad)} carry no inertia: zero or missing <inertial> in "
                          f"{arm.urdf.name})" if bad else "")) from None


def reduce(arm: Arm, pose: Sequence[float], direction: Sequence[float], tcp: str | None = None, *,
           inertia: str = "free", stiffness=None, damping=None, armature=None, cartesian: bool = False,
           preset_gains: bool = False, gear_stiffness=None, gear_damping=None) -> Reduction:
    """The arm at ``pose`` hit at frame ``tcp`` along ``direction`` (world axes), reduced to Table 3's robot.

    ``inertia``: "free" (A1) or "locked" (A2) gives m_r. ``armature`` [kg m^2] (one, or one per arm joint) adds
    the drives' reflected inertia (A3). ``stiffness`` / ``damping``: joint gains [N m/rad, N m s/rad] (one, or one
    per joint), or with ``cartesian`` the Cartesian impedance's translational gains [N/m, N s/m] (one, isotropic,
    or three on the world axes) (A4). Without gains: the preset's published gains when ``preset_gains`` (Panda),
    else Table 3's k_r and c_r. ``gear_stiffness`` [N m/rad] (and ``gear_damping`` [N m s/rad], default 0), one
    or one per joint: elastic drives, the two-mass reduction (A7), which needs the rotors' ``armature``.
    """
    if inertia not in INERTIAS:
        raise ArmError(f"inertia must be one of {', '.join(INERTIAS)}, got {inertia!r}")
    pin = _pinocchio()
    model = arm.model
    u = unit_vector(direction)
    q = configuration(arm, pose)
    fid = frame_id(arm, tcp)
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    # (eigenpy hands a one-column matrix over as a vector: shapes restored)
    Jfull = np.asarray(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))
    J6full = Jfull.reshape(6, model.nv)
    Jfull = J6full[:3]
    pin.crba(model, data, q, pin.Convention.WORLD)
    Mfull = np.asarray(data.M).reshape(model.nv, model.nv)
    Mfull = np.triu(Mfull) + np.triu(Mfull, 1).T         # crba fills the upper triangle
    idx = [model.joints[model.getJointId(n)].idx_v for n in arm.joints]
    M, J = Mfull[np.ix_(idx, idx)], Jfull[:, idx]     # the other joints locked at their neutral value
    M_links = M
    arm_a = _per_joint(armature, arm, "--armature", "kg m^2")
    if arm_a is not None:
        M = M + np.diag(arm_a)
    _check_masses(arm, q, M)
    tcp_name = model.frames[fid].name
    G = inverse_inertia(M, J)
    g_u = float(u @ G @ u)
    g_max = float(np.linalg.eigvalsh(G).max())
    where = f"robot {arm.name}, frame {tcp_name}, pose ({', '.join(f'{x:g}' for x in pose)})"
    if not g_u > g_max / SINGULAR_RATIO:
        m_u = math.inf if g_u <= 0 else 1.0 / g_u
        raise ArmError(f"{where}: singular along u = ({', '.join(f'{x:.3g}' for x in u)}): the TCP can hardly move "
                       f"that way (m_u = {m_u:.3g} kg, over {SINGULAR_RATIO:g} x the lightest direction's "
                       f"{1 / g_max:.3g} kg); the mount, not the arm's inertia, would take the impact")
    m_free = 1.0 / g_u
    # (A2): the composite rigid body of the moving links (the subtree of the arm's first joint)
    root = min(model.getJointId(n) for n in arm.joints)
    Y = data.oYcrb[root]
    p = data.oMf[fid].translation
    m_locked = locked_effective_mass(Y.mass, Y.lever, Y.inertia, p, u)
    notes = []
    if arm_a is None:
        notes.append("no rotor inertia (the URDF's armature, 0 in example-robot-data): the drives' reflected "
                     "inertia, often the larger part on a geared arm, is not in m_u")
    if stiffness is None and damping is None and preset_gains and arm.gains is not None and not cartesian:
        stiffness, damping, source = arm.gains[0], arm.gains[1], f"joint impedance gains of {arm.gains[2]}"
    elif stiffness is None and damping is None:
        source = "Table 3's k_r and c_r (no controller gains given)"
    else:
        source = "Cartesian impedance given" if cartesian else "joint impedance gains given"
    table3 = simulation_params()
    K = D = None
    if cartesian:
        k_u = _cartesian(stiffness, u, "--stiffness", "N/m", table3.k_r)
        c_u = _cartesian(damping, u, "--damping", "N s/m", table3.c_r)
    else:
        K = _per_joint(stiffness, arm, "--stiffness", "N m/rad")
        D = _per_joint(damping, arm, "--damping", "N m s/rad")
        k_u = table3.k_r if K is None else along(K, J, u)
        c_u = table3.c_r if D is None else along(D, J, u)
    if stiffness is not None and not k_u > 0:
        raise ArmError(f"{where}: the stiffness seen along u is 0: a joint that moves the TCP along u has no "
                       "stiffness (the arm is not held that way)")
    if (stiffness is None) != (damping is None):
        notes.append(f"{'damping' if damping is None else 'stiffness'} not given: Table 3's "
                     f"{'c_r' if damping is None else 'k_r'}")
    tm = None
    if gear_stiffness is not None or gear_damping is not None:
        if inertia != "free":
            raise ArmError(f"robot {arm.name}: elastic drives give the two-mass robot, whose flange side is the "
                           "links' free-joint m_u: --inertia locked does not apply")
        tm = _elastic_drives(arm, where, M_links, u @ J, arm_a, gear_stiffness, gear_damping, cartesian)
    return Reduction(arm.name, str(arm.urdf), tcp_name, [float(x) for x in pose], [float(x) for x in u], inertia,
                     m_free, m_locked, float(Y.mass), float(k_u), float(c_u),
                     [] if arm_a is None else [float(x) for x in arm_a], source, M, u @ J, notes,
                     approach_motion(J6full[:, idx], u), K, D, tm)


def _elastic_drives(arm: Arm, where: str, M_links: np.ndarray, Ju: np.ndarray, armature, gear_stiffness,
                    gear_damping, cartesian: bool) -> dict:
    """(A7) checked: rotors and transmission stiffness on every joint that moves the TCP along u."""
    if gear_stiffness is None:
        raise ArmError(f"robot {arm.name}: --gear-damping needs --gear-stiffness (the elastic drives' springs)")
    if cartesian:
        raise ArmError(f"robot {arm.name}: elastic drives (--gear-stiffness) act per joint; a Cartesian impedance "
                       "does not say how the controller meets them")
    if armature is None:
        raise ArmError(f"robot {arm.name}: elastic drives need the rotors' inertia (--armature, or --gear-ratio "
                       "with --rotor-inertia): the motor side of the two-mass robot")
    k_g = _per_joint(gear_stiffness, arm, "--gear-stiffness", "N m/rad")
    c_g = np.zeros(arm.n) if gear_damping is None else _per_joint(gear_damping, arm, "--gear-damping", "N m s/rad")
    t = two_mass(M_links, Ju, armature, k_g, c_g)
    if not t["m_m"] > 1e-12 * t["m_f"]:
        raise ArmError(f"{where}: no joint that moves the TCP along u has a rotor inertia (--armature): the "
                       "two-mass robot's motor side m_m along u would be 0")
    if not t["k_g"] > 0:
        raise ArmError(f"{where}: a joint that moves the TCP along u has no gear stiffness: the two-mass robot's "
                       "k_g along u would be 0 (the joint is not held)")
    return {k: float(v) for k, v in t.items()}


def approach_motion(J6: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(A6) s [rad/m]: the joint motion that moves the TCP 1 m along u at fixed orientation, the minimum-norm
    solution J6^+ (u, 0) of the 6 x n frame Jacobian (world-aligned axes) -- what a controller tracking a straight
    Cartesian approach asks of the joints (q_d = q0 + s x_c). Where the orientation cannot be kept (fewer than six
    joints, or a wrist singularity) the least-squares solution is scaled so that J_u s = 1 (the TCP follows x_c
    along u)."""
    s = np.linalg.pinv(J6) @ np.concatenate([u, np.zeros(3)])
    return s / float((u @ J6[:3]) @ s)


def _cartesian(values, u: np.ndarray, what: str, unit: str, default: float) -> float:
    """u^T diag(values) u for one isotropic value or three on the world axes (A4); ``default`` when None."""
    if values is None:
        return default
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.size == 1:
        v = np.full(3, float(v[0]))
    if v.size != 3 or not np.all(np.isfinite(v)) or np.any(v < 0):
        raise ArmError(f"{what} of a Cartesian impedance must be one or three finite numbers >= 0 [{unit}] "
                       f"(world x, y, z), got {list(v)}")
    return float(u @ np.diag(v) @ u)
