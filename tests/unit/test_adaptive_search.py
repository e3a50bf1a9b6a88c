"""The adaptive study's per-pose search (``studies.adaptive.pose_search``) on a known
landscape (a stand-in backend, no simulation): the global grid finds the better of two
minima where the plain refinement from the start stays in the nearer one, every pose's
round is one batch, and the values returned are exactly those evaluated."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cdpr_tmd.studies.adaptive import pose_search

#: Two minima in (ln k, ln b) about the start (0, 0): a shallow one next to it and a
#: deeper one farther out, inside the first grid's span.
NEAR, FAR = np.array([0.05, -0.1]), np.array([-0.3, 0.9])


def landscape(u: np.ndarray) -> float:
    near = 3.0 + 20.0 * np.sum((u - NEAR) ** 2)
    far = 2.0 + 20.0 * np.sum((u - FAR) ** 2)
    return float(min(near, far))


class FakeBackend:
    """Settling time ``landscape(ln values)`` per case (a case is the tuple (pose,
    values)); records each batch."""

    def __init__(self, shift: np.ndarray):
        self.shift = shift  # per pose, in ln
        self.batches: list[list] = []

    def __call__(self, cases, progress=None):
        self.batches.append(list(cases))
        t = [landscape(np.log(v) - self.shift[p]) for p, v in cases]
        return SimpleNamespace(settling_time=np.array(t))


def _search(backend, n, **kw):
    start = np.ones((n, 2))
    half = np.log1p([2.0, 2.0])
    inf = np.full(2, np.inf)
    return pose_search(lambda p, v: (p, np.array(v)), start, half, (-inf, inf), 5, 3, 1e3,
                       backend, **kw)  # fmt: skip


def test_global_grid_finds_the_better_minimum():
    n = 3
    local = FakeBackend(np.zeros(n))
    _, t_local, _, _ = _search(local, n)
    glob = FakeBackend(np.zeros(n))
    best, t_glob, t_start, n_sim = _search(glob, n, global_points=9, starts=2)
    assert np.all(t_local > 2.9)  # the plain refinement stays in the near minimum
    assert np.all(t_glob < 2.05) and np.all(t_glob < t_local)
    np.testing.assert_allclose(np.log(best), np.tile(FAR, (n, 1)), atol=0.05)
    # One batch per round for all poses: the start, the global grid, 3 polish rounds.
    assert len(glob.batches) == 5
    assert n_sim == sum(len(b) for b in glob.batches) == n * (1 + 81 + 2 * 3 * 25)
    assert np.all(t_start == landscape(np.zeros(2)))


@pytest.mark.parametrize("kw", [{}, {"global_points": 7, "starts": 3}])
def test_returned_values_are_exactly_evaluated_ones(kw):
    n = 2
    b = FakeBackend(np.array([[0.0, 0.0], [0.2, -0.3]]))
    best, t, _, _ = _search(b, n, **kw)
    for p in range(n):
        seen = [(v, landscape(np.log(v) - b.shift[p])) for batch in b.batches
                for q, v in batch if q == p]  # fmt: skip
        assert any(np.array_equal(v, best[p]) and f == t[p] for v, f in seen)
        assert t[p] == min(f for _, f in seen)  # the best of everything evaluated


def test_no_global_grid_and_one_start_is_the_plain_refinement():
    n = 2
    a, b = FakeBackend(np.zeros(n)), FakeBackend(np.zeros(n))
    ra = _search(a, n)
    rb = _search(b, n, global_points=0, starts=1)
    for x, y in zip(ra, rb, strict=True):
        np.testing.assert_array_equal(x, y)
    assert len(a.batches) == 4 and [len(x) for x in a.batches] == [n, 25 * n, 25 * n, 25 * n]
