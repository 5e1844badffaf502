"""The FMI 3.0 co-simulation adapter of :class:`eecosim.engine.slaves.fmu.FmuSlave` (see :mod:`.fmi2`)."""

from __future__ import annotations

import ctypes

from eecosim.engine.errors import FmuStepError

MAX_EVENT_ITERATIONS = 100   # fmi3UpdateDiscreteStates calls for one event (a bound on a non-ending iteration)


_INTS = {"Int8": ctypes.c_int8, "UInt8": ctypes.c_uint8, "Int16": ctypes.c_int16, "UInt16": ctypes.c_uint16,
         "Int32": ctypes.c_int32, "UInt32": ctypes.c_uint32, "Int64": ctypes.c_int64, "UInt64": ctypes.c_uint64}
FLOAT32_MAX = 3.4028234663852886e38


def _int_range(name: str) -> tuple[int, int]:
    bits = int("".join(ch for ch in name if ch.isdigit()))
    return (0, 2 ** bits - 1) if name.startswith("U") else (-2 ** (bits - 1), 2 ** (bits - 1) - 1)


class Fmi3Adapter:
    major = 3
    #: modelDescription type -> the slave's value kind
    kinds = {"Float64": "real", "Float32": "real", **{t: "int" for t in _INTS}, "Enumeration": "int",
             "Boolean": "bool", "String": "string", "Binary": "binary"}
    #: modelDescription type -> (ctypes type of a value, the type in the FMI function names): every type its own
    #: functions (fmi3GetFloat32, fmi3GetUInt64, ...); an Enumeration is read and written as Int64
    storage = {"Float64": (ctypes.c_double, "Float64"), "Float32": (ctypes.c_float, "Float32"),
               **{t: (c, t) for t, c in _INTS.items()}, "Enumeration": (ctypes.c_int64, "Int64"),
               "Boolean": (ctypes.c_bool, "Boolean"), "String": (ctypes.c_char_p, "String"),
               "Binary": (ctypes.POINTER(ctypes.c_uint8), "Binary")}
    #: [lo, hi] of the integer types, and the largest finite Float32
    ranges = {**{t: _int_range(t) for t in _INTS}, "Enumeration": _int_range("Int64"),
              "Float32": (-FLOAT32_MAX, FLOAT32_MAX)}
    batched_reals = False
    state_functions = ("getFMUState", "setFMUState", "freeFMUState")

    def can_interpolate_inputs(self, cs) -> bool:
        return False    # FMI 3.0 has no input derivatives in co-simulation (only intermediate update)

    def might_return_early(self, cs) -> bool:
        return bool(getattr(cs, "mightReturnEarlyFromDoStep", False))

    def has_event_mode(self, cs) -> bool:
        """CoSimulation hasEventMode: the master instantiates with eventModeUsed and handles the FMU's events."""
        return bool(getattr(cs, "hasEventMode", False))

    def free_instance(self, slave) -> None:
        """fmi3FreeInstance of the slave's instance, the binary left loaded (fmpy's freeInstance also unloads it)."""
        slave._call("FreeInstance", slave.fmu.fmi3FreeInstance, slave.fmu.component)

    def open(self, md, cs, unzipdir: str, name: str):
        from fmpy.fmi3 import FMU3Slave   # imported when an FMI 3.0 FMU is loaded (it imports fmpy and NumPy)

        return FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzipdir, modelIdentifier=cs.modelIdentifier,
                         instanceName=name)

    def function(self, op: str, type_: str) -> str:
        """The FMI function that does ``op`` ("Get"/"Set") on values of the modelDescription type ``type_``."""
        return f"fmi3{op}{self.storage[type_][1]}"

    @staticmethod
    def count_args(n: int) -> tuple:
        """FMI 3.0 array get/set functions take the number of values after the array."""
        return (n,)

    @staticmethod
    def boolean(v: float) -> bool:
        return bool(v > 0.5)

    def instantiate(self, slave) -> None:
        f = slave.fmu
        # earlyReturnAllowed: what the master decided (FmuSlave.early_return_allowed, only where declared)
        slave._call("fmi3InstantiateCoSimulation", f.instantiate, False, True, bool(slave.event_mode_used),
                    bool(slave.early_return_allowed and slave.might_return_early), slave._logger3)

    def enter_initialization(self, slave, start_time: float, stop_time: float | None) -> None:
        slave._call("fmi3EnterInitializationMode", slave.fmu.enterInitializationMode, None, start_time, stop_time,
                    time=start_time)

    def exit_initialization(self, slave, t: float) -> None:
        """fmi3ExitInitializationMode; with event mode it leads to Event Mode (FMI 3.0 §4.2.5): the discrete states
        are updated, then Step Mode is entered."""
        slave._call("fmi3ExitInitializationMode", slave.fmu.exitInitializationMode, time=t)
        if slave.event_mode_used:
            slave.terminate_requested = self._update_discrete_states(slave, t)
            slave._call("fmi3EnterStepMode", slave.fmu.enterStepMode, time=t)

    def _update_discrete_states(self, slave, t: float) -> bool:
        """fmi3UpdateDiscreteStates until discreteStatesNeedUpdate is false (at most MAX_EVENT_ITERATIONS
        times); whether the FMU asked to terminate the simulation."""
        for _ in range(MAX_EVENT_ITERATIONS):
            need, terminate, *_ = slave._call("fmi3UpdateDiscreteStates", slave.fmu.updateDiscreteStates, time=t)
            if terminate:
                return True
            if not need:
                return False
        raise FmuStepError(f"fmi3UpdateDiscreteStates still reports discreteStatesNeedUpdate after "
                           f"{MAX_EVENT_ITERATIONS} iterations at t = {t!r} s (an event iteration that does not end)",
                           fmu=slave.source, instance=slave.name, function="fmi3UpdateDiscreteStates", time=t,
                           sha256=slave.sha256, log_tail=slave.log_tail())

    def _handle_event(self, slave, t: float) -> bool:
        """The FMU signalled eventHandlingNeeded at ``t``: Event Mode, the discrete states updated, Step Mode again;
        whether it asked to terminate."""
        slave._call("fmi3EnterEventMode", slave.fmu.enterEventMode, time=t)
        slave.n_events += 1
        if self._update_discrete_states(slave, t):
            return True
        slave._call("fmi3EnterStepMode", slave.fmu.enterStepMode, time=t)
        return False

    def do_step(self, slave, t: float, h: float) -> tuple[bool, bool, float | None]:
        """(complete, terminated, time reached or last successful time) of fmi3DoStep(t, h). An early return
        (earlyReturn, not terminated) is a complete step that reached lastSuccessfulTime < t + h. With event mode,
        an event the FMU signals (eventHandlingNeeded) is handled where the step ended, before this returns; a
        termination asked for there (or at initialization) is a terminated step at that time."""
        if slave.terminate_requested:
            return False, True, t
        ev, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        no_set_prior = not getattr(slave, "may_restore_state", True)   # noSetFMUStatePriorToCurrentPoint
        ok = slave._raw("fmi3DoStep", slave.fmu.component, t, h, no_set_prior, ctypes.byref(ev), ctypes.byref(term),
                        ctypes.byref(early), ctypes.byref(last), time=t, step=h, discard_ok=True)
        if ok and not term.value:
            reached = last.value if early.value and t < last.value < t + h else t + h
            if ev.value and slave.event_mode_used and self._handle_event(slave, reached):
                slave.terminate_requested = True
                return False, True, reached
            return True, False, reached
        return False, bool(term.value), last.value if (early.value or not ok) else t + h
