"""Bad scenarios: one line per problem on stderr naming the file and key, exit code 2,
no traceback, nothing loaded or written."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
import yaml

from conftest import SCENARIOS, run_cli

SQUARE = yaml.safe_load((SCENARIOS / "square.yaml").read_text())


def write(tmp_path: Path, raw_or_text) -> Path:
    path = tmp_path / "bad.yaml"
    text = raw_or_text if isinstance(raw_or_text, str) else yaml.safe_dump(raw_or_text)
    path.write_text(text)
    return path


def check(tmp_path: Path, raw_or_text, *needles: str) -> str:
    path = write(tmp_path, raw_or_text)
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert str(path) in lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert not out.exists(), "nothing may be written for a bad scenario"
    assert "built" not in proc.stdout + proc.stderr
    return lines[0]


def square(**changes) -> dict:
    raw = yaml.safe_load(yaml.safe_dump(SQUARE))
    raw.update(changes)
    return raw


def test_malformed_yaml(tmp_path):
    text = textwrap.dedent("""\
        name: x
        stop_time: 1.0
        components:
          plant: {fmu: plant
        """)
    check(tmp_path, text, "malformed YAML", "line")


def test_unknown_top_level_key_with_close_match(tmp_path):
    raw = square()
    raw["stop_tme"] = raw.pop("stop_time")
    path = write(tmp_path, raw)
    proc = run_cli("run", str(path))
    assert proc.returncode == 2
    assert "stop_tme: unknown key (did you mean 'stop_time'?)" in proc.stderr
    assert "stop_time: required key is missing" in proc.stderr
    assert all(str(path) in line for line in proc.stderr.strip().splitlines())


def test_unknown_component_key(tmp_path):
    raw = square()
    raw["components"]["camera"]["paramters"] = raw["components"]["camera"].pop("parameters")
    check(tmp_path, raw, "components.camera.paramters", "did you mean 'parameters'")


def test_unknown_parameter(tmp_path):
    raw = square()
    raw["components"]["camera"]["parameters"]["sigm"] = 1e-5
    check(tmp_path, raw, "components.camera.parameters.sigm", "did you mean 'sigma'")


def test_misspelled_component_in_connection(tmp_path):
    raw = square()
    raw["connections"][0] = "plnt.{x,y,z} -> camera.{x,y,z}"
    check(tmp_path, raw, "connections[0]", "no component 'plnt'", "did you mean 'plant'")


def test_misspelled_variable_in_connection(tmp_path):
    raw = square()
    raw["connections"][1] = "camera.{x_m,y_m,z_m,t_fram} -> controller.{x_m,y_m,z_m,t_frame}"
    check(tmp_path, raw, "connections[1]", "camera has no variable 't_fram'",
          "did you mean 't_frame'")


def test_output_connected_to_output(tmp_path):
    raw = square()
    raw["connections"].append("plant.x -> camera.x_m")
    check(tmp_path, raw, "connections[6]", "camera.x_m is an output, expected an input")


def test_rate_not_a_multiple_of_the_base_tick(tmp_path):
    raw = square()
    raw["components"]["camera"]["rate_hz"] = 300.0
    check(tmp_path, raw, "components.camera.rate_hz", "300 Hz", "whole number")


def test_missing_fmu_file(tmp_path):
    raw = square()
    raw["components"]["plant"]["fmu"] = "no/such/plant.fmu"
    check(tmp_path, raw, "components.plant.fmu", "no such FMU file")


def test_unknown_component_kind(tmp_path):
    raw = square()
    raw["components"]["plant"]["fmu"] = "plnt"
    check(tmp_path, raw, "components.plant.fmu", "did you mean 'plant'")


def test_missing_scenario_file(tmp_path):
    proc = run_cli("run", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2
    assert "no such scenario file" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("value", [-1.0, "soon"])
def test_bad_stop_time(tmp_path, value):
    check(tmp_path, square(stop_time=value), "stop_time")
