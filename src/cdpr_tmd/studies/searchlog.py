"""Resumable searches: a per-batch checkpoint of a deterministic, batch-evaluated search
(``optimize``'s differential evolution, polish and Pareto front; ``calibrate``'s Sobol
samples, differential evolutions and refinements).

Such a search is a sequence of batches, each the simulation of a population whose
points follow from the seed and the results of the batches before it.  A
:class:`SearchLog` saves each batch's results as it finishes (atomically, named by the
SHA-256 of the study key, the batch's position, its input points and its results) in
``<checkpoint_dir>/<key>/``.  A rerun with the same key runs the same search from the
start: every batch whose input points equal the saved ones takes the saved results
instead of simulating, so the search retraces the interrupted run step by step (the
random generators included, since they see the same results) and simulates only from
where it stopped.  The result is bit-identical to an uninterrupted run's.  A changed
configuration has another key and starts afresh; a corrupted or foreign batch file is
recomputed.  The folder is made and cleaned like the studies' chunk checkpoints
(:mod:`cdpr_tmd.studies.runner`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cdpr_tmd._util import utc_now
from cdpr_tmd.fileio import OutputPathError, atomic_write
from cdpr_tmd.studies.runner import (
    _create_study_folder,
    _save_npy,
    clean_checkpoint_leftovers,
    clear_checkpoints,
)

#: Format of the batch files (bumped if their meaning changes).
SEARCH_LOG_FORMAT = 1


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p)
        h.update(b"\x00")
    return h.hexdigest()


def _array_bytes(a: np.ndarray) -> bytes:
    a = np.ascontiguousarray(a, dtype=np.float64)
    return f"{a.shape}".encode() + a.tobytes()


class SearchLog:
    """The per-batch checkpoint of one search run.

    Parameters
    ----------
    checkpoint_dir : path or None
        The folder of the checkpoints (``<out>/.checkpoints``); None: nothing is saved
        (every batch is computed).
    key : str
        The study key (:func:`~cdpr_tmd.studies.runner.study_key` of everything that
        determines the results); names the folder.
    on_batch : callable, optional
        ``on_batch(i)`` after batch ``i`` is saved or reused (tests interrupt a run
        with it).

    Attributes
    ----------
    created : str
        When the search was first started (UTC, ISO 8601), kept across resumes.
    n_reused, n_computed : int
        Batches taken from the checkpoint / simulated in this run.
    """

    def __init__(
        self,
        checkpoint_dir: str | Path | None,
        key: str,
        on_batch: Callable[[int], None] | None = None,
    ) -> None:
        self.key = key
        self.on_batch = on_batch
        self.n_reused = 0
        self.n_computed = 0
        self._i = 0
        self.created = utc_now()
        self.checkpoint_dir = None if checkpoint_dir is None else Path(checkpoint_dir)
        self.folder: Path | None = None
        if self.checkpoint_dir is None:
            return
        clean_checkpoint_leftovers(self.checkpoint_dir)
        folder = self.checkpoint_dir / key
        meta = {"key": key, "kind": "search", "format": SEARCH_LOG_FORMAT}
        old = None
        try:
            old = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = None
        if isinstance(old, dict) and all(old.get(k) == v for k, v in meta.items()):
            self.created = str(old.get("created", self.created))
        else:
            clear_checkpoints(self.checkpoint_dir, key)
            _create_study_folder(folder, json.dumps({**meta, "created": self.created}))
        self.folder = folder

    def __call__(self, points: np.ndarray, compute: Callable[[], np.ndarray]) -> np.ndarray:
        """The results of the next batch: saved ones if this batch (its position and
        input ``points``) was run before, else ``compute()``'s (a float array), saved.

        Parameters
        ----------
        points : ndarray
            What determines the batch (e.g. the population, shape (n, d)).
        compute : callable
            ``compute() -> ndarray`` of float64 (e.g. the raw results of
            :func:`~cdpr_tmd.numerics.engine.simulate_batch`, shape (m, N_OUT)).
        """
        i = self._i
        self._i += 1
        out = None
        if self.folder is not None:
            head = _digest(self.key.encode(), f"batch {i}".encode(), _array_bytes(points))
            out = self._load(i, head)
        if out is None:
            out = np.ascontiguousarray(compute(), dtype=np.float64)
            self.n_computed += 1
            if self.folder is not None:
                name = f"batch_{i:05d}.{head[:32]}.{_digest(head.encode(), _array_bytes(out))}.npy"
                try:
                    atomic_write(self.folder / name, lambda p: _save_npy(p, out))
                except OutputPathError:
                    if (self.folder / "manifest.json").exists():
                        raise
                    # A concurrent run of the same search finished and removed the
                    # folder: go on without checkpoints.
                    self.folder = None
        else:
            self.n_reused += 1
        if self.on_batch is not None:
            self.on_batch(i)
        return out

    def _load(self, i: int, head: str) -> np.ndarray | None:
        for p in sorted(self.folder.glob(f"batch_{i:05d}.{head[:32]}.*.npy")):
            digest = p.name.split(".")[2]
            try:
                arr = np.load(p, allow_pickle=False)
            except (OSError, ValueError, EOFError):
                arr = None
            if (
                isinstance(arr, np.ndarray)
                and arr.dtype == np.float64
                and _digest(head.encode(), _array_bytes(arr)) == digest
            ):
                return arr
            p.unlink(missing_ok=True)  # corrupted: recomputed
        return None

    def clear(self) -> None:
        """Remove the checkpoint once the search's results file is written."""
        if self.checkpoint_dir is not None:
            clear_checkpoints(self.checkpoint_dir, self.key)


def no_log() -> SearchLog:
    """A log that saves nothing (every batch computed)."""
    return SearchLog(None, "")
