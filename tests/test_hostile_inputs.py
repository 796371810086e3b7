"""A corpus of hostile and broken inputs, generated here (no checked-in binaries), and a
property-based test that mutates valid scenarios. The contract for every case: exit code 2,
one line on stderr naming the file (and the key where there is one), no traceback, nothing
written (no --out folder, nothing left in the temporary folder).

The cases run the CLI in-process (click's runner) to keep the suite fast; a few also run as
a user would, in a subprocess, so that the in-process runner is not the only witness.
"""
from __future__ import annotations

import copy
import os
import stat
import zipfile
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from master.cosim import scenario as S
from master.cli import main

from conftest import SCENARIOS, run_cli

SQUARE = S.read_raw(SCENARIOS / "square.yaml")
PROBE_FREE = SCENARIOS / "square.yaml"


@pytest.fixture(autouse=True)
def _empty_tmp(tmp_path, monkeypatch):
    """Each case runs with an empty temporary folder of its own, which must stay empty."""
    import tempfile

    tmp = tmp_path / "system_tmp"
    tmp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp))
    yield
    left = sorted(p.name for p in tmp.iterdir())
    assert not left, f"left in the temporary folder: {left}"


def cli(*args, env=None):
    return CliRunner().invoke(main, list(args), env=env, catch_exceptions=True)


def assert_refused(res, where: str, *needles, code=2):
    """The contract: exit code, no traceback, one line per problem on stderr, each naming
    the file ``where``; the first problem's line holds the needles (one problem per case)."""
    assert res.exit_code == code, (res.exit_code, res.stdout, res.stderr, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = [ln for ln in res.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert "Traceback" not in res.stderr
    for n in (where, *needles):
        assert n in lines[0], (n, lines[0])


# -- scenario files: the YAML itself ----------------------------------------------------------
def _bomb(levels: int = 9) -> str:
    text = 'a0: &a0 ["x","x","x","x","x","x","x","x","x"]\n'
    for i in range(1, levels):
        text += f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]\n"
    return text


YAML_CASES = {
    "alias bomb": (_bomb(), "aliases are expanded"),
    "duplicate key": ("stop_time: 1\nstop_time: 2\ncomponents: {}\n", "given twice"),
    "duplicate component": ("stop_time: 1\ncomponents:\n  camera: {fmu: camera}\n"
                            "  camera: {fmu: plant}\n", "'camera' is given twice"),
    "python tag": ("!!python/object/apply:os.system ['true']\n", "malformed YAML"),
    "not a mapping": ("- 1\n- 2\n", "expected a mapping"),
    "empty": ("", "expected a mapping"),
    "tab indentation": ("stop_time: 1\n\tcomponents: {}\n", "malformed YAML"),
    "unclosed bracket": ("stop_time: [1\n", "malformed YAML"),
    "deep nesting": ("x: " + "[" * 3000 + "]" * 3000 + "\n", "nested too deeply"),
    "huge file": ("# " + "x" * 1_100_000 + "\n", "larger than"),
    "unknown key": ("stop_time: 1\nsed: 1\ncomponents: {p: {fmu: plant}}\n",
                    "sed: unknown key (did you mean 'seed'?)"),
}


@pytest.mark.parametrize("case", list(YAML_CASES))
def test_hostile_yaml(tmp_path, case):
    text, needle = YAML_CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert_refused(cli("run", str(path), "--out", str(tmp_path / "out")), str(path), needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("data, needle", [
    (b"\xff\xfes\x00t\x00o\x00p\x00", "not UTF-8"),                         # UTF-16
    (b"stop_time: 1\ncomponents: {p: {fmu: \xe9}}\n", "not UTF-8"),           # Latin-1
    (b"\x00\x01\x02\x03" * 100, "malformed YAML"),
])
def test_undecodable_files(tmp_path, data, needle):
    path = tmp_path / "bad.yaml"
    path.write_bytes(data)
    assert_refused(cli("run", str(path)), str(path), needle)


@pytest.mark.parametrize("target, needle", [
    ("/dev/zero", "not a regular file"),
    ("missing.yaml", "no such scenario file"),
])
def test_files_that_are_not_scenarios(tmp_path, target, needle):
    path = target if target.startswith("/") else str(tmp_path / target)
    if target.startswith("/") and not Path(target).exists():
        pytest.skip(f"{target} does not exist here")
    assert_refused(cli("run", path), path, needle)


def test_unreadable_file(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root reads any file")
    path = tmp_path / "locked.yaml"
    path.write_text("stop_time: 1\n")
    path.chmod(0)
    assert_refused(cli("run", str(path)), str(path), "cannot read")


# -- scenario values ------------------------------------------------------------------------------
def edit(**changes):
    """A function laying dotted keys (components.camera.parameters.sigma) on the square."""
    def apply(raw):
        for dotted, value in changes.items():
            node = raw
            *parents, leaf = dotted.split(".")
            for p in parents:
                node = node.setdefault(p, {})
            node[leaf] = value
        return raw
    return apply


VALUE_CASES = {
    "stop_time inf": (edit(stop_time=float("inf")), "stop_time"),
    "stop_time nan": (edit(stop_time=float("nan")), "stop_time"),
    "stop_time huge": (edit(stop_time=100000.0), "stop_time: 100000 s at 400 Hz"),
    "stop_time negative": (edit(stop_time=-1.0), "stop_time"),
    "stop_time string": (edit(stop_time="long"), "stop_time"),
    "rate_hz inf": (edit(rate_hz=float("inf")), "rate_hz"),
    "rate_hz huge": (edit(rate_hz=1e9), "ticks, more than"),
    "rate_hz zero": (edit(rate_hz=0), "rate_hz"),
    "fmu path with a NUL": (edit(**{"components.plant.fmu": "p\x00.fmu"}),
                            "components.plant.fmu: not a usable path"),
    "seed negative": (edit(seed=-1), "seed"),
    "seed huge": (edit(seed=2 ** 40), "seed"),
    "seed bool": (edit(**{"components.camera.parameters.seed": True}), "expected an integer"),
    "component seed huge": (edit(**{"components.camera.parameters.seed": 2 ** 31}),
                            "FMI Integer range"),
    "component seed negative": (edit(**{"components.camera.parameters.seed": -3}),
                                "below its minimum"),
    "sigma true": (edit(**{"components.camera.parameters.sigma": True}), "finite number"),
    "sigma negative": (edit(**{"components.camera.parameters.sigma": -1e-6}),
                       "below its minimum"),
    "sigma string": (edit(**{"components.camera.parameters.sigma": "small"}), "finite number"),
    "sigma inf": (edit(**{"components.camera.parameters.sigma": float("inf")}), "finite"),
    "frame_rate zero": (edit(**{"components.camera.parameters.frame_rate": 0.0}),
                        "frame_rate"),
    "latency negative": (edit(**{"components.camera.parameters.latency": -0.1}), "latency"),
    "latency beyond the run": (edit(**{"components.camera.parameters.latency": 5.0}),
                               "no frame would ever arrive"),
    "n_substeps huge": (edit(**{"components.plant.parameters.n_substeps": 2_000_000_000}),
                        "above its maximum 1000"),
    "n_substeps zero": (edit(**{"components.plant.parameters.n_substeps": 0}),
                        "below its minimum 1"),
    "n_substeps fraction": (edit(**{"components.plant.parameters.n_substeps": 2.5}),
                            "expected an integer"),
    "mass negative": (edit(**{"components.plant.parameters.m_platform": -1.0}),
                      "m_platform: -1 is below"),
    "c_bar above one": (edit(**{"components.plant.parameters.c_bar": 1.5}), "above its maximum"),
    "law unknown": (edit(**{"components.controller.parameters.law": "best"}), "law"),
    "law number": (edit(**{"components.controller.parameters.law": 3}), "expected a string"),
    "shape number": (edit(**{"components.trajectory.parameters.shape": 1}), "expected a string"),
    "shape unknown": (edit(**{"components.trajectory.parameters.shape": "hexagon"}),
                      "shape: expected one of square, circle, step"),
    "size zero": (edit(**{"components.trajectory.parameters.size": 0.0}), "size: expected"),
    "friction option": (edit(**{"components.controller.parameters.friction_compensation": 7}),
                        "above its maximum 2"),
    "unknown parameter": (edit(**{"components.camera.parameters.sigmaa": 1e-6}),
                          "did you mean 'sigma'"),
    "output as parameter": (edit(**{"components.camera.parameters.x_m": 1.0}), "is an output"),
    "rate not a divisor": (edit(**{"components.camera.rate_hz": 300.0}), "divided by a whole"),
    "unknown fmu kind": (edit(**{"components.camera.fmu": "kamera"}), "did you mean 'camera'"),
    "missing fmu file": (edit(**{"components.camera.fmu": "nowhere.fmu"}), "no such FMU"),
    "window reversed": (edit(**{"metrics.window": [1.0, 0.5]}), "metrics.window"),
    "window beyond stop": (edit(**{"metrics.window": [0.0, 99.0]}), "metrics.window"),
    "connection garbage": (edit(connections=["plant.x camera.x"]), "expected 'a.out -> b.in'"),
    "connection to output": (edit(connections=["plant.x -> camera.x_m"]), "is an output"),
    "connection count": (edit(connections=["plant.{x,y} -> camera.{x,y,z}"]),
                         "2 outputs for 3 inputs"),
    "record unknown": (edit(record=["plant.w"]), "plant has no variable 'w'"),
    "identification level": (edit(**{"components.controller.identification.level": "perfect"}),
                             "identification.level"),
    "input given to a parameter": (edit(**{"components.camera.inputs.sigma": 1.0}),
                                   "not an input"),
    "connection as a number": (edit(connections=[42]), "connections.0"),
    "base loop": (edit(base="bad.yaml"), "includes itself"),
}


@pytest.mark.parametrize("case", list(VALUE_CASES))
def test_hostile_values(tmp_path, case):
    change, needle = VALUE_CASES[case]
    raw = change(copy.deepcopy(SQUARE))
    raw.pop("base", None) if case != "base loop" else None
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    res = cli("run", str(path), "--out", str(tmp_path / "out"))
    assert_refused(res, str(path), needle)
    assert not (tmp_path / "out").exists()


# -- archives: FMUs and SSP packages ----------------------------------------------------------------
def zip_with(path: Path, entries: dict, symlink: str | None = None) -> Path:
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in entries.items():
            z.writestr(name, data)
        if symlink:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            z.writestr(info, "/etc/passwd")
    return path


MD = '<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="g">' \
     '<CoSimulation modelIdentifier="m"/><ModelVariables/><ModelStructure/>' \
     '</fmiModelDescription>'
ARCHIVES = {
    "not a zip": (lambda p: (p.write_bytes(b"PK\x03\x04 broken"), p)[1], "not an FMU"),
    "no model description": (lambda p: zip_with(p, {"readme.txt": "x"}), "no modelDescription"),
    "malformed model description": (lambda p: zip_with(p, {"modelDescription.xml": "<fmi"}),
                                    "cannot be read"),
    "xml entity bomb": (lambda p: zip_with(p, {"modelDescription.xml":
                        '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaaaaaaaa">'
                        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]><x>&b;</x>'}),
                        "cannot be read"),
    "zip slip": (lambda p: zip_with(p, {"modelDescription.xml": MD,
                                        "../../evil.so": "x"}), "outside its folder"),
    "absolute entry": (lambda p: zip_with(p, {"modelDescription.xml": MD,
                                              "/tmp/evil.so": "x"}), "outside its folder"),
    "symlink entry": (lambda p: zip_with(p, {"modelDescription.xml": MD},
                                         symlink="binaries/linux64/m.so"), "symbolic link"),
    "zip bomb": (lambda p: zip_with(p, {"modelDescription.xml": MD,
                                        "big.bin": b"\0" * (600 * 1024 * 1024)}),
                 "more than the 512 MB allowed"),
    "no binary": (lambda p: zip_with(p, {"modelDescription.xml": MD}), "no binary"),
    "fmi 1.0": (lambda p: zip_with(p, {"modelDescription.xml": MD.replace(
        'fmiVersion="2.0"', 'fmiVersion="1.0"')}), "FMI 1.0 is not supported"),
    "model exchange only": (lambda p: zip_with(p, {"modelDescription.xml": MD.replace(
        '<CoSimulation modelIdentifier="m"/>', '<ModelExchange modelIdentifier="m"/>')}),
                            "model exchange only"),
}


@pytest.mark.parametrize("case", list(ARCHIVES))
def test_hostile_fmus(tmp_path, case, monkeypatch):
    if case == "zip bomb" and os.environ.get("ORTHOGLIDE_MAX_ARCHIVE_MB"):
        pytest.skip("the archive limit is overridden in this environment")
    monkeypatch.setenv("TMPDIR", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    make, needle = ARCHIVES[case]
    fmu = make(tmp_path / "bad.fmu")
    raw = copy.deepcopy(SQUARE)
    raw["components"]["encoders"] = {"fmu": str(fmu)}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    res = cli("run", str(path), "--out", str(tmp_path / "out"))
    assert_refused(res, str(path), "components.encoders.fmu", needle)
    res = cli("inspect", str(fmu))                     # the same checks
    assert needle in " ".join((res.stdout + res.stderr).split()), res.stdout + res.stderr
    assert not (tmp_path / "out").exists() and not any((tmp_path / "tmp").iterdir())
    assert not (tmp_path.parent / "evil.so").exists() and not Path("/tmp/evil.so").exists()


def _many_variables(path: Path, n: int) -> Path:
    """An FMU whose model description declares n Real variables (and no binary)."""
    one = '<ScalarVariable name="v{0}" valueReference="{0}"><Real/></ScalarVariable>\n'
    body = "".join(one.format(i) for i in range(n))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        z.writestr("modelDescription.xml",
                   MD.replace("<ModelVariables/>", f"<ModelVariables>{body}</ModelVariables>"))
    return path


@pytest.mark.parametrize("env, n, needle", [
    ({"ORTHOGLIDE_MAX_FMU_VARIABLES": "100"}, 101,
     "declares 101 model variables, more than the 100 this master reads "
     "(ORTHOGLIDE_MAX_FMU_VARIABLES raises the limit)"),
    ({}, 100_001, "declares 100,001 model variables, more than the 100,000"),
    ({"ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB": "1"}, 20_000,
     "modelDescription.xml is 1.5 MB, more than the 1 MB this master parses "
     "(ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB raises the limit)"),
    ({}, 1_000_000, "modelDescription.xml is 76.1 MB, more than the 64 MB"),
    ({"ORTHOGLIDE_MAX_FMU_VARIABLES": "many"}, 1,
     "ORTHOGLIDE_MAX_FMU_VARIABLES='many': expected a whole number >= 1"),
], ids=["over a lowered limit", "over the default", "over a lowered size", "10^6 variables",
        "a bad limit"])
def test_a_model_description_too_large_is_refused_before_it_is_parsed(tmp_path, monkeypatch,
                                                                      env, n, needle):
    """10^6 variables (a 153 MB description) took `run` 38 s and 3.1 GB, `inspect --json`
    past 5 GB: the size and the count of variables are bounded (and said) before fmpy parses
    the whole description into a tree."""
    for name in ("ORTHOGLIDE_MAX_FMU_VARIABLES", "ORTHOGLIDE_MAX_MODEL_DESCRIPTION_MB"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    import fmpy

    def never(*args, **kwargs):
        raise AssertionError("fmpy parsed the model description")

    monkeypatch.setattr(fmpy, "read_model_description", never)
    fmu = _many_variables(tmp_path / "many.fmu", n)
    raw = copy.deepcopy(SQUARE)
    raw["components"]["encoders"] = {"fmu": str(fmu)}
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert_refused(cli("run", str(path), "--out", str(tmp_path / "out")), str(path),
                   "components.encoders.fmu: many.fmu: ", needle)
    assert_refused(cli("inspect", "--json", str(fmu)), str(fmu), needle)
    assert not (tmp_path / "out").exists()


def _package(tmp: Path, edit_ssd) -> Path:
    """A tiny SSP package of one missing-binary FMU, its SSD edited."""
    ssd = ('<?xml version="1.0"?><ssd:SystemStructureDescription version="1.0" name="s" '
           'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
           'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">'
           '<ssd:System name="s"><ssd:Elements><ssd:Component name="c" '
           'source="resources/c.fmu"/></ssd:Elements></ssd:System>'
           '<ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>')
    return zip_with(tmp / "s.ssp", {"SystemStructure.ssd": edit_ssd(ssd),
                                    "resources/c.fmu": b"not an fmu"})


SSP_CASES = {
    "outside source": (lambda t: t.replace('source="resources/c.fmu"',
                                           'source="../../etc/x.fmu"'), "outside the package"),
    "absolute source": (lambda t: t.replace('source="resources/c.fmu"',
                                            'source="/etc/x.fmu"'), "outside the package"),
    "outside ssv": (lambda t: t.replace('source="resources/c.fmu"/>', 'source="resources/c.fmu">'
                                        '<ssd:ParameterBindings><ssd:ParameterBinding '
                                        'source="/etc/passwd"/></ssd:ParameterBindings>'
                                        '</ssd:Component>'), "outside the package"),
    "no step": (lambda t: t, "no fixed step"),
    "text stop time": (lambda t: t.replace('stopTime="1"', 'stopTime="soon"'),
                       "stopTime='soon': expected a number"),
    "zero stop time": (lambda t: t.replace('stopTime="1"', 'stopTime="0"'),
                       "stopTime='0': expected a positive number"),
    "entity bomb": (lambda t: t.replace('<?xml version="1.0"?>', '<?xml version="1.0"?>'
                                        '<!DOCTYPE x [<!ENTITY a "aaaa">]>'), "malformed XML"),
}


@pytest.mark.parametrize("case", list(SSP_CASES))
def test_hostile_ssp(tmp_path, case):
    change, needle = SSP_CASES[case]
    pkg = _package(tmp_path, change)
    res = cli("import", str(pkg), "--out", str(tmp_path / "out"))
    assert_refused(res, str(pkg), needle)
    assert "imported.yaml" not in res.stderr and "/etc/passwd" not in res.stdout
    assert not (tmp_path / "out").exists()


def test_zip_slip_ssp_is_refused_before_unpacking(tmp_path):
    pkg = zip_with(tmp_path / "slip.ssp", {"SystemStructure.ssd": "<x/>",
                                           "../../slipped.txt": "x"})
    assert_refused(cli("import", str(pkg)), str(pkg), "outside its folder")
    assert not (tmp_path.parent / "slipped.txt").exists()


def test_import_of_an_unpacked_folder_writes_nothing_into_it(tmp_path):
    folder = tmp_path / "pkg"
    folder.mkdir()
    (folder / "SystemStructure.ssd").write_text("<not-ssd/>")
    before = sorted(p.name for p in folder.iterdir())
    res = cli("import", str(folder), "--out", str(tmp_path / "out"))
    assert res.exit_code == 2
    assert sorted(p.name for p in folder.iterdir()) == before


# -- command-line arguments -------------------------------------------------------------------------
@pytest.mark.parametrize("args, needle", [
    (["import", "x.ssp", "--step", "-1"], "--step -1: expected a positive"),
    (["run", str(PROBE_FREE), "--mode", "quantum"], "--mode"),
    (["run", str(PROBE_FREE), "--algorithm", "newton"], "--algorithm"),
    (["plot", "/nonexistent/results"], "/nonexistent/results"),
])
def test_bad_arguments(args, needle):
    res = cli(*args)
    assert res.exit_code == 2 and needle in res.stderr, (res.exit_code, res.stderr)
    assert res.exception is None or isinstance(res.exception, SystemExit)


def test_plot_on_a_broken_results_file(tmp_path):
    (tmp_path / "results.csv").write_text("time,plant.x\n0.0,abc\n1,\n")
    res = cli("plot", str(tmp_path))
    assert res.exit_code == 2 and "Traceback" not in res.stderr, (res.stderr, res.exception)
    assert str(tmp_path) in res.stderr


# -- as a user would: a few of the cases in a subprocess ------------------------------------------
@pytest.mark.parametrize("case", ["alias bomb", "duplicate component"])
def test_the_contract_holds_in_a_real_process(tmp_path, case):
    text, needle = YAML_CASES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"), timeout=60)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and str(path) in lines[0], lines


# -- property: mutations of valid scenarios -------------------------------------------------------
def _leaves(raw, prefix=()):
    if isinstance(raw, dict):
        for k, v in raw.items():
            yield from _leaves(v, (*prefix, k))
    elif isinstance(raw, list):
        for i, v in enumerate(raw):
            yield from _leaves(v, (*prefix, i))
    else:
        yield prefix


LEAVES = list(_leaves(SQUARE))
JUNK = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 63, 2 ** 63),
                 st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12),
                 st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=4),
                                                                      st.integers(), max_size=2))


@pytest.mark.slow
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(where=st.sampled_from(LEAVES), value=JUNK, delete=st.booleans())
def test_mutated_scenarios_are_run_or_refused_in_one_line(tmp_path_factory, where, value,
                                                          delete):
    """Any mutation of a valid scenario is accepted by the checks or refused by them with
    ScenarioError messages that each name the file: never another exception."""
    raw = copy.deepcopy(SQUARE)
    node = raw
    for k in where[:-1]:
        node = node[k]
    if delete and isinstance(node, dict):
        del node[where[-1]]
    else:
        node[where[-1]] = value
    path = tmp_path_factory.mktemp("prop") / "mutated.yaml"
    try:
        path.write_text(yaml.safe_dump(raw))
    except (yaml.YAMLError, ValueError):
        return
    try:
        S.load(path)
    except S.ScenarioError as exc:
        for line in str(exc).splitlines():
            assert line.startswith(str(path)), line


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full here")
def test_an_output_that_cannot_be_written_is_one_line_not_a_traceback(tmp_path):
    """Standard output on a full device: one line on stderr with the reason, exit status 1."""
    import subprocess
    import sys

    from conftest import REPO

    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "master", "run",
                               str(SCENARIOS / "square.yaml"), "--out", str(tmp_path / "r")],
                              stdout=full, stderr=subprocess.PIPE, text=True, cwd=REPO,
                              timeout=300)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines == ["error: a write failed: No space left on device"], lines
