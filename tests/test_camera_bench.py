"""The camera bench (Table III, Fig. 8): the command, and the physics of what it gives
with the default camera."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import REPO, run_cli
from master.study import camera_bench
from orthoglide import trajectory as traj

BENCH = REPO / "scenarios" / "camera_bench.yaml"


@pytest.mark.slow
def test_the_command_writes_table_iii_beside_the_paper_s_and_fig_8(tmp_path):
    proc = run_cli("camera-bench", str(BENCH), "--seeds", "1", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "table3.md").read_text()
    assert "| dynamic error, paper (um) | 286 | 801 | 1946 | 4468 |" in md
    assert (tmp_path / "fig8.png").stat().st_size > 10_000
    rows = (tmp_path / "table3.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("accel_m_s2,")
    assert "A^1.21" in proc.stdout            # the paper's growth, as the table reads


def test_with_the_default_camera_the_error_is_its_age_times_the_speed():
    """The default camera delivers each measure 2.25 ms after its mid-exposure stamp (a
    0.5 ms exposure, delivered at the next 400 Hz tick), and its measure is compared with
    the truth of the instant it is delivered: the peak error is that age times the peak
    speed, and the dynamic error grows as the speed does, A^0.5 (not the paper's A^1.2)."""
    bench = camera_bench.run(BENCH, seeds=1)
    assert 0.45 < bench.exponent < 0.65
    assert bench.paper_exponent == pytest.approx(1.21, abs=0.01)
    for accel, res in bench.runs.items():
        age = res.time - res.column("camera.t_frame")
        moving = res.time > 0.2
        assert np.allclose(age[moving], 0.00225, atol=1e-12)
        duration = traj.segment_duration(0.2, accel)
        v_peak = 1.875 * 0.2 / duration                  # a quintic's peak speed
        err = np.abs(res.column("camera.x_m") - res.column("trajectory.x"))
        assert err.max() == pytest.approx(v_peak * 0.00225, rel=0.25)
    assert all(r.lost_frames == 0 for r in bench.rows)


def test_a_bench_without_a_line_is_refused_in_one_line(tmp_path):
    text = BENCH.read_text().replace("shape: line", "shape: square")
    bad = tmp_path / "bench.yaml"
    bad.write_text(text)
    proc = run_cli("camera-bench", str(bad), "--seeds", "1", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "shape: the camera bench moves along a line" in lines[0]
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
def test_the_fit_recovers_a_camera_from_its_own_figures():
    """Figures made by the bench with a known camera (exposure 1.6 ms, calibration error
    0.8 mm, 11 px windows) as the target: the fit finds that window size and those values
    (to the tolerance the grey-level quantisation leaves), with residuals near zero."""
    from master.study import camera_fit

    accels = (1.0, 10.0)
    known = {"exposure": 1.6e-3, "calib_translation": 0.8e-3, "window_px": 11}
    raw = camera_bench.scenario.read_raw(BENCH)
    target = camera_fit._figures(raw, BENCH, known, 1, accels)
    found = camera_fit.fit(BENCH, windows=(9, 11), accels=accels, target=target)
    assert found.window_px == 11
    assert found.values["exposure"] == pytest.approx(1.6e-3, rel=0.1)
    assert found.values["calib_translation"] == pytest.approx(0.8e-3, rel=0.1)
    assert max(abs(r) for r in found.residuals) < 0.02


def test_fig_8_plots_the_error_table_iii_is_made_of(tmp_path, monkeypatch):
    """Fig. 8's error panel and Table III read one error: along the move, measure minus
    truth (its mean |value| at rest is the table's static error, its std while moving the
    dynamic one), not the 3-D error's norm."""
    import matplotlib.figure

    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: drawn.append(self))
    bench = camera_bench.run(BENCH, seeds=1)
    camera_bench.fig8(bench, tmp_path / "fig8.png")
    lines = drawn[0].axes[1].get_lines()
    assert len(lines) == len(bench.rows)
    for line, row in zip(lines, bench.rows):
        res = bench.runs[row.accel]
        err = np.asarray(line.get_ydata())
        moving = res.column("trajectory.vx") != 0.0
        rest = ~moving & (res.time > 0.02)
        assert np.mean(np.abs(err[rest])) == pytest.approx(row.static_um, rel=1e-12)
        assert np.std(err[moving]) == pytest.approx(row.dynamic_um, rel=1e-12)


def test_the_figures_carry_their_interval_over_the_seeds():
    """With two seeds or more each figure of Table III has its 95 % half-width (Student t
    over the seeds: metrics.ci95), in table3.md as mean ± half-width; one seed has none."""
    from master.study import metrics

    bench = camera_bench.run(BENCH, seeds=2, accels=(1.0, 3.0))
    row = bench.rows[0]
    assert len(row.static_seeds) == 2
    assert row.static_ci95 == pytest.approx(metrics.ci95(row.static_seeds), rel=1e-12)
    assert row.static_ci95 > 0 and row.dynamic_ci95 > 0
    assert f"{row.dynamic_um:.0f} ± {row.dynamic_ci95:.0f}" in bench.table_md()
    one = camera_bench.run(BENCH, seeds=1, accels=(1.0, 3.0)).rows[0]
    assert one.static_ci95 is None and " ± " not in camera_bench.pm(one.static_um, None)
