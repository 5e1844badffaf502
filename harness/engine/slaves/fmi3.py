"""The FMI 3.0 co-simulation adapter of :class:`harness.engine.slaves.fmu.FmuSlave` (see :mod:`.fmi2`)."""

from __future__ import annotations

import ctypes

from fmpy.fmi3 import FMU3Slave


class Fmi3Adapter:
    major = 3
    kinds = {"Float64": "real", "Float32": "real", "Int32": "int", "Int64": "int", "Int16": "int", "Int8": "int",
             "UInt32": "int", "UInt64": "int", "UInt16": "int", "UInt8": "int", "Enumeration": "int",
             "Boolean": "bool", "String": "string"}
    ctypes = {"real": ctypes.c_double, "int": ctypes.c_int32, "bool": ctypes.c_bool}
    type_names = {"real": "Float64", "int": "Int32", "bool": "Boolean"}
    batched_reals = False
    state_functions = ("getFMUState", "setFMUState", "freeFMUState")

    def can_interpolate_inputs(self, cs) -> bool:
        return False    # FMI 3.0 has no input derivatives in co-simulation (only intermediate update)

    def might_return_early(self, cs) -> bool:
        return bool(getattr(cs, "mightReturnEarlyFromDoStep", False))

    def open(self, md, cs, unzipdir: str, name: str):
        return FMU3Slave(guid=md.instantiationToken, unzipDirectory=unzipdir, modelIdentifier=cs.modelIdentifier,
                         instanceName=name)

    def function(self, op: str, kind: str) -> str:
        return f"fmi3{op}{self.type_names[kind]}"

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
        slave._call("fmi3InstantiateCoSimulation", f.instantiate, False, True, False,
                    bool(slave.early_return_allowed and slave.might_return_early), slave._logger3)

    def enter_initialization(self, slave, start_time: float, stop_time: float | None) -> None:
        slave._call("fmi3EnterInitializationMode", slave.fmu.enterInitializationMode, None, start_time, stop_time,
                    time=start_time)

    def do_step(self, slave, t: float, h: float) -> tuple[bool, bool, float | None]:
        """(complete, terminated, time reached or last successful time) of fmi3DoStep(t, h). An early return
        (earlyReturn, not terminated) is a complete step that reached lastSuccessfulTime < t + h."""
        ev, term, early, last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double()
        no_set_prior = not getattr(slave, "may_restore_state", True)   # noSetFMUStatePriorToCurrentPoint
        ok = slave._raw("fmi3DoStep", slave.fmu.component, t, h, no_set_prior, ctypes.byref(ev), ctypes.byref(term),
                        ctypes.byref(early), ctypes.byref(last), time=t, step=h, discard_ok=True)
        if ok and not term.value:
            if early.value and t < last.value < t + h:
                return True, False, last.value
            return True, False, t + h
        return False, bool(term.value), last.value if (early.value or not ok) else t + h
