# The goal factor's exponent n (field.goal_factor, after Ge & Cui 2000) chosen on the tuning set
# (issue 20), never on the CI set it is judged on: tune_peers's 40 scenarios (generator seed 20250101)
# with the paper's arm beside the goal-factor arm for n = 2, 3, 4:
#   python -m experiments.benchmark benchmark=tune_goal
# Its result: docs/benchmark.md, "How the peers' gains were chosen".
defaults:
  - tune_peers
  - _self_
name: tune_goal
arms:
  - {name: ellipse_mpc, construction: mvee, controller: proposed, overrides: []}
  - {name: ellipse_mpc_goal2, construction: mvee, controller: proposed, overrides: [field.goal_factor=2]}
  - {name: ellipse_mpc_goal3, construction: mvee, controller: proposed, overrides: [field.goal_factor=3]}
  - {name: ellipse_mpc_goal4, construction: mvee, controller: proposed, overrides: [field.goal_factor=4]}
out_dir: results/tune_goal
