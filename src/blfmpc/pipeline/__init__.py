"""The composition root: the Hydra config built into parameters and runs (`.config`),
transactional outputs and locks (`.io`), the signal guard (`.guard`), the
benchmark's per-scenario runs (`.bench_run`) and the benchmark itself (`.benchmark`:
spec, plan, chunk store, executors, aggregation, gallery), where relative outputs go
(`.paths`) and the optional packages (`.extras`). Importing this package is cheap: the
signal guard is installed before the heavy imports."""
