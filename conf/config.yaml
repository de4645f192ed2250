# Base parameters: Table 1 of Zhang, Ding, Du (2024). Each file in conf/exp/ overrides only
# what its table sets. The schema (blfmpc.config.Config) rejects unknown keys and wrong types;
# blfmpc.config.build checks every value (positive gains, c <= p, start outside obstacles ...).
defaults:
  - base_schema
  - _self_

vehicle:
  psi0: 0.0            # Table 1: psi(0) (rad). x(0), y(0) are each case's start P; v(0) = omega(0) = 0 are inputs the controller sets at t = 0.

speed:                 # Eq. (10), first line, and Remark 4
  K_u: 1.0             # Table 1: K_u
  v_max: 0.5           # Table 1: v_max (m/s)
  n: 2.0               # Table 1: n
  L: 0.7853981633974483  # Remark 4: Lambda = pi/4 (rad)

heading:               # Eq. (10), angular-velocity branches
  K_w: 5.0             # Table 1: K_omega
  switch: 0.7853981633974483  # Eq. (10): MPC branch when |e_psiG| < pi/4 (rad)
  sampling: every_step # MPC solved at every controller call, T = step of the prediction model | zoh_omega | zoh_dw (solve every T)
  clip_turn: false     # Eq. (10) as printed: the stop-and-turn branch is not clipped to mpc.omega_max

field:
  r_o: 1.0             # Table 1: r_o
  reading: exact       # Eq. (11): exact (-grad V, divided by a^2 sigma) | printed (divided by sigma only)
  escape: none         # beyond the paper (issue 13, src/blfmpc/escape.py): none = the paper's method | vortex | random_walk

obstacle:              # defaults for every obstacle that does not set its own
  K_o: 80.0            # Table 1: K_o
  sigma: 0.25          # Table 1: sigma
  R_o: 1.0             # Tables 2-6: R_o

mpc:                   # Eqs. (5)-(9)
  p: 10                # Table 1: p (prediction horizon, steps)
  c: 10                # Table 1: c (control horizon, steps)
  T: 0.2               # Table 1: T (control cycle, s)
  q: 30.0              # Section 4: Q = 30 eye(10)
  r: 5.0               # Section 4: R = 5 eye(10)
  beta: 10.0           # Table 1: beta (slack weight)
  kappa_max: 10.0      # Table 1: kappa = 10, read as the slack's upper bound (null: unbounded)
  constrained: true    # Section 4.1.2 constraints on
  eps_max: 0.7853981633974483  # Section 4.1.2: -pi/4 < eps < pi/4 (rad)
  omega_max: 0.5       # Section 4.1.2: -0.5 < omega < 0.5 (rad/s)
  backend: daqp        # daqp | clarabel (direct) | cvxpy (reference)
  tol: 1.0e-6          # a solve is accepted only if it meets every constraint to tol (1 + |omega_G|)

sim:
  dt: 0.01             # Table 1: Step = 0.01 s
  integrator: euler    # euler | rk4
  t_max: 60.0          # s; not in the paper
  goal_tol: 0.05       # m; not in the paper
  control_dt: null     # controller sample period (s); null = every step
  stall_speed: 0.001   # m/s
  stall_guidance: 0.01 # d_G below which, with speed below stall_speed ...
  stall_dwell: 2.0     # ... for this long (s), the run ends as "stalled"
  stop_at_goal: true   # end the run at goal_tol (false: run on to t_max)

escape:                # beyond the paper (issue 13): local-minimum remedies, used only when field.escape != none
  # Trigger: the simulation's stall test (sim.stall_*) with a shorter dwell, so it fires first.
  stall_speed: 0.001   # m/s, as sim.stall_speed
  stall_guidance: 0.01 # |g| of Eq. (11), as sim.stall_guidance
  dwell: 0.5           # s; must stay below sim.stall_dwell (2 s) so the remedy acts before the run is ended as stalled
  rest_radius: 0.1     # m; no trigger this close to the field's rest point next to P_T (the intended equilibrium)
  max_activations: 5   # episodes per run: at most 2 x 5 switches (bounded switching)
  max_episode: 20.0    # s; longest episode
  # vortex: g' = g + s lambda Rot90(g_rep), De Luca & Oriolo (1994) "Local incremental planning for
  # nonholonomic mobile robots" (IEEE ICRA); ends when release m closer to P_T than at the stall
  # (the Bug leave rule, Lumelsky & Stepanov (1987), Algorithmica 2).
  vortex_gain: 2.0     # lambda (dimensionless); 1.0 does not escape Table 5 (README, "Escaping local minima")
  release: 1.0         # m
  # random_walk: attractive part pointed at Q = p_stall + rho u, u uniform (seeded), Barraquand &
  # Latombe (1991) "Robot motion planning: a distributed representation approach" (IJRR 10(6)).
  walk_radius: 6.0     # rho (m), capped at 99 % of the no-collision certificate's bound (escape.py)
  walk_reach: 0.2      # m; a walk ends this close to Q
  seed: 0              # generator seed (numpy default_rng)

metrics:
  settle_tol: 0.05     # rad: |e_psiG| band for the heading-error settle time (Figs. 5, 11)

baseline:              # reference [11] as the paper describes it (not reproduced there)
  law: tanh            # tanh: omega = omega_G - K_w tanh(e) at all angles (Eq. 10 outer branch) | pid
  K_w: 5.0             # Table 1: K_omega
  kp: 5.0              # pid only
  ki: 0.0              # pid only
  kd: 0.0              # pid only
  circle_source: rectangle  # smallest circle around the rectangle the ellipse stands for (Figure 2) | ellipse
  circle_form: scaled  # scaled: a = b = r (Remark 2) | classic: d_o^2 - R_o with R_o = r^2 ([11])

experiment:
  name: table1
  title: "Table 1: base parameters (no scenario; prints the resolved parameters)"
  methods: [proposed]
  readings: null       # Eq. (11) readings to run; null = just field.reading
  cases: []
  figures: []

output:
  results_dir: results
  figures_dir: paper_figures
  write_figures: true
  write_trajectories: true
  progress: true
