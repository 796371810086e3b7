"""FMI 3.0: our encoders built with pythonfmu3 run beside the FMI 2.0 FMUs and give the
results of their FMI 2.0 twin."""
from __future__ import annotations

import numpy as np
import yaml
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from master.library import build
from master.cosim import engine
from master.cosim import scenario as S

from conftest import SCENARIOS, run_cli

CART = SCENARIOS / "square_cartesian_ctc.yaml"


def run(raw):
    sc = S.from_dict(raw, CART)
    inst = engine.make_instances(sc, "fmu")
    kinds = {k: type(v).__name__ for k, v in inst.items()}
    return engine.run(sc, inst), kinds


def test_the_fmi3_fmu_is_fmi3_and_valid(fmu_dir):
    path = build.fmu_path("encoders_fmi3", fmu_dir)
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert validate_fmu(str(path)) == []
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["q1"] == "m" and units["resolution"] == "m"


def test_fmi3_encoders_beside_fmi2_fmus_equal_their_twin(fmu_dir, tmp_path):
    raw = S.read_raw(CART)
    twin, kinds2 = run(raw)
    raw["components"]["encoders"]["fmu"] = "encoders_fmi3"
    three, kinds3 = run(raw)
    assert kinds3["encoders"] == "FmuInstance3" and kinds3["plant"] == "FmuInstance"
    assert kinds2["encoders"] == "FmuInstance"
    assert three.completed and twin.completed
    assert three.columns == twin.columns
    assert np.array_equal(three.data, twin.data)
    # the same FMU named by its path, as any other tool's FMI 3.0 FMU would be
    raw["components"]["encoders"]["fmu"] = str(build.fmu_path("encoders_fmi3", fmu_dir))
    path = tmp_path / "fmi3.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("inspect", str(build.fmu_path("encoders_fmi3", fmu_dir)))
    assert proc.returncode == 0 and "FMI 3.0" in proc.stdout
