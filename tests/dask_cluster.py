"""A Dask scheduler and workers started by hand, as separate processes, for the tests of
studies on a cluster (tests/test_cluster_env.py, tests/test_cluster_runs.py).

Each worker has its own working folder, home, temporary folder and Dask local directory
(``ROOT/NAME``), so that it shares no folder with the client but what the environment
gives it (its ``PYTHONPATH``: a worker may import another copy of the project)."""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _own_cache(home: Path) -> dict:
    """A worker's own cache of the model's machine code: a copy of this process's, as a
    worker image would carry it built (so that each worker does not spend a minute
    compiling it), in the worker's home. The environment that points there."""
    import native_code

    cache = home / "cache"
    mine = native_code.cache_root() / "native"
    if mine.is_dir():
        shutil.copytree(mine, cache / "native", symlinks=False)
        os.chmod(cache, 0o700)
    return {"ORTHOGLIDE_CACHE_DIR": str(cache)}


class Cluster:
    """A scheduler and named workers (name -> PYTHONPATH, None for this process's)."""

    def __init__(self, root: Path, workers: dict[str, str | None], own_cache: bool = False,
                 scheduler_env: dict | None = None):
        port = free_port()
        self.root = root
        root.mkdir(parents=True, exist_ok=True)
        self.address = f"tcp://127.0.0.1:{port}"
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
        self.procs = [subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
             "--port", str(port), "--no-dashboard"], cwd=root,
            env={**os.environ, **(scheduler_env or {})}, **quiet)]
        self.workers: dict[str, subprocess.Popen] = {}
        try:
            end = time.monotonic() + 30.0
            while socket.socket().connect_ex(("127.0.0.1", port)) != 0:
                assert time.monotonic() < end, "the scheduler did not start"
                time.sleep(0.2)
            for name, pythonpath in workers.items():
                home = root / name
                (home / "tmp").mkdir(parents=True)
                env = {**os.environ, "HOME": str(home), "TMPDIR": str(home / "tmp")}
                env.pop("ORTHOGLIDE_CACHE_DIR", None)
                env.pop("XDG_CACHE_HOME", None)
                if own_cache:
                    env.update(_own_cache(home))
                if pythonpath is not None:
                    env["PYTHONPATH"] = pythonpath
                proc = subprocess.Popen(
                    [sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                     "--nthreads", "1", "--no-dashboard", "--name", name,
                     "--local-directory", str(home / "tmp")], cwd=home, env=env, **quiet)
                self.procs.append(proc)
                self.workers[name] = proc
            from distributed import Client

            with Client(self.address, timeout="30s") as client:
                client.wait_for_workers(len(workers), timeout=60)
        except BaseException:
            self.close()
            raise

    def kill(self, name: str, nanny: bool = True) -> float:
        """SIGKILL worker ``name``: its nanny and the worker process it started, as a
        machine that goes down (``nanny=False``: the worker process only, which its
        nanny restarts); returns the time (``time.time()``) of the kill."""
        import psutil

        parent = psutil.Process(self.workers[name].pid)
        for proc in [*parent.children(recursive=True), *([parent] if nanny else [])]:
            proc.kill()
        when = time.time()
        if nanny:
            self.workers[name].wait(timeout=30)
        return when

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
                p.wait(timeout=30)
