"""Run every interpretation variant of ``conf/interpretations.yaml`` and write
``results/interpretations/metrics.json``: for each choice, each variant and each table, the
per-run metrics that the replication report compares, each with its stability block (issue 18:
blfmpc.analysis.stability.DRAWS reruns with start and target moved by a few ulps).

    python -m experiments.interpretations
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from blfmpc.analysis.stability import DRAWS
from blfmpc.pipeline.cli import EXIT_INTERRUPTED, parse_no_args, report
from blfmpc.pipeline.paths import output_root
from blfmpc.pipeline.tables import execute

KEEP = ("status", "reached", "final_distance", "time_to_goal", "path_length", "clearance_de", "clearance_m",
        "clearance_rect_m", "max_abs_e_psiG", "max_abs_omega", "S_final", "tv_omega", "tv_e_psiG",
        "time_outside_omega", "time_outside_omega_mpc", "mpc_fallbacks", "max_dV", "settle_time_e", "reading",
        "S_rest", "final_to_target_equilibrium", "target_equilibrium_offset", "time_outside_eps", "duration",
        "time_outside_eps_mpc", "S_speed_rest", "final_d_G", "target_equilibrium_stable",
        "steps", "first_entry_eps", "time_outside_eps_after_entry", "settle_time_omega")   # issue 22


def load_choices(path: Path | None = None) -> list[dict]:
    """The choices of ``conf/interpretations.yaml`` (in the config directory, blfmpc.pipeline.config.conf_dir)."""
    import yaml

    from blfmpc.pipeline.config import conf_dir
    from blfmpc.errors import ConfigError

    path = conf_dir() / "interpretations.yaml" if path is None else Path(path)
    with open(path) as fh:
        try:
            doc = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ConfigError(str(path), "...", f"not valid YAML ({' '.join(str(exc).split())[:120]})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("choices"), list):
        raise ConfigError(f"{path.name}.choices", None, "must be a list of choices")
    return doc["choices"]


def _kept(m: dict) -> dict:
    """The metrics the report compares, with their stability block (issue 18) when probed."""
    from blfmpc.analysis.stability import restrict

    out = {k: m.get(k) for k in KEEP if k in m}
    if m.get("stability") is not None:
        out["stability"] = restrict(m["stability"], KEEP)
    return out


def run_all(choices: list[dict], log=print, probe: int | None = None) -> dict:
    """Every variant of every choice; ``probe``: perturbed reruns per run (issue 18; None:
    ``output.stability_draws``, 0: none)."""
    from blfmpc.pipeline.config import compose

    out: dict = {}
    for ch in choices:
        entry = {k: ch[k] for k in ("question", "default", "why", "tables")}
        entry["variants"] = {}
        for name, overrides in ch["variants"].items():
            entry["variants"][name] = {"overrides": list(overrides), "tables": {}}
            for table in ch["tables"]:
                t0 = time.perf_counter()
                cfg = compose([f"+exp={table}", *overrides, "output.write_figures=false"])
                res = execute(cfg, probe=probe)
                if res["interrupted"]:
                    raise KeyboardInterrupt(res["interrupted"])
                entry["variants"][name]["tables"][table] = {rid: _kept(m) for rid, m in res["metrics"].items()}
                log(f"[{ch['key']}] {name:18s} {table}: {len(res['metrics'])} runs, {time.perf_counter() - t0:.1f} s")
        out[ch["key"]] = entry
    return out


def main(argv=None) -> int:
    from blfmpc.errors import CompositionError, ConfigError
    from blfmpc.pipeline.io import OutputError, TableWriter, table_lock
    from blfmpc.pipeline.cli import quiet_warnings
    from blfmpc.pipeline.summary import STALE, interpretation_rows, stage_rows

    if (code := parse_no_args("experiments.interpretations", __doc__, argv)) is not None:
        return code
    quiet_warnings()
    table = output_root() / "results" / "interpretations"
    try:
        choices = load_choices()
        with table_lock(table):
            doc = run_all(choices, log=lambda m: print(m, file=sys.stderr, flush=True), probe=DRAWS)  # issue 18
            with TableWriter(table, {"experiment": "interpretations"}, stale_globs=STALE) as w:
                w.add_json(table / "metrics.json", doc)
                stage_rows(w, interpretation_rows(doc))  # rows for `dvc metrics show`
                w.commit()
    except KeyError as exc:
        print(f"error: interpretations.yaml: a choice lacks the key {exc}", file=sys.stderr)
        return 2
    except (CompositionError, ConfigError, OutputError, OSError) as exc:
        return report(exc)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    print("wrote results/interpretations/metrics.json")
    return 0
