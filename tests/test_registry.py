"""The registries own their configuration (issue 19, item 1): a conformance walk over every
registered controller, plant and construction, and the seam a plugin uses (own config section,
entry points, a third method on a paper table, outputs that work from what each run recorded)."""

from __future__ import annotations

import dataclasses
import math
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
    assert set(out["metrics"]["case1__proposed__exact"]) == set(committed)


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
        list(reg)
    assert str(exc.value) == ("entry point blfmpc.controllers:toy = 'pkg:Toy': failed to load "
                              "(ImportError: No module named 'pkg')")
    reg2 = _fresh(monkeypatch, [_EP("toy", "pkg:Toy", lambda: None)])
    with pytest.raises(PluginError, match=r"^entry point blfmpc.controllers:toy = 'pkg:Toy': loading it "
                                          r"registered no controller named 'toy'"):
        reg2.entry("toy")
