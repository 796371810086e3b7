"""A pythonfmu test FMU with Integer and Boolean variables (the C probe has Reals only):
each output echoes its input, computed at the end of initialisation and of each step.
tests/test_other_exporters.py builds it to check value maps on connections."""
from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer


class ProbeEcho(Fmi2Slave):
    """Echoes an Integer and a Boolean input to outputs (the value at the step's start)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mode = 0
        self.flag = False
        self.mode_out = 0
        self.flag_out = False
        for name, causality in (("mode", Fmi2Causality.input), ("mode_out", Fmi2Causality.output)):
            self.register_variable(Integer(name, causality=causality,
                                           variability=Fmi2Variability.discrete))
        for name, causality in (("flag", Fmi2Causality.input), ("flag_out", Fmi2Causality.output)):
            self.register_variable(Boolean(name, causality=causality,
                                           variability=Fmi2Variability.discrete))

    def exit_initialization_mode(self):
        self.mode_out, self.flag_out = self.mode, self.flag

    def do_step(self, current_time, step_size):
        self.mode_out, self.flag_out = self.mode, self.flag
        return True
