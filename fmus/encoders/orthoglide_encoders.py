"""FMU slave: the Encoders component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import Encoders
from orthoglide.fmi import ComponentSlave


class OrthoglideEncoders(ComponentSlave):
    component = Encoders

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
