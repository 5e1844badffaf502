"""Designing the bi-stable end-effector for a safe speed: a global search over the mechanism's parameters.

The design variables are paper symbols of Table 1 and the sensor: k_b, H, L0, C1, C2, s_sensor, and m_t when the
user frees it. The objective is the design's safe speed, the smallest ``v_max`` of :func:`eecosim.safety.envelope.
envelope_task` over the chosen obstacles, for the controller of the scenario (DT, a_c, d_c, any ``--set``). A
design is feasible when

* its geometry is a bi-stable mechanism holding a preload: L0 > H, and the forward end-stop before the springs'
  free length, C1 < sqrt(L0^2 - H^2) (F_b(C1) > 0 pushes the tool onto it), and s_sensor < C1 + C2;
* its stroke C1 + C2 fits the size budget (``stroke_max``, default :data:`STROKE_MAX`);
* the mechanism holds the tool on its forward end-stop through a whole motion without contact -- accelerate at
  a_c to the design's safe speed, cruise, brake at d_c to a standstill -- checked by simulating it (the sensor
  must not trip: :func:`hold_check`);
* the tool's acceleration in the collisions at ``v_max`` (the back end-stop impact) stays within ``accel_max_g``.

The optimiser is scipy's differential evolution (seeded, deferred updating), whose populations are evaluated as
sweeps (:func:`eecosim.studies.runner.run_sweep`: local pool or Dask) stored in one folder, so an interrupted
design run resumes: the same seed regenerates the same populations and the stored evaluations are not rerun.
Infeasible candidates score by how far they violate the constraints (every feasible one scores better); when no
feasible design is found the result says so and names no design.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from eecosim.models.params import simulation_params

from eecosim.studies import task as _tasks
from eecosim.safety.envelope import STEP, V_RANGE, EnvelopeError, check_sets, envelope_task, obstacle

VARIABLES = ("k_b", "H", "L0", "C1", "C2", "s_sensor")
OPTIONAL = ("m_t",)
#: default bounds (SI) around Table 1 (k_b 200 N/m, H 30 mm, L0 50 mm, C1 = C2 = 15 mm, s_sensor 5 mm, m_t 0.75 kg)
BOUNDS = {"k_b": (50.0, 1000.0), "H": (0.01, 0.06), "L0": (0.02, 0.10), "C1": (0.005, 0.04),
          "C2": (0.005, 0.04), "s_sensor": (0.001, 0.01), "m_t": (0.3, 1.5)}
STROKE_MAX = 0.04       # m, default size budget of the stroke C1 + C2 (the paper's is 30 mm)
ACCEL_MAX_G = 100.0     # g, default bound of the tool's acceleration in the collisions at v_max
N_SCAN_DESIGN = 8       # speeds scanned per evaluation (the final envelope uses the envelope's defaults)
REL_TOL_DESIGN = 0.01
HOLD_CRUISE = 0.3       # s of cruise before the brake in the hold check


@dataclass
class Problem:
    """A design problem, checked on construction (names, bounds, geometry, obstacles)."""

    obstacles: Sequence[str]
    sets: dict = field(default_factory=dict)
    free: Sequence[str] = VARIABLES
    bounds: dict = field(default_factory=dict)
    stroke_max: float = STROKE_MAX
    accel_max_g: float = ACCEL_MAX_G
    limit_N: float | None = None
    area_cm2: float | None = None
    engine: str = "cosim"

    def __post_init__(self):
        self.free = tuple(self.free)
        unknown = [v for v in self.free if v not in VARIABLES + OPTIONAL]
        if unknown:
            raise EnvelopeError(f"design variable(s) {', '.join(unknown)} unknown; free: "
                                f"{', '.join(VARIABLES + OPTIONAL)}")
        bad = [k for k in self.bounds if k not in self.free]
        if bad:
            raise EnvelopeError(f"bounds given for {', '.join(bad)}, which are not free design variables "
                                f"({', '.join(self.free)})")
        clash = [k for k in self.sets if k in self.free]
        if clash:
            raise EnvelopeError(f"--set {', '.join(clash)}: a free design variable cannot also be set")
        self.bounds = {v: tuple(map(float, self.bounds.get(v, BOUNDS[v]))) for v in self.free}
        for v, (lo, hi) in self.bounds.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
                raise EnvelopeError(f"bounds of {v} must satisfy 0 < lo < hi, got {lo!r}:{hi!r}")
        for name, x in (("stroke budget", self.stroke_max), ("acceleration bound", self.accel_max_g)):
            if not (math.isfinite(x) and x > 0):
                raise EnvelopeError(f"{name} must be a finite number > 0, got {x!r}")
        if not self.obstacles:
            raise EnvelopeError("give at least one obstacle")
        self.targets = [obstacle(s, self.limit_N, self.area_cm2) for s in self.obstacles]
        check_sets(self.sets, "bistable")
        self._check_geometry()

    def value_range(self, name: str) -> tuple[float, float]:
        """(lo, hi) of a variable: its bounds when free, else its fixed value (``--set`` or Table 1)."""
        if name in self.bounds:
            return self.bounds[name]
        v = float(self.sets.get(name, getattr(simulation_params(), name)))
        return v, v

    def _check_geometry(self) -> None:
        """Refuse bounds that no design can meet (the message names the parameters and the range allowed)."""
        L0, H, C1, C2, s = (self.value_range(n) for n in ("L0", "H", "C1", "C2", "s_sensor"))
        if L0[1] <= H[0]:
            raise EnvelopeError(f"no bi-stable mechanism within the bounds: L0 <= {L0[1]:g} m must exceed "
                                f"H >= {H[0]:g} m (raise L0's upper bound above {H[0]:g} m)")
        reach = math.sqrt(L0[1] ** 2 - H[0] ** 2)
        if C1[0] >= reach:
            raise EnvelopeError(f"C1 >= {C1[0]:g} m cannot lie before the springs' free length "
                                f"sqrt(L0^2 - H^2) <= {reach:.4g} m: lower C1's bound below it")
        if C1[0] + C2[0] > self.stroke_max:
            raise EnvelopeError(f"stroke C1 + C2 >= {C1[0] + C2[0]:g} m exceeds the size budget "
                                f"{self.stroke_max:g} m: lower the bounds of C1, C2 or raise the budget")
        if s[0] >= C1[1] + C2[1]:
            raise EnvelopeError(f"s_sensor >= {s[0]:g} m must be shorter than the stroke C1 + C2 <= "
                                f"{C1[1] + C2[1]:g} m")

    def parameters(self, x: Sequence[float]) -> dict[str, float]:
        """The paper symbols of candidate ``x`` (free variables, rounded to 6 significant digits) and the sets."""
        return {**self.sets, **{v: float(f"{xi:.6g}") for v, xi in zip(self.free, x)}}


def violation(par: dict, stroke_max: float) -> float:
    """Sum of the relative violations of the geometric constraints of design ``par`` (0 when it meets them)."""
    p = simulation_params()
    get = lambda n: par.get(n, getattr(p, n))  # noqa: E731
    L0, H, C1, C2, s = get("L0"), get("H"), get("C1"), get("C2"), get("s_sensor")
    out = max(0.0, (H - L0) / H + 1e-3) if L0 <= H else 0.0
    reach = math.sqrt(max(L0 * L0 - H * H, 0.0))
    out += max(0.0, (C1 - reach) / C1 + 1e-3) if C1 >= reach else 0.0
    out += max(0.0, (C1 + C2 - stroke_max) / stroke_max)
    out += max(0.0, (s - (C1 + C2)) / s + 1e-3) if s >= C1 + C2 else 0.0
    return out


def hold_check(par: dict, v: float, engine: str = "cosim", step: float = STEP) -> dict:
    """Simulate a motion without contact at cruise velocity ``v`` [m/s] -- start, cruise, brake at d_c at a
    fixed time, stand still -- and report whether the sensor tripped (``held`` False) and the slider's largest
    slide back from the forward end-stop [m]."""
    from eecosim.engine.run import apply_overrides
    from eecosim.engine.system import Event
    from eecosim.paper.collision import run_collision
    from eecosim.paper.systems import scenario_system
    from eecosim.studies.task import completed
    from eecosim.models.scenarios import scenario

    sc = scenario("fig5", **{**par, "V_c": v, "x_o": 1e3})
    p = sc.params
    t_brake = round(math.ceil((v / p.a_c + HOLD_CRUISE) / step) * step, 9)
    t_end = round(math.ceil((t_brake + p.DT + v / p.d_c + 0.2) / step) * step, 9)
    sysm = scenario_system("fig5", step=step, **{**par, "V_c": v, "x_o": 1e3})
    sysm.connections = [c for c in sysm.connections if c.dst_var not in ("sensor", "t_sensor")]
    sysm.events = [Event(t_brake, {"robot.sensor": True, "robot.t_sensor": t_brake})]
    sysm = apply_overrides(sysm, stop_time=t_end)
    from eecosim.studies.pool import progress_observers

    # only what is read below; progress: a crash's simulated time
    sig = completed(run_collision(sysm, observers=progress_observers(), signals=("x", "sensor"))).signal_columns()
    x = sig["ee.x"] if "ee.x" in sig else sig["x"]
    tripped = bool((sig["ee.sensor"] if "ee.sensor" in sig else sig["sensor"]).astype(float).max() > 0.5)
    return {"held": not tripped, "slide_back": float(p.C1 - x.min()), "v": v, "s_sensor": p.s_sensor}


def design_task(point: dict, obstacles: Sequence[str] = (), limit_N: float | None = None,
                area_cm2: float | None = None, stroke_max: float = STROKE_MAX, accel_max_g: float = ACCEL_MAX_G,
                engine: str = "cosim", v_lo: float = V_RANGE[0], v_hi: float = V_RANGE[1],
                n_scan: int = N_SCAN_DESIGN, rel_tol: float = REL_TOL_DESIGN) -> dict:
    """One design evaluation (a sweep task): ``point`` holds the paper symbols of the candidate. Returns
    ``v_max`` (the smallest over the obstacles, m/s), ``feasible``, ``violation`` (0 when feasible), per-obstacle
    ``v_max_each``, ``a_t_max_g``, the ``hold`` check and the ``objective`` the optimiser minimises."""
    from eecosim.engine.run import setup_once

    with setup_once():   # its runs resolve the builtin FMUs and read the package versions once
        return _design(dict(point), obstacles, limit_N, area_cm2, stroke_max, accel_max_g, engine, v_lo, v_hi,
                       n_scan, rel_tol)


def _design(par: dict, obstacles, limit_N, area_cm2, stroke_max, accel_max_g, engine, v_lo, v_hi, n_scan,
            rel_tol) -> dict:
    geo = violation(par, stroke_max)
    if geo > 0:
        return {"feasible": False, "violation": geo, "v_max": 0.0, "objective": 1.0 + geo, "reason": "geometry"}
    each, accel = {}, 0.0
    for spec in obstacles:
        ob = obstacle(spec, limit_N, area_cm2)
        r = envelope_task({"end_effector": "bistable", "obstacle": ob.spec, "limit_N": ob.limit_N, **par},
                          engine=engine, v_lo=v_lo, v_hi=v_hi, n_scan=n_scan, rel_tol=rel_tol)
        each[ob.spec] = r["v_max"]
        accel = max(accel, r.get("a_t_max_g") or 0.0)
    v_max = min(each.values())
    hold = hold_check(par, max(v_max, v_lo), engine="cosim")
    viol = max(0.0, accel / accel_max_g - 1.0) + (0.0 if hold["held"] else 1.0)
    feasible = viol == 0.0
    return {"feasible": feasible, "violation": viol, "v_max": v_max, "v_max_each": each, "a_t_max_g": accel,
            "hold": hold, "objective": -v_max if feasible else 1.0 + viol,
            "reason": None if feasible else ("hold" if not hold["held"] else "acceleration")}


def optimise(problem: Problem, out_dir: str | Path, *, seed: int = 1, popsize: int = 5, maxiter: int = 7,
             workers: int | None = None, scheduler=None, progress: bool = True) -> dict:
    """Differential evolution over the problem's free variables; every evaluation is stored in ``out_dir``.

    Returns ``best`` (parameters, evaluation), ``history`` (per generation: evaluations so far, best feasible
    v_max), ``evaluations`` and ``wall_s``."""
    import numpy as np
    from scipy.optimize import differential_evolution

    from eecosim.studies.runner import run_sweep
    from eecosim.studies.task import Task

    task = Task("design", {"obstacles": [o.spec for o in problem.targets], "limit_N": problem.limit_N,
                           "area_cm2": problem.area_cm2, "stroke_max": problem.stroke_max,
                           "accel_max_g": problem.accel_max_g, "engine": problem.engine})
    seen: dict[str, dict] = {}
    history: list[dict] = []
    t0 = time.perf_counter()

    failures: list[BaseException] = []

    def mapper(func, population):
        try:
            return evaluate(population)
        except BaseException as exc:   # scipy re-raises TypeError/ValueError as a RuntimeError about the mapper
            failures.append(exc)
            raise

    def evaluate(population):
        points = [problem.parameters(x) for x in population]
        unique = list({_key(p): p for p in points}.values())
        recs = run_sweep(unique, task, out_dir, workers=workers, scheduler=scheduler, progress=progress,
                         meta={"study": "design", "problem": _describe(problem)})
        for rec in recs:
            seen[_key(rec["point"])] = rec
        values = []
        for p in points:
            rec = seen[_key(p)]
            values.append(rec["metrics"]["objective"] if rec["status"] == "ok" else 10.0)
        ok = [seen[k]["metrics"] for k in seen if seen[k]["status"] == "ok" and seen[k]["metrics"]["feasible"]]
        history.append({"evaluations": len(seen), "best_v_max": max((m["v_max"] for m in ok), default=None),
                        "wall_s": time.perf_counter() - t0})
        return values

    bounds = [problem.bounds[v] for v in problem.free]
    paper = paper_design(problem)
    x0 = [min(max(paper[v], lo), hi) for v, (lo, hi) in zip(problem.free, bounds)]   # the paper's design seeds it
    try:
        res = differential_evolution(_zero, bounds, seed=seed, popsize=popsize, maxiter=maxiter, tol=0.0,
                                     mutation=(0.5, 1.0), recombination=0.7, init="latinhypercube", polish=False,
                                     updating="deferred", workers=mapper, x0=x0)
    except RuntimeError:
        if failures:       # the evaluations' own error (a sweep's), not scipy's wrapper of it
            raise failures[0] from None
        raise
    # the paper's design, evaluated in the first population (unless the bounds clipped it)
    paper_point = {**problem.sets, **paper}
    paper_rec = seen.get(_key(paper_point)) if problem.parameters(x0) == paper_point else None
    feasible = [(k, r) for k, r in seen.items() if r["status"] == "ok" and r["metrics"]["feasible"]]
    best = max(feasible, key=lambda kr: kr[1]["metrics"]["v_max"], default=None)
    return {"best": None if best is None else {"parameters": best[1]["point"], "evaluation": best[1]["metrics"]},
            "paper": paper_rec["metrics"] if paper_rec and paper_rec["status"] == "ok" else None,
            "history": history, "evaluations": len(seen), "failed": sum(r["status"] != "ok" for r in seen.values()),
            "wall_s": time.perf_counter() - t0, "seed": seed, "popsize": popsize, "maxiter": maxiter,
            "de_message": str(res.message), "x_de": [float(v) for v in np.atleast_1d(res.x)]}


def _zero(x) -> float:   # the objective is evaluated by the mapper, on the sweep engine
    return 0.0


def _key(point: dict) -> str:
    return repr(sorted(point.items()))


def _describe(problem: Problem) -> dict:
    return {"obstacles": [o.spec for o in problem.targets], "limits_N": [o.limit_N for o in problem.targets],
            "free": list(problem.free), "bounds": {k: list(v) for k, v in problem.bounds.items()},
            "sets": problem.sets, "stroke_max": problem.stroke_max, "accel_max_g": problem.accel_max_g,
            "engine": problem.engine}


def paper_design(problem: Problem) -> dict:
    """The paper's values (Table 1, Table 2's m_t and s_sensor) of the problem's free variables."""
    p = simulation_params()
    return {v: getattr(p, v) for v in problem.free}


design_task.code_version = envelope_task.code_version

_tasks.register_task("design", "eecosim.safety.design:design_task")
