# @package _global_
# Table 4 -> Figure 8: trajectory around a single elliptical obstacle.
experiment:
  name: table4
  title: "Table 4 / Figure 8: single obstacle"
  methods: [proposed]
  figures: [fig08]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 4: P (m)
      target: [5.0, 6.0]         # Table 4: P_T (m)
      obstacles:
        - {center: [3.0, 3.0], a: 2.0, b: 1.0, R_o: 1.0}   # Table 4: P_o, R_o; a = 2, b = 1 "as in the previous section"
