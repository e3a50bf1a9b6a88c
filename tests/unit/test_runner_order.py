"""Results of an executor are placed by chunk index, whatever the order in which the
chunks finish (a chunk retried on another worker finishes last), and each chunk is
counted once."""

from __future__ import annotations

import numpy as np

from cdpr_tmd.numerics.engine import N_OUT
from cdpr_tmd.studies import runner


class OddFirstFuture:
    """Done at once for an odd chunk, never by itself for an even one (collected when
    the runner has to wait): chunks finish out of order, as when one is retried."""

    def __init__(self, value, k: int) -> None:
        self.value, self.k = value, k

    def done(self) -> bool:
        return self.k % 2 == 1

    def result(self):
        return self.value


class ShuffledExecutor:
    max_pending = 3

    def __init__(self) -> None:
        self.n = 0

    def submit(self, fn, *args):
        self.n += 1
        return OddFirstFuture(fn(*args), self.n - 1)


def test_chunks_finishing_out_of_order_land_at_their_index(monkeypatch, tmp_path):
    # The "cases" are their own indices; a chunk's result rows hold them.
    monkeypatch.setattr(runner, "pack_by_model", lambda cases: list(cases))
    monkeypatch.setattr(
        runner, "run_batch_rows", lambda rows: np.repeat(np.array(rows, float)[:, None], N_OUT, 1)
    )
    n = 23
    steps: list[int] = []
    chunks: list[int] = []
    raw, stats = runner.run_cases(
        runner.IndexedCases(n, lambda i: i), key=runner.study_key("order"),
        checkpoint_dir=tmp_path, chunk_size=4, executor=ShuffledExecutor(),
        progress=steps.append, on_chunk_done=chunks.append,
    )  # fmt: skip
    assert np.array_equal(raw[:, 0], np.arange(n)) and np.array_equal(raw[:, -1], np.arange(n))
    assert sorted(chunks) == list(range(6)) and chunks != sorted(chunks)  # out of order
    assert sum(steps) == n and stats.n_computed == n
    # The checkpoints hold the same rows: a rerun reuses all of them, in place.
    again, stats2 = runner.run_cases(
        runner.IndexedCases(n, lambda i: i), key=runner.study_key("order"),
        checkpoint_dir=tmp_path, chunk_size=4,
    )  # fmt: skip
    assert stats2.n_reused == n and np.array_equal(again, raw)
