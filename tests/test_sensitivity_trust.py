"""A sensitivity study's stored runs are tied to what made them (issue 22): a resume over
runs of another model or scenario redoes them and says so; malformed or cut lines of
runs.jsonl are reported and redone; factor ranges are checked when the study is read; a
study whose runs failed does not report indices as if valid; its folder is held."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from c_fmus import compile_c_fmu
from conftest import rewrite_zip
from master.cosim import outlock
from master.cosim.errors import InputError, ScenarioError
from master.study import sensitivity
from test_hostile_inputs import assert_refused, cli

C_DIR = Path(__file__).parent / "c_fmu"
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PI = 3.141592653589793


@pytest.fixture(scope="module")
def ishigami_fmu(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ishigami_fmu")
    fmu, _ = compile_c_fmu(root, C_DIR / "c_ishigami.c", "c_ishigami",
                           (C_DIR / "c_ishigami.xml").read_text())
    return fmu


def _study(root: Path, fmu: Path, ranges: str | None = None, parameters: str = "",
           name: str = "study") -> Path:
    """A small Morris study (3 trajectories, 10 runs with the scenario's own point) of the
    Ishigami FMU's output over x1 and x2 (``ranges``: the factors' lines instead)."""
    if not (root / fmu.name).exists():
        shutil.copy(fmu, root / fmu.name)
    (root / "system.yaml").write_text(
        f"stop_time: 0.01\nrate_hz: 100\ncomponents:\n  f:\n    fmu: {fmu.name}\n"
        + (f"    parameters: {{{parameters}}}\n" if parameters else ""))
    ranges = ranges or "\n".join(f"  components.f.parameters.{x}: {{range: [{-PI}, {PI}]}}"
                                 for x in ("x1", "x2"))
    spec = root / f"{name}.yaml"
    spec.write_text("scenario: system.yaml\nmethod: morris\nsamples: 3\nseed: 1\n"
                    f"mode: fmu\noutputs: [final.f.y]\nfactors:\n{ranges}\n")
    return spec


def _run(spec: Path, out: Path, **kw) -> dict:
    return sensitivity.run(spec, out, spec.parent, workers=1, report=False, **kw)


def _other_build(root: Path) -> Path:
    """Another build of the Ishigami FMU, of the same name: a = 3 in place of 7."""
    folder = root / "other_build"
    folder.mkdir()
    source = folder / "c_ishigami.c"
    text = (C_DIR / "c_ishigami.c").read_text()
    assert "7.0 * sin(r[VR_X2])" in text
    source.write_text(text.replace("7.0 * sin(r[VR_X2])", "3.0 * sin(r[VR_X2])"))
    shutil.copy(C_DIR / "fmu_common.h", folder / "fmu_common.h")
    fmu, _ = compile_c_fmu(folder, source, "c_ishigami", (C_DIR / "c_ishigami.xml").read_text())
    return fmu


@pytest.mark.slow
def test_a_resume_over_another_model_s_runs_redoes_them_and_says_so(tmp_path, ishigami_fmu):
    """The FMU file swapped for another build (a = 3), then the original FMU back with the
    scenario setting x3 = 1: each time every run is redone (one line says how many and
    why) and the indices are the new model's (those of a fresh study of it); the same
    model again reuses them all."""
    spec = _study(tmp_path, ishigami_fmu)
    out = tmp_path / "out"
    first = _run(spec, out)
    n = first["runs_now_total"]
    assert n > 0

    shutil.copy(_other_build(tmp_path), tmp_path / "c_ishigami.fmu")
    swapped = _run(spec, out)
    assert swapped["runs_now_total"] == n
    x2 = "components.f.parameters.x2"
    assert swapped["indices"]["final.f.y"][x2]["mu_star"] == pytest.approx(
        3 / 7 * first["indices"]["final.f.y"][x2]["mu_star"])
    assert len(swapped["notes"]) == 1
    assert f"{n} stored runs were made by another model (c_ishigami.fmu changed): " \
        "redone" in swapped["notes"][0], swapped["notes"]

    shutil.copy(ishigami_fmu, tmp_path / "c_ishigami.fmu")
    spec = _study(tmp_path, ishigami_fmu, parameters="x3: 1.0")
    heard = []
    edited = _run(spec, out, say=heard.append)
    assert edited["runs_now_total"] == n
    assert heard == edited["notes"] and len(heard) == 1
    assert "the scenario changed" in heard[0]
    fresh = _run(spec, tmp_path / "fresh")
    assert edited["indices"] == fresh["indices"] != first["indices"]

    again = _run(spec, out)
    assert again["runs_now_total"] == 0 and not again["notes"]
    assert again["indices"] == edited["indices"]
    assert not first["notes"]


@pytest.mark.slow
def test_malformed_and_cut_lines_are_reported_and_their_runs_redone(tmp_path, ishigami_fmu):
    """A result that is a string, a null result, a line that is not JSON and a last line
    cut without its newline: one line names the file, the lines and what is wrong with
    them, and the count; those 4 runs alone are redone, each new record on a line of its
    own, and the indices are the first run's."""
    spec = _study(tmp_path, ishigami_fmu)
    out = tmp_path / "out"
    first = _run(spec, out)
    store = out / "runs.jsonl"
    lines = store.read_text().splitlines()
    bad = [json.loads(ln) for ln in lines]
    lines[1] = json.dumps({**bad[1], "result": "x"})
    lines[2] = json.dumps({**bad[2], "result": None})
    lines[3] = "not json at all"
    store.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][:30])     # no newline

    again = _run(spec, out)
    assert again["runs_now_total"] == 4
    assert again["indices"] == first["indices"]
    assert len(again["notes"]) == 1
    note = again["notes"][0]
    assert str(store) in note and "4 malformed line(s)" in note, note
    for needle in ("line 2: its result is not an object", "line 3: its result is not an "
                   "object", "line 4: not JSON", f"line {len(lines)}: cut short"):
        assert needle in note, (needle, note)
    text = store.read_text()
    assert text.endswith("\n") and all(json.loads(ln) for ln in text.splitlines())
    third = _run(spec, out)
    assert third["runs_now_total"] == 0 and not third["notes"]


@pytest.mark.parametrize("rng, expected", [
    ("[-1e308, 1e308]", "high - low overflows"),
    ("[true, 3]", "two numbers"),
    ("[3, 1]", "low < high"),
    ("[0, .inf]", "finite"),
    ("[0, .nan]", "finite"),
])
def test_a_bad_factor_range_is_refused_in_one_line(tmp_path, ishigami_fmu, rng, expected):
    spec = _study(tmp_path, ishigami_fmu, f"  components.f.parameters.x1: {{range: {rng}}}\n"
                  f"  components.f.parameters.x2: {{range: [0, 1]}}")
    with pytest.raises(ScenarioError) as exc:
        sensitivity.load(spec)
    assert len(exc.value.problems) == 1, exc.value.problems
    problem = exc.value.problems[0]
    assert problem.startswith(f"{spec}: factors.components.f.parameters.x1.range: ")
    assert expected in problem, problem


def test_a_range_outside_the_variable_s_declared_bounds_is_refused(tmp_path, ishigami_fmu):
    """Within the bounds the FMU declares for x1 (-4 to 4), and those a library kind's
    variable declares (the camera's noise is at least 0): one line, exit 2, nothing run."""
    rewrite_zip(ishigami_fmu, tmp_path / "c_ishigami.fmu", "modelDescription.xml",
                lambda text: text.replace('description="first input"><Real start="0"/>',
                                          'description="first input">'
                                          '<Real start="0" min="-4" max="4"/>'))
    spec = _study(tmp_path, ishigami_fmu, "  components.f.parameters.x1: {range: [-3, 5]}\n"
                  "  components.f.parameters.x2: {range: [0, 1]}")
    res = cli("sensitivity", str(spec), "--out", str(tmp_path / "o"))
    assert_refused(res, str(spec), "factors.components.f.parameters.x1.range",
                   "goes above its maximum 4 (declared by FMU c_ishigami.fmu)")
    assert not (tmp_path / "o").exists()

    robot = tmp_path / "camera.yaml"
    robot.write_text(f"scenario: {SCENARIOS / 'square.yaml'}\nmode: in-process\n"
                     "outputs: [static_error_um]\nfactors:\n"
                     "  components.camera.parameters.sigma: {range: [-1.0e-6, 1.0e-5]}\n")
    with pytest.raises(ScenarioError) as exc:
        sensitivity.load(robot)
    assert exc.value.problems == [
        f"{robot}: factors.components.camera.parameters.sigma.range: [-1e-06, 1e-05] goes "
        "below its minimum 0 (declared by component kind 'camera')"]


def test_a_study_whose_runs_failed_reports_them_and_exits_1(tmp_path, ishigami_fmu):
    """x3 up to 1e300 makes y overflow at most points: the runs there fail; the command
    says how many failed and the first reason, prints no indices and exits 1 (the
    results are written, without those indices)."""
    spec = _study(tmp_path, ishigami_fmu,
                  f"  components.f.parameters.x1: {{range: [{-PI}, {PI}]}}\n"
                  "  components.f.parameters.x3: {range: [0, 1.0e300]}")
    res = cli("sensitivity", str(spec), "--out", str(tmp_path / "o"), "--workers", "1")
    assert res.exit_code == 1, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith(f"error: {spec}: ") and " runs failed" in lines[0]
    assert "first: " in lines[0] and "no indices" in lines[0], lines[0]
    assert "largest mu*" not in res.stdout and "first driver" not in res.stdout
    written = json.loads((tmp_path / "o" / "sensitivity.json").read_text())
    assert written["stages"][0]["failed_runs"] > 0
    assert written["indices"]["final.f.y"] is None


def test_the_out_folder_is_held_checked_first_and_written_run_by_run(tmp_path, ishigami_fmu):
    """A study into a folder another study holds is refused naming the holder; a folder
    that cannot be made is refused before any run; each run's record is in runs.jsonl
    when the next run's result comes."""
    spec = _study(tmp_path, ishigami_fmu)
    out = tmp_path / "out"
    with outlock.hold(out, "sensitivity other.yaml"):
        with pytest.raises(InputError, match="in use by sensitivity other.yaml"):
            _run(spec, out)
    assert not (out / "runs.jsonl").exists()
    (tmp_path / "a_file").write_text("")
    res = cli("sensitivity", str(spec), "--out", str(tmp_path / "a_file" / "o"))
    assert_refused(res, "--out", "cannot write there")

    store = out / "runs.jsonl"
    stored = []
    result = _run(spec, out, progress=lambda _: stored.append(
        len(store.read_text().splitlines()) if store.exists() else 0))
    assert stored == list(range(result["runs_now_total"]))


def test_a_malformed_scheduler_is_refused_before_anything_is_written(tmp_path, ishigami_fmu):
    spec = _study(tmp_path, ishigami_fmu)
    out = tmp_path / "o"
    res = cli("sensitivity", str(spec), "--out", str(out), "--scheduler", "tcp://host:nope")
    assert_refused(res, "--scheduler", "expected a number from 1 to 65535")
    assert not out.exists()
