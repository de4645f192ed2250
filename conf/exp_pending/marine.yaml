# @package _global_
# SKETCH (issue 12), not loadable yet: kept out of conf/exp/ so the current loader does not see it.
# `+exp=marine`: the Table 4, 5 and 6 scenarios on the 3-DOF Otter plant (blfmpc.marine, the
# `marine:` section of conf/config.yaml), both methods, under a grid of currents and dead zones.
# Needs from the core (branch i8) at merge:
#   - config group `plant` (unicycle | marine) selecting blfmpc.plants.PLANTS[name]; for marine,
#     blfmpc.marine.build_marine(cfg["marine"]) -> (MarinePlant, MarineInnerLoop);
#   - simulate(world, plant, controller, settings, inner_loop) with collisions judged against the
#     world's physical shapes + plant.footprint_radius, and the safety sets inflated by a
#     configurable vehicle radius (issue 12, item 5);
#   - an `experiment.grid` block (below) expanded by build() into runs: cases x methods x grid
#     points, run ids like case1__proposed__Vc0.2_beta1.571_dz10; the grid values override the
#     `marine` section per run (marine.current.speed, marine.current.direction, marine.deadzone.*);
#   - metrics: today's keys + cross_track_drift_m (max distance from the straight start-target
#     line / from the still-water path), thrust_usage (integral of |T_port| + |T_stbd| dt, N s),
#     clearance_world_m; figures: trajectories under current, success rate vs current speed.
experiment:
  name: marine
  title: "Issue 12: Tables 4-6 on a 3-DOF USV with current, thrust limits and dead zones"
  methods: [proposed, baseline]
  figures: []            # to add: marine_traj (trajectories under current), marine_success (success vs V_c)
  plant: marine          # new key (core): which PLANTS entry integrates the runs
  grid:                  # new key (core): every combination is one run per case and method (V_c = 0 once, not per direction:
                         # 3 cases x 2 methods x (1 + 3 x 4) currents x 3 dead zones = 234 runs, ~4 s each at ~3,000 steps/s)
    current_speed: [0.0, 0.1, 0.2, 0.3]                        # V_c (m/s), issue 12
    current_direction: [0.0, 1.5707963267948966, 3.141592653589793, 4.71238898038469]  # beta_c (rad): the water flows towards +x, +y, -x, -y
    deadzone_width: [0.0, 0.1, 0.2]                            # fraction of the command range: b_right = w n_max, b_left = w n_min (slopes 1)
  cases:                 # copied from conf/exp/table4.yaml, table5.yaml, table6.yaml (keep in sync, or let build() import them by name)
    - name: table4
      start: [0.0, 0.0]
      target: [5.0, 6.0]
      obstacles:
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, R_o: 1.0}
    - name: table5
      start: [0.0, 0.0]
      target: [9.0, 10.0]
      obstacles:
        - {center: [8.0, 2.0], a: 2.0, b: 3.0, K_o: 100.0, sigma: 0.25, R_o: 1.0}
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, K_o: 80.0, sigma: 0.25, R_o: 1.0}
        - {center: [6.0, 7.0], a: 1.0, b: 2.0, K_o: 80.0, sigma: 0.36, R_o: 1.0}
        - {center: [10.0, 6.0], a: 3.0, b: 2.0, K_o: 50.0, sigma: 0.49, R_o: 1.0}
    - name: table6
      start: [0.0, 0.0]
      target: [8.0, 8.0]
      obstacles:
        - {center: [4.0, 4.0], a: 2.0, b: 1.0, R_o: 1.0}
sim:
  t_max: 120.0           # s: the hull needs longer than the unicycle (Table 4 took ~60 s in the preview)
  integrator: euler      # dt = 0.01 s as in Table 1; rk4 gives the same statuses in the preview (experiments/bench_marine.py)
