"""The optimiser's batched helpers equal the one-at-a-time code they replace
(``studies/optimize.py``: ``design_cases``, ``exact_strokes``; issue 23, the warm
reproduce): every case equal, every stroke bit-identical."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cdpr_tmd.model.case import Case
from cdpr_tmd.model.validity import tmd_strokes
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.optimize import (
    STROKE_MAX_SAMPLES,
    STROKE_SAMPLE_DT,
    design_case,
    design_cases,
    exact_stroke,
    exact_strokes,
)

POSES = ((0.0, 0.0), (0.3, -0.2), (-0.4, 0.25))


def _old_exact_stroke(case: Case) -> float:
    """exact_stroke as it was: two single ``simulate`` calls."""
    if not case.tmd.enabled:
        return math.nan
    res = simulate(case)
    ref = res.settling_time if res.settled else res.t_end
    horizon = max(1.0, 1.25 * ref)
    n = min(STROKE_MAX_SAMPLES, int(math.ceil(horizon / STROKE_SAMPLE_DT)) + 1)
    traj = simulate(case, t_eval=np.linspace(0.0, horizon, n)).trajectory
    d = np.array(tmd_strokes(case, traj.y))
    d = d[np.isfinite(d)]
    return float(d.max()) if d.size else math.nan


def test_design_cases_equal_design_case_one_and_two_tmds():
    base = Case()
    cases = [base.at_pose(x, y) for x, y in POSES]
    one = np.array([[0.5, 90.0, 1.5], [0.8, 120.0, 2.5]])
    got = design_cases(cases, one)
    want = [design_case(c, t) for t in one for c in cases]
    assert got == want
    assert [c.tmd.mass for c in got] == [0.5, 0.5, 0.5, 0.8, 0.8, 0.8]
    two = np.array([[0.25, 90.0, 1.0, 0.25, 60.0, 0.5], [0.3, 80.0, 1.0, np.nan, 1.0, 1.0]])
    got2 = design_cases(cases, two)
    assert got2 == [design_case(c, t) for t in two for c in cases]
    assert [len(c.tmds) for c in got2] == [2, 2, 2, 1, 1, 1]
    # per-case factors (the TMD tolerances of uncertainty scenarios)
    f = [np.array([1.0, 1.1, 0.9]), np.array([0.95, 1.0, 1.05]), np.ones(3)]
    got3 = design_cases(cases, one, f)
    assert got3 == [design_case(c, t * fs) for t in one for c, fs in zip(cases, f, strict=True)]
    assert got3[0].tmd.stiffness == 90.0 * 1.1


@pytest.mark.slow  # about 1.5 s: three sampled trajectories
def test_exact_strokes_bit_identical_to_single_simulations():
    base = Case()
    cases = [base.with_tmd(m, k, b) for m, k, b in ((0.5, 90.0, 1.5), (0.2, 40.0, 0.3))]
    cases.append(base.without_tmd())
    want = [_old_exact_stroke(c) for c in cases]
    got = exact_strokes(cases)
    assert got.shape == (3,)
    assert got[:2].tolist() == want[:2]  # bit for bit
    assert math.isnan(got[2]) and math.isnan(want[2])
    assert exact_stroke(cases[0]) == want[0]
    assert got[0] > 0.0 and got[0] != got[1]
    assert exact_strokes([]).shape == (0,)


def test_linear_stroke_modes_equal_the_state_matrices():
    from cdpr_tmd.model.linear import LinearTMDs, linear_parameters
    from cdpr_tmd.studies.optimize import _modes

    lp = linear_parameters(Case().at_pose(0.3, -0.2))
    rng = np.random.default_rng(5)
    trip = np.stack([rng.uniform(0.05, 2, (40, 2)), rng.uniform(5, 500, (40, 2)),
                     rng.uniform(0.05, 20, (40, 2))], axis=2)  # fmt: skip
    trip[::3, 1, 0] = np.nan  # designs of one TMD in a table of two
    on, lam, vec = _modes(lp, trip)
    ma = np.where(on, trip[:, :, 0], 1.0)
    ka = np.where(on, trip[:, :, 1], 0.0)
    ba = np.where(on, trip[:, :, 2], 0.0)
    a = np.stack([LinearTMDs(lp.m_e, lp.k_e, lp.b_e, tuple(zip(ma[i], ka[i], ba[i], strict=True)))
                  .state_matrix() for i in range(40)])  # fmt: skip
    lam0, vec0 = np.linalg.eig(a)
    assert on[:, 1].sum() == 40 - 14
    assert np.array_equal(lam, lam0) and np.array_equal(vec, vec0)
