# @package _global_
# Table 7 -> Figure 14: S over time with the simulation step raised to 1 s, two cases, proposed vs [11].
# Reading: the 1 s step applies to everything (integration and both controllers' updates);
# the alternative "1 s controller sample over a 0.01 s integration" is
#   python -m experiments.run +exp=table7 sim.dt=0.01 sim.control_dt=1.0
experiment:
  name: table7
  title: "Table 7 / Figure 14: S at a 1 s step, two cases, proposed vs [11]"
  methods: [proposed, baseline]
  figures: [fig14]
  cases:
    - name: case1
      start: [0.0, 0.0]          # Table 7, Case 1: P (m)
      target: [8.0, 8.0]         # Table 7, Case 1: P_T (m)
      obstacles:
        - {center: [4.0, 4.0], a: 2.0, b: 1.0}   # Table 7, Case 1: P_o, a, b
    - name: case2
      start: [0.0, 0.0]          # Table 7, Case 2: P (m)
      target: [14.0, 12.0]       # Table 7, Case 2: P_T (m)
      obstacles:
        - {center: [4.0, 5.0], a: 1.0, b: 3.0}   # Table 7, Case 2: P_o, a, b
sim:
  dt: 1.0                        # Section 4.2.2 / Table 7: step 1 s
  t_max: 200.0                   # s, longer horizon for the coarse step
