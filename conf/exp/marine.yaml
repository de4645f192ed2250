# @package _global_
# Issue 12: the Table 4, 5 and 6 scenarios on the 3-DOF Otter USV (blfmpc.plants.marine; its values are
# the `marine:` section of conf/config.yaml), both methods, under a grid of currents and dead
# zones. Run it with `python -m experiments.marine` (experiments/run.py refuses a grid
# experiment); outputs in results/marine/ (metrics.json, summary/, fig_marine_*.png/pdf).
defaults:
  - override /plant: marine
experiment:
  name: marine
  title: "Issue 12: Tables 4-6 on a 3-DOF USV with current, thrust limits and dead zones"
  methods: [proposed, baseline]
  figures: []            # drawn by experiments/marine.py into results/marine/
  cases: []              # the cases of grid.tables (conf/exp/<table>.yaml), not repeated here
  grid:                  # every combination is one run per case and method; V_c = 0 once (no direction):
                         # 3 tables x (2 methods + 8 arms) x (1 + 3 x 4) currents x 3 dead zones = 1170 runs
    tables: [table4, table5, table6]
    current_speed: [0.0, 0.1, 0.2, 0.3]      # V_c (m/s), issue 12
    current_direction_deg: [0.0, 90.0, 180.0, 270.0]   # beta_c relative to the start->target bearing (deg):
                         # 0 following, 90 beam towards the left of the course, 180 head, 270 beam towards the right
    deadzone_width: [0.0, 0.1, 0.2]          # fraction of the shaft-speed command range [n_min, n_max] (issue 12):
                         # b_right = w n_max, b_left = w n_min, slopes n_max/(n_max - b_right), n_min/(n_min - b_left),
                         # so the full command range still reaches the full shaft-speed range (only small commands are lost)
    jobs: 2              # worker processes (joblib); 1 = in this process
    arms:                # issue 21: the robust variant of the paper's method beside it and [11], each part alone and all together
                         # (experiments/marine.py grid_arms: method + the config keys it sets on every grid point); 8 x 117 more runs
      robust_observer:   # current observer, guidance on the course over ground (blfmpc.plants.marine.CurrentObserver)
        method: proposed
        set: {marine.robust.observer: true}
      robust_deadzone:   # inverse of the shaft dead zone (blfmpc.plants.marine.dead_zone_inverse)
        method: proposed
        set: {marine.robust.deadzone_inverse: true}
      robust_yaw:        # turn commands the hull can follow: the stop-and-turn branch clipped to the MPC bound, and the bound set
                         # to 0.28 rad/s, the steady pure turn the surge-priority allocation holds at zero surge (both shafts at the
                         # reverse thrust limit, 52.7 N m against hydro_forces: r = 0.288 rad/s; full differential thrust gives 0.347)
        method: proposed
        set: {heading.clip_turn: true, mpc.omega_max: 0.28}
      robust_goal:       # P_T kept the field's rest point when the sets are grown by the hull: field.goal_factor (issue 20, after Ge &
                         # Cui 2000), the bounded f = d_T^2 / (d_T^2 + c^2) with c = 1 m (docs/escape.md's example): the paper's field
                         # far from P_T (Ge & Cui's unbounded d_T^2 multiplies the barrier by ~100 at 10 m and swings psi_G there)
        method: proposed
        set: {field.goal_factor: 2.0, field.goal_scale: 1.0}
      robust_all:        # every part together
        method: proposed
        set: {marine.robust.observer: true, marine.robust.deadzone_inverse: true, heading.clip_turn: true,
              mpc.omega_max: 0.28, field.goal_factor: 2.0, field.goal_scale: 1.0}
      robust_all_escape: # every part, plus the project's local-minimum remedy for Table 5's trap (issue 13's vortex, De Luca &
                         # Oriolo 1994, its default gain), triggered by the Newton distance to the trap (escape.trap_radius = sim.goal_tol
                         # = 0.05 m: the hull turns in place 5-7 mm from it, where |g| = 0.09-0.24 never passes the 0.01 |g| test), and
                         # the goal factor's scale c = 2 m, above the largest hull-grown rest-point offset it must remove (1.81 m,
                         # Table 5; docs/escape.md: a smaller c keeps a displaced rest point); episodes up to 40 s, not the unicycle's 20 s
                         # (one lap of Table 5's largest grown obstacle, ~23 m, takes 46 s at v_max = 0.5 m/s). c, the episode length and
                         # the gain kept at 2 were chosen on 8 Table 5 runs off the grid (V_c 0.15, 0.25 m/s from 45, 135, 225, 315 deg,
                         # dead zone 5 %): c = 1 m 0/8, c = 2 m 3/8 (20 s episodes), 5/8 (40 s), gain 3 with 40 s 5/8 (docs/marine.md)
        method: proposed
        set: {marine.robust.observer: true, marine.robust.deadzone_inverse: true, heading.clip_turn: true,
              mpc.omega_max: 0.28, field.goal_factor: 2.0, field.goal_scale: 2.0, field.escape: vortex,
              escape.trap_radius: 0.05, escape.max_episode: 40.0}
      robust_all_guard:  # robust_all_escape plus three guards from the diagnosis of its misses (docs/marine.md, "Guards"):
                         # reverse_hold (a stopped hull turns bow or stern into the current, whichever is nearer: the following-current
                         # collisions), speed.turn_limit = 0.2 rad/s (the guidance direction turns no faster than the course can follow,
                         # 0.08 rad/s of the 0.28 bound left to the MPC: circling near P_T into a grown set), escape.progress_window = 10 s
                         # with escape.release = 2 m (an episode when the best distance to P_T improved < 2 m in 10 s, ended 2 m closer
                         # to P_T; about the hull's turning radius at cruise, 0.5 / 0.28 = 1.8 m: a hull circling in Table 5's trap never
                         # stalls). Chosen on 36 grid points off the grid (V_c 0.15, 0.25 m/s from 45, 135, 225, 315 deg and
                         # 0.3 m/s from 15, 165, 195, 345 deg, dead zone 5 %) and benchmark=tune_hull (seed 20250202), never on these
        method: proposed
        set: {marine.robust.observer: true, marine.robust.deadzone_inverse: true, heading.clip_turn: true,
              mpc.omega_max: 0.28, field.goal_factor: 2.0, field.goal_scale: 2.0, field.escape: vortex,
              escape.trap_radius: 0.05, escape.max_episode: 40.0, marine.robust.reverse_hold: true,
              speed.turn_limit: 0.2, escape.progress_window: 10.0, escape.release: 2.0}
      robust_all_plan:   # robust_all_guard with the roadmap remedy for the vortex (field.escape = roadmap: a route planned round the
                         # models' safety sets at the trigger, its look-ahead point the sub-goal; Krogh & Thorpe 1986, docs/marine.md,
                         # "A route round the grown sets"): plan_margin 0.6 m, plan_lookahead 3 m, and the goal factor's scale c = 4 m.
                         # Chosen on benchmark=tune_hull (40/40) and checked on the 36 off-grid points of robust_all_guard (36/36),
                         # never on these
        method: proposed
        set: {marine.robust.observer: true, marine.robust.deadzone_inverse: true, heading.clip_turn: true,
              mpc.omega_max: 0.28, field.goal_factor: 2.0, field.goal_scale: 4.0, field.escape: roadmap,
              escape.trap_radius: 0.05, escape.max_episode: 40.0, marine.robust.reverse_hold: true,
              speed.turn_limit: 0.2, escape.progress_window: 10.0, escape.release: 2.0,
              escape.plan_margin: 0.6, escape.plan_lookahead: 3.0}
sim:
  t_max: 120.0           # s: the hull needs longer than the unicycle's 60 s (its still-water Table 6 run takes ~41 s)
