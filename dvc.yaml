# The paper pipeline: one stage per table, the interpretation variants, then the report.
# `dvc repro` rebuilds only the stages whose sources, configs or inputs changed.
# Metrics and figures are committed (cache: false); trajectories are cached outputs.
stages:
  table1:
    cmd: python -m experiments.run +exp=table1 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table1.yaml
    outs:
      - results/table1/params.json:
          cache: false
  table2:
    cmd: python -m experiments.run +exp=table2 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table2.yaml
    outs:
      - results/table2/runs
      - paper_figures/fig05.png:
          cache: false
      - paper_figures/fig05.pdf:
          cache: false
    metrics:
      - results/table2/metrics.json:
          cache: false
  table3:
    cmd: python -m experiments.run +exp=table3 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table3.yaml
    outs:
      - results/table3/runs
      - paper_figures/fig06.png:
          cache: false
      - paper_figures/fig06.pdf:
          cache: false
      - paper_figures/fig07.png:
          cache: false
      - paper_figures/fig07.pdf:
          cache: false
    metrics:
      - results/table3/metrics.json:
          cache: false
  table4:
    cmd: python -m experiments.run +exp=table4 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table4.yaml
    outs:
      - results/table4/runs
      - paper_figures/fig08.png:
          cache: false
      - paper_figures/fig08.pdf:
          cache: false
    metrics:
      - results/table4/metrics.json:
          cache: false
  table5:
    cmd: python -m experiments.run +exp=table5 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table5.yaml
    outs:
      - results/table5/runs
      - paper_figures/fig09.png:
          cache: false
      - paper_figures/fig09.pdf:
          cache: false
      - paper_figures/fig13.png:
          cache: false
      - paper_figures/fig13.pdf:
          cache: false
    metrics:
      - results/table5/metrics.json:
          cache: false
  table6:
    cmd: python -m experiments.run +exp=table6 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table6.yaml
    outs:
      - results/table6/runs
      - paper_figures/fig10.png:
          cache: false
      - paper_figures/fig10.pdf:
          cache: false
      - paper_figures/fig11.png:
          cache: false
      - paper_figures/fig11.pdf:
          cache: false
      - paper_figures/fig12.png:
          cache: false
      - paper_figures/fig12.pdf:
          cache: false
    metrics:
      - results/table6/metrics.json:
          cache: false
  table7:
    cmd: python -m experiments.run +exp=table7 output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/table7.yaml
    outs:
      - results/table7/runs
      - paper_figures/fig14.png:
          cache: false
      - paper_figures/fig14.pdf:
          cache: false
    metrics:
      - results/table7/metrics.json:
          cache: false
  interpretations:
    cmd: python -m experiments.interpretations
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp
      - conf/interpretations.yaml
      - experiments/interpretations.py
    metrics:
      - results/interpretations/metrics.json:
          cache: false
  table5_search:
    cmd: python -m experiments.table5_search
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - experiments/table5_search.py
      - conf/config.yaml
      - conf/exp/table5.yaml
      - conf/table5_search.yaml
    outs:
      - paper_figures/table5_search_flow.png:
          cache: false
      - paper_figures/table5_search_flow.pdf:
          cache: false
      - paper_figures/table5_search_sweep.png:
          cache: false
      - paper_figures/table5_search_sweep.pdf:
          cache: false
    metrics:
      - results/table5_search/metrics.json:
          cache: false
  # The report also rewrites README.md's summary block (between the summary markers); README.md
  # is not declared an output (dvc would delete it before the stage runs); tests/test_report.py
  # checks that the block matches.
  report:
    cmd: python -m experiments.report
    deps:
      - experiments/report.py
      - conf/config.yaml
      - conf/claims.yaml
      - conf/interpretations.yaml
      - conf/table5_search.yaml
      - results/table5_search/metrics.json
      - results/table2/metrics.json
      - results/table3/metrics.json
      - results/table4/metrics.json
      - results/table5/metrics.json
      - results/table6/metrics.json
      - results/table7/metrics.json
      - results/interpretations/metrics.json
    outs:
      - REPLICATION.md:
          cache: false
  rotated:
    cmd: python -m experiments.run +exp=rotated output.progress=false
    deps:
      - src/blfmpc
      - experiments/_cli.py
      - experiments/run.py
      - conf/config.yaml
      - conf/exp/rotated.yaml
    outs:
      - results/rotated/runs
      - results/rotated/fig_rotated.png:
          cache: false
      - results/rotated/fig_rotated.pdf:
          cache: false
    metrics:
      - results/rotated/metrics.json:
          cache: false
