"""FMU slave: the VisionCTC component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import VisionCTC
from orthoglide.fmi import ComponentSlave


class OrthoglideVisionCTC(ComponentSlave):
    component = VisionCTC

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
