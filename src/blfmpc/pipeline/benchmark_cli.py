"""The Monte Carlo benchmark (issue 9): every arm on every scenario of a seeded (or given) set,
in chunks, then one aggregate step.

    python -m experiments.benchmark                                  # CI set: 200 scenarios x 4 arms
    python -m experiments.benchmark benchmark=full                   # 10,000 scenarios
    python -m experiments.benchmark benchmark.scenarios=set.json     # a set made elsewhere
    python -m experiments.benchmark benchmark.executor=slurm benchmark.slurm.partition=cpu
    python -m experiments.benchmark benchmark.workers=1 sim.t_max=30 # any Table 1 key too
    python -m experiments.benchmark "benchmark.arms=[{name:e,construction:mvee,controller:proposed},
        {name:e_vortex,construction:mvee,controller:proposed,overrides:['field.escape=vortex']}]"

An arm is {name, construction (blfmpc.geometry.obstacles.CONSTRUCTIONS), controller
(blfmpc.guidance.controllers.CONTROLLERS), overrides (Hydra-style key=value changes of conf/config.yaml
for this arm)}; one run is ``blfmpc.pipeline.bench_run.run_one``. The benchmark itself is the
library's `blfmpc.pipeline.benchmark` (spec, plan, store, executors, aggregate, gallery,
runner); this module is its command line: ``python -m experiments.benchmark``, ``python -m experiments.run
+exp=benchmark`` and, from an installed wheel, ``blfmpc +exp=benchmark``.

Each chunk of ``benchmark.chunk_size`` scenarios is one job writing
``<out_dir>/chunks/chunk-<index>-<config hash>.parquet``; a rerun skips the chunks whose file
exists and carries the same config hash (resume after a crash or a pre-empted job). The
aggregate step reads the chunk files of the current hash and writes ``aggregates.json``,
``summary.md`` and figures (rates vs density, paired differences, a gallery of worst cases per
arm with an animated GIF each). Chunks run on a joblib process pool (``executor=local``) or as a
SLURM job array through submitit (``executor=slurm``, the extra ``blfmpc[cluster]``). Results depend only on the config: a
scenario's random stream depends on its index alone, rows are sorted before aggregation and the
bootstrap is seeded, so any number of workers or chunks gives the same aggregates.

Exit codes: 0 done, 2 configuration error (one line on stderr, nothing written), 1 an output
error, a second run on the same ``out_dir`` (``<out_dir>/.lock``) or a dead worker (one line),
130 interrupted (finished chunks are kept; rerun to resume). The aggregate outputs are committed
all at once with ``<out_dir>/manifest.json`` (docs/reliability.md).
"""

from __future__ import annotations

import sys

from blfmpc.pipeline.cli import EXIT_CONFIG, EXIT_INTERRUPTED

USAGE = "usage: python -m experiments.benchmark [benchmark=ci] key=value ..."


STALE = ("gallery/*", "summary/*.json")
"""Aggregate outputs that a commit removes when this run did not write them (a gallery case or
an arm of an earlier config); the previous manifest's files too."""


def main(argv=None) -> int:
    """Parse ``argv`` (Hydra-style overrides; ``-h``/``--help`` prints this module's text), run
    `blfmpc.pipeline.benchmark.runner.run` on the composed config, map errors to exit
    codes (2 with one line on stderr, 1 for output and worker failures, 130 interrupted).

    The whole run holds ``<out_dir>/.lock`` (a second run on the same folder fails at once), and
    its aggregate outputs (aggregates.json, summary, figures, gallery, scenarios.json) are staged
    and committed together with ``<out_dir>/manifest.json`` (`blfmpc.pipeline.io.staged_outputs`):
    an error, a signal or a full disk leaves the previous outputs untouched; chunk files are
    kept as they finish (resume)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a in ("-h", "--help") for a in argv):
        print(f"{USAGE}\n\n{__doc__.strip()}")
        return 0
    bad = [a for a in argv if a.startswith("-")]
    if bad:
        print(f"error: unknown option {bad[0]!r} ({USAGE})", file=sys.stderr)
        return EXIT_CONFIG
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.runner import bench_lock, run
    from blfmpc.pipeline.benchmark.spec import compose_benchmark
    from blfmpc.pipeline.io import staged_outputs
    from blfmpc.pipeline.cli import report

    try:
        cfg = compose_benchmark(argv)
        plan = make_plan(cfg)   # every check before anything is created
        with bench_lock(plan.out_dir), staged_outputs(plan.out_dir, {"benchmark": plan.spec.name,
                                                                     "results_id": plan.results_id,
                                                                     "config_hash": plan.config_hash}, STALE):
            run(cfg)
        return 0
    except KeyboardInterrupt:  # blfmpc.pipeline.guard.Interrupted is one
        print("interrupted: finished chunks are kept, the previous aggregates are untouched; rerun the same "
              "command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:
        if type(exc).__name__ in ("TerminatedWorkerError", "BrokenProcessPool"):
            print("error: a benchmark worker process died (killed, or out of memory); finished chunks are "
                  "kept, rerun the same command to resume", file=sys.stderr)
            return 1
        return report(exc)

