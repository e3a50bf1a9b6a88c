"""The 3-DOF translational platform (``model.kind = "translational_3dof"``): reduction
to the paper's 1-DOF model at the centre, the band bound, symmetry, passivity."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from cdpr_tmd import Case, Solver, simulate, simulate_batch
from cdpr_tmd.model.systems import get_system
from cdpr_tmd.model.systems.translational_3dof import NO_BOUND, band_bound_holds
from cdpr_tmd.model.tensions import equilibrium_tensions

KIND = "translational_3dof"
SYS = get_system(KIND)
BASE = Case.paper().replace(model=KIND)
TIGHT = Solver(t_max=1000.0, rtol=1e-10, atol=1e-12, max_steps=50_000_000)


@pytest.mark.slow
@pytest.mark.parametrize("tmd", [True, False], ids=["tmd", "no_tmd"])
def test_reduces_to_the_1dof_model_at_the_centre(tmd):
    c3 = BASE.replace(solver=TIGHT)
    c3 = c3 if tmd else c3.without_tmd()
    c1 = c3.replace(model="nonlinear")
    assert np.array_equal(equilibrium_tensions(c3).tensions, np.asarray(c1.pretension))
    r3, r1 = simulate(c3), simulate(c1)
    assert r3.settled and r1.settled
    # Measured: 2e-10 s (TMD) and 5e-9 s (no TMD, 164 s) at these tolerances.
    assert abs(r3.settling_time - r1.settling_time) <= 1e-7 * r1.settling_time
    assert r3.peak == pytest.approx(r1.peak, rel=1e-9)
    t = np.linspace(0.0, min(20.0, r1.settling_time), 2001)
    tr3 = simulate(c3, t_eval=t).trajectory
    tr1 = simulate(c1, t_eval=t).trajectory
    scale = np.max(np.abs(tr1.z1))
    # Two solvers' global errors (different step sequences: the error norm has more
    # states); measured 5e-8 of the peak over 20 s without a TMD.
    assert np.max(np.abs(tr3.z1 - tr1.z1)) <= 2e-7 * scale
    assert np.max(np.abs(tr3.z2 - tr1.z2)) <= 2e-7 * scale
    # No in-plane motion at the centre of the symmetric robot (rounding only).
    assert np.max(np.abs(tr3.x1)) <= 1e-14 and np.max(np.abs(tr3.y1)) <= 1e-14


@pytest.mark.slow
def test_off_centre_impulse_moves_the_platform_in_plane():
    c = BASE.at_pose(0.2, -0.15)
    tr = simulate(c, t_eval=np.linspace(0.0, 2.0, 2001)).trajectory
    peak_z = np.max(np.abs(tr.z1))
    inplane = max(np.max(np.abs(tr.x1)), np.max(np.abs(tr.y1)))
    assert 1e-7 < inplane < 0.05 * peak_z


def _pose_energy_min(case: Case, z: float) -> float:
    """min over the in-plane displacement of the energy at rest with z1 = z (J)."""
    e = SYS.energy_numpy(case)

    def f(q):
        return e(np.array([z, 0.0, z, 0.0, q[0], 0.0, q[1], 0.0]))

    best = np.inf
    for q0 in ([0.0, 0.0], [0.01, -0.01], [-0.02, 0.02]):
        res = minimize(f, q0, method="Nelder-Mead", options=dict(xatol=1e-12, fatol=1e-16))
        best = min(best, res.fun)
    return best


@pytest.mark.slow
@pytest.mark.parametrize("pose", [(0.0, 0.0), (0.2, -0.15), (0.375, -0.375), (-0.3, 0.1)])
def test_band_energy_is_a_lower_bound_with_in_plane_freedom(pose):
    case = BASE.at_pose(*pose)
    pk = SYS.pack(case)
    p = tuple(pk.params)
    assert p[SYS.param_index("band_offset")] < 1e-20  # the bound is claimed here
    for b in (1e-4, 1e-3, 1e-2, 5e-2):
        bound = SYS.band_energy.py_func(b, p, 0.0)
        assert 0.0 < bound <= _pose_energy_min(case, b)
        assert bound <= _pose_energy_min(case, -b)
        # ... and it is not loose: within 1 % of the true minimum for small bands.
        if b <= 1e-3:
            assert bound >= 0.99 * _pose_energy_min(case, b)


def test_no_bound_is_claimed_when_a_cable_is_softer_than_its_tension():
    case = BASE.replace(pretension=2000.0, stiffness=BASE.stiffness.constant(1000.0))
    l0 = case.rest_lengths()
    t = equilibrium_tensions(case).tensions
    assert not band_bound_holds(l0, np.full(4, 1000.0), t)
    p = SYS.pack(case).params
    assert p[SYS.param_index("band_offset")] == NO_BOUND


@pytest.mark.slow
def test_mirror_poses_settle_alike():
    poses = [(0.2, -0.15), (-0.2, -0.15), (0.2, 0.15), (-0.2, 0.15), (0.15, -0.2)]
    for tmd in (True, False):
        base = BASE if tmd else BASE.without_tmd()
        ts = simulate_batch([base.at_pose(*q) for q in poses]).settling_time
        # x -> -x and y -> -y map the robot onto itself; so does x <-> y.
        assert np.allclose(ts, ts[0], rtol=1e-6, atol=0), ts


@pytest.mark.slow
def test_energy_never_increases_off_centre():
    case = BASE.at_pose(0.3, -0.2).replace(
        solver=Solver(t_max=10.0, rtol=1e-11, atol=1e-13, max_steps=10_000_000)
    )
    t = np.linspace(0.0, 10.0, 20001)
    tr = simulate(case, t_eval=t).trajectory
    e = SYS.energy_numpy(case)
    en = np.array([e(y) for y in tr.y])
    assert np.max(np.diff(en)) <= 1e-9 * en[0]
    assert en[-1] < 0.5 * en[0]
