"""Running component instances: an FMU loaded with fmpy (FMI 2.0 or 3.0), the same FMU in a
process of its own (:mod:`master.cosim.isolation`), or a library's kind in-process.

Each follows the :class:`Instance` protocol, the stepping loop's only view of a component
(:mod:`master.cosim.engine`). The FMU instance prepares its value reference and value
arrays once, in ``bind``, and calls the FMI functions through ctypes directly in the loop:
no name look-up and no allocation per step.
"""
from __future__ import annotations

import contextlib
import ctypes
import functools
import math
import operator
import sys
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from .errors import Ended, RunError
from .fmu_info import FMI3_TYPES, array_shape, array_start, model_description

if TYPE_CHECKING:       # not at run time: an isolated FMU's process (master.cosim.isolation)
    from .scenario import Component   # needs none of the scenario module's imports


class Instance(Protocol):
    """What the loop calls, in this order (FMI 2.0's names in brackets):

    1. ``bind(inputs, outputs)``: the (name, type) lists of the inputs it will be given and
       the outputs it will be asked for, in the order of every later call;
    2. ``setup(start, stop)`` [fmi2SetupExperiment], then ``set_parameters(values)``;
    3. ``enter_initialization()``, then ``check_parameters(values)`` (each parameter read
       back; one that does not hold the value set raises :class:`RunError`);
    4. rounds of ``set_inputs(values)`` and ``get_initial_outputs()`` in initialisation
       mode until the outputs settle;
    5. ``exit_initialization()``, ``check_parameters(values, after)``, ``get_outputs()``;
    6. per step: ``set_inputs(values)`` (if it has inputs), ``do_step(t, h)``,
       ``get_outputs()`` (a sequence in the order bound); ``do_step`` of an FMU that asks
       to end the simulation raises :class:`master.cosim.errors.Ended` (not a failure:
       its outputs are still read, the other components finish the tick, the run ends);
    7. after the last step ``check_parameters(values, "the last step")``; ``terminate()``
       always, once, whatever happened (also after an error in any call above).

    A failure in any call raises :class:`RunError` naming the instance; ``mode`` says
    what the instance is (``fmu``, ``in-process``) and ``messages`` holds what it logged.
    """

    name: str
    mode: str
    messages: list

    def setup(self, start: float, stop: float) -> None: ...
    def set_parameters(self, params: dict[str, Any]) -> None: ...
    def enter_initialization(self) -> None: ...
    def check_parameters(self, params: dict[str, Any], after: str | None = None) -> None: ...
    def bind(self, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> None: ...
    def set_inputs(self, values: Sequence) -> None: ...
    def get_initial_outputs(self) -> Sequence: ...
    def exit_initialization(self) -> None: ...
    def do_step(self, t: float, h: float) -> None: ...
    def get_outputs(self) -> Sequence: ...
    def terminate(self) -> None: ...


_FMI_WARNING = 1
#: FMU log messages by instance name (see FmuInstance.__init__)
_MESSAGES: dict[str, list[tuple[int, str]]] = {}
_STATUS = ["ok", "warning", "discard", "error", "fatal", "pending"]


#: FMU files unpacked in this process: (path, device, inode, size, mtime) -> folder; a
#: version of a file is unpacked once (its instances share the folder, as they share its
#: library), kept until the process exits
_UNPACKED: dict[tuple, str] = {}


def _unpacked(path: Path, unpack_root: Path | None) -> tuple[str, bool]:
    """(folder, whether the instance owns it): the FMU's files but its ``sources`` and
    ``documentation`` (no master reads them), unpacked once per version of the file for
    the process, or, with ``unpack_root``, into a new folder there for the instance."""
    from fmpy import extract

    def needed(name: str) -> bool:
        return not name.startswith(("sources/", "documentation/"))

    if unpack_root is not None:
        folder = tempfile.mkdtemp(prefix=f"{path.stem}-", dir=unpack_root)
        extract(str(path), unzipdir=folder, include=needed)
        return folder, True
    st = path.stat()
    key = (str(path.resolve()), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)
    folder = _UNPACKED.get(key)
    if folder is None or not Path(folder).is_dir():
        if not _UNPACKED:
            import atexit

            atexit.register(_forget_unpacked)
        folder = tempfile.mkdtemp(prefix=f"{path.stem}-")
        extract(str(path), unzipdir=folder, include=needed)
        _UNPACKED[key] = folder
    return folder, False


def _forget_unpacked() -> None:
    for folder in _UNPACKED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _UNPACKED.clear()


@contextlib.contextmanager
def _sys_path_kept(ours: bool = False):
    """A pythonfmu FMU puts its ``resources`` folder first on the host's ``sys.path`` when
    it is instantiated, where it would shadow the master's own packages for every later
    import, and for the processes the master spawns (multiprocessing and Dask pass
    ``sys.path`` on): an FMU's copy of a package would be imported in their place, even
    from the end of the path (an editable install's packages are found after it). What
    one of our FMUs adds is taken out again (its modules are imported by then); what
    another tool's adds is moved to the end, where it still serves that FMU's later
    imports."""
    before = list(sys.path)
    try:
        yield
    finally:
        added = [p for p in sys.path if p not in before]
        if added:
            kept = [p for p in sys.path if p not in added]
            sys.path[:] = kept if ours else kept + added


def _ours(md) -> bool:
    """Whether an FMU is one of this project's (its model description's author)."""
    return (getattr(md, "author", None) or "") == "orthoglide-cosim"


_SPECS: dict[type, list] = {}    # a slave class -> its FMI functions' ctypes declarations


@functools.lru_cache(maxsize=None)
def _fast(cls):
    """A subclass of fmpy's FMU2Slave or FMU3Slave that declares the FMI functions of each
    library it loads from a table made once per class (fmpy inspects every function's
    signature for every instance: about 1 ms an instance)."""

    class Fast(cls):
        def _loadFunctions(self) -> None:
            specs = _SPECS.get(cls)
            if specs is None:
                super()._loadFunctions()
                _SPECS[cls] = [(name, f.argnames, f.argtypes, f.restype)
                               for name, f in self._functions.items()]
                return
            for name, argnames, argtypes, restype in specs:
                c_fun = getattr(self.dll, name)
                c_fun.argnames, c_fun.argtypes, c_fun.restype = argnames, argtypes, restype
                self._functions[name] = c_fun

    Fast.__name__ = cls.__name__          # fmpy picks the FMI prefix by the class's name
    return Fast


def _holds(got, want) -> bool:
    """A parameter read back holds the value set (exactly; NaN holds NaN)."""
    if isinstance(want, float) and want != want:
        return got != got
    return got == want


class PyInstance:
    """A library's component kind driven directly, without FMI: its model object
    (:attr:`master.cosim.kinds.Kind.model`), with the variables as attributes."""

    mode = "in-process"

    def __init__(self, comp: Component):
        from . import kinds

        kind = kinds.get(comp.kind) if comp.kind else None
        if kind is None:
            raise RunError(comp.name, f"{comp.label} is not a component kind of an installed "
                           "library, so it cannot run in-process (run it in fmu mode)", 0.0,
                           during="loading")
        self.name = comp.name
        self.obj = kind.model()
        self._error = kind.errors or ()
        self.messages: list[str] = []

    def setup(self, start: float, stop: float) -> None:
        pass

    def set_parameters(self, params: dict) -> None:
        for k, v in params.items():
            setattr(self.obj, k, v)

    def enter_initialization(self) -> None:
        pass

    def check_parameters(self, params: dict, after: str | None = None) -> None:
        pass

    def get_initial_outputs(self):
        """The outputs in initialisation mode, from the inputs and parameters given so
        far, as our FMU slaves compute them (:mod:`orthoglide.fmi`)."""
        try:
            self.obj.initialize()
        except self._error:
            pass       # inputs not consistent yet (an upstream output still at its start)
        return self.get_outputs()

    def exit_initialization(self) -> None:
        try:
            self.obj.initialize()
        except self._error as exc:
            raise RunError(self.name, str(exc), 0.0, during="initialisation") from None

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


class StepInstance:
    """A library's kind whose model is a compiled step, driven on its arrays without FMI
    (in-process): the model object's ``step_arrays()`` gives the step, ``call(op, p, x, u,
    y, t, h)`` with ``op`` its ``init`` or ``step`` code, returning 0 or a failure whose
    sentence is ``message()``; the arrays ``p`` (parameters), ``x`` (state), ``u``
    (inputs, named by ``inputs``) and ``y`` (outputs, named by ``outputs``); ``address``,
    the step's machine code (the C signature of :mod:`native_code`), which the compiled
    tick loop calls directly, or None. The parameters are the model object's attributes
    until initialisation starts; from then on the values live in the arrays."""

    mode = "in-process"

    def __init__(self, comp: Component, obj, errors=()):
        self.name = comp.name
        self.obj = obj
        self._error = errors or (Exception,)
        self.messages: list[str] = []
        self.arrays = None
        self._t = 0.0

    def setup(self, start: float, stop: float) -> None:
        pass

    def set_parameters(self, params: dict) -> None:
        for k, v in params.items():
            setattr(self.obj, k, v)

    def bind(self, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> None:
        self._bound = ([n for n, _ in inputs], [n for n, _ in outputs])

    def enter_initialization(self) -> None:
        try:
            a = self.arrays = self.obj.step_arrays()
        except self._error as exc:
            raise RunError(self.name, str(exc), 0.0, during="initialisation") from None
        ins, outs = self._bound
        self.in_index = [a.inputs.index(n) for n in ins]
        self.out_index = [a.outputs.index(n) for n in outs]
        self._set = (lambda values: None) if not ins else self._setter()
        self._get = operator.itemgetter(*self.out_index) if outs else None
        self._n_out = len(outs)

    def _setter(self):
        u, idx = self.arrays.u, self.in_index
        pairs = list(enumerate(idx))

        def put(values) -> None:
            for j, i in pairs:
                u[i] = values[j]
        return put

    def check_parameters(self, params: dict, after: str | None = None) -> None:
        pass

    def set_inputs(self, values) -> None:
        self._set(values)

    def _call(self, op: int, t: float, h: float) -> int:
        a = self.arrays
        return a.call(op, a.p, a.x, a.u, a.y, t, h)

    def get_initial_outputs(self):
        """The outputs in initialisation mode, from the inputs and parameters given so
        far (a failure is not one yet: an upstream output may be at its start value)."""
        self._call(self.arrays.init, 0.0, 0.0)
        return self.get_outputs()

    def exit_initialization(self) -> None:
        if self._call(self.arrays.init, 0.0, 0.0):
            raise RunError(self.name, self.arrays.message(), 0.0, during="initialisation")

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        if self._call(self.arrays.step, t, h):
            raise RunError(self.name, self.arrays.message(), t)

    def _fail(self, what: str, status: int, t: float | None = None):
        """The failure of a step the compiled loop made (status -1: the step raised)."""
        text = self.arrays.message() if status > 0 else (
            "its compiled step raised an error instead of returning a status (a bug: "
            "its numba version gives the message)")
        raise RunError(self.name, text, self._t if t is None else t)

    def get_outputs(self):
        y = self.arrays.y.tolist()
        if self._n_out == 1:
            return (self._get(y),)
        return self._get(y) if self._get else ()

    def terminate(self) -> None:
        pass


class _FmuBase:
    """What the FMI 2.0 and FMI 3.0 instances share: messages, errors, the end."""

    def _last_message(self) -> str:
        """The newest warning-or-worse message, preferring the FMU's own words to
        pythonfmu's generic 'Fatal py exception' wrapper that may follow them."""
        bad = [m.strip() for st, m in self.messages if st >= 2 and m.strip()]
        own = [m for m in bad if not m.startswith("Fatal py exception")]
        if own:
            return own[-1].splitlines()[-1]
        return bad[-1].splitlines()[-1] if bad else ""

    def _raise_failure(self, what: str, status: int, t: float | None = None):
        detail = self._last_message() or f"{what} returned {_STATUS[status]}"
        during = "initialisation" if self.state in ("instantiated", "initialising") else "step"
        self.state = "error"
        raise RunError(self.name, detail, self._t if t is None else t, during=during)

    def _may_free(self) -> bool:
        return True

    def get_initial_outputs(self):
        """The outputs in initialisation mode: what the FMU reports there."""
        return self.get_outputs()

    def check_parameters(self, params: dict, after: str | None = None) -> None:
        """Read every parameter set back: one that does not hold its value is an error
        (``after``: the call it is checked after; default the last FMI call of the set-up)."""
        for name, want, got in self._read_all(params):
            if isinstance(got, bytes):
                got = got.decode("utf-8", "replace")
            if not _holds(got, want):
                during = "step" if after else "initialisation"
                raise RunError(self.name, f"{self.path.name}: parameter {name} was set to "
                               f"{want!r} but reads back {got!r} after "
                               f"{after or self._last_call}: the FMU does not keep the value, "
                               "so the run would silently use another one", self._t,
                               during=during)

    def terminate(self) -> None:
        """End the instance with the calls its state allows: fmi*Terminate only after a
        complete initialisation with no error since, then fmi*FreeInstance. The library is
        unloaded then (its static state gone with it), but for our standalone FMUs, which
        have none: those stay loaded for the next runs of the process."""
        if self.state == "done":
            return
        if self.state == "ready":
            try:
                self.slave.terminate()
            except Exception:
                pass
        if self._may_free():
            ours = (self.md.generationTool or "").startswith("orthoglide-cosim (native)")
            try:
                if ours:
                    free = getattr(self.slave, "fmi2FreeInstance", None) or \
                        self.slave.fmi3FreeInstance
                    free(self.slave.component)
                else:
                    self.slave.freeInstance()
            except Exception:
                pass
        self.state = "done"
        del self.messages[:]
        if self._owned:
            shutil.rmtree(self._unzipdir, ignore_errors=True)


def _log2(env, instance, status, category, message) -> None:
    # pythonfmu FMUs share one library (same soname), and a message may reach the logger
    # of another instance: file it under the instance name it carries
    name = instance.decode("utf-8", "replace") if instance else ""
    kept = _MESSAGES.setdefault(name, [])
    kept.append((status, message.decode("utf-8", "replace")))
    if len(kept) > 200:          # keep the recent ones: a chatty FMU must not grow
        del kept[:100]


_LOGGER2: list = []


def _fmi2_logger(logger_type):
    """The one FMI 2.0 logger of the process, which lives as long as it does. fmpy's
    native logger proxy (``addLoggerProxy``) keeps the last logger it was given in a
    global, through which every later FMU's messages pass, fmpy's own ``simulate_fmu``'s
    included: a logger freed with its instance would be called after its end (a crash)."""
    if not _LOGGER2:
        _LOGGER2.append(logger_type(_log2))
    return _LOGGER2[0]


class FmuInstance(_FmuBase):
    """An FMI 2.0 co-simulation FMU loaded with fmpy."""

    mode = "fmu"

    def __init__(self, comp: Component, path: Path, unpack_root: Path | None = None):
        from fmpy import calloc, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                               fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                               fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy

        self.name = comp.name
        self.path = Path(path)
        md = model_description(path)
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self._unzipdir, self._owned = _unpacked(self.path, Path(unpack_root) if unpack_root
                                                else None)
        self.messages: list[tuple[int, str]] = _MESSAGES.setdefault(comp.name, [])
        self.messages.clear()

        cb = fmi2CallbackFunctions()
        cb.logger = _fmi2_logger(fmi2CallbackLoggerTYPE)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(ctypes.byref(cb))
        self._callbacks = cb     # keep the callbacks alive as long as the instance
        # the FMI state of the instance, so that only calls the standard allows are made:
        # none -> instantiated -> initialising -> ready, or error after a failed call
        self.state = "none"
        self._t = 0.0
        self.slave = None
        try:
            self.slave = _fast(FMU2Slave)(guid=md.guid, unzipDirectory=self._unzipdir,
                                   modelIdentifier=md.coSimulation.modelIdentifier,
                                   instanceName=comp.name)
            with _sys_path_kept(_ours(md)):
                self.slave.instantiate(callbacks=cb, loggingOn=True)
        except Exception as exc:  # a missing FMI function, or fmi2Instantiate returned NULL
            reason = self._last_message() or f"{type(exc).__name__}: {exc}"
            if self.slave is not None:
                try:
                    self.slave.freeLibrary()
                except Exception:
                    pass
            if self._owned:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
            raise RunError(self.name, f"{self.path.name} could not be instantiated: {reason}",
                           0.0, during="loading") from None
        self.state = "instantiated"
        self._c = self.slave.component
        f = self.slave._functions
        self._fGetReal, self._fSetReal = f["fmi2GetReal"], f["fmi2SetReal"]
        self._fGetInteger, self._fSetInteger = f["fmi2GetInteger"], f["fmi2SetInteger"]
        self._fGetBoolean, self._fSetBoolean = f["fmi2GetBoolean"], f["fmi2SetBoolean"]
        self._fGetString, self._fSetString = f["fmi2GetString"], f["fmi2SetString"]
        self._fDoStep = f["fmi2DoStep"]

    # -- errors --------------------------------------------------------------------------
    def _fail(self, what: str, status: int, t: float | None = None):
        if what == "fmi2DoStep" and status == 2:
            # fmi2Discard that is not a request to end (see do_step): a failure, said as one
            own = self._last_message()
            self.state = "error"
            raise RunError(self.name, "fmi2DoStep returned fmi2Discard: it did not complete "
                           "the step and does not ask to end the simulation (fmi2Terminated "
                           "is false); this master does not retry a step with a smaller one"
                           + (f" ({own})" if own else ""), self._t if t is None else t)
        self._raise_failure(what, status, t)

    def ended(self, t: float, h: float) -> Ended | None:
        """After fmi2DoStep returned fmi2Discard: the :class:`Ended` of an FMU that asks to
        end the simulation (fmi2GetBooleanStatus(fmi2Terminated) true; how far it got from
        fmi2GetRealStatus(fmi2LastSuccessfulTime), as the standard says to), or None (a
        discarded step: a failure)."""
        f = self.slave._functions
        flag, reached = ctypes.c_int(0), ctypes.c_double(0.0)
        try:
            if f["fmi2GetBooleanStatus"](self._c, 3, ctypes.byref(flag)) > _FMI_WARNING \
                    or not flag.value:
                return None
            ok = f["fmi2GetRealStatus"](self._c, 2, ctypes.byref(reached)) <= _FMI_WARNING
        except Exception:       # noqa: BLE001 - a library without the function
            return None
        return Ended(self.name, t, t + h, reached.value if ok else None,
                     "fmi2DoStep returned fmi2Discard with fmi2Terminated true")

    def _call(self, what: str, fn, *args):
        try:
            return fn(*args)
        except Exception as exc:  # fmpy raises FMICallException on error statuses
            status = getattr(exc, "status", 3)
            self._fail(what, status)

    # -- set-up --------------------------------------------------------------------------
    _CONVERT = {"Real": float, "Integer": int, "Enumeration": int, "Boolean": bool,
                "String": str}

    def _accessors(self, vtype: str):
        s = self.slave
        return {"Real": (s.getReal, s.setReal), "Integer": (s.getInteger, s.setInteger),
                "Enumeration": (s.getInteger, s.setInteger),
                "Boolean": (s.getBoolean, s.setBoolean),
                "String": (s.getString, s.setString)}[vtype]

    def setup(self, start: float, stop: float) -> None:
        self._call("fmi2SetupExperiment", self.slave.setupExperiment, None, start, stop)
        self._last_call = "fmi2SetupExperiment"

    def set_parameters(self, params: dict) -> None:
        for name, value in params.items():
            v = self.vars[name]
            _, put = self._accessors(v.type)
            self._call(f"setting {name}", put, [v.valueReference],
                       [self._CONVERT[v.type](value)])

    def _read_back(self, name: str, value):
        v = self.vars[name]
        get, _ = self._accessors(v.type)
        return self._CONVERT[v.type](value), self._call(f"reading {name} back", get,
                                                        [v.valueReference])[0]

    def _read_all(self, params: dict):
        """(name, value set, value read) of every parameter: one call per type (one by
        one, naming the parameter, if that call fails)."""
        by_type: dict[str, list[str]] = {}
        for name in params:
            by_type.setdefault(self.vars[name].type, []).append(name)
        for vtype, names in by_type.items():
            get, _ = self._accessors(vtype)
            try:
                got = get([self.vars[n].valueReference for n in names])
            except Exception:  # noqa: BLE001 - fmpy's FMICallException: say which one
                for n in names:
                    yield (n, *self._read_back(n, params[n]))
                continue
            convert = self._CONVERT[vtype]
            for n, g in zip(names, got):
                yield n, convert(params[n]), g

    def enter_initialization(self) -> None:
        self._call("fmi2EnterInitializationMode", self.slave.enterInitializationMode)
        self.state = "initialising"
        self._last_call = "fmi2EnterInitializationMode"

    def exit_initialization(self) -> None:
        self._call("fmi2ExitInitializationMode", self.slave.exitInitializationMode)
        self.state = "ready"
        self._last_call = "fmi2ExitInitializationMode"

    def bind(self, inputs: list[tuple[str, str]], outputs: list[tuple[str, str]]) -> None:
        """Prepare value-reference and value arrays for the loop (names, types). Each type
        goes through its own FMI function (an Enumeration through fmi2GetInteger, as FMI
        2.0 says); a String through fmi2GetString/fmi2SetString, as Python ``str``."""
        def arrays(items, ctype):
            vrs = [self.vars[n].valueReference for n, t in items]
            return ((ctypes.c_uint * len(vrs))(*vrs), len(vrs), (ctype * len(vrs))())

        def kind(t):
            return t if t in ("Real", "Boolean", "String") else "Integer"

        self._in_pos = {k: [i for i, (_, t) in enumerate(inputs) if kind(t) == k]
                        for k in ("Real", "Integer", "Boolean", "String")}
        self._in_real = arrays([inputs[i] for i in self._in_pos["Real"]], ctypes.c_double)
        self._in_int = arrays([inputs[i] for i in self._in_pos["Integer"]], ctypes.c_int)
        self._in_bool = arrays([inputs[i] for i in self._in_pos["Boolean"]], ctypes.c_int)
        self._in_str = arrays([inputs[i] for i in self._in_pos["String"]], ctypes.c_char_p)
        self._out_types = [kind(t) for _, t in outputs]
        self._out_real = arrays([o for o in outputs if kind(o[1]) == "Real"], ctypes.c_double)
        self._out_int = arrays([o for o in outputs if kind(o[1]) == "Integer"], ctypes.c_int)
        self._out_bool = arrays([o for o in outputs if kind(o[1]) == "Boolean"], ctypes.c_int)
        self._out_str = arrays([o for o in outputs if kind(o[1]) == "String"], ctypes.c_char_p)
        self._out_str_names = [n for n, t in outputs if kind(t) == "String"]
        self._all_real_in = not any(self._in_pos[k] for k in ("Integer", "Boolean", "String"))
        self._all_real_out = all(t == "Real" for t in self._out_types)

    def set_inputs(self, values) -> None:
        vr, n, buf = self._in_real
        if self._all_real_in:
            buf[:] = values
        else:
            buf[:] = [values[i] for i in self._in_pos["Real"]]
            for key, (ivr, ni, ibuf), fn, name in (
                    ("Integer", self._in_int, self._fSetInteger, "fmi2SetInteger"),
                    ("Boolean", self._in_bool, self._fSetBoolean, "fmi2SetBoolean")):
                if ni:
                    ibuf[:] = [int(values[i]) for i in self._in_pos[key]]
                    status = fn(self._c, ivr, ni, ibuf)
                    if status > _FMI_WARNING:
                        self._fail(name, status)
            svr, ns, sbuf = self._in_str
            if ns:        # the bytes live in sbuf until the next call; the FMU copies them
                sbuf[:] = [values[i].encode("utf-8") for i in self._in_pos["String"]]
                status = self._fSetString(self._c, svr, ns, sbuf)
                if status > _FMI_WARNING:
                    self._fail("fmi2SetString", status)
        if n:
            status = self._fSetReal(self._c, vr, n, buf)
            if status > _FMI_WARNING:
                self._fail("fmi2SetReal", status)

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        status = self._fDoStep(self._c, t, h, 1)
        if status > _FMI_WARNING:
            end = self.ended(t, h) if status == 2 else None
            if end is not None:
                raise end           # the FMU ends the run: the loop finishes the tick
            self._fail("fmi2DoStep", status, t)

    def get_outputs(self):
        vr, n, buf = self._out_real
        if n:
            status = self._fGetReal(self._c, vr, n, buf)
            if status > _FMI_WARNING:
                self._fail("fmi2GetReal", status)
        if self._all_real_out:
            return buf[:]
        got = {"Real": iter(buf[:])}
        for key, (ivr, ni, ibuf), fn, name in (
                ("Integer", self._out_int, self._fGetInteger, "fmi2GetInteger"),
                ("Boolean", self._out_bool, self._fGetBoolean, "fmi2GetBoolean")):
            if ni:
                status = fn(self._c, ivr, ni, ibuf)
                if status > _FMI_WARNING:
                    self._fail(name, status)
            got[key] = iter(ibuf[:])
        if self._out_str[1]:
            got["String"] = iter(self._strings())
        return [next(got[t]) for t in self._out_types]

    def _strings(self) -> list[str]:
        """The String outputs, copied out of the FMU's memory (valid until its next call)
        and decoded; a NULL or a value that is not UTF-8 (as FMI 2.0 requires) is an error
        naming the variable, not a value made up."""
        svr, ns, sbuf = self._out_str
        status = self._fGetString(self._c, svr, ns, sbuf)
        if status > _FMI_WARNING:
            self._fail("fmi2GetString", status)
        out = []
        for name, raw in zip(self._out_str_names, sbuf[:]):
            try:
                out.append(raw.decode("utf-8"))
            except (AttributeError, UnicodeDecodeError):
                what = "NULL" if raw is None else f"bytes that are not UTF-8 ({raw[:40]!r})"
                during = "initialisation" if self.state in ("instantiated", "initialising") \
                    else "step"
                self.state = "error"
                raise RunError(self.name, f"{self.path.name}: fmi2GetString gave {what} for "
                               f"{name}", self._t, during=during) from None
        return out

    def _may_free(self) -> bool:
        # freeing a pythonfmu instance whose initialisation failed crashes the process
        return self.state != "error" or not (self.md.generationTool or "").startswith(
            "PythonFMU")


class FmuInstance3(_FmuBase):
    """An FMI 3.0 co-simulation FMU loaded with fmpy (its Pythonic calls: these FMUs are few
    in a scenario, and FMI 3.0 numbers value references across types)."""

    mode = "fmu"

    def __init__(self, comp: Component, path: Path, unpack_root: Path | None = None):
        from fmpy.fmi3 import FMU3Slave

        self.name = comp.name
        self.path = Path(path)
        self.md = md = model_description(path)
        self.vars = {v.name: v for v in md.modelVariables}
        self._unzipdir, self._owned = _unpacked(self.path, Path(unpack_root) if unpack_root
                                                else None)
        self.messages: list[tuple[int, str]] = []

        def logger(env, status, category, message):
            self.messages.append((status, message.decode("utf-8", "replace")))
            if len(self.messages) > 200:
                del self.messages[:100]

        self.state = "none"
        self._t = 0.0
        try:
            self.slave = _fast(FMU3Slave)(guid=md.guid, unzipDirectory=self._unzipdir,
                                   modelIdentifier=md.coSimulation.modelIdentifier,
                                   instanceName=comp.name)
            with _sys_path_kept(_ours(md)):
                self.slave.instantiate(loggingOn=True, logMessage=logger)
        except Exception as exc:
            if self._owned:
                shutil.rmtree(self._unzipdir, ignore_errors=True)
            reason = self._last_message() or f"{type(exc).__name__}: {exc}"
            raise RunError(self.name, f"{self.path.name} could not be instantiated: {reason}",
                           0.0, during="loading") from None
        self.state = "instantiated"

    def _fail(self, what: str, status: int = 3):
        self._raise_failure(what, status)

    def _call(self, what, fn, *args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:
            self._fail(what, getattr(exc, "status", 3))

    def _accessor(self, prefix: str, fmi_type: str):
        fmi_type = "Int64" if fmi_type == "Enumeration" else fmi_type
        name = fmi_type if fmi_type in FMI3_TYPES else None
        if name is None:
            raise RunError(self.name, f"FMI 3.0 type {fmi_type} is not supported", self._t)
        return getattr(self.slave, prefix + name)

    @staticmethod
    def _convert(fmi_type: str):
        """The Python type a value of this FMI 3.0 type is passed as."""
        return {"Boolean": bool, "String": str}.get(
            fmi_type, float if fmi_type.startswith("Float") else int)

    def set_parameters(self, params: dict) -> None:
        arrays: dict[str, tuple] = {}      # an array's name -> (variable, its values)
        for name, value in params.items():
            v, k = self._element(name)
            if not array_shape(v):
                self._call(f"setting {name}", self._accessor("set", v.type),
                           [v.valueReference], [self._convert(v.type)(value)])
                continue
            values = arrays.setdefault(v.name, (v, self._start(v)))[1]
            convert = self._convert(v.type)
            if k is None:
                values[:] = [convert(x) for x in _row_major(value)]
            else:
                values[k] = convert(value)
        for name, (v, values) in arrays.items():   # one call per array, all its elements
            self._call(f"setting {name}", self._accessor("set", v.type), [v.valueReference],
                       values)

    # -- FMI 3.0 arrays: the scenario's element variables are A[i,j] (1-based, row-major) --
    def _element(self, name: str):
        """(the model variable, the element's position in it in row-major order) for an
        element name ``A[i,j]``; (the variable, None) for a variable's own name."""
        v = self.vars.get(name)
        if v is not None:
            return v, None
        base, _, rest = name.rpartition("[")
        v = self.vars[base]
        k = 0
        for i, n in zip(rest.rstrip("]").split(","), array_shape(v)):
            k = k * n + int(i) - 1
        return v, k

    def _start(self, v) -> list:
        """An array's start values (the model description's; zeros if it declares none),
        which the elements the master does not set keep when it sets the whole array."""
        start = array_start(v)
        if start is None:
            start = [self._convert(v.type)(0)] * math.prod(array_shape(v))
        return list(start)

    def _groups(self, items, inputs: bool) -> list:
        """Per FMI type: (setter, getter, positions in ``items``, value references, each
        position's index among the values, the values' count, a buffer of the inputs'
        values). Every array is got or set whole, once per call (the FMU takes arrays only
        whole); for scalars only, count and buffer are None and the call is the plain one."""
        by: dict[str, list] = {}
        for pos, (n, _) in enumerate(items):
            v, k = self._element(n)
            by.setdefault(v.type, []).append((pos, v, k))
        out = []
        for t, g in by.items():
            if not any(array_shape(v) for _, v, _ in g):
                out.append((self._accessor("set", t), self._accessor("get", t),
                            [p for p, _, _ in g], [v.valueReference for _, v, _ in g],
                            None, None, None))
                continue
            offset: dict[str, int] = {}
            vrs, buf = [], []
            for _, v, _ in g:
                if v.name not in offset:
                    offset[v.name] = len(buf)
                    vrs.append(v.valueReference)
                    buf += self._start(v) if array_shape(v) else [None]  # always given
            index = [offset[v.name] + (k or 0) for _, v, k in g]
            out.append((self._accessor("set", t), self._accessor("get", t),
                        [p for p, _, _ in g], vrs, index, len(buf), buf if inputs else None))
        return out

    def setup(self, start: float, stop: float) -> None:
        self._experiment = (start, stop)      # FMI 3.0 passes them on entering initialisation
        self._last_call = "fmi3InstantiateCoSimulation"

    def _read_back(self, name: str, value):
        v = self.vars[name]
        return self._convert(v.type)(value), self._call(
            f"reading {name} back", self._accessor("get", v.type), [v.valueReference])[0]

    def _read_all(self, params: dict):
        for name, value in params.items():
            v, k = self._element(name)
            if array_shape(v):
                yield (name, *self._read_array(name, v, k, value))
                continue
            yield (name, *self._read_back(name, value))

    def _read_array(self, name: str, v, k: int | None, value):
        """(value set, value read) of an array parameter or one of its elements."""
        convert = self._convert(v.type)
        got = self._call(f"reading {name} back", self._accessor("get", v.type),
                         [v.valueReference], math.prod(array_shape(v)))
        if k is None:
            return [convert(x) for x in _row_major(value)], list(got)
        return convert(value), got[k]

    def enter_initialization(self) -> None:
        start, stop = self._experiment
        self._call("fmi3EnterInitializationMode", self.slave.enterInitializationMode,
                   startTime=start, stopTime=stop)
        self.state = "initialising"
        self._last_call = "fmi3EnterInitializationMode"

    def exit_initialization(self) -> None:
        self._call("fmi3ExitInitializationMode", self.slave.exitInitializationMode)
        self.state = "ready"
        self._last_call = "fmi3ExitInitializationMode"

    def bind(self, inputs, outputs) -> None:
        self._in = self._groups(inputs, True)
        self._out = self._groups(outputs, False)
        self._n_out = len(outputs)

    def set_inputs(self, values) -> None:
        for setter, _, pos, vrs, index, _, buf in self._in:
            if buf is None:
                self._call("fmi3Set", setter, vrs, [values[p] for p in pos])
                continue
            for p, i in zip(pos, index):
                buf[i] = values[p]
            self._call("fmi3Set", setter, vrs, buf)

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        _, terminate, _, reached = self._call("fmi3DoStep", self.slave.doStep, t, h)
        if terminate:
            raise self.ended(t, h, reached)

    def ended(self, t: float, h: float, reached: float | None) -> Ended:
        """The :class:`Ended` of a step that set terminateSimulation: the FMU asks to end
        the run (fmi3DoStep returned OK); ``reached``, its lastSuccessfulTime, says whether
        it completed the step (fmpy keeps that step's row at t + h whatever it says)."""
        return Ended(self.name, t, t + h, reached, "fmi3DoStep set terminateSimulation")

    def get_outputs(self):
        out = [0.0] * self._n_out
        for _, getter, pos, vrs, index, n, _ in self._out:
            if index is None:
                for p, value in zip(pos, self._call("fmi3Get", getter, vrs)):
                    out[p] = value
                continue
            got = self._call("fmi3Get", getter, vrs, n)
            for p, i in zip(pos, index):
                out[p] = got[i]
        return out


def _row_major(value) -> list:
    """A whole array's value as the scenario gives it (a flat list, or lists nested as its
    shape) as its elements in row-major order."""
    if not isinstance(value, (list, tuple)):
        return [value]
    return [x for item in value for x in _row_major(item)]
