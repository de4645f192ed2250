"""The benchmark's configuration (issue 9): Table 1 (conf/config.yaml) composed with a
``conf/benchmark/<name>.yaml`` group, and its ``benchmark`` section validated into a
`BenchSpec` (one-line ConfigError naming the key on bad input)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence


MAX_SCENARIOS = 1_000_000
"""Most scenarios of a benchmark (generated or in a file): the plan lists every index and the
aggregation holds every row in memory (10^8 took 2.7 GB before failing)."""
MAX_DRAWS = 64
"""Most perturbed reruns of every run (``benchmark.stability_draws``), as ``output.stability_draws``
for the tables: the draws' chunks are all planned and aggregated in memory (10^9 took 1.4 GB)."""
MAX_BOOTSTRAP = 100_000
"""Most bootstrap resamples of a paired comparison (``benchmark.bootstrap_resamples``): scipy's
vectorised bootstrap holds resamples x pairs medians in one array (10^9 ran out of memory)."""
BOOTSTRAP_CELLS = 200_000_000
"""Most resamples x scenarios (1.6 GB of float64 in that array): benchmark=full's 10,000
scenarios x 2000 resamples are 2e7."""
MAX_GALLERY_FRAMES = 400
"""Most frames of a gallery GIF (``benchmark.gallery.frames``): every frame is held as an RGBA
image until the GIF is written (10^9 ran out of memory)."""
GALLERY_DPI = (10, 200)
"""The gallery GIF's dpi range (``benchmark.gallery.dpi``): its 3.2 in canvas is 640 px at 200
dpi (1.6 MB a frame, 650 MB for MAX_GALLERY_FRAMES); 100000 dpi exceeded Agg's 65536 px."""
NAME_RULE = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}"
"""Arm names and scenario ids name files (``gallery/<arm>__<id>.png``): 1 to 100 letters,
digits, ``_``, ``.``, ``-``, not starting with ``.`` or ``-`` (no ``/``, no ``..``, no NUL)."""


def check_bootstrap(resamples: int, n_scenarios: int) -> None:
    """ConfigError naming ``benchmark.bootstrap_resamples`` when resamples x scenarios exceeds
    `BOOTSTRAP_CELLS` (called with the generated count, and with a file's once it is read)."""
    from blfmpc.errors import ConfigError

    if resamples * n_scenarios > BOOTSTRAP_CELLS:
        raise ConfigError("benchmark.bootstrap_resamples", resamples,
                          f"times {n_scenarios:,} scenarios must be at most {BOOTSTRAP_CELLS:.3g} (the bootstrap holds "
                          "resamples x pairs medians in one array)")


def require_name(key: str, value) -> str:
    """``value`` when it is a string of `NAME_RULE`, else ConfigError (it names a file)."""
    import re

    from blfmpc.errors import ConfigError

    if not isinstance(value, str) or not re.fullmatch(NAME_RULE, value):
        raise ConfigError(key, value, "must be 1 to 100 letters, digits, '_', '.', '-' (not first: '.', '-'); "
                                      "it names output files")
    return value


def resolve_out_dir(value, key: str = "benchmark.out_dir") -> Path:
    """The benchmark's output folder, absolute: a relative ``value`` is taken under the working
    directory (``blfmpc.pipeline.paths.output_root``) and must stay inside it (no ``..`` out of
    it); any folder must not be the working directory or one of its ancestors, lie under a plain
    file, hold tables' folders, or fail ``blfmpc.pipeline.io.claim_output_folder`` (the file
    system root, a checkout's sources or paper_figures, inside a table's or another benchmark's
    folder, a folder that is not a benchmark's: no manifest, no benchmark's aggregates.json and
    files other than the chunks of an interrupted first run). ConfigError naming ``key`` otherwise; nothing is created."""
    import os

    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.io import CHECKOUT_FOLDERS, UNSTAGED, claim_output_folder
    from blfmpc.pipeline.paths import output_root

    if not isinstance(value, str) or not value or "\0" in value:
        raise ConfigError(key, value, "must be a directory path")
    wt = output_root().resolve()
    raw = Path(value)
    out = Path(os.path.normpath(raw if raw.is_absolute() else wt / raw))
    real = out.resolve()
    if not raw.is_absolute() and wt not in real.parents:
        raise ConfigError(key, value, f"a relative out_dir must stay inside the working directory {wt} (give an "
                                      "absolute path to write elsewhere)")
    if real == wt or real in wt.parents or real == Path(real.anchor):
        raise ConfigError(key, value, "must be a folder of its own, not the working directory, one of its parents or /")
    for d in (real, *real.parents):
        if d.exists() and not d.is_dir():
            raise ConfigError(key, value, f"lies under {d}, which is a file, not a directory")
    if real.is_dir():
        for child in real.iterdir():
            m = child / "manifest.json"
            if child.is_dir() and m.is_file() and '"experiment"' in m.read_text(encoding="utf-8", errors="replace"):
                raise ConfigError(key, value, f"holds the output folder of a table ({m}); choose a folder of its own")
    return claim_output_folder(key, value, real, {"benchmark": None}, own_names=UNSTAGED,
                               protected=(*CHECKOUT_FOLDERS, "paper_figures"), recognise=_has_aggregates)


def _has_aggregates(folder: Path) -> bool:
    """``folder/aggregates.json`` is a benchmark's (``benchmark`` and ``results_id`` keys): the
    outputs of ``blfmpc.pipeline.benchmark.runner.run`` called without the command line's
    manifest."""
    import json

    try:
        doc = json.loads((folder / "aggregates.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(doc, dict) and {"benchmark", "results_id"} <= set(doc)


def available_benchmarks() -> list[str]:
    """The names of conf/benchmark/*.yaml."""
    from blfmpc.pipeline.config import conf_dir

    return sorted(p.stem for p in (conf_dir() / "benchmark").glob("*.yaml"))


def compose_benchmark(overrides: Sequence[str] = ()) -> dict:
    """Compose Table 1 with the benchmark group (``benchmark=ci`` unless given) and the other
    overrides; CompositionError with one line on failure."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.config_store import ConfigStore
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from blfmpc.pipeline.config import _first_line, conf_dir, config_schema
    from blfmpc.errors import CompositionError

    @dataclass
    class BenchRoot(config_schema()):   # Table 1's schema with the registered plugins' sections
        benchmark: Any = None   # checked by BenchSpec.from_config

    ov = [o for o in overrides]
    group = [o for o in ov if o.lstrip("+").startswith("benchmark=")]
    rest = [o for o in ov if o not in group]
    name = group[-1].split("=", 1)[1] if group else "ci"
    given = {o.lstrip("+").split("=", 1)[0]: o.split("=", 1)[1] for o in rest if "=" in o}
    _check_parsable(rest)
    GlobalHydra.instance().clear()
    try:
        with warnings.catch_warnings():
            # Hydra >= 1.4 warns about version_base and about re-registering the schema; the CLI's
            # stderr must stay one line on bad input
            warnings.filterwarnings("ignore", message=r"The version_base parameter is deprecated")
            warnings.filterwarnings("ignore", message=r"ConfigStore config 'base_schema.yaml' is already registered")
            ConfigStore.instance().store(name="base_schema", node=BenchRoot)
            with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
                cfg = hydra_compose(config_name="config", overrides=[f"+benchmark={name}", *rest])
        out = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=True)
    except Exception as exc:  # Hydra and OmegaConf raise many types; all are config errors here
        raise CompositionError(_first_line(exc)) from None
    finally:
        GlobalHydra.instance().clear()   # blfmpc.pipeline.config.compose stores its own schema again
    _check_count(out.get("benchmark"), "benchmark.n_scenarios" in given)
    return out


def _check_parsable(overrides: Sequence[str]) -> None:
    """Each override must parse as Hydra's ``key=value`` (issue 23 item 24: an out_dir holding
    ``=`` was ``overrides = '': mismatched input '='``): ConfigError naming the key otherwise."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from blfmpc.errors import ConfigError

    parser = OverridesParser.create()
    for o in overrides:
        try:
            parser.parse_overrides([o])
        except Exception as exc:  # Hydra's grammar errors
            key, _, value = o.partition("=")
            raise ConfigError(key.lstrip("+~") or o, value, "not a value Hydra's override grammar accepts "
                              f"({str(exc).splitlines()[0][:80]}); quote it: key='...'") from None


def _check_count(b, n_given: bool) -> None:
    """A ``benchmark.n_scenarios`` given on the command line with a scenario file must not be
    below the file's count: every scenario of a file runs (``n_scenarios=1`` ran all of them
    silently). Unreadable files are left to `blfmpc.geometry.scenarios.load_set`."""
    import json

    from blfmpc.errors import ConfigError
    from blfmpc.geometry.scenarios import MAX_FILE_BYTES

    if not n_given or not isinstance(b, Mapping) or not isinstance(b.get("scenarios"), str):
        return
    try:
        p = Path(b["scenarios"])
        if not p.is_file() or p.stat().st_size > MAX_FILE_BYTES:
            return
        doc = json.loads(p.read_text(encoding="utf-8"))
        items = doc.get("scenarios") if isinstance(doc, dict) else doc
        count = len(items) if isinstance(items, list) else None
    except (OSError, ValueError, RecursionError):
        return
    n = b.get("n_scenarios")
    if count is not None and isinstance(n, int) and not isinstance(n, bool) and n < count:
        raise ConfigError("benchmark.n_scenarios", n, f"is below the {count} scenarios of benchmark.scenarios, which all "
                                                      "run (a file sets the count); drop n_scenarios or shorten the file")


@dataclass(frozen=True)
class BenchSpec:
    """The validated ``benchmark`` section (see conf/benchmark/ci.yaml for each key)."""

    name: str
    seed: int
    n_scenarios: int
    scenarios: Optional[str]
    generator: dict
    arms: list
    compare: dict
    bootstrap_resamples: int
    chunk_size: int
    executor: str
    workers: int
    slurm: dict
    out_dir: str
    write_set: bool
    figures: bool
    gallery: dict
    admissible_for: tuple = ()
    stability_draws: int = 0     # reruns of every run from ulp-perturbed starts/targets (issue 18); 0: none
    time_budget: Optional[dict] = None   # {floor, factor, v_ref}: t_max per scenario (issue 20); None: sim.t_max
    plant: Optional[str] = None  # the plant.name the set needs (issue 23: benchmark=hull is built for the hull); None: any

    @classmethod
    def from_config(cls, b: Any) -> "BenchSpec":
        from blfmpc.pipeline.bench_run import validate_arms
        from blfmpc.errors import ConfigError, require_keys

        K = "benchmark"
        if not isinstance(b, Mapping):
            raise ConfigError(K, b, "must be a mapping (compose with benchmark=ci)")
        require_keys(K, b, cls.__dataclass_fields__)

        def integer(key, lo, v=None, path=None, hi=None, why=""):
            v = b[key] if v is None else v
            if isinstance(v, bool) or not isinstance(v, int):
                raise ConfigError(path or f"{K}.{key}", v, "must be an integer")
            if v < lo:
                raise ConfigError(path or f"{K}.{key}", v, f"must be >= {lo}")
            if hi is not None and v > hi:
                raise ConfigError(path or f"{K}.{key}", v, f"must be an integer from {lo} to {hi} ({why})")
            return v

        def boolean(key):
            if not isinstance(b[key], bool):
                raise ConfigError(f"{K}.{key}", b[key], "must be true or false")
            return b[key]

        seed = integer("seed", 0)
        n = integer("n_scenarios", 1)
        if n > MAX_SCENARIOS:
            raise ConfigError(f"{K}.n_scenarios", n, f"must be <= {MAX_SCENARIOS}")
        scen = b["scenarios"]
        if scen is not None and (not isinstance(scen, str) or not scen):
            raise ConfigError(f"{K}.scenarios", scen, "must be a path to a JSON set or null")
        if not isinstance(b["generator"], Mapping):
            raise ConfigError(f"{K}.generator", b["generator"], "must be a mapping")
        arms = validate_arms(b["arms"], f"{K}.arms")
        for i, a in enumerate(arms):
            require_name(f"{K}.arms[{i}].name", a["name"])
        cmp_ = b["compare"]
        if not isinstance(cmp_, Mapping) or not cmp_:
            raise ConfigError(f"{K}.compare", cmp_, "must map metric names to lower | higher")
        from blfmpc.pipeline.bench_run import METRIC_KEYS

        for m, d in cmp_.items():
            if m not in METRIC_KEYS or m == "status":
                raise ConfigError(f"{K}.compare.{m}", d, f"unknown metric (available: {', '.join(k for k in METRIC_KEYS if k != 'status')})")
            if d not in ("lower", "higher"):
                raise ConfigError(f"{K}.compare.{m}", d, "must be lower or higher")
        if b["executor"] not in ("local", "slurm"):
            raise ConfigError(f"{K}.executor", b["executor"], "must be one of local, slurm")
        sl = b["slurm"]
        allowed = ("partition", "time_min", "mem_gb", "array_parallelism", "cluster")
        if not isinstance(sl, Mapping) or any(k not in allowed for k in sl) or any(k not in sl for k in allowed):
            raise ConfigError(f"{K}.slurm", sl, f"must have exactly the keys {', '.join(allowed)}")
        integer("", 1, sl["time_min"], f"{K}.slurm.time_min")
        integer("", 1, sl["array_parallelism"], f"{K}.slurm.array_parallelism")
        if isinstance(sl["mem_gb"], bool) or not isinstance(sl["mem_gb"], (int, float)) or sl["mem_gb"] <= 0:
            raise ConfigError(f"{K}.slurm.mem_gb", sl["mem_gb"], "must be a number > 0")
        if sl["partition"] is not None and not isinstance(sl["partition"], str):
            raise ConfigError(f"{K}.slurm.partition", sl["partition"], "must be a string or null")
        if sl["cluster"] not in ("slurm", "local", "debug"):
            raise ConfigError(f"{K}.slurm.cluster", sl["cluster"], "must be one of slurm, local, debug")
        gal = b["gallery"]
        if not isinstance(gal, Mapping) or set(gal) != {"per_arm", "frames", "dpi"}:
            raise ConfigError(f"{K}.gallery", gal, "must have exactly the keys per_arm, frames, dpi")
        integer("", 0, gal["per_arm"], f"{K}.gallery.per_arm")
        integer("", 2, gal["frames"], f"{K}.gallery.frames", MAX_GALLERY_FRAMES,
                "every frame is held in memory until the GIF is written")
        integer("", GALLERY_DPI[0], gal["dpi"], f"{K}.gallery.dpi", GALLERY_DPI[1],
                "the 3.2 in frame is 640 px at the top; each pixel is held for every frame")
        resolve_out_dir(b["out_dir"], f"{K}.out_dir")
        if not isinstance(b["name"], str) or not b["name"]:
            raise ConfigError(f"{K}.name", b["name"], "must be a non-empty string")
        from blfmpc.geometry.obstacles import CONSTRUCTIONS

        adm = b["admissible_for"]
        if not isinstance(adm, (list, tuple)) or any(not isinstance(c, str) or c not in CONSTRUCTIONS for c in adm):
            raise ConfigError(f"{K}.admissible_for", adm, f"must be a list of constructions (available: {', '.join(CONSTRUCTIONS)})")
        boot = integer("bootstrap_resamples", 100, hi=MAX_BOOTSTRAP, why="the bootstrap holds resamples x pairs "
                                                                         "medians in one array")
        if scen is None:
            check_bootstrap(boot, n)
        chunk, workers = integer("chunk_size", 1), integer("workers", 1)
        draws = integer("stability_draws", 0)
        if draws > MAX_DRAWS:   # as output.stability_draws (blfmpc.pipeline.tables.stability_draws)
            raise ConfigError(f"{K}.stability_draws", draws, f"must be an integer from 0 to {MAX_DRAWS}")
        plant = b["plant"]
        if plant is not None and (not isinstance(plant, str) or not plant):
            raise ConfigError(f"{K}.plant", plant, "must be null (any plant) or the plant.name the set needs")
        tb = b["time_budget"]
        if tb is not None:
            keys = ("floor", "factor", "v_ref")
            if not isinstance(tb, Mapping) or set(tb) != set(keys):
                raise ConfigError(f"{K}.time_budget", tb, "must be null or {floor, factor, v_ref}")
            for k in ("floor", "factor"):
                v = tb[k]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                    raise ConfigError(f"{K}.time_budget.{k}", v, "must be a number > 0 (finite)")
            v = tb["v_ref"]
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or not v > 0):
                raise ConfigError(f"{K}.time_budget.v_ref", v, "must be null (the arm's speed.v_max) or a finite "
                                                               "speed > 0 (m/s)")
            tb = {k: (None if tb[k] is None else float(tb[k])) for k in keys}
        write_set, figures = boolean("write_set"), boolean("figures")
        if figures and len(arms) < 2:
            raise ConfigError(f"{K}.figures", True, "the paired-differences figure needs at least 2 arms "
                                                    "(set benchmark.figures=false for one arm)")
        from blfmpc.pipeline.extras import require   # the optional packages a run needs, before it writes

        require("pyarrow", K, b["name"], "for its chunk files (Parquet)")
        require("tqdm", K, b["name"], "for its progress bar")
        if b["executor"] == "slurm":
            from blfmpc.pipeline.extras import require_slurm

            require_slurm(f"{K}.executor", "slurm", sl["cluster"])
        if workers > 1:
            require("joblib", f"{K}.workers", workers, "for its process pool")
        return cls(b["name"], seed, n, scen, dict(b["generator"]), arms, dict(cmp_), boot, chunk, b["executor"], workers,
                   dict(sl), b["out_dir"], write_set, figures, dict(gal), tuple(sorted(set(adm))), draws, tb, plant)

    @property
    def constructions(self) -> list[str]:
        """The constructions whose models a start and target must stay out of: the arms' and
        ``admissible_for`` (so a benchmark with fewer arms can draw the same set as another)."""
        return sorted({a["construction"] for a in self.arms} | set(self.admissible_for))

    def generator_spec(self):
        from blfmpc.geometry.scenarios import GeneratorSpec

        return GeneratorSpec.from_config({**self.generator, "seed": self.seed, "n_scenarios": self.n_scenarios},
                                         key="benchmark.generator")


def budget_t_max(budget: Mapping, L_star, v_max: float) -> float:
    """A scenario's time budget (issue 20): t_max = max(floor, factor x L* / v_ref), L* the
    shortest collision-free path of the scenario (m), v_ref ``budget["v_ref"]`` or the arm's
    speed.v_max (m/s); ``floor`` alone when the scenario has no path (L* None)."""
    v = budget["v_ref"] or float(v_max)
    if L_star is None or not L_star == L_star:
        return float(budget["floor"])
    return max(float(budget["floor"]), float(budget["factor"]) * float(L_star) / v)
