"""FMU slave: the TrajectorySource component of :mod:`orthoglide.components` behind FMI 2.0."""
from orthoglide.components import TrajectorySource
from orthoglide.fmi import ComponentSlave


class OrthoglideTrajectory(ComponentSlave):
    component = TrajectorySource

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
