"""The master with FMUs that behave as other exporters' do, against libcosim on the same
systems: the C probe (tests/c_fmu/c_probe.c) in its variants.

Each test shows one defect a review found: parameters lost when an FMU resets them in
fmi2SetupExperiment, communication points off by an ulp, initialisation that depends on the
listed order, an unconnected input that could not be given a value, SSP elements dropped,
FMI 3.0 features that crashed the master, FMU banners in our output. Agreement with
libcosim is measured with Jacobi stepping (its semantics), to 1e-12 relative or exactly.
"""
from __future__ import annotations

import csv
import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cosim import engine
from master.cosim import results
from master.interop import ssp
from master.cosim import scenario as S

from c_fmus import build_probe
from conftest import rewrite_zip, run_cli

OUTS = ("y", "t_seen", "h_seen", "samples", "held")


@pytest.fixture(scope="module")
def probes(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("probes")
    return {v: build_probe(root, v) for v in ("plain", "reset_in_setup", "reset_in_exit",
                                                 "reset_in_step", "banner")}


def system(probes, comps: dict, connections=(), stop=1.0, rate=10.0, algorithm="jacobi",
           **extra) -> dict:
    """A scenario dict of probes: comps maps a name to (variant, its spec keys)."""
    return {"name": "probes", "stop_time": stop, "rate_hz": rate, "algorithm": algorithm,
            "components": {n: {"fmu": str(probes[v]), **spec} for n, (v, spec) in comps.items()},
            "connections": list(connections), **extra}


def cli_run(raw: dict, tmp: Path, *args: str, name: str = "probes"):
    """``python -m master run`` on the scenario dict, as a user would: (process, out dir)."""
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp / "out"
    return run_cli("run", str(path), "--out", str(out), *args), out


def source(value: float) -> tuple[str, dict]:
    """A probe whose y is the constant ``value`` (its bias, with no input): an input's
    source that needs nothing newer than the connections every master has."""
    return ("plain", {"parameters": {"bias": value}})


def ours(raw: dict, tmp: Path) -> tuple[list[str], np.ndarray]:
    sc = S.from_dict(raw, tmp / "probes.yaml")
    res = engine.run(sc, engine.make_instances(sc, "fmu", unpack_root=tmp))
    assert res.completed, res.reason
    return res.columns, res.data


def libcosim(raw: dict, tmp: Path) -> tuple[list[str], np.ndarray]:
    """The same system exported as SSP and run by libcosim (master.interop.external)."""
    sc = S.from_dict(raw, tmp / "probes.yaml")
    pkg = ssp.export(sc, tmp / "probes.ssp")
    out = tmp / "libcosim.csv"
    proc = subprocess.run([sys.executable, "-m", "master.interop.external", "libcosim", str(pkg),
                           str(out), "--step", repr(sc.step), "--steps", str(sc.n_ticks)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return results.read_csv(out)


def col(cols, data, name) -> np.ndarray:
    return data[:, 1 + cols.index(name)]


def assert_same(a, b, rtol=1e-12):
    """Every column both runs have agrees (to rtol, relative), and the time column exactly."""
    (ca, da), (cb, db) = a, b
    assert da.shape[0] == db.shape[0]
    assert np.array_equal(da[:, 0], db[:, 0])
    common = [c for c in ca if c in cb]
    assert len(common) >= min(4, len(ca)), (ca, cb)
    for c in common:
        np.testing.assert_allclose(col(ca, da, c), col(cb, db, c), rtol=rtol, atol=0, err_msg=c)
    return common


# -- 1. parameters that stick -------------------------------------------------------------
def test_parameters_survive_an_fmu_that_resets_them_in_setup(probes, tmp_path):
    """The 20-sim behaviour: fmi2SetupExperiment resets gain and bias. Set before it, as the
    master did, y came out 1 * 2 + 0 = 2; set after it, y = 69 * 2 + 1 = 139, as libcosim."""
    raw = system(probes, {"src": source(2.0),
                          "p": ("reset_in_setup", {"parameters": {"gain": 69.0, "bias": 1.0}})},
                 ["src.y -> p.u"])
    mine = ours(raw, tmp_path)
    assert np.all(col(*mine, "p.y") == 139.0)
    assert_same(mine, libcosim(raw, tmp_path))


def test_a_parameter_the_fmu_resets_later_is_an_error(probes, tmp_path):
    """gain reset in fmi2ExitInitializationMode: read back, it is refused with both values."""
    raw = system(probes, {"src": source(2.0),
                          "p": ("reset_in_exit", {"parameters": {"gain": 69.0}})},
                 ["src.y -> p.u"])
    proc, out = cli_run(raw, tmp_path, name="reset")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    for needle in ("p failed during initialisation", "c_probe_reset_exit.fmu",
                   "parameter gain", "69.0", "reads back 1.0", "fmi2ExitInitializationMode"):
        assert needle in line, (needle, line)


def test_a_parameter_the_fmu_changes_during_the_run_marks_it_incomplete(probes, tmp_path):
    """gain reset by the step that reaches 0.5 s: the results are kept, the run is not
    reported as completed, and the reason names the parameter and both values."""
    raw = system(probes, {"src": source(2.0),
                          "p": ("reset_in_step", {"parameters": {"gain": 69.0}})},
                 ["src.y -> p.u"])
    proc, out = cli_run(raw, tmp_path, name="reset_step")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] is False and summary["steps"] == 10
    for needle in ("parameter gain", "69.0", "reads back 1.0", "after the last step"):
        assert needle in summary["reason"], summary["reason"]
    cols, data = results.read_csv(out / "results.csv")
    assert col(cols, data, "p.y")[4] == 138.0 and col(cols, data, "p.y")[5] == 2.0


# -- 2. exact communication points ----------------------------------------------------------
def old_clock(n_steps: int, rate: float, period: float) -> list[int]:
    """The probe's sample count per step under the former arithmetic t = n * (1 / rate),
    h = 1 / rate: the test below would have failed with it."""
    step, k, count, out = 1.0 / rate, 1, 0, []
    for n in range(n_steps):
        t = n * step
        while k * period <= t + step:
            count += 1
            k += 1
        out.append(count)
    return out


def test_communication_points_are_exact_and_agree_with_libcosim(probes, tmp_path):
    raw = system(probes, {"src": source(1.0),
                          "p": ("plain", {"parameters": {"period": 0.1}}),
                          "slow": ("plain", {"rate_hz": 5.0, "parameters": {"period": 0.3}})},
                 ["src.y -> p.u", "src.y -> slow.u"], stop=6.0, rate=10.0)
    mine = ours(raw, tmp_path)
    cols, data = mine
    n = np.arange(data.shape[0])
    assert np.array_equal(data[:, 0], n / 10.0)                    # the time column
    assert np.array_equal(col(cols, data, "p.t_seen")[1:], (n[1:] - 1) / 10.0)
    assert np.array_equal(col(cols, data, "p.h_seen")[1:], n[1:] / 10.0 - (n[1:] - 1) / 10.0)
    # the clock compares k * 0.1 with t + h exactly, so its count depends on their bits
    samples = col(cols, data, "p.samples")
    assert not np.array_equal(samples, n.astype(float))           # it is sensitive to them
    # the slow component (every 2 ticks) steps over [t(n-1), t(n+1)]
    slow_t = col(cols, data, "slow.t_seen")
    assert np.array_equal(slow_t[2::2], (n[2::2] - 2) / 10.0)
    theirs = libcosim(raw, tmp_path)
    common = assert_same(mine, theirs, rtol=0.0)                    # step for step, exactly
    # the former arithmetic t = n * (1 / rate), h = 1 / rate fired it elsewhere
    assert old_clock(60, 10.0, 0.1) != list(col(*theirs, "p.samples")[1:])
    assert {"p.t_seen", "p.h_seen", "p.samples", "slow.t_seen", "slow.samples"} <= set(common)


def test_libcosim_keeps_every_sample_of_a_long_run(probes, tmp_path):
    """12,001 rows: libcosim's time series keep 10,000 samples unless sized to the run."""
    raw = system(probes, {"src": source(1.0), "p": ("plain", {"parameters": {"period": 0.01}})},
                 ["src.y -> p.u"], stop=30.0, rate=400.0)
    theirs = libcosim(raw, tmp_path)
    assert theirs[1].shape[0] == 12001
    assert np.all(np.isfinite(theirs[1]))
    assert_same(ours(raw, tmp_path), theirs, rtol=0.0)


# -- 3. initialisation whatever the order ---------------------------------------------------
CHAIN = {"a": ("plain", {"parameters": {"gain": 2.0, "bias": 1.0}}),
         "b": ("plain", {"parameters": {"gain": 3.0, "bias": 1.0}}),
         "c": ("plain", {"parameters": {"gain": -1.0}})}
CHAIN_LINKS = ["a.y -> b.u", "b.y -> c.u"]


@pytest.mark.parametrize("order", ["abc", "cba", "bca"])
def test_initialisation_does_not_depend_on_the_listed_order(probes, tmp_path, order):
    """c listed before b before a: the former sequential initialisation gave c the start
    value of b.y (0), so c.y started at 0 instead of -(3 * (2 * 0 + 1) + 1) = -4."""
    raw = system(probes, {k: CHAIN[k] for k in order}, CHAIN_LINKS)
    mine = ours(raw, tmp_path)
    assert col(*mine, "c.y")[0] == -4.0 and col(*mine, "b.y")[0] == 4.0
    assert_same(mine, libcosim(raw, tmp_path), rtol=1e-12)
    gs = ours({**raw, "algorithm": "gauss-seidel"}, tmp_path)
    assert col(*gs, "c.y")[0] == -4.0


def test_an_algebraic_loop_in_initialisation_is_reported(probes, tmp_path):
    raw = system(probes, {"a": ("plain", {"parameters": {"bias": 1.0}}),
                          "b": ("plain", {})}, ["a.y -> b.u", "b.y -> a.u"])
    proc, out = cli_run(raw, tmp_path, name="loop")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert "algebraic loop" in line and "a.y" in line and "b.y" in line, line


# -- 4. inputs given values -------------------------------------------------------------------
@pytest.mark.parametrize("interpolation", ["linear", "hold"])
def test_an_input_follows_a_csv_series(probes, tmp_path, interpolation):
    t = np.array([0.0, 0.25, 0.6, 1.0])
    u = np.array([1.0, 3.0, -2.0, 0.5])
    (tmp_path / "u.csv").write_text("time,command\n" + "".join(
        f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, u)))
    raw = system(probes, {"p": ("plain", {"parameters": {"gain": 2.0, "bias": 0.5},
                                           "inputs": {"u": {"file": "u.csv",
                                                            "column": "command",
                                                            "interpolation": interpolation}}})},
                 stop=1.0, rate=20.0)
    cols, data = ours(raw, tmp_path)
    ticks = np.arange(21) / 20.0
    want = np.interp(ticks, t, u) if interpolation == "linear" else \
        u[np.searchsorted(t, ticks, side="right") - 1]
    # y at t_(n+1) is computed from the input held over the step: its value at t_n
    held = np.concatenate([want[:1], want[:-1]])
    np.testing.assert_allclose(col(cols, data, "p.y"), 2.0 * held + 0.5, rtol=1e-15, atol=0)
    assert col(cols, data, "p.y")[0] == 2.5


@pytest.mark.parametrize("inputs, problem", [
    ({"u": {"file": "u.csv", "column": "cmd"}}, "has no column 'cmd' (did you mean 'command'?)"),
    ({"u": {"file": "short.csv", "column": "command"}}, "column must not decrease (0.5 then 0.2 s"),
    ({"u": {"file": "missing.csv", "column": "command"}}, "cannot read it"),
    ({"y": 1.0}, "inputs.y: is an output, not an input"),
    ({"gain": 1.0}, "inputs.gain: is a parameter, not an input; set it under parameters"),
    ({"u": "fast"}, "components.p.inputs.u: expected a finite number instead of 'fast', or a "
                    "series"),
])
def test_bad_input_values_are_refused(probes, tmp_path, inputs, problem):
    (tmp_path / "u.csv").write_text("time,command\n0,1\n1,2\n")
    (tmp_path / "short.csv").write_text("time,command\n0,1\n0.5,2\n0.2,3\n")
    raw = system(probes, {"p": ("plain", {"inputs": inputs})})
    proc, out = cli_run(raw, tmp_path, name="bad")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and problem in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_connected_input_cannot_also_take_a_value(probes, tmp_path):
    raw = system(probes, {"a": ("plain", {}), "b": ("plain", {"inputs": {"u": 1.0}})},
                 ["a.y -> b.u"])
    with pytest.raises(S.ScenarioError, match="already fed by a.y"):
        S.from_dict(raw, tmp_path / "x.yaml")


# -- 5. SSP read whole ------------------------------------------------------------------------
TRANSFORMED = ["a.y -> b.u", {"from": "b.y", "to": "c.u", "factor": 2.0, "offset": 1.0}]


def test_a_linear_transformation_is_applied_and_round_trips(probes, tmp_path):
    """factor 2, offset 1 on b.y -> c.u: applied, written to SSP, read back by import and
    by libcosim, and the three runs agree."""
    raw = system(probes, CHAIN, TRANSFORMED, stop=2.0)
    mine = ours(raw, tmp_path)
    assert np.all(col(*mine, "c.y") == -(2.0 * 4.0 + 1.0))
    sc = S.from_dict(raw, tmp_path / "probes.yaml")
    pkg = ssp.export(sc, tmp_path / "pkg" / "chain.ssp")
    text = zipfile.ZipFile(pkg).read("SystemStructure.ssd").decode()
    assert '<ssc:LinearTransformation factor="2.0" offset="1.0"/>' in text
    out = tmp_path / "imported"
    proc = run_cli("import", str(pkg), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    imported = results.read_csv(out / "results.csv")
    assert_same(mine, imported, rtol=0.0)
    assert_same(mine, libcosim(raw, tmp_path), rtol=1e-12)


def test_input_values_round_trip_through_ssp(probes, tmp_path):
    raw = system(probes, CHAIN, CHAIN_LINKS)
    raw["components"]["a"]["inputs"] = {"u": 0.5}
    sc = S.from_dict(raw, tmp_path / "probes.yaml")
    pkg = ssp.export(sc, tmp_path / "chain.ssp")
    imported, _ = __import__("master.interop.ssp_import", fromlist=["read"]).read(pkg, tmp_path / "x")
    assert imported["components"]["a"]["inputs"] == {"u": 0.5}
    assert "u" not in imported["components"]["a"].get("parameters", {})
    assert imported["components"]["a"]["parameters"] == {"gain": 2.0, "bias": 1.0}


def test_a_time_series_input_is_not_exported_silently(probes, tmp_path):
    (tmp_path / "u.csv").write_text("time,command\n0,1\n1,2\n")
    raw = system(probes, {"p": ("plain", {"inputs": {"u": {"file": "u.csv",
                                                           "column": "command"}}})})
    sc = S.from_dict(raw, tmp_path / "probes.yaml")
    with pytest.raises(S.ScenarioError, match="inputs.u: a time series"):
        ssp.export(sc, tmp_path / "p.ssp")
    assert not (tmp_path / "p.ssp").exists()


def ssd_package(tmp: Path, probes, body_edit, name="edited") -> Path:
    """Our export of a two-probe system, with its SystemStructure.ssd edited."""
    raw = system(probes, {"a": CHAIN["a"], "b": CHAIN["b"]}, ["a.y -> b.u"])
    sc = S.from_dict(raw, tmp / "probes.yaml")
    pkg = ssp.export(sc, tmp / "orig.ssp")
    return rewrite_zip(pkg, tmp / f"{name}.ssp", "SystemStructure.ssd", body_edit)


def test_import_starts_the_run_at_the_packages_start_time(probes, tmp_path):
    """An ssd:DefaultExperiment startTime is the run's start (it was refused while every
    run started at 0): the probe's steps start at 0.5 s, as the package says."""
    raw = system(probes, {"a": CHAIN["a"], "b": CHAIN["b"]}, ["a.y -> b.u"], stop=1.5,
                 start_time=0.5)
    pkg = ssp.export(S.from_dict(raw, tmp_path / "probes.yaml"), tmp_path / "late.ssp")
    with zipfile.ZipFile(pkg) as z:
        assert 'startTime="0.5" stopTime="1.5"' in z.read("SystemStructure.ssd").decode()
    proc = run_cli("import", str(pkg), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "out" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["time"]) for r in rows] == [(5 + k) / 10 for k in range(11)]
    assert [float(r["b.t_seen"]) for r in rows[1:]] == [(5 + k) / 10 for k in range(10)]


UNITS = ('<ssd:Units><ssc:Unit name="mm"><ssc:BaseUnit m="1" factor="0.001"/></ssc:Unit>'
         '<ssc:Unit name="m"><ssc:BaseUnit m="1"/></ssc:Unit></ssd:Units>')


def _units(text: str) -> str:
    text = text.replace('<ssd:Connector name="y" kind="output"><ssc:Real/>',
                        '<ssd:Connector name="y" kind="output"><ssc:Real unit="mm"/>', 1)
    i = text.index('<ssd:Component name="b"')
    text = text[:i] + text[i:].replace('<ssd:Connector name="u" kind="input"><ssc:Real/>',
                                       '<ssd:Connector name="u" kind="input"><ssc:Real unit="m"/>',
                                       1)
    return text.replace("</ssd:System>", "</ssd:System>\n  " + UNITS, 1)


def test_import_converts_between_connector_units(probes, tmp_path):
    """a.y in mm feeds b.u in m: b.u = a.y / 1000 (a.y = 1, so b.y = 3 * 0.001 + 1)."""
    pkg = ssd_package(tmp_path, probes, _units)
    out = tmp_path / "out"
    proc = run_cli("import", str(pkg), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    cols, data = results.read_csv(out / "results.csv")
    np.testing.assert_allclose(col(cols, data, "b.y"), 3.0 * 0.001 + 1.0, rtol=1e-15)


@pytest.mark.parametrize("edit, named", [
    (lambda t: t.replace('source="resources/b.fmu"', 'source="proxyfmu://localhost:9090?file=b.fmu"'),
     "proxyfmu://localhost:9090?file=b.fmu"),
    (lambda t: t.replace("<ssd:ParameterValues>", "<ssd:ParameterValues>", 1).replace(
        "</ssd:ParameterValues>", "</ssd:ParameterValues><ssd:ParameterMapping/>", 1),
     "ssd:ParameterMapping"),
    (lambda t: t.replace('endConnector="u"/>', 'endConnector="u"><ssc:EnumerationMapping'
                         'Transformation name="e"/></ssd:Connection>'),
     "ssc:EnumerationMappingTransformation"),
    (lambda t: t.replace("</ssd:Elements>", '<ssd:System name="inner"/></ssd:Elements>'),
     "ssd:System elements"),
    (lambda t: t.replace("<ssd:Connections>", "<ssd:SignalDictionaries/><ssd:Connections>"),
     "ssd:SignalDictionaries"),
    (lambda t: t.replace("<ssd:Connections>", "<ssd:Frobnicate/><ssd:Connections>"),
     "element ssd:Frobnicate is not supported"),
    (lambda t: _units(t).replace('endConnector="u"/>', 'endConnector="u"><ssc:Linear'
                                 'Transformation factor="2"/></ssd:Connection>'),
     "joins units 'mm' and 'm'"),
    (lambda t: t.replace('<ssv:Real value="2.0"/>', '<ssv:Enumeration value="two"/>'),
     "an ssv:Enumeration value ('two') for a variable that is not an Enumeration"),
])
def test_import_refuses_what_it_cannot_honour_by_name(probes, tmp_path, edit, named):
    pkg = ssd_package(tmp_path, probes, edit)
    proc = run_cli("import", str(pkg), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and named in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_multi_rate_round_trips_through_ssp(probes, tmp_path):
    """The step-size hint export writes is read back as the component's rate."""
    raw = system(probes, {"p": ("plain", {"rate_hz": 5.0, "inputs": {"u": 1.0}})})
    sc = S.from_dict(raw, tmp_path / "probes.yaml")
    pkg = ssp.export(sc, tmp_path / "mr.ssp")
    imported, _ = __import__("master.interop.ssp_import", fromlist=["read"]).read(pkg, tmp_path / "x")
    assert imported["components"]["p"]["rate_hz"] == pytest.approx(5.0, rel=1e-15)


@pytest.fixture(scope="module")
def echo(tmp_path_factory) -> Path:
    from pythonfmu.builder import FmuBuilder

    script = Path(__file__).resolve().parent / "py_fmu" / "probe_echo_slave.py"
    return FmuBuilder.build_FMU(script, dest=tmp_path_factory.mktemp("echo"))


def test_integer_and_boolean_maps_are_applied_and_round_trip(echo, tmp_path):
    """map {1: 10, 2: 20} and {true: false, false: true}: applied by our master, written as
    SSP mapping transformations, read back by import, same run."""
    raw = {"name": "maps", "stop_time": 0.5, "rate_hz": 10, "algorithm": "jacobi",
           "components": {"a": {"fmu": str(echo), "inputs": {"mode": 2, "flag": True}},
                          "b": {"fmu": str(echo)}},
           "connections": [{"from": "a.mode_out", "to": "b.mode", "map": {1: 10, 2: 20}},
                           {"from": "a.flag_out", "to": "b.flag",
                            "map": {True: False, False: True}}]}
    cols, data = mine = ours(raw, tmp_path)
    # in initialisation the echo's outputs are still their start values (0, false): 0 is not
    # in the map and passes, false becomes true; from the first step on, 2 -> 20, true -> false
    assert list(col(cols, data, "b.mode_out")) == [0.0, 20.0, 20.0, 20.0, 20.0, 20.0]
    assert list(col(cols, data, "b.flag_out")) == [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    sc = S.from_dict(raw, tmp_path / "maps.yaml")
    pkg = ssp.export(sc, tmp_path / "maps.ssp")
    text = zipfile.ZipFile(pkg).read("SystemStructure.ssd").decode()
    assert '<ssc:MapEntry source="2" target="20"/>' in text
    assert '<ssc:MapEntry source="true" target="false"/>' in text
    proc = run_cli("import", str(pkg), "--out", str(tmp_path / "imported"))
    assert proc.returncode == 0, proc.stderr
    assert_same(mine, results.read_csv(tmp_path / "imported" / "results.csv"), rtol=0.0)


@pytest.mark.parametrize("conn, problem", [
    ({"from": "a.y", "to": "b.u", "map": {1: 2}}, "a value map is for Integer and Boolean"),
    ({"from": "a.y", "to": "b.u", "map": {1: 2}, "factor": 2.0}, "a map or a factor"),
])
def test_bad_transformations_are_refused(probes, tmp_path, conn, problem):
    raw = system(probes, {"a": ("plain", {}), "b": ("plain", {})}, [conn])
    with pytest.raises(S.ScenarioError, match=problem):
        S.from_dict(raw, tmp_path / "x.yaml")


# -- 6. FMI 3.0 features refused before loading ------------------------------------------------
FMI3_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="probe3" instantiationToken="{{0}}">
  <CoSimulation modelIdentifier="probe3"/>
  <ModelVariables>
    <Float64 name="u" valueReference="1" causality="input" start="0"/>
    {extra}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""


def fmi3(tmp: Path, name: str, extra: str) -> Path:
    from fmpy import platform_tuple

    path = tmp / f"{name}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", FMI3_MD.format(extra=extra))
        z.writestr(f"binaries/{platform_tuple}/probe3.so", b"\x7fELF not loaded")
    return path


@pytest.mark.parametrize("extra, problem", [
    ('<Float64 name="k" valueReference="5" causality="parameter" variability="fixed" '
     'start="3"/><Float64 name="v" valueReference="2" causality="output" '
     'variability="continuous" initial="exact" start="0 0 0"><Dimension valueReference="5"/>'
     '</Float64>', "the size of its array variable v is the value reference 5, which is not "
     "a structural parameter or a constant"),
    ('<Clock name="tick" valueReference="3" causality="input" variability="discrete" '
     'intervalVariability="constant" intervalDecimal="0.1"/>',
     "it has clocks (tick): this master does not implement FMI 3.0 clocks"),
])
def test_unsupported_fmi3_features_are_refused_by_inspect_and_run(tmp_path, extra, problem):
    path = fmi3(tmp_path, "probe3", extra)
    proc = run_cli("inspect", str(path))
    assert proc.returncode == 0 and "this master cannot run it" in proc.stdout, proc.stdout
    assert problem in " ".join(proc.stdout.split()), proc.stdout
    raw = {"name": "f3", "stop_time": 0.1, "components": {"x": {"fmu": str(path)}}}
    proc, _ = cli_run(raw, tmp_path, name="f3")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert problem in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_a_binary_named_after_the_file_is_refused_saying_what_was_found(probes, tmp_path):
    bad = rewrite_zip(probes["plain"], tmp_path / "renamed.fmu", "", None,
                      rename=lambda n: n.replace("c_probe.so", "renamed.so"))
    raw = system(probes, {"p": ("plain", {})})
    raw["components"]["p"]["fmu"] = str(bad)
    with pytest.raises(S.ScenarioError) as err:
        S.from_dict(raw, tmp_path / "x.yaml")
    msg = str(err.value)
    assert "binaries/linux64/c_probe.so" in msg and "holds renamed.so" in msg, msg


# -- 7. a system that is not the robot -------------------------------------------------------------
def test_a_system_without_plant_and_trajectory_reports_its_run(probes, tmp_path):
    raw = system(probes, CHAIN, CHAIN_LINKS)
    raw["components"]["a"]["fmu"] = str(probes["banner"])
    proc, out = cli_run(raw, tmp_path, name="chain")
    assert proc.returncode == 0, proc.stderr
    assert "no accuracy metrics" in proc.stdout and "static" not in proc.stdout
    assert "final a.y" in proc.stdout and "final c.y" in proc.stdout
    assert "10 of 10" in proc.stdout
    assert "c_probe runtime" not in proc.stdout                 # the banner went to the log
    assert "c_probe runtime 1.0 (banner variant): instance a" in \
        (out / "fmu_output.log").read_text()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["static_error_um"] is None and summary["final_values"]["c.y"] == -4.0


def test_inspect_says_whether_the_master_runs_it_and_shows_the_default_experiment(tmp_path):
    """Text and --json: whether this master can run the FMU (and why not), and its default
    experiment (start, stop, step) or that it has none."""
    import json

    good = fmi3(tmp_path, "probe3", "")
    md = FMI3_MD.format(extra="").replace(
        '<CoSimulation modelIdentifier="probe3"/>',
        '<CoSimulation modelIdentifier="probe3"/>\n  '
        '<DefaultExperiment startTime="0.5" stopTime="2" stepSize="0.3"/>')
    with_de = rewrite_zip(good, tmp_path / "with_de.fmu", "modelDescription.xml",
                          lambda _: md)
    proc = run_cli("inspect", str(with_de))
    assert proc.returncode == 0, proc.stderr
    assert "default experiment: start 0.5 s, stop 2 s, step 0.3 s" in proc.stdout
    assert "this master can run it" in proc.stdout
    info = json.loads(run_cli("inspect", "--json", str(with_de)).stdout)
    assert info["runs_here"] is True and info["why_not"] is None
    assert info["default_experiment"] == {"start": 0.5, "stop": 2.0, "step": 0.3,
                                          "tolerance": None}
    # without one, and one this master cannot run: said in both outputs
    bad = fmi3(tmp_path, "probe3b", '<Clock name="blob" valueReference="4" '
               'causality="input" variability="discrete" intervalVariability="constant" '
               'intervalDecimal="0.1"/>')
    proc = run_cli("inspect", str(bad))
    assert "default experiment: none" in proc.stdout
    assert "this master cannot run it" in proc.stdout
    info = json.loads(run_cli("inspect", "--json", str(bad)).stdout)
    assert info["runs_here"] is False and "blob" in info["why_not"]
    assert info["default_experiment"] is None
