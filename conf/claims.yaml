# The paper's claims as data (issue 8, item 6; issue 11). blfmpc.pipeline.report renders
# REPLICATION.md and README's summary from this file and the committed metrics; each rule is
# stated here once (the text) and applied once (the function of blfmpc.analysis.claims named by `verdict`).
#
# claim: our wording; paper: the paper's statement, paraphrased (never pasted); short: the
# claim's name in the README summary; cases: the run sets the verdict is applied to, the first
# being our default readings; runs: role -> "table/case/method/reading", optionally prefixed by
# "choice=variant:" for a run of the interpretation variants (conf/interpretations.yaml).
# {name} in a rule is filled from `thresholds`, so each number is written once.

thresholds:
  arrive_distance: 0.1    # m: a run "arrives" only if it ends this close to P_T (2 x sim.goal_tol)
  arrive_distance_loose: 0.5  # m: Figure 9's second, stated tolerance (issue 22): a plot of the ~13 m
                          # path cannot show an offset this small; fixed before looking at which runs it admits
  rest_tol: 0.01          # m: "at rest at the field's rest point next to P_T" = stalled within this of it
  paper_S_fig13_proposed: 0.8   # Figure 13's text: the proposed method's S ends near 0.8
  paper_S_fig13_baseline: 0.7   # ... and [11]'s near 0.7
  S_tol: 0.3              # how close an S must be to the paper's value to count as the same
  fig14_proposed: 1.0     # Figure 14's text: S about 1 (proposed) ...
  fig14_baseline_low: 3.0 # ... and within 3-4 for [11]
  fig14_baseline_high: 4.0
  fig14_margin: 0.5       # "partly" if the proposed S is lower by more than this in every case
  dV_tol: 1.0e-6          # largest one-step rise of V that counts as non-increasing (Euler at 0.01 s)
  equilibrium_tol: 1.0e-6 # m: the field vanishes "at P_T" if its rest point is this close

claims:
  - id: fig5
    label: "5"
    figure: fig05
    short: "heading convergence (Fig. 5)"
    claim: "Under the MPC the heading tracks the desired heading and the error tends to zero (Table 2, both cases)."
    paper: "error converges to zero in both cases (no number given)"
    verdict: fig5
    cases:
      - name: default
        runs: {case1: table2/case1/proposed/exact, case2: table2/case2/proposed/exact}
    rule: "reproduced if both cases reach P_T and |e_psiG| settles within the metrics.settle_tol band (0.05 rad) before the end"

  - id: fig6
    label: "6"
    figure: fig06
    short: "heading error inside the band and less fluctuating with constraints (Fig. 6)"
    claim: "With the constraints the heading error stays inside the |eps| < pi/4 band and fluctuates less than without."
    paper: "6a fluctuates, 6b stays inside the band (no number given)"
    verdict: fig6
    # issue 22, item 1: the headline follows the paper's own words. Eqs. (6) and (8) call Delta T
    # "the control cycle" and Table 1 gives T = 0.2 s, so the controller updates every 0.2 s; the
    # 0.01 s of Table 1 is the simulation step, at which the plant is integrated. Between updates
    # the applied input (omega, the first move of the solved sequence) is held, as a receding-
    # horizon controller does; holding its rate dw instead, or solving at every 0.01 s step (our
    # default elsewhere, conf/interpretations.yaml mpc_sampling), are the stated other readings.
    headline: "MPC solved every T = 0.2 s, the control cycle of Eqs. 6 and 8"
    cases:
      - name: "MPC solved every T = 0.2 s, omega held"
        runs: {unconstrained: "mpc_sampling=zoh_omega:table3/case1/proposed_unconstrained/exact",
               constrained: "mpc_sampling=zoh_omega:table3/case1/proposed/exact"}
      - name: "MPC solved every 0.01 s step"
        runs: {unconstrained: table3/case1/proposed_unconstrained/exact, constrained: table3/case1/proposed/exact}
      - name: "MPC solved every T = 0.2 s, dw held"
        runs: {unconstrained: "mpc_sampling=zoh_dw:table3/case1/proposed_unconstrained/exact",
               constrained: "mpc_sampling=zoh_dw:table3/case1/proposed/exact"}
    rule: "fluctuation is the total variation of e_psiG; the initial error e(0) lies outside the band in every reading (Table 3's start), so the band is judged after the error first enters |e| < pi/4: reproduced if with constraints |e| never leaves the band after that entry and fluctuates less than without; partly if after the entry it leaves the band only outside the MPC branch and fluctuates less; not reproduced if it fluctuates more (or never enters). Judged separately for each reading of when the MPC runs; the headline is the reading of Eqs. (6) and (8), Delta T = T = 0.2 s as the control cycle. Runs recorded before the after-entry metric existed are judged on the whole run"

  - id: fig7
    label: "7"
    figure: fig07
    short: "|omega| bound with constraints (Fig. 7)"
    claim: "With the constraints |omega| stays within 0.5 rad/s; without them it takes excessive values."
    paper: "7b limited to the band, 7a not (no number given)"
    verdict: fig7
    cases:
      - name: default
        runs: {unconstrained: table3/case1/proposed_unconstrained/exact, constrained: table3/case1/proposed/exact}
    rule: "reproduced if |omega| <= 0.5 throughout with constraints and not without; partly if only in the MPC branch (the stop-and-turn branch of Eq. 10 is not bounded)"

  - id: fig8
    label: "8"
    figure: fig08
    short: "single-obstacle avoidance (Fig. 8)"
    claim: "A single elliptical obstacle is avoided and the target reached."
    paper: "collision-free, smooth, reaches P_T"
    verdict: fig8
    cases:
      - name: default
        runs: {run: table4/case1/proposed/exact}
    rule: "reproduced if P_T is reached with d_e > R_o throughout"

  - id: fig9
    label: "9"
    figure: fig09
    short: "four-obstacle run reaches P_T (Fig. 9)"
    claim: "Among the four obstacles of Table 5 the vehicle reaches the target along a smooth path."
    paper: "reaches P_T = (9, 10)"
    verdict: fig9
    cases:
      - name: "Eq. 11 exact"
        runs: {run: table5/case1/proposed/exact}
      - name: "Eq. 11 printed"
        runs: {run: table5/case1/proposed/printed}
      - name: "Eq. 11 exact, {arrive_distance_loose} m tolerance"
        runs: {run: table5/case1/proposed/exact}
        thresholds: {arrive_distance: arrive_distance_loose}
      - name: "Eq. 11 printed, {arrive_distance_loose} m tolerance"
        runs: {run: table5/case1/proposed/printed}
        thresholds: {arrive_distance: arrive_distance_loose}
    rule: "a run arrives if it reaches P_T within the goal tolerance, or comes to rest at the field's rest point next to P_T (within {rest_tol} m of it) no farther than {arrive_distance} m from P_T; reproduced if it arrives; partly if it comes to rest at that rest point but farther from P_T (obstacles avoided, the target missed by the field's own offset); not reproduced if it stops elsewhere; the verdict carries the final distance to P_T. Judged under each reading of Eq. 11, at {arrive_distance} m and again at a second, stated tolerance of {arrive_distance_loose} m (a plot of the path cannot show a smaller offset)"

  - id: fig10
    label: "10"
    figure: fig10
    short: "ellipse less conservative than circle (Fig. 10)"
    claim: "The equivalent ellipse is less conservative than the equivalent circle around the same rectangle."
    paper: "ellipse path hugs the rectangle more closely (no number given)"
    verdict: fig10
    cases:
      - name: default
        runs: {ellipse: table6/case1/proposed/exact, circle: table6/case1/baseline/exact,
               "circle ellipse/scaled": "equivalent_circle=ellipse/scaled:table6/case1/baseline/exact",
               "circle rectangle/classic": "equivalent_circle=rectangle/classic:table6/case1/baseline/exact"}
    rule: "reproduced if both reach P_T and the ellipse run is both shorter and closer to the rectangle than the circle run under the default circle construction and every alternative of the interpretation section; partly if only under the default; the verdict names the circle constructions under which it fails, since it then rests on the circle's Gaussian form (the paper prints exp(-(d_o^2 - R_o)/sigma) for [11], our rectangle/classic)"

  - id: fig11
    label: "11"
    figure: fig11
    short: "smaller heading-error fluctuation than [11] (Fig. 11)"
    claim: "The proposed heading error converges about 5 s later than [11]'s but fluctuates much less."
    paper: "about 5 s slower, smaller fluctuation"
    verdict: fig11
    cases:
      - name: default
        runs: {proposed: table6/case1/proposed/exact, baseline: table6/case1/baseline/exact}
      - name: "[11] saturated at 0.5 rad/s"
        runs: {proposed: table6/case1/proposed/exact, baseline: "baseline_saturation=omega_max:table6/case1/baseline/exact"}
    rule: "the claimed benefit is the smaller fluctuation: reproduced if the proposed error has the smaller total variation and settles later, partly if only the smaller variation holds, not reproduced if it does not"

  - id: fig12
    label: "12"
    figure: fig12
    short: "gentler and faster-converging angular velocity than [11] (Fig. 12)"
    claim: "The proposed angular velocity is gentler, without the sharp spikes of [11], and converges faster."
    paper: "no sharp fluctuations, and a faster convergence (no number given)"
    verdict: fig12
    cases:
      - name: default
        runs: {proposed: table6/case1/proposed/exact, baseline: table6/case1/baseline/exact}
      - name: "[11] saturated at 0.5 rad/s"
        runs: {proposed: table6/case1/proposed/exact, baseline: "baseline_saturation=omega_max:table6/case1/baseline/exact"}
    rule: "convergence time is the first time from which |omega| <= 0.05 rad/s (metrics.settle_tol) to the end of the run; reproduced if the peak and the total variation of omega are lower for the proposed method and it converges earlier; partly if only the peak and the total variation are lower (or the convergence time was not recorded); not reproduced otherwise"

  - id: fig13
    label: "13"
    figure: fig13
    short: "S about 0.8 vs 0.7 on Table 5 (Fig. 13)"
    claim: "On Table 5, S ends near 0.8 for the proposed method and near 0.7 for [11], which the paper reads as the proposed method's advantage."
    paper: "S near 0.8 (proposed) and near 0.7 ([11]), which the text takes as showing the proposed method is better; the conclusion gives about 0.9, and Table 8 calls the proposed S the small one: the paper's own numbers put the proposed method higher"
    verdict: fig13
    cases:
      - name: "Eq. 11 exact"
        runs: {proposed: table5/case1/proposed/exact, baseline: table5/case1/baseline/exact}
      - name: "Eq. 11 printed"
        runs: {proposed: table5/case1/proposed/printed, baseline: table5/case1/baseline/printed}
    rule: "S is compared at rest (P_T reached, or at rest within {rest_tol} m of the field's rest point next to P_T), where the cut of a run does not decide it. A lower bound from each run's own speed profile is its speed term alone, ln of the integral of v^2/2 dt: with v near v_max most of the way it is about ln((v_max/2) x path length). Not reproduced (magnitude) if some run at rest has an S farther than {S_tol} from the paper's value for its method, or a speed-term bound alone more than {S_tol} above it; reproduced if both are at rest and both S are within {S_tol} of the paper's values; not checkable if neither run can be compared"

  - id: fig14
    label: "14"
    figure: fig14
    short: "S about 1 vs 3-4 at a 1 s step (Fig. 14)"
    claim: "At a 1 s simulation step, S stays about 1 for the proposed method and 3-4 for [11] (Table 7, two cases)."
    paper: "about 1 vs 'fluctuating within 3-4' (a running log-integral only rises, so this can at most describe a curve climbing through 3-4)"
    verdict: fig14
    cases:
      - name: default
        runs: {case1 proposed: table7/case1/proposed/exact, case1 baseline: table7/case1/baseline/exact,
               case2 proposed: table7/case2/proposed/exact, case2 baseline: table7/case2/baseline/exact}
    rule: "both methods run the same 200 s, so S is comparable: reproduced if every proposed S is within {S_tol} of {fig14_proposed} and every [11] S in [{fig14_baseline_low}, {fig14_baseline_high}]; partly if proposed is lower by more than {fig14_margin} in both cases; other readings of the 1 s step and of S are in the interpretation section"

  - id: t8_input
    label: "Table 8"
    figure: null
    short: "input constraints (Table 8)"
    claim: "Input constraints: the proposed method has them, [11] does not."
    paper: "yes / no"
    verdict: t8_input
    select: both_reached
    sources: [paper, "table7_step=max_step_variable"]
    rule: "over every scenario (start, target, obstacles, reading, step: counted once, so Table 7 case 1 at a 0.01 s step, which is Table 6's scenario, is not counted twice) of the paper tables and of Table 7 at a 0.01 s step where both methods reach P_T: reproduced if the proposed method never exceeds |omega| <= 0.5 and [11] does; partly if the proposed method exceeds it only outside the MPC branch (the stop-and-turn branch) and [11] exceeds it"

  - id: t8_state
    label: "Table 8"
    figure: null
    short: "state constraints (Table 8)"
    claim: "State (heading-error) constraints: the proposed method has them, [11] does not."
    paper: "yes / no"
    verdict: t8_state
    select: both_reached
    sources: [paper, "table7_step=max_step_variable"]
    rule: "over the same scenarios (counted once): both methods switch to turning outside |e| < pi/4 (Eq. 10's gate is shared), so only the MPC can make a difference; not checkable if in every scenario both spend 0 s outside the band (nothing tells them apart); reproduced if the proposed method spends less time outside it wherever the two differ"

  - id: t8_S
    label: "Table 8"
    figure: null
    short: "S small vs big (Table 8)"
    claim: "Potential energy S: small for the proposed method, big for [11]."
    paper: "small / big"
    verdict: t8_S
    select: both_at_rest
    sources: [paper, "table7_step=max_step_variable"]
    rule: "over every scenario (counted once, as for input constraints) of the paper tables and of Table 7 at a 0.01 s step where both methods come to rest at P_T or at the field's rest point next to it (within {rest_tol} m), so that S is comparable: reproduced if S at rest is lower for the proposed method in all, partly if in some"

  - id: t8_conservatism
    label: "Table 8"
    figure: null
    short: "obstacle conservatism (Table 8)"
    claim: "Obstacle conservatism: weak for the ellipse, strong for the circle."
    paper: "weak / strong"
    verdict: fig10
    cases:
      - name: default
        runs: {ellipse: table6/case1/proposed/exact, circle: table6/case1/baseline/exact,
               "circle ellipse/scaled": "equivalent_circle=ellipse/scaled:table6/case1/baseline/exact",
               "circle rectangle/classic": "equivalent_circle=rectangle/classic:table6/case1/baseline/exact"}
    rule: "as for Figure 10"

  - id: thm1
    label: "Thm. 1"
    figure: null
    short: "no collision with V non-increasing from a low V(0) (Theorem 1)"
    claim: "With V non-increasing and V(0) below min K_o / 2 (our correction of our reconstruction), no collision occurs."
    paper: "the condition is stated on V at the collision instant t_c (V(t_c) < min K_o), which the proof's own V(t_c) >= K_o makes impossible to meet; V(0) < min K_o is our reconstruction of the intended premise, and since Eq. 4's 1/2 gives only V >= K_o/2 at a collision, V(0) < min K_o / 2 is its correction, which we test"
    verdict: thm1
    select: all
    sources: [paper]
    rule: "checked on the paper-table runs that meet the corrected premise V(0) < min K_o / 2 (counted also as distinct scenarios, with each run's largest one-step rise of V): not reproduced if one collides or V rises by more than {dV_tol} in one step under the exact reading at the 0.01 s step; reproduced if neither happens and some run of the tables collides (so the check could fail); partly if neither happens but no run collides at all, so the no-collision half cannot fail"

  - id: thm3
    label: "Thm. 3"
    figure: null
    short: "d -> 0 from any admissible start (Theorem 3)"
    claim: "d -> 0: the vehicle reaches the target from any admissible start."
    paper: "proof (with e_xT/e_yT != e_xO/e_yO to exclude local minima)"
    verdict: thm3
    select: proposed
    sources: [paper]
    rule: "on the proposed method's runs of the paper tables at the 0.01 s step (the theorem is about its field, in continuous time: [11]'s circles and Table 7's 1 s step are not covered): reproduced if every run reaches P_T and the field's rest point next to P_T is within {equilibrium_tol} m of it under the exact reading; not reproduced otherwise"
