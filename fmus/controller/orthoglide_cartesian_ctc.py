"""FMU slave: the CartesianCTC component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import CartesianCTC
from orthoglide.fmi import ComponentSlave


class OrthoglideCartesianCTC(ComponentSlave):
    component = CartesianCTC

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
