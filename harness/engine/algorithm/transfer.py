"""Value transfer: the role of :class:`~eecosim.engine.algorithm.FixedStepAlgorithm` that resolves the
connections and moves values -- reads every slave's outputs, checks them and sets the receivers' inputs (held,
extrapolated, step-averaged or through the interface model). It steps nothing: the grid
(:mod:`eecosim.engine.algorithm.grid`) calls it before and after each slave's step.

Coupling options, per connection (defaults from the system):

* ``extrapolation`` 0: the input holds the source's latest output over the step (zero-order hold).
  1: the input follows the line ``y + s (t - t_y)`` through the source's latest output ``y`` (at ``t_y``) with slope
  ``s`` from the connection's ``derivative`` output (e.g. v_r for x_r) or, without one, from the last two outputs
  (only when they are at least the receiver's step apart; otherwise the input is held).
  Every receiver gets the line's value at its step start; one that can interpolate inputs (canInterpolateInputs)
  also gets the slope. (A value at the middle of the step would have the right step average, but it moves with
  the step size: under adaptive splitting, or into an end-effector that moves the flange with v_r itself, that
  offset jumps; the sensitivity study measured -34 % peak contact force from it.)
* ``coupling`` 'interface': 'averaged', plus the two FMUs' interface-model variables (``ifm_*``) wired by name
  when both declare them (:mod:`eecosim.engine.interface`; ``interface`` records what was used or why not), or the
  receiver's model identified by probing it (:mod:`eecosim.engine.identify`).
* ``coupling`` 'averaged': the receiver is fed the source's step-averaged output (``<var>_avg``, or the
  connection's ``average``) instead of its end-of-step sample: the impulse of a force over the source's step,
  divided by the step. With Gauss-Seidel and the source first, momentum passed per step is then exact.

Every output read is checked before it is passed on: NaN or infinite raises NonFiniteValue naming component,
variable and time; a value outside its declared [min, max] is a warning (``bounds = "warn"``, kept in
``warnings``) or ValueOutOfBounds (``"error"``).

State it owns (read by the other roles and by :mod:`eecosim.engine.kernel`): ``links`` (per receiver),
``out_names``/``in_names`` and their accessors ``out_acc``/``in_acc``, the latest outputs ``out`` read at tick
``out_t`` and the ones before (``prev``, ``prev_t``), ``out_bounds``, ``num_pos``, ``avg_pos``, ``interp``,
``identifiers``.
"""

from __future__ import annotations

import math
from typing import Sequence

from eecosim.engine import identify, interface
from eecosim.engine.connections import Link, is_text, transform
from eecosim.engine.errors import ConnectionSpecError, NonFiniteValue, SystemFileError, ValueOutOfBounds
from eecosim.engine.fallbacks import Fallback
from eecosim.engine.slaves import Slave
from eecosim.engine.system import Connection
from eecosim.engine.time import TICKS_PER_SECOND, seconds

_S = 1.0 / TICKS_PER_SECOND


class ValueTransfer:
    """Connections resolved by name, and the values moved along them (see the module docstring). Expects of the
    class it is mixed into: ``names``, ``slaves``, ``connections``, ``interface``, ``default_extrapolation``,
    ``default_coupling``, ``step_ticks``, ``base_ticks``, ``seconds`` and ``_index``."""

    def _init_transfer(self, bounds: str) -> None:
        self.bounds_policy = bounds
        self.warnings: list[tuple[float, str]] = []   # (t [s], message) of the master's own warnings
        self.n_warnings = 0
        self._bounds_warned: set = set()

    def _port(self, i: int, var: str, conn: Connection, role: str):
        """Variable ``var`` of slave ``i``, or a ConnectionSpecError naming the connection, component, variable,
        FMU file and the variables of that causality the FMU does have."""
        slave = self.slaves[i]
        try:
            return slave.variable(var)
        except ConnectionSpecError as exc:
            have = [n for n, v in slave.variables.items() if v.causality == role]
            raise ConnectionSpecError(
                f"connection {conn}: missing port: {exc}. Its {role}s are: {', '.join(have) or 'none'}. Map the "
                f"connection to the replacement's own variable name in the system file") from None

    def _out_pos(self, i: int, var: str) -> int:
        """The position of ``var`` among the outputs read from slave ``i`` (added to them if new)."""
        if var not in self.out_names[i]:
            self.out_names[i].append(var)
        return self.out_names[i].index(var)

    def _resolve_links(self) -> None:
        """Every connection's variables by name (``links``, ``out_names``, ``in_names``); ConnectionSpecError
        for missing or misused ones."""
        n = len(self.slaves)
        self.out_names: list[list[str]] = [[] for _ in range(n)]
        self.in_names: list[list[str]] = [[] for _ in range(n)]
        self.links: list[list[Link]] = [[] for _ in range(n)]
        for c in self.connections:
            si, di = self._index(c.src, c), self._index(c.dst, c)
            coupling = c.coupling or self.default_coupling
            src_var = c.src_var
            if coupling == "averaged":
                src_var = c.average or c.src_var + "_avg"
                if src_var not in self.slaves[si].variables:
                    raise ConnectionSpecError(
                        f"connection {c}: averaged coupling needs the step-averaged output {c.src}.{src_var}, "
                        f"which {c.src} ({self.slaves[si].source}) does not have; name it with 'average' or use "
                        f"coupling = 'sampled'")
            sv = self._port(si, src_var, c, "output")
            if sv.causality not in ("output", "local") and not (sv.causality == "parameter"):
                raise ConnectionSpecError(f"connection {c}: {c.src}.{src_var} has causality {sv.causality}, "
                                          f"expected an output")
            dv = self._port(di, c.dst_var, c, "input")
            if dv.causality != "input":
                raise ConnectionSpecError(f"connection {c}: {c.dst}.{c.dst_var} has causality {dv.causality}, "
                                          f"expected an input")
            order = c.extrapolation if c.extrapolation is not None else self.default_extrapolation
            if coupling == "averaged" or is_text(sv):
                order = 0  # the average over the last step is the estimate for the next one; text is held
            slope_src = slope_pos = slope_v = None
            if order == 1 and c.derivative:
                comp, _, var = c.derivative.partition(".")
                slope_src = self._index(comp, c)
                slope_v = self._port(slope_src, var, c, "output")
                slope_pos = self._out_pos(slope_src, var)
            a, b, slope_a, lnot = transform(c, self.slaves[si], sv, self.slaves[di], dv,
                                            None if slope_src is None else self.slaves[slope_src], slope_v)
            if c.dst_var in self.in_names[di]:
                raise ConnectionSpecError(f"connection {c}: input {c.dst}.{c.dst_var} is connected twice")
            self.in_names[di].append(c.dst_var)
            self.links[di].append(Link(c, src=si, src_pos=self._out_pos(si, src_var), dst=di,
                                        dst_pos=len(self.in_names[di]) - 1, order=order, slope_src=slope_src,
                                        slope_pos=slope_pos, a=a, b=b, slope_a=slope_a, logical_not=lnot,
                                        text=is_text(sv)))

    def _setup_values(self) -> None:
        """After :meth:`_resolve_links` (and every output the other roles read is added): the accessors, the
        checks of the outputs read, the positions of the averaged outputs, the identifiers."""
        n = len(self.slaves)
        self.out_acc = [s.accessor(self.out_names[i]) for i, s in enumerate(self.slaves)]
        # per slave, the positions of the numbers among the outputs read when some are text (None: all numbers)
        self.num_pos = []
        for i, s in enumerate(self.slaves):
            text = [is_text(s.variables[v]) for v in self.out_names[i]]
            self.num_pos.append([p for p, t in enumerate(text) if not t] if any(text) else None)
        # positions of the step-averaged outputs (averaged links), combined over a step finished in place
        self.avg_pos = [sorted({l.src_pos for links in self.links for l in links
                                if l.src == i and (l.conn.coupling or self.default_coupling) == "averaged"})
                        for i in range(n)]
        self._avg_override: dict[int, dict[int, float]] = {}
        self.out_bounds = []
        for i, s in enumerate(self.slaves):
            b = []
            for pos, var in enumerate(self.out_names[i]):
                v = s.variables[var]
                lo = v.min if v.min is not None else -math.inf
                hi = v.max if v.max is not None else math.inf
                if (lo > -math.inf or hi < math.inf) and v.kind in ("real", "int"):
                    b.append((pos, lo, hi, var))
            self.out_bounds.append(b if bounds_active(self.bounds_policy) else [])
        self.in_acc = [s.accessor(self.in_names[i]) for i, s in enumerate(self.slaves)]
        self._setup_identifiers()
        self.interp = [s.can_interpolate_inputs and any(l.order == 1 for l in self.links[i])
                       for i, s in enumerate(self.slaves)]

    def _setup_identifiers(self) -> None:
        """The receivers whose interface model the master identifies by probing (eecosim.engine.identify):
        source index -> Identifier, with the connections' transforms between the two (:class:`identify.Maps`)."""
        self.identifiers: dict[int, identify.Identifier] = {}
        self._ident_force: dict[int, int] = {}   # source index -> position of its force output among those read
        for rec in self.interface:
            spec = rec.get("identified")
            if not spec:
                continue
            si, ri = self._index(spec["source"]), self._index(spec["receiver"])
            force = next(l for l in self.links[ri] if l.src == si and self.in_names[ri][l.dst_pos] == spec["force"])
            maps = identify.Maps(force=(force.a, force.b),
                                 position=self._identify_map(si, ri, spec["position"], "ifm_x_c"),
                                 velocity=self._identify_map(si, ri, spec["velocity"], "ifm_v_c"))
            rec["maps"] = maps.as_dict()
            self._ident_force[si] = force.src_pos
            self.identifiers[si] = identify.Identifier(self.slaves[ri], self.slaves[si], spec["force"],
                                                       spec["position"], spec["velocity"], record=rec, maps=maps,
                                                       where=f"connection {rec['connection']}")

    def _identify_map(self, si: int, ri: int, var: str, model_input: str) -> tuple[float, float]:
        """(a, b) taking receiver ``ri``'s output ``var`` to what source ``si`` gets of it: the transform of the
        connection that moves it there, else the conversion from its declared unit to that of the source's
        ``model_input`` (none where either declares no unit)."""
        for link in self.links[si]:
            if link.src == ri and self.out_names[ri][link.src_pos] == var and not link.text:
                return link.a, link.b
        conn = Connection(self.names[ri], var, self.names[si], model_input)
        a, b, _, _ = transform(conn, self.slaves[ri], self.slaves[ri].variable(var), self.slaves[si],
                               self.slaves[si].variable(model_input))
        return a, b

    def _transfer_fallbacks(self, slaves: dict[str, Slave], asked: Sequence[Connection]) -> list[Fallback]:
        """The couplings asked for in ``asked`` that are not used (interface, extrapolation, derivative,
        average), known before any FMU is initialised."""
        out: list[Fallback] = []
        ticks = dict(zip(self.names, self.step_ticks))
        for rec in self.interface:
            conn = next(c for c in asked if str(c) == rec["connection"] and c.coupling == interface.INTERFACE)
            step = max(ticks.get(conn.src, self.base_ticks), ticks.get(conn.dst, self.base_ticks)) * _S
            if not rec["used"]:
                what = "coupling = 'interface'" + (f" with identify = {conn.identify!r}" if conn.identify else "")
                out.append(Fallback(f"connection {rec['connection']}", what,
                                    f"coupling = {rec['falls_back_to']!r}", rec["reason"],
                                    coupling=rec["falls_back_to"], step=step))
            elif rec.get("identify_unused"):
                out.append(Fallback(f"connection {rec['connection']}", "identify", "the FMUs' own interface model",
                                    rec["identify_unused"], cost="none expected (the declared model is the exact one)"))
        for c in self.connections:
            coupling = c.coupling or self.default_coupling
            src = slaves.get(c.src)
            var = src.variables.get(c.src_var) if src is not None else None
            text = var is not None and is_text(var)
            order = c.extrapolation if c.extrapolation is not None else self.default_extrapolation
            if c.extrapolation == 1 and (coupling == "averaged" or text):
                why = ("an averaged input is the source's average over its last step, held over the next"
                       if coupling == "averaged" else f"{c.src}.{c.src_var} is {var.type_name}: text is held")
                out.append(Fallback(f"connection {c}", "extrapolation = 1", "extrapolation = 0", why))
            elif c.derivative and (order != 1 or coupling == "averaged" or text):
                out.append(Fallback(f"connection {c}", f"derivative = {c.derivative!r}", "no slope",
                                    "the derivative gives the slope of order-1 extrapolation, which this connection "
                                    "does not use (extrapolation = 0, averaged or text)"))
            if c.average and coupling != "averaged":
                out.append(Fallback(f"connection {c}", f"average = {c.average!r}", f"the sampled {c.src_var}",
                                    f"the coupling is {coupling!r}, not 'averaged'"))
        return out

    def initialize(self, start_ticks: int) -> None:
        """Read the initial outputs (after every slave's initialisation) and pass them to the inputs."""
        self.t0 = start_ticks
        n = len(self.slaves)
        self.out = [self._checked(i, self.slaves[i].get(self.out_acc[i]), start_ticks) for i in range(n)]
        self.out_t = [start_ticks] * n
        self.prev = [None] * n
        self.prev_t = [None] * n
        for i in range(n):
            if self.links[i]:
                vals, _ = self._inputs(i, start_ticks, 0)
                self.slaves[i].set(self.in_acc[i], vals)

    # ------------------------------------------------------------------ moving values
    def _inputs(self, i: int, t: int, h: int) -> tuple[list[float], list[float] | None]:
        """Input values (and slopes where the receiver interpolates) of slave ``i`` for its step [t, t + h]."""
        vals = [0.0] * len(self.in_names[i])
        slopes = [0.0] * len(vals) if self.interp[i] else None
        for link in self.links[i]:
            src = link.src
            y = self.out[src][link.src_pos]
            if link.order == 0:
                if link.logical_not:
                    vals[link.dst_pos] = 0.0 if y > 0.5 else 1.0
                elif link.text:
                    vals[link.dst_pos] = y
                else:
                    vals[link.dst_pos] = link.a * y + link.b
                continue
            if link.slope_src is not None:
                s = link.slope_a * self.out[link.slope_src][link.slope_pos]
            elif self.prev[src] is not None and self.out_t[src] - self.prev_t[src] >= max(h, 1):
                s = link.a * (y - self.prev[src][link.src_pos]) / ((self.out_t[src] - self.prev_t[src]) * _S)
            else:
                # no slope from samples closer together than the step it would extrapolate over: after an
                # adaptive split they are microseconds apart and a jump (a contact) would be amplified
                s = 0.0
            y = link.a * y + link.b
            vals[link.dst_pos] = y + s * (t - self.out_t[src]) * _S
            if slopes is not None:
                slopes[link.dst_pos] = s
        return vals, slopes

    def _set_inputs(self, i, t, h):
        if not self.in_names[i]:
            return
        vals, slopes = self._inputs(i, t, h)
        self.slaves[i].set(self.in_acc[i], vals)
        if slopes is not None:
            self.slaves[i].set_input_derivatives(self.in_acc[i], slopes)

    def _identify(self, i: int, t: int, end: int) -> None:
        """Before slave ``i`` steps over [t, end] (ticks): probe the receiver whose model it gets, if any."""
        if self.identifiers and i in self.identifiers:
            ts = self.seconds(t)
            ident = self.identifiers[i]
            ident.before_step(ts, self.seconds(end) - ts)
            if ident.fallbacks:
                self._late_fallbacks(ts, ident.fallbacks)

    def _late_fallbacks(self, t: float, found: list) -> None:
        """Fallbacks known only once the run is under way (an identified model outside its fit tolerance): kept
        in :attr:`late_fallbacks` and as the master's warnings, told to :attr:`on_fallback` (the caller prints
        them), refused under :attr:`strict` (FallbackRefused)."""
        from eecosim.engine.fallbacks import refuse

        new, found[:] = list(found), []
        self.late_fallbacks += new
        for f in new:
            self.n_warnings += 1
            self.warnings.append((t, f.message()))
            if self.on_fallback is not None and not self.strict:
                self.on_fallback(f)
        if self.strict:
            refuse(new)

    def _read(self, i, t_end):
        self.prev[i], self.prev_t[i] = self.out[i], self.out_t[i]
        vals = self.slaves[i].get(self.out_acc[i])
        if self._avg_override and i in self._avg_override:
            for pos, v in self._avg_override.pop(i).items():
                vals[pos] = v
        self.out[i] = self._checked(i, vals, t_end)
        self.out_t[i] = t_end
        if self.identifiers and i in self.identifiers:   # the force the receiver gets over the step just taken
            self.identifiers[i].after_step(self.seconds(t_end), self.out[i][self._ident_force[i]])

    def _checked(self, i: int, vals: list[float], tick: int) -> list[float]:
        """``vals`` read from slave ``i`` at ``tick``, after the NaN/inf and declared-bounds checks."""
        num = self.num_pos[i]
        x = (sum(vals) if num is None else sum(vals[p] for p in num)) if vals else 0.0
        if x - x != 0.0:  # some value is NaN or infinite (or the sum overflowed: check one by one)
            for var, v in zip(self.out_names[i], vals):
                if not isinstance(v, (str, bytes)) and not math.isfinite(v):
                    s = self.slaves[i]
                    raise NonFiniteValue(f"{s.name}.{var} = {v!r} at t = {seconds(tick):.9g} s (component {s.name!r}, "
                                         f"FMU {s.source}); the value was not passed on", component=s.name,
                                         variable=var, time=seconds(tick), fmu=s.source, value=v)
        for pos, lo, hi, var in self.out_bounds[i]:
            v = vals[pos]
            if v < lo or v > hi:
                self._out_of_bounds(i, var, v, lo, hi, tick)
        return vals

    def _out_of_bounds(self, i, var, v, lo, hi, tick):
        s = self.slaves[i]
        msg = (f"{s.name}.{var} = {v!r} at t = {seconds(tick):.9g} s is outside its declared range [{lo!r}, {hi!r}] "
               f"(FMU {s.source})")
        if self.bounds_policy == "error":
            raise ValueOutOfBounds(msg)
        self.n_warnings += 1
        if (i, var) not in self._bounds_warned:
            self._bounds_warned.add((i, var))
            self.warnings.append((seconds(tick), msg))

    def _values(self) -> tuple:
        """A copy of the values the master moves (``out``, ``out_t``, ``prev``, ``prev_t``) and what the
        identifiers carry from step to step, for :meth:`_restore_values` after a rollback."""
        return (list(self.out), list(self.out_t), list(self.prev), list(self.prev_t),
                {i: ident.carried() for i, ident in self.identifiers.items()})

    def _restore_values(self, values: tuple) -> None:
        self.out, self.out_t, self.prev, self.prev_t = (list(x) for x in values[:4])
        for i, saved in values[4].items():
            self.identifiers[i].restore_carried(saved)

    # ------------------------------------------------------------------ observable
    def value(self, comp: str, var: str) -> float | None:
        """The latest value of ``comp.var`` as the master moved it (None when the master does not read it)."""
        i = self._index(comp)
        if var in self.out_names[i]:
            return self.out[i][self.out_names[i].index(var)]
        return None


def bounds_active(policy: str) -> bool:
    """Whether declared-bounds checks run for ``policy`` ('ignore' | 'warn' | 'error')."""
    if policy not in ("ignore", "warn", "error"):
        raise SystemFileError(f"bounds must be 'ignore', 'warn' or 'error', got {policy!r}")
    return policy != "ignore"
