# The tuning set of the peer methods (issue 20): benchmark=ci_peers's design on 40 scenarios of
# another generator seed, so that no gain is chosen on the CI set it is judged on.
#   python -m experiments.benchmark benchmark=tune_peers cbf_qp.alpha=2.0 ...
defaults:
  - ci_peers
  - _self_
name: tune_peers
seed: 20250101
n_scenarios: 40
figures: false
write_set: false
out_dir: results/tune_peers
