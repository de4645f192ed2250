"""Write ``REPLICATION.md``, README's short summary list and the summary paragraph of the docs'
home page (``docs/index.md``) from the claims data file
``conf/claims.yaml`` and the committed metrics (``results/*/metrics.json``,
``results/interpretations/metrics.json``, ``results/table5_search/metrics.json``).
``python -m experiments.report``.

Every number of ours in the report comes from those files (the paper's are in the claims
file, paraphrased). Each verdict rule is stated once, as text in the claims file, and applied
once, by the pure function of ``blfmpc.analysis.claims.VERDICTS`` that the claim names; this
module loads the metrics and renders the Markdown: the claims table's rows (the runs each claim
reads, what we measured in words, the verdicts) are ``blfmpc.pipeline.claim_rows``, the Table 5
search's section ``blfmpc.pipeline.report_search``, the number formats and the rounding
sentence ``blfmpc.analysis.report_text``. tests/test_report.py tests each rule on small
synthetic metrics.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import yaml

from blfmpc.analysis.claims import arrived, at_rest
from blfmpc.analysis.report_text import cell, f, sensitivity_sentence
from blfmpc.pipeline.claim_rows import (TABLES, _claim_runs, _ours_cell, _verdict_cell, counts,
                                        evaluate_claims, short_summary, summary)
from blfmpc.pipeline.interpretations import load_choices
from blfmpc.pipeline.paths import work_tree
from blfmpc.pipeline.report_search import _brief, search_section

ROOT = work_tree()   # the checkout: results/, conf/, README.md, docs/index.md, REPLICATION.md
CLAIMS = ROOT / "conf" / "claims.yaml"
README = ROOT / "README.md"
DOCS_INDEX = ROOT / "docs" / "index.md"   # the long summary (REPLICATION.md's), between the same markers
SUMMARY_START, SUMMARY_END = "<!-- summary:start -->", "<!-- summary:end -->"


def _load(name: str) -> dict:
    from blfmpc.pipeline.cli import load_table_metrics

    return load_table_metrics(ROOT / "results", name)


CLAIM_KEYS = ("id", "label", "figure", "claim", "rule", "verdict", "paper", "short")   # every claim has these


def load_claims(path: Path | None = None) -> dict:
    """conf/claims.yaml (or ``path``), checked for the shape the report reads: ``thresholds``
    (name -> number) and ``claims`` (a list of mappings with `CLAIM_KEYS`, ``verdict`` a rule of
    `blfmpc.analysis.claims.VERDICTS`); anything else is a ConfigError naming the file and the
    entry, not a traceback later in the report."""
    from blfmpc.analysis.claims import VERDICTS
    from blfmpc.errors import ConfigError, require_regular_file

    path = CLAIMS if path is None else path
    key = str(_rel(path))
    p = require_regular_file("claims", path, max_bytes=2 ** 20)
    try:
        doc = yaml.safe_load(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ConfigError("claims", key, f"cannot be read as YAML ({' '.join(str(exc).split())[:160]})") from None
    if not isinstance(doc, dict) or set(doc) != {"thresholds", "claims"}:
        raise ConfigError("claims", key, "must be a mapping with exactly the keys thresholds, claims")
    th = doc["thresholds"]
    if not isinstance(th, dict) or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in th.values()):
        raise ConfigError(f"{key}: thresholds", th, "must map names to numbers")
    if not isinstance(doc["claims"], list) or not doc["claims"]:
        raise ConfigError(f"{key}: claims", doc["claims"], "must be a non-empty list of claims")
    for i, c in enumerate(doc["claims"]):
        if not isinstance(c, dict):
            raise ConfigError(f"{key}: claims[{i}]", c, "must be a mapping")
        missing = [k for k in CLAIM_KEYS if k not in c]
        if missing:
            raise ConfigError(f"{key}: claims[{i}]", c.get("id"), f"lacks {', '.join(missing)}")
        if c["verdict"] not in VERDICTS:
            raise ConfigError(f"{key}: claims[{i}].verdict", c["verdict"], f"must be one of {', '.join(sorted(VERDICTS))}")
    return doc


def _rel(path: Path) -> Path:
    try:
        return Path(path).resolve().relative_to(ROOT)
    except ValueError:
        return Path(path)


# ---------------------------------------------------------------------------------------
# Sections
# ---------------------------------------------------------------------------------------
def findings(R: dict, I: dict, th: dict, search: dict | None = None) -> list[str]:
    """Observations the claims table does not carry, each stated from the metrics."""
    L = ["## Findings behind the verdicts", ""]
    allruns = [(t, rid, m) for t in TABLES for rid, m in R[t]["runs"].items()]
    for t, rid, m in allruns:
        if m["status"] == "stalled":
            field_word = "V" if m["reading"] == "exact" else "the printed guidance field (not a gradient of V)"
            if at_rest(m, th):
                verdict = "arrives" if arrived(m, th) else f"does not count as arriving (more than {th['arrive_distance']} m)"
                L.append(f"- {t}/{rid} comes to rest at the field's rest point next to P_T, ({m['final_x']:.2f}, "
                         f"{m['final_y']:.2f}) m, {m['final_distance']:.2f} m from P_T, and {verdict}: the repulsive terms "
                         f"do not vanish at P_T, so the minimum of {field_word} sits off the target.")
            else:
                what = ("a local minimum of V between obstacles" if m["reading"] == "exact" else
                        "a stable equilibrium of the printed guidance field (not a gradient of V)")
                L.append(f"- {t}/{rid} is trapped at ({m['final_x']:.2f}, {m['final_y']:.2f}) m, {m['final_distance']:.2f} m "
                         f"from P_T, where the guidance vector has shrunk to d_G = {m['final_d_G']:.1e}: {what}, "
                         f"away from the target.")
    fb = sum(m["mpc_fallbacks"] for _, _, m in allruns)
    sb = I["slack_bound"]["variants"]
    fb_unb = sum(m.get("mpc_fallbacks", 0) for runs in sb["unbounded"]["tables"].values() for m in runs.values())
    fb_10 = sum(m.get("mpc_fallbacks", 0) for runs in sb["10"]["tables"].values() for m in runs.values())
    L.append(f"- With the slack bounded by kappa_max = 10 the QP is infeasible at some steps (when omega_G is large "
             f"the bound on omega cannot keep the predicted error inside pi/4 + 10): {fb} solves fell back to the "
             f"outer-branch correction over all paper tables; on the slack-bound variant tables {fb_10} with the bound "
             f"and {fb_unb} without it.")
    c1p, c1b = R["table7"]["runs"]["case1__proposed__exact"], R["table7"]["runs"]["case1__baseline__exact"]
    L.append(f"- Table 7 at a 1 s step: in case 1 the proposed method covers {c1p['path_length']:.2f} m and [11] "
             f"{c1b['path_length']:.2f} m in {c1p['duration']:.0f} s; both stay in the stop-and-turn branch, where "
             f"omega = omega_G - K_w tanh(e) with K_w = 5 over 1 s overshoots the heading error every step, so "
             f"their S ({c1p['S_final']:.2f} and {c1b['S_final']:.2f}) measures spinning in place, not the controllers' merit.")
    mx = I["table7_step"]["variants"]["max_step_variable"]["tables"]["table7"]
    L.append("- Read as the maximum step of a variable-step solver (a 0.01 s step), Table 7 gives " + "; ".join(
        f"{c}: S = {mx[f'{c}__proposed__exact']['S_final']:.2f} (proposed) vs {mx[f'{c}__baseline__exact']['S_final']:.2f} ([11])"
        for c in ("case1", "case2")) + ".")
    bounds = [(f"{t}/{rid}", m) for t, rid, m in allruns if m.get("S_speed_rest") is not None]
    L.append("- The speed term of S alone, ln of the integral of v^2/2 dt to rest, is a lower bound on S whatever the "
             "heading controller: " + ", ".join(f"{n} {m['S_speed_rest']:.2f} ({m['path_length']:.1f} m)" for n, m in bounds)
             + ". Under Eq. 10's speed law v stays near v_max most of the way, so the bound is about "
             "ln((v_max/2) x path length)" + _straight_line_bound(search, th) + ".")
    L.append("")
    return L


def _straight_line_bound(search: dict | None, th: dict) -> str:
    """ln((v_max / 2) x |P P_T|) for Table 5's straight line, v_max from conf/config.yaml."""
    if not search:
        return ""
    import math

    from blfmpc.pipeline.config import paper_params

    vmax = paper_params()["speed"].v_max
    (x0, y0), (x1, y1) = search["scenario"]["start"], search["scenario"]["target"]
    L = math.hypot(x1 - x0, y1 - y0)
    b = math.log(vmax / 2 * L)
    return (f": ln({vmax / 2:g} x {L:.1f}) = {b:.2f} even for Table 5's straight line from P to P_T, above "
            f"Figure 13's {th['paper_S_fig13_proposed']} and {th['paper_S_fig13_baseline']}")


def s_section(R: dict) -> list[str]:
    """The S definition choice, measured on every run of the paper tables."""
    L = ["## The potential-energy index S: three readings", "",
         "Section 4.2.2 defines S as ln of the integral of (e^2 + v^2 + omega^2)/2 from 0 to infinity. We plot the "
         "running value S(t) (Figures 13, 14) and report S_final (over the whole run) and S at rest (when the "
         "vehicle reaches P_T or comes to rest next to it, so that when a stalled run is cut does not count). The "
         "paper also says [11]'s S 'fluctuates within 3-4'; a running log-integral only rises, so that phrase fits it "
         "at most loosely (a curve climbing through 3-4), while an instantaneous ln((e^2 + v^2 + omega^2)/2) does "
         "fluctuate: its median over the run is the last column.",
         "", "| table | run | status | S_final | S at rest | speed term to rest | median of instantaneous S |",
         "|---|---|---|---|---|---|---|"]
    for t in ("table5", "table6", "table7"):
        for rid, m in R[t]["runs"].items():
            L.append(f"| {t} | {rid} | {m['status']} | {f(m['S_final'])} | {f(m.get('S_rest'))} | "
                     f"{f(m.get('S_speed_rest'))} | {f(m.get('S_inst_median'))} |")
    L.append("")
    L += sensitivity_sentence([(f"{t}/{rid}", m) for t in ("table5", "table6", "table7") for rid, m in R[t]["runs"].items()])
    return L


def interpretation_section(I: dict) -> list[str]:
    lines = ["## Interpretation choices and their measured effect", "",
             "Each choice below is one where the paper is open. The default is what the figures above use; every "
             "alternative was run on the listed tables (`python -m experiments.interpretations`, variants in "
             "`conf/interpretations.yaml`). Columns: status, time to goal (s), path (m), closest approach to the "
             "physical rectangle (m), max abs(omega) (rad/s), time with abs(omega) > 0.5 (s), S, total variation of "
             "omega (rad/s), total variation of the heading error e_psiG (rad), MPC solves replaced by the fallback.", ""]
    order = [c["key"] for c in load_choices()]
    for key in sorted(I, key=lambda k: order.index(k) if k in order else len(order)):
        ch = I[key]
        lines += [f"### {ch['question']}", "", f"Default: **{ch['default']}**. Why: {ch['why']}", "",
                  "| variant | table / run | status | t_goal | path | rect clr | max abs w | t(abs w>0.5) | S | TV(w) | TV(e) | fallbacks |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for name, var in ch["variants"].items():
            tag = f"**{name}**" if str(name) == str(ch["default"]) else str(name)
            for table, runs in var["tables"].items():
                for rid, m in runs.items():
                    lines.append(f"| {tag} | {table} / {rid} | {m['status']} | {f(m.get('time_to_goal'), '.2f')} | "
                                 f"{f(m.get('path_length'), '.2f')} | {f(m.get('clearance_rect_m'), '.2f')} | "
                                 f"{f(m.get('max_abs_omega'), '.2f')} | {f(m.get('time_outside_omega'), '.2f')} | "
                                 f"{f(m.get('S_final'), '.3f')} | {f(m.get('tv_omega'), '.1f')} | {f(m.get('tv_e_psiG'), '.2f')} | "
                                 f"{f(m.get('mpc_fallbacks'), 'd')} |")
        lines.append("")
        lines += sensitivity_sentence([(f"{name}: {table}/{rid}", m) for name, var in ch["variants"].items()
                                       for table, runs in var["tables"].items() for rid, m in runs.items()])
    return lines


def load_benchmark(folder: str = "benchmark") -> dict | None:
    """A benchmark's aggregates (results/<folder>/aggregates.json: ``benchmark`` for
    benchmark=ci, ``benchmark_remedy`` for benchmark=ci_remedy), None when not run."""
    p = ROOT / "results" / folder / "aggregates.json"
    return json.loads(p.read_text()) if p.exists() else None


def render(R: dict, I: dict, search: dict | None = None, C: dict | None = None, B: dict | None = None,
           BR: dict | None = None, RS: dict | None = None, BP: dict | None = None) -> str:
    """REPLICATION.md from the table metrics ``R``, the interpretation metrics ``I``, the Table 5
    search (read from results/ when None), the claims (conf/claims.yaml when None) and the
    benchmark's aggregates ``B`` (results/benchmark/aggregates.json when None; the section
    "Beyond the paper's scenarios" is left out when the benchmark has not been run) and the
    remedy benchmark's ``BR`` (results/benchmark_remedy/aggregates.json when None) and the rotation
    sweep ``RS`` (results/rotation_sweep/metrics.json when None; its section is left out when not run)
    and the peers' benchmark ``BP`` (results/benchmark_peers/aggregates.json when None; issue 20)."""
    from blfmpc.analysis.benchmark_claims import peers_section, remedy_section
    from blfmpc.analysis.benchmark_claims import section as benchmark_section

    from blfmpc.analysis.stability import ranged

    B = load_benchmark() if B is None else B
    BR = load_benchmark("benchmark_remedy") if BR is None else BR
    BP = load_benchmark("benchmark_peers") if BP is None else BP
    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    R, I = ranged(R), ranged(I)   # issue 18: a rounding-sensitive number prints as its stored range
    th = C["thresholds"]
    rows = evaluate_claims(C, R, I)
    n = counts(rows)
    L = ["# Replication report: Zhang, Ding, Du (2024), elliptical Gaussian BLF + MPC heading control", "",
         "<!-- Generated by `python -m experiments.report` (the `report` stage of dvc.yaml) from conf/claims.yaml and "
         "results/*/metrics.json. Do not edit by hand. -->",
         "",
         f"Claims checked: {len(rows)}; under our default readings reproduced {n['reproduced']}, partly {n['partly']}, "
         f"not reproduced {n['not reproduced']}, not checkable {n['not checkable']}. "
         "Our numbers come from the committed metrics; the paper's are paraphrased from its text (it gives few). "
         "Unless a row says otherwise: Eq. (11) exact, forward Euler at 0.01 s, MPC solved at every step, goal "
         f"tolerance 0.05 m. A run *arrives* if it reaches P_T or rests at the field's rest point next to it no farther "
         f"than {th['arrive_distance']} m from P_T. Where a claim depends on a reading, every reading's verdict is "
         "given, the default first (in bold).",
         "", "## Summary", "", summary(rows, search, th), "",
         "| # | Claim (our words) | Paper | Ours | Verdict | Figure |", "|---|---|---|---|---|---|"]
    for r in rows:
        figlink = f"[{r['figure']}](paper_figures/{r['figure']}.png)" if r["figure"] else "-"
        L.append(f"| {r['label']} | {cell(r['claim'])} | {cell(r['paper'])} | {cell(_ours_cell(r))} | "
                 f"{cell(_verdict_cell(r))} | {figlink} |")
    L.append("")
    L += sensitivity_sentence(_claim_runs(C, R, I, th), "the runs this table's verdicts read")[:1] or [
        "No number that a verdict of this table reads is rounding-sensitive."]
    L += ["", "### Verdict rules (conf/claims.yaml)", ""]
    L += [f"- {r['label']} ({r['short']}): {r['rule']}." for r in rows]
    L += ["", "## All runs of the paper tables", "",
          "| table | run | status | t_goal (s) | final dist (m) | path (m) | min d_e - R_o | clearance (m) | max abs e (rad) | max abs w (rad/s) | S | MPC fallbacks |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in TABLES:
        for rid, m in R[t]["runs"].items():
            L.append(f"| {t} | {rid} | {m['status']} | {f(m['time_to_goal'], '.2f')} | {f(m['final_distance'], '.3f')} | "
                     f"{f(m['path_length'], '.2f')} | {f(m.get('clearance_de'))} | {f(m.get('clearance_m'))} | "
                     f"{f(m['max_abs_e_psiG'])} | {f(m['max_abs_omega'], '.2f')} | {f(m['S_final'])} | {m['mpc_fallbacks']} |")
        for case, pairs in R[t].get("notes", {}).get("overlaps", {}).items():
            L.append(f"| {t} | note | obstacles {pairs} of {case} overlap | | | | | | | | | |")
    L.append("")
    L += sensitivity_sentence([(f"{t}/{rid}", m) for t in TABLES for rid, m in R[t]["runs"].items()])
    L += ["Clearances (min d_e - R_o and the metric distance) are measured against each run's own obstacles: "
          "the ellipses for the proposed method, the equivalent circles for [11]; the physical rectangles are "
          "common to both (see the Figure 10 row). Trajectories are DVC outputs (results/tableN/runs/, cached, "
          "not committed): `dvc repro` rebuilds them.", ""]
    L += findings(R, I, th, search)
    L += search_section(search, th)
    L += s_section(R)
    L += interpretation_section(I)
    L += beyond_sections()
    if B:
        L += ["", benchmark_section(B).rstrip("\n")]
    L += rotation_section(ranged(load_rotation_sweep() if RS is None else RS), B, th)
    if BR and remedy_section(BR):
        L += ["", remedy_section(BR, "results/benchmark_remedy/", B).rstrip("\n")]
    if BP and peers_section(BP):
        L += ["", peers_section(BP, "results/benchmark_peers/", B).rstrip("\n")]
    return "\n".join(L) + "\n"


def load_rotation_sweep() -> dict | None:
    """results/rotation_sweep/metrics.json (``+exp=rotation_sweep``), None when not run."""
    p = ROOT / "results" / "rotation_sweep" / "metrics.json"
    return json.loads(p.read_text()) if p.exists() else None


def rotation_rows(doc: dict) -> list[tuple]:
    """(angle in deg, proposed metrics, [11] metrics) per case of the rotation sweep, by angle."""
    from blfmpc.analysis.plotting import rotation_angle

    by: dict = {}
    for rid, m in doc["runs"].items():
        case, method, _reading = rid.split("__")
        a = rotation_angle(case)
        if a is None:
            raise ValueError(f"results/rotation_sweep: case {case!r} does not name its angle (rot<deg>)")
        by.setdefault(a, {})[method] = m
    return [(a, ms["proposed"], ms["baseline"]) for a, ms in sorted(by.items()) if "proposed" in ms and "baseline" in ms]


def _angle_ranges(angles: list[float], flags: list[bool]) -> str:
    """The angles where ``flags`` holds, as runs of consecutive sweep points ('-75 to -15 deg')."""
    out, run = [], []
    for a, fl in zip(angles + [None], flags + [False]):
        if fl:
            run.append(a)
        elif run:
            out.append(f"{run[0]:g} deg" if len(run) == 1 else f"{run[0]:g} to {run[-1]:g} deg")
            run = []
    return ", ".join(out) or "none"


def rotation_section(doc: dict | None, B: dict | None, th: dict) -> list[str]:
    """issue 22, item 8: path length and clearance against the rectangle's turn, both methods,
    from results/rotation_sweep/metrics.json, related to the benchmark's shorter-paths verdict."""
    if not doc:
        return []
    rows = rotation_rows(doc)
    ang = [a for a, _, _ in rows]
    both = [p["reached"] and b["reached"] for _, p, b in rows]
    longer = [ok and p["path_length"] > b["path_length"] for ok, (_, p, b) in zip(both, rows)]
    closer = [ok and p["clearance_world_m"] < b["clearance_world_m"] for ok, (_, p, b) in zip(both, rows)]
    L = ["## The ellipse's orientation: where it is less conservative (beyond the paper)", "",
         "Generated from results/rotation_sweep/metrics.json (`python -m experiments.run +exp=rotation_sweep`; "
         "figure results/rotation_sweep/fig_rotation_sweep.png). Table 6's rectangle turned about its centre "
         f"from {min(ang):g} to {max(ang):g} deg; the proposed method models it by its minimum-volume enclosing "
         "ellipse, [11] by its smallest enclosing circle (the same at every angle); clearance is to the physical "
         "rectangle. The path P -> P_T runs at +45 deg. (`+exp=rotated` is this sweep's +30 and +60 deg.)", "",
         "![Path length and clearance against the rectangle's turn](results/rotation_sweep/fig_rotation_sweep.png)", "",
         "| turn (deg) | proposed: end | proposed: path (m) | proposed: clearance (m) | [11]: end | [11]: path (m) | [11]: clearance (m) |",
         "|---|---|---|---|---|---|---|"]
    for a, p, b in rows:
        L.append(f"| {a:g} | {_brief(p, th)} | {f(p['path_length'], '.2f')} | "
                 f"{f(p.get('clearance_world_m'), '.3f')} | {_brief(b, th)} | "
                 f"{f(b['path_length'], '.2f')} | {f(b.get('clearance_world_m'), '.3f')} |")
    diff = [(p["path_length"] - b["path_length"], a) for ok, (a, p, b) in zip(both, rows) if ok]
    text = (f"Where both reach P_T, the ellipse's path is longer than the circle's at {_angle_ranges(ang, longer)} "
            f"({sum(longer)} of {len(rows)} angles) and shorter at {_angle_ranges(ang, [ok and not lg for ok, lg in zip(both, longer)])}"
            + (f"; the difference (ellipse - circle) runs from {min(diff)[0]:+.2f} m at {min(diff)[1]:g} deg to "
               f"{max(diff)[0]:+.2f} m at {max(diff)[1]:g} deg" if diff else "")
            + f". The ellipse passes closer to the rectangle at {_angle_ranges(ang, closer)} ({sum(closer)} of {len(rows)}). "
            "With the path at +45 deg, the rectangle's long axis lies along the path at +45 deg and across it at -45 deg: "
            "Table 6 (0 deg) and `+exp=rotated` (+30, +60 deg) sample only one side of the half turn, and "
            "\"less conservative\" in the sense of a shorter path holds only where the sweep says so.")
    if B:
        from blfmpc.analysis.benchmark_claims import claim_rows

        path = next((r for r in claim_rows(B) if r["id"] == "path"), None)
        if path is not None:
            text += (f" This is consistent with the benchmark's verdict on shorter paths for the ellipse, "
                     f"*{path['verdict']}* ({', '.join(path['classes']) or 'no comparison'}): its random rectangles are "
                     "turned uniformly over the half turn (blfmpc.geometry.scenarios.random_rectangle), so its "
                     "scenarios sample both the orientations where the ellipse's path is longer and those where it "
                     "is shorter.")
    L += ["", text, ""]
    L += sensitivity_sentence(list(doc["runs"].items()), "this sweep")
    return L


def beyond_sections() -> list[str]:
    """The sections beyond the paper, each generated from its own experiment's committed results:
    the local-minimum remedies (issue 13, blfmpc.analysis.escape_report), the marine plant under
    current and dead zones (issue 12, blfmpc.pipeline.report_marine)."""
    from blfmpc.pipeline.io import load_json
    from blfmpc.analysis.escape_report import escape_section
    from blfmpc.pipeline.report_marine import load_marine, marine_section

    timing = ROOT / "results" / "table5_escape" / "timing.json"
    from blfmpc.analysis.stability import ranged

    esc = ranged(_load("table5_escape"))
    L = [""] + escape_section(esc, load_json(timing, "timing") if timing.exists() else None)
    L += sensitivity_sentence(list(esc["runs"].items()), "this section")
    marine = load_marine()   # issue 12: dynamics and disturbances
    marine = ranged(marine) if marine else marine
    L += marine_section(marine)
    if marine:
        L += sensitivity_sentence(list(marine["runs"].items()), "the marine grid (2 perturbed reruns per run)")
    return L


def readme_with_summary(readme: str, text: str, name: str = "README.md") -> str:
    """``readme`` (the text of the file ``name``) with the block between the summary markers replaced by ``text``."""
    from blfmpc.pipeline.io import OutputError

    block = f"{SUMMARY_START}\n{text}\n{SUMMARY_END}"
    pat = re.compile(re.escape(SUMMARY_START) + r".*?" + re.escape(SUMMARY_END), re.S)
    if not pat.search(readme):
        raise OutputError(f"{name}: no summary markers ({SUMMARY_START} ... {SUMMARY_END}) to write the summary between")
    return pat.sub(lambda _: block, readme)


def readme_summary(R: dict, I: dict, search: dict | None = None, C: dict | None = None) -> str:
    """README.md's summary: the short list of `short_summary`."""
    from blfmpc.analysis.stability import ranged

    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    return short_summary(evaluate_claims(C, ranged(R), ranged(I)), search, C["thresholds"])


def docs_summary(R: dict, I: dict, search: dict | None = None, C: dict | None = None) -> str:
    """docs/index.md's summary: the paragraph of `summary`, as in REPLICATION.md."""
    from blfmpc.analysis.stability import ranged

    C = load_claims() if C is None else C
    search = ranged(_load("table5_search") if search is None else search)
    return summary(evaluate_claims(C, ranged(R), ranged(I)), search, C["thresholds"])


def main(argv=None) -> int:
    from blfmpc.pipeline.io import atomic_write_text
    from blfmpc.pipeline.cli import EXIT_CONFIG, parse_no_args, report

    if (code := parse_no_args("experiments.report", __doc__, argv)) is not None:
        return code
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.io import OutputError
    from blfmpc.pipeline.paths import require_inside_work_tree

    try:
        require_inside_work_tree("experiments.report")
        R = {t: _load(t) for t in TABLES}
        I = _load("interpretations")
        S = _load("table5_search")
        C = load_claims()
    except (OutputError, ConfigError) as exc:
        return report(exc)
    try:
        text = render(R, I, S, C)
        readme = readme_with_summary(README.read_text(), readme_summary(R, I, S, C))
        docs = readme_with_summary(DOCS_INDEX.read_text(), docs_summary(R, I, S, C), "docs/index.md")
    except OutputError as exc:
        return report(exc)
    except (KeyError, TypeError, ValueError) as exc:  # a metrics file that loads but lacks what the report reads
        print(f"error: results/*/metrics.json: missing or malformed entry ({type(exc).__name__}: {exc}); "
              f"rerun `dvc repro`", file=sys.stderr)
        return EXIT_CONFIG
    except OSError as exc:
        return report(exc)
    try:
        atomic_write_text(ROOT / "REPLICATION.md", text)
        atomic_write_text(README, readme)
        atomic_write_text(DOCS_INDEX, docs)
    except OSError as exc:
        return report(exc)
    print("wrote REPLICATION.md and the summaries of README.md and docs/index.md")
    return 0



def escape_main(argv=None) -> int:
    """``python -m experiments.report_escape``: print the section "Escaping local minima" alone
    (``blfmpc.analysis.escape_report.escape_section``) from results/table5_escape/."""
    from blfmpc.pipeline.cli import parse_no_args

    if (code := parse_no_args("experiments.report_escape", escape_main.__doc__, argv)) is not None:
        return code
    from blfmpc.analysis.escape_report import escape_section

    path = ROOT / "results" / "table5_escape" / "metrics.json"
    if not path.exists():
        print(f"error: {path.relative_to(ROOT)}: missing: run python -m experiments.run +exp=table5_escape", file=sys.stderr)
        return 2
    tpath = path.with_name("timing.json")
    timing = json.loads(tpath.read_text()) if tpath.exists() else None
    print("\n".join(escape_section(json.loads(path.read_text()), timing)))
    return 0
