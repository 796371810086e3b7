"""Benchmark: real-time factor of one scenario in each flavour of our FMUs and each mode.

The configurations (FMU mode with the standalone FMI 2.0 FMUs, the standalone FMI 3.0
ones and the pythonfmu ones; in-process; isolated: FMU mode with the standalone FMI 2.0
FMUs each in a process of its own) run the same scenario ``repeat`` times each,
interleaved, so that a load on the shared machine hits them alike, as a sweep's workers
run them (the compiled loop where it can run, numba's kernels); the fastest run of each
is reported and the ratios are taken between them. A last, profiled run of each gives
every component's mean step cost, from its inputs set to its outputs read (by the cycle
counter in the compiled loop, from Python in the Python loop; the profiling adds a little
to those figures, not to the real-time factors).
"""
from __future__ import annotations

from pathlib import Path


#: the configurations :func:`bench` runs: name -> (flavour or None, mode, isolated)
CONFIGURATIONS = {
    "native FMU (FMI 2.0)": ("native", "fmu", False),
    "native FMU (FMI 3.0)": ("native-fmi3", "fmu", False),
    "pythonfmu FMU": ("pythonfmu", "fmu", False),
    "in-process": (None, "in-process", False),
    "isolated (native FMI 2.0)": ("native", "fmu", True),
}


def configured(sc, name: str):
    """The scenario as configuration ``name`` of :data:`CONFIGURATIONS` runs it."""
    from dataclasses import replace

    flavour, mode, isolated = CONFIGURATIONS[name]
    foreign = any(c.kind is None for c in sc.components)
    s = sc.with_flavour(flavour) if flavour and not foreign else sc
    if isolated:
        s = replace(s, components=tuple(replace(c, isolation="process")
                                        for c in s.components))
    return s


def bench(sc, repeat: int, fmu_dir: Path, report=None) -> dict:
    """The real-time factor of ``sc`` in every configuration (best of ``repeat``), each
    component's step cost in each, run as a sweep's worker runs (``report(text)`` hears of
    FMU builds)."""
    from master.cosim.pipeline import simulate

    runs = {}
    foreign = any(c.kind is None for c in sc.components)
    for name, (flavour, mode, isolated) in CONFIGURATIONS.items():
        if foreign and (mode == "in-process" or flavour not in (None, "native")):
            continue                  # another tool's FMU runs through FMI, as it is
        runs[name] = (configured(sc, name), mode)
    best: dict[str, float] = {}
    for _ in range(repeat):
        for name, (scenario, mode) in runs.items():
            # as a sweep's workers run it: the compiled loop and numba's kernels (a lone
            # short run takes the Python loop and the kernels' machine code rather than
            # load them: see master.cosim.compiled and orthoglide.kernel_api)
            res = simulate(scenario, mode, fmu_dir, many=True, report=report)
            if not res.completed:
                from master.cosim.errors import RunError
                raise RunError(name, res.reason or "run failed", res.steps * sc.step)
            best[name] = min(best.get(name, float("inf")), res.wall_time_s)
    sim = sc.n_ticks * sc.step
    modes = {m: {"wall_time_s": w, "real_time_factor": sim / w} for m, w in best.items()}
    costs, loops = {}, {}
    for name, (scenario, mode) in runs.items():
        res = simulate(scenario, mode, fmu_dir, profile=True, many=True, report=report)
        costs[name], loops[name] = res.step_cost_us, res.loop
    first = next(iter(best))
    return {"modes": modes, "reference": first, "loops": loops,
            "ratio": {m: best[m] / best[first] for m in best}, "step_cost_us": costs}


def setup_costs(sc, mode: str, fmu_dir: Path, repeat: int = 20) -> dict:
    """What one run costs besides its stepping loop, in this process (after a first run,
    as in a sweep's worker), in ms, the median of ``repeat`` runs: resolving the scenario
    from its dict (the checks, the identification draw), everything ``simulate`` does
    outside the loop (instantiation, initialisation, the result arrays) and the accuracy
    figures; and the loop itself."""
    import statistics
    import time

    from master.cosim import scenario
    from master.cosim.pipeline import simulate
    from master.study import metrics

    # as a sweep's worker runs them (master.study.sweep.run_one): many runs
    simulate(sc, mode, fmu_dir, many=True)
    parts: dict[str, list[float]] = {"resolve": [], "setup": [], "loop": [], "metrics": []}
    flavour = sc.flavours[0] if len(sc.flavours) == 1 else None
    for _ in range(repeat):
        t0 = time.perf_counter()
        again = scenario.from_dict(sc.spec, sc.path)
        if flavour:
            again = again.with_flavour(flavour)
        t1 = time.perf_counter()
        res = simulate(again, mode, fmu_dir, many=True)
        t2 = time.perf_counter()
        metrics.summary(res)
        t3 = time.perf_counter()
        parts["resolve"].append(t1 - t0)
        parts["setup"].append(t2 - t1 - res.wall_time_s)
        parts["loop"].append(res.wall_time_s)
        parts["metrics"].append(t3 - t2)
    return {k: 1e3 * statistics.median(v) for k, v in parts.items()}


def warm_up_s() -> float:
    """Seconds a fresh worker process spends importing the model and loading its compiled
    kernels from the cache (paid once per worker)."""
    import subprocess
    import sys

    code = ("import time; t = time.perf_counter(); from orthoglide import kernels; "
            "kernels.warm_up(); print(time.perf_counter() - t)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return float(done.stdout.strip().splitlines()[-1])


def throughput(sc, configurations, runs: int, workers: int, fmu_dir: Path) -> dict:
    """Runs per second of the scenario (seeds 0, 1, ...) over ``workers`` local Dask
    workers, per configuration (:data:`CONFIGURATIONS`), from the first submission to the
    last result (a run's cost as in a sweep: the scenario resolved from its dict in the
    worker, run, summarised), over all of them (each worker's first run loads the
    kernels) and over the second half of the results (the steady rate); and the
    cluster's start-up, paid once per sweep."""
    from master.study import sweep

    out = {}
    for name in configurations:
        flavour, mode, _ = CONFIGURATIONS[name]
        items = []
        for seed in range(runs):
            raw = dict(sc.spec)
            raw["seed"] = seed
            if flavour:
                raw["flavour"] = flavour
            items.append(sweep.Run((("seed", str(seed)),), seed, raw, str(sc.path)))
        sw = sweep.Sweep(Path(sc.path), sc.name, {}, items, [], {}, mode, [], 1)
        clock: dict = {}
        rows = sweep.run_on_dask(sw, fmu_dir, None, workers, None, mode, clock=clock)
        failed = [r for r in rows if not r.get("completed")]
        if failed:
            from master.cosim.errors import RunError

            raise RunError(sc.name, failed[0].get("reason") or "run failed", 0.0)
        ends = sorted(clock["ends"])
        half = len(ends) // 2
        steady = (len(ends) - half) / (ends[-1] - ends[half - 1]) \
            if half and ends[-1] > ends[half - 1] else None
        out[name] = {"runs": runs, "workers": workers, "runs_per_s": runs / clock["runs_s"],
                     "steady_runs_per_s": steady, "runs_s": clock["runs_s"],
                     "cluster_s": clock["cluster_s"]}
    return out


def overhead(fmu: Path, ticks: int = 20_000, rate_hz: float = 1000.0, copies: int = 4,
             repeat: int = 3, work: Path | None = None) -> dict:
    """A master's own cost per tick: ``copies`` instances of one FMU, no connections, for
    ``ticks`` ticks at ``rate_hz``, in our master (compiled loop and Python loop) and, when
    they are installed, in ecos and libcosim on the same system exported as SSP (each in a
    process of its own, stepping timed without loading). The best of ``repeat`` runs each,
    in us per tick, interleaved so that a load on the machine hits them alike."""
    import subprocess
    import sys
    import tempfile
    from importlib.util import find_spec

    import yaml

    from master.cosim import scenario
    from master.cosim.pipeline import simulate
    from master.interop import ssp

    work = Path(work or tempfile.mkdtemp(prefix="overhead-"))
    raw = {"name": f"{copies}x_{Path(fmu).stem}", "stop_time": ticks / rate_hz,
           "rate_hz": rate_hz, "components": {f"m{i}": {"fmu": str(Path(fmu).resolve())}
                                              for i in range(copies)}}
    path = work / "system.yaml"
    path.write_text(yaml.safe_dump(raw))
    sc = scenario.load(path)
    package = ssp.export(sc, work / "system.ssp")
    tools = [t for t, mod in (("ecos", "ecospy"), ("libcosim", "libcosimpy"))
             if find_spec(mod) is not None]
    best: dict[str, float] = {}
    failed: dict[str, str] = {}          # tool -> why it could not run the system
    for _ in range(repeat):
        for loop in ("compiled", "python"):
            res = simulate(sc, "fmu", loop=loop)
            if not res.completed:
                from master.cosim.errors import RunError

                raise RunError(sc.name, res.reason or "run failed", res.steps * sc.step)
            name = "ours, compiled loop" if res.loop == "compiled" else "ours, Python loop"
            best[name] = min(best.get(name, float("inf")), res.wall_time_s)
        for tool in tools:
            done = subprocess.run([sys.executable, "-m", "master.interop.external", tool,
                                   str(package), str(work / "unused.csv"), "--step",
                                   repr(1.0 / rate_hz), "--steps", str(ticks), "--time"],
                                  capture_output=True, text=True)
            if done.returncode != 0:
                lines = (done.stderr or done.stdout).strip().splitlines()
                failed[tool] = lines[-1] if lines else f"exit status {done.returncode}"
                continue
            best[tool] = min(best.get(tool, float("inf")),
                             float(done.stdout.strip().splitlines()[-1]))
    return {"system": sc.name, "ticks": ticks, "rate_hz": rate_hz,
            "us_per_tick": {k: v / ticks * 1e6 for k, v in best.items()},
            "missing": [t for t in ("ecos", "libcosim") if t not in tools],
            "failed": {t: why for t, why in failed.items() if t not in best}}


#: the phases of one run, timed in a fresh interpreter by :func:`startup`
_PHASES = r'''
import json, sys, time
t0 = time.perf_counter()
import master.cli
from pathlib import Path
t1 = time.perf_counter()
from master.cosim import kinds, scenario
from master.cosim.pipeline import prepare, flavoured, prebuild, run_to_files
sc = scenario.load(Path(sys.argv[1]))
t2 = time.perf_counter()
prebuild(flavoured([sc]), Path(sys.argv[2]))
t3 = time.perf_counter()
loaded = [prepare(lib, False, None, sc, "fmu") for lib in kinds.libraries()]
t4 = time.perf_counter()
res, _ = run_to_files(sc, Path(sys.argv[3]), "fmu", Path(sys.argv[2]), hold="bench")
t5 = time.perf_counter()
print(json.dumps({"import the command line": t1 - t0, "read and check the scenario": t2 - t1,
                  "check the FMUs are built": t3 - t2,
                  "load the model's compiled kernels": t4 - t3,
                  "load, instantiate and initialise the FMUs": res.setup_time_s,
                  "step (the tick loop)": res.wall_time_s,
                  "rest of the run (results arrays, ending the FMUs, writing the "
                  "results)": t5 - t4 - res.setup_time_s - res.wall_time_s,
                  "loop": res.loop,
                  "kernels": "; ".join(str(k) for k in loaded)}))
sys.stdout.flush()
master.cli.end_process(SystemExit(0))     # as python -m master ends
'''


def startup(scenario_path: Path, fmu_dir: Path, repeat: int = 3) -> dict:
    """Where the time of one run goes, warm caches: the whole process of ``python -m master
    run SCENARIO`` (best of ``repeat``), and the phases of the same run timed inside a
    fresh interpreter (the run of the best total). Each in a process of its own."""
    import subprocess
    import sys
    import tempfile
    import time

    import json

    out = Path(tempfile.mkdtemp(prefix="startup-"))
    whole, phases = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "master", "run", str(scenario_path),
                               "--out", str(out / "run"), "--fmu-dir", str(fmu_dir)],
                              capture_output=True, text=True)
        whole.append(time.perf_counter() - t0)
        if done.returncode not in (0, 1):
            raise RuntimeError(f"python -m master run {scenario_path}: {done.stderr.strip()}")
        t0 = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", _PHASES, str(scenario_path), str(fmu_dir),
                               str(out / "phases")], capture_output=True, text=True)
        total = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"the phases of {scenario_path}: "
                               f"{done.stderr.strip().splitlines()[-1:]}")
        got = json.loads(done.stdout.strip().splitlines()[-1])
        got["interpreter start and exit"] = total - sum(v for v in got.values()
                                                        if isinstance(v, float))
        phases.append((total, got))
    return {"whole_process_s": min(whole), "phases": min(phases, key=lambda p: p[0])[1]}
