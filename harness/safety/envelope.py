"""The safe-speed envelope: the largest cruise velocity V_c at which a collision stays within a force limit.

For an end-effector (the bi-stable one, with any parameters, or the rigid one), a controller (V_c profile, DT, a_c,
d_c) and an obstacle -- a body region of ISO/TS 15066 Annex A (:mod:`eecosim.models.body_regions`), transient or clamped,
or the paper's fixed wall -- :func:`envelope_task` finds the largest V_c below which every speed keeps the peak
contact force within the limit (2 F_s transient, F_s clamped; the pressure limit times a contact area where one is
given; a user limit for the wall).

The safe set of V_c need not be an interval: the working modes change along V_c (section 4.2), and a speed whose
slider reaches the back end-stop before the robot stands still (mode 3) can be unsafe between two safe ones. So
the search scans V_c on a geometric grid, then refines every safe/unsafe boundary of the scan by bisection to a
relative tolerance; the safe intervals are reported, and ``v_max`` is the upper end of the first one (0 when the
lowest speed scanned is already unsafe, the top of the range when every speed is safe: ``capped``).

Each simulation is one collision scenario (``fig5`` for the bi-stable end-effector, ``fig4`` for the rigid one,
:mod:`eecosim.models.scenarios`: the obstacle sits where the commanded motion is 0.8 s into the cruise) run until the
robot has braked to a standstill after the reaction and :data:`T_TAIL` more, by the co-simulation of the
scenario's system (the recommended master, 1 ms; FMUs as ``builtin:`` resolves them) or by the monolithic
reference solver.

Side by side with the Annex A.3 formula v = F_max / sqrt(mu k) (:func:`eecosim.models.body_regions.annex_speed`) for the
robot's effective mass m_R = m_r + m_t (a clamped body: mu = m_R). The formula holds for a free collision of two
masses on a linear spring with no drive; the notes say where the simulation departs from it.

The envelope of many obstacles (and end-effectors) is a sweep (:func:`run_envelope`, on the sweep engine: local
pool or Dask, stored in ``points.jsonl`` as each obstacle finishes, resumable).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from eecosim.models.body_regions import (CONTACTS, REGION_NAMES, BodyRegion, annex_speed, obstacle_parameters,
                                 parse_obstacle, reduced_mass)
from eecosim.models.params import ParameterError, Params
from eecosim.models.scenarios import scenario as make_scenario

from eecosim.studies import task as _tasks

END_EFFECTORS = {"bistable": "fig5", "rigid": "fig4"}
T_TAIL = 0.3            # s simulated after the robot stands still
V_RANGE = (0.01, 2.0)   # m/s, default scan range of V_c
N_SCAN = 14             # default number of scanned speeds
REL_TOL = 0.005         # default relative width of a refined boundary
STEP = 1e-3             # s, macro step of the co-simulation (the recommended one)
ENGINES = ("cosim", "reference", "arm")
#: paper symbols the envelope sets itself (the scan) or through the obstacle
RESERVED = ("V_c", "x_o", "obstacle", "k_o", "m_o")


class EnvelopeError(ParameterError):
    """Bad envelope input (region, limit, area, speed range, parameter); the message names it."""


@dataclass(frozen=True)
class Obstacle:
    """An obstacle of the envelope: ``spec`` as given (``chest``, ``hand:clamped``, ``wall``), its force limit."""

    spec: str
    region: BodyRegion | None
    contact: str          # "transient", "clamped" or "wall"
    limit_N: float
    permitted: bool = True

    @property
    def parameters(self) -> dict[str, float]:
        """Paper-symbol parameters of the obstacle (none for the paper's wall)."""
        return {} if self.region is None else obstacle_parameters(self.region, self.contact)


def obstacle(spec: str, limit_N: float | None = None, area_cm2: float | None = None) -> Obstacle:
    """The :class:`Obstacle` of ``NAME[:clamped|:transient]``, ``k_o=N/m,m_o=kg[:clamped]`` (explicit, needs
    ``limit_N``) or ``wall``.

    ``limit_N`` [N] replaces the force limit of Annex A (it is required for the wall, which has none);
    ``area_cm2`` [cm^2], the contact area, adds the pressure limit (p_s, 2 p_s transient) times the area, the
    smaller of the two limits applying.
    """
    for name, v in (("limit", limit_N), ("area", area_cm2)):
        if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise EnvelopeError(f"obstacle {spec}: {name} must be a finite number > 0, got {v!r}")
    if "=" in spec:
        return _custom(spec, limit_N, area_cm2)
    if spec.strip() == "wall":
        if limit_N is None:
            raise EnvelopeError("obstacle wall (the paper's fixed obstacle, Hertz contact) has no ISO/TS 15066 "
                                "limit: give one with --limit N")
        return Obstacle("wall", None, "wall", float(limit_N))
    try:
        r, contact = parse_obstacle(spec)
    except ValueError as exc:
        raise EnvelopeError(f"{exc} (or 'wall')") from None
    canonical = r.name if contact == "transient" else f"{r.name}:{contact}"
    if not r.transient_permitted and contact == "transient":
        return Obstacle(canonical, r, contact, 0.0, permitted=False)
    limit = r.limit(contact) if limit_N is None else float(limit_N)
    if area_cm2 is not None:
        limit = min(limit, r.pressure_limit(contact) * area_cm2)
    return Obstacle(canonical, r, contact, limit)


def _custom(spec: str, limit_N: float | None, area_cm2: float | None) -> Obstacle:
    """``k_o=VALUE,m_o=VALUE[:clamped]``: a body region of explicit stiffness [N/m] and effective mass [kg]."""
    body, _, contact = spec.partition(":")
    contact = contact.strip() or "transient"
    if contact not in CONTACTS:
        raise EnvelopeError(f"obstacle {spec!r}: contact must be {' or '.join(CONTACTS)}, got {contact!r}")
    values = {}
    for item in body.split(","):
        name, _, text = item.partition("=")
        name = name.strip()
        if name not in ("k_o", "m_o"):
            raise EnvelopeError(f"obstacle {spec!r}: expected k_o=N/m,m_o=kg[:clamped], got {name!r}")
        try:
            v = float(text)
        except ValueError:
            raise EnvelopeError(f"obstacle {spec!r}: {name} must be a number, got {text!r}") from None
        if not (math.isfinite(v) and v > 0):
            raise EnvelopeError(f"obstacle {spec!r}: {name} must be a finite number > 0 "
                                f"[{'N/m' if name == 'k_o' else 'kg'}], got {v!r}")
        values[name] = v
    missing = [n for n in ("k_o", "m_o") if n not in values]
    if missing:
        raise EnvelopeError(f"obstacle {spec!r}: give {' and '.join(missing)} (k_o=N/m,m_o=kg[:clamped])")
    if limit_N is None:
        raise EnvelopeError(f"obstacle {spec!r} is not a region of Annex A: give its force limit with --limit N")
    if area_cm2 is not None:
        raise EnvelopeError(f"obstacle {spec!r}: --area needs a region of Annex A (its pressure limit)")
    name = f"k_o={values['k_o']:g},m_o={values['m_o']:g}" + ("" if contact == "transient" else f":{contact}")
    r = BodyRegion(name, name, math.nan, values["k_o"], values["m_o"], True, math.nan)
    return Obstacle(name, r, contact, float(limit_N))


def default_obstacles() -> list[str]:
    """Every region of Annex A, transient and clamped."""
    return [r if c == "transient" else f"{r}:{c}" for r in REGION_NAMES for c in CONTACTS]


def check_sets(sets: dict[str, float], end_effector: str) -> Params:
    """The end-effector scenario's parameters with ``sets`` applied (refused: unknown names, bad values, the
    names the envelope sets itself)."""
    if end_effector not in END_EFFECTORS:
        raise EnvelopeError(f"end-effector must be one of {', '.join(END_EFFECTORS)}, got {end_effector!r}")
    bad = [k for k in sets if k in RESERVED]
    if bad:
        raise EnvelopeError(f"--set {', '.join(bad)}: set by the envelope itself (V_c is scanned, the obstacle "
                            "comes from --obstacle)")
    try:
        return make_scenario(END_EFFECTORS[end_effector], **sets).params
    except ParameterError as exc:
        raise EnvelopeError(str(exc)) from None


def check_range(v_lo: float, v_hi: float, n_scan: int, rel_tol: float) -> None:
    if not (math.isfinite(v_lo) and math.isfinite(v_hi) and 0 < v_lo < v_hi):
        raise EnvelopeError(f"speed range must satisfy 0 < V_lo < V_hi (m/s), got {v_lo!r}:{v_hi!r}")
    if not (isinstance(n_scan, int) and n_scan >= 2):
        raise EnvelopeError(f"scan must have >= 2 speeds, got {n_scan!r}")
    if not (0 < rel_tol < 0.5):
        raise EnvelopeError(f"tolerance must be in (0, 0.5), got {rel_tol!r}")


# -- one collision -------------------------------------------------------------------------------------------------

def stop_time(p: Params, t_hit: float) -> float:
    """Simulated time [s]: the nominal contact, the dead time, braking to a standstill, then :data:`T_TAIL`."""
    return t_hit + p.DT + p.V_c / p.d_c + T_TAIL


def collision(params: dict, end_effector: str = "bistable", engine: str = "cosim", step: float = STEP,
              arm: dict | None = None) -> dict:
    """Metrics of one collision (:func:`eecosim.paper.metrics.compute_metrics`) of the end-effector's scenario
    with the paper-symbol ``params`` (V_c and the obstacle included).

    ``arm``: a robot arm instead of the scenario's robot: ``{"joints": ...}`` (the n joints at the contact pose,
    :meth:`eecosim.models.arm.Reduction.joint_model`) makes the co-simulation's robot the RobotArm FMU;
    engine ``"arm"`` integrates the nonlinear arm (:mod:`eecosim.models.arm_reference`) of ``{"robot": NAME|URDF,
    "pose", "direction", "tcp", "K", "D", "armature"}`` (and, for elastic drives (N8), "gear_stiffness",
    "gear_damping"); ``params`` still carry the reduced m_r, k_r, c_r that
    place nothing but are the scenario's robot."""
    from eecosim.paper.metrics import compute_metrics

    scen = END_EFFECTORS[end_effector]
    sc = make_scenario(scen, **params)
    t_end = stop_time(sc.params, sc.t_hit)
    if engine == "arm":
        from eecosim.models import arm_reference

        if not arm or "robot" not in arm:
            raise EnvelopeError("engine arm (the nonlinear arm reference) needs the arm: robot, pose, direction, "
                                "tcp, joint gains K and D")
        res = arm_reference.simulate_arm(_load_arm(arm["robot"]), _arm_spec(arm), sc.configuration, sc.params,
                                         sc.t_hit, t_end, reading=sc.controller)
        m = compute_metrics(res.to_pandas(), C2=sc.params.C2)
        return {**m, "path_end": res.stats["path_end"]}
    if engine == "reference":
        from eecosim.models.reference import simulate

        res = simulate(sc.configuration, sc.params, t_end, reading=sc.controller, sample_interval=1e-3,
                       fine_interval=2e-5)
        return compute_metrics(res.to_pandas(), C2=sc.params.C2)
    if engine != "cosim":
        raise EnvelopeError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    from eecosim.engine.run import apply_overrides
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import scenario_system
    from eecosim.studies.pool import progress_observers
    from eecosim.studies.task import completed

    sysm = scenario_system(scen, step=step, **params)
    sysm = apply_overrides(sysm, stop_time=round(math.ceil(t_end / step - 1e-9) * step, 9))
    if arm:
        sysm = _with_arm(sysm, arm["joints"])
    from eecosim.paper.metrics import SIGNALS

    # only what the metrics read; progress: a point whose worker crashes or hangs is recorded with its simulated time
    return completed(run_collision(sysm, observers=progress_observers(), signals=SIGNALS)).metrics()


def _with_arm(sysm, joints: dict):
    """``sysm`` with its robot the n-joint RobotArm FMU of ``joints`` (the force coupling stays the averaged one of
    the envelope's systems, with the plain end-effector; RobotArm exports its interface model, which the system
    files of ``eecosim robot --n-joint`` use)."""
    from eecosim.safety.robot import ROBOT_SYMBOLS, arm_parameters

    robot = next(c for c in sysm.components if c.name == "robot")
    keep = {k: v for k, v in robot.parameters.items() if k not in ROBOT_SYMBOLS}
    robot.fmu = "builtin:RobotArm"
    robot.parameters = {**keep, **arm_parameters(joints)}
    return sysm


_ARMS: dict = {}


def _load_arm(name: str):
    """The arm ``name`` (pinocchio model), read once per process."""
    from eecosim.models.arm import load_arm

    if name not in _ARMS:
        _ARMS[name] = load_arm(name)
    return _ARMS[name]


def _arm_spec(arm: dict):
    from eecosim.models.arm_reference import ArmSpec

    gears = {k: tuple(arm[k]) for k in ("gear_stiffness", "gear_damping") if arm.get(k) is not None}
    return ArmSpec(tuple(arm["pose"]), tuple(arm["direction"]), arm.get("tcp"), tuple(arm["K"]), tuple(arm["D"]),
                   tuple(arm["armature"]) if arm.get("armature") else None, bool(arm.get("coriolis", False)), **gears)


# -- the search ----------------------------------------------------------------------------------------------------

def scan_speeds(v_lo: float, v_hi: float, n: int) -> list[float]:
    """``n`` speeds [m/s] from ``v_lo`` to ``v_hi``, geometrically spaced (rounded to 1e-6 m/s)."""
    r = (v_hi / v_lo) ** (1.0 / (n - 1))
    return [round(v_lo * r ** i, 6) for i in range(n)]


def envelope_task(point: dict, engine: str = "cosim", step: float = STEP, v_lo: float = V_RANGE[0],
                  v_hi: float = V_RANGE[1], n_scan: int = N_SCAN, rel_tol: float = REL_TOL,
                  arm: dict | None = None) -> dict:
    """The envelope of one obstacle (a sweep task).

    ``point``: ``end_effector`` ("bistable" or "rigid"), ``obstacle`` (spec), ``limit_N`` [N] and any paper
    symbols of the end-effector and controller (SI units); optionally ``v_lo``, ``v_hi`` (this point's speed
    range, replacing the options'). ``arm``: a robot arm in the robot's place (:func:`collision`). Returns ``v_max`` [m/s], ``capped``, ``mode``,
    ``peak_contact_force`` and ``peak_robot_force`` [N] at ``v_max``, ``safe_intervals`` ([[lo, hi], ...] m/s),
    ``samples`` ([[V_c, peak contact, peak robot, mode], ...] sorted by V_c), ``runs``, ``v_annex`` [m/s] and a
    ``note``. Its runs resolve the builtin FMUs and read the package versions once
    (:func:`eecosim.engine.run.setup_once`).
    """
    from eecosim.engine.run import setup_once

    with setup_once():
        return _envelope(dict(point), engine, step, v_lo, v_hi, n_scan, rel_tol, arm)


def _envelope(point: dict, engine: str, step: float, v_lo: float, v_hi: float, n_scan: int, rel_tol: float,
              arm: dict | None) -> dict:
    ee = point.pop("end_effector", "bistable")
    spec = point.pop("obstacle")
    limit = float(point.pop("limit_N"))
    v_lo, v_hi = float(point.pop("v_lo", v_lo)), float(point.pop("v_hi", v_hi))
    check_range(v_lo, v_hi, n_scan, rel_tol)
    ob = obstacle(spec, limit if limit > 0 else None)   # 0: a contact Annex A does not permit
    p = check_sets(point, ee)
    out = {"end_effector": ee, "obstacle": ob.spec, "contact": ob.contact, "limit_N": ob.limit_N,
           **annex(ob, p)}
    if not ob.permitted:
        return {**out, "v_max": 0.0, "capped": False, "mode": None, "peak_contact_force": None,
                "peak_robot_force": None, "safe_intervals": [], "samples": [], "runs": 0,
                "note": "transient contact with this region is not permitted (ISO/TS 15066 Table A.2)"}
    base = {**ob.parameters, **point}     # a --set c_o damps the body region
    cache: dict[float, dict] = {}

    def run(v: float) -> dict:
        if v not in cache:
            m = collision({**base, "V_c": v}, ee, engine, step, **({"arm": arm} if arm else {}))
            fc = m.get("peak_contact_force")
            cache[v] = {"v": v, "F_c": fc, "F_r": m.get("peak_robot_force"), "mode": m.get("mode"),
                        "a_max_g": max(abs(m.get("a_t_min_g") or 0.0), abs(m.get("a_t_max_g") or 0.0)),
                        "safe": fc is not None and fc <= ob.limit_N, "contact": m.get("t_contact") is not None,
                        "path_end": m.get("path_end")}
        return cache[v]

    speeds = scan_speeds(v_lo, v_hi, n_scan)
    scan = [run(v) for v in speeds]
    edges = []   # (v_safe, v_unsafe) refined, in order of V_c
    for a, b in zip(scan, scan[1:]):
        if a["safe"] != b["safe"]:
            lo, hi = a["v"], b["v"]
            while hi - lo > rel_tol * lo:
                mid = round(0.5 * (lo + hi), 9)
                if run(mid)["safe"] == a["safe"]:
                    lo = mid
                else:
                    hi = mid
            edges.append((lo, hi) if a["safe"] else (hi, lo))
    intervals, start = [], (speeds[0] if scan[0]["safe"] else None)
    for safe_end, unsafe_end in edges:
        if safe_end < unsafe_end:        # safe -> unsafe
            intervals.append([start, safe_end])
            start = None
        else:                            # unsafe -> safe
            start = safe_end
    if start is not None:
        intervals.append([start, speeds[-1]])
    if not scan[0]["safe"]:
        v_max, at = 0.0, None
    elif intervals[0][1] == speeds[-1]:
        v_max, at = speeds[-1], cache[speeds[-1]]
    else:
        v_max, at = intervals[0][1], cache[intervals[0][1]]
    samples = [[s["v"], s["F_c"], s["F_r"], s["mode"]] for s in sorted(cache.values(), key=lambda s: s["v"])]
    ended = sorted(s["v"] for s in cache.values() if s["path_end"] is not None)
    out.update(v_max=v_max, capped=bool(scan[-1]["safe"] and len(intervals) == 1 and intervals[0][0] == speeds[0]),
               mode=None if at is None else at["mode"],
               peak_contact_force=None if at is None else at["F_c"],
               peak_robot_force=None if at is None else at["F_r"],
               a_t_max_g=None if at is None else at["a_max_g"],
               safe_intervals=intervals, samples=samples, runs=len(cache))
    if ended:      # the nonlinear arm left its reach before the run's end (eecosim.models.arm_reference (N6))
        out["path_end_speeds"] = ended
    out["note"] = explain(out, ob, p, scan[0])
    return out


def annex(ob: Obstacle, p: Params) -> dict:
    """The Annex A.3 speeds: ``v_annex`` for the robot's effective mass m_R = m_r + m_t, and
    ``v_annex_tool`` for the tool alone (m_R = m_t, what a fully decoupled tool would give); None for the wall."""
    if ob.region is None or not ob.permitted:
        return {"v_annex": None if ob.region is None else 0.0, "v_annex_tool": None}
    m_H = math.inf if ob.contact == "clamped" else ob.region.m_H
    return {"v_annex": annex_speed(ob.limit_N, ob.region.k, m_H, p.m_r + p.m_t),
            "v_annex_tool": annex_speed(ob.limit_N, ob.region.k, m_H, p.m_t)}


def explain(row: dict, ob: Obstacle, p: Params, lowest: dict) -> str:
    """Where and why the simulated safe speed departs from the Annex A.3 formula (one or two sentences)."""
    parts = []
    if row["v_max"] == 0.0:
        parts.append(f"unsafe already at the lowest speed scanned, {lowest['v']:g} m/s "
                     f"(peak {lowest['F_c']:.0f} N > {ob.limit_N:g} N)")
    if row["capped"]:
        parts.append("safe over the whole range scanned: v_max is its top")
    if len(row["safe_intervals"]) > 1:
        parts.append("the safe set is not an interval: " +
                     ", ".join(f"{a:.3g}-{b:.3g}" for a, b in row["safe_intervals"]) + " m/s")
    va = row.get("v_annex")
    if va:
        ratio = row["v_max"] / va
        if ob.contact == "clamped":
            why = (f"clamped: the formula counts only kinetic energy, while the drive keeps pressing until it "
                   f"reacts (DT = {p.DT * 1e3:g} ms after detection) and brakes over V_c^2/(2 d_c)")
            if row["end_effector"] == "bistable":
                why += "; the slider's stroke C = %.0f mm absorbs that travel first" % (p.C * 1e3)
        elif row["end_effector"] == "bistable":
            why = ("the mechanism decouples the tool: the first impact is of m_t alone (formula with m_R = m_t: "
                   f"{row['v_annex_tool']:.3g} m/s)")
            if row.get("mode") in (2, 3):
                why += "; the limit comes from the slider's back end-stop impact, which re-couples the robot"
        else:
            mu = reduced_mass(ob.region.m_H, p.m_r + p.m_t)
            t_imp = math.pi * math.sqrt(mu / ob.region.k)
            quarter = 0.5 * math.pi * math.sqrt(p.m_r / p.k_r)
            why = (f"the impact lasts pi sqrt(mu/k) = {t_imp * 1e3:.3g} ms, "
                   + ("longer than a quarter period of the robot on its drive "
                      f"({quarter * 1e3:.3g} ms): the drive (k_r, c_r) pushes through it"
                      if t_imp > quarter else
                      f"shorter than a quarter period of the robot on its drive ({quarter * 1e3:.3g} ms): "
                      "close to the free collision the formula assumes"))
        parts.append(f"{ratio:.2f} x the Annex A.3 speed {va:.3g} m/s: {why}")
    return "; ".join(parts)


# -- many obstacles ------------------------------------------------------------------------------------------------

def plan(end_effectors: Sequence[str], obstacles: Iterable[str], sets: dict[str, float] | None = None,
         limit_N: float | None = None, area_cm2: float | None = None) -> list[dict]:
    """The sweep points of an envelope, every input checked before any simulation."""
    sets = dict(sets or {})
    points = []
    for ee in end_effectors:
        check_sets(sets, ee)
        for spec in obstacles:
            ob = obstacle(spec, limit_N, area_cm2)
            points.append({"end_effector": ee, "obstacle": ob.spec, "limit_N": ob.limit_N, **sets})
    return points


def run_envelope(points: list[dict], out_dir: str | Path, *, workers: int | None = None, scheduler=None,
                 progress: bool = True, **options) -> list[dict]:
    """Evaluate the envelope points on the sweep engine (stored in ``out_dir/points.jsonl``; resumable)."""
    from eecosim.studies.runner import run_sweep
    from eecosim.studies.task import Task

    return run_sweep(points, Task("envelope", options), out_dir, workers=workers, scheduler=scheduler,
                     progress=progress, meta={"study": "envelope"})


def _version() -> str:
    from eecosim.paper import tasks

    return tasks.cosim_task.code_version()


envelope_task.code_version = _version

_tasks.register_task("envelope", "eecosim.safety.envelope:envelope_task")
