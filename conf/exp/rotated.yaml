# @package _global_
# Beyond the paper: the Table 6 rectangle (the one its ellipse a = 2, b = 1, R_o = 1 stands for:
# half-sides 2/sqrt(2) and 1/sqrt(2) m, Section 3.1) turned by 30 and 60 degrees about its centre.
# The proposed method models it by its minimum-volume enclosing ellipse (mvee, rotated with it),
# the baseline [11] by its smallest enclosing circle; collisions and clearance_world_m are judged
# against the rectangle itself for both.
experiment:
  name: rotated
  title: "Rotated rectangle (Table 6 turned by 30 and 60 deg): MVEE ellipse (proposed) vs enclosing circle ([11])"
  methods: [proposed, baseline]
  figures: [fig_rotated]
  cases:
    - name: rot30
      start: [0.0, 0.0]          # Table 6: P (m)
      target: [8.0, 8.0]         # Table 6: P_T (m)
      obstacles:
        - {type: rectangle, center: [4.0, 4.0], half_width: 1.4142135623730951, half_height: 0.7071067811865476, angle_deg: 30.0, R_o: 1.0}
    - name: rot60
      start: [0.0, 0.0]
      target: [8.0, 8.0]
      obstacles:
        - {type: rectangle, center: [4.0, 4.0], half_width: 1.4142135623730951, half_height: 0.7071067811865476, angle_deg: 60.0, R_o: 1.0}
proposed:
  construction: mvee
baseline:
  construction: min_circle
output:
  figures_dir: results/rotated
