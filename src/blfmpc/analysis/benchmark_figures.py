"""The benchmark's figures (issue 9), drawn from its aggregates document and per-run table:
rates per status vs obstacle density with Wilson intervals (`fig_rates`), the paired
differences per metric (`fig_paired`), the share reached within a time budget per arm
(`fig_budget`, issue 20), and the gallery's pieces: the worst runs per arm
(`worst_cases`), one case drawn over its physical obstacles and model boundaries
(`draw_case`) and a small-palette GIF writer (`small_gif_writer`). The gallery's
re-simulation and writing live in `blfmpc.pipeline.benchmark.gallery`."""

from __future__ import annotations

import math
from typing import Mapping


def _is_num(v) -> bool:   # a numeric density level (as blfmpc.pipeline.benchmark.aggregate orders them)
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def fig_rates(doc: dict):
    import matplotlib.pyplot as plt

    main = ("reached", "collision", "stalled", "timeout")
    statuses = [s for s in doc["statuses"] if s in main or any(r[s]["count"] for r in doc["rates"])]
    levels = [lv for lv in doc["levels"]]
    xs = [float(lv) * 100 if _is_num(lv) else i for i, lv in enumerate(levels)]
    fig, axes = plt.subplots(1, len(statuses), figsize=(3.2 * len(statuses), 3.0), squeeze=False, sharey=True)
    for ax, s in zip(axes[0], statuses):
        for k, arm in enumerate(a["name"] for a in doc["arms"]):
            rows = {r["level"]: r for r in doc["rates"] if r["arm"] == arm}
            y = [rows[lv][s]["rate"] * 100 for lv in levels]
            lo = [y_ - rows[lv][s]["ci"][0] * 100 for y_, lv in zip(y, levels)]
            hi = [rows[lv][s]["ci"][1] * 100 - y_ for y_, lv in zip(y, levels)]
            off = (k - (len(doc["arms"]) - 1) / 2) * 0.25
            ax.errorbar([x + off for x in xs], y, yerr=[lo, hi], marker="o", ms=3, capsize=2, label=arm)
        ax.set_title(s)
        ax.set_xlabel("obstacle coverage (% of field)" if all(_is_num(v) for v in levels) else "set")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("share of runs (%), Wilson 95 % CI")
    axes[0][-1].legend(fontsize=7)
    fig.tight_layout()
    return fig


def fig_budget(doc: dict):
    """The share of each arm's runs at P_T within x L* / v_ref against x (issue 20, item 2), from
    the aggregates' ``reached_by_budget`` block (`blfmpc.analysis.stats.reached_by_budget`): an arm
    that is slow keeps rising with x, one that is stuck flattens. Beyond ``valid_to`` (the
    largest x every run of the arm had the time for) the curve is a lower bound and is dashed."""
    import matplotlib.pyplot as plt

    block = doc.get("reached_by_budget") or {}
    curves = [c for c in block.get("arms", []) if c.get("n")]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    if not curves:
        ax.axis("off")
        ax.text(0.5, 0.5, "no run with a shortest path L*: no budget curve", ha="center", va="center", fontsize=8)
        return fig
    for k, c in enumerate(curves):
        xs = list(c["x"])
        ys = [float("nan") if v is None else v * 100 for v in c["share"]]
        valid = c.get("valid_to")
        solid = [i for i, x in enumerate(xs) if valid is None or x <= valid + 1e-12]
        line, = ax.plot([xs[i] for i in solid], [ys[i] for i in solid], marker="o", ms=3, label=f"{c['arm']} (n = {c['n']})")
        rest = [i for i in range(len(xs)) if i not in solid]
        if rest:   # cut off: a lower bound, joined to the last solid point
            j = ([solid[-1]] if solid else []) + rest
            ax.plot([xs[i] for i in j], [ys[i] for i in j], ls="--", marker="o", ms=3, mfc="none", color=line.get_color())
    ax.set_xscale("log", base=2)
    ticks = sorted({x for c in curves for x in c["x"]})
    ax.set_xticks(ticks, [f"{x:g}" for x in ticks])
    ax.minorticks_off()
    ax.set_xlabel(f"time budget x, in units of L* / v_ref (v_ref = {block.get('v_ref', float('nan')):g} m/s)")
    ax.set_ylabel("runs at P_T within the budget (%)")
    ax.set_ylim(-2, 102)
    ax.grid(alpha=0.3, which="both")
    ax.set_title("reached by budget (dashed: runs cut off by t_max, a lower bound)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return fig


def fig_paired(df, doc: dict):
    import matplotlib.pyplot as plt
    import numpy as np

    comps = [c for c in doc["comparisons"] if c["n"] > 0]
    metrics = list(dict.fromkeys(c["metric"] for c in doc["comparisons"]))
    pairs = list(dict.fromkeys((c["a"], c["b"]) for c in doc["comparisons"]))
    if not metrics:   # no two arms differ in exactly one factor: nothing is paired
        fig, ax = plt.subplots(figsize=(4.8, 1.6))
        ax.axis("off")
        ax.text(0.5, 0.5, "no paired comparisons: no two arms differ in exactly one of\n"
                          "construction, controller, overrides", ha="center", va="center", fontsize=8)
        return fig
    fig, axes = plt.subplots(1, len(metrics), figsize=(2.6 * len(metrics) + 1.6, 0.5 + 0.5 * len(pairs) + 1.5), squeeze=False,
                             sharey=True)
    units = {"path_ratio": "-", "clearance_world_m": "m", "S_rest": "-", "tv_omega": "rad/s", "time_outside_omega": "s"}
    for ax, m in zip(axes[0], metrics):
        data, labels = [], []
        for a, b in pairs:
            x = df[df["arm"] == a].set_index("scenario")[m].astype(float)
            y = df[df["arm"] == b].set_index("scenario")[m].astype(float)
            d = (x - y).dropna()
            data.append(d[np.isfinite(d)].to_numpy())
            labels.append(f"{a} - {b}")
        labels = [f"{lab}" for lab in labels]
        ax.boxplot([d if len(d) else [np.nan] for d in data], orientation="horizontal", tick_labels=labels, showfliers=False,
                   whis=(5, 95))
        for i, d in enumerate(data):
            ax.annotate(f"n = {len(d)}", (0.02, i + 1 + 0.3), xycoords=("axes fraction", "data"), fontsize=6,
                        ha="left", va="center")
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel(f"{m} ({units.get(m, '-')})")
        ax.set_title(f"{m}: a - b", fontsize=8)
        ax.tick_params(axis="y", labelsize=7)
    fig.suptitle("paired differences on the same scenarios (box: IQR and median, whiskers: 5-95 %)", fontsize=8)
    del comps
    fig.tight_layout()
    return fig


SEVERITY = {"collision": 0, "diverged": 1, "stalled": 2, "timeout": 3, "reached": 4}


def worst_cases(df, per_arm: int) -> list[tuple[str, str]]:
    """(arm, scenario) of the worst runs per arm: by status severity (collision first), then
    the farthest final distance, then the largest path ratio; scenario id breaks ties."""
    out = []
    for arm, g in df.groupby("arm", sort=True):
        g = g.assign(_sev=g["status"].map(SEVERITY).fillna(9), _fd=-g["final_distance"].astype(float),
                     _pr=-g["path_ratio"].astype(float).fillna(0.0))
        g = g.sort_values(["_sev", "_fd", "_pr", "scenario"], kind="mergesort")
        out += [(arm, s) for s in g["scenario"].head(per_arm)]
    return out


def draw_case(ax, scenario: Mapping, res, models, title: str):
    """The physical obstacles (grey), the models' safety boundaries (dashed red), start, target
    and the path; returns the path's line and end marker (the animation moves them)."""
    import matplotlib.patches as mp
    import numpy as np

    for o in scenario["obstacles"]:
        if o["type"] == "polygon":
            ax.add_patch(mp.Polygon(o["vertices"], closed=True, fc="0.6", ec="k", lw=0.6))
        else:
            ax.add_patch(mp.Circle(o["center"], o["radius"], fc="0.6", ec="k", lw=0.6))
    for i in range(len(models)):   # the safety boundary d_e = R_o: semi-axes a sqrt(R_o), b sqrt(R_o) along theta
        r = math.sqrt(models.R[i])
        ax.add_patch(mp.Ellipse((models.cx[i], models.cy[i]), 2 * models.a[i] * r, 2 * models.b[i] * r,
                                angle=math.degrees(models.theta[i]), fill=False, ec="tab:red", lw=0.5, ls="--",
                                label="model safety boundary" if i == 0 else None))
    x, y = res.data["x"], res.data["y"]
    (line,) = ax.plot(x, y, color="tab:blue", lw=1.0, label="path")
    (dot,) = ax.plot(x[-1:], y[-1:], "o", color="tab:blue", ms=3)
    ax.plot(*scenario["start"][:2], "go", ms=4, label="start")
    ax.plot(*scenario["target"], "r*", ms=7, label="target")
    ax.set_aspect("equal")
    pts = np.r_[np.c_[x, y], [scenario["start"][:2], scenario["target"]]]
    for o in scenario["obstacles"]:
        pts = np.r_[pts, o["vertices"]] if o["type"] == "polygon" else np.r_[pts, [o["center"]]]
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=8)
    return line, dot


def small_gif_writer(fps: int):
    """matplotlib's PillowWriter with every frame mapped onto one 32-colour palette (that of the
    last frame, which holds the whole path) without dithering: ~15x smaller GIFs."""
    from matplotlib.animation import PillowWriter
    from PIL import Image

    class SmallGif(PillowWriter):
        def finish(self):
            frames = [f.convert("RGB") for f in self._frames]
            pal = frames[-1].quantize(colors=32, dither=Image.Dither.NONE)
            q = [f.quantize(palette=pal, dither=Image.Dither.NONE) for f in frames]
            q[0].save(self.outfile, save_all=True, append_images=q[1:], duration=int(1000 / self.fps), loop=0,
                      optimize=True)

    return SmallGif(fps=fps)
