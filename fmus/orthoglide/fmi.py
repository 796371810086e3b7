"""The thin pythonfmu adapter every component FMU shares.

A slave script declares ``class X(ComponentSlave): component = SomeComponent`` and one
method of its own (pythonfmu 0.7.0 crashes on a second instance of a slave class that
defines none). This module then registers the component's variables with their units
and descriptions, adds the unit definitions and initial unknowns that pythonfmu does not
write (so that ``fmpy validate`` passes), and turns a :class:`ComponentError` into an
FMI log message at error level and a refused step (pythonfmu reports it as fmi2Discard;
any other Python exception would be fmi2Fatal).
"""
from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from . import kernel_api
from .components import ComponentModel, ComponentError, Var

from .fmi_common import (UNITS, ComponentSlaveMixin, declare_ranges, guarded_step,
                          used_units)


class _RealU(Real):
    """pythonfmu's Real with a ``unit`` attribute."""

    def __init__(self, name, unit: str, **kwargs):
        super().__init__(name, **kwargs)
        self._unit = unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        if self._unit:
            node.find("Real").set("unit", self._unit)
        return node


def _variable(v: Var, **common):
    if v.type == "Real":
        return _RealU(v.name, v.unit if v.unit in UNITS else "", **common)
    if v.type == "Integer":
        return Integer(v.name, **common)
    return String(v.name, **common)


# this module runs inside an FMU's calls: numba loaded there aborts the host at its exit
kernel_api.keep_numba_out("a pythonfmu FMU's calls")


class ComponentSlave(ComponentSlaveMixin, Fmi2Slave):
    """An FMU slave that exposes one :class:`orthoglide.components.ComponentModel`."""

    component: type[ComponentModel] = ComponentModel

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._register_component(_variable, Fmi2Causality, Fmi2Variability)

    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        declare_ranges(root, self.component.VARIABLES)
        used = used_units(self.component.VARIABLES)
        units = Element("UnitDefinitions")
        for name in used:
            u = SubElement(units, "Unit", name=name)
            SubElement(u, "BaseUnit", {k: str(e) for k, e in UNITS[name].items()})
        children = list(root)
        cosim = next(i for i, c in enumerate(children) if c.tag == "CoSimulation")
        root.insert(cosim + 1, units)
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            initial = SubElement(structure, "InitialUnknowns")
            for u in outputs:
                SubElement(initial, "Unknown", index=u.get("index"))
        return root

    # -- FMI 2.0 initialization mode: outputs computed from the current inputs/parameters --
    # A master that exchanges values in initialization mode (libcosim, ecos) reads outputs
    # before fmi2ExitInitializationMode; they must already be the initialised ones.
    _in_init = False
    _dirty = True

    def enter_initialization_mode(self):
        self._in_init = True
        self._dirty = True

    def _refresh(self):
        if self._in_init and self._dirty:
            self._dirty = False
            try:
                self.comp.initialize()
            except ComponentError:
                pass   # inputs not consistent yet (an upstream output still at its start)

    def get_real(self, vrs):
        self._refresh()
        return super().get_real(vrs)

    def get_integer(self, vrs):
        self._refresh()
        return super().get_integer(vrs)

    def get_string(self, vrs):
        self._refresh()
        return super().get_string(vrs)

    def set_real(self, vrs, values):
        super().set_real(vrs, values)
        self._dirty = True

    def set_integer(self, vrs, values):
        super().set_integer(vrs, values)
        self._dirty = True

    def set_string(self, vrs, values):
        super().set_string(vrs, values)
        self._dirty = True

    def exit_initialization_mode(self):
        self._in_init = False
        try:
            self.comp.initialize()
        except ComponentError as exc:
            self.log(str(exc), Fmi2Status.error)
            raise

    def _do_step(self, current_time: float, step_size: float) -> bool:
        if guarded_step(self, current_time, step_size, Fmi2Status.error):
            return True
        # pythonfmu turns a do_step that returns False into fmi2Discard with fmi2Terminated
        # true, the standard's words for an FMU that ends the run normally: a failure
        # (logged above, with its reason) is raised instead, which it returns as an error
        raise ComponentError(f"the step from t = {current_time:g} s failed (see the "
                             "message before)")

    def do_step(self, current_time: float, step_size: float) -> bool:
        return self._do_step(current_time, step_size)


__all__ = ["ComponentSlave", "UNITS"]
