"""Chunked, checkpointed, resumable execution of many simulations.

A study is a list of cases identified by a *study key* (a hash of everything that
determines its results).  The cases are packed once and cut into chunks of
``chunk_size``; each finished chunk is written atomically to
``<checkpoint_dir>/<key>/chunk_NNNNN.npy``.  Rerunning with the same key loads
the finished chunks and computes only the missing ones; a different key (another
configuration, grid or package version) never sees them.  The result is the
same array whichever chunks were computed when, because each simulation is
computed independently and deterministically.

Chunks are plain arrays (:class:`~cdpr_tmd.engine.PackedBatch`), so an
``executor`` with a ``submit(fn, *args)`` method returning futures (a
``concurrent.futures`` executor, or a ``dask.distributed.Client``) can run them
elsewhere; by default they run here, compiled, over all cores.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdpr_tmd import __version__
from cdpr_tmd._util import utc_now
from cdpr_tmd.fileio import atomic_write, atomic_write_text
from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import N_OUT, pack, run_packed

#: Bumped whenever the meaning of stored results changes.
ENGINE_FORMAT = 1


def _engine_fingerprint() -> str:
    """Hash of every source file of the model and the numerics (``model/`` and
    ``numerics/``, recursively, generated kernels included): any change to the physics
    or the engine never reuses old results."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for folder in ("model", "numerics"):
        for f in sorted((root / folder).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()


ENGINE_FINGERPRINT = _engine_fingerprint()


def study_key(*parts) -> str:
    """A short, stable hash of the given strings / arrays / numbers (arrays with their
    shape, so that two grids can never share a key), the package version and the
    engine's source."""
    h = hashlib.sha256()
    h.update(f"cdpr-tmd {__version__} format {ENGINE_FORMAT} {ENGINE_FINGERPRINT}".encode())
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p, dtype=float)
            h.update(f"array{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(f"{type(p).__name__}:{p!r}".encode())
        h.update(b"\x00")
    return h.hexdigest()[:20]


@dataclass(frozen=True)
class RunStats:
    """How a run went: simulations in total, computed now, reused from checkpoints."""

    n_total: int
    n_computed: int
    n_reused: int
    created: str


def _save_npy(path: Path, arr: np.ndarray) -> None:
    with open(path, "wb") as fh:
        np.save(fh, arr, allow_pickle=False)


def _chunk_path(folder: Path, i: int) -> Path:
    return folder / f"chunk_{i:05d}.npy"


def run_cases(
    cases: Sequence[Case],
    *,
    key: str,
    checkpoint_dir: str | Path | None = None,
    chunk_size: int = 128,
    progress: Callable[[int], None] | None = None,
    executor=None,
    on_chunk_done: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, RunStats]:
    """Run ``cases`` in checkpointed chunks.

    Parameters
    ----------
    cases : sequence of Case
    key : str
        Study key (see :func:`study_key`); names the checkpoint folder.
    checkpoint_dir : path, optional
        Where chunk files live; None disables checkpointing.
    chunk_size : int
        Simulations per chunk (and per compiled call).
    progress : callable, optional
        ``progress(n)`` after n more simulations are done (also for reused ones).
    executor : optional
        Object with ``submit(fn, *args) -> future``; chunks are submitted to it (a
        ``dask.distributed.Client``, a process pool, or a thread pool with one worker:
        numba's parallel kernels must not be entered from two threads at once).
    on_chunk_done : callable, optional
        ``on_chunk_done(chunk_index)`` after each chunk is saved (used by tests to
        interrupt a run).

    Returns
    -------
    raw : ndarray, shape (len(cases), N_OUT)
    stats : RunStats
    """
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    n = len(cases)
    n_chunks = (n + chunk_size - 1) // chunk_size
    raw = np.full((n, N_OUT), np.nan)
    done = np.zeros(n_chunks, dtype=bool)
    created = utc_now()
    folder = None
    if checkpoint_dir is not None:
        folder = Path(checkpoint_dir) / key
        manifest = folder / "manifest.json"
        meta = {"key": key, "n": n, "chunk_size": chunk_size}
        old = None
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
        if old is not None and all(old.get(k) == v for k, v in meta.items()):
            created = old.get("created", created)
            for i in range(n_chunks):
                p = _chunk_path(folder, i)
                if not p.exists():
                    continue
                lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
                try:
                    arr = np.load(p, allow_pickle=False)
                except (OSError, ValueError):
                    continue  # unreadable chunk: recompute it
                if arr.shape == (hi - lo, N_OUT):
                    raw[lo:hi] = arr
                    done[i] = True
        else:
            if folder.exists():
                shutil.rmtree(folder)
            folder.mkdir(parents=True, exist_ok=True)
            atomic_write_text(manifest, json.dumps({**meta, "created": created}))

    n_reused = int(sum(min(n, (i + 1) * chunk_size) - i * chunk_size for i in np.nonzero(done)[0]))
    if progress is not None and n_reused:
        progress(n_reused)
    todo = [i for i in range(n_chunks) if not done[i]]
    packed = pack(cases) if todo else None

    def finish(i: int, arr: np.ndarray) -> None:
        lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
        raw[lo:hi] = arr
        if folder is not None:
            atomic_write(_chunk_path(folder, i), lambda p: _save_npy(p, arr))
        if progress is not None:
            progress(hi - lo)
        if on_chunk_done is not None:
            on_chunk_done(i)

    if executor is None:
        for i in todo:
            lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
            finish(i, run_packed(packed.take(slice(lo, hi))))
    else:
        futures = {}
        for i in todo:
            lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
            futures[i] = executor.submit(run_packed, packed.take(slice(lo, hi)))
        for i in todo:
            finish(i, np.asarray(futures[i].result()))
    n_computed = n - n_reused
    return raw, RunStats(n, n_computed, n_reused, created)


def clear_checkpoints(checkpoint_dir: str | Path | None, key: str) -> None:
    """Remove a study's checkpoint folder once its final file is written."""
    if checkpoint_dir is None:
        return
    folder = Path(checkpoint_dir) / key
    if folder.exists():
        shutil.rmtree(folder)
