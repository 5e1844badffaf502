"""Fixture: a do_step that forgets ``return True`` (returns None: pythonfmu treats it as terminate)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class ForgotReturn(Fmi2Slave):
    author = "eecosim tests"
    description = "do_step without return True"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        self.y = current_time + step_size
