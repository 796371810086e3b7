"""The study's settings through SSP: ``export`` writes them in our own annotation (type
``org.orthoglide-cosim.study``), ``import`` reads them back, so that the import of our own
package reports the figures (and the window) of the scenario's run with the same
algorithm. A package without the annotation is measured over the whole run and the import
says so in one line; a malformed annotation is one line naming the package, the file and
the annotation; ``import`` writes to ``results/<name>-ssp`` and never touches a folder
another command wrote."""
from __future__ import annotations

import hashlib
import json
import re

import pytest
import yaml

from master import api
from master.cosim.errors import ScenarioError
from master.interop import ssp, ssp_import

from conftest import SCENARIOS, rewrite_zip, run_cli
from test_hostile_inputs import assert_refused, cli

STOP = 1.2            # s: the square shortened (its window: 0.5 s to the stop time)
FIGURES = ("static_error_um", "dynamic_error_um", "max_error_um", "bias_um",
           "tracking_mean_um", "tracking_std_um", "start_overshoot_um", "metrics_window_s",
           "steps", "sim_time_s", "final_values")
AT = "SystemStructure.ssd: ssc:Annotation type='org.orthoglide-cosim.study': "


def digests(folder) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def square(tmp_path_factory, fmu_dir):
    """The square shortened to STOP s, as a scenario file; its Jacobi run (the default
    results/square of a working folder) and its package (export --out pkg)."""
    tmp = tmp_path_factory.mktemp("roundtrip")
    raw = yaml.safe_load((SCENARIOS / "square.yaml").read_text())
    raw["stop_time"] = STOP
    path = tmp / "square.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))     # the stepping order kept
    run = run_cli("run", str(path), "--algorithm", "jacobi", cwd=tmp)
    assert run.returncode == 0, run.stderr
    proc = run_cli("export", str(path), "--out", str(tmp / "pkg"))
    assert proc.returncode == 0, proc.stderr
    return tmp, tmp / "pkg" / "square.ssp", run.stdout


def test_import_of_our_package_reports_the_runs_figures(square):
    """Before: the whole run's 0 to 1.75 s (277.7 um static) against the run's 0.5 to 1.75 s
    (383.4 um), silently. Now every figure of summary.json is the run's, exactly, and both
    print the same window."""
    tmp, pkg, run_out = square
    before = digests(tmp / "results" / "square")
    proc = run_cli("import", str(pkg), cwd=tmp)
    assert proc.returncode == 0, proc.stderr
    ours = json.loads((tmp / "results" / "square" / "summary.json").read_text())
    theirs = json.loads((tmp / "results" / "square-ssp" / "summary.json").read_text())
    assert ours["metrics_window_s"] == [0.5, STOP]
    assert ours["static_error_um"] > 0
    for key in FIGURES:
        assert theirs[key] == ours[key], key
    assert theirs["scenario"] == ours["scenario"] == "square"
    header = f"accuracy over 0.5 to {STOP:g} s"
    assert header in run_out and header in proc.stdout, proc.stdout
    for row in ("static (mean error)", "dynamic (std of error)"):
        printed = [re.search(rf"{re.escape(row)}\s*\S\s*([\d.]+ um)", text).group(1)
                   for text in (run_out, proc.stdout)]
        assert printed[0] == printed[1], (row, printed)
    # the import said that the scenario itself steps Gauss-Seidel, and did not touch the run
    assert "the scenario square steps gauss-seidel; this import steps jacobi" in proc.stderr
    assert "no org.orthoglide-cosim.study annotation" not in proc.stdout + proc.stderr
    assert digests(tmp / "results" / "square") == before


def test_import_never_touches_another_commands_folder(square, tmp_path):
    """--out the run's own folder: refused in one line, every file there byte-identical (it
    was replaced, the run's figure deleted); an earlier import's folder is replaced; a
    folder of files no lock file vouches for is refused and keeps no lock file."""
    tmp, pkg, _ = square
    run_dir = tmp / "results" / "square"
    before = digests(run_dir)
    res = cli("import", str(pkg), "--out", str(run_dir))
    assert_refused(res, f"--out {run_dir}: holds the files of run (process ",
                   "results.csv, summary.json", "import never replaces another command's files")
    assert digests(run_dir) == before
    # an earlier import's results: replaced (as a run replaces its own)
    again = run_cli("import", str(pkg), "--out", str(tmp_path / "imp"))
    assert again.returncode == 0, again.stderr
    again = run_cli("import", str(pkg), "--out", str(tmp_path / "imp"))
    assert again.returncode == 0, again.stderr
    # files of unknown origin
    stray = tmp_path / "stray"
    stray.mkdir()
    (stray / "results.csv").write_text("mine\n")
    res = cli("import", str(pkg), "--out", str(stray))
    assert_refused(res, f"--out {stray}: holds the files of another command", "results.csv")
    assert sorted(p.name for p in stray.iterdir()) == ["results.csv"]
    assert (stray / "results.csv").read_text() == "mine\n"


def strip_study(text: str) -> str:
    out, n = re.subn(r'\s*<ssc:Annotation type="org\.orthoglide-cosim\.study">.*?'
                     r"</ssc:Annotation>", "", text, flags=re.S)
    assert n == 1
    return out


def test_a_package_without_the_annotation_says_its_window(square, tmp_path):
    """A package made elsewhere (ours without the annotation): the whole run, said in one
    line, and measured so."""
    _, pkg, _ = square
    bare = rewrite_zip(pkg, tmp_path / "bare.ssp", "SystemStructure.ssd", strip_study)
    proc = run_cli("import", str(bare), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    said = [ln for ln in proc.stderr.splitlines() if "org.orthoglide-cosim.study" in ln]
    assert said == [f"{bare}: no org.orthoglide-cosim.study annotation (a package made "
                    f"elsewhere): accuracy over the whole run, 0 to {STOP:g} s"], proc.stderr
    assert f"accuracy over 0 to {STOP:g} s" in proc.stdout
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["metrics_window_s"] == [0.0, STOP]


def test_a_stop_time_before_the_windows_end_cuts_it_and_says_so(square, tmp_path):
    _, pkg, _ = square
    raw, _, study = ssp_import.read_package(pkg, tmp_path / "x", stop_time=0.9)
    assert raw["metrics"]["window"] == [0.5, 0.9] and study.cut_from == (0.5, STOP)
    with pytest.raises(ScenarioError, match=AT + "the metrics window starts at 0.5 s, not "
                                                  "before --stop-time 0.5 s"):
        ssp_import.read_package(pkg, tmp_path / "y", stop_time=0.5)


def test_the_study_is_read_back_whole(square, tmp_path):
    _, pkg, _ = square
    raw, _, study = ssp_import.read_package(pkg, tmp_path / "x")
    assert raw["metrics"] == {"reference": "{trajectory.x,trajectory.y,trajectory.z}",
                              "actual": "{plant.x,plant.y,plant.z}", "window": [0.5, STOP]}
    assert raw["name"] == "square" and raw["controller"] == "controller"
    assert (study.algorithm, study.rate_hz, study.window) == ("gauss-seidel", 400.0, (0.5, STOP))


def test_the_rate_travels_as_the_scenario_gives_it(tmp_path, fmu_dir):
    """At 210 Hz, 1 / (1 / 210) is not 210: the import took the rate from the base step."""
    sc = api.load(SCENARIOS / "square.yaml", {"rate_hz": 210, "stop_time": 1.0,
                                              "components.camera.parameters.frame_rate": 210.0})
    assert 1.0 / sc.step != 210.0
    pkg = ssp.export(sc, tmp_path / "s.ssp")
    raw, _, _ = ssp_import.read_package(pkg, tmp_path / "x")
    assert raw["rate_hz"] == 210.0


def test_a_scenario_without_metrics_has_none_on_import(tmp_path, fmu_dir):
    """metrics: null in the scenario; without the annotation the library's default (the
    whole run) would have measured it."""
    sc = api.load(SCENARIOS / "square.yaml", {"metrics": None})
    assert not sc.reference
    pkg = ssp.export(sc, tmp_path / "s.ssp")
    raw, _, study = ssp_import.read_package(pkg, tmp_path / "x")
    assert raw["metrics"] is None and study.window is None


MALFORMED = {
    "stop not a number": (('stop="1.2"', 'stop="soon"'), "oc:Metrics stop='soon': expected a number"),
    "empty window": (('start="0.5"', 'start="1.2"'), "oc:Metrics start='1.2' stop='1.2': expected "
                     "0 <= start < stop <= the stop time (1.2 s)"),
    "window past the stop time": (('stop="1.2"', 'stop="2.0"'), "stop='2.0': expected 0 <= start"),
    "no start": (('start="0.5" ', ''), "oc:Metrics has no start attribute"),
    "unknown component": (('reference="trajectory.x"', 'reference="path.x"'),
                          "oc:Signal reference='path.x': expected component.output of one of "
                          "the system's components (plant, camera, trajectory, controller)"),
    "unknown output": (('actual="plant.y"', 'actual="plant.why"'),
                       "oc:Signal actual='plant.why': plant has no output 'why'"),
    "a parameter, not an output": (('reference="trajectory.x"', 'reference="trajectory.size"'),
                                   "trajectory has no output 'size'"),
    "no signal": ((re.compile(r"(\s*<oc:Signal [^>]*/>)+"), ""), "oc:Metrics: expected at least one "
                  "oc:Signal in it"),
    "later version": (('version="1"', 'version="2"'), "oc:Study version='2': expected '1'"),
    "no rate": (('rateHz="400.0" ', ''), "oc:Study has no rateHz attribute"),
    "rate not the step's": (('rateHz="400.0"', 'rateHz="200.0"'), "oc:Study rateHz=200.0 "
                            "disagrees with osp:FixedStepAlgorithm baseStepSize=0.0025"),
    "unknown algorithm": (('algorithm="gauss-seidel"', 'algorithm="euler"'),
                          "oc:Study algorithm='euler': expected 'gauss-seidel' or 'jacobi'"),
    "unknown controller": (('controller="controller"', 'controller="ctc"'),
                           "oc:Study controller='ctc': expected one of the system's components"),
    "unknown attribute": (('version="1"', 'version="1" window="0.5"'),
                          "oc:Study attribute 'window': expected only algorithm, controller, "
                          "rateHz, scenario, version"),
    "unknown element": (("</oc:Metrics>", "<oc:Weights/></oc:Metrics>"),
                        "oc:Metrics: expected oc:Signal elements in it, found oc:Weights"),
    "no study element": ((re.compile(r"<oc:Study .*</oc:Study>", re.S), ""),
                         "expected one element Study in namespace 'urn:orthoglide-cosim:study', "
                         "found none"),
    "two annotations": ((re.compile(r'(<ssc:Annotation type="org\.orthoglide-cosim\.study">'
                                    r'.*?</ssc:Annotation>)', re.S), r"\1\1"),
                        "2 of them; expected one, under ssd:DefaultExperiment"),
    "not under the default experiment": ((None, None), "expected under "
                                         "ssd:DefaultExperiment's ssd:Annotations"),
}


def malformed(case: str, text: str) -> str:
    (old, new), _ = MALFORMED[case]
    if case == "not under the default experiment":      # moved to the system's annotations
        block = re.search(r'\s*<ssc:Annotation type="org\.orthoglide-cosim\.study">.*?'
                          r"</ssc:Annotation>", text, re.S).group(0)
        text = text.replace(block, "")
        return re.sub(r"(<ssd:System [^>]*>)", lambda m: m.group(1) + "<ssd:Annotations>"
                      + block + "</ssd:Annotations>", text, count=1)
    edited = old.sub(new, text, count=1) if isinstance(old, re.Pattern) else \
        text.replace(old, new, 1)
    assert edited != text, case
    return edited


@pytest.mark.parametrize("case", list(MALFORMED))
def test_a_malformed_annotation_is_one_line(square, tmp_path, case):
    """Each names the package, the file, the annotation and what was expected; exit 2, no
    traceback, nothing written."""
    _, pkg, _ = square
    bad = rewrite_zip(pkg, tmp_path / "bad.ssp", "SystemStructure.ssd",
                      lambda text: malformed(case, text))
    needle = MALFORMED[case][1]
    res = cli("import", str(bad), "--out", str(tmp_path / "out"))
    assert_refused(res, f"{bad}: {AT}", needle)
    assert not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError, match=re.escape(f"{bad}: {AT}")):
        ssp_import.read(bad, tmp_path / "unpacked")
