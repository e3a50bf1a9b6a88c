"""The step-size factor's pieces (``numerics/kernel_support.py``): ``x ** -0.1`` without
a library call or a table look-up, and the accept / reject factors built on it."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from cdpr_tmd.numerics import kernel_support as ks
from cdpr_tmd.numerics.dopri5 import MAX_FACTOR, MIN_FACTOR, SAFETY


@njit(cache=False)
def _two_pow(r):
    return ks._two_pow_tenth(r)


@njit(cache=False)
def _root(x):
    return ks.inv_tenth_root(x)


@njit(cache=False)
def _factors(en2):
    return ks.accept_factor(en2), ks.reject_factor(en2)


@pytest.mark.parametrize("r", range(10))
def test_two_pow_tenth_is_the_constant_bit_for_bit(r):
    # The comparisons pick exactly the constant a table would hold (the factor, so the
    # steps and every result, stay bit-identical to the table look-up's).
    assert _two_pow(r) == 2.0 ** (-r / 10.0)
    assert _two_pow(r) == ks._TWO_POW[r]


def test_inv_tenth_root_is_within_its_stated_error():
    rng = np.random.default_rng(3)
    x = np.concatenate([np.logspace(-300, 300, 2001), rng.uniform(1e-12, 1e7, 2000)])
    got = np.array([_root(v) for v in x])
    rel = np.abs(got / x**-0.1 - 1.0)
    assert rel.max() < 1e-8, f"largest relative error {rel.max():.3g} at x = {x[rel.argmax()]:.6g}"


@pytest.mark.parametrize("en2", [1e-20, 3.1e-11, 1e-6, 0.3, 1.0])
def test_accept_factor_is_safety_times_the_root_within_its_bounds(en2):
    acc, _ = _factors(en2)
    assert SAFETY * (1.0 - 1e-8) <= acc <= MAX_FACTOR  # en2 <= 1: accepted
    assert acc == pytest.approx(min(MAX_FACTOR, SAFETY * en2**-0.1), rel=1e-8)


@pytest.mark.parametrize("en2", [1.0000001, 2.0, 1e3, 1e6, 1e8, np.inf, np.nan])
def test_reject_factor_shrinks_within_its_bounds(en2):
    _, rej = _factors(en2)
    expected = max(MIN_FACTOR, SAFETY * en2**-0.1) if np.isfinite(en2) else MIN_FACTOR
    assert MIN_FACTOR <= rej < 1.0
    assert rej == pytest.approx(expected, rel=1e-8)


@njit(cache=False)
def _step_factors(en2):
    return ks.step_factors(en2)


@pytest.mark.parametrize(
    "en2",
    [
        0.0,
        1e-300,
        2.9e-11,
        3.0e-11,
        3.1e-11,
        0.3,
        1.0,
        1.0000001,
        9.99e6,
        1e7,
        1e8,
        np.inf,
        np.nan,
    ],
)
def test_step_factors_are_the_accept_and_reject_factors_bit_for_bit(en2):
    # The trial step computes both factors from one root; the steps (so every result)
    # stay bit-identical only if each is exactly the factor computed alone.
    acc, rej = _step_factors(en2)
    acc1, rej1 = _factors(en2)
    assert np.float64(acc).tobytes() == np.float64(acc1).tobytes()
    assert np.float64(rej).tobytes() == np.float64(rej1).tobytes()


@njit(cache=False)
def _masked(flag, new, old):
    return ks.masked(ks.lane_mask(flag), new, old)


@pytest.mark.parametrize("new, old", [(1.5, -2.25), (-0.0, 0.0), (0.0, -0.0), (np.inf, np.nan),
                                      (np.nan, -np.inf), (5e-324, -1e308)])  # fmt: skip
def test_masked_picks_either_value_bit_for_bit(new, old):
    # A lane's committed row is the new value or the old one, every bit (signed zeros,
    # NaNs, subnormals): the vectorised commit must not round or canonicalise.
    for flag, want in ((True, new), (False, old)):
        got = _masked(flag, new, old)
        assert np.float64(got).tobytes() == np.float64(want).tobytes()
