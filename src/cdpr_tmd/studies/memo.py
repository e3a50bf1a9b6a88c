"""Identical simulations computed once per process: the studies' batches (through
:func:`cdpr_tmd.studies.runner.run_batch` and :func:`~cdpr_tmd.studies.runner.run_cases`
when they run here) take the result of a simulation this process has already run from
memory instead of running it again.

Why it is exact: a simulation's result is a function of its packed inputs alone (its
row of every array of :class:`~cdpr_tmd.numerics.packing.PackedBatch`, and the force
tables it reads), bit for bit, whatever the simulations beside it, the lane count or
the thread (``tests/contract/test_lane_widths.py``, ``tests/unit/test_memo.py``).  The key of a
simulation is the SHA-256 of its model's kind, of the batch's shared force tables and
of the bytes of its row; a hit returns the stored row of results and final state.

Why it pays (measured on the built-in ``reproduce``, one process): 26 785 of the 66 489
simulations its studies' batches ask for repeat one run before them: an optimiser's population revisiting a
design, the polish around the best one, ``adaptive`` retuning at the poses ``tmds``
tuned at, ``loads`` and ``uncertainty`` comparing against the optimisation of the
paper's section.

Memory: at most :data:`MAX_ENTRIES` simulations (about 340 bytes each for the paper's
model, measured with ``tracemalloc``: about 70 MB when full); when full it starts
again empty (the built-in ``reproduce`` holds about 40 000).  ``CDPR_TMD_MEMO=0`` in the environment turns it off (each batch
then runs whole, as :func:`~cdpr_tmd.numerics.engine.simulate_batch` does).  The
engine's own functions (``simulate_batch``, ``run_packed``, which the benchmarks time)
never use it.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Callable, Sequence

import numpy as np

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.numerics.engine import (
    N_OUT,
    BatchResult,
    PackedBatch,
    SplitBatch,
    run_packed,
    simulate_batch,
    simulate_cases,
)
from cdpr_tmd.numerics.packing import ARRAY_FIELDS, SHARED_FIELDS

#: Most simulations held; past it the memo starts again empty.
MAX_ENTRIES = 200_000
#: Simulations per compiled call of the ones not held (as ``simulate_batch``'s default).
CHUNK = 4096


def enabled() -> bool:
    """False when ``CDPR_TMD_MEMO`` is ``0`` (or ``false`` / ``no`` / ``off``)."""
    return os.environ.get("CDPR_TMD_MEMO", "1").strip().lower() not in ("0", "false", "no", "off")


def row_keys(batch: PackedBatch) -> list[bytes]:
    """One key per simulation of ``batch`` (32 bytes): SHA-256 of the model's kind, the
    batch's shared force tables and the simulation's row of every other array."""
    n = len(batch)
    head = hashlib.sha256(batch.kind.encode())
    for f in SHARED_FIELDS:
        a = np.ascontiguousarray(getattr(batch, f))
        head.update(f"{f} {a.dtype.str} {a.shape}".encode())
        head.update(a.tobytes())
    cols = [np.ascontiguousarray(getattr(batch, f)).reshape(n, -1) for f in ARRAY_FIELDS
            if f not in SHARED_FIELDS]  # fmt: skip
    for c in cols:
        head.update(f"{c.dtype.str} {c.shape[1]};".encode())
    rows = np.ascontiguousarray(np.concatenate([c.view(np.uint8) for c in cols], axis=1))
    out = []
    for r in rows:
        h = head.copy()
        h.update(r)
        out.append(h.digest())
    return out


class SimulationMemo:
    """The results of the simulations this process ran, by :func:`row_keys`."""

    def __init__(self, max_entries: int = MAX_ENTRIES):
        self.max_entries = int(max_entries)
        self._held: dict[bytes, tuple[np.ndarray, np.ndarray, int]] = {}
        self._lock = threading.Lock()
        #: Simulations taken from memory and run, since the process started.
        self.hits = 0
        self.runs = 0

    def __len__(self) -> int:
        return len(self._held)

    def clear(self) -> None:
        with self._lock:
            self._held.clear()

    def run(
        self, batch: PackedBatch, progress: Callable[[int], None] | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``run_packed(batch, final_state=True)``: results (n, N_OUT) and final states
        (n, n_states), each simulation not held run once (in chunks of :data:`CHUNK`,
        ``progress(k)`` after each; the held ones counted at the end)."""
        n = len(batch)
        n_states = get_system(batch.kind).n_states
        out = np.empty((n, N_OUT))
        y_end = np.empty((n, n_states))
        if n == 0:
            return out, y_end
        keys = row_keys(batch)
        with self._lock:
            found = [self._held.get(k) for k in keys]
        first: dict[bytes, int] = {}  # each key not held: its first row
        for i, (k, f) in enumerate(zip(keys, found, strict=True)):
            if f is None and k not in first:
                first[k] = i
        todo = np.fromiter(first.values(), dtype=np.intp, count=len(first))
        for lo in range(0, todo.size, CHUNK):
            idx = todo[lo : lo + CHUNK]
            part = batch if idx.size == n else batch.take(idx)
            o, y = run_packed(part, final_state=True)
            with self._lock:
                if len(self._held) + idx.size > self.max_entries:
                    self._held.clear()
                for j, i in enumerate(idx):
                    self._held[keys[i]] = (o, y, j)
            for j, i in enumerate(idx):
                found[i] = (o, y, j)
            if progress is not None:
                progress(int(idx.size))
        for i, k in enumerate(keys):
            f = found[i]
            if f is None:  # a repeat, in this batch, of a row computed above
                f = found[first[k]]
            o, y, j = f
            out[i] = o[j]
            y_end[i] = y[j]
        with self._lock:
            self.runs += int(todo.size)
            self.hits += n - int(todo.size)
        if progress is not None and n > todo.size:
            progress(n - int(todo.size))
        return out, y_end

    def rows(self, batch: PackedBatch | SplitBatch) -> np.ndarray:
        """:func:`~cdpr_tmd.numerics.engine.run_batch_rows` through the memo."""
        if isinstance(batch, PackedBatch):
            return self.run(batch)[0]
        out = np.empty((batch.n, N_OUT))
        for idx, part in batch.parts:
            out[idx] = self.run(part)[0]
        return out

    def simulate(
        self, cases: Sequence[Case] | PackedBatch, progress: Callable[[int], None] | None = None
    ) -> BatchResult:
        """:func:`~cdpr_tmd.numerics.engine.simulate_batch` of ``cases`` through the
        memo: the same results, final states and state names, bit for bit, and the same
        errors for bad input (naming ``cases`` or ``progress``)."""
        if isinstance(cases, PackedBatch) or (progress is not None and not callable(progress)):
            return simulate_batch(cases, progress=progress)  # run whole / its error
        return simulate_cases(cases, self.run, progress)


#: The process's memo.
MEMO = SimulationMemo()
