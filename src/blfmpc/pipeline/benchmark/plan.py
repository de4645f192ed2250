"""The benchmark's plan (issue 9): what the scenario set is (generated from a seed or loaded
from a file, every scenario checked against every arm's model), its chunks of
``benchmark.chunk_size`` scenarios, the config hash that names the chunk files and the
results id; and the chunk jobs (picklable) with the scenarios each one runs."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from blfmpc.pipeline.benchmark.spec import BenchSpec, check_bootstrap

BENCH_VERSION = 2   # bump when the per-run metrics change meaning (changes the config hash)
# 2: the per-run wall times left the chunk files for <out_dir>/timings/ (chunk files are results only)
ROW_KEYS = ("scenario", "index", "level", "coverage", "n_obstacles", "path_exists", "L_star", "arm",
            "construction", "controller")


@dataclass
class Plan:
    """A validated benchmark: its spec, the composed config, where it writes, the set (generated
    or loaded), the config hash naming its chunk files and the results id."""

    spec: BenchSpec
    cfg: dict                    # the composed config (library sections are what run_one uses)
    out_dir: Path
    config_hash: str
    n: int                       # scenarios
    defaults: dict               # obstacle defaults of the set
    gen: Any = None              # GeneratorSpec, or None for a loaded set
    loaded: tuple = ()           # the loaded scenarios (empty when generated)
    set_note: str = ""
    results_id: str = ""         # hash of what the results depend on (config hash without the chunking)

    def chunks(self) -> list[list[int]]:
        cs = self.spec.chunk_size
        return [list(range(i, min(self.n, i + cs))) for i in range(0, self.n, cs)]

    def chunk_path(self, c: int) -> Path:
        return self.out_dir / "chunks" / f"chunk-{c:05d}-{self.config_hash}.parquet"


def _library_view(cfg: Mapping, arms=()) -> dict:
    """The config sections the runs depend on (what the config hash covers): the recorded view,
    without the sections of installed plugins' entries that no arm names (a controller, its
    construction, the plant), so installing a plugin leaves the other benchmarks' ids and cached
    chunks as they were."""
    from blfmpc.pipeline.config import recorded_view
    from blfmpc.registry import plugin_sections

    used = {a.get("controller") for a in arms} | {a.get("construction") for a in arms}
    used.add((cfg.get("plant") or {}).get("name"))
    unused = {sec for sec, name in plugin_sections().items() if name not in used}
    return recorded_view(cfg, ("experiment", "output", "benchmark", *sorted(unused)))


def make_plan(cfg: dict) -> Plan:
    """Validate everything (ConfigError / CompositionError on bad input) and fix the plan;
    writes nothing."""
    from blfmpc.pipeline.bench_run import arm_config, safety_predicate, shape_of
    from blfmpc.pipeline.config import library_params, refuse_unread
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.io import dumps_json
    from blfmpc.pipeline.paths import output_root
    from blfmpc.geometry.scenarios import admissible, check_l_star, load_set

    spec = BenchSpec.from_config(cfg.get("benchmark"))
    library_params(cfg)   # validate the Table 1 sections
    from blfmpc.errors import require_angle

    require_angle("vehicle.psi0", cfg["vehicle"]["psi0"])   # unused by the benchmark (scenarios give psi0), checked as the tables do
    plant = (cfg.get("plant") or {}).get("name")
    if spec.plant is not None and plant != spec.plant:   # issue 23: benchmark=hull on the unicycle
        raise ConfigError("plant.name", plant, f"benchmark {spec.name} is built for plant {spec.plant} (its margins "
                                               f"and models); run it with plant={spec.plant}")
    arm_cfgs = []
    for i, arm in enumerate(spec.arms):   # and each arm's overrides of them
        acfg = arm_config(cfg, arm, "benchmark.arms")
        try:
            library_params(acfg)
            refuse_unread(arm["controller"], acfg)
            if plant == "marine":   # the hull's section (robust, current, ...) is not in library_params
                from blfmpc.plants.marine import marine_params

                marine_params(acfg["marine"])
        except ConfigError as exc:
            raise ConfigError(f"benchmark.arms[{i}]({arm['name']}): {exc.key}", exc.value, exc.rule) from None
        arm_cfgs.append(acfg)
    out_dir = Path(spec.out_dir)
    out_dir = out_dir if out_dir.is_absolute() else output_root() / out_dir
    fallback = dict(cfg["obstacle"])
    constructions = spec.constructions
    if "paper" in constructions and spec.scenarios is None and spec.generator.get("p_rectangle") != 1:
        where = next((f"benchmark.arms[{i}].construction" for i, a in enumerate(spec.arms) if a["construction"] == "paper"),
                     "benchmark.admissible_for")
        raise ConfigError(where, "paper", "Section 3.1's ellipse models rectangles only: a generated set needs "
                                          "benchmark.generator.p_rectangle = 1 (or use mvee)")
    if spec.scenarios is not None:
        path = Path(spec.scenarios)
        sset = load_set(path, fallback, goal_tol=float(cfg["sim"]["goal_tol"]))
        preds = {c: safety_predicate(c, sset.defaults) for c in constructions}
        for i, s in enumerate(sset.scenarios):
            if "L_star" in s["meta"] or "path_exists" in s["meta"]:
                check_l_star(f"scenarios[{i}](id={s['id']})", s)   # a file's L* is recomputed, never trusted
            if "paper" in constructions:
                from blfmpc.geometry.world import rectangle_params

                for j, o in enumerate(s["obstacles"]):
                    if o["type"] == "polygon" and rectangle_params(shape_of(o, sset.defaults)) is None:
                        raise ConfigError(f"scenarios[{i}](id={s['id']}).obstacles[{j}].vertices", o["vertices"],
                                          "not a rectangle, which construction paper (Section 3.1) needs (use mvee)")
            for c, pred in preds.items():
                why = admissible(s, [pred])
                if why:
                    which = why.split()[0]
                    raise ConfigError(f"scenarios[{i}](id={s['id']}).{which}", s[which],
                                      why.replace("under predicate 0", f"as modelled by {c}"))
        if not sset.scenarios:
            raise ConfigError("benchmark.scenarios", str(path), "the set has no scenarios")
        check_bootstrap(spec.bootstrap_resamples, len(sset.scenarios))
        set_key = {"file_sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "defaults": sset.defaults}
        plan = Plan(spec, cfg, out_dir, "", len(sset.scenarios), sset.defaults, None, sset.scenarios, f"file {path}")
    else:
        gen = spec.generator_spec()
        gap = gen.field[0] - 2.0 * (gen.margin + gen.start_strip)   # least start-target distance (x alone)
        if float(cfg["sim"]["goal_tol"]) >= gap:
            raise ConfigError("sim.goal_tol", cfg["sim"]["goal_tol"], f"must be below the least start-target distance "
                                                                      f"of the generated set ({gap:g} m): a run would be "
                                                                      "'reached' at t = 0")
        set_key = {"generator": asdict(gen), "defaults": fallback}
        plan = Plan(spec, cfg, out_dir, "", gen.n_scenarios, fallback, gen, (), f"generated, seed {gen.seed}")
    check_rows(plan, arm_cfgs)
    check_footprints(plan, arm_cfgs)
    key = {"version": BENCH_VERSION, "library": _library_view(cfg, spec.arms), "set": set_key, "arms": spec.arms,
           "constructions": constructions}
    if spec.time_budget is not None:   # only when set, so the hashes of the benchmarks without one stay
        key["time_budget"] = spec.time_budget
    plan.results_id = hashlib.sha256(dumps_json(key).encode()).hexdigest()[:12]
    key["chunk_size"] = spec.chunk_size   # a chunk index names other scenarios under another chunk size
    plan.config_hash = hashlib.sha256(dumps_json(key).encode()).hexdigest()[:12]
    return plan


def _l_star_bound(plan: Plan) -> float:
    """An upper bound (m) of any scenario's L* for the rows check: twice the half perimeter
    of the box holding the set (a generated set's field; a file's starts, targets and obstacles)
    (a shortest path around convex obstacles in the box stays well within it)."""
    import numpy as np

    if plan.gen is not None:
        w, h = (float(v) for v in plan.gen.field)
        return 2.0 * (w + h)
    worst = 0.0
    for s in plan.loaded:
        pts = [s["start"][:2], s["target"][:2]]
        for o in s["obstacles"]:
            if o.get("type") == "polygon":
                pts += [list(v) for v in o["vertices"]]
            elif o.get("type") == "circle":
                c, r = o["center"], float(o["radius"])
                pts += [[c[0] - r, c[1] - r], [c[0] + r, c[1] + r]]
        a = np.asarray(pts, float)
        span = a.max(axis=0) - a.min(axis=0)
        lstar = (s.get("meta") or {}).get("L_star")
        worst = max(worst, 2.0 * float(span.sum()), float(lstar) if isinstance(lstar, (int, float)) else 0.0)
    return worst


def check_rows(plan: Plan, arm_cfgs: Sequence[Mapping]) -> None:
    """Issue 23 items 15-20: each run pre-allocates t_max / sim.dt + 1 trajectory rows
    (``blfmpc.sim.simulate``); refuse, before anything is created, a run whose rows exceed
    ``output.max_rows`` (the tables' rule, ``blfmpc.pipeline.tables.check_size``, applied to one
    run: the benchmark holds one run at a time per worker), t_max being sim.t_max or, with
    ``benchmark.time_budget``, its largest per-scenario value (L* up to `_l_star_bound`); and a
    budget whose floor is below sim.dt (its smallest t_max), named by the budget's key."""
    from blfmpc.errors import ConfigError

    limit = plan.cfg["output"].get("max_rows")
    if not isinstance(limit, int) or isinstance(limit, bool) or limit <= 0:
        raise ConfigError("output.max_rows", limit, "must be a positive integer")
    tb = plan.spec.time_budget
    bound = _l_star_bound(plan) if tb is not None else 0.0
    for i, acfg in enumerate(arm_cfgs):
        dt = float(acfg["sim"]["dt"])
        where = f" (arm {plan.spec.arms[i]['name']})" if len(arm_cfgs) > 1 else ""

        def refuse(key, value, t_max, how):
            rows = t_max / dt + 1.0
            raise ConfigError(key, value, f"{how}t_max = {t_max:.3g} s at sim.dt = {dt:g} s is {rows:.3g} trajectory rows "
                                          f"per run{where}, above "
                                          f"output.max_rows = {limit:,}")
        if tb is None:
            t = float(acfg["sim"]["t_max"])
            if t / dt + 1.0 > limit:
                refuse("sim.t_max / sim.dt", f"{t:g} / {dt:g}", t, "")
            continue
        if tb["floor"] / dt + 1.0 > limit:
            refuse("benchmark.time_budget.floor", tb["floor"], tb["floor"], "")
        if tb["floor"] < dt:   # t_max = max(floor, ...) >= floor; below dt the run's settings refuse it in a worker
            raise ConfigError("benchmark.time_budget.floor", tb["floor"],
                              f"must be >= sim.dt = {dt:g} s{where} (the budget is each run's t_max, at least floor)")
        v = tb["v_ref"] or float(acfg["speed"]["v_max"])
        t = tb["factor"] * bound / v
        if not t / dt + 1.0 <= limit:   # also inf / NaN from 1e300 / 1e-300
            key = ("benchmark.time_budget.v_ref" if tb["v_ref"] is not None and tb["v_ref"] < float(acfg["speed"]["v_max"])
                   else "benchmark.time_budget.factor")
            refuse(key, tb[key.rsplit(".", 1)[1]], t, f"factor x L* / v_ref with L* up to {bound:g} m (the set's box): ")


def check_footprints(plan: Plan, arm_cfgs: Sequence[Mapping]) -> None:
    """The tables' footprint rule (`blfmpc.pipeline.config.check_footprint`) for every arm's
    plant: each scenario of a file, or a generated set's safety margin (how far its starts and
    targets are from the physical shapes)."""
    from blfmpc.pipeline.bench_run import world_of
    from blfmpc.pipeline.config import check_footprint, check_footprint_margin, library_params, plant_factory, plant_radii

    for acfg in arm_cfgs:
        lib = library_params(acfg)
        if lib["plant"] == "unicycle":
            continue
        footprint = plant_radii(plant_factory(lib))[1]
        if plan.gen is not None:
            check_footprint_margin(lib, footprint, plan.gen.safety_margin, "benchmark.generator.safety_margin")
            continue
        for i, s in enumerate(plan.loaded):
            check_footprint(lib, footprint, world_of(s, plan.defaults), f"scenarios[{i}](id={s['id']})")


def rejection_predicates(defaults, constructions: Sequence[str], safety_margin: float, model_margin: float = 0.0):
    """The generator's rejection rule: the physical shape grown by the safety margin, the
    smallest enclosing circle, and the safety set d_e <= R_o (1 + model_margin) of every
    construction in use."""
    from blfmpc.pipeline.bench_run import safety_predicate
    from blfmpc.geometry.scenarios import default_predicates

    return default_predicates(safety_margin) + [safety_predicate(c, defaults, model_margin) for c in constructions]


@dataclass(frozen=True)
class ChunkJob:
    """One chunk of scenarios as a picklable job (`blfmpc.pipeline.benchmark.executors.run_chunk`)."""

    index: int
    indices: tuple
    path: str
    config_hash: str
    cfg: dict
    arms: tuple
    defaults: dict
    gen: Any
    scenarios: tuple     # given scenarios (loaded sets); empty: generate ``indices``
    constructions: tuple  # BenchSpec.constructions: the models a generated start must avoid
    parent_pid: int = 0   # the local pool's parent: its worker stops when that process is gone (0: no watch)


def chunk_scenarios(job: ChunkJob) -> list[dict]:
    """The chunk's scenarios: the given ones with their index and L* in ``meta``, or those the
    generator draws for its indices under the rejection rule."""
    from blfmpc.geometry.scenarios import generate, shortest_path

    if job.scenarios:
        out = []
        for i, s in zip(job.indices, job.scenarios):
            s = json.loads(json.dumps(s))
            meta = s.setdefault("meta", {})
            meta["index"] = i          # the position in the set (a generated set's own index may differ)
            if "L_star" not in meta or "path_exists" not in meta:
                ok, length, _ = shortest_path(s["start"][:2], s["target"], s["obstacles"])
                meta["path_exists"], meta["L_star"] = bool(ok), (round(length, 6) if ok else None)
            out.append(s)
        return out
    preds = rejection_predicates(job.defaults, job.constructions, job.gen.safety_margin, job.gen.model_margin)
    return list(generate(job.gen, job.indices, preds))


def jobs_of(plan: Plan) -> list[ChunkJob]:
    """The plan's chunks as jobs, in chunk order."""
    arms = tuple(plan.spec.arms)
    out = []
    for c, idx in enumerate(plan.chunks()):
        scen = tuple(plan.loaded[i] for i in idx) if plan.loaded else ()
        out.append(ChunkJob(c, tuple(idx), str(plan.chunk_path(c)), plan.config_hash, plan.cfg, arms, plan.defaults,
                            plan.gen, scen, tuple(plan.spec.constructions)))
    return out
