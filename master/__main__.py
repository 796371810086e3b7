"""``python -m master``: see :mod:`master.cli` (and :func:`master.cli.end_process` for
how the process ends)."""
from .cli import end_process, main, output_failed

try:
    main()
except SystemExit as exc:
    end_process(exc)
except OSError as exc:          # the output could not be written (a full disk, a device)
    end_process(output_failed(exc))
