"""Kernels called from several Python threads at once (the explorer's request and map
threads, a user's thread pool) give each caller the results a lone call gives: the
engine runs one compiled batch call at a time.  A batch call runs the kernel on every
numba thread (Python threads sharing the batch's counter): the results do not depend
on how many, and a thread's exception reaches the caller."""

from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
import pytest

from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics import engine
from cdpr_tmd.numerics.engine import pack, run_packed, simulate_batch


def test_a_batch_gives_the_same_bits_on_one_thread_as_on_every_thread():
    base = Case()
    batch = pack([base.with_tmd(stiffness=k) for k in np.linspace(5.0, 25.0, 21)])
    n = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one, yend1 = run_packed(batch, 4, final_state=True)
    finally:
        numba.set_num_threads(n)
    every, yend = run_packed(batch, 4, final_state=True)
    assert np.array_equal(one, every, equal_nan=True)
    assert np.array_equal(yend1, yend)


def test_every_thread_runs_and_a_thread_error_reaches_the_caller():
    seen = []

    def kern(x):
        seen.append(x)
        if len(seen) == 2:
            raise RuntimeError("boom on a worker")

    with pytest.raises(RuntimeError, match="boom on a worker"):
        engine._on_threads(kern, (7,), 3)
    assert seen == [7, 7, 7]


def test_batches_from_several_threads_equal_lone_calls():
    base = Case()
    batches = [[base.with_tmd(stiffness=k) for k in np.linspace(15.0, 25.0, 6) + j]
               for j in range(4)]  # fmt: skip
    alone = [simulate_batch(b).settling_time for b in batches]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda b: simulate_batch(b).settling_time, batches * 2))
    for got, want in zip(together, alone * 2, strict=True):
        np.testing.assert_array_equal(got, want)
