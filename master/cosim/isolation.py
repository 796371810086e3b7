"""An FMU in a process of its own (``isolation: process``), so that its faults are the
component's, not the master's.

A segfault, an ``exit()`` or an abort inside the FMU ends only its process: the master sees
the channel close and reports a component failure (the rows so far kept, ``completed:
false``, exit 1). A step that does not return within ``timeout_s`` gets the process killed
and is reported the same way. The child loads the FMU with the same :class:`FmuInstance` as
the master would in its own process and answers one request per call; a step is one round
trip (the inputs go with it, the outputs come back with the reply).

What is promised whatever the FMU does in its process:

- **A signal ends the run.** Every wait for the child looks at the run's stop flag (the
  one SIGINT and SIGTERM set, :func:`master.cosim.engine.run`) at least every
  ``_SLICE_S``. Once it is set, a call the child is in gets ``GRACE_S / 2`` to return (a
  normal step does: the run then ends at the tick boundary as any run does); one that does
  not gets the process sent SIGTERM, then SIGKILL after another ``GRACE_S / 2``, and the
  run ends as interrupted there, with every row the master has.
- **The child dies with its master**, even inside a call that never returns: it asks Linux
  for SIGKILL when the master goes (``prctl(PR_SET_PDEATHSIG)``: the thread that started
  it, in fact, which is the one that runs and ends it), and a thread of its own ends it
  when its parent process is no longer the master (the same on any POSIX system). It is a
  plain subprocess, so no helper process (multiprocessing's resource tracker) is left
  either.
- **The channel holds only the protocol.** It is a socket pair; the child gets its end as
  its one descriptor besides standard input, output and error. Every message is framed
  with a secret drawn for the instance, its length (at most ``MAX_MESSAGE``) and a CRC-32
  of its body; the master takes nothing else: bytes the FMU writes on descriptors it does
  not own (the channel among them) are the component's failure, reported as such, not read
  as a reply. ``timeout_s`` is a deadline on the whole reply, which no byte the FMU writes
  moves. The secret keeps out bytes that are not ours, not an FMU bent on forging
  messages: the FMU runs as the user, in the child, with the secret in its memory.

What was looked at first: FMPy's remoting (``fmpy.util.add_remoting``) bridges platforms
with its own client and server binaries (a 32-bit Windows FMU on win64, a Windows FMU on
Linux through wine, a Linux FMU on Windows through WSL), not an FMU of this platform in
another process; libcosim's proxy FMUs need the ``proxyfmu`` server, which no pip package
ships here. A socket pair to a Python process started by the master is what is left that
works for every FMU this master runs; ``python -m master bench`` measures what it costs per
step.

The child is a new interpreter (not a fork, which would copy the master's loaded FMUs and
numba) on the master's ``sys.path``, and it imports neither the model package nor the
scenario module, so a pythonfmu FMU it loads runs the copy of the model it carries. It
ignores SIGINT, so a Ctrl-C (which the terminal sends to the child too) stops the run
through the master, which then ends the child, instead of killing the FMU mid-step.
"""
from __future__ import annotations

import math
import os
import pickle
import secrets
import select
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

from .errors import Ended, Interrupted, RunError

#: how long a signal lets an isolated FMU's call go on before its process is ended (half
#: to return, then SIGTERM and the other half to exit, then SIGKILL), s
GRACE_S = 2.0
#: the longest message on the channel, bytes (a reply holds a step's outputs or a message)
MAX_MESSAGE = 16 << 20
#: how often a wait for the child looks at the run's stop flag, s
_SLICE_S = 0.05
#: how often the child looks whether its master is still there, s
_WATCH_S = 0.5
#: the longest the child may take to load its FMU, s (timeout_s, if longer, instead)
_LOAD_S = 60.0
#: a message's header: the instance's secret, the length of the body, its CRC-32
_HEADER = struct.Struct(">16sII")
#: the Python code the child runs: sys.argv[1] is its end of the channel, sys.argv[2] the
#: folder that holds the ``master`` package this module is in
_CHILD = ("import sys; sys.path.insert(0, sys.argv[2]); "
          "from master.cosim.isolation import _child; _child(int(sys.argv[1]))")


class _NotOurs(Exception):
    """Bytes on the channel that are not a message of the protocol (its text: what)."""


def _frame(secret: bytes, obj) -> bytes:
    """One message: the header (the secret, the body's length and CRC-32), then the body,
    ``obj`` pickled."""
    body = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return _HEADER.pack(secret, len(body), zlib.crc32(body)) + body


class _Inbox:
    """The bytes received on the channel, taken a whole message at a time."""

    def __init__(self, secret: bytes | None):
        self.secret = secret          # None: learnt from the first message (the child)
        self.buf = bytearray()

    def take(self):
        """The next whole message, or None if it has not all arrived; raises _NotOurs at
        the first byte that cannot be the protocol's."""
        buf = self.buf
        if self.secret is None and len(buf) >= _HEADER.size:
            self.secret = bytes(buf[:16])
        if self.secret is not None and not self.secret.startswith(bytes(buf[:16])):
            raise _NotOurs(f"bytes that begin {bytes(buf[:40])!r}")
        if len(buf) < _HEADER.size:
            return None
        _, size, crc = _HEADER.unpack_from(buf)
        if size > MAX_MESSAGE:
            raise _NotOurs(f"a message of {size} bytes, more than the {MAX_MESSAGE} allowed")
        end = _HEADER.size + size
        if len(buf) < end:
            return None
        body = bytes(buf[_HEADER.size:end])
        del buf[:end]
        if zlib.crc32(body) != crc:
            raise _NotOurs("a message whose CRC-32 does not match its body")
        try:
            return pickle.loads(body)
        except Exception as exc:  # noqa: BLE001 - whatever the body is, it is not ours
            raise _NotOurs(f"a body that does not unpickle ({type(exc).__name__})") from None


# -- the child ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Named:
    """What an FMU instance needs of its component in the child: its name."""

    name: str


def _child(fd: int) -> None:
    """The child's main: serve the FMU on the channel ``fd``, then leave without the
    interpreter's finalisation (a pythonfmu FMU's embedded Python, torn down after its
    library, corrupted the heap at exit: 4 of 4 children of ``bench`` printed glibc's
    'corrupted double-linked list')."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    sock = socket.socket(fileno=fd)
    try:
        _serve(sock)
    except OSError:               # the channel broke: the master is gone
        pass
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):
                pass
        os._exit(0)


def _die_with(master: int) -> None:
    """End this process when the process ``master`` is gone, even while the FMU is in a
    call that never returns: the kernel's parent-death signal on Linux, and everywhere a
    thread that looks at the parent every _WATCH_S (the FMU's C calls run without the
    GIL). Ends it at once if the master is already gone."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while os.getppid() == master:
            time.sleep(_WATCH_S)
        os._exit(1)

    if os.getppid() != master:
        os._exit(1)
    threading.Thread(target=watch, name="master-watch", daemon=True).start()


def _recv(sock: socket.socket, inbox: _Inbox):
    """The next message from the master (blocking), or None at the end of the channel."""
    while True:
        msg = inbox.take()
        if msg is not None:
            return msg
        data = sock.recv(1 << 16)
        if not data:
            return None
        inbox.buf += data


def _serve(sock: socket.socket) -> None:
    """Load the FMU the first message names, then answer requests until told to stop or
    the channel ends."""
    inbox = _Inbox(None)
    hello = _recv(sock, inbox)
    if hello is None:
        return
    master, path_list, name, path, fmi3, unpack_root = hello
    _die_with(master)
    sys.path[:] = path_list
    secret = inbox.secret

    def reply(obj) -> None:
        sock.sendall(_frame(secret, obj))

    from .instances import FmuInstance, FmuInstance3

    try:
        inst = (FmuInstance3 if fmi3 else FmuInstance)(_Named(name), Path(path),
                                                       Path(unpack_root) if unpack_root
                                                       else None)
    except RunError as exc:
        reply(("error", (exc.component, exc.message, exc.time, "loading")))
        return
    reply(("ok", None))                  # loaded
    has_outputs = False
    while True:
        msg = _recv(sock, inbox)
        if msg is None:
            inst.terminate()
            return
        request, args = msg
        try:
            if request == "step":
                values, t, h = args
                if values is not None:
                    inst.set_inputs(values)
                try:
                    inst.do_step(t, h)
                except Ended as end:        # the FMU ends the run: its outputs, and when
                    value = inst.get_outputs() if has_outputs else ()
                    reply(("ended", (list(value), end.start, end.end, end.reached, end.how)))
                    continue
                value = inst.get_outputs() if has_outputs else ()
            elif request == "bind":
                inst.bind(*args)
                has_outputs = bool(args[1])
                value = None
            elif request == "terminate":
                inst.terminate()
                reply(("ok", None))
                return
            else:
                value = getattr(inst, request)(*args)
            reply(("ok", list(value) if isinstance(value, tuple) else value))
        except RunError as exc:
            during = "step" if request == "step" else "initialisation"
            reply(("error", (exc.component, exc.message, exc.time, during)))


# -- the master's side ----------------------------------------------------------------------
class IsolatedInstance:
    """An FMU instance in a child process, with the interface of master.cosim.instances.

    ``stop``: the run's stop flag (a one-item list a signal handler sets to the signal's
    number), looked at while waiting for the child."""

    mode = "fmu"

    def __init__(self, comp, path: Path, fmi3: bool = False, unpack_root: Path | None = None,
                 timeout_s: float | None = None, stop: list | None = None):
        self.name = comp.name
        self.path = Path(path)
        self.timeout = timeout_s
        self.stop = stop if stop is not None else [0]
        self.messages: list = []
        self._t = 0.0
        self._inputs = None
        self._outputs: list | None = None        # from the last step; None before one
        self._busy = False                       # a request sent, its reply not read
        secret = secrets.token_bytes(16)
        self._sock, child = socket.socketpair()
        try:
            root = str(Path(__file__).resolve().parents[2])
            self._proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(child.fileno()),
                                           root], pass_fds=(child.fileno(),),
                                          stdin=subprocess.DEVNULL)
        except OSError as exc:
            self._sock.close()
            raise RunError(self.name, f"no process could be started for {self.path.name} "
                           f"({exc.strerror or exc})", 0.0, during="loading") from None
        finally:
            child.close()
        self._inbox = _Inbox(secret)
        self._poll = select.poll()
        self._poll.register(self._sock, select.POLLIN)
        self.state = "loading"
        try:
            self._sock.sendall(_frame(secret, (os.getpid(), list(sys.path), comp.name,
                                               str(path), fmi3,
                                               str(unpack_root) if unpack_root else None)))
        except OSError:
            self._died("loading")
        self._busy = True
        try:
            self._reply("loading", max(_LOAD_S, timeout_s or 0.0))
        except BaseException:            # the FMU did not load: no instance to terminate
            self._end_process(gently=True)
            raise
        self.state = "ready"

    # -- the end of the process ------------------------------------------------------------------
    def _end_process(self, gently: bool = False) -> None:
        """End the process if it runs (``gently``: SIGTERM first, and GRACE_S / 2 to exit,
        before SIGKILL) and close the channel."""
        proc = self._proc
        if proc.poll() is None:
            if gently:
                proc.terminate()
                try:
                    proc.wait(GRACE_S / 2)
                except subprocess.TimeoutExpired:
                    pass
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        self._sock.close()
        self.state = "dead"

    def _died(self, during: str, why: str | None = None):
        """Raise the component's failure: the process ended (how), or ``why`` it was
        ended (it is then ended here)."""
        if why is not None:
            self._end_process()
        else:
            try:
                code = self._proc.wait(5)
            except subprocess.TimeoutExpired:
                code = None
            self._end_process()
            if code is not None and code < 0:
                how = f"was killed by {signal.Signals(-code).name}"
            elif code is not None:
                how = f"exited with code {code}"
            else:
                how = "stopped answering"
            why = f"{self.path.name}'s process {how} (the FMU crashed)"
        raise RunError(self.name, why, self._t, during=during)

    # -- the round trip ---------------------------------------------------------------------
    def _reply(self, during: str, wait: float | None):
        """The child's reply to the request sent: within ``wait`` s (None: no limit), and
        within GRACE_S / 2 of the stop flag being set."""
        now = time.monotonic()
        deadline = math.inf if wait is None else now + wait
        grace_end = math.inf
        while True:
            try:
                message = self._inbox.take()
            except _NotOurs as exc:
                self._died(during, f"{self.path.name}'s process wrote on its channel to the "
                           f"master what is not the isolation protocol ({exc}), as an FMU "
                           "that writes on file descriptors it does not own does; its "
                           "process was killed")
            if message is not None:
                break
            if self.stop[0] and grace_end == math.inf:
                grace_end = now + GRACE_S / 2
            if now >= grace_end:
                self._end_process(gently=True)
                raise Interrupted(self.stop[0], self._t)
            if now >= deadline:
                self._died(during, f"{self.path.name} did not answer within {wait:g} s "
                           "(timeout_s); its process was killed")
            left = min(deadline, grace_end, now + _SLICE_S) - now
            if self._poll.poll(math.ceil(left * 1000)):
                try:
                    data = self._sock.recv(1 << 16)
                except OSError:
                    data = b""
                if not data:
                    self._died(during)
                self._inbox.buf += data
            now = time.monotonic()
        self._busy = False
        if not (isinstance(message, tuple) and len(message) == 2):
            self._died(during, f"{self.path.name}'s process sent a reply of the wrong form; "
                       "its process was killed")
        status, value = message
        if status == "ended":                  # a step that asked to end the simulation
            self._outputs, *when = value
            raise Ended(self.name, *when)
        if status == "error":
            component, text, t, stage = value
            raise RunError(self.name, text, t, during=stage)
        return value

    def _ask(self, request: tuple, during: str, wait: float | None = None):
        if self.state == "dead":
            raise RunError(self.name, f"{self.path.name}'s process has ended", self._t,
                           during=during)
        try:
            self._sock.sendall(_frame(self._inbox.secret, request))
        except OSError:
            self._died(during)
        self._busy = True
        return self._reply(during, wait if wait is not None else self.timeout)

    def _call(self, method: str, *args, during: str = "initialisation"):
        return self._ask((method, args), during)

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
        self._outputs = self._ask(("step", (inputs, t, h)), "step")

    def get_outputs(self):
        if self._outputs is None:                # not stepped yet: ask the child
            return self._call("get_outputs")
        return self._outputs

    def terminate(self) -> None:
        """End the FMU (fmi2Terminate and the rest in the child, within 10 s) and its
        process; a child still in a call (a KeyboardInterrupt left it there) is ended at
        once."""
        if self.state in ("done", "dead"):
            return
        try:
            if not self._busy and self._proc.poll() is None:
                self._ask(("terminate", ()), "step", wait=10.0)
        except RunError:
            pass
        finally:
            if self.state != "dead":
                try:
                    self._proc.wait(GRACE_S / 2)
                except subprocess.TimeoutExpired:
                    pass
                self._end_process(gently=True)
            self.state = "done"
