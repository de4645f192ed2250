# Base parameters: Table 1 of Zhang, Ding, Du (2024). Each file in conf/exp/ overrides only
# what its table sets. The schema (blfmpc.pipeline.config.Config) rejects unknown keys and wrong types;
# blfmpc.pipeline.config.build checks every value (positive gains, c <= p, start outside obstacles ...).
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
  turn_limit: null     # rad/s; null = Eq. (10) | w: v cut so that |psidot_G| <= w (issue 21, controllers.turn_feasible_speed)

heading:               # Eq. (10), angular-velocity branches
  K_w: 5.0             # Table 1: K_omega
  switch: 0.7853981633974483  # Eq. (10): MPC branch when |e_psiG| < pi/4 (rad)
  sampling: every_step # MPC solved at every controller call, T = step of the prediction model | zoh_omega | zoh_dw (solve every T)
  clip_turn: false     # Eq. (10) as printed: the stop-and-turn branch is not clipped to mpc.omega_max

field:
  r_o: 1.0             # Table 1: r_o
  reading: exact       # Eq. (11): exact (-grad V, divided by a^2 sigma) | printed (divided by sigma only)
  attractive: quadratic  # Eq. (4): r_o d^2 / 2 as printed | conic (r_o d, a reader's alternative; not the paper)
  escape: none         # beyond the paper (issue 13, src/blfmpc/guidance/escape.py): none = the paper's method | vortex | random_walk
  # beyond the paper (issue 20, src/blfmpc/guidance/field.py _goal_weight): V = V_att + f(d_T) V_rep, the barrier
  # multiplied by a goal factor that vanishes at P_T (Ge & Cui 2000), so P_T is the field's rest point
  goal_factor: 0.0     # n: 0 = off (the paper's field) | a number >= 2 (exact reading only)
  goal_scale: null     # c (m): null = Ge & Cui's f = d_T^n | c > 0: bounded f = d_T^n / (d_T^n + c^n)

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
  trap_radius: null    # m; null = the |g| test above | r: the trigger's guidance test is |J^-1 g| < r, the Newton distance to
                       # the field's equilibrium (issue 21: a hull turning in place stays mm from a trap where |g| >> stall_guidance)
  progress_window: null  # s; null = off | W: also start an episode when the best distance to P_T improved by less than release
                       # over the last W s, farther than release from the rest point (issue 21: a hull circling in a trap never stalls)
  # roadmap (issue 21): the attractive part pointed at a sub-goal moving along a route planned around the
  # models' safety sets (visibility graph; Krogh & Thorpe (1986), IEEE ICRA; look-ahead as in Fossen (2011), Sec. 10.3.2).
  plan_margin: null    # m; null = unset | how far outside the safety sets the route keeps (needed by field.escape=roadmap)
  plan_lookahead: null # m; null = unset | route length between the vehicle's projection and the sub-goal (the same)

metrics:
  settle_tol: 0.05     # rad: |e_psiG| band for the heading-error settle time (Figs. 5, 11)

baseline:              # reference [11] as the paper describes it (not reproduced there)
  law: tanh            # tanh: omega = omega_G - K_w tanh(e) at all angles (Eq. 10 outer branch) | pid
  K_w: 5.0             # Table 1: K_omega
  kp: 5.0              # pid only
  ki: 0.0              # pid only
  kd: 0.0              # pid only
  omega_limit: null    # rad/s: null applies the law's omega as it comes (Eq. 10 as printed); a value saturates |omega| to it, [11] read as the saturation controller the paper's introduction calls it (Table 1's omega_max: 0.5)
  circle_source: rectangle  # smallest circle around the rectangle the ellipse stands for (Figure 2) | ellipse
  circle_form: scaled  # scaled: a = b = r (Remark 2) | classic: d_o^2 - R_o with R_o = r^2 ([11])
  construction: min_circle  # the baseline's obstacle model: smallest enclosing circle (Figure 2) | mvee | paper

proposed:
  construction: paper  # the proposed method's obstacle model: paper (Section 3.1's sqrt 2 ellipse of a rectangle; a paper ellipse as given) | mvee (minimum-volume enclosing ellipse) | min_circle

modulation:            # peer method (issue 20): dynamical-system modulation, Khansari-Zadeh & Billard (2012), Huber, Billard & Slotine (2019);
                       # the papers' default reactivity, not tuned here (blfmpc.guidance.modulation.ModulationParams)
  k: 1.0               # 1/s, nominal f = -k (p - P_T); k = r_o gives the proposed method's pull far from obstacles
  rho: 1.0             # reactivity: eigenvalues 1 -/+ Gamma^(-1/rho), Gamma = d_e / R_o
  tail_effect: true    # keep the modulation behind the obstacle (the plain M = E D E^-1)
cbf_qp:                # peer method (issue 20): CBF-QP safety filter, Ames, Xu, Grizzle & Tabuada (2017), on a look-ahead point
                       # (blfmpc.guidance.cbf.CBFParams); our choices, not tuned on the benchmark
  lookahead: 0.2       # m, distance of the look-ahead point ahead of the vehicle
  margin: 0.44         # h = d_e(p_l) - R_o (1 + margin); ((r + l) / r)^2 - 1 for r = 1 m, l = 0.2 m
  alpha: 1.0           # 1/s, linear class-K gain
  K_w: 5.0             # rad/s, nominal turn law omega_G - K_w tanh(e)
  omega_max: 0.5       # rad/s, the QP's |omega| bound (Table 1's omega bound)
  k: 1.0               # 1/s, nominal f = -k (p - P_T)
  deadlock_tol: 1.0e-3 # m/s, a binding row with the look-ahead point's filtered speed below this is a deadlock
marine:                # issue 12: 3-DOF Otter USV (blfmpc.plants.marine). Sources: T. I. Fossen (2021), Handbook of Marine Craft
                       # Hydrodynamics and Motion Control, 2nd ed., Wiley; Fossen's Python Vehicle Simulator, vehicles/otter.py
                       # (version with T_n = 0.1 s, T_sway = 1 s; "otter.py" below). Reduction 6-DOF -> 3-DOF: blfmpc/plants/marine.py docstring.
                       # Not used by Tables 1-7 (the unicycle); read by blfmpc.plants.marine.marine_params.
  hull:
    length: 2.0        # otter.py: L (m)
    beam: 1.08         # otter.py: B (m)
    mass: 80.0         # otter.py: m = 55 kg hull + mp = 25 kg payload (kg)
    x_g: 0.153125      # otter.py: x of the CG with payload, (55*0.2 + 25*0.05)/80 (m)
    I_z: 16.97788      # otter.py: M_RB[5,5] = Ig_zz + m x_g^2 = 15.10210 + 80*0.153125^2, Ig from R66 = L/4 (kg m^2)
    X_udot: -5.5       # otter.py: -0.1 * 55 (kg)
    Y_vdot: -82.5      # otter.py: -1.5 * 55 (kg)
    N_rdot: -25.67357  # otter.py: -1.7 * Ig_zz (kg m^2)
    X_u: -77.55443     # otter.py: -24.4 g / U_max, U_max = 6 kn (kg/s)
    Y_v: -162.5        # otter.py: -M[1,1] / T_sway, T_sway = 1 s (kg/s)
    N_r: -42.65145     # otter.py: -M[5,5] / T_yaw, T_yaw = 1 s (kg m^2/s)
    X_uu: 0.0          # none in otter.py (kg/m)
    Y_vv: 0.0          # none in otter.py: sway's quadratic damping is the cross-flow drag (kg/m)
    N_rr: -426.5145    # otter.py: nonlinear yaw damping -10 D[5,5] |r| r, i.e. 10 N_r (kg m^2)
  crossflow:           # otter.py: crossFlowDrag(L, B_pont, T, nu_r) of gnc.py (strip theory)
    rho: 1026.0        # gnc.py crossFlowDrag: water density (kg/m^3)
    draft: 0.195122    # otter.py: T = (80/1025) / (2 Cb B_pont L), Cb = 0.4 (m)
    beam: 0.25         # otter.py: B_pont, beam of one pontoon (m)
    cd_2d: 1.00418     # gnc.py Hoerner(B_pont, T): linear interpolation of Hoerner's curve at B/(2T) = 0.6406 (-)
    strips: 20         # gnc.py crossFlowDrag: n = 20 strips (21 sections)
  propeller:
    y: 0.395           # otter.py: y_pont, lever arm of each propeller (m); port at +y, starboard at -y
    k_forward: 0.01108   # otter.py: k_pos = 0.02216/2, positive bollard pull, one propeller (N s^2/rad^2)
    k_reverse: 0.006445  # otter.py: k_neg = 0.01289/2, negative bollard pull, one propeller (N s^2/rad^2)
    n_min: -101.7367   # otter.py: -sqrt(0.5 * 13.6 g / k_neg) (rad/s)
    n_max: 103.9309    # otter.py: sqrt(0.5 * 24.4 g / k_pos) (rad/s)
    time_constant: 0.1 # otter.py: T_n, first-order shaft-speed lag (s)
  deadzone:            # piecewise-linear dead zone on each shaft-speed command (Tao & Kokotovic 1994); 0/0/1/1 = none
    b_left: 0.0        # left break point (rad/s, <= 0)
    b_right: 0.0       # right break point (rad/s, >= 0)
    m_left: 1.0        # slope left of the dead zone (-)
    m_right: 1.0       # slope right of the dead zone (-)
  current:             # uniform current; V_c(t) = speed + speed_amplitude sin(2 pi t/period + phase), same for direction
    speed: 0.0         # V_c (m/s)
    direction: 0.0     # beta_c: direction the water flows towards, CCW from x (rad)
    speed_amplitude: 0.0      # m/s; 0 = constant
    direction_amplitude: 0.0  # rad; 0 = constant
    period: 120.0      # s; not from a source (a slow variation relative to a 20-60 s run)
    seed: 0            # phases drawn from numpy default_rng(seed)
  wind:                # Fossen (2021) Ch. 10 trigonometric wind coefficients; off by default (speed 0)
    speed: 0.0         # V_w (m/s)
    direction: 0.0     # where the wind blows towards, CCW from x (rad)
    rho_air: 1.225     # kg/m^3, standard air at 15 C
    area_frontal: 0.3  # A_F (m^2): ASSUMED (no published value for the Otter): beam 1.08 m x ~0.28 m above water
    area_lateral: 0.6  # A_L (m^2): ASSUMED: length 2.0 m x ~0.3 m above water
    length_oa: 2.0     # L_oa (m): otter.py L
    c_x: 0.5           # Fossen (2021): c_x in 0.5-0.9 for ships; lower end ASSUMED
    c_y: 0.7           # Fossen (2021): c_y in 0.7-0.95; lower end ASSUMED
    c_n: 0.05          # Fossen (2021): c_n in 0.05-0.2; lower end ASSUMED
  inner_loop:          # PI + model feed-forward on surge speed and yaw rate: e'' + 2 zeta omega e' + omega^2 e = 0 (blfmpc.plants.marine.MarineInnerLoop)
    omega_u: 2.0       # rad/s: 2.2x the open-loop surge pole |X_u|/m11 = 0.91 rad/s, 5x below the shaft lag's 1/T_n = 10 rad/s
    zeta_u: 1.0        # critically damped: no speed overshoot
    omega_r: 3.0       # rad/s: 3x the open-loop yaw pole |N_r|/m33 = 1.0 rad/s (the heading MPC acts through omega), 3.3x below 1/T_n
    zeta_r: 1.0        # critically damped
    anti_windup: true  # hold the integrators while the allocation cuts the demand back
    allocation: surge_priority  # surge_priority (keep speed/braking, cut the yaw moment) | yaw_priority | independent (clip each shaft, as otter.py)
  robust:              # issue 21, beyond the paper (blfmpc.plants.marine.RobustParams): the robust variant's plant-side parts, all off
    observer: false    # true: current observer in the inner loop, the guidance steers the course of a virtual unicycle and the hull
                       # is commanded the through-water velocity that gives the guided velocity over ground (CurrentObserver)
    observer_gain: 1.0 # l (1/s): current channel; the error poles are -l and the hull's own damping rate (surge 0.91 1/s); not tuned
    heading_gain: 1.0  # k_psi (1/s): hull heading pulled to the through-water direction, a third of inner_loop.omega_r; not tuned
    deadzone_inverse: false  # true: shaft commands through the inverse of marine.deadzone (Tao & Kokotovic 1994; as [11])
    reverse_hold: false  # true (with observer): the hull's heading is the nearer of bow first or stern first along its
                       # commanded through-water velocity (hold_heading; Fossen & Strand 2001); the surge command then signed
  footprint_radius: null  # m: collision radius; null = half the L x B diagonal, 0.5 hypot(2.0, 1.08) = 1.137 m
  safety_radius: null  # m: each obstacle's shape is enlarged by this radius (Minkowski sum with a disc, bounded by the
                       # outward offset) before a method builds its model from it; null = footprint_radius; 0 = no hull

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
  stability_draws: 0   # issue 18: reruns per run with start and target moved by a few ulps (blfmpc.analysis.stability); the dvc stages set 4 (marine 2)
