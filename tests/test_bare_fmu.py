"""An FMU run on its own, as ``fmpy simulate`` runs it (``python -m master run MODEL.fmu``
and ``api.run("MODEL.fmu")``), against fmpy on the same FMU; and the clock of a run that
starts at a time other than 0 or has its step in seconds."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from c_fmus import C_DIR, build_probe, compile_c_fmu
from conftest import run_cli
from master import api
from master.cosim import scenario as scn

#: the default experiment the tests give c_dahlquist (start, stop, step as the XML has them)
DE = '<DefaultExperiment startTime="0.5" stopTime="2" stepSize="0.3"/>'


@pytest.fixture(scope="module")
def dahlquist(tmp_path_factory) -> Path:
    """c_dahlquist (der(x) = -k x + u, forward Euler in its step) with a default
    experiment that starts at 0.5 s and steps 0.3 s."""
    xml = (C_DIR / "c_dahlquist.xml").read_text().replace("<ModelVariables>",
                                                          f"{DE}\n  <ModelVariables>")
    fmu, messages = compile_c_fmu(tmp_path_factory.mktemp("bare"), C_DIR / "c_dahlquist.c",
                                  "c_dahlquist", xml)
    assert messages.strip() == "", messages
    return fmu


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    """c_probe: its t_seen and h_seen outputs are the communication point and the step
    size of its last fmi2DoStep."""
    return build_probe(tmp_path_factory.mktemp("probe"))


def fmpy_run(fmu: Path, **kw) -> np.ndarray:
    from fmpy import simulate_fmu

    return simulate_fmu(str(fmu), validate=False, **kw)


def csv_rows(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_an_fmu_runs_bare_with_its_default_experiment_as_fmpy(dahlquist, tmp_path):
    """No option: the default experiment's start (0.5 s), stop and step (0.3 s, not a
    whole rate); the time column and the output equal fmpy's, to the bit."""
    proc = run_cli("run", str(dahlquist), "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "0.5 to 2 s at steps of 0.3 s, 1 FMU file" in proc.stdout, proc.stdout
    header, ours = csv_rows(tmp_path / "r" / "results.csv")
    assert header == ["time", "c_dahlquist.x"]
    ref = fmpy_run(dahlquist)
    assert ours[:, 0].tolist() == ref["time"].tolist() == [0.5, 0.8, 1.1, 1.4, 1.7, 2.0]
    assert ours[:, 1].tolist() == ref["x"].tolist()
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["steps"] == 5
    assert summary["sim_time_s"] == pytest.approx(1.5)        # from the start time


def test_options_replace_the_default_experiment_as_fmpy(dahlquist, tmp_path):
    """--start-time, --stop-time, --step in seconds, --set of a parameter and of an input
    (text read as the variable's type), --output: as fmpy's start_time, stop_time,
    output_interval, start_values and output."""
    proc = run_cli("run", str(dahlquist), "--start-time", "0", "--stop-time", "1",
                   "--step", "0.1", "--set", "k=2.5", "--set", "u=1e-1", "--output", "x",
                   "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _, ours = csv_rows(tmp_path / "r" / "results.csv")
    ref = fmpy_run(dahlquist, start_time=0.0, stop_time=1.0, output_interval=0.1,
                   start_values={"k": 2.5, "u": 0.1}, output=["x"])
    assert len(ours) == len(ref) == 11
    # our clock is the exact decimal n/10; fmpy's is start + n * 0.1 (0.30000000000000004)
    assert ours[:, 0].tolist() == [n / 10 for n in range(11)]
    np.testing.assert_allclose(ours[:, 0], ref["time"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(ours[:, 1], ref["x"], rtol=1e-14, atol=0)


def test_input_csv_in_fmpys_convention(dahlquist, tmp_path):
    """--input: the first column is the time, the others name inputs; a continuous Real is
    interpolated linearly, as fmpy applies it at the start of each step."""
    table = tmp_path / "in.csv"
    table.write_text("time,u\n0,0\n0.5,1\n1,-1\n")
    proc = run_cli("run", str(dahlquist), "--start-time", "0", "--stop-time", "1",
                   "--step", "0.125", "--input", str(table), "--out", str(tmp_path / "r"),
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _, ours = csv_rows(tmp_path / "r" / "results.csv")
    from fmpy.util import read_csv

    ref = fmpy_run(dahlquist, start_time=0.0, stop_time=1.0, output_interval=0.125,
                   input=read_csv(str(table)))
    assert ours[:, 0].tolist() == ref["time"].tolist()
    assert ours[:, 1].tolist() == ref["x"].tolist()


def test_the_api_runs_an_fmu_as_the_cli(dahlquist, tmp_path):
    cli = tmp_path / "cli"
    proc = run_cli("run", str(dahlquist), "--set", "k=3", "--step", "0.05", "--out", str(cli),
                   cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _, rows = csv_rows(cli / "results.csv")
    run = api.run(dahlquist, step=0.05, values={"k": 3}, out=tmp_path / "api")
    assert run.completed and run.time[0] == 0.5 and run.time[-1] == 2.0
    assert np.array_equal(np.column_stack([run.time, run["c_dahlquist.x"]]), rows)
    assert (tmp_path / "api" / "results.csv").read_bytes() == (cli / "results.csv").read_bytes()


@pytest.mark.parametrize("args, message", [
    (["--set", "kk=2"], "--set kk: the FMU has no variable 'kk' (did you mean 'k'?)"),
    (["--set", "k=abc"], "--set k: k is a Real: expected a number instead of 'abc'"),
    (["--set", "x=1"], "--set x: x is an output, not a parameter or an input"),
    (["--set", "k"], "--set k: expected NAME=VALUE"),
    (["--stop-time", "1.9"], "--stop-time: 0.5 to 1.9 s is not a whole number of base "
                             "ticks of 0.3 s"),
    (["--stop-time", "0.2"], "--stop-time: expected a stop time after the start time"),
    (["--output", "y"], "--output: c_dahlquist has no variable 'y'"),
    (["--output", "u"], "--output"),
])
def test_bad_options_are_one_line_naming_the_option(dahlquist, tmp_path, args, message):
    proc = run_cli("run", str(dahlquist), *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and message in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "results").exists()


def test_an_input_column_that_names_no_input_is_refused(dahlquist, tmp_path):
    table = tmp_path / "in.csv"
    table.write_text("time,v\n0,0\n2,1\n")
    proc = run_cli("run", str(dahlquist), "--input", str(table), cwd=tmp_path)
    assert proc.returncode == 2
    assert "column 'v' is not an input of c_dahlquist.fmu (its inputs: u)" in proc.stderr


def test_fmu_options_are_refused_for_a_scenario(tmp_path, dahlquist):
    (tmp_path / "s.yaml").write_text(f"stop_time: 1\ncomponents:\n  d:\n    fmu: {dahlquist}\n")
    proc = run_cli("run", "s.yaml", "--set", "k=2", cwd=tmp_path)
    assert proc.returncode == 2 and "--set: for a run of an FMU on its own" in proc.stderr
    with pytest.raises(api.InputError, match="values: for a run of an FMU on its own"):
        api.run(tmp_path / "s.yaml", values={"k": 2})


# -- the clock ------------------------------------------------------------------------------
def test_the_clock_is_the_exact_instant_of_each_tick():
    """Tick n at the correctly rounded start + n * step, the decimals as written; the
    earlier n / rate_hz for a start of 0 (every whole rate) and for a rate that is not
    whole."""
    from fractions import Fraction

    n = np.arange(0, 200_001)
    for start, step in ((0.5, 0.3), (0.0, 0.1), (-1.25, 0.002), (3.7, 0.0025)):
        c = scn.clock(start, step, 1 / step, len(n))
        got = scn.tick_times(c, len(n) - 1)
        exact = [float(Fraction(repr(start)) + k * Fraction(repr(step))) for k in
                 (0, 1, 2, 3, 777, 12345, 200_000)]
        assert got[[0, 1, 2, 3, 777, 12345, 200_000]].tolist() == exact
    for rate in (400.0, 1000.0, 3.0):
        got = scn.tick_times(scn.clock(0.0, None, rate, len(n)), len(n) - 1)
        assert np.array_equal(got, n / rate)
    odd = 1 / 0.3
    assert np.array_equal(scn.tick_times(scn.clock(0.0, None, odd, 100), 99),
                          np.arange(100) / odd)


def probe_scenario(tmp: Path, probe: Path, loop: str) -> api.Run:
    raw = {"name": "p", "start_time": 1.5, "stop_time": 1.5 + 600 * 0.3, "step": 0.3,
           "components": {"p": {"fmu": str(probe), "inputs": {"u": 1.0}}},
           "record": ["p.t_seen", "p.h_seen", "p.y"]}
    from master.cosim import engine

    sc = api.load(raw, where=tmp / "p.yaml")
    res = engine.run(sc, engine.make_instances(sc, "fmu"), loop=loop)
    assert res.completed, res.reason
    assert res.loop.startswith("compiled" if loop == "compiled" else "python"), res.loop
    return res


def test_a_scenario_that_starts_late_steps_at_the_exact_points_in_both_loops(probe,
                                                                            tmp_path):
    """start_time 1.5 s, step 0.3 s: the FMU is passed the exact instants (t_seen) and
    steps that end on the next one (t_seen + h_seen), in the compiled loop and the Python
    loop alike, to the bit."""
    from fractions import Fraction

    fast = probe_scenario(tmp_path, probe, "compiled")
    slow = probe_scenario(tmp_path, probe, "python")
    assert np.array_equal(fast.data, slow.data)
    t = fast.time
    assert t[0] == 1.5 and t[-1] == float(Fraction("1.5") + 600 * Fraction("0.3"))
    assert t[1:].tolist() == [float(Fraction("1.5") + k * Fraction("0.3"))
                              for k in range(1, 601)]
    t_seen, h_seen = fast.column("p.t_seen"), fast.column("p.h_seen")
    assert np.array_equal(t_seen[1:], t[:-1])               # each step starts where it is
    assert np.array_equal(t_seen[1:] + h_seen[1:], t[1:])   # and ends on the next point


def test_a_scenario_given_rate_and_step_is_refused(tmp_path, dahlquist):
    (tmp_path / "s.yaml").write_text(f"stop_time: 1\nrate_hz: 10\nstep: 0.1\n"
                                     f"components:\n  d:\n    fmu: {dahlquist}\n")
    proc = run_cli("run", "s.yaml", cwd=tmp_path)
    assert proc.returncode == 2
    assert "step: give the base tick as rate_hz (10 Hz) or as step (0.1 s), not both" \
        in proc.stderr


def test_time_options_apply_to_a_scenario(tmp_path, dahlquist):
    """run SCENARIO --start-time/--stop-time/--step: in place of the scenario's (a step
    replaces its rate_hz)."""
    (tmp_path / "s.yaml").write_text(f"stop_time: 1\nrate_hz: 10\n"
                                     f"components:\n  d:\n    fmu: {dahlquist}\n")
    proc = run_cli("run", "s.yaml", "--start-time", "0.2", "--stop-time", "0.8", "--step",
                   "0.2", "--out", "r", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    _, rows = csv_rows(tmp_path / "r" / "results.csv")
    assert rows[:, 0].tolist() == [0.2, 0.4, 0.6, 0.8]
    run = api.run(tmp_path / "s.yaml", start_time=0.2, stop_time=0.8, step=0.2)
    assert np.array_equal(np.column_stack([run.time, run["d.x"]]), rows)


def test_fmpy_runs_in_the_same_process_after_our_master(tmp_path):
    """fmpy's native logger proxy keeps the last FMI 2.0 logger it was given: the master's
    must outlive its instances, or fmpy's simulate_fmu of a logging FMU afterwards calls a
    freed one (a segmentation fault, measured before the fix). In a process of its own."""
    import subprocess
    import sys

    script = tmp_path / "both.py"
    script.write_text(f"""
import gc, sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
from pathlib import Path
import c_fmus
from master import api
fmu = c_fmus.build_ender(Path({str(tmp_path)!r}))
for _ in range(3):
    run = api.run(str(fmu), stop_time=1.0, step=0.01, values={{"t_end": 0.35}})
    del run
    gc.collect()
from fmpy import simulate_fmu
res = simulate_fmu(str(fmu), validate=False, stop_time=1.0, output_interval=0.01,
                   start_values={{"t_end": 0.35}}, debug_logging=True)
print("rows", len(res))
""")
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert "rows 36" in proc.stdout


def test_a_bare_run_ends_where_the_fmu_ends_it(tmp_path):
    """An FMU that ends the simulation itself (fmi2Discard with fmi2Terminated): the bare
    run ends there, exit 0, status terminated."""
    from c_fmus import build_ender

    fmu = build_ender(tmp_path)
    proc = run_cli("run", str(fmu), "--set", "t_end=0.35", "--stop-time", "1", "--step",
                   "0.01", "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "terminated: c_ender ended the simulation at t = 0.35 s" in proc.stdout
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["status"] == "terminated" and summary["steps"] == 35


def test_a_bare_run_sets_and_records_strings_and_array_elements(tmp_path):
    """--set of a String parameter and input (text as it is), of a whole FMI 3.0 array (a
    list, its items read as the array's type) and of one element; --output of a String, of
    an element and of a whole array (its elements)."""
    from c_fmus import build_statespace

    strings, _ = compile_c_fmu(tmp_path, C_DIR / "c_strings.c", "c_strings",
                               (C_DIR / "c_strings.xml").read_text())
    run = api.run(strings, stop_time=0.03, step=0.01, output=["label"],
                  values={"prefix": "hello", "text_in": "1e-5"})
    assert list(run["c_strings.label"]) == [f"hello:1e-5@{k}" for k in range(4)]
    proc = run_cli("run", str(strings), "--set", "prefix=a,b", "--set", "text_in=c",
                   "--output", "label", "--stop-time", "0.01", "--step", "0.01", "--out",
                   str(tmp_path / "s"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "s" / "results.csv").read_text().splitlines()[1:] == \
        ['0.0,"a,b:c@0"', '0.01,"a,b:c@1"']
    ss = build_statespace(tmp_path)
    whole = api.run(ss, stop_time=0.25, step=0.125, values={"x0": "[2, 1e-1]"},
                    output=["x", "y[1]"])
    assert whole.columns == ["c_statespace3.x[1]", "c_statespace3.x[2]",
                             "c_statespace3.y[1]"]
    assert (whole["c_statespace3.x[1]"][0], whole["c_statespace3.x[2]"][0]) == (2.0, 0.1)
    element = api.run(ss, stop_time=0.25, step=0.125, values={"x0[1]": "2", "x0[2]": "0.1"},
                      output=["x", "y[1]"])
    assert np.array_equal(whole.result.data, element.result.data)
    with pytest.raises(api.ScenarioError, match=r"--set x0: x0 is an array \[2\]: expected a "
                                                r"list such as \[1, 2\] instead of '3'"):
        api.run(ss, values={"x0": "3"})
