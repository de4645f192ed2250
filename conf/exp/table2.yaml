# @package _global_
# Table 2 -> Figure 5: heading, desired heading and error under the MPC, two cases.
experiment:
  name: table2
  title: "Table 2 / Figure 5: MPC heading tracking, two cases"
  methods: [proposed]
  figures: [fig05]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 2, Case 1: P (m)
      target: [4.0, 5.0]         # Table 2, Case 1: P_T (m)
      obstacles:
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, R_o: 1.0}   # Table 2, Case 1: P_o, R_o; Section 4.1.1: a = 2, b = 1
    - name: case2
      start: [7.0, 2.0]          # Table 2, Case 2: P (m)
      target: [0.0, 6.0]         # Table 2, Case 2: P_T (m)
      obstacles:
        - {center: [4.0, 4.0], a: 2.0, b: 1.0, R_o: 1.0}   # Table 2, Case 2: P_o, R_o; a = 2, b = 1
