"""Studies on a cluster whose workers share no folder with the client (issue 26, items 1
and 3, master/study/carry.py and master/study/sweep.py): the files a study's runs name
(another tool's FMU, a CSV input signal) and, in FMU mode, our built FMUs go to the
workers by content; the client's folder can go once the study is submitted; a worker
killed in the middle of a sweep costs nothing (its runs are redone elsewhere, counted
once, and the summary says how many).

The cluster is a scheduler and two workers started as separate processes
(tests/dask_cluster.py), each worker with its own working folder, home, temporary folder
and Dask local directory."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from c_fmus import build_dahlquist, build_probe
from conftest import REPO, SCENARIOS, run_cli
from dask_cluster import Cluster
from master.study import carry, sweep


def _client_folder(root: Path, cells: int = 12, seeds: int = 2) -> Path:
    """The client's study folder: another tool's FMU (the C Dahlquist test FMU), a CSV
    input signal, a scenario of two Dahlquist components (one driven by the signal) whose
    error is the metric, and a sweep over one's rate constant, in FMU mode."""
    folder = root / "client"
    folder.mkdir()
    fmu = build_dahlquist(root / "build-c")
    shutil.copy(fmu, folder / "c_dahlquist.fmu")
    t = np.arange(0, 21) * 0.05
    (folder / "u.csv").write_text("time,u\n" + "".join(
        f"{ti:.2f},{np.sin(6 * ti):.6f}\n" for ti in t))
    (folder / "dahl.yaml").write_text(
        "name: dahl\nrate_hz: 100\nstop_time: 1.0\ncomponents:\n"
        "  a: {fmu: c_dahlquist.fmu, parameters: {k: 1.0}, inputs: {u: {file: u.csv, "
        "column: u}}}\n"
        "  b: {fmu: c_dahlquist.fmu, parameters: {k: 2.0}, inputs: {u: 0.5}}\n"
        "metrics: {reference: a.x, actual: b.x}\n")
    grid = "".join(f"    k{i}: {{components.a.parameters.k: {i}.0}}\n"
                   for i in range(1, cells + 1))
    (folder / "dahl_sweep.yaml").write_text(
        f"name: dahl_sweep\nseeds: {seeds}\nscenario: dahl.yaml\nmode: fmu\ngrid:\n"
        f"  k:\n{grid}")
    # our FMUs, in FMU mode: the square at two camera noises
    (folder / "square_sweep.yaml").write_text(
        f"name: square_sweep\nseeds: 2\nscenario: {SCENARIOS / 'square.yaml'}\nmode: fmu\n"
        "grid:\n  sensor:\n    fine: {components.camera.parameters.sigma: 1.0e-05}\n"
        "    coarse: {components.camera.parameters.sigma: 1.0e-04}\n")
    return folder


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.is_file() else 0


def _sweep_then(args, out: Path, after: int, then, timeout: float = 600):
    """Run ``python -m master sweep ARGS --out OUT``; once ``runs.jsonl`` has ``after``
    lines, call ``then()``; the completed process."""
    proc = subprocess.Popen([sys.executable, "-m", "master", "sweep", *args, "--out",
                             str(out)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    end = time.monotonic() + timeout
    try:
        while _lines(out / "runs.jsonl") < after:
            if proc.poll() is not None:
                raise AssertionError(proc.communicate())
            assert time.monotonic() < end, "the sweep did not start its runs"
            time.sleep(0.01)
        then()
        stdout, stderr = proc.communicate(timeout=max(1.0, end - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def test_the_files_a_run_names_are_found_as_the_checker_finds_them(tmp_path):
    folder = _client_folder(tmp_path, cells=2, seeds=1)
    sw = sweep.load(folder / "dahl_sweep.yaml")
    packed = carry.pack(sw.runs, sw.mode, tmp_path / "none", sw.kinds)
    # one FMU and one CSV, each sent once whatever the number of runs and names
    assert packed.n_files == 2, packed
    assert len(packed.subs) == 2 and all(len(s) == 3 for s in packed.subs)
    keys = {loc for loc, _ in packed.subs[0]}
    assert keys == {("components", "a", "fmu"), ("components", "b", "fmu"),
                    ("components", "a", "inputs", "u", "file")}
    # the worker's copy is where the dict points, and the checker accepts it there
    packed.plugin.setup(type("W", (), {"local_directory": str(tmp_path / "w")})())
    root = tmp_path / "w" / carry.ROOT
    raw = carry.localise(sw.runs[0].raw, packed.subs[0], root)
    assert raw["components"]["a"]["fmu"].startswith(str(root))
    assert raw != sw.runs[0].raw and sw.runs[0].raw["components"]["a"]["fmu"] == \
        "c_dahlquist.fmu"                               # the run's own dict is untouched
    from master.cosim import scenario

    sc = scenario.from_dict(raw, folder / "dahl.yaml")
    assert str(sc.components[0].fmu_path).startswith(str(root))


def test_a_sweep_in_process_of_a_foreign_fmu_is_refused_before_any_run(tmp_path):
    """Every run would fail ("cannot run in-process"): refused in one line naming the
    component and what chose the mode, as run --mode in-process is, nothing written."""
    folder = _client_folder(tmp_path, cells=1, seeds=1)
    proc = run_cli("sweep", str(folder / "dahl_sweep.yaml"), "--out", str(tmp_path / "o"),
                   "--mode", "in-process", "--workers", "1")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == (f"error: {folder / 'dahl.yaml'}: components.a: a foreign FMU "
                           "cannot run in-process (--mode in-process); run the sweep in fmu "
                           "mode\n"), proc.stderr
    assert not (tmp_path / "o").exists()
    from master import api

    with pytest.raises(api.ScenarioError, match=r"components\.a: a foreign FMU cannot run "
                                                r"in-process \(mode='in-process'\)"):
        api.sweep(folder / "dahl_sweep.yaml", mode="in-process")


def test_a_file_the_client_cannot_read_is_an_error_naming_the_key(tmp_path):
    folder = _client_folder(tmp_path, cells=1, seeds=1)
    sw = sweep.load(folder / "dahl_sweep.yaml")
    (folder / "u.csv").unlink()
    from master.cosim.errors import InputError

    with pytest.raises(InputError, match=r"dahl.yaml: components\.a\.inputs\.u\.file: .*"
                                         r"u\.csv: cannot read it .*cannot be sent to the "
                                         "workers"):
        carry.pack(sw.runs, sw.mode, tmp_path / "none", sw.kinds)


def test_bytes_that_do_not_have_the_sha256_sent_are_not_written(tmp_path):
    from master.cosim.errors import MasterError

    worker = type("W", (), {"local_directory": str(tmp_path)})()
    files = carry.Files({"0" * 64: b"not these"}, [("0" * 64, f"{'0' * 64}/x.fmu")])
    with pytest.raises(MasterError, match="do not have the sha256 sent"):
        files.setup(worker)
    assert not list((tmp_path / carry.ROOT).rglob("*.fmu"))


def test_our_fmus_are_sent_in_fmu_mode_with_their_stamps(tmp_path):
    from master.cosim.pipeline import prebuild

    sw = sweep.load(SCENARIOS / "square_variants.yaml", seeds=1)
    fmu_dir = tmp_path / "fmus"
    prebuild(sw.kinds, fmu_dir)
    packed = carry.pack(sw.runs, "fmu", fmu_dir, sw.kinds)
    sent = {rel.split("/", 1)[1] for _, rel in packed.plugin.files}
    built = {p.relative_to(fmu_dir).as_posix() for p in fmu_dir.rglob("*.fmu*")}
    assert sent == built, (sent, built)
    assert all(s.startswith("fmus-") for s in {rel.split("/")[0] for _, rel in
                                                packed.plugin.files})
    assert carry.pack(sw.runs, "in-process", fmu_dir, sw.kinds).plugin is None


@pytest.mark.slow
def test_workers_that_cannot_see_the_client_folder_give_the_local_tables(tmp_path):
    """The client's folder (its FMU, CSV and build folder) is removed once the workers
    have started the study: they run from the copies they were sent, and give the local
    tables. Before the files were carried, every run after the removal failed."""
    folder = _client_folder(tmp_path)
    build = folder / "build"
    local = {}
    for name in ("dahl_sweep", "square_sweep"):
        proc = run_cli("sweep", str(folder / f"{name}.yaml"), "--out",
                       str(tmp_path / f"local-{name}"), "--workers", "1", "--fmu-dir",
                       str(tmp_path / "local-build"), timeout=600)
        assert proc.returncode == 0, proc.stderr
        local[name] = sweep.read_csv(tmp_path / f"local-{name}" / "table.csv")
    # the client keeps its study elsewhere than the workers can see: a copy it removes
    moved = tmp_path / "moved"
    cluster = Cluster(tmp_path / "cluster", {"a": None, "b": None}, own_cache=True)
    try:
        for name, after in (("dahl_sweep", 2), ("square_sweep", 1)):
            shutil.copytree(folder, moved, ignore=shutil.ignore_patterns("build"))
            out = tmp_path / f"cluster-{name}"
            proc = _sweep_then([str(moved / f"{name}.yaml"), "--scheduler",
                                cluster.address, "--fmu-dir", str(moved / "build")], out,
                               after, lambda: shutil.rmtree(moved))
            assert proc.returncode == 0, proc.stderr
            assert "error" not in proc.stderr, proc.stderr
            assert not moved.exists(), "a worker wrote into the client's folder"
            assert sweep.read_csv(out / "table.csv") == local[name], name
    finally:
        cluster.close()
    assert not build.exists()


@pytest.mark.slow
def test_a_worker_killed_in_the_middle_of_a_sweep_costs_nothing(tmp_path):
    """SIGKILL to one of two workers (its nanny and process) after a few runs: the sweep
    completes, each run once, with the local table, and says how many runs were redone."""
    path = tmp_path / "small.yaml"
    path.write_text(f"name: small\nseeds: 8\nscenario: {SCENARIOS / 'square.yaml'}\n"
                    "grid:\n  sensor:\n    fine: {components.camera.parameters.sigma: "
                    "1.0e-05}\n    coarse: {components.camera.parameters.sigma: 1.0e-04}\n"
                    "mode: in-process\n")
    cluster = Cluster(tmp_path / "cluster", {"a": None, "b": None}, own_cache=True)
    try:
        out = tmp_path / "cluster-out"
        proc = _sweep_then([str(path), "--scheduler", cluster.address], out, 3,
                           lambda: cluster.kill("b"))
    finally:
        cluster.close()
    assert proc.returncode == 0, proc.stderr
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    keys = [(r["sensor"], r["seed"]) for r in rows]
    assert len(keys) == 16 and len(set(keys)) == 16, keys      # every run, none twice
    info = json.loads((out / "sweep.json").read_text())
    assert info["status"] == "completed" and info["failed"] == 0
    assert info["redone"] >= 1 and len(info["lost_workers"]) == 1, info
    assert f"({info['redone']} redone after a lost worker)" in proc.stdout, proc.stdout
    local = run_cli("sweep", str(path), "--out", str(tmp_path / "local"), "--workers", "1")
    assert local.returncode == 0, local.stderr
    assert sweep.read_csv(out / "table.csv") == sweep.read_csv(tmp_path / "local" /
                                                                "table.csv")


@pytest.mark.slow
def test_a_run_that_crashes_its_workers_fails_alone(tmp_path):
    """A run whose FMU segfaults kills the worker running it, and the runs batched with it
    would die too: its batch is run again one run per task, so that only it fails (the
    scheduler here gives a task no second worker: allowed-failures 0)."""
    fmu = build_probe(tmp_path / "c", "segv")
    (tmp_path / "probe.yaml").write_text(
        f"name: probe\nrate_hz: 100\nstop_time: 0.3\nmetrics: null\ncomponents:\n"
        f"  p: {{fmu: {fmu}, inputs: {{u: 1.0}}}}\n")
    cells = "".join(f"    s{i}: {{stop_time: 0.3}}\n" for i in range(31))
    (tmp_path / "crash.yaml").write_text(
        "name: crash\nseeds: 1\nscenario: probe.yaml\nmode: fmu\ngrid:\n  stop:\n"
        + cells + "    crash: {stop_time: 1.0}\n")
    cluster = Cluster(tmp_path / "cluster", {"a": None, "b": None},
                      scheduler_env={"DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0"})
    try:
        proc = run_cli("sweep", str(tmp_path / "crash.yaml"), "--out", str(tmp_path / "out"),
                       "--scheduler", cluster.address, timeout=300)
    finally:
        cluster.close()
    assert proc.returncode == 1, proc.stderr
    assert "error: 1 run(s) failed" in proc.stderr, proc.stderr
    rows = [json.loads(line) for line in
            (tmp_path / "out" / "runs.jsonl").read_text().splitlines()]
    assert sorted(r["stop"] for r in rows) == sorted([f"s{i}" for i in range(31)] + ["crash"])
    failed = [r for r in rows if not r["completed"]]
    assert [r["stop"] for r in failed] == ["crash"], failed
    assert failed[0]["reason"].startswith("KilledWorker: the worker process running it died "
                                          "("), failed
    assert " worker, the last tcp://" in failed[0]["reason"] or \
        " workers, the last tcp://" in failed[0]["reason"], failed


@pytest.mark.slow
def test_a_worker_its_nanny_restarts_gets_the_study_s_files_again(tmp_path):
    """SIGKILL to one worker's process (not its nanny) in an FMU-mode sweep: the nanny
    starts a new one, which the scheduler gives the study's plugin, so it writes our FMUs
    into its own new folder and runs; the sweep completes with the local table."""
    path = tmp_path / "many.yaml"
    path.write_text(f"name: many\nseeds: 400\nscenario: {SCENARIOS / 'square.yaml'}\n"
                    "grid:\n  sensor:\n    fine: {components.camera.parameters.sigma: "
                    "1.0e-05}\n    coarse: {components.camera.parameters.sigma: 1.0e-04}\n"
                    "mode: fmu\n")
    fmu_dir = tmp_path / "fmus"
    local = run_cli("sweep", str(path), "--out", str(tmp_path / "local"), "--fmu-dir",
                    str(fmu_dir), timeout=600)
    assert local.returncode == 0, local.stderr
    cluster = Cluster(tmp_path / "cluster", {"a": None, "b": None}, own_cache=True)
    killed = []
    try:
        out = tmp_path / "cluster-out"
        proc = _sweep_then([str(path), "--scheduler", cluster.address, "--fmu-dir",
                            str(fmu_dir)], out, 32,
                           lambda: killed.append(cluster.kill("b", nanny=False)))
        again = [f for f in (tmp_path / "cluster" / "b").rglob(f"{carry.ROOT}/*/native/*.fmu")
                 if f.stat().st_mtime > killed[0]]
    finally:
        cluster.close()
    assert proc.returncode == 0, proc.stderr
    info = json.loads((out / "sweep.json").read_text())
    assert info["failed"] == 0 and info["redone"] >= 1, info
    assert len(again) == 4, again       # the new worker's copies of the square's 4 FMUs
    rows = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert len(rows) == 800 and len({(r["sensor"], r["seed"]) for r in rows}) == 800
    assert sweep.read_csv(out / "table.csv") == sweep.read_csv(tmp_path / "local" /
                                                                "table.csv")
