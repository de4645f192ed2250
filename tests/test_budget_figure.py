"""The reached-by-budget figure (issue 20, item 2): one curve per arm with runs, solid up to the
largest budget every run had (``valid_to``) and dashed beyond it, where the share is only a
lower bound; no curve (and a note) when no run has a shortest path."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from blfmpc.analysis.benchmark_figures import fig_budget  # noqa: E402

X = [0.5, 1.0, 2.0, 4.0]


def _doc(*curves):
    return {"reached_by_budget": {"v_ref": 0.5, "arms": list(curves)}}


def test_curve_is_solid_up_to_valid_to_and_dashed_beyond():
    doc = _doc({"arm": "a", "n": 10, "x": X, "share": [0.0, 0.2, 0.5, 0.5], "valid_to": 2.5},
               {"arm": "b", "n": 10, "x": X, "share": [0.1, 0.3, 0.9, 1.0], "valid_to": 8.0},
               {"arm": "empty", "n": 0, "x": X, "share": [None] * 4, "valid_to": None})
    fig = fig_budget(doc)
    ax = fig.axes[0]
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert [ln.get_label() for ln in solid] == ["a (n = 10)", "b (n = 10)"]   # the arm without runs is left out
    assert list(solid[0].get_xdata()) == [0.5, 1.0, 2.0] and list(solid[0].get_ydata()) == [0.0, 20.0, 50.0]
    assert list(solid[1].get_xdata()) == X                                     # every run had 8 x: no lower bound
    assert len(dashed) == 1 and list(dashed[0].get_xdata()) == [2.0, 4.0]       # joined to the last solid point
    assert dashed[0].get_color() == solid[0].get_color()
    assert "L* / v_ref" in ax.get_xlabel() and "0.5 m/s" in ax.get_xlabel() and "%" in ax.get_ylabel()
    plt.close(fig)


def test_no_shortest_path_gives_a_note_not_an_error():
    fig = fig_budget(_doc())
    assert not fig.axes[0].get_lines() and "no budget curve" in fig.axes[0].texts[0].get_text()
    plt.close(fig)
