"""The standalone FMUs (master.library.native): FMI 2.0 and 3.0, the compiled steps with a C
FMI layer and no Python inside, checked by other tools (fmpy's validation and simulator, a
C host, a bare virtual environment, an ELF reader) and against the other flavours."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from master.cosim import scenario as S
from master.cosim.pipeline import simulate
from master.library import native
from orthoglide import interface

from conftest import REPO, SCENARIOS, run_cli

FLAVOURS = list(native.FLAVOURS)
PAIRS = [(k, f) for k in native.KINDS for f in FLAVOURS]


@pytest.fixture(scope="session")
def native_fmus(fmu_dir) -> dict:
    """Every standalone FMU, built (or found up to date) beside the pythonfmu ones."""
    return {(k, f): native.build(k, fmu_dir, f)[0] for k, f in PAIRS}


@pytest.mark.parametrize("kind,flavour", PAIRS)
def test_each_standalone_fmu_passes_fmpys_validation(native_fmus, kind, flavour):
    path = native_fmus[kind, flavour]
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == native.FLAVOURS[flavour]
    assert md.coSimulation.canBeInstantiatedOnlyOncePerProcess is False
    # the same variables, types, units, ranges and start values as the kind declares
    declared = {v.name: v for v in interface.VARIABLES[kind]}
    got = {v.name: v for v in md.modelVariables if v.name != "time"}
    assert list(got) == list(declared)
    types = {"Real": ("Real", "Float64"), "Integer": ("Integer", "Int32"),
             "String": ("String",)}
    for name, v in declared.items():
        g = got[name]
        assert g.causality == v.causality and g.type in types[v.type], name
        if v.type == "Real":
            assert (g.unit or "") == (v.unit if v.unit not in ("",) else ""), name
        if v.causality != "output":
            want = v.start if v.type == "String" else float(v.start)
            have = g.start if v.type == "String" else float(g.start)
            assert have == want, name
        for bound in ("min", "max"):
            if getattr(v, bound) is not None:
                assert float(getattr(g, bound)) == float(getattr(v, bound)), (name, bound)


def _needed(so: Path) -> list[str]:
    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    with open(so, "rb") as f:
        elf = ELFFile(f)
        for section in elf.iter_sections():
            if isinstance(section, DynamicSection):
                return sorted(tag.needed for tag in section.iter_tags()
                              if tag.entry.d_tag == "DT_NEEDED")
    return []


@pytest.mark.parametrize("kind,flavour", PAIRS)
def test_the_library_needs_no_python(native_fmus, kind, flavour, tmp_path):
    """Its dynamic section names the C library and libm only (no libpython), and it
    exports the FMI functions and nothing of the step's or numba's."""
    from elftools.elf.elffile import ELFFile

    with zipfile.ZipFile(native_fmus[kind, flavour]) as z:
        so = [n for n in z.namelist() if n.startswith("binaries/") and n.endswith(".so")]
        assert len(so) == 1
        z.extract(so[0], tmp_path)
    path = tmp_path / so[0]
    needed = _needed(path)
    assert set(needed) <= {"libc.so.6", "libm.so.6", "ld-linux-x86-64.so.2"}, needed
    assert not any("python" in n for n in needed)
    with open(path, "rb") as f:
        dynsym = ELFFile(f).get_section_by_name(".dynsym")
        exported = {s.name for s in dynsym.iter_symbols()
                    if s["st_shndx"] != "SHN_UNDEF" and s.name}
    prefix = "fmi2" if flavour == "native" else "fmi3"
    assert exported and all(n.startswith(prefix) for n in exported), exported - {
        n for n in exported if n.startswith(prefix)}


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_the_c_layer_compiles_without_warnings(tmp_path, monkeypatch, flavour):
    """The shared FMI layer and the generated model code, built with -Wall: the compiler
    says nothing (the build keeps going on a warning, so only this test hears it)."""
    said = []
    run = subprocess.run

    def listening(cmd, **kwargs):
        proc = run(cmd, **kwargs)
        if "-shared" in cmd:
            said.append(proc.stderr)
        return proc

    monkeypatch.setattr(subprocess, "run", listening)
    native.build("camera_image", tmp_path, flavour, force=True)
    assert said and not any(text.strip() for text in said), said


@pytest.mark.skipif(shutil.which("objdump") is None, reason="objdump not on the PATH")
@pytest.mark.parametrize("kind", ["plant", "camera_image"])
def test_the_code_is_for_a_generic_cpu(native_fmus, tmp_path, kind):
    """No AVX or FMA instruction: the step's code is for any x86-64, not this machine (the
    image camera's loops over pixels are where a compiler would vectorise)."""
    lib = f"binaries/linux64/{native.identifier(kind)}.so"
    with zipfile.ZipFile(native_fmus[kind, "native"]) as z:
        z.extract(lib, tmp_path)
    text = subprocess.run(["objdump", "-d", str(tmp_path / lib)],
                          capture_output=True, text=True).stdout
    assert "sqrtsd" in text                          # the step is there
    assert not any(w in text for w in ("ymm", "vfmadd", "vaddsd", "vmulsd"))


@pytest.mark.parametrize("kind,flavour", PAIRS)
def test_each_standalone_fmu_runs_alone_in_fmpy(native_fmus, kind, flavour):
    """fmpy's own simulate_fmu (its master, not ours) runs every FMU alone for 50 ms, on
    its start values, and gets what the component gives."""
    res = simulate_fmu(str(native_fmus[kind, flavour]), stop_time=0.05,
                       output_interval=0.0025, fmi_type="CoSimulation")
    assert len(res) == 21                             # 50 ms of 2.5 ms steps
    assert all(np.isfinite(res[name]).all() for name in res.dtype.names[1:])


def _drive_component(kind: str, n: int, h: float) -> dict:
    from orthoglide.components import KINDS

    obj = KINDS[kind]()
    obj.initialize()
    for k in range(n):
        obj.step(k * h, h)
    return {v.name: getattr(obj, v.name) for v in obj.variables("output") if v.type == "Real"}


@pytest.mark.parametrize("kind", native.KINDS)
def test_a_c_host_runs_each_fmu_fifty_times(native_fmus, kind, tmp_path):
    """A master that is not Python (tests/c_fmu/host.c, compiled here) loads the FMI 2.0
    FMU, runs it 100 steps in 50 processes one after the other; each ends with exit code 0
    and the outputs of the component driven in Python, bit for bit."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on the PATH for the host")
    host = tmp_path / "host"
    proc = subprocess.run([cc, "-O2", "-o", str(host), str(REPO / "tests/c_fmu/host.c"),
                           f"-I{native.fmi_headers()}", "-ldl"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    path = native_fmus[kind, "native"]
    unzipped = extract(str(path), str(tmp_path / "fmu"))
    md = read_model_description(str(path))
    want = _drive_component(kind, 100, 0.0025) if kind != "plant" else None
    by_vr = {v.valueReference: v.name for v in md.modelVariables}
    for _ in range(50):
        proc = subprocess.run([str(host), unzipped, md.coSimulation.modelIdentifier, md.guid,
                               "100", "0.0025"], capture_output=True, text=True, timeout=60)
        if kind == "plant":                     # it falls under gravity with no force
            assert proc.returncode == 0 or "outside the workspace" in proc.stderr, proc.stderr
            continue
        assert proc.returncode == 0, (proc.returncode, proc.stderr[-500:])
    if want:
        got = {by_vr[int(a)]: float(b) for a, b in
               (line.split() for line in proc.stdout.splitlines())}
        for name, value in want.items():
            assert got[name] == float(value), name


@pytest.mark.slow
def test_fmpy_processes_end_without_an_abort(native_fmus, fmu_dir):
    """`fmpy simulate`, the command, on every standalone FMU, in 5 processes each, one
    after the other: each ends with exit code 0 (`python -m master.library.native
    --processes 50` runs 50 of every one: the closing note's figure)."""
    found = native.processes(native.KINDS, FLAVOURS, 5, fmu_dir, report=lambda text: None)
    assert len(found) == len(PAIRS)
    assert all(codes == {0: 5} for codes in found.values()), found


@pytest.mark.slow
def test_each_fmu_runs_in_a_venv_with_only_fmpy(native_fmus, tmp_path):
    """A fresh virtual environment with fmpy and its dependencies only (no numba, no
    llvmlite, not this project) validates and runs every standalone FMU."""
    venv = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    proc = subprocess.run([str(py), "-m", "pip", "install", "--quiet", "fmpy"],
                          capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.skip(f"fmpy could not be installed in a fresh venv: {proc.stderr[-300:]}")
    script = tmp_path / "check.py"
    script.write_text(
        "import importlib.util, sys\n"
        "from fmpy import simulate_fmu\n"
        "from fmpy.validation import validate_fmu\n"
        "assert not any(importlib.util.find_spec(m) for m in ('numba', 'llvmlite', "
        "'orthoglide', 'master', 'pythonfmu')), 'not a bare venv'\n"
        "for path in sys.argv[1:]:\n"
        "    assert validate_fmu(path) == [], path\n"
        "    r = simulate_fmu(path, stop_time=0.05, output_interval=0.0025)\n"
        "    print(path, len(r))\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    proc = subprocess.run([str(py), str(script), *map(str, native_fmus.values())],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert len(proc.stdout.splitlines()) == len(native_fmus)


def _shipped():
    return [p for p in sorted(SCENARIOS.glob("*.yaml"))
            if not {"grid", "factors"} & set(S.read_yaml(p))]


@pytest.mark.parametrize("path", _shipped(), ids=lambda p: p.stem)
def test_every_scenario_gives_the_same_bits_in_every_flavour_and_mode(path, fmu_dir):
    """Standalone FMI 2.0 and 3.0 FMUs, pythonfmu FMUs, and the in-process mode (the
    compiled loop and the Python loop): one result, to the last bit."""
    sc = S.load(path)
    ref = simulate(sc, "in-process", loop="python")
    assert ref.completed, ref.reason
    runs = [simulate(sc, "in-process", loop="compiled")]
    for flavour in ("native", "native-fmi3", "pythonfmu"):
        runs.append(simulate(sc.with_flavour(flavour), "fmu"))
    for r in runs:
        assert r.columns == ref.columns
        assert np.array_equal(r.data, ref.data), (r.mode, r.loop)
        assert r.data.tobytes() == ref.data.tobytes()      # the signs of zeros too
    assert runs[0].loop == "compiled"


@pytest.mark.parametrize("flavour", FLAVOURS + ["pythonfmu", "in-process"])
def test_a_plant_that_leaves_the_workspace_fails_with_its_reason(tmp_path, flavour):
    """With its force saturated at 1 N the plant falls out of the workspace: the run
    stops naming the plant and where it went, with the rows so far (exit code 1)."""
    import json

    import yaml

    raw = S.read_raw(SCENARIOS / "square_single_axis.yaml")
    raw["components"]["controller"]["parameters"]["f_max"] = 1.0
    if flavour != "in-process":
        raw["flavour"] = flavour
    path = tmp_path / "falls.yaml"
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    args = ["run", str(path), "--out", str(out)]
    if flavour == "in-process":
        args += ["--mode", "in-process"]
    proc = run_cli(*args)
    assert proc.returncode == 1, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed"
    assert "plant" in summary["reason"]
    assert "z = -73." in summary["reason"] and "outside the workspace" in summary["reason"]
    assert 0 < summary["steps"] < 700
    rows = (out / "results.csv").read_text().splitlines()
    assert len(rows) == summary["steps"] + 2            # the header, t = 0, each tick done


def _fmu2(path: Path, name: str):
    md = read_model_description(str(path))
    unzipped = extract(str(path))
    messages = []

    from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.logging import addLoggerProxy
    from fmpy import calloc, free
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(ctypes_byref(cb))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(callbacks=cb)
    fmu._keep = (cb, logger)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, messages


def ctypes_byref(obj):
    import ctypes

    return ctypes.byref(obj)


def test_forward_kinematics_without_a_root_is_an_error_naming_the_joints(native_fmus):
    """The Cartesian controller given joints no pose has (each 0.3 m back): its FMI 2.0 FMU
    refuses to leave initialisation with fmi2Error, and the logger hears why."""
    from fmpy.fmi1 import FMICallException

    fmu, vr, messages = _fmu2(native_fmus["cartesian_ctc", "native"], "c")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["q1_m"], vr["q2_m"], vr["q3_m"]], [-0.3, -0.3, -0.3])
    with pytest.raises(FMICallException) as exc:
        fmu.exitInitializationMode()
    assert exc.value.status == 3                       # fmi2Error
    text = [m for st, m in messages if st == 3]
    assert text and "CartesianCTC at t = 0 s: forward kinematics of the joints " \
        "(-300.000, -300.000, -300.000) mm: pose unreachable" in text[-1]
    fmu.freeInstance()


def test_a_refused_call_is_an_error_with_its_reason(native_fmus):
    """Setting an output, a fixed parameter after initialisation, a String parameter to a
    value it does not take, or a wrong GUID: each refused with fmi2Error and a message."""
    from fmpy.fmi1 import FMICallException

    fmu, vr, messages = _fmu2(native_fmus["vision_ctc", "native"], "v")
    with pytest.raises(FMICallException):
        fmu.setString([vr["law"]], ["fastest"])
    assert "law: expected one of paper, improved instead of 'fastest'" in messages[-1][1]
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.setReal([vr["f1"]], [1.0])
    assert "f1 is an output: it cannot be set" in messages[-1][1]
    with pytest.raises(FMICallException):
        fmu.setReal([vr["bandwidth_hz"]], [3.0])
    assert "bandwidth_hz is a fixed parameter" in messages[-1][1]
    assert [s.decode() if isinstance(s, bytes) else s for s in fmu.getString([vr["law"]])] == ["paper"]
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("values,text", [
    ({"exposure": 0.003}, "latency: 0.0025 s is shorter than the exposure (0.003 s)"),
    ({"window_px": 300}, "window_px = 300: expected an integer from 3 to 255"),
    ({"blur_samples": 0}, "blur_samples = 0: expected an integer from 1 to 1000"),
    ({"threshold": 250.0}, "threshold: 250 is at or above the blobs' peak grey level (220)"),
])
def test_the_image_camera_refuses_what_it_cannot_do(native_fmus, values, text):
    """The image camera's standalone FMU checks what no master may have checked (a window
    larger than the memory it keeps, an exposure past the latency): fmi2Error with the
    reason, logged, when initialisation ends."""
    from fmpy.fmi1 import FMICallException

    fmu, vr, messages = _fmu2(native_fmus["camera_image", "native"], "ci")
    fmu.setupExperiment(startTime=0.0)
    for name, value in values.items():
        if isinstance(value, int):
            fmu.setInteger([vr[name]], [value])
        else:
            fmu.setReal([vr[name]], [value])
    fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as exc:
        fmu.exitInitializationMode()
    assert exc.value.status == 3
    assert any(st == 3 and text in m for st, m in messages), messages
    fmu.freeInstance()


def test_the_image_camera_fmu_state_is_saved_and_restored(native_fmus):
    """Its whole state (the poses it keeps, the frames waiting, the windows) saved,
    serialised and restored: the frames after it repeat to the last bit."""
    fmu, vr, _ = _fmu2(native_fmus["camera_image", "native"], "ci")
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([vr["latency"], vr["jitter"]], [0.004, 0.001])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    pos = [vr["x"], vr["y"], vr["z"]]
    out = [vr[n] for n in ("x_m", "y_m", "z_m", "t_frame")]

    def run(k0, k1):
        rows = []
        for k in range(k0, k1):
            fmu.setReal(pos, [0.01 * np.sin(k / 40), 0.01 * (1 - np.cos(k / 40)), 0.0])
            fmu.doStep(k * 0.0025, 0.0025)
            rows.append(fmu.getReal(out) + fmu.getInteger([vr["frame"], vr["lost"]]))
        return rows

    run(0, 20)
    state = fmu.deSerializeFMUstate(fmu.serializeFMUstate(fmu.getFMUstate()))
    first = run(20, 40)
    fmu.setFMUstate(state)
    assert run(20, 40) == first
    assert first[-1][4] > 30 and first[-1][5] == 0      # frames delivered, none lost
    fmu.terminate()
    fmu.freeInstance()


def test_the_fmu_state_is_saved_and_restored(native_fmus):
    """fmi2GetFMUstate, serialised and read back, then fmi2SetFMUstate: the steps after it
    repeat to the last bit."""
    fmu, vr, _ = _fmu2(native_fmus["camera", "native"], "cam")
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    out = [vr[n] for n in ("x_m", "y_m", "z_m", "t_frame")]
    for k in range(10):
        fmu.doStep(k * 0.0025, 0.0025)
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    first = []
    for k in range(10, 20):
        fmu.doStep(k * 0.0025, 0.0025)
        first.append(fmu.getReal(out))
    again = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(again)
    second = []
    for k in range(10, 20):
        fmu.doStep(k * 0.0025, 0.0025)
        second.append(fmu.getReal(out))
    assert first == second
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(again)
    fmu.terminate()
    fmu.freeInstance()


def test_instances_are_independent(native_fmus):
    """Two instances of one FMU in one process, with different parameters, step apart."""
    a, vr, _ = _fmu2(native_fmus["camera", "native"], "a")
    b, _, _ = _fmu2(native_fmus["camera", "native"], "b")
    b.setReal([vr["sigma"]], [1e-3])
    for f in (a, b):
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.setReal([vr["x"], vr["y"], vr["z"]], [0.0, 0.0, 0.31])
        f.exitInitializationMode()
        f.doStep(0.0, 0.0025)
    xa, xb = a.getReal([vr["x_m"]])[0], b.getReal([vr["x_m"]])[0]
    assert abs(xa) < 1e-4 and abs(xb) > abs(xa)
    for f in (a, b):
        f.terminate()
        f.freeInstance()


def test_zig_builds_the_same_fmu(fmu_dir, tmp_path, monkeypatch):
    """Without a system compiler the ziglang package's builds the FMU; it gives the same
    results as the one the system's compiler built."""
    pytest.importorskip("ziglang")
    monkeypatch.setenv("ORTHOGLIDE_CC", "zig")
    native._made_from.cache_clear()
    try:
        path, built = native.build("encoders", tmp_path, "native")
    finally:
        monkeypatch.delenv("ORTHOGLIDE_CC")
        native._made_from.cache_clear()
    assert built and validate_fmu(str(path)) == []
    ref = simulate_fmu(str(native.fmu_path("encoders", fmu_dir, "native")), stop_time=0.05,
                       output_interval=0.0025, start_values={"q1": 0.0123456})
    got = simulate_fmu(str(path), stop_time=0.05, output_interval=0.0025,
                       start_values={"q1": 0.0123456})
    assert got.tobytes() == ref.tobytes()
    assert got["q1_m"][-1] == round(0.0123456 / 10e-6) * 10e-6


def test_where_no_standalone_fmu_exists_the_run_says_so(tmp_path):
    """encoders_fmi3 is the pythonfmu3 FMU of the encoders, with no standalone build: it
    runs as it is, and the run says so (once, and in the run's first line), whatever the
    flavour asked."""
    import yaml

    from master.cosim import scenario as S

    raw = S.read_raw(SCENARIOS / "square_joint_ctc.yaml")
    raw["components"]["encoders"]["fmu"] = "encoders_fmi3"
    path = tmp_path / "fmi3_encoders.yaml"
    path.write_text(yaml.safe_dump(raw))
    proc = run_cli("run", str(path), "--out", str(tmp_path / "out"), "--flavour", "native")
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("encoders_fmi3 has no standalone FMU") == 1
    assert "4 FMUs (3 native, 1 pythonfmu)" in proc.stdout.splitlines()[0]


@pytest.mark.slow
def test_a_pythonfmu_fmu_never_loads_numba_in_its_host(fmu_dir, tmp_path):
    """numba first loaded inside a pythonfmu FMU's call corrupts the heap of the host,
    which aborts at its exit (fmpy simulate on the camera FMU with numba's kernels: 20 of
    20 processes). Where the model's machine code is not built, our FMUs build it in a
    process of their own: with a cache that lacks it, `fmpy simulate` (another master than
    ours) builds it, and it and the next processes end with exit code 0."""
    from native_code import cache_root
    from orthoglide import native as kernels_native

    cache = tmp_path / "cache"
    shutil.copytree(cache_root() / "numba", cache / "numba")      # numba's, not ours
    env = {**os.environ, "ORTHOGLIDE_CACHE_DIR": str(cache)}
    env.pop("ORTHOGLIDE_KERNELS", None)
    fmpy_cli = Path(sys.executable).parent / "fmpy"
    from master.library import build

    for _ in range(3):
        proc = subprocess.run([str(fmpy_cli), "simulate", str(build.fmu_path("camera", fmu_dir)),
                               "--stop-time", "0.05", "--output-interval", "0.0025"],
                              capture_output=True, text=True, timeout=900, env=env)
        assert proc.returncode == 0, (proc.returncode, proc.stderr[-800:])
    assert (cache / "native" / kernels_native.folder().name / "manifest.json").is_file()


def test_a_pythonfmu_fmu_leaves_the_masters_packages_first_on_the_path(fmu_dir):
    """pythonfmu puts an FMU's resources first on sys.path; the master takes ours out again,
    so that later imports, and the processes it spawns (a sweep's workers), find the
    project's packages and not an FMU's copy of them."""
    import importlib.util

    before = list(sys.path)
    res = simulate(S.load(SCENARIOS / "square.yaml").with_flavour("pythonfmu"), "fmu", fmu_dir)
    assert res.completed, res.reason
    assert sys.path == before
    found = importlib.util.find_spec("orthoglide").origin
    assert found and Path(found).resolve().is_relative_to(REPO), found
