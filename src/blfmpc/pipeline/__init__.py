"""The composition root: the Hydra config built into parameters and runs (`.config`),
transactional outputs and locks (`.io`), the signal guard (`.guard`), the
benchmark's per-scenario runs (`.bench_run`) and the benchmark itself (`.benchmark`:
spec, plan, chunk store, executors, aggregation, gallery), where relative outputs go
(`.paths`) and the optional packages (`.extras`). The command line is here too: the single
entry point (`.entry`, ``python -m blfmpc``), argument handling and one-line errors (`.cli`),
the paper tables' runner (`.tables`), the interpretation variants (`.interpretations`), the
Table 5 search (`.table5_search`), the rows of ``dvc metrics show`` (`.summary`) and
``dvc plots`` (`.plot_data`), and the replication report (`.report`, `.claim_rows`,
`.report_search`). Importing this package is cheap: the signal guard is installed before the
heavy imports."""
