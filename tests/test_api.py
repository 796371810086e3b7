"""The Python API (master.api): the example script runs, a run gives what the CLI gives, bit
for bit, overrides and dicts work, columns are read by name, and errors are the CLI's."""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from master import api
from master.study import metrics
from master.cosim import results

from conftest import REPO, SCENARIOS, run_cli, sensor_sweep

SQUARE = SCENARIOS / "square.yaml"


def test_the_example_script_runs_and_prints_its_figures():
    proc = subprocess.run([sys.executable, str(REPO / "docs" / "api_example.py")],
                          capture_output=True, text=True, timeout=600, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    static = api.run(SQUARE).summary["static_error_um"]     # the run the script prints
    assert lines[0].startswith(f"square, 10 um camera: static {static:.1f} um"), lines
    assert "100 um camera" in lines[1] and "largest X error" in lines[2]
    assert "improved law" in lines[3] and lines[4].startswith("DataFrame:")


def test_a_run_equals_the_cli_run_bit_for_bit(tmp_path, fmu_dir):
    mine = api.run(SQUARE, out=tmp_path / "api")
    proc = run_cli("run", str(SQUARE), "--out", str(tmp_path / "cli"))
    assert proc.returncode == 0, proc.stderr
    cols, data = results.read_csv(tmp_path / "cli" / "results.csv")
    assert mine.columns == cols and np.array_equal(mine.result.data, data)
    api_summary = json.loads((tmp_path / "api" / "summary.json").read_text())
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    for key in metrics.METRICS:
        assert api_summary[key] == cli_summary[key] == mine.summary[key], key
    assert mine.summary["status"] == "completed"


def test_overrides_dicts_and_named_columns(fmu_dir):
    noisy = api.run(SQUARE, {"components.camera.parameters.sigma": 100e-6}, mode="in-process")
    assert noisy.scenario.component("camera").parameters["sigma"] == 100e-6
    raw = api.read(SQUARE)
    raw["components"]["camera"]["parameters"]["sigma"] = 100e-6
    same = api.run(raw, mode="in-process", where=SQUARE)
    assert np.array_equal(same.result.data, noisy.result.data)
    assert np.array_equal(noisy["plant.x"], noisy.result.data[:, 1 + noisy.columns.index(
        "plant.x")])
    assert noisy.time[0] == 0.0 and noisy.time[-1] == 1.75 and "camera.x_m" in noisy
    with pytest.raises(KeyError, match="'plant.w' is not recorded"):
        noisy["plant.w"]


def test_an_override_of_a_misspelt_component_or_key_names_the_close_one():
    """An override into a component the scenario lacks names it and the close match, and
    the scenario's components; one whose head is not a scenario key likewise; a component
    the overrides add whole (with its fmu) is taken."""
    with pytest.raises(api.ScenarioError) as err:
        api.load(SQUARE, {"components.camra.parameters.sigma": 1e-5})
    assert str(err.value).endswith("overrides: components.camra.parameters.sigma: the "
                                   "scenario has no component 'camra' (did you mean "
                                   "'camera'?); its components: plant, camera, trajectory, "
                                   "controller"), str(err.value)
    with pytest.raises(api.ScenarioError, match=r"'stop_tme' is not a scenario key \(did "
                                                r"you mean 'stop_time'\?\)"):
        api.load(SQUARE, {"stop_tme": 1.0})
    sc = api.load(SQUARE, {"components.spare.fmu": "encoders",
                           "components.spare.parameters.resolution": 1e-6})
    assert sc.component("spare").parameters["resolution"] == 1e-6


def test_the_version(tmp_path):
    from importlib.metadata import version

    proc = run_cli("--version")
    assert proc.returncode == 0 and proc.stdout.strip() == \
        f"orthoglide-cosim {version('orthoglide-cosim')}"


def test_piped_output_is_not_wrapped(tmp_path):
    """Output that is not a terminal keeps its lines whole: the results line, with two
    long paths, is one line (rich would wrap it at 80 columns)."""
    out = tmp_path / ("a_rather_long_folder_name_for_the_results_of_this_run" * 2)
    proc = run_cli("run", str(SQUARE), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.startswith("results:"))
    assert line == f"results: {out / 'results.csv'}, {out / 'summary.json'}", line


def test_errors_are_the_clis(tmp_path):
    with pytest.raises(api.ScenarioError) as err:
        api.run(SQUARE, {"components.camera.parameters.sigma": -1.0})
    assert "components.camera.parameters.sigma" in str(err.value)
    assert "below its minimum" in str(err.value)
    push_out = {"name": "push_out", "stop_time": 1.0,       # no controller, gravity along +X
                "components": {"plant": {"fmu": "plant", "parameters": {"gx": 30.0,
                                                                        "gz": 0.0}}}}
    failed = api.run(push_out, mode="in-process", where=tmp_path / "push_out.yaml")
    assert failed.completed is False and "outside the workspace" in failed.reason
    assert 1 < len(failed.time) < 401 and failed.summary["status"] == "failed"


def test_a_sweep_returns_its_table(tmp_path):
    sweep = sensor_sweep(tmp_path, {"fine": 10.0e-6, "coarse": 100.0e-6})
    table = api.sweep(sweep, workers=1)
    assert [r["sensor_accuracy_um"] for r in table] == [10.0, 100.0]
    # sweep seed 0 (the square file's own seed is 1): the run of that seed, exactly
    seed0 = api.run(SQUARE, {"seed": 0}, mode="in-process")
    assert table[0]["static_um"] == seed0.summary["static_error_um"]
    assert table[1]["static_um"] > table[0]["static_um"]


def test_a_sweep_s_scheduler_is_checked_by_its_argument_s_name(tmp_path):
    sweep = sensor_sweep(tmp_path, {"fine": 10.0e-6})
    with pytest.raises(api.InputError, match="^scheduler: expected the address of a Dask "
                                             "scheduler, tcp://HOST:PORT, not int$"):
        api.sweep(sweep, scheduler=8786)
    with pytest.raises(api.InputError, match="^scheduler 'inproc://x': an inproc:// "):
        api.sweep(sweep, scheduler="inproc://x")
    with pytest.raises(api.InputError, match="^workers: a local cluster's size; with "
                                             "scheduler the scheduler's workers run"):
        api.sweep(sweep, scheduler="tcp://127.0.0.1:1", workers=2)
    with pytest.raises(api.MasterError, match="^scheduler 'tcp://127.0.0.1:1': cannot "
                                              "reach it"):
        api.sweep(sweep, scheduler="tcp://127.0.0.1:1")


@pytest.mark.slow
def test_a_sweep_on_a_scheduler_returns_the_local_table(tmp_path, dask_scheduler):
    sweep = sensor_sweep(tmp_path, {"fine": 10.0e-6, "coarse": 100.0e-6})
    assert api.sweep(sweep, scheduler=dask_scheduler) == api.sweep(sweep, workers=1)


def test_fingerprint_check_reports_what_differs(tmp_path, monkeypatch, capsys):
    from master.study import fingerprint

    prints = {"square fmu": "aa", "square in-process": "aa"}
    monkeypatch.setattr(fingerprint, "fingerprints", lambda seeds=0: dict(prints))
    kept = tmp_path / "before.json"
    assert fingerprint.main(["--write", str(kept)]) == 0
    assert fingerprint.main(["--check", str(kept)]) == 0
    prints["square fmu"] = "bb"
    assert fingerprint.main(["--check", str(kept)]) == 1
    out = capsys.readouterr().out
    assert "DIFFERS square fmu: aa -> bb" in out and "1 of 2 fingerprints identical" in out


def test_fingerprints_of_a_scenario_are_those_of_its_run(fmu_dir):
    from master.study import fingerprint

    res = api.run(SQUARE, mode="in-process").result
    assert fingerprint._digest(res.columns, res.data) == \
        fingerprint._digest(list(res.columns), res.data.copy())
    other = api.run(SQUARE, {"seed": 5}, mode="in-process").result
    assert fingerprint._digest(res.columns, res.data) != \
        fingerprint._digest(other.columns, other.data)
