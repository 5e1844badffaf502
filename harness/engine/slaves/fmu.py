"""FMI 2.0 and 3.0 co-simulation FMUs as slaves: :class:`FmuSlave` (FMI 2.0 binaries loaded by our own ctypes
table, :mod:`.capi`; FMI 3.0 ones by fmpy).

One class for both versions: what differs (type names, instantiation, initialisation, array call signatures,
doStep and its status inquiries, state functions) lives in the version adapters :mod:`.fmi2` and :mod:`.fmi3`.
Every FMI call goes through :meth:`FmuSlave._raw` or :meth:`FmuSlave._call`, the single place where FMI statuses
become exceptions (docs/faults.md §1).
"""

from __future__ import annotations

import collections
import ctypes
import enum
import hashlib
import logging
import math
import os
import shutil
import sys
import weakref
from pathlib import Path
from typing import Callable

from eecosim.engine.errors import (ConnectionSpecError, FmuCallError, FmuFatalError, FmuLoadError, FmuStepError,
                                   FmuWarningError, ParameterRejected, UnsupportedFmu)
from eecosim.engine.loader import archive, description
from eecosim.engine.loader import binary as binaries
from eecosim.engine.loader import cache as fmu_cache
from eecosim.engine.slaves.capi import FmiCallFailed
from eecosim.engine.slaves.base import LOG_LINES, MAX_WARNINGS_KEPT, Accessor, Slave, Variable
from eecosim.engine.slaves.fmi2 import Fmi2Adapter
from eecosim.engine.slaves.fmi3 import Fmi3Adapter
from eecosim.engine.units import UnitError, definitions_from_model_description

#: the FMI version adapter of each FMI major version (``Description.fmi_major``): the versions differ there only
ADAPTERS = {2: Fmi2Adapter, 3: Fmi3Adapter}

log = logging.getLogger(__name__)


class Status(enum.IntEnum):
    """fmi2Status / fmi3Status (the same numbers in both versions)."""

    OK = 0
    WARNING = 1
    DISCARD = 2
    ERROR = 3
    FATAL = 4
    PENDING = 5


STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]   # names as FMI writes them, by Status

#: FMU files (resolved paths) that returned Fatal in this process: no instance of them is called again
_FATAL_FMUS: dict[str, str] = {}
_SHA256: dict[tuple[str, int, int], str] = {}
#: live FMU instances by instance name, to route log messages (see FmuSlave._logger2)
_LIVE: "weakref.WeakValueDictionary[str, FmuSlave]" = weakref.WeakValueDictionary()


_loaded = 0     # FMU binaries opened in this process

#: loaded FMU binaries whose instance was freed, kept for the next instance of the same file in this process:
#: (sha256, FMI major, model identifier, cache root) -> [(fmpy FMU object, the cache's folder lent to it)]
_IDLE: dict[tuple, list] = {}
_IDLE_MAX = 2           # per FMU file: enough for the components of a sweep's runs, one after the other
_reused = 0             # instances made in a binary loaded for an earlier one (this process)


def reused_count() -> int:
    """How many instances of this process were made in a binary kept loaded from an earlier instance."""
    return _reused


def reusable(md, cs, shared_dir: bool) -> bool:
    """Whether an instance of this FMU may be made, after an earlier one was freed, in the binary that one loaded
    (the binary's fmpy function table and the cache's unpacked folder kept; a new fmi2Instantiate /
    fmi3InstantiateCoSimulation, so the new instance starts from the FMU's own initial state): only from the
    shared set-up cache's folder (eecosim.engine.loader.cache), not for an FMU that declares
    canBeInstantiatedOnlyOncePerProcess (state of its own outside its instances) and not for a pythonfmu FMU (its
    binary embeds an interpreter whose module state would carry over)."""
    return (shared_dir and getattr(md, "pythonfmu", None) is None
            and not getattr(cs, "canBeInstantiatedOnlyOncePerProcess", False))


def _take_idle(key: tuple):
    with fmu_cache._LOCK:
        idle = _IDLE.get(key)
        return idle.pop() if idle else None


def _keep_idle(key: tuple, fmu, folder: str) -> bool:
    with fmu_cache._LOCK:
        idle = _IDLE.setdefault(key, [])
        if len(idle) >= _IDLE_MAX:
            return False
        idle.append((fmu, folder))
        return True


#: instances kept after a run for the next run of the same FMU file under the same instance name: reset
#: (fmi2Reset / fmi3Reset: the FMU is as fmiNInstantiate leaves it, FMI 2.0.4 §2.1.6, FMI 3.0 §2.3.1) rather than
#: freed and instantiated again -- no new slave object, no new instance; only where the binary may be kept
#: (:func:`reusable`) and the run ended with fmiNTerminate; ``EECOSIM_REUSE=off`` turns it off. Measured on a
#: design evaluation's 30 short runs (results/benchmarks.md, issue 25 notes): the same bits, less CPU per run.
#: (_reuse_key + instance name) -> [FmuSlave]
_PARKED: dict[tuple, list] = {}
_PARKED_MAX = 2


def _reuse_on() -> bool:
    return os.environ.get("EECOSIM_REUSE", "").strip().lower() not in ("off", "0", "no", "false")


def fmus_loaded() -> bool:
    """Whether this process has opened an FMU's binary (see eecosim.cli.entry)."""
    return _loaded > 0


def file_sha256(path: str | Path) -> str | None:
    """sha256 of a file (cached by path, size and mtime); None for a folder or a missing file."""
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


def _bound(v, which: str) -> float | int | None:
    """The declared min or max of a model variable (own or from its declared type): an int where it is written as
    one (64-bit bounds stay exact), else a float."""
    x = getattr(v, which, None)
    if x is None and getattr(v, "declaredType", None) is not None:
        x = getattr(v.declaredType, which, None)
    if x is None:
        return None
    try:
        return int(x) if isinstance(x, int) or str(x).strip().lstrip("+-").isdigit() else float(x)
    except (TypeError, ValueError):
        return None


EXACT = 2 ** 53     # integers up to this magnitude are exact as floats


def _reader(kind: str, type_range) -> str:
    """How a value of ``kind`` read from its ctypes array becomes the slave's value: 'real' (as is), 'float'
    (float(), exact for integers within 2**53), 'int' (a Python int: 64-bit integers), 'string', 'binary'."""
    if kind == "int":
        return "int" if type_range is not None and (type_range[0] < -EXACT or type_range[1] > EXACT) else "float"
    return {"bool": "float"}.get(kind, kind)


def _binary(v) -> bytes:
    """A Binary value as bytes: bytes as they are, a str as hex digits ('0a0b'; what system files and --set give)."""
    if isinstance(v, (bytes, bytearray)):
        return bytes(v)
    return bytes.fromhex(str(v))


#: what a model description gives every instance (variables, arrays, unit definitions), by the description object
#: (parsed once per file version by eecosim.engine.loader.cache; kept alive here so its id stays its own)
_FROM_MD: dict[int, tuple] = {}
_FROM_MD_MAX = 64


def _variables_of(md, api, path) -> tuple[dict, dict, object]:
    """(variables by name, array variables by name, unit definitions) of the model description ``md``: the
    Variables are frozen, so instances of one FMU share them (each slave gets its own dicts)."""
    got = _FROM_MD.get(id(md))
    if got is not None and got[0] is md and got[1] is type(api):
        return got[2]
    kinds = api.kinds
    variables, arrays = {}, {}
    for v in md.modelVariables:
        kind = kinds.get(v.type)
        if kind is None:
            continue
        if getattr(v, "dimensions", None):
            arrays[v.name] = (v.type, tuple(getattr(v, "shape", ()) or ()))
            continue
        dt = getattr(v, "declaredType", None)
        unit = getattr(v, "unit", None) or (dt.unit if dt is not None and hasattr(dt, "unit") else None)
        variables[v.name] = Variable(v.name, v.valueReference, kind, v.causality, v.variability, unit, v.start,
                                     v.description or "", _bound(v, "min"), _bound(v, "max"), v.type,
                                     api.ranges.get(v.type))
    try:
        units = definitions_from_model_description(md)
    except (UnitError, TypeError, ValueError) as exc:
        raise FmuLoadError(f"{path}: cannot read its UnitDefinitions: {exc}") from None
    if len(_FROM_MD) >= _FROM_MD_MAX:
        _FROM_MD.clear()
    _FROM_MD[id(md)] = (md, type(api), (variables, arrays, units))
    return variables, arrays, units


def _call_failed() -> tuple:
    """The exceptions of a wrapper whose FMI call returned a status above Warning: ours (FMI 2.0) and, once fmpy is
    imported (FMI 3.0), fmpy's FMICallException."""
    fmi1 = sys.modules.get("fmpy.fmi1")
    return (FmiCallFailed, fmi1.FMICallException) if fmi1 is not None else (FmiCallFailed,)


def _drop_repeated_paths() -> None:
    """``sys.path`` without the entries an FMU's instantiation repeated (pythonfmu's binary adds its resources
    folder on every instance: a sweep worker's path would grow by one copy per point, and every import that is not
    in ``sys.modules`` yet scans them all). The first occurrence of each entry stays where it is, so every import
    resolves as before."""
    seen: set = set()
    kept = [p for p in sys.path if not (p in seen or seen.add(p))]
    if len(kept) != len(sys.path):
        sys.path[:] = kept


class FmuSlave(Slave):
    """An FMI 2.0 or 3.0 co-simulation FMU, one instance (FMI 2.0: :class:`.capi.Fmi2CoSimulation`; FMI 3.0: fmpy).

    ``path``: the .fmu file (or an extracted folder); ``name``: the instance name. Every FMI call goes through
    :meth:`_call`, which maps statuses: OK/Warning pass, Discard from doStep returns False, Error raises
    FmuCallError, Fatal raises FmuFatalError and blocks every later call.
    """

    _clock = None   # see __init__

    def __init__(self, path: str | Path, name: str, *, model_description=None, extract_dir: str | None = None,
                 cache: bool = False):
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
        self._cached_dir = None   # the set-up cache's folder lent to this instance (eecosim.engine.loader.cache)
        self._clock = None        # while the compiled loop runs: its time of this slave (eecosim.engine.kernel)
        md = model_description or description.read_description(path)
        self.md = md
        major = md.fmi_major   # parsed once by the description reader
        if major not in ADAPTERS:
            raise UnsupportedFmu(f"{path}: FMI version {md.fmiVersion!r} is not supported "
                                 f"(FMI 2.0 and 3.0 co-simulation FMUs are)")
        self.api = ADAPTERS[major]()
        cs = self._interface(md, path)
        variables, arrays, units = _variables_of(md, self.api, path)
        self.variables = dict(variables)
        #: variables that are arrays (FMI 3.0 <Dimension>): name -> (type, shape); not supported, kept out of
        #: ``variables`` (the preflight refuses any use of them, naming FMU and variable)
        self.arrays: dict[str, tuple[str, tuple]] = dict(arrays)
        self.unit_definitions = dict(units) if isinstance(units, dict) else units
        self.can_save_state = bool(getattr(cs, "canGetAndSetFMUstate", False) or
                                   getattr(cs, "canGetAndSetFMUState", False))
        self.can_interpolate_inputs = self.api.can_interpolate_inputs(cs)
        self.might_return_early = self.api.might_return_early(cs)
        self.early_return_allowed = False   # the master sets it before initialize
        self.event_mode_used = self.api.has_event_mode(cs)   # FMI 3.0 hasEventMode: events handled by the master
        self.n_events = 0                   # events handled in Event Mode
        self.terminate_requested = False    # terminateSimulation from fmi3UpdateDiscreteStates
        self._reuse_key = None   # set where this instance's binary may serve a later instance (reusable)
        idle = None
        if cache and extract_dir is None and not Path(path).is_dir() and self.sha256 and fmu_cache.root():
            # the cache's root too: a binary is lent the folder it was loaded from, which belongs to that cache
            key = (self.sha256, major, cs.modelIdentifier, str(fmu_cache.root()))
            if reusable(md, cs, True):
                self._reuse_key = key
                idle = _take_idle(key)
        if idle is not None:     # the binary an earlier instance of this file loaded, its folder still lent to it
            global _reused
            _reused += 1
            self.fmu, self.unzipdir = idle
            self._cached_dir = self.unzipdir
            self.fmu.instanceName = name
            self._fns = self.fmu._functions
            self.reused = True
            return
        self.reused = False
        if Path(path).is_dir():
            self.unzipdir = str(path)
        elif cache and extract_dir is None:
            self.unzipdir, shared = fmu_cache.unpacked(path, self.sha256)
            if shared:
                self._cached_dir = self.unzipdir
            else:
                self._owned_dir = self.unzipdir
                self._reuse_key = None
        else:
            self.unzipdir = archive.extract_fmu(path, extract_dir)
            self._owned_dir = self.unzipdir
        cwd = os.getcwd()
        try:
            binaries.check_binary(path, self.unzipdir, cs.modelIdentifier, self.fmi3)
            global _loaded
            _loaded += 1
            self._open(md, cs, name)
            self._fns = self.fmu._functions
        except FmuLoadError:
            self._cleanup_dir()
            raise
        except Exception as exc:
            err = binaries.load_error(path, name, exc, self.unzipdir)   # while the extracted folder is still there
            self._cleanup_dir()
            raise err from None
        finally:
            if os.getcwd() != cwd:  # fmpy's failed dlopen can leave the process in binaries/<platform>/
                os.chdir(cwd)

    def _interface(self, md, path):
        """The modelDescription's interface this slave runs (co-simulation); UnsupportedFmu otherwise."""
        refused = description.scheduled_only(path, md)
        if refused is not None:
            raise refused
        if md.coSimulation is None:
            raise UnsupportedFmu(f"{path}: not a co-simulation FMU (it offers only Model Exchange); load it with "
                                 f"eecosim.engine.slaves.me.MeSlave (eecosim.engine.slaves.make_slave does this)")
        return md.coSimulation

    @property
    def fmi3(self) -> bool:
        """Whether this is an FMI 3.0 FMU."""
        return self.api.major == 3

    def _open(self, md, cs, name):
        self.fmu = self.api.open(md, cs, self.unzipdir, name)

    @classmethod
    def unpark(cls, path, name: str, md) -> "FmuSlave | None":
        """An instance of the FMU file ``path`` named ``name`` that an earlier run reset (see :data:`_PARKED`),
        as a slave fresh from its constructor -- or None."""
        if not _PARKED or md.coSimulation is None or not _reuse_on():
            return None
        sha = file_sha256(path)
        key = (sha, md.fmi_major, md.coSimulation.modelIdentifier, str(fmu_cache.root()), name)
        with fmu_cache._LOCK:
            parked = _PARKED.get(key)
            self = parked.pop() if parked else None
        if self is None:
            return None
        if self.md is not md or self._key in _FATAL_FMUS:   # a new description of the file; a Fatal since
            self._freed = False
            self.free()
            return None
        self.source = str(path)
        self.log.clear()
        self.warnings, self.n_warnings, self._strict_hit = [], 0, None
        self._error_logged, self._init_error = None, None
        self._errored = self._fatal = self._terminated = self._freed = False
        self.discard = self.early = self._t = self._clock = None
        self.early_return_allowed = False
        self.n_events, self.terminate_requested = 0, False
        self.reused, self._was_reset = "reset", True
        return self

    def _park(self) -> bool:
        """After a run that ended with fmiNTerminate: fmiNReset and keep this instance for the next run of the same
        file under the same name (:meth:`unpark`); False where it may not or the FMU refused (then it is freed)."""
        if not (self._instantiated and getattr(self, "_terminated", False) and self._reuse_key is not None
                and self._cached_dir and not self._fatal and not self._errored and self._key not in _FATAL_FMUS
                and self._strict_hit is None and _reuse_on()):
            return False
        key = (*self._reuse_key, self.name)
        with fmu_cache._LOCK:
            if len(_PARKED.get(key, ())) >= _PARKED_MAX:
                return False
        reset = f"fmi{self.api.major}Reset"
        if reset not in self._fns:
            return False
        try:
            st = self._fns[reset](self.fmu.component)
        except (OSError, ValueError, TypeError, ctypes.ArgumentError):
            st = -1
        if st not in (Status.OK, Status.WARNING):
            self._errored = True    # only fmiNFreeInstance from here on
            return False
        with fmu_cache._LOCK:
            _PARKED.setdefault(key, []).append(self)
        self._freed = True
        return True

    # -- status handling: the single place where FMI statuses become exceptions (docs/faults.md §1)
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
        if st == Status.WARNING:
            self._warn(time, f"{function} returned Warning")
            if self._strict_hit:
                self._raise_strict(function, variable, time, step)
            return True
        status = STATUS[st] if 0 <= st < len(STATUS) else f"unknown status {st}"
        ctx = dict(fmu=self.source, instance=self.name, function=function, variable=variable, time=time,
                   step=step, status=status, sha256=self.sha256)
        if st == Status.DISCARD and discard_ok:
            return False
        if st == Status.PENDING:
            raise FmuStepError(f"{function} returned Pending (asynchronous doStep is not supported)",
                               log_tail=self.log_tail(), **ctx)
        if st >= Status.FATAL or st < 0:
            self._fatal = True
            _FATAL_FMUS.setdefault(self._key, f"{function} returned {status} (instance {self.name!r})")
            raise FmuFatalError(f"{function} returned {status}", log_tail=self.log_tail(), **ctx)
        if st == Status.ERROR:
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
        try:
            res = fn(*args)
        except _call_failed() as exc:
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
        if status == Status.WARNING:
            self._warn(self._t if self._clock is None else self._clock[0], text)
        elif status >= Status.ERROR and self._error_logged is None:
            self._error_logged = text

    def _logger2(self, env, instance, status, category, message):
        # pythonfmu 0.7 logs through the callbacks of the instance created last, whichever instance the message
        # is about; the instanceName argument is right, so route by it
        target = _LIVE.get((instance or b"").decode("utf-8", "replace"), self) if instance else self
        target._logger_line(status, message)

    def _logger3(self, env, status, category, message):
        self._logger_line(status, message)

    def initialize(self, start_time, stop_time, parameters):
        if self._fatal or self._key in _FATAL_FMUS:
            self._blocked("Instantiate", start_time)
        # what fmi3InstantiateCoSimulation fixes: an instance reset after an earlier run (unpark) is used as it is
        # where it was instantiated with the same, else freed and instantiated anew
        flags = (bool(self.event_mode_used), bool(self.early_return_allowed and self.might_return_early))
        if getattr(self, "_was_reset", False):
            self._was_reset = False
            if flags != getattr(self, "_flags", None):
                self._instantiated = False
                self.api.free_instance(self)
                self.reused = True
        if not self._instantiated:
            paths = len(sys.path)
            self.api.instantiate(self)
            if len(sys.path) != paths:
                _drop_repeated_paths()
        self._flags = flags
        self._instantiated = True
        _LIVE[self.name] = self
        for name, value in parameters.items():
            var = self.variable(name)
            if var.causality not in ("parameter", "input") or var.variability == "constant":
                raise ConnectionSpecError(
                    f"component {self.name!r} ({self.source}): variable {name!r} has causality {var.causality} "
                    f"and variability {var.variability}; only parameters and inputs can be set")
        self.api.enter_initialization(self, start_time, stop_time)
        try:
            for name, value in parameters.items():
                self._set_one(name, value, start_time)
            self.api.exit_initialization(self, start_time)
        except (FmuFatalError, FmuWarningError):
            raise
        except FmuCallError as exc:
            if not parameters:
                raise
            why = self._error_logged or f"{exc.function} returned {exc.status}"
            raise ParameterRejected(f"the FMU refused its parameters: {why}",
                                    fmu=self.source, instance=self.name, function=exc.function,
                                    variable=exc.variable, time=start_time, status=exc.status, sha256=self.sha256,
                                    log_tail=self.log_tail()) from None
        # an Error logged during initialization that the FMU reports only at its first step (pythonfmu 0.7)
        self._init_error = self._error_logged if parameters else None
        self._t = start_time

    def _set_one(self, name, value, t):
        var = self.variable(name)
        if var.kind not in ("string", "binary"):
            if isinstance(value, str):
                raise ConnectionSpecError(f"component {self.name!r}: value {value!r} for {name!r} is not a number")
            if not isinstance(value, int) or var.kind != "int":
                try:
                    value = float(value)
                except (TypeError, ValueError):
                    raise ConnectionSpecError(f"component {self.name!r}: value {value!r} for {name!r} is not a "
                                              f"number") from None
        self.set(self.accessor([name]), [value], time=t)

    def variable(self, name: str) -> Variable:
        if name in self.arrays and name not in self.variables:
            typ, shape = self.arrays[name]
            raise ConnectionSpecError(f"component {self.name!r} ({self.source}): variable {name!r} is an array "
                                      f"({typ}{list(shape)}, FMI 3.0 Dimension); arrays are not supported")
        return super().variable(name)

    def accessor(self, names):
        groups: dict[str, list] = {}
        for i, n in enumerate(names):
            var = self.variable(n)
            groups.setdefault(var.type, []).append((i, var))
        out, api = [], self.api
        get_fns, set_fns = [], []
        for typ, items in groups.items():
            kind, rng = items[0][1].kind, items[0][1].range
            vrs = [v.vr for _, v in items]
            ctype = api.storage[typ][0]
            vr_arr = (ctypes.c_uint32 * len(vrs))(*vrs)
            val_arr = (ctype * len(vrs))()
            pos = [i for i, _ in items]
            out.append((kind, vr_arr, val_arr, pos))
            count = api.count_args(len(pos))
            sizes = (ctypes.c_size_t * len(vrs))() if kind == "binary" else None
            get_fns.append((_reader(kind, rng), vr_arr, val_arr, pos, api.function("Get", typ), count, sizes))
            # what a value is checked against before it is set (the type's range; ctypes would wrap it silently)
            check = rng if kind in ("int", "real") else None
            set_fns.append((kind, vr_arr, val_arr, pos, api.function("Set", typ), count, (sizes, check, typ)))
        acc = Accessor(list(names), out)
        acc.get_fns, acc.set_fns = get_fns, set_fns
        if api.batched_reals and len(out) == 1 and out[0][0] == "real" and out[0][3] == list(range(len(names))):
            # all Reals in order: one call, the ctypes array copied as a whole (the common, hot case)
            acc.simple = (out[0][1], out[0][2], len(names), get_fns[0][4], set_fns[0][4])
        return acc

    # get/set are the hot path (every connection and every recorded value, every step): they call the FMI function
    # with _raw's rules inlined -- blocked after Fatal, a non-OK status through _status, a warning logged during the
    # call raised under strict -- without its frame and keyword arguments
    def get(self, acc, time: float | None = None):
        c = self.fmu.component
        fns = self._fns
        blocked = self._fatal or (_FATAL_FMUS and self._key in _FATAL_FMUS)
        simple = acc.simple
        if simple is not None:
            vr_arr, val_arr, n, fname, _ = simple
            if blocked:
                self._blocked(fname, self._t if time is None else time)
            st = fns[fname](c, vr_arr, n, val_arr)
            if st:
                self._status(st, fname, time=self._t if time is None else time)
            elif self._strict_hit is not None:
                self._raise_strict(fname, None, self._t if time is None else time, None)
            return val_arr[:]
        out = [0.0] * acc.n
        for how, vr_arr, val_arr, pos, fname, count, sizes in acc.get_fns:
            if blocked:
                self._blocked(fname, self._t if time is None else time)
            if sizes is None:
                st = fns[fname](c, vr_arr, len(pos), val_arr, *count)
            else:
                st = fns[fname](c, vr_arr, len(pos), sizes, val_arr, *count)
            if st:
                self._status(st, fname, time=self._t if time is None else time)
            elif self._strict_hit is not None:
                self._raise_strict(fname, None, self._t if time is None else time, None)
            if how == "real" or how == "int":
                for j, i in enumerate(pos):
                    out[i] = val_arr[j]
            elif how == "float":
                for j, i in enumerate(pos):
                    out[i] = float(val_arr[j])
            elif how == "string":
                for j, i in enumerate(pos):
                    b = val_arr[j]
                    out[i] = "" if b is None else b.decode("utf-8", "replace")
            else:   # binary: the FMU's bytes, copied (its buffer is valid only until the next call)
                for j, i in enumerate(pos):
                    out[i] = ctypes.string_at(val_arr[j], sizes[j]) if val_arr[j] else b""
        return out

    def set(self, acc, values, time: float | None = None):
        c = self.fmu.component
        fns = self._fns
        blocked = self._fatal or (_FATAL_FMUS and self._key in _FATAL_FMUS)
        simple = acc.simple
        if simple is not None:
            vr_arr, val_arr, n, _, fname = simple
            val_arr[:] = values
            if blocked:
                self._blocked(fname, self._t if time is None else time)
            st = fns[fname](c, vr_arr, n, val_arr)
            if st:
                self._status(st, fname, variable=acc.names[0] if n == 1 else None,
                             time=self._t if time is None else time)
            elif self._strict_hit is not None:
                self._raise_strict(fname, acc.names[0] if n == 1 else None, self._t if time is None else time, None)
            return
        boolean = self.api.boolean
        keep = []   # Binary values' buffers, alive until the FMU has copied them
        for kind, vr_arr, val_arr, pos, fname, count, (sizes, check, typ) in acc.set_fns:
            for j, i in enumerate(pos):
                v = values[i]
                if kind == "real":
                    if check is not None and not check[0] <= v <= check[1] and v == v and abs(v) != math.inf:
                        self._out_of_range(acc.names[i], v, typ, check, fname, time)
                    val_arr[j] = v
                elif kind == "int":
                    iv = v if isinstance(v, int) else int(round(v))
                    if not check[0] <= iv <= check[1]:
                        self._out_of_range(acc.names[i], v, typ, check, fname, time)
                    val_arr[j] = iv
                elif kind == "bool":
                    val_arr[j] = boolean(v)
                elif kind == "string":
                    val_arr[j] = str(v).encode("utf-8")
                else:
                    data = _binary(v)
                    buf = (ctypes.c_uint8 * max(1, len(data))).from_buffer_copy(data or b"\0")
                    val_arr[j] = ctypes.cast(buf, ctypes.POINTER(ctypes.c_uint8))
                    sizes[j] = len(data)
                    keep.append(buf)
            n = len(pos)
            if blocked:
                self._blocked(fname, self._t if time is None else time)
            if sizes is None:
                st = fns[fname](c, vr_arr, n, val_arr, *count)
            else:
                st = fns[fname](c, vr_arr, n, sizes, val_arr, *count)
            if st:
                self._status(st, fname, variable=acc.names[pos[0]] if n == 1 else None,
                             time=self._t if time is None else time)
            elif self._strict_hit is not None:
                self._raise_strict(fname, acc.names[pos[0]] if n == 1 else None, self._t if time is None else time,
                                   None)

    def _out_of_range(self, name, value, typ, rng, function, time):
        raise ConnectionSpecError(f"component {self.name!r} ({self.source}): value {value!r} for {name!r} is outside "
                                  f"the range of its type {typ} [{rng[0]!r}, {rng[1]!r}]; {function} was not "
                                  f"called (t = {self._t if time is None else time})")

    def set_input_derivatives(self, acc, slopes):
        pairs = [(v.vr, s) for v, s in zip(map(self.variable, acc.names), slopes) if v.kind == "real"]
        if not pairs:
            return
        self._call("fmi2SetRealInputDerivatives", self.fmu.setRealInputDerivatives, [vr for vr, _ in pairs],
                   [1] * len(pairs), [s for _, s in pairs], time=self._t)

    def do_step(self, t, h):
        """Step [t, t + h]: True when complete (``self.early`` = the time reached when the FMU returned early,
        else None); False after a Discard, with ``self.discard`` = (terminated,
        last successful time). A Discard after the FMU logged an Error (pythonfmu cannot return fmi2Error: our
        FMUs log the refusal at status Error and return Discard) raises FmuStepError with that message."""
        self.discard = None
        self.early = None
        return self.step_outcome(*self.api.do_step(self, t, h), t, h)

    def step_outcome(self, complete: bool, terminated: bool, last_t: float | None, t: float, h: float) -> bool:
        """The rest of :meth:`do_step` once the adapter has the step's (complete, terminated, last time)."""
        if complete:
            if last_t is not None and last_t < t + h:
                self.early = self._t = last_t
            else:
                self._t = t + h
            return True
        if self._error_logged is not None:
            self._errored = True  # treated as fmi2Error: from here on only fmi2FreeInstance is called
            if getattr(self, "_init_error", None) is not None:
                raise ParameterRejected(f"the FMU refused its parameters at initialization (it logged an Error, "
                                        f"reported by its first step): {self._init_error}", fmu=self.source,
                                        instance=self.name, function=f"fmi{self.api.major}DoStep", time=t, step=h,
                                        status="Error (reported as Discard)", sha256=self.sha256,
                                        log_tail=self.log_tail())
            raise FmuStepError(f"the FMU refused to continue (it logged an Error and returned Discard): "
                               f"{self._error_logged}", fmu=self.source, instance=self.name,
                               function=f"fmi{self.api.major}DoStep", time=t, step=h,
                               status="Error (reported as Discard)", sha256=self.sha256, log_tail=self.log_tail())
        self.discard = (terminated, last_t)
        if last_t is not None:
            self._t = last_t
        return False

    def save_state(self):
        if not self.can_save_state:
            return super().save_state()
        fn = getattr(self.fmu, self.api.state_functions[0])
        return (self._call("GetFMUstate", fn, time=self._t), self._t)

    def restore_state(self, state):
        if not self.can_save_state:
            return super().restore_state(state)
        fn = getattr(self.fmu, self.api.state_functions[1])
        self._call("SetFMUstate", fn, state[0], time=state[1])
        self._t = state[1]

    def free_state(self, state):
        if self.can_save_state and not self._fatal and not self._errored and self._key not in _FATAL_FMUS:
            fn = getattr(self.fmu, self.api.state_functions[2])
            self._call("FreeFMUstate", fn, state[0])

    def terminate(self):
        """fmi2Terminate, except after Error (only free/reset are allowed then) or Fatal (nothing is)."""
        if self._instantiated and not self._fatal and not self._errored and self._key not in _FATAL_FMUS:
            self._call("Terminate", self.fmu.terminate, time=self._t)
            self._terminated = True

    def free(self):
        """fmi2FreeInstance and unload, except after Fatal of any instance of this FMU (then nothing is called,
        the library stays loaded: docs/faults.md §1 and §6); the extracted folder is removed in every case. A second
        call does nothing."""
        if getattr(self, "_freed", False):
            return
        if self._park():    # reset, kept for the next run of this file under this name
            return
        self._freed = True
        try:
            if self._fatal or self._key in _FATAL_FMUS:
                self._instantiated = False
            elif self._reuse_key is not None and not self._errored and self._cached_dir:
                if self._instantiated:   # the instance freed, the binary kept for the next instance of this file
                    self._instantiated = False
                    self.api.free_instance(self)
                if _keep_idle(self._reuse_key, self.fmu, self._cached_dir):
                    self._cached_dir = None     # still lent: to the binary kept loaded
                else:
                    self.fmu.freeLibrary()
            elif self._instantiated:
                self._instantiated = False
                self._call("FreeInstance", self.fmu.freeInstance)
            else:
                try:
                    self.fmu.freeLibrary()
                except Exception as exc:   # the instance never ran: an unload failure is logged, not raised
                    log.warning("%s (instance %r): unloading the library failed: %s", self.source, self.name, exc)
        finally:
            self._cleanup_dir()

    def _cleanup_dir(self):
        if self._cached_dir:
            fmu_cache.release(self._cached_dir)
            self._cached_dir = None
        if self._owned_dir:
            shutil.rmtree(self._owned_dir, ignore_errors=True)
            self._owned_dir = None


