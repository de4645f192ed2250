# @package _global_
# Table 3 -> Figures 6 and 7: MPC without (a) and with (b) the Section 4.1.2 constraints.
experiment:
  name: table3
  title: "Table 3 / Figures 6-7: MPC without and with constraints"
  methods: [proposed_unconstrained, proposed]
  figures: [fig06, fig07]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 3: P (m)
      target: [4.0, 5.0]         # Table 3: P_T (m)
      obstacles:
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, R_o: 1.0}   # Table 3: P_o, R_o; a = 2, b = 1 as in Section 4.1.1
