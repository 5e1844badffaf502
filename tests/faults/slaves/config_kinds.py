"""Fixture: one variable of every kind, causality and variability the configuration checks tell apart.

y = gain * u + k (Real, feeds u through); n counts steps (Integer); flag = b_in (Boolean); i_out = i_in;
k2 = 2 k (calculated parameter); c is a constant; ratio is declared in [0, 1].
"""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String


class BoundedReal(Real):
    """A Real with min/max in the modelDescription (pythonfmu 0.7 writes neither)."""

    def __init__(self, name, lo, hi, **kwargs):
        super().__init__(name, **kwargs)
        self.lo, self.hi = lo, hi

    def to_xml(self):
        el = super().to_xml()
        el.find("Real").set("min", repr(self.lo))
        el.find("Real").set("max", repr(self.hi))
        return el


class ConfigKinds(Fmi2Slave):
    author = "eecosim tests"
    description = "variables of every kind for the configuration checks"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.gain, self.mode, self.enabled, self.label = 2.0, 1.0, 1, True, "a"
        self.k2, self.c = 4.0, 3.0
        self.u, self.i_in, self.b_in = 0.0, 0, False
        self.y, self.n, self.flag, self.i_out, self.ratio = 0.0, 0, False, 0, 0.5
        P, F, T = Fmi2Causality.parameter, Fmi2Variability.fixed, Fmi2Variability.tunable
        self.register_variable(Real("k", causality=P, variability=F))
        self.register_variable(Real("gain", causality=P, variability=T))
        self.register_variable(Integer("mode", causality=P, variability=T))
        self.register_variable(Boolean("enabled", causality=P, variability=T))
        self.register_variable(String("label", causality=P, variability=F))
        self.register_variable(Real("k2", causality=Fmi2Causality.calculatedParameter, variability=F,
                                    initial="calculated"))
        self.register_variable(Real("c", causality=Fmi2Causality.local, variability=Fmi2Variability.constant,
                                    initial="exact"))
        self.register_variable(BoundedReal("ratio", 0.0, 1.0, causality=P, variability=T))
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Integer("i_in", causality=Fmi2Causality.input))
        self.register_variable(Boolean("b_in", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Integer("n", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Boolean("flag", causality=Fmi2Causality.output, initial="exact"))
        self.register_variable(Integer("i_out", causality=Fmi2Causality.output, initial="exact"))

    def exit_initialization_mode(self):
        self.k2 = 2.0 * self.k

    def do_step(self, current_time, step_size):
        self.y = self.gain * self.u + self.k
        self.n += 1
        self.flag = bool(self.b_in)
        self.i_out = int(self.i_in)
        return True
