"""What the command line prints, and where.

- Results and tables go to standard output (:data:`out`): what a user pipes or redirects.
- Information (FMUs being built, kernels being loaded, what a run fell back to), progress
  bars and errors go to standard error (:data:`err`), so that ``python -m master run
  square > table.txt`` keeps only the table.
- ``--quiet`` silences information and progress (results and errors remain);
  ``--verbose`` adds details (where the scenario came from, the tick loop a run took, its
  setup time).
- Neither stream is wrapped when it is not a terminal (a pipe, a file): lines keep their
  length, and a wide console is assumed unless ``COLUMNS`` says otherwise. Progress bars
  are drawn on a terminal only, with the time elapsed and an estimate of the time left.

What is printed holds names from files (a scenario's, an FMU's model name): printed as
they are, never read as console markup (styles are given as ``Text`` styles).
"""
from __future__ import annotations

import contextlib
import os
import sys

from rich.console import Console

QUIET, NORMAL, VERBOSE = 0, 1, 2


def _console(stderr: bool) -> Console:
    stream = sys.stderr if stderr else sys.stdout
    piped = not stream.isatty()
    return Console(stderr=stderr, highlight=False, markup=False, soft_wrap=piped,
                   width=10_000 if piped and "COLUMNS" not in os.environ else None)


#: results and tables
out = _console(stderr=False)
#: information, progress, errors
err = _console(stderr=True)
_level = [NORMAL]


def set_level(level: int) -> None:
    """QUIET, NORMAL or VERBOSE (``--quiet``, neither, ``--verbose``)."""
    _level[0] = level


def info(text: str) -> None:
    """A line of information on standard error (not with --quiet)."""
    if _level[0] >= NORMAL:
        err.print(text, markup=False, soft_wrap=True)


def detail(text: str) -> None:
    """A line of detail on standard error (with --verbose only)."""
    if _level[0] >= VERBOSE:
        err.print(text, markup=False, soft_wrap=True)


def progress(transient: bool = True):
    """A rich Progress on standard error: what is done, a bar, done/total, the time
    elapsed and the time left; drawn only on a terminal and not with --quiet (a disabled
    Progress, whose tasks count and draw nothing, otherwise)."""
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TextColumn("left"), TimeRemainingColumn(),
                    console=err, transient=transient,
                    disable=_level[0] < NORMAL or not err.is_terminal)


@contextlib.contextmanager
def ticking(description: str, total: int, every: int = 100, after_s: float = 1.0):
    """A progress bar over ``total`` steps that appears once the work has taken
    ``after_s`` (a quick run draws nothing), and the callback that moves it
    (``callback(done)``; cheap: the clock is read every ``every`` steps)."""
    import time

    bar = progress()
    task = bar.add_task(description, total=total)
    t0 = time.perf_counter()
    shown = [False]
    last = [0]

    def moved(done: int) -> None:
        if done - last[0] < every:
            return
        last[0] = done
        if not shown[0]:
            if time.perf_counter() - t0 < after_s:
                return
            bar.start()
            shown[0] = True
        bar.update(task, completed=done)

    try:
        yield moved
    finally:
        if shown[0]:
            bar.stop()


__all__ = ["out", "err", "info", "detail", "progress", "ticking", "set_level",
           "QUIET", "NORMAL", "VERBOSE"]
