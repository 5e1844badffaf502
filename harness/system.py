"""System description: components (FMUs + parameter overrides), connections, step sizes, recording.

A system is read from a TOML file (:func:`load_toml`) or an SSP archive / SSD file (:mod:`harness.ssp`) into the
same :class:`System` object. TOML layout::

    [system]
    name = "fig5"
    step = 1e-3                 # base communication step [s]; every other step is a whole multiple of it
    stop_time = 1.45            # [s], a whole number of base steps after start_time
    start_time = 0.0
    algorithm = "gauss-seidel"  # or "jacobi"
    order = ["ee", "robot"]     # optional: Gauss-Seidel order (default: from the connection graph)
    extrapolation = 0           # default input extrapolation order of every connection (0 or 1)
    coupling = "sampled"        # default force exchange: "sampled" or "averaged" (use <output>_avg)
    strict = false              # true: an FMU Warning fails the run
    bounds = "warn"             # an output outside its declared min/max: "ignore", "warn" or "error"
    max_retries = 0             # a Discard (not terminated) is retried from saved states with half steps

    [system.adaptive]           # optional: redo steps in which a watched signal switches
    watch = ["ee.sensor", "ee.F_contact"]
    tolerance = 1e-6            # [s] how close a communication point lands to the switch
    min_step = 1e-6             # [s]

    [record]
    variables = ["robot.x_r", "ee.F_contact"]   # "comp.var"; "comp.*" = all outputs of comp; default all outputs
    interval = 1e-4             # [s], a whole multiple of the base step

    [components.robot]
    fmu = "Robot.fmu"           # relative to this file; "builtin:Robot" = the FMU built by `eecosim build-fmus`
    step = 1e-3                 # optional, a whole multiple of the base step (multi-rate)
    parameters = { V_c = 0.05, DT = 0.016 }

    connections = [
        "robot.x_r -> ee.x_r",
        { from = "ee.F_robot", to = "robot.F_robot", coupling = "averaged" },
        { from = "robot.x_r", to = "ee.x_r", extrapolation = 1, derivative = "robot.v_r" },
        { from = "ee.F_robot", to = "vendor.load_kN", negate = true },   # transforms, see below
    ]

Connection transforms (for vendor FMUs with other names, units or signs): the value a receiver gets is
``sign * gain * convert(value) + offset``, where ``convert`` is the unit conversion from the declared unit of the
source variable to that of the receiving one (read from each modelDescription; e.g. m -> mm multiplies by 1000,
N -> kN divides by 1000; different quantities such as m -> N are refused naming the connection and both units; an
undeclared unit on either side means no conversion). ``gain`` (default 1) and ``offset`` (default 0, in the
receiver's unit) are applied after it, and ``negate = true`` flips the sign (a Boolean: logical not).
``convert_units = false`` turns the unit conversion of one connection off. Extrapolation slopes are scaled by the
same factor (offsets do not apply to them).

A component may name, under ``signals``, which of its variables carry the contract signals the metrics read
(fmus/README.md), e.g. ``signals = { t_react = "brake_onset_ms" }``: the recorded series then also holds
``robot.t_react``, converted to the SI unit.

Durations are given in seconds and kept as integer nanosecond ticks (:data:`TICKS_PER_SECOND`).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ConnectionSpecError, StepSizeError, SystemFileError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

TICKS_PER_SECOND = 1_000_000_000  # time is an integer count of nanoseconds
ALGORITHMS = ("jacobi", "gauss-seidel")
COUPLINGS = ("sampled", "averaged")


def to_ticks(seconds: float, what: str) -> int:
    """``seconds`` as a whole number of nanosecond ticks; StepSizeError naming ``what`` when it is not one."""
    if not isinstance(seconds, (int, float)) or isinstance(seconds, bool) or not math.isfinite(seconds):
        raise StepSizeError(f"{what} must be a finite number of seconds, got {seconds!r}")
    ticks = round(seconds * TICKS_PER_SECOND)
    if abs(ticks - seconds * TICKS_PER_SECOND) > 1e-6 * max(1.0, abs(seconds) * TICKS_PER_SECOND):
        raise StepSizeError(f"{what} = {seconds!r} s is not a whole number of 1 ns ticks")
    return ticks


def divisors_hint(total: int, near: int, count: int = 4) -> str:
    """A few whole-tick step sizes near ``near`` ticks that divide ``total`` ticks, as text in seconds."""
    found = []
    for d in range(max(1, near - near // 2), near + near // 2 + 2):
        if total % d == 0:
            found.append(d)
    found.sort(key=lambda d: abs(d - near))
    return ", ".join(f"{d / TICKS_PER_SECOND:.9g} s" for d in found[:count]) or "none nearby"


@dataclass
class Component:
    """One FMU instance: ``name``, the FMU file, parameter start values, optional own step [s]."""

    name: str
    fmu: str
    parameters: dict[str, Any] = field(default_factory=dict)
    step: float | None = None
    signals: dict[str, str] = field(default_factory=dict)  # contract name -> own variable, for metrics


@dataclass
class Connection:
    """``src.src_var -> dst.dst_var`` with its coupling options (None = the system default)."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    extrapolation: int | None = None
    coupling: str | None = None
    derivative: str | None = None   # "comp.var" whose value is d(src_var)/dt, for order-1 extrapolation
    average: str | None = None      # output holding the step average of src_var (default src_var + "_avg")
    gain: float | None = None       # multiplies the (unit-converted) value; None = 1
    offset: float | None = None     # added last, in the receiver's unit; None = 0
    negate: bool | None = None      # flip the sign (Boolean: logical not); None = False
    convert_units: bool | None = None  # convert between the declared units; None = True

    TRANSFORMS = ("gain", "offset", "negate", "convert_units")
    OPTIONS = ("extrapolation", "coupling", "derivative", "average") + TRANSFORMS

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass
class Adaptive:
    """Adaptive stepping: signals to watch ("comp.var"), landing tolerance and smallest step [s]."""

    watch: list[str]
    tolerance: float = 1e-6
    min_step: float = 1e-6


@dataclass
class System:
    """A complete co-simulation set-up. ``source`` is the file it came from (for messages and relative paths)."""

    name: str
    components: list[Component]
    connections: list[Connection]
    step: float
    stop_time: float
    start_time: float = 0.0
    algorithm: str = "jacobi"
    order: list[str] | None = None
    extrapolation: int = 0
    coupling: str = "sampled"
    adaptive: Adaptive | None = None
    record_variables: list[str] | None = None
    record_interval: float | None = None
    source: str | None = None
    strict: bool = False             # an FMU Warning fails the run (FmuWarningError)
    bounds: str = "warn"             # an output outside its declared min/max: "ignore" | "warn" | "error"
    max_retries: int = 0             # Discard without Terminated: roll back and halve the step, at most this often

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise ConnectionSpecError(f"{self._where()}no component named {name!r} "
                                  f"(components: {', '.join(c.name for c in self.components)})")

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""

    def validate(self) -> None:
        """Check names, options and that every duration divides evenly; raises SystemFileError / StepSizeError."""
        w = self._where()
        names = [c.name for c in self.components]
        if not names:
            raise SystemFileError(f"{w}the system has no components")
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise SystemFileError(f"{w}duplicate component names: {', '.join(sorted(dup))}")
        if self.algorithm not in ALGORITHMS:
            raise SystemFileError(f"{w}algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}")
        if self.coupling not in COUPLINGS:
            raise SystemFileError(f"{w}coupling must be one of {COUPLINGS}, got {self.coupling!r}")
        if self.extrapolation not in (0, 1):
            raise SystemFileError(f"{w}extrapolation must be 0 or 1, got {self.extrapolation!r}")
        if not isinstance(self.strict, bool):
            raise SystemFileError(f"{w}strict must be true or false, got {self.strict!r}")
        if self.bounds not in ("ignore", "warn", "error"):
            raise SystemFileError(f"{w}bounds must be 'ignore', 'warn' or 'error', got {self.bounds!r}")
        if isinstance(self.max_retries, bool) or not isinstance(self.max_retries, int) or self.max_retries < 0:
            raise SystemFileError(f"{w}max_retries must be a whole number >= 0, got {self.max_retries!r}")
        for c in self.connections:
            self.component(c.src), self.component(c.dst)
            if c.coupling is not None and c.coupling not in COUPLINGS:
                raise SystemFileError(f"{w}connection {c}: coupling must be one of {COUPLINGS}, got {c.coupling!r}")
            if c.extrapolation is not None and c.extrapolation not in (0, 1):
                raise SystemFileError(f"{w}connection {c}: extrapolation must be 0 or 1, got {c.extrapolation!r}")
            for key in ("gain", "offset"):
                v = getattr(c, key)
                if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                    raise SystemFileError(f"{w}connection {c}: {key} must be a finite number, got {v!r}")
            if c.gain == 0:
                raise SystemFileError(f"{w}connection {c}: gain = 0 would cut the connection")
            for key in ("negate", "convert_units"):
                v = getattr(c, key)
                if v is not None and not isinstance(v, bool):
                    raise SystemFileError(f"{w}connection {c}: {key} must be true or false, got {v!r}")
        dst = [(c.dst, c.dst_var) for c in self.connections]
        twice = {f"{a}.{b}" for a, b in dst if dst.count((a, b)) > 1}
        if twice:
            raise ConnectionSpecError(f"{w}inputs connected more than once: {', '.join(sorted(twice))}")
        if self.order is not None:
            if sorted(self.order) != sorted(names):
                raise SystemFileError(f"{w}order {self.order} must list every component once: {names}")
        base = self.base_ticks()
        total = self.stop_ticks() - self.start_ticks()
        if total <= 0:
            raise StepSizeError(f"{w}stop_time {self.stop_time!r} s must be after start_time {self.start_time!r} s")
        if total % base:
            raise StepSizeError(
                f"{w}step {self.step!r} s does not divide the simulated time {total / TICKS_PER_SECOND!r} s "
                f"(stop_time - start_time); steps that would: {divisors_hint(total, base)}")
        for c in self.components:
            if c.step is not None:
                k = to_ticks(c.step, f"component {c.name} step")
                if k <= 0 or k % base:
                    raise StepSizeError(
                        f"{w}component {c.name}: step {c.step!r} s is not a whole multiple of the base step "
                        f"{self.step!r} s; multiples that would: {(k // base or 1) * base / TICKS_PER_SECOND:.9g} s, "
                        f"{(k // base + 1) * base / TICKS_PER_SECOND:.9g} s")
                if total % k:
                    raise StepSizeError(f"{w}component {c.name}: step {c.step!r} s does not divide the simulated "
                                        f"time {total / TICKS_PER_SECOND!r} s; steps that would: "
                                        f"{divisors_hint(total, k)}")
        if self.record_interval is not None:
            k = to_ticks(self.record_interval, "record interval")
            if k <= 0 or k % base:
                raise StepSizeError(f"{w}record interval {self.record_interval!r} s is not a whole multiple of the "
                                    f"base step {self.step!r} s")
        if self.adaptive is not None:
            if not self.adaptive.watch:
                raise SystemFileError(f"{w}adaptive stepping needs at least one watched signal")
            for name in (self.adaptive.tolerance, self.adaptive.min_step):
                to_ticks(name, "adaptive tolerance/min_step")

    def base_ticks(self) -> int:
        k = to_ticks(self.step, "step")
        if k <= 0:
            raise StepSizeError(f"{self._where()}step must be > 0 s, got {self.step!r}")
        return k

    def start_ticks(self) -> int:
        return to_ticks(self.start_time, "start_time")

    def stop_ticks(self) -> int:
        return to_ticks(self.stop_time, "stop_time")

    def component_ticks(self, name: str) -> int:
        c = self.component(name)
        return self.base_ticks() if c.step is None else to_ticks(c.step, f"component {name} step")

    def fmu_path(self, comp: Component) -> str:
        """The FMU file of ``comp``: 'builtin:NAME' -> the built FMU, else relative to the system file."""
        if comp.fmu.startswith("builtin:"):
            from fmus.build import ensure_fmus

            fmus = ensure_fmus()
            key = comp.fmu.split(":", 1)[1]
            if key not in fmus:
                raise SystemFileError(f"{self._where()}component {comp.name}: no built-in FMU {key!r} "
                                      f"(built-in: {', '.join(sorted(fmus))})")
            return str(fmus[key])
        p = Path(comp.fmu)
        if not p.is_absolute() and self.source:
            p = Path(self.source).parent / p
        return str(p)


def parse_endpoint(text: str, where: str) -> tuple[str, str]:
    comp, dot, var = str(text).strip().partition(".")
    if not dot or not comp or not var:
        raise ConnectionSpecError(f"{where}expected 'component.variable', got {text!r}")
    return comp, var


def parse_connection(item: Any, where: str) -> Connection:
    """A connection from 'a.x -> b.y' or a table {from, to, extrapolation, coupling, derivative, average, gain,
    offset, negate, convert_units}."""
    if isinstance(item, str):
        left, arrow, right = item.partition("->")
        if not arrow:
            raise ConnectionSpecError(f"{where}connection {item!r} must read 'comp.out -> comp.in'")
        (s, sv), (d, dv) = parse_endpoint(left, where), parse_endpoint(right, where)
        return Connection(s, sv, d, dv)
    if isinstance(item, dict):
        allowed = {"from", "to", *Connection.OPTIONS}
        extra = set(item) - allowed
        if extra:
            raise ConnectionSpecError(f"{where}connection {item!r}: unknown keys {sorted(extra)}")
        if "from" not in item or "to" not in item:
            raise ConnectionSpecError(f"{where}connection {item!r} needs 'from' and 'to'")
        (s, sv), (d, dv) = parse_endpoint(item["from"], where), parse_endpoint(item["to"], where)
        return Connection(s, sv, d, dv, **{k: item.get(k) for k in Connection.OPTIONS})
    raise ConnectionSpecError(f"{where}connection must be a string or a table, got {item!r}")


def system_from_dict(data: dict, source: str | None = None) -> System:
    """Build and validate a System from the parsed TOML structure."""
    where = f"{source}: " if source else ""

    def check_keys(d: dict, allowed: set, what: str):
        extra = set(d) - allowed
        if extra:
            raise SystemFileError(f"{where}unknown keys in {what}: {', '.join(sorted(extra))} "
                                  f"(allowed: {', '.join(sorted(allowed))})")

    check_keys(data, {"system", "components", "connections", "record"}, "the file")
    s = data.get("system")
    if not isinstance(s, dict):
        raise SystemFileError(f"{where}missing [system] table")
    check_keys(s, {"name", "step", "stop_time", "start_time", "algorithm", "order", "extrapolation", "coupling",
                   "adaptive", "strict", "bounds", "max_retries"}, "[system]")
    for key in ("step", "stop_time"):
        if key not in s:
            raise SystemFileError(f"{where}[system] needs {key!r}")
    comps = []
    for name, cd in (data.get("components") or {}).items():
        if not isinstance(cd, dict) or "fmu" not in cd:
            raise SystemFileError(f"{where}[components.{name}] needs an 'fmu' entry")
        check_keys(cd, {"fmu", "parameters", "step", "signals"}, f"[components.{name}]")
        signals = cd.get("signals") or {}
        if not isinstance(signals, dict) or not all(isinstance(v, str) for v in signals.values()):
            raise SystemFileError(f"{where}[components.{name}] signals must be a table of variable names, "
                                  f"got {signals!r}")
        comps.append(Component(name, str(cd["fmu"]), dict(cd.get("parameters") or {}), cd.get("step"),
                               dict(signals)))
    conns = [parse_connection(c, where) for c in (data.get("connections") or [])]
    adaptive = None
    if "adaptive" in s:
        a = s["adaptive"]
        check_keys(a, {"watch", "tolerance", "min_step"}, "[system.adaptive]")
        adaptive = Adaptive(list(a.get("watch") or []), float(a.get("tolerance", 1e-6)),
                            float(a.get("min_step", 1e-6)))
    rec = data.get("record") or {}
    check_keys(rec, {"variables", "interval"}, "[record]")
    system = System(name=str(s.get("name", Path(source).stem if source else "system")), components=comps,
                    connections=conns, step=s["step"], stop_time=s["stop_time"],
                    start_time=s.get("start_time", 0.0), algorithm=s.get("algorithm", "jacobi"),
                    order=s.get("order"), extrapolation=s.get("extrapolation", 0),
                    coupling=s.get("coupling", "sampled"), adaptive=adaptive,
                    record_variables=rec.get("variables"), record_interval=rec.get("interval"), source=source,
                    strict=s.get("strict", False), bounds=s.get("bounds", "warn"),
                    max_retries=s.get("max_retries", 0))
    system.validate()
    return system


def load_toml(path: str | Path) -> System:
    """Read and validate a TOML system file."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SystemFileError(f"system file {path} does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise SystemFileError(f"{path}: not valid TOML: {exc}") from None
    return system_from_dict(data, str(path))


def load_system(path: str | Path) -> System:
    """Read a system from a .toml file or an SSP archive (.ssp) / system structure description (.ssd)."""
    suffix = Path(path).suffix.lower()
    if suffix in (".ssp", ".ssd"):
        from .ssp import load_ssp

        return load_ssp(path)
    if suffix == ".toml":
        return load_toml(path)
    raise SystemFileError(f"{path}: unknown system file type {suffix!r} (expected .toml, .ssp or .ssd)")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} to TOML")


def dump_toml(system: System) -> str:
    """The system as TOML text that :func:`load_toml` reads back to an equal System."""
    lines = ["[system]", f"name = {_toml_value(system.name)}", f"step = {system.step!r}",
             f"stop_time = {system.stop_time!r}", f"start_time = {system.start_time!r}",
             f"algorithm = {_toml_value(system.algorithm)}", f"extrapolation = {system.extrapolation}",
             f"coupling = {_toml_value(system.coupling)}"]
    if system.order:
        lines.append(f"order = {_toml_value(system.order)}")
    if system.strict:
        lines.append("strict = true")
    if system.bounds != "warn":
        lines.append(f"bounds = {_toml_value(system.bounds)}")
    if system.max_retries:
        lines.append(f"max_retries = {system.max_retries!r}")
    if system.adaptive:
        a = system.adaptive
        lines += ["", "[system.adaptive]", f"watch = {_toml_value(a.watch)}", f"tolerance = {a.tolerance!r}",
                  f"min_step = {a.min_step!r}"]
    if system.record_variables is not None or system.record_interval is not None:
        lines += ["", "[record]"]
        if system.record_variables is not None:
            lines.append(f"variables = {_toml_value(system.record_variables)}")
        if system.record_interval is not None:
            lines.append(f"interval = {system.record_interval!r}")
    for c in system.components:
        lines += ["", f"[components.{c.name}]", f"fmu = {_toml_value(c.fmu)}"]
        if c.step is not None:
            lines.append(f"step = {c.step!r}")
        if c.parameters:
            lines.append(f"parameters = {_toml_value(c.parameters)}")
        if c.signals:
            lines.append(f"signals = {_toml_value(c.signals)}")
    # connections must precede the tables in TOML: put them at the top level before [system]
    conn = []
    for c in system.connections:
        opts = {k: getattr(c, k) for k in Connection.OPTIONS if getattr(c, k) is not None}
        if opts:
            conn.append("    " + _toml_value({"from": f"{c.src}.{c.src_var}", "to": f"{c.dst}.{c.dst_var}", **opts})
                        + ",")
        else:
            conn.append(f'    "{c},"'.replace(',"', '",'))
    head = ["connections = ["] + conn + ["]", ""] if conn else []
    return "\n".join(head + lines) + "\n"
