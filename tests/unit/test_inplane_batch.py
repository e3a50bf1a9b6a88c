"""The 3-DOF study's in-plane peaks from sampled batches equal those of one sampled
simulate per case (the study's numbers unchanged)."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd.model.case import Case
from cdpr_tmd.studies import platform3dof as p3


@pytest.mark.slow
def test_inplane_peaks_batch_equals_one_simulate_per_case(monkeypatch):
    monkeypatch.setattr(p3, "SAMPLE_CHUNK", 3)  # several chunks, the last one short
    three = p3.three_dof_case(Case.paper())
    poses = [(0.0, 0.0), (0.3, -0.2), (-0.4, 0.35), (0.1, 0.1)]
    cases = [three.at_pose(x, y) for x, y in poses]
    cases += [c.without_tmd() for c in cases]
    got = p3.inplane_peaks_batch(cases, 2.0, 401)
    want = np.array([p3.inplane_peaks(c, 2.0, 401) for c in cases])
    assert got.shape == (len(cases), 3)
    np.testing.assert_array_equal(got, want)
    assert np.all(got[1:4, :2] > 0)  # off-centre poses move in plane


def test_inplane_peaks_batch_of_no_case():
    assert p3.inplane_peaks_batch([], 1.0, 11).shape == (0, 3)
