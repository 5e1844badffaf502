"""The things a master steps: the :class:`Slave` protocol, FMUs through fmpy (:class:`FmuSlave`), test mocks.

Contract (libcosim's slave, in Python). Calls come in this order::

    initialize(start_time, stop_time, parameters)     once
    accessor(names) -> Accessor                      any time after initialize; resolve names once, reuse
    get(acc) / set(acc, values)                      values are floats (Booleans 0.0/1.0, Integers whole)
    set_input_derivatives(acc, slopes)               only where ``can_interpolate_inputs``
    do_step(t, h) -> bool                            True: step complete; False: discarded (FMI Discard)
    save_state() / restore_state(s) / free_state(s)  only where ``can_save_state``
    terminate(); free()                              once, in a finally block

Failures raise :class:`harness.engine.errors.FmuCallError` subclasses naming FMU file, instance, FMI function,
variable, time and step, with the FMU's last log lines. After Fatal nothing more is called on that FMU.
"""

from __future__ import annotations

import collections
import copy
import ctypes
import math
import shutil
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from harness.engine.errors import (ConnectionSpecError, FmuCallError, FmuFatalError, FmuLoadError, FmuStepError,
                     FmuWarningError, StateError, UnsupportedFmu)

LOG_LINES = 50          # log ring buffer per instance
MAX_WARNINGS_KEPT = 20  # warnings kept per instance (the first ones and the last); all are counted
STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

#: FMU files (resolved paths) that returned Fatal in this process: no instance of them is called again
_FATAL_FMUS: dict[str, str] = {}
_SHA256: dict[tuple[str, int, int], str] = {}
#: live FMU instances by instance name, to route log messages (see FmuSlave._logger2)
_LIVE: "weakref.WeakValueDictionary[str, FmuSlave]" = weakref.WeakValueDictionary()


_LOADED = [0]   # FMU binaries opened in this process


def fmus_loaded() -> bool:
    """Whether this process has opened an FMU's binary (see harness.cli.entry)."""
    return _LOADED[0] > 0


def file_sha256(path: str | Path) -> str | None:
    """sha256 of a file (cached by path, size and mtime); None for a folder or a missing file."""
    import hashlib
    import os

    try:
        st = os.stat(path)
    except OSError:
        return None
    if not Path(path).is_file():
        return None
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _SHA256:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        _SHA256[key] = h.hexdigest()
    return _SHA256[key]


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
    min: float | None = None          # declared bounds (Real/Integer), None where not declared
    max: float | None = None


class Accessor:
    """Variables resolved once for batched get/set: per kind, value references and their positions."""

    __slots__ = ("names", "groups", "n", "get_fns", "set_fns", "simple")

    def __init__(self, names: list[str], groups: list[tuple[str, Any, Any, list[int]]]):
        self.names, self.groups, self.n = names, groups, len(names)
        self.get_fns = self.set_fns = ()
        self.simple = None


class Slave:
    """Base class of everything a master steps (see the module docstring for the call contract)."""

    name: str = ""
    source: str = ""                 # FMU file, for messages
    variables: dict[str, Variable]
    can_save_state: bool = False
    can_interpolate_inputs: bool = False
    log: collections.deque
    n_warnings: int = 0
    warnings: list = []              # (t, message), the first MAX_WARNINGS_KEPT (the last slot: the latest)
    strict: bool = False             # a Warning raises FmuWarningError
    discard: tuple | None = None     # after do_step returned False: (terminated, last_successful_time [s])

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
        self.warnings = []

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
        if out is False or isinstance(out, tuple):
            # False: Discard + terminated at t (pythonfmu's meaning); ("discard", terminated, last_time)
            self.discard = (True, t) if out is False else (bool(out[1]), out[2])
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


def _bound(v, which: str) -> float | None:
    """The declared min or max of a model variable (own or from its declared type), as a float."""
    x = getattr(v, which, None)
    if x is None and getattr(v, "declaredType", None) is not None:
        x = getattr(v.declaredType, which, None)
    try:
        return None if x is None else float(x)
    except (TypeError, ValueError):
        return None


class FmuSlave(Slave):
    """An FMI 2.0 or 3.0 co-simulation FMU loaded with fmpy, one instance.

    ``path``: the .fmu file (or an extracted folder); ``name``: the instance name. Every FMI call goes through
    :meth:`_call`, which maps statuses: OK/Warning pass, Discard from doStep returns False, Error raises
    FmuCallError, Fatal raises FmuFatalError and blocks every later call.
    """

    def __init__(self, path: str | Path, name: str, *, model_description=None, extract_dir: str | None = None):
        from harness.engine.loader import check_binary, extract_fmu, load_error, read_description

        self.name, self.source = name, str(path)
        self.log = collections.deque(maxlen=LOG_LINES)
        self._key = str(Path(path).resolve())
        self.sha256 = file_sha256(path)
        self.warnings, self.n_warnings, self._strict_hit = [], 0, None
        self._error_logged: str | None = None
        self._errored = False
        self.discard = None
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
                                              v.start, v.description or "", _bound(v, "min"), _bound(v, "max"))
        from harness.engine.units import UnitError, definitions_from_model_description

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
        import os

        cwd = os.getcwd()
        try:
            check_binary(path, self.unzipdir, cs.modelIdentifier, self.fmi3)
            _LOADED[0] += 1
            self._open(md, cs, name)
            self._fns = self.fmu._functions
        except FmuLoadError:
            self._cleanup_dir()
            raise
        except Exception as exc:
            err = load_error(path, name, exc, self.unzipdir)   # while the extracted folder is still there
            self._cleanup_dir()
            raise err from None
        finally:
            if os.getcwd() != cwd:  # fmpy's failed dlopen can leave the process in binaries/<platform>/
                os.chdir(cwd)

    def _interface(self, md, path):
        """The modelDescription's interface this slave runs (co-simulation); UnsupportedFmu otherwise."""
        if md.coSimulation is None:
            raise UnsupportedFmu(f"{path}: not a co-simulation FMU (it offers only Model Exchange); load it with "
                                 f"harness.engine.me.MeSlave (harness.engine.slave.make_slave does this)")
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

    # -- status handling: the single place where FMI statuses become exceptions (FAULTS.md §1)
    def _blocked(self, function: str, time: float | None):
        """FmuFatalError if this FMU (any instance of its file, in this process) returned Fatal earlier."""
        why = "this instance" if self._fatal else "another instance of this FMU"
        raise FmuFatalError(f"{why} returned Fatal earlier; nothing more is called on any instance of this FMU "
                            f"in this process", fmu=self.source, instance=self.name, function=function, time=time,
                            sha256=self.sha256, log_tail=self.log_tail())

    def _status(self, st: int, function: str, *, variable: str | None = None, time: float | None = None,
                step: float | None = None, discard_ok: bool = False):
        """Act on a non-OK status ``st`` of ``function``: count a Warning (FmuWarningError under ``strict``),
        return False for an allowed Discard, raise otherwise (Error marks the instance, Fatal the FMU)."""
        if st == 1:
            self._warn(time, f"{function} returned Warning")
            if self._strict_hit:
                self._raise_strict(function, variable, time, step)
            return True
        status = STATUS[st] if 0 <= st < len(STATUS) else f"unknown status {st}"
        ctx = dict(fmu=self.source, instance=self.name, function=function, variable=variable, time=time,
                   step=step, status=status, sha256=self.sha256)
        if st == 2 and discard_ok:
            return False
        if st == 5:
            raise FmuStepError(f"{function} returned Pending (asynchronous doStep is not supported)",
                               log_tail=self.log_tail(), **ctx)
        if st >= 4 or st < 0:
            self._fatal = True
            _FATAL_FMUS.setdefault(self._key, f"{function} returned {status} (instance {self.name!r})")
            raise FmuFatalError(f"{function} returned {status}", log_tail=self.log_tail(), **ctx)
        if st == 3:
            self._errored = True
        cls = FmuStepError if "DoStep" in function else FmuCallError
        raise cls(f"{function} returned {status}", log_tail=self.log_tail(), **ctx)

    def _raise_strict(self, function, variable, time, step):
        t, msg = self._strict_hit
        self._strict_hit = None
        raise FmuWarningError(f"warning treated as an error (strict): {msg}", fmu=self.source, instance=self.name,
                              function=function, variable=variable, time=t if t is not None else time, step=step,
                              status="Warning", sha256=self.sha256, log_tail=self.log_tail())

    def _warn(self, t: float | None, message: str) -> None:
        """Record a warning (FMU, instance, t, message): counted, the first and the last kept."""
        self.n_warnings += 1
        if len(self.warnings) < MAX_WARNINGS_KEPT:
            self.warnings.append((t, message))
        else:
            self.warnings[-1] = (t, message)
        if self.strict and self._strict_hit is None:
            self._strict_hit = (t, message)

    def _raw(self, function: str, *args, variable: str | None = None, time: float | None = None,
             step: float | None = None, discard_ok: bool = False):
        """Call the FMI C function ``function`` directly (ctypes, argtypes set by fmpy); True, or False for an
        allowed Discard; raises per :meth:`_status`."""
        if self._fatal or (_FATAL_FMUS and self._key in _FATAL_FMUS):
            self._blocked(function, time)
        st = self._fns[function](*args)
        if st:
            return self._status(st, function, variable=variable, time=time, step=step, discard_ok=discard_ok)
        if self._strict_hit is not None:
            self._raise_strict(function, variable, time, step)
        return True

    def _call(self, function: str, fn: Callable, *args, variable: str | None = None,
              time: float | None = None, step: float | None = None, discard_ok: bool = False):
        """Call an fmpy wrapper ``fn`` (which raises FMICallException above Warning) with the same status rules
        as :meth:`_raw`."""
        if self._fatal or self._key in _FATAL_FMUS:
            self._blocked(function, time)
        from fmpy.fmi1 import FMICallException

        try:
            res = fn(*args)
        except FMICallException as exc:
            return self._status(exc.status, function, variable=variable, time=time, step=step,
                                discard_ok=discard_ok)
        except (OSError, ValueError, TypeError, ctypes.ArgumentError) as exc:
            raise FmuCallError(f"{function} failed: {exc}", fmu=self.source, instance=self.name, function=function,
                               variable=variable, time=time, step=step, sha256=self.sha256,
                               log_tail=self.log_tail()) from None
        if self._strict_hit is not None:
            self._raise_strict(function, variable, time, step)
        return res

    def _logger_line(self, status: int, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace")
        self.log.append(f"[{STATUS[status] if 0 <= status < 6 else status}] {text}")
        if status == 1:
            self._warn(self._t, text)
        elif status >= 3 and self._error_logged is None:
            self._error_logged = text

    def _logger2(self, env, instance, status, category, message):
        # pythonfmu 0.7 logs through the callbacks of the instance created last, whichever instance the message
        # is about; the instanceName argument is right, so route by it
        target = _LIVE.get((instance or b"").decode("utf-8", "replace"), self) if instance else self
        target._logger_line(status, message)

    def _logger3(self, env, status, category, message):
        self._logger_line(status, message)

    def initialize(self, start_time, stop_time, parameters):
        f = self.fmu
        if self._fatal or self._key in _FATAL_FMUS:
            self._blocked("Instantiate", start_time)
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
        _LIVE[self.name] = self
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
        if var.kind == "string":
            fn = self.fmu.setString
            self._call("SetString", fn, [var.vr], [str(value)], variable=name, time=t)
            return
        acc = self.accessor([name])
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
        acc = Accessor(list(names), out)
        acc.get_fns = [(k, v, a, p, self._fn("Get", k)[0]) for k, v, a, p in out]
        acc.set_fns = [(k, v, a, p, self._fn("Set", k)[0]) for k, v, a, p in out]
        if len(out) == 1 and out[0][0] == "real" and out[0][3] == list(range(len(names))):
            # all Reals in order: one call, the ctypes array copied as a whole (the common, hot case)
            acc.simple = (out[0][1], out[0][2], len(names), self._fn("Get", "real")[0], self._fn("Set", "real")[0])
        return acc

    def _fn(self, op: str, kind: str):
        if self.fmi3:
            name = {"real": "Float64", "int": "Int32", "bool": "Boolean"}[kind]
            return f"fmi3{op}{name}", getattr(self.fmu, f"fmi3{op}{name}")
        name = {"real": "Real", "int": "Integer", "bool": "Boolean"}[kind]
        return f"fmi2{op}{name}", getattr(self.fmu, f"fmi2{op}{name}")

    def get(self, acc, time: float | None = None):
        c = self.fmu.component
        t = self._t if time is None else time
        if acc.simple is not None and not self.fmi3:
            vr_arr, val_arr, n, fname, _ = acc.simple
            self._raw(fname, c, vr_arr, n, val_arr, time=t)
            return val_arr[:]
        out = [0.0] * acc.n
        for kind, vr_arr, val_arr, pos, fname in acc.get_fns:
            n = len(pos)
            if self.fmi3:
                self._raw(fname, c, vr_arr, n, val_arr, n, time=t)
            else:
                self._raw(fname, c, vr_arr, n, val_arr, time=t)
            if kind == "real":
                for j, i in enumerate(pos):
                    out[i] = val_arr[j]
            else:
                for j, i in enumerate(pos):
                    out[i] = float(val_arr[j])
        return out

    def set(self, acc, values, time: float | None = None):
        c = self.fmu.component
        t = self._t if time is None else time
        if acc.simple is not None and not self.fmi3:
            vr_arr, val_arr, n, _, fname = acc.simple
            val_arr[:] = values
            self._raw(fname, c, vr_arr, n, val_arr, variable=acc.names[0] if n == 1 else None, time=t)
            return
        for kind, vr_arr, val_arr, pos, fname in acc.set_fns:
            for j, i in enumerate(pos):
                v = values[i]
                if kind == "real":
                    val_arr[j] = v
                elif kind == "int":
                    val_arr[j] = int(round(v))
                else:
                    val_arr[j] = bool(v > 0.5) if self.fmi3 else int(v > 0.5)
            n = len(pos)
            variable = acc.names[pos[0]] if n == 1 else None
            if self.fmi3:
                self._raw(fname, c, vr_arr, n, val_arr, n, variable=variable, time=t)
            else:
                self._raw(fname, c, vr_arr, n, val_arr, variable=variable, time=t)

    def set_input_derivatives(self, acc, slopes):
        vrs = [self.variable(n).vr for n in acc.names]
        self._call("fmi2SetRealInputDerivatives", self.fmu.setRealInputDerivatives, vrs, [1] * len(vrs),
                   list(slopes), time=self._t)

    def do_step(self, t, h):
        """Step [t, t + h]: True when complete; False after a Discard, with ``self.discard`` = (terminated,
        last successful time). A Discard after the FMU logged an Error (pythonfmu cannot return fmi2Error: our
        FMUs log the refusal at status Error and return Discard) raises FmuStepError with that message."""
        self.discard = None
        c = self.fmu.component
        if self.fmi3:
            ev, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
            ok = self._raw("fmi3DoStep", c, t, h, True, ctypes.byref(ev), ctypes.byref(term), ctypes.byref(early),
                           ctypes.byref(last), time=t, step=h, discard_ok=True)
            if ok and not term.value:
                self._t = t + h
                return True
            terminated, last_t = bool(term.value), last.value if (early.value or not ok) else t + h
        else:
            if self._raw("fmi2DoStep", c, t, h, 1, time=t, step=h, discard_ok=True):
                self._t = t + h
                return True
            terminated, last_t = self._discard_status(t)
        if self._error_logged is not None:
            self._errored = True  # treated as fmi2Error: from here on only fmi2FreeInstance is called
            raise FmuStepError(f"the FMU refused to continue (it logged an Error and returned Discard): "
                               f"{self._error_logged}", fmu=self.source, instance=self.name,
                               function="fmi3DoStep" if self.fmi3 else "fmi2DoStep", time=t, step=h,
                               status="Error (reported as Discard)", sha256=self.sha256, log_tail=self.log_tail())
        self.discard = (terminated, last_t)
        if last_t is not None:
            self._t = last_t
        return False

    def _discard_status(self, t: float) -> tuple[bool, float | None]:
        """(fmi2Terminated, fmi2LastSuccessfulTime) after a Discard; (False, None) where the FMU cannot tell."""
        c = self.fmu.component
        b, r = ctypes.c_int(0), ctypes.c_double(float("nan"))
        terminated = last = None
        try:
            if self._fns["fmi2GetBooleanStatus"](c, 3, ctypes.byref(b)) == 0:      # fmi2Terminated
                terminated = bool(b.value)
            if self._fns["fmi2GetRealStatus"](c, 2, ctypes.byref(r)) == 0:         # fmi2LastSuccessfulTime
                last = r.value if math.isfinite(r.value) else None
        except (KeyError, OSError, ctypes.ArgumentError):
            pass
        return bool(terminated), last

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
        if self.can_save_state and not self._fatal and not self._errored and self._key not in _FATAL_FMUS:
            fn = self.fmu.freeFMUState if self.fmi3 else self.fmu.freeFMUstate
            self._call("FreeFMUstate", fn, state[0])

    def terminate(self):
        """fmi2Terminate, except after Error (only free/reset are allowed then) or Fatal (nothing is)."""
        if self._instantiated and not self._fatal and not self._errored and self._key not in _FATAL_FMUS:
            self._call("Terminate", self.fmu.terminate, time=self._t)

    def free(self):
        """fmi2FreeInstance and unload, except after Fatal of any instance of this FMU (then nothing is called,
        the library stays loaded: FAULTS.md §1 and §6); the extracted folder is removed in every case. A second
        call does nothing."""
        if getattr(self, "_freed", False):
            return
        self._freed = True
        try:
            if self._fatal or self._key in _FATAL_FMUS:
                self._instantiated = False
            elif self._instantiated:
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
    :class:`harness.engine.me.MeSlave` for FMI 2.0 Model Exchange FMUs (the harness integrates them)."""
    from harness.engine.loader import read_description

    md = read_description(path)
    if md.coSimulation is None and md.modelExchange is not None:
        from harness.engine.me import MeSlave

        return MeSlave(path, name, model_description=md)
    return FmuSlave(path, name, model_description=md)
