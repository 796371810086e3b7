"""FMU slave: the SingleAxisPID component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import SingleAxisPID
from orthoglide.fmi import ComponentSlave


class OrthoglideSingleAxis(ComponentSlave):
    component = SingleAxisPID

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
