"""This project's component library: the Orthoglide's plant, sensors, trajectory source and
controllers (:mod:`orthoglide.components`) as component kinds of the co-simulation core
(:mod:`master.cosim.kinds`), each built into its FMU by :mod:`master.library.build`.

Registered with the core by the entry point ``orthoglide`` of the group
``master.cosim.libraries`` (``pyproject.toml``); the core never imports this package.
"""
from __future__ import annotations

from pathlib import Path

from master.cosim.kinds import Kind
from master.cosim.scenario import Variable

from . import build


def _variables(cls) -> dict[str, Variable]:
    out = {}
    for v in cls.VARIABLES:
        variability = ("fixed" if v.causality == "parameter"
                       else "continuous" if v.type == "Real" else "discrete")
        out[v.name] = Variable(v.name, v.causality, v.type, v.unit, variability, v.start,
                               v.min, v.max)
    return out


class Orthoglide:
    """The library object the core reads (:class:`master.cosim.kinds.Library`)."""

    name = "orthoglide"
    default_fmu_dir: Path = build.DEFAULT_OUT

    def __init__(self) -> None:
        self._kinds: dict[str, Kind] | None = None

    def kinds(self) -> dict[str, Kind]:
        if self._kinds is None:
            from orthoglide.components import KINDS, ComponentError

            self._kinds = {
                name: Kind(name, _variables(cls), cls.problems, cls, (ComponentError,),
                           cls.ROLE, cls.ACCURACY, self.name)
                for name, cls in KINDS.items()}
        return self._kinds

    def fmu(self, kind: str, fmu_dir: Path) -> Path:
        return build.build(kind, fmu_dir)[0]

    def stale(self, kinds, fmu_dir: Path) -> list[str]:
        return [k for k in build.SOURCES if k in kinds and not build.is_fresh(k, fmu_dir)]

    def prepare(self, many: bool = False, report=None) -> str:
        from orthoglide import kernel_api

        # few runs: the kernels' machine code (no numba to load); many: numba's
        # dispatchers (about 1 us faster a call, once numba's 0.5 s of loading is paid)
        return kernel_api.load("numba" if many else "native", None if many else report)


LIBRARY = Orthoglide()


def default_metrics(raw: dict, path: Path) -> tuple[dict, list[str]]:
    """A scenario transform: a system with components named ``trajectory`` and ``plant``
    and no ``metrics`` key measures the plant's pose against the trajectory's, over the
    whole run (``metrics: null`` turns it off)."""
    comps = raw.get("components")
    if "metrics" not in raw and isinstance(comps, dict) and {"trajectory", "plant"} <= set(comps):
        raw = {**raw, "metrics": {"reference": "trajectory.{x,y,z}",
                                  "actual": "plant.{x,y,z}"}}
    return raw, []
