"""The compiled tick loop (master.cosim.compiled) against the Python loop: the same results
bit for bit on every shipped scenario in FMU mode and on systems of foreign C FMUs
(Gauss-Seidel, Jacobi, components at a half and a quarter of the base rate); the same
failure, at the same tick, with the same rows kept, when an FMU fails or outputs NaN."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from c_fmus import build_dahlquist, build_probe
from conftest import SCENARIOS
from master.cosim import scenario
from master.cosim.pipeline import simulate

SHIPPED = [p for p in sorted(SCENARIOS.glob("*.yaml"))
           if not {"grid", "factors"} & set(scenario.read_yaml(p))]


def _both(sc, fmu_dir=None):
    fast = simulate(sc, "fmu", fmu_dir, loop="compiled")
    slow = simulate(sc, "fmu", fmu_dir, loop="python")
    assert slow.loop == "python: asked for"
    return fast, slow


def _same(fast, slow):
    assert fast.columns == slow.columns
    assert (fast.completed, fast.reason, fast.steps) == (slow.completed, slow.reason, slow.steps)
    assert fast.data.shape == slow.data.shape
    assert np.array_equal(fast.data, slow.data, equal_nan=True)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_every_shipped_scenario_gives_the_python_loop_s_results_bit_for_bit(path, fmu_dir):
    sc = scenario.load(path)
    fast, slow = _both(sc, fmu_dir)
    assert fast.loop == "compiled", fast.loop
    _same(fast, slow)


@pytest.fixture(scope="module")
def dahlquist(tmp_path_factory) -> Path:
    return build_dahlquist(tmp_path_factory.mktemp("dahlquist"))


def ring(fmu, root: Path, algorithm: str, rates=(None, None, None, None),
         stop: float = 2.0, parameters: dict | None = None,
         record: list | None = None) -> scenario.Scenario:
    """Four c_dahlquist FMUs in a ring (each one's x is the next one's u) at 1 kHz; ``fmu``
    one FMU for all four or a list of four (FMI 2.0 and 3.0 twins may mix);
    ``parameters``: more parameters by component; ``record``: what to record (default:
    each one's x)."""
    fmus = fmu if isinstance(fmu, (list, tuple)) else [fmu] * 4
    comps = {}
    for i, (name, rate) in enumerate(zip("abcd", rates)):
        comps[name] = {"fmu": str(fmus[i]),
                       "parameters": {"k": 1.0 + i, **(parameters or {}).get(name, {})}}
        if rate:
            comps[name]["rate_hz"] = rate
    raw = {"name": f"ring_{algorithm}", "stop_time": stop, "rate_hz": 1000.0,
           "algorithm": algorithm, "components": comps,
           "connections": ["a.x -> b.u", "b.x -> c.u", "c.x -> d.u", "d.x -> a.u"],
           "record": record or [f"{n}.x" for n in "abcd"]}
    path = root / f"ring_{algorithm}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return scenario.load(path)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("rates", [(None,) * 4, (None, 500.0, None, 250.0)],
                         ids=["one rate", "multi-rate"])
def test_a_ring_of_foreign_c_fmus_gives_the_python_loop_s_results(dahlquist, tmp_path,
                                                                   algorithm, rates):
    fast, slow = _both(ring(dahlquist, tmp_path, algorithm, rates))
    assert fast.loop == "compiled" and fast.completed
    _same(fast, slow)
    # and the ring did move: every state left its start and differs from the others
    last = fast.data[-1, 1:]
    assert np.all(last != 1.0) and len(set(last.tolist())) == len(last)


@pytest.fixture(scope="module")
def dahlquist3(tmp_path_factory) -> Path:
    return build_dahlquist(tmp_path_factory.mktemp("dahlquist3"), fmi3=True)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("rates", [(None,) * 4, (None, 500.0, None, 250.0)],
                         ids=["one rate", "multi-rate"])
@pytest.mark.parametrize("versions", ["3.0", "2.0 and 3.0"])
def test_a_ring_of_fmi3_c_fmus_gives_the_python_loop_s_results(dahlquist, dahlquist3,
                                                               tmp_path, algorithm, rates,
                                                               versions):
    """FMI 3.0 (fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64 called compiled), alone or
    alternating with the FMI 2.0 twin in the ring: the Python loop's results bit for bit,
    and the twins' results equal each other's."""
    fmus = [dahlquist3] * 4 if versions == "3.0" else [dahlquist3, dahlquist] * 2
    fast, slow = _both(ring(fmus, tmp_path, algorithm, rates))
    assert fast.loop == "compiled" and fast.completed
    _same(fast, slow)
    twin, _ = _both(ring(dahlquist, tmp_path, algorithm, rates))
    assert np.array_equal(fast.data, twin.data)


def test_an_fmi3_step_that_asks_to_terminate_ends_both_loops_alike(dahlquist3, tmp_path):
    """c's step that would pass t_end = 0.5 s sets terminateSimulation without computing it
    (its lastSuccessfulTime stays 0.5 s): the run ends there, completed, c named, with the
    same ticks and rows (the last at 0.5 s), whichever loop ran."""
    fast, slow = _both(ring(dahlquist3, tmp_path, "gauss-seidel", stop=3.0,
                            parameters={"c": {"t_end": 0.5}}))
    assert fast.loop == "compiled" and fast.completed and fast.reason is None
    assert fast.ended.component == slow.ended.component == "c"
    assert not fast.ended.complete and "terminateSimulation" in fast.ended.sentence(0.5)
    assert fast.steps == 500, fast.steps
    _same(fast, slow)


def test_an_fmi3_fmu_exchanging_int32_runs_compiled_with_the_python_loops_rows(dahlquist3,
                                                                                tmp_path):
    sc = ring(dahlquist3, tmp_path, "gauss-seidel", record=["a.x", "b.steps"])
    fast, slow = _both(sc)
    assert fast.loop == "compiled" and fast.completed
    assert fast.data[-1, 2] == 2000                        # b.steps after 2,000 ticks
    _same(fast, slow)


@pytest.fixture(scope="module")
def faulty(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("faulty_compiled")
    return {v: build_probe(root, v) for v in ("plain", "nan", "error")}


@pytest.mark.parametrize("variant", ["error", "nan"])
def test_a_failing_fmu_stops_the_compiled_loop_where_it_stops_the_python_one(faulty, tmp_path,
                                                                             variant):
    """The probe fails (fmi2Error with its reason, or a NaN output) in the step that reaches
    0.5 s of a 3 s run at 1 kHz: the same reason, the same ticks done and the same rows
    kept, whichever loop ran."""
    raw = {"name": f"fault_{variant}", "stop_time": 3.0, "rate_hz": 1000.0,
           "components": {"src": {"fmu": str(faulty["plain"]), "parameters": {"bias": 2.0}},
                          "p": {"fmu": str(faulty[variant])}},
           "connections": ["src.y -> p.u"]}
    path = tmp_path / "fault.yaml"
    path.write_text(yaml.safe_dump(raw))
    fast, slow = _both(scenario.load(path))
    assert fast.loop == "compiled" and not fast.completed
    assert ("the probe's model failed" if variant == "error" else "nan") in fast.reason.lower()
    _same(fast, slow)


def test_a_system_the_compiled_loop_cannot_run_says_why(fmu_dir):
    raw = scenario.read_raw(SCENARIOS / "square.yaml")
    raw["components"]["camera"]["isolation"] = "process"
    sc = scenario.from_dict(raw, SCENARIOS / "square.yaml")
    assert simulate(sc, "fmu", fmu_dir, loop="compiled").loop.startswith(
        "python: camera is not an FMI 2.0 or 3.0 FMU in this process, nor a compiled step")
    sc = scenario.load(SCENARIOS / "square.yaml")
    assert simulate(sc, "fmu", fmu_dir, loop="python").loop == "python: asked for"


def test_a_profiled_run_times_each_component_in_either_loop(fmu_dir):
    """The profile (each component's mean step, from its inputs set to its outputs read):
    timed from Python in the Python loop, by the cycle counter in the compiled one, where
    the plant's RK4 costs most; the results are those of an unprofiled run."""
    sc = scenario.load(SCENARIOS / "square.yaml")
    plain = simulate(sc, "fmu", fmu_dir, loop="compiled")
    for loop in ("python", "compiled"):
        res = simulate(sc, "fmu", fmu_dir, profile=True, loop=loop)
        assert res.loop.startswith(loop)
        costs = res.step_cost_us
        assert set(costs) == {"plant", "camera", "trajectory", "controller"}
        assert all(c > 0 for c in costs.values())
        assert loop == "python" or max(costs, key=costs.get) == "plant", costs
        assert np.array_equal(res.data, plain.data)


_AUTO = ("import sys; from pathlib import Path; from master.cosim import compiled, scenario; "
         "from master.cosim.pipeline import simulate\n"
         "for p in sys.argv[1:]:\n"
         "    print(simulate(scenario.load(Path(p)), 'fmu').loop, compiled.origin(), "
         "'numba' in sys.modules)")


def _auto(cache: Path, *paths: Path) -> list[str]:
    import os
    import subprocess
    import sys

    env = {**os.environ, "ORTHOGLIDE_CACHE_DIR": str(cache)}
    done = subprocess.run([sys.executable, "-c", _AUTO, *map(str, paths)], env=env,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip().splitlines()[-len(paths):]


@pytest.mark.slow
def test_auto_takes_the_compiled_loop_where_it_repays_its_loading(fmu_dir, dahlquist, tmp_path):
    """loop="auto" in fresh processes. With nothing built and numba not imported, a ring
    of 24,000 FMU steps runs in Python (loading numba would cost more than it saves), one
    of 180,000 compiled, which builds the loop's machine code; once loaded, the loop
    serves every run. In a later process that code loads without numba: the short ring
    runs compiled; the square (700 ticks x 4 FMUs, 2,800 steps) still in Python."""
    (tmp_path / "short").mkdir()
    (tmp_path / "long").mkdir()
    short = ring(dahlquist, tmp_path / "short", "gauss-seidel", stop=6.0)    # 24,000 steps
    long = ring(dahlquist, tmp_path / "long", "gauss-seidel", stop=45.0)     # 180,000 steps
    import shutil

    from orthoglide import native

    # a cache with the model kernels' machine code (every run prepares them) and not
    # the loop's
    cache = tmp_path / "cache"
    shutil.copytree(native.folder(), cache / "native" / native.folder().name)
    first = _auto(cache, short.path, long.path, short.path)
    assert first[0].startswith("python: a short run (24000 component steps)") \
        and first[0].endswith("None False"), first[0]
    assert first[1] == "compiled native True", first[1]        # numba imported to build
    assert first[2] == "compiled native True", first[2]
    later = _auto(cache, SCENARIOS / "square.yaml", short.path)
    assert later[0].startswith("python: a short run (2800 component steps)"), later[0]
    assert later[1] == "compiled native False", later[1]


def test_the_loop_s_machine_code_gives_numbas_results(dahlquist, dahlquist3, tmp_path,
                                                      monkeypatch):
    """The loop run from its machine code (loaded without numba) and from numba's
    dispatcher: the same rows, on a multi-rate Jacobi ring of FMI 2.0 and 3.0 FMUs."""
    from master.cosim import _ticks, compiled

    sc = ring([dahlquist3, dahlquist] * 2, tmp_path, "jacobi", (None, 500.0, None, 250.0))
    fast = simulate(sc, "fmu", loop="compiled")
    assert compiled.origin() == "native", compiled.origin()
    monkeypatch.setitem(compiled._LOADED, "fn", _ticks.ticks)
    slow = simulate(sc, "fmu", loop="compiled")
    assert _ticks.ticks.signatures          # numba's dispatcher ran
    _same(fast, slow)


def test_the_overhead_benchmark_runs_every_master_on_the_same_system(dahlquist, tmp_path):
    """bench --overhead's measurement (a benchmark: no time is asserted), on a short run:
    our two loops, ecos and libcosim (test dependencies) each report a cost per tick."""
    from master.study import bench

    got = bench.overhead(dahlquist, ticks=200, repeat=1, work=tmp_path)
    assert set(got["us_per_tick"]) == {"ours, compiled loop", "ours, Python loop", "ecos",
                                       "libcosim"} and not got["missing"] and not got["failed"]
    assert all(v > 0 for v in got["us_per_tick"].values()), got
