"""The Orthoglide model: one source of truth for every FMU, the master and the tests.

Submodules: :mod:`.params` (the parameter set), :mod:`.kernels` (compiled kinematics,
dynamics and integrator), :mod:`.model` (the same on numpy vectors, with eqs. 7-11),
:mod:`.trajectory`, :mod:`.control`, :mod:`.components` (each co-simulation component's
behaviour, which the FMUs wrap) and :mod:`.fmi` (the shared pythonfmu adapter).
"""
from .params import Params

__all__ = ["Params"]
