"""Run an SSP package in libcosim or ecos and write the String outputs it names as CSV
(``time``, then ``component.variable``), for tests/test_strings.py:

    python tests/string_masters.py libcosim|ecos SSP OUT.csv STEP STEPS COMPONENT.VAR ...

master.interop.external records numbers only (and stops at an Enumeration connector that
ecos does not know as an Integer); this asks each tool for the Strings themselves, in a
process of its own as that module does (an FMU error aborts these libraries' host). libcosim
initialises in its first step, so its rows start at t = STEP; ecos's at t = 0. Not a test
module.
"""
from __future__ import annotations

import csv
import os
import sys
from pathlib import Path


def libcosim(ssp: str, step: float, steps: int, names: list[str]) -> list[list]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.ERROR)
    step_ns = round(step * 1e9)
    ex = CosimExecution.from_ssp_file(ssp, step_size=step_ns)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {i.name.decode(): i.index for i in ex.slave_infos()}
    refs = []
    for name in names:
        comp, var = name.split(".", 1)
        refs.append((index[comp], {v.name.decode(): v.reference
                                   for v in ex.slave_variables(index[comp])}[var]))
    rows = []
    for k in range(1, steps + 1):
        ex.step(1)
        rows.append([k * step_ns / 1e9, *[obs.last_string_values(i, [vr])[0].decode()
                                          for i, vr in refs]])
    return rows


def ecos(ssp: str, step: float, steps: int, names: list[str]) -> list[list]:
    import glob
    import shutil
    import tempfile

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from master.interop.external import _load_tbb

    _load_tbb()
    from ecospy import EcosLib, EcosSimulation

    pattern = str(Path(tempfile.gettempdir()) / "ecos_*")    # what ecos unpacks and leaves
    before = set(glob.glob(pattern))
    EcosLib.set_log_level("warn")
    sim = EcosSimulation(step_size=step, ssp_path=ssp)
    if not sim.init(0.0, "initialValues"):
        raise RuntimeError("ecos: initialisation failed")
    ids = [n.replace(".", "::", 1) for n in names]
    rows = [[0.0, *[sim.get_string(i) for i in ids]]]
    for k in range(1, steps + 1):
        sim.step(1)
        rows.append([k * round(step * 1e9) / 1e9, *[sim.get_string(i) for i in ids]])
    sim.terminate()
    sim.free()
    for folder in set(glob.glob(pattern)) - before:
        shutil.rmtree(folder, ignore_errors=True)
    return rows


if __name__ == "__main__":
    tool, ssp, out, step, steps, *names = sys.argv[1:]
    rows = (libcosim if tool == "libcosim" else ecos)(ssp, float(step), int(steps), names)
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *names])
        w.writerows(rows)
    sys.stdout.flush()
    os._exit(0)      # as master.interop.external: skip the libraries' exit handlers
