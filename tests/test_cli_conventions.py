"""The command line behaves as command lines do: results on standard output, information
and progress on standard error, -q and -v before or after the command's name, progress
bars (with the time left) on a terminal only and only for work that takes a while, Dask
without its dashboard or port warnings unless asked for."""
from __future__ import annotations

import io
import json
import socket

import pytest
from rich.console import Console

from master import console

from conftest import SCENARIOS, run_cli, sensor_sweep

SQUARE = SCENARIOS / "square.yaml"


@pytest.fixture(scope="module")
def fresh_build(tmp_path_factory):
    """A run that builds its (pythonfmu) FMUs into an empty folder: what it prints."""
    root = tmp_path_factory.mktemp("fresh")
    proc = run_cli("run", str(SQUARE), "--flavour", "pythonfmu", "--fmu-dir",
                   str(root / "fmus"), "--out", str(root / "out"))
    assert proc.returncode == 0, proc.stderr
    return proc


def test_results_on_stdout_information_on_stderr(fresh_build):
    out, err = fresh_build.stdout, fresh_build.stderr
    assert "building 4 FMU(s)" in err and "built " in err
    assert "building" not in out and "built " not in out
    assert "static (mean error)" in out and "results: " in out
    assert "static" not in err


@pytest.mark.parametrize("where", ["before", "after"])
def test_quiet_prints_the_results_only(tmp_path, where):
    flags = ["-q", "run"] if where == "before" else ["run", "--quiet"]
    proc = run_cli(*flags, str(SQUARE), "--flavour", "pythonfmu", "--fmu-dir",
                   str(tmp_path / "fmus"), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""                         # the builds said nothing
    assert "static (mean error)" in proc.stdout


def test_quiet_keeps_the_errors(tmp_path):
    proc = run_cli("run", "-q", "sqare", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.startswith("error: sqare:")


def test_verbose_adds_details_on_stderr(tmp_path):
    proc = run_cli("run", "-v", str(SQUARE), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert f"scenario file: {SQUARE}" in proc.stderr
    assert "tick loop: " in proc.stderr and "tick loop" not in proc.stdout


def _terminal(monkeypatch) -> io.StringIO:
    buf = io.StringIO()
    monkeypatch.setattr(console, "err", Console(file=buf, force_terminal=True, width=120))
    return buf


def test_a_progress_bar_shows_the_time_left_on_a_terminal_only(monkeypatch):
    buf = _terminal(monkeypatch)
    with console.progress() as bar:
        task = bar.add_task("runs", total=4)
        for _ in range(4):
            bar.advance(task)
    drawn = buf.getvalue()
    assert "runs" in drawn and "4/4" in drawn and "left" in drawn
    monkeypatch.setattr(console, "err", Console(file=io.StringIO(), force_terminal=False))
    assert console.progress().disable                # a pipe: no bar
    _terminal(monkeypatch)
    monkeypatch.setattr(console, "_level", [console.QUIET])
    assert console.progress().disable                # --quiet: no bar


def test_a_run_shows_its_progress_only_once_it_takes_a_while(monkeypatch):
    buf = _terminal(monkeypatch)
    with console.ticking("quick", 1000, every=10, after_s=60.0) as moved:
        for k in range(0, 1001, 10):
            moved(k)
    assert buf.getvalue() == ""                      # done before a bar was worth it
    with console.ticking("long", 1000, every=10, after_s=0.0) as moved:
        for k in range(0, 1001, 7):                  # chunks that are not multiples
            moved(k)
    assert "long" in buf.getvalue() and "left" in buf.getvalue()


@pytest.mark.slow
def test_a_sweep_has_no_dask_port_warning_and_a_dashboard_on_request(tmp_path):
    sweep = sensor_sweep(tmp_path, {"fine": 10.0e-6})
    holder = socket.socket()
    try:
        holder.bind(("", 8787))         # Dask's default dashboard port, taken
        holder.listen()
    except OSError:
        holder.close()
        holder = None                   # taken already: the same case
    try:
        proc = run_cli("sweep", str(sweep), "--workers", "1", "--out", str(tmp_path / "a"))
        asked = run_cli("sweep", str(sweep), "--workers", "1", "--dashboard", "--out",
                        str(tmp_path / "b"))
    finally:
        if holder is not None:
            holder.close()
    assert proc.returncode == 0, proc.stderr
    assert "already in use" not in proc.stderr + proc.stdout
    assert "dashboard" not in proc.stderr + proc.stdout
    assert asked.returncode == 0, asked.stderr
    assert "already in use" not in asked.stderr + asked.stdout
    line = next(x for x in asked.stderr.splitlines() if x.startswith("Dask's dashboard: "))
    assert line.startswith("Dask's dashboard: http://127.0.0.1:") and "8787" not in line


@pytest.mark.slow
def test_analyze_tells_its_stages_in_order(tmp_path):
    from master.study import analyze

    heard = []
    analyze.analyse_scenario(SCENARIOS / "square_single_axis.yaml", tmp_path, True,
                             "in-process", stage=heard.append)
    assert heard == list(analyze.STAGES)


def test_a_scenario_is_found_by_its_shipped_name(tmp_path):
    proc = run_cli("run", "square_joint_ctc", "--mode", "in-process", "--out",
                   str(tmp_path / "o"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "o" / "summary.json").is_file()
    bad = run_cli("run", "sqare", cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert bad.stderr.count("\n") == 1
    assert "no such scenario file here, nor a shipped scenario" in bad.stderr
    assert "(did you mean 'square'?)" in bad.stderr
    # a file of that name here is what is run, not the shipped one
    (tmp_path / "square.yaml").write_text("name: mine\nstop_time: 0.1\ncomponents:\n"
                                          "  plant: {fmu: plant}\n")
    mine = run_cli("run", "square.yaml", "--mode", "in-process", "--out",
                   str(tmp_path / "m"), cwd=tmp_path)
    assert mine.returncode == 0, mine.stderr
    assert json.loads((tmp_path / "m" / "summary.json").read_text())["scenario"] == "mine"


def test_the_api_finds_shipped_scenarios_by_name_too(tmp_path, monkeypatch):
    from master import api

    monkeypatch.chdir(tmp_path)                      # an empty folder
    assert api.load("square").path == SCENARIOS / "square.yaml"
    assert api.read("square_joint_ctc.yaml")["components"]["controller"]["fmu"] == "joint_ctc"
    with pytest.raises(api.ScenarioError, match="sqare"):
        api.load("sqare")


@pytest.mark.slow
def test_analyze_studies_tell_each_point_of_a_known_total(tmp_path):
    """The studies' progress bar has a total (so a time left): study_points, one call of
    ``progress`` per point."""
    from master.study import analyze

    calls = []
    res = analyze.studies(SQUARE, tmp_path, 1, "in-process", progress=lambda: calls.append(1))
    assert len(calls) == analyze.study_points(SQUARE) == 7 + 6 + 9
    assert {len(rows) for rows in res.tables.values()} == {7, 6, 9}
