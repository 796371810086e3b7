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


def test_a_wrong_factor_is_refused_in_one_line(tmp_path):
    from conftest import run_cli

    spec = _spec(tmp_path, "square.yaml", {"components.camera.parameters.sigmaa": (0.0, 1e-5)},
                 "bad")
    proc = run_cli("sensitivity", str(spec), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "sigmaa" in lines[0] and "Traceback" not in proc.stderr
