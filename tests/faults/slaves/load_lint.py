"""Fixture: a slave whose do_step can return None (a bare ``return`` and a path falling off the end); PythonFMU
takes that as 'terminate'. preflight_fmu's lint warns about both."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class LoadLint(Fmi2Slave):
    author = "eecosim tests"
    description = "do_step may return None"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))

    def do_step(self, current_time, step_size):
        if step_size <= 0:
            return
        self.y = current_time + step_size
