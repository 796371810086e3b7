"""A component's variable as the co-simulation core reads it, from a component library's
kind (:mod:`master.cosim.kinds`) or from an FMU's model description
(:func:`master.cosim.scenario.fmu_variables`)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Variable:
    """One variable: its FMI causality (parameter, input, output, ...), its type (Real,
    Integer, Boolean, String, ...), unit, FMI variability (fixed, tunable, continuous,
    discrete, constant), start value and the range the FMU declares (inclusive); for an
    array, its shape and its start values in a list (row-major)."""

    name: str
    causality: str
    type: str
    unit: str
    variability: str
    start: Any = None
    min: float | None = None
    max: float | None = None
    #: an FMI 3.0 array's shape (() for a scalar): the scenario names its elements
    #: ``name[i,j]`` (1-based), each a Variable of its own, and the whole array by its name
    shape: tuple[int, ...] = ()


__all__ = ["Variable"]
