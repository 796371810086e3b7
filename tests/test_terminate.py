"""An FMU that ends the run itself (issue 25, item 1): FMI 2.0 fmi2DoStep returns fmi2Discard
with fmi2GetBooleanStatus(fmi2Terminated) true, FMI 3.0 fmi3DoStep returns fmi3OK with
terminateSimulation. The run is completed (``status: terminated``, exit 0), names the
component and the time, and keeps every row up to and including the step it ended in, the
rows fmpy's ``simulate_fmu`` gives, in the Python loop, the compiled loop and with the FMU in
a process of its own. A true fmi2Discard (no termination) stays a failure, said as one."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from c_fmus import build_dahlquist, build_ender
from master.cosim import scenario
from master.cosim.pipeline import run_to_files, simulate

T_END, RATE, STOP = 0.35, 100.0, 1.0
LOOPS = ["python", "compiled", "isolated"]


@pytest.fixture(scope="module")
def enders(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("enders")
    return {"2.0": build_ender(root), "3.0": build_ender(root, fmi3=True),
            "discard": build_ender(root, discard=True),
            "early": build_ender(root, early=True),
            "dahlquist": build_dahlquist(root)}


def _scenario(root: Path, fmu: Path, isolated: bool = False, downstream: Path | None = None):
    """The ender ``e`` alone (t_end 0.35 s, 1 s at 100 Hz), or followed by a c_dahlquist
    ``d`` fed by its x (the other component must finish the tick the ender ended in)."""
    comps = {"e": {"fmu": str(fmu), "parameters": {"t_end": T_END}}}
    if isolated:
        comps["e"]["isolation"] = "process"
    raw = {"name": "ender", "stop_time": STOP, "rate_hz": RATE, "components": comps,
           "record": ["e.x", "e.steps"]}
    if downstream is not None:
        comps["d"] = {"fmu": str(downstream)}
        raw["connections"] = ["e.x -> d.u"]
        raw["record"].append("d.x")
    path = root / "ender.yaml"
    path.write_text(yaml.safe_dump(raw))
    return scenario.load(path)


def _run(sc, loop: str):
    res = simulate(sc, "fmu", loop="python" if loop == "isolated" else loop)
    assert res.loop.startswith("compiled" if loop == "compiled" else "python"), res.loop
    return res


_FMPY = """
import sys, numpy as np
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=float(sys.argv[2]), output_interval=float(sys.argv[3]),
                 start_values={"t_end": float(sys.argv[4])}, output=["x", "steps"])
np.save(sys.argv[5], np.column_stack([r["time"], r["x"], r["steps"]]))
"""


def _fmpy(fmu: Path, root: Path):
    """fmpy's rows of the ender alone, (time, x, steps), from ``simulate_fmu`` in a process
    of its own: in a process where this master ran an FMU before, fmpy's fmi2DoStep crashed
    when the FMU logged (main's code too: FmuInstance's addLoggerProxy leaves fmpy's one
    logger proxy calling that instance's logger, freed with it, which fmpy's default
    callbacks then reach)."""
    out = root / f"fmpy_{fmu.stem}.npy"
    done = subprocess.run([sys.executable, "-c", _FMPY, str(fmu), str(STOP), str(1 / RATE),
                           str(T_END), str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return np.load(out)


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_an_fmu_that_ends_the_run_completes_it_with_fmpy_s_rows(enders, tmp_path, version,
                                                                  loop):
    """The run is completed, says who ended it and when, and holds fmpy's rows: every step
    up to and including the one that reached t_end (its outputs are the step's, as fmpy
    keeps them), the last at t = 0.35 s."""
    res = _run(_scenario(tmp_path, enders[version], loop == "isolated"), loop)
    assert res.completed and res.reason is None, res.reason
    assert res.ended is not None and res.ended.component == "e"
    assert res.steps == 35 and res.time[-1] == 0.35
    ref = _fmpy(enders[version], tmp_path)
    assert ref.shape == res.data.shape == (36, 3), (ref.shape, res.data.shape)
    # the same rows but for the last bits of the time sums (fmpy steps t + h, we n / rate)
    np.testing.assert_allclose(res.data, ref, rtol=1e-12, atol=1e-12)
    assert res.data[-1, 2] == 35.0                     # the ending step's outputs are kept


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_others_finish_the_tick_the_fmu_ended_in_alike_in_both_loops(enders, tmp_path,
                                                                        version):
    """A component after the ender in the order still steps to t = 0.35 s, so the last row
    is whole; the compiled loop gives the Python loop's rows bit for bit."""
    sc = _scenario(tmp_path, enders[version], downstream=enders["dahlquist"])
    fast, slow = _run(sc, "compiled"), _run(sc, "python")
    assert fast.completed and slow.completed
    assert fast.ended.component == slow.ended.component == "e"
    assert fast.steps == slow.steps == 35
    assert np.array_equal(fast.data, slow.data)
    assert not np.isnan(fast.data).any()
    assert fast.data[-1, 3] != fast.data[-2, 3]        # d stepped in the last tick


@pytest.mark.parametrize("loop", LOOPS)
def test_an_fmu_that_ends_in_a_step_it_did_not_complete_keeps_the_rows_before(enders,
                                                                          tmp_path, loop):
    """c_ender_early asks to end in the step from 0.34 s without computing it (its
    fmi2LastSuccessfulTime stays 0.34 s): its outputs are not those of 0.35 s, so the rows
    end at 0.34 s, the run completed and the reason saying so. (fmpy records a second row at
    0.34 s, its lastSuccessfulTime, with the same values.)"""
    res = _run(_scenario(tmp_path, enders["early"], loop == "isolated"), loop)
    assert res.completed and res.ended.component == "e" and not res.ended.complete
    assert res.steps == 34 and res.time[-1] == 0.34 and res.data[-1, 2] == 34.0
    why = res.ended.sentence(0.34)
    assert "it reached t = 0.34 s only" in why and "the rows end at t = 0.34 s" in why, why


@pytest.mark.parametrize("loop", LOOPS)
def test_a_discarded_step_that_does_not_end_the_run_is_a_failure(enders, tmp_path, loop):
    """fmi2Discard with fmi2Terminated false: the run fails at the step it discarded (the
    master does not retry it with a smaller step), the rows before it kept. (fmpy retries
    the same step until its timeout: it never ends on such an FMU.)"""
    res = _run(_scenario(tmp_path, enders["discard"], loop == "isolated"), loop)
    assert not res.completed and res.ended is None
    assert res.reason.startswith("e failed in its step from t = 0.34 s: fmi2DoStep returned "
                                 "fmi2Discard"), res.reason
    assert "does not retry" in res.reason and "fmi2Terminated is false" in res.reason
    assert res.steps == 34 and res.time[-1] == 0.34


def _cli(*args, cwd: Path):
    return subprocess.run([sys.executable, "-m", "master", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_the_cli_exits_0_with_a_terminated_summary_that_names_the_component(enders,
                                                                            tmp_path):
    sc = _scenario(tmp_path, enders["3.0"])
    out = tmp_path / "out"
    done = _cli("run", str(sc.path), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["completed"], s["ended_by"], s["ended_at_s"]) == (
        "terminated", True, "e", 0.35)
    assert s["steps"] == 35 and s["reason"].startswith("e ended the simulation at t = 0.35 s")
    assert "terminated: e ended the simulation at t = 0.35 s" in done.stdout, done.stdout
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + 36 and rows[-1].startswith("0.35,"), rows[-1]


def test_a_discard_makes_the_cli_exit_1_with_a_failed_summary(enders, tmp_path):
    sc = _scenario(tmp_path, enders["discard"])
    out = tmp_path / "out"
    done = _cli("run", str(sc.path), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    s = json.loads((out / "summary.json").read_text())
    assert (s["status"], s["completed"]) == ("failed", False) and "ended_by" not in s
    assert "fmi2Discard" in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_the_api_s_run_is_completed_and_says_who_ended_it(enders, tmp_path):
    from master import api

    run = api.run(_scenario(tmp_path, enders["2.0"]))
    assert run.completed and run.summary["status"] == "terminated"
    assert run.summary["ended_by"] == "e" and run.summary["ended_at_s"] == 0.35
    assert run.reason.startswith("e ended the simulation at t = 0.35 s"), run.reason
    assert run.time[-1] == 0.35 and run["e.steps"][-1] == 35.0


def test_the_summary_of_files_matches_the_result(enders, tmp_path):
    res, s = run_to_files(_scenario(tmp_path, enders["2.0"]), tmp_path / "o")
    assert s["status"] == "terminated" and s["final_values"]["e.steps"] == 35.0
    assert "fmi2Terminated" in s["reason"], s["reason"]


@pytest.mark.parametrize("tool,version", [("ecos", "2.0"), ("ecos", "3.0"), ("libcosim", "2.0")])
def test_what_ecos_and_libcosim_do_with_an_fmu_that_ends_the_run(enders, tmp_path, tool,
                                                                 version):
    """Measured, not ours to fix: neither ends the run there. ecos steps on to the stop time
    (the FMU refuses every later step, which it does not check), the FMU's outputs frozen at
    their values of t = 0.35 s, its rows up to there ours; libcosim fails the run on the
    fmi2Discard. (libcosim cannot load FMI 3.0.)"""
    import importlib.util

    from master.cosim import results

    if importlib.util.find_spec(f"{tool}py") is None:
        pytest.skip(f"{tool}py is not installed")
    sc = _scenario(tmp_path, enders[version])
    done = _cli("export", str(sc.path), "--out", str(tmp_path), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / f"{tool}.csv"
    proc = subprocess.run([sys.executable, "-m", "master.interop.external", tool,
                           str(tmp_path / "ender.ssp"), str(out), "--step", "0.01",
                           "--steps", "100"], capture_output=True, text=True, timeout=300)
    if tool == "libcosim":
        assert proc.returncode != 0 and "the simulation failed" in proc.stderr, proc.stderr
        return
    assert proc.returncode == 0, proc.stderr[-2000:]
    cols, theirs = results.read_csv(out)
    ours = _run(sc, "python").data
    assert cols == ["e.x", "e.steps"] and theirs.shape == (101, 3)
    np.testing.assert_allclose(theirs[:36], ours, rtol=1e-12, atol=1e-12)
    assert (theirs[36:, 1:] == theirs[35, 1:]).all() and theirs[-1, 0] == 1.0
