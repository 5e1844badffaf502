"""Study: the safe speed of real arms (issue 24): Panda and UR5 of example-robot-data, two poses and two approach
directions each, with the rigid tool and the paper's bi-stable end-effector against the hand, the chest and the
upper arm, transient and clamped; v_max from three models of the arm side by side:

* ``n_joint``: the RobotArm FMU, the n joints linearised at the contact pose (:mod:`eecosim.models.arm_joints`),
  co-simulated (averaged coupling, 1 ms) -- the envelope of :func:`eecosim.safety.envelope.envelope_task`;
* ``one_mass``: the one-mass reduction m_r = m_u (free joints), k_r = k_u, c_r = c_u (:mod:`eecosim.models.arm`),
  co-simulated the same way;
* ``nonlinear``: the full nonlinear arm (pinocchio, :mod:`eecosim.models.arm_reference`), the monolithic
  reference; its v_max is the safe/unsafe boundary refined from a bracket of +-0.5 % around the n-joint's (moved
  until it holds one), not a scan of its own (each run takes seconds).

    python benchmarks/robots.py [--out DIR] [--workers N] [--quick] [--report]

The joint gains: the Panda's are libfranka's joint impedance example (the only published ones); the UR5 (position
controlled, no published impedance) gets gains that put each joint alone at Table 3's axis frequency and damping
ratio at pose A (K_i = omega_r^2 M_ii, D_i = 2 zeta_r omega_r M_ii, omega_r = sqrt(k_r/m_r) = 165 rad/s,
zeta_r = 0.026; :func:`eecosim.models.arm_reference.uniform_gains`), kept for pose B. No rotor inertia (the URDFs
carry none). For the rigid tool against the hand, the Annex A.3 speed with m_R = m_u + m_t beside the three.
Writes ``robots.md``, ``robots.json``, ``robots_vmax.png`` and ``panda_mu_map.png`` (m_u along x over a grid of
the Panda's joints 2 and 4) into ``--out`` (default a temporary folder; the reviewed study is
``--out results/robots``); each sweep is kept under ``cases/CASE/MODEL`` so a rerun resumes. Needs the robots
extra.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import _common as C  # (puts the source tree on sys.path)

from eecosim.models import arm
from eecosim.models.body_regions import annex_speed, region
from eecosim.models.params import simulation_params
from eecosim.safety import envelope as env

CASES = [   # (robot, pose name, pose [rad])
    ("panda", "A", (0, -0.3, 0, -2.2, 0, 2.0, 0.8)),
    ("panda", "B", (0, -math.pi / 4, 0, -3 * math.pi / 4, 0, math.pi / 2, math.pi / 4)),
    ("ur5", "A", (0, -1.57, 1.57, -1.57, -1.57, 0)),
    ("ur5", "B", (0, -2.0, 1.0, -0.6, -1.57, 0)),
]
DIRECTIONS = {"x": (1.0, 0.0, 0.0), "-z": (0.0, 0.0, -1.0)}
OBSTACLES = ["hand", "hand:clamped", "chest", "chest:clamped", "upper_arm", "upper_arm:clamped"]
END_EFFECTORS = ["rigid", "bistable"]
MODELS = ("n_joint", "one_mass", "nonlinear")
BRACKET = 1.005         # the nonlinear reference's first bracket: the n-joint's v_max / BRACKET .. * BRACKET
WIDEN = 1.05            # and where it does not hold the boundary, the next one moves by this factor
ROUNDS = 4


def gains(robot: str) -> tuple[list[float], list[float], str]:
    """The joint gains of the study (see the module's docstring)."""
    a = arm.load_arm(robot)
    if a.gains is not None:
        return list(a.gains[0]), list(a.gains[1]), f"libfranka joint impedance example ({a.gains[2]})"
    from eecosim.models.arm_reference import uniform_gains

    p = simulation_params()
    w, z = math.sqrt(p.k_r / p.m_r), p.c_r / (2 * math.sqrt(p.k_r * p.m_r))
    pose = next(q for r, n, q in CASES if r == robot and n == "A")
    K, D = uniform_gains(arm.reduce(a, pose, (1, 0, 0)).M, w, z)
    return ([float(f"{x:.3g}") for x in K], [float(f"{x:.3g}") for x in D],
            f"each joint alone at Table 3's {w:.0f} rad/s, damping ratio {z:.3f}, at pose A (our choice)")


def reductions() -> list[dict]:
    out = []
    for robot, pose_name, pose in CASES:
        a = arm.load_arm(robot)
        K, D, source = gains(robot)
        for dname, u in DIRECTIONS.items():
            r = arm.reduce(a, pose, u, stiffness=K, damping=D)
            out.append({"case": f"{robot}-{pose_name}-{dname.replace('-', 'm')}", "pose_name": pose_name,
                        "direction_name": dname, **r.as_dict(), "gains": source, "K": K, "D": D,
                        "urdf": f"example-robot-data robots/{arm.ARMS[robot].urdf}", "joints": r.joint_model()})
    return out


def _points(d: dict, obstacles: list[str]) -> list[dict]:
    return env.plan(END_EFFECTORS, obstacles, {k: float(f"{d[k]:.6g}") for k in ("m_r", "k_r", "c_r")})


def _arm(d: dict, model: str) -> dict | None:
    """The envelope's ``arm`` option of a model (None: the one-mass robot)."""
    if model == "n_joint":
        return {"joints": d["joints"]}
    if model == "nonlinear":
        return {"robot": d["robot"], "pose": d["pose"], "direction": d["direction"], "tcp": d["tcp"], "K": d["K"],
                "D": d["D"]}
    return None


def _rows(recs: list[dict]) -> list[dict]:
    return [r["metrics"] if r["status"] == "ok" else {**r["point"], "v_max": None, "error": r.get("error")}
            for r in recs]


def run_case(d: dict, out: Path, workers: int | None, quick: bool, nonlinear: bool = True,
             cosim_rows: list[dict] | None = None) -> list[dict]:
    """The case's envelopes: the n-joint and one-mass ones scanned (or ``cosim_rows``, kept from an earlier
    run), then (``nonlinear``) the nonlinear reference's bracketed."""
    obstacles = OBSTACLES[:2] if quick else OBSTACLES
    options = {"engine": "cosim", "v_lo": env.V_RANGE[0], "v_hi": env.V_RANGE[1],
               "n_scan": 6 if quick else env.N_SCAN, "rel_tol": 0.02 if quick else env.REL_TOL}
    rows = list(cosim_rows or [])
    for model in MODELS[:2] if cosim_rows is None else ():
        recs = env.run_envelope(_points(d, obstacles), out / "cases" / d["case"] / model, workers=workers,
                                progress=False, **options, **({"arm": _arm(d, model)} if _arm(d, model) else {}))
        rows += [{"case": d["case"], "model": model, **r} for r in _rows(recs)]
    if not nonlinear:
        return rows
    return rows + _bracketed(d, _points(d, obstacles), rows, "n_joint", out / "cases" / d["case"], workers,
                             options, _arm(d, "nonlinear"))


def _bracketed(d: dict, points: list[dict], rows: list[dict], ref_model: str, where: Path, workers: int | None,
               options: dict, arm_option: dict, model: str = "nonlinear") -> list[dict]:
    """The nonlinear reference's v_max of each point: the safe/unsafe boundary refined from a +-0.5 % bracket
    around ``ref_model``'s v_max (moved by 5 % until it holds one)."""
    ref = {(r["end_effector"], r["obstacle"]): r["v_max"] for r in rows if r["model"] == ref_model}
    rows = []
    todo = {}
    for pt in points:
        v = ref.get((pt["end_effector"], pt["obstacle"]))
        if v is None:
            continue
        v = min(max(v, env.V_RANGE[0]), env.V_RANGE[1])
        todo[(pt["end_effector"], pt["obstacle"])] = {**pt, "v_lo": max(env.V_RANGE[0], round(v / BRACKET, 6)),
                                                      "v_hi": min(env.V_RANGE[1], round(v * BRACKET, 6))}
    opts = {**options, "engine": "arm", "n_scan": 2, "arm": arm_option}
    for k in range(1, ROUNDS + 1):
        if not todo:
            break
        recs = env.run_envelope(list(todo.values()), where / f"{model}-{k}", workers=workers, progress=False,
                                **opts)
        again = {}
        for r in _rows(recs):
            key = (r["end_effector"], r["obstacle"])
            pt = todo[key]
            lo_unsafe = r.get("v_max") == 0.0 and pt["v_lo"] > env.V_RANGE[0]
            hi_safe = r.get("capped") and pt["v_hi"] < env.V_RANGE[1]
            if (lo_unsafe or hi_safe) and k < ROUNDS:
                lo, hi = ((pt["v_lo"] / WIDEN, pt["v_lo"]) if lo_unsafe else (pt["v_hi"], pt["v_hi"] * WIDEN))
                again[key] = {**pt, "v_lo": max(env.V_RANGE[0], round(lo, 6)),
                              "v_hi": min(env.V_RANGE[1], round(hi, 6))}
                continue
            rows.append({"case": d["case"], "model": model, "rounds": k,
                         "bracket_held": not (lo_unsafe or hi_safe), **r})
        todo = again
    return rows


#: (N8) the elastic-drive row: illustrative drives of a harmonic-drive arm of the Panda's size, not Panda
#: measurements (Franka publishes neither its rotor inertia nor its gear stiffness): rotors N^2 I_m [kg m^2] (gear
#: ratio about 100, rotor inertia 1e-5..3e-5 kg m^2), gear stiffness [N m/rad] and damping [N m s/rad] of the order
#: reported for harmonic drives of lightweight arms (1e4 N m/rad)
ELASTIC = {"case": "panda-A-x", "armature": [0.3, 0.3, 0.3, 0.3, 0.1, 0.1, 0.1],
           "gear_stiffness": [1e4, 1e4, 1e4, 1e4, 5e3, 5e3, 5e3], "gear_damping": [10.0, 10.0, 10.0, 10.0, 5.0, 5.0, 5.0],
           "obstacles": ["hand", "hand:clamped"]}


def run_elastic(out: Path, workers: int | None) -> dict:
    """The elastic-drive row: v_max of the two-mass reduction (A7, co-simulated), of the one-mass reduction with
    the rotors rigidly coupled (m_r = m_f + m_m, A3) and of the nonlinear arm with elastic drives (N8), bracketed
    around the two-mass one's."""
    robot, pose_name, _ = ELASTIC["case"].split("-")
    pose = next(q for r, n, q in CASES if r == robot and n == pose_name)
    K, D, source = gains(robot)
    a = arm.load_arm(robot)
    u = DIRECTIONS["x"]
    red = arm.reduce(a, pose, u, stiffness=K, damping=D, armature=ELASTIC["armature"],
                     gear_stiffness=ELASTIC["gear_stiffness"], gear_damping=ELASTIC["gear_damping"])
    rigid = arm.reduce(a, pose, u, stiffness=K, damping=D, armature=ELASTIC["armature"])
    d = {"case": ELASTIC["case"] + "-elastic", **red.as_dict(), "K": K, "D": D, "gains": source,
         **{k: ELASTIC[k] for k in ("armature", "gear_stiffness", "gear_damping")}}
    options = {"engine": "cosim", "v_lo": env.V_RANGE[0], "v_hi": env.V_RANGE[1], "n_scan": env.N_SCAN,
               "rel_tol": env.REL_TOL}
    where = out / "cases" / d["case"]
    rows = []
    for model, r in (("two_mass", red), ("one_mass_rigid_drives", rigid)):
        pts = env.plan(END_EFFECTORS, ELASTIC["obstacles"], {k: float(f"{v:.6g}") for k, v in r.params().items()})
        recs = env.run_envelope(pts, where / model, workers=workers, progress=False, **options)
        rows += [{"case": d["case"], "model": model, **x} for x in _rows(recs)]
    pts = env.plan(END_EFFECTORS, ELASTIC["obstacles"], {k: float(f"{v:.6g}") for k, v in red.params().items()})
    arm_option = {"robot": robot, "pose": list(pose), "direction": list(u), "tcp": red.tcp, "K": K, "D": D,
                  **{k: ELASTIC[k] for k in ("armature", "gear_stiffness", "gear_damping")}}
    rows += _bracketed(d, pts, rows, "two_mass", where, workers, options, arm_option, "nonlinear_elastic")
    return {"arm": d, "rigid_drives": rigid.as_dict(), "rows": rows}


def elastic_markdown(e: dict, wall: float) -> str:
    d, rd = e["arm"], e["rigid_drives"]
    v = {}
    for r in e["rows"]:
        v.setdefault((r["end_effector"], r["obstacle"]), {})[r["model"]] = r.get("v_max")
        if r["model"] == "nonlinear_elastic" and not r.get("bracket_held", True):
            v[(r["end_effector"], r["obstacle"])]["nonlinear_elastic"] = None
    lines = ["# Elastic drives: the two-mass reduction (A7) against the nonlinear arm with elastic joints (N8)", "",
             f"Written by `python benchmarks/robots.py --elastic --out results/robots` ({wall:.0f} s on "
             f"{C.cpu_model()}). {d['case']}: the Panda in pose A, hit at its hand along x, libfranka's joint gains "
             "on the rotors; illustrative drives, not Panda measurements (Franka publishes neither its rotor inertia "
             "nor its gear stiffness): rotors N^2 I_m = " + ", ".join(f"{x:g}" for x in d["armature"]) +
             " kg m^2, gears K_g = " + ", ".join(f"{x:g}" for x in d["gear_stiffness"]) + " N m/rad, C_g = " +
             ", ".join(f"{x:g}" for x in d["gear_damping"]) + " N m s/rad. See docs/robots.md (A7), "
             "`eecosim.models.arm_reference` (N8).", "",
             f"Two-mass reduction along u: m_f = {d['m_f']:.3f} kg (the links), m_m = {d['m_m']:.3f} kg (the rotors), "
             f"k_g = {d['k_g']:.4g} N/m, c_g = {d['c_g']:.4g} N s/m, k_r = {d['k_r']:.4g} N/m, "
             f"c_r = {d['c_r']:.4g} N s/m; rigid drives: m_r = {rd['m_r']:.3f} kg.", "",
             "| end-effector | obstacle | two-mass (A7) | one mass, rigid drives (A3) | nonlinear, elastic (N8) | "
             "two-mass vs nonlinear | rigid drives vs nonlinear |", "|---|---|---|---|---|---|---|"]
    for ee in END_EFFECTORS:
        for o in ELASTIC["obstacles"]:
            c = v.get((ee, o), {})
            lines.append(f"| {ee} | {o} | {_f(c.get('two_mass'))} | {_f(c.get('one_mass_rigid_drives'))} | "
                         f"{_f(c.get('nonlinear_elastic'))} | {_dev(c.get('two_mass'), c.get('nonlinear_elastic'))} | "
                         f"{_dev(c.get('one_mass_rigid_drives'), c.get('nonlinear_elastic'))} |")
    lines += ["", "v_max [m/s]: the co-simulations' envelope (1 ms, averaged coupling, boundaries to 0.5 %); the "
              "nonlinear arm's boundary refined to 0.5 % from a +-0.5 % bracket around the two-mass v_max. -: no "
              "boundary found in the brackets."]
    return "\n".join(lines) + "\n"


def mu_map(path: Path, n: int = 41) -> Path:
    """m_u along x at the Panda's hand over joints 2 and 4 (the others as in pose A)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    a = arm.load_arm("panda")
    lo, hi = a.model.lowerPositionLimit, a.model.upperPositionLimit
    q2 = np.linspace(lo[1], hi[1], n)
    q4 = np.linspace(lo[3], hi[3], n)
    m = np.full((n, n), np.nan)
    for i, b in enumerate(q4):
        for j, s in enumerate(q2):
            try:
                m[i, j] = arm.reduce(a, (0, s, 0, b, 0, 2.0, 0.8), (1, 0, 0)).m_u_free
            except arm.ArmError:      # singular along x: left blank
                pass
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    im = ax.pcolormesh(q2, q4, m, shading="auto", cmap="viridis", vmax=np.nanpercentile(m, 98))
    fig.colorbar(im, ax=ax, label="m_u along x [kg]")
    ax.plot([-0.3], [-2.2], "r+", ms=12)
    ax.set_xlabel("panda_joint2 [rad]")
    ax.set_ylabel("panda_joint4 [rad]")
    ax.set_title("Panda hand: effective mass along x (q1=q3=q5=0, q6=2.0, q7=0.8)\n+: pose A; blank: singular along x")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_vmax(rows: list[dict], path: Path) -> Path:
    """v_max of the one-mass reduction and of the nonlinear reference against the n-joint FMU's."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    v = _table(rows)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    for ax, ee in zip(axes, END_EFFECTORS):
        for model, mark in (("one_mass", "o"), ("nonlinear", "x")):
            pts = [(c["n_joint"], c[model]) for (e, _, _), c in v.items() if e == ee
                   and c.get("n_joint") and c.get(model)]
            ax.plot([a for a, _ in pts], [b for _, b in pts], mark, label=model.replace("_", "-"), alpha=0.8)
        top = max([c["n_joint"] for (e, _, _), c in v.items() if e == ee and c.get("n_joint")] or [1.0]) * 1.1
        ax.plot([0, top], [0, top], "k-", lw=0.5)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("v_max, n-joint RobotArm FMU [m/s]")
        ax.set_title(f"{ee} end-effector (8 arm cases x 6 obstacles)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("v_max [m/s]")
    axes[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _table(rows: list[dict]) -> dict:
    """{(end_effector, case, obstacle): {model: v_max, model + "_note": ...}}."""
    out: dict = {}
    for r in rows:
        cell = out.setdefault((r["end_effector"], r["case"], r["obstacle"]), {})
        cell[r["model"]] = r.get("v_max")
        if r["model"] == "nonlinear":
            cell["path_end"] = bool(r.get("path_end_speeds"))
            cell["held"] = r.get("bracket_held", True)
            speeds = [x[0] for x in r.get("samples") or []]
            if not cell["held"] and speeds:       # the last bracket was all unsafe or all safe
                cell["bound"] = f"< {min(speeds):.3f}" if r.get("v_max") == 0.0 else f"> {max(speeds):.3f}"
                cell["nonlinear"] = None
    return out


def _f(v) -> str:
    return "-" if v is None else f"{v:.3f}"


def _dev(a, b) -> str:
    return "-" if not a or not b else f"{a / b - 1:+.1%}"


def markdown(reds: list[dict], rows: list[dict], wall: float, nonlinear_only: dict | None = None) -> str:
    p = simulation_params()
    hand = region("hand")
    how = ("Written by `python benchmarks/robots.py --out results/robots --no-nonlinear ur5-B-x,ur5-B-mz` "
           f"(the last invocation {wall:.0f} s on {C.cpu_model()}, resuming the sweeps under `cases/`; the first "
           "six cases' nonlinear references took about 35 min on 2 shared cores)")
    if nonlinear_only:
        how += (f", then `--nonlinear-only {','.join(nonlinear_only['cases'])}` "
                f"({nonlinear_only['wall_s']:.0f} s), the nonlinear references of those cases with the command path "
                "and start of `eecosim.models.arm_reference` (N3, N5) as they are now; the other rows as reviewed "
                "(their nonlinear peaks, re-run with that code at the safe and unsafe speeds next to the boundary of "
                "two rows per case, move by at most 1e-4: no v_max moves at the searches' resolution)")
    lines = ["# Safe speed of real arms: Panda and UR5 (example-robot-data)", "", how + ". "
             "Each arm is hit at its hand frame (Panda `panda_hand`, UR5 `tool0`) along the approach direction u, "
             "in three models: the n joints linearised at the contact pose (the RobotArm FMU, co-simulated), the "
             "one-mass reduction m_r = m_u (free joints), k_r = k_u, c_r = c_u (`eecosim robot`, co-simulated), and "
             "the full nonlinear arm (pinocchio forward dynamics, the monolithic reference "
             "`eecosim.models.arm_reference`). The co-simulations: the envelope (1 ms, averaged coupling, V_c "
             "scanned 0.01..2 m/s, boundaries to 0.5 %); the nonlinear reference: the first safe/unsafe boundary "
             "refined to 0.5 % from a +-0.5 % bracket around the n-joint's v_max (moved by 5 % until it holds one). "
             "No rotor inertia (the URDFs carry none). See docs/robots.md.", "",
             "## The arms", "",
             "| case | pose [rad] | u | m_u free [kg] | m_u locked [kg] | k_u [N/m] | c_u [N s/m] | f_u [Hz] |",
             "|---|---|---|---|---|---|---|---|"]
    for d in reds:
        pose = ", ".join(f"{x:.4g}" for x in d["pose"])
        lines.append(f"| {d['case']} | {pose} | {d['direction_name']} | {d['m_u_free']:.3f} | "
                     f"{d['m_u_locked']:.3f} | {d['k_u']:.4g} | {d['c_u']:.4g} | {d['f_r_Hz']:.3g} |")
    seen = {}
    for d in reds:
        seen.setdefault(d["robot"], (d["gains"], d["K"], d["D"]))
    lines += ["", "Joint gains (K [N m/rad]; D [N m s/rad]): " + "; ".join(
        f"{r}: {src}, K = {', '.join(f'{x:g}' for x in K)}, D = {', '.join(f'{x:g}' for x in D)}"
        for r, (src, K, D) in seen.items()) + ". m_u locked (the composite rigid body, Wang, Dehio, Kheddar, "
        "RA-L 2022) for comparison; the models use the joint-space inertia.", "",
        "## v_max [m/s]: n-joint FMU, one-mass reduction, nonlinear reference", "",
        "| case | end-effector | obstacle | n-joint | one-mass | nonlinear | one-mass vs nonlinear | "
        "n-joint vs nonlinear |", "|---|---|---|---|---|---|---|---|"]
    v = _table(rows)
    for d in reds:
        for ee in END_EFFECTORS:
            for o in OBSTACLES:
                c = v.get((ee, d["case"], o))
                if c is None:
                    continue
                nl = (_f(c.get("nonlinear")) if c.get("held", True) else c["bound"]) + ("*" if c.get("path_end")
                                                                                        else "")
                lines.append(f"| {d['case']} | {ee} | {o} | {_f(c.get('n_joint'))} | {_f(c.get('one_mass'))} | "
                             f"{nl} | {_dev(c.get('one_mass'), c.get('nonlinear'))} | "
                             f"{_dev(c.get('n_joint'), c.get('nonlinear'))} |")
    lines += ["", "\\*: at some speed the nonlinear arm's path left its reach after the contact (joint limit or "
              "singularity, `eecosim.models.arm_reference` (N6)): that run ended there, its peak force is of what "
              "was simulated. < v (> v): the brackets, moved 5 % at a time, found the nonlinear arm still unsafe (safe) "
              "at v, where their search stopped. -: not run.", ""]
    lines += ["Each v_max is the last safe speed its search found: the boundary lies within 0.5 % above it (the "
              "envelope's tolerance), so two models within 0.5 % (1 % at most) agree to the searches' resolution.",
              "", "Largest deviation from the nonlinear reference, per end-effector and obstacle (over the cases that have "
              "one; one-mass / n-joint): "]
    for ee in END_EFFECTORS:
        parts = []
        for o in OBSTACLES:
            dev = {m: [abs(c[m] / c["nonlinear"] - 1) for (e, _, oo), c in v.items() if e == ee and oo == o
                       and c.get(m) and c.get("nonlinear")] for m in ("one_mass", "n_joint")}
            if dev["one_mass"]:
                parts.append(f"{o} {max(dev['one_mass']):.1%} / {max(dev['n_joint']):.1%}")
        lines.append(f"- {ee}: " + ", ".join(parts))
    lines += ["", "## Rigid tool against the hand (transient) and ISO/TS 15066 Annex A.3", "",
              "Annex A.3: v = F / sqrt(mu k), mu = (1/m_H + 1/m_R)^-1, m_R = m_u + m_t "
              f"(F = 2 F_s = {hand.limit('transient'):g} N, k = {hand.k / 1e3:g} N/mm, m_H = {hand.m_H:g} kg, "
              f"m_t = {p.m_t:g} kg).", "",
              "| case | m_R [kg] | v Annex A.3 [m/s] | n-joint | one-mass | nonlinear | nonlinear / Annex |",
              "|---|---|---|---|---|---|---|"]
    for d in reds:
        c = v.get(("rigid", d["case"], "hand"))
        if c is None:
            continue
        m_R = d["m_u_free"] + p.m_t
        va = annex_speed(hand.limit("transient"), hand.k, hand.m_H, m_R)
        nl = c.get("nonlinear")
        lines.append(f"| {d['case']} | {m_R:.3f} | {va:.3f} | {_f(c.get('n_joint'))} | {_f(c.get('one_mass'))} | "
                     f"{_f(nl)} | {'-' if nl is None else f'{nl / va:.3f}'} |")
    lines += ["", "Figures: `robots_vmax.png` (v_max of the one-mass reduction and of the nonlinear reference "
              "against the n-joint FMU's), `panda_mu_map.png` (m_u over two joints)."]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", help="output folder (default: a temporary one)")
    ap.add_argument("--workers", type=int)
    ap.add_argument("--quick", action="store_true", help="one case, two obstacles, a coarse scan (a smoke run)")
    ap.add_argument("--no-nonlinear", metavar="CASE[,...]", default="", help="cases whose nonlinear reference is "
                    "not run (e.g. ur5-B-x,ur5-B-mz: see docs/robots.md)")
    ap.add_argument("--nonlinear-only", metavar="CASE[,...]", default="", help="run only these cases' nonlinear "
                    "references (bracketed around the n-joint v_max of --out's robots.json); every other row kept "
                    "from robots.json")
    ap.add_argument("--report", action="store_true", help="rewrite robots.md and the figures from --out's "
                    "robots.json (no simulation)")
    ap.add_argument("--elastic", action="store_true", help="the elastic-drive row only (elastic.json, elastic.md in "
                    "--out)")
    args = ap.parse_args()
    if args.elastic:
        out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="eecosim-robots-"))
        out.mkdir(parents=True, exist_ok=True)
        wall = time.perf_counter()
        e = run_elastic(out, args.workers)
        wall = time.perf_counter() - wall
        (out / "elastic.json").write_text(json.dumps({**e, "wall_s": wall}, indent=1, allow_nan=False,
                                                     default=float) + "\n")
        (out / "elastic.md").write_text(elastic_markdown(e, wall))
        print(f"wrote {out}/elastic.md, elastic.json ({wall:.0f} s)")
        return
    if args.nonlinear_only:
        out = Path(args.out)
        d = json.loads((out / "robots.json").read_text())
        only = args.nonlinear_only.split(",")
        wall = time.perf_counter()
        rows = [r for r in d["rows"] if r["case"] not in only or r["model"] != "nonlinear"]
        reds = {x["case"]: x for x in reductions()}
        for case in only:
            kept = [r for r in rows if r["case"] == case]
            rows = [r for r in rows if r["case"] != case] + run_case(reds[case], out, args.workers, False, True, kept)
            (out / "robots.json").write_text(json.dumps({**d, "rows": rows}, indent=1, allow_nan=False,
                                                        default=float) + "\n")
            print(f"{case}: nonlinear done ({time.perf_counter() - wall:.0f} s)", flush=True)
        d["rows"] = rows
        d["nonlinear_only"] = {"cases": only, "wall_s": time.perf_counter() - wall}
        (out / "robots.json").write_text(json.dumps(d, indent=1, allow_nan=False, default=float) + "\n")
        (out / "robots.md").write_text(markdown(d["arms"], rows, d["wall_s"], d["nonlinear_only"]))
        plot_vmax(rows, out / "robots_vmax.png")
        print(f"wrote {out}/robots.md, robots.json, robots_vmax.png")
        return
    if args.report:
        out = Path(args.out)
        d = json.loads((out / "robots.json").read_text())
        (out / "robots.md").write_text(markdown(d["arms"], d["rows"], d["wall_s"], d.get("nonlinear_only")))
        plot_vmax(d["rows"], out / "robots_vmax.png")
        mu_map(out / "panda_mu_map.png")
        print(f"wrote {out}/robots.md, robots_vmax.png, panda_mu_map.png")
        return
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="eecosim-robots-"))
    out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()
    reds = reductions()[:1] if args.quick else reductions()
    rows = []
    for d in reds:
        rows += run_case(d, out, args.workers, args.quick, d["case"] not in args.no_nonlinear.split(","))
        # written after every case: a long study can be read (and --report rewritten) while it runs
        arms = [{k: v for k, v in x.items() if k != "joints"} for x in reds]
        (out / "robots.json").write_text(json.dumps({"arms": arms, "rows": rows,
                                                     "wall_s": time.perf_counter() - wall}, indent=1,
                                                    allow_nan=False, default=float) + "\n")
        print(f"{d['case']}: m_u = {d['m_u_free']:.3f} kg done ({time.perf_counter() - wall:.0f} s)", flush=True)
    wall = time.perf_counter() - wall
    arms = [{k: v for k, v in x.items() if k != "joints"} for x in reds]
    (out / "robots.json").write_text(json.dumps({"arms": arms, "rows": rows, "wall_s": wall}, indent=1,
                                                allow_nan=False, default=float) + "\n")
    (out / "robots.md").write_text(markdown(arms, rows, wall))
    plot_vmax(rows, out / "robots_vmax.png")
    mu_map(out / "panda_mu_map.png")
    print(f"wrote {out}/robots.md, robots.json, robots_vmax.png, panda_mu_map.png ({wall:.0f} s)")


if __name__ == "__main__":
    main()
