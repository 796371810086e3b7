"""FMU slave: the Encoders component of :mod:`orthoglide.components` behind FMI 3.0.

(pythonfmu3's builder finds the slave class by looking for ``Fmi3Slave`` among its bases
in the script's text, hence the explicit, redundant base.)
"""
from pythonfmu3 import Fmi3Slave

from orthoglide.components import Encoders
from orthoglide.fmi3 import ComponentSlave3


class OrthoglideEncodersFmi3(ComponentSlave3, Fmi3Slave):
    component = Encoders

    def do_step(self, current_time, step_size):
        return self._do_step(current_time, step_size)
