"""The tick loop compiled, for systems of FMI 2.0 and 3.0 FMUs: the FMUs' own functions
called from numba through their addresses.

:class:`Plan` prepares, from the engine's slots and schedule, flat arrays: each FMU's
instance handle and the addresses of its ``fmi2SetReal``, ``fmi2SetInteger``,
``fmi2SetBoolean``, ``fmi2DoStep``, ``fmi2GetReal``, ``fmi2GetInteger`` and
``fmi2GetBoolean`` (for an FMI 3.0 FMU, whose exchanged values must all be Float64:
``fmi3SetFloat64``, ``fmi3DoStep`` and ``fmi3GetFloat64``); each input's value reference
and the cache position of its source; each output's value reference and cache position;
the phases of the schedule. The ticks then run in compiled code (:func:`_ticks`), one
chunk of at most ``FLUSH_ROWS`` ticks at a time, writing the recorded values of each tick
into a buffer. Between chunks the engine's
observers run as they do after each tick of the Python loop (the recorder checks and hands
on the rows, progress, the signal flag), so a signal ends the run at the end of a chunk.

The calls and their order are those of :class:`master.cosim.instances.FmuInstance` (and
``FmuInstance3``) in the Python loop (per step: integers, booleans, then reals set; the
step; reals, integers, booleans read), on the same doubles, so the results are the same
bit for bit. A call that returns a status above Warning stops the chunk there; the
instance then raises the error the Python loop would have raised, with the FMU's own
message. A step that asks to end the simulation (FMI 3.0 terminateSimulation; FMI 2.0
fmi2Discard with fmi2GetBooleanStatus(fmi2Terminated) true) is no failure: the other
components finish the tick, its row is written, and the chunk ends after it, as the
Python loop ends (:class:`master.cosim.errors.Ended`). An output read that is NaN or
infinite (of an FMU or a compiled step) stops the chunk too: the engine names that slot
and output.

The loop also drives compiled steps without FMI (the in-process mode's
:class:`master.cosim.instances.StepInstance`): their inputs written into their arrays, the
step's machine code called, the outputs read back, the very operations of the
instance's own methods.

The loop is used when every instance is an FMI 2.0 or 3.0 FMU loaded in this process or
a compiled step whose machine code is loaded, no connection has a transform, no input
is a series and the run is not profiled, and (with ``loop="auto"``) the run is long
enough to repay loading the loop or the process has it loaded already; otherwise
:func:`why_not` says why and the engine runs its Python loop.
"""
from __future__ import annotations

import ctypes

import numpy as np

from .messages import listed

#: the FMI functions a slot's loop calls, in the columns of ``Plan.fns``
FUNCTIONS = ("fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2DoStep",
             "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetBooleanStatus")
#: an FMI 3.0 slot's, Float64 only: the C functions in the same columns (0 where unused),
#: and the names its instance reports a failure with (as in the Python loop)
FUNCTIONS3 = ("fmi3SetFloat64", "fmi3SetInt32", None, "fmi3DoStep", "fmi3GetFloat64",
              "fmi3GetInt32", None, None)
FAILURES3 = {0: "fmi3Set", 1: "fmi3Set", 3: "fmi3DoStep", 4: "fmi3Get", 5: "fmi3Get"}
#: the FMI 3.0 types the compiled loop exchanges
TYPES3 = {"Float64", "Int32"}


def _kind(t: str) -> int:
    return 2 if t == "Boolean" else (0 if t in ("Real", "Float64") else 1)


#: with ``loop="auto"``, a run of fewer component steps (ticks x components) than these
#: takes the Python loop unless the compiled one is loaded already. Where its machine code
#: is built (:mod:`native_code`, the usual case) and llvmlite is imported already (the
#: model's code is loaded: in-process, pythonfmu FMUs), loading it costs next to nothing:
#: measured in fresh processes on the square in-process, 2,800 steps took 75 ms compiled
#: (the whole simulate) and 85 ms in Python ...
MIN_STEPS_NATIVE = 1_000
#: ... where llvmlite must be imported for it (FMU mode with standalone FMUs), about 36 ms
#: more, what the Python loop spends on some 7,000 steps more than the compiled one (5,600
#: steps: 115 ms in Python, 118 ms compiled; 11,200 steps: 157 and 130 ms) ...
MIN_STEPS_NATIVE_COLD = 7_000
#: ... where it is not, numba compiles it and builds that code: about 70 ms in a process
#: that has numba imported, some 20,000 FMU steps ...
MIN_STEPS = 20_000
#: ... and about 0.6 s, numba's import and its type registries included, in one that has
#: not, some 160,000 FMU steps (40,000 ticks of 4 C FMUs took 0.52 s that way and 0.74 s
#: in Python, 5,000 ticks 0.63 s and 0.07 s)
MIN_STEPS_COLD = 160_000

_LOADED: dict = {}     # "fn": the tick loop this process calls; "origin": where from


def loaded() -> bool:
    """Whether this process has the compiled loop loaded (called once already)."""
    return "fn" in _LOADED


def origin() -> str | None:
    """``native`` (its machine code, loaded without numba) or ``numba (why)``; None
    before the loop is loaded."""
    return _LOADED.get("origin")


def _target():
    import native_code
    from pathlib import Path

    return native_code.folder("ticks", [Path(__file__).with_name("_ticks.py"),
                                        Path(__file__).with_name("_abi.py")])


def _machine_code_built() -> bool:
    import native_code

    try:
        return native_code.built(_target())
    except native_code.NativeError:
        return False


def _worth_loading(steps: int) -> bool:
    """Whether a run of ``steps`` FMU steps repays loading the compiled loop."""
    import sys

    if steps < MIN_STEPS_NATIVE:
        return False
    if steps >= MIN_STEPS_COLD or (steps >= MIN_STEPS and "numba" in sys.modules):
        return True
    if steps < MIN_STEPS_NATIVE_COLD and "llvmlite" not in sys.modules:
        return False
    return _machine_code_built()


def _load():
    """The tick loop: its machine code, built first (with numba) if it is not."""
    import native_code

    target = _target()
    try:
        fn, where = native_code.load(target, ("ticks",))["ticks"], "native"
    except native_code.NativeError:
        from ._ticks import ARGTYPES, ticks
        try:
            native_code.build(target, {"ticks": (ticks, ARGTYPES)})
            fn, where = native_code.load(target, ("ticks",))["ticks"], "native"
        except native_code.NativeError as e:
            fn, where = ticks, f"numba ({e})"
    _LOADED.update(fn=fn, origin=where)
    return fn


def _direct(inst) -> bool:
    """Whether an instance is a compiled step the loop can call without FMI."""
    from .instances import StepInstance

    return type(inst) is StepInstance and inst.arrays is not None and \
        inst.arrays.address is not None and inst.arrays.error_address is not None


def why_not(slots, series, profile: bool, n_ticks: int = 0, loop: str = "auto") -> str | None:
    """Why the compiled loop does not run these slots (None: it does). ``loop``:
    ``python`` never, ``compiled`` wherever it can, ``auto`` also not for a short run in a
    process that has not loaded it (:data:`MIN_STEPS_NATIVE` where its machine code is
    built and llvmlite imported, :data:`MIN_STEPS_NATIVE_COLD` where llvmlite is not, else
    :data:`MIN_STEPS` with numba imported, :data:`MIN_STEPS_COLD` without)."""
    from .instances import FmuInstance, FmuInstance3, StepInstance

    if loop == "python":
        return "asked for"
    if series:
        return "an input is a series of values"
    for s in slots:
        text = [n for n, t in s.binding[0] + s.binding[1] if t == "String"]
        if text:
            return (f"{s.name} exchanges the String {', '.join(text)} (the compiled loop "
                    "passes numbers only)")
    for s in slots:
        if type(s.inst) is FmuInstance3:
            elements = [n for n, _ in s.binding[0] + s.binding[1] if n not in s.inst.vars]
            if elements:
                return (f"{s.name} is an FMI 3.0 FMU exchanging array elements "
                        f"({listed(elements, 3)}; the compiled loop passes scalars only)")
            odd = sorted({s.inst.vars[n].type for n, _ in s.binding[0] + s.binding[1]}
                         - TYPES3)
            if odd:
                return (f"{s.name} is an FMI 3.0 FMU exchanging {', '.join(odd)} (the "
                        "compiled loop passes FMI 3.0 Float64 and Int32 values only)")
        elif type(s.inst) is StepInstance:
            if not _direct(s.inst):
                return (f"{s.name}'s compiled step runs in numba here (its machine code "
                        "is not loaded), which the compiled loop cannot call")
        elif type(s.inst) is not FmuInstance:
            return (f"{s.name} is not an FMI 2.0 or 3.0 FMU in this process, nor a "
                    "compiled step")
        if s.transforms:
            return f"a connection into {s.name} has a transform"
    steps = n_ticks * len(slots)
    if loop == "auto" and not loaded() and not _worth_loading(steps):
        return (f"a short run ({steps} component steps): loading the compiled loop costs "
                "more than it saves")
    return None


class Plan:
    """The arrays the compiled loop runs on (see the module docstring)."""

    def __init__(self, slots, schedule, rec_idx, cache, clock: tuple, profile: bool = False):
        from ._abi import DIRECT, FMI2, FMI3
        from .instances import FmuInstance3

        n = len(slots)
        self.slots = slots
        self.kind = np.array([DIRECT if _direct(s.inst) else
                              FMI3 if type(s.inst) is FmuInstance3 else FMI2
                              for s in slots], dtype=np.int64)
        self.comp = np.array([0 if k == DIRECT else (s.inst.slave.component or 0)
                              for s, k in zip(slots, self.kind)], dtype=np.uintp)
        self.fns = np.array([[0] * len(FUNCTIONS) if k == DIRECT else
                             [0 if f is None or (f == FUNCTIONS[-1] and
                                                 not hasattr(s.inst.slave.dll, f)) else
                              ctypes.cast(getattr(s.inst.slave.dll, f), ctypes.c_void_p).value
                              for f in (FUNCTIONS3 if k == FMI3 else FUNCTIONS)]
                             for s, k in zip(slots, self.kind)], dtype=np.uintp)
        self.every = np.array([s.every for s in slots], dtype=np.int64)
        # a direct slot's call: its wrapper's buffers (t and h; op and the arrays' sizes;
        # the arrays' pointers; a result buffer), kept alive by the plan
        self.direct = np.zeros((n, 8), dtype=np.uintp)
        self._buffers = []
        for i, (s, k) in enumerate(zip(slots, self.kind)):
            if k != DIRECT:
                continue
            a = s.inst.arrays
            fbuf = np.zeros(2)
            ibuf = np.array([a.step, len(a.p), len(a.x), len(a.u), len(a.y)], dtype=np.int64)
            pbuf = np.array([arr.ctypes.data for arr in (a.p, a.x, a.u, a.y)], dtype=np.uintp)
            obuf = np.zeros(1)
            self._buffers += [fbuf, ibuf, pbuf, obuf, a]
            self.direct[i] = [a.address, fbuf.ctypes.data, ibuf.ctypes.data, pbuf.ctypes.data,
                              obuf.ctypes.data, a.u.ctypes.data, a.y.ctypes.data,
                              a.error_address]
        # inputs and outputs: for type k and slot i, entries ptr[k, i] .. ptr[k, i + 1]; a
        # direct slot's are all of type 0, with their place in u or y as value reference
        in_vr, in_src, in_ptr = [], [], np.zeros((3, n + 1), dtype=np.int64)
        out_vr, out_dst, out_ptr = [], [], np.zeros((3, n + 1), dtype=np.int64)
        in_pos = []          # the position of each input among all slots' inputs
        first_input = np.cumsum([0] + [len(s.binding[0]) for s in slots])
        for k in range(3):
            for i, s in enumerate(slots):
                ins, outs = s.binding
                direct = self.kind[i] == DIRECT
                in_ptr[k, i] = len(in_vr)
                for j, (name, vtype) in enumerate(ins):
                    if (0 if direct else _kind(vtype)) == k:
                        in_vr.append(s.inst.in_index[j] if direct
                                     else s.inst.vars[name].valueReference)
                        in_src.append(s.src[j])
                        in_pos.append(int(first_input[i]) + j)
                out_ptr[k, i] = len(out_vr)
                for j, (name, vtype) in enumerate(outs):
                    if (0 if direct else _kind(vtype)) == k:
                        out_vr.append(s.inst.out_index[j] if direct
                                      else s.inst.vars[name].valueReference)
                        out_dst.append(s.out_offset + j)
            in_ptr[k, n] = len(in_vr)
            out_ptr[k, n] = len(out_vr)
        self.in_vr = np.array(in_vr, dtype=np.uint32)
        self.in_src = np.array(in_src, dtype=np.int64)
        self.in_pos = np.array(in_pos, dtype=np.int64)
        self.in_ptr = in_ptr
        self.out_vr = np.array(out_vr, dtype=np.uint32)
        self.out_dst = np.array(out_dst, dtype=np.int64)
        self.out_ptr = out_ptr
        self.n_latched = int(first_input[-1])
        period = schedule.period
        self.period = period
        width = max([len(ops) for ops in schedule.ops] + [1])
        self.ops = np.full((period, width, 2), -1, dtype=np.int64)
        for p in range(period):
            for j, (code, st) in enumerate(schedule.ops[p]):
                self.ops[p, j] = (code, st.slot)
        self.rec = np.array(rec_idx, dtype=np.int64)
        self.cache = np.array([float(v) for v in cache], dtype=np.float64)
        self.latched = np.zeros(max(self.n_latched, 1), dtype=np.float64)
        width = max(len(self.in_vr), len(self.out_vr), 1)
        self.real_buf = np.zeros(width, dtype=np.float64)
        self.int_buf = np.zeros(width, dtype=np.int32)
        self.flags = np.zeros(3, dtype=np.uint8)       # fmi3DoStep's three fmi3Booleans
        self.last_ok = np.zeros(1, dtype=np.float64)   # and its lastSuccessfulTime
        self.last_t = np.zeros(n, dtype=np.float64)
        self.ended = np.full(2, -1.0)                  # the slot that asked to end, its time
        self.clock = np.array(clock, dtype=np.float64)   # tick n at (a + b n) / c + s0
        # the profile: each slot's cycles from its inputs set to its outputs read, the
        # chunks' cycles in the last entry, and the chunks' wall time (s) to convert them
        self.prof = np.zeros(n + 1 if profile else 0, dtype=np.int64)
        self.prof_wall = 0.0

    def run(self, n0: int, n1: int, rows: np.ndarray):
        """Ticks n0 .. n1 - 1, their rows (the time, then the recorded values) in
        ``rows[: n1 - n0]``: returns the ticks done and, for a call that failed, (slot,
        FMI function, status), or (slot, None, None) for a slot whose outputs, just read
        into ``cache``, are not all finite (the loop stops there), or (slot, "ended", its
        lastSuccessfulTime: FMI 3.0; None: FMI 2.0) for a slot that asked to end the
        simulation in the last tick done (the others finished that tick)."""
        import time

        from ._abi import DIRECT, FMI3, NOT_FINITE, TERMINATE

        t0 = time.perf_counter()
        done, slot, call, status = _ticks(
            n0, n1, self.clock, self.period, self.comp, self.fns, self.kind, self.every,
            self.ops, self.in_vr, self.in_src, self.in_pos, self.in_ptr, self.out_vr,
            self.out_dst, self.out_ptr, self.cache, self.latched, self.real_buf,
            self.int_buf, self.flags, self.last_ok, self.rec, rows, self.last_t,
            self.direct, self.prof, self.ended)
        self.prof_wall += time.perf_counter() - t0
        for i, s in enumerate(self.slots):
            s.inst._t = float(self.last_t[i])
        if call == NOT_FINITE:
            return done, (self.slots[slot], None, None)
        if call == TERMINATE:
            reached = float(self.ended[1]) if self.kind[slot] == FMI3 else None
            self.ended[:] = -1.0
            return done, (self.slots[slot], "ended", reached)
        if status:
            kind = self.kind[slot]
            name = ("step" if kind == DIRECT else
                    FAILURES3[call] if kind == FMI3 else FUNCTIONS[call])
            return done, (self.slots[slot], name, status)
        return done, None

    def seconds(self) -> list[float]:
        """Each slot's time in the profiled chunks, s (its cycles at the rate the chunks'
        cycles ran against their wall time)."""
        total = int(self.prof[-1]) if len(self.prof) else 0
        if total <= 0:
            return [0.0] * len(self.slots)
        return [int(c) * self.prof_wall / total for c in self.prof[:-1]]


def _ticks(*args):
    """The compiled loop (:mod:`master.cosim._ticks`), loaded on first use."""
    fn = _LOADED.get("fn") or _load()
    return fn(*args)
