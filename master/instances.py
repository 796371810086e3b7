"""Running component instances: an FMU loaded with fmpy, or the same component in-process.

Both expose one small interface to the stepping loop (:mod:`master.engine`):
``set_parameters``, ``enter_initialization``, ``exit_initialization``, ``bind``,
``set_inputs``, ``do_step`` and ``get_outputs``. The FMU instance prepares its value
reference and value arrays once, in ``bind``, and calls the FMI functions through ctypes
directly in the loop: no name look-up and no allocation per step.
"""
from __future__ import annotations

import ctypes
import operator
import shutil
import tempfile
from pathlib import Path

from .errors import RunError
from .scenario import Component

_FMI_WARNING = 1
#: FMU log messages by instance name (see FmuInstance.__init__)
_MESSAGES: dict[str, list[tuple[int, str]]] = {}
_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


class PyInstance:
    """A component of :mod:`orthoglide.components` driven directly, without FMI."""

    mode = "in-process"

    def __init__(self, comp: Component):
        from orthoglide.components import KINDS, ComponentError

        if comp.kind is None:
            raise ValueError(f"{comp.name}: a foreign FMU cannot run in-process")
        self.name = comp.name
        self.obj = KINDS[comp.kind]()
        self._error = ComponentError
        self.messages: list[str] = []

    def set_parameters(self, params: dict) -> None:
        for k, v in params.items():
            setattr(self.obj, k, v)

    def enter_initialization(self, start: float, stop: float) -> None:
        pass

    def exit_initialization(self) -> None:
        try:
            self.obj.initialize()
        except self._error as exc:
            raise RunError(self.name, str(exc), 0.0) from None

    def bind(self, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> None:
        self._in_names = [n for n, _ in inputs]
        self._dict = self.obj.__dict__
        self._get = operator.attrgetter(*[n for n, _ in outputs]) if outputs else None
        self._n_out = len(outputs)

    def set_inputs(self, values) -> None:
        self._dict.update(zip(self._in_names, values))

    def do_step(self, t: float, h: float) -> None:
        try:
            self.obj.step(t, h)
        except self._error as exc:
            raise RunError(self.name, str(exc), t) from None

    def get_outputs(self):
        if self._n_out == 1:
            return (self._get(self.obj),)
        return self._get(self.obj) if self._get else ()

    def terminate(self) -> None:
        pass


class FmuInstance:
    """An FMI 2.0 co-simulation FMU loaded with fmpy."""

    mode = "fmu"

    def __init__(self, comp: Component, path: Path, unpack_root: Path | None = None):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self.name = comp.name
        self.path = Path(path)
        md = read_model_description(str(path), validate=False)
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        root = Path(unpack_root) if unpack_root else None
        self._unzipdir = tempfile.mkdtemp(prefix=f"{comp.name}-", dir=root)
        extract(str(path), unzipdir=self._unzipdir)
        self.messages: list[tuple[int, str]] = _MESSAGES.setdefault(comp.name, [])
        self.messages.clear()

        def logger(env, instance, status, category, message):
            # pythonfmu FMUs share one library (same soname), and a message may reach the
            # logger of another instance: file it under the instance name it carries
            name = instance.decode("utf-8", "replace") if instance else comp.name
            _MESSAGES.setdefault(name, []).append((status, message.decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        self._logger = fmi2CallbackLoggerTYPE(logger)   # must outlive the instance
        cb.logger = self._logger
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        self._callbacks = cb     # keep the callbacks alive as long as the instance
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self._unzipdir,
                               modelIdentifier=md.coSimulation.modelIdentifier,
                               instanceName=comp.name)
        self.slave.instantiate(callbacks=cb, loggingOn=True)
        self._c = self.slave.component
        f = self.slave._functions
        self._fGetReal, self._fSetReal = f["fmi2GetReal"], f["fmi2SetReal"]
        self._fGetInteger, self._fSetInteger = f["fmi2GetInteger"], f["fmi2SetInteger"]
        self._fDoStep = f["fmi2DoStep"]
        self._terminated = False

    # -- errors --------------------------------------------------------------------------
    def _last_message(self) -> str:
        for status, msg in reversed(self.messages):
            if status >= 2:
                return msg.strip().splitlines()[-1] if msg.strip() else msg
        return ""

    def _fail(self, what: str, status: int, t: float):
        detail = self._last_message() or f"{what} returned {_STATUS[status]}"
        raise RunError(self.name, detail, t)

    def _call(self, what: str, fn, *args, t: float = 0.0) -> None:
        try:
            fn(*args)
        except Exception as exc:  # fmpy raises FMICallException on error statuses
            status = getattr(exc, "status", 3)
            self._fail(what, status, t)

    # -- set-up --------------------------------------------------------------------------
    def set_parameters(self, params: dict) -> None:
        s = self.slave
        for name, value in params.items():
            v = self.vars[name]
            if v.type == "Real":
                self._call(f"setting {name}", s.setReal, [v.valueReference], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                self._call(f"setting {name}", s.setInteger, [v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self._call(f"setting {name}", s.setBoolean, [v.valueReference], [bool(value)])
            else:
                self._call(f"setting {name}", s.setString, [v.valueReference], [str(value)])

    def enter_initialization(self, start: float, stop: float) -> None:
        self._call("fmi2SetupExperiment", self.slave.setupExperiment, None, start, stop)
        self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)

    def bind(self, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> None:
        """Prepare value-reference and value arrays for the loop (names, types)."""
        def arrays(items, ctype):
            vrs = [self.vars[n].valueReference for n, t in items]
            return ((ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))())

        self._in_real_pos = [i for i, (_, t) in enumerate(inputs) if t == "Real"]
        self._in_int_pos = [i for i, (_, t) in enumerate(inputs) if t != "Real"]
        self._in_real = arrays([inputs[i] for i in self._in_real_pos], ctypes.c_double)
        self._in_int = arrays([inputs[i] for i in self._in_int_pos], ctypes.c_int)
        self._out_types = [t for _, t in outputs]
        self._out_real = arrays([o for o in outputs if o[1] == "Real"], ctypes.c_double)
        self._out_int = arrays([o for o in outputs if o[1] != "Real"], ctypes.c_int)
        self._all_real_in = len(self._in_int_pos) == 0
        self._all_real_out = all(t == "Real" for t in self._out_types)

    def set_inputs(self, values) -> None:
        vr, n, buf = self._in_real
        if self._all_real_in:
            buf[:] = values
        else:
            buf[:] = [values[i] for i in self._in_real_pos]
            ivr, ni, ibuf = self._in_int
            ibuf[:] = [int(values[i]) for i in self._in_int_pos]
            if self._fSetInteger(self._c, ivr, ni, ibuf) > _FMI_WARNING:
                self._fail("fmi2SetInteger", 3, 0.0)
        if n and self._fSetReal(self._c, vr, n, buf) > _FMI_WARNING:
            self._fail("fmi2SetReal", 3, 0.0)

    def do_step(self, t: float, h: float) -> None:
        status = self._fDoStep(self._c, t, h, 1)
        if status > _FMI_WARNING:
            self._fail("fmi2DoStep", status, t)

    def get_outputs(self):
        vr, n, buf = self._out_real
        if n and self._fGetReal(self._c, vr, n, buf) > _FMI_WARNING:
            self._fail("fmi2GetReal", 3, 0.0)
        if self._all_real_out:
            return buf[:]
        ivr, ni, ibuf = self._out_int
        if ni and self._fGetInteger(self._c, ivr, ni, ibuf) > _FMI_WARNING:
            self._fail("fmi2GetInteger", 3, 0.0)
        reals, ints = iter(buf[:]), iter(ibuf[:])
        return [next(reals) if t == "Real" else next(ints) for t in self._out_types]

    def terminate(self) -> None:
        if self._terminated:
            return
        self._terminated = True
        try:
            self.slave.terminate()
        except Exception:
            pass
        try:
            self.slave.freeInstance()
        except Exception:
            pass
        shutil.rmtree(self._unzipdir, ignore_errors=True)
