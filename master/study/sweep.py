"""Sweeps: a grid of scenario variations, several seeds per cell, run on Dask.

A sweep file names a base scenario per cell (a template filled with the grid's values),
the grid's axes, and for each axis value the scenario keys it sets (dotted paths such as
``components.camera.parameters.sigma``). Every cell and seed is built and checked before
anything runs; a key whose component is absent from a cell's scenario is skipped for that
cell (the vision scenarios have no encoders), but a key that matches no component of any
cell, or no scenario key at all, is an error.

Each run is seeded by its seed number (the scenario's ``seed``), so a rerun gives the same
numbers, and every cell sees the same identification draws and noise streams for a given
seed (common random numbers across controllers).
"""
from __future__ import annotations

import contextlib
import copy
import csv
import itertools
import math
import os
import string
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, ValidationError

from master.cosim import kinds, scenario
from master.cosim.messages import close
from master.cosim.overrides import set_path
from master.cosim.errors import InputError, MasterError, ScenarioError, quoted
from master.study import MAX_SEEDS, cluster_env
from master.study.metrics import METRICS, ci95


class FigureSpec(scenario.Strict):
    name: str
    kind: str = Field(pattern="^(paths|z_error)$")
    title: str | None = None
    cells: dict[str, str | list[str]] | None = None     # pick runs from the grid (seed 0)
    scenarios: list[str] | None = None                   # or run these files (seed 0)


#: the most runs (cells x seeds) a sweep builds unless its file's ``max_runs`` says more
MAX_RUNS = 100_000
#: a grid of at least this many cells is checked with a progress line (see :func:`load`)
LARGE_GRID = 500


class SweepSpec(scenario.Strict):
    name: str | None = None
    description: str | None = None
    seeds: int = Field(default=3, ge=1, le=MAX_SEEDS, strict=True)
    max_runs: int = Field(default=MAX_RUNS, ge=1, strict=True)
    scenario: str
    grid: dict[str, list[str] | dict[str, dict[str, Any]]]
    set: dict[str, Any] = Field(default_factory=dict)
    mode: str = Field(default="fmu", pattern="^(fmu|in-process)$")
    figures: list[FigureSpec] = Field(default_factory=list)


@dataclass(frozen=True)
class Run:
    cell: tuple[tuple[str, str], ...]       # (axis, value) pairs
    seed: int
    raw: dict = field(compare=False)
    path: str = ""                          # the cell's base scenario file


@dataclass
class Sweep:
    path: Path
    name: str
    axes: dict[str, list[str]]
    runs: list[Run]
    cells: list[tuple[tuple[str, str], ...]]
    sensor_um: dict[tuple, float | None]
    mode: str
    figures: list[FigureSpec]
    seeds: int
    #: each base scenario file's first cell, resolved (what its runs assume)
    scenarios: dict[str, scenario.Scenario] = field(default_factory=dict)
    #: the (component kind, flavour) pairs any cell uses (the FMUs to build before the runs)
    kinds: frozenset = frozenset()


def local_only(scheduler, workers, dashboard: bool = False, prefix: str = "--") -> None:
    """InputError if options of the local cluster (its ``workers``, Dask's ``dashboard``)
    are given with a ``scheduler``, whose workers and dashboard are its own: one would be
    ignored."""
    if scheduler is None:
        return
    for given, name, why in ((workers is not None, "workers", "a local cluster's size"),
                             (dashboard, "dashboard", "a local cluster's dashboard (a "
                              "scheduler serves its own)")):
        if given:
            raise InputError(f"{prefix}{name}: {why}; with {prefix}scheduler the "
                             "scheduler's workers run the runs (give one or the other)")


def _template_problems(where: str, key: str, template: str, axes) -> list[str]:
    """What is wrong with a template whose fields name grid axes (``{trajectory}``): a
    lone brace, a field that is not an axis, a conversion or a format spec."""
    try:
        fields = [(name, spec, conv) for _, name, spec, conv
                  in string.Formatter().parse(template) if name is not None]
    except ValueError as exc:              # a lone { or }
        return [f"{where}: {key}: {exc} in {template!r}; write {{{{ and }}}} for a brace"]
    problems = []
    for name, spec, conv in fields:
        if spec or conv:
            problems.append(f"{where}: {key}: {{{name}{'!' + conv if conv else ''}"
                            f"{':' + spec if spec else ''}}}: expected a grid axis alone, "
                            "{axis}, without a conversion or a format spec")
        elif name not in axes:
            problems.append(f"{where}: {key}: {{{name}}} is not a grid axis"
                            f"{close(name, axes)}")
    return problems


def load(path: str | Path, seeds: int | None = None, progress=None) -> Sweep:
    """Read and check a sweep file; every cell's scenario is checked, nothing is run.

    The number of runs (cells x seeds, ``seeds`` overriding the file's) is checked against
    the file's ``max_runs`` (default :data:`MAX_RUNS`) before any is built;
    ``progress(cells_checked, cells)`` hears of each cell as it is checked. A cell's
    scenario is found beside the file, else among the shipped ones
    (:func:`master.library.shipped.beside`)."""
    from master.library.shipped import beside

    path = Path(path)
    where = str(path)
    raw = scenario.read_yaml(path, "sweep")
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as exc:       # worded as a scenario's problems are
        raise ScenarioError(scenario.validation_problems(exc, where, (), SweepSpec)) \
            from None
    problems: list[str] = []
    if not spec.grid or any(len(v) == 0 for v in spec.grid.values()):
        raise ScenarioError(f"{where}: grid: expected at least one axis with at least one value")
    axes: dict[str, list[str]] = {}
    overrides: dict[tuple[str, str], dict] = {}
    for axis, values in spec.grid.items():
        if isinstance(values, list):
            axes[axis] = [str(v) for v in values]
            for v in values:
                overrides[(axis, str(v))] = {}
        else:
            axes[axis] = list(values)
            for v, sets in values.items():
                overrides[(axis, v)] = dict(sets or {})
    if "controller" in axes:
        controllers = kinds.with_role("controller")      # from the kinds' metadata
        for c in axes["controller"]:
            if c not in controllers:
                problems.append(f"{where}: grid.controller: unknown controller {c!r}"
                                f"{close(c, controllers)}; expected one of "
                                f"{', '.join(controllers)}")
    fields = set(scenario.ScenarioSpec.model_fields)
    every_key = [(f"set.{k}", k) for k in spec.set] + \
        [(f"grid.{a}.{v}.{k}", k) for (a, v), d in overrides.items() for k in d]
    for loc, key in every_key:
        head = key.split(".", 1)[0]
        if head not in fields:
            problems.append(f"{where}: {loc}: {head!r} is not a scenario key"
                            f"{close(head, fields)}")
    problems += _template_problems(where, "scenario", spec.scenario, axes)
    if problems:
        raise ScenarioError(problems)

    n_seeds = seeds or spec.seeds
    n_cells = math.prod(len(v) for v in axes.values())
    if n_cells * n_seeds > spec.max_runs:
        raise ScenarioError(f"{where}: grid: {n_cells} cells x {n_seeds} seeds = "
                            f"{n_cells * n_seeds} runs, more than max_runs "
                            f"({spec.max_runs}); fewer cells or seeds, or a larger max_runs")
    cells = [tuple(zip(axes, combo)) for combo in itertools.product(*axes.values())]
    runs: list[Run] = []
    sensor_um: dict[tuple, float | None] = {}
    matched: set[str] = set()
    bases: dict[Path, dict] = {}
    first_cells: dict[str, scenario.Scenario] = {}
    used: set[str] = set()
    for checked, cell in enumerate(cells):
        if progress:
            progress(checked, n_cells)
        label = ", ".join(f"{a}={v}" for a, v in cell)
        base_path = beside(path.parent, spec.scenario.format(**dict(cell)))
        try:
            if base_path not in bases:
                bases[base_path] = scenario.read_raw(base_path)
        except ScenarioError as exc:
            problems.extend(f"{where}: cell {label}: {p}" for p in exc.problems)
            continue
        base = bases[base_path]
        cell_raw = copy.deepcopy(base)
        comps = set(base.get("components", {}))
        sets = [(k, v) for k, v in spec.set.items()] + \
            [(k, v) for a, val in cell for k, v in overrides[(a, val)].items()]
        for key, value in sets:
            parts = key.split(".")
            if parts[0] == "components" and len(parts) > 1:
                if parts[1] not in comps:
                    continue
                matched.add(key)
            set_path(cell_raw, key, value)
        try:
            sc = scenario.from_dict(cell_raw, base_path)
        except ScenarioError as exc:
            problems.extend(f"{where}: cell {label}: {p}" for p in exc.problems)
            continue
        sensor_um[cell] = sensor_accuracy_um(sc)
        first_cells.setdefault(str(base_path), sc)
        used.update((c.kind, c.flavour) for c in sc.components if c.kind)
        for seed in range(n_seeds):
            r = copy.deepcopy(cell_raw)
            r["seed"] = seed
            runs.append(Run(cell, seed, r, str(base_path)))
    if progress:
        progress(n_cells, n_cells)
    for loc, key in every_key:
        if key.startswith("components.") and key not in matched and not problems:
            comp = key.split(".")[1]
            problems.append(f"{where}: {loc}: no cell's scenario has a component {comp!r}")
    if problems:
        raise ScenarioError(problems)
    return Sweep(path, spec.name or path.stem, axes, runs, cells, sensor_um, spec.mode,
                 list(spec.figures), n_seeds, first_cells, frozenset(used))


def in_process_problem(scenarios, mode: str, where: str, what: str = "sweep") -> None:
    """ScenarioError if ``mode`` is in-process and one of ``scenarios`` ((path, dict)
    pairs: a sweep's runs, a study's cells) has a component that is an FMU file (as
    ``run --mode in-process`` refuses it): every run would fail; ``where`` names the key
    or option that chose the mode, ``what`` the study to run in fmu mode."""
    if mode != "in-process":
        return
    for path, raw in scenarios:
        names = scenario.foreign(raw)
        if names:
            raise ScenarioError(f"{path}: components.{names[0]}: a foreign FMU cannot "
                                f"run in-process ({where}); run the {what} in fmu mode")


def sensor_accuracy_um(sc: scenario.Scenario) -> float | None:
    """Accuracy (um) of the sensor that feeds the controller: the parameter its component
    kind names as its accuracy (:attr:`master.cosim.kinds.Kind.accuracy`: the camera's
    noise sigma, the encoders' resolution)."""
    if sc.controller is None:
        return None
    feeders = {c.src for c in sc.connections if c.dst == sc.controller}
    for comp in sc.components:
        param = kinds.get(comp.kind).accuracy if comp.kind else None
        if comp.name in feeders and param:
            return float(comp.value(param)) * 1e6
    return None


# ------------------------------------------------------------------------------------------
def run_one(raw: dict, path: str, mode: str, fmu_dir: str) -> dict:
    """One run, as a Dask task: the scenario's summary, or the reason it failed."""
    from master.cosim.pipeline import run_to_files

    sc = scenario.from_dict(raw, Path(path))
    t0 = time.perf_counter()
    try:
        # a worker runs many: the compiled loop's and numba's loading are paid once
        out = run_to_files(sc, None, mode, Path(fmu_dir), many=True)[1]
    except Exception as exc:  # a run that fails is recorded, the sweep goes on
        return {"completed": False, "reason": f"{type(exc).__name__}: {exc}",
                "run_wall_s": time.perf_counter() - t0}
    out["run_wall_s"] = time.perf_counter() - t0
    return out


#: the most runs a Dask task carries (see :func:`run_on_dask`)
BATCH = 16
#: how many more times a run alone whose workers died is tried, unless it was seen
#: starting on each of them: a run only queued on a dying worker did not kill it, but a
#: run that crashes its worker at once may die before its start is heard; this bounds
#: what such a run costs (see :func:`run_on_dask`)
KILLED_RETRIES = 5


def run_batch(items, mode: str, fmu_dir: str, want: dict | None = None,
              files: tuple | None = None, batch: int | None = None) -> list[dict]:
    """Several runs as one Dask task: (raw, path[, files]) items, each as :func:`run_one`;
    none if this worker differs from ``want``, the client's environment
    (:func:`master.study.cluster_env.guard`: a worker that joined after the check).

    ``files``: (plugin name, folder of our FMUs or None, events topic) when the study
    sent its files (:mod:`master.study.carry`): each item's ``files`` are (key path,
    file) pairs its dict is pointed at, in this worker's copy, and our FMUs run from the
    copy as they are; the batch's start (number ``batch``) is told on the topic, so
    that the client can count the runs a lost worker made it redo."""
    cluster_env.guard(want)
    if files is None:
        return [run_one(raw, path, mode, fmu_dir) for raw, path, *_ in items]
    from distributed import get_worker

    from master.study import carry

    name, ours, topic = files
    root = carry.ready(name)
    if ours is not None:
        fmu_dir = str(root / ours)
        carry.given(Path(fmu_dir))
    worker = get_worker()
    worker.log_event(topic, {"batch": batch, "worker": worker.address})
    return [run_one(carry.localise(raw, subs, root), path, mode, fmu_dir)
            for raw, path, subs in items]


#: how long a --scheduler peer has to accept the connection and send Dask's handshake, s
SCHEDULER_TIMEOUT_S = 5.0
#: how long a scheduler without workers is given for one to join, s
WORKERS_WAIT_S = 10.0
#: the longest handshake a scheduler may send, bytes (a few hundred in practice)
_HANDSHAKE_MAX = 1 << 20


def scheduler_address(address: str, key: str = "--scheduler") -> tuple[str, int]:
    """(host, port) of a ``--scheduler`` address, ``tcp://HOST:PORT`` or ``HOST:PORT``
    (HOST a name or an IP address, IPv6 in brackets); InputError naming ``key`` (the
    option or argument that gave it) for any other form. Dask's other schemes are refused
    by name: ``inproc://`` exists only inside the process that made it, ``tls://`` and
    ``wss://`` need certificates that no option passes."""
    import ipaddress
    import re

    where = f"{key} {quoted(address)}"
    expected = f"{where}: expected tcp://HOST:PORT, the address of a Dask scheduler"
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    scheme = scheme.lower()
    if scheme == "inproc":
        raise InputError(f"{where}: an inproc:// address exists only inside the process "
                         "that made it; expected tcp://HOST:PORT")
    if scheme in ("tls", "wss"):
        raise InputError(f"{where}: a {scheme}:// scheduler needs certificates, which no "
                         "option passes; expected tcp://HOST:PORT")
    if scheme != "tcp" or not rest or any(c in rest for c in "/?#@ \t\r\n"):
        raise InputError(expected)
    host, sep, port = rest.rpartition(":")
    if not sep or not host:
        raise InputError(expected)
    if not (port.isascii() and port.isdigit() and 1 <= int(port) <= 65535):
        raise InputError(f"{where}: port {quoted(port)}: expected a number from 1 to 65535")
    if host.startswith("[") and host.endswith("]"):
        try:
            ipaddress.IPv6Address(host[1:-1])
        except ValueError:
            raise InputError(f"{where}: {quoted(host)} is not an IPv6 address") from None
        return host[1:-1], int(port)
    if len(host) > 253 or not re.fullmatch(r"[A-Za-z0-9]([A-Za-z0-9-]{0,62})"
                                           r"(\.[A-Za-z0-9]([A-Za-z0-9-]{0,62}))*\.?", host):
        raise InputError(f"{where}: host name {quoted(host)}: expected a host name (at most "
                         "253 characters, labels of letters, digits and hyphens) or an IP "
                         "address")
    return host, int(port)


def _read_within(sock, n: int, deadline: float) -> bytes:
    """Up to ``n`` bytes from ``sock``, fewer if it closes or ``deadline`` passes."""
    import socket

    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        sock.settimeout(left)
        try:
            chunk = sock.recv(n - len(data))
        except (socket.timeout, OSError):
            break
        if not chunk:
            break
        data += chunk
    return data


def _probe_scheduler(address: str, host: str, port: int, key: str = "--scheduler") -> None:
    """Check that a Dask scheduler answers at (host, port) before Dask is given the
    address: the connection accepted and the scheduler's handshake (which it sends first)
    received whole, within SCHEDULER_TIMEOUT_S, and of a plausible length. Dask's own
    connect waits for that handshake without a limit (a silent peer hangs it) and takes
    its first 8 bytes as the length to read (an HTTP server's answer makes that 3 EiB).
    What the network says is MasterError (exit 1: the address has the right form, so it is
    not an input error, which is reported before anything is written): no such host, a
    connection refused, no answer in time, an answer that is not Dask's."""
    import socket
    import struct

    where = f"{key} {quoted(address)}"
    silent = (f"{where}: no Dask scheduler answered within {SCHEDULER_TIMEOUT_S:g} s")
    deadline = time.monotonic() + SCHEDULER_TIMEOUT_S
    try:
        sock = socket.create_connection((host, port), timeout=SCHEDULER_TIMEOUT_S)
    except socket.timeout:
        raise MasterError(f"{silent} (the connection was not accepted)") from None
    except (OSError, UnicodeError) as exc:
        why = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        raise MasterError(f"{where}: cannot reach it ({why})") from None
    with sock:
        head = _read_within(sock, 8, deadline)
        if len(head) < 8:
            raise MasterError(f"{silent} (a peer accepted the connection, then "
                              + ("closed it without" if time.monotonic() < deadline
                                 else "sent no") + " Dask handshake)")
        (size,) = struct.unpack("Q", head)           # as distributed's TCP comm reads it
        if not 0 < size <= _HANDSHAKE_MAX:
            raise MasterError(f"{where}: what answers there is not a Dask scheduler (its "
                             f"first bytes {head!r} are not the length of a handshake)")
        if len(_read_within(sock, size, deadline)) < size:
            raise MasterError(f"{silent} (its handshake did not arrive whole)")


def connect(address: str, report=None, key: str = "--scheduler"):
    """A Dask client of the scheduler at ``address`` (checked by :func:`scheduler_address`
    and :func:`_probe_scheduler` first), once it has a worker: a scheduler without one is
    given WORKERS_WAIT_S for one to join (``report(text)`` is told it waits), then
    MasterError."""
    from dask.distributed import Client

    host, port = scheduler_address(address, key)
    _probe_scheduler(address, host, port, key)
    where = f"{key} {quoted(address)}"
    try:
        client = Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise MasterError(f"{where}: cannot connect to it ({type(exc).__name__}: "
                          f"{(str(exc).splitlines() or [''])[0]})") from None
    try:
        if not client.scheduler_info().get("workers"):
            if report:
                report(f"the scheduler at {address} has no workers: waiting up to "
                       f"{WORKERS_WAIT_S:g} s for one to join")
            client.wait_for_workers(1, timeout=WORKERS_WAIT_S)
    except (OSError, TimeoutError):
        client.close()
        raise MasterError(f"{where}: the scheduler has no workers (none joined within "
                          f"{WORKERS_WAIT_S:g} s); start one with: dask worker "
                          f"{address}") from None
    return client


def run_on_dask(sw: Sweep, fmu_dir: Path, scheduler: str | None = None,
            workers: int | None = None, progress=None, mode: str | None = None,
            done=None, clock: dict | None = None, report=None,
            dashboard: bool = False, tally: dict | None = None,
            key: str = "--scheduler") -> list[dict]:
    """Run every run of the sweep on Dask; returns one row per run, in the sweep's order.
    ``progress(result)`` and ``done(index, result)`` hear of each run as it ends;
    ``clock`` gets ``cluster_s`` (starting or reaching the cluster), ``runs_s`` (from
    the first submission to the last result) and ``ends`` (when each result came).
    ``scheduler``: the address of a running scheduler (:func:`connect`: a bad or silent
    one is an error within seconds), else a local cluster of ``workers``; ``report(text)``
    is told of a wait for the scheduler's workers, and of the dashboard's address when
    ``dashboard`` asks for Dask's dashboard (a local cluster has none otherwise); its
    errors name the scheduler by ``key``;
    ``tally`` gets ``redone``, the runs done again because the worker running them (or
    holding their results) was lost, and ``lost``, those workers' addresses
    (:class:`_Starts`). The files the runs name, and our FMUs in FMU mode, go to the
    workers by content (:mod:`master.study.carry`)."""
    import dask
    from dask.distributed import Client, LocalCluster, as_completed
    from distributed import KilledWorker

    from master.study import carry

    mode = mode or sw.mode
    # the workers' sampling profiler, event-loop tick and system monitor interrupt our
    # pure-Python stepping loops (a run took 97 ms with them, 76 ms without, against 63 ms
    # outside Dask, measured here); we use none of their output
    dask.config.set({"distributed.worker.profile.enabled": False,
                     "distributed.admin.tick.interval": "1s",
                     "distributed.admin.system-monitor.interval": "5s"})
    import tempfile

    t_start = time.perf_counter()
    cluster = None
    scratch = tempfile.TemporaryDirectory(prefix="dask-")   # Dask's scratch space, removed
    dask.config.set({"temporary-directory": scratch.name})
    if scheduler is not None:
        try:
            client = connect(scheduler, report, key)
        except BaseException:
            scratch.cleanup()
            raise
    else:
        n = workers or os.cpu_count() or 1
        hidden = _main_hidden()
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   silence_logs=50, local_directory=scratch.name,
                                   **_dashboard(dashboard))
            client = Client(cluster)
        except BaseException:
            hidden.close()
            scratch.cleanup()
            raise
        if dashboard and report:
            report(f"Dask's dashboard: {client.dashboard_link}")
    t_ready = time.perf_counter()
    registered = None
    try:
        # runs go in batches, so that the scheduler's cost per task (about a millisecond,
        # on the same two cores) is paid per batch: several batches per worker keep the
        # load balanced, and a batch is at most BATCH runs so that results come often
        n_workers = len(client.scheduler_info().get("workers", {})) or 1
        # every worker runs what this client runs, or the study is refused before a run
        here, fmus = cluster_env.mine(), cluster_env.loads_fmus(sw.runs, mode)
        cluster_env.check(here, cluster_env.ask(client), mode, fmus,
                          (lambda text: report(f"warning: {text}")) if report
                          else (lambda text: warnings.warn(text, stacklevel=3)))
        want = cluster_env.expected(here, mode, fmus)
        size = max(1, min(BATCH, len(sw.runs) // (8 * n_workers)))
        batches = [list(range(i, min(i + size, len(sw.runs))))
                   for i in range(0, len(sw.runs), size)]
        # what the runs name by path goes to the workers by content (carry's docstring)
        carried = carry.pack(sw.runs, mode, fmu_dir, sw.kinds)
        if carried.plugin is not None:
            try:
                client.register_plugin(carried.plugin, name=carried.name)
            except Exception as exc:     # a worker that cannot write them: nothing ran
                raise MasterError(f"the study's files ({carried.n_files}, "
                                  f"{carried.n_bytes / 1e6:.1f} MB) could not be written on "
                                  f"a worker: {type(exc).__name__}: {exc}") from None
            registered = carried.name
        starts = _Starts(client, carried.name)
        files = (carried.name if carried.plugin is not None else None, carried.fmu_dir,
                 starts.topic)

        def submit(n: int):
            return client.submit(run_batch, [(sw.runs[i].raw, sw.runs[i].path,
                                              carried.subs[i]) for i in batches[n]],
                                 mode, str(fmu_dir), want, files, n, pure=False)

        futures = [submit(n) for n in range(len(batches))]
        index = {f.key: n for n, f in enumerate(futures)}
        pending = as_completed(futures)
        del futures               # the results are let go of as they come (below)
        out: list[dict | None] = [None] * len(sw.runs)
        retried = [0] * len(sw.runs)
        finished: set[int] = set()              # the batches that ran to a result
        for fut in pending:
            n = index[fut.key]
            mine = batches[n]
            try:
                results = fut.result()
                finished.add(n)
            except cluster_env.WorkerRefused:
                raise
            except KilledWorker as exc:
                fut.release()
                started = len(starts.seen.get(n, []))
                tries = getattr(exc, "allowed_failures", 0) + 1
                if _last_worker(exc):
                    starts.lost.add(_last_worker(exc))
                # a batch's runs again one per task: one of them may be what kills its
                # workers (a crash in an FMU), and Dask also counts the tasks only queued
                # on a dying worker (with one thread, up to two are sent to it); a run
                # alone is tried again (at most KILLED_RETRIES times) unless it was seen
                # starting on every worker that died with it
                if len(mine) > 1 or (started < tries and retried[mine[0]] < KILLED_RETRIES):
                    for i in mine:
                        retried[i] += len(mine) == 1
                        batches.append([i])
                        again = submit(len(batches) - 1)
                        index[again.key] = len(batches) - 1
                        pending.add(again)
                    starts.again += len(mine) if started else 0
                    continue
                results = [{"completed": False, "reason": _killed(exc, retried[mine[0]])}]
            except Exception as exc:
                results = [{"completed": False, "reason": f"{type(exc).__name__}: {exc}"}] \
                    * len(mine)
            # a result kept in a worker's memory is computed again if that worker is lost
            fut.release()
            if clock is not None:
                clock.setdefault("ends", []).extend([time.perf_counter()] * len(mine))
            for i, res in zip(mine, results):
                if out[i] is not None:
                    continue                 # a result that came twice counts once
                out[i] = res
                if progress:
                    progress(res)
                if done:
                    done(i, res)
        if tally is not None:
            tally.update(starts.redone(batches, finished))
        if clock is not None:
            clock["cluster_s"] = t_ready - t_start
            clock["runs_s"] = time.perf_counter() - t_ready
    finally:
        if registered is not None:
            with contextlib.suppress(Exception):    # the scheduler may be gone
                client.unregister_worker_plugin(registered)
        client.close()
        if cluster is not None:
            try:
                cluster.close()
            finally:
                hidden.close()
        scratch.cleanup()
    return [row(sw, run, res) for run, res in zip(sw.runs, out)]


def _last_worker(exc: BaseException) -> str | None:
    """The address of the last worker a ``KilledWorker`` names, if it names one."""
    return getattr(getattr(exc, "last_worker", None), "address", None)


def _killed(exc: BaseException, retried: int = 0) -> str:
    """A run's reason when the workers it was given to died each time (Dask's
    ``KilledWorker``, ``retried`` more times by :func:`run_on_dask`)."""
    tries = getattr(exc, "allowed_failures", None)
    n = (tries + 1) * (1 + retried) if isinstance(tries, int) else None
    given = f"given to {n} worker{'s' if n != 1 else ''}, " if n else ""
    return (f"KilledWorker: the worker process running it died ({given}the last "
            f"{_last_worker(exc) or 'unnamed'}): a crash in an FMU or the model, or the memory exhausted; "
            "the workers' logs say which")


class _Starts:
    """The batches' starts, as the workers tell them (:func:`run_batch` logs an event on
    a topic of its own per study, which this client follows): a batch started more than
    once was redone, on another worker, because the one running it (or holding its
    result) was lost."""

    #: how long the starts of finished batches are waited for, s (they are sent before
    #: the batch runs, so they come before its result but on another stream)
    WAIT_S = 5.0

    def __init__(self, client, name: str) -> None:
        self.client, self.topic = client, f"{name}-starts"
        self.seen: dict[int, list[str]] = {}
        #: runs submitted again after Dask gave up on their batch (KilledWorker), and
        #: the workers it names
        self.again = 0
        self.lost: set[str] = set()
        client.subscribe_topic(self.topic, self._heard)

    def _heard(self, event) -> None:
        msg = event[1] if isinstance(event, tuple) else event
        self.seen.setdefault(msg["batch"], []).append(msg["worker"])

    def redone(self, batches, finished) -> dict:
        """``redone`` (runs) and ``lost`` (workers, sorted) once the start of every batch
        in ``finished`` (those that ran to a result) is in, or :attr:`WAIT_S` has
        passed."""
        deadline = time.monotonic() + self.WAIT_S
        while any(n not in self.seen for n in finished) and time.monotonic() < deadline:
            time.sleep(0.02)
        with contextlib.suppress(Exception):
            self.client.unsubscribe_topic(self.topic)
        seen = dict(self.seen)
        redone = sum((len(w) - 1) * len(batches[n]) for n, w in seen.items() if len(w) > 1)
        lost = sorted({a for w in seen.values() for a in w[:-1]} | self.lost)
        return {"redone": redone + self.again, "lost": lost}


def _dashboard(wanted: bool) -> dict:
    """LocalCluster's arguments for its scheduler's web server: Dask's dashboard on a
    free port if ``wanted``, else none (the server that remains, for Dask's health
    checks, takes a free port too: never 8787, which another cluster may hold, with
    Dask's warning that it does)."""
    if wanted:
        return {"dashboard_address": "127.0.0.1:0"}
    return {"dashboard_address": None,
            "scheduler_kwargs": {"dashboard": False, "dashboard_address": "127.0.0.1:0"}}


class _main_hidden:
    """While the local cluster lives, the caller's main module is not named to the
    processes it starts.

    Dask starts its workers with multiprocessing's ``spawn``, which runs the parent's main
    script again in every child (as ``__mp_main__``) to find what it defines: a script that
    calls :func:`master.api.sweep` at its top level, without an ``if __name__ ==
    "__main__":`` guard, would start a sweep in every worker, and the workers fail to
    start. Our workers need nothing of the caller's script (they run
    :func:`run_batch` on plain data), so multiprocessing is not told of it: the main
    module's ``__file__`` and ``__spec__`` are set aside until the cluster is closed (a
    worker the nanny restarts meanwhile starts the same way). ``close()`` puts them back.
    """

    _KEYS = ("__file__", "__spec__")

    def __init__(self) -> None:
        self._main = sys.modules.get("__main__")
        self._saved = {k: getattr(self._main, k) for k in self._KEYS
                       if self._main is not None and hasattr(self._main, k)}
        for k in self._saved:
            if k == "__spec__":
                self._main.__spec__ = None
            else:
                delattr(self._main, k)

    def close(self) -> None:
        for k, v in self._saved.items():
            setattr(self._main, k, v)
        self._saved = {}


def run_table(path: Path, seeds: int | None = None, workers: int | None = None,
              mode: str | None = None, fmu_dir: Path | None = None,
              scheduler: str | None = None) -> list[dict]:
    """A sweep file's cells run on a local cluster, or on the Dask ``scheduler`` at that
    address (our FMUs built first, in FMU mode), and its table (:func:`table`): what
    :func:`master.api.sweep` returns."""
    from master.cosim.pipeline import prebuild
    from master.library import build

    fmu_dir = fmu_dir if fmu_dir is not None else build.DEFAULT_OUT
    sw = load(path, seeds)
    in_process_problem(((r.path, r.raw) for r in sw.runs), mode or sw.mode,
                       "mode='in-process'" if mode else f"{path}: mode: in-process")
    if (mode or sw.mode) == "fmu":
        prebuild(sw.kinds, fmu_dir)
    return table(sw, run_on_dask(sw, fmu_dir, scheduler, workers, None, mode or sw.mode,
                                 key="scheduler"))


def row(sw: Sweep, run: Run, result: dict) -> dict:
    """A run's row of ``runs.csv`` (and line of ``runs.jsonl``): its cell's axis values,
    its seed, the accuracy of its cell's sensor, then its result (:func:`run_one`)."""
    return {**dict(run.cell), "seed": run.seed,
            "sensor_accuracy_um": sw.sensor_um.get(run.cell), **result}


#: (summary key, table column) of the figures a sweep's table averages over the seeds:
#: every accuracy figure of a run but its maximum, ``static_error_um`` as ``static_um``
TABLE_METRICS = tuple((m, m.replace("_error_um", "_um")) for m in METRICS
                      if m != "max_error_um")


def table(sw: Sweep, rows: list[dict]) -> list[dict]:
    """One row per cell: mean and 95 % confidence half-width (``*_ci95``, Student t) over
    its completed seeds of each of :data:`TABLE_METRICS`.

    Columns: trajectory, controller, sensor_accuracy_um (the ``sensor`` axis becomes the
    accuracy of the sensor feeding the controller), the other axes, then the statistics.
    """
    first = [a for a in ("trajectory", "controller") if a in sw.axes]
    rest = [a for a in sw.axes if a not in first and a != "sensor"]
    axes = list(sw.axes)
    out = []
    for cell in sw.cells:
        mine = [r for r in rows if tuple((a, r[a]) for a in axes) == cell]
        done = [r for r in mine if r.get("completed")]
        failed = [r for r in mine if not r.get("completed")]
        values = dict(cell)

        stats = {}
        for metric, col in TABLE_METRICS:
            vals = np.array([r[metric] for r in done if r.get(metric) is not None], float)
            stats[col] = float(vals.mean()) if len(vals) else None
            stats[f"{col}_ci95"] = ci95(vals) if len(vals) else None
        out.append({**{a: values[a] for a in first},
                    "sensor_accuracy_um": sw.sensor_um.get(cell),
                    **{a: values[a] for a in rest},
                    **stats, "n_seeds": len(done), "n_failed": len(failed),
                    "failure": failed[0].get("reason", "") if failed else ""})
    return out


def write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})


def read_csv(path: Path) -> list[dict]:
    """table.csv back as dicts with numbers where numbers were written."""
    def conv(v: str):
        if v == "":
            return None
        try:
            f = float(v)
            return int(f) if f.is_integer() and "." not in v and "e" not in v else f
        except ValueError:
            return v

    with open(path) as f:
        return [{k: conv(v) for k, v in row.items()} for row in csv.DictReader(f)]


__all__ = ["load", "local_only", "in_process_problem", "run_on_dask", "run_table", "row", "table", "write_csv", "read_csv", "Sweep", "Run"]
