"""Running a system file end to end: load FMUs, execute, record, and return a :class:`CosimResult`.

``run_system`` writes, when given ``out_dir``, ``timeseries.csv`` incrementally during the run (so a failing run
keeps what it computed; Parquet beside it when pyarrow is installed; after the recorded "comp.var" columns, one
"comp.NAME" column per entry of a component's ``signals`` table, converted to SI units: what the metrics read), ``meta.json`` at the start (a trial write:
an unwritable folder fails before any FMU is loaded) and again at the end, and ``metrics.json`` (the metrics of the
caller's :class:`RunHooks`) when the run completes. ``meta.json`` holds the outcome (``status``: complete, complete_with_warnings, recovered,
terminated_by_fmu, or the failure category of eecosim.engine.errors.outcome_of), the error with its FMU, instance,
function, variable, time, step and the FMU's last log lines, the warning count with the first and last warnings,
the retry count, early returns (``early_return``: enabled, the components asked, notes, ``count``, where), the
couplings and options asked for and not used (``fallbacks``, eecosim.engine.fallbacks: each also printed on
stderr before the first step and counted as a warning; under ``strict`` the run is refused, exit code 2), the
events handled in FMI 3.0 event mode (``event_mode``: per component that uses it, the count), and where an FMU ended
the run, which one and when.

A run that an FMU ends (terminated_by_fmu) returns its result (``result.status``); every other failure raises
after the files are written.
"""

from __future__ import annotations

import math
import os
import socket
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

from eecosim.engine import builtins
from eecosim.engine.errors import ConfigError, CosimError, OutputError, outcome_of
from eecosim.engine.errors import ConnectionSpecError
from eecosim.engine.execution import Execution
from eecosim.engine.manipulators import ScenarioPlayer
from eecosim.engine.observers import Progress, Recorder, Table
from eecosim.engine.preflight import NOTES, check_system
from eecosim.engine.results import package_versions, read_meta, results_lock, versions_once, write_json
from eecosim.engine.slaves import FmuSlave, IsolatedSlave, file_sha256, make_slave
from eecosim.engine.system import Isolation, System
from eecosim.engine.units import UnitError, conversion, si_unit, unit_of


class RunHooks:
    """What a caller adds to a run without the engine knowing it: keys of ``meta.json`` derived from the
    parameter values, and the run's metrics (``metrics.json``, :meth:`CosimResult.metrics`). The engine has none
    of its own; a study passes its hooks to :func:`run_system`."""

    def annotate(self, meta: dict, parameters: dict[str, dict]) -> None:
        """Add keys to ``meta`` (written at the start of the run); ``parameters``: component -> name -> value
        (start values with the system's overrides)."""

    def metrics(self, result: "CosimResult", **options) -> dict:
        """The metrics of a finished run."""
        raise NotImplementedError

    def fallback_cost(self, coupling: str, step: float) -> str | None:
        """What running a connection with ``coupling`` at ``step`` [s] costs, as the caller measured it (a short
        phrase for the fallback warning, eecosim.engine.fallbacks), or None where unknown."""
        return None


@dataclass
class CosimResult:
    """Recorded time series ("time" and "comp.var" columns), metadata, the system that produced it. ``data``: the
    recorded rows, a :class:`eecosim.engine.observers.Table` (what a run returns: pandas is imported only when
    :attr:`frame` is asked for) or a DataFrame."""

    system: System
    data: object
    meta: dict = field(default_factory=dict)
    hooks: RunHooks | None = None

    @property
    def frame(self):
        """The recorded DataFrame, columns 'time' and 'comp.var' (made on first use from a Table)."""
        if isinstance(self.data, Table):
            self.data = self.data.to_pandas()
        return self.data

    @property
    def status(self) -> str:
        """The run's outcome: 'complete', 'complete_with_warnings', 'recovered' or 'terminated_by_fmu'."""
        return self.meta.get("status", "complete")

    def to_pandas(self):
        """The recorded DataFrame, columns 'time' and 'comp.var'."""
        return self.frame

    def _bare_names(self) -> dict[str, str]:
        cols = list(self.data.columns)
        bare = [c.split(".", 1)[1] if "." in c else c for c in cols]
        counts = {b: bare.count(b) for b in bare}
        names = {c: (b if counts[b] == 1 else c) for c, b in zip(cols, bare)}
        return {c: ("t" if n == "time" else n) for c, n in names.items()}

    def signals(self):
        """The DataFrame with bare variable names where they are unique ('t' for time), for :mod:`metrics`."""
        df = self.frame
        return df.rename(columns=self._bare_names())

    def signal_columns(self):
        """What :meth:`signals` names, as a mapping of column name to a NumPy array (the same values), without
        pandas where the run's rows are a Table: what the metrics read."""
        if not isinstance(self.data, Table):
            return self.signals()
        return self.data.renamed(self._bare_names())

    def metrics(self, **options) -> dict:
        """The run's metrics, computed by the hooks the run was given (:class:`RunHooks`)."""
        if self.hooks is None:
            raise CosimError(f"system {self.system.name!r}: the run was made without metrics hooks, so it has no "
                             "metrics")
        return self.hooks.metrics(self, **options)


def apply_overrides(system: System, *, step: float | None = None, stop_time: float | None = None,
                    algorithm: str | None = None, sets: dict[str, float] | None = None, isolate: bool = False,
                    step_timeout: float | None = None) -> System:
    """A copy of ``system`` with the step, stop time, algorithm and 'comp.var' parameter values replaced;
    ``isolate``: every component runs its FMU in a host process of its own (keeping a component's own limits);
    ``step_timeout`` [s]: the step timeout of every isolated component."""
    comps = [replace(c, parameters=dict(c.parameters)) for c in system.components]
    for c in comps:
        if isolate and c.isolation is None:
            c.isolation = Isolation()
        if step_timeout is not None:
            if c.isolation is None:
                raise ConfigError("--step-timeout applies to isolated components only: add --isolate (or "
                                 "isolate = true to the components in the system file)")
            c.isolation = replace(c.isolation, step_timeout=step_timeout)
    new = replace(system, components=comps)
    if step is not None:
        new.step = step   # a component's own step (multi-rate) stays as the system file gives it
    if stop_time is not None:
        new.stop_time = stop_time
    if algorithm is not None:
        new.algorithm = algorithm
    for ref, value in (sets or {}).items():
        comp, dot, var = ref.partition(".")
        if not dot:
            raise CosimError(f"--set {ref}: expected component.variable=value")
        new.component(comp).parameters[var] = value
    new.validate()
    return new


def _start_values(slave: FmuSlave, overrides: dict) -> dict:
    vals = {}
    for name, v in slave.variables.items():
        if v.causality == "parameter" and v.start is not None:
            try:
                vals[name] = float(v.start)
            except (TypeError, ValueError):
                vals[name] = v.start
    vals.update(overrides)
    return vals


def _error_info(exc: BaseException | None) -> dict | None:
    """The error of a run as a JSON-able dict: type, message and the FMI context where there is one."""
    if exc is None:
        return None
    info = {"type": type(exc).__name__, "message": str(exc), "category": outcome_of(exc)}
    for key in ("fmu", "sha256", "instance", "function", "variable", "time", "step", "status", "log_tail",
                "component", "value", "problems"):
        v = getattr(exc, key, None)
        if v not in (None, "", []):
            info[key] = v if not isinstance(v, float) or math.isfinite(v) else repr(v)
    return info


def _trial_write(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".eecosim-write-test-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"results folder {out} is not writable: {exc.strerror or exc}") from None


@contextmanager
def setup_once():
    """Within the block the set-up every run repeats and that a study's point does not change is done once in
    this thread: the ``builtin:`` names resolved (a resolver's build check) and the package versions read (a stat
    of the installed packages' folders). For the runs of one study point (a design evaluation, an envelope
    point): they record the files and versions they started with; nothing they compute changes."""
    with builtins.once(), versions_once():
        yield


def run_system(system: System, *, out_dir: str | Path | None = None, record: list[str] | None = None,
               record_interval: float | None = None, progress: bool = False, observers=(), manipulators=(),
               slaves: dict | None = None, strict: bool | None = None,
               hooks: RunHooks | None = None, signals: Sequence[str] | None = None) -> CosimResult:
    """Co-simulate ``system`` and return its result (see the module docstring for what is written).
    ``strict`` overrides the system's ``strict`` (a Warning fails the run); ``hooks`` (:class:`RunHooks`) add
    metadata and the metrics. ``signals``: record only the outputs with these bare names, of every component that
    has one (in the order a full record has them; the ``signals`` tables' columns as always): what a study whose
    metrics read only those needs, with the same columns for them as a full record (a name two components output
    stays ambiguous); ``record`` takes precedence. With ``out_dir`` the run holds the folder's lock
    (:func:`eecosim.engine.results.results_lock`): a second process writing there is refused before it loads
    anything."""
    system.validate()
    if out_dir:
        with results_lock(out_dir):
            return _run_system(system, out_dir=out_dir, record=record, record_interval=record_interval,
                               progress=progress, observers=observers, manipulators=manipulators, slaves=slaves,
                               strict=strict, hooks=hooks, signals=signals)
    return _run_system(system, out_dir=out_dir, record=record, record_interval=record_interval, progress=progress,
                       observers=observers, manipulators=manipulators, slaves=slaves, strict=strict, hooks=hooks,
                       signals=signals)


def _run_system(system: System, *, out_dir, record, record_interval, progress, observers, manipulators, slaves,
                strict, hooks, signals=None) -> CosimResult:
    if strict is not None:
        system = replace(system, strict=bool(strict))
    wall0 = time.perf_counter()
    out = Path(out_dir) if out_dir else None
    if out:
        _trial_write(out)
    built = {}
    try:
        if slaves is None:
            with builtins.once():      # builtin: names resolved once for all the components
                paths = {c.name: system.fmu_path(c) for c in system.components}
            for c in system.components:
                built[c.name] = make_slave(paths[c.name], c.name, c.isolation, cache=True)
            slaves = built
        checks = check_system(system, slaves)  # every configuration problem at once, before any FMU runs
        variables = record if record is not None else system.record_variables
        if variables is None and record is None and signals is not None:
            wanted = set(signals)
            variables = [f"{n}.{v}" for n, s in slaves.items() for v in s.outputs() if v in wanted]
        elif variables is None:
            variables = [f"{n}.{v}" for n, s in slaves.items() for v in s.outputs()]
        else:
            expanded = []
            for v in variables:
                comp, _, var = v.partition(".")
                if var == "*":
                    expanded += [f"{comp}.{o}" for o in slaves[comp].outputs()]
                else:
                    expanded.append(v)
            variables = expanded
        aliases = _signal_aliases(system, slaves)
        variables = variables + [f"{c}.{v}" for c, _, v, _ in aliases if f"{c}.{v}" not in variables]
        interval = record_interval if record_interval is not None else system.record_interval
        recorder = Recorder(variables, interval, out / "timeseries.csv" if out else None,
                            derived=[(f"{c}.{name}", f"{c}.{var}", a, b) for c, name, var, (a, b) in aliases])
        params = {n: _start_values(s, next((c.parameters for c in system.components if c.name == n), {}))
                  if isinstance(s, (FmuSlave, IsolatedSlave)) else {} for n, s in slaves.items()}
        meta = {"kind": "cosimulation", "system": system.name, "system_file": system.source,
                "fmus": {c.name: {"path": getattr(slaves[c.name], "source", None),
                                  "sha256": file_sha256(str(getattr(slaves[c.name], "source", ""))),
                                  "bundle_hash": getattr(getattr(slaves[c.name], "md", None), "bundle_hash", None),
                                  "pythonfmu": getattr(getattr(slaves[c.name], "md", None), "pythonfmu", None),
                                  # instantiated in a binary an earlier instance of this process loaded (True),
                                  # or the instance an earlier run reset ("reset"; set again at the end: an FMI
                                  # 3.0 instance made with other flags is instantiated anew)
                                  "reused": getattr(slaves[c.name], "reused", False)}
                         for c in system.components},
                "step": system.step, "component_steps": {c.name: c.step or system.step for c in system.components},
                "start_time": system.start_time, "stop_time": system.stop_time, "algorithm": system.algorithm,
                "order": system.order, "extrapolation": system.extrapolation, "coupling": system.coupling,
                "connections": [{"from": f"{c.src}.{c.src_var}", "to": f"{c.dst}.{c.dst_var}",
                                 "extrapolation": c.extrapolation, "coupling": c.coupling,
                                 "derivative": c.derivative} for c in system.connections],
                "adaptive": None if system.adaptive is None else vars(system.adaptive),
                "parameters": {c.name: c.parameters for c in system.components},
                "isolated": {c.name: {k: getattr(c.isolation, k) for k in Isolation.KEYS} for c in system.components
                             if c.isolation is not None},
                "record": {"variables": variables, "interval": interval},
                "versions": package_versions(), "status": "running", "pid": os.getpid(),
                "host": socket.gethostname()}
        if hooks is not None:
            hooks.annotate(meta, params)
        if out:
            out.mkdir(parents=True, exist_ok=True)
            write_json(out / "meta.json", meta)
        obs = [recorder, *observers]  # NaN/inf: the algorithm checks every value it moves, the recorder its rows
        if progress:
            obs.append(Progress(system.stop_ticks(), label=f"{system.name}: co-simulation"))
        if system.events:
            manipulators = [*manipulators, ScenarioPlayer.of(system)]
        ex = Execution(system, slaves, observers=obs, manipulators=manipulators,
                       parameters={c.name: c.parameters for c in system.components})
        # an unknown-dependency note (every pythonfmu FMU in a cycle) and the arrays a default record leaves out are
        # information, not warnings
        notes = [w for w in checks if w.startswith(NOTES)]
        ex.extra_warnings += [("preflight", None, w) for w in checks if w not in notes]
        meta["notes"] = notes + [r["note"] for r in ex.algorithm.interface if r["note"]]
        meta["fallbacks"] = _report_fallbacks(ex.algorithm.fallbacks, hooks, system.strict)
        ex.extra_warnings += [("master", None, f["message"]) for f in meta["fallbacks"]]
        ex.algorithm.on_fallback = lambda f: _report_fallbacks([f], hooks, False)   # found during the run
        built = {}  # the execution frees them from here on
        error = None
        try:
            ex.run()
        except BaseException as exc:
            error = exc
            raise
        finally:
            warns = ex.warnings()
            term = ex.terminated
            for n, f in meta["fmus"].items():
                f["reused"] = getattr(slaves[n], "reused", False)
            meta.update({"status": ex.outcome if error is None else outcome_of(error),
                         "error": _error_info(error),
                         "wall_time_s": time.perf_counter() - wall0, "steps": ex.steps_done,
                         "rollbacks": ex.algorithm.rollbacks, "retries": ex.algorithm.retries,
                         "early_return": {"enabled": system.early_return, **ex.algorithm.early_return_info()},
                         "event_mode": {n: s.n_events for n, s in slaves.items() if getattr(s, "event_mode_used",
                                                                                              False)},
                         "interface": ex.algorithm.interface, "loop": ex.loop,
                         "fallbacks": meta["fallbacks"] + [f.as_dict() for f in ex.algorithm.late_fallbacks],
                         "rows": len(recorder.rows), "last_time": recorder.rows[-1][0] if recorder.rows else None,
                         "warnings": {"count": ex.warning_count(),
                                      "first": _warning_info(warns[0]) if warns else None,
                                      "last": _warning_info(warns[-1]) if warns else None,
                                      "kept": [_warning_info(w) for w in warns[:50]]},
                         "terminated_by": None if term is None else {"component": term.component, "fmu": term.fmu,
                                                                    "time": term.time, "message": str(term)}})
            if out:
                try:
                    write_json(out / "meta.json", meta)
                except OSError:
                    if error is None:
                        raise
        # with the signals columns, in SI units, as in timeseries.csv; a DataFrame only when one is asked for
        result = CosimResult(system, recorder.table(), meta, hooks)
        if out:
            _write_parquet(result, out / "timeseries.parquet")
        if out and hooks is not None:
            try:
                write_json(out / "metrics.json", result.metrics())
            except Exception as exc:  # e.g. a system that lacks a signal the metrics need
                write_json(out / "metrics.json", {"error": f"{type(exc).__name__}: {exc}"})
        return result
    finally:
        for s in built.values():
            s.free()


def _report_fallbacks(fallbacks, hooks: RunHooks | None, strict: bool) -> list[dict]:
    """Fill in each fallback's cost from ``hooks``, print it on stderr (unless ``strict`` refuses the run, whose
    error lists them) and return them for meta.json."""
    for f in fallbacks:
        if f.cost is None and f.coupling and f.step and hooks is not None:
            f.cost = hooks.fallback_cost(f.coupling, f.step)
        if not strict:
            print(f"eecosim: warning: {f.message()}", file=sys.stderr)
    return [f.as_dict() for f in fallbacks]


def _warning_info(w) -> dict:
    source, t, message = w
    return {"source": source, "time": t, "message": message}


def _signal_aliases(system: System, slaves: dict) -> list[tuple[str, str, str, tuple[float, float]]]:
    """(component, contract name, own variable, (factor, offset) to the SI unit) of every ``signals`` entry."""
    out = []
    for c in system.components:
        for name, var in c.signals.items():
            slave = slaves[c.name]
            try:
                v = slave.variable(var)
            except ConnectionSpecError as exc:
                raise ConnectionSpecError(f"{system.source or 'system'}: component {c.name}: signals entry "
                                          f"{name} = {var!r}: {exc}") from None
            conv = (1.0, 0.0)
            try:
                u = unit_of(v.unit, getattr(slave, "unit_definitions", None))
            except UnitError as exc:
                raise ConnectionSpecError(f"component {c.name}: signals entry {name} = {var!r}: {exc}") from None
            if u is not None and v.kind == "real":
                conv = conversion(u, si_unit(u))
            out.append((c.name, name, var, conv))
    return out


def _write_parquet(result: CosimResult, path: Path) -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    result.frame.to_parquet(path)


def load_meta(out_dir: str | Path) -> dict:
    """The ``meta.json`` of a run folder; a run whose process died is ``crashed`` (:func:`eecosim.engine.results.read_meta`)."""
    return read_meta(out_dir)
