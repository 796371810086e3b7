"""Run an SSP package in another master, libcosim (libcosimpy) or ecos (ecospy), and write
its outputs as our results.csv: ``time``, then ``component.variable``.

    python -m master.interop.external libcosim|ecos SSP OUT.csv --step H --steps N

It runs in its own process on purpose: an FMU error aborts these libraries' host process,
and pythonfmu FMUs share ``sys.modules``, so a process that has imported our model package
would run every FMU on that copy instead of the one each FMU carries. This module imports
neither ``orthoglide`` nor the rest of ``master``.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

_SSD = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}


def outputs(ssp: Path) -> list[tuple[str, str, str]]:
    """(component, variable, type) of every output connector of the package."""
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    out = []
    for comp in root.iterfind(".//ssd:Component", _SSD):
        for con in comp.iterfind("ssd:Connectors/ssd:Connector", _SSD):
            if con.get("kind") == "output":
                out.append((comp.get("name"), con.get("name"), con[0].tag.split("}")[1]))
    return out


def _time(k: int, step: float) -> float:
    """Communication point k as libcosim computes it: integer nanoseconds to seconds (the
    same double as our master's k / rate_hz when the step is whole nanoseconds)."""
    return k * round(step * 1e9) / 1e9


def run_libcosim(ssp: Path, step: float, steps: int) -> tuple[list[str], list[list]]:
    from ctypes import POINTER, c_double, c_int, c_int64, c_size_t, c_uint32

    from libcosimpy.CosimEnums import CosimVariableCausality, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy._internal import libcosimc, wrap_function

    step_ns = round(step * 1e9)               # libcosim's time is integer nanoseconds
    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    # step 0 = the values after initialisation; without a buffer size libcosim keeps only
    # the last 10,000 samples of each series
    ts = CosimObserver.create_time_series(buffer_size=steps + 1)
    ex.add_observer(ts)
    cols = []
    for name, idx in index.items():
        for v in ex.slave_variables(idx):
            if CosimVariableCausality(v.causality) == CosimVariableCausality.OUTPUT:
                typ = CosimVariableType(v.type)
                if typ in (CosimVariableType.REAL, CosimVariableType.INTEGER):
                    cols.append((f"{name}.{v.name.decode()}", idx, v.reference, typ))
                    ts.start_time_series(idx, v.reference, typ)
    if not ex.simulate_until(steps * step_ns):
        raise RuntimeError("libcosim: the simulation failed")

    def samples(idx, vr, typ):
        # libcosimpy's own wrapper drops a real sample when step 0 is included: call the C
        # function and use the count it returns
        ctype = c_double if typ == CosimVariableType.REAL else c_int
        fn = wrap_function(lib=libcosimc(), funcname="cosim_observer_slave_get_real_samples"
                           if ctype is c_double else "cosim_observer_slave_get_integer_samples",
                           argtypes=[POINTER(CosimObserver), c_int, c_uint32, c_int64, c_size_t,
                                     ctype * (steps + 1), c_int64 * (steps + 1),
                                     c_int64 * (steps + 1)], restype=c_int64)
        vals, st, tm = (ctype * (steps + 1))(), (c_int64 * (steps + 1))(), \
            (c_int64 * (steps + 1))()
        n = fn(ts.ptr(), idx, vr, 0, steps + 1, vals, st, tm)
        if n < 0:
            raise RuntimeError("libcosim: cannot read the samples")
        by_step = dict(zip(st[:n], vals[:n]))
        row, last = [], None
        for k in range(steps + 1):               # a slower component holds its last value
            last = by_step.get(k, last)
            row.append(last)
        return row

    series = [samples(idx, vr, typ) for _, idx, vr, typ in cols]
    rows = [[_time(k, step), *[s[k] for s in series]] for k in range(steps + 1)]
    return [c[0] for c in cols], rows


def _load_tbb() -> None:
    """ecospy's library needs Intel TBB (libtbb.so.12). The pip package ``tbb`` installs it
    into the environment's ``lib/``, which the dynamic loader does not search: load it by
    its path, globally, before ecospy is imported (the system's copy, if any, serves too)."""
    import ctypes
    import sys

    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        lib = Path(prefix) / "lib" / "libtbb.so.12"
        if lib.is_file():
            ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
            return


def run_ecos(ssp: Path, step: float, steps: int) -> tuple[list[str], list[list]]:
    _load_tbb()
    from ecospy import EcosLib, EcosSimulation

    import glob
    import shutil
    import tempfile

    # an Enumeration output is read as the Integer FMI exchanges it as (its item's value)
    cols = [(f"{c}.{v}", f"{c}::{v}", t) for c, v, t in outputs(ssp)
            if t in ("Real", "Integer", "Enumeration")]
    # ecos unpacks the package into the temporary folder and leaves it there: note what
    # is there now, to remove what it adds
    pattern = str(Path(tempfile.gettempdir()) / "ecos_*")
    before = set(glob.glob(pattern))
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp))
    # ecos applies a parameter set only when its name is given here
    if not sim.init(0.0, "initialValues"):
        raise RuntimeError("ecos: initialisation failed")

    def read():
        return [sim.get_real(i) if t == "Real" else sim.get_integer(i) for _, i, t in cols]

    rows = [[0.0, *read()]]
    for k in range(steps):
        sim.step(1)
        rows.append([_time(k + 1, step), *read()])   # ecos accumulates its clock: use ours
    sim.terminate()
    sim.free()
    for folder in set(glob.glob(pattern)) - before:
        shutil.rmtree(folder, ignore_errors=True)
    return [c[0] for c in cols], rows


def time_stepping(tool: str, ssp: Path, step: float, steps: int) -> float:
    """Seconds the tool takes to step the package ``steps`` times, nothing recorded (its
    own cost per tick, for ``bench``): libcosim's ``simulate_until`` in one call; ecos one
    ``step(1)`` at a time from Python, as it is driven here."""
    import time

    if tool == "libcosim":
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

        step_ns = round(step * 1e9)
        log_output_level(CosimLogLevel.WARNING)
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
        t0 = time.perf_counter()
        if not ex.simulate_until(steps * step_ns):
            raise RuntimeError("libcosim: the simulation failed")
        return time.perf_counter() - t0
    _load_tbb()
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=step, ssp_path=str(ssp))
    if not sim.init(0.0, "initialValues"):
        raise RuntimeError("ecos: initialisation failed")
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step(1)
    wall = time.perf_counter() - t0
    sim.terminate()
    sim.free()
    return wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m master.interop.external")
    ap.add_argument("tool", choices=["libcosim", "ecos"])
    ap.add_argument("ssp", type=Path)
    ap.add_argument("out", type=Path, help="results.csv to write (with --time: unused)")
    ap.add_argument("--step", type=float, required=True)
    ap.add_argument("--steps", type=int, required=True)
    ap.add_argument("--time", action="store_true",
                    help="print the seconds the stepping takes, record nothing")
    a = ap.parse_args(argv)
    if a.time:
        print(time_stepping(a.tool, a.ssp, a.step, a.steps))
        sys.stdout.flush()
        os._exit(0)
    run = run_libcosim if a.tool == "libcosim" else run_ecos
    names, rows = run(a.ssp, a.step, a.steps)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *names])
        w.writerows(rows)
    sys.stdout.flush()
    # ecos with pythonfmu FMUs: glibc aborted at exit in about one run in three (inside an
    # exit handler, after the results were written); skip the exit handlers
    os._exit(0)


if __name__ == "__main__":
    main()
