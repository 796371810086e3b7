"""The paper's study, built on the core: identification (a scenario transform), accuracy
metrics, sweeps on Dask, the paper's numbers and findings, tables, figures, the linear
analysis of the tuning and its studies, the benchmark and the fingerprints."""

#: the most seeds per cell a sweep takes (a sweep file's ``seeds``, the CLI's --seeds, the
#: API's ``seeds``) and the most workers of a local cluster (--workers, ``workers``)
MAX_SEEDS, MAX_WORKERS = 1000, 256
