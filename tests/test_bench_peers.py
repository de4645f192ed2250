"""experiments.bench's benchmark=ci_peers entry (issue 20's speed targets): its lines and its row
of the performance page report each peer arm's rate and the verdicts against the targets
(>= 20k steps/s per worker for every peer arm, <= 120 s for the set), from a hand-made entry."""

from __future__ import annotations

import json
from pathlib import Path

import experiments.bench as B

ROOT = Path(__file__).resolve().parents[1]


def entry(rates, wall):
    return {"wall_s": wall, "chunk_phase_s": wall - 20.0, "runs": 1800, "arms": 9, "steps": 4_000_000,
            "steps_per_s_per_worker": 25_000.0, "steps_per_s_per_worker_by_arm": dict(zip(B.PEER_ARMS, rates)),
            "peak_rss_mb_largest_process": 300.0, "n_scenarios": 200, "workers": 2, "figures": True,
            "slowest_peer_arm_steps_per_s_per_worker": min(rates)}


def test_peer_lines_give_the_verdicts():
    good = "\n".join(B.render_peers(entry([30_000.0, 25_000.0, 40_000.0, 41_000.0, 20_000.0], 119.0)))
    assert "target <= 120 s: ok" in good and "(slowest 20000): ok" in good and "MISSED" not in good
    bad = "\n".join(B.render_peers(entry([30_000.0, 19_999.0, 40_000.0, 41_000.0, 20_000.0], 121.0)))
    assert "target <= 120 s: MISSED" in bad and "(slowest 19999): MISSED" in bad
    assert "circle_modulation 19999" in bad


def test_performance_row_lists_every_peer_arm():
    doc = json.loads((ROOT / "results" / "bench.json").read_text())
    assert "chunk_phase_s" in doc["benchmark"]["ci"]   # the committed bench.json has the benchmark's entry
    doc["benchmark"].pop("ci_peers", None)               # the block without the peers' row, then with it
    before = B.readme_block(doc)
    doc["benchmark"]["ci_peers"] = entry([30_000.0, 25_000.0, 40_000.0, 41_000.0, 21_000.0], 100.0)
    after = B.readme_block(doc)
    assert after.startswith(before)
    new = after[len(before):].strip().splitlines()
    assert len(new) == 2 and "`benchmark=ci_peers`" in new[0] and "| <= 120 s |" in new[0]
    assert "30,000 / 25,000 / 40,000 / 41,000 / 21,000" in new[1] and new[1].endswith("| >= 20,000 each |")


def test_peers_only_without_benchmark_is_one_line_exit_2(capsys, monkeypatch):
    monkeypatch.setattr(B, "bench_peers", lambda n: (_ for _ in ()).throw(AssertionError("measured")))
    assert B.main(["--peers-only"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--peers-only" in err[0] and "--benchmark" in err[0]
