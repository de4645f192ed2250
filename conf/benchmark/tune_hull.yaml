# The tuning set of the hull (issue 21): benchmark=hull's design on 40 scenarios of another
# generator seed, so that the robust_all_guard arm's settings are not chosen on the hull set it
# is judged on (as conf/benchmark/tune_peers.yaml for the peer methods).
#   python -m experiments.benchmark benchmark=tune_hull plant=marine sim.t_max=120
defaults:
  - hull
  - _self_
name: tune_hull
seed: 20250202
n_scenarios: 40
figures: false
write_set: false
out_dir: results/tune_hull
