"""CSV series inputs as fmpy treats them (issue 25, item 4): the same file given to this
master (``components.<c>.inputs.<var>: {file, column}``) and to
``fmpy.simulate_fmu(input=fmpy.util.read_csv(file))`` on the same FMU, step and stop gives
the same output rows, bit for bit.

The FMU is tests/c_fmu/c_steps.c: its Real (continuous and discrete), Integer and Boolean
inputs are copied to outputs and summed over the steps, so what was applied in
initialisation and at each step shows in the rows. The files have repeated time rows (step
changes, on a tick, between ticks, at the first row, three rows at one time), start after
the run's start or before it, and end before its stop: before this change the master
refused each of them ("must increase strictly", "the series covers ... not the run's").
"""
from __future__ import annotations

import numpy as np
import pytest
import yaml

from master.cosim import engine
from master.cosim import scenario as S

from c_fmus import _build
from conftest import run_cli

OUTPUTS = ("y_u", "y_ud", "int_u", "int_ud", "y_k", "sum_k", "n_b", "y_b")
#: scenario input -> its interpolation (fmpy's: continuous Reals linear, the rest held)
INPUTS = {"u": "linear", "ud": "hold", "k": "hold", "b": "hold"}

#: step changes on a tick (0.5) and between ticks (0.8), one at the first row's time (0),
#: the last row (1.25) before the stop (2)
JUMPS = """time,u,ud,k,b
0,0,0,0,0
0,1,1,1,1
0.5,2,2,2,1
0.5,5,5,-3,0
0.8,4,4,4,1
0.8,-1,-1,7,0
1.25,3,3,3,1
"""
#: starts after the run's start, with a step change at its first row, off the grid
LATE = """time,u,ud,k,b
0.3,2,2,2,1
0.3,-2,-2,-5,0
0.75,1,1,1,1
1.5,6,6,6,0
"""
#: rows before the run's start, a step change at the start (initialisation takes the value
#: before it, the first step the value after) and three rows at 0.5 (the last applies)
BEFORE = """time,u,ud,k,b
-1,0,0,0,0
0,0.5,0.5,0,0
0,5,5,5,1
0.5,1,1,1,1
0.5,7,7,7,0
0.5,3,3,-2,1
1,2,2,2,0
"""
#: only step changes (the file covers the run): what "must increase strictly" refused
REPEATS = """time,u,ud,k,b
0,1,1,1,1
0.5,2,2,2,1
0.5,5,5,-3,0
2,3,3,3,1
"""
#: only an early end (no repeated time): what "the series covers ..." refused
SHORT = """time,u,ud,k,b
0,1,1,1,1
0.6,2,2,2,0
1,4,4,-1,1
"""
#: one row: a constant (fmpy 0.3.32 fails on a one-row file for a discrete input, so u only)
ONE = """time,u
0.7,1.5
"""


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return _build(tmp_path_factory.mktemp("c_steps"), "c_steps")


def scenario(fmu, csv: str, stop: float, rate: float, inputs=None) -> dict:
    return {"name": "steps", "stop_time": stop, "rate_hz": rate,
            "components": {"s": {"fmu": str(fmu), "inputs": inputs or {
                v: {"file": csv, "column": v, "interpolation": how}
                for v, how in INPUTS.items()}}}}


def ours(fmu, tmp_path, csv: str, stop: float, rate: float) -> tuple[list[str], np.ndarray]:
    raw = scenario(fmu, csv, stop, rate)
    columns = (tmp_path / csv).read_text().splitlines()[0].split(",")
    raw["components"]["s"]["inputs"] = {k: v for k, v in raw["components"]["s"]["inputs"].items()
                                        if k in columns}   # the others keep their start
    sc = S.from_dict(raw, tmp_path / "steps.yaml")
    res = engine.run(sc, engine.make_instances(sc, "fmu", unpack_root=tmp_path))
    assert res.completed, res.reason
    return res.columns, res.data


def theirs(fmu, path, stop: float, rate: float) -> np.ndarray:
    """fmpy on the same file, as its command line's --input-file reads it."""
    import fmpy
    from fmpy.util import read_csv

    return fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=1.0 / rate,
                             input=read_csv(path), output=list(OUTPUTS))


def compare(fmu, tmp_path, text: str, stop: float, rate: float, exact=OUTPUTS):
    (tmp_path / "in.csv").write_text(text)
    cols, data = ours(fmu, tmp_path, "in.csv", stop, rate)
    ref = theirs(fmu, tmp_path / "in.csv", stop, rate)
    assert data.shape[0] == len(ref) == round(stop * rate) + 1
    for name in OUTPUTS:
        mine, want = data[:, 1 + cols.index(f"s.{name}")], ref[name].astype(float)
        if name in exact:
            assert np.array_equal(mine, want), (name, mine, want)
        else:
            np.testing.assert_allclose(mine, want, rtol=1e-12, atol=1e-15, err_msg=name)
    return cols, data


@pytest.mark.parametrize("text", [JUMPS, LATE, BEFORE, REPEATS, SHORT, ONE],
                         ids=["jumps", "late", "before", "repeats", "short", "one-row"])
def test_every_row_is_fmpys_to_the_bit(fmu, tmp_path, text):
    """Step 1/8 s: both masters' communication points are exact, so every output is the
    same double (Integer, Boolean too), the first row (initialisation) included."""
    compare(fmu, tmp_path, text, 2.0, 8.0)


def test_the_conventions_in_figures(fmu, tmp_path):
    """What the rows of JUMPS say, written out: y_* at t_(n+1) is the input applied from
    t_n. The jump at the first row's time applies from the second step (fmpy holds the
    first row up to its time); at 0.5 the step from 0.5 takes the value after the jump;
    the jump at 0.8 shows from the tick after it; past 1.25 the last row holds."""
    cols, data = compare(fmu, tmp_path, JUMPS, 2.0, 8.0)
    y_k = data[:, 1 + cols.index("s.y_k")]
    # row m (t = m / 8) shows the value applied from t = (m - 1) / 8; row 0 initialisation's
    assert list(y_k[:12]) == [0, 0, 1, 1, 1, -3, -3, -3, 7, 7, 7, 3]
    assert np.all(y_k[11:] == 3)
    y_u = data[:, 1 + cols.index("s.y_u")]
    assert list(y_u[:6]) == [0.0, 0.0, 1.25, 1.5, 1.75, 5.0] and np.all(y_u[11:] == 3.0)
    assert list(data[:12, 1 + cols.index("s.y_b")]) == [0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1]


def test_a_step_that_is_not_a_power_of_two(fmu, tmp_path):
    """Step 0.1 s with changes at 0.3 and 0.7: fmpy's points are n * 0.1 (3 * 0.1 is
    0.30000000000000004), ours n / 10, and fmpy compares times with math.isclose; the held
    inputs agree exactly, the interpolated and summed ones to rounding."""
    text = """time,u,ud,k,b
0,0,0,0,0
0.3,1,1,1,0
0.3,4,4,4,1
0.7,2,2,2,1
0.7,-6,-6,-6,0
0.9,1,1,1,1
"""
    compare(fmu, tmp_path, text, 1.5, 10.0, exact=("y_ud", "y_k", "sum_k", "n_b", "y_b"))


def test_the_sampler_is_fmpys_interpolate():
    """series_samples' core against fmpy's Input.interpolate itself on random series with
    repeated and nearly repeated times, at the rows' times, next to them and in between,
    for both kinds and both sides of an event: the same double every time."""
    from fmpy.simulation import Input

    rng = np.random.default_rng(25)
    grid = [-0.5, 0.0, 0.1, 0.3, 0.5, 0.5 + 1e-12, 0.8, 1.0, 1.3]
    for _ in range(200):
        t = np.sort(rng.choice(grid, size=rng.integers(1, 8)))
        v = rng.normal(size=len(t))
        at = np.concatenate([t, t + 1e-11, t - 1e-11, rng.uniform(-1, 2, 10),
                             [0.30000000000000004]])
        for hold in (False, True):
            for after in (False, True):
                mine = S._fmpy_input(t, v, at, hold, after)
                want = [np.ravel(Input.interpolate(float(x), t, v[None, :], discrete=hold,
                                                   after_event=after)[0])[0] for x in at]
                assert np.array_equal(mine, want), (t, v, hold, after)


@pytest.mark.parametrize("text, inputs, problem", [
    ("time,c\n0,1\n0.5,2\n0.4,3\n", {"u": {"file": "x.csv", "column": "c"}},
     "'time' column must not decrease (0.5 then 0.4 s on rows 3 and 4"),
    ("time,c\n0,1\n0.5,0.5\n", {"b": {"file": "x.csv", "column": "c", "interpolation": "hold"}},
     "Boolean input: expected 0 or 1 in 'c'"),
    ("time,c\n0,1\n0.5,1.5\n", {"k": {"file": "x.csv", "column": "c", "interpolation": "hold"}},
     "Integer input: expected whole numbers in 'c'"),
    ("time,c\n0,1\n", {"ud": {"file": "x.csv", "column": "c"}},
     "inputs.ud.interpolation: discrete Real input: expected 'hold'"),
    ("time,c\n0,1\n", {"k": {"file": "x.csv", "column": "c"}},
     "inputs.k.interpolation: Integer input: expected 'hold'"),
])
def test_what_fmpy_would_take_silently_is_refused(fmu, tmp_path, text, inputs, problem):
    """A decreasing time (fmpy's search assumes sorted times), a Boolean other than 0 or 1
    or a fractional Integer (fmpy truncates them), a linear discrete input (fmpy holds
    it): one line naming the key, exit 2, nothing run."""
    (tmp_path / "x.csv").write_text(text)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(scenario(fmu, "x.csv", 1.0, 10.0, inputs)))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and problem in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
