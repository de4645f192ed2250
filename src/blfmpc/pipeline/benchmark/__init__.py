"""The Monte Carlo benchmark (issue 9): every arm on every scenario of a seeded (or given) set,
in chunks, then one aggregate step. ``python -m experiments.benchmark`` (or
``python -m experiments.run +exp=benchmark``) is its command line.

Modules, each importing only those listed after it (pyproject.toml's import-linter contracts):

============  ===============================================================================
``runner``    `.runner.run`: plan, run the pending chunks, aggregate, write, print
``gallery``   the worst cases per arm re-simulated, drawn and animated
``executors`` one chunk run and written; the joblib pool (local) and submitit (slurm)
``aggregate`` the aggregates document, its Markdown summary, the rows per arm
``store``     the chunk files: Parquet with the config hash, sidecars, timings, read back
``plan``      the set, the chunks, the config hash, the chunk jobs
``spec``      composition (Table 1 + conf/benchmark/<name>.yaml) and the validated section
============  ===============================================================================

Results depend only on the config: a scenario's random stream depends on its index alone, rows
are sorted before aggregation and the bootstrap is seeded, so any number of workers or chunks
gives the same aggregates. Importing this package is cheap (nothing below is imported here).
"""
