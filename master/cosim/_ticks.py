"""The compiled tick loop of :mod:`master.cosim.compiled` (numba; a module of its own so
that numba is imported only by a process that compiles it: the others load its machine
code, :mod:`native_code`).

The FMI functions are called through their addresses with intrinsics that build the
indirect call (one per FMI signature: FMI 2.0's value and step functions, FMI 3.0's
Float64 value functions and fmi3DoStep): pointers are passed as 64-bit integers, as the
x86-64 and AArch64 calling conventions pass them.
"""
from __future__ import annotations

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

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
    if len(args) == 3:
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
#: fmi3{Set,Get}Float64(c, vr, nvr, values, nValues) through its address
call_vec3 = _indirect((types.uintp, types.uintp, types.uintp, types.uintp),
                      "fmi3SetFloat64/fmi3GetFloat64")
#: fmi3DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint, &eventHandlingNeeded,
#: &terminateSimulation, &earlyReturn, &lastSuccessfulTime) through its address (the
#: fmi3Boolean argument passed as a zero-extended int32, as C passes a bool)
call_step3 = _indirect((types.float64, types.float64, types.int32, types.uintp, types.uintp,
                        types.uintp, types.uintp), "fmi3DoStep")

#: the code ``ticks`` returns, as the FMI function, for an FMI 3.0 step that asked to end
TERMINATE = 7

#: the types of ``ticks``'s arguments (those :class:`master.cosim.compiled.Plan` passes),
#: which its machine code is built for (:mod:`native_code`)
ARGTYPES = (types.int64, types.int64, types.float64, types.int64, types.boolean,
            types.uintp[::1], types.uintp[:, ::1], types.int64[::1], types.int64[::1],
            types.int64[:, ::1], types.int64[:, ::1], types.uint32[::1], types.int64[::1],
            types.int64[::1], types.int64[:, ::1], types.uint32[::1], types.int64[::1],
            types.int64[:, ::1], types.float64[::1], types.float64[::1], types.float64[::1],
            types.float64[::1], types.int32[::1], types.uint8[::1], types.float64[::1],
            types.int64[::1], types.float64[:, ::1], types.float64[::1])


@njit(cache=True)
def ticks(n0, n1, rate, period, jacobi, comp, fns, fmi3, every, steps, latches, in_vr,
          in_src, in_pos, in_ptr, out_vr, out_dst, out_ptr, cache, snapshot, latched,
          real_buf, int_buf, flags, last_ok, rec, rows, last_t):
    n_slots = comp.shape[0]
    rbp = real_buf.ctypes.data
    ibp = int_buf.ctypes.data
    vrp = in_vr.ctypes.data
    ovp = out_vr.ctypes.data
    fp = flags.ctypes.data
    lp = last_ok.ctypes.data
    for n in range(n0, n1):
        p = n % period
        t_next = (n + 1) / rate
        # the rows of ``latches`` are packed from the left (-1 after the last slot)
        if jacobi and latches[p, 0] >= 0:
            for i in range(cache.shape[0]):     # (a slice copy would allocate)
                snapshot[i] = cache[i]
            for j in range(n_slots):
                s = latches[p, j]
                if s < 0:
                    break
                for k in range(3):
                    for e in range(in_ptr[k, s], in_ptr[k, s + 1]):
                        latched[in_pos[e]] = snapshot[in_src[e]]
        for j in range(n_slots):
            s = steps[p, j]
            if s < 0:
                break
            c = comp[s]
            # inputs: integers, booleans, then reals (FmuInstance.set_inputs's order)
            for k in (1, 2, 0):
                lo, hi = in_ptr[k, s], in_ptr[k, s + 1]
                if hi > lo:
                    for e in range(lo, hi):
                        v = latched[in_pos[e]] if jacobi else cache[in_src[e]]
                        if k == 0:
                            real_buf[e - lo] = v
                        else:
                            int_buf[e - lo] = np.int32(int(v))
                    buf = rbp if k == 0 else ibp
                    if fmi3[s]:             # Float64 only (compiled.why_not)
                        st = call_vec3(fns[s, k], c, vrp + np.uintp(4 * lo),
                                       np.uintp(hi - lo), buf, np.uintp(hi - lo))
                    else:
                        st = call_vec(fns[s, k], c, vrp + np.uintp(4 * lo),
                                      np.uintp(hi - lo), buf)
                    if st > 1:
                        return n - n0, s, k, st
            t_begin = (n + 1 - every[s]) / rate
            last_t[s] = t_begin
            if fmi3[s]:
                flags[0] = flags[1] = flags[2] = 0
                st = call_step3(fns[s, 3], c, t_begin, t_next - t_begin, np.int32(1), fp,
                                fp + np.uintp(1), fp + np.uintp(2), lp)
                if st > 1:
                    return n - n0, s, 3, st
                if flags[1]:
                    return n - n0, s, TERMINATE, 3
            else:
                st = call_step(fns[s, 3], c, t_begin, t_next - t_begin, np.int32(1))
                if st > 1:
                    return n - n0, s, 3, st
            # outputs: reals, integers, booleans (FmuInstance.get_outputs's order)
            for k in range(3):
                lo, hi = out_ptr[k, s], out_ptr[k, s + 1]
                if hi > lo:
                    buf = rbp if k == 0 else ibp
                    if fmi3[s]:
                        st = call_vec3(fns[s, 4 + k], c, ovp + np.uintp(4 * lo),
                                       np.uintp(hi - lo), buf, np.uintp(hi - lo))
                    else:
                        st = call_vec(fns[s, 4 + k], c, ovp + np.uintp(4 * lo),
                                      np.uintp(hi - lo), buf)
                    if st > 1:
                        return n - n0, s, 4 + k, st
                    for e in range(lo, hi):
                        cache[out_dst[e]] = real_buf[e - lo] if k == 0 else \
                            float(int_buf[e - lo])
        r = n - n0
        for i in range(rec.shape[0]):
            rows[r, i] = cache[rec[i]]
    return n1 - n0, 0, 0, 0
