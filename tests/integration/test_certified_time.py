"""The certified settling time (``SimulationResult.certified_time``, column
``O_T_CERTIFIED``): the time at which the energy falls below the energy needed to reach
the band edge.  It bounds the settling time from above, it sits on the energy crossing
of the dense output, and it moves continuously with the TMD's parameters where the
settling time jumps by half periods."""

from __future__ import annotations

import numpy as np
import pytest

from cdpr_tmd import Case, Solver, simulate, simulate_batch
from cdpr_tmd.model.systems import get_system


def _cases():
    rng = np.random.default_rng(11)
    out = [Case.paper(), Case.paper().without_tmd()]
    for _ in range(14):
        c = Case.paper().at_pose(float(rng.uniform(-0.3, 0.3)), float(rng.uniform(-0.3, 0.3)))
        out.append(
            c.with_tmd(
                mass=float(rng.uniform(0.03, 0.15)),
                stiffness=float(rng.uniform(5.0, 30.0)),
                damping=float(rng.uniform(0.05, 1.0)),
            )
        )
    return out


@pytest.mark.slow
def test_certified_time_bounds_the_settling_time_and_ends_the_run():
    res = simulate_batch(_cases())
    assert np.all(res.settled)
    ts, tc, t_end = res.settling_time, res.certified_time, res.t_end
    assert np.all(np.isfinite(tc))
    assert np.all(tc >= ts), np.c_[ts, tc]
    # The crossing lies inside the last step: before the stop, after the settling time.
    assert np.all(tc <= t_end)
    assert np.all(t_end - tc < 0.05)


@pytest.mark.slow
@pytest.mark.parametrize("case", [Case.paper(), Case.paper().at_pose(0.2, -0.25)])
def test_energy_at_the_certified_time_is_the_band_energy(case):
    """At T_c the energy (NumPy, from the sampled state) equals the potential of the
    cables at |z1| = band: slightly more just before, less just after."""
    res = simulate(case)
    tc = res.certified_time
    traj = simulate(case, t_eval=np.array([tc - 1e-3, tc, tc + 1e-3])).trajectory
    energy = get_system(case.model).energy_numpy(case)
    e = np.array([energy(traj.y[k]) for k in range(3)])
    cs = case.cables()
    d = np.sqrt(cs.rest_lengths**2 + res.band**2) - cs.rest_lengths
    u_band = float(np.sum(0.5 * cs.stiffness * d**2 + cs.pretension * d))
    assert e[0] > u_band > e[2]
    assert e[1] == pytest.approx(u_band, rel=1e-5)


def test_certified_time_is_continuous_where_the_settling_time_jumps():
    ks = np.linspace(15.0, 17.0, 81)
    res = simulate_batch([Case.paper().with_tmd(mass=0.057, stiffness=k, damping=0.3) for k in ks])
    ts, tc = res.settling_time, res.certified_time
    jump_ts = np.max(np.abs(np.diff(ts)))
    jump_tc = np.max(np.abs(np.diff(tc)))
    half_period = np.pi / Case.paper().natural_frequency()
    assert jump_ts > 0.5 * half_period  # the settling time jumps by about half a period
    assert jump_tc < 0.5 * jump_ts, (jump_tc, jump_ts)


def test_no_certified_time_without_settling():
    res = simulate(Case.paper().replace(solver=Solver(t_max=2.0)))
    assert not res.settled
    assert np.isnan(res.certified_time)


@pytest.mark.slow
def test_final_state_is_the_state_at_t_end():
    """``final_state`` is the state where the integration stopped: its energy is
    ``energy_final``; a trajectory sampled at t_end ends there too."""
    case = Case.paper().at_pose(0.1, -0.2)
    res = simulate(case)
    assert len(res.final_state) == 4
    energy = get_system(case.model).energy_numpy(case)
    assert energy(np.array(res.final_state)) == pytest.approx(res.energy_final, rel=1e-12)
    batch = simulate_batch([case, Case.paper()])
    assert batch.final_state.shape == (2, 4)
    assert tuple(batch.final_state[0]) == res.final_state
