# Issue 21: a benchmark set on the 3-DOF hull (plant=marine), the paper's arm beside the robust variant.
#   python -m experiments.benchmark benchmark=hull plant=marine sim.t_max=120
# The models are built around the physical shapes grown by the hull's safety radius (1.137 m), as the tables
# build them (blfmpc.pipeline.bench_run.hull_models_of); collisions are the hull's footprint touching a shape.
# Sparser than benchmark=ci and its starts and targets kept 1.4 m from every shape (the hull's radius + 0.26 m),
# so the hull fits at both ends; 40 scenarios (a CI-sized measurement, not the 200 of benchmark=ci: a hull
# step costs about 4x a unicycle's).
defaults:
  - ci
  - _self_
name: hull
plant: marine           # issue 23: the set (margins, models grown by the hull's radius) is built for the hull
n_scenarios: 40
generator:
  levels: [0.03, 0.06]    # fractions of the 12 x 12 m field covered by obstacles (scenario i gets levels[i mod 2])
  safety_margin: 1.4      # m: start/target this far from the physical shapes (the hull's footprint radius 1.137 m + 0.26 m)
arms:
  - {name: ellipse_mpc, construction: mvee, controller: proposed, overrides: []}
  - {name: robust_all, construction: mvee, controller: proposed,
     overrides: [marine.robust.observer=true, marine.robust.deadzone_inverse=true, heading.clip_turn=true,
                 mpc.omega_max=0.28, field.goal_factor=2.0, field.goal_scale=1.0]}
  - {name: robust_all_escape, construction: mvee, controller: proposed,   # conf/exp/marine.yaml's arm of the same name
     overrides: [marine.robust.observer=true, marine.robust.deadzone_inverse=true, heading.clip_turn=true,
                 mpc.omega_max=0.28, field.goal_factor=2.0, field.goal_scale=2.0, field.escape=vortex,
                 escape.trap_radius=0.05, escape.max_episode=40.0]}
  - {name: robust_all_guard, construction: mvee, controller: proposed,    # conf/exp/marine.yaml's arm of the same name
     overrides: [marine.robust.observer=true, marine.robust.deadzone_inverse=true, heading.clip_turn=true,
                 mpc.omega_max=0.28, field.goal_factor=2.0, field.goal_scale=2.0, field.escape=vortex,
                 escape.trap_radius=0.05, escape.max_episode=40.0, marine.robust.reverse_hold=true,
                 speed.turn_limit=0.2, escape.progress_window=10.0, escape.release=2.0]}
  - {name: robust_all_plan, construction: mvee, controller: proposed,     # conf/exp/marine.yaml's arm of the same name
     overrides: [marine.robust.observer=true, marine.robust.deadzone_inverse=true, heading.clip_turn=true,
                 mpc.omega_max=0.28, field.goal_factor=2.0, field.goal_scale=4.0, field.escape=roadmap,
                 escape.trap_radius=0.05, escape.max_episode=40.0, marine.robust.reverse_hold=true,
                 speed.turn_limit=0.2, escape.progress_window=10.0, escape.release=2.0,
                 escape.plan_margin=0.6, escape.plan_lookahead=3.0]}
out_dir: results/benchmark_hull
