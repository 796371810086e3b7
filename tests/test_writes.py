"""Writes that fail whole and output folders chosen by the master (issue 22): a run that
cannot write its files (a file-size limit, a full disk, any OSError) leaves whole rows and
a summary that says ``failed`` and why; summaries are strict JSON; a name never makes a
path; an output folder is held by one command at a time; a sweep checks its folder before
its first run, writes each run as it ends, and keeps one sweep's files; sweep arguments
and templates are checked in one line."""
from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from master.cli import main
from master.cosim import outlock, results

from c_fmus import build_probe
from conftest import REPO


@pytest.fixture(scope="module")
def probe(tmp_path_factory) -> Path:
    return build_probe(tmp_path_factory.mktemp("probe"), "plain")


def probe_system(probe: Path, tmp: Path, stop: float = 5.0, name: str = "long",
                 file: str = "long.yaml") -> Path:
    """Two probes at 400 Hz for ``stop`` s (5 s: 2001 rows, 176 kB of results.csv)."""
    raw = {"name": name, "stop_time": stop, "rate_hz": 400.0,
           "components": {"src": {"fmu": str(probe), "parameters": {"bias": 1.0}},
                          "p": {"fmu": str(probe), "parameters": {"gain": 2.0}}},
           "connections": ["src.y -> p.u"]}
    path = tmp / file
    path.write_text(yaml.safe_dump(raw))
    return path


def cli(*args, cwd: Path | None = None):
    """The CLI in this process (fast); ``cwd`` the working folder it runs in."""
    old = os.getcwd()
    try:
        if cwd:
            os.chdir(cwd)
        return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=True)
    finally:
        os.chdir(old)


def one_line(stderr: str) -> str:
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def strict(path: Path):
    """The JSON file read by a strict parser (NaN, Infinity refused)."""
    def refuse(token):
        raise ValueError(f"{path}: {token} is not JSON")

    return json.loads(path.read_text(), parse_constant=refuse)


def whole_rows(csv: Path) -> list[str]:
    """results.csv's lines, each checked whole: the header's number of fields, a newline."""
    text = csv.read_text()
    assert text.endswith("\n"), text[-80:]
    lines = text.splitlines()
    assert all(ln.count(",") == lines[0].count(",") for ln in lines), "a row cut short"
    return lines


def limited(limit: int):
    """A child's preexec: a file-size limit of ``limit`` bytes, writes past it failing
    with EFBIG (SIGXFSZ ignored) instead of killing the process."""
    def pre():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return pre


def run_limited(limit: int, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "master", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=300,
                          preexec_fn=limited(limit))


# -- 1. a run that cannot write: whole rows, a failed summary, exit 1, one line --------------
def test_a_file_size_limit_leaves_whole_rows_and_a_failed_summary(probe, tmp_path):
    out = tmp_path / "out"
    proc = run_limited(100_000, "run", str(probe_system(probe, tmp_path)), "--out", str(out))
    assert proc.returncode == 1, proc.stderr
    assert "results.csv: File too large" in one_line(proc.stderr)
    summary = strict(out / "summary.json")
    assert summary["status"] == "failed" and summary["completed"] is False, summary
    assert summary["reason"] == "results.csv: File too large"
    lines = whole_rows(out / "results.csv")
    assert summary["steps"] == len(lines) - 2 > 0          # the header, the t = 0 row
    assert (out / "results.csv").stat().st_size < 100_000


def test_the_apis_run_says_what_its_files_hold_when_a_write_fails(probe, tmp_path):
    """api.run(out=...) under a file-size limit that only the last write meets (the rows
    are all left to the end): the Run is not completed and its reason is the write's, as
    its summary.json says."""
    script = ("from master import api\nfrom master.cosim import results\n"
              "results.RunFiles.rows = lambda self, first, values: None\n"
              f"r = api.run({str(probe_system(probe, tmp_path))!r}, out={str(tmp_path / 'o')!r})\n"
              "print(r.completed, '|', r.reason)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True,
                          text=True, timeout=300, preexec_fn=limited(100_000))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False | results.csv: File too large", proc.stdout
    assert strict(tmp_path / "o" / "summary.json")["status"] == "failed"


def test_a_full_disk_leaves_whole_rows_and_a_failed_summary(probe, tmp_path):
    """On a 128 kB tmpfs (mounted here; root only): results.csv fills it, the summary
    still says why the run failed."""
    import shutil

    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a small filesystem needs root and mount(8)")
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=128k", "tmpfs", str(disk)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a small filesystem here: {mounted.stderr.strip()}")
    try:
        out = disk / "out"
        proc = subprocess.run([sys.executable, "-m", "master", "run",
                               str(probe_system(probe, tmp_path)), "--out", str(out)],
                              cwd=REPO, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 1, proc.stderr
        assert "results.csv: No space left on device" in one_line(proc.stderr)
        summary = strict(out / "summary.json")
        assert summary["status"] == "failed"
        assert summary["reason"] == "results.csv: No space left on device"
        assert summary["steps"] == len(whole_rows(out / "results.csv")) - 2
    finally:
        subprocess.run(["umount", str(disk)], check=True)


@pytest.mark.parametrize("error", [
    OSError(errno.ENOSPC, "No space left on device", "/cache/kernels.o"),
    OSError(errno.EFBIG, "File too large"),
])
def test_any_oserror_that_ends_a_run_leaves_a_failed_summary(probe, tmp_path, monkeypatch,
                                                             error):
    """An OSError from anywhere in the run (a kernel cache that cannot be written, a
    file-size limit): exit 1, one line with the reason, the summary says failed."""
    import master.cosim.pipeline

    def fails(*args, **kwargs):
        raise error

    monkeypatch.setattr(master.cosim.pipeline, "simulate", fails)
    out = tmp_path / "out"
    res = cli("run", probe_system(probe, tmp_path), "--out", out)
    assert res.exit_code == 1, (res.stdout, res.stderr, res.exception)
    line = one_line(res.stderr)
    summary = strict(out / "summary.json")
    assert summary["status"] == "failed" and summary["reason"] in line, (summary, line)
    assert error.strerror in summary["reason"]
    if error.filename:
        assert error.filename in summary["reason"]


def test_a_signal_while_the_fmus_load_leaves_an_interrupted_summary(probe, tmp_path,
                                                                   monkeypatch):
    """A signal that ends a run before its first tick (an isolated FMU still loading
    raises Interrupted): exit 128 + the signal, the summary says interrupted, not failed."""
    import master.cosim.pipeline
    from master.cosim.errors import Interrupted

    def interrupted(*args, **kwargs):
        raise Interrupted(signal.SIGTERM, 0.0)

    monkeypatch.setattr(master.cosim.pipeline, "simulate", interrupted)
    out = tmp_path / "out"
    res = cli("run", probe_system(probe, tmp_path), "--out", out)
    assert res.exit_code == 143, (res.stdout, res.stderr, res.exception)
    summary = strict(out / "summary.json")
    assert summary["status"] == "interrupted" and "SIGTERM" in summary["reason"], summary

# -- 6. strict JSON -------------------------------------------------------------------------
def test_a_summary_with_a_nan_is_strict_json(tmp_path, tmp_path_factory):
    nan = build_probe(tmp_path_factory.mktemp("nan"), "nan")
    raw = {"name": "nan", "stop_time": 1.0, "rate_hz": 10.0,
           "components": {"p": {"fmu": str(nan)}}}
    path = tmp_path / "nan.yaml"
    path.write_text(yaml.safe_dump(raw))
    res = cli("run", path, "--out", tmp_path / "out")
    assert res.exit_code == 1, res.stderr
    summary = strict(tmp_path / "out" / "summary.json")
    assert summary["final_values"]["p.y"] is None          # the NaN, as JSON has it


def test_strict_json_writes_null_for_what_is_not_finite():
    text = results.strict_json({"a": float("nan"), "b": [1.5, float("-inf")],
                                "c": {"d": np.float64("inf"), "e": np.int64(3)}})
    assert json.loads(text) == {"a": None, "b": [1.5, None], "c": {"d": None, "e": 3}}


# -- 3. a name never makes a path --------------------------------------------------------
@pytest.mark.parametrize("name, folder", [
    ("../../escape", "escape"),
    ("/tmp/abs", "tmp_abs"),
    ("..", "run"),
    (".hidden", "hidden"),
    ("a b/c\\d:e", "a_b_c_d_e"),
    ("square", "square"),
])
def test_a_default_folder_is_one_safe_name(name, folder):
    assert results.default_folder(name) == Path("results") / folder


def test_a_long_name_is_bounded_and_kept_apart():
    a, b = (results.default_folder("x" * 300 + s).name for s in "ab")
    assert len(a) <= results.NAME_MAX and a != b


@pytest.mark.parametrize("name", ["../../escape", "{tmp}/escape", ".."])
def test_a_scenario_name_never_writes_outside_results(probe, tmp_path, name):
    """Without --out, a name that climbs or is absolute once wrote (and deleted files)
    where it pointed; now the run's folder is one safe name under results/."""
    work = tmp_path / "work"
    (work / "results").mkdir(parents=True)
    path = probe_system(probe, tmp_path, stop=0.1, name=name.format(tmp=tmp_path))
    victim = tmp_path / "escape"                       # where ../../escape and the
    victim.mkdir()                                     # absolute name point
    (victim / "fmu_output.log").write_text("not the master's\n")
    res = cli("run", path, cwd=work)
    assert res.exit_code == 0, res.stderr
    made = [p for p in (work / "results").iterdir()]
    assert len(made) == 1 and (made[0] / "summary.json").is_file(), made
    assert sorted(p.name for p in victim.iterdir()) == ["fmu_output.log"]
    assert (victim / "fmu_output.log").read_text() == "not the master's\n"


# -- 2. output folders held by one command; a sweep's folder checked first --------------------
def test_run_refuses_a_folder_another_command_holds(probe, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text('{"status": "completed"}\n')
    with outlock.hold(out, "sweep held by the test"):
        res = cli("run", probe_system(probe, tmp_path, stop=0.1), "--out", out)
    assert res.exit_code == 2
    assert "in use by sweep held by the test" in one_line(res.stderr)
    assert (out / "summary.json").read_text() == '{"status": "completed"}\n'


def tiny_sweep(probe: Path, tmp: Path, seeds: int = 2, stop: float = 0.1, **changes) -> Path:
    probe_system(probe, tmp, stop=stop, file="short.yaml")
    spec = {"name": "tiny", "seeds": seeds, "scenario": "short.yaml",
            "grid": {"gain": {"one": {"components.p.parameters.gain": 1.0},
                              "two": {"components.p.parameters.gain": 2.0}}}}
    spec.update(changes)
    path = tmp / "tiny.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_a_sweep_refuses_an_unwritable_out_before_its_first_run(probe, tmp_path):
    (tmp_path / "a_file").write_text("")
    res = cli("sweep", tiny_sweep(probe, tmp_path), "--out", tmp_path / "a_file" / "out")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert "--out" in one_line(res.stderr) and "cannot write" in res.stderr
    assert "runs" not in res.stdout                          # nothing started


def test_a_sweep_refuses_a_folder_another_command_holds(probe, tmp_path):
    out = tmp_path / "out"
    with outlock.hold(out, "run held by the test"):
        res = cli("sweep", tiny_sweep(probe, tmp_path), "--out", out)
    assert res.exit_code == 2
    assert "in use by run held by the test" in one_line(res.stderr)
    assert "runs" not in res.stdout


@pytest.mark.slow
def test_a_killed_sweep_keeps_its_finished_runs_and_no_other_sweeps_files(probe, tmp_path):
    """Each run's line is in runs.jsonl as it ends; the files of the sweep before (3 seeds,
    a figure) are gone at the start, so what is there is this sweep's."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text(json.dumps({"sweep": "old", "seeds": 3,
                                                "files": ["old_fig.png"]}))
    for name in ("runs.csv", "table.csv", "tables.md", "old_fig.png", "runs.jsonl"):
        (out / name).write_text("the sweep before\n")
    path = tiny_sweep(probe, tmp_path, seeds=200, stop=0.5)
    proc = subprocess.Popen([sys.executable, "-m", "master", "sweep", str(path), "--out",
                             str(out), "--workers", "1"], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines = out / "runs.jsonl"
    end = time.monotonic() + 120
    while time.monotonic() < end and proc.poll() is None:
        if lines.is_file() and lines.read_text().count("\n") >= 5:
            break
        time.sleep(0.05)
    proc.kill()
    proc.communicate(timeout=60)
    done = [json.loads(ln) for ln in lines.read_text().splitlines()]
    assert len(done) >= 5 and all(r["completed"] for r in done), done[:2]
    assert {r["gain"] for r in done} <= {"one", "two"}
    sweep_json = strict(out / "sweep.json")
    assert sweep_json["status"] == "running" and sweep_json["seeds"] == 200
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == \
        ["runs.jsonl", "sweep.json"]


def test_a_finished_sweep_writes_each_run_once_and_strict_json(probe, tmp_path):
    from master.study import sweep

    out = tmp_path / "out"
    res = cli("sweep", tiny_sweep(probe, tmp_path), "--out", out, "--workers", "1")
    assert res.exit_code == 0, (res.stdout, res.stderr)
    info = strict(out / "sweep.json")
    assert info["status"] == "completed" and info["runs"] == 4 and info["seeds"] == 2
    done = [json.loads(ln) for ln in (out / "runs.jsonl").read_text().splitlines()]
    rows = sweep.read_csv(out / "runs.csv")
    assert sorted((r["gain"], r["seed"]) for r in done) == \
        sorted((r["gain"], r["seed"]) for r in rows) == \
        [("one", 0), ("one", 1), ("two", 0), ("two", 1)]


# -- 4. sweep arguments: workers, seeds, the number of runs; progress over a large grid -------
@pytest.mark.parametrize("kwargs, needle", [
    ({"workers": -1}, "workers"), ({"workers": 0}, "workers"), ({"workers": True}, "workers"),
    ({"workers": 1.5}, "workers"), ({"seeds": 0}, "seeds"), ({"seeds": True}, "seeds"),
    ({"seeds": 100_000_000}, "seeds"), ({"seeds": "3"}, "seeds"),
])
def test_api_sweep_arguments_are_checked_before_anything_runs(probe, tmp_path, kwargs,
                                                               needle):
    from master import api

    t0 = time.perf_counter()
    with pytest.raises(api.InputError) as caught:
        api.sweep(tiny_sweep(probe, tmp_path), **kwargs)
    assert needle in str(caught.value) and len(caught.value.problems) == 1
    assert time.perf_counter() - t0 < 5


@pytest.mark.parametrize("changes, needle", [
    ({"seeds": 100_000_000}, "seeds"),
    ({"seeds": True}, "seeds"),
    ({"grid": {f"a{i}": [str(v) for v in range(20)] for i in range(4)}},
     "160000 cells x 2 seeds = 320000 runs"),
])
def test_a_sweep_too_large_is_refused_at_once(probe, tmp_path, changes, needle):
    path = tiny_sweep(probe, tmp_path, **changes)
    t0 = time.perf_counter()
    res = cli("sweep", path, "--out", tmp_path / "out")
    assert res.exit_code == 2, (res.stdout, res.stderr)
    line = one_line(res.stderr)
    assert str(path) in line and needle in line, line
    assert time.perf_counter() - t0 < 5 and not (tmp_path / "out").exists()


def test_a_large_grid_is_checked_with_progress(probe, tmp_path):
    from master.study import sweep

    path = tiny_sweep(probe, tmp_path, seeds=1,
                      grid={"a": [str(v) for v in range(30)], "b": ["x", "y"]})
    heard = []
    sw = sweep.load(path, progress=lambda done, total: heard.append((done, total)))
    assert len(sw.runs) == 60 and heard[-1] == (60, 60) and len(heard) >= 2


def test_the_cli_shows_progress_while_it_checks_a_large_grid(probe, tmp_path):
    path = tiny_sweep(probe, tmp_path, seeds=1, grid={"a": [str(v) for v in range(600)]},
                      max_runs=600)
    (tmp_path / "a_file").write_text("")
    res = cli("sweep", path, "--out", tmp_path / "a_file" / "x")   # stops at the folder
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert "checking 600 cells" in res.stderr, res.stderr


# -- 5. templates: one line naming the file and the key -----------------------------------
@pytest.mark.parametrize("template, needle", [
    ("short{", "scenario"), ("short}.yaml", "scenario"), ("{gain!r}.yaml", "scenario"),
    ("{gain:999999999}.yaml", "scenario"), ("{gain.real}.yaml", "scenario"),
    ("{gain[0]}.yaml", "scenario"), ("{}.yaml", "scenario"),
])
def test_a_bad_template_is_one_line(probe, tmp_path, template, needle):
    path = tiny_sweep(probe, tmp_path, scenario=template)
    res = cli("sweep", path, "--out", tmp_path / "out")
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    line = one_line(res.stderr)
    assert str(path) in line and f"{needle}:" in line, line
    assert not (tmp_path / "out").exists()


def test_an_ssp_system_name_never_writes_outside_results(probe, tmp_path):
    """``import`` without --out: the package's system name is reduced to one safe name."""
    import zipfile

    ssd = ('<?xml version="1.0"?><ssd:SystemStructureDescription version="1.0" '
           'name="../../escape" '
           'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
           'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon">'
           '<ssd:System name="../../escape"><ssd:Elements><ssd:Component name="c" '
           'source="resources/c.fmu"/></ssd:Elements></ssd:System>'
           '<ssd:DefaultExperiment startTime="0" stopTime="0.1"/>'
           '</ssd:SystemStructureDescription>')
    package = tmp_path / "s.ssp"
    with zipfile.ZipFile(package, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.writestr("resources/c.fmu", probe.read_bytes())
    work = tmp_path / "work"
    (work / "results").mkdir(parents=True)
    res = cli("import", package, "--step", "0.01", cwd=work)
    assert res.exit_code == 0, (res.stdout, res.stderr)
    assert [p.name for p in (work / "results").iterdir()] == ["escape-ssp"]
    assert not (tmp_path / "escape").exists()
