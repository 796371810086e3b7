"""String variables (issue 25, item 2) with a C FMU as other exporters write them
(tests/c_fmu/c_strings.c: a String parameter, input and output, and an Enumeration output).

Strings were exchanged as Integers (fmi2GetInteger on a String's value reference): an FMU
that refuses that call failed in initialisation and left a results.csv with one empty row;
this one, which numbers its Integers and Strings apart as FMI 2.0 allows, had its label
recorded as the Integer label_code that shares its value reference, in a run that said it
completed. A String input could not be given a value. Here they go through fmi2GetString and
fmi2SetString, are recorded in results.csv (quoted as the csv module quotes), and agree with
fmpy (which records no String: the FMU's checksums of its Strings stand for them), libcosim
and ecos (asked for the Strings themselves, tests/string_masters.py). What the master cannot
do with a String is refused before loading, naming the key.
"""
from __future__ import annotations

import csv
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from master import api
from master.cosim import engine, results
from master.cosim.isolation import IsolatedInstance
from master.interop import ssp

from c_fmus import C_DIR, build_probe, compile_c_fmu
from conftest import run_cli

HERE = Path(__file__).resolve().parent
STEP, STOP = 0.01, 0.05
N = round(STOP / STEP)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("strings")
    path, messages = compile_c_fmu(root, C_DIR / "c_strings.c", "c_strings",
                                   (C_DIR / "c_strings.xml").read_text(encoding="utf-8"))
    assert messages.strip() == "", messages
    return path


def checksum(text: str) -> int:
    """The FMU's checksum (c_strings.c): FNV-1a of the UTF-8 bytes, the low 31 bits."""
    h = 2166136261
    for b in text.encode("utf-8"):
        h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h & 0x7FFFFFFF


def system(fmu: Path, comps: dict, connections=(), record=None, algorithm="jacobi",
           **extra) -> dict:
    raw = {"name": "strings", "stop_time": STOP, "rate_hz": 1 / STEP, "algorithm": algorithm,
           "components": {n: {"fmu": str(fmu), **spec} for n, spec in comps.items()},
           "connections": list(connections), **extra}
    if record is not None:
        raw["record"] = list(record)
    return raw


def written(tmp: Path, raw: dict, name: str = "strings") -> Path:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(raw, allow_unicode=True))
    return path


def rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        table = list(csv.reader(f))
    return table[0], table[1:]


def refused(tmp: Path, raw: dict) -> str:
    """Run the scenario through the CLI: it must be refused before loading (exit 2, one
    line, no traceback, no results); the message."""
    out = tmp / "out"
    proc = run_cli("run", str(written(tmp, raw)), "--out", str(out))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (out / "results.csv").exists()
    return proc.stderr


# -- recording ---------------------------------------------------------------------------
def test_string_output_recorded(fmu, tmp_path):
    """A String output and an Enumeration output recorded with the numbers: the labels in
    results.csv read back by csv.reader as the FMU made them (a comma and quotes in the
    prefix), the summary's final value a string; the run takes the Python loop and says so."""
    prefix = 'A, "quoted"'
    raw = system(fmu, {"a": {"parameters": {"prefix": prefix}}},
                 record=["a.label", "a.phase", "a.x", "a.label_code"])
    out = tmp_path / "out"
    run = api.run(raw, out=out, where=tmp_path / "strings.yaml")
    assert run.completed, run.reason
    header, table = rows(out / "results.csv")
    assert header == ["time", "a.label", "a.phase", "a.x", "a.label_code"]
    assert len(table) == N + 1
    labels = [r[1] for r in table]
    assert labels == [f"{prefix}:none@{k}" for k in range(N + 1)]
    assert [float(r[2]) for r in table] == [1 + k % 3 for k in range(N + 1)]   # Enumeration
    assert [int(float(r[4])) for r in table] == [checksum(s) for s in labels]
    assert list(run["a.label"]) == labels
    assert run["a.x"].dtype == float and run.time.dtype == float
    cols, data = results.read_csv(out / "results.csv")   # the numbers' reader: one column
    assert data.shape == (N + 1, 5)                      # per field, a String one NaN
    assert list(data[:, 3]) == list(run["a.x"]) and all(data[:, 1] != data[:, 1])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["final_values"]["a.label"] == labels[-1]
    assert summary["final_values"]["a.x"] == pytest.approx(STOP)
    assert run.result.loop.startswith("python: a exchanges the String label")
    assert list(run.to_dataframe()["a.label"]) == labels


@pytest.mark.slow
def test_cli_shows_a_final_string(fmu, tmp_path):
    raw = system(fmu, {"a": {}}, record=["a.label", "a.steps"])
    proc = run_cli("run", str(written(tmp_path, raw)), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert f"'p:none@{N}'" in proc.stdout


# -- against fmpy ------------------------------------------------------------------------
def test_string_parameter_and_input_match_fmpy(fmu, tmp_path):
    """A String parameter and a String input given a constant: the FMU's outputs equal
    fmpy's with the same start values (the checksums show the Strings it was given), and
    the recorded label is the one whose checksum fmpy recorded."""
    import fmpy

    prefix, text = "préfixe", 'say "hi", twice'
    raw = system(fmu, {"a": {"parameters": {"prefix": prefix}, "inputs": {"text_in": text}}},
                 record=["a.label", "a.steps", "a.code", "a.label_code", "a.phase"])
    run = api.run(raw, where=tmp_path / "strings.yaml")
    assert run.completed, run.reason
    theirs = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=STEP,
                               start_values={"prefix": prefix, "text_in": text})
    assert len(theirs) == N + 1
    for name in ("steps", "code", "label_code", "phase"):
        assert list(run[f"a.{name}"]) == [float(v) for v in theirs[name]], name
    assert list(run["a.code"]) == [checksum(text)] * (N + 1)
    assert [checksum(s) for s in run["a.label"]] == list(theirs["label_code"])
    assert run["a.label"][-1] == f"{prefix}:{text}@{N}"


def test_string_override(fmu, tmp_path):
    """A dotted override (the API's overrides, a sweep's grid) sets a String parameter."""
    path = written(tmp_path, system(fmu, {"a": {}}, record=["a.label"]))
    run = api.run(path, {"components.a.parameters.prefix": "over"})
    assert run["a.label"][-1] == f"over:none@{N}"


# -- connections, against libcosim and ecos ----------------------------------------------
def connected(fmu) -> dict:
    return system(fmu, {"a": {"parameters": {"prefix": "A,1"}}, "b": {}},
                  ["a.label -> b.text_in"], record=["a.label", "b.label", "b.code"])


def test_connected_strings(fmu, tmp_path):
    """a's label feeds b's String input (Jacobi: b sees a's label of the tick before)."""
    run = api.run(connected(fmu), where=tmp_path / "strings.yaml")
    assert run.completed, run.reason
    a = [f"A,1:none@{k}" for k in range(N + 1)]
    assert list(run["a.label"]) == a
    assert list(run["b.label"]) == [f"p:{a[max(k - 1, 0)]}@{k}" for k in range(N + 1)]
    assert list(run["b.code"]) == [checksum(a[max(k - 1, 0)]) for k in range(N + 1)]


@pytest.mark.slow
def test_isolated_fmu_exchanges_strings(fmu, tmp_path):
    """isolation: process: the Strings cross the channel to and from the FMU's process."""
    raw = connected(fmu)
    plain = api.run(raw, where=tmp_path / "strings.yaml")
    for comp in raw["components"].values():
        comp["isolation"] = "process"
    sc = api.load(raw, where=tmp_path / "strings.yaml")
    instances = engine.make_instances(sc, "fmu")
    assert all(isinstance(i, IsolatedInstance) for i in instances.values())
    isolated = engine.run(sc, instances)
    assert isolated.completed, isolated.reason
    for col in raw["record"]:
        assert list(isolated.column(col)) == list(plain[col]), col


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_connected_strings_match_other_masters(fmu, tmp_path, tool):
    """The same String connection, and a String input given a constant (SSP: a value in
    the component's parameter set), exported as SSP: libcosim's and ecos's Strings (read
    from each tool) and libcosim's numbers (master.interop.external) equal ours."""
    if importlib.util.find_spec("libcosimpy" if tool == "libcosim" else "ecospy") is None:
        pytest.skip(f"{tool} is not installed")     # ecospy is not imported here: it needs TBB
    raw = connected(fmu)
    raw["components"]["c"] = {"fmu": str(fmu), "inputs": {"text_in": 'hello, "x"'}}
    raw["record"].append("c.label")
    run = api.run(raw, where=tmp_path / "strings.yaml")
    sc = api.load(raw, where=tmp_path / "strings.yaml")
    package = ssp.export(sc, tmp_path / "strings.ssp")
    out = tmp_path / f"{tool}.csv"
    proc = subprocess.run([sys.executable, str(HERE / "string_masters.py"), tool, str(package),
                           str(out), str(STEP), str(N), "a.label", "b.label", "c.label"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    header, table = rows(out)
    first = 1 if tool == "libcosim" else 0      # libcosim initialises in its first step
    assert [float(r[0]) for r in table] == [k * STEP for k in range(first, N + 1)]
    for j, col in enumerate(header[1:], 1):
        assert [r[j] for r in table] == list(run[col][first:]), col
    assert run["c.label"][-1] == f'p:hello, "x"@{N}'
    if tool == "libcosim":
        out = tmp_path / "numbers.csv"
        proc = subprocess.run([sys.executable, "-m", "master.interop.external", tool,
                               str(package), str(out), "--step", str(STEP), "--steps",
                               str(N)], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
        cols, data = results.read_csv(out)
        assert list(data[:, 1 + cols.index("b.code")]) == list(run["b.code"])


def test_fmi3_strings_and_a_connection_across_versions(fmu, tmp_path):
    """An FMI 3.0 FMU's String parameter, input and output (fmi3GetString/fmi3SetString,
    tests/c_fmu/c_strings3.c) equal fmpy's numbers, and its label feeds the FMI 2.0 FMU."""
    import fmpy

    fmu3, messages = compile_c_fmu(tmp_path, C_DIR / "c_strings3.c", "c_strings3",
                                   (C_DIR / "c_strings3.xml").read_text(encoding="utf-8"))
    assert messages.strip() == "", messages
    raw = system(fmu, {"b": {}}, ["a.label -> b.text_in"],
                 record=["a.label", "a.code", "a.steps", "b.label", "b.code"])
    raw["components"] = {"a": {"fmu": str(fmu3), "parameters": {"prefix": "q,3"},
                               "inputs": {"text_in": "hi"}}, **raw["components"]}
    run = api.run(raw, where=tmp_path / "strings.yaml")
    assert run.completed, run.reason
    theirs = fmpy.simulate_fmu(str(fmu3), stop_time=STOP, output_interval=STEP,
                               start_values={"prefix": "q,3", "text_in": "hi"})
    assert list(run["a.code"]) == [float(v) for v in theirs["code"]] == [checksum("hi")] * (N + 1)
    assert list(run["a.steps"]) == [float(v) for v in theirs["steps"]]
    a = [f"q,3:hi@{k}" for k in range(N + 1)]
    assert list(run["a.label"]) == a
    assert list(run["b.label"]) == [f"p:{a[max(k - 1, 0)]}@{k}" for k in range(N + 1)]


# -- refused before loading --------------------------------------------------------------
@pytest.mark.parametrize("change, expected", [
    (lambda r: r["components"]["a"]["parameters"].update(prefix=True),
     "components.a.parameters.prefix: expected a string (quote it) instead of true"),
    (lambda r: r.update(connections=["a.x -> b.text_in"]), "a.x is Real, b.text_in is String"),
    (lambda r: r.update(connections=["a.steps -> b.text_in"]),
     "a.steps is Integer, b.text_in is String"),
    (lambda r: r["components"]["a"]["parameters"].update(prefix=3),
     "components.a.parameters.prefix: expected a string (quote it) instead of 3"),
    (lambda r: r["components"]["b"].update(inputs={"text_in": 3}),
     "components.b.inputs.text_in: expected a string (quote it) instead of 3"),
    (lambda r: r["components"]["a"]["parameters"].update(prefix="a\0b"),
     "components.a.parameters.prefix: a String cannot hold a NUL character"),
    (lambda r: r["components"]["b"].update(inputs={"text_in": {"file": "s.csv",
                                                               "column": "v"}}),
     "components.b.inputs.text_in: a String input takes one string, not a series"),
    (lambda r: r.update(connections=[{"from": "a.label", "to": "b.text_in",
                                      "map": {1: 2}}]),
     "a value map is for Integer and Boolean connections; this one is String"),
    (lambda r: r.update(metrics={"reference": "a.label", "actual": "b.label"}),
     "metrics.reference: a.label is a String; the metrics measure numbers"),
])
def test_string_misuse_refused_before_loading(fmu, tmp_path, change, expected):
    """Each refused by the checks (nothing loaded), naming the key, in one line."""
    raw = system(fmu, {"a": {"parameters": {"prefix": "A"}}, "b": {}}, [], record=["a.x"])
    change(raw)
    with pytest.raises(api.ScenarioError) as err:
        api.load(raw, where=tmp_path / "strings.yaml")
    assert expected in str(err.value)
    assert all(len(p.splitlines()) == 1 for p in err.value.problems), err.value.problems


@pytest.mark.slow
def test_cli_refuses_a_string_mismatch(fmu, tmp_path):
    """From the command line: exit 2, one line, no traceback, no results."""
    raw = system(fmu, {"a": {}, "b": {}}, ["a.x -> b.text_in"], record=["a.x"])
    stderr = refused(tmp_path, raw)
    assert "connections[0]: a.x is Real, b.text_in is String" in stderr
    assert len(stderr.strip().splitlines()) == 1, stderr


def test_failed_initialisation_leaves_no_empty_row(tmp_path):
    """A run that fails in initialisation: results.csv holds the header only, not a row
    of empty cells (time included)."""
    probe = build_probe(tmp_path)
    raw = {"name": "bad", "stop_time": 0.1, "rate_hz": 10.0,
           "components": {"p": {"fmu": str(probe), "parameters": {"period": 0.0}}},
           "record": ["p.y"]}
    out = tmp_path / "out"
    run = api.run(raw, out=out, where=tmp_path / "bad.yaml")
    assert not run.completed and "period = 0" in run.reason
    assert len(run.result.data) == 0
    header, table = rows(out / "results.csv")
    assert header == ["time", "p.y"] and table == []
    assert json.loads((out / "summary.json").read_text())["final_values"] == {}
