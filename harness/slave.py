"""The things a master steps: the :class:`Slave` protocol, FMUs through fmpy (:class:`FmuSlave`), test mocks.

Contract (libcosim's slave, in Python). Calls come in this order::

    initialize(start_time, stop_time, parameters)     once
    accessor(names) -> Accessor                      any time after initialize; resolve names once, reuse
    get(acc) / set(acc, values)                      values are floats (Booleans 0.0/1.0, Integers whole)
    set_input_derivatives(acc, slopes)               only where ``can_interpolate_inputs``
    do_step(t, h) -> bool                            True: step complete; False: discarded (FMI Discard)
    save_state() / restore_state(s) / free_state(s)  only where ``can_save_state``
    terminate(); free()                              once, in a finally block

Failures raise :class:`harness.errors.FmuCallError` subclasses naming FMU file, instance, FMI function,
variable, time and step, with the FMU's last log lines. After Fatal nothing more is called on that FMU.
"""

from __future__ import annotations

import collections
import copy
import ctypes
import math
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .errors import (ConnectionSpecError, FmuCallError, FmuFatalError, FmuLoadError, FmuStepError, StateError,
                     UnsupportedFmu)

LOG_LINES = 50          # log ring buffer per instance
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


@dataclass(frozen=True)
class Variable:
    """One variable of a slave: name, value reference, kind ('real' | 'int' | 'bool' | 'string'), causality."""

    name: str
    vr: int
    kind: str
    causality: str
    variability: str = "continuous"
    unit: str | None = None
    start: Any = None
    description: str = ""


class Accessor:
    """Variables resolved once for batched get/set: per kind, value references and their positions."""

    __slots__ = ("names", "groups", "n")

    def __init__(self, names: list[str], groups: list[tuple[str, Any, Any, list[int]]]):
        self.names, self.groups, self.n = names, groups, len(names)


class Slave:
    """Base class of everything a master steps (see the module docstring for the call contract)."""

    name: str = ""
    source: str = ""                 # FMU file, for messages
    variables: dict[str, Variable]
    can_save_state: bool = False
    can_interpolate_inputs: bool = False
    log: collections.deque

    def variable(self, name: str) -> Variable:
        try:
            return self.variables[name]
        except KeyError:
            close = [v for v in self.variables if v.lower() == name.lower() or name in v][:5]
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ConnectionSpecError(f"component {self.name!r} ({self.source}) has no variable {name!r}{hint}") \
                from None

    def outputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "output"]

    def inputs(self) -> list[str]:
        return [n for n, v in self.variables.items() if v.causality == "input"]

    # the rest is implemented by subclasses
    def initialize(self, start_time: float, stop_time: float | None, parameters: dict[str, Any]) -> None:
        raise NotImplementedError

    def accessor(self, names: list[str]) -> Accessor:
        raise NotImplementedError

    def get(self, acc: Accessor) -> list[float]:
        raise NotImplementedError

    def set(self, acc: Accessor, values: list[float]) -> None:
        raise NotImplementedError

    def set_input_derivatives(self, acc: Accessor, slopes: list[float]) -> None:
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> bool:
        raise NotImplementedError

    def save_state(self) -> Any:
        raise StateError(f"component {self.name!r} ({self.source}) cannot get/set its state "
                         f"(canGetAndSetFMUstate is false)")

    def restore_state(self, state: Any) -> None:
        raise StateError(f"component {self.name!r} ({self.source}) cannot get/set its state")

    def free_state(self, state: Any) -> None:
        pass

    def terminate(self) -> None:
        pass

    def free(self) -> None:
        pass

    def log_tail(self, n: int = 5) -> list[str]:
        return list(self.log)[-n:]


# ------------------------------------------------------------------------------------------------ mock slaves
class MockSlave(Slave):
    """A slave defined by a Python function, for testing the master without FMUs.

    ``step(t, h, u, s) -> dict`` advances the state dict ``s`` (mutable, saved/restored by deep copy) over
    [t, t + h] with inputs ``u`` (dict of floats; with ``can_interpolate_inputs`` also ``u["d:" + name]`` slopes
    [unit/s]) and returns the outputs at t + h. ``outputs`` gives the initial output values; ``inputs`` the
    inputs' start values. ``init(s, params) -> dict`` may compute initial outputs from parameters.
    """

    def __init__(self, name: str, inputs: dict[str, float], outputs: dict[str, float],
                 step: Callable[[float, float, dict, dict], dict], state: dict | None = None, *,
                 parameters: dict[str, float] | None = None, init: Callable | None = None,
                 can_save_state: bool = True, can_interpolate_inputs: bool = False, kinds: dict | None = None):
        self.name, self.source = name, f"<mock {name}>"
        kinds = kinds or {}
        self.variables = {}
        for i, (n, v) in enumerate([*inputs.items(), *outputs.items(), *(parameters or {}).items()]):
            caus = "input" if n in inputs else "output" if n in outputs else "parameter"
            self.variables[n] = Variable(n, i, kinds.get(n, "real"), caus, start=v)
        self.values = {**inputs, **outputs, **(parameters or {})}
        self.slopes: dict[str, float] = {}
        self.state = dict(state or {})
        self._step, self._init = step, init
        self.can_save_state, self.can_interpolate_inputs = can_save_state, can_interpolate_inputs
        self.log = collections.deque(maxlen=LOG_LINES)
        self.calls: list[tuple] = []    # (what, t, h) history for tests
        self.t = None

    def initialize(self, start_time, stop_time, parameters):
        for k, v in parameters.items():
            self.variable(k)
            self.values[k] = v
        if self._init:
            self.values.update(self._init(self.state, {k: self.values[k] for k, v in self.variables.items()
                                                       if v.causality == "parameter"}))
        self.t = start_time
        self.calls.append(("initialize", start_time, None))

    def accessor(self, names):
        for n in names:
            self.variable(n)
        return Accessor(list(names), [])

    def get(self, acc):
        return [float(self.values[n]) for n in acc.names]

    def set(self, acc, values):
        for n, v in zip(acc.names, values):
            self.values[n] = v

    def set_input_derivatives(self, acc, slopes):
        for n, v in zip(acc.names, slopes):
            self.slopes[n] = v

    def do_step(self, t, h):
        if self.t is not None and not math.isclose(t, self.t, rel_tol=0, abs_tol=1e-12):
            raise FmuStepError(f"expected currentCommunicationPoint = {self.t!r} but was {t!r}",
                               instance=self.name, function="doStep", time=t, step=h)
        self.calls.append(("do_step", t, h))
        u = {n: self.values[n] for n, v in self.variables.items() if v.causality == "input"}
        if self.can_interpolate_inputs:
            u.update({"d:" + n: s for n, s in self.slopes.items()})
        out = self._step(t, h, u, self.state)
        if out is False:
            return False
        self.values.update(out)
        self.t = t + h
        return True

    def save_state(self):
        if not self.can_save_state:
            return super().save_state()
        self.calls.append(("save_state", self.t, None))
        return copy.deepcopy((self.state, self.values, self.slopes, self.t))

    def restore_state(self, state):
        if not self.can_save_state:
            return super().restore_state(state)
        self.calls.append(("restore_state", state[3], None))
        self.state, self.values, self.slopes, self.t = copy.deepcopy(state)


# ------------------------------------------------------------------------------------------------ FMU slaves
_KIND2 = {"Real": "real", "Integer": "int", "Enumeration": "int", "Boolean": "bool", "String": "string"}
_KIND3 = {"Float64": "real", "Float32": "real", "Int32": "int", "Int64": "int", "Int16": "int", "Int8": "int",
          "UInt32": "int", "UInt64": "int", "UInt16": "int", "UInt8": "int", "Enumeration": "int",
          "Boolean": "bool", "String": "string"}


class FmuSlave(Slave):
    """An FMI 2.0 or 3.0 co-simulation FMU loaded with fmpy, one instance.

    ``path``: the .fmu file (or an extracted folder); ``name``: the instance name. Every FMI call goes through
    :meth:`_call`, which maps statuses: OK/Warning pass, Discard from doStep returns False, Error raises
    FmuCallError, Fatal raises FmuFatalError and blocks every later call.
    """

    def __init__(self, path: str | Path, name: str, *, model_description=None, extract_dir: str | None = None):
        from .loader import check_binary, extract_fmu, load_error, read_description

        self.name, self.source = name, str(path)
        self.log = collections.deque(maxlen=LOG_LINES)
        self._fatal = False
        self._instantiated = False
        self._t = None
        self._owned_dir = None
        md = model_description or read_description(path)
        self.md = md
        if md.fmiVersion not in ("2.0",) and not str(md.fmiVersion).startswith("3."):
            raise UnsupportedFmu(f"{path}: FMI version {md.fmiVersion!r} is not supported "
                                 f"(FMI 2.0 and 3.0 co-simulation FMUs are)")
        self.fmi3 = str(md.fmiVersion).startswith("3.")
        cs = self._interface(md, path)
        kinds = _KIND3 if self.fmi3 else _KIND2
        self.variables = {}
        for v in md.modelVariables:
            kind = kinds.get(v.type)
            if kind is None:
                continue
            self.variables[v.name] = Variable(v.name, v.valueReference, kind, v.causality, v.variability,
                                              getattr(v, "unit", None) or (v.declaredType.unit if getattr(
                                                  v, "declaredType", None) is not None and hasattr(
                                                  v.declaredType, "unit") else None),
                                              v.start, v.description or "")
        from .units import UnitError, definitions_from_model_description

        try:
            self.unit_definitions = definitions_from_model_description(md)
        except (UnitError, TypeError, ValueError) as exc:
            raise FmuLoadError(f"{path}: cannot read its UnitDefinitions: {exc}") from None
        self.can_save_state = bool(getattr(cs, "canGetAndSetFMUstate", False) or
                                   getattr(cs, "canGetAndSetFMUState", False))
        self.can_interpolate_inputs = bool(getattr(cs, "canInterpolateInputs", False)) and not self.fmi3
        if Path(path).is_dir():
            self.unzipdir = str(path)
        else:
            self.unzipdir = extract_fmu(path, extract_dir)
            self._owned_dir = self.unzipdir
        try:
            check_binary(path, self.unzipdir, cs.modelIdentifier, self.fmi3)
            self._open(md, cs, name)
        except FmuLoadError:
            self._cleanup_dir()
            raise
        except Exception as exc:
            self._cleanup_dir()
            raise load_error(path, name, exc, self.unzipdir) from None

    def _interface(self, md, path):
        """The modelDescription's interface this slave runs (co-simulation); UnsupportedFmu otherwise."""
        if md.coSimulation is None:
            raise UnsupportedFmu(f"{path}: not a co-simulation FMU (it offers only Model Exchange); load it with "
                                 f"harness.me.MeSlave (harness.slave.make_slave does this)")
        return md.coSimulation

    def _open(self, md, cs, name):
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave

            self.fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=self.unzipdir,
                                 modelIdentifier=cs.modelIdentifier, instanceName=name)
        else:
            from fmpy.fmi2 import FMU2Slave

            self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                                 modelIdentifier=cs.modelIdentifier, instanceName=name)

    # -- the single choke point
    def _call(self, function: str, fn: Callable, *args, variable: str | None = None,
              time: float | None = None, step: float | None = None, discard_ok: bool = False):
        if self._fatal:
            raise FmuFatalError("the FMU returned Fatal earlier; nothing more is called on it",
                                fmu=self.source, instance=self.name, function=function, time=time,
                                log_tail=self.log_tail())
        from fmpy.fmi1 import FMICallException

        try:
            return fn(*args)
        except FMICallException as exc:
            status = STATUS[exc.status] if 0 <= exc.status < len(STATUS) else str(exc.status)
            if exc.status == 2 and discard_ok:
                return False
            if exc.status >= 4:
                self._fatal = True
                raise FmuFatalError(f"{function} returned Fatal", fmu=self.source, instance=self.name,
                                    function=function, variable=variable, time=time, step=step, status=status,
                                    log_tail=self.log_tail()) from None
            cls = FmuStepError if "DoStep" in function or function == "doStep" else FmuCallError
            raise cls(f"{function} returned {status}", fmu=self.source, instance=self.name, function=function,
                      variable=variable, time=time, step=step, status=status, log_tail=self.log_tail()) from None
        except (OSError, ValueError, TypeError, ctypes.ArgumentError) as exc:
            raise FmuCallError(f"{function} failed: {exc}", fmu=self.source, instance=self.name, function=function,
                               variable=variable, time=time, step=step, log_tail=self.log_tail()) from None

    def _logger2(self, env, instance, status, category, message):
        self.log.append(f"[{STATUS[status] if 0 <= status < 6 else status}] "
                        f"{(message or b'').decode('utf-8', 'replace')}")

    def _logger3(self, env, status, category, message):
        self.log.append(f"[{STATUS[status] if 0 <= status < 6 else status}] "
                        f"{(message or b'').decode('utf-8', 'replace')}")

    def initialize(self, start_time, stop_time, parameters):
        f = self.fmu
        if self.fmi3:
            self._call("fmi3InstantiateCoSimulation", f.instantiate, False, True, False, False, self._logger3)
        else:
            from fmpy.fmi2 import calloc, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
            from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, free

            cb = fmi2CallbackFunctions()
            cb.logger = fmi2CallbackLoggerTYPE(self._logger2)
            cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            try:
                from fmpy.logging import addLoggerProxy

                addLoggerProxy(ctypes.byref(cb))
            except Exception:  # pragma: no cover - the proxy only formats printf arguments
                pass
            self._callbacks = cb
            try:
                f.instantiate(callbacks=cb, loggingOn=True)
            except Exception as exc:
                raise FmuLoadError(f"fmi2Instantiate of {self.source} (instance {self.name!r}) failed: {exc}; "
                                   f"FMU log: {' | '.join(self.log_tail(3))}") from None
        self._instantiated = True
        if not self.fmi3:
            self._call("fmi2SetupExperiment", f.setupExperiment, None, start_time, stop_time, time=start_time)
        for name, value in parameters.items():
            var = self.variable(name)
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise ConnectionSpecError(
                    f"component {self.name!r} ({self.source}): variable {name!r} has causality {var.causality} "
                    f"and variability {var.variability}; only parameters and inputs can be set")
        if self.fmi3:
            self._call("fmi3EnterInitializationMode", f.enterInitializationMode, None, start_time, stop_time,
                       time=start_time)
        else:
            self._call("fmi2EnterInitializationMode", f.enterInitializationMode, time=start_time)
        for name, value in parameters.items():
            self._set_one(name, value, start_time)
        self._call("ExitInitializationMode", f.exitInitializationMode, time=start_time)
        self._t = start_time

    def _set_one(self, name, value, t):
        var = self.variable(name)
        acc = self.accessor([name])
        if var.kind == "string":
            fn = self.fmu.setString
            self._call("SetString", fn, [var.vr], [str(value)], variable=name, time=t)
            return
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ConnectionSpecError(f"component {self.name!r}: value {value!r} for {name!r} is not a number") \
                from None
        self.set(acc, [v], time=t)

    def accessor(self, names):
        groups: dict[str, list] = {}
        for i, n in enumerate(names):
            var = self.variable(n)
            if var.kind == "string":
                raise ConnectionSpecError(f"component {self.name!r}: string variable {n!r} cannot be connected")
            groups.setdefault(var.kind, []).append((i, var.vr))
        out = []
        for kind, items in groups.items():
            vrs = [vr for _, vr in items]
            ctype = {"real": ctypes.c_double, "int": ctypes.c_int32 if not self.fmi3 else ctypes.c_int32,
                     "bool": ctypes.c_int if not self.fmi3 else ctypes.c_bool}[kind]
            vr_arr = (ctypes.c_uint32 * len(vrs))(*vrs)
            val_arr = (ctype * len(vrs))()
            out.append((kind, vr_arr, val_arr, [i for i, _ in items]))
        return Accessor(list(names), out)

    def _fn(self, op: str, kind: str):
        if self.fmi3:
            name = {"real": "Float64", "int": "Int32", "bool": "Boolean"}[kind]
            return f"fmi3{op}{name}", getattr(self.fmu, f"fmi3{op}{name}")
        name = {"real": "Real", "int": "Integer", "bool": "Boolean"}[kind]
        return f"fmi2{op}{name}", getattr(self.fmu, f"fmi2{op}{name}")

    def get(self, acc, time: float | None = None):
        out = [0.0] * acc.n
        c = self.fmu.component
        for kind, vr_arr, val_arr, pos in acc.groups:
            fname, fn = self._fn("Get", kind)
            n = len(pos)
            if self.fmi3:
                self._call(fname, fn, c, vr_arr, n, val_arr, n, time=self._t if time is None else time)
            else:
                self._call(fname, fn, c, vr_arr, n, val_arr, time=self._t if time is None else time)
            for j, i in enumerate(pos):
                out[i] = float(val_arr[j])
        return out

    def set(self, acc, values, time: float | None = None):
        c = self.fmu.component
        for kind, vr_arr, val_arr, pos in acc.groups:
            for j, i in enumerate(pos):
                v = values[i]
                if kind == "real":
                    val_arr[j] = v
                elif kind == "int":
                    val_arr[j] = int(round(v))
                else:
                    val_arr[j] = bool(v > 0.5) if self.fmi3 else int(v > 0.5)
            fname, fn = self._fn("Set", kind)
            n = len(pos)
            variable = acc.names[pos[0]] if n == 1 else None
            if self.fmi3:
                self._call(fname, fn, c, vr_arr, n, val_arr, n, variable=variable,
                           time=self._t if time is None else time)
            else:
                self._call(fname, fn, c, vr_arr, n, val_arr, variable=variable,
                           time=self._t if time is None else time)

    def set_input_derivatives(self, acc, slopes):
        vrs = [self.variable(n).vr for n in acc.names]
        self._call("fmi2SetRealInputDerivatives", self.fmu.setRealInputDerivatives, vrs, [1] * len(vrs),
                   list(slopes), time=self._t)

    def do_step(self, t, h):
        if self.fmi3:
            res = self._call("fmi3DoStep", self.fmu.doStep, t, h, True, time=t, step=h, discard_ok=True)
            if res is False:
                return False
            event, terminate, early, last = res
            if terminate:
                raise FmuStepError("fmi3DoStep asked to terminate the simulation", fmu=self.source,
                                   instance=self.name, function="fmi3DoStep", time=t, step=h,
                                   log_tail=self.log_tail())
        else:
            res = self._call("fmi2DoStep", self.fmu.fmi2DoStep, self.fmu.component, t, h, 1, time=t, step=h,
                             discard_ok=True)
            if res is False:
                return False
        self._t = t + h
        return True

    def save_state(self):
        if not self.can_save_state:
            return super().save_state()
        fn = self.fmu.getFMUState if self.fmi3 else self.fmu.getFMUstate
        return (self._call("GetFMUstate", fn, time=self._t), self._t)

    def restore_state(self, state):
        if not self.can_save_state:
            return super().restore_state(state)
        fn = self.fmu.setFMUState if self.fmi3 else self.fmu.setFMUstate
        self._call("SetFMUstate", fn, state[0], time=state[1])
        self._t = state[1]

    def free_state(self, state):
        if self.can_save_state and not self._fatal:
            fn = self.fmu.freeFMUState if self.fmi3 else self.fmu.freeFMUstate
            self._call("FreeFMUstate", fn, state[0])

    def terminate(self):
        if self._instantiated and not self._fatal:
            self._call("Terminate", self.fmu.terminate, time=self._t)

    def free(self):
        try:
            if self._instantiated and not self._fatal:
                self._instantiated = False
                self._call("FreeInstance", self.fmu.freeInstance)
            elif not self._instantiated:
                try:
                    self.fmu.freeLibrary()
                except Exception:
                    pass
        finally:
            self._cleanup_dir()

    def _cleanup_dir(self):
        if self._owned_dir:
            shutil.rmtree(self._owned_dir, ignore_errors=True)
            self._owned_dir = None


def make_slave(path: str | Path, name: str) -> Slave:
    """The slave for the FMU at ``path``: :class:`FmuSlave` for co-simulation FMUs (FMI 2.0/3.0), else
    :class:`harness.me.MeSlave` for FMI 2.0 Model Exchange FMUs (the harness integrates them)."""
    from .loader import read_description

    md = read_description(path)
    if md.coSimulation is None and md.modelExchange is not None:
        from .me import MeSlave

        return MeSlave(path, name, model_description=md)
    return FmuSlave(path, name, model_description=md)
