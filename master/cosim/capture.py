"""What FMUs print on the process's standard output, kept out of the master's own.

An FMU is a shared library in our process: a C ``printf`` or a Python ``print`` in a slave
writes to file descriptor 1, between the lines of our summary. :class:`FmuStdout`
redirects that descriptor to a temporary file while the FMUs are loaded and run, and
gives back what they wrote (the run's ``fmu_output.log``).
"""
from __future__ import annotations

import ctypes
import os
import sys
import tempfile


def _flush_all() -> None:
    try:
        sys.stdout.flush()
    except (AttributeError, ValueError):
        pass
    try:
        ctypes.CDLL(None).fflush(None)        # C stdio buffers (printf)
    except (OSError, AttributeError):
        pass


class FmuStdout:
    """``with FmuStdout() as cap: ...`` then ``cap.text``: what was written to fd 1."""

    def __init__(self) -> None:
        self.text = ""

    def __enter__(self) -> "FmuStdout":
        _flush_all()
        self._file = tempfile.TemporaryFile()
        try:
            self._saved = os.dup(1)
        except OSError:                          # no standard output at all: nothing to keep
            self._saved = None
            return self
        os.dup2(self._file.fileno(), 1)
        return self

    def __exit__(self, *exc) -> None:
        _flush_all()
        if self._saved is not None:
            os.dup2(self._saved, 1)
            os.close(self._saved)
        self._file.seek(0)
        self.text = self._file.read().decode("utf-8", "replace")
        self._file.close()
