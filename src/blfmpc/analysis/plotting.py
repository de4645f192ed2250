"""Figures 5-14 of the paper, drawn from finished runs (this module draws, it never solves).

Each figure function takes a list of `Record` (one per run) and returns a matplotlib
Figure. ``FIGURES`` maps the paper's figure names to them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse as EllipsePatch  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from blfmpc.guidance.controllers import BRANCH_TURN  # noqa: E402
from blfmpc.sim.metrics import s_index  # noqa: E402

plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": 8,
                     "figure.dpi": 100, "svg.hashsalt": "blfmpc"})

METHOD_STYLE = {
    "proposed": {"color": "tab:orange", "ls": "-"},
    "proposed_unconstrained": {"color": "tab:purple", "ls": "-"},
    "baseline": {"color": "tab:blue", "ls": "--"},
}
READING_STYLE = {"exact": "-", "printed": ":"}


EXTRA_COLORS = ("tab:green", "tab:red", "tab:brown", "tab:olive", "tab:cyan", "tab:gray")


def _style(method: str, index: int = -1) -> dict:
    """A method's line style; a registered controller beyond the paper's (``index``: its place
    among them in the figure) is drawn dash-dotted in a colour of its own."""
    return METHOD_STYLE.get(method, {"color": EXTRA_COLORS[index % len(EXTRA_COLORS)], "ls": "-."})


def _extras(records, skip=tuple(METHOD_STYLE), **kw) -> list["Record"]:
    """One run per method not in ``skip`` (by default: beyond the paper's, a registered
    controller run as a third method), in run order, Eq. 11 exact or no reading preferred:
    every figure draws them next to the methods it draws itself, labelled with the run's label
    (the registered display names of the method and of its models' construction)."""
    chosen: dict = {}
    for r in _pick(records, **kw):
        if r.method in skip:
            continue
        if r.method not in chosen or (chosen[r.method].reading not in ("", "exact") and r.reading in ("", "exact")):
            chosen[r.method] = r
    return list(chosen.values())


def _draw_extra_paths(ax, records, skip=tuple(METHOD_STYLE), **kw) -> None:
    for i, rec in enumerate(_extras(records, skip, **kw)):
        st = _style(rec.method, i)
        d = rec.result.data
        ax.plot(d["x"], d["y"], color=st["color"], ls=st["ls"], lw=1.6, label=_legend(rec))
        _mark_end(ax, rec)


@dataclass
class Record:
    """One finished run as the figures see it."""

    run_id: str
    case: str
    method: str
    reading: str
    label: str
    result: object  # SimResult
    metrics: dict
    bounds: dict    # eps_max (rad) and omega_max (rad/s) of the run's MPC
    construction: str = ""   # the name of the construction of the models it steered with


def _pick(records: Sequence[Record], **kw) -> list[Record]:
    return [r for r in records if all(getattr(r, k) == v for k, v in kw.items())]


def _one(records, **kw) -> Record | None:
    found = _pick(records, **kw)
    return found[0] if found else None


def _status_text(rec: Record) -> str:
    m = rec.metrics
    if m["status"] == "reached":
        return f"reached at {m['time_to_goal']:.1f} s"
    return f"{m['status'].upper()} at {m['duration']:.1f} s"


def _legend(rec: Record) -> str:
    """The run's own label (method, heading law, Eq. 11 reading) and how it ended."""
    return f"{rec.label}: {_status_text(rec)}"


def _draw_obstacles(ax, result, color="tab:orange", label="equivalent ellipse (d_e = R_o)", rect=False):
    """A run's obstacle models (safety boundaries d_e = R_o, from ``result.models``) and, with
    ``rect``, the world's physical shapes."""
    obs = result.models
    for i in range(len(obs) if obs is not None else 0):
        sr = float(np.sqrt(obs.R[i]))
        w, h = 2 * obs.a[i] * sr, 2 * obs.b[i] * sr
        ang = float(np.degrees(obs.theta[i]))
        c = (obs.cx[i], obs.cy[i])
        ax.add_patch(EllipsePatch(c, w, h, angle=ang, fill=True, alpha=0.15, color=color,
                                  label=label if i == 0 else None))
        ax.add_patch(EllipsePatch(c, w, h, angle=ang, fill=False, color=color, lw=1.2))
    if rect:
        _draw_world(ax, result.world)


def _draw_world(ax, world, label=None):
    from blfmpc.geometry.world import rectangle_params

    if label is None:
        rect = all(hasattr(o, "vertices") and rectangle_params(o) is not None for o in world.obstacles)
        label = "physical rectangle" if rect else "physical obstacle"
    for i, o in enumerate(world.obstacles):
        xy = np.asarray(o.geometry.exterior.coords)
        ax.add_patch(PolygonPatch(xy, closed=True, fill=True, color="tab:green", alpha=0.5,
                                  label=label if i == 0 else None))


def _endpoints(ax, scenario):
    ax.plot(*scenario.start[:2], "ks", ms=6, label="start P")
    ax.plot(*scenario.target, "o", color="gold", mec="k", ms=9, label="target P_T")


def _trajectory_axes(ax, title):
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)


def _mark_end(ax, rec: Record):
    d = rec.result.data
    if rec.metrics["status"] != "reached":
        ax.plot(d["x"][-1], d["y"][-1], "rx", ms=10, mew=2)
        ax.annotate(rec.metrics["status"], (d["x"][-1], d["y"][-1]), color="r",
                    textcoords="offset points", xytext=(5, 5))


def _time_series(ax, rec: Record, key: str, **kw):
    d = rec.result.data
    ax.plot(d["t"], d[key], **kw)


def fig05(records):
    """Figure 5: heading psi, desired heading psi_G and their error e_psiG, Table 2 cases."""
    cases = sorted({r.case for r in records})
    fig, axes = plt.subplots(2, len(cases), figsize=(5.2 * len(cases), 6), squeeze=False, sharex="col")
    for j, case in enumerate(cases):
        rec = _one(records, case=case, method="proposed", reading="exact") or _pick(records, case=case)[0]
        d = rec.result.data
        ax = axes[0, j]
        ax.plot(d["t"], d["psi"], color="tab:blue", label="heading psi")
        ax.plot(d["t"], d["psi_G"], color="tab:orange", ls="--", label="desired heading psi_G")
        ax.set_ylabel("angle (rad)")
        ax.set_title(f"({'ab'[j]}) Table 2 {case}: {_status_text(rec)}")
        ax.legend(loc="best")
        ax = axes[1, j]
        ax.plot(d["t"], d["e_psiG"], color="tab:red", label="error e_psiG = psi - psi_G")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("time t (s)")
        ax.set_ylabel("e_psiG (rad)")
        ax.legend(loc="best")
    fig.suptitle("Figure 5: heading tracking under the MPC (proposed, Eq. 11 exact)")
    return fig


def _legend_below(ax):
    """Legend under the axes, so long run labels never cover data or the axis labels."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, frameon=False)


def _bands(ax, level, label):
    ax.axhline(level, color="k", ls="--", lw=0.8, label=label)
    ax.axhline(-level, color="k", ls="--", lw=0.8)


def _shade_turn(ax, rec: Record):
    """Shade the time spent in the stop-and-turn branch of Eq. (10)."""
    d = rec.result.data
    turn = d["branch"] == BRANCH_TURN
    if not turn.any():
        return
    t = d["t"]
    edges = np.flatnonzero(np.diff(np.concatenate([[0], turn.astype(int), [0]])))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.85", zorder=0,
                   label="stop-and-turn branch" if k == 0 else None)


def _constraint_pair(records, key, ylabel, bound, band_label, title):
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.8), sharey=True)
    for ax, method, tag in zip(axes, ("proposed_unconstrained", "proposed"), ("(a) without constraints",
                                                                              "(b) with constraints")):
        rec = _one(records, method=method, reading="exact")
        if rec is None:
            continue
        _shade_turn(ax, rec)
        _time_series(ax, rec, key, color=_style(method)["color"], label=_legend(rec))
        _bands(ax, rec.bounds[bound], band_label.format(rec.bounds[bound]))
        ax.set_xlabel("time t (s)")
        ax.set_title(tag)
        _legend_below(ax)
    axes[0].set_ylabel(ylabel)
    fig.suptitle(title)
    return fig


def fig06(records):
    """Figure 6: heading error e_psiG with the MPC without (a) and with (b) constraints, Table 3."""
    return _constraint_pair(records, "e_psiG", "heading error e_psiG (rad)", "eps_max",
                            "bound |eps| = {:.3f} rad", "Figure 6: heading error, MPC without / with constraints (Table 3)")


def fig07(records):
    """Figure 7: angular velocity omega without (a) and with (b) constraints, Table 3."""
    return _constraint_pair(records, "omega", "angular velocity omega (rad/s)", "omega_max",
                            "bound |omega| = {:g} rad/s", "Figure 7: angular velocity, MPC without / with constraints (Table 3)")


def _trajectory(records, title, method="proposed", readings=("exact",), rect=False, ax=None, every_method=False):
    """``method``'s path under each of ``readings``, next to one run of each method beyond the
    paper's; ``every_method``: of each other method of the table too (the paper's baseline)."""
    skip = (method,) if every_method else tuple(METHOD_STYLE)
    fig = None
    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 5.5))
    first = True
    for reading in readings:
        rec = _one(records, method=method, reading=reading)
        if rec is None:
            continue
        if first:
            _draw_obstacles(ax, rec.result, rect=rect)
            _endpoints(ax, rec.result.world)
            first = False
        d = rec.result.data
        ax.plot(d["x"], d["y"], color=_style(method)["color"], ls=READING_STYLE[reading],
                lw=1.6, label=_legend(rec))
        _mark_end(ax, rec)
    others = _extras(records, skip)
    if first and others:   # the table did not run ``method``: draw the others' world
        _draw_obstacles(ax, others[0].result, rect=rect)
        _endpoints(ax, others[0].result.world)
    base = next((r for r in others if r.method == "baseline"), None)
    if base is not None:   # the baseline steers around circles of its own
        _draw_obstacles(ax, base.result, color="tab:pink", label="equivalent circle ([11])")
    _draw_extra_paths(ax, records, skip)
    _trajectory_axes(ax, title)
    if others:   # several methods' long labels: under the axes, off the paths
        _legend_below(ax)
    else:
        ax.legend(loc="upper left", fontsize=7)
    return fig


def fig08(records):
    """Figure 8: trajectory around a single elliptical obstacle, Table 4: the proposed method's
    path and one of each other method the table ran (the baseline, a registered controller)."""
    return _trajectory(records, "Figure 8: single obstacle (Table 4)", every_method=True)


def fig09(records):
    """Figure 9: trajectory among four obstacles, Table 5, under both readings of Eq. (11)."""
    return _trajectory(records, "Figure 9: four obstacles (Table 5), proposed", readings=("exact", "printed"))


def fig10(records):
    """Figure 10: equivalent ellipse (proposed) vs equivalent circle ([11]) around a rectangle, Table 6."""
    fig, ax = plt.subplots(figsize=(6.2, 5.8))
    prop = _one(records, method="proposed", reading="exact")
    base = _one(records, method="baseline", reading="exact")
    if prop is not None:
        _draw_obstacles(ax, prop.result, rect=True)
    if base is not None:
        _draw_obstacles(ax, base.result, color="tab:pink", label="equivalent circle ([11])")
    extra = _extras(records)
    if prop is None and base is None and extra:
        _draw_obstacles(ax, extra[0].result, rect=True)
    scen = (prop or base or extra[0]).result.world
    _endpoints(ax, scen)
    for rec in (prop, base):
        if rec is None:
            continue
        st = _style(rec.method)
        d = rec.result.data
        ax.plot(d["x"], d["y"], color=st["color"], ls=st["ls"], lw=1.6, label=_legend(rec))
        _mark_end(ax, rec)
    _draw_extra_paths(ax, records)
    _trajectory_axes(ax, "Figure 10: equivalent ellipse vs equivalent circle (Table 6)")
    ax.legend(loc="upper left", fontsize=7)
    return fig


def _compare_series(records, key, ylabel, title):
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for method in ("proposed", "baseline"):
        rec = _one(records, method=method, reading="exact")
        if rec is None:
            continue
        st = _style(method)
        _time_series(ax, rec, key, color=st["color"], ls=st["ls"], label=_legend(rec))
    for i, rec in enumerate(_extras(records)):
        if key in rec.result.data:   # a method that does not record the series is left out
            st = _style(rec.method, i)
            _time_series(ax, rec, key, color=st["color"], ls=st["ls"], label=_legend(rec))
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("time t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    _legend_below(ax)
    return fig


def fig11(records):
    """Figure 11: heading error e_psiG, proposed vs [11], Table 6."""
    return _compare_series(records, "e_psiG", "heading error e_psiG (rad)",
                           "Figure 11: heading error, proposed vs [11] (Table 6)")


def fig12(records):
    """Figure 12: angular velocity omega, proposed vs [11], Table 6."""
    return _compare_series(records, "omega", "angular velocity omega (rad/s)",
                           "Figure 12: angular velocity, proposed vs [11] (Table 6)")


def _s_axes(ax, records, case=None, reading="exact"):
    for method in ("proposed", "baseline"):
        kw = {"method": method, "reading": reading}
        if case is not None:
            kw["case"] = case
        rec = _one(records, **kw)
        if rec is None:
            continue
        d = rec.result.data
        S = s_index(d["t"], d["e_psiG"], d["v"], d["omega"])
        st = _style(method)
        ax.plot(d["t"][1:], S[1:], color=st["color"], ls=st["ls"],
                label=f"{_legend(rec)}; S_final = {rec.metrics['S_final']:.2f}")
    for i, rec in enumerate(_extras(records, **({"case": case} if case is not None else {}))):
        d = rec.result.data
        if "e_psiG" not in d:   # S needs the heading error
            continue
        S = s_index(d["t"], d["e_psiG"], d["v"], d["omega"])
        st = _style(rec.method, i)
        ax.plot(d["t"][1:], S[1:], color=st["color"], ls=st["ls"], label=f"{_legend(rec)}; S_final = {S[-1]:.2f}")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("S(t) (dimensionless)")
    _legend_below(ax)


def fig13(records):
    """Figure 13: potential-energy index S(t), proposed vs [11], Table 5, both Eq. (11) readings."""
    readings = [r for r in ("exact", "printed") if _pick(records, reading=r)]
    fig, axes = plt.subplots(1, len(readings), figsize=(6 * len(readings), 4), squeeze=False)
    for ax, reading, tag in zip(axes[0], readings, "ab"):
        _s_axes(ax, records, reading=reading)
        ax.set_title(f"({tag}) Eq. (11) {reading}")
    fig.suptitle("Figure 13: potential-energy index S(t) = ln int_0^t (e^2 + v^2 + omega^2)/2 dt, proposed vs [11] (Table 5)")
    return fig


def fig14(records):
    """Figure 14: S(t) at the 1 s step of Table 7, two cases, proposed vs [11]."""
    cases = sorted({r.case for r in records})
    fig, axes = plt.subplots(1, len(cases), figsize=(6 * len(cases), 4), squeeze=False)
    dt = records[0].result.settings.dt if records else float("nan")
    for ax, case, tag in zip(axes[0], cases, "ab"):
        _s_axes(ax, records, case=case)
        ax.set_title(f"({tag}) Table 7 {case}")
    fig.suptitle(f"Figure 14: S(t) = ln int_0^t (e^2 + v^2 + omega^2)/2 dt at a {dt:g} s step (Table 7)")
    return fig


def _model_name(rec: Record) -> str:
    """The registered display name of the construction the run's models came from."""
    from blfmpc.geometry.obstacles import CONSTRUCTIONS

    return CONSTRUCTIONS.display_name(rec.construction) if rec.construction in CONSTRUCTIONS else "model"


def fig_rotated(records):
    """Beyond the paper (``+exp=rotated``): per case, the physical (rotated) rectangle, each
    method's obstacle model (safety boundary d_e = R_o: the MVEE ellipse of the proposed method,
    the enclosing circle of [11]) and both trajectories."""
    cases = sorted({r.case for r in records})
    fig, axes = plt.subplots(1, len(cases), figsize=(5.0 * len(cases), 6.6), squeeze=False)
    for j, case in enumerate(cases):
        ax = axes[0, j]
        prop = _one(records, case=case, method="proposed", reading="exact")
        base = _one(records, case=case, method="baseline", reading="exact")
        if prop is not None:
            _draw_obstacles(ax, prop.result, label=f"proposed's model: {_model_name(prop)}", rect=True)
        if base is not None:
            _draw_obstacles(ax, base.result, color="tab:pink", label=f"[11]'s model: {_model_name(base)}",
                            rect=prop is None)
        extra = _extras(records, case=case)
        if prop is None and base is None and extra:
            _draw_obstacles(ax, extra[0].result, label=f"{extra[0].label}'s model: {_model_name(extra[0])}", rect=True)
        _endpoints(ax, (prop or base or extra[0]).result.world)
        named = [(prop, "proposed", -1), (base, "[11]", -1)] + [(r, r.label, i) for i, r in enumerate(extra)]
        for rec, who, index in named:
            if rec is None:
                continue
            st = _style(rec.method, index)
            d = rec.result.data
            clr = rec.metrics.get("clearance_world_m")
            ax.plot(d["x"], d["y"], color=st["color"], ls=st["ls"], lw=1.6,
                    label=f"{who}: {_status_text(rec)}, min distance to rectangle "
                          + ("-" if clr is None else f"{clr:.2f} m"))
            _mark_end(ax, rec)
        turn = case[3:] if case.startswith("rot") else ""
        _trajectory_axes(ax, f"({'abcd'[j]}) rectangle turned by {turn} deg" if turn else case)
        _legend_below(ax)
    fig.suptitle("Rotated Table 6 rectangle: proposed (MPC, Eq. 11 exact) vs [11] (tanh heading)")
    fig.tight_layout()
    return fig


def rotation_angle(case: str) -> float | None:
    """The turn of a rotation experiment's case from its name (``rot-45`` -> -45.0), None if not one."""
    try:
        return float(case[3:]) if case.startswith("rot") else None
    except ValueError:
        return None


def fig_rotation_sweep(records):
    """Beyond the paper (``+exp=rotation_sweep``, issue 22): path length and closest approach to
    the physical rectangle against the rectangle's turn, both methods (unfinished runs hollow)."""
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.4))
    for method, who in (("proposed", "proposed (MVEE ellipse)"), ("baseline", "[11] (enclosing circle)")):
        pts = sorted((rotation_angle(r.case), r) for r in records
                     if r.method == method and r.reading == "exact" and rotation_angle(r.case) is not None)
        if not pts:
            continue
        st = _style(method)
        ang = [a for a, _ in pts]
        for ax, key in zip(axes, ("path_length", "clearance_world_m")):
            val = [r.metrics.get(key) for _, r in pts]
            ax.plot(ang, val, color=st["color"], ls=st["ls"], marker="o", label=who)
            bad = [(a, v) for (a, r), v in zip(pts, val) if r.metrics["status"] != "reached"]
            if bad:
                ax.plot(*zip(*bad), "o", mfc="white", mec=st["color"], ms=9, label=f"{who}: did not reach P_T")
    for ax, ylab in zip(axes, ("path length P -> P_T (m)", "closest approach to the rectangle (m)")):
        ax.set_xlabel("rectangle turned by (deg; the path runs at +45 deg)")
        ax.set_ylabel(ylab)
        ax.set_xticks(range(-90, 91, 30))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_title("(a) path length")
    axes[1].set_title("(b) clearance to the physical rectangle")
    fig.suptitle("Table 6's rectangle turned through a half turn: proposed (MPC, Eq. 11 exact) vs [11]")
    fig.tight_layout()
    return fig


FIGURES: dict[str, Callable[[Sequence[Record]], plt.Figure]] = {
    "fig05": fig05, "fig06": fig06, "fig07": fig07, "fig08": fig08, "fig09": fig09,
    "fig10": fig10, "fig11": fig11, "fig12": fig12, "fig13": fig13, "fig14": fig14,
    "fig_rotated": fig_rotated, "fig_rotation_sweep": fig_rotation_sweep,
}


# ----------------------------------------------------------------------------------------
# Beyond the paper (issue 13): Table 5 trajectories with and without the local-minimum remedies
# ----------------------------------------------------------------------------------------
ESCAPE_STYLE = {"none": {"color": "k", "ls": "-", "lw": 2.0, "zorder": 4},
                "vortex": {"color": "tab:red", "ls": "--", "lw": 1.6, "zorder": 5},
                "random_walk": {"color": "tab:green", "ls": "-", "lw": 0.8, "alpha": 0.7, "zorder": 3}}


def _escape_arm(rec: Record) -> str:
    """The remedy arm of a run of the table5_escape experiment, from its run id's suffix."""
    tail = rec.run_id.split("__")[3] if rec.run_id.count("__") >= 3 else "none"
    return "random_walk" if tail.startswith("random_walk") else tail


def _at_rest(m: dict) -> bool:
    """Reached P_T, or ended within 1 cm of the field's rest point next to it."""
    return bool(m["reached"] or (m.get("final_to_rest") is not None and m["final_to_rest"] < 0.01))


def _escape_status(m: dict) -> str:
    if m["reached"]:
        return f"reached at {m['time_to_goal']:.1f} s"
    if _at_rest(m):
        return (f"at the field's rest point, {m['final_distance']:.2f} m from P_T"
                + (f", from {m['time_to_rest']:.1f} s" if m.get("time_to_rest") is not None else ""))
    return f"{m['status']} {m['final_distance']:.1f} m from P_T"


def fig_escape(records):
    """Table 5 (four obstacles) with and without each local-minimum remedy (blfmpc.guidance.escape):
    one panel per method and Eq. (11) reading; black the paper's method, red dashed the vortex,
    green the random walk (one line per seed); circles mark where an episode switched on."""
    methods = [m for m in ("proposed", "baseline") if _pick(records, method=m)]
    readings = [r for r in ("exact", "printed") if _pick(records, reading=r)]
    fig, axes = plt.subplots(len(methods), len(readings), figsize=(5.4 * len(readings), 6.0 * len(methods)),
                             squeeze=False)
    for i, method in enumerate(methods):
        for j, reading in enumerate(readings):
            ax = axes[i][j]
            recs = _pick(records, method=method, reading=reading)
            if not recs:
                continue
            _draw_obstacles(ax, recs[0].result, color="tab:blue" if method == "baseline" else "tab:orange",
                            label="safety boundary d_e = R_o")
            _endpoints(ax, recs[0].result.world)
            walks = [r for r in recs if _escape_arm(r) == "random_walk"]
            seen = set()
            for rec in recs:
                arm = _escape_arm(rec)
                d, m = rec.result.data, rec.metrics
                st = ESCAPE_STYLE[arm]
                if arm == "random_walk":
                    lab = None if arm in seen else (f"random walk, {len(walks)} seeds: "
                                                   f"{sum(_at_rest(r.metrics) for r in walks)} at the rest point next to P_T")
                else:
                    lab = f"{'paper (no remedy)' if arm == 'none' else arm}: {_escape_status(m)}"
                seen.add(arm)
                ax.plot(d["x"], d["y"], label=lab, **st)
                ax.plot(d["x"][-1], d["y"][-1], "x", color=st["color"], ms=8, mew=2, zorder=6)
                for ev in m.get("escape_events", []):
                    if ev[3] == 1.0:
                        ax.plot(ev[1], ev[2], "o", mfc="none", mec=st["color"], ms=9, zorder=6)
            ax.plot([], [], "o", mfc="none", mec="gray", label="episode switched on")
            ax.plot([], [], "x", color="gray", mew=2, label="end of run")
            _trajectory_axes(ax, f"{'proposed' if method == 'proposed' else '[11] circles'}, Eq. 11 {reading}")
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=6.5)
    fig.suptitle("Table 5 with local-minimum remedies (beyond the paper)")
    fig.tight_layout()
    return fig


FIGURES["fig_escape"] = fig_escape
