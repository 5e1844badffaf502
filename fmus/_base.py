"""Guarded pythonfmu base class shared by the three FMUs (the counterpart of Reference-FMUs' fmi2Functions.c).

What it adds to :class:`pythonfmu.Fmi2Slave`:

* variables declared with unit, description and start value (pythonfmu 0.7 has no ``unit`` attribute; this class
  writes it and the ``UnitDefinitions`` into modelDescription.xml);
* interface checks with messages that name the variable and say what was expected: communication point
  continuity ("Expected currentCommunicationPoint = X but was Y"), step size > 0, steps past stopTime,
  non-finite inputs, parameters set after initialisation, outputs set at all;
* a full FMU state (``canGetAndSetFMUstate``): every registered variable plus the subclass' hidden state
  (integrator, latched sensor, captured hysteresis coefficients, brake times, step accumulators);
* no Python exception ever leaves an FMI entry point;
* fast get/set/input checks: a master asks for the same value references at every step, so the attribute names of
  a list of value references are looked up once (an ``operator.attrgetter`` per list) and the checks run over the
  whole list at C speed; anything the fast path does not take (an unknown reference, a wrong type, a parameter after
  initialisation, a non-finite value) goes the checked way, which sets, refuses and words it exactly as before.

Status mapping of pythonfmu 0.7 (read from ``src/pythonfmu/fmi2.cpp`` and ``PySlaveInstance.cpp``): ``do_step``
returning True gives fmi2OK, False gives **fmi2Discard** (and the shim sets lastSuccessfulTime to the step start
and fmi2Terminated to true), and *any* Python exception in any entry point gives fmi2Fatal and releases the Python
instance (a later fmi2FreeInstance then releases it a second time). A Python slave cannot make the shim return
fmi2Error. So bad use is handled as follows: the message is logged with status fmi2Error (category
``logStatusError``), the offending call has no effect, the error is latched, and the current or next ``do_step``
returns False (fmi2Discard, "cannot continue"). Every later ``do_step`` repeats the message and returns False.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from operator import attrgetter
from typing import Any, Dict, List, Optional
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Causality, Fmi2Initial, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, ScalarVariable

from eecosim.models.params import description, unit

# SI base-unit exponents (kg, m, s) of the units used; units with fractional exponents get no BaseUnit.
_BASE_UNITS = {
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s^2": {"m": 1, "s": -2}, "s": {"s": 1}, "kg": {"kg": 1},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}, "1": {},
    "N/m^1.5": None, "N.s/m^2.5": None,
    # the RobotArm FMU's joint quantities (revolute joints: rad is 1)
    "kg.m2": {"kg": 1, "m": 2}, "N.m": {"kg": 1, "m": 2, "s": -2}, "N.m.s": {"kg": 1, "m": 2, "s": -1},
    "1/m": {"m": -1},
}

# FMI 2.0 XSD order of the elements under fmiModelDescription
_ORDER = ("CoSimulation", "ModelExchange", "UnitDefinitions", "TypeDefinitions", "LogCategories",
          "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure")

# the end-effectors' obstacle-model parameters (eecosim.models.params), after their paper parameters and h_max
OBSTACLE_PARAMETERS = ("obstacle", "k_o", "c_o", "m_o")

_INSTANTIATED, _INITIALIZATION, _STEP, _TERMINATED = ("Instantiated", "Initialization", "Step", "Terminated")
#: the causalities a set call may write, by whether parameters still may be set (Instantiated, Initialization Mode)
_SETTABLE = {True: (Fmi2Causality.input, Fmi2Causality.parameter), False: (Fmi2Causality.input,)}
#: most value-reference lists a slave remembers per kind of access (a master uses a handful; a caller that asks
#: for ever new lists empties the memory instead of growing it)
_FAST_LISTS = 256


def _values_of(names):
    """A function object -> tuple of the attributes ``names`` (one C call: operator.attrgetter)."""
    if len(names) == 1:
        one = attrgetter(names[0])
        return lambda obj: (one(obj),)
    if not names:
        return lambda obj: ()
    return attrgetter(*names)


class Refused(Exception):
    """Raised inside the slave to abandon a call after the refusal was logged and latched."""


class GuardedSlave(Fmi2Slave):
    """Base class of the eecosim FMUs. Subclasses declare variables in ``__init__`` with :meth:`parameter`,
    :meth:`input`, :meth:`output`, and implement :meth:`_initialize`, :meth:`_step`, :meth:`_hidden_state` and
    :meth:`_restore_hidden_state`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: Dict[str, str] = {}
        self._inputs: List[ScalarVariable] = []
        self._mode = _INSTANTIATED
        self._start_time = 0.0
        self._stop_time: Optional[float] = None
        self._t_next = 0.0
        self._error: Optional[str] = None
        self._forget_fast_paths()

    def _forget_fast_paths(self) -> None:
        # (kind, vr, ...) -> tuple getter; (kind, settable parameters, vr, ...) -> attribute names or None (checked
        # way); the Real inputs' tuple getter
        self._fast_get: Dict[tuple, Any] = {}
        self._fast_set: Dict[tuple, Any] = {}
        self._fast_inputs: Any = None

    # ------------------------------------------------------------------ declaration helpers
    def _register(self, cls, name: str, start: Any, unit: Optional[str], description: str, **kw) -> None:
        if hasattr(self, name) and name in {v.name for v in self.vars.values()}:
            raise ValueError(f"variable {name!r} declared twice")
        setattr(self, name, start)
        var = cls(name, description=description, **kw)
        self.register_variable(var)
        self._forget_fast_paths()
        if unit is not None and cls is Real:
            self._units[name] = unit
        return var

    def parameter(self, name: str, start: float, unit: Optional[str], description: str, kind=Real) -> None:
        """A fixed parameter (set before initialisation ends)."""
        self._register(kind, name, start, unit, description, causality=Fmi2Causality.parameter,
                       variability=Fmi2Variability.fixed)

    def paper_parameters(self, names, p) -> None:
        """Fixed parameters named by the paper's symbols, start values from ``p`` (a eecosim.models.params.Params)."""
        for name in names:
            self.parameter(name, float(getattr(p, name)), unit(name), description(name))

    def obstacle_parameters(self, p) -> None:
        """The end-effectors' obstacle model: ``obstacle`` (Integer: 0 the paper's fixed wall, 1 a transient body
        region, 2 a clamped one) and the body region's ``k_o``, ``c_o``, ``m_o`` (eecosim.models.params), starts from
        ``p``."""
        self.parameter("obstacle", int(p.obstacle), None, description("obstacle"), kind=Integer)
        self.paper_parameters(OBSTACLE_PARAMETERS[1:], p)

    def obstacle_outputs(self) -> None:
        """The obstacle surface: ``x_obstacle`` [m] (x_o for the fixed wall and a clamped body region) and
        ``v_obstacle`` [m/s] (0 for them)."""
        self.output("x_obstacle", 0.0, "m", "obstacle surface position (x_o for the fixed wall and a clamped body "
                                            "region; a transient body region moves)")
        self.output("v_obstacle", 0.0, "m/s", "obstacle surface velocity (0 for the fixed wall and a clamped body "
                                              "region)")

    def flange_inputs(self, position_note: str = "") -> None:
        """The end-effectors' inputs x_r [m], v_r [m/s], a_r [m/s^2]: the flange moves as x_r + v_r tau +
        a_r tau^2/2 inside a step (tau = t - t_n)."""
        self.input("x_r", 0.0, "m", "robot flange position" + position_note)
        self.input("v_r", 0.0, "m/s", "robot flange velocity (the flange moves as x_r + v_r tau + a_r tau^2/2 "
                                      "in a step, tau = t - t_n)")
        self.input("a_r", 0.0, "m/s^2", "robot flange acceleration (optional; 0 = the flange moves at constant "
                                        "velocity over a step)")

    def input(self, name: str, start: Any, unit: Optional[str], description: str, kind=Real,
              discrete: bool = False) -> None:
        """An input; Boolean and Integer inputs (and Real ones marked ``discrete``) have discrete variability."""
        variability = Fmi2Variability.discrete if (kind is not Real or discrete) else Fmi2Variability.continuous
        var = self._register(kind, name, start, unit, description, causality=Fmi2Causality.input,
                             variability=variability)
        self._inputs.append(var)

    def output(self, name: str, start: Any, unit: Optional[str], description: str, kind=Real,
               discrete: bool = False) -> None:
        """An output with ``initial="exact"`` (pythonfmu writes no InitialUnknowns)."""
        variability = Fmi2Variability.discrete if (kind is not Real or discrete) else Fmi2Variability.continuous
        self._register(kind, name, start, unit, description, causality=Fmi2Causality.output,
                       variability=variability, initial=Fmi2Initial.exact)

    # ------------------------------------------------------------------ modelDescription
    def to_xml(self, model_options: Dict[str, str] = dict()) -> Element:
        root = super().to_xml(model_options)
        for sv in root.find("ModelVariables"):
            unit = self._units.get(sv.get("name"))
            real = sv.find("Real")
            if unit is not None and real is not None:
                real.set("unit", unit)
        if self._units:
            ud = Element("UnitDefinitions")
            for unit in sorted(set(self._units.values())):
                u = SubElement(ud, "Unit", name=unit)
                base = _BASE_UNITS.get(unit)
                if base:
                    SubElement(u, "BaseUnit", {k: str(v) for k, v in base.items()})
            children = list(root)
            for c in children:
                root.remove(c)
            children.append(ud)
            children.sort(key=lambda e: _ORDER.index(e.tag) if e.tag in _ORDER else len(_ORDER))
            for c in children:
                root.append(c)
        return root

    # ------------------------------------------------------------------ refusals
    def _fail(self, msg: str) -> None:
        """Log ``msg`` with status fmi2Error, latch it, and abandon the current call."""
        self.log(msg, Fmi2Status.error)
        if self._error is None:
            self._error = msg
        raise Refused(msg)

    def _guard(self, what: str, fn, *args):
        try:
            return fn(*args)
        except Refused:
            return None
        except Exception as exc:  # a bug: report it instead of letting pythonfmu turn it into fmi2Fatal
            try:
                self._fail(f"{what}: internal error {type(exc).__name__}: {exc}")
            except Refused:
                return None

    # ------------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time: Optional[float], tolerance: Optional[float]):
        def run():
            if not math.isfinite(start_time):
                self._fail(f"Expected a finite startTime but was {start_time!r}")
            if stop_time is not None and not stop_time >= start_time:
                self._fail(f"Expected stopTime >= startTime = {start_time!r} but was {stop_time!r}")
            self._start_time = float(start_time)
            self._stop_time = None if stop_time is None else float(stop_time)
            self._t_next = self._start_time
        self._guard("setup_experiment", run)

    def enter_initialization_mode(self):
        def run():
            if self._mode != _INSTANTIATED:
                self._fail(f"enter_initialization_mode expected Instantiated Mode but was {self._mode} Mode")
            self._mode = _INITIALIZATION
        self._guard("enter_initialization_mode", run)

    def exit_initialization_mode(self):
        def run():
            if self._mode != _INITIALIZATION:
                self._fail(f"exit_initialization_mode expected Initialization Mode but was {self._mode} Mode")
            self._mode = _STEP
            self._t_next = self._start_time
            self._check_inputs()
            self._initialize(self._start_time)
        self._guard("exit_initialization_mode", run)

    def terminate(self):
        self._mode = _TERMINATED

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self._error is not None:
                self.log(f"cannot step after an earlier error: {self._error}", Fmi2Status.error)
                return False
            if self._mode != _STEP:
                self._fail(f"do_step expected Step Mode (after exit_initialization_mode) but was {self._mode} Mode")
            if not (step_size > 0.0 and math.isfinite(step_size)):
                self._fail(f"Expected communicationStepSize > 0 but was {step_size!r}")
            tol = 1e-9 * max(1.0, abs(self._t_next))
            if not abs(current_time - self._t_next) <= tol:
                self._fail(f"Expected currentCommunicationPoint = {self._t_next!r} but was {current_time!r}")
            if self._stop_time is not None and current_time + step_size > self._stop_time + tol:
                self._fail(f"Expected currentCommunicationPoint + communicationStepSize <= stopTime = "
                           f"{self._stop_time!r} but was {current_time + step_size!r}")
            self._check_inputs()
            self._step(float(current_time), float(step_size))
            self._t_next = current_time + step_size
            return True
        except Refused:
            return False
        except Exception as exc:
            try:
                self._fail(f"do_step at t = {current_time!r} s: internal error {type(exc).__name__}: {exc}")
            except Refused:
                pass
            return False

    def _check_inputs(self) -> None:
        values = self._fast_inputs
        if values is None:   # the attributes the loop below reads
            values = self._fast_inputs = _values_of([v.local_name for v in self._inputs if isinstance(v, Real)])
        if all(map(math.isfinite, values(self))):
            return
        for var in self._inputs:
            if isinstance(var, Real):
                value = getattr(self, var.local_name)
                if not math.isfinite(value):
                    self._fail(f"Variable {var.name} (value reference {var.value_reference}): expected a finite "
                               f"value but was {value!r}")

    # ------------------------------------------------------------------ setters / getters
    def _fast_names(self, vrs, kind, settable=None):
        """Attribute names of the variables ``vrs`` if each is a ``kind`` variable of this slave (with ``settable``
        a tuple of causalities: one of those), else None: the checked way then says what is wrong."""
        names = []
        for vr in vrs:
            var = self.vars.get(vr)
            if var is None or not isinstance(var, kind) or "." in var.name:   # "a.b": pythonfmu's nested owner
                return None
            if settable is not None and var.causality not in settable:
                return None
            names.append(var.local_name)
        return names

    def _set(self, vrs, values, kind, convert, type_name: str) -> None:
        parameters = self._mode in (_INSTANTIATED, _INITIALIZATION)
        key = (kind, parameters, *vrs)
        try:
            names = self._fast_set[key]
        except KeyError:
            if len(self._fast_set) >= _FAST_LISTS:
                self._fast_set.clear()
            names = self._fast_set[key] = self._fast_names(vrs, kind, _SETTABLE[parameters])
        if names is not None and len(values) == len(names):
            try:
                converted = [convert(v) for v in values]
            except Exception:   # noqa: BLE001 - the checked way below reports it where it happens
                converted = None
            if converted is not None and (kind is not Real or all(map(math.isfinite, converted))):
                for name, value in zip(names, converted):
                    setattr(self, name, value)
                return
        self._set_checked(vrs, values, kind, convert, type_name)

    def _set_checked(self, vrs, values, kind, convert, type_name: str) -> None:
        if len(vrs) != len(values):
            self._fail(f"set{type_name}: expected {len(vrs)} values but was {len(values)}")
        for vr, value in zip(vrs, values):
            var = self.vars.get(vr)
            if var is None:
                self._fail(f"set{type_name}: there is no variable with value reference {vr}")
            if not isinstance(var, kind):
                self._fail(f"Variable {var.name} (value reference {vr}) is a {type(var).__name__}, "
                           f"expected a {type_name} variable")
            if var.causality not in (Fmi2Causality.parameter, Fmi2Causality.input):
                self._fail(f"Variable {var.name} (value reference {vr}) is an {var.causality.name} and cannot be set")
            if var.causality == Fmi2Causality.parameter and self._mode not in (_INSTANTIATED, _INITIALIZATION):
                self._fail(f"Variable {var.name} (value reference {vr}) is a fixed parameter and cannot be set after "
                           f"initialisation: expected Instantiated or Initialization Mode but was {self._mode} Mode")
            value = convert(value)
            if kind is Real and not math.isfinite(value):
                self._fail(f"Variable {var.name} (value reference {vr}): expected a finite value but was {value!r}")
            setattr(self, var.local_name, value)

    def set_real(self, vrs, values):
        self._guard("setReal", self._set, vrs, values, Real, float, "Real")

    def set_integer(self, vrs, values):
        self._guard("setInteger", self._set, vrs, values, Integer, int, "Integer")

    def set_boolean(self, vrs, values):
        self._guard("setBoolean", self._set, vrs, values, Boolean, bool, "Boolean")

    def set_string(self, vrs, values):
        self._guard("setString", self._fail, "this FMU has no String variables")

    def _get(self, vrs, kind):
        """The values of ``vrs`` (a tuple) if each is a ``kind`` variable of this slave, else None (which the
        callers' conversion refuses: they then go the checked way)."""
        key = (kind, *vrs)
        try:
            values = self._fast_get[key]
        except KeyError:
            names = self._fast_names(vrs, kind)
            if names is None:
                return None
            if len(self._fast_get) >= _FAST_LISTS:
                self._fast_get.clear()
            values = self._fast_get[key] = _values_of(names)
        return values(self)

    def get_real(self, vrs):
        try:
            return list(map(float, self._get(vrs, Real)))
        except Exception:   # noqa: BLE001 - not a list of Real variables: the checked way says what is wrong
            pass
        r = self._guard("getReal", super().get_real, vrs)
        return r if r is not None else [math.nan] * len(vrs)

    def get_integer(self, vrs):
        try:
            return list(map(int, self._get(vrs, Integer)))
        except Exception:   # noqa: BLE001
            pass
        r = self._guard("getInteger", super().get_integer, vrs)
        return r if r is not None else [0] * len(vrs)

    def get_boolean(self, vrs):
        try:
            return list(map(bool, self._get(vrs, Boolean)))
        except Exception:   # noqa: BLE001
            pass
        r = self._guard("getBoolean", super().get_boolean, vrs)
        return r if r is not None else [False] * len(vrs)

    def get_string(self, vrs):
        r = self._guard("getString", super().get_string, vrs)
        return r if r is not None else [""] * len(vrs)

    # ------------------------------------------------------------------ FMU state
    def _get_fmu_state(self) -> Dict[str, Any]:
        """Everything needed to resume: variable values, life-cycle data and the subclass' hidden state.

        Plain lists of numbers/strings, so pythonfmu's JSON (de)serialisation round-trips it exactly."""
        def run():
            return {
                "variables": [getattr(self, v.local_name) for v in self.vars.values()],
                "base": [self._mode, self._start_time, self._stop_time, self._t_next, self._error],
                "hidden": list(self._hidden_state()),
            }
        state = self._guard("getFMUstate", run)
        return state if state is not None else {}

    def _set_fmu_state(self, state: Dict[str, Any]):
        def run():
            try:
                values, base, hidden = state["variables"], state["base"], state["hidden"]
            except (KeyError, TypeError):
                self._fail("setFMUstate: expected a state from getFMUstate of this FMU but was "
                           f"{type(state).__name__}")
            if len(values) != len(self.vars):
                self._fail(f"setFMUstate: expected {len(self.vars)} variable values but was {len(values)}")
            for v, value in zip(self.vars.values(), values):
                setattr(self, v.local_name, value)
            self._mode, self._start_time, self._stop_time, self._t_next, self._error = base
            self._restore_hidden_state(hidden)
        self._guard("setFMUstate", run)

    # ------------------------------------------------------------------ subclass hooks
    @abstractmethod
    def _initialize(self, start_time: float) -> None:
        """Build the model from the parameter values; call :meth:`_fail` on invalid ones."""

    @abstractmethod
    def _step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` [s] with the current inputs and write the outputs."""

    @abstractmethod
    def _hidden_state(self) -> list:
        """Hidden state as a flat list of numbers (None / bool / str allowed)."""

    @abstractmethod
    def _restore_hidden_state(self, s: list) -> None:
        """Inverse of :meth:`_hidden_state`."""
