"""System description: components (FMUs + parameter overrides), connections, step sizes, recording.

A system is read from a TOML file (:func:`load_toml`) or an SSP archive / SSD file (:mod:`harness.engine.ssp`) into the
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

Scenario events (``[[events]]`` tables, or an ``events = [...]`` list before the first table) set inputs and
tunable parameters during the run::

    [[events]]
    time = 0.5                  # [s]; start_time <= time < stop_time
    set = { "gripper.command" = 1.0, "gripper.gain" = 0.5 }   # quoted "comp.var" keys

An event is applied at the first communication point at or after its time (of the base step, or of the
component's own step): one between points is accepted with a warning naming the time it applies at
(:meth:`System.scenario_warnings`). An event at or after the stop time, before the start, with an unknown key,
on a connected input, or setting the same variable twice at one time is an error; every problem of the file is
reported at once. :meth:`System.scenario_player` returns the :class:`harness.engine.manipulators.ScenarioPlayer` that
plays them; :mod:`harness.engine.preflight` checks their variables, kinds and causalities against the FMUs.

Parameter and event values must be finite numbers, Booleans or strings (for String variables); NaN, inf, a
quoted number (``"0.5"``) or a table/array are refused at load, all of them at once.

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

import difflib
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from harness.engine.errors import ConfigError, ConnectionSpecError, StepSizeError, SystemFileError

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


def divisors(n: int) -> list[int]:
    """Every divisor of ``n`` > 0, from its prime factors (trial division: fast for tick counts, which are
    products of small primes times at most one large one)."""
    factors, p, m = {}, 2, n
    while p * p <= m:
        while m % p == 0:
            factors[p] = factors.get(p, 0) + 1
            m //= p
        p += 1 if p == 2 else 2
    if m > 1:
        factors[m] = factors.get(m, 0) + 1
    divs = [1]
    for q, k in factors.items():
        divs = [d * q ** e for d in divs for e in range(k + 1)]
    return sorted(divs)


def divisors_hint(total: int, near: int, count: int = 4) -> str:
    """A few whole-tick step sizes near ``near`` ticks that divide ``total`` ticks, as text in seconds."""
    found = [d for d in divisors(total) if near - near // 2 <= d <= near + near // 2 + 1]
    found.sort(key=lambda d: abs(d - near))
    return ", ".join(f"{d / TICKS_PER_SECOND:.9g} s" for d in found[:count]) or "none nearby"


def suggest(name: str, candidates, what: str = "") -> str:
    """'; did you mean 'x'?' for the closest of ``candidates`` to ``name`` (difflib), or ''."""
    candidates = [str(c) for c in candidates]
    exact = [c for c in candidates if c.lower() == str(name).lower()]
    close = exact or difflib.get_close_matches(str(name), candidates, n=3, cutoff=0.6)
    if not close:
        return ""
    return f"; did you mean {' or '.join(repr(c) for c in close)}{' ' + what if what else ''}?"


def value_problem(value: Any) -> str | None:
    """Why ``value`` cannot be a parameter or event value (before the variable's kind is known), or None.

    Finite numbers, Booleans and strings pass (a string may set a String variable; :mod:`harness.engine.preflight`
    checks the kind). NaN, inf, strings that spell a number ("0.5", "nan") and tables/arrays/dates do not."""
    if isinstance(value, bool) or isinstance(value, int):
        return None
    if isinstance(value, float):
        return None if math.isfinite(value) else f"{value!r} is not a finite number"
    if isinstance(value, str):
        try:
            number = float(value)
        except ValueError:
            return None
        return (f"{value!r} is a string that spells a number; write it without quotes" if math.isfinite(number)
                else f"{value!r} is not a finite number")
    return f"{value!r} ({type(value).__name__}) is not a number, Boolean or string"


def raise_problems(problems: list[tuple[type, str]], where: str = "", what: str = "the system") -> None:
    """Raise one ConfigError listing every (error class, message) of ``problems`` (nothing when empty).

    The class raised is the most specific one every problem shares (e.g. StepSizeError when all are step
    problems, SystemFileError for a mix of file problems, ConfigError otherwise)."""
    if not problems:
        return
    common = problems[0][0]
    for cls, _ in problems[1:]:
        while not issubclass(cls, common):
            common = common.__mro__[1]
    if not issubclass(common, ConfigError):
        common = ConfigError
    messages = [m for _, m in problems]
    if len(messages) == 1:
        raise common(f"{where}{messages[0]}", messages)
    raise common(f"{where}{len(messages)} problems in {what}", messages)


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
class Event:
    """A scenario event: at ``time`` [s] set each "comp.var" of ``set`` to its value."""

    time: float
    set: dict[str, Any] = field(default_factory=dict)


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
    events: list[Event] = field(default_factory=list)   # scenario events, played by scenario_player()

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        names = [c.name for c in self.components]
        raise ConnectionSpecError(f"{self._where()}no component named {name!r}{suggest(name, names)} "
                                  f"(components: {', '.join(names)})")

    def _where(self) -> str:
        return f"{self.source}: " if self.source else ""

    def validate(self) -> None:
        """Check names, options, values, events and that every duration divides evenly; raises one
        SystemFileError / StepSizeError / ConnectionSpecError (or ConfigError) listing every problem."""
        raise_problems(self.problems(), self._where())

    def parameter_problems(self) -> list[tuple[type, str]]:
        """Parameter values that no variable can take (NaN, inf, quoted numbers, tables), one entry each.

        Checked when a TOML file is read (:func:`system_from_dict`) and by :mod:`harness.engine.preflight`; not by
        :meth:`validate`, because an SSP parameter set may hold +-inf (SSV allows it) and is only refused when
        it is about to be run."""
        return [(SystemFileError, f"component {comp.name}: parameter {key} = {why}")
                for comp in self.components for key, value in comp.parameters.items()
                if (why := value_problem(value))]

    def problems(self) -> list[tuple[type, str]]:
        """Every problem :meth:`validate` reports, as (error class, message) pairs (messages without the file)."""
        p: list[tuple[type, str]] = []

        def bad(cls, msg):
            p.append((cls, msg))

        names = [c.name for c in self.components]

        def no_comp(name, where):
            if name not in names:
                bad(ConnectionSpecError, f"{where}no component named {name!r}{suggest(name, names)} "
                                         f"(components: {', '.join(names)})")
                return True
            return False

        if not names:
            bad(SystemFileError, "the system has no components")
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            bad(SystemFileError, f"duplicate component names: {', '.join(sorted(dup))}")
        if self.algorithm not in ALGORITHMS:
            bad(SystemFileError, f"algorithm must be one of {ALGORITHMS}, got {self.algorithm!r}"
                                 f"{suggest(self.algorithm, ALGORITHMS)}")
        if self.coupling not in COUPLINGS:
            bad(SystemFileError, f"coupling must be one of {COUPLINGS}, got {self.coupling!r}")
        if isinstance(self.extrapolation, bool) or self.extrapolation not in (0, 1):
            bad(SystemFileError, f"extrapolation must be 0 or 1, got {self.extrapolation!r}")
        if not isinstance(self.strict, bool):
            bad(SystemFileError, f"strict must be true or false, got {self.strict!r}")
        if self.bounds not in ("ignore", "warn", "error"):
            bad(SystemFileError, f"bounds must be 'ignore', 'warn' or 'error', got {self.bounds!r}")
        if isinstance(self.max_retries, bool) or not isinstance(self.max_retries, int) or self.max_retries < 0:
            bad(SystemFileError, f"max_retries must be a whole number >= 0, got {self.max_retries!r}")
        for c in self.connections:
            no_comp(c.src, f"connection {c}: ")
            no_comp(c.dst, f"connection {c}: ")
            if c.coupling is not None and c.coupling not in COUPLINGS:
                bad(SystemFileError, f"connection {c}: coupling must be one of {COUPLINGS}, got {c.coupling!r}")
            if c.extrapolation is not None and (isinstance(c.extrapolation, bool) or c.extrapolation not in (0, 1)):
                bad(SystemFileError, f"connection {c}: extrapolation must be 0 or 1, got {c.extrapolation!r}")
            for key in ("gain", "offset"):
                v = getattr(c, key)
                if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                    bad(SystemFileError, f"connection {c}: {key} must be a finite number, got {v!r}")
            if c.gain == 0:
                bad(SystemFileError, f"connection {c}: gain = 0 would cut the connection")
            for key in ("negate", "convert_units"):
                v = getattr(c, key)
                if v is not None and not isinstance(v, bool):
                    bad(SystemFileError, f"connection {c}: {key} must be true or false, got {v!r}")
            if c.derivative is not None:
                comp, dot, var = str(c.derivative).partition(".")
                if not dot or not var:
                    bad(ConnectionSpecError, f"connection {c}: derivative must be 'component.variable', "
                                             f"got {c.derivative!r}")
                else:
                    no_comp(comp, f"connection {c}: derivative {c.derivative}: ")
        dst = [(c.dst, c.dst_var) for c in self.connections]
        twice = {f"{a}.{b}" for a, b in dst if dst.count((a, b)) > 1}
        if twice:
            bad(ConnectionSpecError, f"inputs connected more than once: {', '.join(sorted(twice))}")
        if self.order is not None:
            if not isinstance(self.order, (list, tuple)) or sorted(map(str, self.order)) != sorted(names):
                bad(SystemFileError, f"order {self.order} must list every component once: {names}")
        for ref in self.record_variables or []:
            comp, dot, var = str(ref).partition(".")
            if not dot or not var:
                bad(SystemFileError, f"record entry {ref!r} must be 'component.variable' or 'component.*'")
            else:
                no_comp(comp, f"record entry {ref}: ")
        if self.adaptive is not None:
            for ref in self.adaptive.watch:
                comp, dot, var = str(ref).partition(".")
                if not dot or not var:
                    bad(SystemFileError, f"adaptive watch entry {ref!r} must be 'component.variable'")
                else:
                    no_comp(comp, f"adaptive watch entry {ref}: ")

        # durations: every one a finite whole number of ticks, > 0 where it is a step, on the base grid
        def ticks(seconds, what, positive=False):
            try:
                k = to_ticks(seconds, what)
            except StepSizeError as exc:
                bad(StepSizeError, str(exc))
                return None
            if positive and k <= 0:
                bad(StepSizeError, f"{what} must be > 0 s, got {seconds!r}")
                return None
            return k

        base = ticks(self.step, "step", positive=True)
        start, stop = ticks(self.start_time, "start_time"), ticks(self.stop_time, "stop_time")
        total = None
        if start is not None and stop is not None:
            total = stop - start
            if total <= 0:
                bad(StepSizeError, f"stop_time {self.stop_time!r} s must be after start_time {self.start_time!r} s")
                total = None
        if base is not None and total is not None and total % base:
            bad(StepSizeError,
                f"step {self.step!r} s does not divide the simulated time {total / TICKS_PER_SECOND!r} s "
                f"(stop_time - start_time); steps that would: {divisors_hint(total, base)}")
        for c in self.components:
            if c.step is not None:
                k = ticks(c.step, f"component {c.name} step", positive=True)
                if k is None or base is None:
                    continue
                if k % base:
                    bad(StepSizeError,
                        f"component {c.name}: step {c.step!r} s is not a whole multiple of the base step "
                        f"{self.step!r} s; multiples that would: {(k // base or 1) * base / TICKS_PER_SECOND:.9g} s, "
                        f"{(k // base + 1) * base / TICKS_PER_SECOND:.9g} s")
                elif total is not None and total % k:
                    bad(StepSizeError, f"component {c.name}: step {c.step!r} s does not divide the simulated "
                                       f"time {total / TICKS_PER_SECOND!r} s; steps that would: "
                                       f"{divisors_hint(total, k)}")
        if self.record_interval is not None:
            k = ticks(self.record_interval, "record interval", positive=True)
            if k is not None and base is not None and k % base:
                bad(StepSizeError, f"record interval {self.record_interval!r} s is not a whole multiple of the "
                                   f"base step {self.step!r} s")
        if self.adaptive is not None:
            if not self.adaptive.watch:
                bad(SystemFileError, "adaptive stepping needs at least one watched signal")
            ticks(self.adaptive.tolerance, "adaptive tolerance", positive=True)
            ticks(self.adaptive.min_step, "adaptive min_step", positive=True)
        p += self._event_problems(base, start, stop)
        return p

    # ------------------------------------------------------------------ scenario events
    def _event_grid(self, comp: str, base: int | None) -> int | None:
        """The step [ticks] at whose points an event on ``comp`` takes effect (its own step, else the base)."""
        c = next((c for c in self.components if c.name == comp), None)
        if c is not None and c.step is not None:
            try:
                return to_ticks(c.step, "step")
            except StepSizeError:
                return None
        return base

    def _event_problems(self, base, start, stop) -> list[tuple[type, str]]:
        p = []
        names = [c.name for c in self.components]
        connected = {f"{c.dst}.{c.dst_var}" for c in self.connections}
        seen: dict[tuple[int, str], int] = {}
        for i, ev in enumerate(self.events):
            label = f"event {i + 1} (time = {ev.time!r} s)"
            tick = None
            if ev.time is None:
                label = f"event {i + 1}"
                p.append((SystemFileError, f"{label}: needs 'time' [s]"))
            else:
                try:
                    tick = to_ticks(ev.time, f"{label}: time")
                except StepSizeError as exc:
                    p.append((SystemFileError, str(exc)))
            if tick is not None and start is not None and tick < start:
                p.append((SystemFileError, f"{label}: before start_time {self.start_time!r} s"))
                tick = None
            for ref, value in ev.set.items():
                comp, dot, var = str(ref).partition(".")
                if not dot or not comp or not var:
                    p.append((SystemFileError, f"{label}: {ref!r} must be 'component.variable'"))
                    continue
                if comp not in names:
                    p.append((ConnectionSpecError, f"{label}: {ref}: no component named {comp!r}"
                                                   f"{suggest(comp, names)} (components: {', '.join(names)})"))
                why = value_problem(value)
                if why:
                    p.append((SystemFileError, f"{label}: {ref} = {why}"))
                if ref in connected:
                    p.append((ConnectionSpecError, f"{label}: {ref} is a connected input; the connection would "
                                                   f"overwrite the value at the next step (events set unconnected "
                                                   f"inputs and tunable parameters)"))
                if tick is None or stop is None:
                    continue
                grid = self._event_grid(comp, base)
                if grid and start is not None:
                    applies = start + -(-(tick - start) // grid) * grid
                    if applies >= stop:
                        stop_s = f"the stop time {self.stop_time!r} s"
                        when = (f"is after {stop_s}" if tick > stop else f"is at {stop_s}, after the last step"
                                if tick == stop else f"applies at the next communication point, "
                                f"{applies / TICKS_PER_SECOND:.9g} s = {stop_s}, after the last step")
                        p.append((SystemFileError, f"{label}: {ref} = {value!r} {when}; it would never take effect"))
                if (tick, ref) in seen:
                    p.append((SystemFileError, f"{label}: {ref} is also set by event {seen[tick, ref] + 1} at the "
                                               f"same time; which value wins would be arbitrary"))
                seen[tick, ref] = i
        return p

    def scenario_warnings(self) -> list[str]:
        """One line per event that falls between communication points: when it takes effect instead."""
        out = []
        try:
            base, start, stop = self.base_ticks(), self.start_ticks(), self.stop_ticks()
        except StepSizeError:
            return out
        last: dict[tuple[int, str], tuple[int, float]] = {}
        for i, ev in enumerate(self.events):
            try:
                tick = to_ticks(ev.time, "event time")
            except StepSizeError:
                continue
            by_time: dict[int, list[str]] = {}
            for ref, value in ev.set.items():
                comp = str(ref).partition(".")[0]
                grid = self._event_grid(comp, base)
                if not grid or tick < start:
                    continue
                applies = start + -(-(tick - start) // grid) * grid
                if applies >= stop:
                    continue
                if applies != tick:
                    by_time.setdefault(applies, []).append(f"{ref} = {value!r}")
                key = (applies, ref)
                if key in last and last[key][0] != tick:
                    out.append(f"events at {last[key][1]:.9g} s and {tick / TICKS_PER_SECOND:.9g} s both set {ref} "
                               f"at {applies / TICKS_PER_SECOND:.9g} s; the later one ({value!r}) is used")
                last[key] = (tick, tick / TICKS_PER_SECOND)
            for applies, what in by_time.items():
                out.append(f"event at {tick / TICKS_PER_SECOND:.9g} s applies at {applies / TICKS_PER_SECOND:.9g} s, "
                           f"the next communication point ({', '.join(what)})")
        return out

    def scenario_player(self):
        """The :class:`harness.engine.manipulators.ScenarioPlayer` that plays this system's events (maybe none)."""
        from harness.engine.manipulators import ScenarioPlayer

        return ScenarioPlayer([(ev.time, ref, value) for ev in self.events for ref, value in ev.set.items()])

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


def _flatten(table: dict, prefix: str = "") -> dict:
    """{"a": {"b": 1}} -> {"a.b": 1}: TOML reads an unquoted dotted key (``a.b = 1``) as nested tables."""
    out = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


EVENT_KEYS = ("time", "set")


def parse_events(items: Any, problems: list[tuple[type, str]]) -> list[Event]:
    """Events from the ``events`` array of tables; problems (unknown keys, missing entries) are appended."""
    if items is None:
        return []
    if isinstance(items, dict):
        items = [items]
    if not isinstance(items, list):
        problems.append((SystemFileError, f"events must be an array of tables ([[events]]), got {items!r}"))
        return []
    out = []
    for i, item in enumerate(items):
        label = f"event {i + 1}"
        if not isinstance(item, dict):
            problems.append((SystemFileError, f"{label}: must be a table {{ time = ..., set = {{ ... }} }}, "
                                              f"got {item!r}"))
            continue
        if "time" in item:
            label += f" (time = {item['time']!r} s)"
        for key in sorted(set(item) - set(EVENT_KEYS)):
            problems.append((SystemFileError, f"{label}: unknown key {key!r}{suggest(key, EVENT_KEYS)} "
                                              f"(allowed: {', '.join(EVENT_KEYS)})"))
        sets = item.get("set")
        if sets is None:
            problems.append((SystemFileError, f"{label}: needs 'set' = {{ \"comp.var\" = value }}"))
        elif not isinstance(sets, dict):
            problems.append((SystemFileError, f"{label}: set must be a table {{ \"comp.var\" = value }}, "
                                              f"got {sets!r}"))
        elif not sets:
            problems.append((SystemFileError, f"{label}: sets nothing"))
        # an event without time is kept (time None, reported by System.problems) so that numbers stay the file's
        out.append(Event(item.get("time"), _flatten(sets) if isinstance(sets, dict) else {}))
    return out


def system_from_dict(data: dict, source: str | None = None) -> System:
    """Build and validate a System from the parsed TOML structure; one SystemFileError (or subclass) lists
    every problem found."""
    where = f"{source}: " if source else ""
    problems: list[tuple[type, str]] = []

    def check_keys(d: dict, allowed: set, what: str):
        extra = set(d) - allowed
        if extra:
            hints = "".join(suggest(k, allowed, f"for {k!r}") for k in sorted(extra))
            problems.append((SystemFileError, f"unknown keys in {what}: {', '.join(sorted(extra))} "
                                              f"(allowed: {', '.join(sorted(allowed))}){hints}"))

    check_keys(data, {"system", "components", "connections", "record", "events"}, "the file")
    s = data.get("system")
    if not isinstance(s, dict):
        raise SystemFileError(f"{where}missing [system] table")
    check_keys(s, {"name", "step", "stop_time", "start_time", "algorithm", "order", "extrapolation", "coupling",
                   "adaptive", "strict", "bounds", "max_retries"}, "[system]")
    for key in ("step", "stop_time"):
        if key not in s:
            raise_problems(problems + [(SystemFileError, f"[system] needs {key!r}")], where, "the system file")
    comps = []
    for name, cd in (data.get("components") or {}).items():
        if not isinstance(cd, dict) or "fmu" not in cd:
            problems.append((SystemFileError, f"[components.{name}] needs an 'fmu' entry"))
            continue
        check_keys(cd, {"fmu", "parameters", "step", "signals"}, f"[components.{name}]")
        signals = cd.get("signals") or {}
        if not isinstance(signals, dict) or not all(isinstance(v, str) for v in signals.values()):
            problems.append((SystemFileError, f"[components.{name}] signals must be a table of variable names, "
                                              f"got {signals!r}"))
            signals = {}
        params = cd.get("parameters") or {}
        if not isinstance(params, dict):
            problems.append((SystemFileError, f"[components.{name}] parameters must be a table, got {params!r}"))
            params = {}
        comps.append(Component(name, str(cd["fmu"]), _flatten(params), cd.get("step"), dict(signals)))
    conns = []
    for item in data.get("connections") or []:
        try:
            conns.append(parse_connection(item, ""))
        except ConnectionSpecError as exc:
            problems.append((ConnectionSpecError, str(exc)))
    adaptive = None
    if "adaptive" in s:
        a = s["adaptive"]
        if not isinstance(a, dict):
            problems.append((SystemFileError, f"[system.adaptive] must be a table, got {a!r}"))
        else:
            check_keys(a, {"watch", "tolerance", "min_step"}, "[system.adaptive]")
            adaptive = Adaptive(list(a.get("watch") or []), a.get("tolerance", 1e-6), a.get("min_step", 1e-6))
    rec = data.get("record") or {}
    check_keys(rec, {"variables", "interval"}, "[record]")
    events = parse_events(data.get("events"), problems)
    system = System(name=str(s.get("name", Path(source).stem if source else "system")), components=comps,
                    connections=conns, step=s["step"], stop_time=s["stop_time"],
                    start_time=s.get("start_time", 0.0), algorithm=s.get("algorithm", "jacobi"),
                    order=s.get("order"), extrapolation=s.get("extrapolation", 0),
                    coupling=s.get("coupling", "sampled"), adaptive=adaptive,
                    record_variables=rec.get("variables"), record_interval=rec.get("interval"), source=source,
                    strict=s.get("strict", False), bounds=s.get("bounds", "warn"),
                    max_retries=s.get("max_retries", 0), events=events)
    raise_problems(problems + system.parameter_problems() + system.problems(), where, "the system file" if source else "the system")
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
        from harness.engine.ssp import load_ssp

        return load_ssp(path)
    if suffix == ".toml":
        return load_toml(path)
    raise SystemFileError(f"{path}: unknown system file type {suffix!r} (expected .toml, .ssp or .ssd)")


def _toml_key(k: str) -> str:
    """A TOML key: bare where it can be, else quoted (so "comp.var" and "body.m" stay one key)."""
    k = str(k)
    return k if k and all(ch.isascii() and (ch.isalnum() or ch in "_-") for ch in k) else _toml_value(k)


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
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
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
    for ev in system.events:
        lines += ["", "[[events]]", f"time = {_toml_value(ev.time)}", f"set = {_toml_value(ev.set)}"]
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
