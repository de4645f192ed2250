# The full benchmark (issue 9): 10,000 scenarios x 4 arms, same design as ci.yaml on a larger field.
#   python -m experiments.benchmark benchmark=full                         # local pool
#   python -m experiments.benchmark benchmark=full benchmark.executor=slurm benchmark.slurm.partition=cpu
defaults:
  - ci
  - _self_
name: full
n_scenarios: 10000
generator:
  field: [20.0, 20.0]
chunk_size: 50
out_dir: results/benchmark_full
write_set: false
