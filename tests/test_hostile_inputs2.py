"""More of the hostile-input corpus (issue 22): Booleans given for numbers, numbers too large
for the master, console markup in names, the Python API's arguments, and a plot of a run
that has no rows. The contract is test_hostile_inputs.py's: exit code 2 and one line naming
the file and the key (or the option) on the command line; the documented exception types,
naming the argument, in the API."""
from __future__ import annotations

import copy
import json

import pytest
import yaml

from master import api
from master.cosim import scenario as S

from conftest import SCENARIOS, rewrite_zip
from test_hostile_inputs import SQUARE, _package, assert_refused, cli, edit

SHORT = {"stop_time": 0.6}          # the square's settle and a little of its path


def _scenario_file(tmp_path, raw: dict, name: str = "bad.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw, allow_unicode=True))
    return path


def _square(**changes) -> dict:
    """The square scenario with dotted keys changed (``components.camera.rate_hz``)."""
    return edit(**changes)(copy.deepcopy(SQUARE))


def _split_x(transformation: dict) -> dict:
    """The square with plant.x -> camera.x as a connection with a transformation."""
    raw = copy.deepcopy(SQUARE)
    raw["connections"][0] = "plant.{y,z} -> camera.{y,z}"
    raw["connections"].append({"from": "plant.x", "to": "camera.x", **transformation})
    return raw


# -- 1. Booleans are not numbers ------------------------------------------------------------
BOOLEAN_CASES = {
    "seed": (_square(seed=True), "seed"),
    "stop_time": (_square(stop_time=True), "stop_time"),
    "rate_hz": (_square(rate_hz=True), "rate_hz"),
    "component rate_hz": (_square(**{"components.camera.rate_hz": True}),
                          "components.camera.rate_hz"),
    "timeout_s": (_square(**{"components.camera.isolation": "process",
                             "components.camera.timeout_s": True}),
                  "components.camera.timeout_s"),
    "factor": (_split_x({"factor": True}), "connections.6.factor"),
    "offset": (_split_x({"offset": False}), "connections.6.offset"),
    "window start": (_square(**{"metrics.window": [True, None]}), "metrics.window.0"),
    "window end": (_square(**{"metrics.window": [0.5, True]}), "metrics.window.1"),
}


@pytest.mark.parametrize("case", list(BOOLEAN_CASES))
def test_a_boolean_is_not_taken_for_a_number(tmp_path, case):
    raw, key = BOOLEAN_CASES[case]
    path = _scenario_file(tmp_path, raw)
    res = cli("run", str(path), "--out", str(tmp_path / "out"))
    given = "false" if case == "offset" else "true"
    assert_refused(res, str(path), f"{key}: expected", f"(got {given})")
    assert not (tmp_path / "out").exists()


def test_a_boolean_is_not_taken_for_a_number_through_the_api():
    with pytest.raises(api.ScenarioError, match="seed: expected"):
        api.load(SCENARIOS / "square.yaml", {"seed": True})
    with pytest.raises(api.ScenarioError, match="stop_time: expected"):
        api.run(SCENARIOS / "square.yaml", {"stop_time": True}, mode="in-process")


@pytest.mark.parametrize("kwargs, needle", [
    ({"seeds": True}, "seeds: expected a whole number"),
    ({"seeds": 0}, "seeds: expected a whole number"),
    ({"seeds": 2.5}, "seeds: expected a whole number"),
    ({"workers": True}, "workers: expected a whole number"),
    ({"workers": 0}, "workers: expected a whole number"),
    ({"mode": "warp"}, "mode: expected 'fmu' or 'in-process' instead of 'warp'"),
])
def test_the_sweep_api_checks_its_arguments_before_anything_runs(kwargs, needle):
    with pytest.raises(api.InputError, match=needle):
        api.sweep(SCENARIOS / "paper_tables.yaml", **kwargs)


@pytest.mark.parametrize("vtype, value, needle", [
    ("Real", True, "expected a finite number instead of true"),
    ("Integer", False, "expected an integer instead of false"),
    ("Boolean", 1.0, "expected true or false instead of 1.0"),
    ("Boolean", 0, "expected true or false instead of 0"),
    ("Real", 10 ** 400, "expected a finite number"),
])
def test_a_parameter_value_must_be_of_its_variables_type(vtype, value, needle):
    var = S.Variable("p", "parameter", vtype, "", "fixed")
    assert needle in S._value_problem(var, value)


# -- 2. numbers beyond what the master can do -------------------------------------------------
@pytest.mark.parametrize("changes, needle", [
    ({"stop_time": 1e308}, "stop_time: 1e+308 s at 400 Hz is more than"),
    ({"rate_hz": 1e308}, "stop_time: 1.75 s at 1e+308 Hz is 1.75e+308 ticks"),
    ({"components.camera.parameters.sigma": 10 ** 400}, "sigma: expected a finite number"),
    ({"components.plant.parameters.n_substeps": 10 ** 400}, "outside the FMI Integer range"),
])
def test_numbers_too_large_for_the_master_are_one_line(tmp_path, changes, needle):
    path = _scenario_file(tmp_path, _square(**changes))
    assert_refused(cli("run", str(path), "--out", str(tmp_path / "out")), str(path), needle,
                   "10,000,000" if "ticks" in needle else "")
    with pytest.raises(api.ScenarioError, match=needle.split(": ", 1)[0]):
        api.run(SCENARIOS / "square.yaml", changes, mode="in-process")


def test_an_ssp_stop_time_too_long_is_one_line(tmp_path):
    pkg = _package(tmp_path, lambda t: t.replace('stopTime="1"', 'stopTime="1e308"'))
    res = cli("import", str(pkg), "--step", "0.01", "--out", str(tmp_path / "out"))
    assert res.exit_code == 2 and "Traceback" not in res.stderr, (res.stderr, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    assert f"{pkg}: stop_time: 1e+308 s at 100 Hz is more than" in res.stderr, res.stderr


# -- 3. console markup in names is shown as it is -------------------------------------------
@pytest.mark.parametrize("name", ["[/nope]", "[bold]x[/bold]", "[link=file:///etc]y"])
def test_markup_in_a_scenario_name_is_shown_literally(tmp_path, name):
    raw = _square(**SHORT, name=name)
    path = _scenario_file(tmp_path, raw)
    res = cli("run", str(path), "--mode", "in-process", "--out", str(tmp_path / "out"))
    assert res.exit_code == 0, (res.stdout, res.stderr, res.exception)
    assert res.stdout.startswith(f"{name}: "), res.stdout


@pytest.mark.parametrize("name", ["[/nope]", "[bold]x[/bold]"])
def test_markup_in_an_fmus_model_name_is_shown_literally(tmp_path, fmu_dir, name):
    fmu = rewrite_zip(fmu_dir / "camera.fmu", tmp_path / "camera.fmu", "modelDescription.xml",
                      lambda md: md.replace('modelName="OrthoglideCamera"',
                                            f'modelName="{name}"')
                      .replace('name="sigma"', f'name="{name}"', 1))
    res = cli("inspect", str(fmu))
    assert res.exit_code == 0, (res.stdout, res.stderr, res.exception)
    assert res.stdout.startswith(f"{name} (camera.fmu)"), res.stdout
    table = res.stdout.split("\n", 3)[3]              # the variables' (its cells fold)
    assert name[:8] in table, res.stdout


# -- 4. the API's arguments ------------------------------------------------------------------
def _recursive() -> dict:
    raw = api.read(SCENARIOS / "square.yaml")
    raw["metrics"]["window"] = [0.0, raw]
    return raw


def _deep() -> dict:
    raw = api.read(SCENARIOS / "square.yaml")
    node = raw["components"]["camera"]["parameters"]["sigma"] = {}
    for _ in range(5000):
        node["a"] = {}
        node = node["a"]
    return raw


SQ = SCENARIOS / "square.yaml"
API_CASES = {
    "a dict that contains itself": (lambda: api.load(_recursive(), where=SQ),
                                    api.ScenarioError, "contains itself"),
    "a dict nested too deeply": (lambda: api.load(_deep(), where=SQ), api.ScenarioError,
                                 "nested too deeply"),
    "an override that contains itself": (lambda: api.load(SQ, {"record": [_recursive()]}),
                                         api.ScenarioError, "contains itself"),
    "a dict as a parameter": (lambda: api.load(SQ, {"components.camera.parameters.sigma":
                                                    {"a": 1}}),
                              api.ScenarioError, "sigma: expected"),
    "a number as the source": (lambda: api.load(42), api.ScenarioError,
                               "source: expected the path of a scenario file or a dict"),
    "None as the source": (lambda: api.run(None), api.ScenarioError, "source: expected"),
    "a list as the source": (lambda: api.load([SQ]), api.ScenarioError, "source: expected"),
    "a number to read": (lambda: api.read(42), api.ScenarioError, "path: expected"),
    "a number as the sweep": (lambda: api.sweep(42), api.ScenarioError, "path: expected"),
    "a missing file": (lambda: api.run("no/such.yaml"), api.ScenarioError,
                       "no/such.yaml: no such scenario file"),
    "a missing sweep file": (lambda: api.sweep("no/such.yaml"), api.ScenarioError,
                             "no/such.yaml: no such sweep file"),
    "a list of overrides": (lambda: api.load(SQ, [1]), api.InputError,
                            "overrides: expected a dict"),
    "an override key that is not text": (lambda: api.load(SQ, {1: 2}), api.InputError,
                                         "overrides: expected dotted keys"),
    "a number as where": (lambda: api.load(api.read(SQ), where=42), api.InputError,
                          "where: expected a path"),
    "a number as fmu_dir": (lambda: api.run(SQ, fmu_dir=42), api.InputError,
                            "fmu_dir: expected a path"),
    "a file as fmu_dir": (lambda: api.run(SQ, SHORT, fmu_dir=SQ), api.InputError,
                          f"fmu_dir: {SQ} is not a folder"),
    "a number as out": (lambda: api.run(SQ, out=42), api.InputError, "out: expected a path"),
    "an unknown mode": (lambda: api.run(SQ, SHORT, mode="warp"), api.InputError,
                        "mode: expected 'fmu' or 'in-process' instead of 'warp'"),
    "overrides on a loaded scenario": (lambda: api.run(api.load(SQ), {"seed": 2}),
                                       api.InputError, "overrides: "),
}


@pytest.mark.parametrize("case", list(API_CASES))
def test_the_api_raises_its_documented_types_naming_the_argument(case):
    call, kind, needle = API_CASES[case]
    with pytest.raises(kind) as info:
        call()
    assert needle in str(info.value), str(info.value)
    assert all(line.strip() for line in str(info.value).splitlines()), str(info.value)


def test_an_unknown_mode_runs_nothing(tmp_path):
    with pytest.raises(api.InputError):
        api.run(SQ, SHORT, mode="warp", out=tmp_path / "out")
    assert not (tmp_path / "out").exists()


# -- 5. a plot of a run with no rows ---------------------------------------------------------
def _failed_run(tmp_path, rows: int):
    """A results folder as a run that failed at its initialisation leaves it (``rows``: how
    many rows of zeros it kept)."""
    from master.cosim import results
    from master.study import metrics

    sc = S.load(SQ)
    files = results.RunFiles(tmp_path / "r", sc, measure=metrics.accuracy)
    files.finish(None, "plant failed during initialisation: the model said no")
    if rows:
        csv = tmp_path / "r" / "results.csv"
        width = len(csv.read_text().splitlines()[0].split(","))
        with open(csv, "a") as f:
            for i in range(rows):
                f.write(",".join([f"{i / 400}"] + ["0.0"] * (width - 1)) + "\n")
    return tmp_path / "r"


@pytest.mark.parametrize("rows", [0, 1])
def test_a_plot_of_a_run_without_rows_says_why(tmp_path, rows):
    folder = _failed_run(tmp_path, rows)
    res = cli("plot", str(folder))
    assert_refused(res, str(folder / "results.csv"),
                   f"{rows} row(s), nothing to plot",
                   "the run failed: plant failed during initialisation: the model said no")
    assert not (folder / "path_error.png").exists()
    assert json.loads((folder / "summary.json").read_text())["status"] == "failed"
