"""Component kinds: the components a library provides by name (``fmu: plant`` in a
scenario), described by what the core needs to check, build and run them, and nothing of
what they model.

The core finds libraries and scenario transforms through two entry-point groups, declared
by the packages that provide them (``pyproject.toml``):

- ``master.cosim.libraries``: objects with the :class:`Library` interface. This project's
  is :mod:`master.library` (the Orthoglide's components).
- ``master.cosim.transforms``: functions ``transform(raw, path) -> (raw, problems)`` that
  rewrite a scenario's dict before the core checks it; a key only a transform knows (the
  study's ``identification``) is taken out of the dict by it, and one no transform takes is
  an unknown key. This project's is :func:`master.study.identification.apply`.

:func:`register` adds a library or a transform in the running process (a notebook's own
components, a test's).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from .variables import Variable

LIBRARIES = "master.cosim.libraries"
TRANSFORMS = "master.cosim.transforms"


@dataclass(frozen=True)
class Kind:
    """One component a library provides by name."""

    name: str
    variables: Mapping[str, Variable]
    #: what is wrong with parameter values (every parameter's) for this kind stepped at
    #: step_hz in a run of stop_time s: (parameter, sentence) pairs; checked before loading
    problems: Callable[[dict, float, float], Sequence[tuple[str, str]]]
    #: in-process: a new object with the variables as attributes, ``initialize()`` and
    #: ``step(t, h)``; what it raises of ``errors`` is the component failing
    model: Callable[[], Any]
    errors: tuple[type[BaseException], ...] = ()
    #: metadata for studies: what the component is ("controller", "sensor", "plant",
    #: "trajectory", ...) and, for a sensor, its accuracy parameter (in m)
    role: str | None = None
    accuracy: str | None = None
    library: str = ""


class Library(Protocol):
    """What the core asks of a library of component kinds."""

    name: str
    #: where the library's FMUs are built when the caller gives no folder
    default_fmu_dir: Path
    #: the builds a kind's FMU comes in (a scenario's ``flavour``); the first is the default
    flavours: tuple[str, ...]

    def kinds(self) -> Mapping[str, Kind]:
        """Its kinds by name."""

    def fmu(self, kind: str, fmu_dir: Path, flavour: str | None = None,
            report=None) -> Path:
        """The FMU file of a kind in that flavour in ``fmu_dir``, built first if missing
        or stale; where the flavour cannot be had, another, and ``report(text)`` hears
        which and why."""

    def stale(self, kinds: Sequence[tuple[str, str | None]], fmu_dir: Path) -> list[str]:
        """Those of the (kind, flavour) pairs whose FMU in ``fmu_dir`` is missing or out
        of date, by kind."""

    def prepare(self, many: bool = False, report=None, scenario=None,
                mode: str = "fmu") -> str | None:
        """Work done once per process before a run's clock starts (loading or compiling
        kernels); ``many``: this process will make many runs (a sweep's worker), so the
        fastest code is worth more than the quickest to load; ``report(text)`` hears of
        slow work; ``scenario`` and ``mode``: the run it is for, when known (a library may
        skip what that run does not need). Says what it loaded."""


    # optional: ``measure(result) -> dict``, the figures a run's summary gives after its
    # status (a robot's accuracy); see :func:`measure`


_libraries: list | None = None
_transforms: list | None = None


def _load(group: str) -> list:
    from importlib.metadata import entry_points

    return [ep.load() for ep in sorted(entry_points(group=group), key=lambda e: e.name)]


def libraries() -> list:
    """The libraries installed (entry points), then those registered in this process."""
    global _libraries
    if _libraries is None:
        _libraries = _load(LIBRARIES)
    return _libraries


def transforms() -> list:
    """The scenario transforms installed, then those registered in this process."""
    global _transforms
    if _transforms is None:
        _transforms = _load(TRANSFORMS)
    return _transforms


def measure():
    """The figures a run's summary gives (``measure(result) -> dict``): those of the
    installed library that offers them (a ``measure`` attribute), or None if none does.
    Two libraries that offer different measures are an error, not a guess."""
    offered = {id(m): m for m in (getattr(lib, "measure", None) for lib in libraries())
               if m is not None}
    if len(offered) > 1:
        from .errors import MasterError

        names = [lib.name for lib in libraries() if getattr(lib, "measure", None)]
        raise MasterError(f"the component libraries {', '.join(names)} each measure runs; "
                          "a run's summary can give one library's figures")
    return next(iter(offered.values()), None)


def register(library=None, transform=None) -> None:
    """Add a library of kinds or a scenario transform to this process's."""
    if library is not None and library not in libraries():
        libraries().append(library)
        _by_name.cache = None
    if transform is not None and transform not in transforms():
        transforms().append(transform)


def _by_name() -> dict[str, tuple[Kind, Any]]:
    if _by_name.cache is None:
        table: dict[str, tuple[Kind, Any]] = {}
        for lib in libraries():
            for name, kind in lib.kinds().items():
                if name in table:
                    raise RuntimeError(f"component kind {name!r} is provided by both "
                                       f"{table[name][1].name} and {lib.name}")
                table[name] = (kind, lib)
        _by_name.cache = table
    return _by_name.cache


_by_name.cache = None


def names() -> list[str]:
    """Every kind's name."""
    return list(_by_name())


def get(name: str) -> Kind | None:
    """The kind of that name, or None."""
    found = _by_name().get(name)
    return found[0] if found else None


def library_of(name: str):
    """The library that provides a kind."""
    return _by_name()[name][1]


def with_role(role: str) -> list[str]:
    """The kinds whose metadata says they are a ``role`` (e.g. every controller)."""
    return [name for name, (kind, _) in _by_name().items() if kind.role == role]


__all__ = ["Kind", "Library", "libraries", "transforms", "register", "names", "get",
           "library_of", "with_role"]
