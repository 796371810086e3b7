"""Command line: ``python -m master run | import | export | inspect | sweep | analyze |
camera-bench | experiment | sensitivity | plot | build | bench`` (``--help`` on
each).

Commands parse their arguments, call the pipeline or the study functions, and render what
comes back. A user mistake (bad scenario, missing file) prints one line per problem on stderr and
exits 2; a component failing during a run writes the results so far, says why and exits
1. No traceback is shown for either.
"""
from __future__ import annotations

import os
import sys
from collections import Counter
from pathlib import Path

import click
from rich.table import Table
from rich.text import Text

from master import console
from master.console import err, info, out
from master.library import build as fmu_build
from master.library.shipped import SCENARIOS
from master.cosim import outlock, results
from master.cosim.errors import InputError, MasterError, ScenarioError
from master.cosim.scenario import ALGORITHMS
from master.study import MAX_SEEDS, MAX_WORKERS

#: where our FMUs are built and cached (the same option on every command that runs FMUs)
fmu_dir_option = click.option("--fmu-dir", type=click.Path(file_okay=False),
                              default=str(fmu_build.DEFAULT_OUT), show_default=True,
                              help="Where our FMUs are built and cached.")


class ScenarioFile(click.Path):
    """A scenario (or sweep, or study) file: a path, or the name of a shipped one
    (``square``, ``paper_tables.yaml``), found where no such file exists here."""

    name = "scenario"

    def __init__(self) -> None:
        super().__init__(dir_okay=False)

    def convert(self, value, param, ctx):
        from master.cosim.messages import close
        from master.library.shipped import bare_name, find_scenario, scenario_names

        path = find_scenario(super().convert(value, param, ctx))
        if not path.exists() and bare_name(path):
            names = scenario_names()
            _fail(InputError(f"{value}: no such scenario file here, nor a shipped scenario "
                             f"of that name{close(path.stem, names)}; the shipped ones: "
                             + ", ".join(names)))
        return str(path)


#: what str.splitlines() splits on besides \n: escaped in a message, which stays one line
_BREAKS = {c: repr(c)[1:-1] for c in "\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"}


def _fail(exc: MasterError) -> None:
    lines = exc.problems if isinstance(exc, InputError) else str(exc).split("\n")
    for line in lines:
        line = "".join(_BREAKS.get(c, c) for c in str(line)).replace("\n", " ")
        err.print(f"error: {line}", markup=False, soft_wrap=True)
    sys.exit(exc.exit_code)


def _um(v) -> str:
    return "-" if v is None else f"{v:.1f} um"


def _load(scenario: str, **times):
    """A checked scenario file; ``times``: the run's start_time, stop_time or step in its
    place (:func:`master.cosim.bare.with_times`)."""
    from master.cosim import scenario as sc_mod

    if not any(v is not None for v in times.values()):
        return sc_mod.load(scenario)
    from master.cosim.bare import with_times

    path = Path(scenario)
    return sc_mod.from_dict(with_times(sc_mod.read_raw(path), **times), path)


def _name_values(pairs) -> dict[str, str]:
    """``--set NAME=VALUE`` options as a dict (InputError for one without ``=``)."""
    out = {}
    for pair in pairs:
        name, eq, value = pair.partition("=")
        if not eq or not name.strip():
            raise InputError(f"--set {pair}: expected NAME=VALUE")
        out[name.strip()] = value
    return out


class _Signals:
    """While a run goes, SIGINT and SIGTERM only ask it to stop at the next tick (so that
    the rows so far and the summary are written); ``stop[0]`` is the signal's number."""

    def __init__(self) -> None:
        self.stop = [0]

    def __enter__(self) -> "_Signals":
        import signal

        def ask(signum, frame):
            self.stop[0] = signum

        self._old = {n: signal.signal(n, ask) for n in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc) -> None:
        import signal

        for n, h in self._old.items():
            signal.signal(n, h)


def _prebuild(sc, fmu_dir: Path) -> None:
    from master.cosim.pipeline import flavoured, prebuild

    prebuild(flavoured([sc]), fmu_dir, info)


def output_failed(exc: OSError) -> SystemExit:
    """A write that failed outside a command's own checks (stdout on a full disk, a device
    error): one line on stderr with the system's reason, exit status 1, no traceback."""
    # a write to an open file (stdout, a results file) does not say which file it was
    what = f"cannot write {exc.filename}" if exc.filename else "a write failed"
    try:
        print(f"error: {what}: {exc.strerror or exc}", file=sys.stderr, flush=True)
    except OSError:
        pass
    return SystemExit(1)


def end_process(exc: SystemExit) -> None:
    """End the process with a command's exit, without tearing the interpreter down.

    Once a command has returned (its files written and closed), Python's exit handlers run
    (logging, temporary folders, child processes: everything ``atexit`` holds), the Python
    and C output buffers are flushed, and the process exits with the command's code.
    Freeing every module and the native libraries' static objects one by one took 0.14 s
    (min of 10) to 0.2 s (median) of a 0.6 to 0.9 s run of the square, measured against
    Python's normal exit; the operating system frees the memory at once. A thread still
    running, or a platform other than POSIX, takes Python's normal exit (``exc`` raised).
    """
    import atexit
    import threading

    if os.name != "posix" or threading.active_count() > 1:
        raise exc
    if exc.code is None:
        code = 0
    elif isinstance(exc.code, int):
        code = exc.code
    else:                                # sys.exit("message"), as Python prints it
        print(exc.code, file=sys.stderr)
        code = 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):    # a closed pipe (| head): nothing more to write
            pass
    import ctypes

    ctypes.CDLL(None).fflush(None)       # what C code printed
    os._exit(code)


def _verbosity(ctx, param, value) -> None:
    if value:
        console.set_level(console.QUIET if param.name == "quiet" else console.VERBOSE)


#: -q/--quiet and -v/--verbose, before the command's name or after it
_VERBOSITY = (
    ("quiet", ("-q", "--quiet"), "Print results and errors only: no information on "
     "standard error (builds, fallbacks), no progress bars."),
    ("verbose", ("-v", "--verbose"), "Also print details on standard error (the "
     "scenario's file, the tick loop a run took, its setup time)."))


def _with_verbosity(command):
    for name, flags, text in _VERBOSITY:
        command.params.append(click.Option([*flags, name], is_flag=True, default=False,
                                           expose_value=False, is_eager=True,
                                           callback=_verbosity, help=text))
    return command


@_with_verbosity
@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="orthoglide-cosim", prog_name="orthoglide-cosim",
                      message="%(prog)s %(version)s")
def main() -> None:
    """Co-simulate the Orthoglide parallel robot under vision-based computed torque control.

    Results and tables go to standard output; information, progress and errors to
    standard error (-q silences all but the errors)."""


@main.command()
@click.argument("scenario", type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for results.csv and summary.json [default: results/<scenario name>].")
@click.option("--mode", type=click.Choice(["fmu", "in-process"]), default="fmu",
              show_default=True, help="Run the FMUs through FMI, or the same model code directly.")
@click.option("--algorithm", type=click.Choice(list(ALGORITHMS)), default=None,
              help="Override the scenario's stepping algorithm.")
@click.option("--flavour", type=click.Choice(["native", "native-fmi3", "pythonfmu"]),
              default=None, help="Override the scenario's FMU flavour: standalone FMI 2.0 "
              "or 3.0 FMUs, or pythonfmu's [default: the scenario's, else native].")
@fmu_dir_option
@click.option("--plot", "plot_it", is_flag=True, help="Also draw the run figure, "
              "DIR/path_error.png (as the plot command does).")
@click.option("--forces", is_flag=True, help="With --plot (implies it): add the actuator "
              "forces' panel.")
@click.option("--format", "fig_format", type=click.Choice(["png", "pdf", "svg"]), default=None,
              help="With --plot (implies it): the figure's format, DIR/path_error.FORMAT "
              "[default: png].")
@click.option("--dpi", type=click.IntRange(50, 1200), default=None,
              help="With --plot (implies it): the PNG's resolution [default: 200].")
@click.option("--start-time", type=float, default=None,
              help="s [default: the scenario's, or the FMU's default experiment, else 0].")
@click.option("--stop-time", type=float, default=None,
              help="s [default: the scenario's, or the FMU's default experiment, else "
              "start + 1 s].")
@click.option("--step", type=float, default=None,
              help="Base step, s [default: the scenario's, or the FMU's default experiment, "
              "else fmpy's 500 to 1000 steps].")
@click.option("--set", "set_values", multiple=True, metavar="NAME=VALUE",
              help="An FMU run: a parameter's or an input's value (repeatable).")
@click.option("--input", "input_file", type=click.Path(dir_okay=False), default=None,
              help="An FMU run: inputs from a CSV file, FMPy's convention (the time first, "
              "one column per input).")
@click.option("--output", "outputs", multiple=True, metavar="NAME",
              help="An FMU run: an output to record (repeatable) [default: every output].")
def run(scenario, out_dir, mode, algorithm, flavour, fmu_dir, plot_it, forces, fig_format,
        dpi, start_time, stop_time, step, set_values, input_file, outputs) -> None:
    """Run one SCENARIO (a YAML file, or a shipped scenario's name) and report its
    accuracy; or run an FMU on its own (SCENARIO: MODEL.fmu), as fmpy simulate does."""
    figure = None
    if plot_it or forces or fig_format or dpi:       # what the figure is, if one is drawn
        figure = {"forces": forces, "fmt": fig_format, "dpi": dpi}

    try:
        times = {"start_time": start_time, "stop_time": stop_time, "step": step}
        if scenario.lower().endswith(".fmu"):
            from master.cosim import bare

            sc = bare.load(scenario, **times, values=_name_values(set_values),
                           input=input_file, output=list(outputs) or None)
        else:
            given = [o for o, v in (("--set", set_values), ("--input", input_file),
                                    ("--output", outputs)) if v]
            if given:
                raise InputError(f"{scenario}: {', '.join(given)}: for a run of an FMU on "
                                 "its own (run MODEL.fmu); a scenario sets values under its "
                                 "components' parameters and inputs, and lists its record")
            sc = _load(scenario, **times)
        if algorithm:
            from dataclasses import replace
            sc = replace(sc, algorithm=algorithm)
        if flavour:
            sc = sc.with_flavour(flavour)
        if mode == "in-process" and any(c.kind is None for c in sc.components):
            foreign = next(c.name for c in sc.components if c.kind is None)
            raise ScenarioError(f"{scenario}: components.{foreign}: a foreign FMU cannot run "
                                "in-process; use --mode fmu")
        from master.cosim.pipeline import check_environment

        check_environment()
        target = Path(out_dir) if out_dir else results.default_folder(sc.name)
        with outlock.hold(target, "run"):
            _run_and_report(sc, target, mode, Path(fmu_dir), figure)
    except MasterError as exc:
        _fail(exc)


#: how many final output values the summary of a system without metrics shows
_FINALS = 8


def _build_of(c) -> str:
    """What a component runs as in FMU mode: its library's build, fallback included, or
    an FMU file."""
    from master.cosim import kinds

    if c.kind is None or not c.flavour:
        return "file"
    build_of = getattr(kinds.library_of(c.kind), "build_of", None)
    return (build_of(c.kind, c.flavour) if build_of else None) or c.flavour


def _run_and_report(sc, target: Path, mode: str, fmu_dir: Path, figure: dict | None) -> None:
    """Run a checked scenario, write its results, print the table (and draw the run figure
    if ``figure`` says how: path_and_error's arguments); exit 1 if it failed."""
    ctrl = ""
    if sc.controller:
        comp = sc.component(sc.controller)
        law = comp.value("law") if "law" in comp.variables else None
        ctrl = comp.label + (f" ({law} law)" if law else "") + ", "
    n = len(sc.components)
    how = f"{n} components {mode}"
    if mode == "fmu":               # which build each runs in, or an FMU file
        builds = Counter(_build_of(c) for c in sc.components)
        how = (("1 FMU file" if n == 1 else f"{n} FMU files") if set(builds) == {"file"}
               else f"{n} {next(iter(builds))} FMUs" if len(builds) == 1 else
               f"{n} FMUs ({', '.join(f'{k} {b}' for b, k in sorted(builds.items()))})")
    span = (f"{sc.stop_time:g} s" if not sc.start_time else
            f"{sc.start_time:g} to {sc.stop_time:g} s")
    tick = (f"{sc.rate_hz:g} Hz" if float(sc.rate_hz).is_integer() else
            f"steps of {sc.step:g} s")
    out.print(Text.assemble((sc.name, "bold"), f": {ctrl}{span} at {tick}, {how}, "
                            f"{sc.algorithm}"), soft_wrap=True)
    from master.cosim.pipeline import run_to_files

    console.detail(f"scenario file: {sc.path}")
    # the folder checked and its old files gone first; an error that ends the run: the
    # summary says why. A run that takes more than a second shows its progress.
    with _Signals() as signals, console.ticking(sc.name, sc.n_ticks) as moved:
        res, s = run_to_files(sc, target, mode, fmu_dir, stop=signals.stop, report=info,
                              progress=moved)
    console.detail(f"tick loop: {res.loop}; setup (builds, kernels, loading, initialising) "
                   f"{res.setup_time_s:.3f} s, ticks {res.wall_time_s:.3f} s")
    table = Table(show_header=True, header_style="bold")
    rtf = s["real_time_factor"]
    if sc.reference:
        lo, hi = sc.window
        table.add_column(f"accuracy over {lo:g} to {hi:g} s")
        table.add_column("value", justify="right")
        table.add_row("static (mean error)", _um(s["static_error_um"]))
        table.add_row("dynamic (std of error)", _um(s["dynamic_error_um"]))
        table.add_row("max error", _um(s["max_error_um"]))
        table.add_row("bias (norm of the mean error)", _um(s["bias_um"]))
        table.add_row("tracking (error less bias): mean", _um(s["tracking_mean_um"]))
        table.add_row("tracking: std", _um(s["tracking_std_um"]))
    else:                   # a system that is not the robot: what the run has
        table.add_column("run (no accuracy metrics for this system)")
        table.add_column("value", justify="right")
        table.add_row("steps", f"{s['steps']} of {sc.n_ticks}")
        # the first output of each component first, then the others, in the record's order
        seen: set[str] = set()
        firsts, others = [], []
        for name, value in s["final_values"].items():
            component = name.split(".", 1)[0]
            (others if component in seen else firsts).append((name, value))
            seen.add(component)
        finals = firsts + others
        for name, value in finals[:_FINALS]:
            table.add_row(f"final {name}", Text(repr(value)) if isinstance(value, str)
                          else f"{value:.6g}")
        if len(finals) > _FINALS:
            table.add_row(f"(and {len(finals) - _FINALS} more outputs)", "results.csv")
    table.add_row("real-time factor", f"{rtf:.1f}x" if rtf else "-")
    table.add_row("simulated / wall time", f"{s['sim_time_s']:.3f} s / {s['wall_time_s']:.3f} s")
    out.print(table)
    out.print(f"results: {target / 'results.csv'}, {target / 'summary.json'}")
    if res.fmu_output:
        lines = len(res.fmu_output.splitlines())
        out.print(f"the FMUs printed {lines} line(s) on standard output: "
                  f"{target / 'fmu_output.log'}")
    if figure is not None and s["completed"] and s["static_error_um"] is not None:
        from master.study.plot import path_and_error

        out.print(f"figure: {path_and_error(target, **figure)}")
    if s.get("ended_by"):           # an FMU ended the run: a normal end (exit 0), said so
        out.print(f"terminated: {s['reason']}", markup=False, soft_wrap=True)
    if not s["completed"]:
        err.print(f"error: run stopped: {s['reason']}", markup=False, soft_wrap=True)
        sys.exit(128 + res.interrupted if res.interrupted else 1)


@main.command()
@click.argument("results_dir", type=click.Path(file_okay=False))
@click.option("-o", "--out", "out_file", type=click.Path(dir_okay=False), default=None,
              help="The figure's file; its suffix (.png, .pdf or .svg) is the format, as "
              "for matplotlib's savefig [default: RESULTS_DIR/path_error.png].")
@click.option("--format", "fig_format", type=click.Choice(["png", "pdf", "svg"]), default=None,
              help="The format: RESULTS_DIR/path_error.FORMAT, pdf and svg being vector "
              "(with --out, its suffix says it; the two must agree) [default: png].")
@click.option("--forces", is_flag=True, help="Add a panel of the actuator forces (the "
              "controller's f1, f2, f3 in results.csv).")
@click.option("--dpi", type=click.IntRange(50, 1200), default=None,
              help="Resolution of a PNG (and of any raster part of a PDF or SVG) "
              "[default: 200].")
def plot(results_dir, out_file, fig_format, forces, dpi) -> None:
    """Draw a run's figure from RESULTS_DIR (its results.csv and summary.json): the XY
    path against the reference with a zoom on a corner, the norm of the position error
    and its X, Y and Z components over time (the time outside the metrics window
    shaded) and, with --forces, the actuator forces."""
    from master.study.plot import path_and_error

    try:
        path = path_and_error(Path(results_dir), Path(out_file) if out_file else None,
                              forces=forces, fmt=fig_format, dpi=dpi)
    except MasterError as exc:
        _fail(exc)
        return
    out.print(f"figure: {path}")


@main.command("sweep")
@click.argument("sweep_file", type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for table.csv, tables.md, runs.csv and the figures "
                   "[default: results/<sweep name>].")
@click.option("--seeds", type=click.IntRange(1, MAX_SEEDS), default=None,
              help="Seeds per cell [default: the sweep file's].")
@click.option("--scheduler", default=None, help="Address of an existing Dask scheduler "
              "[default: a local cluster, one worker per core].")
@click.option("--workers", type=click.IntRange(1, MAX_WORKERS), default=None,
              help="Workers of the local cluster [default: one per core].")
@click.option("--mode", type=click.Choice(["fmu", "in-process"]), default=None,
              help="Override the sweep file's mode.")
@fmu_dir_option
@click.option("--dashboard", is_flag=True, help="Serve Dask's dashboard (on a free port, "
              "its address printed) while the local cluster runs [default: none].")
def sweep_cmd(sweep_file, out_dir, seeds, scheduler, workers, mode, fmu_dir,
              dashboard) -> None:
    """Run a grid of scenario variations (SWEEP_FILE) on Dask and tabulate it."""
    from master.study.sweep_run import run_sweep

    try:
        failed = run_sweep(Path(sweep_file), out_dir, seeds, scheduler, workers, mode,
                           Path(fmu_dir), out, dashboard)
    except MasterError as exc:
        _fail(exc)
        return
    if failed:
        err.print(f"error: {failed} run(s) failed; see the failure column of table.csv",
                  markup=False)
        sys.exit(1)


@main.command()
@click.argument("scenario", type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for analysis.json and the plots [default: results/<name>/analysis].")
@click.option("--studies", is_flag=True, help="Also margins and co-simulated square accuracy "
              "against camera latency, camera rate and tuning bandwidth.")
@click.option("--seeds", type=click.IntRange(1, 100), default=3, show_default=True,
              help="Seeds per study point.")
@fmu_dir_option
def analyze(scenario, out_dir, studies, seeds, fmu_dir) -> None:
    """Linear analysis of SCENARIO's control loop (python-control), checked against a
    co-simulated step of the same loop."""
    import warnings

    from master.study import analyze as study

    warnings.filterwarnings("ignore", module="control")
    try:
        name = _load(scenario).name
        target = Path(out_dir) if out_dir else results.default_folder(name) / "analysis"
        with console.progress() as bar:
            task = bar.add_task("analysis", total=len(study.STAGES))

            def stage(text: str) -> None:
                done = study.STAGES.index(text)
                bar.update(task, completed=done, description=f"analysis: {text}")

            done = study.analyse_scenario(Path(scenario), target, True, "fmu",
                                          Path(fmu_dir), report=info, stage=stage)
    except MasterError as exc:
        _fail(exc)
        return
    rep = done.report
    table = Table(title=f"{rep['scenario']}: {rep['controller']}, axis x, tuning "
                  f"{rep['gains']['bandwidth_hz']:g} Hz", header_style="bold")
    table.add_column("linear model (python-control)")
    table.add_column("value", justify="right")

    def v(x, fmt, unit=""):
        return "-" if x is None else f"{format(x, fmt)}{unit}"

    table.add_row("phase margin", v(rep["phase_margin_deg"], ".1f", " deg"))
    table.add_row("gain margin", v(rep["gain_margin_db"], ".1f", " dB"))
    table.add_row("delay margin", v(rep["delay_margin_s"] and rep["delay_margin_s"] * 1e3,
                                    ".2f", " ms"))
    table.add_row("crossover", v(rep["crossover_hz"], ".1f", " Hz"))
    table.add_row("closed-loop bandwidth (-3 dB)", v(rep["bandwidth_hz"], ".1f", " Hz"))
    table.add_row("largest stable latency", v(rep["max_stable_latency_s"] and
                                              rep["max_stable_latency_s"] * 1e3, ".1f", " ms"))
    st, cs = rep["step"], rep["cosim_step"]
    table.add_row("step rise time: linear / co-sim",
                  f"{st['rise_time_s'] * 1e3:.1f} / {cs['rise_time_s'] * 1e3:.1f} ms")
    table.add_row("step overshoot: linear / co-sim",
                  f"{st['overshoot_percent']:.1f} / {cs['overshoot_percent']:.1f} %")
    table.add_row("settling time (2 %): linear / co-sim",
                  f"{st['settling_time_s'] * 1e3:.0f} / {cs['settling_time_s'] * 1e3:.0f} ms")
    out.print(table)
    out.print(f"written: {target / 'analysis.json'}, " + ", ".join(str(p) for p in done.files))
    if studies:
        try:
            with console.progress() as bar:
                task = bar.add_task("studies", total=study.study_points(Path(scenario)))
                res = study.studies(Path(scenario), target, seeds, "fmu", Path(fmu_dir),
                                    lambda: bar.advance(task))
        except MasterError as exc:
            _fail(exc)
            return
        for name, rows in res.tables.items():
            t = Table(title=f"study: {name}", header_style="bold")
            cols = [c for c in rows[0] if c not in ("cosim_completed", "stable", "best",
                                                     "gain_margin_db", "delay_margin_s")]
            for c in cols:
                t.add_column(c, justify="right")
            for r in rows:
                t.add_row(*[study.fmt(r[c]) + (" *" if c == cols[0] and r.get("best")
                                                      else "") for c in cols])
            out.print(t)
        if res.best_tuning_hz:
            out.print(f"best tuning (lowest static error, marked *): {res.best_tuning_hz:g} Hz")
        out.print(f"written: {target / 'studies.md'} and study_*.csv, study_*.png")


@main.command("import")
@click.argument("system", type=click.Path())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the results [default: results/<system name>-ssp]. An earlier "
              "import's results there are replaced; a folder holding another command's "
              "files is refused, untouched.")
@click.option("--step", type=float, default=None, help="Base step, s [default: the package's "
              "study or fixed-step annotation].")
@click.option("--stop-time", type=float, default=None, help="s [default: the package's].")
@click.option("--algorithm", type=click.Choice(list(ALGORITHMS)), default=None,
              help="[default: jacobi, as the tools that write SSP step]")
def import_cmd(system, out_dir, step, stop_time, algorithm) -> None:
    """Run an SSP system (SYSTEM.ssp, or its unpacked folder). A package `export` wrote
    carries the study's settings (metrics window and signals, rate, controller) in its
    org.orthoglide-cosim.study annotation, so it reports the figures of the scenario's
    run with the same --algorithm; one made elsewhere is measured over the whole run."""
    from master.cosim import scenario as sc_mod
    from master.interop import ssp_import

    import tempfile

    try:
        with tempfile.TemporaryDirectory(prefix="ssp-") as work:
            raw, _, study = ssp_import.read_package(Path(system), Path(work), step, stop_time,
                                                    algorithm or "jacobi")
            # checked under the package's name: every message names the .ssp, and nothing
            # is written into an unpacked package's folder
            sc = sc_mod.from_dict(raw, Path(system))
            target = Path(out_dir) if out_dir else ssp_import.default_folder(sc.name)
            notes = ssp_import.notes(study, sc, system, algorithm is not None)
            with outlock.hold(target, "import", own_only=True):   # refused: nothing said
                info(f"imported {system}: {len(sc.components)} components, "
                     f"{len(sc.connections)} connections")
                for line in notes:
                    info(line)
                _run_and_report(sc, target, "fmu", fmu_build.DEFAULT_OUT, None)
    except MasterError as exc:
        _fail(exc)


@main.command()
@click.argument("scenario", type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True,
              help="Folder for <name>.ssp.")
@click.option("--ssv", is_flag=True, help="Parameter values in resources/<component>.ssv files "
              "instead of inline.")
@click.option("--flavour", type=click.Choice(["native", "native-fmi3", "pythonfmu"]),
              default=None, help="Which of our FMUs the package holds [default: the "
              "scenario's, else native].")
@fmu_dir_option
def export(scenario, out_dir, ssv, flavour, fmu_dir) -> None:
    """Export SCENARIO's system as an SSP package (SystemStructure.ssd and the FMUs) that
    libcosim and ecos run."""
    from master.interop import ssp

    try:
        sc = _load(scenario)
        if flavour:
            sc = sc.with_flavour(flavour)
        _prebuild(sc, Path(fmu_dir))
        ssp_file = Path(out_dir) / f"{results.safe_name(sc.name)}.ssp"   # a name, not a path
        path = ssp.export(sc, ssp_file, ssv_files=ssv,
                          fmu_dir=Path(fmu_dir),
                          report=info)
    except MasterError as exc:
        _fail(exc)
        return
    out.print(f"SSP package: {path} ({len(sc.components)} components, "
              f"{len(sc.connections)} connections, step {sc.step:g} s, stop {sc.stop_time:g} s)")


@main.command()
@click.argument("fmu", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Print the description as JSON.")
def inspect(fmu, as_json) -> None:
    """Print an FMU's identity, capabilities, default experiment and variables, and
    whether this master can run it (and why not); --json gives the same as JSON
    (runs_here, why_not, default_experiment)."""
    from master.cosim.fmu_info import describe, problem

    path = Path(fmu)
    if not path.is_file():
        _fail(InputError(f"{fmu}: no such FMU file"))
        return
    try:
        info = describe(path)
    except Exception as exc:      # no description to show: say why this master refuses it
        _fail(InputError(f"{fmu}: {problem(path) or str(exc).splitlines()[0]}"))
        return
    trouble = info["why_not"]
    if as_json:
        # plain: rich's highlighter took 2 min and 3.6 GB on 100,000 variables
        click.echo(results.strict_json(info, default=str, indent=2))
        return
    out.print(Text.assemble((str(info["model_name"]), "bold"), f" ({path.name}): FMI "
                            f"{info['fmi_version']}, {info['generation_tool'] or 'unknown tool'}"))
    if info["description"]:
        out.print(info["description"], markup=False)
    caps = info["co_simulation"]
    out.print("co-simulation: " + (", ".join(f"{k}={v}" for k, v in caps.items())
                                   if caps else "no") +
              f"; model exchange: {'yes' if info['model_exchange'] else 'no'}", markup=False)
    de = info["default_experiment"]
    if de:
        given = [f"{k} {de[k]:g} s" if isinstance(de[k], float) else f"{k} {de[k]!r}"
                 for k in ("start", "stop", "step") if de[k] is not None]
        out.print("default experiment: " + (", ".join(given) or "empty"), markup=False)
    else:
        out.print("default experiment: none", markup=False)
    out.print(f"this master cannot run it: {trouble}" if trouble else
              "this master can run it", markup=False)
    table = Table(header_style="bold")
    for c in ("name", "causality", "variability", "type", "unit", "start", "range",
              "description"):
        table.add_column(c, overflow="fold")
    for v in info["variables"]:
        table.add_row(v["name"], v["causality"], v["variability"], v["type"] + (
                          f"[{','.join(map(str, v['shape']))}]" if v.get("shape") else ""),
                      v["unit"],
                      "" if v["start"] is None else str(v["start"]), v["range"],
                      v["description"])
    out.print(table)


@main.command("build")
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              default=str(fmu_build.DEFAULT_OUT), show_default=True)
@click.option("--flavour", type=click.Choice(["all", "native", "native-fmi3", "pythonfmu"]),
              default="all", show_default=True,
              help="Which builds: the standalone FMI 2.0 FMUs (native), FMI 3.0 "
              "(native-fmi3), the pythonfmu ones, or all three.")
@click.option("--force", is_flag=True, help="Rebuild even if the sources did not change.")
def build_cmd(out_dir, flavour, force) -> None:
    """Build every component FMU (only those whose sources changed) and write VARIABLES.md,
    the table of their variables. A standalone FMU exists for every kind but the FMI 3.0
    pythonfmu encoders (encoders_fmi3); one that cannot be built here says why (exit 1)."""
    from master.library import native

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    flavours = ("native", "native-fmi3", "pythonfmu") if flavour == "all" else (flavour,)
    rows, failed = [], {}        # (kind, flavour, path or None, state); reason: builds
    for fl in flavours:
        if fl == "pythonfmu":
            rows += [(k, fl, p, "built" if b else "up to date")
                     for k, p, b in fmu_build.build_all(out_dir, force=force)]
            continue
        for kind in native.KINDS:
            try:
                path, built = native.build(kind, out_dir, fl, force=force)
            except native.NativeBuildError as exc:
                failed.setdefault(str(exc), []).append(f"{kind} ({fl})")
                rows.append((kind, fl, None, "cannot be built here"))
                continue
            rows.append((kind, fl, path, "built" if built else "up to date"))
    from master.cosim.fmu_info import describe, variables_md

    doc = ["# The component FMUs and their variables", "",
           "Generated by `python -m master build` from the FMUs' model descriptions (the "
           "pythonfmu build where it was built, else the standalone one: every build of a "
           "kind has the same variables).", ""]
    documented = set()
    for kind, fl, path, _ in sorted(rows, key=lambda r: r[1] != "pythonfmu"):
        if path is not None and kind not in documented:
            documented.add(kind)
            doc.append(variables_md(describe(path), f"{kind} ({path.name})"))
    (out_dir / "VARIABLES.md").write_text("\n".join(doc))
    table = Table(show_header=True, header_style="bold")
    for col in ("component", "flavour", "FMU", "state"):
        table.add_column(col)
    for kind, fl, path, state in rows:
        table.add_row(kind, fl, str(path.relative_to(out_dir)) if path else "", state)
    out.print(table)
    out.print(f"FMUs in {out_dir}; variables of every FMU: {out_dir / 'VARIABLES.md'}",
              soft_wrap=True)
    for reason, which in failed.items():
        err.print(f"error: {', '.join(which)}: {reason}", markup=False, soft_wrap=True)
    if failed:
        sys.exit(1)


@main.command()
@click.argument("scenario", type=ScenarioFile(), default="square")
@click.option("--repeat", type=click.IntRange(1, 50), default=3, show_default=True,
              help="Runs per mode; the fastest is reported.")
@click.option("--runs", type=click.IntRange(0, 100_000), default=200, show_default=True,
              help="Runs per mode for the throughput over Dask workers (0: skip it).")
@click.option("--workers", type=click.IntRange(1, 256), default=2, show_default=True,
              help="Local Dask workers for the throughput.")
@click.option("--overhead", "overhead_fmu", type=click.Path(dir_okay=False, exists=True),
              default=None, help="Instead: the master's own cost per tick, 4 instances of "
              "this FMU for 20,000 ticks at 1 kHz, ours against ecos and libcosim.")
@click.option("--startup", is_flag=True, help="Instead: where the time of one run of SCENARIO "
              "goes, whole process and phases, warm caches.")
@fmu_dir_option
def bench(scenario, repeat, runs, workers, overhead_fmu, startup, fmu_dir) -> None:
    """Measure the real-time factor in FMU, in-process and isolated modes, each step's
    cost, what a run costs besides its loop, and runs per second over Dask workers; or,
    with --overhead FMU, the master's own cost per tick against other masters."""
    from master.study import bench as b

    if startup:
        try:
            got = b.startup(Path(scenario), Path(fmu_dir), repeat)
        except (MasterError, RuntimeError) as exc:
            err.print(f"error: {exc}", markup=False, soft_wrap=True)
            sys.exit(2)
        table = Table(title=f"python -m master run {scenario}: "
                      f"{got['whole_process_s']:.2f} s, whole process, best of {repeat}",
                      header_style="bold")
        table.add_column("phase (one run in a fresh interpreter)")
        table.add_column("time", justify="right")
        for name, secs in got["phases"].items():
            if isinstance(secs, float):
                table.add_row(name, f"{secs:.3f} s")
        out.print(table)
        out.print(f"tick loop: {got['phases']['loop']}", markup=False)
        out.print(f"kernels: {got['phases']['kernels']}", markup=False)
        return
    if overhead_fmu:
        try:
            got = b.overhead(Path(overhead_fmu), repeat=repeat)
        except MasterError as exc:
            _fail(exc)
            return
        table = Table(title=f"{got['system']}: {got['ticks']:,} ticks at {got['rate_hz']:g} "
                      f"Hz, no connections, best of {repeat}", header_style="bold")
        table.add_column("master")
        table.add_column("us per tick", justify="right")
        table.add_column("real-time factor", justify="right")
        for name, us in got["us_per_tick"].items():
            table.add_row(name, f"{us:.2f}", f"{1e6 / got['rate_hz'] / us:,.0f}x")
        out.print(table)
        for tool, why in got["failed"].items():
            out.print(f"{tool} could not run the system: {why}", markup=False)
        if got["missing"]:
            out.print(f"not installed: {', '.join(got['missing'])} (pip install -e '.[test]')")
        return
    try:
        sc = _load(scenario)
        for flavour in ("native", "native-fmi3", "pythonfmu"):
            _prebuild(sc.with_flavour(flavour), Path(fmu_dir))
        report = b.bench(sc, repeat, Path(fmu_dir), report=info)
        per_run = [n for n in ("native FMU (FMI 2.0)", "pythonfmu FMU", "in-process")
                   if n in report["modes"]]
        setup = {n: b.setup_costs(b.configured(sc, n), b.CONFIGURATIONS[n][1], Path(fmu_dir))
                 for n in per_run}
        warm = b.warm_up_s()
        rates = b.throughput(sc, per_run, runs, workers, Path(fmu_dir)) if runs else {}
    except MasterError as exc:
        _fail(exc)
        return
    table = Table(title=f"{sc.name}: {sc.stop_time:g} s simulated, best of {repeat} (as a "
                  "sweep's worker runs it)", header_style="bold")
    for col in ("flavour and mode", "wall time", "real-time factor",
                f"time / {report['reference']}", "tick loop"):
        table.add_column(col, justify="left" if col in ("flavour and mode", "tick loop")
                         else "right")
    for name, r in report["modes"].items():
        table.add_row(name, f"{r['wall_time_s'] * 1e3:.2f} ms", f"{r['real_time_factor']:.1f}x",
                      f"{report['ratio'][name]:.2f}", report["loops"][name].split(":")[0])
    out.print(table)
    costs = Table(title="mean cost of one step of each component, us (profiled run: from "
                  "its inputs set to its outputs read)", header_style="bold")
    costs.add_column("component")
    c = report["step_cost_us"]
    for name in c:
        costs.add_column(name, justify="right")
    for comp in next(iter(c.values())):
        costs.add_row(comp, *[f"{c[n][comp]:.2f}" if comp in c[n] else "-" for n in c])
    out.print(costs)
    per_run_table = Table(title="one run's cost in a worker, after its first run (median of "
                          "20)", header_style="bold")
    per_run_table.add_column("flavour and mode")
    for col in ("resolve scenario", "set-up (instantiate, initialise)", "stepping loop",
                "accuracy figures", "total"):
        per_run_table.add_column(col, justify="right")
    for m, parts in setup.items():
        per_run_table.add_row(m, *[f"{parts[k]:.2f} ms" for k in ("resolve", "setup", "loop",
                                                                   "metrics")],
                              f"{sum(parts.values()):.2f} ms")
    out.print(per_run_table)
    out.print(f"once per worker: importing the model and loading its compiled kernels "
              f"{warm:.2f} s")
    if rates:
        tp = Table(title=f"throughput: {runs} runs each over {workers} local Dask "
                   "worker(s)", header_style="bold")
        for col in ("flavour and mode", "runs per second", "steady (second half)",
                    "all runs", "cluster start-up"):
            tp.add_column(col, justify="left" if col == "flavour and mode" else "right")
        for m, r in rates.items():
            steady = r["steady_runs_per_s"]
            tp.add_row(m, f"{r['runs_per_s']:.1f}", "-" if steady is None else f"{steady:.1f}",
                       f"{r['runs_s']:.2f} s", f"{r['cluster_s']:.2f} s")
        out.print(tp)


@main.command("camera-bench")
@click.argument("scenario", type=ScenarioFile(), default="camera_bench")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for table3.md, table3.csv and fig8.png [default: results/<name>].")
@click.option("--seeds", type=click.IntRange(1, 100), default=3, show_default=True,
              help="Runs per acceleration (the camera's noise).")
@click.option("--mode", type=click.Choice(["fmu", "in-process"]), default="in-process",
              show_default=True)
@click.option("--fit", "fit_it", is_flag=True, help="First fit the camera's exposure, "
              "calibration error and window size to the paper's Table III (about 2 min), "
              "then run the bench with them; writes fit.md.")
@click.option("--fit-models", "fit_models", is_flag=True, help="Fit the two candidate "
              "models (compliant target mount, tracker with re-acquisition) to Table III "
              "(each evaluation over --seeds runs; about 2 min at 3) instead of their stored values "
              "(master.study.camera_models.STORED).")
@fmu_dir_option
def camera_bench(scenario, out_dir, seeds, mode, fit_it, fit_models, fmu_dir) -> None:
    """The paper's camera bench: Table III (ours beside the paper's) and Fig. 8, from
    SCENARIO (a line trajectory seen by a camera) at 1, 3, 5 and 10 m/s^2."""
    from master.study import camera_bench as study
    from master.study import camera_fit
    from master.study import camera_models
    from master.study.camera_bench import pm

    try:
        sc = _load(scenario)
        target = Path(out_dir) if out_dir else results.default_folder(sc.name)
        if mode == "fmu":
            _prebuild(sc, Path(fmu_dir))
        camera, files = None, []
        with console.progress() as bar:
            if fit_it:
                task = bar.add_task("fitting the camera to Table III", total=None)
                found = camera_fit.fit(Path(scenario), progress=lambda: bar.advance(task))
                camera = camera_fit.fitted_camera(found)
                target.mkdir(parents=True, exist_ok=True)
                (target / "fit.md").write_text(camera_fit.fit_md(found))
                files.append(target / "fit.md")
            task = bar.add_task("camera bench", total=seeds * len(study.ACCELS))
            bench = study.run(Path(scenario), mode, Path(fmu_dir), seeds,
                              progress=lambda: bar.advance(task), camera=camera)
            models = {}
            for name in camera_models.MODELS:
                values = camera_models.STORED[name]
                if fit_models:
                    task = bar.add_task(f"fitting the {camera_models.LABEL[name]}", total=None)
                    values = camera_models.fit(Path(scenario), name, seeds=seeds,
                                               progress=lambda: bar.advance(task)).values
                task = bar.add_task(camera_models.LABEL[name], total=seeds * len(study.ACCELS))
                run_ = study.run(Path(scenario), mode, Path(fmu_dir), seeds,
                                 progress=lambda: bar.advance(task),
                                 camera={**(camera or {}), **values})
                models[name] = camera_models.from_bench(name, values, run_)
        files = study.write(bench, target) + files
        files += camera_models.write(bench, models, seeds, fit_models, target)
        if camera:
            out.print("fitted camera: " + ", ".join(f"{k} = {v:.4g}" for k, v in camera.items()))
    except MasterError as exc:
        _fail(exc)
        return
    table = Table(title=f"Table III: {bench.name}, mean ± 95 % half-width over {seeds} "
                  f"seed(s), {mode}", header_style="bold")
    table.add_column("acceleration")
    table.add_column("dynamic, ours", justify="right")
    table.add_column("dynamic, paper", justify="right")
    table.add_column("static, ours", justify="right")
    table.add_column("frames lost", justify="right")
    for r in bench.rows:
        table.add_row(f"{r.accel:g} m/s^2", f"{pm(r.dynamic_um, r.dynamic_ci95)} um",
                      f"{r.paper_dynamic_um:.0f} um", f"{pm(r.static_um, r.static_ci95)} um",
                      f"{r.lost_frames:g}")
    out.print(table)
    out.print(f"paper's static error: {study.PAPER_STATIC_UM:g} um; growth of the dynamic "
              f"error: ours A^{bench.exponent:.2f}, the paper's A^{bench.paper_exponent:.2f}")
    tm = Table(title="Table III, um: dynamic error at each acceleration (m/s^2), static error, "
               "rms of log(ours/paper), growth exponent p (A^p), frames lost per run (means; "
               "with their 95 % half-widths in table3_models.md); the "
               "paper, the default camera and the candidate models (mount: compliant target "
               "mount, tracker: tracker with re-acquisition; "
               f"{'fitted now' if fit_models else 'stored values'})", header_style="bold")
    tm.add_column("camera", no_wrap=True, min_width=9)
    for r in bench.rows:
        tm.add_column(f"{r.accel:g}", justify="right")
    for col in ("static", "rms", "p", "lost"):
        tm.add_column(col, justify="right", no_wrap=True)
    paper = camera_models.paper_figures([r.accel for r in bench.rows])
    tm.add_row("paper", *[f"{v:.0f}" for v in paper], "-", f"{bench.paper_exponent:.2f}", "-")
    dflt = camera_models.from_bench("default", {}, bench)
    tm.add_row("default", *[f"{v:.0f}" for v in dflt.figures], f"{dflt.rms_log:.3f}",
               f"{dflt.exponent:.2f}", f"{dflt.lost_frames:.0f}")
    for name, f in models.items():
        tm.add_row(name, *[f"{v:.0f}" for v in f.figures],
                   f"{f.rms_log:.3f}", f"{f.exponent:.2f}", f"{f.lost_frames:.0f}")
        tm.add_row("  log(/paper)", *[f"{r:+.2f}" for r in f.residuals], "", "", "")
    out.print(tm)
    for name, f in models.items():
        out.print(f"{name}: " + ", ".join(f"{k} = {v:.4g} {camera_models.UNITS[k]}"
                                          for k, v in f.values.items())
                  + "; " + camera_models.plausibility(f))
    out.print("written: " + ", ".join(str(p) for p in files))


@main.command()
@click.argument("scenarios", nargs=-1, type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False),
              default="results/experiment", show_default=True,
              help="Folder for table4.md, table4.csv, fig9.png and fig10.png.")
@click.option("--seeds", type=click.IntRange(1, 100), default=3, show_default=True)
@click.option("--mode", type=click.Choice(["fmu", "in-process"]), default="in-process",
              show_default=True)
@click.option("--scan/--no-scan", default=True, show_default=True,
              help="Also run the vision scenario at each value of the camera parameters that "
              "decide vision against Cartesian CTC (master.study.experiment.SCANS, one "
              "seed each): table4_scan.md and .csv.")
@fmu_dir_option
def experiment(scenarios, out_dir, seeds, mode, scan, fmu_dir) -> None:
    """The paper's experiment: Figs. 9 and 10 and Table IV from SCENARIOS [default: the
    60 mm circle with Cartesian CTC and with vision CTC and the image-level camera]."""
    from master.study import experiment as study
    from master.study.camera_bench import pm

    paths = [Path(s) for s in scenarios] or [SCENARIOS / s for s in study.SCENARIOS]
    try:
        checked = [_load(str(p)) for p in paths]        # every file, before anything runs
        if mode == "fmu":
            for sc in checked:
                _prebuild(sc, Path(fmu_dir))
        with console.progress() as bar:
            task = bar.add_task("experiment", total=seeds * len(paths))
            schemes, first = study.run(paths, mode, Path(fmu_dir), seeds,
                                       progress=lambda: bar.advance(task))
            from master.cosim import scenario as sc_mod

            vision = [p for p in paths
                      if study.image_camera(sc_mod.read_raw(p)) is not None]
            scanned = {}
            if scan and vision:
                for parameter, (values, _) in study.SCANS.items():
                    task = bar.add_task(f"scan of {parameter}", total=len(values))
                    scanned[parameter] = study.scan(vision[0], parameter, mode, Path(fmu_dir),
                                                    progress=lambda: bar.advance(task))
        files = study.write(schemes, first, Path(out_dir), scanned)
    except MasterError as exc:
        _fail(exc)
        return
    table = Table(title=f"Table IV: the 60 mm circle, um, mean ± 95 % half-width over "
                  f"{seeds} seed(s), {mode}", header_style="bold")
    table.add_column("scheme")
    table.add_column("error")
    for axis in ("x", "y", "z", "distance"):
        table.add_column(axis, justify="right")
    for s in schemes:
        if s.failed:
            table.add_row(s.label, "diverged", "-", "-", "-", "-")
            continue
        for what, values, halves in (("static", s.static_um, s.static_ci95),
                                     ("dynamic", s.dynamic_um, s.dynamic_ci95)):
            table.add_row(s.label if what == "static" else "", what,
                          *[pm(values[a], halves.get(a)) for a in ("x", "y", "z", "distance")])
    out.print(table)
    for s in schemes:
        if s.failed:
            out.print(f"{s.label}: diverged ({s.failed})", markup=False)
    out.print("Paper (Table IV has no numbers in the text): Cartesian and vision CTC "
              "\"similar, perhaps slightly better for vision\". + mount, + tracker: the "
              "vision scheme with the camera models fitted to Table III.")
    cart = next((s for s in schemes if s.label.startswith("cartesian_ctc")), None)
    for parameter, rows in scanned.items():
        ts = Table(title=f"vision CTC against the camera's {parameter} "
                   f"({study.UNITS[parameter]}; 1 seed), distance and Z errors, um",
                   header_style="bold")
        for col in (parameter, "static dist", "dynamic dist", "static z", "dynamic z"):
            ts.add_column(col, justify="right")
        if cart:
            ts.add_row("Cartesian CTC", f"{cart.static_um['distance']:.0f}",
                       f"{cart.dynamic_um['distance']:.0f}", f"{cart.static_um['z']:.0f}",
                       f"{cart.dynamic_um['z']:.0f}")
        for v, s in rows:
            if s.failed:
                ts.add_row(f"{v:g}", "diverged", "", "", "")
                continue
            ts.add_row(f"{v:g}", f"{s.static_um['distance']:.0f}",
                       f"{s.dynamic_um['distance']:.0f}", f"{s.static_um['z']:.0f}",
                       f"{s.dynamic_um['z']:.0f}")
        out.print(ts)
    out.print("um; written: " + ", ".join(str(p) for p in files))


@main.command()
@click.argument("spec", type=ScenarioFile())
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Folder for runs.jsonl, sensitivity.json, .csv, .md and the figures "
                   "[default: results/<name>].")
@click.option("--scheduler", default=None, help="Address of an existing Dask scheduler "
              "[default: a local cluster].")
@click.option("--workers", type=click.IntRange(1, 256), default=None,
              help="Local workers [default: one per core].")
@fmu_dir_option
def sensitivity(spec, out_dir, scheduler, workers, fmu_dir) -> None:
    """Global sensitivity (SALib: Morris or Sobol') of a scenario's figures to the factors
    SPEC names; runs already in the output folder are not redone."""
    from master.study import sensitivity as study

    try:
        checked = study.load(Path(spec))
        name = checked.spec.name or Path(spec).stem
        target = Path(out_dir) if out_dir else results.default_folder(name)
        if checked.spec.mode == "fmu":
            from master.cosim.pipeline import flavoured, prebuild

            prebuild(flavoured(checked.scenarios), Path(fmu_dir), info)
        with console.progress() as bar:
            task = bar.add_task("runs", total=None)

            def stage(method, todo):
                bar.reset(task, total=todo, description=f"{method} runs")

            result = study.run(Path(spec), target, Path(fmu_dir), scheduler, workers,
                               progress=lambda _: bar.advance(task), stage=stage,
                               say=info)
    except MasterError as exc:
        _fail(exc)
        return
    _print_sensitivity(result)
    written = [target / "sensitivity.json", target / "sensitivity.csv",
               target / "runs.jsonl", *[Path(p) for p in result.get("written", [])]]
    out.print("written: " + ", ".join(str(p) for p in written[:4])
              + (f" and {len(written) - 4} figure(s)" if len(written) > 4 else ""))


def _print_sensitivity(result: dict) -> None:
    """Per stage and output figure: for one scenario, each output's three largest
    indices; over cells, each factor's count of cells it drives (Morris) or its mean
    indices (Sobol'). Then in how much of the space each finding holds."""
    from master.study.sensitivity_report import drivers, flip_share

    cells = result["cells"] or [""]
    label = {k: f["label"] for k, f in result["factors"].items()}
    out.print(Text.assemble((result["name"], "bold"), f": {len(cells)} cell(s), "
                            f"{result['runs_total']} runs ({result['runs_now_total']} now"
                            + (f", {result['redone']} redone after a lost worker"
                               if result.get("redone") else "")
                            + f"), {result['wall_time_s']:.0f} s"))
    for st in result["stages"]:
        morris = st["method"] == "morris"
        out.print(f"{st['method']}: {len(st['factors'])} factors, {st['points']} points, "
                  f"{st['runs']} runs ({st['runs_now']} now, {st['runs_reused']} reused), "
                  f"{st['failed_runs']} failed run(s)")
        for metric in result["outputs"]:
            idxs = [st["indices"].get(f"{c}: {metric}" if c else metric) for c in cells]
            table = Table(title=metric, header_style="bold")
            table.add_column("factor")
            if morris:
                for col in ("first driver in", "a driver in", "largest mu*"):
                    table.add_column(col, justify="right")
                firsts = [d[0][0] for d in (drivers(result, i) for i in idxs) if d]
                for k in st["factors"]:
                    lab = label[k]
                    any_ = sum(lab in [x[0] for x in drivers(result, i)] for i in idxs)
                    mus = [i[k]["mu_star"] for i in idxs if i]
                    table.add_row(lab, f"{firsts.count(lab)} / {len(cells)}",
                                  f"{any_} / {len(cells)}",
                                  f"{max(mus):.3g}" if mus else "-")
            else:
                for col in ("mean S1", "mean ST", "largest ST"):
                    table.add_column(col, justify="right")
                for k in st["factors"]:
                    s1 = [i[k]["S1"] for i in idxs if i]
                    stt = [i[k]["ST"] for i in idxs if i]
                    table.add_row(label[k], *(f"{v:.2f}" for v in (
                        sum(s1) / max(len(s1), 1), sum(stt) / max(len(stt), 1),
                        max(stt, default=float("nan")))))
            missing = sum(i is None for i in idxs)
            if missing:
                table.caption = f"{missing} cell(s) without indices (a point failed)"
            out.print(table)
        if st["findings"]:
            ft = Table(title="the paper's findings", header_style="bold")
            for col in ("finding", "scope", "at the defaults", "holds in", "flipped most by"):
                ft.add_column(col, justify="right" if col == "holds in" else "left")
            at_base = result["base"]["findings"]
            for name, f in st["findings"].items():
                frac = "-" if f["holds_fraction"] is None else \
                    f"{100 * f['holds_fraction']:.0f} % of {f['points']}"
                drv = drivers(result, st["indices"].get(name)) if morris else []
                short = name[len("finding "):].rsplit(" [", 1)[0]
                ft.add_row(f"{f['statement'][:3]} {short}", name.rsplit("[", 1)[1].rstrip("]"),
                           {True: "holds", False: "no"}.get(at_base.get(name), "-"), frac,
                           ", ".join(f"{lab} ({100 * flip_share(result, mu):.0f} %)"
                                     for lab, mu, _ in drv[:3]))
            out.print(ft)


for _command in main.commands.values():     # -q and -v after the command's name too
    _with_verbosity(_command)
