"""The environment check of a study on Dask (issue 26, item 2,
master/study/cluster_env.py): a worker whose project, model sources or numeric libraries
differ from the client's is refused before any run, in one line naming it and what
differs; a difference that cannot change the numbers is a warning that says why; a worker
that joins after the check is refused by its first batch. The cluster tests start a
scheduler and two workers as separate processes, each worker with its own working
folder, home and temporary folder."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, run_cli, sensor_sweep
from dask_cluster import Cluster
from master.study import cluster_env, sweep


def _env(**changed) -> dict:
    return {**cluster_env.mine(), **changed}


# -- the rules, without a cluster --------------------------------------------------------------
def test_a_worker_with_another_model_is_refused_in_one_line_naming_it():
    here = cluster_env.mine()
    workers = {"tcp://10.0.0.2:4000": _env(model="0" * 64, **{"worker name": "b"}),
               "tcp://10.0.0.1:4000": _env(**{"worker name": "a"})}
    with pytest.raises(cluster_env.WorkerRefused) as exc:
        cluster_env.check(here, workers, "in-process", False)
    assert exc.value.exit_code == 2
    assert len(exc.value.problems) == 1, exc.value.problems
    line = exc.value.problems[0]
    assert line.startswith("worker tcp://10.0.0.2:4000 (b) differs from this client: model "
                           "000000000000 (here " + here["model"][:12] + ")"), line
    assert line.endswith("refused, as its runs could differ") and "\n" not in line


@pytest.mark.parametrize("key", ["project", "project code", "python", "numpy", "scipy",
                                 "numba"])
def test_what_computes_the_numbers_refuses_in_either_mode(key):
    for mode in ("in-process", "fmu"):
        with pytest.raises(cluster_env.WorkerRefused, match=f"differs from this client: "
                                                            f"{key} "):
            cluster_env.check(cluster_env.mine(), {"tcp://w:1": _env(**{key: "9.9.9"})},
                              mode, mode == "fmu")


def test_fmpy_refuses_where_a_run_loads_an_fmu_and_warns_why_where_none_does():
    there = {"tcp://w:1": _env(fmpy="0.3.31")}
    with pytest.raises(cluster_env.WorkerRefused, match="fmpy 0.3.31 "):
        cluster_env.check(cluster_env.mine(), there, "in-process", True)
    with pytest.raises(cluster_env.WorkerRefused, match="fmpy 0.3.31 "):
        cluster_env.check(cluster_env.mine(), there, "fmu", True)
    said = []
    cluster_env.check(cluster_env.mine(), there, "in-process", False, said.append)
    assert said == [f"worker tcp://w:1: fmpy 0.3.31 (here {cluster_env.mine()['fmpy']}): not "
                    "refused, as no run of this study loads an FMU, so fmpy takes no part"]


def test_another_cpu_architecture_is_a_warning_in_process_and_refused_in_fmu_mode():
    """In FMU mode the workers run the client's FMUs, machine code for its CPU."""
    said = []
    there = {"tcp://w:1": _env(machine="aarch64")}
    cluster_env.check(cluster_env.mine(), there, "in-process", True, said.append)
    assert len(said) == 1 and "machine aarch64" in said[0] and "last bits" in said[0], said
    with pytest.raises(cluster_env.WorkerRefused, match="machine aarch64 "):
        cluster_env.check(cluster_env.mine(), there, "fmu", True)


def test_a_worker_that_cannot_report_is_refused():
    with pytest.raises(cluster_env.WorkerRefused, match="cannot report its environment "
                                                        r"\(OSError: gone\)"):
        cluster_env.check(cluster_env.mine(), {"tcp://w:1": {"error": "OSError: gone"}},
                          "fmu", True)


def test_runs_that_load_fmus():
    run = lambda raw: sweep.Run((), 0, raw)  # noqa: E731
    plain = run({"components": {"p": {"fmu": "plant"}, "c": {"fmu": "camera"}}})
    assert not cluster_env.loads_fmus([plain], "in-process")
    assert cluster_env.loads_fmus([plain], "fmu")
    other = run({"components": {"p": {"fmu": "plant"}, "x": {"fmu": "x.fmu"}}})
    assert cluster_env.loads_fmus([plain, other], "in-process")


def test_the_shipped_square_in_process_loads_no_fmu():
    from conftest import SCENARIOS

    sw = sweep.load(SCENARIOS / "paper_tables.yaml", seeds=1)
    assert not cluster_env.loads_fmus(sw.runs, "in-process")
    assert cluster_env.loads_fmus(sw.runs, "fmu")


def test_a_batch_on_a_worker_that_differs_runs_nothing():
    """A worker that joined after the check: its first batch is refused (the run would
    otherwise fail on the missing scenario file, not be refused)."""
    want = cluster_env.expected(_env(model="0" * 64), "in-process", False)
    with pytest.raises(cluster_env.WorkerRefused, match="differs from this client: model "):
        sweep.run_batch([({"name": "x"}, "/nonexistent.yaml")], "in-process", "/nonexistent",
                        want)


def test_the_refusal_comes_back_from_a_worker_whole():
    """Dask pickles a task's exception back to the client: still a refusal, one line."""
    import pickle

    back = pickle.loads(pickle.dumps(cluster_env.WorkerRefused(["worker w differs"])))
    assert isinstance(back, cluster_env.WorkerRefused) and back.problems == ["worker w differs"]


def test_the_model_hash_follows_the_imported_model(tmp_path):
    """A copy of the checkout's fmus/ with one line changed, imported first, gives another
    model hash (and only the model differs)."""
    copy = _changed_copy(tmp_path)
    code = ("import json; from master.study import cluster_env; "
            "print(json.dumps(cluster_env.environment()))")
    env = {**os.environ, "PYTHONPATH": _path_first(copy / "fmus")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    import json

    there = json.loads(out.stdout)
    assert cluster_env.differences(cluster_env.mine(), there, cluster_env.KEYS) == [
        f"model {there['model'][:12]} (here {cluster_env.mine()['model'][:12]})"]


# -- a scheduler and two workers, separate processes -----------------------------------------
def _changed_copy(root: Path) -> Path:
    """A copy of the checkout (pyproject.toml and fmus/, so that it is a checkout) whose
    model has one line added (a comment: the check is of the sources, not of the numbers)."""
    copy = root / "other"
    copy.mkdir()
    shutil.copy(REPO / "pyproject.toml", copy)
    shutil.copytree(REPO / "fmus", copy / "fmus",
                    ignore=shutil.ignore_patterns("__pycache__", "*.so", "build"))
    params = copy / "fmus" / "orthoglide" / "params.py"
    params.write_text(params.read_text() + "\n# one changed line\n")
    return copy


def _path_first(folder: Path) -> str:
    rest = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return os.pathsep.join([str(folder), str(REPO), *rest])


@pytest.fixture
def small(tmp_path) -> Path:
    return sensor_sweep(tmp_path, {"fine": 10.0e-6, "coarse": 100.0e-6})


def _refused(tmp_path: Path, small: Path, workers: dict) -> list[str]:
    """The sweep ``small`` on a cluster of ``workers``: refused (exit 2, no traceback);
    its one ``error:`` line, as a list."""
    cluster = Cluster(tmp_path, workers)
    try:
        proc = run_cli("sweep", str(small), "--out", str(tmp_path / "out"), "--scheduler",
                       cluster.address, timeout=180)
    finally:
        cluster.close()
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, proc.stderr
    return lines


@pytest.mark.slow
def test_a_worker_with_one_model_line_changed_is_refused_before_any_run(tmp_path, small):
    copy = _changed_copy(tmp_path)
    lines = _refused(tmp_path, small, {"same": None, "changed": _path_first(copy / "fmus")})
    assert "(changed) differs from this client: model " in lines[0], lines[0]
    assert "refused, as its runs could differ" in lines[0] and "same" not in lines[0]
    assert not (tmp_path / "out" / "runs.jsonl").read_text().strip()     # no run ended


@pytest.mark.slow
def test_identical_workers_run_the_sweep_and_give_the_local_table(tmp_path, small):
    cluster = Cluster(tmp_path, {"a": None, "b": None})
    try:
        proc = run_cli("sweep", str(small), "--out", str(tmp_path / "remote"), "--scheduler",
                       cluster.address, timeout=300)
    finally:
        cluster.close()
    assert proc.returncode == 0, proc.stderr
    assert "error:" not in proc.stderr and "differs" not in proc.stderr, proc.stderr
    local = run_cli("sweep", str(small), "--out", str(tmp_path / "local"), "--workers", "1")
    assert local.returncode == 0, local.stderr
    a, b = (sweep.read_csv(tmp_path / d / "table.csv") for d in ("remote", "local"))
    assert len(a) == 2 and a == b


@pytest.mark.slow
def test_a_worker_without_the_project_is_refused_in_one_line(tmp_path, small):
    """A worker that cannot import the project (a venv with Dask only: here a
    ``sitecustomize`` on its path hides the project's packages, as if not installed)
    cannot unpickle the question: its error is the answer, and the study is refused in
    one line, not a traceback."""
    other = tmp_path / "not-ours"
    other.mkdir()
    (other / "sitecustomize.py").write_text(
        "import sys\n"
        "class _Absent:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('master', 'orthoglide', 'native_code'):\n"
        "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
        "sys.meta_path.insert(0, _Absent())\n")
    lines = _refused(tmp_path, small, {"same": None, "bare": str(other)})
    assert "(bare): cannot report its environment (" in lines[0], lines[0]
    assert "No module named 'master'" in lines[0], lines[0]
    assert lines[0].endswith("(is the project installed there? docs/cluster.md); refused, "
                             "as its runs could differ"), lines[0]
