"""FMU slave: the Plant component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import Plant
from orthoglide.fmi import ComponentSlave


class OrthoglidePlant(ComponentSlave):
    component = Plant

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
