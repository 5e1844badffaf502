"""The FMI 2.0 co-simulation C API of an FMU's binary through ctypes, without importing fmpy (issue 25).

fmpy's package ``__init__`` imports its simulation and util modules, hence NumPy, whichever of its modules is
imported: ~0.1-0.2 s of a ~0.4 s ``eecosim run``. :class:`Fmi2CoSimulation` is what
:class:`eecosim.engine.slaves.fmi2.Fmi2Adapter` loads an FMI 2.0 co-simulation binary with: the part of fmpy's
``fmpy.fmi2.FMU2Slave`` that the harness uses, with fmpy's behaviour where it shows --

* the library is opened from ``binaries/<platform>/<modelIdentifier><ext>`` with the process in that folder (some
  binaries resolve their dependencies from there), every function of fmpy's FMU2Slave table is looked up at
  load (the same alphabetical order, so a binary that lacks one fails with the same ``AttributeError`` naming the
  first missing symbol), with the argument and result types fmpy gives them (:data:`FUNCTIONS`;
  tests/harness/test_capi.py compares the table with fmpy's);
* a wrapper (``setupExperiment``, ``enterInitializationMode``, ...) raises :class:`FmiCallFailed` (fmpy's
  FMICallException's message and attributes) when the status is above Warning; the raw functions are in ``_functions`` (the hot path and the compiled
  kernel call them directly);
* log messages are formatted by fmpy's native logger proxy (``fmpy/logging/<platform>/logging<ext>``, opened by
  path: the variadic arguments cannot be passed to Python by ctypes), found without importing fmpy.

FMI 3.0 co-simulation and FMI 2.0 Model Exchange keep fmpy's classes (imported when such an FMU is loaded).
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import pathlib
import sys
from ctypes import (CFUNCTYPE, POINTER, Structure, byref, c_char, c_char_p, c_double, c_int, c_size_t, c_uint,
                    c_void_p)

from eecosim.engine.loader.binary import PLATFORM, SHARED_LIBRARY_EXTENSION

fmi2CallbackLoggerTYPE = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
fmi2CallbackAllocateMemoryTYPE = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
fmi2CallbackFreeMemoryTYPE = CFUNCTYPE(None, c_void_p)
fmi2StepFinishedTYPE = CFUNCTYPE(None, c_void_p, c_int)


class fmi2CallbackFunctions(Structure):
    _fields_ = [("logger", fmi2CallbackLoggerTYPE), ("allocateMemory", fmi2CallbackAllocateMemoryTYPE),
                ("freeMemory", fmi2CallbackFreeMemoryTYPE), ("stepFinished", fmi2StepFinishedTYPE),
                ("componentEnvironment", c_void_p)]


FMI2_CO_SIMULATION = 1
_P = POINTER
#: fmpy's FMU2Slave function table: name -> (argument types, result type)
FUNCTIONS = {
    "fmi2CancelStep": ([c_void_p], c_int),
    "fmi2DeSerializeFMUstate": ([c_void_p, _P(c_char), c_size_t, _P(c_void_p)], c_int),
    "fmi2DoStep": ([c_void_p, c_double, c_double, c_int], c_int),
    "fmi2EnterInitializationMode": ([c_void_p], c_int),
    "fmi2ExitInitializationMode": ([c_void_p], c_int),
    "fmi2FreeFMUstate": ([c_void_p, _P(c_void_p)], c_int),
    "fmi2FreeInstance": ([c_void_p], None),
    "fmi2GetBoolean": ([c_void_p, _P(c_uint), c_size_t, _P(c_int)], c_int),
    "fmi2GetBooleanStatus": ([c_void_p, c_int, _P(c_int)], c_int),
    "fmi2GetDirectionalDerivative": ([c_void_p, _P(c_uint), c_size_t, _P(c_uint), c_size_t, _P(c_double),
                                      _P(c_double)], c_int),
    "fmi2GetFMUstate": ([c_void_p, _P(c_void_p)], c_int),
    "fmi2GetInteger": ([c_void_p, _P(c_uint), c_size_t, _P(c_int)], c_int),
    "fmi2GetIntegerStatus": ([c_void_p, c_int, _P(c_int)], c_int),
    "fmi2GetReal": ([c_void_p, _P(c_uint), c_size_t, _P(c_double)], c_int),
    "fmi2GetRealOutputDerivatives": ([c_void_p, _P(c_uint), c_size_t, _P(c_int), _P(c_double)], c_int),
    "fmi2GetRealStatus": ([c_void_p, c_int, _P(c_double)], c_int),
    "fmi2GetStatus": ([c_void_p, c_int, _P(c_int)], c_int),
    "fmi2GetString": ([c_void_p, _P(c_uint), c_size_t, _P(c_char_p)], c_int),
    "fmi2GetStringStatus": ([c_void_p, c_int, _P(c_char_p)], c_int),
    "fmi2GetTypesPlatform": ([], c_char_p),
    "fmi2GetVersion": ([], c_char_p),
    "fmi2Instantiate": ([c_char_p, c_int, c_char_p, c_char_p, _P(fmi2CallbackFunctions), c_int, c_int], c_void_p),
    "fmi2Reset": ([c_void_p], c_int),
    "fmi2SerializeFMUstate": ([c_void_p, c_void_p, _P(c_char), c_size_t], c_int),
    "fmi2SerializedFMUstateSize": ([c_void_p, c_void_p, _P(c_size_t)], c_int),
    "fmi2SetBoolean": ([c_void_p, _P(c_uint), c_size_t, _P(c_int)], c_int),
    "fmi2SetDebugLogging": ([c_void_p, c_int, c_size_t, _P(c_char_p)], c_int),
    "fmi2SetFMUstate": ([c_void_p, c_void_p], c_int),
    "fmi2SetInteger": ([c_void_p, _P(c_uint), c_size_t, _P(c_int)], c_int),
    "fmi2SetReal": ([c_void_p, _P(c_uint), c_size_t, _P(c_double)], c_int),
    "fmi2SetRealInputDerivatives": ([c_void_p, _P(c_uint), c_size_t, _P(c_int), _P(c_double)], c_int),
    "fmi2SetString": ([c_void_p, _P(c_uint), c_size_t, _P(c_char_p)], c_int),
    "fmi2SetupExperiment": ([c_void_p, c_int, c_double, c_double, c_int, c_double], c_int),
    "fmi2Terminate": ([c_void_p], c_int),
}

_LIBC = ctypes.CDLL(None)           # the process's C library (calloc, free, dlclose)
calloc = _LIBC.calloc
calloc.argtypes, calloc.restype = [c_size_t, c_size_t], c_void_p
free = _LIBC.free
free.argtypes, free.restype = [c_void_p], None
if sys.platform.startswith("win"):   # pragma: no cover - not a platform the project runs on
    _free_library = ctypes.windll.kernel32.FreeLibrary
else:
    _free_library = _LIBC.dlclose
_free_library.argtypes = [c_void_p]


class FmiCallFailed(Exception):
    """An FMI function returned a status above Warning (fmpy's FMICallException, its message)."""

    def __init__(self, function: str, status: int):
        label = (["ok", "warning", "discard", "error", "fatal", "pending"][status] if status in range(5)
                 else "illegal return code")
        Exception.__init__(self, f"{function} failed with status {status} ({label}).")
        self.function, self.status = function, status


_PROXY = None


def logger_proxy():
    """fmpy's ``addLoggerProxy`` (formats the FMU's printf-style message before the Python logger gets it), from
    its native library opened by path; None where it cannot be found."""
    global _PROXY
    if _PROXY is None:
        _PROXY = False
        try:
            spec = importlib.util.find_spec("fmpy")     # finds the package without running its __init__
            folders = list(spec.submodule_search_locations or []) if spec is not None else []
            for folder in folders:
                lib = os.path.join(folder, "logging", PLATFORM, "logging" + SHARED_LIBRARY_EXTENSION)
                if os.path.isfile(lib):
                    fn = ctypes.CDLL(lib).addLoggerProxy
                    fn.argtypes, fn.restype = [c_void_p], None
                    _PROXY = fn
                    break
        except (ImportError, OSError, ValueError, AttributeError):
            _PROXY = False
    return _PROXY or None


def _print_message(env, instance, status, category, message) -> None:
    label = ["OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING"][status] if 0 <= status < 6 else str(status)
    print(f"[{label}] {(message or b'').decode('utf-8', 'replace')}")


_DEFAULT_CALLBACKS = None


def default_callbacks() -> fmi2CallbackFunctions:
    """fmpy's default callbacks: each message printed as ``[STATUS] text``, calloc and free of the C library."""
    global _DEFAULT_CALLBACKS
    if _DEFAULT_CALLBACKS is None:
        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(_print_message)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        proxy = logger_proxy()
        if proxy is not None:
            proxy(byref(cb))
        _DEFAULT_CALLBACKS = cb
    return _DEFAULT_CALLBACKS


class Fmi2CoSimulation:
    """One FMI 2.0 co-simulation binary, loaded, and its instance (fmpy's FMU2Slave's interface, the part the
    harness uses)."""

    def __init__(self, guid: str, unzipDirectory: str, modelIdentifier: str, instanceName: str | None = None):
        self.guid, self.modelIdentifier, self.unzipDirectory = guid, modelIdentifier, unzipDirectory
        self.instanceName = instanceName if instanceName is not None else modelIdentifier
        self.component = None
        self.callbacks = None
        library_dir = os.path.abspath(os.path.join(unzipDirectory, "binaries", PLATFORM))
        path = os.path.join(library_dir, modelIdentifier + SHARED_LIBRARY_EXTENSION)
        if not os.path.isfile(path):
            raise Exception(f"Cannot find shared library {path}.")
        work_dir = os.getcwd()
        os.chdir(library_dir)        # as fmpy: some libraries resolve their dependencies from their folder
        try:
            self.dll = ctypes.cdll.LoadLibrary(path)
        except Exception as e:
            raise Exception(f"Failed to load shared library {path}. {e}") from None
        finally:
            os.chdir(work_dir)
        self._functions: dict = {}
        try:
            for name, (argtypes, restype) in FUNCTIONS.items():   # alphabetical, as fmpy's inspect.getmembers
                fn = getattr(self.dll, name)
                fn.argtypes, fn.restype = argtypes, restype
                self._functions[name] = fn
        except AttributeError:
            self.freeLibrary()
            raise

    def _call(self, name: str, *args):
        """Call ``name``; FmiCallFailed above Warning (fmpy's ``_call``)."""
        f = self._functions[name]
        res = f(*args)
        if f.restype is c_int and res > 1:
            raise FmiCallFailed(name, res)
        return res

    def freeLibrary(self) -> None:
        _free_library(self.dll._handle)

    # the wrappers fmpy's FMU2Slave has, as it defines them
    def fmi2FreeInstance(self, c) -> None:
        self._functions["fmi2FreeInstance"](c)

    def instantiate(self, visible: bool = False, callbacks=None, loggingOn: bool = False) -> None:
        """fmi2Instantiate; ``callbacks`` default: fmpy's (messages printed, calloc/free of the C library)."""
        if callbacks is None:
            callbacks = default_callbacks()
        location = pathlib.Path(self.unzipDirectory, "resources").as_uri()
        self.callbacks = callbacks
        self.component = self._call("fmi2Instantiate", self.instanceName.encode("utf-8"), FMI2_CO_SIMULATION,
                                    self.guid.encode("utf-8"), location.encode("utf-8"), byref(callbacks),
                                    visible, loggingOn)
        if self.component is None:
            raise Exception("Failed to instantiate model")

    def freeInstance(self) -> None:
        self.fmi2FreeInstance(self.component)
        self.freeLibrary()

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        return self._call("fmi2SetupExperiment", self.component, 0 if tolerance is None else 1,
                          0.0 if tolerance is None else tolerance, startTime, 0 if stopTime is None else 1,
                          0.0 if stopTime is None else stopTime)

    def enterInitializationMode(self):
        return self._call("fmi2EnterInitializationMode", self.component)

    def exitInitializationMode(self):
        return self._call("fmi2ExitInitializationMode", self.component)

    def terminate(self):
        return self._call("fmi2Terminate", self.component)

    def reset(self):
        return self._call("fmi2Reset", self.component)

    def doStep(self, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint=True):
        return self._call("fmi2DoStep", self.component, currentCommunicationPoint, communicationStepSize,
                          1 if noSetFMUStatePriorToCurrentPoint else 0)

    def _get(self, name, ctype, vr):
        vrs = (c_uint * len(vr))(*vr)
        value = (ctype * len(vr))()
        self._call(name, self.component, vrs, len(vr), value)
        return list(value)

    def _set(self, name, ctype, vr, values):
        vrs = (c_uint * len(vr))(*vr)
        self._call(name, self.component, vrs, len(vr), (ctype * len(vr))(*values))

    def getReal(self, vr):
        return self._get("fmi2GetReal", c_double, vr)

    def getInteger(self, vr):
        return self._get("fmi2GetInteger", c_int, vr)

    def getBoolean(self, vr):
        return self._get("fmi2GetBoolean", c_int, vr)

    def getString(self, vr):
        return self._get("fmi2GetString", c_char_p, vr)

    def setReal(self, vr, value):
        self._set("fmi2SetReal", c_double, vr, value)

    def setInteger(self, vr, value):
        self._set("fmi2SetInteger", c_int, vr, value)

    def setBoolean(self, vr, value):
        self._set("fmi2SetBoolean", c_int, vr, value)

    def setString(self, vr, value):
        self._set("fmi2SetString", c_char_p, vr, [None if s is None else s.encode("utf-8") for s in value])

    def getFMUstate(self):
        state = c_void_p()
        self._call("fmi2GetFMUstate", self.component, byref(state))
        return state

    def setFMUstate(self, state) -> None:
        self._call("fmi2SetFMUstate", self.component, state)

    def freeFMUstate(self, state) -> None:
        self._call("fmi2FreeFMUstate", self.component, byref(state))

    getFMUState, setFMUState, freeFMUState = getFMUstate, setFMUstate, freeFMUstate

    def setRealInputDerivatives(self, vr, order, value) -> None:
        n = len(vr)
        self._call("fmi2SetRealInputDerivatives", self.component, (c_uint * n)(*vr), n, (c_int * n)(*order),
                   (c_double * n)(*value))
