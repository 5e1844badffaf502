"""Fixture: a tiny slave whose output is its parameter k (default 1.0). Tests build a "twin" from a copy of this
file with another default, same module name: PythonFMU would give the twin this module's class (catalog item 17)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

K_DEFAULT = 1.0


class LoadTwin(Fmi2Slave):
    author = "eecosim tests"
    description = "output y = k"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k = K_DEFAULT
        self.y = K_DEFAULT
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.tunable))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        self.y = self.k
        return True
