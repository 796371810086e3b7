"""FMU slave: the ImageCamera component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import ImageCamera
from orthoglide.fmi import ComponentSlave


class OrthoglideCameraImage(ComponentSlave):
    component = ImageCamera

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
