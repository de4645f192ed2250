"""The benchmark's chunk files (issue 9): one Parquet file per chunk,
``<out_dir>/chunks/chunk-<index>-<config hash>.parquet``, with the config hash in its metadata
(a rerun skips a chunk whose file carries the current hash: resume), the scenarios it ran next
to it (``.scenarios.json``) and its per-run wall times apart (``<out_dir>/timings/``, the only
non-deterministic values); reading them back and pruning the files of the configuration whose
aggregates a run replaces (the files of other configurations stay, to resume)."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

from blfmpc.pipeline.benchmark.plan import Plan


def timing_path(path: Path) -> Path:
    """The chunk's per-run wall times (s, in row order): <out_dir>/timings/<chunk>.json, apart
    from the chunk files so that those hold only deterministic results (DVC hashes them)."""
    return path.parent.parent / "timings" / path.with_suffix(".json").name


def sidecar(path: Path) -> Path:
    """The chunk's scenarios (JSON form, with meta: level, L*) next to its Parquet file."""
    return path.with_suffix(".scenarios.json")


def checksum_path(path: Path) -> Path:
    """The chunk's checksums (sha256 of its Parquet file and of its scenarios), written last:
    a chunk is done only when both files match them (a flipped byte in the Parquet data, which
    the footer check does not see, makes the chunk run again)."""
    return path.with_suffix(".sha256.json")


def write_checksums(path: Path) -> None:
    from blfmpc.pipeline.io import atomic_write_json, sha256_file

    atomic_write_json(checksum_path(path), {"parquet": sha256_file(path), "scenarios": sha256_file(sidecar(path))})


def _checksums_match(path: Path) -> bool:
    from blfmpc.pipeline.io import sha256_file

    try:
        doc = json.loads(checksum_path(path).read_text(encoding="utf-8"))
        return doc == {"parquet": sha256_file(path), "scenarios": sha256_file(sidecar(path))}
    except (OSError, ValueError):
        return False


def parquet_bytes(df, config_hash: str) -> bytes:
    """``df`` as a Parquet file's bytes, the config hash in the schema's metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[b"blfmpc_config_hash"] = config_hash.encode()
    table = table.replace_schema_metadata(meta)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def write_parquet_bytes(path: Path, data: bytes) -> None:
    """The bytes of `parquet_bytes` at ``path`` (atomically), then the chunk's checksums
    (`checksum_path`)."""
    from blfmpc.pipeline.io import atomic_write_bytes

    atomic_write_bytes(path, data)
    write_checksums(path)


def write_parquet(path: Path, df, config_hash: str) -> None:
    """``df`` as Parquet at ``path`` (atomically), the config hash in the schema's metadata,
    then the chunk's checksums (`checksum_path`)."""
    write_parquet_bytes(path, parquet_bytes(df, config_hash))


def chunk_done(path: Path, config_hash: str) -> bool:
    """The chunk's file exists, is readable Parquet, carries ``config_hash`` and matches its
    checksums together with its scenarios."""
    import pyarrow.parquet as pq

    if not path.exists() or not sidecar(path).exists() or not _checksums_match(path):
        return False
    try:
        meta = pq.read_schema(path).metadata or {}
    except Exception:  # a truncated or foreign file: redo the chunk
        return False
    return meta.get(b"blfmpc_config_hash", b"").decode() == config_hash


def read_results(plan: Plan):
    """All runs of the plan as one DataFrame sorted by (scenario, arm); raises RuntimeError if a
    chunk file is missing."""
    import pandas as pd

    frames = []
    for c in range(len(plan.chunks())):
        p = plan.chunk_path(c)
        if not chunk_done(p, plan.config_hash):
            raise RuntimeError(f"chunk {c} has no result file {p}")
        frames.append(read_chunk(p))
    df = pd.concat(frames, ignore_index=True)
    return df.sort_values(["scenario", "arm"], kind="mergesort").reset_index(drop=True)


def read_chunk(path: Path):
    """One chunk's runs (its Parquet file) with their ``wall_s`` from the chunk's timing file
    (NaN when this machine did not run the chunk: a resumed or copied one may have none)."""
    import pandas as pd

    f = pd.read_parquet(path)
    try:
        w = json.loads(timing_path(path).read_text())["wall_s"]
        f["wall_s"] = w if len(w) == len(f) else math.nan
    except (OSError, ValueError, KeyError, TypeError):
        f["wall_s"] = math.nan
    return f


def chunk_hash(name: str) -> str | None:
    """The config hash in a chunk file's name (``chunk-<index>-<hash>.<suffix>``), else None."""
    parts = name.split(".", 1)[0].split("-")
    return parts[2] if len(parts) == 3 and parts[0] == "chunk" else None


def replaced_config(out_dir: Path) -> str | None:
    """The config hash of the aggregates in ``out_dir`` that this run replaces (its manifest's
    ``config_hash``), or None (no manifest, or one written before manifests recorded it)."""
    from blfmpc.pipeline.io import read_manifest

    doc = read_manifest(out_dir, missing_ok=True, corrupt_ok=True) or {}
    value = doc.get("config_hash")
    return value if isinstance(value, str) else None


def prune_stale(plan: Plan, replaced: str | None) -> tuple[int, set]:
    """Remove the chunk, sidecar, checksum and timing files of the configuration ``replaced``
    (`replaced_config`: the one whose aggregates this run replaces, so no aggregate in the
    folder comes from them any more) from the plan's folders; the files of any other
    configuration are kept: a run of it that was interrupted resumes from them, whatever ran
    in the folder since (a configuration's files carry its hash in their names). Returns
    (files removed, hashes of the other configurations kept)."""
    n, kept = 0, set()
    for folder in (plan.out_dir / "chunks", plan.out_dir / "timings"):
        for f in folder.glob("chunk-*") if folder.exists() else ():
            h = chunk_hash(f.name)
            if h == plan.config_hash:
                continue
            if replaced is not None and h == replaced:
                f.unlink()
                n += 1
            else:
                kept.add(h)
    return n, kept


def scenario_of(plan: Plan, index: int) -> dict:
    """Scenario ``index`` of the plan as its chunk ran it (from the chunk's sidecar)."""
    c = index // plan.spec.chunk_size
    return json.loads(sidecar(plan.chunk_path(c)).read_text())[index - c * plan.spec.chunk_size]


def ran_scenarios(plan: Plan):
    """Every scenario of the plan as its chunk ran it (JSON form with meta), in order, from the
    chunks' sidecars; a generator (one chunk in memory at a time: the full set has 10,000)."""
    for c in range(len(plan.chunks())):
        yield from json.loads(sidecar(plan.chunk_path(c)).read_text())
