"""Benchmark: real-time factor of one scenario in FMU and in-process modes.

Both modes run the same scenario ``repeat`` times each, interleaved, so that a load on the
shared machine hits both alike; the fastest run of each is reported and the ratio is taken
between the two. A last, profiled run of each mode gives every component's mean step cost
(the profiling itself adds a little to those figures, not to the real-time factors).
"""
from __future__ import annotations

from pathlib import Path


def bench(sc, repeat: int, fmu_dir: Path, execute) -> dict:
    best: dict[str, float] = {}
    for _ in range(repeat):
        for mode in ("fmu", "in-process"):
            res = execute(sc, mode, fmu_dir)
            if not res.completed:
                from .errors import RunError
                raise RunError(mode, res.reason or "run failed", res.steps * sc.step)
            best[mode] = min(best.get(mode, float("inf")), res.wall_time_s)
    sim = sc.n_ticks * sc.step
    modes = {m: {"wall_time_s": w, "real_time_factor": sim / w} for m, w in best.items()}
    costs = {m: execute(sc, m, fmu_dir, profile=True).step_cost_us for m in ("fmu", "in-process")}
    return {"modes": modes, "ratio": best["fmu"] / best["in-process"], "step_cost_us": costs}
