"""Hangs that stop: a signal ends a run whose isolated FMU hangs, an isolated FMU's process
dies with its master, junk an FMU writes on its file descriptors is a component failure
(not a hang), a huge ``timeout_s`` is only long, and ``--scheduler`` pointing at nothing
usable (a malformed address, a silent peer, an HTTP server, a scheduler without workers)
is one line, not a hang or a traceback. The misbehaving FMU is tests/c_fmu/c_hostile.c,
whose fault and its time are parameters."""
from __future__ import annotations

import contextlib
import http.server
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from c_fmus import build_hostile, build_probe
from conftest import SCENARIOS, run_cli
from test_faults import _children, on_disk, start
from test_hostile_inputs import assert_refused, cli

#: c_hostile's faults (its parameter ``fault``)
SPIN, JUNK_SPIN, JUNK = 1, 2, 3


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("hostile")
    return {"probe": build_probe(root, "plain"), "hostile": build_hostile(root)}


def hostile_system(fmus, tmp: Path, fault: int, rate: float = 100.0,
                   timeout: float | None = None) -> Path:
    """A probe (y = 2) feeding an isolated c_hostile whose step ending at 0.5 s commits
    ``fault``: the ticks before it are 0.5 * rate - 1."""
    p = {"fmu": str(fmus["hostile"]), "isolation": "process",
         "parameters": {"fault": float(fault), "at": 0.5}}
    if timeout is not None:
        p["timeout_s"] = timeout
    raw = {"name": f"hostile_{fault}", "stop_time": 1.0, "rate_hz": rate,
           "components": {"src": {"fmu": str(fmus["probe"]), "parameters": {"bias": 2.0}},
                          "p": p},
           "connections": ["src.y -> p.u"]}
    path = tmp / f"hostile_{fault}.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def wait_faulting(proc: subprocess.Popen, mark: Path, timeout: float = 60.0) -> list[int]:
    """The children of ``proc`` once c_hostile has begun its fault (it creates ``mark``,
    the file C_HOSTILE_MARK names, just before)."""
    end = time.monotonic() + timeout
    while not mark.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"c_hostile began no fault within {timeout} s"
        time.sleep(0.05)
    time.sleep(0.2)                           # into the spin
    return _children(proc.pid)


@pytest.fixture
def launch():
    """``launch(path, out)``: ``run path --out out`` started (test_faults.start); whatever
    the test's outcome, a master still running at its end is killed with its children."""
    procs: list[subprocess.Popen] = []

    def launch_one(path: Path, out: Path) -> subprocess.Popen:
        procs.append(start(path, out))
        return procs[-1]

    yield launch_one
    for proc in procs:
        if proc.poll() is None:
            kill_all(proc)


@pytest.fixture
def mark(tmp_path, monkeypatch) -> Path:
    """The file c_hostile creates as its fault begins (C_HOSTILE_MARK, for the runs the
    test starts)."""
    path = tmp_path / "faulting"
    monkeypatch.setenv("C_HOSTILE_MARK", str(path))
    return path


def alive(pids) -> list[int]:
    """Those of ``pids`` that still run (a zombie has ended)."""
    def running(pid):
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            return False
        return state != "Z"
    return [p for p in pids if running(p)]


def gone_within(pids, seconds: float) -> list[int]:
    """Those of ``pids`` still running after ``seconds`` (killed then, so none is left)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end and alive(pids):
        time.sleep(0.1)
    left = alive(pids)
    for pid in left:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    return left


def kill_all(proc: subprocess.Popen) -> None:
    """Kill the master ``proc`` and its children (which hold its output pipes open)."""
    kids = _children(proc.pid)
    proc.kill()
    gone_within(kids, 0)
    proc.communicate(timeout=10)


def finish(proc: subprocess.Popen, seconds: float) -> tuple[str, str]:
    """(stdout, stderr) of ``proc`` once it ends within ``seconds``; fails otherwise (the
    master and its children killed, so that nothing is left spinning)."""
    try:
        return proc.communicate(timeout=seconds)
    except subprocess.TimeoutExpired:
        kill_all(proc)
        raise AssertionError(f"the master did not end within {seconds} s") from None


# -- a signal ends the run, whatever the isolated FMU does ------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_ends_a_run_whose_isolated_fmu_hangs_keeping_every_row(fmus, tmp_path, mark,
                                                                        launch, sig, code):
    """The FMU spins in its step with SIGTERM ignored and no timeout_s: the signal still
    ends the run within the grace period, the 50 rows before the hang (t = 0 and 49 steps,
    fewer than a flush: none on disk before) are written, the summary says interrupted, and
    the FMU's process is gone."""
    out = tmp_path / "out"
    proc = launch(hostile_system(fmus, tmp_path, SPIN), out)
    kids = wait_faulting(proc, mark)
    t0 = time.monotonic()
    proc.send_signal(sig)
    stdout, stderr = finish(proc, 15.0)
    assert time.monotonic() - t0 < 10.0          # GRACE_S and the writing, on a busy machine
    assert proc.returncode == code, (proc.returncode, stderr)
    assert "Traceback" not in stderr
    assert f"interrupted by {signal.Signals(sig).name}" in stderr, stderr
    summary, cols, data = on_disk(out)
    assert summary["status"] == "interrupted" and summary["steps"] == 49, summary
    assert data.shape[0] == 50 and (data[:, 1 + cols.index("p.y")] == 2.0).all()
    assert kids and gone_within(kids, 5.0) == []


def test_an_isolated_fmus_process_dies_with_its_master(fmus, tmp_path, mark, launch):
    """kill -9 of the master while its isolated FMU spins in a step: the FMU's process (and
    any helper the master started) ends too, instead of spinning on as an orphan."""
    proc = launch(hostile_system(fmus, tmp_path, SPIN), tmp_path / "out")
    kids = wait_faulting(proc, mark)
    proc.kill()
    proc.wait(timeout=10)
    assert kids and gone_within(kids, 5.0) == []


# -- junk on the channel is the component's failure, and timeout_s holds ----------------------
@pytest.mark.parametrize("fault, timeout", [(JUNK_SPIN, 1.0), (JUNK, None)])
def test_junk_an_isolated_fmu_writes_on_its_descriptors_is_its_failure(fmus, tmp_path, launch,
                                                                       fault, timeout):
    """The FMU writes a line of text on every descriptor from 3 to 64 (the channel to the
    master among them), then spins (timeout_s 1 s) or returns: either way the run stops at
    that step with the component named and exit 1, the rows before it kept."""
    out = tmp_path / "out"
    proc = launch(hostile_system(fmus, tmp_path, fault, rate=10.0, timeout=timeout), out)
    stdout, stderr = finish(proc, 15.0)
    assert proc.returncode == 1, (proc.returncode, stderr)
    assert "Traceback" not in stderr
    line = stderr.strip().splitlines()[-1]
    assert "p failed in its step from t = 0.4 s" in line, line
    assert "not the isolation protocol" in line, line
    summary, cols, data = on_disk(out)
    assert summary["status"] == "failed" and summary["steps"] == 4, summary
    assert data.shape[0] == 5 and (data[:, 1 + cols.index("p.y")] == 2.0).all()


def test_a_huge_timeout_is_only_a_long_one(fmus, tmp_path):
    proc = run_cli("run", str(hostile_system(fmus, tmp_path, 0, rate=10.0, timeout=1e300)),
                   "--out", str(tmp_path / "out"), timeout=60)
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    summary, _, data = on_disk(tmp_path / "out")
    assert summary["status"] == "completed" and data.shape[0] == 11


# -- --scheduler: an address that leads nowhere usable is one line ----------------------------
@pytest.fixture(scope="module")
def sweep_path(tmp_path_factory) -> str:
    path = tmp_path_factory.mktemp("sweep") / "sweep.yaml"
    path.write_text(yaml.safe_dump({
        "name": "one", "seeds": 1, "scenario": str(SCENARIOS / "{trajectory}_{controller}.yaml"),
        "grid": {"trajectory": ["square"], "controller": ["vision_ctc"]}}))
    return str(path)


def sweep_on(sweep_path: str, address: str, tmp: Path, timeout: float = 60.0):
    """``sweep --scheduler address`` of the one-run sweep (a hang fails at ``timeout``)."""
    return run_cli("sweep", sweep_path, "--out", str(tmp / "out"), "--mode", "in-process",
                   "--scheduler", address, timeout=timeout)


def assert_one_line(proc, code: int, *needles: str) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    # one error line (information before it, such as a wait, is on stderr too)
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("error:")]
    assert len(lines) == 1, proc.stderr
    for n in ("error: --scheduler", *needles):
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("address, needle", [
    ("nope", "tcp://HOST:PORT"),
    ("tcp://", "tcp://HOST:PORT"),
    ("tcp://127.0.0.1:notaport", "port"),
    ("tcp://127.0.0.1:99999", "port"),
    ("inproc://x", "inproc://"),
    ("tls://127.0.0.1:8786", "tls://"),
    ("", "tcp://HOST:PORT"),
    ("tcp://" + "a" * 5000 + ":8786", "host name"),
    ("tcp://127.0.0.1:8786/path", "tcp://HOST:PORT"),
])
def test_a_malformed_scheduler_address_is_one_line(sweep_path, tmp_path, address, needle):
    """Refused as an input error before anything is written or Dask is called (in this
    process: no run starts)."""
    res = cli("sweep", sweep_path, "--out", str(tmp_path / "out"), "--mode", "in-process",
              "--scheduler", address)
    assert_refused(res, "error: --scheduler", needle)
    assert len(res.stderr) < 400
    assert not (tmp_path / "out").exists()


def test_a_scheduler_address_where_nothing_listens_is_a_failure_in_one_line(sweep_path,
                                                                           tmp_path):
    """The address has the right form, so the network's answer is the sweep's failure
    (exit 1, as for a peer that is silent), not an input error."""
    assert_one_line(sweep_on(sweep_path, f"tcp://127.0.0.1:{_free_port()}", tmp_path), 1,
                    "cannot reach it (Connection refused)")


@pytest.fixture
def silent_peer():
    """The address of a TCP server that accepts connections and never says a word."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    accepted = []

    def accept():
        while True:
            try:
                accepted.append(server.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    server.close()
    for conn in accepted:
        conn.close()


@pytest.fixture
def http_server():
    """The address of an HTTP server (it answers what Dask sends with an HTTP error, whose
    first bytes read as a Dask frame length are 3 EiB)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                             http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


@pytest.mark.slow
@pytest.mark.parametrize("peer", ["silent_peer", "http_server"])
def test_a_peer_that_is_not_a_scheduler_is_one_line_within_seconds(sweep_path, tmp_path, peer,
                                                                   request):
    """(Before, Dask waited for the peer's handshake without a limit.)"""
    proc = sweep_on(sweep_path, request.getfixturevalue(peer), tmp_path)
    assert_one_line(proc, 1, "no Dask scheduler answered within 5 s")


@pytest.mark.slow
def test_a_scheduler_without_workers_is_one_line_after_a_bounded_wait(sweep_path, tmp_path):
    port = _free_port()
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                                  "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 20.0
        while time.monotonic() < end:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        proc = sweep_on(sweep_path, f"tcp://127.0.0.1:{port}", tmp_path)
        assert_one_line(proc, 1, "has no workers")
        assert "waiting" in proc.stderr and "waiting" not in proc.stdout, proc.stderr
    finally:
        scheduler.terminate()
        scheduler.wait(timeout=20)
