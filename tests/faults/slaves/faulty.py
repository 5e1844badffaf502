"""Fixture: y = t (and u passed through to yd) until t_fault [s]; from then on the fault chosen by ``mode``.

mode 0 none, 1 raise RuntimeError in do_step, 2 do_step returns False, 3 a Warning logged every step
(from the start), 4 y = NaN (0/0 guarded), 5 y = +inf, 6 y = 10 (above the max that a test declares),
7 log an Error and return False (what an adapter that refuses a bad input does under pythonfmu).
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class Faulty(Fmi2Slave):
    author = "eecosim tests"
    description = "fault-injection fixture"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 0
        self.t_fault = 0.37
        self.u = 0.0
        self.y = 0.0
        self.yd = 0.0
        self.register_variable(Integer("mode", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("t_fault", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Real("yd", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        if self.mode == 3:
            self.log(f"fixture warning at t = {current_time:.6g}", status=Fmi2Status.warning)
        if t > self.t_fault + 1e-12:
            if self.mode == 1:
                raise RuntimeError(f"injected failure in do_step at t = {current_time:.6g}")
            if self.mode == 2:
                return False
            if self.mode == 4:
                zero = 0.0
                self.y = zero / zero if zero else math.nan
                return True
            if self.mode == 5:
                self.y = math.inf
                return True
            if self.mode == 6:
                self.y = 10.0
                return True
            if self.mode == 7:
                self.log("expected mass m > 0 kg but was -1 (variable 'm')", status=Fmi2Status.error)
                return False
        self.y = t
        self.yd = self.u
        return True
