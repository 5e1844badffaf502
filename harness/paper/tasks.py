"""The paper's sweep tasks and the ``eecosim sweep`` plan.

* :func:`reference_task` ("reference") -- ``scenario(name, **point)`` solved by the monolithic reference solver,
  then the collision metrics.
* :func:`cosim_task` ("cosim") -- the scenario's co-simulation system (paper symbols) or a system file with
  ``comp.var`` overrides, co-simulated with the FMUs, then the collision metrics.
* :func:`plan_sweep` -- task, points, metadata and folder of ``eecosim sweep SYSTEM --grid ...``.

Importing this module registers the aliases, the paper's parameter error as a bad point (``config_error``) and
the module names of earlier versions (stored sweep folders name ``eecosim.sweep:cosim_task``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from pathlib import Path
from typing import Sequence

import eecosim.models as models_package
from eecosim.fmus import builtin
from eecosim.fmus.build import source_hash
from eecosim.fmus.native import build as native_build
from eecosim.models.params import ParameterError, Params
from eecosim.models.scenarios import SCENARIO_NAMES
from eecosim.models.scenarios import scenario as make_scenario

from eecosim.engine.loader import check_fmu
from eecosim.engine.run import apply_overrides
from eecosim.paper.collision import run_collision
from eecosim.paper.metrics import SIGNALS, compute_metrics
from eecosim.paper.systems import RECOMMENDED_STEP, find_system, scenario_system
from eecosim.studies import task as tasks
from eecosim.studies.errors import SweepError
from eecosim.studies.grid import grid_points, parse_grid, points_from_csv
from eecosim.studies.pool import progress_observers
from eecosim.studies.task import Task, completed, files_digest

# the package folders (models/ and harness/ in the repository; eecosim/models and eecosim/ in a wheel)
MODELS_DIR = Path(models_package.__file__).resolve().parent
HARNESS_DIR = Path(__file__).resolve().parents[1]


def reference_task(point: dict, scenario: str = "fig5", reading: str = "worst_case",
                   sample_interval: float = 1e-3, fine_interval: float = 2e-5) -> dict:
    """Metrics of scenario ``scenario`` with the point's paper-symbol overrides (SI units), monolithic solver.

    Only metrics are kept, so the time series is sampled coarser than ``eecosim reference`` does
    (``sample_interval``, ``fine_interval`` [s] of :func:`eecosim.models.reference.simulate`): the metrics move by < 1e-4
    (peaks are resolved by the solver's own steps and the fine sampling in contact) for a third less time.
    """
    from eecosim.models.reference import run_scenario   # scipy.integrate: imported by the workers that need it

    sc = make_scenario(scenario, **point)
    res = run_scenario(sc, reading=reading, sample_interval=sample_interval, fine_interval=fine_interval)
    return compute_metrics(res.to_pandas(), C2=sc.params.C2)


def cosim_task(point: dict, system: str = "fig5", step: float | None = None,
               algorithm: str | None = None) -> dict:
    """Metrics of a co-simulation of ``system`` at the point.

    ``system`` is a scenario name -- the point then overrides paper symbols (x_o is re-placed from V_c as in
    :mod:`eecosim.models.scenarios`) -- or a .toml/.ssp/.ssd file, the point then setting ``comp.var`` parameters.
    ``step`` [s] overrides the communication step (default: the system's), ``algorithm`` the master algorithm.
    """
    dotted = [k for k in point if "." in k]
    if system in SCENARIO_NAMES and not Path(system).exists() and not dotted:
        sysm = scenario_system(system, step=step or RECOMMENDED_STEP, **point)
        sysm = apply_overrides(sysm, algorithm=algorithm)
    else:
        plain = [k for k in point if "." not in k]
        if plain:
            raise SweepError(f"system {system!r}: parameter(s) {', '.join(plain)} must be given as "
                             "component.variable (paper symbols only work with a scenario name)")
        sysm = apply_overrides(find_system(system), step=step, algorithm=algorithm, sets=dict(point))
    # only the columns the metrics read (the same metrics, bit for bit: tests/harness/test_record_needed.py)
    return completed(run_collision(sysm, observers=progress_observers(), signals=SIGNALS)).metrics()


def _prepare_cosim(**options) -> None:
    """Build the FMUs once, in the parent, before points are dispatched."""
    builtin.builtin_fmus()


def _preflight_cosim(points, system: str = "fig5", step: float | None = None, algorithm: str | None = None) -> None:
    """Check every FMU of the system once (archive, modelDescription.xml, binary for this platform)."""
    if system in SCENARIO_NAMES and not Path(system).exists():
        sysm = scenario_system(system)
    else:
        sysm = find_system(system)
    problems = []
    for c in sysm.components:
        path = sysm.fmu_path(c)
        try:
            check_fmu(path)
        except Exception as exc:
            problems.append(f"component {c.name}: {type(exc).__name__}: {exc}")
    if problems:
        raise SweepError(f"sweep preflight of system {system}: {len(problems)} FMU(s) cannot be used; no point "
                         "was run", problems)

cosim_task.prepare = _prepare_cosim

cosim_task.preflight = _preflight_cosim


def plan_sweep(system: str, grid_items: Sequence[str] | None, reference: bool = False, step: float | None = None,
               out: str | Path | None = None, points_file: str | Path | None = None) \
        -> tuple[Task, list[dict], dict, Path]:
    """Task, points, sweep.json metadata and output folder of ``eecosim sweep SYSTEM --grid ...`` (or
    ``--points FILE.csv``).

    ``system``: a scenario name (grid parameters are paper symbols, SI units) or a system file (grid
    parameters are ``comp.var``). ``grid_items``: the ``--grid`` items; ``points_file``: a CSV table of points
    instead (:func:`points_from_csv`; every bad cell is reported at once). ``reference``: use the monolithic
    solver (scenario names only) instead of co-simulation. ``step`` [s]: communication step of the
    co-simulation. ``out``: output folder (default ``sweeps/SYSTEM-TASK-HASH``, the hash of task and grid or
    points). Parameter names are checked here, values per point.
    """
    if grid_items and points_file is not None:
        raise SweepError("give the points as --grid items or as a --points table, not both")
    if points_file is not None:
        points = points_from_csv(points_file)
        names = list(dict.fromkeys(k for p in points for k in p))
        grid = None
        what = f"points table {points_file}: column"
    else:
        grid = parse_grid(grid_items or [])
        names = list(grid)
        what = "grid parameter"
    is_file = Path(system).suffix.lower() in (".toml", ".ssp", ".ssd") or Path(system).exists()
    if not is_file and system not in SCENARIO_NAMES:
        raise SweepError(f"{system!r} is neither a scenario ({', '.join(SCENARIO_NAMES)}) nor a system file")
    if reference:
        if is_file:
            raise SweepError(f"--reference needs a scenario name ({', '.join(SCENARIO_NAMES)}), not the system "
                             f"file {system!r}")
        if step is not None:
            raise SweepError("--step applies to co-simulation, not to --reference")
        task = Task("reference", {"scenario": system})
    else:
        task = Task("cosim", {"system": str(Path(system).resolve()) if is_file else system, "step": step})
    if is_file:
        sysm = find_system(system)
        comps = {c.name for c in sysm.components}
        for name in names:
            comp, dot, var = name.partition(".")
            if not dot or not var:
                raise SweepError(f"{what} {name!r}: a system file's parameters are component.variable "
                                 f"(components: {', '.join(sorted(comps))})")
            if comp not in comps:
                raise SweepError(f"{what} {name!r}: no component {comp!r} in {system} "
                                 f"(components: {', '.join(sorted(comps))})")
    else:
        known = {f.name for f in dataclasses.fields(Params)}
        for name in names:
            if name not in known:
                raise SweepError(f"{what} {name!r} is not a parameter of scenario {system} "
                                 f"(paper symbols: {', '.join(sorted(known))})")
    if grid is not None:
        points = grid_points(grid)
        source = ["--grid", *grid_items]
    else:
        source = ["--points", str(points_file)]
    meta = {"system": system, "scenario": None if is_file else system, "grid": grid,
            "command": "eecosim sweep " + " ".join([system, *source] + (["--reference"] if reference else []))}
    if points_file is not None:
        meta["points_file"] = str(points_file)
    if out is None:
        key = {"grid": grid} if grid is not None else {"points": points}
        h = hashlib.sha256(json.dumps({**task.key(), **key}, sort_keys=True).encode()).hexdigest()[:8]
        kind = "reference" if reference else "cosim"
        out = Path("sweeps") / f"{Path(system).stem if is_file else system}-{kind}-{h}"
    return task, points, meta, Path(out)


@functools.lru_cache(maxsize=None)
def _models_version() -> str:
    return files_digest(MODELS_DIR.glob("*.py"))[:16]


def _cosim_version() -> str:
    """The FMUs' sources (models included; the native FMUs' C sources where ``builtin:`` names them) and the
    whole harness: a changed FMU, model or master gives new ids. Cached per FMU kind (``$EECOSIM_FMUS``)."""
    return _cosim_version_of(builtin.preferred_kind())


@functools.lru_cache(maxsize=None)
def _cosim_version_of(kind: str) -> str:
    code = files_digest([*MODELS_DIR.glob("*.py"), *(p for p in HARNESS_DIR.rglob("*.py") if MODELS_DIR not in p.parents)])
    fmus = source_hash() + (native_build.source_hash() if kind == "native" else "")
    return hashlib.sha256((fmus + code).encode()).hexdigest()[:16]


reference_task.code_version = _models_version
cosim_task.code_version = _cosim_version
cosim_task.scenario_option = "system"

tasks.register_task("reference", "eecosim.paper.tasks:reference_task")
tasks.register_task("cosim", "eecosim.paper.tasks:cosim_task")
tasks.register_config_error(ParameterError)
# modules of earlier versions (eecosim.sweep, eecosim.sensitivity: eecosim.studies.task maps harness.* here first)
for old, new in (("eecosim.sweep", "eecosim.paper.tasks"), ("eecosim.sensitivity", "eecosim.paper.sensitivity")):
    tasks.rename_module(old, new)
