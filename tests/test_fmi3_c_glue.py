"""The FMI 3.0 C test FMUs (c_dahlquist3, c_ender3, c_statespace3, c_strings3) called
through ctypes, call by call: the statuses and the messages (with their categories) of their
FMI glue, which tests/c_fmu/fmu3_common.h now holds for all four. The other tests run them
through a master, which never makes most of these calls (a refused instantiation, a reset,
an output set, a wrong nValues); this pins what each FMU answers, so that sharing the glue
changes nothing, and checks that c_fmus.py stubs only the functions none of them defines."""
from __future__ import annotations

import ctypes as ct
from pathlib import Path

import pytest

from c_fmus import C_DIR, build_dahlquist, build_ender, build_statespace, compile_c_fmu

OK, ERROR = 0, 3
LOG = ct.CFUNCTYPE(None, ct.c_void_p, ct.c_int, ct.c_char_p, ct.c_char_p)
TOKENS = {"c_dahlquist3": b"{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0005}",
          "c_ender3": b"{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0007}",
          "c_statespace3": b"{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0033}",
          "c_strings3": b"{5b0c6f0e-3c1a-4d2e-9f47-c0e1c0de0035}"}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("glue3")
    built = {"c_dahlquist3": build_dahlquist(root, fmi3=True),
             "c_ender3": build_ender(root, fmi3=True),
             "c_statespace3": build_statespace(root)}
    fmu, messages = compile_c_fmu(root, C_DIR / "c_strings3.c", "c_strings3",
                                  (C_DIR / "c_strings3.xml").read_text(encoding="utf-8"))
    assert messages.strip() == "", messages
    built["c_strings3"] = fmu
    return built


class Fmu:
    """One instance of one of the FMUs' shared libraries, with the messages it logged."""

    def __init__(self, fmu: Path, token: bytes | None = None, event_mode: bool = False):
        ident = fmu.stem
        self.folder = fmu.parent / ident
        self.lib = ct.CDLL(str(self.folder / "binaries" / "x86_64-linux" / f"{ident}.so"))
        self.log: list[tuple[int, str, str]] = []
        self._cb = LOG(lambda env, status, cat, msg:
                       self.log.append((status, cat.decode(), msg.decode())))
        f = self.lib.fmi3InstantiateCoSimulation
        f.restype = ct.c_void_p
        f.argtypes = [ct.c_char_p, ct.c_char_p, ct.c_char_p, ct.c_bool, ct.c_bool, ct.c_bool,
                      ct.c_bool, ct.c_void_p, ct.c_size_t, ct.c_void_p, LOG, ct.c_void_p]
        self.inst = f(b"i", TOKENS[ident] if token is None else token, None, False, False,
                      event_mode, False, None, 0, None, self._cb, None)

    def call(self, name: str, *args) -> int:
        return getattr(self.lib, name)(ct.c_void_p(self.inst), *args)

    def enter_exit(self) -> None:
        enter = self.lib.fmi3EnterInitializationMode
        enter.argtypes = [ct.c_void_p, ct.c_bool, ct.c_double, ct.c_double, ct.c_bool,
                          ct.c_double]
        assert enter(self.inst, False, 0.0, 0.0, False, 0.0) == OK
        assert self.call("fmi3ExitInitializationMode") == OK

    def set_f64(self, vrs, values, n=None) -> int:
        return self.call("fmi3SetFloat64", (ct.c_uint * len(vrs))(*vrs), ct.c_size_t(len(vrs)),
                         (ct.c_double * len(values))(*values),
                         ct.c_size_t(len(values) if n is None else n))

    def get_f64(self, vrs, n: int) -> tuple[int, list[float]]:
        out = (ct.c_double * max(n, 1))()
        status = self.call("fmi3GetFloat64", (ct.c_uint * len(vrs))(*vrs),
                           ct.c_size_t(len(vrs)), out, ct.c_size_t(n))
        return status, list(out)[:n]

    def step(self, t: float, h: float) -> tuple[int, bool, float]:
        flags = [ct.c_bool(True) for _ in range(3)]
        last = ct.c_double(-1.0)
        f = self.lib.fmi3DoStep
        f.argtypes = [ct.c_void_p, ct.c_double, ct.c_double, ct.c_bool] + [ct.c_void_p] * 4
        status = f(self.inst, t, h, True, *[ct.byref(x) for x in flags], ct.byref(last))
        assert not flags[0].value and not flags[2].value   # no event handling, no early return
        return status, flags[1].value, last.value

    def free(self) -> None:
        self.lib.fmi3FreeInstance.argtypes = [ct.c_void_p]
        self.lib.fmi3FreeInstance(self.inst)


@pytest.mark.parametrize("ident", list(TOKENS))
def test_a_wrong_token_or_event_mode_gives_no_instance_and_says_nothing(fmus, ident):
    for kwargs in ({"token": b"{wrong}"}, {"event_mode": True}):
        f = Fmu(fmus[ident], **kwargs)
        assert f.inst is None and f.log == []


@pytest.mark.parametrize("ident", list(TOKENS))
def test_the_lifecycle_statuses_reset_refused_without_a_message(fmus, ident):
    f = Fmu(fmus[ident])
    assert f.inst
    assert f.call("fmi3SetDebugLogging", ct.c_bool(True), ct.c_size_t(0), None) == OK
    f.enter_exit()
    assert f.call("fmi3Terminate") == OK
    assert f.call("fmi3Reset") == ERROR
    assert f.log == []
    f.free()


def test_dahlquist3_refusals_and_a_step(fmus):
    f = Fmu(fmus["c_dahlquist3"])
    assert f.set_f64([1], [2.0, 3.0]) == ERROR
    assert f.set_f64([0], [2.0]) == ERROR
    assert f.set_f64([4], [2.0]) == ERROR
    assert f.set_f64([9], [2.0]) == ERROR
    assert f.set_f64([2, 0], [0.5, 9.0]) == ERROR          # u is set before x is refused
    assert f.log == [(ERROR, "error", "fmi3SetFloat64: nValues differs from nvr"),
                     (ERROR, "error", "fmi3SetFloat64: x is an output, it cannot be set"),
                     (ERROR, "error", "fmi3SetFloat64: time cannot be set"),
                     (ERROR, "error", "fmi3SetFloat64: no such value reference"),
                     (ERROR, "error", "fmi3SetFloat64: x is an output, it cannot be set")]
    assert f.get_f64([0, 1, 2, 3, 4], 5) == (OK, [1.0, 1.0, 0.5, 1e300, 0.0])
    f.enter_exit()
    assert f.set_f64([3], [0.15]) == OK
    assert f.step(0.0, 0.1) == (OK, False, 0.1)
    assert f.get_f64([0, 4], 2) == (OK, [1.0 + 0.1 * (-1.0 + 0.5), 0.1])
    f.log.clear()
    assert f.step(0.1, 0.1) == (OK, True, 0.1)
    assert f.log == [(OK, "logStatusInfo", "t_end reached: terminate")]
    f.free()


def test_ender3_refusals_the_end_and_a_step_after_it(fmus):
    f = Fmu(fmus["c_ender3"])
    assert f.set_f64([1], [2.0]) == ERROR
    assert f.set_f64([4], [2.0]) == ERROR
    assert f.get_f64([0], 2)[0] == ERROR
    assert f.log == [(ERROR, "error", "fmi3SetFloat64: an output cannot be set"),
                     (ERROR, "error", "fmi3SetFloat64: time cannot be set"),
                     (ERROR, "error", "fmi3GetFloat64: nValues differs from nvr")]
    f.log.clear()
    f.enter_exit()
    assert f.set_f64([2, 3], [0.2, 1.0]) == OK
    assert f.step(0.0, 0.1) == (OK, False, 0.1)
    assert f.step(0.1, 0.1) == (OK, True, pytest.approx(0.2))
    assert f.get_f64([0, 1, 4], 3) == (OK, [pytest.approx(0.4), 2.0, pytest.approx(0.2)])
    assert f.log == [(OK, "logStatusInfo",
                      "c_ender3: t_end reached: the model asks to end the simulation")]
    assert f.step(0.2, 0.1)[0] == ERROR
    assert f.log[-1] == (ERROR, "error", "fmi3DoStep: the simulation has ended (t_end reached)")
    f.free()


def test_statespace3_parameters_fixed_after_initialisation(fmus):
    f = Fmu(fmus["c_statespace3"])
    assert f.get_f64([13], 2) == (OK, [1.0, -1.0])          # x0 before initialisation
    assert f.set_f64([6], [2.0, 0.5]) == OK
    f.enter_exit()
    assert f.set_f64([6], [1.0, 1.0]) == ERROR
    assert f.set_f64([8], [1.0, 1.0, 1.0]) == ERROR
    assert f.log == [(ERROR, "logStatusError", "fmi3SetFloat64: a fixed parameter cannot be "
                      "set after initialisation"),
                     (ERROR, "logStatusError", "fmi3SetFloat64: no Float64 variable to set by "
                      "this value reference (y, energy and time cannot be set)")]
    assert f.step(0.0, 0.5) == (OK, False, 0.5)
    assert f.get_f64([13, 0], 3) == (OK, [2.0 + 0.5 * (-2.0 + 0.25), 0.5 + 0.5 * (-0.5 - 1.0),
                                          0.5])
    f.free()


def test_strings3_outputs_follow_before_initialisation_and_prefix_fixed_after(fmus):
    f = Fmu(fmus["c_strings3"])
    get_s = f.lib.fmi3GetString
    get_s.argtypes = [ct.c_void_p, ct.POINTER(ct.c_uint), ct.c_size_t,
                      ct.POINTER(ct.c_char_p), ct.c_size_t]
    set_s = f.lib.fmi3SetString
    set_s.argtypes = get_s.argtypes

    def label():
        out = (ct.c_char_p * 1)()
        assert get_s(f.inst, (ct.c_uint * 1)(3), 1, out, 1) == OK
        return out[0].decode()

    assert label() == "p3:none@0"
    assert set_s(f.inst, (ct.c_uint * 1)(2), 1, (ct.c_char_p * 1)(b"hi"), 1) == OK
    assert label() == "p3:hi@0"
    f.enter_exit()
    assert set_s(f.inst, (ct.c_uint * 1)(1), 1, (ct.c_char_p * 1)(b"q"), 1) == ERROR
    assert f.step(0.0, 0.25) == (OK, False, 0.25)
    assert label() == "p3:hi@1" and f.get_f64([0], 1) == (OK, [0.25])
    assert f.log == [(ERROR, "logStatusError", "fmi3SetString: prefix is fixed after "
                      "initialisation")]
    f.free()


@pytest.mark.parametrize("ident", list(TOKENS))
def test_only_the_functions_the_fmu_leaves_out_are_stubs(fmus, ident):
    stubs = (fmus[ident].parent / ident / f"{ident}_stubs.c").read_text()
    for name in ("fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3FreeInstance",
                 "fmi3GetFloat64", "fmi3GetVersion", "fmi3Reset"):
        assert f" {name}(void)" not in stubs
    assert " fmi3GetInt8(void) { return 3; }" in stubs
    f = Fmu(fmus[ident])
    assert f.call("fmi3GetInt8") == ERROR and f.log == []
    f.free()


@pytest.mark.parametrize("ident, getter, ctype, ref, value", [
    ("c_dahlquist3", "fmi3GetInt32", ct.c_int32, 5, 0),
    ("c_statespace3", "fmi3GetUInt64", ct.c_uint64, 1, 2),
    ("c_strings3", "fmi3GetFloat64", ct.c_double, 0, 0.0)])
def test_a_getter_of_one_scalar_reads_it_and_refuses_any_other(fmus, ident, getter, ctype,
                                                                ref, value):
    f = Fmu(fmus[ident])
    get = getattr(f.lib, getter)
    out = (ctype * 2)()
    assert get(ct.c_void_p(f.inst), (ct.c_uint * 2)(ref, ref), ct.c_size_t(2), out,
               ct.c_size_t(2)) == OK
    assert list(out) == [value, value]
    assert get(ct.c_void_p(f.inst), (ct.c_uint * 2)(ref, 99), ct.c_size_t(2), out,
               ct.c_size_t(2)) == ERROR
    assert get(ct.c_void_p(f.inst), (ct.c_uint * 1)(ref), ct.c_size_t(1), out,
               ct.c_size_t(2)) == ERROR
    category = "error" if ident == "c_dahlquist3" else "logStatusError"
    assert f.log == [(ERROR, category, f"{getter}: no such value reference"),
                     (ERROR, category, f"{getter}: nValues differs from nvr")]
    f.free()
