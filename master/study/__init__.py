"""The paper's study, built on the core: identification (a scenario transform), accuracy
metrics, sweeps on Dask, the paper's numbers and findings, tables, figures, the linear
analysis of the tuning and its studies, the benchmark and the fingerprints."""
