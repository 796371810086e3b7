"""The run figure (``run --plot``, ``plot``): the error's norm and its X, Y, Z components,
the metrics window shaded, legends clear of the data, µm, the actuator forces on request,
PNG at 200 dpi by default, PDF and SVG on request; the user's mistakes in one line."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from master.cli import main
from master.cosim.results import read_csv
from master.study import plot

from conftest import SCENARIOS, run_cli

UM = "\u00b5m"


def cli(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=True)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The square cut to 0.8 s (its 0.5 s settle and the first 0.3 s of its path), run
    once with ``run --plot --forces --format svg``: (the CliRunner's result, the folder)."""
    tmp = tmp_path_factory.mktemp("run_figure")
    scenario = tmp / "short.yaml"
    scenario.write_text(f"base: {SCENARIOS / 'square.yaml'}\nstop_time: 0.8\n")
    folder = tmp / "results"
    res = cli("run", scenario, "--out", folder, "--mode", "in-process", "--plot", "--forces",
              "--format", "svg")
    return res, folder


@pytest.fixture(scope="module")
def figure(short_run):
    import matplotlib.pyplot as plt

    fig = plot.run_figure(short_run[1])
    yield fig
    plt.close(fig)


def _columns(folder, *names):
    header, data = read_csv(folder / "results.csv")
    return data[:, 0], np.column_stack([data[:, 1 + header.index(n)] for n in names])


def _axes_by_ylabel(fig, text):
    found = [ax for ax in fig.axes if text in ax.get_ylabel()]
    assert len(found) == 1, [ax.get_ylabel() for ax in fig.axes]
    return found[0]


def test_run_plot_writes_the_svg_asked_for(short_run):
    res, folder = short_run
    assert res.exit_code == 0, (res.output, res.exception)
    svg = folder / "path_error.svg"
    assert f"figure: {svg}" in res.output
    text = svg.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    assert text.count("<path") > 100                   # lines and text as vector paths
    assert "<image" not in text                        # nothing of it rasterised
    assert not (folder / "path_error.png").exists()    # the format asked for, only


def test_the_default_png_is_200_dpi(short_run, tmp_path):
    from PIL import Image

    out = tmp_path / "fig.png"
    res = cli("plot", short_run[1], "--out", out)
    assert res.exit_code == 0 and f"figure: {out}" in res.output, res.output
    with Image.open(out) as im:
        dpi, size = im.info["dpi"], im.size
    assert dpi[0] == pytest.approx(200, abs=0.5), dpi
    assert size[0] >= 10 * 200 and size[1] >= 6 * 200, size   # a 10.5 x 6.1 in figure


@pytest.mark.slow
def test_a_pdf_by_suffix_or_by_format(short_run, tmp_path):
    out = tmp_path / "fig.pdf"
    assert cli("plot", short_run[1], "-o", out).exit_code == 0
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    assert b"/Type3" not in data and b"/CIDFontType2" in data   # TrueType text, as journals ask
    res = cli("plot", short_run[1], "--format", "pdf")
    assert res.exit_code == 0, res.output
    assert (short_run[1] / "path_error.pdf").read_bytes().startswith(b"%PDF")


def test_the_figure_has_the_norm_and_each_axis_in_micrometres(short_run, figure):
    folder = short_run[1]
    t, act = _columns(folder, "plant.x", "plant.y", "plant.z")
    _, ref = _columns(folder, "trajectory.x", "trajectory.y", "trajectory.z")
    e = (act - ref) * 1e6
    norm_ax = _axes_by_ylabel(figure, "|X - X_ref|")
    axis_ax = _axes_by_ylabel(figure, "per axis")
    for ax in (norm_ax, axis_ax):
        assert f"[{UM}]" in ax.get_ylabel() and "um]" not in ax.get_ylabel()
    assert axis_ax.get_xlabel() == "time [s]"
    lines = {ln.get_label().split(":")[0]: ln for ln in axis_ax.get_lines()
             if not ln.get_label().startswith("_")}
    assert sorted(lines) == ["X", "Y", "Z"], list(lines)
    for k, name in enumerate("XYZ"):
        assert np.allclose(lines[name].get_ydata(), e[:, k])
        assert np.allclose(lines[name].get_xdata(), t)
        assert UM in lines[name].get_label()
    norm = [ln for ln in norm_ax.get_lines() if ln.get_label() == "|X - X_ref|"]
    assert len(norm) == 1 and np.allclose(norm[0].get_ydata(), np.linalg.norm(e, axis=1))
    summary = json.loads((folder / "summary.json").read_text())
    labels = [text.get_text() for text in norm_ax.get_legend().get_texts()]
    assert f"mean {summary['static_error_um']:.1f} {UM}\nstd " \
           f"{summary['dynamic_error_um']:.1f} {UM}" in labels, labels


def test_the_time_before_the_metrics_window_is_shaded(short_run, figure):
    lo = json.loads((short_run[1] / "summary.json").read_text())["metrics_window_s"][0]
    assert lo == 0.5
    for ax in (_axes_by_ylabel(figure, "|X - X_ref|"), _axes_by_ylabel(figure, "per axis")):
        # an axvspan: its x in data units, its y the axes' height
        spans = [p.get_patch_transform().transform(p.get_path().vertices)[:, 0]
                 for p in ax.patches]
        assert any(np.isclose(xs.min(), 0.0) and np.isclose(xs.max(), lo) for xs in spans), spans


def test_the_legends_are_clear_of_every_panel(figure):
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    legends = [ax.get_legend() for ax in figure.axes if ax.get_legend() is not None]
    assert len(legends) == 3              # the path's, the norm's, the axes'
    panels = [ax.get_window_extent(renderer) for ax in figure.axes]
    whole = figure.bbox
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for panel in panels:
            w = min(box.x1, panel.x1) - max(box.x0, panel.x0)
            h = min(box.y1, panel.y1) - max(box.y0, panel.y0)
            assert w <= 0.5 or h <= 0.5, (legend.get_texts()[0].get_text(), box, panel)
        # and whole inside the figure (not cut off at its edge)
        assert box.x0 >= whole.x0 - 0.5 and box.x1 <= whole.x1 + 0.5
        assert box.y0 >= whole.y0 - 0.5 and box.y1 <= whole.y1 + 0.5


def test_forces_on_request_add_their_panel(short_run, figure):
    import matplotlib.pyplot as plt

    with_forces = plot.run_figure(short_run[1], forces=True)
    try:
        assert len(with_forces.axes) == len(figure.axes) + 1
        assert not [ax for ax in figure.axes if "force" in ax.get_ylabel()]
        ax = _axes_by_ylabel(with_forces, "actuator force [N]")
        _, f = _columns(short_run[1], "controller.f1", "controller.f2", "controller.f3")
        lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
        assert len(lines) == 3
        for k, ln in enumerate(lines):
            assert ln.get_label().startswith(f"controller.f{k + 1}")
            assert np.allclose(ln.get_ydata(), f[:, k])
        assert ax.get_xlabel() == "time [s]"
    finally:
        plt.close(with_forces)


def test_forces_of_a_run_without_them_is_one_line(short_run, tmp_path):
    """A results folder without the forces' columns: one line naming the file and what it
    lacks, exit 2, no traceback, no figure (a real process, as a user runs it)."""
    folder = tmp_path / "no_forces"
    folder.mkdir()
    with open(short_run[1] / "results.csv") as f:
        rows = list(csv.reader(f))
    keep = [i for i, name in enumerate(rows[0]) if not name.startswith("controller.")]
    with open(folder / "results.csv", "w", newline="") as f:
        csv.writer(f).writerows([[r[i] for i in keep] for r in rows])
    proc = run_cli("plot", str(folder), "--forces", timeout=120)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert str(folder / "results.csv") in lines[0] and "no actuator forces" in lines[0]
    assert "controller.f1" in lines[0] and "--forces" in lines[0]
    assert not list(folder.glob("path_error.*"))
    assert run_cli("plot", str(folder), timeout=120).returncode == 0   # without: drawn


@pytest.mark.parametrize("args, needle", [
    (["-o", "fig.jpg"], "fig.jpg: expected a file name ending in .png, .pdf, .svg"),
    (["-o", "fig.png", "--format", "svg"], "fig.png and --format svg disagree"),
])
def test_a_wrong_figure_file_is_one_line(short_run, tmp_path, args, needle):
    args = [str(tmp_path / a) if a.startswith("fig.") else a for a in args]
    res = cli("plot", short_run[1], *args)
    assert res.exit_code == 2 and needle in res.stderr, (res.exit_code, res.stderr)
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr
    assert not list(tmp_path.iterdir())


def test_the_z_error_figure_writes_micrometres(short_run, tmp_path, monkeypatch):
    import matplotlib.figure

    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, *a, **k: drawn.append(self))
    header, data = read_csv(short_run[1] / "results.csv")
    plot.compare_z_error([("short", header, data)], tmp_path / "z.png", "z")
    (ax,) = drawn[0].axes
    assert ax.get_ylabel() == f"Z - Z_ref [{UM}]"
    assert ax.get_legend().get_texts()[0].get_text().endswith(f" {UM})")
