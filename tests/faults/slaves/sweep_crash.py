"""Fixture: fails inside do_step once the step starts at or after ``crash_at`` [s]: ``how`` = 0 calls os.abort()
(SIGABRT), 1 reads address 0 with ctypes.string_at (SIGSEGV), 2 raises RuntimeError (pythonfmu: fmi2Fatal),
3 returns False (pythonfmu: Discard with fmi2Terminated, the FMU ends the run). y = t until then."""
import ctypes
import os

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class SweepCrash(Fmi2Slave):
    author = "eecosim tests"
    description = "aborts, segfaults or raises in do_step (fault catalog #33, #19)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.crash_at = 0.5
        self.how = 0
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("crash_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Integer("how", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        if current_time >= self.crash_at - 1e-12:
            if self.how == 1:
                ctypes.string_at(0)
            if self.how == 2:
                raise RuntimeError(f"fixture failure at t = {current_time}")
            if self.how == 3:
                return False
            os.abort()
        self.y = current_time + step_size
        return True
