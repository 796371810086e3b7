"""The kernels' machine code loaded without numba (orthoglide.native) against numba's own
dispatchers: every kernel bit for bit on random arguments, the same exception on the
error path, every shipped scenario's results bit for bit, a run that loads neither numba
nor scipy, and the refusals (a wrong argument, a source that changed, a strict choice
that cannot be honoured)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO, SCENARIOS
from master.cosim import scenario
from orthoglide import kernel_api, kernels, native
from orthoglide.params import Params

SHIPPED = [p for p in sorted(SCENARIOS.glob("*.yaml"))
           if not {"grid", "factors"} & set(scenario.read_yaml(p))]


@pytest.fixture(scope="module")
def machine_code():
    return native.load()


def _arguments(rng, name: str, args: list[str]):
    """Random arguments for kernel ``name``, by the names of its parameters: floats in
    [-0.05, 0.05] (+0.31 for z, a pose's height), 4 substeps, the parameter vector for
    ``p``, a perturbed pose and velocity for ``state``, zeros for the vectors a kernel
    writes (``integral``, ``joints``, ``out``)."""
    import inspect

    names = list(inspect.signature(getattr(kernels, name).py_func).parameters)
    assert len(names) == len(args), name
    out = []
    for param, kind in zip(names, args):
        if kind == "int64":
            out.append(4)
        elif kind == "f":
            out.append(float(rng.uniform(-0.05, 0.05)) + (0.31 if param == "z" else 0.0))
        elif param == "p":
            out.append(Params().to_array())
        elif param == "state":
            out.append(np.array([0.01, -0.02, 0.31, 0.01, 0.02, -0.01])
                       + rng.uniform(-1e-3, 1e-3, 6))
        else:
            assert param in ("integral", "joints", "out"), (name, param)
            out.append(np.zeros(3 if param == "integral" else 6))
    return out


def test_every_kernel_gives_numbas_results_bit_for_bit(machine_code):
    import json

    manifest = json.loads((native.folder() / "manifest.json").read_text())
    rng = np.random.default_rng(7)
    for name in native.KERNELS:
        entry = manifest["entries"][name]
        for _ in range(50):
            args = _arguments(rng, name, entry["args"])
            mine = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
            want = getattr(kernels, name)(*args)
            got = machine_code[name](*mine)
            assert got == want, (name, got, want)
            assert type(got) is type(want)
            for a, b in zip(args, mine):        # what a kernel writes in place
                if isinstance(a, np.ndarray):
                    assert np.array_equal(a, b, equal_nan=True), name


def test_every_compiled_step_gives_numbas_results_bit_for_bit(machine_code):
    """Each component's step, initialised from its start values, then stepped 200 times on
    random inputs near them: the machine code and numba write the same states and outputs
    and return the same statuses."""
    from orthoglide import interface, layout, steps

    rng = np.random.default_rng(11)
    for kind, entry in layout.ENTRIES.items():
        variables = interface.VARIABLES[kind]
        p = np.array([float(v.choices.index(v.start)) if v.type == "String" else float(v.start)
                      for v in variables if v.causality == "parameter"])
        u0 = np.array([float(v.start) for v in variables if v.causality == "input"] or [0.0])
        n_y = max(1, len([v for v in variables if v.causality == "output"]))
        runs = []
        seed = int(rng.integers(2 ** 31))
        for fn in (getattr(steps, entry), machine_code[f"step_{entry}"]):
            r = np.random.default_rng(seed)
            x, y, u = np.zeros(layout.N_STATE[entry]), np.zeros(n_y), u0.copy()
            out = [fn(layout.INIT, p, x, u, y, 0.0, 0.0)]
            for n in range(200):
                u[:] = u0 + r.normal(0.0, 1e-3, u0.shape)
                if kind == "vision_ctc":
                    u[12] = n * 0.0025            # t_frame: a frame per step
                out.append(fn(layout.STEP, p, x, u, y, n * 0.0025, 0.0025))
                out.append(y.copy())
            runs.append((out, x))
        (a, xa), (b, xb) = runs
        assert a[0] == b[0] == 0, kind
        assert all(np.array_equal(i, j) if isinstance(i, np.ndarray) else i == j
                   for i, j in zip(a, b)), kind
        assert np.array_equal(xa, xb, equal_nan=True), kind


def test_a_kernel_that_raises_raises_numbas_exception(machine_code):
    p = Params().to_array()
    with pytest.raises(ZeroDivisionError) as want:
        kernels._dinv_rows(0.0, 0.0, 0.31, 0.0, 0.3, 0.3, p)
    with pytest.raises(ZeroDivisionError) as got:
        machine_code["_dinv_rows"](0.0, 0.0, 0.31, 0.0, 0.3, 0.3, p)
    assert str(got.value) == str(want.value)
    # and the next call is clean
    assert machine_code["_dinv_rows"](0.0, 0.0, 0.31, 0.1, 0.3, 0.3, p) == \
        kernels._dinv_rows(0.0, 0.0, 0.31, 0.1, 0.3, 0.3, p)


def test_a_wrong_argument_is_refused_not_read_as_memory(machine_code):
    fkm = machine_code["fkm"]
    with pytest.raises(TypeError, match="argument 3 must be a writeable C-contiguous 1-D float64"):
        fkm(0.0, 0.0, 0.0, np.zeros(23, dtype=np.float32))
    with pytest.raises(TypeError, match="argument 3"):
        fkm(0.0, 0.0, 0.0, list(Params().to_array()))
    frozen = Params().to_array()
    frozen.flags.writeable = False
    with pytest.raises(TypeError, match="writeable"):
        fkm(0.0, 0.0, 0.0, frozen)
    with pytest.raises(TypeError, match="takes 4 arguments, 3 given"):
        fkm(0.0, 0.0, 0.0)


def test_machine_code_of_another_source_text_is_not_loaded(tmp_path, monkeypatch):
    pkg = tmp_path / "orthoglide"
    shutil.copytree(Path(native.__file__).parent, pkg,
                    ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(native, "_PACKAGE_DIR", pkg)
    assert native.folder() == native.folder()
    same = native.folder()
    (pkg / "kernels.py").write_text((pkg / "kernels.py").read_text() + "\n# edited\n")
    assert native.folder() != same
    with pytest.raises(native.NativeError, match="no machine code built yet"):
        native.load()


def test_a_strict_choice_that_cannot_be_honoured_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setattr(kernel_api, "_ORIGIN", [])
    monkeypatch.setenv("ORTHOGLIDE_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv(kernel_api.ENV, "native")
    with pytest.raises(native.NativeError, match="ORTHOGLIDE_KERNELS=native: no machine code"):
        kernel_api._choose("numba")
    monkeypatch.setenv(kernel_api.ENV, "fast")
    with pytest.raises(ValueError, match="ORTHOGLIDE_KERNELS: 'fast': expected auto, native"):
        kernel_api._choose("native")


_RUN_ALL = r'''
import sys, numpy as np
from pathlib import Path
from master.cosim import scenario
from master.cosim.pipeline import simulate
from orthoglide import kernel_api
arrays = {}
for path in sys.argv[3:]:
    res = simulate(scenario.load(Path(path)), "in-process")
    arrays[Path(path).stem] = res.data
square = scenario.load(Path(sys.argv[3]).with_name("square.yaml"))
arrays["square, FMU mode"] = simulate(square.with_flavour("pythonfmu"), "fmu",
                                      Path(sys.argv[2])).data
arrays["square, native FMUs"] = simulate(square, "fmu", Path(sys.argv[2])).data
np.savez(sys.argv[1], **arrays)
print(kernel_api.origin())
print(sorted(m for m in ("numba", "scipy") if m in sys.modules))
'''


def _run_all(out: Path, fmu_dir: Path, kernels_env: str) -> list[str]:
    env = {**os.environ, kernel_api.ENV: kernels_env}
    done = subprocess.run([sys.executable, "-c", _RUN_ALL, str(out), str(fmu_dir),
                           *map(str, SHIPPED)],
                          capture_output=True, text=True, cwd=REPO, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip().splitlines()[-2:]


@pytest.mark.slow
def test_every_shipped_scenario_gives_numbas_results_bit_for_bit_and_loads_no_numba(
        tmp_path, fmu_dir):
    """In-process, and the square in FMU mode too (our pythonfmu FMUs' Python on the
    machine code; the standalone FMUs, which need neither)."""
    origin, modules = _run_all(tmp_path / "native.npz", fmu_dir, "native")
    assert origin == "native"
    assert modules == "[]", f"a run on the machine code imported {modules}"
    origin, modules = _run_all(tmp_path / "numba.npz", fmu_dir, "numba")
    assert origin.startswith("numba"), origin
    a, b = np.load(tmp_path / "native.npz"), np.load(tmp_path / "numba.npz")
    assert sorted(a.files) == sorted([p.stem for p in SHIPPED] + ["square, FMU mode",
                                                                   "square, native FMUs"])
    for name in a.files:
        assert np.array_equal(a[name], b[name], equal_nan=True), name


@pytest.mark.slow
def test_damaged_machine_code_is_refused_and_built_again(tmp_path, monkeypatch):
    """An object file whose bytes changed (a disk error, a partial copy) is not linked
    (linking it would crash the process): load says so, and build writes it again."""
    monkeypatch.setenv("ORTHOGLIDE_CACHE_DIR", str(tmp_path))
    # integers where floats go compile another signature; the wrappers keep the floats
    kernels.inverse_dynamics(0, 0, 0.31, 0, 0, 0, 0, 0, 0, Params().to_array())
    target = native.build()
    good = native.load()
    assert good["fkm"](0.011, 0.0, 0.0, Params().to_array()) == \
        kernels.fkm(0.011, 0.0, 0.0, Params().to_array())
    (target / "fkm.o").write_bytes(b"\0garbage" * 64)
    with pytest.raises(native.NativeError, match=r"damaged \(fkm.o does not match its hash\)"):
        native.load()
    (target / "manifest.json").write_text("{not json")
    with pytest.raises(native.NativeError, match="damaged"):
        native.load()
    assert native.build() == target
    again = native.load()
    p = Params().to_array()
    assert again["fkm"](0.01, 0.02, 0.03, p) == good["fkm"](0.01, 0.02, 0.03, p)


def test_calls_from_many_threads_at_once_get_their_own_results(machine_code):
    """The kernels' buffers are shared: calls from threads at once (as libcosim steps
    FMUs) must not mix their arguments or results."""
    from concurrent.futures import ThreadPoolExecutor

    p = Params().to_array()
    points = [(0.001 * i, -0.0005 * i, 0.0002 * i) for i in range(2000)]
    want = [kernels.fkm(*q, p) for q in points]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)          # threads switch between any two bytecodes
    try:
        with ThreadPoolExecutor(8) as pool:
            got = list(pool.map(lambda q: machine_code["fkm"](*q, p), points))
    finally:
        sys.setswitchinterval(interval)
    assert got == want
