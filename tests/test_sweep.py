"""Sweeps on Dask: the paper's findings as tests on our sweep's numbers, determinism, and
bad sweep files."""
from __future__ import annotations

import json

import pytest
import yaml

from master.study import findings
from master.study import sweep
from master.cosim.errors import ScenarioError

from conftest import SCENARIOS, run_cli, sensor_sweep

GRID = {
    "trajectory": ["square"],
    "controller": ["single_axis", "joint_ctc", "cartesian_ctc", "vision_ctc"],
    "sensor": {
        "coarse": {"components.encoders.parameters.resolution": 10.0e-6,
                   "components.camera.parameters.sigma": 100.0e-6},
        "fine": {"components.encoders.parameters.resolution": 1.0e-6,
                 "components.camera.parameters.sigma": 10.0e-6},
    },
    "identification": {
        "classical": {"components.controller.identification.level": "classical"},
        "accurate": {"components.controller.identification.level": "accurate"},
    },
}


LAWS = {"paper": {"components.controller.parameters.law": "paper"},
        "improved": {"components.controller.parameters.law": "improved"}}


def sweep_file(tmp_path, **changes) -> str:
    spec = {"name": "small", "seeds": 2,
            "scenario": str(SCENARIOS / "{trajectory}_{controller}.yaml"), "grid": GRID}
    spec.update(changes)
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(spec))
    return str(path)


# Where a finding of the paper does not hold in our model, its test is a strict xfail whose
# reason is the cause we measured (a finding that starts to hold fails the xfail).
CARTESIAN_CAUSE = (
    "Cartesian and joint CTC see the encoders through the same geometric model (FKM in one, "
    "IKM in the other) with the same gains: both integrals drive FKM(q) to X_ref, the same "
    "joint position, so the identification's bias is the same by construction; paired, "
    "Cartesian's static error is lower by +0.3 ± 0.4 % (classical: a tie over these 10 seeds; "
    "it holds over the full sweep's 20) and +1.5 ± 0.2 % (accurate), not the paper's 4 to "
    "38 %")
JOINT_CAUSE = (
    "with the paper's law joint CTC's static error is above single-axis's on the square "
    "(paired +2.2 ± 1.5 um classical, +4.0 ± 0.3 um accurate, 1 and 0 of 10 draws below): its "
    "model-based acceleration feed-forward compares the half-sample-old backward-difference "
    "velocity with the current reference, a tracking error single-axis's PID without "
    "feed-forward does not have")
VISION_BEST_CAUSE = (
    "with accurate identification the encoder schemes' forward-kinematics bias is small, and "
    "vision with the 10 um camera is above single-axis (paired +2.4 ± 0.8 um, 0 of 10 draws "
    "below): both are mostly tracking error under the paper's law")
GAIN_CAUSE = (
    "under the paper's law our vision and joint CTC share the tracking error of the "
    "backward-difference velocity, so with accurate identification vision's paired gain over "
    "joint CTC is +2.4 ± 0.9 % static and -1.6 ± 1.6 % dynamic, not the paper's 40 % and 60 %")


#: seeds per cell of the findings' sweep: its 95 % half-widths are about a third of those of
#: 2 seeds, enough to tell the effects the findings compare
SEEDS = 10


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory, fmu_dir):
    """The paper's grid on the square with the paper's law, 10 seeds per cell, FMUs on 2
    local Dask workers."""
    tmp = tmp_path_factory.mktemp("sweep")
    fig = [{"name": "fig6", "kind": "paths", "title": "square",
            "cells": {"trajectory": "square", "sensor": "fine", "identification": "classical"}}]
    path = sweep_file(tmp, figures=fig, seeds=SEEDS,
                      set={"components.controller.parameters.law": "paper"})
    out = tmp / "out"
    proc = run_cli("sweep", path, "--out", str(out), "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_sweep_writes_the_table(small_sweep):
    out, proc = small_sweep
    rows = sweep.read_csv(out / "table.csv")
    assert len(rows) == 16
    assert list(rows[0])[:6] == ["trajectory", "controller", "sensor_accuracy_um",
                                 "identification", "static_um", "static_um_ci95"]
    for col in ("dynamic_um", "bias_um", "tracking_mean_um", "tracking_std_um",
                "start_overshoot_um"):
        assert col in rows[0] and f"{col}_ci95" in rows[0]
    assert {r["sensor_accuracy_um"] for r in rows if r["controller"] == "vision_ctc"} == {100, 10}
    assert {r["sensor_accuracy_um"] for r in rows if r["controller"] != "vision_ctc"} == {10, 1}
    assert all(r["n_seeds"] == SEEDS and r["n_failed"] == 0 for r in rows)
    assert all(r["static_um"] > 0 and r["static_um_ci95"] >= 0 for r in rows)
    # the error splits into bias and tracking: |mean e| <= mean |e| <= bias + mean |e - bias|
    assert all(r["bias_um"] <= r["static_um"] + 1e-9 and
               r["static_um"] <= r["bias_um"] + r["tracking_mean_um"] + 1e-9 for r in rows)
    md = (out / "tables.md").read_text()
    assert "Table I" in md and "| 84 |" in md          # the paper's value beside ours
    assert "settle time" in md and "f_coulomb" in md   # the assumptions, with their values
    assert (out / "fig6.png").stat().st_size > 10_000
    assert len(sweep.read_csv(out / "runs.csv")) == 16 * SEEDS
    assert json.loads((out / "sweep.json").read_text())["runs"] == 16 * SEEDS


@pytest.fixture(scope="module")
def verdicts(small_sweep):
    """The findings on the small sweep's runs, paired over its seeds: (name, scope) ->
    Finding."""
    runs = sweep.read_csv(small_sweep[0] / "runs.csv")
    return {(f.name, f.scope): f for f in findings.evaluate(runs)}


#: each finding's verdict on the small sweep (the square, 10 seeds, the default reading of
#: the identification), as measured; where it is not "holds", why
MEASURED = {
    ("close", "square"): ("holds", ""),
    ("joint_vs_single_axis", "square"): ("fails", JOINT_CAUSE),
    ("cartesian_improves", "square"): ("tie", CARTESIAN_CAUSE),
    ("vision_best", "classical"): ("holds", ""),
    ("vision_best", "accurate"): ("fails", VISION_BEST_CAUSE),
    ("vision_gain_static", "square"): ("fails", GAIN_CAUSE),
    ("vision_gain_dynamic", "square"): ("fails", GAIN_CAUSE),
    ("single_axis_identification", "square"): ("holds", ""),
    ("joint_ctc_identification", "square"): ("holds", ""),
    ("cartesian_ctc_identification", "square"): ("holds", ""),
    ("vision_sensor", "square"): ("holds", ""),
    ("single_axis_overshoot", "classical"): ("holds", ""),
}


def test_every_finding_is_judged(verdicts):
    """The small sweep's grid gives every finding of the square a verdict, and no other."""
    assert set(verdicts) == set(MEASURED)
    assert all(f.verdict in findings.VERDICTS for f in verdicts.values())


@pytest.mark.parametrize("key", list(MEASURED), ids=lambda k: f"{k[0]}[{k[1]}]")
def test_finding_verdict_as_measured(verdicts, key):
    """Each finding's verdict (holds, tie or fails on the paired differences' 95 %
    intervals) is the one measured; its detail gives each cell's interval and draws."""
    f = verdicts[key]
    assert f.verdict == MEASURED[key][0], f.detail
    assert "draws)" in f.detail and " ± " in f.detail


@pytest.mark.parametrize("key", [k for k, (v, _) in MEASURED.items() if v != "holds"],
                         ids=lambda k: f"{k[0]}[{k[1]}]")
def test_finding_that_does_not_hold(verdicts, key, request):
    """A finding of the paper that does not hold in our model: a strict xfail whose reason
    is the cause measured (one that starts to hold fails it)."""
    request.applymarker(pytest.mark.xfail(strict=True, reason=MEASURED[key][1]))
    assert verdicts[key].holds, verdicts[key].detail


def test_paired_verdicts():
    """holds / tie / fails from the 95 % interval of a paired difference: below zero,
    above zero and within bounds, with the single draws that agree counted."""
    import numpy as np

    d = np.array([-3.0, -2.0, -4.0, -3.5])
    assert findings.below(d).verdict == "holds" and findings.above(d).verdict == "fails"
    assert findings.below(d).agree == 4
    tie = np.array([-1.0, 1.5, -0.5, 0.2])
    assert findings.below(tie).verdict == findings.above(tie).verdict == "tie"
    assert findings.below(tie).agree == 2
    assert findings.within(np.array([0.1, 0.12, 0.11]), -0.25, 0.25).verdict == "holds"
    assert findings.within(np.array([0.5, 0.52, 0.51]), -0.25, 0.25).verdict == "fails"
    assert findings.within(np.array([0.1, 0.3, 0.2]), -0.25, 0.25).verdict == "tie"
    assert findings.within(np.array([-0.01, 0.0, 0.01]), 0.0, 0.6, open_lo=True).verdict \
        == "tie"
    # one seed (a sensitivity study's default): the single draw decides, as the paper's run
    assert findings.below(np.array([-1.0])).verdict == "holds"
    assert findings.below(np.array([1.0])).verdict == "fails"
    assert findings.combined(["holds", "tie"]) == "tie"
    assert findings.combined(["holds", "fails", "tie"]) == "fails"
    assert findings.combined(["holds"]) == "holds"


@pytest.mark.slow
def test_rerun_gives_identical_numbers(tmp_path, fmu_dir):
    grid = {"trajectory": ["square"], "controller": ["vision_ctc", "joint_ctc"],
            "identification": GRID["identification"], "law": LAWS}
    path = sweep_file(tmp_path, grid=grid, seeds=1)
    outs = []
    for workers, name in ((1, "a"), (2, "b")):
        out = tmp_path / name
        proc = run_cli("sweep", path, "--out", str(out), "--workers", str(workers))
        assert proc.returncode == 0, proc.stderr
        outs.append([{k: v for k, v in r.items() if k != "run_wall_s" and k != "wall_time_s"
                      and k != "real_time_factor" and k != "setup_time_s"}
                     for r in sweep.read_csv(out / "runs.csv")])
    assert outs[0] == outs[1]
    # the two variants side by side, each beside the paper's value
    rows = sweep.read_csv(tmp_path / "a" / "table.csv")
    assert {r["law"] for r in rows} == {"paper", "improved"}
    md = (tmp_path / "a" / "tables.md").read_text()
    for label in ("static: the paper", "static: ours, paper law", "static: ours, improved law",
                  "bias: ours, paper law", "tracking mean: ours, improved law"):
        assert label in md, label
    assert "| 81 |" in md                     # Table I, vision CTC, 10 um camera, accurate
    assert "Where we differ from the paper, and why" in md


@pytest.mark.slow
def test_failed_run_is_recorded_and_the_rest_completes(tmp_path, fmu_dir):
    """A cell whose plant is pushed out of the workspace fails; the table marks it, the
    other cells complete, the exit code is 1."""
    grid = {"trajectory": ["square"], "controller": ["vision_ctc"],
            "push": {"none": {}, "out": {"components.plant.parameters.gx": 400.0}}}
    path = sweep_file(tmp_path, grid=grid, seeds=1)
    out = tmp_path / "out"
    proc = run_cli("sweep", path, "--out", str(out), "--workers", "1", "--mode", "in-process")
    assert proc.returncode == 1
    assert "failed" in proc.stderr and "Traceback" not in proc.stderr
    rows = {r["push"]: r for r in sweep.read_csv(out / "table.csv")}
    assert rows["none"]["n_failed"] == 0 and rows["none"]["static_um"] > 0
    assert rows["out"]["n_failed"] == 1 and rows["out"]["static_um"] is None
    assert "outside the workspace" in rows["out"]["failure"]


@pytest.mark.parametrize("change, needle", [
    ({"grid": {**GRID, "sensor": {"fine": {"stoptime": 1.0}}}}, "'stoptime' is not a scenario key"),
    ({"grid": {}}, "grid: expected at least one axis"),
    ({"grid": {**GRID, "controller": ["vision_ctc", "visoin_ctc"]}},
     "unknown controller 'visoin_ctc' (did you mean 'vision_ctc'?)"),
    ({"grid": {**GRID, "sensor": {"fine": {"components.camera.parameters.sigm": 1e-5}}}},
     "sigm"),
    ({"grid": {**GRID, "sensor": {"fine": {"components.kamera.parameters.sigma": 1e-5}}}},
     "no cell's scenario has a component 'kamera'"),
    ({"seeds": 0}, "seeds"),
])
def test_bad_sweep_file(tmp_path, change, needle):
    path = sweep_file(tmp_path, **change)
    out = tmp_path / "out"
    proc = run_cli("sweep", path, "--out", str(out))
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert needle in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
    assert "runs" not in proc.stdout     # nothing started


@pytest.mark.slow
def test_sweep_on_an_existing_dask_cluster(tmp_path, fmu_dir, dask_scheduler):
    """--scheduler ADDRESS sends the runs to a Dask cluster started elsewhere; the numbers
    are those of the local cluster."""
    address = dask_scheduler
    grid = {"trajectory": ["square"], "controller": ["vision_ctc", "cartesian_ctc"]}
    path = sweep_file(tmp_path, grid=grid, seeds=1)
    remote, local = tmp_path / "remote", tmp_path / "local"
    proc = run_cli("sweep", path, "--out", str(remote), "--scheduler", address)
    assert proc.returncode == 0, proc.stderr
    assert "scheduler " + address in proc.stdout
    proc = run_cli("sweep", path, "--out", str(local), "--workers", "1")
    assert proc.returncode == 0, proc.stderr
    a, b = (sweep.read_csv(d / "table.csv") for d in (remote, local))
    assert [(r["static_um"], r["dynamic_um"]) for r in a] == \
        [(r["static_um"], r["dynamic_um"]) for r in b]


def test_the_tables_state_the_identification_the_cells_resolve():
    """tables.md's assumptions name the distribution of the cells' identification (the
    default where the scenarios leave it out, not "None") and its sizes; another
    distribution is named with what its size means."""
    from master.study import tables

    sw = sweep.load(SCENARIOS / "paper_tables.yaml", seeds=1)
    rows = {r for sc in sw.scenarios.values() for r in tables._assumption_rows(sc)
            if "identification" in r}
    assert len(rows) == 1, rows
    row = rows.pop()
    assert "None" not in row, row
    assert row.startswith("| identification errors | norm distribution (errors of random "
                          "direction whose vector has the size as its Euclidean norm"), row
    assert "size 100 um / 10% (classical), 10 um / 1% (accurate)" in row, row
    uniform = tables._identification_row({"level": "classical", "distribution": "uniform"})
    assert "uniform distribution (an error per parameter uniform within plus or minus the " \
        "size)" in uniform


@pytest.mark.slow
def test_readings_get_their_own_tables_closeness_and_verdicts(tmp_path, fmu_dir):
    """A sweep with a ``reading`` axis (what the identification's size means) writes, per
    reading, the paper's tables beside ours, the geometric means over the distinct cells
    (the encoder scheme's two resolution columns, which the paper prints once, count
    once) and the findings; and a line per reading with the criterion's score."""
    grid = {**{k: GRID[k] for k in ("trajectory", "sensor", "identification")},
            "controller": ["single_axis", "vision_ctc"],
            "reading": {"norm": {"components.controller.identification.distribution": "norm"},
                        "std": {"components.controller.identification.distribution":
                                "normal"}}}
    path = sweep_file(tmp_path, grid=grid, seeds=3,
                      set={"components.controller.parameters.law": "paper"})
    proc = run_cli("sweep", path, "--out", str(tmp_path / "out"), "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "out" / "tables.md").read_text()
    assert "## The identification's size: 2 readings" in md
    assert "## Reading norm: norm (" in md and "the scenarios' default" in md
    assert "## Reading std: normal (a Gaussian error per parameter" in md
    assert md.count("### Table I: 50 mm square") == 2
    assert md.count("The paper's findings in our numbers") == 2
    assert "criterion's choice" in md and "rms of log(ours / paper)" in md
    # single-axis: 2 distinct cells (classical, accurate), vision: 4
    assert md.count("(6 cells)") == 2, md
    assert md.index("## Reading norm") < md.index("## Reading std")   # the default first
    assert "reading norm (norm): ours / paper square" in proc.stdout
    assert "reading std (normal): ours / paper square" in proc.stdout


@pytest.mark.parametrize("option", [["--workers", "2"], ["--dashboard"]])
def test_a_local_cluster_s_option_with_a_scheduler_is_refused(tmp_path, option):
    """--workers and --dashboard are the local cluster's: with --scheduler one would be
    ignored, so the pair is refused in one line before anything is written."""
    path = sensor_sweep(tmp_path, {"fine": 10.0e-6})
    proc = run_cli("sweep", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                   "tcp://127.0.0.1:1", *option)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith(f"error: {option[0]}: a local cluster's "), proc.stderr
    assert "with --scheduler the scheduler's workers run the runs" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_a_sweep_file_anywhere_names_a_shipped_scenario_and_one_beside_wins(tmp_path):
    """``scenario: square.yaml`` in a sweep file outside the checkout is the shipped square,
    as on the command line; a file of that name beside the sweep file wins."""
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nseeds: 1\nscenario: square.yaml\nmode: in-process\ngrid:\n"
                    "  sensor:\n    fine: {components.camera.parameters.sigma: 1.0e-05}\n")
    sw = sweep.load(path)
    assert [r.path for r in sw.runs] == [str(SCENARIOS / "square.yaml")]
    (tmp_path / "square.yaml").write_text((SCENARIOS / "square.yaml").read_text()
                                          .replace("name: square", "name: mine_square"))
    sw = sweep.load(path)
    assert [r.path for r in sw.runs] == [str(tmp_path / "square.yaml")]
    path.write_text(path.read_text().replace("scenario: square.yaml", "scenario: nosuch.yaml"))
    with pytest.raises(ScenarioError, match="no such scenario file"):
        sweep.load(path)
