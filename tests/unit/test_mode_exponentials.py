"""optimize.mode_exponentials is np.exp(lam t) bit for bit, with one exponential per
conjugate pair; and the stroke proxy that uses it is unchanged bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd import Case
from cdpr_tmd.studies import optimize
from cdpr_tmd.studies.optimize import linear_stroke, mode_exponentials


def _direct(lam, t):
    return np.exp(lam[:, :, None] * t[None, None, :])


def _same_bits(a, b) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.int64), b.view(np.int64))


def test_the_eigenvalues_of_real_matrices_give_the_direct_formula_bit_for_bit():
    rng = np.random.default_rng(7)
    mats = [rng.normal(size=(6, 6)) for _ in range(300)]
    mats += [np.diag(rng.normal(size=4)) for _ in range(20)]  # real eigenvalues only
    undamped = np.zeros((4, 4))
    undamped[0, 1] = undamped[2, 3] = 1.0
    undamped[1, 0], undamped[3, 2] = -9.0, -25.0  # purely imaginary pairs
    mats += [undamped] * 3
    t = np.linspace(0.0, 30.0, 257)
    for shape in (6, 4):
        lam = np.array([np.linalg.eig(m)[0] for m in mats if m.shape[0] == shape])
        assert _same_bits(mode_exponentials(lam, t), _direct(lam, t))


def test_only_exact_conjugates_of_the_eigenvalue_before_are_taken_as_partners():
    t = np.linspace(0.0, 2.0, 5)
    lam = np.array([[-1 + 2j, -1 - 2j, -1 - 2j, 3 + 0j, -0.5 - 1j, -0.5 + 1j]])
    # a repeated conjugate, a real one, and a pair in the other order: all computed
    assert _same_bits(mode_exponentials(lam, t), _direct(lam, t))
    near = np.array([[-1 + 2j, np.nextafter(-1.0, 0.0) - 2j]])  # not an exact conjugate
    assert _same_bits(mode_exponentials(near, t), _direct(near, t))


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_stroke_proxy_is_unchanged_bit_for_bit(monkeypatch, k):
    rng = np.random.default_rng(k)
    n = 60
    d = np.column_stack([rng.uniform(0.01, 0.2, n), rng.uniform(1.0, 60.0, n),
                         rng.uniform(0.0, 3.0, n)] * k)  # fmt: skip
    d[::5, 2] = 0.0  # an undamped TMD
    if k == 3:
        d[::4, 6] = np.nan  # a design with a TMD left out
    case = Case.paper().at_pose(0.1, 0.05)
    fast = linear_stroke(case, d)
    monkeypatch.setattr(optimize, "mode_exponentials", _direct)
    assert _same_bits(fast, linear_stroke(case, d))
