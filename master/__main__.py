"""``python -m master``: see :mod:`master.cli` (and :func:`master.cli.end_process` for
how the process ends)."""
from .cli import end_process, main

try:
    main()
except SystemExit as exc:
    end_process(exc)
