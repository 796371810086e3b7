"""The one pipeline every command and the Python API run a scenario through.

``simulate`` builds what is stale (a library's FMUs, in FMU mode), lets the installed
libraries prepare (compile their kernels) before the clock starts, instantiates every
component (FMI 2.0, FMI 3.0, isolated or in-process), initialises and steps them
(:func:`master.cosim.engine.run`), and ends every instance whatever happens. What the FMUs
print on standard output is kept in the result (``fmu_output``), out of the master's own.

``run_to_files`` is the one way a scenario runs into its files (``results.csv`` as the
rows come, ``summary.json`` with the installed library's figures, :func:`kinds.measure`),
or into its summary alone: the command line's ``run``, :func:`master.api.run`, ``bench``
and the sweep's workers all call it.
"""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

from . import kinds
from .scenario import Scenario


def kinds_of(scenarios) -> set[str]:
    """The library component kinds these scenarios use."""
    return {c.kind for sc in scenarios for c in sc.components if c.kind}


def prepare(lib, many: bool, report, sc, mode: str):
    """``lib.prepare`` for this run (told the scenario and the mode where it takes them:
    a library written before they were passed takes ``many`` and ``report`` only)."""
    import inspect

    params = inspect.signature(lib.prepare).parameters
    if "scenario" in params:
        return lib.prepare(many, report, scenario=sc, mode=mode)
    return lib.prepare(many, report)


def _libraries(kind_names) -> list:
    libs = []
    for name in sorted(kind_names):
        lib = kinds.library_of(name)
        if lib not in libs:
            libs.append(lib)
    return libs


def check_environment() -> None:
    """Each installed library's check of what the environment asks of it (its
    ``check_environment``, where it has one: an environment variable it reads), before a
    command writes anything; raises the library's InputError."""
    for lib in kinds.libraries():
        check = getattr(lib, "check_environment", None)
        if check is not None:
            check()


def flavoured(scenarios) -> set[tuple[str, str | None]]:
    """The (library kind, flavour) pairs these scenarios run in FMU mode."""
    return {(c.kind, c.flavour) for sc in scenarios for c in sc.components if c.kind}


def prebuild(pairs, fmu_dir: Path | None = None, report=None) -> None:
    """Build the FMUs of these (component kind, flavour) pairs that are missing or out of
    date (in ``fmu_dir``, else each library's default folder); ``report(text)`` is told
    what is built (and what cannot be, with what runs instead)."""
    pairs = sorted(pairs, key=lambda kf: (kf[0], kf[1] or ""))
    for lib in _libraries({k for k, _ in pairs}):
        where = Path(fmu_dir) if fmu_dir else lib.default_fmu_dir
        mine = [(k, f) for k, f in pairs if kinds.library_of(k) is lib]
        stale = lib.stale(mine, where)
        if stale and report:
            report(f"building {len(stale)} FMU(s) into {where}: {', '.join(stale)} ...")
        there = set(where.rglob("*.fmu")) if stale and where.is_dir() else set()
        for kind, flavour in mine:
            path = lib.fmu(kind, where, flavour, report)   # says what it cannot build
            if kind in stale and report:
                why = "its sources changed" if path in there else "not built before"
                report(f"built {path} ({why})")


def simulate(sc: Scenario, mode: str = "fmu", fmu_dir: Path | None = None, *,
             profile: bool = False, sink=None, stop=None, progress=None, report=None,
             loop: str = "auto", many: bool = False):
    """Run one checked scenario; returns the :class:`master.cosim.engine.RunResult`.

    ``mode``: ``fmu`` (through FMI) or ``in-process`` (a library's model code called
    directly); ``sink``, ``stop`` and ``progress`` are passed to
    :func:`master.cosim.engine.run` (rows as they come, a signal flag, a per-tick
    callback); ``report(text)`` hears about FMU builds; ``loop``: ``compiled`` (the
    compiled tick loop where it can run, :mod:`master.cosim.compiled`), ``auto`` (the same
    but for short runs in a process that has not loaded it) or ``python``; ``many``: this
    process makes many runs (a sweep's worker), so code that is slow to load but fast to
    run pays (the compiled loop, each library's fastest kernels)."""
    from . import engine
    from .capture import FmuStdout

    t0 = time.perf_counter()
    if many and loop == "auto":
        loop = "compiled"
    if mode == "fmu":
        prebuild(flavoured([sc]), fmu_dir, report)
    # every installed library, used by kind or not: an FMU file may be one of its FMUs
    # (an SSP package of ours), whose embedded Python must find the kernels loaded by the
    # master's main thread (first loaded inside an FMU call, numba's state can corrupt
    # the heap at exit: measured on `import` of our SSP export)
    for lib in kinds.libraries():
        prepare(lib, many, report, sc, mode)   # load kernels before the clock starts
    with FmuStdout() as cap:             # what the FMUs print goes to fmu_output.log
        instances = engine.make_instances(sc, mode, fmu_dir, report=report, stop=stop)
        res = engine.run(sc, instances, time.perf_counter() - t0, profile=profile,
                         sink=sink, stop=stop, progress=progress, mode=mode, loop=loop)
    return replace(res, fmu_output=cap.text)


def run_to_files(sc: Scenario, out: Path | None = None, mode: str = "fmu",
                 fmu_dir: Path | None = None, *, hold: str | None = None,
                 where: str = "--out", stop=None, report=None, many: bool = False,
                 loop: str = "auto", profile: bool = False, progress=None):
    """Run a checked scenario (:func:`simulate`) into ``out``'s ``results.csv`` and
    ``summary.json`` (:class:`master.cosim.results.RunFiles`: the folder checked and its
    previous run's files removed before anything loads, the rows written as they come, a
    summary that says why whatever ends the run), or, ``out`` None, into its summary
    alone; returns (result, summary). The summary's figures are the installed library's
    (:func:`kinds.measure`). ``hold``: the command that holds ``out`` for the run
    (:func:`master.cosim.outlock.hold`; None: the caller holds it); ``where`` names
    ``out`` in messages; the rest as :func:`simulate`'s."""
    from contextlib import ExitStack

    from . import outlock, results

    measure = kinds.measure()
    with ExitStack() as held:
        files = None
        if out is not None:
            if hold is not None:
                held.enter_context(outlock.hold(out, hold, where=where))
            files = held.enter_context(results.RunFiles(out, sc, where=where,
                                                        measure=measure))
        res = simulate(sc, mode, fmu_dir, profile=profile,
                       sink=files.rows if files else None, stop=stop, report=report,
                       loop=loop, many=many, progress=progress)
        return res, files.finish(res) if files else results.summary(res, measure)
