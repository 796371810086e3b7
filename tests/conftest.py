"""Shared fixtures: the built FMUs, the scenarios folder, a CLI runner in a subprocess."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Our FMUs, built (or found up to date) in the project's build folder."""
    from master import build

    build.build_all(build.DEFAULT_OUT)
    return build.DEFAULT_OUT


@pytest.fixture(scope="session", autouse=True)
def _kernels():
    from orthoglide import kernels

    kernels.warm_up()


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``python -m master ARGS`` as a user would; returns the completed process."""
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=cwd or REPO,
                          capture_output=True, text=True, timeout=timeout, env=env)
