"""optimize.linear_stroke's product form of exp(lam t) against the direct formula: the
stroke proxy of the linear model after an impulse, sampled at the same times."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.model.linear import linear_parameters
from cdpr_tmd.studies import optimize
from cdpr_tmd.studies.optimize import (
    LINEAR_STROKE_PERIODS,
    LINEAR_STROKE_SAMPLES,
    STROKE_BLOCK,
    _modes,
    linear_stroke,
)


def _direct(case: Case, tmd: np.ndarray, m: int = LINEAR_STROKE_SAMPLES) -> np.ndarray:
    """max_t |z_j - z_1| from exp(lam t) at every sample, one design at a time."""
    lp = linear_parameters(case.with_tmds(case.tmds[:1]))
    trip = tmd.reshape(tmd.shape[0], -1, 3)
    on, lam, vec = _modes(lp, trip)
    stop = LINEAR_STROKE_PERIODS * 2.0 * math.pi / lp.natural_frequency()
    t = np.linspace(0.0, stop, m)
    out = np.zeros(len(tmd))
    for i in range(len(tmd)):
        x0 = np.zeros(vec.shape[1], dtype=complex)
        x0[1] = case.excitation.impulse / lp.m_e
        c = np.linalg.solve(vec[i], x0)
        x = (vec[i] * c) @ np.exp(lam[i][:, None] * t[None, :])  # (ns, m): the states
        for q in range(trip.shape[1]):
            if on[i, q]:
                out[i] = max(out[i], float(np.abs((x[2 + 2 * q] - x[0]).real).max()))
    return out


def _designs(k: int, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    d = np.column_stack([rng.uniform(0.01, 0.2, n), rng.uniform(1.0, 60.0, n),
                         rng.uniform(0.0, 3.0, n)] * k)  # fmt: skip
    d[::5, 2] = 0.0  # an undamped TMD
    if k == 3:
        d[::4, 6] = np.nan  # a design with a TMD left out
    return d


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_stroke_proxy_equals_the_direct_formula(k):
    case = Case.paper().at_pose(0.1, 0.05)
    d = _designs(k, 40, k)
    got, want = linear_stroke(case, d), _direct(case, d)
    assert np.all(want > 0.0)
    assert np.allclose(got, want, rtol=1e-12, atol=0.0), np.max(np.abs(got / want - 1))


def test_the_samples_are_not_a_whole_number_of_blocks(monkeypatch):
    # The built-in 800 samples are 25 blocks; other counts must not look past the last
    # sample (the last block is cut).
    case = Case.paper()
    d = _designs(2, 12, 4)
    for m in (LINEAR_STROKE_SAMPLES - 1, 97, STROKE_BLOCK + 1, 2):
        monkeypatch.setattr(optimize, "LINEAR_STROKE_SAMPLES", m)
        got = linear_stroke(case, d)
        assert np.allclose(got, _direct(case, d, m), rtol=1e-12, atol=0.0), m


def test_a_design_with_no_tmd_present_has_no_stroke():
    case = Case.paper()
    d = np.array([[np.nan, 1.0, 1.0], [0.05, 20.0, 0.5]])
    got = linear_stroke(case, d)
    assert got[0] == 0.0 and got[1] > 0.0
