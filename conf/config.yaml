# Base parameters: Table 1 of Zhang, Ding, Du (2024). Each file in conf/exp/ overrides only
# what its table sets. The schema (blfmpc.config.Config) rejects unknown keys and wrong types;
# blfmpc.config.build checks every value (positive gains, c <= p, start outside obstacles ...).
defaults:
  - base_schema
  - plant: unicycle    # config group conf/plant/: the vehicle model (blfmpc.plants.PLANTS)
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
  attractive: quadratic  # Eq. (4): r_o d^2 / 2 as printed | conic (r_o d, a reader's alternative; not the paper)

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
  # Clarabel's stopping tolerances (back-ends clarabel and cvxpy; DAQP, an active-set solver,
  # ends on a vertex with its own defaults). Absolute and relative duality gap: at 1e-12 the
  # interior-point back-ends agree with DAQP to 1e-8 in dw over random states (60,000 tried:
  # 6e-9); at 1e-10 near-degenerate changes of active set differed by 1e-6..5e-6 (kept as
  # regression points in tests/test_mpc.py). Primal/dual feasibility: 1e-10, below tol above.
  solver_tol_gap: 1.0e-12
  solver_tol_feas: 1.0e-10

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
  construction: min_circle  # the baseline's obstacle model: smallest enclosing circle (Figure 2) | mvee | paper

proposed:
  construction: paper  # the proposed method's obstacle model: paper (Section 3.1's sqrt 2 ellipse of a rectangle; a paper ellipse as given) | mvee (minimum-volume enclosing ellipse) | min_circle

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
  max_rows: 2000000    # refuse before simulating when (sim.t_max / sim.dt + 1) x runs exceeds this (~0.7 GiB)
