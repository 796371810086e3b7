"""Runs that end badly leave consistent files: a run stopped by SIGTERM or SIGINT, a run
killed outright, a run whose component fails, a run that cannot load, an unwritable --out,
and a folder holding a previous run's files."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cosim import results

from c_fmus import build_probe
from conftest import REPO, run_cli


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    return build_probe(tmp_path_factory.mktemp("probe"), "plain")


def long_system(probe: Path, tmp: Path, stop: float = 600.0) -> Path:
    """Two probes at 400 Hz for ``stop`` s: long enough to be stopped while it runs."""
    raw = {"name": "long", "stop_time": stop, "rate_hz": 400.0,
           "components": {"src": {"fmu": str(probe), "parameters": {"bias": 1.0}},
                          "p": {"fmu": str(probe), "parameters": {"gain": 2.0}}},
           "connections": ["src.y -> p.u"]}
    path = tmp / "long.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def start(path: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "master", "run", str(path), "--out",
                             str(out)], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for_rows(out: Path, rows: int, timeout: float = 120.0) -> None:
    """Until results.csv has at least ``rows`` data rows (the run is stepping)."""
    csv = out / "results.csv"
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if csv.is_file() and csv.read_text().count("\n") > rows:
            return
        time.sleep(0.05)
    raise AssertionError(f"no {rows} rows in {csv} after {timeout} s")


def on_disk(out: Path) -> tuple[dict, list[str], list]:
    summary = json.loads((out / "summary.json").read_text())
    cols, data = results.read_csv(out / "results.csv")
    return summary, cols, data


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_run_at_a_tick_and_everything_is_written(probe, tmp_path, sig,
                                                                     code):
    out = tmp_path / "out"
    proc = start(long_system(probe, tmp_path), out)
    wait_for_rows(out, 1000)
    assert json.loads((out / "summary.json").read_text())["status"] == "running"
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == code, (stdout, stderr)
    assert "Traceback" not in stderr
    assert f"interrupted by {signal.Signals(sig).name}" in stderr, stderr
    summary, cols, data = on_disk(out)
    assert summary["completed"] is False and summary["status"] == "interrupted"
    assert 1000 <= summary["steps"] < 240000
    assert data.shape[0] == summary["steps"] + 1               # every row, up to the stop
    assert data[-1, 0] == summary["steps"] / 400.0
    assert (data[1:, 1 + cols.index("p.y")] == 2.0).all()


def test_ctrl_c_in_a_run_of_pythonfmu_fmus_is_an_interruption(tmp_path):
    """Our FMUs run Python inside the master's interpreter: a SIGINT must stop the run, not
    surface inside an FMU's code as that component's error."""
    raw = __import__("master.cosim.scenario", fromlist=["read_raw"]).read_raw(
        REPO / "scenarios" / "square.yaml")
    raw["stop_time"] = 120.0
    path = tmp_path / "square_long.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = start(path, out)
    wait_for_rows(out, 600)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    summary, _, data = on_disk(out)
    assert summary["status"] == "interrupted" and "interrupted by SIGINT" in summary["reason"]
    assert data.shape[0] == summary["steps"] + 1


def test_a_killed_run_leaves_rows_and_a_summary_that_says_running(probe, tmp_path):
    out = tmp_path / "out"
    proc = start(long_system(probe, tmp_path), out)
    wait_for_rows(out, 2000)
    proc.kill()
    proc.communicate(timeout=60)
    summary, cols, data = on_disk(out)
    assert summary == {"scenario": "long", "completed": False, "status": "running",
                       "scenario_file": str(tmp_path / "long.yaml")}
    assert data.shape[0] >= 2000 and data.shape[1] == len(cols) + 1
    assert (data[1:, 1 + cols.index("p.y")] == 2.0).all()     # whole rows only


def test_a_previous_runs_files_never_stay_beside_a_new_run(probe, tmp_path):
    out = tmp_path / "out"
    path = long_system(probe, tmp_path, stop=1.0)
    assert run_cli("run", str(path), "--out", str(out)).returncode == 0
    (out / "fmu_output.log").write_text("an old log\n")
    raw = yaml.safe_load(path.read_text())
    raw["components"]["p"]["parameters"]["period"] = 0.0      # refused at initialisation
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    summary, _, data = on_disk(out)
    assert summary["completed"] is False and summary["status"] == "failed"
    assert "period = 0" in summary["reason"]
    assert not (out / "fmu_output.log").exists()


def test_a_run_that_cannot_load_says_so_in_its_summary(probe, tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    bad = tmp_path / "bad.fmu"
    from conftest import rewrite_zip

    rewrite_zip(probe, bad, "modelDescription.xml",
                lambda md: md.replace("c0de0003}", "c0de0004}"))        # a wrong GUID
    raw = {"name": "bad", "stop_time": 0.1, "components": {"p": {"fmu": str(bad)}}}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = run_cli("run", str(path), "--out", str(out))
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "GUID" in summary["reason"], summary


def test_an_unwritable_out_is_refused_before_anything_is_loaded(probe, tmp_path):
    if os.geteuid() == 0:
        target = Path("/proc/version/out")                  # not a folder, even for root
    else:
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        target = locked / "out"
    path = long_system(probe, tmp_path, stop=1.0)
    proc = run_cli("run", str(path), "--out", str(target))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "cannot write" in lines[0], lines
    assert "Traceback" not in proc.stderr


# -- FMUs that fail in their step: isolated, each is the component's failure -------------------
@pytest.fixture(scope="module")
def faulty(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("faulty")
    return {v: build_probe(root, v) for v in ("plain", "segv", "exit", "abort", "hang", "nan",
                                                 "error")}


def fault_system(faulty, tmp: Path, variant: str, isolation: str | None = "process",
                 timeout: float | None = None) -> Path:
    p = {"fmu": str(faulty[variant])}
    if isolation:
        p["isolation"] = isolation
    if timeout:
        p["timeout_s"] = timeout
    raw = {"name": f"fault_{variant}", "stop_time": 1.0, "rate_hz": 10.0,
           "components": {"src": {"fmu": str(faulty["plain"]), "parameters": {"bias": 2.0}},
                          "p": p},
           "connections": ["src.y -> p.u"]}
    path = tmp / f"fault_{variant}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


@pytest.mark.parametrize("variant, why", [
    ("segv", "process was killed by SIGSEGV"),
    ("abort", "process was killed by SIGABRT"),
    ("exit", "process exited with code 3"),
    ("hang", "did not answer within 2 s (timeout_s); its process was killed"),
    ("error", "the probe's model failed"),
])
def test_an_isolated_fmu_that_crashes_or_hangs_is_a_component_failure(faulty, tmp_path,
                                                                      variant, why):
    """The step that reaches 0.5 s fails: the master survives, keeps the 5 rows before it,
    says which component failed, when and why, and exits 1."""
    out = tmp_path / "out"
    path = fault_system(faulty, tmp_path, variant, timeout=2.0)
    proc = run_cli("run", str(path), "--out", str(out), timeout=120)
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert "p failed in its step from t = 0.4 s" in line and why in line, line
    summary, cols, data = on_disk(out)
    assert summary["status"] == "failed" and summary["steps"] == 4, summary
    assert data.shape[0] == 5 and (data[:, 1 + cols.index("p.y")] == 2.0).all()


def test_a_nan_output_stops_the_run_naming_its_component(faulty, tmp_path):
    out = tmp_path / "out"
    proc = run_cli("run", str(fault_system(faulty, tmp_path, "nan", isolation=None)), "--out",
                   str(out))
    assert proc.returncode == 1, proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert "p failed" in line and "its output y is nan at t = 0.5 s" in line, line
    summary, cols, data = on_disk(out)
    assert summary["status"] == "failed" and data.shape[0] == 6    # the NaN row is kept
    assert np.isnan(data[-1, 1 + cols.index("p.y")])


def test_a_crash_without_isolation_leaves_what_was_written(faulty, tmp_path):
    """In the master's own process a segfault ends the master: the summary still says
    'running' and the rows written so far are whole (here the t = 0 row)."""
    out = tmp_path / "out"
    proc = run_cli("run", str(fault_system(faulty, tmp_path, "segv", isolation="none")),
                   "--out", str(out))
    assert proc.returncode == -signal.SIGSEGV, (proc.returncode, proc.stderr)
    summary, cols, data = on_disk(out)
    assert summary["status"] == "running" and data.shape[0] >= 1


def test_a_timeout_without_isolation_is_refused(faulty, tmp_path):
    proc = run_cli("run", str(fault_system(faulty, tmp_path, "hang", isolation="none",
                                           timeout=1.0)))
    assert proc.returncode == 2 and "timeout_s: a timeout needs" in proc.stderr, proc.stderr


def test_sigint_stops_a_run_of_isolated_fmus_and_ends_their_processes(probe, tmp_path):
    raw = yaml.safe_load(long_system(probe, tmp_path).read_text())
    for c in raw["components"].values():
        c["isolation"] = "process"
    path = tmp_path / "long_isolated.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    proc = start(path, out)
    wait_for_rows(out, 300)
    children = _children(proc.pid)
    assert len(children) >= 2, children
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    summary, _, data = on_disk(out)
    assert summary["status"] == "interrupted" and data.shape[0] == summary["steps"] + 1
    end = time.monotonic() + 10.0          # the master ends them; they may take a moment
    while time.monotonic() < end and any(Path(f"/proc/{c}").exists() for c in children):
        time.sleep(0.1)
    left = [c for c in children if Path(f"/proc/{c}").exists()]
    assert not left, [Path(f"/proc/{c}/cmdline").read_bytes() for c in left]


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


# -- a NaN is blamed on the component whose output it first is ---------------------------------
def blame_system(faulty, tmp: Path, algorithm: str, record=None, nan="camera") -> Path:
    """The paper's loop and order with probes: plant, camera (fed the plant's sample
    count: no feedthrough, so no algebraic loop), controller; the one named ``nan`` is the
    NaN probe (y = NaN from the step that reaches 0.5 s), the others refuse a non-finite
    input."""
    comps = {"plant": {"fmu": str(faulty["plain"]), "parameters": {"bias": 1.0}},
             "camera": {"fmu": str(faulty["plain"])},
             "controller": {"fmu": str(faulty["plain"])}}
    comps[nan]["fmu"] = str(faulty["nan"])
    raw = {"name": "blame", "stop_time": 1.0, "rate_hz": 10.0, "algorithm": algorithm,
           "components": comps,
           "connections": ["controller.y -> plant.u", "plant.samples -> camera.u",
                           "camera.y -> controller.u"]}
    if record:
        raw["record"] = record
    path = tmp / f"blame_{algorithm}.yaml"
    path.write_text(yaml.safe_dump(raw, sort_keys=False))      # the order is the stepping
    return path


@pytest.mark.parametrize("loop", ["python", "compiled"])
@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("nan, record", [("camera", None), ("camera", ["plant.y"]),
                                         ("controller", None), ("controller", ["plant.y"])],
                         ids=["camera", "camera not recorded", "controller",
                              "controller not recorded"])
def test_a_nan_from_the_camera_or_controller_is_blamed_on_it(faulty, tmp_path, loop,
                                                             algorithm, nan, record):
    """The component fed the NaN failed on it ('u = nan, expected a finite input') and was
    named: the controller for the camera's, the plant for the controller's. Now the source
    is, with its output and the time, in both loops, whatever is recorded; the row of that
    tick is kept, the plant's value in it finite."""
    from master.cosim import scenario
    from master.cosim.pipeline import simulate

    res = simulate(scenario.load(blame_system(faulty, tmp_path, algorithm, record, nan)),
                   "fmu", loop=loop)
    assert res.loop.startswith(loop), res.loop
    assert res.reason == (f"{nan} failed in its step from t = 0.4 s: its output y is nan at "
                          "t = 0.5 s (a non-finite value would poison every component it "
                          "reaches)"), res.reason
    assert res.steps == 5 and res.data.shape[0] == 6
    assert np.isfinite(res.column("plant.y")).all()
    if record is None:
        y = res.column(f"{nan}.y")
        assert np.isnan(y[-1]) and np.isfinite(y[:-1]).all()


class _Held:
    """An in-process component that passes its input on (y = k u), NaN included."""

    def __init__(self):
        self.k, self.u, self.y = 1.0, 0.0, 0.0

    def initialize(self):
        self.y = self.k * self.u

    def step(self, t, h):
        self.y = self.k * self.u


class _NanCamera(_Held):
    """y = u until the step that reaches t_nan, NaN from there on (t_nan = 0: from
    initialisation on)."""

    def __init__(self):
        super().__init__()
        self.t_nan = 0.5

    def initialize(self):
        self.y = float("nan") if self.t_nan == 0.0 else self.u

    def step(self, t, h):
        self.y = float("nan") if t + h >= self.t_nan else self.u


class _Passing:
    name = "passing"
    default_fmu_dir = REPO / "build" / "passing"

    def kinds(self):
        from master.cosim.kinds import Kind
        from master.cosim.variables import Variable

        def var(name, causality, start):
            return Variable(name, causality, "Real", "", "fixed" if causality == "parameter"
                            else "continuous", start)

        variables = {"k": var("k", "parameter", 1.0), "u": var("u", "input", 0.0),
                     "y": var("y", "output", 0.0)}
        return {"passing_gain": Kind("passing_gain", variables, lambda v, s, t: [], _Held,
                                     library=self.name),
                "passing_nan_camera": Kind("passing_nan_camera",
                                           {**variables, "t_nan": var("t_nan", "parameter",
                                                                      0.5)},
                                           lambda v, s, t: [], _NanCamera, library=self.name)}

    def fmu(self, kind, fmu_dir):
        raise AssertionError("in-process only")

    def stale(self, kinds_, fmu_dir):
        return []

    def prepare(self, many=False, report=None):
        return None


@pytest.mark.parametrize("t_nan, blame", [
    (0.5, "camera failed in its step from t = 0.4 s: its output y is nan at t = 0.5 s"),
    (0.0, "camera failed during initialisation: its output y is nan in initialisation")])
def test_a_nan_passed_on_in_process_is_blamed_on_its_source_not_the_plant(tmp_path,
                                                                          monkeypatch, t_nan,
                                                                          blame):
    """In-process components that pass a NaN on: the camera's reached the controller and
    then the plant, the one recorded output, and the plant was named (at 0.6 s, or after
    initialisation)."""
    from master.cosim import kinds, scenario
    from master.cosim.pipeline import simulate

    monkeypatch.setattr(kinds, "_libraries", list(kinds.libraries()))   # undone after
    monkeypatch.setattr(kinds._by_name, "cache", None)
    kinds.register(library=_Passing())
    raw = {"name": "passing", "stop_time": 1.0, "rate_hz": 10.0,
           "components": {"plant": {"fmu": "passing_gain"},
                          "source": {"fmu": "passing_gain", "inputs": {"u": 1.0}},
                          "camera": {"fmu": "passing_nan_camera",
                                     "parameters": {"t_nan": t_nan}},
                          "controller": {"fmu": "passing_gain", "parameters": {"k": 2.0}}},
           "connections": ["source.y -> camera.u", "camera.y -> controller.u",
                           "controller.y -> plant.u"],
           "record": ["plant.y"]}
    res = simulate(scenario.from_dict(raw, tmp_path / "passing.yaml"), "in-process")
    assert res.reason.startswith(blame), res.reason
    if t_nan:
        assert res.steps == 5 and list(res.column("plant.y")) == [2.0] * 6


@pytest.mark.parametrize("loop", ["python", "compiled"])
@pytest.mark.parametrize("mode", ["in-process", "fmu"])
def test_a_nan_from_our_trajectory_is_blamed_on_it_not_on_the_camera(fmu_dir, tmp_path, mode,
                                                                     loop):
    """Our trajectory along a line of 1.5e308 m from x0 = 1.5e308 m gives x = NaN in its
    first step; the camera passed it on and, its x_m the one recorded output, was named
    at the next tick. Both loops (the compiled one calling our compiled steps directly
    in-process, our standalone FMUs in FMU mode) now name the trajectory."""
    from master.cosim import scenario
    from master.cosim.pipeline import simulate

    raw = {"name": "far", "stop_time": 0.1, "rate_hz": 400.0,
           "components": {"trajectory": {"fmu": "trajectory", "parameters": {
               "shape": "line", "size": 1.5e308, "x0": 1.5e308, "peak_accel": 1e308}},
               "camera": {"fmu": "camera", "parameters": {"sigma": 0.0}}},
           "connections": ["trajectory.{x,y,z} -> camera.{x,y,z}"],
           "record": ["camera.x_m"]}
    res = simulate(scenario.from_dict(raw, tmp_path / "far.yaml"), mode, fmu_dir, loop=loop)
    assert res.loop.startswith(loop), res.loop
    assert res.reason.startswith("trajectory failed in its step from t = 0 s: its output x "
                                 "is nan at t = 0.0025 s"), res.reason
    assert res.steps == 1 and res.data.shape[0] == 2
