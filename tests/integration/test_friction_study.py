"""The friction study (``cdpr-tmd friction``, docs/friction.md): friction 0 is the
frictionless model, the sticking flag follows the stroke, and a friction force above
every force the TMD's mass can need sticks it (reduction about 0)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cdpr_tmd.catalog import get_study
from cdpr_tmd.config.loader import load_case, load_config
from cdpr_tmd.errors import ConfigError
from cdpr_tmd.numerics.engine import simulate
from cdpr_tmd.studies.adaptive import em_base
from cdpr_tmd.studies.friction import (
    STROKE_DT,
    STROKE_WINDOW,
    TMDS,
    corner_pose,
    run_friction_study,
    strokes,
)

pytestmark = pytest.mark.slow  # the electromagnetic model's kernels, an off-centre pose

CORNER = (0.375, -0.375)
FORCES = (0.0, 0.3)
IMPULSES = (0.1,)
V_EPS = 1e-3
STICK = 1e-4


@pytest.fixture(scope="module")
def case():
    return load_case(None)


@pytest.fixture(scope="module")
def ds(case):
    return run_friction_study(case, FORCES, IMPULSES, CORNER, stick_stroke=STICK,
                              friction_velocity=V_EPS)  # fmt: skip


def _at(case, pose, impulse):
    c = case.at_pose(*pose)
    return c.replace(excitation=dataclasses.replace(c.excitation, impulse=impulse))


def test_zero_friction_is_the_frictionless_model(case, ds):
    poses = [(case.x, case.y), CORNER]
    for p, pose in enumerate(poses):
        base = _at(case, pose, IMPULSES[0])
        mech = simulate(base)  # the paper's nonlinear model, no friction
        assert base.system_kind == "nonlinear"
        assert ds["settling_time"].values[0, p, 0, 0] == mech.settling_time
        em = simulate(em_base(base, base.tmd.stiffness))
        assert ds["settling_time"].values[1, p, 0, 0] == em.settling_time
        t0 = simulate(base.without_tmd()).settling_time
        assert ds["settling_time_no_tmd"].values[p, 0] == t0
        assert ds["reduction_percent"].values[0, p, 0, 0] == pytest.approx(
            100.0 * (1.0 - mech.settling_time / t0), rel=1e-12
        )
        # The electromagnetic TMD without inductance and friction is its equivalent
        # viscous TMD (docs/electromagnetic.md): the same settling time closely.
        b = em_base(base, base.tmd.stiffness).tmd
        equiv = simulate(base.with_tmd(b.mass, b.stiffness, b.damping + b.coil_damping))
        assert ds["settling_time"].values[1, p, 0, 0] == pytest.approx(
            equiv.settling_time, rel=1e-3
        )
    assert np.all(ds["friction_loss"].values[..., 0] == 0.0)


def test_sticking_flag_follows_the_stroke(case, ds):
    st = ds["stroke"].values
    assert np.array_equal(ds["sticks"].values.astype(bool), st < STICK)
    # The stroke recomputed from one trajectory sampled by simulate (another kernel path).
    c = _at(case, (case.x, case.y), IMPULSES[0])
    c = c.replace(tmd=dataclasses.replace(c.tmd, friction=FORCES[1], friction_velocity=V_EPS))
    t = np.linspace(0.0, STROKE_WINDOW, int(round(STROKE_WINDOW / STROKE_DT)) + 1)
    y = simulate(c, t_eval=t).trajectory.y  # (samples, states)
    rel = (y[:, 2] - y[:, 0])[None, :]
    half, peak = strokes(rel)
    assert st[0, 0, 0, 1] == pytest.approx(half[0], rel=1e-6, abs=1e-12)
    assert ds["peak_stroke"].values[0, 0, 0, 1] == pytest.approx(peak[0], rel=1e-6)
    # Without friction the TMD works: a stroke far above the threshold.
    assert np.all(st[..., 0] > 10 * STICK)


def test_friction_above_the_largest_force_sticks_the_tmd(case, ds):
    # The largest force the TMD's mass needs to follow the platform: m_a max|a1| of the
    # platform without a TMD (its peak acceleration, about omega_e J / m_e).
    c = _at(case, (case.x, case.y), IMPULSES[0]).without_tmd()
    t = np.linspace(0.0, 2.0, 20001)
    v1 = simulate(c, t_eval=t).trajectory.v1
    need = case.tmd.mass * np.abs(np.gradient(v1, t)).max()
    assert FORCES[1] > 2.0 * need
    assert np.all(ds["sticks"].values[..., 1] == 1)
    red = ds["reduction_percent"].values[..., 1]
    assert np.all(np.abs(red) < 10.0)  # about no TMD (a heavier platform)
    assert np.all(ds["reduction_percent"].values[..., 0] > 80.0)
    assert len(TMDS) == ds.sizes["tmd"]


def test_corner_is_the_farthest_workspace_corner(case):
    assert corner_pose(case, (0.0, 0.375), (-0.375, 0.0)) == (0.375, -0.375)
    assert math.isclose(corner_pose(case.at_pose(0.3, -0.3), (0.0, 0.375), (-0.375, 0.0))[0], 0.0)


@pytest.mark.parametrize(
    ("item", "key"),
    [
        ("friction.forces=[-0.1]", "friction.forces"),
        ("friction.impulses=[0.0]", "friction.impulses"),
        ("friction.stick_stroke=0.0", "friction.stick_stroke"),
        ("friction.friction_velocity=0.0", "friction.friction_velocity"),
    ],
)
def test_bad_key_is_refused_naming_it(item, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(None, overrides=[item])


def test_a_tmd_without_friction_or_a_load_does_not_apply(case):
    semi = case.replace(tmd=dataclasses.replace(case.tmd, kind="semi_active"))
    assert get_study("friction").applies(semi)[0] == "tmd.kind"
    cfg = load_config(None, overrides=["excitation.kind=none", "excitation.impulse=0.0"])
    from cdpr_tmd.config import case_from_config

    assert get_study("friction").applies(case_from_config(cfg))[0] == "excitation.kind"
