# Interpretation choices where the paper is open (equations.md, "Open"), each with our default
# and the alternatives, as Hydra overrides on the named tables. blfmpc.pipeline.interpretations
# runs every variant (no figures) and writes results/interpretations/metrics.json, which the
# report turns into the "interpretation choices" section. Nothing here is tuned: every variant
# is run and reported.
choices:
  - key: integrator
    question: "Integration of Eq. (1) at the 0.01 s step"
    tables: [table4, table6]
    default: euler
    why: "Forward Euler is what a fixed-step Simulink model at 0.01 s most plausibly used and matches the MPC's own Euler model; RK4 checks that the step is fine enough."
    variants:
      euler: []
      rk4: [sim.integrator=rk4]
  - key: eq11_reading
    question: "Eq. (11): repulsive terms over a^2 sigma (exact -grad V) or over sigma (as printed)"
    tables: [table4, table6]
    default: exact
    why: "The paper's own derivatives x_s, y_s and its proof (Vdot = -v d_G cos e) need (x_G, y_G) = -grad V; the printed form is not a gradient field when a, b != 1. Table 5 runs both readings in the main pipeline."
    variants:
      exact: [field.reading=exact]
      printed: [field.reading=printed]
  - key: mpc_sampling
    question: "When the MPC runs: every 0.01 s integration step (T only the prediction step), or every T = 0.2 s with zero-order hold"
    tables: [table3, table6]
    default: every_step
    why: "Table 1 gives one simulation step (0.01 s) and Table 7 changes 'the simulation step' to 1 s as a test of the whole controller, which implies the controller updates at the simulation step; T then is the step of the prediction model (A~ = I + T A)."
    variants:
      every_step: [heading.sampling=every_step]
      zoh_omega: [heading.sampling=zoh_omega]
      zoh_dw: [heading.sampling=zoh_dw]
  - key: slack_bound
    question: "Table 1's kappa = 10: an upper bound on the slack, or no bound"
    tables: [table3, table5]
    default: "10"
    why: "kappa is listed as a value next to its weight beta; a bound is the only use a value can have in a QP whose variable kappa is optimised."
    variants:
      "10": [mpc.kappa_max=10.0]
      unbounded: [mpc.kappa_max=null]
  - key: turn_branch_clip
    question: "Does the stop-and-turn branch of Eq. (10) respect |omega| <= 0.5 when constraints are on"
    tables: [table3, table6]
    default: "no"
    why: "Eq. (10) prints omega = psidot_G - K_w tanh(e) with no saturation; the constraint belongs to the MPC (Eq. 7)."
    variants:
      "no": [heading.clip_turn=false]
      "yes": [heading.clip_turn=true]
  - key: equivalent_circle
    question: "The baseline's equivalent circle: around the physical rectangle (Figure 2) or around the ellipse; and its Gaussian form"
    tables: [table6]
    default: rectangle/scaled
    why: "Section 3.1 builds the circle as the smallest one containing the physical obstacle (diagonal = diameter); Remark 2 makes a circle the ellipse with a = b, so the same Gaussian form is compared."
    variants:
      rectangle/scaled: [baseline.circle_source=rectangle, baseline.circle_form=scaled]
      rectangle/classic: [baseline.circle_source=rectangle, baseline.circle_form=classic]
      ellipse/scaled: [baseline.circle_source=ellipse, baseline.circle_form=scaled]
  - key: baseline_law
    question: "The heading law of [11] (not given in the paper)"
    tables: [table6, table5]
    default: tanh
    why: "The paper says the outer branch of Eq. (10), omega = psidot_G - K_w tanh(e), is based on [11]'s controller; a linear P law with the same small-angle gain (PID with kp = K_w, ki = kd = 0) is the alternative."
    variants:
      tanh: [baseline.law=tanh]
      pid_p5: [baseline.law=pid, baseline.kp=5.0, baseline.ki=0.0, baseline.kd=0.0]
  - key: baseline_saturation
    question: "Does [11] saturate its angular velocity? The paper's introduction says [10, 11] handle the saturation of linear and angular velocities and Section 4.2.2 calls [11] a saturation controller; Eq. (10)'s outer branch, given as [11]'s law, has no bound"
    tables: [table6, table7]
    default: none
    why: "The tables run Eq. (10)'s outer branch as printed, the only law the paper writes down for [11]; the saturated reading clips that law's omega to Table 1's omega_max = 0.5 rad/s, the vehicle's bound that the proposed MPC also meets."
    variants:
      none: [baseline.omega_limit=null]
      omega_max: [baseline.omega_limit=0.5]
  - key: table7_step
    question: "What the 1 s step of Table 7 applies to"
    tables: [table7]
    default: literal
    why: "Read literally, the simulation step (integration and controller updates) is 1 s."
    variants:
      literal: [sim.dt=1.0]
      controller_1s_zoh: [sim.dt=0.01, sim.control_dt=1.0]
      max_step_variable: [sim.dt=0.01]
  - key: s_horizon
    question: "The integral of S runs to 'infinity': to the goal tolerance, or on to t_max"
    tables: [table6, table4]
    default: stop_at_goal
    why: "Runs end at the goal tolerance; after it the integrand is near zero, so the horizon should matter little. This measures how little."
    variants:
      stop_at_goal: [sim.stop_at_goal=true]
      run_to_t_max: [sim.stop_at_goal=false]
  - key: stall_dwell
    question: "How long speed and guidance must stay near zero at a stable equilibrium before a run is ended as stalled"
    tables: [table5]
    default: "2"
    why: "Saddles are excluded by the stability test, so the dwell only confirms a rest point; a longer dwell can push a run past t_max (stalled becomes timeout), and S_final keeps growing during the dwell because the heading error is frozen while psidot_G of Eqs. 12-13 stays finite as v and d_G vanish together. The report's S comparisons use S at rest, which the dwell does not change."
    variants:
      "2": [sim.stall_dwell=2.0]
      "10": [sim.stall_dwell=10.0]
