"""The FMI 2.0 co-simulation adapter of :class:`eecosim.engine.slaves.fmu.FmuSlave`: what differs from FMI 3.0.

An adapter maps the slave's version-independent operations onto one FMI version's functions (FMI 2.0
co-simulation: through :class:`eecosim.engine.slaves.capi.Fmi2CoSimulation`, a ctypes function table of our own,
without fmpy; Model Exchange: fmpy's FMU2Model): the type names, instantiation with its callback struct, entering
initialisation, the array get/set signatures, doStep and its Discard status inquiries, the FMU state functions.
"""

from __future__ import annotations

import ctypes
import math

from eecosim.engine.slaves.capi import (Fmi2CoSimulation, calloc, fmi2CallbackAllocateMemoryTYPE,
                                        fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                                        free, logger_proxy)

from eecosim.engine.errors import FmuLoadError

# fmi2StatusKind (FMI 2.0.2 §4.2.3)
FMI2_LAST_SUCCESSFUL_TIME = 2
FMI2_TERMINATED = 3


class Fmi2Adapter:
    major = 2
    #: modelDescription type -> the slave's value kind
    kinds = {"Real": "real", "Integer": "int", "Enumeration": "int", "Boolean": "bool", "String": "string"}
    #: modelDescription type -> (ctypes type of a value, the type in the FMI function names): an Enumeration is an
    #: Integer (fmi2GetInteger)
    storage = {"Real": (ctypes.c_double, "Real"), "Integer": (ctypes.c_int32, "Integer"),
               "Enumeration": (ctypes.c_int32, "Integer"), "Boolean": (ctypes.c_int, "Boolean"),
               "String": (ctypes.c_char_p, "String")}
    #: [lo, hi] of the integer types (the range a value must be in to be set)
    ranges = {"Integer": (-2 ** 31, 2 ** 31 - 1), "Enumeration": (-2 ** 31, 2 ** 31 - 1)}
    #: all-Real accessors are read and written with one call on the whole ctypes array (the hot path)
    batched_reals = True
    state_functions = ("getFMUstate", "setFMUstate", "freeFMUstate")

    def can_interpolate_inputs(self, cs) -> bool:
        return bool(getattr(cs, "canInterpolateInputs", False))

    def might_return_early(self, cs) -> bool:
        return False    # FMI 2.0 has no early return from doStep

    def has_event_mode(self, cs) -> bool:
        return False    # FMI 2.0 co-simulation has no event mode

    def exit_initialization(self, slave, t: float) -> None:
        slave._call("fmi2ExitInitializationMode", slave.fmu.exitInitializationMode, time=t)

    def free_instance(self, slave) -> None:
        """fmi2FreeInstance of the slave's instance, the binary left loaded (fmpy's freeInstance also unloads it)."""
        slave._call("FreeInstance", slave.fmu.fmi2FreeInstance, slave.fmu.component)

    def open(self, md, cs, unzipdir: str, name: str):
        return Fmi2CoSimulation(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=cs.modelIdentifier,
                                instanceName=name)

    def function(self, op: str, type_: str) -> str:
        """The FMI function that does ``op`` ("Get"/"Set") on values of the modelDescription type ``type_``."""
        return f"fmi2{op}{self.storage[type_][1]}"

    @staticmethod
    def count_args(n: int) -> tuple:
        """Arguments after the value array of the array get/set functions (FMI 2.0: none)."""
        return ()

    @staticmethod
    def boolean(v: float) -> int:
        return int(v > 0.5)

    def instantiate(self, slave) -> None:
        if isinstance(slave.fmu, Fmi2CoSimulation):
            types = (fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CallbackAllocateMemoryTYPE,
                     fmi2CallbackFreeMemoryTYPE)
        else:    # fmpy's FMU2Model (eecosim.engine.slaves.me): its argument types are fmpy's
            from fmpy import fmi2 as f2

            types = (f2.fmi2CallbackFunctions, f2.fmi2CallbackLoggerTYPE, f2.fmi2CallbackAllocateMemoryTYPE,
                     f2.fmi2CallbackFreeMemoryTYPE)
        cb = types[0]()
        cb.logger = types[1](slave._logger2)
        cb.allocateMemory = types[2](calloc)
        cb.freeMemory = types[3](free)
        proxy = logger_proxy()
        if proxy is not None:   # formats the printf arguments of the FMU's messages
            proxy(ctypes.byref(cb))
        slave._callbacks = cb   # kept alive as long as the instance
        try:
            slave.fmu.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:
            raise FmuLoadError(f"fmi2Instantiate of {slave.source} (instance {slave.name!r}) failed: {exc}; "
                               f"FMU log: {' | '.join(slave.log_tail(3))}") from None

    def enter_initialization(self, slave, start_time: float, stop_time: float | None) -> None:
        f = slave.fmu
        slave._call("fmi2SetupExperiment", f.setupExperiment, None, start_time, stop_time, time=start_time)
        slave._call("fmi2EnterInitializationMode", f.enterInitializationMode, time=start_time)

    def do_step(self, slave, t: float, h: float) -> tuple[bool, bool, float | None]:
        """(complete, terminated, time reached or last successful time) of fmi2DoStep(t, h)."""
        return self.step_result(slave, slave._raw("fmi2DoStep", slave.fmu.component, t, h, 1, time=t, step=h,
                                                  discard_ok=True), t, h)

    def step_result(self, slave, ok: bool, t: float, h: float) -> tuple[bool, bool, float | None]:
        """:meth:`do_step`'s answer once fmi2DoStep's status was acted on (``ok``: complete; False: Discard)."""
        if ok:
            return True, False, t + h
        terminated, last = self.discard_status(slave)
        return False, terminated, last

    def discard_status(self, slave) -> tuple[bool, float | None]:
        """(fmi2Terminated, fmi2LastSuccessfulTime) after a Discard; (False, None) where the FMU cannot tell."""
        c, fns = slave.fmu.component, slave._fns
        b, r = ctypes.c_int(0), ctypes.c_double(float("nan"))
        terminated = last = None
        try:
            if fns["fmi2GetBooleanStatus"](c, FMI2_TERMINATED, ctypes.byref(b)) == 0:
                terminated = bool(b.value)
            if fns["fmi2GetRealStatus"](c, FMI2_LAST_SUCCESSFUL_TIME, ctypes.byref(r)) == 0:
                last = r.value if math.isfinite(r.value) else None
        except (KeyError, OSError, ctypes.ArgumentError):
            pass
        return bool(terminated), last
