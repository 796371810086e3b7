"""The pythonfmu3 adapter: one of our components as an FMI 3.0 co-simulation FMU.

The twin of :mod:`orthoglide.fmi` for FMI 3.0 (pythonfmu3): the same component class, the
same variables (Real as Float64, Integer as Int32), their units and descriptions, plus the
independent variable ``time`` that FMI 3.0 requires. A :class:`ComponentError` is logged at
error level and refuses the step.
"""
from __future__ import annotations

from pythonfmu3 import Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, Int32, String
from pythonfmu3.enums import Fmi3Status
from pythonfmu3.unit import Unit

from . import kernel_api
from .components import ComponentModel, ComponentError, Var
from .fmi_common import (UNITS, ComponentSlaveMixin, declare_ranges, guarded_step,
                          used_units)


def _variable(v: Var, **common):
    if v.type == "Real":
        return Float64(v.name, unit=v.unit if v.unit in UNITS else None, **common)
    if v.type == "Integer":
        return Int32(v.name, **common)
    return String(v.name, **common)


# this module runs inside an FMU's calls: numba loaded there aborts the host at its exit
kernel_api.keep_numba_out("a pythonfmu3 FMU's calls")


class ComponentSlave3(ComponentSlaveMixin, Fmi3Slave):
    """An FMI 3.0 slave that exposes one :class:`orthoglide.components.ComponentModel`."""

    component: type[ComponentModel] = ComponentModel

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time [s]"))
        self.register_units([Unit(name, **UNITS[name])
                             for name in used_units(self.component.VARIABLES)])
        self._register_component(_variable, Fmi3Causality, Fmi3Variability)

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        declare_ranges(root, self.component.VARIABLES, fmi3=True)
        return root

    def exit_initialization_mode(self):
        try:
            self.comp.initialize()
        except ComponentError as exc:
            self.log(str(exc), Fmi3Status.error)
            raise

    def _do_step(self, current_time: float, step_size: float) -> bool:
        ok = guarded_step(self, current_time, step_size, Fmi3Status.error)
        if ok:
            self.time = current_time + step_size
        return ok
