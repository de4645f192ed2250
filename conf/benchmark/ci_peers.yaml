# Peer methods beside the paper's (issue 20) on the CI set: the same 200 seeded scenarios as
# benchmark=ci (its generator, seed and defaults), the 2 x 2 factorial of ci.yaml plus each peer
# guidance law with both obstacle models (the factorial stays model x method) and the paper's
# field with its rest point moved back onto P_T (field.goal_factor, after Ge & Cui 2000):
#   python -m experiments.benchmark benchmark=ci_peers
# The peers' gains are their sections in conf/config.yaml (modulation:, cbf_qp:) with the arms'
# overrides of their own section; tuning only on conf/benchmark/tune_peers.yaml (40 scenarios of
# another generator seed), never on this set. modulation.rho: 1 (the papers' default), 2, 4 on the
# tuning set reached P_T in 42.5 / 55.0 / 70.0 % (ellipse) and 42.5 / 55.0 / 55.0 % (circle) of the
# runs, every other run a collision: 4 it is. cbf_qp: its section's values, not tuned (no time).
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
  - {name: ellipse_cbf, construction: mvee, controller: cbf_qp, overrides: []}                # Ames et al. 2017
  - {name: circle_cbf, construction: min_circle, controller: cbf_qp, overrides: []}
  - {name: ellipse_mpc_goal, construction: mvee, controller: proposed, overrides: [field.goal_factor=2]}   # Ge & Cui 2000, n = 2
out_dir: results/benchmark_peers
