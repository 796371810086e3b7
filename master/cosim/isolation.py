"""An FMU in a process of its own (``isolation: process``), so that its faults are the
component's, not the master's.

A segfault, an ``exit()`` or an abort inside the FMU ends only its process: the master sees
the pipe close and reports a component failure (the rows so far kept, ``completed: false``,
exit 1). A step that does not return within ``timeout_s`` gets the process killed and is
reported the same way. The child loads the FMU with the same :class:`FmuInstance` as the
master would in its own process and answers one request per call; a step is one round trip
(the inputs go with it, the outputs come back with the reply).

What was looked at first: FMPy's remoting (``fmpy.util.add_remoting``) bridges platforms
with its own client and server binaries (a 32-bit Windows FMU on win64, a Windows FMU on
Linux through wine, a Linux FMU on Windows through WSL), not an FMU of this platform in
another process; libcosim's proxy FMUs need the ``proxyfmu`` server, which no pip package
ships here. A ``multiprocessing`` pipe to a spawned Python process is what is
left that works for every FMU this master runs; ``python -m master bench`` measures what it
costs per step.

The child is spawned, not forked (a fork would copy the master's loaded FMUs and numba),
and it imports neither the model package nor the scenario module, so a pythonfmu FMU it
loads runs the copy of the model it carries. It ignores SIGINT, so a Ctrl-C stops the run
through the master (which then ends the child) instead of killing the FMU mid-step.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import RunError


@dataclass(frozen=True)
class _Named:
    """What an FMU instance needs of its component in the child: its name."""

    name: str


def _serve(conn, name: str, path: str, fmi3: bool, unpack_root: str | None) -> None:
    """The child: serve the FMU, then leave without the interpreter's finalisation (a
    pythonfmu FMU's embedded Python, torn down after its library, corrupted the heap at
    exit: 4 of 4 children of ``bench`` printed glibc's 'corrupted double-linked list')."""
    try:
        _answer(conn, name, path, fmi3, unpack_root)
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(0)


def _answer(conn, name: str, path: str, fmi3: bool, unpack_root: str | None) -> None:
    """Load the FMU, then answer requests until told to stop or the pipe ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from .instances import FmuInstance, FmuInstance3

    try:
        inst = (FmuInstance3 if fmi3 else FmuInstance)(_Named(name), Path(path),
                                                       Path(unpack_root) if unpack_root
                                                       else None)
    except RunError as exc:
        conn.send(("error", (exc.component, exc.message, exc.time, "loading")))
        return
    conn.send(("ok", None))                  # loaded
    has_outputs = False
    while True:
        try:
            request, args = conn.recv()
        except (EOFError, OSError):
            inst.terminate()
            return
        try:
            if request == "step":
                values, t, h = args
                if values is not None:
                    inst.set_inputs(values)
                inst.do_step(t, h)
                reply = inst.get_outputs() if has_outputs else ()
            elif request == "bind":
                inst.bind(*args)
                has_outputs = bool(args[1])
                reply = None
            elif request == "terminate":
                inst.terminate()
                conn.send(("ok", None))
                return
            else:
                reply = getattr(inst, request)(*args)
            conn.send(("ok", list(reply) if isinstance(reply, tuple) else reply))
        except RunError as exc:
            during = "step" if request == "step" else "initialisation"
            conn.send(("error", (exc.component, exc.message, exc.time, during)))


class IsolatedInstance:
    """An FMU instance in a child process, with the interface of master.cosim.instances."""

    mode = "fmu"

    def __init__(self, comp, path: Path, fmi3: bool = False, unpack_root: Path | None = None,
                 timeout_s: float | None = None):
        self.name = comp.name
        self.path = Path(path)
        self.timeout = timeout_s
        self.messages: list = []
        self._t = 0.0
        self._inputs = None
        self._outputs: list | None = None        # from the last step; None before one
        ctx = mp.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_serve, name=f"fmu-{comp.name}", daemon=True,
                                 args=(child, comp.name, str(path), fmi3,
                                       str(unpack_root) if unpack_root else None))
        self._proc.start()
        child.close()
        self.state = "loading"
        self._ask_reply(None, "loading", timeout=max(60.0, timeout_s or 0.0))
        self.state = "ready"

    # -- the round trip ---------------------------------------------------------------------
    def _died(self, during: str, waited: float | None = None):
        if waited is not None:
            self._proc.kill()
            self._proc.join(5)
            why = (f"{self.path.name} did not answer within {waited:g} s "
                   f"(timeout_s); its process was killed")
        else:
            self._proc.join(5)
            code = self._proc.exitcode
            if code is not None and code < 0:
                how = f"was killed by {signal.Signals(-code).name}"
            elif code is not None:
                how = f"exited with code {code}"
            else:
                how = "stopped answering"
            why = f"{self.path.name}'s process {how} (the FMU crashed)"
        self.state = "dead"
        raise RunError(self.name, why, self._t, during=during)

    def _ask_reply(self, request, during: str, timeout: float | None = None):
        if request is not None:
            try:
                self._conn.send(request)
            except (BrokenPipeError, OSError):
                self._died(during)
        wait = timeout if timeout is not None else self.timeout
        try:
            if wait is not None and not self._conn.poll(wait):
                self._died(during, wait)
            status, value = self._conn.recv()
        except (EOFError, OSError):
            self._died(during)
        if status == "error":
            component, message, t, stage = value
            raise RunError(self.name, message, t, during=stage)
        return value

    def _call(self, method: str, *args, during: str = "initialisation"):
        return self._ask_reply((method, args), during)

    # -- the instance interface ------------------------------------------------------------------
    def setup(self, start: float, stop: float) -> None:
        self._call("setup", start, stop)

    def set_parameters(self, params: dict) -> None:
        self._call("set_parameters", params)

    def enter_initialization(self) -> None:
        self._call("enter_initialization")
        self.state = "initialising"

    def check_parameters(self, params: dict, after: str | None = None) -> None:
        self._call("check_parameters", params, after,
                   during="step" if after else "initialisation")

    def bind(self, inputs, outputs) -> None:
        self._call("bind", inputs, outputs)

    def set_inputs(self, values) -> None:
        if self.state == "initialising":
            self._call("set_inputs", list(values))
        else:
            self._inputs = list(values)          # sent with the next step

    def get_initial_outputs(self):
        return self._call("get_initial_outputs")

    def exit_initialization(self) -> None:
        self._call("exit_initialization")
        self.state = "stepping"
        self._outputs = None

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        inputs, self._inputs = self._inputs, None
        self._outputs = self._ask_reply(("step", (inputs, t, h)), "step")

    def get_outputs(self):
        if self._outputs is None:                # not stepped yet: ask the child
            return self._call("get_outputs")
        return self._outputs

    def terminate(self) -> None:
        if self.state in ("done", "dead"):
            return
        try:
            if self._proc.is_alive():
                self._ask_reply(("terminate", ()), "step", timeout=10.0)
        except RunError:
            pass
        finally:
            self._proc.join(5)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join(5)
            self._conn.close()
            self.state = "done"
