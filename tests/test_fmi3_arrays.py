"""FMI 3.0 arrays, Binary variables and clocks (issue 25, item 6), on two C test FMUs:
c_statespace3 (after the Reference FMU StateSpace: array parameters sized by a structural
parameter or fixed, array inputs and outputs, a scalar input and output, a Binary output
and input) and c_scheduled3 (a clock, Scheduled Execution only).

Arrays run element by element (``y[1]``, ``A[1,2]``: 1-based, row-major as the standard
serialises them) and give fmpy's values bit for bit; a Binary variable is accepted unused
and refused where it would be exchanged, recorded or set; clocks and Scheduled Execution
are refused with their reason, by ``run`` and ``inspect`` alike.
"""
from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from master.cosim import engine, results
from master.cosim import scenario as S
from master.interop import ssp

from c_fmus import build_dahlquist, build_scheduled, build_statespace
from conftest import rewrite_zip, run_cli

RATE, STOP = 64.0, 1.0                 # h = 1/64 s: every communication point exact
A_START = [[-1.0, 0.5], [-0.25, -2.0]]
B_START = [[1.0, 0.0], [0.0, 1.0]]
C_START = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]
D_START = [[0.0, 0.0], [0.0, 0.0], [0.5, -0.5]]
X0_START = [1.0, -1.0]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("fmi3arrays")
    return {"ss": build_statespace(root), "sched": build_scheduled(root)}


def scenario(fmus, comps: dict, connections=(), **extra) -> dict:
    return {"name": "arrays", "stop_time": STOP, "rate_hz": RATE,
            "components": {n: {"fmu": str(fmus["ss"]), **spec} for n, spec in comps.items()},
            "connections": list(connections), **extra}


def run(raw: dict, tmp: Path, **kw):
    tmp.mkdir(parents=True, exist_ok=True)
    sc = S.from_dict(raw, tmp / "arrays.yaml")
    res = engine.run(sc, engine.make_instances(sc, "fmu", unpack_root=tmp), **kw)
    assert res.completed, res.reason
    return res


def refused(raw: dict, tmp: Path) -> str:
    with pytest.raises(S.ScenarioError) as err:
        S.from_dict(raw, tmp / "arrays.yaml")
    return str(err.value)


class Model:
    """c_statespace3 in Python, operation for operation (forward Euler; no fused
    multiply-add on x86-64 without -march), to check coupled instances bit for bit."""

    def __init__(self, A=A_START, B=B_START, C=C_START, D=D_START, x0=X0_START):
        self.A, self.B, self.C, self.D = A, B, C, D
        self.x = list(x0)
        self.u, self.w = [0.0, 0.0], 0.0

    def step(self, h: float) -> None:
        dx = []
        for i in range(2):
            d = self.w if i == 0 else 0.0
            for j in range(2):
                d += self.A[i][j] * self.x[j]
            for j in range(2):
                d += self.B[i][j] * self.u[j]
            dx.append(d)
        self.x = [self.x[i] + h * dx[i] for i in range(2)]

    def outputs(self) -> dict[str, float]:
        y = []
        for i in range(3):
            v = 0.0
            for j in range(2):
                v += self.C[i][j] * self.x[j]
            for j in range(2):
                v += self.D[i][j] * self.u[j]
            y.append(v)
        energy = 0.0
        for j in range(2):
            energy += self.x[j] * self.x[j]
        xu = {f"xu[{i + 1},{j + 1}]": self.x[i] * self.u[j] for i in range(2)
              for j in range(2)}
        return {"y[1]": y[0], "y[2]": y[1], "y[3]": y[2], "x[1]": self.x[0],
                "x[2]": self.x[1], **xu, "energy": energy}


# -- arrays against fmpy -------------------------------------------------------------------
def test_arrays_run_and_equal_fmpy_bit_for_bit_on_every_output_element(fmus, tmp_path):
    """Parameters whole (nested and flat lists) and by element, array inputs by element, a
    Binary output and input left unused: every element of y and x, and energy, equal fmpy's
    simulate_fmu at the same step, bit for bit."""
    import fmpy

    A = [[-1.0, 0.5], [-0.25, -3.0]]
    C = [1.0, 0.0, 0.5, 1.0, 1.0, 1.0]                     # flat, row-major
    raw = scenario(fmus, {"a": {"inputs": {"u[1]": 1.0, "u[2]": -0.5, "w": 0.25},
                                "parameters": {"A": A, "C": C, "x0[2]": 2.0,
                                               "D[3,1]": 0.75}}})
    res = run(raw, tmp_path)
    assert res.columns == ["a.y[1]", "a.y[2]", "a.y[3]", "a.x[1]", "a.x[2]", "a.xu[1,1]",
                           "a.xu[1,2]", "a.xu[2,1]", "a.xu[2,2]", "a.energy"]
    D = [0.0, 0.0, 0.0, 0.0, 0.75, -0.5]
    ref = fmpy.simulate_fmu(str(fmus["ss"]), stop_time=STOP, output_interval=1 / RATE,
                            start_values={"u": [1.0, -0.5], "w": 0.25,
                                          "A": [v for row in A for v in row], "C": C, "D": D,
                                          "x0": [1.0, 2.0]})
    assert len(ref) == res.data.shape[0] == int(STOP * RATE) + 1
    assert np.array_equal(res.time, ref["time"])
    for name in ("y", "x"):
        for j in range(ref[name].shape[1]):
            assert np.array_equal(res.column(f"a.{name}[{j + 1}]"), ref[name][:, j]), (name, j)
    for i in range(2):                      # a 2-D output: row-major, xu[i,j] = x[i] u[j]
        for j in range(2):
            assert np.array_equal(res.column(f"a.xu[{i + 1},{j + 1}]"), ref["xu"][:, i, j])
    assert np.array_equal(res.column("a.energy"), ref["energy"])
    assert not np.allclose(res.column("a.y[3]"), res.column("a.y[3]")[0])   # it moves
    assert "python" in res.loop and "array elements" in res.loop
    # asked for the compiled loop, which passes scalars only: the Python loop, saying why
    forced = run(raw, tmp_path / "compiled", loop="compiled")
    assert forced.loop.startswith("python: a is an FMI 3.0 FMU exchanging array elements")
    assert np.array_equal(forced.data, res.data)


def test_a_whole_connection_and_element_connections_between_two_instances(fmus, tmp_path):
    """a.x -> b.u whole (two arrays of shape [2]) is the two element connections; crossed
    element connections and a scalar fed from an element go where they say: both runs equal
    a Python model of the two instances, Gauss-Seidel, bit for bit."""
    source = {"inputs": {"u[1]": 1.0, "u[2]": -0.5, "w": 0.25}}
    whole = run(scenario(fmus, {"a": source, "b": {}},
                         ["a.x -> b.u", "a.energy -> b.w"]), tmp_path / "whole")
    elements = run(scenario(fmus, {"a": source, "b": {}},
                            ["a.x[1] -> b.u[1]", "a.x[2] -> b.u[2]", "a.energy -> b.w"]),
                   tmp_path / "elements")
    assert whole.columns == elements.columns and np.array_equal(whole.data, elements.data)
    crossed = run(scenario(fmus, {"a": source, "b": {}},
                           ["a.x[2] -> b.u[1]", "a.x[1] -> b.u[2]", "a.y[3] -> b.w"]),
                  tmp_path / "crossed")
    for res, feed in ((whole, lambda o: ([o["x[1]"], o["x[2]"]], o["energy"])),
                      (crossed, lambda o: ([o["x[2]"], o["x[1]"]], o["y[3]"]))):
        a, b = Model(), Model()
        a.u, a.w = [1.0, -0.5], 0.25
        b.u, b.w = feed(a.outputs())
        h = 1 / RATE
        rows = [[*a.outputs().values(), *b.outputs().values()]]
        for _ in range(int(STOP * RATE)):
            a.step(h)
            b.u, b.w = feed(a.outputs())
            b.step(h)
            rows.append([*a.outputs().values(), *b.outputs().values()])
        names = [f"{c}.{v}" for c in "ab" for v in Model().outputs()]
        want = np.array(rows)
        for k, name in enumerate(names):
            assert np.array_equal(res.column(name), want[:, k]), name
    assert not np.array_equal(whole.column("b.x[1]"), crossed.column("b.x[1]"))


def test_results_csv_names_2d_elements_in_quotes_and_reads_back(fmus, tmp_path):
    """A 2-D element's name holds a comma (a.xu[1,2]): results.csv quotes it, so that the
    header has one field per column and reads back as written."""
    import csv

    raw = scenario(fmus, {"a": {"inputs": {"u[1]": 1.0, "u[2]": 2.0}}}, stop_time=0.25,
                   record=["a.xu", "a.energy"])
    path = tmp_path / "arrays.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "out" / "results.csv").read_text()
    assert text.splitlines()[0] == ('time,"a.xu[1,1]","a.xu[1,2]","a.xu[2,1]","a.xu[2,2]",'
                                    'a.energy')
    rows = list(csv.reader(text.splitlines()))
    assert all(len(r) == 6 for r in rows)
    cols, data = results.read_csv(tmp_path / "out" / "results.csv")
    assert cols[1] == "a.xu[1,2]" and data[0, 2] == 1.0 * 2.0 and data[0, 3] == -1.0


def test_an_isolated_fmu_with_arrays_gives_the_same_bits(fmus, tmp_path):
    raw = scenario(fmus, {"a": {"inputs": {"u[1]": 1.0, "w": 0.25},
                                "parameters": {"A[2,2]": -3.0}}}, stop_time=0.25)
    here = run(raw, tmp_path / "here")
    raw["components"]["a"]["isolation"] = "process"
    there = run(raw, tmp_path / "there")
    assert here.columns == there.columns and np.array_equal(here.data, there.data)


def test_ecos_loads_the_fmu_with_arrays_and_binaries_and_gives_our_scalar_output(fmus,
                                                                               tmp_path):
    """ecos (ecospy) runs the FMU with arrays and Binary variables through an SSP of its
    scalar connectors (our export refuses arrays: SSP 1.0 connectors cannot describe them)
    and gives our energy to the bit. ecos ignores an SSP value bound to an FMI 3.0 input
    (measured: its run equals ours with w = 0, not with the 0.25 bound), so w keeps its
    start, 0."""
    import subprocess
    import sys

    ns = "".join(f' xmlns:{k}="{v}"' for k, v in ssp.NS.items())
    ssd = f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription version="1.0" name="ss"{ns}>
  <ssd:System name="ss"><ssd:Elements>
    <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/a.fmu">
      <ssd:Connectors>
        <ssd:Connector name="w" kind="input"><ssc:Real/></ssd:Connector>
        <ssd:Connector name="energy" kind="output"><ssc:Real/></ssd:Connector>
      </ssd:Connectors>
    </ssd:Component>
  </ssd:Elements></ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="1"/>
</ssd:SystemStructureDescription>
"""
    pkg = tmp_path / "ss.ssp"
    with zipfile.ZipFile(pkg, "w") as z:
        z.writestr("SystemStructure.ssd", ssd)
        z.write(fmus["ss"], "resources/a.fmu")
    out = tmp_path / "ecos.csv"
    proc = subprocess.run([sys.executable, "-m", "master.interop.external", "ecos", str(pkg),
                           str(out), "--step", repr(1 / 64), "--steps", "64"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    cols, data = results.read_csv(out)
    raw = {"name": "ss", "stop_time": 1.0, "rate_hz": 64, "algorithm": "jacobi",
           "components": {"a": {"fmu": str(fmus["ss"])}}, "record": ["a.energy"]}
    ours = run(raw, tmp_path / "ours")
    assert len(data) == len(ours.time) == 65
    assert np.array_equal(data[:, 1 + cols.index("a.energy")], ours.column("a.energy"))


def test_a_parameter_array_is_read_back(fmus, tmp_path):
    """Set whole, each element is read back: the values the FMU holds are those given."""
    raw = scenario(fmus, {"a": {"parameters": {"B": [[2.0, 0.0], [0.0, 2.0]]},
                                "inputs": {"u[1]": 1.0}}}, stop_time=1 / RATE)
    res = run(raw, tmp_path)
    model = Model(B=[[2.0, 0.0], [0.0, 2.0]])
    model.u = [1.0, 0.0]
    model.step(1 / RATE)
    assert res.column("a.x[1]")[-1] == model.outputs()["x[1]"]


def test_a_scalar_fmu_with_unused_binary_variables_runs_as_in_fmpy(tmp_path):
    """c_dahlquist3 with a Binary output and a Binary input declared (never called: no
    master needs them): it runs, its outputs are fmpy's bit for bit, and the Binary ones are
    neither recorded nor set."""
    import fmpy

    blobs = ('<Binary name="blob" valueReference="6" causality="output" '
             'variability="discrete" initial="calculated"/>\n    '
             '<Binary name="blob_in" valueReference="7" causality="input" '
             'variability="discrete"><Start value="00"/></Binary>\n  </ModelVariables>')
    fmu = rewrite_zip(build_dahlquist(tmp_path, fmi3=True), tmp_path / "blobs.fmu",
                      "modelDescription.xml",
                      lambda t: t.replace("</ModelVariables>", blobs))
    raw = {"name": "blobs", "stop_time": STOP, "rate_hz": RATE,
           "components": {"d": {"fmu": str(fmu), "inputs": {"u": 0.5},
                                "parameters": {"k": 2.0}}}}
    res = run(raw, tmp_path / "run")
    assert res.columns == ["d.x", "d.steps"]
    ref = fmpy.simulate_fmu(str(fmu), stop_time=STOP, output_interval=1 / RATE,
                            start_values={"u": 0.5, "k": 2.0})
    assert np.array_equal(res.column("d.x"), ref["x"])
    assert np.array_equal(res.column("d.steps"), ref["steps"])


# -- what is refused, before loading -------------------------------------------------------
@pytest.mark.parametrize("comps, connections, extra, problem", [
    ({"a": {}, "b": {}}, ["a.y -> b.u"], {},
     "connections[0]: a.y is an array of shape [3] and b.u is an array of shape [2]: a whole "
     "connection needs two arrays of the same shape"),
    ({"a": {}, "b": {}}, ["a.x -> b.u[1]"], {},
     "a.x is an array of shape [2] and b.u[1] is not a whole array"),
    ({"a": {}, "b": {}}, ["a.blob_out -> b.blob_in"], {},
     "connections[0]: a.blob_out is a Binary variable: this master does not exchange or "
     "record Binary values"),
    ({"a": {}}, [], {"record": ["a.y[1]", "a.blob_out"]},
     "record: a.blob_out is a Binary variable"),
    ({"a": {"inputs": {"blob_in": 1}}}, [], {},
     "components.a.inputs.blob_in: a Binary input cannot be given a value"),
    ({"a": {"parameters": {"A": [1.0, 2.0, 3.0]}}}, [], {},
     "components.a.parameters.A: is an array of shape [2,2]: expected 4 values"),
    ({"a": {"parameters": {"A": [[1.0, 2.0], [3.0, "x"]]}}}, [], {},
     "components.a.parameters.A: element 4 of 4: expected a finite number instead of 'x'"),
    ({"a": {"parameters": {"A": 1.0}}}, [], {},
     "components.a.parameters.A: is an array of shape [2,2]: expected a list of its 4 values"),
    ({"a": {"parameters": {"A": [[1.0, 0.0], [0.0, 1.0]], "A[1,2]": 3.0}}}, [], {},
     "components.a.parameters.A: is given whole and by element (A[1,2])"),
    ({"a": {"parameters": {"n": 3}}}, [], {},
     "components.a.parameters.n: is a structural parameter (it sets array sizes)"),
    ({"a": {"parameters": {"A[3,1]": 1.0}}}, [], {},
     "components.a.parameters.A[3,1]: FMU c_statespace3.fmu has no such variable (A is an "
     "array of shape [2,2]: its elements are A[1,1] to A[2,2], 1-based)"),
    ({"a": {}, "b": {}}, ["a.y[0] -> b.w"], {},
     "connections[0]: a has no variable 'y[0]' (y is an array of shape [3]: its elements are "
     "y[1] to y[3], 1-based)"),
    ({"a": {"inputs": {"u": 1.0}}}, [], {},
     "components.a.inputs.u: is an array input: give its elements values"),
])
def test_what_an_fmu_with_arrays_and_binary_variables_cannot_do_is_refused(
        fmus, tmp_path, comps, connections, extra, problem):
    msg = refused(scenario(fmus, comps, connections, **extra), tmp_path)
    assert problem in msg, msg


def test_a_refusal_is_one_line_with_exit_code_2_and_no_traceback(fmus, tmp_path):
    raw = scenario(fmus, {"a": {}, "b": {}}, ["a.blob_out -> b.blob_in"])
    path = tmp_path / "arrays.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if "Binary" in ln]   # one per variable
    assert len(lines) == 2, proc.stderr
    assert "connections[0]: a.blob_out is a Binary variable" in lines[0], proc.stderr
    assert "connections[0]: b.blob_in is a Binary variable" in lines[1], proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "out").exists()


def test_an_ssp_export_of_arrays_is_refused(fmus, tmp_path):
    sc = S.from_dict(scenario(fmus, {"a": {}}), tmp_path / "arrays.yaml")
    with pytest.raises(S.ScenarioError, match="array variables .*SSP 1.0"):
        ssp.export(sc, tmp_path / "arrays.ssp")
    assert not (tmp_path / "arrays.ssp").exists()


# -- clocks and Scheduled Execution --------------------------------------------------------
SCHEDULED = ("it offers Scheduled Execution only, no co-simulation interface: this master "
             "runs co-simulation FMUs and does not implement Scheduled Execution")
CLOCKED = ("it has clocks (tick) and clocked variables (count): this master does not "
           "implement FMI 3.0 clocks")


def _clocked_cosim(fmus, tmp: Path) -> Path:
    """c_scheduled3 with a co-simulation interface instead: clocks in co-simulation."""
    return rewrite_zip(fmus["sched"], tmp / "clocked_cs.fmu", "modelDescription.xml",
                       lambda text: text.replace("<ScheduledExecution", "<CoSimulation"))


def test_scheduled_execution_only_and_clocks_are_refused_by_run_and_inspect(fmus, tmp_path):
    for fmu, why in ((fmus["sched"], SCHEDULED), (_clocked_cosim(fmus, tmp_path), CLOCKED)):
        proc = run_cli("inspect", str(fmu))
        assert proc.returncode == 0, proc.stderr
        assert f"this master cannot run it: {why}" in " ".join(proc.stdout.split()), proc.stdout
        info = json.loads(run_cli("inspect", "--json", str(fmu)).stdout)
        assert info["runs_here"] is False and info["why_not"].startswith(why)
        raw = {"name": "c", "stop_time": 0.1, "components": {"c": {"fmu": str(fmu)}}}
        msg = refused(raw, tmp_path)
        assert f"components.c.fmu: {fmu.name}: {why}" in msg, msg
    assert "model exchange only" not in SCHEDULED


def test_inspect_shows_arrays_with_their_shape_and_runs_them(fmus, tmp_path):
    proc = run_cli("inspect", str(fmus["ss"]))
    assert proc.returncode == 0 and "this master can run it" in proc.stdout, proc.stdout
    assert "Float64[2,2]" in proc.stdout and "Binary" in proc.stdout
    info = json.loads(run_cli("inspect", "--json", str(fmus["ss"])).stdout)
    assert info["runs_here"] is True and info["why_not"] is None
    shapes = {v["name"]: v["shape"] for v in info["variables"]}
    assert shapes["A"] == [2, 2] and shapes["C"] == [3, 2] and shapes["y"] == [3]
    assert shapes["energy"] is None


def test_an_array_sized_by_a_variable_that_may_change_is_refused(fmus, tmp_path):
    """A Dimension naming a plain parameter (not structural, not a constant): its size is
    not known before loading, so the FMU is refused (inspect and run) naming the array."""
    bad = rewrite_zip(fmus["ss"], tmp_path / "bad.fmu", "modelDescription.xml",
                      lambda t: t.replace('causality="structuralParameter"',
                                          'causality="parameter"'))
    info = json.loads(run_cli("inspect", "--json", str(bad)).stdout)
    assert info["runs_here"] is False
    assert "the size of its array variable A is the value reference 1, which is not a " \
           "structural parameter or a constant" in info["why_not"]
    raw = {"name": "b", "stop_time": 0.1, "components": {"b": {"fmu": str(bad)}}}
    assert "array variable A" in refused(raw, tmp_path)


def test_the_fmu_is_valid_for_fmpy(fmus):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus["ss"])) == []
    with zipfile.ZipFile(fmus["ss"]) as z:
        assert "structuralParameter" in z.read("modelDescription.xml").decode()
