"""``model.systems.arith.fma``: one rounding of the exact ``a * b + c``, in float64,
for float, integer and boolean arguments (what the kernels' stage sums are built of)."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
from numba import njit

from cdpr_tmd.model.systems.arith import fma


@njit(cache=False)
def _fma(a, b, c):
    return fma(a, b, c)


def test_one_rounding_of_the_exact_value():
    rng = np.random.default_rng(11)
    for a, b, c in rng.normal(size=(200, 3)) * 10.0 ** rng.integers(-8, 8, size=(200, 3)):
        exact = float(Fraction(float(a)) * Fraction(float(b)) + Fraction(float(c)))
        assert _fma(float(a), float(b), float(c)) == exact
    # where the product's rounding shows: 0.1 * 10 rounds to 1, fused it does not
    assert 0.1 * 10.0 - 1.0 == 0.0
    assert _fma(0.1, 10.0, -1.0) == float(Fraction(0.1) * 10 - 1) != 0.0


def test_other_number_types_are_converted_to_float64():
    assert _fma(1, 2.0, 3.0) == 5.0
    assert _fma(np.float32(0.5), 3, True) == 2.5
