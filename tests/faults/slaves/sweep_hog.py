"""Fixture: allocates without bound inside do_step once the step starts at or after ``hog_at`` [s] (64 MB blocks,
each touched). A safety cap (``cap_mb``, default 4 GB) ends the run with an exception in case no memory limit
stops it first. y = t until then."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

BLOCK = 64 * 1024 * 1024


class SweepHog(Fmi2Slave):
    author = "eecosim tests"
    description = "allocates without bound in do_step (fault catalog #34)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.hog_at = 0.5
        self.cap_mb = 4096.0
        self.u = 0.0
        self.y = 0.0
        self.blocks = []
        self.register_variable(Real("hog_at", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("cap_mb", causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        if current_time >= self.hog_at - 1e-12:
            while len(self.blocks) * BLOCK < self.cap_mb * 1024 * 1024:
                self.blocks.append(bytearray(BLOCK))
            raise RuntimeError(f"allocated {self.cap_mb} MB without hitting a memory limit")
        self.y = current_time + step_size
        return True
