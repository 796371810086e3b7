"""The environment check of a study on Dask (issue 26, item 2): every worker must run what
the client runs, or its runs are not the client's study.

A worker on another machine (a cluster started by hand, a container, a SLURM job) imports
its own copy of the project, of the model package and of the libraries. Dask checks only
its own packages; nothing else would notice a worker whose model has one line changed, and
its rows would be mixed silently into the table. So before the first run each worker
reports :func:`environment` (through ``client.run``) and :func:`check` compares it with the
client's: a difference that can change a run's numbers refuses the study (one line per
worker, :class:`WorkerRefused`, exit 2, before any run); one that cannot is a warning that
says why. A worker that joins later is caught by its first batch: :func:`guard` (called by
:func:`master.study.sweep.run_batch` with the client's expectation) raises
:class:`WorkerRefused` before the batch runs anything.

What refuses, and why (conservative: only what provably takes no part in a run warns):

- ``project`` (the distribution's version) and ``project code`` (sha256 of the ``master``
  package's Python files): the master's stepping loop and in-process kinds are its code; a
  development checkout changes code without changing the version, so both are compared.
- ``model`` (sha256 of what every FMU embeds, :data:`master.library.build.PACKAGES`, and of
  the FMUs' slave scripts): in-process the worker imports it; in FMU mode a worker that
  finds an FMU stale rebuilds it from its own copy, and a pythonfmu FMU shares the
  worker's ``sys.modules``.
- ``python``, ``numpy``, ``scipy``, ``numba``: they compute the model's numbers in both
  modes (the kernels are numba's machine code); any release, patch releases included
  (a numpy wheel's bundled OpenBLAS changes with it).
- ``fmpy`` (and ``pythonfmu``/``pythonfmu3``): refused where a run loads an FMU (FMU mode,
  or a component given by an ``fmu`` file; pythonfmu in FMU mode only, where the worker may
  build); otherwise a warning, as no run of the study calls it.
- ``machine`` (the CPU architecture): refused in FMU mode, whose workers run the FMUs this
  client built (:mod:`master.study.carry`), machine code for its architecture; otherwise a
  warning, not a refusal: the same code and libraries give the same numbers up to the last
  bits, which BLAS kernels chosen for the CPU may move (see docs/fingerprints.json's
  note); the study is not wrong, only not bit-for-bit.
"""
from __future__ import annotations

import hashlib
import platform
import sys
from pathlib import Path

from master.cosim.errors import InputError

#: the libraries that compute a run's numbers whatever the mode
NUMERIC = ("numpy", "scipy", "numba")
#: what a study compares, in the order a message names them
KEYS = ("project", "project code", "model", "python", *NUMERIC, "fmpy", "pythonfmu",
        "pythonfmu3", "machine")


class WorkerRefused(InputError):
    """A Dask worker whose environment differs from the client's where it can change the
    numbers; nothing was run on it (exit 2, as for any refusal before running)."""


def _files_hash(files) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.parent.name}/{f.name}".encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def _version(name: str) -> str:
    from importlib import metadata

    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def environment() -> dict[str, str]:
    """What this process runs a study with: the versions and source hashes :data:`KEYS`
    name (the model's and the master's as imported here, not as installed: a
    ``PYTHONPATH`` copy is what runs)."""
    import master
    from master.library import build

    model = [s.script for s in build.SOURCES.values()]
    model += [p for d in build.PACKAGES for p in sorted(Path(d).glob("*.py"))]
    code = sorted(Path(master.__file__).resolve().parent.rglob("*.py"))
    return {"project": _version("orthoglide-cosim"),
            "project code": _files_hash(code),
            "model": _files_hash([p for p in model if p.is_file()]),
            "python": platform.python_version(),
            **{n: _version(n) for n in NUMERIC},
            "fmpy": _version("fmpy"), "pythonfmu": _version("pythonfmu"),
            "pythonfmu3": _version("pythonfmu3"), "machine": platform.machine()}


_MINE: dict[str, str] | None = None


def mine() -> dict[str, str]:
    """:func:`environment`, computed once per process (a worker runs many batches)."""
    global _MINE
    if _MINE is None:
        _MINE = environment()
    return _MINE


def loads_fmus(runs, mode: str) -> bool:
    """Whether any run loads an FMU file (so that fmpy takes part): FMU mode, or a
    component whose ``fmu`` is not a library kind's name (an ``.fmu`` file), or anything
    a run's dict does not make plain."""
    from master.cosim.scenario import foreign

    if mode == "fmu":
        return True
    return any(not isinstance(run.raw, dict) or not isinstance(run.raw.get("components"), dict)
               or foreign(run.raw) for run in runs)


def rules(mode: str, fmus: bool) -> dict[str, str | None]:
    """Per key, None where a difference refuses the study, else why it only warns."""
    out: dict[str, str | None] = {k: None for k in KEYS}
    if not fmus:
        out["fmpy"] = "no run of this study loads an FMU, so fmpy takes no part"
    if mode != "fmu":
        for k in ("pythonfmu", "pythonfmu3"):
            out[k] = "in-process runs build no FMU, so pythonfmu takes no part"
    if mode != "fmu":
        out["machine"] = ("the same code gives the same numbers up to the last bits, which "
                          "BLAS kernels chosen for the CPU may move")
    return out


def _short(key: str, value: str) -> str:
    return value[:12] if key in ("project code", "model") and len(value) == 64 else value


def differences(here: dict, there: dict, keys) -> list[str]:
    """``key there (here: value)`` for each of ``keys`` whose values differ."""
    return [f"{k} {_short(k, str(there.get(k)))} (here {_short(k, str(here.get(k)))})"
            for k in keys if there.get(k) != here.get(k)]


def _who(address: str, name=None) -> str:
    return f"worker {address}" + (f" ({name})" if name not in (None, "", address) else "")


def check(here: dict, workers: dict[str, dict], mode: str, fmus: bool, warn=None) -> None:
    """Refuse (:class:`WorkerRefused`, one line per worker) the workers whose environment
    (address -> :func:`environment`) differs from ``here`` where :func:`rules` refuses;
    ``warn(text)`` is told, one line per worker, of the differences that cannot change
    the numbers; a worker's ``worker name`` names it beside its address."""
    why = rules(mode, fmus)
    refused = [k for k, v in why.items() if v is None]
    problems = []
    for address in sorted(workers):
        env = workers[address]
        who = _who(address, env.get("worker name") if isinstance(env, dict) else None)
        if not isinstance(env, dict) or "error" in env:
            why_not = env["error"] if isinstance(env, dict) else repr(env)
            hint = (" (is the project installed there? docs/cluster.md)"
                    if "No module named" in why_not else "")
            problems.append(f"{who}: cannot report its environment ({why_not}){hint}; "
                            "refused, as its runs could differ")
            continue
        bad = differences(here, env, refused)
        if bad:
            problems.append(f"{who} differs from this client: "
                            f"{', '.join(bad)}; refused, as its runs could differ")
        for k in (k for k in KEYS if why[k] is not None):
            if warn and env.get(k) != here.get(k):
                warn(f"{who}: {differences(here, env, [k])[0]}:"
                     f" not refused, as {why[k]}")
    if problems:
        raise WorkerRefused(problems)


def expected(here: dict, mode: str, fmus: bool) -> dict[str, str]:
    """What a worker must match (the refused keys of :func:`rules`), as a batch carries it
    to :func:`guard`."""
    return {k: here[k] for k, v in rules(mode, fmus).items() if v is None}


def guard(want: dict | None) -> None:
    """In a worker, before a batch runs: :class:`WorkerRefused` if this worker differs from
    what the client expects (a worker that joined after :func:`check`)."""
    if not want:
        return
    env = mine()
    bad = differences(want, env, list(want))
    if bad:
        try:
            from distributed import get_worker

            w = get_worker()
            who = _who(w.address, w.name)
        except (ImportError, ValueError):
            who = f"a worker (process {__import__('os').getpid()})"
        raise WorkerRefused(f"{who} differs from this client: {', '.join(bad)}; refused, as "
                            "its runs could differ")


def ask(client) -> dict[str, dict]:
    """Every worker's :func:`report`, by address. A worker that cannot even unpickle the
    question (the project is not installed there) answers with its error, named."""
    got = client.run(report, on_error="return")
    names = {a: w.get("name") for a, w in client.scheduler_info().get("workers", {}).items()}
    return {a: v if isinstance(v, dict) else
            {"error": str(v) or type(v).__name__, "worker name": names.get(a)}
            for a, v in got.items()}


def report(dask_worker=None) -> dict:
    """:func:`mine` and the worker's name, or the reason the environment cannot be made,
    as ``client.run`` returns it (Dask passes ``dask_worker``)."""
    name = getattr(dask_worker, "name", None)
    try:
        return {**mine(), "worker name": name}
    except Exception as exc:  # the client refuses a worker that cannot say
        return {"error": f"{type(exc).__name__}: {exc}", "worker name": name}


__all__ = ["environment", "ask", "check", "guard", "expected", "rules", "loads_fmus",
           "WorkerRefused", "KEYS"]
