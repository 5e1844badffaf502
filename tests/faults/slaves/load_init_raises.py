"""Fixture: the slave's __init__ raises at run time (not while pythonfmu builds the FMU, whose builder
instantiates the class as "dummyInstance"), so fmi2Instantiate returns NULL (catalog item 18)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class LoadInitRaises(Fmi2Slave):
    author = "eecosim tests"
    description = "raises in __init__ at run time"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = 0.0
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))
        if kwargs.get("instance_name") != "dummyInstance":
            raise RuntimeError(f"init exploded in instance {kwargs.get('instance_name')!r}")

    def do_step(self, current_time, step_size):
        return True
