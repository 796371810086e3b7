"""``python -m master``: see :mod:`master.cli`."""
from .cli import main

main()
