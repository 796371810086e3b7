"""The c_probe test FMU (tests/c_fmu/c_probe.c, built by tests/c_fmus.py) through fmpy alone:
each FMI call one by one, so that the tests of the master that use the probe can rely on it.

The probe: y = gain*u + bias, the communication point and step size of the last step, and a
sample clock that compares k*period with t + h exactly; in two variants a parameter does
not stick (reset by fmi2SetupExperiment, or gain by fmi2ExitInitializationMode).
"""
from __future__ import annotations

import ctypes
import math
import zipfile
from pathlib import Path

import pytest

from c_fmus import VARIANTS, build_probe

NAMES = ("gain", "bias", "period", "u", "y", "t_seen", "h_seen", "samples", "held")
VR = {name: i for i, name in enumerate(NAMES)}
OUTPUTS = NAMES[4:]
START = {"gain": 1.0, "bias": 0.0, "period": 0.1, "u": 0.0}
GUID = "{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0003}"
ERROR = 3   # fmi2Error


@pytest.fixture(scope="module")
def probes(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("c_probe")
    return {variant: build_probe(root, variant) for variant in VARIANTS}


class Slave:
    """One instance of a probe through fmpy's FMU2Slave, with the messages it logged."""

    def __init__(self, path: Path, unzip: Path, logging_on: bool = False):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self.log: list[tuple[int, str]] = []
        self.cb = cb = fmi2CallbackFunctions()   # kept alive as long as the instance
        cb.logger = fmi2CallbackLoggerTYPE(
            lambda env, name, status, cat, msg: self.log.append((status, msg.decode())))
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        md = read_model_description(str(path))
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(unzip)),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="probe")
        self.fmu.instantiate(callbacks=cb, loggingOn=logging_on)
        self.freed = False

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([VR[n] for n in names])

    def values(self) -> dict[str, float]:
        return dict(zip(NAMES, self.get(*NAMES)))

    def set(self, **values: float) -> None:
        self.fmu.setReal([VR[n] for n in values], list(values.values()))

    def initialise(self, start: float = 0.0, **values: float) -> None:
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()

    def refused(self, call, reason: str) -> None:
        """call() fails with fmi2Error and logs exactly one error, giving the reason."""
        from fmpy.fmi1 import FMICallException

        del self.log[:]
        with pytest.raises(FMICallException):
            call()
        assert [s for s, _ in self.log] == [ERROR] and reason in self.log[0][1], self.log

    def free(self) -> None:
        if not self.freed:
            self.freed = True
            self.fmu.freeInstance()


@pytest.fixture
def open_probe(probes, tmp_path):
    """open_probe(variant="plain", logging_on=False) -> a new instantiated Slave."""
    opened: list[Slave] = []

    def open_(variant: str = "plain", logging_on: bool = False) -> Slave:
        s = Slave(probes[variant], tmp_path / f"x{len(opened)}", logging_on)
        opened.append(s)
        return s

    yield open_
    for s in opened:
        s.free()


def clock(steps: list[tuple[float, float]], period: float = 0.1) -> int:
    """The samples a step sequence makes the probe's clock fire, computed as it does."""
    k, n = 1, 0
    for t, h in steps:
        while k * period <= t + h:
            n, k = n + 1, k + 1
    return n


# -- the FMU files ---------------------------------------------------------------------------
@pytest.mark.parametrize("variant", list(VARIANTS))
def test_fmpy_validation_finds_no_problem(probes, variant):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(probes[variant])) == []


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_model_description(probes, variant):
    from fmpy import read_model_description

    identifier = VARIANTS[variant][0]
    path = probes[variant]
    assert path.name == f"{identifier}.fmu"
    with zipfile.ZipFile(path) as z:
        assert sorted(z.namelist()) == ["binaries/linux64/" + identifier + ".so",
                                        "modelDescription.xml"]
    md = read_model_description(str(path))
    assert (md.modelName, md.coSimulation.modelIdentifier, md.guid) == \
        (identifier, identifier, GUID)
    assert md.modelExchange is None and not md.coSimulation.canGetAndSetFMUstate
    assert [(v.name, v.valueReference, v.type) for v in md.modelVariables] == \
        [(n, i, "Real") for i, n in enumerate(NAMES)]
    kinds = {v.name: (v.causality, v.variability, v.initial) for v in md.modelVariables}
    assert {n: kinds[n] for n in ("gain", "bias", "period")} == \
        {n: ("parameter", "fixed", "exact") for n in ("gain", "bias", "period")}
    assert kinds["u"][:2] == ("input", "continuous")     # (fmpy fills in initial)
    assert all(kinds[n] == ("output", "continuous", "calculated") for n in OUTPUTS)
    assert {v.name: float(v.start) for v in md.modelVariables if v.start is not None} == START
    assert {v.name: v.unit for v in md.modelVariables if v.unit} == {"period": "s"}
    assert [u.name for u in md.unitDefinitions] == ["s"]
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    assert deps == {"y": ["u"], "t_seen": [], "h_seen": [], "samples": [], "held": []}
    deps = {u.variable.name: [d.name for d in u.dependencies] for u in md.initialUnknowns}
    assert deps == {"y": ["gain", "bias", "u"], "t_seen": [], "h_seen": [], "samples": [],
                    "held": []}


# -- the plain probe ---------------------------------------------------------------------------
def test_start_values_readable_after_instantiate(open_probe):
    p = open_probe()
    assert p.fmu.getVersion() == "2.0" and p.fmu.getTypesPlatform() == "default"
    assert p.values() == {**START, "y": 0.0, "t_seen": 0.0, "h_seen": 0.0, "samples": 0.0,
                          "held": 0.0}
    p.set(u=2.0, gain=3.0)
    assert p.get("y") == [6.0]                  # y from the values set so far
    assert p.log == []


def test_parameters_set_after_instantiate_stick(open_probe):
    p = open_probe()
    p.set(gain=2.0, bias=0.5, period=0.25)
    p.initialise(u=1.5)
    assert p.get("gain", "bias", "period", "y") == [2.0, 0.5, 0.25, 3.5]
    p.fmu.doStep(0.0, 0.25)
    assert p.get("samples", "held") == [1.0, 1.5]


def test_y_follows_its_input_in_initialization_mode(open_probe):
    p = open_probe()
    p.fmu.setupExperiment(startTime=0.0)
    p.fmu.enterInitializationMode()
    assert p.get("y") == [0.0]
    p.set(u=1.5)
    assert p.get("y") == [1.5]
    p.set(gain=2.0, bias=0.25)                  # parameters may be set in initialisation
    assert p.get("y", "gain", "bias") == [3.25, 2.0, 0.25]
    p.set(u=-1.0)
    assert p.get("y") == [-1.75]
    p.fmu.exitInitializationMode()
    assert p.values() == {"gain": 2.0, "bias": 0.25, "period": 0.1, "u": -1.0, "y": -1.75,
                          "t_seen": 0.0, "h_seen": 0.0, "samples": 0.0, "held": 0.0}


def test_step_outputs(open_probe):
    from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

    p = open_probe()
    p.initialise(gain=2.0, bias=0.5, u=1.0)
    assert p.get("y") == [2.5]
    p.set(u=2.0)
    assert p.get("y") == [2.5]                  # after initialisation y changes in a step only
    p.fmu.doStep(0.0, 0.05)
    assert p.get(*OUTPUTS) == [4.5, 0.0, 0.05, 0.0, 0.0]
    p.fmu.doStep(0.05, 0.05)                    # 0.05 + 0.05 == 1 * 0.1: it fires
    assert p.get(*OUTPUTS) == [4.5, 0.05, 0.05, 1.0, 2.0]
    p.set(u=5.0)
    p.fmu.doStep(0.1, 0.25)                     # fires at 0.2 and 0.30000000000000004
    assert p.get(*OUTPUTS) == [10.5, 0.1, 0.25, 3.0, 5.0]
    assert p.fmu.getRealStatus(fmi2LastSuccessfulTime) == 0.1 + 0.25
    assert not p.fmu.getBooleanStatus(fmi2Terminated)
    assert p.log == []


def test_t_and_h_are_passed_through_bit_for_bit(open_probe):
    p = open_probe()
    p.initialise()
    t = 0.0
    for h in (0.1, 1e-3 / 3, math.pi, 0.1):
        p.fmu.doStep(t, h)
        t_seen, h_seen = p.get("t_seen", "h_seen")
        assert (t_seen.hex(), h_seen.hex()) == (t.hex(), h.hex())
        t += h


def test_sample_clock_depends_on_the_exact_bits_of_t_and_h(open_probe):
    """[0, 0.3] in one step fires twice (0.3 < 3 * 0.1 = 0.30000000000000004), in three
    steps of 0.1 three times; ten steps of 0.1 fire ten times on the grid t = n * h, nine
    with t accumulated (t + h ends at 0.9999999999999999 < 10 * 0.1)."""
    def samples(steps):
        p = open_probe()
        p.initialise()
        for t, h in steps:
            p.fmu.doStep(t, h)
        return p.get("samples")[0]

    one = [(0.0, 0.3)]
    three = [(0.0, 0.1), (0.1, 0.1), (0.2, 0.1)]
    grid = [(n * 0.1, 0.1) for n in range(10)]
    accumulated, t = [], 0.0
    for _ in range(10):
        accumulated.append((t, 0.1))
        t += 0.1
    assert [clock(s) for s in (one, three, grid, accumulated)] == [2, 3, 10, 9]
    assert [samples(s) for s in (one, three, grid, accumulated)] == [2, 3, 10, 9]


def test_refused_calls_change_nothing(open_probe):
    from fmpy.fmi2 import fmi2FMUstate

    p = open_probe()
    p.refused(lambda: p.fmu.doStep(0.0, 0.1), "fmi2DoStep: not allowed in state 'instantiated'")
    p.refused(p.fmu.exitInitializationMode, "not allowed in state 'instantiated'")
    p.refused(lambda: p.set(y=1.0), "y is an output")
    p.refused(lambda: p.fmu.getReal([9]), "unknown value reference 9")
    p.initialise(u=1.0)
    before = p.values()
    p.refused(p.fmu.enterInitializationMode, "not allowed in state 'step complete'")
    p.refused(lambda: p.fmu.setupExperiment(startTime=0.0), "not allowed in state 'step")
    for name in OUTPUTS:
        p.refused(lambda: p.set(u=7.0, **{name: 1.0}), f"{name} is an output, it cannot be set")
    for name in ("gain", "bias", "period"):
        p.refused(lambda: p.set(**{name: 2.0}), f"{name} is a fixed parameter")
    p.refused(lambda: p.fmu.setReal([VR["u"], 99], [7.0, 1.0]), "unknown value reference 99")
    p.refused(lambda: p.fmu.getReal([VR["y"], 99]), "unknown value reference 99")
    for get, set_, value in ((p.fmu.getInteger, p.fmu.setInteger, 1),
                             (p.fmu.getBoolean, p.fmu.setBoolean, True),
                             (p.fmu.getString, p.fmu.setString, "a")):
        assert get([]) == [] and set_([], []) is None      # nvr = 0: fmi2OK
        p.refused(lambda: get([0]), "has no variable of this type")
        p.refused(lambda: set_([0], [value]), "has no variable of this type")
    state = fmi2FMUstate()
    for call in (p.fmu.getFMUstate, lambda: p.fmu.setFMUstate(state),
                 lambda: p.fmu.freeFMUstate(state), lambda: p.fmu.serializeFMUstate(state),
                 lambda: p.fmu.deSerializeFMUstate(b"x"),
                 lambda: p.fmu.getDirectionalDerivative([VR["y"]], [VR["u"]], [1.0]),
                 lambda: p.fmu.setRealInputDerivatives([VR["u"]], [1], [1.0]),
                 lambda: p.fmu.getRealOutputDerivatives([VR["y"]], [1])):
        p.refused(call, "not supported by c_probe")
    p.refused(p.fmu.cancelStep, "no step is pending")
    p.refused(lambda: p.fmu.doStep(0.0, 0.0), "expected a finite t and a finite h > 0")
    p.refused(lambda: p.fmu.doStep(math.nan, 0.1), "expected a finite t")
    p.refused(lambda: p.fmu.setDebugLogging(True, ["logNothing"]), "unknown log category")
    assert p.values() == before
    p.fmu.doStep(0.0, 0.1)                      # the instance still works
    assert p.get("samples", "held", "t_seen", "h_seen") == [1.0, 1.0, 0.0, 0.1]


def test_non_finite_input_at_a_step_is_an_error(open_probe):
    p = open_probe()
    p.initialise(u=1.0)
    p.fmu.doStep(0.0, 0.1)
    for bad in (math.nan, math.inf):
        p.set(u=bad)
        p.refused(lambda: p.fmu.doStep(0.1, 0.1), f"fmi2DoStep at t = 0.1 s: u = {bad}")
        p.refused(lambda: p.fmu.doStep(0.1, 0.1), "not allowed in state 'error'")
        p.refused(lambda: p.set(u=1.0), "not allowed in state 'error'")
        p.refused(p.fmu.terminate, "not allowed in state 'error'")
        assert p.get("samples", "held", "t_seen") == [1.0, 1.0, 0.0]   # getters still work
        p.fmu.reset()
        p.initialise(u=1.0)
        p.fmu.doStep(0.0, 0.1)
    p2 = open_probe()
    p2.fmu.setupExperiment(startTime=0.0)
    p2.fmu.enterInitializationMode()
    p2.set(u=math.nan)
    p2.refused(p2.fmu.exitInitializationMode, "fmi2ExitInitializationMode at t = 0 s: u = nan")


@pytest.mark.parametrize("period", [0.0, -0.1, math.nan, math.inf])
def test_period_must_be_positive_and_finite(open_probe, period):
    p = open_probe()
    p.set(period=period)
    p.fmu.setupExperiment(startTime=0.0)
    p.fmu.enterInitializationMode()
    p.refused(p.fmu.exitInitializationMode, "expected a finite value > 0 s")
    p.refused(lambda: p.fmu.doStep(0.0, 0.1), "not allowed in state 'error'")


def test_reset_returns_to_start_values(open_probe):
    p = open_probe()
    p.set(gain=2.0, bias=1.0, period=0.05)
    p.initialise(u=3.0)
    p.fmu.doStep(0.0, 0.2)
    assert p.get("y", "samples") == [7.0, 4.0]
    p.fmu.reset()
    assert p.values() == {**START, "y": 0.0, "t_seen": 0.0, "h_seen": 0.0, "samples": 0.0,
                          "held": 0.0}
    p.initialise(u=3.0)
    p.fmu.doStep(0.0, 0.2)                      # the clock starts again at k = 1
    assert p.get("y", "samples", "held") == [3.0, 2.0, 3.0]


def test_terminate_and_free(open_probe):
    p = open_probe(logging_on=True)
    p.initialise(u=2.0)
    p.fmu.doStep(0.0, 0.1)
    p.fmu.terminate()
    assert p.get("y", "samples", "held") == [2.0, 1.0, 2.0]   # getters after fmi2Terminate
    p.refused(lambda: p.set(u=1.0), "fmi2SetReal: not allowed in state 'terminated'")
    p.refused(lambda: p.fmu.doStep(0.1, 0.1), "not allowed in state 'terminated'")
    p.refused(p.fmu.terminate, "not allowed in state 'terminated'")
    del p.log[:]
    p.free()
    assert p.log == [(0, "fmi2FreeInstance")]
    q = open_probe(logging_on=True)             # logAll: the life cycle, at fmi2OK
    q.initialise()
    q.fmu.terminate()
    assert q.log == [(0, "fmi2Instantiate: probe"), (0, "fmi2EnterInitializationMode"),
                     (0, "fmi2ExitInitializationMode"), (0, "fmi2Terminate")]


# -- the variants ----------------------------------------------------------------------------
def test_reset_in_setup_loses_parameters_set_before_it(open_probe):
    for variant, kept in (("plain", True), ("reset_in_setup", False)):
        p = open_probe(variant)
        p.set(gain=2.0, bias=0.5, period=0.25)
        p.fmu.setupExperiment(startTime=0.0)
        expect = [2.0, 0.5, 0.25] if kept else [1.0, 0.0, 0.1]
        assert p.get("gain", "bias", "period") == expect, variant
        p.fmu.enterInitializationMode()
        p.set(u=1.0)
        p.fmu.exitInitializationMode()
        assert p.get("gain", "bias", "period", "y") == [*expect, expect[0] + expect[1]]
    q = open_probe("reset_in_setup")            # set in initialisation mode, they stick
    q.initialise(gain=2.0, bias=0.5, period=0.25, u=1.0)
    assert q.get("gain", "bias", "period", "y") == [2.0, 0.5, 0.25, 2.5]
    assert q.log == []


def test_reset_in_exit_loses_gain_through_initialisation(open_probe):
    p = open_probe("reset_in_exit")
    p.set(bias=0.5)
    p.fmu.setupExperiment(startTime=0.0)
    p.fmu.enterInitializationMode()
    p.set(gain=3.0, u=2.0)
    assert p.get("gain", "y") == [3.0, 6.5]     # in initialisation the gain holds
    p.fmu.exitInitializationMode()
    assert p.get("gain", "bias", "y") == [1.0, 0.5, 2.5]
    p.fmu.doStep(0.0, 0.1)
    assert p.get("gain", "y", "samples") == [1.0, 2.5, 1.0]
    assert p.log == []
