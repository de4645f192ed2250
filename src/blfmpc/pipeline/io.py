"""Atomic output: every file is written to a temporary sibling and renamed into place, so an
interrupted run never leaves a half-written file where a good one was; a table's files are
staged and committed together with a manifest (`TableWriter`, `verify_outputs`),
and `load_metrics` reads a metrics file back with one-line errors."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from blfmpc.pipeline.paths import shown as _show   # printed paths: relative under the working directory, else absolute


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _tmp_sibling(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600 files; give the usual mode
    os.close(fd)
    return Path(name)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to a temporary sibling and rename it onto ``path``; inside
    `staged_outputs` (in this process or a worker it started) a file under the staged
    folder goes to its staging directory instead, for the commit to move into place."""
    path = Path(path)
    staged = _staged_path(path)
    if staged is not None:
        path.parent.mkdir(parents=True, exist_ok=True)   # a writer may put its own temporary beside it
        path = staged
    tmp = _tmp_sibling(path)
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def _clean(obj: Any) -> Any:
    """JSON-ready copy: non-finite floats become None, tuples lists, numpy scalars Python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dumps_json(obj: Any) -> str:
    """Deterministic JSON: sorted keys, two-space indent, trailing newline."""
    return json.dumps(_clean(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    atomic_write_text(path, dumps_json(obj))


def save_figure(fig, path_without_suffix: str | os.PathLike, formats=("png", "pdf"), dpi: int = 150) -> list[str]:
    """Save a matplotlib figure atomically in each format with reproducible metadata."""
    base = Path(path_without_suffix)
    written = []
    for fmt, data in _figure_bytes(fig, formats, dpi):
        out = base.with_suffix(f".{fmt}")
        atomic_write_bytes(out, data)
        written.append(str(out))
    return written

# ----------------------------------------------------------------------------------------
# Transactional table outputs: stage every file, commit in one step that SIGINT/SIGTERM cannot
# split, write a manifest (sha256 of every file) last; verify_outputs detects a mix that only
# SIGKILL (or a power cut) can leave.
# ----------------------------------------------------------------------------------------
MANIFEST = "manifest.json"
PENDING = ".commit-pending"
STAGING = ".staging"
LOCK = ".lock"


class OutputError(RuntimeError):
    """A table's outputs are inconsistent, corrupt or cannot be written; one-line message."""


class LockBusy(OutputError):
    """Another run holds the table's lock."""


def sha256_file(path: str | os.PathLike) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _norm(path) -> Path:
    """Absolute and without ``..`` segments (symbolic links are not followed)."""
    return Path(os.path.normpath(Path(path).absolute()))


def _rel_to(path: Path, base: Path) -> str:
    return os.path.relpath(Path(path).absolute(), Path(base).absolute())


class TableWriter:
    """Collect a table's files (``add_bytes``/``add_text``/``add_json``) in
    ``<table_dir>/.staging/`` and move them into place with `commit`.

    The commit, with SIGINT and SIGTERM blocked: (1) the new manifest is written to
    ``.commit-pending``; (2) every staged file is renamed onto its destination; (3) files of the
    table directory that the previous manifest listed (and trajectory CSVs) that this run did not
    write are removed; (4) ``manifest.json`` is written; (5) ``.commit-pending`` is removed.
    SIGKILL between (1) and (5) leaves ``.commit-pending`` and files that disagree with
    ``manifest.json``: `verify_outputs` reports it. Nothing outside the staging
    directory is touched before the commit; `discard` (or leaving the ``with`` block by an
    exception) removes the staging directory."""

    def __init__(self, table_dir: str | os.PathLike, meta: dict | None = None, stale_globs=("runs/*.csv",)):
        self.table_dir = Path(table_dir)
        self.staging = self.table_dir / STAGING
        self.meta = dict(meta or {})
        self.stale_globs = tuple(stale_globs)
        self._files: dict[Path, tuple[Path, str]] = {}  # destination -> (staged file, sha256)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.discard()
        return False

    def add_bytes(self, dest: str | os.PathLike, data: bytes) -> None:
        import hashlib

        dest = _norm(dest)
        if dest in self._files:
            raise OutputError(f"{dest}: written twice in one table")
        if dest.name in (MANIFEST, PENDING) and dest.parent == self.table_dir.absolute():
            raise OutputError(f"{dest}: reserved name")
        self.staging.mkdir(parents=True, exist_ok=True)
        staged = self.staging / f"{len(self._files):05d}-{dest.name}"
        with open(staged, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(staged, 0o666 & ~_umask())
        self._files[dest] = (staged, hashlib.sha256(data).hexdigest())

    def add_text(self, dest, text: str) -> None:
        self.add_bytes(dest, text.encode("utf-8"))

    def add_json(self, dest, obj: Any) -> None:
        self.add_text(dest, dumps_json(obj))

    def add_figure(self, fig, path_without_suffix, formats=("png", "pdf"), dpi: int = 150) -> list[Path]:
        """Stage a matplotlib figure in each format (reproducible metadata, as save_figure)."""
        base = Path(path_without_suffix)
        out = []
        for fmt, data in _figure_bytes(fig, formats, dpi):
            self.add_bytes(base.with_suffix(f".{fmt}"), data)
            out.append(base.with_suffix(f".{fmt}"))
        return out

    def manifest(self) -> dict:
        files = {_rel_to(dest, self.table_dir): digest for dest, (_, digest) in self._files.items()}
        return {**self.meta, "files": dict(sorted(files.items()))}

    def _stale(self, previous: dict | None) -> list[Path]:
        new = set(self._files)
        old = []
        if previous:
            for rel in previous.get("files", {}):
                p = _norm(self.table_dir / rel)
                if _norm(self.table_dir) in p.parents:  # only inside the table's own directory
                    old.append(p)
        for pattern in self.stale_globs:
            old += [_norm(p) for p in self.table_dir.glob(pattern)]
        return sorted({p for p in old if p not in new and p.exists()})

    def commit(self) -> dict:
        """Move every staged file into place (see the class doc); returns the manifest."""
        from blfmpc.pipeline import guard

        doc = self.manifest()
        previous = read_manifest(self.table_dir, missing_ok=True, corrupt_ok=True)
        self._make_dirs()  # an unwritable destination fails here, before anything is replaced
        with guard.signals_blocked():
            atomic_write_json(self.table_dir / PENDING, doc)
            for i, (dest, (staged, _)) in enumerate(self._files.items()):
                try:
                    os.replace(staged, dest)
                except OSError as exc:
                    if exc.errno != 18:  # EXDEV: another file system; copy to a sibling, rename
                        raise
                    atomic_write_bytes(dest, staged.read_bytes())
                if i == 0:
                    guard.checkpoint("commit")
            for stale in self._stale(previous):
                stale.unlink()
            atomic_write_json(self.table_dir / MANIFEST, doc)
            (self.table_dir / PENDING).unlink()
            self.discard()
            guard.mark_committed(_show(self.table_dir))  # before a blocked signal is delivered
        return doc

    def _make_dirs(self) -> None:
        """Create every destination directory; on failure remove the ones created and re-raise."""
        created: list[Path] = []
        try:
            for parent in sorted({dest.parent for dest in self._files} | {_norm(self.table_dir)}):
                missing = [d for d in (parent, *parent.parents) if not d.exists()]
                for d in reversed(missing):
                    d.mkdir()
                    created.append(d)
                if not os.access(parent, os.W_OK):
                    raise PermissionError(13, "Permission denied", str(parent))
        except OSError:
            for d in reversed(created):
                try:
                    d.rmdir()
                except OSError:
                    pass
            raise

    def discard(self) -> None:
        import shutil

        shutil.rmtree(self.staging, ignore_errors=True)


def _figure_bytes(fig, formats, dpi):
    import io

    for fmt in formats:
        buf = io.BytesIO()
        meta = {"png": {"Software": None}, "pdf": {"CreationDate": None, "ModDate": None, "Producer": None},
                "svg": {"Date": None}}.get(fmt, {})
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=meta, bbox_inches="tight")
        yield fmt, buf.getvalue()


def load_json(path: str | os.PathLike, kind: str = "JSON") -> Any:
    """Read a JSON file; a missing, unreadable, truncated or corrupt file raises OutputError with
    one line naming it."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise OutputError(f"{_show(path)}: missing") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise OutputError(f"{_show(path)}: cannot read ({type(exc).__name__}: {exc})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise OutputError(f"{_show(path)}: corrupt or truncated {kind} (line {exc.lineno}, column {exc.colno}: "
                          f"{exc.msg})") from None


def read_manifest(table_dir, missing_ok=False, corrupt_ok=False) -> dict | None:
    path = Path(table_dir) / MANIFEST
    if not path.exists():
        if missing_ok:
            return None
        raise OutputError(f"{_show(path)}: missing")
    try:
        doc = load_json(path, "manifest")
        if not isinstance(doc, dict) or not isinstance(doc.get("files"), dict):
            raise OutputError(f"{_show(path)}: not a manifest (no 'files' mapping)")
        return doc
    except OutputError:
        if corrupt_ok:
            return None
        raise


def verify_outputs(table_dir: str | os.PathLike, tolerate_missing=("",)) -> str | None:
    """None when ``table_dir``'s files agree with its manifest (or it has no manifest: outputs
    written before manifests existed); else one line naming the first file that does not.
    A listed file that is missing (under a prefix of ``tolerate_missing``; by default any) is not
    a mix -- DVC removes a stage's outputs before it reruns, trajectories may not be pulled --
    unless a commit was killed midway (``.commit-pending``), which is always reported."""
    table_dir = Path(table_dir)
    pending = table_dir / PENDING
    if pending.exists():
        try:
            doc = read_manifest(table_dir, missing_ok=True)
            new = load_json(pending, "manifest")
        except OutputError as exc:
            return f"{_show(pending)}: a commit was killed or failed midway ({exc})"
        for rel in sorted(new.get("files", {})):
            p = table_dir / rel
            if not p.exists() or sha256_file(p) != new["files"][rel]:
                return (f"{_show(p)}: left from the previous run by a commit that was killed or failed midway "
                        f"({_show(pending)} exists); rerun the table")
        return (f"{_show(table_dir / MANIFEST)}: left from the previous run by a commit that was killed or failed "
                f"midway; rerun the table")
    try:
        doc = read_manifest(table_dir, missing_ok=True)
    except OutputError as exc:
        return str(exc)
    if doc is None:
        return None
    for rel, digest in sorted(doc["files"].items()):
        p = table_dir / rel
        if not p.exists():
            if rel.startswith(tuple(tolerate_missing)):
                continue
            return f"{_show(p)}: listed in {_show(table_dir / MANIFEST)} but missing"
        if sha256_file(p) != digest:
            return f"{_show(p)}: does not match {_show(table_dir / MANIFEST)} (sha256); the outputs mix two runs"
    listed = {_norm(table_dir / rel) for rel in doc["files"]}
    for p in sorted(table_dir.glob("runs/*.csv")):
        if _norm(p) not in listed:
            return f"{_show(p)}: not listed in {_show(table_dir / MANIFEST)}; the outputs mix two runs"
    return None


def load_metrics(path: str | os.PathLike) -> dict:
    """A table's ``metrics.json`` after checking it: readable, valid JSON, a mapping with a
    ``runs`` mapping, and its directory consistent with its manifest. Raises OutputError."""
    path = Path(path)
    problem = verify_outputs(path.parent)
    if problem:
        raise OutputError(problem)
    doc = load_json(path, "metrics file")
    if not isinstance(doc, dict) or not isinstance(doc.get("runs", {}), dict):
        raise OutputError(f"{_show(path)}: not a metrics file (expected a mapping with a 'runs' mapping)")
    return doc


STAGE_ENV = "BLFMPC_STAGED_OUT"
"""The folder whose writes `staged_outputs` stages (an environment variable, so a pool
worker started inside the block stages its files too)."""
UNSTAGED = ("chunks", "timings", "submitit")
"""Subfolders of a benchmark's ``out_dir`` written as they finish (resume), never staged."""


def _staged_path(path: Path) -> Path | None:
    root = os.environ.get(STAGE_ENV)
    if not root:
        return None
    r, p = _norm(root), _norm(path)
    if r not in p.parents:
        return None
    rel = p.relative_to(r)
    if rel.parts[0] in UNSTAGED or rel.parts[0] in (STAGING, MANIFEST, PENDING, LOCK):
        return None
    if not (r / STAGING).is_dir():   # committed or discarded: a pool worker reused later writes in place
        return None
    return r / STAGING / rel


class staged_outputs:
    """``with staged_outputs(out_dir, meta):`` every file written by `atomic_write_bytes`
    (and so ``atomic_write_json``/``_text``, ``save_figure``) under ``out_dir`` -- outside its
    `UNSTAGED` subfolders -- in this process or in a pool worker started inside the block
    goes to ``<out_dir>/.staging/``; leaving the block normally commits them all at once as
    `TableWriter.commit` does (signals blocked, manifest last; files of the previous
    manifest and ``stale_globs`` matches this run did not write are removed); leaving it by an
    exception (an error, SIGINT/SIGTERM, a full disk) discards the staging directory and leaves
    the previous outputs as they were. The benchmark's aggregation step is one such block."""

    def __init__(self, out_dir: str | os.PathLike, meta: dict | None = None, stale_globs=()):
        self.out_dir = Path(out_dir)
        self.meta = dict(meta or {})
        self.stale_globs = tuple(stale_globs)
        self._prev = None

    def __enter__(self):
        import shutil

        shutil.rmtree(self.out_dir / STAGING, ignore_errors=True)   # left by a killed run
        (self.out_dir / STAGING).mkdir(parents=True)
        self._prev = os.environ.get(STAGE_ENV)
        os.environ[STAGE_ENV] = str(_norm(self.out_dir))
        return self

    def _restore(self) -> None:
        if self._prev is None:
            os.environ.pop(STAGE_ENV, None)
        else:
            os.environ[STAGE_ENV] = self._prev

    def __exit__(self, exc_type, exc, tb):
        self._restore()
        writer = TableWriter(self.out_dir, self.meta, self.stale_globs)
        if exc_type is not None:
            writer.discard()
            return False
        staging = self.out_dir / STAGING
        for f in sorted(staging.rglob("*")) if staging.exists() else ():
            if f.is_file() and not f.name.endswith(".tmp"):
                writer._files[_norm(self.out_dir / f.relative_to(staging))] = (f, sha256_file(f))
        writer.commit()
        return False


class table_lock:
    """``with table_lock(table_dir):`` holds ``fcntl.flock`` on ``<table_dir>/.lock``; a second
    run of the same table fails fast with `LockBusy`."""

    def __init__(self, table_dir: str | os.PathLike):
        self.path = Path(table_dir) / LOCK
        self.fd = None

    def __enter__(self):
        import fcntl

        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = None
            raise LockBusy(f"{_show(self.path)}: another run of this table is writing it; wait for it "
                           f"to finish or set another experiment.name") from None
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            os.close(self.fd)  # closing releases the flock
            self.fd = None
        return False


def write_set(path: str | Path, defaults: Mapping, scenarios: Iterable[Mapping]) -> None:
    """Write a scenario set atomically as JSON (the document of
    `blfmpc.geometry.scenarios.set_document`, which `blfmpc.geometry.scenarios.load_set` reads back)."""
    from blfmpc.geometry.scenarios import set_document

    atomic_write_json(path, set_document(defaults, scenarios))


BOOKKEEPING = (LOCK, STAGING, PENDING)
"""Files a writer leaves in its output folder besides its outputs (an interrupted first run
leaves these alone)."""
CHECKOUT_FOLDERS = ("src", "tests", "conf", "docs", "experiments", ".git", ".dvc")
"""Folders of a checkout's root that hold its sources: no output folder lies in one."""


def _manifest_owner(folder: Path) -> dict | None:
    """What ``folder/manifest.json`` says wrote the folder: None when there is none, ``{}`` when it
    names no writer, else ``{"experiment": ...}`` or ``{"benchmark": ...}``; an unreadable or
    corrupt one is ``{"corrupt": True}`` (a writer's own, to be replaced: verify_outputs names it)."""
    m = folder / MANIFEST
    if not m.is_file():
        return None
    try:
        doc = json.loads(m.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"corrupt": True}
    if not isinstance(doc, dict):
        return {"corrupt": True}
    return {k: doc[k] for k in ("experiment", "benchmark") if k in doc}


def _writer(found: dict) -> str:
    """A manifest's writer (`_manifest_owner`) as the refusals name it: ``experiment 'table4'``."""
    return ", ".join(f"{k} {v!r}" for k, v in found.items()) or "an unknown writer"


def _owned_by(found: dict, owner: dict) -> bool:
    """The manifest's writer ``found`` is ``owner`` (a None value in ``owner``: any of that kind)."""
    return all(k in found and (v is None or found[k] == v) for k, v in owner.items())


def refuse_checkout_folder(key: str, value, folder: str | os.PathLike, protected=CHECKOUT_FOLDERS) -> Path:
    """``folder`` resolved, unless it is the file system root, lies under a ``.git`` or is (or
    lies in) a folder of ``protected`` at the root of a checkout: ConfigError naming ``key``."""
    from blfmpc.errors import ConfigError
    from blfmpc.pipeline.paths import is_checkout

    real = Path(os.path.realpath(folder))
    if real == Path(real.anchor):
        raise ConfigError(key, value, "is the file system root; give a folder of its own")
    for d in (real, *real.parents):
        if d.name == ".git" or (d.name in protected and is_checkout(d.parent)):
            raise ConfigError(key, value, f"lies in {d}, a checkout's own folder (sources, configs, history or "
                                          f"committed figures); choose another folder")
        if d.exists() and not d.is_dir():   # found now, not when the first file is written after the run
            raise ConfigError(key, value, f"{d} is a file, not a folder; choose a folder")
        if is_checkout(d):   # the nearest checkout decides: `dvc exp run --temp` runs one inside .dvc/tmp/exps/
            break
    return real


def refuse_writer_folder(key: str, value, folder: str | os.PathLike, owner: dict) -> Path:
    """`refuse_checkout_folder`, and refused too when ``folder`` is, or lies in, the output
    folder of another writer than ``owner`` (a manifest.json there or above recording another
    table or a benchmark): for a folder that several writers share and none claims, such as the
    tables' figures folder (a table may keep its figures in its own folder: ``+exp=rotated``)."""
    from blfmpc.errors import ConfigError

    real = refuse_checkout_folder(key, value, folder)
    for d in (real, *real.parents):
        found = _manifest_owner(d)
        if found and "corrupt" not in found and not _owned_by(found, owner):
            raise ConfigError(key, value, f"lies in the output folder of the {_writer(found)} ({d / MANIFEST}); "
                                          "choose a folder of its own")
    return real


def claim_output_folder(key: str, value, folder: str | os.PathLike, owner: dict, own_names=(),
                        protected=CHECKOUT_FOLDERS, recognise=None) -> Path:
    """``folder`` (absolute, normalised) when a writer whose manifest records ``owner`` (e.g.
    ``{"experiment": "table4"}`` or ``{"benchmark": None}``: any benchmark) may write into it;
    else ConfigError naming ``key`` and ``value``. Refused: the file system root; a folder in
    ``protected`` (or under one) at the root of a checkout, or under any ``.git``; a folder
    inside another writer's output folder (a manifest.json of a table or benchmark above it);
    an existing folder that is not the writer's own -- its manifest.json records another
    owner, or it has none and holds anything but `BOOKKEEPING` and ``own_names`` (the names the
    writer itself writes: an interrupted first run's chunks, a table written before manifests
    existed) and ``recognise(folder)`` (when given) does not say it is the writer's (outputs the
    library API wrote without a manifest). Reads only; creates nothing."""
    from blfmpc.errors import ConfigError

    real = refuse_checkout_folder(key, value, folder, protected)
    for d in real.parents:
        above = _manifest_owner(d)
        if above and "corrupt" not in above:
            raise ConfigError(key, value, f"lies inside the output folder of the {_writer(above)} ({d / MANIFEST}); "
                                          "choose a folder of its own")
    if not real.is_dir():
        return real
    mine = _manifest_owner(real)
    if mine is not None:
        if "corrupt" in mine or mine and _owned_by(mine, owner):
            return real
        raise ConfigError(key, value, f"is the output folder of the {_writer(mine)} ({real / MANIFEST}); "
                                      "choose another folder")
    foreign = sorted(p.name for p in real.iterdir() if p.name not in (*BOOKKEEPING, *own_names))
    if foreign and not (recognise is not None and recognise(real)):
        raise ConfigError(key, value, f"holds files this run did not write ({', '.join(foreign[:3])}"
                                      f"{', ...' if len(foreign) > 3 else ''}) and no {MANIFEST}; give an empty "
                                      "or new folder")
    return real
