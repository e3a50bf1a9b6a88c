"""A case computes its cables and its model once (the Monte Carlo builds 10,000 cases):
the cache must give what a fresh computation gives, be read only, and stay out of
equality, hashing and pickles."""

import pickle

import numpy as np
import pytest

from cdpr_tmd.model.case import Case


def test_cables_are_computed_once_and_read_only():
    case = Case().at_pose(0.2, -0.1)
    first = case.cables()
    assert case.cables() is first
    fresh = Case().at_pose(0.2, -0.1)
    np.testing.assert_array_equal(fresh.cables().stiffness, first.stiffness)
    with pytest.raises(ValueError):
        first.stiffness[0] = 0.0  # shared by every caller: nobody may write into it


def test_a_changed_case_recomputes():
    case = Case()
    other = case.replace(pretension=2 * case.pretension[0])
    assert other.cables().linear_stiffness() == pytest.approx(2 * case.cables().linear_stiffness())
    assert case.with_tmd(enabled=False).system.kind == case.system.kind


def test_the_cache_is_not_pickled_nor_compared():
    case = Case()
    case.cables(), case.system
    blob = pickle.dumps(case)
    back = pickle.loads(blob)
    assert "_cables" not in back.__dict__ and "_system" not in back.__dict__
    assert back == case and hash(back) == hash(case)
    np.testing.assert_array_equal(back.cables().rest_lengths, case.cables().rest_lengths)
