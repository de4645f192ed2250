"""The DVC interface (docs/dvc.md, "Experiments with DVC"): the templated table stages name exactly the
figures their configs draw, the compact metrics rows match the full metrics and print as a table
of a few columns, params are tracked, the thinned plot data keep the rows they say, the plots
page shows every figure in a browser, and `dvc exp run -S` in a fresh clone changes the metrics
exactly as the same Hydra override on the command line does."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from blfmpc.pipeline.interpretations import load_choices
from blfmpc.pipeline.plot_data import thin
from blfmpc.pipeline.summary import COLUMNS, run_row, table_row

ROOT = Path(__file__).resolve().parent.parent
# This interpreter's own dvc (its venv's bin/) before one on PATH: a venv that is not activated still
# tests the dvc it installed, and the stage commands' `python` is this interpreter (see _env).
_BIN = Path(sys.executable).parent
DVC = str(_BIN / "dvc") if (_BIN / "dvc").exists() else shutil.which("dvc")
needs_dvc = pytest.mark.skipif(DVC is None, reason="dvc is neither next to this python nor on PATH")
PIPELINE = yaml.safe_load((ROOT / "dvc.yaml").read_text())
ITEMS = PIPELINE["stages"]["table"]["foreach"]
DVC_PAGE = (ROOT / "docs" / "dvc.md").read_text()


def _exp(table: str) -> dict:
    return yaml.safe_load((ROOT / "conf" / "exp" / f"{table}.yaml").read_text())["experiment"]


def _metrics(table: str) -> dict:
    return json.loads((ROOT / "results" / table / "metrics.json").read_text())["runs"]


def _env(env=None) -> dict:
    """``env`` (default: this process's) with this interpreter's bin/ first on PATH, so that the
    stage commands' ``python`` is the one running the tests, not whatever PATH finds first."""
    env = dict(os.environ if env is None else env)
    env["PATH"] = os.pathsep.join([str(_BIN), env.get("PATH", "")])
    return env


def _dvc(*args, cwd=ROOT, env=None) -> str:
    out = subprocess.run([DVC, *args], cwd=cwd, env=_env(env), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"dvc {' '.join(args)} failed:\n{out.stdout}\n{out.stderr}"
    return out.stdout


# -- pipeline structure -------------------------------------------------------------------------

def test_every_scenario_table_is_an_item_of_the_table_template():
    tables = sorted(p.stem for p in (ROOT / "conf" / "exp").glob("table*.yaml")
                    if p.stem[5:].isdigit() and _exp(p.stem).get("cases"))   # the paper's tables
    assert sorted(ITEMS) == tables
    assert "table1" in PIPELINE["stages"] and not _exp("table1").get("cases")


@pytest.mark.parametrize("table", sorted(ITEMS))
def test_template_item_names_exactly_the_tables_figures_and_sections(table):
    item = ITEMS[table]
    assert {item["fig_a"], item["fig_b"], item["fig_c"]} == set(_exp(table)["figures"])
    runs_baseline = "baseline" in _exp(table).get("methods", ["proposed"])
    assert (item["reads"] == "baseline") == runs_baseline


def test_plot_data_stage_reads_every_table_it_plots():
    stage = PIPELINE["stages"]["plot_data"]
    assert stage["cmd"].split()[4:] == sorted(ITEMS)
    assert {f"results/{t}/runs" for t in ITEMS} <= set(stage["deps"])
    plotted = {f for p in PIPELINE["plots"] for spec in p.values() for f in spec["y"]}
    expected = {f"results/plots/{t}/{rid}.csv" for t in ITEMS for rid in _metrics(t)}
    assert plotted == expected   # exact: file names


# -- compact metrics ----------------------------------------------------------------------------

@pytest.mark.parametrize("table", sorted(ITEMS))
def test_summary_rows_repeat_the_committed_metrics(table):
    runs = _metrics(table)
    rows = {p.stem: json.loads(p.read_text()) for p in (ROOT / "results" / table / "summary").glob("*.json")}
    assert set(rows) == set(runs)
    for rid, m in runs.items():
        row = rows[rid]
        assert set(row) <= set(COLUMNS)
        assert row["status"] == m["status"]
        assert row.get("t_goal_s") == m["time_to_goal"]
        assert row["path_m"] == m["path_length"]
        assert row["clear_m"] == m.get("clearance_world_m", m.get("clearance_rect_m"))
        assert row["max_omega"] == m["max_abs_omega"] and row["fallbacks"] == m["mpc_fallbacks"]
        assert row.get("S_rest") == m["S_rest"]


def test_interpretation_rows_cover_every_variant_and_table():
    expected = {f"{c['key']}/{re.sub(r'[^A-Za-z0-9_.=-]+', '-', str(v))}/{t}"
                for c in load_choices() for v in c["variants"] for t in c["tables"]}
    base = ROOT / "results" / "interpretations" / "summary"
    found = {str(p.relative_to(base).with_suffix("")) for p in base.rglob("*.json")}
    assert found == expected   # exact: file names


def test_variant_row_is_the_worst_case_over_its_runs():
    def m(status, t, path, clr, w, s, fb):
        return {"status": status, "time_to_goal": t, "path_length": path, "clearance_rect_m": clr,
                "max_abs_omega": w, "S_rest": s, "mpc_fallbacks": fb}
    runs = {"a": m("reached", 30.0, 10.0, 0.5, 3.0, 1.2, 2),
            "b": m("stalled", None, 12.0, 0.4, 2.0, None, 1),
            "c": m("reached", 31.5, 9.0, 0.6, 4.5, 1.1, 0)}
    assert table_row(runs) == {"status": "reached 2/3, stalled 1/3", "t_goal_s": 31.5, "path_m": 12.0,
                               "clear_m": 0.4, "max_omega": 4.5, "S_rest": 1.2, "fallbacks": 3}


def _metrics_table(*targets):
    """The table `dvc metrics show [targets]` prints, as rows of cells (DVC's Python API, in process:
    dvc.compare.metrics_table is what the command renders)."""
    pytest.importorskip("dvc")
    from dvc.compare import metrics_table
    from dvc.repo import Repo
    from dvc.repo.metrics.show import to_relpath

    with Repo(str(ROOT)) as repo:
        shown = repo.metrics.show(list(targets) or None)
        shown = {k: to_relpath(repo.fs, repo.root_dir, v) for k, v in shown.items()}
    table = metrics_table(shown, precision=5, round_digits=True)
    return table.keys(), {row[0]: row for row in table}


# DVC's Repo on the checkout (its .dvc/tmp index and locks): one worker, one at a time under pytest-xdist
on_the_checkout = pytest.mark.xdist_group("dvc_checkout")


@on_the_checkout
def test_dvc_metrics_show_is_a_table_of_a_few_columns():
    header, rows = _metrics_table()
    assert {f"results/{t}/summary/{rid}.json" for t in ITEMS for rid in _metrics(t)} <= set(rows)
    assert not any(path.endswith("metrics.json") for path in rows)
    assert header == ["Path", *sorted(COLUMNS)]  # one row per file, seven columns: fits a terminal


@on_the_checkout
def test_params_are_table1_values_from_conf():
    pytest.importorskip("dvc")
    from dvc.repo import Repo

    with Repo(str(ROOT)) as repo:
        (params,) = (rev["data"] for rev in repo.params.show().values())
    cfg = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())
    base = params["conf/config.yaml"]["data"]
    assert base["mpc"]["p"] == cfg["mpc"]["p"] == 10
    assert base["obstacle"] == cfg["obstacle"] and base["baseline"] == cfg["baseline"]
    assert params["conf/exp/table5.yaml"]["data"]["experiment"]["methods"] == _exp("table5")["methods"]


@on_the_checkout
def test_docs_metrics_excerpt_is_what_dvc_prints():
    section = DVC_PAGE
    for cmd in ("$ dvc metrics show", "$ dvc params diff", "$ dvc plots show", "$ dvc exp show", "$ dvc exp diff",
                "-S 'conf/config.yaml:mpc.p=20'"):
        assert cmd in section, cmd
    block = re.search(r"```text\n(.*?)```", section, re.S).group(1)
    quoted = {line.split()[0]: line.split() for line in block.splitlines() if line.startswith("results/")}
    assert len(quoted) >= 6
    _, rows = _metrics_table("results/table2/summary", "results/table5/summary",
                             "results/interpretations/summary/eq11_reading")
    for path, tokens in quoted.items():
        assert " ".join(rows[path]).split() == tokens, path


# -- plot data ----------------------------------------------------------------------------------

def test_thin_keeps_the_first_row_of_every_step_and_the_last():
    t = np.round(np.arange(0.0, 0.23, 0.01), 10)
    frame = pd.DataFrame({"t": t, "x": t, "y": -t, "omega": 2 * t, "v": t})
    kept = thin(frame)
    assert list(kept.columns) == ["t", "x", "y", "omega"]
    np.testing.assert_allclose(kept["t"], [0.0, 0.05, 0.10, 0.15, 0.20, 0.22])
    coarse = pd.DataFrame({"t": [0.0, 1.0, 2.0], "x": 0.0, "y": 0.0, "omega": 0.0})
    assert len(thin(coarse)) == 3  # a 1 s step keeps every row


# -- slow: a browser, and an experiment in a fresh clone --------------------------------------

_IMG_CHECK = """<script>
window.addEventListener("load", function () {
  var pre = document.createElement("pre"); pre.id = "imgcheck";
  pre.textContent = Array.from(document.images).map(function (i) {
    return (i.complete && i.naturalWidth > 0 ? "ok " : "broken ") + i.getAttribute("src"); }).join("\\n");
  document.body.appendChild(pre);
});
</script><img src="static/not-there.png"></body>"""


@pytest.mark.slow
@needs_dvc
@on_the_checkout
def test_plots_page_shows_every_figure_in_headless_chromium(tmp_path):
    browser = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser is None:
        why = "chromium is not installed (Debian: apt-get install -y chromium)"
        if os.environ.get("BLFMPC_REQUIRE_CHROMIUM"):   # .ci/run installs it: there a skip would hide the check
            pytest.fail(why)
        pytest.skip(why)
    _dvc("plots", "show", "-o", str(tmp_path / "page"))
    page = tmp_path / "page" / "index.html"
    html = page.read_text()
    check = page.with_name("check.html")  # same folder, so the page's relative image paths hold
    check.write_text(html.replace("</body>", _IMG_CHECK, 1))
    out = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=10000",
                          "--dump-dom", check.as_uri()], capture_output=True, text=True, timeout=120)
    found = re.search(r'<pre id="imgcheck">(.*?)</pre>', out.stdout, re.S)
    assert found, f"no result from chromium:\n{out.stderr[-2000:]}"
    lines = found.group(1).strip().splitlines()
    assert lines[-1] == "broken static/not-there.png"  # the check can see a broken image
    figures = sorted(lines[:-1])
    declared = {f"paper_figures/{ITEMS[t][k]}.png" for t in ITEMS for k in ("fig_a", "fig_b", "fig_c")}
    assert len(declared) == 10   # the paper's Figures 5-14
    for name, stage in PIPELINE["stages"].items():   # and the image plots of the other stages
        if "foreach" not in stage:
            declared |= {next(iter(p)) if isinstance(p, dict) else p for p in stage.get("plots", [])}
    assert len(figures) == len(declared)
    assert all(line.startswith("ok ") for line in figures), figures
    assert not re.search(r'<img[^>]+src="(?!static/)', html)  # images are local files, no network


@pytest.mark.slow
@needs_dvc
def test_dvc_exp_run_in_a_fresh_clone_changes_metrics_like_the_hydra_override(tmp_path):
    """Clones the committed HEAD (not the working tree), as a new user would."""
    if subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True).returncode != 0:
        pytest.skip("the checkout is not a git repository")
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True, timeout=120)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the stage commands set it
    env.update(GIT_AUTHOR_NAME="test", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="test", GIT_COMMITTER_EMAIL="t@t")
    table2 = {f"results/table2/summary/{rid}.json" for rid in _metrics("table2")}

    # in a temporary copy: the workspace stays as committed, the copy's conf/ and src/ are used
    _dvc("exp", "run", "--temp", "--name", "p20tmp", "table@table2", "-S", "conf/config.yaml:mpc.p=20",
         cwd=clone, env=env)
    status = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True)
    assert status.stdout == ""
    diff = json.loads(_dvc("exp", "diff", "HEAD", "p20tmp", "--all", "--json", cwd=clone, env=env))
    assert diff["params"]["conf/config.yaml"]["mpc.p"] == {"old": 10, "new": 20, "diff": 10}
    rows = {path: {k: v["new"] for k, v in d.items()} for path, d in diff["metrics"].items() if path in table2}
    assert set(rows) == table2
    assert all(any(v.get("diff") for v in diff["metrics"][path].values()) for path in table2)
    assert not any(v.get("diff") for path, d in diff["metrics"].items() if path not in table2 for v in d.values())

    # in the workspace (the form docs/dvc.md shows): params diff and metrics diff against HEAD
    _dvc("exp", "run", "--name", "p20", "table@table2", "-S", "conf/config.yaml:mpc.p=20", cwd=clone, env=env)
    params = json.loads(_dvc("params", "diff", "--json", cwd=clone, env=env))
    assert params == {"conf/config.yaml": {"mpc.p": {"old": 10, "new": 20, "diff": 10}}}
    mdiff = json.loads(_dvc("metrics", "diff", "--json", cwd=clone, env=env))
    assert {path for path, d in mdiff.items() if any(v.get("diff") for v in d.values())} == table2
    assert {path: {k: v["new"] for k, v in d.items()} for path, d in mdiff.items()} == {
        path: {k: v for k, v in r.items() if k in mdiff[path]} for path, r in rows.items() if path in mdiff}
    shown = _dvc("exp", "show", "--csv", "--only-changed", cwd=clone, env=env)
    assert "p20tmp" in shown and "mpc.p" in shown

    # the same experiment through Hydra's command-line override gives the same rows
    cli = subprocess.run([sys.executable, "-c",
                          "import json; from blfmpc.pipeline.config import compose; from experiments.run import execute; "
                          "print(json.dumps(execute(compose(['+exp=table2', 'mpc.p=20']), probe=0)['metrics']))"],
                         cwd=ROOT, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
                         timeout=300, check=True)
    want = {f"results/table2/summary/{rid}.json": run_row(m) for rid, m in json.loads(cli.stdout).items()}
    assert set(want) == set(rows)
    for path, row in rows.items():
        assert set(row) == {k for k, v in want[path].items() if v is not None}
        for key, value in row.items():
            assert value == (pytest.approx(want[path][key], rel=1e-9) if key != "status" else want[path][key]), (path, key)


# -- params cover what each stage reads and records (issue 19, item 5) ---------------------------

def _stage_params(stage: dict) -> dict[str, set]:
    out: dict[str, set] = {}
    for p in stage.get("params", []):
        for path, keys in (p.items() if isinstance(p, dict) else [("params.yaml", [p])]):
            out.setdefault(path, set()).update(keys)
    return out


def _composing_stages() -> dict:
    """stage name -> (its dvc.yaml entry with the template resolved, the Hydra overrides its
    command composes, whether it is a benchmark): every stage whose command composes conf/."""
    stages = {}
    for name, st in PIPELINE["stages"].items():
        if name == "table":
            for key, item in ITEMS.items():
                text = json.dumps(st["do"]).replace("${key}", key)
                for k, v in item.items():
                    text = text.replace("${item.%s}" % k, v)
                stages[f"table@{key}"] = (json.loads(text), [f"+exp={key}"], False)
            continue
        cmd = st["cmd"]
        if "experiments.run" in cmd:
            stages[name] = (st, [re.search(r"\+exp=\S+", cmd).group(0)], False)
        elif "experiments.benchmark" in cmd:
            stages[name] = (st, [re.search(r"benchmark=\S+", cmd).group(0)], True)
        elif "experiments.marine" in cmd:
            stages[name] = (st, ["+exp=marine"], False)
        elif "experiments.table5_search" in cmd:
            stages[name] = (st, ["+exp=table5", "experiment.methods=[proposed]"], False)   # conf/table5_search.yaml
        elif "experiments.interpretations" in cmd:
            stages[name] = (st, ["+exp=table6"], False)   # every table, both methods
    return stages


def _required_sections(name: str, overrides: list, bench: bool) -> set:
    """The conf/ sections a stage's command reads and its outputs record: every section of the
    composed config except the ones owned by a registered controller or plant that the stage
    does not run (their values cannot reach its outputs) and the benchmark group (its own
    file); table1's params.json records every section but experiment and output, and a
    benchmark's results id (aggregates.json) hashes every section but experiment and output.
    Only conf/config.yaml's sections count: an installed plugin's section has its defaults in
    the plugin's dataclass, not in a file DVC could track."""
    from blfmpc.guidance.controllers import CONTROLLERS
    from blfmpc.pipeline.config import METHODS, compose
    from blfmpc.plants import PLANTS
    from blfmpc.pipeline.benchmark import spec as bm

    from blfmpc.pipeline.config import BUILTIN_SECTIONS

    cfg = bm.compose_benchmark(overrides) if bench else compose(overrides)
    keys = (set(cfg) & BUILTIN_SECTIONS) - {"benchmark"}   # an installed plugin's section is not in conf/
    if name == "table1" or bench:
        return keys - {"experiment"} if bench else keys
    if name == "interpretations":
        methods = {"proposed", "baseline"}
    else:
        methods = {METHODS.get(m, (m,))[0] for m in cfg["experiment"]["methods"]}
    unused = {e.section for e in CONTROLLERS.entries() if e.section and e.name not in methods}
    unused |= {e.section for e in PLANTS.entries() if e.section and e.name != cfg["plant"]["name"]}
    unused -= {e.section for e in CONTROLLERS.entries() if e.name in methods}
    return keys - unused


@pytest.mark.parametrize("name", sorted(_composing_stages()))
def test_stage_params_cover_every_section_its_command_reads_and_records(name):
    stage, overrides, bench = _composing_stages()[name]
    params = _stage_params(stage)
    listed = set().union(*params.values())
    required = _required_sections(name, overrides, bench)
    missing = set()
    for sec in required:
        if sec == "plant":   # a config group: its choice is conf/config.yaml's defaults list
            if "defaults" not in params.get("conf/config.yaml", set()):
                missing.add("plant (conf/config.yaml: defaults)")
        elif sec not in listed:
            missing.add(sec)
    assert not missing, f"dvc.yaml stage {name}: params miss {sorted(missing)}"


def test_the_params_check_finds_a_missing_section():
    stage, overrides, bench = _composing_stages()["table1"]
    required = _required_sections("table1", overrides, bench)
    assert {"escape", "marine", "proposed", "plant", "baseline"} <= required   # what params.json prints
    stage, overrides, bench = _composing_stages()["table@table2"]
    assert "baseline" not in _required_sections("table@table2", overrides, bench)   # table2 runs proposed only
