"""Benchmark: real-time factor of one scenario in FMU, in-process and isolated modes.

The three modes run the same scenario ``repeat`` times each, interleaved, so that a load
on the shared machine hits them alike; the fastest run of each is reported and the ratios
are taken between them. ``isolated`` is FMU mode with every component in a process of its
own (``isolation: process``), so its difference from FMU mode is what isolation costs. A
last, profiled run of each mode gives every component's mean step cost (the profiling
itself adds a little to those figures, not to the real-time factors).
"""
from __future__ import annotations

from pathlib import Path


def bench(sc, repeat: int, fmu_dir: Path, execute) -> dict:
    from dataclasses import replace

    isolated = replace(sc, components=tuple(replace(c, isolation="process")
                                            for c in sc.components))
    runs = {"fmu": (sc, "fmu"), "in-process": (sc, "in-process"), "isolated": (isolated, "fmu")}
    if any(c.kind is None for c in sc.components):
        del runs["in-process"]                 # another tool's FMU runs through FMI only
    best: dict[str, float] = {}
    for _ in range(repeat):
        for name, (scenario, mode) in runs.items():
            res = execute(scenario, mode, fmu_dir)
            if not res.completed:
                from master.cosim.errors import RunError
                raise RunError(name, res.reason or "run failed", res.steps * sc.step)
            best[name] = min(best.get(name, float("inf")), res.wall_time_s)
    sim = sc.n_ticks * sc.step
    modes = {m: {"wall_time_s": w, "real_time_factor": sim / w} for m, w in best.items()}
    costs = {name: execute(scenario, mode, fmu_dir, profile=True).step_cost_us
             for name, (scenario, mode) in runs.items()}
    return {"modes": modes,
            "ratio": best["fmu"] / best["in-process"] if "in-process" in best else None,
            "isolation_ratio": best["isolated"] / best["fmu"], "step_cost_us": costs}
