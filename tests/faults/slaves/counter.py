"""Fixture: a well-behaved slave. y = gain * t, yd = u (direct feedthrough), n counts steps."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Counter(Fmi2Slave):
    author = "eecosim tests"
    description = "well-behaved fixture"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain = 1.0
        self.u = 0.0
        self.y = 0.0
        self.yd = 0.0
        self.n = 0
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Real("yd", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Integer("n", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        t = current_time + step_size
        self.y = self.gain * t
        self.yd = self.u
        self.n += 1
        return True
