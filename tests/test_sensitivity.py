"""The sensitivity pipeline: Sobol' indices of a function whose indices are known (the
Ishigami function, computed by a small C FMU), through the same runs on Dask; resume."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from c_fmus import compile_c_fmu
from master.study import sensitivity

C_DIR = Path(__file__).parent / "c_fmu"
SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
#: Ishigami (a = 7, b = 0.1) on [-pi, pi]^3: the exact first-order and total indices
S1 = {"x1": 0.3139, "x2": 0.4424, "x3": 0.0}
ST = {"x1": 0.5576, "x2": 0.4424, "x3": 0.2437}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    root = tmp_path_factory.mktemp("ishigami")
    fmu, _ = compile_c_fmu(root, C_DIR / "c_ishigami.c", "c_ishigami",
                           (C_DIR / "c_ishigami.xml").read_text())
    (root / "system.yaml").write_text(
        f"stop_time: 0.01\nrate_hz: 100\ncomponents:\n  f:\n    fmu: {fmu.name}\n")
    factors = "\n".join(f"  components.f.parameters.{x}: {{range: [-3.141592653589793, "
                        f"3.141592653589793]}}" for x in ("x1", "x2", "x3"))
    spec = root / "ishigami.yaml"
    spec.write_text(f"scenario: system.yaml\nmethod: sobol\nsamples: 512\nseed: 1\n"
                    f"mode: fmu\noutputs: [final.f.y]\nfactors:\n{factors}\n")
    return root, spec


@pytest.mark.slow
def test_sobol_indices_of_the_ishigami_function_through_an_fmu(study):
    root, spec = study
    out = sensitivity.run(spec, root / "out", root, workers=2)
    idx = {k.rsplit(".", 1)[1]: v for k, v in out["indices"]["final.f.y"].items()}
    assert out["runs"] == 512 * 5 and out["failed_points"] == []
    for x in ("x1", "x2", "x3"):
        assert idx[x]["S1"] == pytest.approx(S1[x], abs=0.08), (x, idx[x])
        assert idx[x]["ST"] == pytest.approx(ST[x], abs=0.08), (x, idx[x])
    # the ranking the function is known for: x2 first alone, x1 first in total, x3 only
    # through its interaction with x1
    assert idx["x2"]["S1"] > idx["x1"]["S1"] > idx["x3"]["S1"]
    assert idx["x3"]["ST"] > 0.15 > abs(idx["x3"]["S1"])


@pytest.mark.slow      # after the study above, whose runs it resumes
def test_a_repeated_study_reuses_its_runs_and_redoes_the_lost_ones(study):
    """After an interruption (here: the last 100 lines of runs.jsonl lost and one cut in
    half), the repeated command runs those and only those, and gives the same indices."""
    root, spec = study
    store = root / "out" / "runs.jsonl"
    first = json.loads((root / "out" / "sensitivity.json").read_text())
    lines = store.read_text().splitlines()
    store.write_text("\n".join(lines[:-100]) + "\n" + lines[-100][:15] + "\n")
    again = sensitivity.run(spec, root / "out", root, workers=1)
    assert again["runs_now"] == 100 and again["runs_reused"] == 512 * 5 - 100
    assert again["indices"] == first["indices"]


def _spec(root: Path, scenario: str, factors: dict, name: str) -> Path:
    lines = [f"name: {name}", f"scenario: {SCENARIOS / scenario}", "method: morris",
             "samples: 4", "mode: in-process", "outputs: [static_error_um]", "factors:"]
    lines += [f"  {k}: {{range: [{lo!r}, {hi!r}]}}" for k, (lo, hi) in factors.items()]
    path = root / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.slow
def test_the_robot_s_ranking_is_the_one_physics_gives(tmp_path):
    """Morris screening on two robot cases whose ranking physics knows: the vision scheme's
    static error moves with the camera's noise (the paper's finding d); an encoder scheme's
    hardly moves with the encoders' resolution against its tuning (finding c)."""
    vision = sensitivity.run(_spec(tmp_path, "square.yaml", {
        "components.camera.parameters.sigma": (1e-6, 100e-6),
        "components.controller.parameters.bandwidth_hz": (5.0, 7.0)}, "vision"),
        tmp_path / "v", tmp_path, workers=2)["indices"]["static_error_um"]
    assert vision["components.camera.parameters.sigma"]["mu_star"] > 10.0       # um
    encoders = sensitivity.run(_spec(tmp_path, "square_cartesian_ctc.yaml", {
        "components.encoders.parameters.resolution": (1e-6, 10e-6),
        "components.controller.parameters.bandwidth_hz": (5.0, 7.0)}, "encoders"),
        tmp_path / "e", tmp_path, workers=2)["indices"]["static_error_um"]
    assert encoders["components.controller.parameters.bandwidth_hz"]["mu_star"] > \
        5 * encoders["components.encoders.parameters.resolution"]["mu_star"]


def test_a_study_in_process_of_a_foreign_fmu_is_refused_before_any_run(study, tmp_path):
    """Every run would fail: refused in one line, no run made (the spec's mode named)."""
    from conftest import run_cli

    root, spec = study
    inproc = root / "ishigami_inproc.yaml"
    inproc.write_text(spec.read_text().replace("mode: fmu", "mode: in-process"))
    proc = run_cli("sensitivity", str(inproc), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == (f"error: {root / 'system.yaml'}: components.f: a foreign FMU "
                           f"cannot run in-process ({inproc}: mode: in-process); run the "
                           "study in fmu mode\n"), proc.stderr
    assert not (tmp_path / "o" / "runs.jsonl").exists()


def test_a_wrong_factor_is_refused_in_one_line(tmp_path):
    from conftest import run_cli

    spec = _spec(tmp_path, "square.yaml", {"components.camera.parameters.sigmaa": (0.0, 1e-5)},
                 "bad")
    proc = run_cli("sensitivity", str(spec), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "sigmaa" in lines[0] and "Traceback" not in proc.stderr


def _cells_study(root: Path, name: str = "cells") -> Path:
    """A study over eight cells of the paper's grid (the square, joint CTC and the vision
    scheme, both sensors, both identifications, the paper's law) and two factors, one of
    which (the camera's latency) only the vision cells have."""
    import yaml

    spec = {"name": name, "sweep": str(SCENARIOS / "paper_tables.yaml"),
            "cells": {"trajectory": "square", "controller": ["joint_ctc", "vision_ctc"],
                      "law": "paper", "reading": "norm"},
            "method": "morris", "samples": 3, "seed": 3, "mode": "in-process",
            "outputs": ["static_error_um"], "findings": True,
            "factors": {"components.camera.parameters.latency": {"range": [0.0, 0.005]},
                        "components.plant.parameters.f_coulomb": {"range": [0.0, 50.0]}}}
    path = root / f"{name}.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


LATENCY, COULOMB = "components.camera.parameters.latency", "components.plant.parameters.f_coulomb"


@pytest.fixture(scope="module")
def cells_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("cells")
    spec = _cells_study(root)
    return root, spec, sensitivity.run(spec, root / "local", root, workers=2)


def test_a_factor_applies_to_the_cells_that_have_its_component(cells_study):
    """The latency moves the vision cells only; in the joint CTC cells a move of the latency
    is the same run (run once, its effect exactly zero); in the vision cells it is the
    first driver (5 ms of lag at 3 m/s^2 moves the pose by far more than the camera's
    noise), ahead of a Coulomb friction the controller does not model."""
    _, _, out = cells_study
    vision = [c for c in out["cells"] if "vision_ctc" in c]
    assert len(out["cells"]) == 8 and len(vision) == 4
    assert out["factors"][LATENCY]["applies"] == vision
    assert out["runs_now"] < out["runs"]              # the repeated runs were run once
    for cell in out["cells"]:
        idx = out["indices"][f"{cell}: static_error_um"]
        if cell in vision:
            assert idx[LATENCY]["mu_star"] > 100.0 and \
                idx[LATENCY]["mu_star"] > idx[COULOMB]["mu_star"], (cell, idx)
        else:
            assert idx[LATENCY]["mu_star"] == 0.0 and idx[COULOMB]["mu_star"] > 10.0, \
                (cell, idx)


def test_each_finding_is_evaluated_at_every_point_and_reported(cells_study):
    """(c) holds for joint CTC at every point (the encoders' resolution, 1 or 10 um,
    moves its error by far less than the identification does, whatever the friction);
    (d) is evaluated at every point; the report names every cell and its figures exist."""
    root, _, out = cells_study
    found = out["stages"][0]["findings"]
    joint = found["finding joint_ctc_identification [square]"]
    assert joint["holds_fraction"] == 1.0 and joint["points"] == out["points"]
    assert found["finding vision_sensor [square]"]["points"] == out["points"]
    md = (root / "local" / "sensitivity.md").read_text()
    assert all(f"| {cell} |" in md for cell in out["cells"])
    assert "holds in" in md and "latency" in md
    for name in ("sensitivity_morris_static_error_um.png", "sensitivity_findings.png"):
        assert (root / "local" / name).stat().st_size > 10_000


@pytest.mark.slow
def test_a_study_on_an_existing_dask_scheduler_gives_the_local_numbers(cells_study,
                                                                       dask_scheduler):
    from conftest import run_cli

    root, spec, local = cells_study
    proc = run_cli("sensitivity", str(spec), "--out", str(root / "remote"),
                   "--scheduler", dask_scheduler)
    assert proc.returncode == 0, proc.stderr
    assert "first driver in" in proc.stdout and "holds in" in proc.stdout
    remote = json.loads((root / "remote" / "sensitivity.json").read_text())
    assert remote["runs_now_total"] == local["runs_now_total"] > 0     # all run there
    assert remote["indices"] == local["indices"]


def test_a_study_file_anywhere_names_a_shipped_scenario(tmp_path):
    from master.study import sensitivity

    spec = _spec(tmp_path, "square.yaml", {"components.camera.parameters.sigma": (0.0, 1e-5)},
                 "anywhere")
    spec.write_text(spec.read_text().replace(f"scenario: {SCENARIOS / 'square.yaml'}",
                                             "scenario: square.yaml"))
    assert "scenario: square.yaml\n" in spec.read_text()
    assert [c.path for c in sensitivity.load(spec).cells] == [SCENARIOS / "square.yaml"]
