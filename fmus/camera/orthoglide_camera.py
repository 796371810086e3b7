"""FMU slave: the Camera component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import Camera
from orthoglide.fmi import ComponentSlave


class OrthoglideCamera(ComponentSlave):
    component = Camera

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
