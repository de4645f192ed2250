# @package _global_
# Table 5 -> Figure 9 (trajectory, four obstacles) and Figure 13 (S over time, proposed vs [11]).
# Run under both readings of Eq. (11), which the paper leaves open.
experiment:
  name: table5
  title: "Table 5 / Figures 9 and 13: four obstacles, proposed vs [11]"
  methods: [proposed, baseline]
  readings: [exact, printed]      # both, whatever field.reading says
  figures: [fig09, fig13]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 5: P (m)
      target: [9.0, 10.0]        # Table 5: P_T (m)
      obstacles:
        - {center: [8.0, 2.0], a: 2.0, b: 3.0, K_o: 100.0, sigma: 0.25, R_o: 1.0}  # Table 5: P_O,1, a_1, b_1, K_o,1, sigma_1, R_O,1
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, K_o: 80.0, sigma: 0.25, R_o: 1.0}   # Table 5: P_O,2, a_2, b_2, K_o,2, sigma_2, R_O,2
        - {center: [6.0, 7.0], a: 1.0, b: 2.0, K_o: 80.0, sigma: 0.36, R_o: 1.0}   # Table 5: P_O,3, a_3, b_3, K_o,3, sigma_3, R_O,3
        - {center: [10.0, 6.0], a: 3.0, b: 2.0, K_o: 50.0, sigma: 0.49, R_o: 1.0}  # Table 5: P_O,4, a_4, b_4, K_o,4, sigma_4, R_O,4
