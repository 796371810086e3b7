"""FMU slave: the JointCTC component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import JointCTC
from orthoglide.fmi import ComponentSlave


class OrthoglideJointCTC(ComponentSlave):
    component = JointCTC

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
