"""The paper's experiment with the image-level camera (Figs. 9, 10, Table IV)."""
from __future__ import annotations

import csv

from conftest import run_cli


def test_the_command_writes_table_iv_and_figs_9_and_10(tmp_path):
    proc = run_cli("experiment", "--seeds", "1", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    for name in ("table4.md", "table4.csv", "fig9.png", "fig10.png"):
        assert (tmp_path / name).stat().st_size > 0
    rows = {r["scheme"]: r for r in csv.DictReader(open(tmp_path / "table4.csv"))}
    assert set(rows) == {"cartesian_ctc", "vision_ctc (camera_image)"}
    cart, vis = rows["cartesian_ctc"], rows["vision_ctc (camera_image)"]
    # across the camera's view (X, Y) the dynamic errors are "similar": within 2x; the
    # identified camera's calibration error adds a bias the encoder scheme does not have
    for axis in ("x", "y"):
        ratio = float(vis[f"dynamic_{axis}_um"]) / float(cart[f"dynamic_{axis}_um"])
        assert 0.5 < ratio < 2.0, (axis, ratio)
        assert float(vis[f"static_{axis}_um"]) > float(cart[f"static_{axis}_um"])
    # along the camera's optical axis (Z) its depth noise dominates the vision scheme
    assert float(vis["dynamic_z_um"]) > 5 * float(cart["dynamic_z_um"])


def test_a_missing_scenario_is_refused_before_anything_runs(tmp_path):
    proc = run_cli("experiment", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o"))
    assert proc.returncode == 2 and "no such scenario file" in proc.stderr
    assert not (tmp_path / "o").exists()
