"""A plain install (``pip install .``, a wheel) carries everything a run reads: the FMUs'
slave scripts, the C layer of the standalone FMUs and the shipped scenarios, and a copy
installed away from the checkout runs the square from an empty folder, building its FMUs
in the user's cache. (CI also installs into fresh virtual environments: .ci/install-check.)"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from conftest import REPO

pytestmark = pytest.mark.slow      # builds and installs a wheel

#: the checkout's files a plain install must carry, as the wheel names them
SHIPPED = {"fmus": "orthoglide_fmus", "scenarios": "orthoglide_scenarios"}


def _tracked(folder: str) -> list[str]:
    out = subprocess.run(["git", "ls-files", folder], cwd=REPO, capture_output=True,
                         text=True, check=True).stdout.split()
    if folder == "fmus":     # the model packages are packages, not data
        out = [f for f in out if not f.startswith(("fmus/orthoglide/", "fmus/native_code/"))]
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    # built from a copy of the checkout's files (setuptools builds in the source folder)
    src = tmp_path_factory.mktemp("src")
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                            cwd=REPO, capture_output=True, text=True, check=True).stdout
    for name in listed.splitlines():
        if (REPO / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                           "--wheel-dir", str(dist), str(src)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (whl,) = dist.glob("*.whl")
    return whl


def test_the_wheel_carries_every_file_a_run_reads(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for folder, package in SHIPPED.items():
        files = _tracked(folder)
        assert files, folder
        missing = [f for f in files if package + f[len(folder):] not in names]
        assert not missing, f"not in the wheel: {missing}"
    from master.library import build

    for src in build.SOURCES.values():      # every slave script the builder reads
        rel = src.script.relative_to(REPO / "fmus")
        assert f"orthoglide_fmus/{rel.as_posix()}" in names, rel
    assert not [n for n in names if n.startswith(("tests/", "build/", "results/"))]


def test_an_installed_copy_runs_the_square_from_an_empty_folder(wheel, tmp_path):
    site = tmp_path / "site"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                           "--target", str(site), str(wheel)], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    empty = tmp_path / "empty"
    empty.mkdir()
    # the installed copy first on the path (before this checkout's editable install),
    # its dependencies from this environment
    env = {**os.environ, "PYTHONPATH": str(site)}
    probe = subprocess.run([sys.executable, "-c", "import master.library.shipped as s, "
                            "master; print(master.__file__); print(s.CHECKOUT); "
                            "print(s.SCENARIOS)"], capture_output=True, text=True, env=env,
                           cwd=empty, timeout=120)
    where, checkout, scenarios = probe.stdout.split("\n")[:3]
    assert where.startswith(str(site)) and checkout == "None", probe.stdout + probe.stderr
    assert scenarios == str(site / "orthoglide_scenarios")
    proc = subprocess.run([sys.executable, "-m", "master", "run", "square"],
                          capture_output=True, text=True, env=env, cwd=empty, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((empty / "results" / "square" / "summary.json").read_text())
    # the checkout's run of the same scenario, to the bit
    from master import api

    mine = api.run(REPO / "scenarios" / "square.yaml").summary
    assert summary["static_error_um"] == mine["static_error_um"]
    assert summary["dynamic_error_um"] == mine["dynamic_error_um"]
    # its FMUs were built in the user's cache, not in the installed package
    from native_code import cache_root

    assert f"into {cache_root() / 'fmus'}" in proc.stdout + proc.stderr or \
        (cache_root() / "fmus" / "native" / "plant.fmu").is_file()
    assert not (site / "build").exists()
