"""The co-simulation core: scenarios, FMU instances, the stepping loop and the one pipeline.

It knows nothing of the Orthoglide or the paper (``tests/test_layout.py`` holds it to
that): component kinds and scenario transforms reach it from the libraries installed
(:mod:`master.cosim.kinds`).

- :mod:`.scenario`: the scenario schema and its checks, phase by phase
- :mod:`.kinds`: component kinds and scenario transforms, found by entry point
- :mod:`.fmu_info`, :mod:`.archive`: FMU inspection and archive checks
- :mod:`.instances`, :mod:`.isolation`: the Instance protocol and its implementations
- :mod:`.engine`: the schedule, the loop and its observers
- :mod:`.pipeline`: ``simulate``, which every command and the API call
- :mod:`.results`: the files a run writes; :mod:`.errors`: the error tree
"""
