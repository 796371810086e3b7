"""The constants the compiled tick loop (:mod:`master.cosim._ticks`) and the arrays it runs
on (:class:`master.cosim.compiled.Plan`) share: a module without numba, so that preparing
a run reads them without loading the compiler. The loop's machine code is keyed by this
file's text too."""

#: the code ``ticks`` returns, as the FMI function, after a tick in which an FMU asked to end
#: the simulation (FMI 3.0 terminateSimulation, FMI 2.0 fmi2Discard with fmi2Terminated)
TERMINATE = 7
#: ... and for a slot whose output just read is NaN or infinite
NOT_FINITE = 8
#: the operations of a step table (master.cosim.engine.Op)
LATCH, STEP, STEP_LATCHED = 0, 1, 2
#: the kinds of slot: an FMI 2.0 FMU, an FMI 3.0 FMU, a compiled step driven directly
FMI2, FMI3, DIRECT = 0, 1, 2
#: a direct slot's row of ``direct``: the step's address, its float arguments (t, h), its
#: integer ones, its array pointers, its result buffer, its arrays u and y, and the flag
#: it sets if it raised
D_FN, D_S, D_N, D_A, D_OUT, D_U, D_Y, D_ERROR = range(8)
