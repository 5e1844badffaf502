"""Preflight: check a system against its FMUs before any FMI call is made.

:func:`check_system` takes the system and its slaves (constructed, not initialised: only their variable
lists and modelDescriptions are read) and raises one :class:`eecosim.engine.errors.ConfigError` listing **every**
problem found, or returns warnings. Nothing it refuses ever reaches an FMU: pythonfmu turns a ``TypeError`` in a
setter into ``fmi2Fatal``, which kills every instance of that FMU (docs/faults.md §6).

Problems (each names the component, the variable, its kind/causality/variability and, where the name is
unknown, the closest names the FMU does have -- difflib)

* **Unknown names** in a connection (either end, the averaged output, the derivative), a parameter, a record
  entry, a ``signals`` entry, an adaptive watch entry or an event: ``... has no variable 'forse'; did you mean
  'force'?``
* **Kinds**: a Boolean connected to a number (either way), a String or Binary connected to anything but its own
  type (String to String and Binary to Binary pass values as they are, without transforms); a parameter or
  event value of the wrong kind: a string or Boolean for a number, a non-whole number or a value beyond its type's
  range for an integer (FMI 2.0 Integer: 32 bits; FMI 3.0: Int8 ... UInt64 each its own), beyond the largest
  Float32 for a Float32, anything but true/false (or 0/1) for a Boolean, a non-string for a String, anything but hex
  digits for a Binary; NaN/inf for a number; a value outside the ``min``/``max`` the FMU declares. A use of an
  array variable (FMI 3.0 Dimension: not supported), naming the FMU and the variable. Real <-> Integer
  connections are allowed (with units, gain and offset between numbers): an
  Integer source is passed exactly; a Real into an Integer input is rounded to the nearest integer when it is set
  (``FmuSlave.set``: Python's ``round``, halves to even), and a warning says so.
* **Causality/variability** (FMI 2.0 state machine, Reference-FMUs-style messages): only parameters and inputs
  can be given under ``parameters`` (not outputs, locals, calculated parameters or constants); connections go
  from outputs (or locals/parameters) into inputs -- never into a parameter or an output; events set unconnected
  inputs and *tunable* parameters only: ``variable 'k' (fixed parameter) can only be set in
  Instantiated/Initialization mode``.
* Whatever :meth:`eecosim.engine.system.System.problems` finds (steps, stop time, event times), and the unit checks of
  each connection (:func:`eecosim.engine.connections.transform`), so that one run of the preflight lists everything.

Warnings

* Events between communication points, with the time each takes effect
  (:meth:`~eecosim.engine.system.System.scenario_warnings`: "event at 0.105 s applies at 0.11 s, ...").
* Real -> Integer connections (rounded, see above).
* **Algebraic loops.** The connections and each FMU's direct feedthrough (ModelStructure ``<Outputs>``
  ``dependencies``: which inputs an output depends on within the same step) form a graph over variables; every
  cycle in it whose internal links all feed through is an algebraic loop, reported as the chain of variables,
  ``algebraic loop through direct feedthrough: a.y -> b.u -> b.z -> a.v -> a.y``. The master does **not**
  iterate (no fixed-point solve, no FMU state rollback for it): under Jacobi every input holds the outputs of the
  previous communication point, so each connection of the loop lags one step; under Gauss-Seidel the
  components step in order and the loop is broken at its first component in that order -- the connections
  into it from components later in the order (named in the warning) carry the previous point's value, the rest
  the current one. The loop is thus solved only up to an O(step) lag; a loop gain near or above 1 can make that
  lag unstable (reduce the step, or reorder). Cycles where an FMU declares no dependencies (pythonfmu writes
  none; FMI 2.0 then means "may depend on every input") are reported in one line noting that the dependencies
  are unknown, with the same handling. A declared output without a dependency on the input breaks the cycle
  (no warning). Mocks and other slaves may declare ``dependencies = {output: [inputs]}`` as an attribute.

Use: ``warnings = check_system(system, slaves)`` after the slaves are constructed and before the Execution is
built (the place for it is ``eecosim.engine.run.run_system``, right after ``make_slave``).
"""

from __future__ import annotations

import math
from typing import Any

from eecosim.engine.algorithm import FixedStepAlgorithm
from eecosim.engine.connections import transform
from eecosim.engine.errors import ConfigError, ConnectionSpecError, SystemFileError
from eecosim.engine.slaves.base import KIND_NAMES
from eecosim.engine.system import Connection, Suggester, System, raise_problems, value_problem

INT32 = (-2 ** 31, 2 ** 31 - 1)    # the range of an integer variable that declares no type (mocks)
MAX_LOOPS = 10          # known algebraic loops listed one per line; the rest are counted
MAX_CYCLES = 500        # cycle enumeration stops here (the graphs of real systems are far smaller)


def _what(var) -> str:
    """'fixed parameter', 'output', 'constant', 'calculated parameter', ... for messages."""
    if var.variability == "constant":
        return "constant"
    if var.causality == "parameter":
        return f"{var.variability} parameter" if var.variability in ("fixed", "tunable") else "parameter"
    if var.causality == "calculatedParameter":
        return "calculated parameter"
    return var.causality


def set_problem(var, phase: str) -> str | None:
    """Why ``var`` cannot be set in ``phase`` ("initialization": the ``parameters`` of a component, set between
    instantiation and the end of initialisation; "event": during the run), or None."""
    name = var.name
    if var.variability == "constant":
        return f"variable {name!r} (constant) cannot be set"
    if var.causality == "calculatedParameter":
        return f"variable {name!r} (calculated parameter) is computed by the FMU and cannot be set"
    if var.causality not in ("parameter", "input", "structuralParameter"):
        return f"variable {name!r} ({var.causality}) cannot be set; only inputs and parameters can"
    if phase == "event" and var.causality != "input" and var.variability != "tunable":
        return (f"variable {name!r} ({_what(var)}) can only be set in Instantiated/Initialization mode; during the "
                f"run only inputs and tunable parameters can be set (give it under the component's parameters)")
    return None


def _md_variable(slave, name: str):
    md = getattr(slave, "md", None)
    if md is None:
        return None
    cache = getattr(slave, "_preflight_md_vars", None)
    if cache is None:
        cache = {v.name: v for v in getattr(md, "modelVariables", [])}
        try:
            slave._preflight_md_vars = cache
        except AttributeError:  # pragma: no cover - slots
            pass
    return cache.get(name)


def _bounds(slave, var) -> tuple[float | None, float | None]:
    mv = _md_variable(slave, var.name)
    if mv is None:
        mv = var   # a slave without a modelDescription may still carry min/max on its Variables
    out = []
    for key in ("min", "max"):
        v = getattr(mv, key, None)
        dt = getattr(mv, "declaredType", None)
        if v is None and dt is not None:
            v = getattr(dt, key, None)
        try:
            out.append(None if v is None else int(v) if str(v).strip().lstrip("+-").isdigit() else float(v))
        except (TypeError, ValueError):
            out.append(None)
    return out[0], out[1]


def value_problem_for(slave, var, value: Any) -> str | None:
    """Why ``value`` cannot be given to ``var`` (by kind, finiteness, the range of its FMI type and the FMU's
    declared min/max), or None."""
    kind = var.type_name if hasattr(var, "type_name") else KIND_NAMES.get(var.kind, var.kind)
    tail = f", but {var.name!r} is {kind}"
    if var.kind == "string":
        return None if isinstance(value, str) else f"{value!r} is not a string{tail} (give it in quotes)"
    if var.kind == "binary":
        if isinstance(value, (bytes, bytearray)):
            return None
        try:
            bytes.fromhex(value)
            return None
        except (TypeError, ValueError):
            return f"{value!r} is not hexadecimal bytes{tail} (give it as a string of hex digits, e.g. \"0a1b\")"
    if isinstance(value, str):
        return f"{value!r} is a string{tail}" + ("" if var.kind == "bool" else " (give a number)")
    if isinstance(value, bool):
        return None if var.kind == "bool" else f"{value!r} is a Boolean{tail}"
    if not isinstance(value, (int, float)):
        return f"{value!r} ({type(value).__name__}) is not a value{tail}"
    if not math.isfinite(value):
        return f"{value!r} is not a finite number"
    if var.kind == "bool":
        return None if value in (0, 1) else f"{value!r} is not a Boolean (true/false){tail}"
    rng = getattr(var, "range", None)
    if var.kind == "int":
        if not isinstance(value, int) and float(value) != int(value):
            return f"{value!r} is not a whole number{tail}"
        lo, hi = rng or INT32
        if not lo <= int(value) <= hi:
            if (lo, hi) == INT32 and kind in ("Integer", "Enumeration"):
                return f"{value!r} does not fit the 32 bits of an Integer"
            return f"{value!r} is outside the range of {kind} [{lo}, {hi}] (variable {var.name!r})"
    elif rng is not None and not rng[0] <= value <= rng[1]:
        return f"{value!r} is outside the range of {kind} [{rng[0]:g}, {rng[1]:g}] (variable {var.name!r})"
    items = _enumeration_items(slave, var)
    if items and int(value) not in items:
        listed = ", ".join(f"{v} {n}" for v, n in sorted(items.items()))
        return f"{value!r} is not an item of the Enumeration {var.name!r} ({listed})"
    lo, hi = _bounds(slave, var)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        return (f"{value!r} is outside [{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}]"
                f" declared by the FMU for {var.name!r}")
    return None


def _enumeration_items(slave, var) -> dict[int, str]:
    """{value: name} of the items of an Enumeration variable's declared type ({} for anything else)."""
    if getattr(var, "type", None) != "Enumeration":
        return {}
    mv = _md_variable(slave, var.name)
    out = {}
    for item in getattr(getattr(mv, "declaredType", None), "items", None) or []:
        try:
            out[int(item.value)] = item.name
        except (TypeError, ValueError):
            return {}
    return out


class _Checker:
    def __init__(self, system: System, slaves: dict):
        self.system, self.slaves = system, slaves
        self.problems: list[tuple[type, str]] = []
        self.warnings: list[str] = []
        self._names: dict[tuple, list[str]] = {}        # (component, roles) -> its variables of those causalities
        self._hints: dict[tuple, Suggester] = {}        # ... their suggester (a bounded number of searches)

    def _of(self, comp: str, roles: tuple) -> list[str]:
        """The names of ``comp``'s variables of causalities ``roles`` (all for ()), computed once."""
        key = (comp, roles)
        if key not in self._names:
            variables = self.slaves[comp].variables
            self._names[key] = [n for n, v in variables.items() if v.causality in roles] if roles else list(variables)
        return self._names[key]

    def _suggest(self, comp: str, name: str, roles: tuple, fallback: bool = True) -> str:
        """:func:`suggest` from ``comp``'s variables of ``roles`` first, then (``fallback``) from all; linear in
        the number of unknown names (:class:`eecosim.engine.system.Suggester`)."""
        hint = ""
        for r in ((roles,) if roles else ()) + (((),) if fallback or not roles else ()):
            if (comp, r) not in self._hints:
                self._hints[(comp, r)] = Suggester(self._of(comp, r))
            hint = self._hints[(comp, r)](name)
            if hint:
                break
        return hint

    def bad(self, cls, msg):
        self.problems.append((cls, msg))

    def lookup(self, comp: str, name: str, where: str, cls=SystemFileError, roles=(), port=False):
        """The Variable ``comp.name``, or None after recording an 'unknown variable' problem with a suggestion
        (from the variables of the causalities in ``roles`` first)."""
        slave = self.slaves.get(comp)
        if slave is None:
            return None  # reported once per component
        var = slave.variables.get(name)
        if var is not None:
            return var
        arrays = getattr(slave, "arrays", None) or {}
        if name in arrays:
            typ, shape = arrays[name]
            self.bad(cls, f"{where}component {comp!r} ({slave.source}): variable {name!r} is an array ({typ}"
                          f"{list(shape)}, FMI 3.0 Dimension); arrays are not supported (only scalar variables can "
                          f"be set, connected or recorded)")
            return None
        preferred = self._of(comp, roles) if roles else []
        hint = self._suggest(comp, name, roles)
        listed = ", ".join(preferred[:12]) + (", ..." if len(preferred) > 12 else "")
        if port:   # a connection end: the wording of eecosim.engine.algorithm (a replaced FMU's other names)
            self.bad(cls, f"{where}missing port: component {comp!r} ({slave.source}) has no variable {name!r}{hint}"
                          f"{' ' if hint else '. '}Its {roles[0]}s are: {listed or 'none'}")
            return None
        if not hint and preferred:
            hint = f" ({'/'.join(roles)} variables: {listed})"
        self.bad(cls, f"{where}component {comp!r} ({slave.source}) has no variable {name!r}{hint}")
        return None

    # ------------------------------------------------------------------ the parts
    def components(self):
        for c in self.system.components:
            if c.name not in self.slaves:
                self.bad(ConfigError, f"component {c.name}: no slave given for it")
        for c in self.system.components:
            slave = self.slaves.get(c.name)
            if slave is None:
                continue
            for name, value in c.parameters.items():
                where = f"component {c.name}: parameter {name} = {value!r}: "
                var = self.lookup(c.name, name, where, roles=("parameter", "input"))
                if var is None:
                    continue
                why = set_problem(var, "initialization")
                if why is None and not value_problem(value):  # NaN etc.: parameter_problems() reported it
                    why = value_problem_for(slave, var, value)
                if why:
                    self.bad(SystemFileError, where + why)
            arrays = list(getattr(slave, "arrays", None) or {})
            if arrays and self.system.record_variables is None:
                self.warnings.append(f"{ARRAYS_NOT_RECORDED}: component {c.name} ({slave.source}): "
                                     f"{', '.join(arrays)} (FMI 3.0 Dimension)")
            for contract, name in c.signals.items():
                where = f"component {c.name}: signals entry {contract} = {name!r}: "
                var = self.lookup(c.name, name, where, roles=("output",))
                if var is not None and var.kind not in ("real", "int", "bool"):
                    self.bad(SystemFileError, f"{where}{name!r} is {var.type_name}; signals must be numbers")

    def connections(self):
        sysm = self.system
        for c in sysm.connections:
            if c.src not in self.slaves or c.dst not in self.slaves:
                continue
            where = f"connection {c}: "
            coupling = c.coupling or sysm.coupling
            src_var = (c.average or c.src_var + "_avg") if coupling == "averaged" else c.src_var
            src_slave, dst_slave = self.slaves[c.src], self.slaves[c.dst]
            if coupling == "averaged" and src_var not in src_slave.variables:
                hint = self._suggest(c.src, src_var, ("output",), fallback=False)
                self.bad(ConnectionSpecError,
                         f"{where}averaged coupling needs the step-averaged output {c.src}.{src_var}, which {c.src} "
                         f"({src_slave.source}) does not have{hint}; name it with 'average' or use "
                         f"coupling = 'sampled'")
                sv = None
            else:
                sv = self.lookup(c.src, src_var, where, ConnectionSpecError, roles=("output",), port=True)
            dv = self.lookup(c.dst, c.dst_var, where, ConnectionSpecError, roles=("input",), port=True)
            if sv is not None and sv.causality not in ("output", "local", "parameter"):
                self.bad(ConnectionSpecError, f"{where}{c.src}.{src_var} has causality {sv.causality}, expected an "
                                              f"output (variable {src_var!r} ({_what(sv)}) cannot be a source)")
                sv = None
            if dv is not None and dv.causality != "input":
                if dv.causality in ("parameter", "structuralParameter"):
                    why = (f"variable {c.dst_var!r} ({_what(dv)}) cannot receive a connection; set it under "
                           f"[components.{c.dst}] parameters" + (" or with an event" if dv.variability == "tunable"
                                                                  else ""))
                else:
                    why = f"variable {c.dst_var!r} ({_what(dv)}) cannot receive a value"
                self.bad(ConnectionSpecError, f"{where}{c.dst}.{c.dst_var} has causality {dv.causality}, expected an "
                                              f"input: {why}")
                dv = None
            slope_slave = slope_var = None
            if c.derivative:
                comp, _, var = str(c.derivative).partition(".")
                if comp in self.slaves:
                    slope_var = self.lookup(comp, var, f"{where}derivative {c.derivative}: ", ConnectionSpecError,
                                            roles=("output",))
                    slope_slave = self.slaves[comp]
                    if slope_var is not None and slope_var.kind != "real":
                        self.bad(ConnectionSpecError, f"{where}derivative {c.derivative} is "
                                                      f"{slope_var.type_name}; a slope must be Real (Float64, Float32)")
                        slope_var = None
            if sv is None or dv is None:
                continue
            kinds = (sv.kind, dv.kind)
            names = (f"{c.src}.{src_var} is {sv.type_name}", f"{c.dst}.{c.dst_var} is {dv.type_name}")
            text = [k for k in kinds if k in ("string", "binary")]
            if text and kinds[0] != kinds[1]:
                what = " and ".join(sorted({KIND_NAMES[k] for k in text}))
                self.bad(ConnectionSpecError, f"{where}type mismatch: {names[0]} and {names[1]}; {what} variables "
                                              f"connect only to variables of their own type (no number is made of "
                                              f"text or bytes)")
                continue
            if kinds[0] != kinds[1] and "bool" in kinds:
                self.bad(ConnectionSpecError, f"{where}type mismatch: {names[0]} but {names[1]}; a Boolean connects "
                                              f"only to a Boolean")
                continue
            if kinds == ("real", "int") or (kinds == ("int", "int") and (c.gain is not None or c.offset is not None)):
                self.warnings.append(f"{where}{names[0]} and {names[1]}: the value is rounded to the nearest "
                                     f"integer when it is set (halves to even)")
            try:
                transform(c, src_slave, sv, dst_slave, dv, slope_slave, slope_var)
            except ConnectionSpecError as exc:
                self.bad(ConnectionSpecError, str(exc))

    def records(self):
        sysm = self.system
        refs = [(r, "record entry") for r in (sysm.record_variables or [])]
        refs += [(r, "adaptive watch entry") for r in (sysm.adaptive.watch if sysm.adaptive else [])]
        for ref, what in refs:
            comp, _, var = str(ref).partition(".")
            if comp not in self.slaves or var == "*":
                continue
            v = self.lookup(comp, var, f"{what} {ref}: ", roles=("output",))
            if v is not None and v.kind in ("string", "binary") and what != "record entry":
                self.bad(SystemFileError, f"{what} {ref}: {var!r} is {v.type_name}; only numbers and Booleans can "
                                          f"be watched")

    def events(self):
        for i, ev in enumerate(self.system.events):
            for ref, value in ev.set.items():
                comp, _, name = str(ref).partition(".")
                if comp not in self.slaves:
                    continue
                where = f"event {i + 1} (time = {ev.time!r} s): {ref} = {value!r}: "
                var = self.lookup(comp, name, where, roles=("input", "parameter"))
                if var is None:
                    continue
                why = set_problem(var, "event")
                if why is None and not value_problem(value):  # NaN etc.: System.problems() reported it
                    why = value_problem_for(self.slaves[comp], var, value)
                if why:
                    self.bad(SystemFileError, where + why)

    # ------------------------------------------------------------------ algebraic loops
    def loops(self):
        self.warnings += algebraic_loops(self.system, self.slaves)


def feedthrough(slave) -> dict[str, set[str] | None]:
    """Per output of ``slave``: the inputs it depends on directly (ModelStructure dependencies), or None where
    the FMU does not say. A ``dependencies`` attribute ({output: [inputs]}, complete) takes precedence."""
    inputs = {n for n, v in slave.variables.items() if v.causality == "input"}
    explicit = getattr(slave, "dependencies", None)
    if isinstance(explicit, dict):
        return {o: set(explicit.get(o, ())) & inputs for o in slave.outputs()}
    out: dict[str, set[str] | None] = {o: None for o in slave.outputs()}
    md = getattr(slave, "md", None)
    unknowns = getattr(getattr(md, "modelStructure", None), "outputs", None) or getattr(md, "outputs", None) or []
    for u in unknowns:
        var = getattr(u, "variable", None)
        if var is None or var.name not in out:
            continue
        deps = getattr(u, "dependencies", None)
        out[var.name] = None if deps is None else {d.name for d in deps if d.name in inputs}
    return out


def _simple_cycles(walk: list[str]) -> list[list[str]]:
    """The simple cycles a closed walk of components (last back to first) decomposes into, in walk order."""
    out, stack = [], []
    for n in walk + walk[:1]:
        if n in stack:
            k = stack.index(n)
            cyc = stack[k:]
            out.append(cyc)
            del stack[k + 1:]
        else:
            stack.append(n)
    return out


def _gs_order(system: System, slaves: dict) -> list[str]:
    """The Gauss-Seidel order the master will use (from eecosim.engine.algorithm), else the declared one."""
    if system.order:
        return list(system.order)
    try:
        alg = FixedStepAlgorithm(slaves, system.connections, algorithm="gauss-seidel", coupling=system.coupling,
                                 base_ticks=system.base_ticks())
        names = list(slaves)
        return [names[i] for i in alg.order]
    except Exception:
        return [c.name for c in system.components]


_LOOPS: dict = {}      # algebraic_loops' answers by what they depend on (_loops_key), this process
_LOOPS_MAX = 64


def _loops_key(system: System, slaves: dict):
    """What :func:`algebraic_loops` depends on: the connections and couplings, the algorithm and its order, the
    step, the components and each one's FMU file by content (its declared dependencies); None where a slave is not
    known by content (then the loops are searched again)."""
    fmus = []
    for name, s in slaves.items():
        sha = getattr(s, "sha256", None)
        if not sha or getattr(s, "dependencies", None) is not None:
            return None
        fmus.append((name, type(s).__qualname__, sha))
    return (tuple(fmus), repr(system.connections), tuple(c.name for c in system.components), system.coupling,
            system.algorithm, tuple(system.order or ()), system.base_ticks())


def algebraic_loops(system: System, slaves: dict) -> list[str]:
    """Warnings for the cycles of connections that run through direct feedthrough (see the module docstring);
    searched once per system structure and FMU files in a process (a sweep's runs differ in parameters only)."""
    key = _loops_key(system, slaves)
    if key is not None and key in _LOOPS:
        return list(_LOOPS[key])
    out = _algebraic_loops(system, slaves)
    if key is not None:
        if len(_LOOPS) >= _LOOPS_MAX:
            _LOOPS.clear()
        _LOOPS[key] = list(out)
    return out


def _algebraic_loops(system: System, slaves: dict) -> list[str]:
    # nodes "comp.var"; edges (a, b, kind): kind "conn" (a Connection), "feed" (declared), "unknown" (undeclared)
    edges: dict[str, list[tuple[str, str, Connection | None]]] = {}
    conn_src, conn_dst = {}, {}
    for c in system.connections:
        if c.src not in slaves or c.dst not in slaves:
            continue
        coupling = c.coupling or system.coupling
        src_var = (c.average or c.src_var + "_avg") if coupling == "averaged" else c.src_var
        a, b = f"{c.src}.{src_var}", f"{c.dst}.{c.dst_var}"
        edges.setdefault(a, []).append((b, "conn", c))
        conn_src.setdefault(c.src, set()).add(src_var)
        conn_dst.setdefault(c.dst, set()).add(c.dst_var)
    unknown_comps = set()
    for comp, ins in conn_dst.items():
        outs = conn_src.get(comp, set())
        if not outs:
            continue
        ft = feedthrough(slaves[comp])
        for o in outs:
            deps = ft.get(o, None)
            for i in ins:
                if deps is None:
                    edges.setdefault(f"{comp}.{i}", []).append((f"{comp}.{o}", "unknown", None))
                elif i in deps:
                    edges.setdefault(f"{comp}.{i}", []).append((f"{comp}.{o}", "feed", None))
    nodes = sorted(set(edges) | {b for lst in edges.values() for b, _, _ in lst})
    index = {n: k for k, n in enumerate(nodes)}
    cycles: list[list[tuple[str, str, str, Connection | None]]] = []
    for s in nodes:
        # simple cycles whose smallest node is s (DFS over nodes after s)
        stack = [(s, iter(edges.get(s, ())))]
        path: list[tuple[str, str, str, Connection | None]] = []
        on_path = {s}
        while stack and len(cycles) < MAX_CYCLES:
            node, it = stack[-1]
            step = next(it, None)
            if step is None:
                stack.pop()
                if path:
                    on_path.discard(path.pop()[1])
                continue
            b, kind, conn = step
            if b == s:
                cycles.append(path + [(node, b, kind, conn)])
            elif index[b] > index[s] and b not in on_path:
                path.append((node, b, kind, conn))
                on_path.add(b)
                stack.append((b, iter(edges.get(b, ()))))
    if not cycles:
        return []
    comp_pos = {c.name: k for k, c in enumerate(system.components)}
    order = _gs_order(system, slaves) if system.algorithm == "gauss-seidel" else None
    pos = {n: k for k, n in enumerate(order or [])}

    def comp_of(node):
        return node.partition(".")[0]

    def rotate(cycle):
        # start at the connection source of the component first in the order (or as declared)
        rank = pos if order else comp_pos
        starts = [k for k, (a, _, kind, _) in enumerate(cycle) if kind == "conn"]
        k = min(starts, key=lambda k: (rank.get(comp_of(cycle[k][0]), 1e9), k)) if starts else 0
        return cycle[k:] + cycle[:k]

    def handling(cycle):
        links = [conn for _, _, kind, conn in cycle if kind == "conn"]
        if order is None:
            return ("the master does not iterate: under Jacobi every input holds the outputs of the previous "
                    "communication point, so each connection of the loop lags one step")
        delayed = [str(c) for c in links if pos.get(c.src, 0) >= pos.get(c.dst, 0)]
        first = min({comp_of(a) for a, _, _, _ in cycle}, key=lambda n: pos.get(n, 1e9))
        return (f"the master does not iterate: Gauss-Seidel (order {', '.join(order)}) breaks it at {first}, the "
                f"loop's first component in the order: {', '.join(delayed)} carr{'ies' if len(delayed) == 1 else 'y'} "
                f"the previous communication point's value, the rest the current one")

    known, unknown = [], {}
    for cyc in cycles:
        cyc = rotate(cyc)
        if any(kind == "unknown" for _, _, kind, _ in cyc):
            comps = []
            for a, _, _, _ in cyc:
                if not comps or comps[-1] != comp_of(a):
                    comps.append(comp_of(a))
            if len(comps) > 1 and comps[0] == comps[-1]:
                comps.pop()
            unknown_comps.update(comp_of(a) for a, b, kind, _ in cyc if kind == "unknown")
            rank = pos if order else comp_pos
            for simple in _simple_cycles(comps):   # a walk through a component twice: its simple cycles
                k = min(range(len(simple)), key=lambda k: rank.get(simple[k], 1e9))
                simple = simple[k:] + simple[:k]
                unknown.setdefault(" -> ".join(simple + [simple[0]]), cyc)
        else:
            known.append(cyc)
    out = []
    for cyc in known[:MAX_LOOPS]:
        chain = " -> ".join([a for a, _, _, _ in cyc] + [cyc[0][0]])
        out.append(f"algebraic loop through direct feedthrough: {chain}; {handling(cyc)} (the loop is solved only "
                   f"up to that lag, an O(step) error)")
    if len(known) > MAX_LOOPS:
        out.append(f"... and {len(known) - MAX_LOOPS} more algebraic loops")
    if unknown:
        if order is None:
            how = "Jacobi delays every value of the cycle one step"
        else:
            how = f"Gauss-Seidel (order {', '.join(order)}) breaks each cycle at its first component in the order"
        made_by = {getattr(getattr(slaves.get(c), "md", None), "pythonfmu", None) is not None for c in unknown_comps}
        why = " (pythonfmu writes none)" if made_by == {True} else ""   # said only of FMUs pythonfmu made
        out.append(f"{UNKNOWN_DEPENDENCIES}: {', '.join(sorted(unknown_comps))} "
                   f"declare{'s' if len(unknown_comps) == 1 else ''} no ModelStructure dependencies{why}, so "
                   + (f"the connection cycle {next(iter(unknown))} may be an algebraic loop" if len(unknown) == 1 else
                      f"the connection cycles {'; '.join(unknown)} may be algebraic loops")
                   + f"; the master does not iterate: {how}")
    return out


#: how the one line about undeclared output dependencies begins (run metadata keeps it as a note, not a warning)
UNKNOWN_DEPENDENCIES = "output dependencies unknown"
#: how the line about array variables a default record leaves out begins (a note, too)
ARRAYS_NOT_RECORDED = "array variables not recorded (arrays are not supported)"
#: the beginnings of the preflight lines that are notes (information), not warnings
NOTES = (UNKNOWN_DEPENDENCIES, ARRAYS_NOT_RECORDED)


def check_system(system: System, slaves: dict) -> list[str]:
    """Check ``system`` against ``slaves`` (name -> Slave, constructed, not initialised) before the run.

    Raises one ConfigError (ConnectionSpecError / SystemFileError where every problem is of that kind) listing
    every problem; returns the warnings (events moved to a communication point, Real -> Integer rounding,
    algebraic loops). See the module docstring for what is checked."""
    ch = _Checker(system, slaves)
    ch.problems += system.problems() + system.parameter_problems()
    ch.components()
    ch.connections()
    ch.records()
    ch.events()
    raise_problems(ch.problems, system._where(), "the system (checked against its FMUs)")
    ch.loops()
    return system.scenario_warnings() + ch.warnings
