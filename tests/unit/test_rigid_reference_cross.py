"""The rigid body's reference right-hand side (SciPy's side of the contract tests) takes
its cross products from a small function that must be numpy.cross bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd.model.systems.rigid_body import _cross


@pytest.mark.parametrize("shape_a, shape_b", [((3,), (3,)), ((6, 3), (3,)), ((3,), (6, 3)),
                                              ((6, 3), (6, 3))])  # fmt: skip
def test_cross_is_numpy_cross_bit_for_bit(shape_a, shape_b):
    rng = np.random.default_rng(len(shape_a) + 2 * len(shape_b))
    for _ in range(50):
        a = rng.normal(size=shape_a) * 10.0 ** rng.integers(-8, 8)
        b = rng.normal(size=shape_b) * 10.0 ** rng.integers(-8, 8)
        got, want = _cross(a, b), np.cross(a, b)
        assert got.shape == want.shape
        assert np.array_equal(got.view(np.int64), want.view(np.int64))


def test_cross_of_parallel_vectors_is_zero_and_antisymmetric():
    a = np.array([1.0, -2.0, 3.0])
    assert np.array_equal(_cross(a, 2.5 * a), np.zeros(3))
    b = np.array([0.5, 4.0, -1.0])
    np.testing.assert_array_equal(_cross(a, b), -_cross(b, a))
