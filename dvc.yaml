# The paper pipeline: Table 1's parameters, one templated stage for the scenario tables, the
# interpretation variants, then the report. `dvc repro` rebuilds only the stages whose sources,
# parameter values or inputs changed. Parameters are the sections of conf/config.yaml (Table 1)
# and the `experiment` section of each conf/exp/<table>.yaml, so `dvc params diff` and
# `dvc exp show` list their values and `dvc exp run -S 'conf/config.yaml:mpc.p=20'` works (the
# stage commands compose the same files through Hydra). Metrics, figures and report are committed
# (cache: false); trajectories (results/<table>/runs) are cached outputs. Commands set
# PYTHONPATH=src so that DVC runs the src/ it tracks (an editable install may point elsewhere,
# and `dvc exp run --temp` runs in a copy). Documentation: docs/dvc.md.
#
# Adding a stage: a new scenario table is one more item under `table.foreach` (and its
# conf/exp/<table>.yaml), its runs in plot_data's cmd and deps, its data plots under `plots:`
# at the end (tests/test_dvc.py checks all three agree). A stage of another kind is a new entry under `stages:` that lists the
# parameter sections it reads under `params:` (conf/config.yaml: [...]; `defaults` is the plant
# choice, and tests/test_dvc.py checks that the params cover every section of the composed config
# the stage's command reads or its outputs record), its compact rows under
# `metrics:` (a directory of small JSON files, one per row; experiments/summary.py), its PNG
# figures under `plots:` and the rest under `outs:`, all with `cache: false` unless the output is
# a large regenerable file.
stages:
  table1:
    cmd: PYTHONPATH=src python -m experiments.run +exp=table1 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
    params:   # params.json prints every section but experiment and output
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, modulation, cbf_qp, marine, experiment, output]
      - conf/exp/table1.yaml: [experiment]
    outs:
      - results/table1/params.json:
          cache: false

  # One stage per scenario table (table@table2 ... table@table7). DVC 3 interpolates only
  # scalars into deps/outs/params (a list item is "Cannot interpolate data of type 'list'"), so
  # each item names its figures in three slots, repeating the last one when a table draws fewer
  # (DVC keeps a repeated output once), and `reads` is the one parameter section that only some
  # tables read (baseline: the tables that run reference [11]'s method; else a section already
  # listed). The figure names must match `experiment.figures` in conf/exp/<table>.yaml
  # (tests/test_dvc.py checks it).
  table:
    foreach:
      table2: {fig_a: fig05, fig_b: fig05, fig_c: fig05, reads: mpc}
      table3: {fig_a: fig06, fig_b: fig07, fig_c: fig07, reads: mpc}
      table4: {fig_a: fig08, fig_b: fig08, fig_c: fig08, reads: mpc}
      table5: {fig_a: fig09, fig_b: fig13, fig_c: fig13, reads: baseline}
      table6: {fig_a: fig10, fig_b: fig11, fig_c: fig12, reads: baseline}
      table7: {fig_a: fig14, fig_b: fig14, fig_c: fig14, reads: baseline}
    do:
      cmd: PYTHONPATH=src python -m experiments.run +exp=${key} output.progress=false output.stability_draws=4
      deps:
        - src/blfmpc
        - experiments/_cli.py
        - experiments/run.py
        - experiments/summary.py
      params:
        - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, proposed, escape,
            experiment, output, '${item.reads}']
        - conf/exp/${key}.yaml: [experiment]
      outs:
        - results/${key}/runs
        - results/${key}/metrics.json:
            cache: false
        - paper_figures/${item.fig_a}.pdf:
            cache: false
        - paper_figures/${item.fig_b}.pdf:
            cache: false
        - paper_figures/${item.fig_c}.pdf:
            cache: false
      metrics:
        - results/${key}/summary:
            cache: false
      plots:
        - paper_figures/${item.fig_a}.png:
            cache: false
        - paper_figures/${item.fig_b}.png:
            cache: false
        - paper_figures/${item.fig_c}.png:
            cache: false

  interpretations:
    cmd: PYTHONPATH=src python -m experiments.interpretations
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/summary.py
      - experiments/interpretations.py
      - conf/exp
      - conf/interpretations.yaml
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, experiment, output]
    outs:
      - results/interpretations/metrics.json:
          cache: false
    metrics:
      - results/interpretations/summary:
          cache: false

  # Beyond the paper: the Table 6 rectangle rotated by 30 and 60 degrees (MVEE ellipse vs
  # enclosing circle); its figure sits next to its metrics in results/rotated/.
  rotated:
    cmd: PYTHONPATH=src python -m experiments.run +exp=rotated output.progress=false output.stability_draws=4
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, experiment, output]
      - conf/exp/rotated.yaml: [experiment]
    outs:
      - results/rotated/runs
      - results/rotated/metrics.json:
          cache: false
      - results/rotated/fig_rotated.pdf:
          cache: false
    metrics:
      - results/rotated/summary:
          cache: false
    plots:
      - results/rotated/fig_rotated.png:
          cache: false

  # Beyond the paper (issue 22, item 8): the Table 6 rectangle turned through the whole half turn,
  # -90..90 degrees every 15 (MVEE ellipse vs enclosing circle); figure next to its metrics.
  rotation_sweep:
    cmd: PYTHONPATH=src python -m experiments.run +exp=rotation_sweep output.progress=false output.stability_draws=4
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, experiment, output]
      - conf/exp/rotation_sweep.yaml: [experiment]
    outs:
      - results/rotation_sweep/runs
      - results/rotation_sweep/metrics.json:
          cache: false
      - results/rotation_sweep/fig_rotation_sweep.pdf:
          cache: false
    metrics:
      - results/rotation_sweep/summary:
          cache: false
    plots:
      - results/rotation_sweep/fig_rotation_sweep.png:
          cache: false

  # The Table 5 trap made robust or not (issue 11): flow lines, K_o,1 and sigma sweeps, readings.
  table5_search:
    cmd: PYTHONPATH=src python -m experiments.table5_search
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/table5_search.py
      - conf/table5_search.yaml
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, proposed, escape,
          experiment, output]
      - conf/exp/table5.yaml: [experiment]
    outs:
      - results/table5_search/metrics.json:
          cache: false
      - paper_figures/table5_search_flow.pdf:
          cache: false
      - paper_figures/table5_search_sweep.pdf:
          cache: false
    plots:
      - paper_figures/table5_search_flow.png:
          cache: false
      - paper_figures/table5_search_sweep.png:
          cache: false

  # Beyond the paper (issue 9): the CI-sized Monte Carlo benchmark, 200 seeded scenarios x 4 arms
  # (ellipse | circle model x MPC | tanh heading). The chunk files are a persistent cached output
  # (a rerun with the same config hash resumes from them; DVC keeps them when the stage reruns);
  # the aggregates, summary, rows per arm and figures are committed.
  benchmark:
    cmd: PYTHONPATH=src python -m experiments.benchmark benchmark=ci output.progress=false benchmark.stability_draws=2
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/benchmark.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, modulation, cbf_qp, marine, output]   # the results id hashes every section but experiment and output
      - conf/benchmark/ci.yaml: [name, seed, n_scenarios, scenarios, generator, arms, admissible_for, compare,
          bootstrap_resamples, chunk_size, out_dir, write_set, figures, gallery, stability_draws, time_budget, plant]
    outs:
      - results/benchmark/chunks:
          persist: true
      - results/benchmark/aggregates.json:
          cache: false
      - results/benchmark/summary.md:
          cache: false
      - results/benchmark/scenarios.json   # 1.3 MB, regenerable: cached, not committed
      - results/benchmark/gallery:
          cache: false
    metrics:
      - results/benchmark/summary:
          cache: false
    plots:
      - results/benchmark/rates_vs_density.png:
          cache: false
      - results/benchmark/paired_differences.png:
          cache: false
      - results/benchmark/reached_by_budget.png:
          cache: false

  # The local-minimum remedies (issue 13) on the CI set: benchmark=ci_remedy (conf/benchmark/
  # ci_remedy.yaml extends ci.yaml) draws the same 200 scenarios and runs the MVEE + MPC arm with
  # field.escape none | vortex | random_walk; REPLICATION.md's remedy verdicts come from it.
  benchmark_remedy:
    cmd: PYTHONPATH=src python -m experiments.benchmark benchmark=ci_remedy output.progress=false benchmark.stability_draws=2
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/benchmark.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, modulation, cbf_qp, marine, output]   # the results id hashes every section but experiment and output
      - conf/benchmark/ci.yaml: [seed, n_scenarios, scenarios, generator, compare, bootstrap_resamples, chunk_size,
          write_set, figures, gallery, stability_draws, time_budget, plant]
      - conf/benchmark/ci_remedy.yaml: [name, arms, admissible_for, out_dir]
    outs:
      - results/benchmark_remedy/chunks:
          persist: true
      - results/benchmark_remedy/aggregates.json:
          cache: false
      - results/benchmark_remedy/summary.md:
          cache: false
      - results/benchmark_remedy/scenarios.json   # the CI set again: cached, not committed
      - results/benchmark_remedy/gallery:
          cache: false
    metrics:
      - results/benchmark_remedy/summary:
          cache: false
    plots:
      - results/benchmark_remedy/rates_vs_density.png:
          cache: false
      - results/benchmark_remedy/paired_differences.png:
          cache: false
      - results/benchmark_remedy/reached_by_budget.png:
          cache: false

  # Beyond the paper (issue 20): the peer guidance laws beside the paper's on the CI set:
  # benchmark=ci_peers (conf/benchmark/ci_peers.yaml extends ci.yaml) draws the same 200 scenarios and
  # runs the 2 x 2 factorial, DS modulation and the CBF-QP filter with both models, and the paper's
  # field with field.goal_factor=2 (Ge & Cui 2000); summary.md holds its paired tests and failure classes.
  benchmark_peers:
    cmd: PYTHONPATH=src python -m experiments.benchmark benchmark=ci_peers output.progress=false benchmark.stability_draws=2
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/benchmark.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, modulation, cbf_qp, marine, output]   # the results id hashes every section but experiment and output
      - conf/benchmark/ci.yaml: [seed, n_scenarios, scenarios, generator, admissible_for, compare, bootstrap_resamples,
          chunk_size, write_set, figures, gallery, stability_draws, time_budget, plant]
      - conf/benchmark/ci_peers.yaml: [name, arms, out_dir]
    outs:
      - results/benchmark_peers/chunks:
          persist: true
      - results/benchmark_peers/aggregates.json:
          cache: false
      - results/benchmark_peers/summary.md:
          cache: false
      - results/benchmark_peers/scenarios.json   # the CI set again: cached, not committed
      - results/benchmark_peers/gallery:
          cache: false
    metrics:
      - results/benchmark_peers/summary:
          cache: false
    plots:
      - results/benchmark_peers/rates_vs_density.png:
          cache: false
      - results/benchmark_peers/paired_differences.png:
          cache: false
      - results/benchmark_peers/reached_by_budget.png:
          cache: false

  # Beyond the paper (issue 21): the benchmark on the 3-DOF Otter hull (plant=marine): 40 sparser scenarios
  # (conf/benchmark/hull.yaml), each method's models built around the hull-grown shapes as in the tables,
  # the paper's arm beside the robust variant (observer, dead-zone inverse, turn limit, goal factor).
  benchmark_hull:
    cmd: PYTHONPATH=src python -m experiments.benchmark benchmark=hull plant=marine sim.t_max=120 output.progress=false benchmark.stability_draws=2
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/benchmark.py
      - experiments/summary.py
      - conf/plant/marine.yaml
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, modulation, cbf_qp, marine, output]   # the results id hashes every section but experiment and output
      - conf/benchmark/ci.yaml: [seed, scenarios, admissible_for, compare, bootstrap_resamples, chunk_size, write_set,
          figures, gallery, stability_draws, time_budget]
      - conf/benchmark/hull.yaml: [name, n_scenarios, generator, arms, out_dir, plant]
    outs:
      - results/benchmark_hull/chunks:
          persist: true
      - results/benchmark_hull/aggregates.json:
          cache: false
      - results/benchmark_hull/summary.md:
          cache: false
      - results/benchmark_hull/scenarios.json   # generated: cached, not committed
      - results/benchmark_hull/gallery:
          cache: false
    metrics:
      - results/benchmark_hull/summary:
          cache: false
    plots:
      - results/benchmark_hull/rates_vs_density.png:
          cache: false
      - results/benchmark_hull/paired_differences.png:
          cache: false
      - results/benchmark_hull/reached_by_budget.png:
          cache: false

  # Beyond the paper (issue 13): Table 5 with the local-minimum remedies of blfmpc.guidance.escape.
  table5_escape:
    cmd: PYTHONPATH=src python -m experiments.run +exp=table5_escape output.progress=false output.stability_draws=4
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/summary.py
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, experiment, output]
      - conf/exp/table5.yaml: [experiment]
      - conf/exp/table5_escape.yaml: [experiment, sim]
    outs:
      - results/table5_escape/runs
      - results/table5_escape/metrics.json:
          cache: false
      - paper_figures/fig_escape.pdf:
          cache: false
    metrics:
      - results/table5_escape/summary:
          cache: false
    plots:
      - paper_figures/fig_escape.png:
          cache: false

  # Beyond the paper (issue 12): Tables 4-6 on the 3-DOF Otter USV under current and dead zones
  # (conf/exp/marine.yaml's grid, experiments/marine.py); figures next to its metrics.
  marine:
    cmd: PYTHONPATH=src python -m experiments.marine output.progress=false output.stability_draws=2
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/marine.py
      - conf/exp/table4.yaml
      - conf/exp/table5.yaml
      - conf/exp/table6.yaml
      - conf/plant/marine.yaml
    params:
      - conf/config.yaml: [defaults, vehicle, speed, heading, field, obstacle, mpc, sim, metrics, baseline, proposed,
          escape, marine, output]
      - conf/exp/marine.yaml: [experiment, sim]
    outs:
      - results/marine/metrics.json:
          cache: false
      - results/marine/fig_marine_traj.pdf:
          cache: false
      - results/marine/fig_marine_success.pdf:
          cache: false
    metrics:
      - results/marine/summary:
          cache: false
    plots:
      - results/marine/fig_marine_traj.png:
          cache: false
      - results/marine/fig_marine_success.png:
          cache: false

  plot_data:
    cmd: PYTHONPATH=src python -m experiments.plot_data table2 table3 table4 table5 table6 table7
    deps:
      - experiments/plot_data.py
      - results/table2/runs
      - results/table3/runs
      - results/table4/runs
      - results/table5/runs
      - results/table6/runs
      - results/table7/runs
    outs:
      - results/plots:
          cache: false

  # The report also rewrites the summary blocks (between the summary markers) of README.md (a short
  # list) and docs/index.md (the paragraph of REPLICATION.md); neither is declared an output (dvc
  # would delete it before the stage runs); tests/test_report.py checks that both blocks match.
  report:
    cmd: PYTHONPATH=src python -m experiments.report
    deps:
      - src/blfmpc
      - experiments/report.py
      - conf/claims.yaml
      - conf/interpretations.yaml
      - conf/table5_search.yaml
      - results/table2/metrics.json
      - results/table3/metrics.json
      - results/table4/metrics.json
      - results/table5/metrics.json
      - results/table6/metrics.json
      - results/table7/metrics.json
      - results/interpretations/metrics.json
      - results/table5_search/metrics.json
      - results/rotation_sweep/metrics.json
      - results/benchmark/aggregates.json
      - results/benchmark_remedy/aggregates.json
      - results/benchmark_peers/aggregates.json
      - experiments/benchmark_report.py
      - src/blfmpc/analysis/benchmark_claims.py
      - results/table5_escape/metrics.json
      - results/table5_escape/timing.json
      - experiments/report_escape.py
      - experiments/report_marine.py
      - src/blfmpc/pipeline/report_marine.py
      - results/marine/metrics.json
    params:
      - conf/config.yaml: [speed, sim]
    outs:
      - REPLICATION.md:
          cache: false

# Data plots: thinned trajectories (experiments/plot_data.py), committed so that they show in a
# fresh clone. The paper figures are the image plots declared by the table stages above.
plots:
  - table2_paths:
      template: scatter
      title: "Table 2: paths"
      x: x
      y:
        results/plots/table2/case1__proposed__exact.csv: y
        results/plots/table2/case2__proposed__exact.csv: y
      x_label: x (m)
      y_label: y (m)
  - table2_omega:
      template: linear
      title: "Table 2: angular velocity"
      x: t
      y:
        results/plots/table2/case1__proposed__exact.csv: omega
        results/plots/table2/case2__proposed__exact.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
  - table3_paths:
      template: scatter
      title: "Table 3: paths"
      x: x
      y:
        results/plots/table3/case1__proposed__exact.csv: y
        results/plots/table3/case1__proposed_unconstrained__exact.csv: y
      x_label: x (m)
      y_label: y (m)
  - table3_omega:
      template: linear
      title: "Table 3: angular velocity"
      x: t
      y:
        results/plots/table3/case1__proposed__exact.csv: omega
        results/plots/table3/case1__proposed_unconstrained__exact.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
  - table4_paths:
      template: scatter
      title: "Table 4: paths"
      x: x
      y:
        results/plots/table4/case1__proposed__exact.csv: y
      x_label: x (m)
      y_label: y (m)
  - table4_omega:
      template: linear
      title: "Table 4: angular velocity"
      x: t
      y:
        results/plots/table4/case1__proposed__exact.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
  - table5_paths:
      template: scatter
      title: "Table 5: paths"
      x: x
      y:
        results/plots/table5/case1__baseline__exact.csv: y
        results/plots/table5/case1__baseline__printed.csv: y
        results/plots/table5/case1__proposed__exact.csv: y
        results/plots/table5/case1__proposed__printed.csv: y
      x_label: x (m)
      y_label: y (m)
  - table5_omega:
      template: linear
      title: "Table 5: angular velocity"
      x: t
      y:
        results/plots/table5/case1__baseline__exact.csv: omega
        results/plots/table5/case1__baseline__printed.csv: omega
        results/plots/table5/case1__proposed__exact.csv: omega
        results/plots/table5/case1__proposed__printed.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
  - table6_paths:
      template: scatter
      title: "Table 6: paths"
      x: x
      y:
        results/plots/table6/case1__baseline__exact.csv: y
        results/plots/table6/case1__proposed__exact.csv: y
      x_label: x (m)
      y_label: y (m)
  - table6_omega:
      template: linear
      title: "Table 6: angular velocity"
      x: t
      y:
        results/plots/table6/case1__baseline__exact.csv: omega
        results/plots/table6/case1__proposed__exact.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
  - table7_paths:
      template: scatter
      title: "Table 7: paths"
      x: x
      y:
        results/plots/table7/case1__baseline__exact.csv: y
        results/plots/table7/case1__proposed__exact.csv: y
        results/plots/table7/case2__baseline__exact.csv: y
        results/plots/table7/case2__proposed__exact.csv: y
      x_label: x (m)
      y_label: y (m)
  - table7_omega:
      template: linear
      title: "Table 7: angular velocity"
      x: t
      y:
        results/plots/table7/case1__baseline__exact.csv: omega
        results/plots/table7/case1__proposed__exact.csv: omega
        results/plots/table7/case2__baseline__exact.csv: omega
        results/plots/table7/case2__proposed__exact.csv: omega
      x_label: t (s)
      y_label: omega (rad/s)
