"""A foreign FMU in our scenarios: the joint encoders written in C (tests/c_fmu/), compiled
here with the system C compiler against fmpy's FMI 2.0 headers, validated by fmpy, and
swapped for our pythonfmu encoders in the Cartesian computed torque scenario unchanged.

The C FMU computes ``round(q / resolution) * resolution`` as the Python component does; C's
``round()`` breaks ties away from zero and Python's to even, so the two could differ only
where q / resolution is exactly k + 0.5. That never happens on a simulated trajectory; the
test checks that it does not (a tie would change a force, and the trajectories would part
after it), and that the encoder outputs differ nowhere else.

The last tests are expected failures: what the master gets wrong with a foreign FMU.
"""
from __future__ import annotations

import copy
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.library import build
from master.study import metrics
from master.cosim import engine
from master.cosim import results
from master.cosim import scenario as S
from master.cosim.instances import FmuInstance

from c_fmus import C_DIR, compile_c_fmu
from conftest import SCENARIOS, rewrite_zip, run_cli

SCENARIO = SCENARIOS / "square_cartesian_ctc.yaml"
JOINTS = ("q1", "q2", "q3")


# -- the FMU ---------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def c_build(tmp_path_factory) -> tuple[Path, str]:
    """(the compiled c_encoders.fmu, the compiler's messages)."""
    md = (C_DIR / "modelDescription.xml").read_text(encoding="utf-8")
    return compile_c_fmu(tmp_path_factory.mktemp("c_encoders"), C_DIR / "c_encoders.c",
                         "c_encoders", md)


@pytest.fixture(scope="session")
def c_fmu(c_build) -> Path:
    return c_build[0]


def test_c_source_compiles_without_warnings(c_build):
    assert c_build[1].strip() == "", c_build[1]


def test_fmpy_validation_finds_no_problem(c_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(c_fmu)) == []


def test_interface_is_that_of_our_encoders(c_fmu, fmu_dir):
    """Same variable names, causalities, types and units as our encoders (so it drops in);
    the whole FMI 2.0 co-simulation API is exported."""
    ours = S.fmu_variables(build.fmu_path("encoders", fmu_dir))
    theirs = S.fmu_variables(c_fmu)
    assert list(theirs) == list(ours)
    for name, v in theirs.items():
        o = ours[name]
        assert (v.causality, v.type, v.unit, v.variability) == \
            (o.causality, o.type, o.unit, o.variability), name
    assert float(theirs["resolution"].start) == 10e-6
    with zipfile.ZipFile(c_fmu) as z:
        md = z.read("modelDescription.xml").decode()
    assert 'modelIdentifier="c_encoders"' in md


def test_c_fmu_through_fmpy_alone(c_fmu, tmp_path):
    """The FMI calls one by one through fmpy: the outputs at initialisation and after a
    step, and the calls the FMU refuses, each with a logged reason, changing nothing."""
    import ctypes

    from fmpy import calloc, extract, free, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                           fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    log: list[tuple[int, str]] = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, cat, msg: log.append((status, msg.decode())))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(ctypes.byref(cb))

    md = read_model_description(str(c_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    q_in = [vr["q1"], vr["q2"], vr["q3"]]
    q_out = [vr["q1_m"], vr["q2_m"], vr["q3_m"]]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(c_fmu), str(tmp_path / "x")),
                    modelIdentifier="c_encoders", instanceName="enc")
    fmu.instantiate(callbacks=cb, loggingOn=False)

    def refused(call, reason):
        del log[:]
        with pytest.raises(FMICallException):
            call()
        assert [s for s, _ in log] == [3] and reason in log[0][1], log

    try:
        assert fmu.getVersion() == "2.0" and fmu.getTypesPlatform() == "default"
        refused(lambda: fmu.doStep(0.0, 0.0025), "not allowed in state 'instantiated'")
        fmu.setReal([vr["resolution"]], [1e-6])
        fmu.setupExperiment(startTime=0.0, stopTime=1.0)
        fmu.enterInitializationMode()
        q = [0.1234567, -0.0000004, 0.2000015]
        fmu.setReal(q_in, q)
        fmu.exitInitializationMode()
        expect = [round(x / 1e-6) * 1e-6 for x in q]
        assert fmu.getReal(q_out) == expect
        assert str(fmu.getReal(q_out)[1]) == "0.0"          # +0.0, as Python gives
        refused(lambda: fmu.setReal([vr["q1_m"]], [1.0]), "q1_m is an output")
        refused(lambda: fmu.setReal([vr["resolution"]], [2e-6]), "fixed parameter")
        refused(lambda: fmu.setReal([99], [1.0]), "unknown value reference 99")
        refused(lambda: fmu.getInteger([0]), "no variable of this type")
        refused(lambda: fmu.getFMUstate(), "not supported")
        refused(lambda: fmu.doStep(0.5, 0.0025), "the last one ended at t = 0 s")
        assert fmu.getReal([vr["resolution"]]) == [1e-6]
        fmu.setReal([vr["q1"]], [0.3000004])
        assert fmu.getReal(q_out) == expect                 # outputs change only in a step
        fmu.doStep(0.0, 0.0025)
        assert fmu.getReal(q_out)[0] == round(0.3000004 / 1e-6) * 1e-6
        fmu.setReal([vr["q2"]], [float("nan")])
        refused(lambda: fmu.doStep(0.0025, 0.0025), "q2 = nan")
        refused(lambda: fmu.doStep(0.005, 0.0025), "not allowed in state 'error'")
        fmu.reset()                                         # back to the start values
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        assert fmu.getReal([vr["resolution"], *q_out]) == [1e-05, 0.0, 0.0, 0.0]
        fmu.terminate()
    finally:
        fmu.freeInstance()


# -- the swapped scenario --------------------------------------------------------------------
def swapped_raw(c_fmu: Path) -> dict:
    raw = S.read_raw(SCENARIO)
    assert raw["components"]["encoders"]["fmu"] == "encoders"
    raw["components"]["encoders"]["fmu"] = str(c_fmu)
    return raw


def write_yaml(tmp_path: Path, raw: dict, name: str = "swapped.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw, sort_keys=False))
    return path


def column(res: engine.RunResult, name: str) -> np.ndarray:
    return res.data[:, 1 + res.columns.index(name)]


@pytest.fixture(scope="module")
def runs(fmu_dir, c_fmu):
    """(our encoders, the C encoders): the scenario run through FMI, each way."""
    out = []
    for raw in (S.read_raw(SCENARIO), swapped_raw(c_fmu)):
        sc = S.from_dict(raw, SCENARIO)
        instances = engine.make_instances(sc, "fmu", fmu_dir)
        enc = instances["encoders"]
        assert isinstance(enc, FmuInstance)
        identifier = enc.md.coSimulation.modelIdentifier
        out.append((engine.run(sc, instances), identifier))
    (ours, id_ours), (theirs, id_theirs) = out
    assert (id_ours, id_theirs) == ("orthoglide_encoders", "c_encoders")
    assert theirs.scenario.component("encoders").kind is None
    assert theirs.scenario.component("encoders").fmu_path == c_fmu
    return ours, theirs


def test_swapped_run_completes_with_the_same_columns(runs):
    ours, theirs = runs
    assert ours.completed and theirs.completed, (ours.reason, theirs.reason)
    assert theirs.columns == ours.columns
    assert theirs.data.shape == ours.data.shape == (701, len(ours.columns) + 1)
    assert np.array_equal(theirs.data[:, 0], ours.data[:, 0])


def ties(res: engine.RunResult, resolution: float) -> np.ndarray:
    """Where some joint is exactly halfway between two counts (rows x joints)."""
    out = []
    for q in JOINTS:
        x = column(res, f"plant.{q}") / resolution
        out.append(x - np.floor(x) == 0.5)
    return np.column_stack(out)


def test_same_encoder_outputs_and_same_plant_trajectory(runs):
    ours, theirs = runs
    r = ours.scenario.component("encoders").parameters["resolution"]
    assert r == 1e-6
    tie = ties(ours, r) | ties(theirs, r)
    assert not tie.any(), f"{int(tie.sum())} exact .5 ties (C rounds them away from zero)"
    for i, q in enumerate(JOINTS):
        a, b = column(ours, f"encoders.{q}_m"), column(theirs, f"encoders.{q}_m")
        differ = a != b
        assert not np.any(differ & ~tie[:, i]), f"encoders.{q}_m differs away from a tie"
    for name in ours.columns:
        if name.startswith("plant."):
            diff = np.max(np.abs(column(ours, name) - column(theirs, name)))
            assert diff <= 1e-12, (name, diff)
    assert np.allclose(theirs.data, ours.data, rtol=0.0, atol=1e-12)
    s_ours, s_theirs = metrics.summary(ours), metrics.summary(theirs)
    assert s_theirs["static_error_um"] == pytest.approx(s_ours["static_error_um"], abs=1e-6)


def test_c_encoders_quantise_the_joint_positions(runs):
    """The C outputs are whole counts of the resolution, within half a count of the true
    joint position, and not the true position itself."""
    theirs = runs[1]
    r = 1e-6
    for q in JOINTS:
        true, meas = column(theirs, f"plant.{q}"), column(theirs, f"encoders.{q}_m")
        counts = meas / r
        assert np.allclose(counts, np.round(counts), rtol=0.0, atol=1e-6)
        assert np.max(np.abs(meas - true)) <= 0.5 * r * (1 + 1e-9)
        assert np.mean(meas != true) > 0.99


# -- through the command line ----------------------------------------------------------------
def test_cli_runs_the_swapped_scenario(tmp_path, runs, c_fmu):
    path = write_yaml(tmp_path, swapped_raw(c_fmu))
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is True and summary["steps"] == 700
    assert summary["mode"] == "fmu"
    header, data = results.read_csv(out / "results.csv")
    theirs = runs[1]
    assert header == theirs.columns
    assert np.array_equal(data, theirs.data)     # repr() round-trips every double


def test_in_process_mode_refuses_the_foreign_fmu(tmp_path, c_fmu):
    path = write_yaml(tmp_path, swapped_raw(c_fmu))
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--mode", "in-process", "--out", str(out))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "components.encoders" in lines[0] and "foreign FMU" in lines[0], lines[0]
    assert "--mode fmu" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("old, new, missing", [
    ("encoders.{q1_m,q2_m,q3_m} ->", "encoders.{q1_m,q2_meas,q3_m} ->", "q2_meas"),
    ("-> encoders.{q1,q2,q3}", "-> encoders.{q1,q2,q4}", "q4"),
])
def test_connection_to_a_variable_the_c_fmu_does_not_have(tmp_path, c_fmu, old, new, missing):
    raw = copy.deepcopy(swapped_raw(c_fmu))
    conns = raw["connections"]
    hits = [i for i, c in enumerate(conns) if old in c]
    assert len(hits) == 1, conns
    conns[hits[0]] = conns[hits[0]].replace(old, new)
    path = write_yaml(tmp_path, raw, "bad_connection.yaml")
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    line = lines[0]
    assert str(path) in line and f"connections[{hits[0]}]" in line, line
    assert f"encoders has no variable {missing!r}" in line, line
    assert not out.exists()


def test_c_fmu_error_is_reported_with_its_message(tmp_path, c_fmu):
    """resolution = 0: the C FMU refuses at fmi2ExitInitializationMode and logs why; the run
    stops with exit code 1 and the FMU's own sentence."""
    raw = swapped_raw(c_fmu)
    raw["components"]["encoders"]["parameters"]["resolution"] = 0.0
    path = write_yaml(tmp_path, raw, "zero_resolution.yaml")
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert "resolution = 0: expected a value > 0 m" in proc.stderr, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False
    assert "encoders" in summary["reason"] and "resolution = 0" in summary["reason"]


# -- what the master gets wrong with a foreign FMU (expected failures, see each reason) -------
def variant(c_fmu: Path, dst: Path, edit) -> Path:
    """A copy of the C FMU with its model description edited (the same binary)."""
    return rewrite_zip(c_fmu, dst, "modelDescription.xml", edit)


def test_failed_instantiation_is_a_one_line_error(tmp_path, c_fmu, monkeypatch):
    # the model description's guid no longer matches the binary: fmi2Instantiate says so
    # through the logger and returns NULL. (The master also leaves that instance's unpacked
    # copy behind in the temporary folder: keep it in tmp_path.)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    bad = variant(c_fmu, tmp_path / "wrong_guid.fmu",
                  lambda md: md.replace("c0de0002}", "c0de0003}"))
    raw = S.read_raw(SCENARIO)
    raw["components"]["encoders"]["fmu"] = str(bad)
    proc = run_cli("run", str(write_yaml(tmp_path, raw)), "--out", str(tmp_path / "out"))
    assert proc.returncode in (1, 2)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "encoders" in lines[0] and "GUID" in lines[0], proc.stderr


def test_no_illegal_fmi_call_after_a_failed_initialisation(c_fmu, fmu_dir):
    raw = swapped_raw(c_fmu)
    raw["components"]["encoders"]["parameters"]["resolution"] = 0.0
    sc = S.from_dict(raw, SCENARIO)
    instances = engine.make_instances(sc, "fmu", fmu_dir)
    res = engine.run(sc, instances)
    assert not res.completed and "resolution = 0" in res.reason
    refused = [m for _, m in instances["encoders"].messages if "not allowed in state" in m]
    assert refused == []
