# @package _global_
# Table 6 -> Figures 10, 11, 12: equivalent ellipse (proposed) vs equivalent circle ([11]) around
# the physical rectangle that the ellipse a = 2, b = 1, R_o = 1 stands for.
experiment:
  name: table6
  title: "Table 6 / Figures 10-12: equivalent ellipse vs equivalent circle, proposed vs [11]"
  methods: [proposed, baseline]
  figures: [fig10, fig11, fig12]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 6: P (m)
      target: [8.0, 8.0]         # Table 6: P_T (m)
      obstacles:
        - {center: [4.0, 4.0], a: 2.0, b: 1.0, R_o: 1.0}   # Table 6: P_o, a, b, R_o
