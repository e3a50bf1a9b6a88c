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


def _full(case: Case, tmd, extra) -> Case:
    """What the TMD shortcut must equal: a replace, every check of __post_init__."""
    return case.replace(tmd=tmd, extra_tmds=tuple(extra))


@pytest.mark.parametrize(
    "base",
    [
        Case().at_pose(0.2, -0.1),
        Case(model="rigid_body", inertia=(0.01, 0.01, 0.02)).at_pose(0.1, 0.05),
        Case(model="translational_3dof").at_pose(-0.1, 0.2),
    ],
    ids=["nonlinear", "rigid_body", "3dof"],
)
def test_tmd_changes_equal_a_full_rebuild(base):
    """with_tmd / with_tmds / without_tmd skip the checks the TMDs do not enter: the
    case they give equals a full replace, field for field, and runs the same model
    with the same cables."""
    import dataclasses

    from cdpr_tmd.errors import ConfigError
    from cdpr_tmd.numerics.packing import pack

    t2 = dataclasses.replace(base.tmd, mass=0.03, stiffness=9.0, damping=0.2)
    two = base.replace(tmd=t2, extra_tmds=(t2,)) if base.model != "translational_3dof" else base
    for fast, full in (
        (lambda: base.with_tmd(0.05, 14.0, 0.3), lambda: _full(base, dataclasses.replace(
            base.tmd, mass=0.05, stiffness=14.0, damping=0.3), ())),
        (lambda: base.with_tmds([t2, t2]), lambda: _full(base, t2, (t2,))),
        (lambda: two.with_tmds([t2]), lambda: _full(two, t2, ())),
        (lambda: base.without_tmd(),
         lambda: _full(base, dataclasses.replace(base.tmd, enabled=False), ())),
    ):  # fmt: skip
        try:
            want = full()
        except ConfigError as exc:  # e.g. two TMDs on the 3-DOF model: refused alike
            with pytest.raises(ConfigError) as got_exc:
                fast()
            assert str(got_exc.value) == str(exc)
            continue
        got = fast()
        assert got == want
        assert got.system is want.system
        np.testing.assert_array_equal(got.cables().pretension, want.cables().pretension)
        a, b = pack([got]), pack([want])
        for x, y in zip(a.arrays(), b.arrays(), strict=True):
            np.testing.assert_array_equal(x, y)


def test_tmd_changes_are_still_checked():
    from cdpr_tmd.errors import ConfigError

    case = Case()
    with pytest.raises(ConfigError, match="tmd.mass"):
        case.with_tmd(mass=-1.0)
    with pytest.raises(ConfigError, match="tmd.stiffness"):
        case.with_tmd(stiffness=float("nan"))
    bad = case.tmd.__class__(mass=0.01, stiffness=1.0, damping=0.1, kind="electromagnetic")
    with pytest.raises(ConfigError, match=r"tmd\[2\]\.kind"):
        case.with_tmds([case.tmd, bad])
