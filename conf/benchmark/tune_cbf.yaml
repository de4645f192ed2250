# The CBF-QP filter's gains chosen on the tuning set (issue 20), never on the CI set it is judged on:
# tune_peers's 40 scenarios (generator seed 20250101) with only the two CBF arms, swept with
#   python -m experiments.benchmark benchmark=tune_cbf cbf_qp.alpha=A cbf_qp.lookahead=L cbf_qp.margin=M
# (M = ((r + L) / r)^2 - 1 for r = 1 m, the rule of conf/config.yaml's cbf_qp section). The sweep and
# its result: docs/benchmark.md, "How the peers' gains were chosen".
defaults:
  - tune_peers
  - _self_
name: tune_cbf
arms:
  - {name: ellipse_cbf, construction: mvee, controller: cbf_qp, overrides: []}
  - {name: circle_cbf, construction: min_circle, controller: cbf_qp, overrides: []}
out_dir: results/tune_cbf
