"""Benchmarks (issue: performance). One process, one table, ``results/bench.json``.

    python -m experiments.bench            # about a minute
    python -m experiments.bench --quick    # fewer repetitions
    python -m experiments.bench --dvc      # also time `dvc repro --force` end to end
    python -m experiments.bench --benchmark [--benchmark-scenarios N]
                                           # only the Monte Carlo benchmark's entry (issue 9; with
                                           # benchmark=ci_peers, issue 20), merged into the existing
                                           # results/bench.json
    python -m experiments.bench --benchmark --peers-only
                                           # only its benchmark=ci_peers part (the other parts kept)
    python -m experiments.bench --distance # only the distance entry, merged into results/bench.json

Measures: microseconds per heading-MPC solve for each back-end on the states of a real
Table 4 run (median, 95th percentile, ratio to the cvxpy reference, largest first-move
difference); closed-loop steps per second for Table 4 (proposed and baseline) and Table 6, and for the
proposed method the machine-independent ratio of closed-loop time per step to the median QP
solve time (each solve timed where the controller calls it, in runs alternating with the timed
ones; absolute rates move with the machine's load, the ratio much less);
per-step cost with N = 1, 10, 100, 1000 obstacles; the cost of the signed distance to the
models' boundaries (`boundary_distance`, `distance_and_gradient`) per call and per point; wall time of regenerating all tables and
figures. Timing lives here, never in a test.
"""

from __future__ import annotations

if __name__ == "__main__":  # the signal guard first, before any heavy import
    from blfmpc.pipeline import guard as _guard

    _guard.install()

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from blfmpc.pipeline.config import compose
from experiments.run import ROOT, execute, run

MAX_BENCH_SCENARIOS = 10_000   # scenarios of a timed benchmark run: conf/benchmark/full.yaml's n_scenarios
PEER_ARMS = ("ellipse_modulation", "circle_modulation", "ellipse_cbf", "circle_cbf", "ellipse_mpc_goal")  # issue 20
PEER_TARGETS = {"ci_peers_wall_s": 120.0, "steps_per_s_per_worker_peer_arm": 20_000.0}   # issue 20's speed targets
TARGETS = {"mpc_median_us": 50.0, "mpc_speedup": 30.0, "steps_per_s": 40_000.0, "n1000_ratio": 5.0,
           "tables_wall_s": 30.0, "step_to_qp_ratio": 2.0}


def machine() -> dict:
    model = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import daqp  # noqa: F401
    import cvxpy

    return {"cores": os.cpu_count(), "cpu": model, "python": platform.python_version(),
            "numpy": np.__version__, "cvxpy": cvxpy.__version__, "platform": platform.platform()}


def _pct(xs, q):
    return float(np.percentile(np.asarray(xs), q))


def bench_mpc(repeats: int) -> dict:
    """Per-solve time of each back-end on the (e_psiG, omega_G) states where a Table 4 run
    solved the MPC."""
    from dataclasses import replace

    from blfmpc.pipeline.config import paper_params
    from blfmpc.guidance.mpc import HeadingMPC

    base = paper_params()["mpc"]
    cfg = compose(["+exp=table4", "output.write_figures=false"])
    out = execute(cfg, probe=0)   # timing: no stability probe
    d = out["records"][0].result.data
    rows = np.flatnonzero(d["solve"] > 0)
    states = list(zip(d["e_psiG"][rows], d["omega_G"][rows]))
    res, first = {}, {}
    for backend in ("cvxpy", "clarabel", "daqp"):
        mpc = HeadingMPC(replace(base, backend=backend))
        sample = states if backend != "cvxpy" else states[:: max(1, len(states) // 300)]
        times, moves = [], []
        for _ in range(repeats if backend != "cvxpy" else 1):
            for e, w in sample:
                t0 = time.perf_counter_ns()
                step = mpc.solve(e, w)
                times.append((time.perf_counter_ns() - t0) / 1e3)
                moves.append(step.dw)
        res[backend] = {"median_us": statistics.median(times), "p95_us": _pct(times, 95), "solves": len(times)}
        first[backend] = (sample, np.array(moves[:len(sample)]))
    ref_states, ref = first["cvxpy"]
    for backend in ("clarabel", "daqp"):
        mpc = HeadingMPC(replace(base, backend=backend))
        mine = np.array([mpc.solve(e, w).dw for e, w in ref_states])
        res[backend]["max_first_move_diff"] = float(np.max(np.abs(mine - ref)))
        res[backend]["speedup_vs_cvxpy"] = res["cvxpy"]["median_us"] / res[backend]["median_us"]
    res["states"] = len(states)
    return res


def _steps_per_s(spec, repeats: int) -> tuple[float, str]:
    from blfmpc.sim.simulate import simulate

    rates = []
    for _ in range(repeats):
        ctl = spec.make_controller()
        plant, loop = spec.make_plant()
        t0 = time.perf_counter()
        r = simulate(spec.world, plant, ctl, spec.settings, inner_loop=loop)
        rates.append(len(r) / (time.perf_counter() - t0))
    return statistics.median(rates), r.status


def _step_and_qp_us(spec) -> tuple[float, float]:
    """(us per closed-loop step, median us per heading-MPC solve) of one run of ``spec``, each
    solve timed where the controller calls it: both under the same machine load (the timer
    adds well under 1 us per solve to the step)."""
    from blfmpc.sim.simulate import simulate

    ctl = spec.make_controller()
    plant, loop = spec.make_plant()
    inner, times = ctl.mpc.solve, []
    clock = time.perf_counter_ns

    def timed(eps0, omega_G):
        t0 = clock()
        step = inner(eps0, omega_G)
        times.append(clock() - t0)
        return step
    ctl.mpc.solve = timed
    t0 = time.perf_counter()
    r = simulate(spec.world, plant, ctl, spec.settings, inner_loop=loop)
    return (time.perf_counter() - t0) / len(r) * 1e6, statistics.median(times) / 1e3


def bench_closed_loop(repeats: int) -> dict:
    """Steps per second of whole closed-loop runs and, for the proposed method, the
    machine-independent ratio: closed-loop time per step over the median QP solve time, both
    from the same run (median over runs alternating with the timed ones)."""
    from blfmpc.pipeline.config import build

    out = {}
    for table, method in (("table4", "proposed"), ("table4", "baseline"), ("table6", "proposed")):
        runs, _ = build(compose([f"+exp={table}", f"experiment.methods=[{method}]"]))
        spec = runs[0]
        rate, status = _steps_per_s(spec, repeats)
        row = {"steps_per_s": rate, "status": status, "us_per_step": 1e6 / rate}
        if method == "proposed":
            pairs = [_step_and_qp_us(spec) for _ in range(repeats)]
            row["qp_median_us"] = statistics.median(q for _, q in pairs)
            row["ratio_step_to_qp"] = statistics.median(s / q for s, q in pairs)
            row["ratio_us_per_step"] = statistics.median(s for s, _ in pairs)
        out[f"{table}_{method}"] = row
    return out


MARINE_TARGET = 5_000.0   # issue 12: the marine closed loop, steps/s per core


def bench_marine(repeats: int) -> dict:
    """Closed-loop steps per second on the marine plant (issue 12: controller + inner loop +
    3-DOF plant per 0.01 s step, one process): Table 6 with both methods in still water, and the
    proposed method under a 0.2 m/s beam current with a 10 % dead zone, alone and as the robust
    arm ``robust_all_guard`` of conf/exp/marine.yaml (issue 21's target: >= 5k steps/s with the
    current observer on; the arm's settings read from that file, not repeated here)."""
    from blfmpc.pipeline.config import build
    from blfmpc.pipeline.marine_grid import apply_set, grid_arms
    from experiments.marine import deadzone_section

    out = {}
    cases = (("still_proposed", "proposed", []), ("still_baseline", "baseline", []),
             ("current_dz10_proposed", "proposed", ["marine.current.speed=0.2", "marine.current.direction=2.356194490192345"]),
             ("current_dz10_robust_all_guard", "proposed", ["marine.current.speed=0.2", "marine.current.direction=2.356194490192345"]))
    guard = grid_arms(compose(["+exp=marine"]))["robust_all_guard"]["set"]
    for name, method, extra in cases:
        cfg = compose(["+exp=table6", "plant=marine", "sim.t_max=120.0", f"experiment.methods=[{method}]", *extra])
        if name.endswith("robust_all_guard"):   # the observer on, with every other part of the arm
            apply_set(cfg, guard)
        if name.startswith("current_dz10"):
            pr = cfg["marine"]["propeller"]
            cfg["marine"]["deadzone"] = deadzone_section(0.1, pr["n_min"], pr["n_max"])
        runs, _ = build(cfg)
        rate, status = _steps_per_s(runs[0], repeats)
        out[f"marine_table6_{name}"] = {"steps_per_s": rate, "status": status}
    return out


def bench_obstacles(repeats: int) -> dict:
    """Per-step cost (us) of the proposed controller with N obstacles: one ellipse between start
    and target plus N - 1 small ones on a far grid (so the path is the same), 3 s of motion."""
    from dataclasses import replace

    from blfmpc.pipeline.config import paper_params
    from blfmpc.guidance.controllers import ProposedController
    from blfmpc.geometry.obstacles import Ellipse
    from blfmpc.plants import Unicycle
    from blfmpc.geometry.case import Scenario
    from blfmpc.sim.simulate import simulate

    P = paper_params()
    o = P["obstacle"]
    out = {}
    for n in (1, 10, 100, 1000):
        obs = [Ellipse((3.0, 3.0), 2.0, 1.0, R=o["R_o"], K=o["K_o"], sigma=o["sigma"])]
        side = int(np.ceil(np.sqrt(max(n - 1, 1))))
        for i in range(n - 1):
            obs.append(Ellipse((100.0 + 3.0 * (i % side), 100.0 + 3.0 * (i // side)), 0.5, 0.4,
                               R=o["R_o"], K=o["K_o"], sigma=o["sigma"]))
        scen = Scenario((0.0, 0.0, 0.0), (5.0, 6.0), tuple(obs))
        settings = replace(P["sim"], t_max=3.0)
        per = []
        world = scen.world
        for _ in range(repeats):
            ctl = ProposedController(scen.target, scen.obstacles, P["field"], P["speed"], P["proposed"], P["mpc"])
            t0 = time.perf_counter()
            r = simulate(world, Unicycle(), ctl, settings)
            per.append((time.perf_counter() - t0) / len(r) * 1e6)
        out[str(n)] = {"us_per_step": statistics.median(per)}
    for n in out:
        out[n]["ratio_to_1"] = out[n]["us_per_step"] / out["1"]["us_per_step"]
    return out


DISTANCE_CASES = {"1_point_3_models": (1, 3), "1_point_30_models": (1, 30), "10000_points_3_models": (10_000, 3)}


def bench_distance(repeats: int) -> dict:
    """Signed distance to the models' safety boundaries: `boundary_distance` (bisection) against
    `distance_and_gradient` (Newton, with the gradient), us per call and ns per point-model
    pair, for one point (what a controller asks at each step) and for many; ellipses of axis
    ratio up to 3, points from their centres to 4 m outside."""
    from blfmpc.geometry.obstacles import Ellipse, ObstacleSet, boundary_distance, distance_and_gradient

    rng = np.random.default_rng(0)
    out = {}
    for key, (n_points, n_models) in DISTANCE_CASES.items():
        obs = ObstacleSet.of([Ellipse((float(rng.uniform(0, 10)), float(rng.uniform(0, 10))), float(rng.uniform(0.5, 1.5)),
                                      float(rng.uniform(0.5, 1.5)), R=1.0, K=1.0, sigma=1.0) for _ in range(n_models)])
        x, y = rng.uniform(-4, 14, n_points), rng.uniform(-4, 14, n_points)
        if n_points == 1:
            x, y = float(x[0]), float(y[0])
        calls = max(1, 2000 // n_points)
        row = {"points": n_points, "models": n_models}
        for name, fn in (("boundary_distance", boundary_distance), ("distance_and_gradient", distance_and_gradient)):
            per = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(calls):
                    fn(x, y, obs)
                per.append((time.perf_counter() - t0) / calls)
            t = statistics.median(per)
            row[name] = {"us_per_call": t * 1e6, "ns_per_pair": t * 1e9 / (n_points * n_models)}
        row["speedup"] = row["boundary_distance"]["us_per_call"] / row["distance_and_gradient"]["us_per_call"]
        out[key] = row
    return out


def render_distance(d: dict) -> list[str]:
    """The lines of `bench_distance`' entry."""
    L = ["distance to the safety boundaries        boundary_distance      distance_and_gradient   speed-up",
         "                                         us/call  ns/pair       us/call  ns/pair"]
    for key, r in d.items():
        b, f = r["boundary_distance"], r["distance_and_gradient"]
        L.append(f"  {r['points']:>6d} points x {r['models']:>3d} models       {b['us_per_call']:10.1f} {b['ns_per_pair']:8.0f}"
                 f"    {f['us_per_call']:10.1f} {f['ns_per_pair']:8.0f}   {r['speedup']:6.1f}x")
    return L


def bench_tables(with_dvc: bool) -> dict:
    """Wall time of running every table with its figures (in this process, outputs to a temp
    dir) and, optionally, of ``dvc repro --force`` (tables, interpretations and report)."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        for i in range(1, 8):
            cfg = compose([f"+exp=table{i}", f"output.results_dir={tmp}/r", f"output.figures_dir={tmp}/f",
                           "output.progress=false"])
            import contextlib
            import io

            with contextlib.redirect_stdout(io.StringIO()):
                run(cfg)
        out["tables_in_process_s"] = time.perf_counter() - t0
    if with_dvc:
        t0 = time.perf_counter()
        subprocess.run(["dvc", "repro", "--force", "-q"], cwd=ROOT, check=True)
        out["dvc_repro_force_s"] = time.perf_counter() - t0
    return out


def _benchmark_process(out: Path, overrides: list[str], config: str = "ci") -> dict:
    """Run ``python -m experiments.benchmark benchmark=<config>`` in a subprocess: wall time (s)
    end to end, the chunk phase's wall time (the pool at work; what the benchmark prints), the
    peak RSS (MB) of the largest process it ran (RUSAGE_CHILDREN), and simulated steps per
    second per worker (sum of steps over the sum of per-run wall times, from the chunk files)."""
    import re
    import resource

    import pandas as pd

    env = {**os.environ, "PYTHONPATH": f"{ROOT / 'src'}{os.pathsep}{ROOT}"}
    cmd = [sys.executable, "-m", "experiments.benchmark", f"benchmark={config}", "output.progress=false",
           f"benchmark.out_dir={out}", *overrides]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    m = re.search(r"chunks: \d+ skipped, \d+ run in ([0-9.]+) s wall", done.stdout)
    from blfmpc.pipeline.benchmark.store import read_chunk

    df = pd.concat([read_chunk(p) for p in sorted((out / "chunks").glob("*.parquet"))], ignore_index=True)
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    return {"wall_s": wall, "chunk_phase_s": float(m.group(1)) if m else None, "runs": int(len(df)),
            "arms": int(df["arm"].nunique()),
            "steps": int(df["steps"].sum()),
            "steps_per_s_per_worker": float(df["steps"].sum() / df["wall_s"].sum()),
            "steps_per_s_per_worker_by_arm": {a: float(g["steps"].sum() / g["wall_s"].sum())
                                              for a, g in df.groupby("arm", sort=True)},
            "peak_rss_mb_largest_process": rss}


def machine_ceiling(repeats: int = 3, n: int = 20_000_000) -> float:
    """What this machine gives two processes: a fixed pure-Python loop in one process, then in
    two at once; (2 x the time of one) / (the time of the pair), best of ``repeats`` (2.0 on two
    free cores; less when the cores are shared or throttled). The benchmark's speed-up is read
    against it."""
    code = f"s = 0\nfor i in range({n}): s += i * i"
    cmd = [sys.executable, "-c", code]
    best1 = best2 = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True)
        best1 = min(best1, time.perf_counter() - t0)
        t0 = time.perf_counter()
        procs = [subprocess.Popen(cmd) for _ in range(2)]
        for p in procs:
            p.wait()
        best2 = min(best2, time.perf_counter() - t0)
    return 2.0 * best1 / best2


def bench_benchmark(n_scenarios: int, n_speedup: int, repeats: int = 3) -> dict:
    """The benchmark (issue 9): benchmark=ci (the 2 x 2 factorial) end to end on 2 workers with
    figures (``n_scenarios`` of it: 200 is the CI set); the speed-up of 2 workers over 1 on
    ``n_speedup`` scenarios of it without figures, as the ratio of the chunk phases (the pool's
    work; the serial planning, aggregation and figures do not depend on the workers; the median
    of ``repeats`` interleaved 1-then-2-worker pairs) and end to end, beside
    :func:`machine_ceiling`; and
    benchmark=ci_remedy (the remedy arms on the same set) end to end, for the record; and
    benchmark=ci_peers (`bench_peers`)."""
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        ci = _benchmark_process(t / "ci", [f"benchmark.n_scenarios={n_scenarios}", "benchmark.workers=2"])
        sub = [f"benchmark.n_scenarios={n_speedup}", "benchmark.figures=false", "benchmark.write_set=false"]
        ones, twos, ceilings = [], [], []
        for r in range(repeats):   # interleaved pairs, so a slow spell of a shared machine hits both runs of a pair
            run1 = lambda: ones.append(_benchmark_process(t / f"w1_{r}", [*sub, "benchmark.workers=1"]))  # noqa: E731
            run2 = lambda: twos.append(_benchmark_process(t / f"w2_{r}", [*sub, "benchmark.workers=2"]))  # noqa: E731
            for run in ((run1, run2) if r % 2 == 0 else (run2, run1)):   # alternating order
                run()
            ceilings.append(machine_ceiling(repeats=1))
        pairs = [a["chunk_phase_s"] / b["chunk_phase_s"] for a, b in zip(ones, twos)]
        k = sorted(range(repeats), key=lambda r: pairs[r])[(repeats - 1) // 2]   # the median pair
        one, two = ones[k], twos[k]
        remedy = _benchmark_process(t / "remedy", [f"benchmark.n_scenarios={n_scenarios}", "benchmark.workers=2"],
                                    "ci_remedy")
    return {"ci": {**ci, "n_scenarios": n_scenarios, "workers": 2, "figures": True},
            "speedup": {"n_scenarios": n_speedup, "repeats": repeats,
                        "wall_s_1_worker": one["wall_s"], "wall_s_2_workers": two["wall_s"],
                        "chunk_phase_s_1_worker": one["chunk_phase_s"], "chunk_phase_s_2_workers": two["chunk_phase_s"],
                        "chunk_phase_s_all": {"1": [d["chunk_phase_s"] for d in ones], "2": [d["chunk_phase_s"] for d in twos]},
                        "speedup_2_vs_1": one["chunk_phase_s"] / two["chunk_phase_s"],
                        "speedup_2_vs_1_pairs": pairs,
                        "speedup_2_vs_1_end_to_end": one["wall_s"] / two["wall_s"],
                        "machine_ceiling_2_vs_1": statistics.median(ceilings),
                        "machine_ceiling_2_vs_1_pairs": ceilings,
                        "peak_rss_mb_1_worker": one["peak_rss_mb_largest_process"]},
            "ci_remedy": {**remedy, "n_scenarios": n_scenarios, "workers": 2, "figures": True},
            "ci_peers": bench_peers(n_scenarios),
            "targets": {"ci_wall_s": 60.0, "steps_per_s_per_core_proposed": 40_000.0, "speedup_2_vs_1": 1.8,
                        **PEER_TARGETS}}


def bench_peers(n_scenarios: int) -> dict:
    """benchmark=ci_peers (issue 20: the 2 x 2 factorial, the peer methods with both models and
    the goal-factor arm; 9 arms) end to end on 2 workers with figures: wall time, chunk phase,
    steps per second per worker overall and by arm, and whether the peer arms (`PEER_ARMS`)
    each make >= 20k steps/s per worker and the whole set takes <= 120 s (`PEER_TARGETS`)."""
    with tempfile.TemporaryDirectory() as tmp:
        r = _benchmark_process(Path(tmp) / "peers", [f"benchmark.n_scenarios={n_scenarios}", "benchmark.workers=2"],
                               "ci_peers")
    by = r["steps_per_s_per_worker_by_arm"]
    slowest = min((by[a] for a in PEER_ARMS if a in by), default=math.nan)
    return {**r, "n_scenarios": n_scenarios, "workers": 2, "figures": True, "peer_arms": list(PEER_ARMS),
            "slowest_peer_arm_steps_per_s_per_worker": slowest,
            "met": {"ci_peers_wall_s": r["wall_s"] <= PEER_TARGETS["ci_peers_wall_s"],
                    "steps_per_s_per_worker_peer_arm": slowest >= PEER_TARGETS["steps_per_s_per_worker_peer_arm"]}}


def render_benchmark(b: dict) -> str:
    ci, sp = b["ci"], b["speedup"]
    by = ", ".join(f"{a} {v:.0f}" for a, v in ci["steps_per_s_per_worker_by_arm"].items())
    L = [f"benchmark (issue 9), benchmark=ci: {ci['n_scenarios']} scenarios x {ci.get('arms', 4)} arms on {ci['workers']} workers with "
         f"figures: {ci['wall_s']:.1f} s wall end to end (target <= {b['targets']['ci_wall_s']:.0f} s; chunk phase "
         f"{ci['chunk_phase_s']:.1f} s), {ci['runs']} runs, {ci['steps']} steps",
         f"  steps/s per worker: {ci['steps_per_s_per_worker']:.0f} (by arm: {by})",
         f"  peak RSS of the largest process: {ci['peak_rss_mb_largest_process']:.0f} MB",
         f"  {sp['n_scenarios']} scenarios without figures, chunk phase: 1 worker {sp['chunk_phase_s_1_worker']:.1f} s, "
         f"2 workers {sp['chunk_phase_s_2_workers']:.1f} s, speed-up {sp['speedup_2_vs_1']:.2f}x, the median of the "
         f"pairs {', '.join(f'{x:.2f}' for x in sp.get('speedup_2_vs_1_pairs', []))} (target >= "
         f"{b['targets']['speedup_2_vs_1']:.1f}x); end to end {sp['wall_s_1_worker']:.1f} s vs {sp['wall_s_2_workers']:.1f} s "
         f"({sp['speedup_2_vs_1_end_to_end']:.2f}x); this machine's own 2-process ceiling "
         f"{sp.get('machine_ceiling_2_vs_1', float('nan')):.2f}x"]
    if "ci_remedy" in b:
        r = b["ci_remedy"]
        L.append(f"  benchmark=ci_remedy ({r.get('arms', 3)} arms, same set): {r['wall_s']:.1f} s wall end to end, {r['runs']} runs, "
                 f"{r['steps']} steps, {r['steps_per_s_per_worker']:.0f} steps/s per worker")
    if "ci_peers" in b:
        L += render_peers(b["ci_peers"])
    return "\n".join(L)


def render_peers(r: dict) -> list[str]:
    """The lines of `bench_peers`' entry."""
    ok = lambda good: "ok" if good else "MISSED"  # noqa: E731
    by = r["steps_per_s_per_worker_by_arm"]
    return [f"benchmark=ci_peers (issue 20): {r['n_scenarios']} scenarios x {r.get('arms', 9)} arms on {r['workers']} workers "
            f"with figures: {r['wall_s']:.1f} s wall end to end (target <= {PEER_TARGETS['ci_peers_wall_s']:.0f} s: "
            f"{ok(r['wall_s'] <= PEER_TARGETS['ci_peers_wall_s'])}; chunk phase {r['chunk_phase_s']:.1f} s), {r['runs']} runs, "
            f"{r['steps']} steps, {r['steps_per_s_per_worker']:.0f} steps/s per worker",
            "  by arm: " + ", ".join(f"{a} {v:.0f}" for a, v in by.items()),
            f"  target: every peer arm >= {PEER_TARGETS['steps_per_s_per_worker_peer_arm']:.0f} steps/s per worker "
            f"(slowest {r['slowest_peer_arm_steps_per_s_per_worker']:.0f}): "
            f"{ok(r['slowest_peer_arm_steps_per_s_per_worker'] >= PEER_TARGETS['steps_per_s_per_worker_peer_arm'])}"]


def render(doc: dict) -> str:
    m, mpc, cl, ob, tb = doc["machine"], doc["mpc"], doc["closed_loop"], doc["obstacles"], doc["tables"]
    ok = lambda good: "ok" if good else "MISSED"  # noqa: E731
    L = [f"machine: {m['cores']} cores, {m['cpu']}, Python {m['python']}, numpy {m['numpy']}", "",
         f"{'heading MPC (Table 4 states: %d)' % mpc['states']:42s} {'median us':>10s} {'p95 us':>9s} {'x cvxpy':>8s} {'max |d dw|':>11s}"]
    for b in ("cvxpy", "clarabel", "daqp"):
        r = mpc[b]
        L.append(f"  {b:40s} {r['median_us']:10.1f} {r['p95_us']:9.1f} {r.get('speedup_vs_cvxpy', 1.0):8.1f} "
                 f"{r.get('max_first_move_diff', 0.0):11.1e}")
    d = mpc["daqp"]
    L.append(f"  target: median <= {TARGETS['mpc_median_us']:.0f} us and >= {TARGETS['mpc_speedup']:.0f}x: "
             f"{ok(d['median_us'] <= TARGETS['mpc_median_us'] and d['speedup_vs_cvxpy'] >= TARGETS['mpc_speedup'])}; "
             f"first moves within 1e-6: {ok(d['max_first_move_diff'] <= 1e-6)}")
    L += ["", "closed loop (0.01 s steps)"]
    for k, r in cl.items():
        ratio = (f"  {r['ratio_us_per_step']:.1f} us/step / {r['qp_median_us']:.1f} us per QP = {r['ratio_step_to_qp']:.2f}"
                 if "ratio_step_to_qp" in r else "")
        L.append(f"  {k:40s} {r['steps_per_s']:10.0f} steps/s  ({r['status']}){ratio}")
    p4 = cl["table4_proposed"]
    L.append(f"  target: >= {TARGETS['steps_per_s']:.0f} steps/s for table4_proposed: "
             f"{ok(p4['steps_per_s'] >= TARGETS['steps_per_s'])}; step / QP time <= "
             f"{TARGETS['step_to_qp_ratio']:.1f}: {ok(p4.get('ratio_step_to_qp', math.inf) <= TARGETS['step_to_qp_ratio'])}")
    L += ["", "obstacles N      us/step   ratio to N = 1"]
    for n, r in ob.items():
        L.append(f"  {n:>6s}    {r['us_per_step']:9.1f}   {r['ratio_to_1']:6.2f}")
    L.append(f"  target: N = 1000 <= {TARGETS['n1000_ratio']:.0f}x N = 1: {ok(ob['1000']['ratio_to_1'] <= TARGETS['n1000_ratio'])}")
    L += ["", f"all seven tables with figures, in process: {tb['tables_in_process_s']:.1f} s "
              f"(target <= {TARGETS['tables_wall_s']:.0f} s: {ok(tb['tables_in_process_s'] <= TARGETS['tables_wall_s'])})"]
    if "dvc_repro_force_s" in tb:
        L.append(f"dvc repro --force (tables + interpretations + report, one process per stage): {tb['dvc_repro_force_s']:.1f} s")
    if "distance" in doc:
        L += ["", *render_distance(doc["distance"])]
    if "marine" in doc:
        L += ["", "marine closed loop (issue 12; controller + inner loop + 3-DOF plant, 0.01 s steps)"]
        for k, r in doc["marine"].items():
            L.append(f"  {k:40s} {r['steps_per_s']:10.0f} steps/s  ({r['status']})")
        L.append(f"  target: >= {MARINE_TARGET:.0f} steps/s per core: "
                 f"{ok(min(r['steps_per_s'] for r in doc['marine'].values()) >= MARINE_TARGET)}")
    return "\n".join(L)


PERFORMANCE_PAGE = ROOT / "docs" / "performance.md"   # its block between the bench markers is written by --readme


def readme_block(doc: dict) -> str:
    """The benchmark table of docs/performance.md (once README's), from a bench document."""
    m, mpc, cl, ob, tb = doc["machine"], doc["mpc"], doc["closed_loop"], doc["obstacles"], doc["tables"]
    rows = [
        f"On {m['cores']} cores of an {m['cpu']} (Python {m['python']}, numpy {m['numpy']}):",
        "",
        "| measure | value | target |",
        "|---|---|---|",
        f"| heading MPC, DAQP back-end, median / p95 per solve (Table 4 states) | {mpc['daqp']['median_us']:.1f} / {mpc['daqp']['p95_us']:.1f} us | <= 50 us |",
        f"| the same with cvxpy + Clarabel (reference) / Clarabel direct | {mpc['cvxpy']['median_us']:.0f} / {mpc['clarabel']['median_us']:.0f} us | |",
        f"| DAQP speed-up over the cvxpy reference; largest first-move difference | {mpc['daqp']['speedup_vs_cvxpy']:.0f}x; "
        f"{mpc['daqp']['max_first_move_diff']:.1e} rad/s | >= 30x; <= 1e-6 |",
        f"| closed loop, Table 4, proposed / baseline; Table 6, proposed | {cl['table4_proposed']['steps_per_s']:.0f} / "
        f"{cl['table4_baseline']['steps_per_s']:.0f}; {cl['table6_proposed']['steps_per_s']:.0f} steps/s | >= 40,000 (proposed) |",
    ]
    p4 = cl["table4_proposed"]
    if "ratio_step_to_qp" in p4:
        rows.append(f"| closed-loop time per step / median QP solve time, Table 4 proposed (machine-independent) | "
                    f"{p4['ratio_us_per_step']:.1f} / {p4['qp_median_us']:.1f} us = {p4['ratio_step_to_qp']:.2f} | <= 2.0 |")
    rows += [
        f"| per-step cost with 1 / 1000 obstacles | {ob['1']['us_per_step']:.0f} / {ob['1000']['us_per_step']:.0f} us "
        f"({ob['1000']['ratio_to_1']:.2f}x) | <= 5x |",
        f"| all seven tables with their figures (in one process) | {tb['tables_in_process_s']:.1f} s | <= 30 s |",
    ]
    if "dvc_repro_force_s" in tb:
        rows.append(f"| `dvc repro --force` (tables, interpretation variants, report; a process per stage) | "
                    f"{tb['dvc_repro_force_s']:.0f} s | |")
    b = doc.get("benchmark")
    if b and "chunk_phase_s" in b.get("ci", {}):   # measured by --benchmark (python -m experiments.bench --benchmark)
        ci, sp = b["ci"], b["speedup"]
        rows += [
            f"| Monte Carlo benchmark `benchmark=ci` ({ci['n_scenarios']} scenarios x {ci.get('arms', 4)} arms, 2 workers, with figures), "
            f"end to end | {ci['wall_s']:.0f} s ({ci['steps']:,} steps, {ci['steps_per_s_per_worker']:,.0f} steps/s per worker) | <= 60 s |",
            f"| the same without figures: chunk phase on 1 / 2 workers | {sp['chunk_phase_s_1_worker']:.1f} / "
            f"{sp['chunk_phase_s_2_workers']:.1f} s = {sp['speedup_2_vs_1']:.2f}x (end to end {sp['speedup_2_vs_1_end_to_end']:.2f}x; "
            f"a pure-Python loop in 2 processes: {sp.get('machine_ceiling_2_vs_1', float('nan')):.2f}x) | >= 1.8x |",
        ]
        if "ci_remedy" in b:
            r = b["ci_remedy"]
            rows.append(f"| `benchmark=ci_remedy` (the same set x {r.get('arms', 3)} arms: MVEE + MPC, + vortex, + random walk), end to end | "
                        f"{r['wall_s']:.0f} s ({r['steps']:,} steps) | |")
        if "ci_peers" in b:
            r = b["ci_peers"]
            by = r["steps_per_s_per_worker_by_arm"]
            rows += [
                f"| `benchmark=ci_peers` (the same set x {r.get('arms', 9)} arms: the factorial, the peers with both models, "
                f"the goal factor), end to end | {r['wall_s']:.0f} s ({r['steps']:,} steps, chunk phase {r['chunk_phase_s']:.0f} s) | "
                f"<= {PEER_TARGETS['ci_peers_wall_s']:.0f} s |",
                "| the peer arms, steps/s per worker: " + ", ".join(a.replace("_", " ") for a in PEER_ARMS if a in by) + " | "
                + " / ".join(f"{by[a]:,.0f}" for a in PEER_ARMS if a in by)
                + f" | >= {PEER_TARGETS['steps_per_s_per_worker_peer_arm']:,.0f} each |"]
    return "\n".join(rows)


BENCH_START, BENCH_END = "<!-- bench:start -->", "<!-- bench:end -->"


def _block_span(path: Path) -> tuple[str, int, int]:
    """``path``'s text and the span between its bench markers; OutputError without them."""
    from blfmpc.pipeline.io import OutputError

    text = path.read_text()
    a = text.find(BENCH_START)
    b = text.find(BENCH_END, a + len(BENCH_START)) if a >= 0 else -1
    if b < 0:
        raise OutputError(f"{path}: no bench markers ({BENCH_START} ... {BENCH_END}) to write the table between")
    return text, a + len(BENCH_START), b


def update_readme(doc: dict, path: Path = PERFORMANCE_PAGE) -> None:
    """Rewrite the block between the bench markers of ``path`` (docs/performance.md) from ``doc``."""
    from blfmpc.pipeline.io import atomic_write_text

    text, a, b = _block_span(path)
    atomic_write_text(path, text[:a] + "\n" + readme_block(doc) + "\n" + text[b:])


def main(argv=None) -> int:
    from experiments._cli import parse_no_args

    def options(ap: argparse.ArgumentParser) -> None:
        ap.add_argument("--quick", action="store_true", help="fewer repetitions")
        ap.add_argument("--dvc", action="store_true", help="also time `dvc repro --force` (rewrites the pipeline outputs)")
        ap.add_argument("--readme", action="store_true", help="rewrite the benchmark block of docs/performance.md from the results")
        ap.add_argument("--benchmark", action="store_true",
                        help="only the Monte Carlo benchmark's entry, merged into results/bench.json")
        ap.add_argument("--benchmark-scenarios", type=int, default=200, help="scenarios of the end-to-end run (CI: 200)")
        ap.add_argument("--benchmark-speedup-scenarios", type=int, default=200,
                        help="scenarios of the 1- vs 2-worker comparison (CI: 200)")
        ap.add_argument("--distance", action="store_true",
                        help="only the distance entry (boundary_distance, distance_and_gradient), merged into results/bench.json")
        ap.add_argument("--peers-only", action="store_true",
                        help="with --benchmark: only its benchmark=ci_peers part (issue 20), the other parts kept")

    if (code := parse_no_args("experiments.bench", __doc__, argv, extra=options)) is not None:
        return code
    args = parse_no_args.namespace
    reps = 1 if args.quick else 3
    from blfmpc.pipeline.io import OutputError, atomic_write_json
    from experiments._cli import report

    from blfmpc.errors import ConfigError

    from blfmpc.pipeline.paths import require_inside_work_tree

    try:
        require_inside_work_tree("experiments.bench")   # it writes results/bench.json and docs/performance.md
    except ConfigError as exc:
        return report(exc)
    if args.peers_only and not args.benchmark:   # an option that would be ignored is refused
        return report(ConfigError("--peers-only", True, "only with --benchmark (it selects that entry's ci_peers part)"))
    for opt in ("benchmark_scenarios", "benchmark_speedup_scenarios"):
        n = getattr(args, opt)
        if not 1 <= n <= MAX_BENCH_SCENARIOS:
            return report(ConfigError(f"--{opt.replace('_', '-')}", n, f"must be an integer from 1 to "
                                      f"{MAX_BENCH_SCENARIOS} (benchmark=full's size; a timing run, not a study)"))
    if args.readme:   # a page without its markers fails now, not after minutes of measuring
        try:
            _block_span(PERFORMANCE_PAGE)
        except (OutputError, OSError) as exc:
            return report(exc)

    if args.distance:
        path = ROOT / "results" / "bench.json"
        doc = json.loads(path.read_text()) if path.exists() else {}
        doc["distance"] = bench_distance(reps + 2)
        atomic_write_json(path, doc)
        print("\n".join(render_distance(doc["distance"])))
        print("wrote the distance entry of results/bench.json")
        return 0
    if args.benchmark:
        path = ROOT / "results" / "bench.json"
        doc = json.loads(path.read_text()) if path.exists() else {}
        print("benchmarking the Monte Carlo benchmark ...", file=sys.stderr, flush=True)
        if args.peers_only:
            doc["benchmark"] = {**doc.get("benchmark", {}), "ci_peers": bench_peers(args.benchmark_scenarios)}
            doc["benchmark"]["targets"] = {**doc["benchmark"].get("targets", {}), **PEER_TARGETS}
        else:
            doc["benchmark"] = {**bench_benchmark(args.benchmark_scenarios, args.benchmark_speedup_scenarios),
                                "machine": machine()}
        atomic_write_json(path, doc)
        print(render_benchmark(doc["benchmark"]) if "ci" in doc["benchmark"] else "\n".join(render_peers(doc["benchmark"]["ci_peers"])))
        print("wrote the benchmark entry of results/bench.json")
        if args.readme and "mpc" in doc:   # the rest of the table from the bench.json already there
            update_readme(doc)
            print("updated the benchmark block of docs/performance.md")
        return 0
    print("benchmarking ...", file=sys.stderr, flush=True)
    doc = {"machine": machine()}
    doc["mpc"] = bench_mpc(reps)
    print("  mpc done", file=sys.stderr, flush=True)
    doc["closed_loop"] = bench_closed_loop(reps + 2)
    doc["obstacles"] = bench_obstacles(reps)
    doc["distance"] = bench_distance(reps + 2)
    doc["marine"] = bench_marine(reps)
    print("  closed loop and obstacles done", file=sys.stderr, flush=True)
    doc["tables"] = bench_tables(args.dvc)
    doc["targets"] = TARGETS
    previous = ROOT / "results" / "bench.json"
    if previous.exists():   # the Monte Carlo benchmark's entry is measured by --benchmark alone; keep it
        old = json.loads(previous.read_text())
        if "benchmark" in old:
            doc["benchmark"] = old["benchmark"]
    atomic_write_json(ROOT / "results" / "bench.json", doc)
    print(render(doc))
    print("wrote results/bench.json")
    if args.readme:
        update_readme(doc)
        print("updated the benchmark block of docs/performance.md")
    return 0


if __name__ == "__main__":
    _guard.entry(main)
