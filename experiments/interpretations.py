"""Run every interpretation variant of ``conf/interpretations.yaml`` and write
``results/interpretations/metrics.json``: for each choice, each variant and each table, the
per-run metrics that the replication report compares.

    python -m experiments.interpretations
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import yaml

from blfmpc.config import compose
from blfmpc.errors import CompositionError
from experiments._cli import EXIT_CONFIG, EXIT_INTERRUPTED
from experiments.run import ROOT, execute
from experiments.summary import write_interpretations_summary

KEEP = ("status", "reached", "final_distance", "time_to_goal", "path_length", "clearance_de", "clearance_m",
        "clearance_rect_m", "max_abs_e_psiG", "max_abs_omega", "S_final", "tv_omega", "tv_e_psiG",
        "time_outside_omega", "time_outside_omega_mpc", "mpc_fallbacks", "max_dV", "settle_time_e", "reading",
        "S_rest", "final_to_target_equilibrium", "target_equilibrium_offset", "time_outside_eps", "duration",
        "time_outside_eps_mpc", "S_speed_rest", "final_d_G", "target_equilibrium_stable")


def load_choices(path: Path = ROOT / "conf" / "interpretations.yaml") -> list[dict]:
    with open(path) as fh:
        return yaml.safe_load(fh)["choices"]


def run_all(choices: list[dict], log=print) -> dict:
    out: dict = {}
    for ch in choices:
        entry = {k: ch[k] for k in ("question", "default", "why", "tables")}
        entry["variants"] = {}
        for name, overrides in ch["variants"].items():
            entry["variants"][name] = {"overrides": list(overrides), "tables": {}}
            for table in ch["tables"]:
                t0 = time.perf_counter()
                cfg = compose([f"+exp={table}", *overrides, "output.write_figures=false"])
                res = execute(cfg)
                if res["interrupted"]:
                    raise KeyboardInterrupt(res["interrupted"])
                entry["variants"][name]["tables"][table] = {
                    rid: {k: m.get(k) for k in KEEP if k in m} for rid, m in res["metrics"].items()}
                log(f"[{ch['key']}] {name:18s} {table}: {len(res['metrics'])} runs, {time.perf_counter() - t0:.1f} s")
        out[ch["key"]] = entry
    return out


def main(argv=None) -> int:
    from blfmpc.errors import ConfigError
    from blfmpc.io import atomic_write_json

    try:
        doc = run_all(load_choices(), log=lambda m: print(m, file=sys.stderr, flush=True))
    except (CompositionError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print("interrupted: previous results/interpretations left intact", file=sys.stderr)
        return EXIT_INTERRUPTED
    atomic_write_json(ROOT / "results" / "interpretations" / "metrics.json", doc)
    write_interpretations_summary(ROOT / "results" / "interpretations", doc)  # rows for `dvc metrics show`
    print("wrote results/interpretations/metrics.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
