# The CI-sized benchmark (issue 9): 200 seeded scenarios x 4 arms (the 2 x 2 factorial).
# The local-minimum remedy arms (issue 13) run on the same 200 scenarios in benchmark=ci_remedy.
#   python -m experiments.benchmark                      # = benchmark=ci
#   python -m experiments.benchmark benchmark.scenarios=path/to/set.json   # a given set instead
# Every value is checked by blfmpc.pipeline.benchmark.spec.BenchSpec (one-line errors, exit 2).
name: ci
seed: 20240611            # integer; scenario i is drawn from SeedSequence(seed, spawn_key=(i,)); also seeds the bootstrap
n_scenarios: 200
scenarios: null           # path to a JSON scenario set (README, "Benchmark"); null = generate
generator:                # blfmpc.geometry.scenarios.GeneratorSpec (not in the paper; our choices)
  field: [12.0, 12.0]     # m: width, height; obstacles lie inside
  level_kind: coverage    # coverage: levels are fractions of the field's area | count: numbers of obstacles
  levels: [0.05, 0.10, 0.15, 0.20]   # scenario i gets levels[i mod 4]
  size: [0.4, 1.0]        # m: range of an obstacle's area-equivalent radius sqrt(area / pi)
  p_rectangle: 0.5        # rectangles (log-uniform aspect, uniform rotation), else random convex polygons
  aspect: [1.0, 4.0]      # rectangle long / short side
  polygon_vertices: [5, 8]  # points whose convex hull makes a random polygon
  min_gap: 0.4            # m between two obstacles
  margin: 0.5             # m: start and target at least this far from the field's edge
  start_strip: 1.5        # m: start in the left strip, target in the right strip of this width
  heading: uniform        # psi0 uniform in (-pi, pi] | toward_target (+ uniform jitter)
  heading_jitter: 0.0     # rad, toward_target only
  safety_margin: 0.2      # m: start/target also kept this far from the physical shapes
  model_margin: 1.0       # start/target also need d_e > R_o (1 + model_margin) for every arm's model (README, "Benchmark")
  max_attempts: 3000      # obstacle draws per scenario before it is redrawn
  max_redraws: 5
arms:                     # obstacle model x heading law; more arms plug in here (override the list on the command line:
                          #   'benchmark.arms=[{name: e, construction: mvee, controller: proposed}]')
  # construction: a name of blfmpc.geometry.obstacles.CONSTRUCTIONS; controller: of blfmpc.guidance.controllers.CONTROLLERS;
  # overrides: Hydra-style key=value strings applied to conf/config.yaml for this arm only
  - {name: ellipse_mpc, construction: mvee, controller: proposed, overrides: []}
  - {name: circle_mpc, construction: min_circle, controller: proposed, overrides: []}
  - {name: ellipse_tanh, construction: mvee, controller: baseline, overrides: []}
  - {name: circle_tanh, construction: min_circle, controller: baseline, overrides: []}
  # an escape-remedy arm is one more entry (conf/benchmark/ci_remedy.yaml), e.g.
  # - {name: ellipse_mpc_vortex, construction: mvee, controller: proposed, overrides: [field.escape=vortex]}
admissible_for: []        # constructions besides the arms' whose models a start/target must stay out of (the
                          # generator's rejection rule and a given set's check; benchmark=ci_remedy names
                          # min_circle, so it draws the same scenarios as this benchmark)
compare:                  # metrics of the paired comparisons and which direction is better
  path_ratio: lower
  clearance_world_m: lower   # the ellipse-vs-circle claim is about conservatism: closer is less conservative
  S_rest: lower
  tv_omega: lower
  time_outside_omega: lower
bootstrap_resamples: 2000
plant: null               # the plant.name this set needs (null: any; hull.yaml: marine); another plant is refused
time_budget: null         # null: every run gets sim.t_max | {floor: s, factor: x, v_ref: m/s or null (the arm's speed.v_max)}:
                          # t_max = max(floor, factor x L* / v_ref) per scenario, recorded per run (issue 20)
stability_draws: 0        # reruns of every run from starts/targets moved by a few ulps (issue 18; the dvc stages pass 2):
                          # aggregates.json then holds a stability block (ranges of every rate and statistic)
chunk_size: 5             # scenarios per job (one Parquet file each); small chunks balance 2 workers
executor: local           # local: joblib process pool | slurm: submitit job array
workers: 2                # local pool size
slurm:
  partition: null         # null: the cluster's default
  time_min: 30            # per array task
  mem_gb: 2
  array_parallelism: 64
  cluster: slurm          # submitit AutoExecutor cluster: slurm | local | debug (local/debug: the CI test of this path)
out_dir: results/benchmark
write_set: true           # also write the generated set as <out_dir>/scenarios.json
figures: true
gallery:
  per_arm: 2              # worst cases per arm drawn (PNG) and animated (GIF)
  frames: 40
  dpi: 60
