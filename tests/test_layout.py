"""The package's structure, as contracts: a co-simulation core that knows nothing of the
Orthoglide or of the study, one pipeline every run goes through, and component kinds that
come from a library registered with the core, not from the core itself."""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from master.cosim import kinds, scenario
from master.cosim.errors import ScenarioError
from master.cosim.kinds import Kind
from master.cosim.variables import Variable
from master.cosim.pipeline import simulate

REPO = Path(__file__).resolve().parents[1]
CORE = REPO / "master" / "cosim"
#: what the core may not import: the model, our component library, the study, interop
FORBIDDEN = ("orthoglide", "master.library", "master.study", "master.interop", "master.api",
             "master.cli")


def _imports(path: Path) -> set[str]:
    """Every module a file imports, at any depth (function-level imports included),
    relative imports made absolute."""
    package = ".".join(path.relative_to(REPO).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def test_the_core_imports_neither_the_model_nor_the_study():
    """No module of master.cosim imports the model package, our library, the study or
    interop, at the top or inside a function (read from the sources)."""
    offenders = {}
    for path in sorted(CORE.glob("*.py")):
        bad = sorted(m for m in _imports(path)
                     if any(m == f or m.startswith(f + ".") for f in FORBIDDEN))
        if bad:
            offenders[path.name] = bad
    assert offenders == {}, offenders


def test_importing_the_core_loads_none_of_them():
    """And in a fresh interpreter, importing every core module leaves them unloaded."""
    mods = [f"master.cosim.{p.stem}" for p in sorted(CORE.glob("*.py")) if p.stem != "__init__"]
    code = ("import importlib, sys\n"
            f"for m in {mods!r}: importlib.import_module(m)\n"
            f"bad = [m for m in sys.modules if m.split('.')[0] == 'orthoglide' or "
            f"any(m.startswith(f) for f in {FORBIDDEN[1:]!r})]\n"
            "print(bad)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_the_pipeline_is_the_only_way_runs_are_made():
    """Every command and the API run scenarios through master.cosim.pipeline.simulate: no
    other module calls engine.run or engine.make_instances."""
    offenders = []
    for path in (REPO / "master").rglob("*.py"):
        if path.relative_to(REPO).as_posix() in ("master/cosim/pipeline.py",
                                                 "master/cosim/engine.py"):
            continue
        text = path.read_text()
        if "engine.run(" in text or "make_instances(" in text:
            offenders.append(path.relative_to(REPO).as_posix())
    assert offenders == [], offenders


def test_one_way_runs_are_written_into_files():
    """A run's files (results.csv, summary.json) are made in one place,
    master.cosim.pipeline.run_to_files, which the CLI's run, the API, bench and the
    sweep's workers call; no module but the core's results and pipeline makes RunFiles,
    and the study's accuracy reaches a summary only through the library's measure."""
    makers, measures = [], []
    for path in (REPO / "master").rglob("*.py"):
        rel = path.relative_to(REPO).as_posix()
        text = path.read_text()
        if "RunFiles(" in text and rel not in ("master/cosim/results.py",
                                               "master/cosim/pipeline.py"):
            makers.append(rel)
        if "measure=metrics.accuracy" in text:
            measures.append(rel)
    assert makers == [] and measures == [], (makers, measures)
    callers = {rel: (REPO / rel).read_text().count("run_to_files(") for rel in (
        "master/cli.py", "master/api.py", "master/study/bench.py", "master/study/sweep.py")}
    assert all(callers.values()), callers


def test_no_private_name_is_used_across_modules():
    """A name with a leading underscore stays in its module: no module of master/ imports
    one from another of our modules, or reads one off it. (The model package's compiled
    kernels share their numba helpers between its modules: fmus/ is not held to this.)"""
    ours = ("master", "orthoglide", "native_code")
    offenders = []
    for path in (REPO / "master").rglob("*.py"):
        tree = ast.parse(path.read_text())
        modules = set()                # names bound to our modules in this file
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "")
                                                     .split(".")[0] in ours):
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        offenders.append(f"{path.name}: from {node.module} import {a.name}")
                    modules.add(a.asname or a.name)
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.split(".")[0] in ours:
                        modules.add(a.asname or a.name.split(".")[0])
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and \
                    node.value.id in modules and node.attr.startswith("_") and \
                    not node.attr.startswith("__"):
                offenders.append(f"{path.name}: {node.value.id}.{node.attr}")
    assert offenders == [], offenders


def test_a_summary_gives_the_installed_librarys_measure(monkeypatch):
    """kinds.measure is the one library's measure (ours: the accuracy); two libraries
    that measure differently are an error, not a guess."""
    from master.cosim.errors import MasterError
    from master.library import LIBRARY

    assert kinds.measure() is LIBRARY.measure

    class Other:
        name = "other"

        @staticmethod
        def measure(res):
            return {}

    monkeypatch.setattr(kinds, "_libraries", [*kinds.libraries(), Other()])
    with pytest.raises(MasterError, match="orthoglide, other each measure runs"):
        kinds.measure()


def test_the_kinds_come_from_the_installed_library():
    """The Orthoglide's kinds reach the core through the entry point, with their roles."""
    assert {"plant", "camera", "vision_ctc"} <= set(kinds.names())
    assert kinds.library_of("plant").name == "orthoglide"
    assert set(kinds.with_role("controller")) == {"single_axis", "joint_ctc",
                                                  "cartesian_ctc", "vision_ctc"}
    assert kinds.get("camera").accuracy == "sigma" and kinds.get("plant").accuracy is None


class _Ramp:
    """A model with one parameter and one output: y = slope * t."""

    def __init__(self):
        self.slope, self.y = 1.0, 0.0

    def initialize(self):
        self.y = 0.0

    def step(self, t, h):
        self.y = self.slope * (t + h)


class _Gain:
    def __init__(self):
        self.k, self.u, self.y = 2.0, 0.0, 0.0

    def initialize(self):
        self.y = self.k * self.u

    def step(self, t, h):
        self.y = self.k * self.u


def _var(name, causality, start):
    return Variable(name, causality, "Real", "", "fixed" if causality == "parameter"
                             else "continuous", start)


class _TinyLibrary:
    name = "tiny"
    default_fmu_dir = REPO / "build" / "tiny"

    def kinds(self):
        def no_problems(values, step_hz, stop_time):
            return [("slope", "must not be negative")] if values["slope"] < 0 else []
        return {
            "tiny_ramp": Kind("tiny_ramp", {"slope": _var("slope", "parameter", 1.0),
                                            "y": _var("y", "output", 0.0)},
                              no_problems, _Ramp, library=self.name),
            "tiny_gain": Kind("tiny_gain", {"k": _var("k", "parameter", 2.0),
                                            "u": _var("u", "input", 0.0),
                                            "y": _var("y", "output", 0.0)},
                              lambda v, s, t: [], _Gain, library=self.name)}

    def fmu(self, kind, fmu_dir):
        raise AssertionError("in-process only")

    def stale(self, kinds_, fmu_dir):
        return []

    def prepare(self, many=False, report=None):
        return None


def test_a_library_registered_at_run_time_is_a_kind_like_ours(tmp_path, monkeypatch):
    """A library of two in-process kinds, registered in this process: its scenario is
    checked against its variables and problems, and runs through the same pipeline."""
    monkeypatch.setattr(kinds, "_libraries", list(kinds.libraries()))   # undone after
    monkeypatch.setattr(kinds._by_name, "cache", None)
    kinds.register(library=_TinyLibrary())
    raw = {"stop_time": 0.1, "rate_hz": 100.0,
           "components": {"ramp": {"fmu": "tiny_ramp", "parameters": {"slope": 3.0}},
                          "gain": {"fmu": "tiny_gain"}},
           "connections": ["ramp.y -> gain.u"]}
    sc = scenario.from_dict(raw, tmp_path / "tiny.yaml")
    res = simulate(sc, "in-process")
    assert res.completed
    t = np.arange(11) / 100.0
    assert np.allclose(res.column("ramp.y"), 3.0 * t)
    assert np.allclose(res.column("gain.y"), 6.0 * t)
    bad = {**raw, "components": {**raw["components"],
                                 "ramp": {"fmu": "tiny_ramp", "parameters": {"slope": -1.0}}}}
    with pytest.raises(ScenarioError, match=r"components\.ramp\.parameters\.slope: must not"):
        scenario.from_dict(bad, tmp_path / "tiny.yaml")


def test_identification_is_a_transform_before_the_core_checks(tmp_path):
    """The study's identification rewrites the dict: the controller gets explicit,
    perturbed model parameters, and the core never sees the key."""
    from master.study import identification

    raw = scenario.read_raw(REPO / "scenarios" / "square.yaml")
    assert "identification" in raw["components"]["controller"]
    out, problems = identification.apply(raw, REPO / "scenarios" / "square.yaml")
    assert problems == [] and "identification" not in out["components"]["controller"]
    assert "identification" in raw["components"]["controller"]          # not changed
    sc = scenario.load(REPO / "scenarios" / "square.yaml")
    ctrl = sc.component("controller")
    assert ctrl.parameters["m_platform"] == out["components"]["controller"]["parameters"][
        "m_platform"] != sc.component("plant").value("m_platform")
    broken = {**raw, "components": {**raw["components"], "controller": {
        **raw["components"]["controller"], "identification": {"levle": "classical"}}}}
    with pytest.raises(ScenarioError, match=r"identification\.levle: unknown key \(did you "
                                            r"mean 'level'\?\)"):
        scenario.from_dict(broken, tmp_path / "s.yaml")


def test_every_instance_follows_the_instance_protocol():
    """FMI 2.0, FMI 3.0, isolated and in-process instances have every call of the
    protocol the loop uses, with its parameters."""
    import inspect

    from master.cosim.instances import FmuInstance, FmuInstance3, Instance, PyInstance
    from master.cosim.isolation import IsolatedInstance

    calls = {n: inspect.signature(f) for n, f in vars(Instance).items()
             if callable(f) and not n.startswith("_")}
    assert len(calls) == 11
    for cls in (FmuInstance, FmuInstance3, IsolatedInstance, PyInstance):
        for name, sig in calls.items():
            assert hasattr(cls, name), f"{cls.__name__} has no {name}"
            params = list(inspect.signature(getattr(cls, name)).parameters)
            assert params[:len(sig.parameters)] == list(sig.parameters)[:len(params)], \
                (cls.__name__, name, params)
        assert isinstance(cls.mode, str)


def test_the_schedule_of_a_multi_rate_jacobi_system(tmp_path, monkeypatch):
    """Base 400 Hz, a component at 100 Hz: the cycle is 4 ticks; the slow one latches its
    inputs as its long step starts (phase 0) and steps in the tick that ends it (phase 3);
    the others step every tick."""
    from master.cosim import engine

    monkeypatch.setattr(kinds, "_libraries", list(kinds.libraries()))
    monkeypatch.setattr(kinds._by_name, "cache", None)
    kinds.register(library=_TinyLibrary())
    raw = {"stop_time": 0.1, "rate_hz": 400.0, "algorithm": "jacobi",
           "components": {"ramp": {"fmu": "tiny_ramp"},
                          "gain": {"fmu": "tiny_gain", "rate_hz": 100.0}},
           "connections": ["ramp.y -> gain.u"]}
    sc = scenario.from_dict(raw, tmp_path / "s.yaml")
    steps = [engine.Step(0, 1, None, None, None, None, 0, 1),
             engine.Step(1, 4, len, None, None, None, 1, 2)]
    plan = engine.schedule(sc, steps, [])
    assert plan.period == 4
    L, S, SL = engine.LATCH, engine.STEP, engine.STEP_LATCHED
    assert [[(op.code, op.step.slot) for op in ph] for ph in plan.ops] == \
        [[(L, 1), (S, 0)], [(S, 0)], [(S, 0)], [(S, 0), (SL, 1)]]
    # the same steps under Gauss-Seidel: no latch, each step with the outputs of now
    gs = engine.schedule(sc, steps, [], engine.ALGORITHMS["gauss-seidel"])
    assert [[(op.code, op.step.slot) for op in ph] for ph in gs.ops] == \
        [[(S, 0)], [(S, 0)], [(S, 0)], [(S, 0), (S, 1)]]
    res = simulate(sc, "in-process")
    # the gain holds 2 * ramp.y latched at the start of each 10 ms step
    assert res.column("gain.y")[4] == 2.0 * res.column("ramp.y")[0]
    assert res.column("gain.y")[8] == 2.0 * res.column("ramp.y")[4]
