"""Table 5's trap, made robust or not (issue 11, item 6): ``python -m experiments.table5_search``.

For Table 5's scenario (proposed method, both Eq. 11 readings) this runs, as listed in
``conf/table5_search.yaml``:

* the field's own flow line from P (``blfmpc.sim.flowline.flow_line``) and the closed loop;
* a sweep of obstacle 1's gain K_o,1 and of each obstacle's sigma_i around Table 5's values;
* the other readings a reader may suspect (sigma as a standard deviation, Table 1's gains,
  a conic attractive term, a and b swapped, d_e with a^2, b^2 as multipliers, radicals lost in
  the extraction of Table 5 and their knife-edge variants).

Writes ``results/table5_search/metrics.json`` (per variant and reading: the closed loop's
status, final position and distance to P_T, the distance to the field's rest point next to P_T,
and where the flow line ends) and the figures ``paper_figures/table5_search_flow`` and
``paper_figures/table5_search_sweep`` (PNG and PDF). Exit 0 done, 2 config error, 130 interrupted.
"""

from __future__ import annotations

import copy
import math
import sys
import time
from pathlib import Path

import yaml

from blfmpc.pipeline.cli import EXIT_CONFIG, EXIT_INTERRUPTED
from blfmpc.pipeline.config import conf_dir
from blfmpc.pipeline.paths import output_root, shown
from blfmpc.pipeline.tables import execute

CONFIG = conf_dir() / "table5_search.yaml"
OUT = Path("results") / "table5_search" / "metrics.json"   # under the working directory (blfmpc.pipeline.paths)
KEEP = ("status", "reached", "final_distance", "final_x", "final_y", "final_d_G", "duration", "path_length",
        "target_equilibrium_offset", "final_to_target_equilibrium", "clearance_de", "S_rest")


def _sigma_std(obstacles):
    """sigma read as a standard deviation: exp(-(d_e - R_o) / (2 sigma^2)) is Eq. (4)'s form
    with sigma replaced by 2 sigma^2."""
    return [{**o, "sigma": 2.0 * o["sigma"] ** 2} for o in obstacles]


def _table1_gains(obstacles, defaults):
    """Table 1's K_o and sigma (conf/config.yaml's obstacle defaults) for every obstacle."""
    return [{**o, "K_o": defaults["K_o"], "sigma": defaults["sigma"]} for o in obstacles]


def _ab_swapped(obstacles):
    return [{**o, "a": o["b"], "b": o["a"]} for o in obstacles]


def _de_inverse(obstacles):
    """d_e = a^2 e_x^2 + b^2 e_y^2 is Eq. (3) with semi-axes 1/a, 1/b."""
    return [{**o, "a": 1.0 / o["a"], "b": 1.0 / o["b"]} for o in obstacles]


RADICAL_KEYS = ("a", "b", "sigma")


def radicals(obstacles, which: dict):
    """Table 5 read with radicals lost in extraction (issue 22, item 7): each listed value
    replaced by its square root, ``which`` = {parameter: [1-based obstacle indices]}, e.g.
    {"a": [1, 2, 4]} turns a_1 = 2 into sqrt 2."""
    out = [dict(o) for o in obstacles]
    for key, idx in which.items():
        for i in idx:
            out[i - 1][key] = math.sqrt(out[i - 1][key])
    return out


TRANSFORMS = {"none": lambda obs, d: obs, "sigma_std": lambda obs, d: _sigma_std(obs),
              "table1_gains": _table1_gains, "ab_swapped": lambda obs, d: _ab_swapped(obs),
              "de_inverse": lambda obs, d: _de_inverse(obs),
              "radicals": None}   # needs the alternative's `radicals` map: applied by `transform`


def transform(alt: dict, obstacles, defaults):
    """The alternative ``alt``'s change of Table 5's obstacles."""
    if alt["transform"] == "radicals":
        return radicals(obstacles, alt["radicals"])
    return TRANSFORMS[alt["transform"]](obstacles, defaults)


def load_search(path: Path = CONFIG) -> dict:
    """conf/table5_search.yaml, checked: raises ConfigError naming the key of a bad value."""
    from blfmpc.errors import ConfigError, require_regular_file

    p = require_regular_file("search", path, max_bytes=2 ** 20)
    try:
        spec = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError("search", str(path), f"cannot be read as YAML ({' '.join(str(exc).split())[:160]})") from None
    try:
        return _checked_search(spec)
    except (KeyError, TypeError, AttributeError, IndexError) as exc:
        raise ConfigError("search", str(path), f"is not a search spec like conf/table5_search.yaml "
                                               f"({type(exc).__name__}: {exc})") from None


def _checked_search(spec) -> dict:
    from blfmpc.errors import ConfigError

    for i, alt in enumerate(spec["alternatives"]):
        if alt.get("transform") not in TRANSFORMS:
            raise ConfigError(f"alternatives[{i}].transform", alt.get("transform"), f"must be one of {', '.join(TRANSFORMS)}")
        if alt["transform"] == "radicals":
            r = alt.get("radicals")
            if not (isinstance(r, dict) and r and set(r) <= set(RADICAL_KEYS) and all(
                    isinstance(v, list) and v and all(isinstance(j, int) and not isinstance(j, bool) and 1 <= j <= 4
                                                      for j in v) for v in r.values())):
                raise ConfigError(f"alternatives[{i}].radicals", r,
                                  f"must map some of {', '.join(RADICAL_KEYS)} to lists of obstacle numbers 1-4")
    sw = spec["sweeps"]["K_o1"]
    if not (isinstance(sw["start"], int) and isinstance(sw["stop"], int) and 0 < sw["start"] <= sw["stop"]):
        raise ConfigError("sweeps.K_o1", f"{sw['start']}..{sw['stop']}", "must be integers with 0 < start <= stop")
    if not all(isinstance(x, (int, float)) and x > 0 for x in spec["sweeps"]["sigma"]["factors"]):
        raise ConfigError("sweeps.sigma.factors", spec["sweeps"]["sigma"]["factors"], "must be positive numbers")
    st = spec.get("stability") or {}
    d = st.get("draws", 0)
    if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= 64:
        raise ConfigError("stability.draws", d, "must be an integer from 0 to 64")
    for key in ("K_o1", "sigma_factors"):
        v = st.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise ConfigError(f"stability.{key}", v, "must be a list of numbers")
    for key in ("goal_tol", "g_tol", "s_max", "max_step"):
        v = spec["flow"].get(key)
        if not (isinstance(v, (int, float)) and v > 0):
            raise ConfigError(f"flow.{key}", v, "must be a positive number")
    return spec


def _base_cfg(spec: dict, overrides=()) -> dict:
    from blfmpc.pipeline.config import compose

    return compose([f"+exp={spec['base']}", f"experiment.methods=[{spec['method']}]",
                    f"experiment.readings=[{','.join(spec['readings'])}]", "output.write_figures=false",
                    "output.progress=false", *overrides])


def _with_obstacles(cfg: dict, obstacles: list[dict]) -> dict:
    cfg = copy.deepcopy(cfg)
    cfg["experiment"]["cases"][0]["obstacles"] = obstacles
    return cfg


def evaluate_variant(cfg: dict, flow: dict, keep_lines: bool = False, probe: int = 0) -> dict:
    """Closed loop and flow line of every run of ``cfg``: ``{reading: {closed: {...}, flow: {...}}}``;
    ``probe`` > 0: the closed loop's stability block too (issue 18, ``closed.stability``)."""
    from blfmpc.analysis.stability import restrict
    from blfmpc.sim.flowline import flow_line
    from blfmpc.pipeline.config import build
    from blfmpc.guidance.field import equilibrium_near
    res = execute(cfg, probe=probe)
    if res["interrupted"]:
        raise KeyboardInterrupt(res["interrupted"])
    runs, _ = build(cfg)
    out = {}
    for spec in runs:
        m = res["metrics"][spec.run_id]
        obs = spec.models
        fp = spec.metric_args["field"]
        if fp is None:   # a method without the paper's field has no flow line of it
            continue
        target = spec.world.target
        fl = flow_line(spec.world.start[:2], target, obs, fp, goal_tol=flow["goal_tol"], g_tol=flow["g_tol"],
                       s_max=flow["s_max"], max_step=flow["max_step"])
        ex, ey, _stable, ok = equilibrium_near(target[0], target[1], target, obs, fp)
        entry = {"closed": {k: m.get(k) for k in KEEP} | ({"stability": restrict(m["stability"], KEEP)}
                                                           if m.get("stability") else {}),
                 "flow": {"status": fl.status, "end_x": float(fl.x[-1]), "end_y": float(fl.y[-1]),
                          "end_distance": fl.end_distance, "end_g": fl.end_g, "length": float(fl.s[-1]),
                          "end_to_target_equilibrium": float(math.hypot(fl.x[-1] - ex, fl.y[-1] - ey)) if ok else None}}
        if keep_lines:
            entry["line"] = (fl.x, fl.y)
            entry["result"] = res["records"][[r.run_id for r in res["records"]].index(spec.run_id)].result
        out[spec.reading] = entry
    return out


def probe_plan(spec: dict) -> tuple[int, set, set]:
    """issue 18: (draws, K_o,1 values, sigma factors) whose closed loops are probed; every
    alternative is. A documented subset (conf/table5_search.yaml ``stability``): probing all
    218 closed loops would multiply the stage's time by 1 + draws."""
    st = spec.get("stability") or {}
    return int(st.get("draws", 0)), {float(k) for k in st.get("K_o1", [])}, {float(x) for x in st.get("sigma_factors", [])}


def run_search(spec: dict, log=print, keep_lines: bool = False) -> dict:
    """Every variant of ``spec`` (see conf/table5_search.yaml)."""
    draws, probe_K, probe_sigma = probe_plan(spec)
    base = _base_cfg(spec)
    table5 = base["experiment"]["cases"][0]["obstacles"]
    defaults = base["obstacle"]
    doc: dict = {"stability_probe": {"draws": draws, "alternatives": "all", "K_o1": sorted(probe_K),
                                     "sigma_factors": sorted(probe_sigma),
                                     "note": "closed loops only (the flow line is an ODE solve from P, not probed)"},
                 "scenario": {"start": base["experiment"]["cases"][0]["start"],
                              "target": base["experiment"]["cases"][0]["target"], "obstacles": table5},
                 "flow_settings": spec["flow"], "alternatives": {}, "K_o1": {}, "sigma": {}}
    lines = {}
    t0 = time.perf_counter()
    for alt in spec["alternatives"]:
        cfg = _base_cfg(spec, alt["overrides"])
        cfg = _with_obstacles(cfg, transform(alt, copy.deepcopy(table5), defaults))
        r = evaluate_variant(cfg, spec["flow"], keep_lines=keep_lines, probe=draws)
        if keep_lines:
            lines[alt["key"]] = {rd: (v.pop("line"), v.pop("result")) for rd, v in r.items()}
        doc["alternatives"][alt["key"]] = {"name": alt["name"], "what": alt["what"], "why": alt["why"],
                                           "contradicts_text": alt["contradicts_text"],
                                           "obstacles": cfg["experiment"]["cases"][0]["obstacles"],
                                           "overrides": list(alt["overrides"]), "readings": r}
        log(f"[alternative] {alt['key']}: " + ", ".join(f"{rd} {v['closed']['status']} {v['closed']['final_distance']:.2f} m"
                                                       for rd, v in r.items()) + f" ({time.perf_counter() - t0:.0f} s)")
    sw = spec["sweeps"]["K_o1"]
    i = sw["obstacle"]
    for K in range(int(sw["start"]), int(sw["stop"]) + 1):
        obs = copy.deepcopy(table5)
        obs[i]["K_o"] = float(K)
        doc["K_o1"][str(K)] = evaluate_variant(_with_obstacles(base, obs), spec["flow"],
                                               probe=draws if float(K) in probe_K else 0)
        log(f"[K_o,{i + 1} = {K}] " + ", ".join(f"{rd} {v['closed']['status']} {v['closed']['final_distance']:.2f} m"
                                            for rd, v in doc["K_o1"][str(K)].items()) + f" ({time.perf_counter() - t0:.0f} s)")
    for j in range(len(table5)):
        doc["sigma"][str(j + 1)] = {}
        for fac in spec["sweeps"]["sigma"]["factors"]:
            obs = copy.deepcopy(table5)
            obs[j]["sigma"] = round(table5[j]["sigma"] * float(fac), 12)
            r = evaluate_variant(_with_obstacles(base, obs), spec["flow"],
                                 probe=draws if float(fac) in probe_sigma else 0)
            doc["sigma"][str(j + 1)][f"{fac:g}"] = {"sigma": obs[j]["sigma"], "readings": r}
            log(f"[sigma_{j + 1} x {fac:g} = {obs[j]['sigma']:.4g}] " + ", ".join(
                f"{rd} {v['closed']['status']} {v['closed']['final_distance']:.2f} m" for rd, v in r.items())
                + f" ({time.perf_counter() - t0:.0f} s)")
    return (doc, lines) if keep_lines else doc


def figure_flow(doc: dict, lines: dict):
    """One panel per alternative: its safety ellipses, the flow line from P and the closed-loop
    path under both readings, and where each ends."""
    import matplotlib.pyplot as plt

    from blfmpc.analysis.plotting import _draw_obstacles, _endpoints

    keys = list(doc["alternatives"])
    ncol = 3
    nrow = math.ceil(len(keys) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.0 * ncol, 4.1 * nrow), squeeze=False)
    style = {"exact": ("tab:red", "-"), "printed": ("tab:blue", ":")}
    for ax, key in zip(axes.flat, keys):
        runs = lines[key]
        res0 = next(iter(runs.values()))[1]
        _draw_obstacles(ax, res0)
        for rd, ((fx, fy), res) in runs.items():
            c, ls = style[rd]
            ax.plot(fx, fy, color=c, ls=ls, lw=1.6, label=f"flow line, Eq. 11 {rd}")
            ax.plot(res.data["x"], res.data["y"], color=c, ls=ls, lw=0.8, alpha=0.5, label=f"closed loop, {rd}")
            ax.plot(fx[-1], fy[-1], "x", color=c, ms=8)
        _endpoints(ax, res0.world)
        ax.set_title(doc["alternatives"][key]["name"], fontsize=9)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    h, lab = axes.flat[0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=4, bbox_to_anchor=(0.5, -0.02))
    fig.suptitle("Table 5: flow line dp/ds = g/|g| from P (x: where it ends) and the closed loop, per reading")
    fig.tight_layout(rect=(0, 0.05, 1, 0.97))
    return fig


def figure_sweep(doc: dict):
    """Final distance to P_T against K_o,1 and against each sigma_i (closed loop and flow line)."""
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    floor = 1e-3
    for rd, c in (("exact", "tab:red"), ("printed", "tab:blue")):
        K = [float(k) for k in doc["K_o1"]]
        a1.plot(K, [max(v[rd]["closed"]["final_distance"], floor) for v in doc["K_o1"].values()], "o-", ms=3,
                color=c, label=f"closed loop, Eq. 11 {rd}")
        a1.plot(K, [max(v[rd]["flow"]["end_distance"], floor) for v in doc["K_o1"].values()], "x--", ms=4,
                color=c, alpha=0.6, label=f"flow line, {rd}")
    a1.axvline(doc["scenario"]["obstacles"][0]["K_o"], color="grey", lw=0.8, ls="--", label="Table 5 value")
    a1.set_yscale("log")
    a1.set_xlabel("K_o,1 (obstacle 1's gain, dimensionless)")
    a1.set_ylabel("final distance to P_T (m)")
    a1.set_title("Sweep of K_o,1 (others as Table 5)")
    colors = ("tab:orange", "tab:green", "tab:purple", "tab:brown")
    markers = ("o", "s", "^", "v")
    for j, (name, sw) in enumerate(doc["sigma"].items()):
        fac = [float(f) for f in sw]
        for rd, ls in (("exact", "-"), ("printed", ":")):
            a2.plot(fac, [max(v["readings"][rd]["closed"]["final_distance"], floor) for v in sw.values()], ls=ls,
                    marker=markers[j % 4], ms=4 + j, mfc="none", color=colors[j % 4], label=f"sigma_{name}, {rd}")
    a2.set_yscale("log")
    a2.set_xlabel("sigma_i / Table 5's sigma_i")
    a2.set_ylabel("final distance to P_T (m), closed loop")
    a2.set_title("Sweep of each sigma_i (others as Table 5)")
    a2.legend(fontsize=7, ncol=4, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    a1.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    fig.tight_layout()
    return fig


def main(argv=None) -> int:
    from blfmpc.pipeline.helptext import answer_help

    if answer_help(argv, __doc__, "usage: python -m experiments.table5_search [path/to/search.yaml]"):
        return 0
    from blfmpc.errors import CompositionError, ConfigError
    from blfmpc.pipeline.io import atomic_write_json, save_figure

    import matplotlib.pyplot as plt

    log = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    from blfmpc.pipeline.cli import path_argument

    given, code = path_argument(list(sys.argv[1:] if argv is None else argv),
                                "usage: python -m experiments.table5_search [path/to/search.yaml]")
    if code is not None:
        return code
    try:
        spec = load_search(Path(given) if given else CONFIG)
        doc, lines = run_search(spec, log=log, keep_lines=True)
    except (CompositionError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("interrupted: previous results/table5_search left intact", file=sys.stderr)
        return EXIT_INTERRUPTED
    root = output_root()
    figs = root / "paper_figures"
    for name, fig in (("table5_search_flow", figure_flow(doc, lines)),
                      ("table5_search_sweep", figure_sweep(doc))):
        save_figure(fig, figs / name)
        plt.close(fig)
        log(f"figure {shown(figs / name)}.png")
    atomic_write_json(root / OUT, doc)
    print(f"wrote {shown(root / OUT)}")
    return 0
