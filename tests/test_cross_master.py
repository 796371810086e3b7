"""Cross-master agreement: the square exported as SSP and run by libcosim (libcosimpy) and by
ecos (ecospy) gives the trajectory of our master in its matching (Jacobi) mode."""
from __future__ import annotations

import subprocess
import sys
import zipfile

import numpy as np
import pytest

from master.cosim import results

from conftest import SCENARIOS, run_cli


def export_and_run(tmp, name):
    proc = run_cli("export", str(SCENARIOS / f"{name}.yaml"), "--out", str(tmp))
    assert proc.returncode == 0, proc.stderr
    ours = tmp / "ours"
    proc = run_cli("run", str(SCENARIOS / f"{name}.yaml"), "--algorithm", "jacobi", "--out",
                   str(ours))
    assert proc.returncode == 0, proc.stderr
    return tmp / f"{name}.ssp", results.read_csv(ours / "results.csv")


@pytest.fixture(scope="module")
def exported(tmp_path_factory, fmu_dir):
    return export_and_run(tmp_path_factory.mktemp("ssp"), "square")


@pytest.fixture(scope="module", params=["square", "square_cartesian_ctc", "square_joint_ctc",
                                        "square_single_axis"])
def each_controller(request, tmp_path_factory, fmu_dir):
    """Every one of our FMUs, in the four controllers' square scenarios."""
    return export_and_run(tmp_path_factory.mktemp(request.param), request.param)


def test_ssp_package_content(exported):
    ssp, _ = exported
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        ssd = z.read("SystemStructure.ssd").decode()
    assert {"SystemStructure.ssd", "resources/plant.fmu", "resources/camera.fmu",
            "resources/trajectory.fmu", "resources/controller.fmu"} <= names
    for needle in ('<ssd:Component name="plant"', 'startElement="controller"',
                   'ssv:ParameterSet version="1.0" name="initialValues"',
                   'baseStepSize="0.0025"', 'stopTime="1.75"',
                   # our study annotation, which libcosim and ecos run the package with
                   '<ssc:Annotation type="org.orthoglide-cosim.study">',
                   '<oc:Metrics start="0.5" stop="1.75">'):
        assert needle in ssd, needle


@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_other_master_gives_our_trajectory(each_controller, tmp_path, tool):
    ssp, (cols, ours) = each_controller
    out = tmp_path / f"{tool}.csv"
    proc = subprocess.run([sys.executable, "-m", "master.interop.external", tool, str(ssp), str(out),
                           "--step", "0.0025", "--steps", "700"], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    theirs_cols, theirs = results.read_csv(out)
    assert theirs.shape[0] == ours.shape[0] == 701
    assert np.allclose(theirs[:, 0], ours[:, 0], atol=1e-12)
    pos = [f"plant.{a}" for a in "xyz"]
    a = theirs[:, [1 + theirs_cols.index(c) for c in pos]]
    b = ours[:, [1 + cols.index(c) for c in pos]]
    assert np.max(np.abs(a - b)) < 1e-9
    assert np.max(np.abs(b[:, 0] - b[0, 0])) > 0.049      # the square was run
    # every output both record agrees too: libcosim's bit for bit (it steps at the exact
    # communication points ours does), ecos' to a few 1e-10 N (its clock sums its steps)
    common = [c for c in cols if c in theirs_cols]
    assert len(common) >= 25
    for c in common:
        x, y = theirs[:, 1 + theirs_cols.index(c)], ours[:, 1 + cols.index(c)]
        if tool == "libcosim":
            assert np.array_equal(x, y), c
        assert np.allclose(x, y, rtol=1e-9, atol=1e-8), c


@pytest.mark.parametrize("ssv", [False, True], ids=["inline", "ssv-files"])
def test_import_runs_an_ssp_system(exported, tmp_path, ssv):
    """`import` runs an SSP package (ours, written with inline values or .ssv files) and gives
    the Jacobi run of the scenario it came from, exactly."""
    _, (cols, ours) = exported
    pkg = tmp_path / "pkg"
    args = ["export", str(SCENARIOS / "square.yaml"), "--out", str(pkg)] + (["--ssv"] if ssv
                                                                            else [])
    assert run_cli(*args).returncode == 0
    out = tmp_path / "out"
    proc = run_cli("import", str(pkg / "square.ssp"), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    theirs_cols, theirs = results.read_csv(out / "results.csv")
    common = [c for c in cols if c in theirs_cols]
    assert len(common) >= 30
    for c in common:
        assert np.array_equal(theirs[:, 1 + theirs_cols.index(c)], ours[:, 1 + cols.index(c)]), c


def test_import_bad_package(tmp_path):
    bad = tmp_path / "bad.ssp"
    bad.write_text("not a zip")
    proc = run_cli("import", str(bad))
    assert proc.returncode == 2 and "not an SSP package" in proc.stderr
    empty = tmp_path / "empty.ssp"
    with zipfile.ZipFile(empty, "w") as z:
        z.writestr("readme.txt", "nothing")
    proc = run_cli("import", str(empty))
    assert proc.returncode == 2 and "no SystemStructure.ssd" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_libcosim_multi_rate_gives_our_trajectory(tmp_path, fmu_dir):
    """A multi-rate system (controller and camera at 200 Hz in the 400 Hz loop) exported with
    step-size hints: libcosim and our Jacobi mode give each slow component its inputs as its
    long step starts, and agree. (ecos' SSP loader ignores the hints.)"""
    import yaml

    from master.cosim import scenario as S

    raw = S.read_raw(SCENARIOS / "square.yaml")
    raw["name"] = "square_200"
    raw["components"]["controller"]["rate_hz"] = 200.0
    raw["components"]["camera"]["rate_hz"] = 200.0
    raw["components"]["camera"]["parameters"].update(frame_rate=200.0, latency=0.005)
    path = tmp_path / "square_200.yaml"
    path.write_text(yaml.safe_dump(raw))
    ssp, (cols, ours) = export_and_run_file(tmp_path, path)
    out = tmp_path / "libcosim.csv"
    proc = subprocess.run([sys.executable, "-m", "master.interop.external", "libcosim", str(ssp),
                           str(out), "--step", "0.0025", "--steps", "700"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    tc, theirs = results.read_csv(out)
    pos = [f"plant.{a}" for a in "xyz"]
    a = theirs[:, [1 + tc.index(c) for c in pos]]
    b = ours[:, [1 + cols.index(c) for c in pos]]
    assert np.max(np.abs(a - b)) < 1e-9


def export_and_run_file(tmp, path):
    proc = run_cli("export", str(path), "--out", str(tmp))
    assert proc.returncode == 0, proc.stderr
    proc = run_cli("run", str(path), "--algorithm", "jacobi", "--out", str(tmp / "ours"))
    assert proc.returncode == 0, proc.stderr
    return tmp / f"{path.stem}.ssp", results.read_csv(tmp / "ours" / "results.csv")
