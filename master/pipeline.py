"""The one pipeline every command and the Python API run a scenario through.

``simulate`` builds what is stale (our FMUs, in FMU mode), loads or compiles the model's
kernels before the clock starts, instantiates every component (FMI 2.0, FMI 3.0, isolated or
in-process), initialises and steps them (:func:`master.engine.run`), and ends every
instance whatever happens. What the FMUs print on standard output is kept in the result
(``fmu_output``), out of the master's own.
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from . import build as fmu_build
from .scenario import Scenario


def kinds_of(scenarios) -> set[str]:
    """Our component kinds these scenarios use."""
    return {c.kind for sc in scenarios for c in sc.components if c.kind}


def prebuild(kinds, fmu_dir: Path, report=None) -> None:
    """Build the FMUs of these component kinds that are missing or out of date;
    ``report(text)`` is told what is built."""
    stale = [k for k in fmu_build.SOURCES if k in kinds and not fmu_build.is_fresh(k, fmu_dir)]
    if stale:
        if report:
            report(f"building {len(stale)} FMU(s) into {fmu_dir}: {', '.join(stale)} ...")
        for kind, path, built in fmu_build.build_all(fmu_dir, stale):
            if built and report:
                report(f"built {path} (its sources changed)")


def simulate(sc: Scenario, mode: str = "fmu", fmu_dir: Path | None = None, *,
             profile: bool = False, sink=None, stop=None, progress=None, report=None):
    """Run one checked scenario; returns the :class:`master.engine.RunResult`.

    ``mode``: ``fmu`` (through FMI) or ``in-process`` (the same model code called
    directly); ``sink``, ``stop`` and ``progress`` are passed to :func:`master.engine.run`
    (rows as they come, a signal flag, a per-tick callback); ``report(text)`` hears about
    FMU builds."""
    from orthoglide import kernels

    from . import engine
    from .capture import FmuStdout

    fmu_dir = Path(fmu_dir) if fmu_dir else fmu_build.DEFAULT_OUT
    t0 = time.perf_counter()
    if mode == "fmu":
        prebuild(kinds_of([sc]), fmu_dir, report)
    kernels.warm_up()                    # compile or load the kernels before the clock starts
    with FmuStdout() as cap:             # what the FMUs print goes to fmu_output.log
        instances = engine.make_instances(sc, mode, fmu_dir)
        res = engine.run(sc, instances, time.perf_counter() - t0, profile=profile,
                         sink=sink, stop=stop, progress=progress)
    return replace(res, fmu_output=cap.text)
