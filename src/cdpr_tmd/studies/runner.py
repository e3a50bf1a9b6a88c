"""Chunked, checkpointed, resumable execution of many simulations.

A study is a sequence of cases identified by a *study key* (a hash of everything that
determines its results), usually given lazily (a :class:`CaseSource`: its length and
the cases of ``[lo, hi)`` on demand).  The cases are cut into chunks of
``chunk_size``, each built and packed only when it runs; each finished chunk is
written atomically to ``<checkpoint_dir>/<key>/chunk_NNNNN.<sha256>.npy``, named by
the SHA-256 of its content, key and position, which is verified when it is reused.  Rerunning with the same key loads
the finished chunks and computes only the missing ones; a different key (another
configuration, grid or package version) never sees them.  The result is the
same array whichever chunks were computed when, because each simulation is
computed independently and deterministically.

Chunks are plain arrays (:class:`~cdpr_tmd.numerics.engine.PackedBatch`), so an
``executor`` with a ``submit(fn, *args)`` method returning futures (a
``concurrent.futures`` executor, or a ``dask.distributed.Client``) can run them
elsewhere (a bounded number at a time); by default they run here, compiled, over
all cores.  Leftovers of a killed run (hidden ``.partial`` files, study folders
without a manifest) are removed when a run starts.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from cdpr_tmd import __version__
from cdpr_tmd._util import utc_now
from cdpr_tmd.fileio import atomic_write, atomic_write_text, partial_prefix, remove_stale_partials
from cdpr_tmd.model.case import Case
from cdpr_tmd.model.loads import record_digest
from cdpr_tmd.model.schedule import schedule_digest
from cdpr_tmd.numerics.engine import (
    N_OUT,
    BatchResult,
    pack_by_model,
    run_batch_rows,
    simulate_batch,
)
from cdpr_tmd.studies.memo import MEMO
from cdpr_tmd.studies.memo import enabled as memo_enabled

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


def case_key(case: Case) -> str:
    """What a study key takes of a case: its ``repr`` (every field), and the content of
    a record excitation's file (:func:`~cdpr_tmd.model.loads.record_digest`; and of a
    record frame motion's, ``base.file``), which the ``repr`` names only by its path,
    and of a TMD schedule (:func:`~cdpr_tmd.model.schedule.schedule_digest`), which it
    does not name."""
    digest = record_digest(case.excitation)
    base = record_digest(case.base)  # the frame's record ([base]) likewise
    if base:
        digest = f"{digest} base {base}"
    key = repr(case) if not digest else f"{case!r} record {digest}"
    sched = schedule_digest(case.tmd)
    return key if not sched else f"{key} schedule {case.tmd.schedule} {sched}"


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
    """How a run went: simulations in total, computed now, reused from checkpoints,
    and checkpoint chunks found corrupted (and so recomputed)."""

    n_total: int
    n_computed: int
    n_reused: int
    created: str
    n_rejected_chunks: int = 0


@runtime_checkable
class CaseSource(Protocol):
    """A lazy sequence of cases: its length, and the cases of ``[lo, hi)`` on demand.

    :func:`run_cases` builds (and packs) one chunk of cases at a time from it, so the
    memory a study needs does not grow with its number of cases (only the results do,
    ``N_OUT`` floats each).
    """

    def __len__(self) -> int: ...

    def build(self, lo: int, hi: int) -> Sequence[Case]:
        """The cases of indices ``lo <= i < hi``."""
        ...


class IndexedCases:
    """A :class:`CaseSource` of ``n`` cases given by ``case_at(i)`` for ``0 <= i < n``.

    Parameters
    ----------
    n : int
        Number of cases.
    case_at : callable
        ``case_at(i) -> Case``; called only for the indices of the chunks being run.
    """

    def __init__(self, n: int, case_at: Callable[[int], Case]) -> None:
        if n < 0:
            raise ValueError(f"the number of cases must be >= 0, got {n}")
        self._n = int(n)
        self._case_at = case_at

    def __len__(self) -> int:
        return self._n

    def build(self, lo: int, hi: int) -> list[Case]:
        if not 0 <= lo <= hi <= self._n:
            raise IndexError(f"cases [{lo}, {hi}) out of range for {self._n} cases")
        return [self._case_at(i) for i in range(lo, hi)]

    def __getitem__(self, i: int) -> Case:
        if not -self._n <= i < self._n:
            raise IndexError(i)
        return self._case_at(i % self._n if self._n else i)


class _ListCases:
    """A :class:`CaseSource` over an existing sequence of cases."""

    def __init__(self, cases: Sequence[Case]) -> None:
        self._cases = cases

    def __len__(self) -> int:
        return len(self._cases)

    def build(self, lo: int, hi: int) -> Sequence[Case]:
        return self._cases[lo:hi]


def as_case_source(cases: Sequence[Case] | CaseSource) -> CaseSource:
    """``cases`` itself if it is a :class:`CaseSource`, else a source over the sequence."""
    if isinstance(cases, CaseSource):
        return cases
    return _ListCases(cases)


#: Simulations per chunk by default (a compiled call, a checkpoint file, a Dask task).
DEFAULT_CHUNK_SIZE = 256
#: Chunks outstanding at an executor without a ``max_pending`` of its own.
DEFAULT_MAX_PENDING = 4


def _is_done(fut) -> bool:
    done = getattr(fut, "done", None)
    return bool(done()) if callable(done) else False


#: Checkpoint format: chunk files carry the SHA-256 of their content in their name.
CHECKPOINT_FORMAT = 2


def _save_npy(path: Path, arr: np.ndarray) -> None:
    with open(path, "wb") as fh:
        np.save(fh, arr, allow_pickle=False)


def _chunk_digest(key: str, i: int, lo: int, hi: int, arr: np.ndarray) -> str:
    """SHA-256 of a chunk's results, bound to its study key and position."""
    a = np.ascontiguousarray(arr)
    h = hashlib.sha256(f"{key} chunk {i} [{lo}, {hi}) {a.dtype.str} {a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def _chunk_path(folder: Path, i: int, digest: str) -> Path:
    return folder / f"chunk_{i:05d}.{digest}.npy"


def _load_chunk(folder: Path, key: str, i: int, lo: int, hi: int) -> np.ndarray | None:
    """The verified results of chunk ``i``, or None (missing, unreadable, of the wrong
    shape or not matching its checksum: then the chunk is recomputed)."""
    for p in sorted(folder.glob(f"chunk_{i:05d}.*.npy")):
        digest = p.name[len(f"chunk_{i:05d}.") : -len(".npy")]
        try:
            arr = np.load(p, allow_pickle=False)
        except (OSError, ValueError, EOFError):
            continue
        if (
            isinstance(arr, np.ndarray)
            and arr.shape == (hi - lo, N_OUT)
            and arr.dtype == np.float64
            and _chunk_digest(key, i, lo, hi, arr) == digest
        ):
            return arr
    return None


def _has_chunk_file(folder: Path, i: int) -> bool:
    return any(folder.glob(f"chunk_{i:05d}.*.npy"))


def clean_checkpoint_leftovers(checkpoint_dir: str | Path | None) -> list[Path]:
    """Remove what a killed run leaves in ``checkpoint_dir``: hidden ``.partial`` files
    and folders (of dead processes) in it and in its study folders, and study folders
    without a manifest (left by older versions, which wrote the manifest after
    creating the folder).  Returns the removed paths."""
    if checkpoint_dir is None:
        return []
    root = Path(checkpoint_dir)
    removed = remove_stale_partials(root)
    try:
        folders = [
            f
            for f in root.iterdir()
            if f.is_dir() and not f.is_symlink() and not f.name.startswith(".")
        ]
    except OSError:
        return removed
    for f in folders:
        if not (f / "manifest.json").exists():
            shutil.rmtree(f, ignore_errors=True)
            removed.append(f)
        else:
            removed += remove_stale_partials(f)
    return removed


def _create_study_folder(folder: Path, manifest: str) -> None:
    """Create ``folder`` with its manifest in one step: filled under a hidden
    ``.partial`` name, then renamed, so that no manifest-less study folder (which
    :func:`clean_checkpoint_leftovers` removes) is ever seen by a concurrent run."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(
        tempfile.mkdtemp(prefix=partial_prefix(folder.name), suffix=".partial", dir=folder.parent)
    )
    try:
        atomic_write_text(tmp / "manifest.json", manifest)
        os.rename(tmp, folder)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not (folder / "manifest.json").exists():  # not a concurrent run of the same study
            raise


def run_cases(
    cases: Sequence[Case] | CaseSource,
    *,
    key: str,
    checkpoint_dir: str | Path | None = None,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress: Callable[[int], None] | None = None,
    executor=None,
    on_chunk_done: Callable[[int], None] | None = None,
    max_pending: int | None = None,
) -> tuple[np.ndarray, RunStats]:
    """Run ``cases`` in checkpointed chunks, building and packing one chunk at a time.

    Parameters
    ----------
    cases : sequence of Case or CaseSource
        The cases; a :class:`CaseSource` (e.g. :class:`IndexedCases`) is asked only for
        the chunks that run, so the cases are never all in memory at once.
    key : str
        Study key (see :func:`study_key`); names the checkpoint folder.
    checkpoint_dir : path, optional
        Where chunk files live; None disables checkpointing.  Each chunk file carries
        the SHA-256 of its results (and of the key and its position) in its name; a
        chunk that fails the check is recomputed.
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
    max_pending : int, optional
        With an executor: at most this many chunks are submitted and not yet collected
        (bounds the packed chunks in memory; raise it to keep many workers busy).
        Default the executor's ``max_pending`` attribute if it has one (a
        :class:`~cdpr_tmd.studies.distributed.DaskExecutor`: twice the cluster's
        threads), else :data:`DEFAULT_MAX_PENDING`.  Finished chunks are collected
        in any order when the futures have ``done()``.

    Returns
    -------
    raw : ndarray, shape (len(cases), N_OUT)
    stats : RunStats
    """
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if max_pending is not None and max_pending < 1:
        raise ValueError(f"max_pending must be >= 1, got {max_pending}")
    source = as_case_source(cases)
    n = len(source)
    n_chunks = (n + chunk_size - 1) // chunk_size
    raw = np.full((n, N_OUT), np.nan)
    done = np.zeros(n_chunks, dtype=bool)
    n_rejected = 0
    created = utc_now()
    folder = None

    def bounds(i: int) -> tuple[int, int]:
        return i * chunk_size, min(n, (i + 1) * chunk_size)

    if checkpoint_dir is not None:
        clean_checkpoint_leftovers(checkpoint_dir)
        folder = Path(checkpoint_dir) / key
        manifest = folder / "manifest.json"
        meta = {"key": key, "n": n, "chunk_size": chunk_size, "format": CHECKPOINT_FORMAT}
        old = None
        if manifest.exists():
            try:
                old = json.loads(manifest.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                old = None
        if isinstance(old, dict) and all(old.get(k) == v for k, v in meta.items()):
            created = old.get("created", created)
            for i in range(n_chunks):
                if not _has_chunk_file(folder, i):
                    continue
                lo, hi = bounds(i)
                arr = _load_chunk(folder, key, i, lo, hi)
                if arr is None:
                    n_rejected += 1  # corrupted or unreadable: recompute it
                    for p in folder.glob(f"chunk_{i:05d}.*.npy"):
                        p.unlink(missing_ok=True)
                    continue
                raw[lo:hi] = arr
                done[i] = True
        else:
            if folder.exists():
                shutil.rmtree(folder)
            _create_study_folder(folder, json.dumps({**meta, "created": created}))

    n_reused = int(sum(bounds(i)[1] - bounds(i)[0] for i in np.nonzero(done)[0]))
    if progress is not None and n_reused:
        progress(n_reused)
    todo = [i for i in range(n_chunks) if not done[i]]

    def packed(i: int):
        lo, hi = bounds(i)
        return pack_by_model(source.build(lo, hi))

    def finish(i: int, arr: np.ndarray) -> None:
        # Placed by the chunk's index, whatever the order in which chunks arrive (or
        # the worker that ran them); a chunk that arrives again is not counted twice.
        if done[i]:
            return
        lo, hi = bounds(i)
        arr = np.ascontiguousarray(arr, dtype=np.float64)
        if arr.shape != (hi - lo, N_OUT):
            raise ValueError(f"chunk {i}: got results of shape {arr.shape}, expected "
                             f"{(hi - lo, N_OUT)}")  # fmt: skip
        raw[lo:hi] = arr
        done[i] = True
        if folder is not None:
            path = _chunk_path(folder, i, _chunk_digest(key, i, lo, hi, arr))
            atomic_write(path, lambda p: _save_npy(p, arr))
        if progress is not None:
            progress(hi - lo)
        if on_chunk_done is not None:
            on_chunk_done(i)

    if executor is None:
        rows = MEMO.rows if memo_enabled() else run_batch_rows
        for i in todo:
            finish(i, rows(packed(i)))
    else:
        if max_pending is None:
            max_pending = int(getattr(executor, "max_pending", DEFAULT_MAX_PENDING))
        pending: deque = deque()

        def collect(block: bool) -> None:
            # Finished chunks first, in any order (a future with ``done()``), then, if
            # ``block``, wait for the oldest one.
            for item in [it for it in pending if _is_done(it[1])]:
                pending.remove(item)
                finish(item[0], np.asarray(item[1].result()))
            if block and pending:
                j, fut = pending.popleft()
                finish(j, np.asarray(fut.result()))

        for i in todo:
            collect(block=len(pending) >= max_pending)
            pending.append((i, executor.submit(run_batch_rows, packed(i))))
        while pending:
            collect(block=True)
    missing = np.flatnonzero(~done)
    if missing.size:  # pragma: no cover - every chunk is submitted and collected
        raise RuntimeError(f"chunks {missing[:5].tolist()} of {n_chunks} never finished")
    n_computed = n - n_reused
    return raw, RunStats(n, n_computed, n_reused, created, n_rejected)


def run_batch(
    cases: Sequence[Case], *, executor=None, chunk_size: int = DEFAULT_CHUNK_SIZE,
    progress: Callable[[int], None] | None = None,
) -> BatchResult:  # fmt: skip
    """Simulate ``cases`` (one model) like :func:`~cdpr_tmd.numerics.engine.simulate_batch`,
    in chunks submitted to ``executor`` when given (no checkpoints); the results are
    the same array.  ``progress(n)`` after each chunk.  Here, the simulations this
    process has already run come from memory (:mod:`cdpr_tmd.studies.memo`; the same
    results bit for bit)."""
    if executor is None:
        if memo_enabled():
            return MEMO.simulate(cases, progress)
        return simulate_batch(cases, progress=progress)
    raw, _ = run_cases(cases, key="batch", chunk_size=chunk_size, progress=progress,
                       executor=executor)  # fmt: skip
    return BatchResult(raw)


@dataclass(frozen=True)
class Backend:
    """Where a study's batches of simulations run: here (``executor`` None, compiled
    over every core) or in chunks of ``chunk_size`` submitted to ``executor`` (e.g. a
    Dask one, :mod:`cdpr_tmd.studies.distributed`); the results are bit-identical.

    A study takes one as ``backend`` and calls ``backend(cases, progress=...)``
    wherever it would call :func:`~cdpr_tmd.numerics.engine.simulate_batch`, so the
    cluster options of every study command reach all of its simulations.
    """

    executor: object | None = None
    chunk_size: int = DEFAULT_CHUNK_SIZE
    #: Folder of the chunk checkpoints of a study that resumes (:func:`run_cases`); None:
    #: no checkpoints.
    checkpoint_dir: Path | None = None
    #: ``on_chunk_done(chunk_index)`` after each chunk is checkpointed (tests, progress).
    on_chunk_done: Callable[[int], None] | None = None
    #: ``note(message)``: how a study tells the user about their files (e.g. checkpoint
    #: chunks found corrupted and recomputed); None: say nothing.
    note: Callable[[str], None] | None = None
    #: Simulations taken from checkpoints (:meth:`account`), one entry per checkpointed
    #: run: the driver's count of what a run computed leaves them out.
    resumed: list[int] = field(default_factory=list)

    def checkpointed(self) -> dict:
        """The keyword arguments of a study function that checkpoints its chunks
        (``run_sweep``, ``run_workspace``): executor, chunk size, checkpoint folder and
        chunk callback."""
        return {
            "executor": self.executor,
            "chunk_size": self.chunk_size,
            "checkpoint_dir": self.checkpoint_dir,
            "on_chunk_done": self.on_chunk_done,
        }

    def checkpointed_run(self, study: str, fn: Callable[..., tuple], *args, **kwargs):
        """``fn(*args, **kwargs)`` with this backend's :meth:`checkpointed` keywords, for a
        function that runs its simulations in checkpointed chunks and returns
        ``(result, RunStats)`` (``run_sweep``, ``run_workspace``, :func:`run_cases`);
        its stats are accounted to ``study`` (:meth:`account`) and its result returned."""
        result, stats = fn(*args, **kwargs, **self.checkpointed())
        self.account(stats, study)
        return result

    def account(self, stats: RunStats, study: str) -> None:
        """Record the simulations a checkpointed run of ``study`` took from its
        checkpoints (``resumed``), and say (through ``note``) how many checkpoint chunks
        failed verification and were recomputed, if any."""
        self.resumed.append(stats.n_reused)
        if stats.n_rejected_chunks and self.note is not None:
            self.note(
                f"{stats.n_rejected_chunks} checkpoint chunk(s) of {study} in "
                f"{self.checkpoint_dir} failed verification (corrupted) and were recomputed"
            )

    def __call__(
        self, cases: Sequence[Case], progress: Callable[[int], None] | None = None
    ) -> BatchResult:
        """Simulate ``cases`` (:func:`run_batch`); ``progress(n)`` after each chunk."""
        return run_batch(
            cases, executor=self.executor, chunk_size=self.chunk_size, progress=progress
        )

    def map(self, fn: Callable[[list[Case]], np.ndarray], cases: Sequence[Case]) -> np.ndarray:
        """``fn(cases)`` (one value, or one row, per case: e.g. the rms of each
        response), here, or on the executor in chunks of ``chunk_size`` (one task each,
        submitted together; ``fn`` pickled by reference), concatenated in order along
        the first axis: shape (len(cases), ...)."""
        cases = list(cases)
        if self.executor is None:
            return np.asarray(fn(cases), dtype=float)
        size = max(1, int(self.chunk_size))
        futures = [self.executor.submit(fn, cases[i : i + size])
                   for i in range(0, len(cases), size)]  # fmt: skip
        if not futures:
            return np.zeros(0)
        return np.concatenate([np.asarray(f.result(), dtype=float) for f in futures])


#: Run here, compiled over every core.
LOCAL = Backend()


def clear_checkpoints(checkpoint_dir: str | Path | None, key: str) -> None:
    """Remove a study's checkpoint folder once its final file is written."""
    if checkpoint_dir is None:
        return
    folder = Path(checkpoint_dir) / key
    if folder.exists():
        shutil.rmtree(folder)
