"""Kernels called from several Python threads at once (the explorer's request and map
threads, a user's thread pool) give each caller the results a lone call gives: the
engine runs one compiled parallel call at a time (numba's omp layer crashed otherwise)."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from cdpr_tmd.model.case import Case
from cdpr_tmd.numerics.engine import simulate_batch


def test_batches_from_several_threads_equal_lone_calls():
    base = Case()
    batches = [[base.with_tmd(stiffness=k) for k in np.linspace(15.0, 25.0, 6) + j]
               for j in range(4)]  # fmt: skip
    alone = [simulate_batch(b).settling_time for b in batches]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda b: simulate_batch(b).settling_time, batches * 2))
    for got, want in zip(together, alone * 2, strict=True):
        np.testing.assert_array_equal(got, want)
