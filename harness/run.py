"""Running a system file end to end: load FMUs, execute, record, and return a :class:`CosimResult`.

``run_system`` writes, when given ``out_dir``, ``timeseries.csv`` incrementally during the run (so a failing run
keeps what it computed; Parquet beside it when pyarrow is installed), ``meta.json`` at the start and again at the
end (status, error, wall time), and ``metrics.json`` when the run completes.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

from .errors import CosimError
from .execution import Execution
from .observers import NonFiniteWatchdog, Progress, Recorder
from .results import package_versions, write_json
from .slave import FmuSlave, make_slave
from .system import System


def sha256(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass
class CosimResult:
    """Recorded time series ("time" and "comp.var" columns), metadata, the system that produced it."""

    system: System
    frame: object
    meta: dict = field(default_factory=dict)

    def to_pandas(self):
        """The recorded DataFrame, columns 'time' and 'comp.var'."""
        return self.frame

    def signals(self):
        """The DataFrame with bare variable names where they are unique ('t' for time), for :mod:`metrics`."""
        df = self.frame
        bare = [c.split(".", 1)[1] if "." in c else c for c in df.columns]
        counts = {b: bare.count(b) for b in bare}
        cols = {c: (b if counts[b] == 1 else c) for c, b in zip(df.columns, bare)}
        out = df.rename(columns=cols)
        return out.rename(columns={"time": "t"})

    def metrics(self, C2: float | None = None) -> dict:
        """The collision metrics of :mod:`harness.metrics`; C2 defaults to the end-effector's parameter value."""
        from .metrics import compute_metrics

        if C2 is None:
            C2 = self.meta.get("C2")
        return compute_metrics(self.signals(), C2=C2)


def apply_overrides(system: System, *, step: float | None = None, stop_time: float | None = None,
                    algorithm: str | None = None, sets: dict[str, float] | None = None) -> System:
    """A copy of ``system`` with the step, stop time, algorithm and 'comp.var' parameter values replaced."""
    comps = [replace(c, parameters=dict(c.parameters)) for c in system.components]
    new = replace(system, components=comps)
    if step is not None:
        new.step = step
        for c in new.components:
            c.step = None if c.step is None else c.step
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


def run_system(system: System, *, out_dir: str | Path | None = None, record: list[str] | None = None,
               record_interval: float | None = None, progress: bool = False, observers=(), manipulators=(),
               slaves: dict | None = None) -> CosimResult:
    """Co-simulate ``system`` and return its result (see the module docstring for what is written)."""
    system.validate()
    wall0 = time.perf_counter()
    out = Path(out_dir) if out_dir else None
    built = {}
    try:
        if slaves is None:
            for c in system.components:
                built[c.name] = make_slave(system.fmu_path(c), c.name)
            slaves = built
        variables = record if record is not None else system.record_variables
        if variables is None:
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
        recorder = Recorder(variables, interval, out / "timeseries.csv" if out else None)
        params = {n: _start_values(s, next((c.parameters for c in system.components if c.name == n), {}))
                  if isinstance(s, FmuSlave) else {} for n, s in slaves.items()}
        C2 = next((p["C2"] for p in params.values() if "C2" in p and isinstance(p["C2"], float)), None)
        meta = {"kind": "cosimulation", "system": system.name, "system_file": system.source,
                "fmus": {c.name: {"path": getattr(slaves[c.name], "source", None),
                                  "sha256": sha256(slaves[c.name].source)
                                  if Path(str(getattr(slaves[c.name], "source", ""))).is_file() else None}
                         for c in system.components},
                "step": system.step, "component_steps": {c.name: c.step or system.step for c in system.components},
                "start_time": system.start_time, "stop_time": system.stop_time, "algorithm": system.algorithm,
                "order": system.order, "extrapolation": system.extrapolation, "coupling": system.coupling,
                "connections": [{"from": f"{c.src}.{c.src_var}", "to": f"{c.dst}.{c.dst_var}",
                                 "extrapolation": c.extrapolation, "coupling": c.coupling,
                                 "derivative": c.derivative} for c in system.connections],
                "adaptive": None if system.adaptive is None else vars(system.adaptive),
                "parameters": {c.name: c.parameters for c in system.components}, "C2": C2,
                "record": {"variables": variables, "interval": interval},
                "versions": package_versions(), "status": "running"}
        if out:
            out.mkdir(parents=True, exist_ok=True)
            write_json(out / "meta.json", meta)
        obs = [recorder, NonFiniteWatchdog(), *observers]
        if progress:
            obs.append(Progress(system.stop_ticks()))
        ex = Execution(system, slaves, observers=obs, manipulators=manipulators,
                       parameters={c.name: c.parameters for c in system.components})
        built = {}  # the execution frees them from here on
        error = None
        try:
            ex.run()
        except BaseException as exc:
            error = exc
            raise
        finally:
            meta.update({"status": "complete" if error is None else "failed",
                         "error": None if error is None else f"{type(error).__name__}: {error}",
                         "wall_time_s": time.perf_counter() - wall0, "steps": ex.steps_done,
                         "rollbacks": ex.algorithm.rollbacks, "rows": len(recorder.rows),
                         "last_time": ex.time})
            if out:
                write_json(out / "meta.json", meta)
        frame = recorder.to_pandas()
        for comp, name, var, (a, b) in aliases:
            if f"{comp}.{name}" not in frame.columns:
                frame[f"{comp}.{name}"] = a * frame[f"{comp}.{var}"] + b
        result = CosimResult(system, frame, meta)
        if out:
            _write_parquet(result.frame, out / "timeseries.parquet")
            try:
                write_json(out / "metrics.json", result.metrics())
            except Exception as exc:  # a system that is not a collision run has no collision metrics
                write_json(out / "metrics.json", {"error": f"{type(exc).__name__}: {exc}"})
        return result
    finally:
        for s in built.values():
            s.free()


def _signal_aliases(system: System, slaves: dict) -> list[tuple[str, str, str, tuple[float, float]]]:
    """(component, contract name, own variable, (factor, offset) to the SI unit) of every ``signals`` entry."""
    from .errors import ConnectionSpecError
    from .units import UnitError, conversion, si_unit, unit_of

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


def _write_parquet(df, path: Path) -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return
    df.to_parquet(path)


def load_meta(out_dir: str | Path) -> dict:
    return json.loads((Path(out_dir) / "meta.json").read_text())
