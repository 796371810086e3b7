"""What the FMI 2.0 (pythonfmu) and FMI 3.0 (pythonfmu3) adapters share, with neither
imported: units, the mapping of our variables' causality and variability by name, their
accessors, their descriptions, and the step that turns a ComponentError into a refusal."""
from __future__ import annotations

from .components import ComponentError, Var

#: SI base-unit exponents of every unit the components use (FMI BaseUnit)
UNITS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "rad": {"rad": 1},
    "px": {},                   # a pixel count (the image camera's focal length, windows)
    "1": {},
}

VERSION = "0.1.0"


def variability_name(v: Var) -> str:
    """The FMI variability of a component's variable, the one rule (the FMUs' model
    descriptions and the master's library both use it): a parameter is fixed, a Real
    is continuous, any other is discrete."""
    if v.causality == "parameter":
        return "fixed"
    return "continuous" if v.type == "Real" else "discrete"


def description(v: Var) -> str:
    return f"{v.description} [{v.unit}]" if v.unit else v.description


def accessors(comp, name: str):
    """(getter, setter) of one variable, kept as an attribute of the component object, or,
    for a compiled component's input or output (a :class:`orthoglide.components.Slot`),
    in its array of values, reached directly (a few hundred ns less a value)."""
    import functools

    slot = getattr(type(comp), name, None)
    if getattr(slot, "array", None) is not None:
        values = getattr(comp, slot.array)
        get = functools.partial(values.__getitem__, slot.index)
        if slot.integer:
            raw = get

            def get():
                return int(raw())
        return get, functools.partial(values.__setitem__, slot.index)

    def get():
        return getattr(comp, name)

    def put(value):
        setattr(comp, name, value)

    return get, put


def declare_ranges(root, variables, fmi3: bool = False) -> None:
    """Write each variable's range (Var.min, Var.max) into the model description ``root``
    as the FMI min and max attributes, which the libraries do not write."""
    ranged = {v.name: v for v in variables if v.min is not None or v.max is not None}
    for node in root.find("ModelVariables"):
        v = ranged.get(node.get("name"))
        if v is None:
            continue
        target = node if fmi3 else node[0]         # FMI 2.0: the <Real>/<Integer> child
        for attr in ("min", "max"):
            value = getattr(v, attr)
            if value is not None:
                target.set(attr, repr(float(value)) if v.type == "Real" else str(int(value)))


def used_units(variables) -> list[str]:
    return sorted({v.unit for v in variables if v.type == "Real" and v.unit in UNITS})


def guarded_step(slave, current_time: float, step_size: float, error_status) -> bool:
    """Step the slave's component; a failure is logged at error level and refuses the step
    (pythonfmu reports it as a discarded step) instead of killing the host."""
    try:
        slave.comp.step(current_time, step_size)
    except ComponentError as exc:
        slave.log(str(exc), error_status)
        return False
    except Exception as exc:  # an unexpected failure: report it, do not kill the host
        slave.log(f"{type(exc).__name__}: {exc}", error_status)
        return False
    return True


class ComponentSlaveMixin:
    """The FMI-version-independent half of our slave classes: which component, its
    identity, and the registration of its variables through the library's own types."""

    component = None
    author = "orthoglide-cosim"
    version = VERSION
    license = "MIT"

    def _register_component(self, make_var, causality, variability) -> None:
        """Create the component and register its variables; ``make_var(v, **common)``
        builds one library variable, ``causality``/``variability`` map names to enums."""
        self.description = getattr(self.component, "DESCRIPTION", self.component.__doc__)
        comp = self.comp = self.component()
        for v in self.component.VARIABLES:
            get, put = accessors(comp, v.name)
            common = dict(causality=causality[v.causality],
                          variability=variability[variability_name(v)],
                          description=description(v), getter=get, setter=put)
            self.register_variable(make_var(v, **common), nested=False)
