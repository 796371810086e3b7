"""The compiled tick loop of :mod:`master.cosim.compiled` (numba; a module of its own so
that numba is imported only by a process that compiles it: the others load its machine
code, :mod:`native_code`).

The loop executes the step table an algorithm emitted (:mod:`master.cosim.engine`): per
phase, a row of operations, each a code and a slot: latch the slot's inputs, or step it
with its inputs from the outputs of now or from its latch. It knows no algorithm.

A slot is an FMI 2.0 FMU, an FMI 3.0 FMU (Float64 values only) or a compiled step driven
without FMI (in-process: its inputs written into its array ``u``, its step called, its
outputs read from its array ``y``). The FMI functions and the steps are called through
their addresses with intrinsics that build the indirect call (one per signature: FMI
2.0's value and step functions, FMI 3.0's Float64 value functions and fmi3DoStep, and
the steps' :mod:`native_code` wrapper): pointers are passed as 64-bit integers, as the
x86-64 and AArch64 calling conventions pass them.
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ._abi import (D_A, D_ERROR, D_FN, D_N, D_OUT, D_S, D_U, D_Y, DIRECT,  # noqa: F401
                   FMI3, LATCH, NOT_FINITE, STEP_LATCHED, TERMINATE)

_I64, _I32, _F64 = ir.IntType(64), ir.IntType(32), ir.DoubleType()


def _indirect(args: tuple, doc: str):
    """An intrinsic ``f(address, c, *args) -> int32`` calling the C function at ``address``
    with the instance handle ``c`` and arguments of these numba types (pointers as uintp;
    three, four or seven of them)."""
    irtype = {types.uintp: _I64, types.float64: _F64, types.int32: _I32}
    sig = types.int32(types.uintp, types.uintp, *args)

    def codegen(context, builder, signature, values):
        fnty = ir.FunctionType(_I32, [_I64, *[irtype[t] for t in args]])
        return builder.call(builder.inttoptr(values[0], fnty.as_pointer()), values[1:])

    # numba's intrinsic needs the typer's parameters spelt out
    if len(args) == 2:
        def typer(typingctx, fn, c, a1, a2):
            return sig, codegen
    elif len(args) == 3:
        def typer(typingctx, fn, c, a1, a2, a3):
            return sig, codegen
    elif len(args) == 4:
        def typer(typingctx, fn, c, a1, a2, a3, a4):
            return sig, codegen
    else:
        def typer(typingctx, fn, c, a1, a2, a3, a4, a5, a6, a7):
            return sig, codegen
    typer.__doc__ = doc
    return intrinsic(typer)


#: fmi2{Set,Get}{Real,Integer,Boolean}(c, vr, nvr, values) through its address
call_vec = _indirect((types.uintp, types.uintp, types.uintp), "fmi2Set*/fmi2Get*")
#: fmi2DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint) through its address
call_step = _indirect((types.float64, types.float64, types.int32), "fmi2DoStep")
#: fmi2GetBooleanStatus(c, kind, &value) through its address (after fmi2Discard: does the
#: FMU ask to end the simulation, kind fmi2Terminated?)
call_status = _indirect((types.int32, types.uintp), "fmi2GetBooleanStatus")
#: fmi3{Set,Get}Float64(c, vr, nvr, values, nValues) through its address
call_vec3 = _indirect((types.uintp, types.uintp, types.uintp, types.uintp),
                      "fmi3SetFloat64/fmi3GetFloat64")
#: fmi3DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint, &eventHandlingNeeded,
#: &terminateSimulation, &earlyReturn, &lastSuccessfulTime) through its address (the
#: fmi3Boolean argument passed as a zero-extended int32, as C passes a bool)
call_step3 = _indirect((types.float64, types.float64, types.int32, types.uintp, types.uintp,
                        types.uintp, types.uintp), "fmi3DoStep")


@intrinsic
def load_f64(typingctx, address):
    """The double at an address."""
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], _F64.as_pointer()))
    return types.float64(types.uintp), codegen


@intrinsic
def store_f64(typingctx, address, value):
    """Write a double at an address."""
    def codegen(context, builder, signature, args):
        builder.store(args[1], builder.inttoptr(args[0], _F64.as_pointer()))
        return context.get_dummy_value()
    return types.void(types.uintp, types.float64), codegen


@intrinsic
def load_i32(typingctx, address):
    """The int32 at an address."""
    def codegen(context, builder, signature, args):
        return builder.load(builder.inttoptr(args[0], _I32.as_pointer()))
    return types.int32(types.uintp), codegen


@intrinsic
def cycles(typingctx):
    """The processor's cycle counter (llvm.readcyclecounter: the TSC on x86-64), for the
    profile of each slot's share of the loop's time."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I64, [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


@intrinsic
def call_direct(typingctx, fn, s, n, a, out):
    """A compiled step's native_code wrapper ``int64 w(double *s, int64 *n, void **a,
    double *out)`` through its address."""
    sig = types.int64(types.uintp, types.uintp, types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I64, [_I64] * 4)
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), args[1:])
    return sig, codegen


#: the types of ``ticks``'s arguments (those :class:`master.cosim.compiled.Plan` passes),
#: which its machine code is built for (:mod:`native_code`)
ARGTYPES = (types.int64, types.int64, types.float64[::1], types.int64,
            types.uintp[::1], types.uintp[:, ::1], types.int64[::1], types.int64[::1],
            types.int64[:, :, ::1], types.uint32[::1], types.int64[::1],
            types.int64[::1], types.int64[:, ::1], types.uint32[::1], types.int64[::1],
            types.int64[:, ::1], types.float64[::1], types.float64[::1],
            types.float64[::1], types.int32[::1], types.uint8[::1], types.float64[::1],
            types.int64[::1], types.float64[:, ::1], types.float64[::1], types.uintp[:, ::1],
            types.int64[::1], types.float64[::1])


@njit(cache=True)
def ticks(n0, n1, clock, period, comp, fns, kind, every, ops, in_vr, in_src, in_pos, in_ptr,
          out_vr, out_dst, out_ptr, cache, latched, real_buf, int_buf, flags, last_ok, rec,
          rows, last_t, direct, prof, ended):
    # ended: the first slot that asked to end the simulation in this tick (-1: none) and
    # its lastSuccessfulTime (FMI 3.0); the others finish the tick, whose row is written,
    # and the loop returns (done, that slot, TERMINATE, 0)
    # prof: empty, or one counter per slot and a last one for the whole chunk, to which
    # the cycles from setting a slot's inputs to reading its outputs are added
    timed = prof.shape[0] > 0
    if timed:
        prof[prof.shape[0] - 1] -= cycles()
    rbp = real_buf.ctypes.data
    ibp = int_buf.ctypes.data
    vrp = in_vr.ctypes.data
    ovp = out_vr.ctypes.data
    fp = flags.ctypes.data
    lp = last_ok.ctypes.data
    n_ops = ops.shape[1]
    ca, cb, cc, cs = clock[0], clock[1], clock[2], clock[3]   # tick n at (a + b n) / c + s0
    for n in range(n0, n1):
        p = n % period
        t_next = (ca + cb * (n + 1)) / cc + cs
        # the rows of ``ops`` are packed from the left (code -1 after the last)
        for j in range(n_ops):
            code = ops[p, j, 0]
            if code < 0:
                break
            s = ops[p, j, 1]
            if code == LATCH:
                for k in range(3):
                    for e in range(in_ptr[k, s], in_ptr[k, s + 1]):
                        latched[in_pos[e]] = cache[in_src[e]]
                continue
            c = comp[s]
            t_begin = (ca + cb * (n + 1 - every[s])) / cc + cs
            last_t[s] = t_begin
            if timed:
                prof[s] -= cycles()
            if kind[s] == DIRECT:
                ua = direct[s, D_U]
                for e in range(in_ptr[0, s], in_ptr[0, s + 1]):
                    v = latched[in_pos[e]] if code == STEP_LATCHED else cache[in_src[e]]
                    store_f64(ua + np.uintp(8 * in_vr[e]), v)
                sp = direct[s, D_S]
                store_f64(sp, t_begin)
                store_f64(sp + np.uintp(8), t_next - t_begin)
                st = call_direct(direct[s, D_FN], sp, direct[s, D_N], direct[s, D_A],
                                 direct[s, D_OUT])
                if load_i32(direct[s, D_ERROR]) != 0:
                    return n - n0, s, 3, -1
                if st != 0:
                    return n - n0, s, 3, st
                ya = direct[s, D_Y]
                finite = True
                for e in range(out_ptr[0, s], out_ptr[0, s + 1]):
                    v = load_f64(ya + np.uintp(8 * out_vr[e]))
                    cache[out_dst[e]] = v
                    finite = finite and np.isfinite(v)
                if not finite:
                    return n - n0, s, NOT_FINITE, 1
                if timed:
                    prof[s] += cycles()
                continue
            # inputs: integers, booleans, then reals (FmuInstance.set_inputs's order)
            for k in (1, 2, 0):
                lo, hi = in_ptr[k, s], in_ptr[k, s + 1]
                if hi > lo:
                    for e in range(lo, hi):
                        v = latched[in_pos[e]] if code == STEP_LATCHED else cache[in_src[e]]
                        if k == 0:
                            real_buf[e - lo] = v
                        else:
                            int_buf[e - lo] = np.int32(int(v))
                    buf = rbp if k == 0 else ibp
                    if kind[s] == FMI3:             # Float64 only (compiled.why_not)
                        st = call_vec3(fns[s, k], c, vrp + np.uintp(4 * lo),
                                       np.uintp(hi - lo), buf, np.uintp(hi - lo))
                    else:
                        st = call_vec(fns[s, k], c, vrp + np.uintp(4 * lo),
                                      np.uintp(hi - lo), buf)
                    if st > 1:
                        return n - n0, s, k, st
            if kind[s] == FMI3:
                flags[0] = flags[1] = flags[2] = 0
                st = call_step3(fns[s, 3], c, t_begin, t_next - t_begin, np.int32(1), fp,
                                fp + np.uintp(1), fp + np.uintp(2), lp)
                if st > 1:
                    return n - n0, s, 3, st
                if flags[1] and ended[0] < 0:
                    ended[0] = s
                    ended[1] = last_ok[0]
            else:
                st = call_step(fns[s, 3], c, t_begin, t_next - t_begin, np.int32(1))
                if st == 2:                 # fmi2Discard: an end if fmi2Terminated is true
                    int_buf[0] = 0
                    if fns[s, 7] == 0 or call_status(fns[s, 7], c, np.int32(3), ibp) > 1 \
                            or int_buf[0] == 0:
                        return n - n0, s, 3, st
                    if ended[0] < 0:
                        ended[0] = s
                elif st > 1:
                    return n - n0, s, 3, st
            # outputs: reals, integers, booleans (FmuInstance.get_outputs's order); a real
            # that is not finite stops the loop once they are read (as in the Python loop)
            finite = True
            for k in range(3):
                lo, hi = out_ptr[k, s], out_ptr[k, s + 1]
                if hi > lo:
                    buf = rbp if k == 0 else ibp
                    if kind[s] == FMI3:
                        st = call_vec3(fns[s, 4 + k], c, ovp + np.uintp(4 * lo),
                                       np.uintp(hi - lo), buf, np.uintp(hi - lo))
                    else:
                        st = call_vec(fns[s, 4 + k], c, ovp + np.uintp(4 * lo),
                                      np.uintp(hi - lo), buf)
                    if st > 1:
                        return n - n0, s, 4 + k, st
                    for e in range(lo, hi):
                        v = real_buf[e - lo] if k == 0 else float(int_buf[e - lo])
                        cache[out_dst[e]] = v
                        finite = finite and np.isfinite(v)
            if not finite:
                return n - n0, s, NOT_FINITE, 1
            if timed:
                prof[s] += cycles()
        r = n - n0
        rows[r, 0] = t_next
        for i in range(rec.shape[0]):
            rows[r, 1 + i] = cache[rec[i]]
        if ended[0] >= 0:
            if timed:
                prof[prof.shape[0] - 1] += cycles()
            return n + 1 - n0, int(ended[0]), TERMINATE, 0
    if timed:
        prof[prof.shape[0] - 1] += cycles()
    return n1 - n0, 0, 0, 0
