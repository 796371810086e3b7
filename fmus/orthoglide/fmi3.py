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

from .components import Component, ComponentError, Var
from .fmi_common import (UNITS, VERSION, accessors, description, guarded_step, used_units,
                         variability_name)


def _causality(v: Var):
    return Fmi3Causality[v.causality]


def _variability(v: Var):
    return Fmi3Variability[variability_name(v)]


class ComponentSlave3(Fmi3Slave):
    """An FMI 3.0 slave that exposes one :class:`orthoglide.components.Component`."""

    component: type[Component] = Component
    author = "orthoglide-cosim"
    version = VERSION
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = getattr(self.component, "DESCRIPTION", self.component.__doc__)
        comp = self.comp = self.component()
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       description="simulation time [s]"))
        self.register_units([Unit(name, **UNITS[name])
                             for name in used_units(self.component.VARIABLES)])
        for v in self.component.VARIABLES:
            get, put = accessors(comp, v.name)
            common = dict(causality=_causality(v), variability=_variability(v),
                          description=description(v), getter=get, setter=put)
            if v.type == "Real":
                var = Float64(v.name, unit=v.unit if v.unit in UNITS else None, **common)
            elif v.type == "Integer":
                var = Int32(v.name, **common)
            else:
                var = String(v.name, **common)
            self.register_variable(var, nested=False)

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
