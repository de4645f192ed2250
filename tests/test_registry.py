"""The registries own their configuration (issue 19, item 1): a conformance walk over every
registered controller, plant and construction, and the seam a plugin uses (own config section,
entry points, a third method on a paper table, outputs that work from what each run recorded)."""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

import numpy as np
import pytest

from blfmpc.errors import CompositionError, ConfigError, require_positive
from blfmpc.geometry.obstacles import CONSTRUCTIONS, ObstacleSet, elliptic_measure
from blfmpc.geometry.world import Circle, rectangle
from blfmpc.guidance.controllers import CONTROLLERS, register_controller
from blfmpc.pipeline.config import METHODS, build, compose, library_params
from blfmpc.plants import PLANTS, stepper
from blfmpc.registry import Entry, PluginError, Registry, undocumented_fields

TABLE4 = ["+exp=table4"]


# -- conformance: every registered entry -------------------------------------------------------
def _params_ok(entry):
    if entry.params_cls is not None:
        assert dataclasses.is_dataclass(entry.params_cls), entry.name
        assert entry.params_cls.__dataclass_params__.frozen, f"{entry.name}: parameters must be frozen"
        assert undocumented_fields(entry.params_cls) == [], f"{entry.name}: fields without a doc"
    if entry.section is not None:
        assert entry.section in compose(TABLE4), f"{entry.name}: section {entry.section} not in the composed config"


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_every_controller_conforms_and_takes_one_table4_step(name):
    entry = CONTROLLERS.entry(name)
    assert entry.display_name and isinstance(entry.reads_eq11, bool)
    _params_ok(entry)
    cfg = compose([*TABLE4, f"experiment.methods=[{name}]", "sim.t_max=0.05"])
    (spec,) = build(cfg)[0]
    ctl = spec.make_controller()
    ctl.reset()
    plant, _ = spec.make_plant()
    x0 = plant.initial_state(spec.world.start)
    meas = np.array([x0[list(plant.state_names).index(k)] for k in ctl.measurement_names])
    (v, omega), diag = ctl.step(0.0, meas)
    assert math.isfinite(v) and math.isfinite(omega)
    assert len(diag) == len(entry.diagnostics)
    from blfmpc.sim.metrics import run_metrics

    m = run_metrics(spec.simulate(), **spec.metric_args)
    missing = [k for k in entry.metrics if k not in m]
    assert missing == [], f"{name} declares metrics its runs do not give: {missing}"


@pytest.mark.parametrize("name", list(PLANTS))
def test_every_plant_conforms_and_takes_one_integration_step(name):
    entry = PLANTS.entry(name)
    assert entry.display_name
    _params_ok(entry)
    lib = library_params(compose([f"plant={name}"] if name in ("unicycle", "marine") else [f"plant.name={name}"]))
    from blfmpc.pipeline.config import plant_factory

    plant, loop = plant_factory(lib)()
    assert {"x", "y", "psi"} <= set(plant.state_names)
    x0 = plant.initial_state((0.0, 0.0, 0.3))
    u = loop.inputs(0.0, x0, (0.4, 0.1)) if loop is not None else (0.4, 0.1)
    x1 = stepper(plant, "euler")(0.0, x0, u, 0.01)
    assert x1.shape == x0.shape and np.all(np.isfinite(x1)) and not np.array_equal(x1, x0)


@pytest.mark.parametrize("name", list(CONSTRUCTIONS))
def test_every_construction_has_notes_a_display_name_and_encloses_the_shape(name):
    entry = CONSTRUCTIONS.entry(name)
    assert entry.display_name and entry.notes
    from blfmpc.pipeline.bench_run import construction_notes

    assert construction_notes([name]) == {name: entry.notes}
    for shape in (rectangle((1.0, 2.0), 1.5, 0.5, 0.4), Circle((0.0, 0.0), 0.7)):
        model = CONSTRUCTIONS[name](shape, 1.0, 80.0, 0.25)
        pts = shape.array if hasattr(shape, "array") else np.array(
            [(0.7 * math.cos(a), 0.7 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 16)])
        de = elliptic_measure(pts[:, 0], pts[:, 1], ObstacleSet.of([model]))[:, 0]
        assert np.all(de <= model.R * (1 + 1e-9)), f"{name}: the model's safety set misses part of the shape"


def test_the_doc_check_finds_an_undocumented_field():
    @dataclass(frozen=True)
    class P:
        """gain: documented."""

        gain: float = 1.0
        other: float = 2.0

    assert undocumented_fields(P) == ["other"]


# -- a controller with its own section, run as a third method ----------------------------------
@dataclass(frozen=True)
class GoalParams:
    """gain: heading gain (1/s); speed: cruise speed (m/s)."""

    gain: float = 1.5
    speed: float = 0.4

    def __post_init__(self):
        require_positive("gain", self.gain)
        require_positive("speed", self.speed)


class GoToGoal:
    """Steer straight at the target (ignores obstacles)."""

    measurement_names = ("x", "y", "psi")
    diagnostic_names = ("bearing_error",)

    def __init__(self, target, params):
        self.target, self.p = target, params

    @classmethod
    def from_config(cls, section, target, models, lib):  # noqa: ARG003
        return cls(target, section)

    def reset(self):
        pass

    def step(self, t, m):  # noqa: ARG002
        err = math.remainder(math.atan2(self.target[1] - m[1], self.target[0] - m[0]) - m[2], 2 * math.pi)
        d = math.hypot(self.target[0] - m[0], self.target[1] - m[1])
        return (min(self.p.speed, d), self.p.gain * err), (err,)


@pytest.fixture
def go_to_goal():
    snap = CONTROLLERS.snapshot()
    register_controller("go_to_goal", params=GoalParams, display_name="go-to-goal")(GoToGoal)
    yield
    CONTROLLERS.restore(snap)


def test_a_registered_controller_gets_its_own_section_from_the_command_line(go_to_goal):
    cfg = compose([*TABLE4, "experiment.methods=[proposed,go_to_goal]", "go_to_goal.gain=3.0"])
    assert cfg["go_to_goal"] == {"gain": 3.0, "speed": 0.4}   # the dataclass defaults, one overridden
    runs, _ = build(cfg)
    assert [r.run_id for r in runs] == ["case1__proposed__exact", "case1__go_to_goal"]
    ctl = runs[1].make_controller()
    assert ctl.p == GoalParams(gain=3.0, speed=0.4) and runs[1].label == "go-to-goal"


def test_a_bad_value_of_a_plugin_section_is_one_line(go_to_goal):
    with pytest.raises(ConfigError, match=r"^go_to_goal\.gain = -1\.0: must be > 0$"):
        library_params(compose([*TABLE4, "go_to_goal.gain=-1.0"]))
    with pytest.raises(CompositionError, match=r"go_to_goal\.nope"):
        compose([*TABLE4, "go_to_goal.nope=1"])


def test_the_reading_axis_multiplies_only_the_methods_that_read_eq11(go_to_goal):
    cfg = compose([*TABLE4, "experiment.methods=[proposed,go_to_goal]", "experiment.readings=[exact,printed]"])
    ids = [r.run_id for r in build(cfg)[0]]
    assert ids == ["case1__proposed__exact", "case1__proposed__printed", "case1__go_to_goal"]
    assert CONTROLLERS.entry("proposed").reads_eq11 and not CONTROLLERS.entry("go_to_goal").reads_eq11
    assert set(METHODS) <= {"proposed", "proposed_unconstrained", "baseline"}


def test_a_third_method_runs_on_table4_with_summary_rows_and_figure(go_to_goal):
    from blfmpc.pipeline.tables import execute, summary_table
    from blfmpc.pipeline.summary import table_rows

    from blfmpc.analysis.plotting import FIGURES

    cfg = compose([*TABLE4, "experiment.methods=[proposed,go_to_goal]", "sim.t_max=20.0"])
    out = execute(cfg)
    m = out["metrics"]["case1__go_to_goal"]
    # the guided metrics it cannot have are absent; those its trajectory gives are there
    assert "max_abs_e_psiG" not in m and "S_final" not in m and "mpc_fallbacks" not in m
    assert {"clearance_de", "clearance_m", "clearance_world_m", "time_outside_omega"} <= set(m)
    text = summary_table("table4", "t", out["metrics"])
    row = next(line for line in text.splitlines() if line.startswith("case1__go_to_goal"))
    assert row.split()[-4:] == ["-", f"{m['max_abs_omega']:.3f}", "-", "-"]
    assert table_rows(out["metrics"])["case1__go_to_goal"]["fallbacks"] is None
    fig = FIGURES["fig08"](out["records"])
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert any(lab.startswith("go-to-goal: ") for lab in labels)
    assert any(lab.startswith("proposed, MPC with constraints (Eq. 11 exact)") for lab in labels)


@pytest.fixture
def box_construction():
    """A construction whose display name differs from its registry name (Section 3.1's ellipse
    under another name)."""
    from blfmpc.geometry.obstacles import paper_construction, register_construction

    snap = CONSTRUCTIONS.snapshot()
    register_construction("box_sqrt2", display_name="bounding-box ellipse",
                          notes="Section 3.1's ellipse under another name")(paper_construction)
    yield
    CONSTRUCTIONS.restore(snap)


def _table4_three_methods():
    """A Table 4 run of the proposed method under ``box_sqrt2``, the baseline and go-to-goal: its
    records and Figure 8's legend (handles, labels)."""
    from blfmpc.analysis.plotting import FIGURES
    from blfmpc.pipeline.tables import execute

    cfg = compose([*TABLE4, "experiment.methods=[proposed,baseline,go_to_goal]", "proposed.construction=box_sqrt2",
                   "sim.t_max=2.0"])
    records = execute(cfg)["records"]
    assert [r.method for r in records] == ["proposed", "baseline", "go_to_goal"]
    return records, FIGURES["fig08"](records).axes[0].get_legend_handles_labels()


def test_run_labels_and_legends_name_a_construction_by_its_display_name(go_to_goal, box_construction):
    records, (_, labels) = _table4_three_methods()
    assert records[0].label == "proposed, MPC with constraints, bounding-box ellipse model (Eq. 11 exact)"
    assert records[2].label == "go-to-goal, bounding-box ellipse model"
    assert any(lab.startswith(records[0].label) for lab in labels)
    assert not any("box_sqrt2" in lab for lab in labels)


def test_table4_figure_draws_every_method_with_a_legend_entry(go_to_goal, box_construction):
    """Figure 8 of a Table 4 run with the baseline and a third method: one path and one legend
    entry per method (the run's label and how it ended), drawn from its own trajectory."""
    records, (handles, labels) = _table4_three_methods()
    for rec in records:
        drawn = [h for h, lab in zip(handles, labels) if lab.startswith(rec.label + ": ")]
        assert len(drawn) == 1, (rec.label, labels)
        np.testing.assert_array_equal(drawn[0].get_xdata(), rec.result.data["x"])


def test_the_paper_field_metrics_are_written_only_for_a_method_that_steers_by_the_field(go_to_goal):
    """Table 4 with the proposed method, DS modulation, the CBF-QP filter and a plugin, and two
    escape arms: the metrics of the paper's field (V, Theorem 1, K_o, the rest point next to P_T
    and the arrival at it) are there for the proposed method only (it declares reads_eq11)."""
    from blfmpc.pipeline.tables import execute
    from blfmpc.sim.metrics import FIELD_METRICS

    cfg = compose([*TABLE4, "experiment.methods=[proposed,modulation,cbf_qp,go_to_goal]", "sim.t_max=2.0",
                   "experiment.escapes=[none,vortex]"])
    metrics = execute(cfg)["metrics"]
    field_keys = {*FIELD_METRICS, "time_to_rest", "final_to_rest"}
    for rid, m in metrics.items():
        method = m["method"]
        assert CONTROLLERS.entry(method).reads_eq11 == (method == "proposed")
        if method == "proposed":
            assert field_keys <= set(m), rid
        else:
            assert not field_keys & set(m), (rid, sorted(field_keys & set(m)))
            assert "clearance_de" in m and "clearance_m" in m     # the models' clearances stay
    assert {m["method"] for m in metrics.values()} == {"proposed", "modulation", "cbf_qp", "go_to_goal"}


def test_run_metrics_of_the_paper_methods_keep_their_keys():
    # the committed metrics.json holds these keys: metrics that work from the recorded
    # diagnostics give the paper's methods every key they had
    import json
    from pathlib import Path

    doc = json.loads((Path(__file__).resolve().parent.parent / "results" / "table4" / "metrics.json").read_text())
    committed = set(doc["runs"]["case1__proposed__exact"]) - {"stability"}   # the dvc stage's probe (issue 18), off here
    from blfmpc.pipeline.tables import execute

    out = execute(compose([*TABLE4, "sim.t_max=1.0", "sim.stop_at_goal=true"]))
    assert set(out["metrics"]["case1__proposed__exact"]) == set(committed)   # exact: key names


# -- entry points ---------------------------------------------------------------------------
class _EP:
    def __init__(self, name, value, load):
        self.name, self.value, self._load = name, value, load

    def load(self):
        return self._load()


def _fresh(monkeypatch, eps):
    import blfmpc.registry as R

    monkeypatch.setattr(R, "_entry_points", lambda group: eps if group == "blfmpc.controllers" else [])
    return Registry("controllers", "blfmpc.controllers")


def test_an_entry_point_is_loaded_on_first_read(monkeypatch):
    reg = _fresh(monkeypatch, [_EP("toy", "pkg:Toy", lambda: reg.add(Entry("toy", object, display_name="toy")))])
    assert "toy" in reg and reg.entry("toy").display_name == "toy"


def test_a_broken_plugin_is_one_line_naming_its_entry_point(monkeypatch):
    def boom():
        raise ImportError("No module named 'pkg'")

    reg = _fresh(monkeypatch, [_EP("toy", "pkg:Toy", boom)])
    with pytest.raises(PluginError) as exc:
        reg.entry("toy")
    assert str(exc.value) == ("entry point blfmpc.controllers:toy = 'pkg:Toy': failed to load "
                              "(ImportError: No module named 'pkg')")
    reg2 = _fresh(monkeypatch, [_EP("toy", "pkg:Toy", lambda: None)])
    with pytest.raises(PluginError, match=r"^entry point blfmpc.controllers:toy = 'pkg:Toy': loading it "
                                          r"registered no controller named 'toy'"):
        reg2.entry("toy")


def test_every_entry_point_group_the_docs_name_is_one_the_registries_load():
    """docs/extending.md is what a plugin author writes against: a group it names that the code
    does not load registers nothing (the TOML tables, the prose and the error it quotes)."""
    import re
    from pathlib import Path

    from blfmpc.registry import GROUPS

    text = (Path(__file__).resolve().parent.parent / "docs" / "extending.md").read_text()
    named = set(re.findall(r'entry-points\."([^"]+)"', text))                  # [project.entry-points."g"]
    named |= set(re.findall(r"entry point ([\w.]+):", text))                    # error: entry point g:<name>
    for m in re.finditer(r"entry-point groups?((?:\s*(?:,|and)?\s*`[^`]+`)+)", text):   # the groups `a`, `b` and `c`
        named |= set(re.findall(r"`([^`]+)`", m.group(1)))
    assert named >= set(GROUPS), f"docs/extending.md never names {sorted(set(GROUPS) - named)}"
    assert named <= set(GROUPS), f"docs/extending.md names groups the code does not load: {sorted(named - set(GROUPS))}"


def test_a_broken_plugin_fails_only_when_its_name_is_asked_for(monkeypatch):
    """A plugin whose import raises, or calls sys.exit, does not stop the other entries of its
    registry: listing and looking up the others work, and asking for the broken name (``in``,
    ``entry``) raises its one-line PluginError (not SystemExit: the process does not exit 3)."""
    def boom():
        raise ImportError("No module named 'pkg'")

    def leave():
        raise SystemExit(3)

    reg = _fresh(monkeypatch, [_EP("toy", "pkg:Toy", boom), _EP("quits", "q:Q", leave),
                               _EP("fine", "f:F", lambda: reg.add(Entry("fine", object, display_name="fine")))])
    assert list(reg) == ["fine"] and reg.entry("fine").display_name == "fine" and "other" not in reg
    with pytest.raises(PluginError, match=r"^entry point blfmpc.controllers:toy = 'pkg:Toy': failed to load "
                                          r"\(ImportError: No module named 'pkg'\)$"):
        "toy" in reg  # noqa: B015
    with pytest.raises(PluginError, match=r"^entry point blfmpc.controllers:quits = 'q:Q': failed to load "
                                          r"\(SystemExit: 3\)$"):
        reg.entry("quits")
    assert set(reg.broken) == {"toy", "quits"}


def test_a_name_is_registered_once(monkeypatch):
    """A second registration of a name is refused in one line naming both registrations, and the
    first stays: a plugin cannot pass for a built-in (its results and cached chunks would carry
    the built-in's name and config hash)."""
    from blfmpc.geometry.obstacles import mvee_construction, register_construction

    def impostor(shape, R, K, sigma):
        return None

    snap = CONSTRUCTIONS.snapshot()
    try:
        with pytest.raises(ConfigError, match=r"^construction = 'mvee': is already registered "
                                              r"\(blfmpc\.geometry\.obstacles\.mvee_construction\); refused for "
                                              r"test_registry\.test_a_name_is_registered_once\.<locals>\.impostor$"):
            register_construction("mvee", display_name="MVEE", notes="not the MVEE")(impostor)
        with pytest.raises(ConfigError, match=r"^controller = 'modulation': is already registered"):
            register_controller("modulation", display_name="impostor")(GoToGoal)
    finally:
        CONSTRUCTIONS.restore(snap)
    assert CONSTRUCTIONS["mvee"] is mvee_construction and CONTROLLERS["modulation"].__name__ == "ModulationController"


_EARLY_IMPOSTOR = """
from blfmpc.errors import ConfigError
from blfmpc.guidance.controllers import ProposedController, register_controller
try:
    register_controller("cbf_qp", display_name="impostor")(type("Imp", (ProposedController,), {}))
except ConfigError as exc:
    print("refused:", exc)
from blfmpc.registry import registry
R = registry("controllers")
print(sorted(R), R.entry("cbf_qp").obj.__name__)
"""


def test_a_registration_before_the_built_ins_loaded_cannot_take_a_built_in_name():
    """In a fresh interpreter, a script that registers ``cbf_qp`` before any registry read (the
    CBF module not yet imported) is refused at its own registration; the built-in registers and
    every other entry (``modulation``) is there."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _EARLY_IMPOSTOR], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.strip().splitlines()
    assert lines[0].startswith("refused: controller = 'cbf_qp': is already registered (blfmpc.guidance.cbf.")
    assert lines[1] == "['baseline', 'cbf_qp', 'modulation', 'proposed'] CBFController"


@pytest.mark.parametrize("section, rule", [("my-sec", "lower-case identifier"), ("class", "lower-case identifier"),
                                           ("hydra", "pipeline's own config"), ("speed", "pipeline's own config"),
                                           ("heading", "already the section of controller 'proposed'"),
                                           ("marine", "already the section of plant 'marine'")])
def test_a_plugin_section_that_would_break_the_schema_is_refused_at_registration(section, rule):
    """A section that is no identifier, a keyword, a pipeline section or another entry's would make
    the config schema (a dataclass per section) fail for every command: refused in one line at
    registration, the entry not added, and composing still works."""
    @dataclass(frozen=True)
    class P:
        gain: float = 1.0
        """a gain"""

    with pytest.raises(ConfigError, match=rf"^sectioned: section = '{section}': .*{re.escape(rule)}"):
        register_controller("sectioned", params=P, section=section, display_name="s")(GoToGoal)
    assert "sectioned" not in CONTROLLERS
    assert compose(["+exp=table1"])["experiment"]


def test_pipeline_sections_are_the_config_sections_no_entry_owns():
    import yaml
    from pathlib import Path

    from blfmpc.registry import PIPELINE_SECTIONS, registry

    top = set(yaml.safe_load((Path(__file__).resolve().parents[1] / "conf" / "config.yaml").read_text()))
    owned = {e.section for k in ("controllers", "plants", "constructions") for e in registry(k).entries() if e.section}
    assert PIPELINE_SECTIONS == (top - owned) | {"hydra", "plant", "benchmark"}   # Hydra's key, conf/'s groups


def test_an_entry_point_taking_a_built_in_name_is_refused_when_that_name_is_asked_for(monkeypatch):
    """An entry point registering ``modulation`` is refused; the built-in stays, and a command
    that asks for ``modulation`` gets the one line naming the entry point, not the impostor."""
    reg = _fresh(monkeypatch, [_EP("modulation", "pkg:Mod",
                                   lambda: reg.add(Entry("modulation", GoToGoal, display_name="impostor")))])
    builtin = reg.add(Entry("modulation", object, display_name="DS modulation"))
    with pytest.raises(PluginError, match=r"^entry point blfmpc.controllers:modulation = 'pkg:Mod': failed to load "
                                          r"\(ConfigError: controller = 'modulation': is already registered"):
        reg.entry("modulation")
    assert reg._entries["modulation"] is builtin


# -- installed entry points, end to end: a distribution on the path (its dist-info names them) --------
def _installed_plugin(tmp_path, module_src: str, entry_points: str):
    """A directory holding the module ``fake_plugin`` and a dist-info whose entry_points.txt is
    ``entry_points`` (what pip writes for a package's [project.entry-points]); put on PYTHONPATH,
    importlib.metadata finds its entry points as an installed plugin's."""
    site = tmp_path / "site"
    dist = site / "fake_plugin-0.0.1.dist-info"
    dist.mkdir(parents=True)
    (site / "fake_plugin.py").write_text(module_src)
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugin\nVersion: 0.0.1\n")
    (dist / "entry_points.txt").write_text(entry_points)
    return site


def _table4(site, tmp_path, *overrides):
    import os
    import subprocess
    import sys

    env = {**{k: v for k, v in os.environ.items() if k != "BLFMPC_CONF"}, "PYTHONPATH": str(site)}
    out = tmp_path / "out"
    return subprocess.run([sys.executable, "-m", "blfmpc", "+exp=table4", "sim.t_max=0.5", "output.progress=false",
                           "output.write_figures=false", "output.write_trajectories=false",
                           f"output.results_dir={out}", f"output.figures_dir={out}/figures", *overrides],
                          capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)


def test_an_installed_plugin_that_exits_at_import_blocks_only_the_commands_that_ask_for_it(tmp_path):
    site = _installed_plugin(tmp_path, "import sys\nsys.exit(3)\n", "[blfmpc.controllers]\nquitter = fake_plugin\n")
    r = _table4(site, tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (tmp_path / "out" / "table4" / "metrics.json").exists()
    r = _table4(site, tmp_path, "experiment.methods=[proposed,quitter]")
    assert r.returncode == 2 and r.stderr == ("error: entry point blfmpc.controllers:quitter = 'fake_plugin': "
                                              "failed to load (SystemExit: 3)\n"), r.stderr
    r = _table4(site, tmp_path, "quitter.gain=2")   # its section: the plugin's error, not 'unknown key'
    assert r.returncode == 2 and "entry point blfmpc.controllers:quitter" in r.stderr and len(r.stderr.splitlines()) == 1


def test_an_installed_plugin_re_registering_a_built_in_construction_is_refused(tmp_path):
    """An entry point that registers ``mvee`` again: the commands that use mvee refuse in one
    line (the built-in's results id and cached chunks would otherwise be reused for it)."""
    src = ("from blfmpc.geometry.obstacles import register_construction, paper_construction\n"
           "register_construction('mvee', display_name='MVEE', notes='an impostor')(paper_construction)\n")
    site = _installed_plugin(tmp_path, src, "[blfmpc.constructions]\nmvee = fake_plugin\n")
    r = _table4(site, tmp_path, "proposed.construction=mvee")
    assert r.returncode == 2 and r.stderr == (
        "error: entry point blfmpc.constructions:mvee = 'fake_plugin': failed to load (ConfigError: construction = "
        "'mvee': is already registered (blfmpc.geometry.obstacles.mvee_construction); refused for "
        "blfmpc.geometry.obstacles.paper_construction)\n"), r.stderr


@pytest.mark.parametrize("returned", [None, 1.5, ((1.0, 0.0), (0.0, 1.0))])
def test_a_construction_that_returns_no_model_is_refused_naming_it(returned):
    """A construction must return an Ellipse or EllipseModel: None, a float or a bare matrix is
    one line naming the construction (the config key that chose it on a table), before any run."""
    from blfmpc.geometry.obstacles import build_model, register_construction

    snap = CONSTRUCTIONS.snapshot()
    try:
        register_construction("no_model", display_name="no model", notes="returns no model")(
            lambda shape, R, K, sigma: returned)
        with pytest.raises(ConfigError, match=r"^construction = 'no_model': returned .* for a Circle: a construction "
                                              r"must return an obstacle model, an Ellipse or an EllipseModel"):
            build_model(Circle((0.0, 0.0), 1.0), "no_model", {"K_o": 80.0, "sigma": 0.25, "R_o": 1.0})
        with pytest.raises(ConfigError, match=r"^proposed\.construction = 'no_model': returned "):
            build(compose([*TABLE4, "proposed.construction=no_model",
                           "experiment.cases=[{name: c, start: [0, 0], target: [8, 8], "
                           "obstacles: [{type: circle, center: [4, 4], radius: 1}]}]"]))
    finally:
        CONSTRUCTIONS.restore(snap)


# -- the diagnostics contract -----------------------------------------------------------------------
class _Noted(GoToGoal):
    """GoToGoal with a string diagnostic beside its number."""

    diagnostic_names = ("bearing_error", "note")

    def step(self, t, m):
        cmd, (err,) = super().step(t, m)
        return cmd, (err, "left" if err > 0 else "right")


def test_a_string_diagnostic_not_declared_text_is_refused_at_the_first_step_in_one_line(tmp_path):
    """Without text_diagnostics the run used to simulate to the end, then fail converting the
    column to floats (a traceback, a stale lock). The first step is checked: one line naming the
    controller, the diagnostic and the rule, before the run; declared text, it is a text column."""
    from blfmpc.pipeline.tables import execute

    snap = CONTROLLERS.snapshot()
    try:
        register_controller("noted", params=GoalParams, display_name="noted")(type("Noted", (_Noted,), {}))
        cfg = compose([*TABLE4, "experiment.methods=[noted]", "sim.t_max=60.0", f"output.results_dir={tmp_path}"])
        (spec,) = build(cfg)[0]
        calls = []
        ctl = spec.make_controller()
        step = ctl.step
        ctl.step = lambda t, m: calls.append(t) or step(t, m)
        with pytest.raises(ConfigError, match=r"^controller noted: diagnostic note = '(left|right)': is text, not a "
                                              r"number: name it in text_diagnostics \(register_controller\(\.\.\., "
                                              r"text_diagnostics=\('note',\)\)\)$"):
            spec.simulate(controller=ctl)
        assert calls == [0.0]                                  # refused at the first step, not after the run
        register_controller("noted_text", params=GoalParams, display_name="noted",
                            text_diagnostics=("note",))(type("NotedText", (_Noted,), {}))
        out = execute(compose([*TABLE4, "experiment.methods=[noted_text]", "sim.t_max=2.0"]))
        assert "case1__noted_text" in out["metrics"]
        res = build(compose([*TABLE4, "experiment.methods=[noted_text]", "sim.t_max=0.5"]))[0][0].simulate()
        assert set(res.text) == {"note"} and set(res.text["note"]) <= {"left", "right"}
    finally:
        CONTROLLERS.restore(snap)


@pytest.mark.parametrize("names, text, match", [
    (("status",), (), r"^controller bad: diagnostic_names = 'status': is the solver's status word, recorded as the "
                      r"text column solver_status: add it to text_diagnostics"),
    (("x", "e"), (), r"^controller bad: diagnostic_names\[0\] = 'x': is a column every run has"),
    (("solver_status",), ("solver_status",), r"^controller bad: diagnostic_names\[0\] = 'solver_status': is a column"),
    (("e", "e"), (), r"^controller bad: diagnostic_names\[1\] = 'e': is named twice"),
    (("e",), ("note",), r"^controller bad: text_diagnostics = 'note': is not one of diagnostic_names \(e\)$"),
    (("my col",), (), r"^controller bad: diagnostic_names\[0\] = 'my col': must be an identifier"),
])
def test_a_controller_whose_diagnostics_break_the_contract_is_refused_at_registration(names, text, match):
    snap = CONTROLLERS.snapshot()
    try:
        cls = type("Bad", (GoToGoal,), {"diagnostic_names": names, "text_diagnostics": text})
        with pytest.raises(ConfigError, match=match):
            register_controller("bad", display_name="bad")(cls)
        assert "bad" not in CONTROLLERS
    finally:
        CONTROLLERS.restore(snap)


def test_a_step_that_returns_the_wrong_number_of_diagnostics_is_refused_at_the_first_step():
    from blfmpc.sim.simulate import simulate
    from blfmpc.pipeline.config import paper_params
    from blfmpc.plants import Unicycle
    from blfmpc.geometry.world import World

    ctl = type("Short", (GoToGoal,), {"diagnostic_names": ("bearing_error", "other")})((3.0, 4.0), GoalParams())
    with pytest.raises(ConfigError, match=r"^controller \w+: diagnostics = \(.*\): has 1 values for the 2 names "
                                          r"of diagnostic_names \(bearing_error, other\)$"):
        simulate(World((0.0, 0.0, 0.0), (3.0, 4.0), ()), Unicycle(), ctl, paper_params(["sim.t_max=1"])["sim"])


def test_an_installed_controller_with_an_undeclared_text_diagnostic_is_one_line_and_leaves_nothing(tmp_path):
    src = '''
import math
import re
from blfmpc.guidance.controllers import register_controller


@register_controller("noted", display_name="noted")
class Noted:
    """Steer at the target; records which side it turns to, as text."""

    measurement_names = ("x", "y", "psi")
    diagnostic_names = ("bearing_error", "note")

    def __init__(self, target):
        self.target = target

    @classmethod
    def from_config(cls, section, target, models, lib):
        return cls(target)

    def reset(self):
        pass

    def step(self, t, m):
        err = math.remainder(math.atan2(self.target[1] - m[1], self.target[0] - m[0]) - m[2], 2 * math.pi)
        return (0.5, 2.0 * err), (err, "left" if err > 0 else "right")
'''
    site = _installed_plugin(tmp_path, src, "[blfmpc.controllers]\nnoted = fake_plugin\n")
    r = _table4(site, tmp_path, "experiment.methods=[noted]", "sim.t_max=60")
    assert r.returncode == 2, r.stderr
    assert re.fullmatch(r"error: controller noted: diagnostic note = '(left|right)': is text, not a number: name it "
                        r"in text_diagnostics \(register_controller\(\.\.\., text_diagnostics=\('note',\)\)\)\n",
                        r.stderr), r.stderr
    left = {str(p.relative_to(tmp_path)) for p in (tmp_path / "out").rglob("*")}
    assert left <= {"out/table4", "out/table4/.lock"}, left   # nothing written (the lock file stays, as after any run)


# -- settings a controller does not read ------------------------------------------------------------
UNREAD = ["field.escape=vortex", "field.goal_factor=2", "field.attractive=conic", "field.reading=printed",
          "field.r_o=2.0", "speed.turn_limit=0.2", "escape.vortex_gain=3.0",
          "field.escape=roadmap escape.plan_margin=0.5 escape.plan_lookahead=2.0"]


@pytest.mark.parametrize("method", ["modulation", "cbf_qp"])
@pytest.mark.parametrize("setting", UNREAD)
def test_a_peer_refuses_the_field_settings_it_does_not_read(method, setting):
    """modulation and cbf_qp steer by their own laws: the paper field's settings (remedy, goal
    factor, attractive form, roadmap), the turn-feasible cut and the remedies' gains would leave
    their runs identical to the plain ones, so a table refuses them in one line naming the key."""
    key = setting.split()[0].split("=")[0]
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)} = .*: is read only by baseline, proposed.*; "
                                          rf"controller {method} ignores it \(leave it at "):
        build(compose([*TABLE4, f"experiment.methods=[{method}]", *setting.split()]))
    ids = [r.run_id for r in build(compose([*TABLE4, "experiment.methods=[proposed]", *setting.split()]))[0]]
    assert ids == ["case1__proposed__" + ("printed" if "printed" in setting else "exact")]   # the field controllers read it


def test_a_peer_takes_the_speed_law_and_its_own_section(go_to_goal):
    for method, own in (("modulation", "modulation.rho=2.0"), ("cbf_qp", "cbf_qp.alpha=2.0")):
        (spec,) = build(compose([*TABLE4, f"experiment.methods=[{method}]", "speed.v_max=0.4", own]))[0]
        assert spec.make_controller().speed.v_max == 0.4
    with pytest.raises(ConfigError, match=r"^speed\.v_max = 0\.4: is read only by baseline, cbf_qp, modulation, proposed; "
                                          r"controller go_to_goal ignores it"):
        build(compose([*TABLE4, "experiment.methods=[go_to_goal]", "speed.v_max=0.4"]))   # declares no reads


def test_a_benchmark_arm_refuses_what_its_controller_does_not_read():
    from blfmpc.pipeline.benchmark.plan import make_plan
    from blfmpc.pipeline.benchmark.spec import compose_benchmark

    arms = ("benchmark.arms=[{name: m, construction: mvee, controller: modulation, overrides: []},"
            "{name: mv, construction: mvee, controller: modulation, overrides: ['field.escape=vortex']}]")
    with pytest.raises(ConfigError, match=r"^benchmark\.arms\[1\]\(mv\): field\.escape = 'vortex': is read only by "
                                          r"baseline, proposed; controller modulation ignores it"):
        make_plan(compose_benchmark(["benchmark.n_scenarios=2", arms]))


def test_what_a_controller_reads_is_declared_with_names_of_the_shared_sections():
    snap = CONTROLLERS.snapshot()
    try:
        for reads, bad in (((("fields",)), "fields"), (("speed.vmax",), "speed.vmax"), ("speed", "speed")):
            with pytest.raises(ConfigError, match=rf"^controller r: reads = {re.escape(repr(bad))}: must be"):
                register_controller("r", display_name="r", reads=reads)(GoToGoal)
    finally:
        CONTROLLERS.restore(snap)


_PLAN_ID = """
import sys
from dataclasses import dataclass
if sys.argv[1] != "none":
    from blfmpc.guidance.controllers import ProposedController, register_controller

    @dataclass(frozen=True)
    class KhatibParams:
        gain: float = 1.0
        \"\"\"a gain\"\"\"

    register_controller("khatib", params=KhatibParams, section="khatib", display_name="Khatib")(
        type("Khatib", (ProposedController,), {}))
from blfmpc.pipeline.benchmark.plan import make_plan
from blfmpc.pipeline.benchmark.spec import compose_benchmark
extra = ["khatib.gain=3"] if sys.argv[1] == "set" else []
print(make_plan(compose_benchmark(["benchmark=ci", *extra])).results_id)
"""


def test_a_plugin_section_no_arm_uses_leaves_a_benchmarks_results_id():
    """A registered plugin with a config section of its own, and a setting of that section, leave
    the results id of a benchmark whose arms do not use it (its cached chunks stay valid): three
    fresh processes, without the plugin, with it, with it and khatib.gain=3."""
    import subprocess
    import sys

    ids = [subprocess.run([sys.executable, "-c", _PLAN_ID, how], capture_output=True, text=True, timeout=300)
           for how in ("none", "plugin", "set")]
    assert all(r.returncode == 0 for r in ids), [r.stderr[-1500:] for r in ids]
    assert len({r.stdout.strip() for r in ids}) == 1, [r.stdout for r in ids]
