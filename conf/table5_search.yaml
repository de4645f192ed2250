# Table 5's trap, made robust or not (issue 11, item 6): python -m experiments.table5_search
# Every run is Table 5's scenario (conf/exp/table5.yaml), proposed method, under both Eq. (11)
# readings, changed in one respect at a time. Nothing here is tuned: each value listed is run
# and reported, whatever it gives. Outputs: results/table5_search/metrics.json and
# paper_figures/table5_search_{flow,sweep}.{png,pdf}.
base: table5
method: proposed
readings: [exact, printed]

# The flow line dp/ds = g / |g| (blfmpc.sim.flowline.flow_line): an ideal heading tracker.
flow:
  goal_tol: 0.05     # m, as sim.goal_tol
  g_tol: 1.0e-3      # |g| below this ends the line at a rest point of the field
  s_max: 60.0        # m of arc length (4.5 x the straight distance P -> P_T)
  max_step: 0.05     # m

# One-at-a-time sweeps around Table 5's values.
sweeps:
  K_o1:              # obstacle 1's gain K_o,1 (Table 5: 100); every integer in [start, stop]
    obstacle: 0
    start: 60
    stop: 110
  sigma:             # each obstacle's sigma_i, as Table 5's value times each factor (others as Table 5)
    factors: [0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2, 1.3, 1.4, 1.5]

# Other readings of Eq. (3)-(4) and Table 5 a reader may suspect. transform names a change of
# the obstacles (blfmpc.pipeline.table5_search, TRANSFORMS); overrides are Hydra overrides.
stability:           # issue 18: closed loops rerun from the start moved by a few ulps (blfmpc.analysis.stability):
  draws: 4           # every alternative, and these sweep points (the whole sweep would cost 1 + draws times the stage)
  K_o1: [60, 70, 80, 90, 100, 110]
  sigma_factors: [0.5, 1.0, 1.5]

alternatives:
  - key: as_printed
    name: "as printed"
    what: "Table 5 and Eqs. (3)-(4) as printed (our reading)"
    why: "The reference every other row changes one thing of."
    contradicts_text: false
    transform: none
    overrides: []
  - key: sigma_std
    name: "sigma as a standard deviation"
    what: "sigma as a standard deviation: exp(-(d_e - R_o) / (2 sigma^2)), i.e. Eq. (4)'s sigma replaced by 2 sigma^2"
    why: "Weak: 'Gaussian' suggests a variance form, but Eq. (4) prints sigma in the denominator alone and d_e is already quadratic in position, so 2 sigma^2 has no source in the text."
    contradicts_text: true
    transform: sigma_std
    overrides: []
  - key: table1_gains
    name: "Table 1's gains for every obstacle"
    what: "Table 1's K_o = 80 and sigma = 0.25 for every obstacle instead of Table 5's per-obstacle values"
    why: "Not defensible as a reading: Table 5 lists K_o,i and sigma_i per obstacle, which only make sense if they replace Table 1's defaults; run to show how much the per-obstacle values matter."
    contradicts_text: true
    transform: table1_gains
    overrides: []
  - key: conic
    name: "conic attractive term"
    what: "attractive term conic, r_o d, instead of Eq. (4)'s quadratic r_o d^2 / 2 (field.attractive=conic)"
    why: "Not the paper's: Eq. (4) prints d^2 and Eq. (11)'s attractive terms r_o e_xT, r_o e_yT are its gradient; the conic form is a common choice elsewhere that a reader might assume."
    contradicts_text: true
    transform: none
    overrides: [field.attractive=conic]
  - key: ab_swapped
    name: "a and b swapped"
    what: "a and b swapped (a along y, b along x)"
    why: "Weak: Eq. (3) divides e_x by a and e_y by b and Section 3.1 builds a from the rectangle's x half-side; only a reader who mislabels Table 5's columns arrives here."
    contradicts_text: true
    transform: ab_swapped
    overrides: []
  - key: de_inverse
    name: "a, b as multipliers in d_e"
    what: "d_e read as a^2 e_x^2 + b^2 e_y^2 (semi-axes 1/a, 1/b)"
    why: "Not defensible: Eq. (3) divides by a^2 and b^2, and Section 3.1's sqrt(2) construction makes a, b lengths in metres; as multipliers the safety ellipses would be smaller than the obstacles they stand for."
    contradicts_text: true
    transform: de_inverse
    overrides: []
  # Issue 22, item 7: radicals lost in extraction. In the extracted Table 5 exactly the cells a_1,
  # a_2, a_4, b_1, b_2, b_4 (and sigma_1..3) carry the leading space that marks a math-typeset cell,
  # while a_3 = 1, b_3 = 2, the K_o cells and Tables 6-7 do not: consistent with a square root
  # dropped from each of those cells. `radicals` lists, per parameter, the obstacles (1-4) whose
  # printed value is read as its square root. The first row is that reading for a and b; the
  # other three are its knife edges (radicals on sigma_1..3 too; on a only; on b only). None of
  # them changes a verdict unless the PDF settles the cells.
  - key: radicals_ab
    name: "radicals on a and b"
    what: "a = (sqrt 2, sqrt 2, 1, sqrt 3), b = (sqrt 3, 1, 2, sqrt 2), sigma as printed"
    why: "Plausible extraction loss: exactly these six cells carry the leading space of math-typeset cells in the extracted Table 5, a_3, b_3, the K_o cells and Tables 6-7 do not; only the PDF can settle it."
    contradicts_text: false
    transform: radicals
    radicals: {a: [1, 2, 4], b: [1, 2, 4]}
    overrides: []
  - key: radicals_ab_sigma
    name: "radicals on a, b and sigma_1..3"
    what: "as 'radicals on a and b', and sigma_1..3 = sqrt(0.25), sqrt(0.25), sqrt(0.36) = 0.5, 0.5, 0.6"
    why: "Knife edge of the radical reading: sigma_1..3 carry the same leading space, so a reader who restores radicals there too arrives here."
    contradicts_text: false
    transform: radicals
    radicals: {a: [1, 2, 4], b: [1, 2, 4], sigma: [1, 2, 3]}
    overrides: []
  - key: radicals_a
    name: "radicals on a only"
    what: "a = (sqrt 2, sqrt 2, 1, sqrt 3), b and sigma as printed"
    why: "Knife edge of the radical reading: the radicals restored on the a column only."
    contradicts_text: false
    transform: radicals
    radicals: {a: [1, 2, 4]}
    overrides: []
  - key: radicals_b
    name: "radicals on b only"
    what: "b = (sqrt 3, 1, 2, sqrt 2), a and sigma as printed"
    why: "Knife edge of the radical reading: the radicals restored on the b column only."
    contradicts_text: false
    transform: radicals
    radicals: {b: [1, 2, 4]}
    overrides: []
