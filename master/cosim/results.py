"""The files a run leaves behind (``results.csv``, ``summary.json``) and its summary; where
results go by default (:func:`default_folder`); JSON as strict parsers read it
(:func:`strict_json`)."""
from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import re
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from .engine import RunResult
from .errors import InputError, Interrupted, MasterError, RunError

#: the longest folder name :func:`default_folder` makes from a name
NAME_MAX = 96


def safe_name(name: str, empty: str = "run") -> str:
    """``name`` as one file name: every character outside ``[A-Za-z0-9._-]`` replaced by
    ``_``, leading dots and underscores dropped, ``empty`` if nothing is left, at most
    :data:`NAME_MAX` characters (a longer name keeps its start and a hash of the whole,
    so that two long names stay apart). A name never makes a path."""
    safe = re.sub(r"[^A-Za-z0-9._-]", "_", str(name)).lstrip("._") or empty
    if len(safe) > NAME_MAX:
        digest = hashlib.sha256(str(name).encode("utf-8", "surrogatepass")).hexdigest()[:12]
        safe = f"{safe[:NAME_MAX - 13]}-{digest}"
    return safe


def default_folder(name: str) -> Path:
    """Where a command writes without ``--out``: ``results/<name>``, the name made one
    safe file name (:func:`safe_name`)."""
    return Path("results") / safe_name(name)


def _finite(obj):
    """``obj`` with every float that is not finite (NaN, infinities) replaced by None and
    numpy's scalars made Python's."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def strict_json(obj, indent: int | None = None, **kwargs) -> str:
    """``obj`` as strict JSON (what every parser reads): a value that is not finite is
    ``null``; ``kwargs`` go to :func:`json.dumps` (which is told ``allow_nan=False``)."""
    return json.dumps(_finite(obj), indent=indent, allow_nan=False, **kwargs)


def os_reason(exc: OSError, name: str | None = None) -> str:
    """What an OSError says, for a summary and a message: ``<file>: <the system's reason>``
    (``name`` for the file where the error does not name it)."""
    where = name or exc.filename
    why = exc.strerror or str(exc) or type(exc).__name__
    return f"{where}: {why}" if where else why


class RunStopped(RunError):
    """The operating system stopped the run: a file could not be written or read (a full
    disk, a file-size limit, a cache that cannot be written). Exit status 1."""

    def __init__(self, reason: str, time: float = 0.0):
        MasterError.__init__(self, reason)
        self.component, self.message, self.time = "the master", reason, time


def summary(res: RunResult, measure=None) -> dict:
    """A run's summary; ``measure(res)`` gives the figures that follow its status (the
    study's accuracy: :func:`master.study.metrics.accuracy`)."""
    sc = res.scenario
    stats = measure(res) if measure else {}
    sim_time = float(sc.time(res.steps) - sc.time(0))     # simulated, from the start time
    ctrl = sc.component(sc.controller).label if sc.controller else None
    out = {
        "scenario": sc.name,
        "controller": ctrl,
        "completed": res.completed,
        "status": ("terminated" if res.completed and res.ended else
                   "completed" if res.completed else
                   "interrupted" if res.interrupted else "failed"),
        **stats,
        "metrics_window_s": list(sc.window) if sc.reference else None,
        "sim_time_s": sim_time,
        "wall_time_s": res.wall_time_s,
        "real_time_factor": sim_time / res.wall_time_s if res.wall_time_s > 0 else None,
        "steps": res.steps,
        "mode": res.mode,
        "algorithm": sc.algorithm,
        "setup_time_s": res.setup_time_s,
        "scenario_file": str(sc.path),
        "final_values": ({c: v if c in res.strings else float(v)
                          for c, v in zip(res.columns, res.data[-1, 1:])}
                         if len(res.data) else {}),
    }
    if not res.completed:
        out["reason"] = res.reason
    elif res.ended:         # an FMU ended the run: who, when, and where the rows end
        out["reason"] = res.ended.sentence(sim_time)
        out["ended_by"] = res.ended.component
        out["ended_at_s"] = sim_time
    return out


def _cells(row) -> str:
    try:
        return ",".join(repr(float(v)) if math.isfinite(v) else "" for v in row) + "\n"
    except TypeError:           # a String among them
        return _text_cells(row)


def _text_cells(row) -> str:
    """A row with Strings, each quoted where the csv module quotes it (a comma, a quote,
    a line break inside), so that ``csv.reader`` reads the same text back."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        [v if isinstance(v, str) else repr(float(v)) if math.isfinite(v) else "" for v in row])
    return buf.getvalue()


def write_json(path: Path, obj: dict) -> None:
    """Write strict JSON (:func:`strict_json`) so that a reader sees the old file or the
    new one, never a part."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(strict_json(obj, indent=2) + "\n")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _write_all(fd: int, data: bytes) -> None:
    while data:
        data = data[os.write(fd, data):]


class LineFile:
    """A file (created empty) written by whole lines: each ``write`` one batch of lines;
    a write that fails (a full disk, a file-size limit) cuts the file back to its last
    whole line and raises the OSError."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self.size = 0                       # bytes on disk, all of them whole lines

    def write(self, text: str) -> None:
        data = text.encode()
        try:
            _write_all(self._fd, data)
        except OSError:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self.size)
                os.lseek(self._fd, self.size, os.SEEK_SET)
            raise
        self.size += len(data)

    def close(self) -> None:
        os.close(self._fd)


class RunFiles:
    """``results.csv`` and ``summary.json`` of one run, consistent on disk whatever ends it.

    Made before anything is loaded: the folder is created and checked for writing, the files
    a previous run left there are removed, the space of the final summary is kept on disk
    (a spare file, renamed over ``summary.json`` at the end), and ``summary.json`` says
    ``"status": "running", "completed": false``. Rows are appended to ``results.csv`` as
    the run goes (``rows``: whole rows, one ``os.write`` per batch); ``finish`` writes the
    rest and replaces the summary atomically with the run's, whose ``status`` is
    ``completed``, ``terminated`` (an FMU ended the run by asking to: completed too),
    ``failed`` or ``interrupted``.

    A write that fails (a full disk, a file-size limit) cuts ``results.csv`` back to its
    last whole row, stops the run (:class:`RunStopped` from ``rows``) and leaves a summary
    that says ``failed`` with the reason (``results.csv: No space left on device``) and
    counts the rows on disk. Used as a context manager, any exception that leaves the block
    before ``finish`` leaves a failed summary with its reason, and an OSError becomes
    :class:`RunStopped`. A run killed outright leaves the rows written so far and a summary
    that says it was still running. The caller holds the folder
    (:func:`master.cosim.outlock.hold`).
    """

    #: a run's files in its folder (the run figure in each of its formats)
    FILES = ("results.csv", "summary.json", "fmu_output.log", "path_error.png",
             "path_error.pdf", "path_error.svg")
    #: the file that keeps the final summary's space (written over, then renamed)
    SPARE = ".summary.json.spare"

    def __init__(self, out_dir: Path, sc, where: str = "--out", measure=None):
        self.dir = Path(out_dir)
        self.sc = sc
        self.measure = measure              # see summary()
        self.written = 0                    # data rows on disk (row k is tick k)
        self.failure: str | None = None     # why a write failed: nothing more is written
        self._summary: dict | None = None   # the final summary, once written
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile(dir=self.dir, prefix=".write-check-"):
                pass
            for name in (*self.FILES, self.SPARE):
                (self.dir / name).unlink(missing_ok=True)
            self._reserve()
            write_json(self.dir / "summary.json",
                       {"scenario": sc.name, "completed": False, "status": "running",
                        "scenario_file": str(sc.path)})
            self._csv = LineFile(self.dir / "results.csv")
            # a 2-D array's element (plant.A[1,2]) holds a comma: quoted as CSV quotes it
            self._csv.write(",".join(["time", *[_csv_name(f"{a}.{b}") for a, b in sc.record]])
                            + "\n")
        except OSError as exc:
            for name in (*self.FILES, self.SPARE):      # no summary that says "running"
                with contextlib.suppress(OSError):
                    (self.dir / name).unlink(missing_ok=True)
            raise InputError(f"{where} {self.dir}: cannot write the results there "
                             f"({exc.strerror or exc})") from None

    def _reserve(self) -> None:
        """Keep on disk the space the final summary takes (64 kB, and 256 bytes for each
        recorded column's final value), so that it can be written on a full disk."""
        fd = os.open(self.dir / self.SPARE, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            _write_all(fd, b" " * (65536 + 256 * len(self.sc.record)))
        finally:
            os.close(fd)

    def _append(self, text: str, rows: int) -> None:
        """Append whole rows (``rows``: the data rows on disk after them); a write that
        fails cuts the file back to its last whole row and raises :class:`RunStopped`."""
        try:
            self._csv.write(text)
        except OSError as exc:
            self.failure = os_reason(exc, "results.csv")
            raise RunStopped(self.failure, float(self.sc.time(max(self.written - 1, 0)))) \
                from None
        self.written = rows

    def rows(self, first: int, values: list) -> None:
        """Append the rows of ticks first, first + 1, ...: each a tuple of recorded values."""
        if first != self.written or self.failure:
            return                           # out of sequence: finish() writes from data
        time = self.sc.time
        self._append("".join(_cells((time(k), *row)) for k, row in enumerate(values, first)),
                     first + len(values))

    def finish(self, res: RunResult | None, reason: str | None = None,
               status: str = "failed") -> dict:
        """Write what is not on disk yet and the final summary; returns the summary.
        ``res`` None: the run ended without a result (it failed to load, or an error or a
        signal stopped it: ``reason``, ``status`` failed or interrupted). A write that fails makes the summary say ``failed`` with
        its reason, of the rows on disk; :class:`RunStopped` is raised only when the
        summary itself cannot be written."""
        if self._summary is not None:
            return self._summary
        if res is not None and not self.failure:
            with contextlib.suppress(RunStopped):           # self.failure says why
                self._append("".join(_cells(row) for row in res.data[self.written:]),
                             len(res.data))
        self._csv.close()
        if res is not None and res.fmu_output and not self.failure:
            log = self.dir / "fmu_output.log"
            try:
                log.write_text(res.fmu_output)
            except OSError as exc:
                self.failure = os_reason(exc, log.name)
                log.unlink(missing_ok=True)
        if res is None:
            s = {"scenario": self.sc.name, "completed": False, "status": status,
                 "steps": max(self.written - 1, 0), "reason": reason,
                 "scenario_file": str(self.sc.path)}
        else:
            s = summary(self._as_written(res) if self.failure else res, self.measure)
        self._write_summary(s)
        self._summary = s
        return s

    def _as_written(self, res: RunResult) -> RunResult:
        """The run as its files hold it, after a write failed: the rows on disk, not
        completed, the write's failure as (or after) its reason."""
        why = self.failure if res.reason in (None, self.failure) else \
            f"{res.reason}; then {self.failure}"
        return replace(res, data=res.data[:self.written], steps=max(self.written - 1, 0),
                       completed=False, reason=why)

    def _write_summary(self, s: dict) -> None:
        """The final summary over the spare's space, renamed over ``summary.json``."""
        data = (strict_json(s, indent=2) + "\n").encode()
        spare = self.dir / self.SPARE
        try:
            fd = os.open(spare, os.O_WRONLY | os.O_CREAT, 0o644)
            try:
                _write_all(fd, data)
                os.ftruncate(fd, len(data))
            finally:
                os.close(fd)
            os.replace(spare, self.dir / "summary.json")
        except OSError as exc:
            raise RunStopped(os_reason(exc, "summary.json")) from None

    def __enter__(self) -> "RunFiles":
        return self

    def __exit__(self, kind, exc, tb) -> bool:
        """An exception before ``finish``: the summary says ``failed`` with its reason
        (an OSError's file and the system's words), or ``interrupted`` where a signal
        ended it (:class:`Interrupted`, raised while the FMUs load); an OSError is raised again as
        :class:`RunStopped` (exit 1, one line)."""
        if exc is None or self._summary is not None:
            return False
        if isinstance(exc, OSError):
            reason = os_reason(exc)
        elif isinstance(exc, MasterError):
            reason = str(exc)
        else:
            reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
        self.finish(None, reason, "interrupted" if isinstance(exc, Interrupted) else "failed")
        if isinstance(exc, OSError):
            raise RunStopped(reason) from None
        return False


def write(res: RunResult, out_dir: Path, measure=None) -> dict:
    """Write ``results.csv`` and ``summary.json`` of a finished run into out_dir."""
    return RunFiles(out_dir, res.scenario, measure=measure).finish(res)


def _csv_name(name: str) -> str:
    """A column's name as a CSV header field: quoted where it holds a comma or a quote."""
    return '"' + name.replace('"', '""') + '"' if any(c in name for c in ',"') else name


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Read a results.csv back: (column names without 'time', array with time first).
    Read with the csv module, which splits a quoted String (a comma inside) as it was
    written; a String cell, as an empty one, is NaN in the array (the numbers' reader)."""
    def number(cell: str) -> float:
        try:
            return float(cell) if cell else math.nan
        except ValueError:
            return math.nan

    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        body = [[number(c) for c in row] for row in reader if row]
    if not body:                  # the header only (a run that failed in initialisation)
        return header[1:], np.empty((0, len(header)))
    return header[1:], np.array(body, dtype=float)
