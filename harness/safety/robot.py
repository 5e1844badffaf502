"""``eecosim robot``: a real arm (URDF) in a pose reduced to the robot of Table 3, and the ``--robot`` options of
``eecosim envelope`` and ``eecosim design``.

    eecosim robot NAME|URDF [--tcp FRAME] --pose q1,...,qn --direction x,y,z [--inertia free|locked]
                  [--stiffness K[,..]] [--damping D[,..]] [--cartesian] [--preset-gains]
                  [--armature A[,..] | --gear-ratio N[,..] --rotor-inertia I[,..]]
                  [--end-effector bistable|rigid] [--write-system FILE.toml [--n-joint]] [--json]

prints the effective mass m_u along the direction (free joints and locked joints), the controller seen along it
and the reduced robot (m_r, k_r, c_r) (:func:`eecosim.models.arm.reduce`), and writes the paper's collision system
(fig5, the bi-stable end-effector; fig4 with ``--end-effector rigid``) with that robot, or with ``--n-joint``
the arm's n joints at the pose (the RobotArm FMU, :mod:`eecosim.models.arm_joints`). ``envelope --robot ...``
and ``design --robot ...`` take the same options and study the reduced robot instead of Table 3's.
"""

from __future__ import annotations

import json
from pathlib import Path

ROBOT_SYMBOLS = ("m_r", "k_r", "c_r")
TRANSMISSION = ("m_m", "k_g", "c_g")    # the two-mass robot of elastic drives (eecosim.models.arm (A7))
#: the arms by name (eecosim.models.arm.ARMS; a test holds the two equal: this module imports no numpy at start-up)
ARM_NAMES = ("panda", "ur3", "ur5", "ur10", "xarm7", "kinova", "z1")


def _numbers(args, text: str | None, what: str) -> list[float] | None:
    """``a,b,c`` as floats (None stays None); the usage error names the option."""
    if text is None:
        return None
    try:
        out = [float(x) for x in text.split(",")]
    except ValueError:
        raise args.usage_error(f"{what} expects numbers separated by commas, got {text!r}") from None
    return out


def add_arguments(p, positional: bool) -> None:
    """The arm options; ``positional``: the arm is the command's argument (``robot``), else ``--robot``."""
    names = ", ".join(ARM_NAMES)
    if positional:
        p.add_argument("robot", metavar="NAME|URDF", help=f"an arm of example-robot-data ({names}) or a URDF file")
    else:
        p.add_argument("--robot", metavar="NAME|URDF", help=f"study this arm instead of Table 3's robot: an arm of "
                       f"example-robot-data ({names}) or a URDF file, reduced at --pose along --direction "
                       "(see eecosim robot -h)")
    p.add_argument("--tcp", metavar="FRAME", help="the frame that is hit (default: the named arm's, e.g. panda_hand, "
                   "tool0)")
    p.add_argument("--pose", metavar="q1,...,qn", help="the arm's joint values in URDF order [rad, m] (grippers and "
                   "other joints at their neutral value)")
    p.add_argument("--direction", metavar="x,y,z", help="approach direction of the TCP, world axes (normalised)")
    p.add_argument("--inertia", choices=("free", "locked"), default="free", help="m_r from free joints (operational-"
                   "space inertia, default) or locked joints (composite rigid body: a stiff, high-gain arm)")
    p.add_argument("--stiffness", metavar="K[,...]", help="joint stiffness [N m/rad] (one, or one per joint; with "
                   "--cartesian: N/m, one or x,y,z); default: Table 3's k_r")
    p.add_argument("--damping", metavar="D[,...]", help="joint damping [N m s/rad] (with --cartesian: N s/m); "
                   "default: Table 3's c_r")
    p.add_argument("--cartesian", action="store_true", help="--stiffness/--damping are a Cartesian impedance's "
                   "translational gains")
    p.add_argument("--preset-gains", action="store_true", help="the named arm's published example gains (panda: "
                   "libfranka's joint impedance example)")
    p.add_argument("--armature", metavar="A[,...]", help="reflected rotor inertia per joint [kg m^2] (one, or one "
                   "per joint; the URDFs of example-robot-data have none)")
    p.add_argument("--gear-ratio", metavar="N[,...]", help="gear ratios (with --rotor-inertia: armature N^2 I_m)")
    p.add_argument("--rotor-inertia", metavar="I[,...]", help="rotor inertias [kg m^2] (with --gear-ratio)")
    p.add_argument("--gear-stiffness", metavar="K_G[,...]", help="elastic drives: the transmissions' stiffness "
                   "[N m/rad] (one, or one per joint; with the rotors' --armature): the two-mass robot (m_m, k_g, "
                   "c_g) instead of one mass")
    p.add_argument("--gear-damping", metavar="C_G[,...]", help="the transmissions' damping [N m s/rad] (with "
                   "--gear-stiffness; default 0)")


def reduction(args):
    """The :class:`eecosim.models.arm.Reduction` of the arm options (None without an arm)."""
    robot = getattr(args, "robot", None)
    if robot is None:
        return None
    from eecosim.models import arm

    if args.pose is None or args.direction is None:
        raise args.usage_error("a robot arm needs --pose q1,...,qn and --direction x,y,z")
    armature = _numbers(args, args.armature, "--armature")
    gear, rotor = _numbers(args, args.gear_ratio, "--gear-ratio"), _numbers(args, args.rotor_inertia,
                                                                           "--rotor-inertia")
    if (gear is None) != (rotor is None):
        raise args.usage_error("--gear-ratio and --rotor-inertia go together (armature = N^2 I_m)")
    if gear is not None:
        if armature is not None:
            raise args.usage_error("give --armature or --gear-ratio with --rotor-inertia, not both")
        if len(gear) != len(rotor):
            raise args.usage_error(f"--gear-ratio has {len(gear)} values, --rotor-inertia {len(rotor)}")
        armature = list(arm.reflected_inertia(gear, rotor))
    a = arm.load_arm(robot)
    return arm.reduce(a, _numbers(args, args.pose, "--pose"), _numbers(args, args.direction, "--direction"),
                      args.tcp, inertia=args.inertia, stiffness=_numbers(args, args.stiffness, "--stiffness"),
                      damping=_numbers(args, args.damping, "--damping"), armature=armature,
                      cartesian=args.cartesian, preset_gains=args.preset_gains,
                      gear_stiffness=_numbers(args, args.gear_stiffness, "--gear-stiffness"),
                      gear_damping=_numbers(args, args.gear_damping, "--gear-damping"))


def robot_sets(args, sets: dict) -> tuple[dict, dict | None]:
    """``sets`` with the reduced robot's m_r, k_r, c_r when an arm is given (a ``--set`` of them is then refused),
    and the reduction as a dict (None without an arm)."""
    red = reduction(args)
    if red is None:
        return sets, None
    clash = [k for k in (*ROBOT_SYMBOLS, *TRANSMISSION) if k in sets and (k in ROBOT_SYMBOLS or red.two_mass)]
    if clash:
        raise args.usage_error(f"--set {', '.join(clash)}: given by --robot (the arm's reduction); drop one")
    return {**sets, **{k: float(f"{v:.6g}") for k, v in red.params().items()}}, red.as_dict()


def describe(d: dict) -> str:
    """The reduction as a few lines of text."""
    u = ", ".join(f"{x:.3g}" for x in d["direction"])
    pose = ", ".join(f"{x:g}" for x in d["pose"])
    lines = [f"{d['robot']}: frame {d['tcp']}, pose ({pose}), direction u = ({u})",
             f"  m_u, free joints (operational-space inertia)   {d['m_u_free']:.4g} kg",
             f"  m_u, locked joints (composite rigid body)      {d['m_u_locked']:.4g} kg "
             f"(moving links {d['m_moving']:.4g} kg)",
             f"  k_u, c_u along u                               {d['k_u']:.4g} N/m, {d['c_u']:.4g} N s/m "
             f"({d['gains']})"]
    if d["armature"]:
        lines.append("  armature                                       "
                     + ", ".join(f"{x:.3g}" for x in d["armature"]) + " kg m^2")
    lines.append(f"reduced robot (Table 3, {d['inertia']} joints): m_r = {d['m_r']:.4g} kg, k_r = {d['k_r']:.4g} N/m, "
                 f"c_r = {d['c_r']:.4g} N s/m (natural frequency {d['f_r_Hz']:.3g} Hz)")
    if "k_g" in d:
        lines.append(f"elastic drives, the two-mass robot: flange side m_f = {d['m_f']:.4g} kg, motor side "
                     f"m_m = {d['m_m']:.4g} kg, transmission k_g = {d['k_g']:.4g} N/m, c_g = {d['c_g']:.4g} N s/m")
    lines += [f"note: {n}" for n in d["notes"]]
    return "\n".join(lines) + "\n"


def arm_parameters(joints: dict) -> dict:
    """The RobotArm FMU's parameters (fmus/robot_arm.py: n, M_i_j, K_i, D_i, J_u_i, s_i, 0-based, the unused
    entries 0) of :meth:`eecosim.models.arm.Reduction.joint_model`."""
    from eecosim.models.arm_joints import ARM_N_MAX

    n = joints["n"]
    if n > ARM_N_MAX:
        raise ValueError(f"the RobotArm FMU takes at most {ARM_N_MAX} joints, the arm has {n}")
    par: dict = {"n": n}
    for i in range(ARM_N_MAX):
        for j in range(ARM_N_MAX):
            par[f"M_{i}_{j}"] = joints["M"][i][j] if i < n and j < n else 0.0
    for sym in ("K", "D", "J_u", "s"):
        for i in range(ARM_N_MAX):
            par[f"{sym}_{i}"] = joints[sym][i] if i < n else 0.0
    return par


def system_text(d: dict, end_effector: str = "bistable", joints: dict | None = None) -> str:
    """The paper's collision system (fig5 bi-stable, fig4 rigid) with the reduced robot, as a TOML system file;
    with ``joints`` (:meth:`eecosim.models.arm.Reduction.joint_model`) the robot is the n-joint RobotArm FMU
    (the obstacle placed as for the reduced robot) and the force coupling the interface model, which RobotArm
    exports exactly (its 2n joint states) and both end-effectors take (their ``Ifm`` FMUs)."""
    from eecosim.engine.formats.toml import dump_toml
    from eecosim.paper.systems import file_coupling, scenario_system

    name = {"bistable": "fig5", "rigid": "fig4"}[end_effector]
    par = {k: d[k] for k in (*ROBOT_SYMBOLS, *TRANSMISSION) if k in d}
    sysm = scenario_system(name, coupling="interface" if joints else file_coupling(name), **par)
    sysm.name = f"{name}-{d['robot']}"
    pose = ",".join(f"{x:g}" for x in d["pose"])
    u = ",".join(f"{x:.6g}" for x in d["direction"])
    head = (f"# The collision of scenario {name} with the robot {d['robot']} reduced at frame {d['tcp']}, pose {pose},\n"
            f"# direction {u} ({d['inertia']} joints): m_r = {d['m_r']:.6g} kg, k_r = {d['k_r']:.6g} N/m, "
            f"c_r = {d['c_r']:.6g} N s/m"
            + (f"; elastic drives: m_m = {d['m_m']:.6g} kg, k_g = {d['k_g']:.6g} N/m, c_g = {d['c_g']:.6g} N s/m"
               if "k_g" in d else "")
            + f".\n# Written by eecosim robot (eecosim.models.arm); {d['gains']}.\n")
    if joints:
        robot = next(c for c in sysm.components if c.name == "robot")
        keep = {k: v for k, v in robot.parameters.items() if k not in ROBOT_SYMBOLS}
        robot.fmu = "builtin:RobotArm"
        robot.parameters = {**keep, **arm_parameters(joints)}
        head += (f"# The robot is the n-joint arm at that pose (builtin:RobotArm, {joints['n']} joints linearised, "
                 "eecosim.models.arm_joints); the reduction above placed the obstacle.\n"
                 f"# The force coupling is the interface model: RobotArm exports its exact model of "
                 f"{2 * joints['n']} joint states.\n")
    return head + dump_toml(sysm)


def cmd_robot(args) -> int:
    if args.n_joint and not args.write_system:
        raise args.usage_error("--n-joint goes with --write-system FILE.toml (the system's robot)")
    if args.n_joint and args.gear_stiffness:
        raise args.usage_error("--n-joint: the RobotArm FMU's drives are rigid; elastic ones (--gear-stiffness) "
                               "reduce to the two-mass robot (drop --n-joint)")
    red = reduction(args)
    d = red.as_dict()
    if args.write_system:
        path = Path(args.write_system)
        path.parent.mkdir(parents=True, exist_ok=True)
        joints = red.joint_model() if args.n_joint else None
        path.write_text(system_text(d, args.end_effector, joints))
        d["system"] = str(path)
    if args.json:
        print(json.dumps(d, indent=1))
    else:
        print(describe(d), end="")
        if args.write_system:
            print(f"wrote {args.write_system} (eecosim run {args.write_system})")
    return 0


def add_parser(sub, *, usage_error) -> None:
    r = sub.add_parser("robot", help="a robot arm (URDF) in a pose: its effective mass along a direction and the "
                       "reduced robot of Table 3 (m_r, k_r, c_r); writes a system file")
    add_arguments(r, positional=True)
    r.add_argument("--end-effector", choices=("bistable", "rigid"), default="bistable",
                   help="end-effector of the system file (fig5 bi-stable, fig4 rigid)")
    r.add_argument("--write-system", metavar="FILE.toml", help="write the collision system with the reduced robot")
    r.add_argument("--n-joint", action="store_true", help="--write-system with the arm's n joints at the pose "
                   "(builtin:RobotArm; needs joint --stiffness and --damping, or --preset-gains) instead of the "
                   "reduced one-mass robot")
    r.add_argument("--json", action="store_true", help="print the numbers as JSON")
    r.set_defaults(func=cmd_robot, usage_error=usage_error)
