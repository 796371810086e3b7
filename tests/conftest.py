"""Shared fixtures: the built FMUs, the scenarios folder, a CLI runner in a subprocess."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import zipfile

import pytest

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


@pytest.fixture(scope="session")
def fmu_dir() -> Path:
    """Our FMUs in every flavour (pythonfmu, standalone FMI 2.0 and 3.0), built (or found
    up to date) in the project's build folder."""
    from master.library import build, native

    build.build_all(build.DEFAULT_OUT)
    for kind in native.KINDS:
        for flavour in native.FLAVOURS:
            native.build(kind, build.DEFAULT_OUT, flavour)
    return build.DEFAULT_OUT


@pytest.fixture(scope="session", autouse=True)
def _kernels():
    """numba's kernels compiled, their machine code built, and this session's model code
    on the machine code (as a single run is; tests/test_native_kernels.py checks it
    against numba's dispatchers)."""
    from orthoglide import kernel_api, kernels, native

    kernels.warm_up()
    native.build()
    assert kernel_api.load("native") == "native", kernel_api.origin()


@pytest.fixture(scope="session")
def dask_scheduler():
    """The address of a Dask scheduler with one worker, started as separate processes (a
    cluster that exists before the command that uses it)."""
    import socket
    import time

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              **quiet)]
    try:
        time.sleep(2.0)
        procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                       address, "--nthreads", "1", "--no-dashboard"], **quiet))
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=20)


def sensor_sweep(folder: Path, sigmas: dict[str, float]) -> Path:
    """A small sweep file in ``folder``: the square, in-process, one seed, over the camera
    noise ``sigmas`` (sensor label -> sigma, m)."""
    path = folder / "small.yaml"
    cells = "".join(f"    {label}: {{components.camera.parameters.sigma: {sigma:.6e}}}\n"
                    for label, sigma in sigmas.items())
    path.write_text(f"name: small\nseeds: 1\nscenario: {SCENARIOS / 'square.yaml'}\n"
                    f"grid:\n  sensor:\n{cells}mode: in-process\n")
    return path


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 300,
            env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m master ARGS`` as a user would (with ``env`` added to the
    environment); returns the completed process."""
    env = {**os.environ, **(env or {})}
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=cwd or REPO,
                          capture_output=True, text=True, timeout=timeout, env=env)


def rewrite_zip(src: Path, dst: Path, member: str, edit, rename=None) -> Path:
    """A copy of the zip ``src`` (an FMU, an SSP package) at ``dst`` with the text of
    ``member`` passed through ``edit``, and each name passed through ``rename`` if given."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == member:
                data = edit(data.decode()).encode()
            zout.writestr(rename(item.filename) if rename else item.filename, data)
    return dst
