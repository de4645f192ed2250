"""Issue 12's grid: ``python -m experiments.marine [key=value ...]`` (``+exp=marine`` is implied),
the same command as ``python -m experiments.run +exp=marine`` and ``python -m blfmpc +exp=marine``
(`main`; experiments/marine.py is its command-line wrapper).

The Table 4, 5 and 6 scenarios (their cases from conf/exp/<table>.yaml) on the marine plant
(``plant=marine``), both methods, over ``experiment.grid`` of conf/exp/marine.yaml: current
speeds x directions (relative to each case's start->target bearing; V_c = 0 once) x dead-zone
widths. Each grid point is the composed config with the ``marine`` section changed
(current.speed, current.direction, deadzone.*) and built by ``blfmpc.pipeline.config.build`` like any
table, so the safety inflation, the collision rule and the metrics are the core's. A start or
target inside a method's (hull-inflated) safety set cannot be posed: that run is recorded as
``infeasible`` (not a failure of the loop, counted as not reached). ``experiment.grid.arms``
(issue 21) adds arms beside the methods: a method with config keys set on every grid point
(the robust variant's parts, `grid_arms`). The grid runs on the hull only: another
``plant`` and a bad value in the ``marine`` section it starts from (even one the grid then
overwrites, e.g. ``marine.current.speed=nan``) are refused with the one-line error and exit 2
before anything is locked or written (`check_grid_config`, issue 23).

Writes, through ``blfmpc.pipeline.io.TableWriter`` (all at once, under the table lock), ``results/marine/``:
``metrics.json`` (every run's metrics plus the grid values and ``drift_vs_still_m``, the largest
distance of the path from the same case's, method's and dead zone's still-water path),
``summary/<method>__dz<w>__Vc<V>.json`` (``blfmpc.pipeline.summary``'s seven columns over each cell's
runs, the status column counting them, for ``dvc metrics show``) and
the figures ``fig_marine_traj`` (paths under a 0.3 m/s current with the hull footprint) and
``fig_marine_success`` (success rate vs current speed per method and dead zone), PNG and PDF.
Progress: one line per run on stderr. Exit codes as experiments.run (0, 1, 2, 130).
"""

from __future__ import annotations

import copy
import math
import sys
import time

from blfmpc.pipeline.cli import EXIT_INTERRUPTED, main_with

USAGE = """usage: python -m experiments.marine [key=value ...]

Run conf/exp/marine.yaml's grid (Tables 4-6 on the 3-DOF USV under current and dead zones) and
write results/marine/ (metrics.json, summary/, fig_marine_traj, fig_marine_success);
-m sweeps (-m sim.t_max=10,20) write each job under results/sweeps/marine/<job>/ instead.
Overrides as for experiments.run, e.g. experiment.grid.jobs=1 sim.t_max=60.
Exit codes: 0 done, 1 I/O error or locked, 2 configuration error, 130 interrupted."""

DIRECTION_NAMES = {0.0: "following", 90.0: "beam, to the left", 180.0: "head", 270.0: "beam, to the right"}
THIN = 10   # rows kept for the figures and the still-water distance (every 0.1 s at dt = 0.01 s)


# ----------------------------------------------------------------------------------------
# grid
# ----------------------------------------------------------------------------------------
def _floats(grid: dict, key: str, lo: float | None = None, hi: float | None = None) -> list[float]:
    from blfmpc.errors import ConfigError

    vals = grid.get(key)
    if not isinstance(vals, list) or not vals:
        raise ConfigError(f"experiment.grid.{key}", vals, "must be a non-empty list of numbers")
    out = []
    for i, v in enumerate(vals):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ConfigError(f"experiment.grid.{key}[{i}]", v, "must be a finite number")
        if (lo is not None and v < lo) or (hi is not None and v >= hi):
            raise ConfigError(f"experiment.grid.{key}[{i}]", v, f"must be in [{lo}, {hi})")
        out.append(float(v))
    return out


def grid_points(grid: dict) -> list[dict]:
    """The (V_c, relative direction in deg or None, dead-zone width) points: V_c = 0 once per
    dead zone, every direction for each V_c > 0. Raises ConfigError on a bad grid value."""
    from blfmpc.errors import ConfigError

    if not isinstance(grid, dict):
        raise ConfigError("experiment.grid", grid, "must be a mapping")
    allowed = {"tables", "current_speed", "current_direction_deg", "deadzone_width", "jobs", "arms"}
    for k in grid:
        if k not in allowed:
            raise ConfigError(f"experiment.grid.{k}", grid[k], f"unknown key (allowed: {', '.join(sorted(allowed))})")
    speeds = _floats(grid, "current_speed", 0.0, math.inf)
    dirs = _floats(grid, "current_direction_deg", -360.0, 360.0)   # issue 23: 1e300 deg was accepted
    widths = _floats(grid, "deadzone_width", 0.0, 1.0)
    jobs = grid.get("jobs")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError("experiment.grid.jobs", jobs, "must be an integer >= 1")
    if jobs > 1:   # the process pool is an optional package (blfmpc[pipeline])
        from blfmpc.pipeline.extras import require

        require("joblib", "experiment.grid.jobs", jobs, "for its process pool")
    pts = []
    for w in widths:
        for V in speeds:
            for d in ([None] if V == 0.0 else dirs):
                pts.append({"V_c": V, "dir_deg": d, "dz": w})
    return pts


def deadzone_section(width: float, n_min: float, n_max: float) -> dict:
    """The dead zone of ``width`` (fraction of the command range): break points w n_min, w n_max
    and slopes that map the rest of the range onto the full shaft-speed range."""
    b_l, b_r = width * n_min, width * n_max
    return {"b_left": b_l, "b_right": b_r, "m_left": n_min / (n_min - b_l), "m_right": n_max / (n_max - b_r)}


def run_id(table: str, method: str, pt: dict) -> str:
    cur = "Vc0.0" if pt["dir_deg"] is None else f"Vc{pt['V_c']:.1f}_dir{int(round(pt['dir_deg'])):03d}"
    return f"{table}__{method}__{cur}__dz{int(round(100 * pt['dz'])):02d}"


def point_config(cfg: dict, table: str, case: dict, method: str, pt: dict) -> dict:
    """``cfg`` with one case and method and the grid point's current and dead zone."""
    c = copy.deepcopy(cfg)
    marine = c["marine"]
    start, target = case["start"], case["target"]
    bearing = math.atan2(target[1] - start[1], target[0] - start[0])
    marine["current"]["speed"] = pt["V_c"]
    marine["current"]["direction"] = bearing + math.radians(pt["dir_deg"] or 0.0)
    pr = marine["propeller"]
    marine["deadzone"] = deadzone_section(pt["dz"], pr["n_min"], pr["n_max"])
    c["experiment"] = {**c["experiment"], "name": "marine", "cases": [{**case, "name": table}],
                       "methods": [method], "readings": None, "grid": None}
    return c


def grid_arms(cfg: dict) -> dict[str, dict]:
    """``experiment.grid.arms`` (issue 21): arm name -> {"method": a method of conf/exp, "set":
    {dotted config key: value}}, each run like a method beside experiment.methods, with its keys
    set on every grid point's config (the robust variant's parts). Raises ConfigError on a bad arm."""
    from blfmpc.errors import ConfigError

    arms = (cfg["experiment"].get("grid") or {}).get("arms") or {}
    if not isinstance(arms, dict):
        raise ConfigError("experiment.grid.arms", arms, "must be a mapping of arm name -> {method, set}")
    methods = list(cfg["experiment"].get("methods") or [])
    out = {}
    for name, arm in arms.items():
        key = f"experiment.grid.arms.{name}"
        if not isinstance(name, str) or not name.replace("_", "").isalnum() or name in methods:
            raise ConfigError(key, name, "must be a name of letters, digits and _ that is not one of experiment.methods")
        if not isinstance(arm, dict) or set(arm) != {"method", "set"}:
            raise ConfigError(key, arm, "must be a mapping with exactly the keys method and set")
        if arm["method"] not in ("proposed", "baseline"):
            raise ConfigError(f"{key}.method", arm["method"], "must be proposed or baseline")
        if not isinstance(arm["set"], dict):
            raise ConfigError(f"{key}.set", arm["set"], "must be a mapping of dotted config keys to values")
        for path in arm["set"]:
            node = cfg
            parts = str(path).split(".")
            for part in parts[:-1]:
                node = node.get(part) if isinstance(node, dict) else None
            if not isinstance(node, dict) or parts[-1] not in node or parts[0] in ("experiment", "plant", "output"):
                raise ConfigError(f"{key}.set.{path}", arm["set"][path], "must name an existing config key outside "
                                  "experiment, plant and output (the grid's, shared by every arm)")
        out[name] = {"method": arm["method"], "set": dict(arm["set"])}
    return out


def apply_set(c: dict, changes: dict) -> dict:
    """``c`` with each dotted key of ``changes`` set (in place; returns c)."""
    for path, value in changes.items():
        node = c
        parts = path.split(".")
        for part in parts[:-1]:
            node = node[part]
        node[parts[-1]] = copy.deepcopy(value)
    return c


def check_grid_config(cfg: dict) -> None:
    """Issue 23 item 2: the grid runs on the hull only, and the marine section it starts from
    must be valid even where the grid overwrites it (a NaN current speed is refused, not hidden
    by the grid's values). Raises ConfigError (exit 2) before anything is locked or written."""
    from blfmpc.errors import ConfigError
    from blfmpc.plants.marine import marine_params

    name = (cfg.get("plant") or {}).get("name")
    if name != "marine":
        raise ConfigError("plant.name", name, "must be marine: experiments.marine runs its grid on the 3-DOF hull "
                          "(the unicycle's tables are experiments.run)")
    p = marine_params(cfg["marine"])
    grid = cfg["experiment"].get("grid")
    grid_points(grid)
    u_max = hull_top_speed(cfg)
    for i, v in enumerate(grid["current_speed"]):
        if v >= u_max:
            raise ConfigError(f"experiment.grid.current_speed[{i}]", v,
                              f"must be below the hull's top speed U_max = 24.4 g / -marine.hull.X_u = {u_max:.4g} m/s "
                              "(Fossen's otter.py): a current at or above it carries the hull off whatever it steers")
    del p
    from blfmpc.pipeline.config import conf_dir

    tables = grid.get("tables")
    if isinstance(tables, list):
        names = sorted(q.stem for q in (conf_dir() / "exp").glob("*.yaml") if q.stem not in ("marine", "table1"))
        for i, t in enumerate(tables):
            if not isinstance(t, str) or t not in names:
                raise ConfigError(f"experiment.grid.tables[{i}]", t, f"must be a scenario table of conf/exp/ "
                                                                    f"(available: {', '.join(names)})")


def hull_top_speed(cfg: dict) -> float:
    """The hull's top speed (m/s) of ``marine.hull.X_u`` (`blfmpc.plants.marine.top_speed`)."""
    from blfmpc.plants.marine import top_speed

    return top_speed(float(cfg["marine"]["hull"]["X_u"]))


def check_arms(cfg: dict) -> None:
    """Issue 23 item 30: build one grid point's config of every method and arm (not every task)
    before the lock; a bad value an arm sets is ConfigError naming
    ``experiment.grid.arms.<arm>.set.<key>``. A case that cannot be posed (safety set) is left to
    the run, which records it infeasible."""
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.config import build
    from blfmpc.plants.marine import marine_params

    arms = grid_arms(cfg)
    seen = set()
    for rid, table, method, pt, c in tasks(cfg):
        if method in seen:
            continue
        seen.add(method)
        try:
            marine_params(c["marine"])
            build(c)
        except ConfigError as exc:
            if "safety set" in exc.rule:
                continue
            changed = arms.get(method, {}).get("set", {})
            hit = next((k for k in changed if exc.key == k or exc.key.startswith(k + ".") or k.startswith(exc.key + ".")
                        or exc.key.endswith("." + k.split(".")[-1]) and exc.key.split(".")[0] == k.split(".")[0]), None)
            if hit is not None:
                raise ConfigError(f"experiment.grid.arms.{method}.set.{hit}", changed[hit], exc.rule) from None
            raise


def tasks(cfg: dict) -> list[tuple[str, str, str, dict, dict]]:
    """(run id, table, method, grid point, point config) for every run, in a fixed order."""
    from blfmpc.pipeline.config import compose
    from blfmpc.errors import ConfigError

    exp = cfg["experiment"]
    grid = exp.get("grid")
    pts = grid_points(grid)
    tables = grid.get("tables")
    if not isinstance(tables, list) or not tables:
        raise ConfigError("experiment.grid.tables", tables, "must name at least one table of conf/exp/")
    methods = list(exp.get("methods") or [])
    arms = grid_arms(cfg)
    if not methods and not arms:
        raise ConfigError("experiment.methods", methods, "must name at least one method (or experiment.grid.arms one arm)")
    out = []
    for i, table in enumerate(tables):
        if not isinstance(table, str) or table in ("marine", "table1"):
            raise ConfigError(f"experiment.grid.tables[{i}]", table, "must be a scenario table of conf/exp/")
        cases = compose([f"+exp={table}"])["experiment"]["cases"]
        if len(cases) != 1:
            raise ConfigError(f"experiment.grid.tables[{i}]", table, "must have exactly one case")
        for method in methods:
            for pt in pts:
                out.append((run_id(table, method, pt), table, method, pt, point_config(cfg, table, cases[0], method, pt)))
        for arm, spec in arms.items():   # issue 21: the robust variant's arms
            for pt in pts:
                c = apply_set(point_config(cfg, table, cases[0], spec["method"], pt), spec["set"])
                out.append((run_id(table, arm, pt), table, arm, pt, c))
    return out


# ----------------------------------------------------------------------------------------
# one run (in a worker process)
# ----------------------------------------------------------------------------------------
def run_task(cfg: dict) -> dict:
    """Build and simulate one grid point; returns its metrics, a thinned path and the models
    (or ``{"status": "infeasible", ...}`` when the case cannot be posed for the method)."""
    from blfmpc.pipeline.config import build
    from blfmpc.errors import ConfigError
    from blfmpc.sim.metrics import run_metrics

    try:
        runs, _ = build(cfg)
    except ConfigError as exc:
        if "safety set" not in exc.rule:
            raise
        return {"metrics": {"status": "infeasible", "reached": False, "message": str(exc)}, "path": None, "models": None}
    spec = runs[0]
    res = spec.simulate()
    m = run_metrics(res, **spec.metric_args)
    from blfmpc.pipeline.tables import probe_run, stability_draws

    draws = stability_draws(cfg)
    if draws:   # issue 18: reruns from the start moved by a few ulps
        m["stability"] = probe_run(cfg, spec, m, draws)
    m["message"] = res.message
    d = res.data
    path = {k: d[k][::THIN].tolist() + [float(d[k][-1])] for k in ("t", "x", "y", "psi")}
    mo = spec.models
    models = {k: list(map(float, getattr(mo, k))) for k in ("cx", "cy", "a", "b", "R", "theta")}
    return {"metrics": m, "path": path, "models": models, "footprint": float(res.plant.footprint_radius)}


# ----------------------------------------------------------------------------------------
# aggregation
# ----------------------------------------------------------------------------------------
def still_distance(path: dict, still: dict) -> float:
    """Largest distance (m) from the points of ``path`` to the polyline points of ``still``
    (directed Hausdorff distance on the thinned paths, 0.1 s apart)."""
    import numpy as np
    from scipy.spatial import cKDTree

    d, _ = cKDTree(np.column_stack([still["x"], still["y"]])).query(np.column_stack([path["x"], path["y"]]))
    return float(np.max(d))


def success_table(runs: dict, methods, speeds, widths, tables=None) -> dict:
    """{method: {dz: {V_c: (reached, total)}}} over tables x directions (``tables``: a subset)."""
    out: dict = {}
    for m in methods:
        out[m] = {}
        for w in widths:
            out[m][w] = {}
            for V in speeds:
                sel = [r for r in runs.values() if r["method"] == m and r["dz"] == w and r["V_c"] == V
                       and (tables is None or r["table"] in tables)]
                out[m][w][V] = (sum(bool(r["reached"]) for r in sel), len(sel))
    return out


def summary_rows(runs: dict, methods, speeds, widths) -> dict[str, dict]:
    """``<method>__dz<w>__Vc<V>`` -> the row of ``blfmpc.pipeline.summary``'s seven columns over that
    cell's runs (tables x directions; the status column counts them, e.g. ``reached 3/12``)."""
    from blfmpc.pipeline.summary import table_row

    rows = {}
    for m in methods:
        for w in widths:
            for V in speeds:
                sel = {k: r for k, r in runs.items() if r["method"] == m and r["dz"] == w and r["V_c"] == V}
                rows[f"{m}__dz{int(round(100 * w)):02d}__Vc{V:g}"] = table_row(sel)
    return rows


def summarise(results: list) -> dict:
    """metrics.json's ``runs`` (with grid values and drift_vs_still_m) from the task results."""
    runs = {}
    still = {}
    for rid, table, method, pt, r in results:
        if pt["V_c"] == 0.0 and r["path"] is not None:
            still[(table, method, pt["dz"])] = r["path"]
    for rid, table, method, pt, r in results:
        m = dict(r["metrics"])
        m.update({"table": table, "method": method, "V_c": pt["V_c"], "dir_deg": pt["dir_deg"], "dz": pt["dz"]})
        ref = still.get((table, method, pt["dz"]))
        m["drift_vs_still_m"] = (round(still_distance(r["path"], ref), 6)
                                 if ref is not None and r["path"] is not None else None)
        runs[rid] = m
    return runs


# ----------------------------------------------------------------------------------------
# figures
# ----------------------------------------------------------------------------------------
def _draw_case(ax, world, models, footprint):
    import numpy as np
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Ellipse as EllipsePatch
    from matplotlib.patches import Polygon as PolygonPatch

    for i, o in enumerate(world.obstacles):
        ax.add_patch(PolygonPatch(np.asarray(o.geometry.exterior.coords), closed=True, color="tab:green", alpha=0.5,
                                  label="physical obstacle" if i == 0 else None))
    if models is not None:
        for i in range(len(models["cx"])):
            s = math.sqrt(models["R"][i])
            ax.add_patch(EllipsePatch((models["cx"][i], models["cy"][i]), 2 * models["a"][i] * s, 2 * models["b"][i] * s,
                                      angle=math.degrees(models["theta"][i]), fill=False, ls="--", color="tab:orange",
                                      label="safety set, hull-inflated" if i == 0 else None))
    ax.plot(*world.start[:2], "ks", ms=5, label="start")
    ax.plot(*world.target, "o", color="gold", mec="k", ms=8, label="target")
    ax.add_patch(CirclePatch(world.start[:2], footprint, fill=False, color="k", lw=0.8, ls=":",
                             label=f"hull footprint (r = {footprint:.2f} m)"))


def fig_traj(results: list, worlds: dict, methods, V_show: float, dz_show: float):
    """Paths of both methods on each table under V_c = V_show from every direction and in still
    water (dead zone dz_show), with the physical obstacles, each method's hull-inflated safety
    set and the hull footprint at the end of each path."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle as CirclePatch

    tables = list(worlds)
    fig, axes = plt.subplots(len(methods), len(tables), figsize=(4.8 * len(tables), 6.2 * len(methods)), squeeze=False)
    colors = {None: "k", 0.0: "tab:blue", 90.0: "tab:purple", 180.0: "tab:red", 270.0: "tab:cyan"}
    for i, method in enumerate(methods):
        for j, table in enumerate(tables):
            ax = axes[i][j]
            sel = [(pt, r) for _, t, m, pt, r in results if t == table and m == method and pt["dz"] == dz_show
                   and (pt["V_c"] == 0.0 or pt["V_c"] == V_show)]
            models = next((r["models"] for pt, r in sel if r["models"] is not None), None)
            fp = next((r["footprint"] for *_, r in results if r.get("footprint") is not None), 0.0)
            _draw_case(ax, worlds[table], models, fp)
            for pt, r in sel:
                st = r["metrics"]["status"]
                name = "still water" if pt["V_c"] == 0.0 else f"{V_show:g} m/s {DIRECTION_NAMES.get(pt['dir_deg'], pt['dir_deg'])}"
                if r["path"] is None:
                    ax.plot([], [], color=colors.get(pt["dir_deg"], "gray"), label=f"{name}: {st}")
                    continue
                p = r["path"]
                c = colors.get(pt["dir_deg"], "gray")
                ax.plot(p["x"], p["y"], color=c, lw=1.3, label=f"{name}: {st}")
                ax.add_patch(CirclePatch((p["x"][-1], p["y"][-1]), fp, fill=False, color=c, lw=0.8, ls=":"))
                if st != "reached":
                    ax.plot(p["x"][-1], p["y"][-1], "x", color=c, ms=8, mew=2)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("x (m)")
            ax.set_ylabel("y (m)")
            ax.set_title(f"{table}, {method} (dead zone {100 * dz_show:.0f} %)")
            ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.suptitle(f"Marine plant under a {V_show:g} m/s current (direction relative to the start-target line); "
                 "dotted circles: hull footprint at the start and at each path's end; x: not reached", fontsize=9)
    fig.tight_layout()
    return fig


def fig_success(runs: dict, methods, speeds, widths, tables):
    """Success rate (reached / runs over tables and directions; infeasible counts as not
    reached) vs current speed, one line per method and dead zone; a panel per table and all."""
    import matplotlib.pyplot as plt

    panels = [(t, [t]) for t in tables] + [("all tables", None)]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.8 * len(panels), 3.6), sharey=True, squeeze=False)
    ls = {w: s for w, s in zip(sorted(widths), ["-", "--", ":", "-."])}
    col = {"proposed": "tab:blue", "baseline": "tab:red"}
    mk = {"proposed": "o", "baseline": "s"}
    step = (max(speeds) - min(speeds)) / 80.0 if len(speeds) > 1 else 0.0
    for ax, (title, sub) in zip(axes[0], panels):
        tab = success_table(runs, methods, speeds, widths, sub)
        for i, m in enumerate(methods):
            for j, w in enumerate(widths):
                rate = [tab[m][w][V][0] / tab[m][w][V][1] if tab[m][w][V][1] else float("nan") for V in speeds]
                shift = step * (i * len(widths) + j - (len(methods) * len(widths) - 1) / 2.0)   # side by side, not on top
                ax.plot([V + shift for V in speeds], rate, ls=ls[w], marker=mk.get(m, "^"), ms=4,
                        color=col.get(m, "tab:gray"), label=f"{m}, dead zone {100 * w:.0f} %")
        ax.set_title(title)
        ax.set_xlabel("current speed V_c (m/s)")
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("success rate (reached / runs)")
    fig.suptitle("Success vs current speed over the current directions (markers offset sideways so that equal rates stay "
                 "visible; a run that cannot be posed counts as not reached)", fontsize=9)
    axes[0][-1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------------------
# entry
# ----------------------------------------------------------------------------------------
def execute(cfg: dict, log) -> dict:
    """All runs of the grid; ``{"results": [...], "interrupted": msg | None}``."""
    from blfmpc.pipeline import guard
    from blfmpc.pipeline.tables import stability_draws

    stability_draws(cfg)   # a bad output.stability_draws is one line here, not in a worker
    check_grid_config(cfg)
    todo = tasks(cfg)
    jobs = cfg["experiment"]["grid"]["jobs"]
    from blfmpc.pipeline.config import build

    for rid, *_, c in todo[:: max(1, len(todo) // 12)]:   # validate a sample in-process: a bad value is one line
        try:
            build(c)
        except Exception as exc:  # noqa: BLE001
            from blfmpc.errors import ConfigError

            if not (isinstance(exc, ConfigError) and "safety set" in exc.rule):
                raise
    guard.checkpoint("checked")
    results = []
    t0 = time.perf_counter()
    from blfmpc.pipeline.extras import pool_size

    jobs = pool_size(jobs, len(todo))
    if jobs == 1:
        gen = (run_task(c) for *_, c in todo)
    else:
        from joblib import Parallel, delayed

        gen = Parallel(n_jobs=jobs, return_as="generator")(delayed(run_task)(c) for *_, c in todo)
    for i, ((rid, table, method, pt, _), r) in enumerate(zip(todo, gen)):
        results.append((rid, table, method, pt, r))
        m = r["metrics"]
        log(f"[{i + 1}/{len(todo)}] {rid}: {m['status']}" +
            (f" at t = {m['duration']:.2f} s ({m['steps']} steps)" if "duration" in m else "") +
            f", {time.perf_counter() - t0:.0f} s elapsed")
        if guard.stop_requested():
            return {"results": results, "interrupted": f"run {i + 1}/{len(todo)} ({rid})"}
    return {"results": results, "interrupted": None}


def run(cfg: dict, sweep_index: int | None = None, overrides=()) -> dict:
    """Run the grid of the composed config ``cfg`` and write results/marine/ (the module text),
    or, as job ``sweep_index`` of a ``-m`` sweep, results/sweeps/marine/<job>/ as the tables do
    (``blfmpc.pipeline.tables.output_dirs``); returns the metrics document, or
    ``{"interrupted": where}`` when a signal stopped it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from blfmpc.pipeline import guard
    from blfmpc.pipeline.config import build
    from blfmpc.pipeline.io import TableWriter, table_lock
    from blfmpc.pipeline.summary import STALE, stage_rows
    from blfmpc.pipeline.tables import output_dirs

    exp, opt = cfg["experiment"], cfg["output"]
    log = (lambda msg: print(msg, file=sys.stderr, flush=True)) if opt["progress"] else (lambda *_: None)
    check_grid_config(cfg)   # before the lock: a wrong plant or a bad marine value overwrites nothing
    grid_arms(cfg)
    check_arms(cfg)          # every arm's config, one grid point each (issue 23 item 30)
    _, table_dir, _ = output_dirs(cfg, sweep_index, overrides)
    with table_lock(table_dir):
        out = execute(cfg, log)
        if out["interrupted"]:
            guard.note_interrupted(out["interrupted"])
            return {"interrupted": out["interrupted"]}
        results = out["results"]
        grid = exp["grid"]
        methods = list(exp["methods"]) + list(grid_arms(cfg))
        speeds = [float(v) for v in grid["current_speed"]]
        widths = [float(w) for w in grid["deadzone_width"]]
        runs = summarise(results)
        worlds = {}
        for rid, table, method, pt, c in tasks(cfg):
            if table not in worlds:
                c2 = copy.deepcopy(c)
                c2["experiment"]["methods"] = ["proposed"]
                c2["field"]["goal_factor"] = 0.0   # the world only (an arm's options are irrelevant here)
                c2["field"]["goal_scale"] = None
                c2["marine"]["robust"]["observer"] = False
                worlds[table] = build(c2)[0][0].world
        tab = success_table(runs, methods, speeds, widths)
        doc = {"experiment": "marine", "title": exp["title"], "grid": grid,
               "success": {m: {f"{w:g}": {f"{V:g}": list(tab[m][w][V]) for V in speeds} for w in widths} for m in methods},
               "runs": runs}
        with TableWriter(table_dir, {"experiment": "marine", "exp": "marine"}, stale_globs=STALE) as w:
            w.add_json(table_dir / "metrics.json", doc)
            stage_rows(w, summary_rows(runs, methods, speeds, widths))
            if opt["write_figures"]:
                shown = list(exp["methods"]) + [a for a in grid_arms(cfg)][-1:]   # the paper's, [11] and the last arm
                fig = fig_traj(results, worlds, shown, max(speeds), min(widths))
                w.add_figure(fig, table_dir / "fig_marine_traj")
                plt.close(fig)
                fig = fig_success(runs, methods, speeds, widths, list(worlds))
                w.add_figure(fig, table_dir / "fig_marine_success")
                plt.close(fig)
            guard.checkpoint("staged")
            w.commit()
    print(success_text(doc))
    return doc


def success_text(doc: dict) -> str:
    """The one-screen summary: reached / runs per method and dead zone at each V_c."""
    lines = [f"== marine: {doc['title']}", "success (reached / runs, over tables x directions):"]
    for m, by_w in doc["success"].items():
        for w, by_v in by_w.items():
            cells = "  ".join(f"V_c={V}: {a}/{b}" for V, (a, b) in by_v.items())
            lines.append(f"  {m:9s} dead zone {100 * float(w):3.0f} %: {cells}")
    return "\n".join(lines)


def _job(cfg: dict, overrides, index) -> int:
    res = run(cfg, index, overrides)
    return EXIT_INTERRUPTED if "interrupted" in res else 0


def main(argv=None) -> int:
    """``python -m experiments.marine [key=value ...]``: the grid's command line (``+exp=marine``
    added when no ``exp=`` is given); returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not any(a.lstrip("+").startswith("exp=") for a in argv):
        argv = ["+exp=marine", *argv]
    return main_with(argv, _job, USAGE)

