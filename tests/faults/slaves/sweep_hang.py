"""Fixture: loops forever inside do_step once the step starts at or after ``hang_at`` [s]; y = t until then.

The loop waits (a blocked FMU: a deadlock, a socket that never answers) rather than spins: the sweep's timeout
kills either alike (tests/faults/test_isolation.py covers a spinning one), and a spinning fixture would cost the
suite the whole timeout in CPU time."""
import time

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SweepHang(Fmi2Slave):
    author = "eecosim tests"
    description = "hangs in do_step (fault catalog #32)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.hang_at = 0.5
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("hang_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        if current_time >= self.hang_at - 1e-12:
            while True:  # never returns
                time.sleep(0.05)
        self.y = current_time + step_size
        return True
