# Peer methods beside the paper's (issue 20) on the CI set: the same 200 seeded scenarios as
# benchmark=ci (its generator, seed and defaults), the 2 x 2 factorial of ci.yaml plus each peer
# guidance law with both obstacle models (the factorial stays model x method) and the paper's
# field with its rest point moved back onto P_T (field.goal_factor, after Ge & Cui 2000):
#   python -m experiments.benchmark benchmark=ci_peers
# The peers' gains are their sections in conf/config.yaml (modulation:, cbf_qp:) with the arms'
# overrides of their own section; tuning only on conf/benchmark/tune_peers.yaml (40 scenarios of
# another generator seed), never on this set. modulation.rho: 1 (the papers' default), 2, 4 on the
# tuning set reached P_T in 42.5 / 55.0 / 70.0 % (ellipse) and 42.5 / 55.0 / 55.0 % (circle) of the
# runs, every other run a collision: 4 it is. cbf_qp (conf/benchmark/tune_cbf.yaml): alpha x lookahead swept on the
# tuning set with margin = ((1 + l) / 1)^2 - 1 (the section's rule), reached P_T in (ellipse + circle, of 80 runs)
# alpha 0.5 / 1 / 2 / 4 at l = 0.2 m: 24 / 22 / 21 / 19; l = 0.1 / 0.2 / 0.4 m at alpha 1: 25 / 22 / 14;
# alpha 0.5, l = 0.1 m: 34; alpha 0.25, l = 0.1 m: 41 (6 timeouts, 0 collisions, the rest deadlocks): those it is,
# the best of the 8 tried; the sweep stopped there for time, at the edge of its grid (docs/benchmark.md).
# field.goal_factor (conf/benchmark/tune_goal.yaml): n = 2 / 3 / 4 reached 10 / 10 / 8 of 40 (the paper's field
# 17): n = 2 stays.
defaults:
  - ci
  - _self_
name: ci_peers
arms:
  - {name: ellipse_mpc, construction: mvee, controller: proposed, overrides: []}
  - {name: circle_mpc, construction: min_circle, controller: proposed, overrides: []}
  - {name: ellipse_tanh, construction: mvee, controller: baseline, overrides: []}
  - {name: circle_tanh, construction: min_circle, controller: baseline, overrides: []}
  - {name: ellipse_modulation, construction: mvee, controller: modulation, overrides: [modulation.rho=4.0]}   # Khansari-Zadeh & Billard 2012; Huber et al. 2019
  - {name: circle_modulation, construction: min_circle, controller: modulation, overrides: [modulation.rho=4.0]}
  - {name: ellipse_cbf, construction: mvee, controller: cbf_qp, overrides: [cbf_qp.alpha=0.25, cbf_qp.lookahead=0.1, cbf_qp.margin=0.21]}   # Ames et al. 2017
  - {name: circle_cbf, construction: min_circle, controller: cbf_qp, overrides: [cbf_qp.alpha=0.25, cbf_qp.lookahead=0.1, cbf_qp.margin=0.21]}
  - {name: ellipse_mpc_goal, construction: mvee, controller: proposed, overrides: [field.goal_factor=2]}   # Ge & Cui 2000, n = 2
out_dir: results/benchmark_peers
